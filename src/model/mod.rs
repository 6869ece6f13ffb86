//! The plant `(A, B)`, the adversary's sensors `C` and the weights `(Q, R, V)`: the paper's
//! Section II set-up, validated once at construction. Problem files (TOML) are parsed here.
//!
//! # Problem files
//!
//! ```toml
//! name = "intuitive"             # optional
//! [plant]
//! A = [[0.0, 1.0], [0.0, 0.0]]   # n x n state matrix (a list of rows)
//! B = [[1.0], [1.0]]             # n x m input matrix
//! # dt = 0.05                    # sample time: x_{k+1} = A x_k + B u_k (absent: dx/dt = Ax + Bu)
//! [adversary]
//! C = [[1.0, 0.0]]               # p x n, one row per adversary sensor
//! # states = [1]                 # ... or the 1-based indices of the measured states
//! [weights]
//! Q = 0.2                        # a number: that multiple of I; a list: a diagonal; or a matrix
//! R = 1.0
//! V = 1.0                        # covariance of x(0)
//! # N = [[0.0], [0.0]]           # n x m cross weight of x'Qx + 2x'Nu + u'Ru (default 0)
//! [design]                       # optional defaults; command-line flags override them
//! lambda = 0.01
//! epsilon = 1e-4
//! delta = 1e-3
//! max_iterations = 100
//! [simulation]                   # optional
//! x0 = [1.0, -1.0]               # initial state (n numbers)
//! observer_poles = [-2.0, -3.0]  # adversary's Luenberger observer poles (n negative numbers;
//!                                # with [plant] dt: n numbers inside (-1, 1))
//! t_end = 10.0                   # simulation horizon
//! seed = 7                       # random seed
//! ```
//!
//! Any matrix may instead name a Matrix Market file, `A = { file = "A.mtx" }` (array or
//! coordinate format, [`crate::lowrank::mtx`]), with the path relative to the problem file. The
//! weights may be given as factors: `Q_factor = Cq` (`q x n`, `Q = Cq'Cq`) instead of `Q`, and
//! `V_factor = E` (`n x r`, `V = EE'`) instead of `V`; then `V` need only be positive
//! semidefinite, which Problem 1 accepts and Problem 2 (which needs `V^-1`) rejects. A
//! coordinate-format `A` makes the problem *sparse*: [`LoadedProblem::load`] returns a
//! [`SparseProblem`] ([`sparse`]), solved in low-rank form; [`Problem::load`] reads such a file
//! densely up to [`DENSE_MAX_N`] states.
//!
//! Integers are accepted wherever a number is expected. Unknown keys are errors (in every table,
//! the top level included), so a misspelt key is never silently ignored. Every error names the
//! file, the key (`weights.Q`, `plant.A`, ...) and, where relevant, the 1-based row and column.
//!
//! # Validation
//!
//! All matrices non-empty and finite; `A` square (`n x n`), `B` `n x m`, `C` `p x n`, `Q` and `V`
//! `n x n` (`Cq` with `n` columns, `E` with `n` rows), `R` `m x m`; `Q`, `R`, `V` symmetric to a
//! relative tolerance ([`SYMMETRY_TOL`]) and then symmetrised; `Q` positive semidefinite
//! ([`PSD_TOL`]), `R` and `V` positive definite ([`PD_TOL`]; `V` only semidefinite when given
//! as `V_factor`); `(A, B)` stabilizable (PBH test, [`crate::linalg::pbh`]). The paper's
//! Assumption 1 (controllability) is recorded, not enforced: see [`Problem::controllability`].
//!
//! # Time domain and cross weight (issue 16, `docs/discrete-time.md`)
//!
//! `[plant] dt` (positive and finite) makes the plant discrete time, `x_{k+1} = A x_k + B u_k`
//! ([`TimeDomain::Discrete`]); stabilizability then means that every uncontrollable eigenvalue
//! of `A` lies strictly inside the unit disc. `[weights] N` (`n x m`) is the cross term of the
//! stage cost `x'Qx + 2x'Nu + u'Ru` in either time domain; with it the whole weight
//! `[[Q, N], [N', R]]` must be positive semidefinite ([`PSD_TOL`]), `R` still positive definite.
//! The time domain is a property of the problem: every analysis and design function dispatches
//! on [`Problem::time_domain`] itself.
//!
//! The code is split along its seams: [`ModelError`] (`error.rs`), reading and writing problem
//! files (`toml.rs`) and the numerical checks shared by files and [`Problem::new`]
//! (`validate.rs`).

mod c2d;
mod error;
pub mod gain;
pub mod sparse;
mod toml;
mod validate;

pub use c2d::{ZeroOrderHold, zero_order_hold};
pub use error::ModelError;
pub use gain::{GainFileError, read_gain_file};
pub use sparse::{LoadedProblem, SparseProblem};

use crate::Mat;
use validate::{check_simulation, validate, validate_lqr};

/// Origin used in messages for problems built in memory ([`Problem::new`]).
pub const MEMORY_ORIGIN: &str = "<memory>";

/// Relative symmetry tolerance: `|M_ij - M_ji| > SYMMETRY_TOL * max|M|` is an error.
pub const SYMMETRY_TOL: f64 = 1e-10;

/// Relative PSD tolerance for `Q`: `min eig < -PSD_TOL * max(1, max|eig|)` is an error (real data
/// carries rounding-level negative eigenvalues).
pub const PSD_TOL: f64 = 1e-10;

/// Largest dimension a dense problem may have when its matrices come from coordinate Matrix
/// Market files (`n x n` dense storage and `O(n^3)` solvers: ~128 MB per matrix at this size).
pub const DENSE_MAX_N: usize = 4000;

/// Relative PD tolerance for `R` and `V`: `min eig <= PD_TOL * max eig` is an error.
pub const PD_TOL: f64 = 1e-14;

/// A validated problem: plant, adversary, weights and optional design defaults (Section II).
///
/// Build it with [`Problem::load`], [`Problem::from_toml_str`] or [`Problem::new`], which all run
/// the same validation; the fields are public for reading.
#[derive(Debug, Clone)]
pub struct Problem {
    /// Optional name (`name = "..."` in the file).
    pub name: Option<String>,
    /// State matrix `A` (n x n).
    pub a: Mat,
    /// Input matrix `B` (n x m).
    pub b: Mat,
    /// Adversary's sensing matrix `C` (p x n), one row per sensor.
    pub c: Mat,
    /// State weight `Q` (n x n, symmetric PSD).
    pub q: Mat,
    /// Input weight `R` (m x m, symmetric PD).
    pub r: Mat,
    /// Covariance `V` of `x(0)` (n x n, symmetric PD).
    pub v: Mat,
    /// Optional defaults from the `[design]` table.
    pub design: DesignDefaults,
    /// Optional settings from the `[simulation]` table.
    pub simulation: SimulationDefaults,
    /// Where the problem came from (the file name, or [`MEMORY_ORIGIN`]); used in messages.
    pub origin: String,
    /// Controllability of `(A, B)`, found during validation.
    controllability: Controllability,
    /// Continuous or discrete time (`[plant] dt`).
    pub time_domain: TimeDomain,
    /// The cross weight `N` (n x m) of the stage cost `x'Qx + 2x'Nu + u'Ru` (`[weights] N`);
    /// `None` when absent or zero.
    pub cross: Option<Mat>,
    /// `V` came from `weights.V_factor` (`V = EE'`) and is only positive semidefinite: fine for
    /// Problem 1, not for Problem 2 (which needs `V^-1`).
    v_semidefinite: bool,
}

/// Whether the plant is `dx/dt = Ax + Bu` or `x_{k+1} = A x_k + B u_k` (`[plant] dt`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum TimeDomain {
    /// Continuous time (the paper's setting).
    #[default]
    Continuous,
    /// Discrete time with sample time `dt > 0` (kept for simulation and reporting).
    Discrete {
        /// Sample time.
        dt: f64,
    },
}

impl TimeDomain {
    /// `true` for [`TimeDomain::Discrete`].
    pub fn is_discrete(self) -> bool {
        matches!(self, TimeDomain::Discrete { .. })
    }

    /// The sample time of a discrete plant.
    pub fn dt(self) -> Option<f64> {
        match self {
            TimeDomain::Continuous => None,
            TimeDomain::Discrete { dt } => Some(dt),
        }
    }

    /// `continuous` or `discrete` (the JSON value of `time_domain`).
    pub fn name(self) -> &'static str {
        match self {
            TimeDomain::Continuous => "continuous",
            TimeDomain::Discrete { .. } => "discrete",
        }
    }

    /// `continuous time` or `discrete time, dt = 0.05` (for reports).
    pub fn describe(self) -> String {
        match self {
            TimeDomain::Continuous => "continuous time".into(),
            TimeDomain::Discrete { dt } => format!("discrete time, dt = {dt}"),
        }
    }
}

impl serde::Serialize for TimeDomain {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Optional design parameters from the problem file; command-line flags override them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DesignDefaults {
    /// Trade-off `lambda > 0`.
    pub lambda: Option<f64>,
    /// Regularisation `epsilon > 0` of Problem 2.
    pub epsilon: Option<f64>,
    /// CCP tolerance `delta > 0` of Algorithm 2.
    pub delta: Option<f64>,
    /// Iteration cap of the iterative designs (Algorithm 2), at least 1.
    pub max_iterations: Option<usize>,
}

/// Optional simulation settings from the `[simulation]` table (Section V-B's experiment).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimulationDefaults {
    /// Initial state `x(0)` (n entries).
    pub x0: Option<Vec<f64>>,
    /// Poles of the adversary's Luenberger observer (n real, negative entries).
    pub observer_poles: Option<Vec<f64>>,
    /// Simulation horizon (`> 0`).
    pub t_end: Option<f64>,
    /// Random seed.
    pub seed: Option<u64>,
}

/// Controllability of `(A, B)`: the paper's Assumption 1, or only stabilizability.
#[derive(Debug, Clone, PartialEq)]
pub enum Controllability {
    /// `(A, B)` is controllable (Assumption 1 holds).
    Controllable,
    /// `(A, B)` is stabilizable but not controllable: these eigenvalues `(re, im)` of `A` (all
    /// with `Re < 0`, or inside the unit disc for a discrete plant) fail the PBH rank test.
    StabilizableOnly {
        /// The uncontrollable (stable) eigenvalues, as `(re, im)`.
        uncontrollable_eigenvalues: Vec<(f64, f64)>,
    },
}

impl Problem {
    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }
    /// Number of adversary sensors.
    pub fn p(&self) -> usize {
        self.c.nrows()
    }

    /// Controllability of `(A, B)` (Assumption 1), found by the PBH test during validation.
    pub fn controllability(&self) -> &Controllability {
        &self.controllability
    }

    /// `true` when `V` is only known to be positive semidefinite (`weights.V_factor`, `V = EE'`):
    /// Problem 1 accepts it, Problem 2 (which needs `V^-1`) does not.
    pub fn v_is_semidefinite(&self) -> bool {
        self.v_semidefinite
    }

    /// `true` when `(A, B)` is controllable (Assumption 1 holds).
    pub fn is_controllable(&self) -> bool {
        self.controllability == Controllability::Controllable
    }
    /// Build a problem from matrices, with the same numerical validation as a problem file
    /// (messages name [`MEMORY_ORIGIN`] and the file keys, e.g. `weights.Q`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: Option<String>,
        a: Mat,
        b: Mat,
        c: Mat,
        q: Mat,
        r: Mat,
        v: Mat,
        design: DesignDefaults,
    ) -> Result<Problem, ModelError> {
        Problem::new_in(MEMORY_ORIGIN, name, a, b, c, q, r, v, design)
    }

    /// The same matrices as a problem in `time_domain`, with the cross weight `cross` (`N`,
    /// n x m; `None`: zero), validated as a problem file with `[plant] dt` and `[weights] N`
    /// (module docs): `dt` positive and finite, `[[Q, N], [N', R]] >= 0`, stabilizability in
    /// the new time domain.
    pub fn with_time_domain(
        &self,
        time_domain: TimeDomain,
        cross: Option<Mat>,
    ) -> Result<Problem, ModelError> {
        let mut raw = self.clone();
        raw.time_domain = time_domain;
        raw.cross = cross;
        validate(raw)
    }

    /// `true` for a discrete-time plant (`[plant] dt`).
    pub fn is_discrete(&self) -> bool {
        self.time_domain.is_discrete()
    }

    /// The cross weight `N` (n x m), zero when the problem has none.
    pub fn cross_weight(&self) -> Mat {
        self.cross
            .clone()
            .unwrap_or_else(|| Mat::zeros(self.n(), self.m()))
    }

    /// The equivalent problem without cross term, and the gain shift between the two.
    ///
    /// With `F = R^-1 N'`, the stage cost `x'Qx + 2x'Nu + u'Ru` under `u = Kx` equals
    /// `x'(Q - N R^-1 N')x + v'Rv` under `v = K'x`, `K' = K + F`, for the plant
    /// `A - BF` (the same closed loop `A + BK = (A - BF) + BK'`), in either time domain. So
    /// `P`, `W`, `J(K)`, `tr(W V)` and `tr(W_eps^-1 V^-1)` of `K` on this problem are those of
    /// `K + F` on the returned one, and a design for it maps back by `K = K' - F`.
    /// `Q - N R^-1 N'` is the Schur complement of `R` in `[[Q, N], [N', R]] >= 0`, so it is
    /// positive semidefinite. Returns `None` when the problem has no cross term.
    pub fn without_cross_term(&self) -> Option<(Problem, Mat)> {
        let n_w = self.cross.as_ref()?;
        // unwrap-free: R was validated positive definite, so its Cholesky factor exists.
        let ch = nalgebra::Cholesky::new(crate::linalg::symmetrize(&self.r))?;
        let f = ch.solve(&n_w.transpose());
        let mut p = self.clone();
        p.a = &self.a - &self.b * &f;
        p.q = crate::linalg::symmetrize(&(&self.q - n_w * &f));
        p.cross = None;
        Some((p, f))
    }

    /// [`Problem::new`] with `origin` in place of [`MEMORY_ORIGIN`] in messages and in
    /// [`Problem::origin`] (an interface names its own input, e.g. the Python package's
    /// `advobs.design()`).
    #[allow(clippy::too_many_arguments)]
    pub fn new_in(
        origin: &str,
        name: Option<String>,
        a: Mat,
        b: Mat,
        c: Mat,
        q: Mat,
        r: Mat,
        v: Mat,
        design: DesignDefaults,
    ) -> Result<Problem, ModelError> {
        validate(Problem::unvalidated(
            origin,
            name,
            [a, b, c, q, r, v],
            design,
        ))
    }

    /// The problem of the matrices `[A, B, C, Q, R, V]` before [`validate`]: continuous time, no
    /// cross weight, default simulation settings, `V` required definite.
    pub(super) fn unvalidated(
        origin: &str,
        name: Option<String>,
        [a, b, c, q, r, v]: [Mat; 6],
        design: DesignDefaults,
    ) -> Problem {
        Problem {
            name,
            a,
            b,
            c,
            q,
            r,
            v,
            design,
            simulation: SimulationDefaults::default(),
            origin: origin.to_string(),
            // Recomputed by `validate`.
            controllability: Controllability::Controllable,
            time_domain: TimeDomain::Continuous,
            cross: None,
            v_semidefinite: false,
        }
    }

    /// The same problem with the given simulation settings (validated like the file's
    /// `[simulation]` table).
    pub fn with_simulation(&self, simulation: SimulationDefaults) -> Result<Problem, ModelError> {
        check_simulation(&self.origin, &simulation, self.n(), self.time_domain)?;
        let mut p = self.clone();
        p.simulation = simulation;
        Ok(p)
    }

    /// The same problem with an adversary that keeps only the rows `rows` (0-based, in the order
    /// given) of `C` (Proposition 3: an adversary with a subset of the sensors).
    pub fn with_sensors(&self, rows: &[usize]) -> Result<Problem, ModelError> {
        if rows.is_empty() {
            return Err(ModelError::InvalidValue {
                file: self.origin.clone(),
                key: "adversary.C".into(),
                message: "no sensor rows selected (the adversary needs at least one)".into(),
            });
        }
        if let Some(&bad) = rows.iter().find(|&&i| i >= self.p()) {
            return Err(ModelError::SensorIndex {
                file: self.origin.clone(),
                index: bad,
                p: self.p(),
            });
        }
        let mut p = self.clone();
        p.c = Mat::from_fn(rows.len(), self.n(), |i, j| self.c[(rows[i], j)]);
        Ok(p)
    }
}

/// Validate the data of an LQR problem alone, `(A, B, Q, R)` (no adversary, no `V`), with the
/// checks and messages of a problem file (`origin: plant.A: ...`, `origin: weights.Q: ...`):
/// shapes, finite entries, `Q` symmetric PSD, `R` symmetric PD, `(A, B)` stabilizable. Returns
/// the symmetrised `Q` and `R`, ready for [`crate::linalg::care`].
pub fn validate_lqr_data(
    origin: &str,
    a: &Mat,
    b: &Mat,
    q: Mat,
    r: Mat,
) -> Result<(Mat, Mat), ModelError> {
    validate_lqr(origin, a, b, q, r)
}

/// The covariance of `x(0)` an interface uses when it is given none: `V = I` (both of the
/// paper's examples, Section V, have `V = I`). Problem files must still give `weights.V`.
pub fn default_covariance(n: usize) -> Mat {
    Mat::identity(n, n)
}
