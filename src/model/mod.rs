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
//! [adversary]
//! C = [[1.0, 0.0]]               # p x n, one row per adversary sensor
//! # states = [1]                 # ... or the 1-based indices of the measured states
//! [weights]
//! Q = 0.2                        # a number: that multiple of I; a list: a diagonal; or a matrix
//! R = 1.0
//! V = 1.0                        # covariance of x(0)
//! [design]                       # optional defaults; command-line flags override them
//! lambda = 0.01
//! epsilon = 1e-4
//! delta = 1e-3
//! max_iterations = 100
//! [simulation]                   # optional
//! x0 = [1.0, -1.0]               # initial state (n numbers)
//! observer_poles = [-2.0, -3.0]  # adversary's Luenberger observer poles (n negative numbers)
//! t_end = 10.0                   # simulation horizon
//! seed = 7                       # random seed
//! ```
//!
//! Integers are accepted wherever a number is expected. Unknown keys are errors (in every table,
//! the top level included), so a misspelt key is never silently ignored. Every error names the
//! file, the key (`weights.Q`, `plant.A`, ...) and, where relevant, the 1-based row and column.
//!
//! # Validation
//!
//! All matrices non-empty and finite; `A` square (`n x n`), `B` `n x m`, `C` `p x n`, `Q` and `V`
//! `n x n`, `R` `m x m`; `Q`, `R`, `V` symmetric to a relative tolerance ([`SYMMETRY_TOL`]) and then
//! symmetrised; `Q` positive semidefinite ([`PSD_TOL`]), `R` and `V` positive definite
//! ([`PD_TOL`]); `(A, B)` stabilizable (PBH test, [`crate::linalg::pbh`]). The paper's
//! Assumption 1 (controllability) is recorded, not enforced: see [`Problem::controllability`].
//!
//! The code is split along its seams: [`ModelError`] (`error.rs`), reading and writing problem
//! files (`toml.rs`) and the numerical checks shared by files and [`Problem::new`]
//! (`validate.rs`).

mod error;
pub mod gain;
mod toml;
mod validate;

pub use error::ModelError;
pub use gain::{GainFileError, read_gain_file};

use crate::Mat;
use validate::{check_simulation, validate};

/// Origin used in messages for problems built in memory ([`Problem::new`]).
pub const MEMORY_ORIGIN: &str = "<memory>";

/// Relative symmetry tolerance: `|M_ij - M_ji| > SYMMETRY_TOL * max|M|` is an error.
pub const SYMMETRY_TOL: f64 = 1e-10;

/// Relative PSD tolerance for `Q`: `min eig < -PSD_TOL * max(1, max|eig|)` is an error (real data
/// carries rounding-level negative eigenvalues).
pub const PSD_TOL: f64 = 1e-10;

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
    /// with `Re < 0`) fail the PBH rank test.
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
        validate(
            MEMORY_ORIGIN,
            name,
            a,
            b,
            c,
            q,
            r,
            v,
            design,
            SimulationDefaults::default(),
        )
    }

    /// The same problem with the given simulation settings (validated like the file's
    /// `[simulation]` table).
    pub fn with_simulation(&self, simulation: SimulationDefaults) -> Result<Problem, ModelError> {
        check_simulation(&self.origin, &simulation, self.n())?;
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
