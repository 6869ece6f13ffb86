//! A small LMI modelling layer over the Clarabel interior-point solver (used by Algorithms 1
//! and 2, Theorem 3's SDP (20) and Algorithm 2's subproblem (27)).
//!
//! No Rust crate provides an LMI/SDP *modelling* layer (CVX/YALMIP-style matrix variables and
//! affine matrix expressions): Clarabel takes only the conic standard form
//! `min 1/2 x'Px + q'x  s.t.  A x + s = b, s in K` with `K` a product of zero, nonnegative and
//! PSD-triangle cones. This module builds that form from matrix-valued expressions:
//!
//! - [`Model`] creates variables — scalars ([`Scalar`]), symmetric matrices ([`SymVar`],
//!   `n(n+1)/2` unknowns) and full matrices ([`MatVar`]) — and collects constraints:
//!   scalar `==`, `<=`, `>=`; matrix `== 0`; `⪰ 0` / `⪯ 0` on square expressions that are
//!   symmetric in their coefficients (checked; [`Model::psd_symmetrised`] symmetrises explicitly).
//! - [`Affine`] and [`MatExpr`] are sparse affine expressions: each entry is a sorted list of
//!   `(unknown, coefficient)` pairs plus a constant. They support `+ - neg`, scaling, constant
//!   matrix products on either side (`&C * &X`, `&X * &D`), transpose, trace, `<M, X>`, and
//!   block matrices ([`MatExpr::block`] with [`Block`]s: expressions, constants, zero and
//!   scaled-identity blocks). Shape errors are deferred: they travel with the expression and are
//!   reported as [`SdpError::Dimension`] where the expression is used.
//! - [`Model::solve`] assembles the CSC data directly from the sparse rows (no dense
//!   intermediates), runs Clarabel with [`SdpSettings`] and returns a [`Solution`] with the
//!   evidence (status, iterations, residuals, seconds, primal and dual objective) and read-back of
//!   values ([`Solution::value`], [`Solution::matrix`], [`Solution::eval`], duals).
//!   A non-optimal status is not an error by itself: call [`Solution::require_optimal`].
//!
//! Clarabel's PSD cones call BLAS/LAPACK routines; the symbols come from the workspace crate
//! `advobs-lapack` (pure Rust), linked in by the `use` below.
//!
//! Cost: a `k x k` LMI puts a dense `k(k+1)/2` square block into Clarabel's KKT matrix, so an
//! iteration costs about `(k(k+1)/2)^3 / 3` flops for the largest LMI. Clarabel is built with its
//! `faer-sparse` feature, whose `auto` LDL choice uses faer's supernodal factorisation for such
//! dense KKT matrices (measured 5x faster than QDLDL for `k = 60`, 13x for `k = 120`).
//!
//! # Example
//!
//! The smallest eigenvalue of a symmetric `M` as an SDP: `min tr(M X)` s.t. `tr X = 1`, `X ⪰ 0`.
//!
//! ```
//! use advobs::Mat;
//! use advobs::sdp::{Model, SdpSettings, SdpStatus};
//!
//! let m = Mat::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]); // eigenvalues 1 and 3
//! let mut model = Model::new();
//! let x = model.sym_var(2);
//! let xe = x.expr();
//! model.equal(xe.trace(), 1.0)?;
//! model.psd(&xe)?;
//! model.minimise(xe.dot(&m))?;
//! let sol = model.solve(&SdpSettings::default())?.require_optimal()?;
//! assert_eq!(sol.status, SdpStatus::Solved);
//! assert!((sol.objective - 1.0).abs() < 1e-7);
//! let xv = sol.matrix(&x); // the minimiser: v v' for the eigenvector v = (1, -1)/sqrt(2)
//! assert!((xv[(0, 1)] + 0.5).abs() < 1e-6);
//! # Ok::<(), advobs::sdp::SdpError>(())
//! ```

// Clarabel's PSD cones call BLAS/LAPACK (dsyevr_, dpotrf_, dgemm_, ...) through `extern "C"`
// declarations; `advobs-lapack` defines those symbols in pure Rust. Nothing here calls it
// directly, so this `use` is what keeps the crate (and its symbols) in the link.
use advobs_lapack as _;

mod expr;
mod lmi;

pub use expr::{Affine, Block, MatExpr, MatVar, MatrixVar, Scalar, SymVar};
pub use lmi::{ConstraintId, Model, Solution};

/// Outcome of a solve, mirroring Clarabel's `SolverStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SdpStatus {
    /// The solver has not run.
    Unsolved,
    /// Solved to the requested tolerances.
    Solved,
    /// Solved to reduced tolerances.
    AlmostSolved,
    /// Primal infeasible (the duals are a certificate).
    PrimalInfeasible,
    /// Primal infeasible, reduced accuracy.
    AlmostPrimalInfeasible,
    /// Dual infeasible (primal unbounded; the primal is a certificate).
    DualInfeasible,
    /// Dual infeasible, reduced accuracy.
    AlmostDualInfeasible,
    /// Iteration limit reached.
    MaxIterations,
    /// Time limit reached.
    MaxTime,
    /// Numerical error (e.g. a failed factorisation).
    NumericalError,
    /// Stopped for lack of progress.
    InsufficientProgress,
    /// Stopped by a callback.
    CallbackTerminated,
}

impl SdpStatus {
    pub(crate) fn from_clarabel(s: clarabel::solver::SolverStatus) -> Self {
        use clarabel::solver::SolverStatus as S;
        match s {
            S::Unsolved => Self::Unsolved,
            S::Solved => Self::Solved,
            S::AlmostSolved => Self::AlmostSolved,
            S::PrimalInfeasible => Self::PrimalInfeasible,
            S::AlmostPrimalInfeasible => Self::AlmostPrimalInfeasible,
            S::DualInfeasible => Self::DualInfeasible,
            S::AlmostDualInfeasible => Self::AlmostDualInfeasible,
            S::MaxIterations => Self::MaxIterations,
            S::MaxTime => Self::MaxTime,
            S::NumericalError => Self::NumericalError,
            S::InsufficientProgress => Self::InsufficientProgress,
            S::CallbackTerminated => Self::CallbackTerminated,
        }
    }

    /// `true` for [`SdpStatus::Solved`] and [`SdpStatus::AlmostSolved`].
    pub fn is_solved(self) -> bool {
        matches!(self, Self::Solved | Self::AlmostSolved)
    }

    /// `true` for the (almost) primal/dual infeasible statuses.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            Self::PrimalInfeasible
                | Self::AlmostPrimalInfeasible
                | Self::DualInfeasible
                | Self::AlmostDualInfeasible
        )
    }
}

impl std::fmt::Display for SdpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

/// Errors of the SDP layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SdpError {
    /// Expression shapes do not fit together.
    #[error("dimension mismatch in {op}: {detail}")]
    Dimension {
        /// The operation (`add`, `mul`, `block`, `trace`, ...).
        op: &'static str,
        /// The shapes involved.
        detail: String,
    },
    /// A coefficient or constant is NaN or infinite.
    #[error("non-finite data in {what}")]
    NonFinite {
        /// Where (constraint number and kind, or the objective).
        what: String,
    },
    /// An LMI expression is not symmetric in its coefficients.
    #[error(
        "LMI expression is not symmetric: relative asymmetry {asymmetry:.3e} > tolerance \
         {tolerance:.1e} (build it symmetric, or use psd_symmetrised)"
    )]
    NotSymmetric {
        /// `max |E_ij - E_ji|` relative to the largest coefficient.
        asymmetry: f64,
        /// The model's symmetry tolerance.
        tolerance: f64,
    },
    /// An expression refers to an unknown that the model does not have (a handle from
    /// another model).
    #[error("expression refers to unknown #{index}, but the model has {count} unknowns")]
    UnknownVariable {
        /// The unknown's index.
        index: usize,
        /// Unknowns in the model.
        count: usize,
    },
    /// Invalid settings or model options.
    #[error("invalid setting: {0}")]
    InvalidSettings(String),
    /// Clarabel rejected the problem data.
    #[error("Clarabel rejected the problem: {0}")]
    Solver(String),
    /// The solver finished without an optimal solution.
    #[error(
        "SDP not solved: status {status} after {iterations} iterations \
         (primal residual {primal_residual:.2e}, dual residual {dual_residual:.2e})"
    )]
    NotOptimal {
        /// Final status.
        status: SdpStatus,
        /// Iterations used.
        iterations: u32,
        /// Final primal residual.
        primal_residual: f64,
        /// Final dual residual.
        dual_residual: f64,
    },
}

/// Solver settings (mapped onto Clarabel's `DefaultSettings`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SdpSettings {
    /// Absolute duality-gap tolerance (`tol_gap_abs`).
    pub eps_abs: f64,
    /// Relative duality-gap tolerance (`tol_gap_rel`).
    pub eps_rel: f64,
    /// Feasibility tolerance (`tol_feas`).
    pub eps_feas: f64,
    /// Maximum interior-point iterations.
    pub max_iter: u32,
    /// Time limit in seconds (`None`: no limit).
    pub time_limit: Option<f64>,
    /// Print Clarabel's iteration log.
    pub verbose: bool,
    /// Static regularisation constant of the KKT system (Clarabel's default `1e-8`); raise it
    /// (e.g. `1e-7`, `1e-6`) when retrying after `NumericalError` / `InsufficientProgress`.
    pub static_regularization: f64,
    /// Clarabel's presolve (drops rows with infinite bounds).
    pub presolve: bool,
    /// Clarabel's chordal decomposition of sparse PSD cones.
    pub chordal_decomposition: bool,
}

impl Default for SdpSettings {
    fn default() -> Self {
        Self {
            eps_abs: 1e-8,
            eps_rel: 1e-8,
            eps_feas: 1e-8,
            max_iter: 200,
            time_limit: None,
            verbose: false,
            static_regularization: 1e-8,
            presolve: true,
            chordal_decomposition: true,
        }
    }
}

impl SdpSettings {
    /// The same settings with a larger static regularisation (for a retry).
    pub fn with_static_regularization(&self, value: f64) -> Self {
        Self {
            static_regularization: value,
            ..self.clone()
        }
    }

    pub(crate) fn to_clarabel(&self) -> Result<clarabel::solver::DefaultSettings<f64>, SdpError> {
        let positive = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(SdpError::InvalidSettings(format!(
                    "{what} must be finite and positive, got {v}"
                )))
            }
        };
        if self.max_iter == 0 {
            return Err(SdpError::InvalidSettings(
                "max_iter must be positive".into(),
            ));
        }
        Ok(clarabel::solver::DefaultSettings::<f64> {
            tol_gap_abs: positive(self.eps_abs, "eps_abs")?,
            tol_gap_rel: positive(self.eps_rel, "eps_rel")?,
            tol_feas: positive(self.eps_feas, "eps_feas")?,
            static_regularization_constant: positive(
                self.static_regularization,
                "static_regularization",
            )?,
            max_iter: self.max_iter,
            time_limit: match self.time_limit {
                Some(t) => positive(t, "time_limit")?,
                None => f64::INFINITY,
            },
            verbose: self.verbose,
            presolve_enable: self.presolve,
            chordal_decomposition_enable: self.chordal_decomposition,
            ..Default::default()
        })
    }
}
