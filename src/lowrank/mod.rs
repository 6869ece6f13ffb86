//! Large sparse plants: low-rank Lyapunov and Riccati solvers and Problem 1 at `n ~ 10^5`.
//!
//! Dense solvers ([`crate::linalg`]) store `n x n` matrices and stop at a few thousand states.
//! Problem 1 scales further because its optimum is an LQR gain (the dual search of
//! [`crate::design::trace_dual`]) and because every quantity it needs has a low-rank form.
//!
//! # The low-rank setting
//!
//! - `A` is sparse and `n` is large; `B` (`n x m`) and `C` (`p x n`) have small `m` and `p`.
//! - `Q = Cq' Cq` is given as the factor `Cq` with few rows.
//! - `V = E E'` is given as the factor `E` with few columns: the initial states (or
//!   disturbances) span a few directions. Then
//!   - `J_s = tr(E' P E)` (eq:LE with `V = EE'`);
//!   - `tr(W V) = ||Z_W' E||_F^2` where `W = Z_W Z_W'` (eq:obsfuns, eq:lyapW);
//!   - the Problem 1 weight `Q + C'C/nu = [Cq; C/sqrt(nu)]' [Cq; C/sqrt(nu)]` stays low rank.
//! - Every Lyapunov and Riccati solution is kept as a low-rank factor `Z` (`X = Z Z'`) and is
//!   never formed.
//! - Closed loops `A + BK` are applied through sparse solves with `A + pI` and the
//!   Sherman–Morrison–Woodbury formula for the rank-`m` term `BK` ([`sparse::ShiftPool`]).
//! - Problem 2 needs `W_eps^-1`, which is dense (`W_eps >= eps I` has full rank): it is out of
//!   scope at this scale.
//!
//! # Modules
//!
//! - [`sparse`]: the sparse matrix type (faer's CSC matrix) and the pool of sparse LU
//!   factorisations of `A + pI`, which share one symbolic factorisation and are reused across
//!   all solves with the same `A`;
//! - [`mtx`]: Matrix Market reader and writer (coordinate and array formats);
//! - [`adi`]: LR-ADI for `F X + X F' + G G' = 0` (`F = A`, `A'`, `A + BK` or `(A + BK)'`);
//! - [`radi`]: the RADI iteration for the CARE `A'X + XA - X B R^-1 B' X + Cq'Cq = 0`;
//! - [`dual`]: Problem 1 by the dual search in low-rank form;
//! - [`generate`]: benchmark models (Penzl's heat and convection–diffusion models, a random
//!   sparse network).
//!
//! Every solver result carries its evidence: the residual recomputed from the returned factor
//! (not only the iteration's running estimate), the rank, the iteration count and the
//! shifts used; a solver that does not reach its tolerance returns
//! [`LowRankError::NotConverged`].

pub mod adi;
pub mod dense;
pub mod dual;
pub mod generate;
pub mod mtx;
pub mod radi;
pub mod sparse;

pub use adi::{AdiSettings, LowRankLyapunov, Operator, lyap_lr};
pub use dual::{LowRankDesign, LowRankDualSettings, LowRankLqr, LowRankProblem};
pub use radi::{LowRankCare, RadiSettings, care_lr};
pub use sparse::{ShiftPool, ShiftPoolSettings, SparseMat};

/// Errors of the low-rank layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LowRankError {
    /// A Matrix Market file (or string) is malformed.
    #[error("{origin}:{line}:{column}: {message}")]
    Mtx {
        /// File name (or another origin label).
        origin: String,
        /// 1-based line number.
        line: usize,
        /// 1-based character column of the offending token (1 when it is the whole line).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{origin}: {message}")]
    Io {
        /// File name.
        origin: String,
        /// The operating system's message.
        message: String,
    },
    /// Matrix dimensions do not fit together.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which operand.
        what: String,
        /// Expected shape.
        expected: String,
        /// Actual shape.
        got: String,
    },
    /// An input holds NaN or infinity.
    #[error("{what} has a non-finite entry at row {row}, column {col} (1-based)")]
    NonFinite {
        /// Which operand.
        what: String,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
    },
    /// A parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// What it must be.
        requirement: &'static str,
        /// Its value.
        value: f64,
    },
    /// `R` is not symmetric positive definite.
    #[error("R must be symmetric positive definite: {reason}")]
    RNotPositive {
        /// Which check failed.
        reason: String,
    },
    /// A shifted matrix `A + pI` could not be factorised (singular to working precision).
    #[error("sparse LU of A + pI failed for p = {re:e}{im:+e}i: {reason}")]
    Factorization {
        /// Real part of the shift.
        re: f64,
        /// Imaginary part of the shift.
        im: f64,
        /// Why.
        reason: String,
    },
    /// An iteration stopped before reaching its tolerance.
    #[error(
        "{what} did not converge: normalised residual {residual:.3e} > tolerance {tolerance:.1e} \
         after {iterations} iterations{hint}"
    )]
    NotConverged {
        /// Which iteration.
        what: &'static str,
        /// Iterations used.
        iterations: usize,
        /// Last normalised residual.
        residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
        /// Why it may have failed (empty or starting with "; ").
        hint: String,
    },
    /// A result failed its independent check (the residual recomputed from the factor).
    #[error("{what}: {message}")]
    Check {
        /// Which result.
        what: &'static str,
        /// What failed.
        message: String,
    },
    /// The dual search failed without a usable result.
    #[error("{0}")]
    Failed(String),
}

impl LowRankError {
    /// The independent check of a low-rank result: the `residual` recomputed from the factor is
    /// at most `accept` (NaN fails), else [`LowRankError::Check`] naming the iteration's own
    /// `estimate` and the rounding `floor`.
    pub(crate) fn check_residual(
        what: &'static str,
        residual: f64,
        accept: f64,
        estimate: f64,
        floor: f64,
    ) -> Result<(), LowRankError> {
        if residual <= accept {
            return Ok(());
        }
        Err(LowRankError::Check {
            what,
            message: format!(
                "the residual recomputed from the factor, {residual:.3e}, exceeds {accept:.3e} \
                 (iteration estimate {estimate:.3e}, rounding floor {floor:.3e})"
            ),
        })
    }
}

/// Check that `value` is positive and finite.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<f64, LowRankError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(LowRankError::BadParameter {
            name,
            requirement: "a positive finite number",
            value,
        })
    }
}
