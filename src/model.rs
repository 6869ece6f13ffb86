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

use std::fmt::Write as _;
use std::path::Path;

use crate::Mat;
use crate::linalg::{self, pbh};
use toml::{Table, Value};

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

/// Why a problem file or a programmatic problem was rejected.
///
/// Every variant names the file (`file`: the path, or [`MEMORY_ORIGIN`]); rows and columns are
/// 1-based. Messages are one line: `file: key: what is wrong`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read problem file: {message}")]
    Io {
        /// File name.
        file: String,
        /// The I/O error text.
        message: String,
    },
    /// The text is not valid TOML.
    #[error("{}: TOML syntax error: {message}", location(file, *line, *column))]
    Syntax {
        /// File name.
        file: String,
        /// 1-based line of the error (0 when unknown).
        line: usize,
        /// 1-based column (in characters) of the error (0 when unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key that the format does not define.
    #[error("{file}: {key}: unknown key (allowed here: {allowed}){hint}")]
    UnknownKey {
        /// File name.
        file: String,
        /// Full dotted key, e.g. `weights.S`.
        key: String,
        /// The keys allowed in that table.
        allowed: String,
        /// Extra advice, e.g. the table where the key belongs (may be empty).
        hint: String,
    },
    /// A required key is absent.
    #[error("{file}: {key}: missing required key{hint}")]
    MissingKey {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Extra advice (may be empty).
        hint: String,
    },
    /// Keys that exclude each other are both given.
    #[error("{file}: {key}: {message}")]
    Conflict {
        /// File name.
        file: String,
        /// The table or key concerned.
        key: String,
        /// What conflicts.
        message: String,
    },
    /// A value has the wrong TOML type (e.g. a string where a matrix is expected).
    #[error("{file}: {key}: expected {expected}, found {found}")]
    WrongType {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// What the format expects.
        expected: String,
        /// What the file has.
        found: String,
    },
    /// A matrix or list entry is not a number.
    #[error("{file}: {key}: entry ({row},{col}) is not a number (found {found})")]
    NonNumeric {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The TOML type found.
        found: String,
    },
    /// The rows of a matrix have different lengths.
    #[error(
        "{file}: {key}: ragged matrix: row {row} has {len} {} but row 1 has {expected}",
        if *len == 1 { "entry" } else { "entries" }
    )]
    Ragged {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based index of the first row with the wrong length.
        row: usize,
        /// Its length.
        len: usize,
        /// The length of row 1.
        expected: usize,
    },
    /// A matrix (or list) has no entries.
    #[error("{file}: {key}: empty matrix (it needs at least one row and one column)")]
    Empty {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
    },
    /// A matrix does not have the dimensions the others imply.
    #[error("{file}: {key}: wrong dimensions: expected {expected}, got {got} ({reason})")]
    Dimension {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Expected shape.
        expected: String,
        /// Actual shape.
        got: String,
        /// Why that shape is expected.
        reason: String,
    },
    /// An entry is NaN or infinite.
    #[error("{file}: {key}: entry ({row},{col}) = {value} is not finite")]
    NonFinite {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The value (NaN or +-inf).
        value: f64,
    },
    /// A weight matrix is not symmetric (beyond [`SYMMETRY_TOL`]).
    #[error(
        "{file}: {key}: not symmetric: entry ({row},{col}) = {upper:?} but ({col},{row}) = {lower:?}"
    )]
    NotSymmetric {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row of the upper-triangle entry.
        row: usize,
        /// 1-based column of the upper-triangle entry.
        col: usize,
        /// Entry `(row, col)`.
        upper: f64,
        /// Entry `(col, row)`.
        lower: f64,
    },
    /// `Q` has a negative eigenvalue beyond [`PSD_TOL`].
    #[error(
        "{file}: {key}: not positive semidefinite: smallest eigenvalue {} is below -{} (the tolerance)",
        fmt_g(*min_eig),
        fmt_g(*tol)
    )]
    NotPsd {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Smallest eigenvalue.
        min_eig: f64,
        /// The absolute tolerance that was applied.
        tol: f64,
    },
    /// `R` or `V` is not positive definite (beyond [`PD_TOL`]).
    #[error(
        "{file}: {key}: not positive definite: smallest eigenvalue {} (largest {})",
        fmt_g(*min_eig),
        fmt_g(*max_eig)
    )]
    NotPd {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Smallest eigenvalue.
        min_eig: f64,
        /// Largest eigenvalue.
        max_eig: f64,
    },
    /// `(A, B)` has an uncontrollable eigenvalue with `Re >= 0`.
    #[error(
        "{file}: plant.A, plant.B: (A, B) is not stabilizable: eigenvalue {} of A (Re >= 0) is uncontrollable (PBH test: rank [A - lI, B] < n)",
        fmt_complex(*eigenvalue)
    )]
    NotStabilizable {
        /// File name.
        file: String,
        /// The offending eigenvalue `(re, im)` (the one with the largest real part).
        eigenvalue: (f64, f64),
    },
    /// A parameter that must be positive and finite is not.
    #[error("{file}: {key}: must be positive and finite, got {value}")]
    NotPositive {
        /// File name.
        file: String,
        /// Full dotted key, e.g. `design.lambda`.
        key: String,
        /// The value given.
        value: f64,
    },
    /// A state index in `adversary.states` is out of range.
    #[error("{file}: {key}: state index {index} is out of range 1..={n} (indices are 1-based)")]
    StateIndex {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// The index given.
        index: i64,
        /// Number of states.
        n: usize,
    },
    /// A sensor row passed to [`Problem::with_sensors`] is out of range.
    #[error("{file}: adversary.C: sensor row {index} (0-based) is out of range: C has {p} rows")]
    SensorIndex {
        /// File name.
        file: String,
        /// The 0-based row index given.
        index: usize,
        /// Number of rows of `C`.
        p: usize,
    },
    /// Any other invalid value (zero iterations, an unstable observer pole, a repeated state...).
    #[error("{file}: {key}: {message}")]
    InvalidValue {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A numerical check could not be carried out (e.g. the eigenvalue iteration failed).
    #[error("{file}: {key}: numerical check failed: {message}")]
    Numerical {
        /// File name.
        file: String,
        /// The key concerned.
        key: String,
        /// The underlying error.
        message: String,
    },
}

impl ModelError {
    /// The file (or [`MEMORY_ORIGIN`]) the error is about.
    pub fn file(&self) -> &str {
        match self {
            ModelError::Io { file, .. }
            | ModelError::Syntax { file, .. }
            | ModelError::UnknownKey { file, .. }
            | ModelError::MissingKey { file, .. }
            | ModelError::Conflict { file, .. }
            | ModelError::WrongType { file, .. }
            | ModelError::NonNumeric { file, .. }
            | ModelError::Ragged { file, .. }
            | ModelError::Empty { file, .. }
            | ModelError::Dimension { file, .. }
            | ModelError::NonFinite { file, .. }
            | ModelError::NotSymmetric { file, .. }
            | ModelError::NotPsd { file, .. }
            | ModelError::NotPd { file, .. }
            | ModelError::NotStabilizable { file, .. }
            | ModelError::NotPositive { file, .. }
            | ModelError::StateIndex { file, .. }
            | ModelError::SensorIndex { file, .. }
            | ModelError::InvalidValue { file, .. }
            | ModelError::Numerical { file, .. } => file,
        }
    }

    /// The dotted key the error is about, when there is one.
    pub fn key(&self) -> Option<&str> {
        match self {
            ModelError::Io { .. } | ModelError::Syntax { .. } => None,
            ModelError::NotStabilizable { .. } => Some("plant"),
            ModelError::SensorIndex { .. } => Some("adversary.C"),
            ModelError::UnknownKey { key, .. }
            | ModelError::MissingKey { key, .. }
            | ModelError::Conflict { key, .. }
            | ModelError::WrongType { key, .. }
            | ModelError::NonNumeric { key, .. }
            | ModelError::Ragged { key, .. }
            | ModelError::Empty { key, .. }
            | ModelError::Dimension { key, .. }
            | ModelError::NonFinite { key, .. }
            | ModelError::NotSymmetric { key, .. }
            | ModelError::NotPsd { key, .. }
            | ModelError::NotPd { key, .. }
            | ModelError::NotPositive { key, .. }
            | ModelError::StateIndex { key, .. }
            | ModelError::InvalidValue { key, .. }
            | ModelError::Numerical { key, .. } => Some(key),
        }
    }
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

    /// Read and validate a problem file (see the module docs for the format).
    pub fn load(path: &Path) -> Result<Problem, ModelError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            file: origin.clone(),
            message: e.to_string(),
        })?;
        Problem::from_toml_str(&text, &origin)
    }

    /// Parse and validate problem-file text; `origin` (usually the file name) prefixes messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Problem, ModelError> {
        let p = Parser { file: origin };
        let table: Table = text.parse::<Table>().map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
            ModelError::Syntax {
                file: origin.to_string(),
                line,
                column,
                message: one_line(e.message()),
            }
        })?;
        p.check_keys(&table, "")?;
        let name = match table.get("name") {
            None => None,
            Some(Value::String(s)) => Some(s.clone()),
            Some(other) => return Err(p.wrong_type("name", "a string", other)),
        };

        let plant = p.required_table(&table, "plant")?;
        p.check_keys(plant, "plant")?;
        let a = p.matrix(p.required(plant, "plant", "A", "")?, "plant.A")?;
        let b = p.matrix(p.required(plant, "plant", "B", "")?, "plant.B")?;
        // A's and B's shape fix n and m, which the weights and `states` need.
        check_entries(origin, &a, "plant.A")?;
        check_a(origin, &a)?;
        let n = a.nrows();
        check_entries(origin, &b, "plant.B")?;
        check_b(origin, &b, n)?;
        let m = b.ncols();

        let adversary = p.required_table(&table, "adversary")?;
        p.check_keys(adversary, "adversary")?;
        let c = match (adversary.get("C"), adversary.get("states")) {
            (Some(_), Some(_)) => {
                return Err(ModelError::Conflict {
                    file: origin.to_string(),
                    key: "adversary".into(),
                    message: "give exactly one of `C` and `states`, not both".into(),
                });
            }
            (Some(cv), None) => p.matrix(cv, "adversary.C")?,
            (None, Some(sv)) => p.states(sv, n)?,
            (None, None) => {
                return Err(ModelError::MissingKey {
                    file: origin.to_string(),
                    key: "adversary.C".into(),
                    hint: " (give the sensing matrix `C`, or `states = [...]`, the 1-based \
                           indices of the states the adversary measures)"
                        .into(),
                });
            }
        };

        let weights = p.required_table(&table, "weights")?;
        p.check_keys(weights, "weights")?;
        let q = p.weight(weights, "Q", n, "n", "states")?;
        let r = p.weight(weights, "R", m, "m", "inputs")?;
        let v = p.weight(weights, "V", n, "n", "states")?;

        let design = match p.optional_table(&table, "design")? {
            None => DesignDefaults::default(),
            Some(t) => p.design(t)?,
        };
        let simulation = match p.optional_table(&table, "simulation")? {
            None => SimulationDefaults::default(),
            Some(t) => p.simulation(t)?,
        };
        validate(origin, name, a, b, c, q, r, v, design, simulation)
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

    /// A problem file that [`Problem::from_toml_str`] reads back to this problem (numbers are
    /// written in Rust's shortest round-trip form, so the matrices come back bit for bit).
    pub fn to_toml_string(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Problem file written by advobs {}.",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(
            s,
            "# n = {} states, m = {} inputs, p = {} adversary sensors.",
            self.n(),
            self.m(),
            self.p()
        );
        if let Some(name) = &self.name {
            let _ = writeln!(s, "name = {}", Value::String(name.clone()));
        }
        s.push_str("\n[plant]\n# State matrix A (n x n), one list per row.\n");
        write_matrix(&mut s, "A", &self.a);
        s.push_str("# Input matrix B (n x m).\n");
        write_matrix(&mut s, "B", &self.b);
        s.push_str("\n[adversary]\n# Adversary's sensing matrix C (p x n), one row per sensor.\n");
        write_matrix(&mut s, "C", &self.c);
        s.push_str("\n[weights]\n# State weight Q (n x n, PSD).\n");
        write_matrix(&mut s, "Q", &self.q);
        s.push_str("# Input weight R (m x m, PD).\n");
        write_matrix(&mut s, "R", &self.r);
        s.push_str("# Covariance V of x(0) (n x n, PD).\n");
        write_matrix(&mut s, "V", &self.v);
        let d = &self.design;
        if d != &DesignDefaults::default() {
            s.push_str("\n[design]\n");
            for (k, v) in [
                ("lambda", d.lambda),
                ("epsilon", d.epsilon),
                ("delta", d.delta),
            ] {
                if let Some(v) = v {
                    let _ = writeln!(s, "{k} = {}", toml_float(v));
                }
            }
            if let Some(it) = d.max_iterations {
                let _ = writeln!(s, "max_iterations = {it}");
            }
        }
        let sim = &self.simulation;
        if sim != &SimulationDefaults::default() {
            s.push_str("\n[simulation]\n");
            if let Some(x0) = &sim.x0 {
                let _ = writeln!(s, "x0 = {}", toml_list(x0));
            }
            if let Some(poles) = &sim.observer_poles {
                let _ = writeln!(s, "observer_poles = {}", toml_list(poles));
            }
            if let Some(t) = sim.t_end {
                let _ = writeln!(s, "t_end = {}", toml_float(t));
            }
            if let Some(seed) = sim.seed {
                let _ = writeln!(s, "seed = {seed}");
            }
        }
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Parsing (TOML values -> matrices), with errors naming file and key.

/// A weight as written: a multiple of the identity, a diagonal, or a full matrix.
enum WeightSpec {
    Scalar(f64),
    Diagonal(Vec<f64>),
    Full(Mat),
}

struct Parser<'a> {
    file: &'a str,
}

impl Parser<'_> {
    fn wrong_type(&self, key: &str, expected: &str, found: &Value) -> ModelError {
        ModelError::WrongType {
            file: self.file.to_string(),
            key: key.to_string(),
            expected: expected.to_string(),
            found: describe(found),
        }
    }

    /// Reject keys of `t` (the table `prefix`) that [`TABLE_KEYS`] does not list.
    fn check_keys(&self, t: &Table, prefix: &str) -> Result<(), ModelError> {
        let allowed: &[&str] = TABLE_KEYS
            .iter()
            .find(|(name, _)| *name == prefix)
            .map_or(&[], |(_, keys)| keys);
        for k in t.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(ModelError::UnknownKey {
                    file: self.file.to_string(),
                    // Quoted TOML keys may hold newlines or control characters: escape them,
                    // so that the message stays one line.
                    key: join(prefix, &k.escape_debug().to_string()),
                    allowed: allowed.join(", "),
                    hint: unknown_key_hint(prefix, k, allowed),
                });
            }
        }
        Ok(())
    }

    fn required<'t>(
        &self,
        t: &'t Table,
        prefix: &str,
        key: &str,
        hint: &str,
    ) -> Result<&'t Value, ModelError> {
        t.get(key).ok_or_else(|| ModelError::MissingKey {
            file: self.file.to_string(),
            key: join(prefix, key),
            hint: hint.to_string(),
        })
    }

    fn required_table<'t>(&self, t: &'t Table, key: &str) -> Result<&'t Table, ModelError> {
        let hint = format!(" (add a [{key}] table)");
        match self.required(t, "", key, &hint)? {
            Value::Table(inner) => Ok(inner),
            other => Err(self.wrong_type(key, "a table", other)),
        }
    }

    fn optional_table<'t>(&self, t: &'t Table, key: &str) -> Result<Option<&'t Table>, ModelError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::Table(inner)) => Ok(Some(inner)),
            Some(other) => Err(self.wrong_type(key, "a table", other)),
        }
    }

    /// A matrix written as a list of rows.
    fn matrix(&self, v: &Value, key: &str) -> Result<Mat, ModelError> {
        const EXPECTED: &str = "a matrix written as a list of rows, e.g. [[1.0, 0.0], [0.0, 1.0]]";
        let Value::Array(rows) = v else {
            return Err(self.wrong_type(key, EXPECTED, v));
        };
        if rows.is_empty() {
            return Err(self.empty(key));
        }
        if rows.iter().all(|x| number(x).is_some()) {
            return Err(ModelError::WrongType {
                file: self.file.to_string(),
                key: key.to_string(),
                expected: "a list of rows (write [[...]] for a single row)".into(),
                found: "a flat list of numbers".into(),
            });
        }
        let mut data: Vec<Vec<f64>> = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            let Value::Array(entries) = row else {
                return Err(ModelError::WrongType {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    expected: format!("row {} to be a list of numbers", i + 1),
                    found: describe(row),
                });
            };
            if i > 0 && entries.len() != data[0].len() {
                return Err(ModelError::Ragged {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    len: entries.len(),
                    expected: data[0].len(),
                });
            }
            let mut r = Vec::with_capacity(entries.len());
            for (j, e) in entries.iter().enumerate() {
                r.push(number(e).ok_or_else(|| ModelError::NonNumeric {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    found: describe(e),
                })?);
            }
            data.push(r);
        }
        if data[0].is_empty() {
            return Err(self.empty(key));
        }
        Ok(Mat::from_fn(data.len(), data[0].len(), |i, j| data[i][j]))
    }

    /// A flat list of numbers (`x0`, `observer_poles`, a diagonal).
    fn list(&self, v: &Value, key: &str) -> Result<Vec<f64>, ModelError> {
        let Value::Array(items) = v else {
            return Err(self.wrong_type(key, "a list of numbers", v));
        };
        if items.is_empty() {
            return Err(self.empty(key));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, x)| {
                number(x).ok_or_else(|| ModelError::NonNumeric {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: 1,
                    col: i + 1,
                    found: describe(x),
                })
            })
            .collect()
    }

    fn empty(&self, key: &str) -> ModelError {
        ModelError::Empty {
            file: self.file.to_string(),
            key: key.to_string(),
        }
    }

    /// `states = [i, j, ...]` (1-based) -> the selector matrix with rows `e_i'`.
    fn states(&self, v: &Value, n: usize) -> Result<Mat, ModelError> {
        let key = "adversary.states";
        let Value::Array(items) = v else {
            return Err(self.wrong_type(key, "a list of 1-based state indices", v));
        };
        if items.is_empty() {
            return Err(self.empty(key));
        }
        let mut idx: Vec<usize> = Vec::with_capacity(items.len());
        for x in items {
            let Value::Integer(i) = x else {
                return Err(self.wrong_type(key, "integer state indices (1-based)", x));
            };
            if *i < 1 || *i as u64 > n as u64 {
                return Err(ModelError::StateIndex {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    index: *i,
                    n,
                });
            }
            let i = *i as usize;
            if idx.contains(&i) {
                return Err(ModelError::InvalidValue {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    message: format!("state {i} is listed twice"),
                });
            }
            idx.push(i);
        }
        Ok(Mat::from_fn(idx.len(), n, |r, j| {
            if idx[r] == j + 1 { 1.0 } else { 0.0 }
        }))
    }

    fn weight_spec(&self, v: &Value, key: &str) -> Result<WeightSpec, ModelError> {
        if let Some(x) = number(v) {
            return Ok(WeightSpec::Scalar(x));
        }
        match v {
            Value::Array(items) if items.is_empty() => Err(self.empty(key)),
            Value::Array(items) if items.iter().all(|x| number(x).is_some()) => {
                Ok(WeightSpec::Diagonal(self.list(v, key)?))
            }
            Value::Array(items) if items.iter().any(|x| matches!(x, Value::Array(_))) => {
                Ok(WeightSpec::Full(self.matrix(v, key)?))
            }
            Value::Array(_) => {
                // A flat list with a non-number in it: report the entry.
                self.list(v, key).map(WeightSpec::Diagonal)
            }
            other => Err(self.wrong_type(
                key,
                "a number (that multiple of I), a list (a diagonal) or a matrix (a list of rows)",
                other,
            )),
        }
    }

    /// `weights.<name>`, expanded to `dim x dim` (`what` is "n" or "m", `unit` "states"/"inputs").
    fn weight(
        &self,
        t: &Table,
        name: &str,
        dim: usize,
        what: &str,
        unit: &str,
    ) -> Result<Mat, ModelError> {
        let key = format!("weights.{name}");
        let v = self.required(t, "weights", name, "")?;
        Ok(match self.weight_spec(v, &key)? {
            WeightSpec::Scalar(x) => Mat::identity(dim, dim) * x,
            WeightSpec::Diagonal(d) => {
                if d.len() != dim {
                    return Err(ModelError::Dimension {
                        file: self.file.to_string(),
                        key,
                        expected: format!("{dim} diagonal entries"),
                        got: format!("{}", d.len()),
                        reason: format!("one per {}: {what} = {dim}", &unit[..unit.len() - 1]),
                    });
                }
                Mat::from_diagonal(&nalgebra::DVector::from_vec(d))
            }
            WeightSpec::Full(m) => m,
        })
    }

    fn float(&self, t: &Table, prefix: &str, k: &str) -> Result<Option<f64>, ModelError> {
        match t.get(k) {
            None => Ok(None),
            Some(v) => number(v)
                .map(Some)
                .ok_or_else(|| self.wrong_type(&join(prefix, k), "a number", v)),
        }
    }

    fn integer(&self, t: &Table, prefix: &str, k: &str) -> Result<Option<i64>, ModelError> {
        match t.get(k) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(self.wrong_type(&join(prefix, k), "an integer", v)),
        }
    }

    fn design(&self, t: &Table) -> Result<DesignDefaults, ModelError> {
        self.check_keys(t, "design")?;
        let max_iterations = match self.integer(t, "design", "max_iterations")? {
            None => None,
            Some(i) if i >= 1 => Some(usize::try_from(i).unwrap_or(usize::MAX)),
            Some(i) => {
                return Err(ModelError::InvalidValue {
                    file: self.file.to_string(),
                    key: "design.max_iterations".into(),
                    message: format!("must be at least 1, got {i}"),
                });
            }
        };
        Ok(DesignDefaults {
            lambda: self.float(t, "design", "lambda")?,
            epsilon: self.float(t, "design", "epsilon")?,
            delta: self.float(t, "design", "delta")?,
            max_iterations,
        })
    }

    fn simulation(&self, t: &Table) -> Result<SimulationDefaults, ModelError> {
        self.check_keys(t, "simulation")?;
        let seed = match self.integer(t, "simulation", "seed")? {
            None => None,
            Some(i) => Some(u64::try_from(i).map_err(|_| ModelError::InvalidValue {
                file: self.file.to_string(),
                key: "simulation.seed".into(),
                message: format!("must be a non-negative integer, got {i}"),
            })?),
        };
        Ok(SimulationDefaults {
            x0: t
                .get("x0")
                .map(|v| self.list(v, "simulation.x0"))
                .transpose()?,
            observer_poles: t
                .get("observer_poles")
                .map(|v| self.list(v, "simulation.observer_poles"))
                .transpose()?,
            t_end: self.float(t, "simulation", "t_end")?,
            seed,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Numerical validation (shared by files and `Problem::new`).

#[allow(clippy::too_many_arguments)]
fn validate(
    file: &str,
    name: Option<String>,
    a: Mat,
    b: Mat,
    c: Mat,
    q: Mat,
    r: Mat,
    v: Mat,
    design: DesignDefaults,
    simulation: SimulationDefaults,
) -> Result<Problem, ModelError> {
    for (m, key) in [
        (&a, "plant.A"),
        (&b, "plant.B"),
        (&c, "adversary.C"),
        (&q, "weights.Q"),
        (&r, "weights.R"),
        (&v, "weights.V"),
    ] {
        check_entries(file, m, key)?;
    }
    check_a(file, &a)?;
    let n = a.nrows();
    check_b(file, &b, n)?;
    let m = b.ncols();
    if c.ncols() != n {
        return Err(dim(
            file,
            "adversary.C",
            format!("{n} columns"),
            &c,
            format!("one column per state; A is {n} x {n}"),
        ));
    }
    for (mat, key, d, what) in [
        (&q, "weights.Q", n, "n = number of states"),
        (&r, "weights.R", m, "m = number of inputs, the columns of B"),
        (&v, "weights.V", n, "n = number of states"),
    ] {
        if mat.nrows() != d || mat.ncols() != d {
            return Err(dim(file, key, format!("{d} x {d}"), mat, what.to_string()));
        }
    }
    let q = symmetric(file, q, "weights.Q")?;
    let r = symmetric(file, r, "weights.R")?;
    let v = symmetric(file, v, "weights.V")?;
    check_psd(file, &q, "weights.Q")?;
    check_pd(file, &r, "weights.R")?;
    check_pd(file, &v, "weights.V")?;
    check_design(file, &design)?;
    check_simulation(file, &simulation, n)?;
    let controllability = controllability(file, &a, &b)?;
    Ok(Problem {
        name,
        a,
        b,
        c,
        q,
        r,
        v,
        design,
        simulation,
        origin: file.to_string(),
        controllability,
    })
}

/// Non-empty and finite (first non-finite entry reported with its 1-based position).
fn check_entries(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    if m.is_empty() {
        return Err(ModelError::Empty {
            file: file.to_string(),
            key: key.to_string(),
        });
    }
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let x = m[(i, j)];
            if !x.is_finite() {
                return Err(ModelError::NonFinite {
                    file: file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    value: x,
                });
            }
        }
    }
    Ok(())
}

fn check_a(file: &str, a: &Mat) -> Result<(), ModelError> {
    if a.nrows() != a.ncols() {
        return Err(dim(
            file,
            "plant.A",
            "a square n x n matrix".into(),
            a,
            "A is the state matrix".into(),
        ));
    }
    Ok(())
}

fn check_b(file: &str, b: &Mat, n: usize) -> Result<(), ModelError> {
    if b.nrows() != n {
        return Err(dim(
            file,
            "plant.B",
            format!("{n} rows"),
            b,
            format!("one row per state; A is {n} x {n}"),
        ));
    }
    Ok(())
}

fn dim(file: &str, key: &str, expected: String, got: &Mat, reason: String) -> ModelError {
    ModelError::Dimension {
        file: file.to_string(),
        key: key.to_string(),
        expected,
        got: format!("{} x {}", got.nrows(), got.ncols()),
        reason,
    }
}

/// Symmetric to [`SYMMETRY_TOL`] relative to `max|M|`; returns `(M + M') / 2`.
fn symmetric(file: &str, m: Mat, key: &str) -> Result<Mat, ModelError> {
    let scale = m.amax();
    let tol = SYMMETRY_TOL * scale;
    for i in 0..m.nrows() {
        for j in (i + 1)..m.ncols() {
            if (m[(i, j)] - m[(j, i)]).abs() > tol {
                return Err(ModelError::NotSymmetric {
                    file: file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    upper: m[(i, j)],
                    lower: m[(j, i)],
                });
            }
        }
    }
    Ok(linalg::symmetrize(&m))
}

fn check_psd(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    let ev = linalg::sym_eigenvalues(m);
    let min = ev.last().copied().unwrap_or(0.0);
    let max_abs = ev.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    let tol = PSD_TOL * max_abs.max(1.0);
    if min < -tol || !min.is_finite() {
        return Err(ModelError::NotPsd {
            file: file.to_string(),
            key: key.to_string(),
            min_eig: min,
            tol,
        });
    }
    Ok(())
}

fn check_pd(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    let ev = linalg::sym_eigenvalues(m);
    let (max, min) = (
        ev.first().copied().unwrap_or(0.0),
        ev.last().copied().unwrap_or(0.0),
    );
    if min.is_nan() || min <= PD_TOL * max {
        return Err(ModelError::NotPd {
            file: file.to_string(),
            key: key.to_string(),
            min_eig: min,
            max_eig: max,
        });
    }
    Ok(())
}

fn check_design(file: &str, d: &DesignDefaults) -> Result<(), ModelError> {
    for (key, v) in [
        ("design.lambda", d.lambda),
        ("design.epsilon", d.epsilon),
        ("design.delta", d.delta),
    ] {
        positive(file, key, v)?;
    }
    if d.max_iterations == Some(0) {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "design.max_iterations".into(),
            message: "must be at least 1, got 0".into(),
        });
    }
    Ok(())
}

fn positive(file: &str, key: &str, v: Option<f64>) -> Result<(), ModelError> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(ModelError::NotPositive {
            file: file.to_string(),
            key: key.to_string(),
            value: x,
        }),
        _ => Ok(()),
    }
}

fn check_simulation(file: &str, s: &SimulationDefaults, n: usize) -> Result<(), ModelError> {
    for (key, list) in [
        ("simulation.x0", &s.x0),
        ("simulation.observer_poles", &s.observer_poles),
    ] {
        let Some(list) = list else { continue };
        if list.len() != n {
            return Err(ModelError::Dimension {
                file: file.to_string(),
                key: key.to_string(),
                expected: format!("{n} entries"),
                got: format!("{}", list.len()),
                reason: format!("one per state; A is {n} x {n}"),
            });
        }
        if let Some((j, &x)) = list.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ModelError::NonFinite {
                file: file.to_string(),
                key: key.to_string(),
                row: 1,
                col: j + 1,
                value: x,
            });
        }
    }
    if let Some(poles) = &s.observer_poles
        && let Some((j, &x)) = poles.iter().enumerate().find(|(_, x)| **x >= 0.0)
    {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "simulation.observer_poles".into(),
            message: format!(
                "pole {} = {x:?} is not in the open left half-plane (observer poles must be < 0)",
                j + 1
            ),
        });
    }
    positive(file, "simulation.t_end", s.t_end)
}

/// PBH test: reject unstable uncontrollable modes, record stable ones (Assumption 1).
fn controllability(file: &str, a: &Mat, b: &Mat) -> Result<Controllability, ModelError> {
    let numerical = |e: linalg::LinalgError| ModelError::Numerical {
        file: file.to_string(),
        key: "plant".into(),
        message: format!("PBH controllability test: {e}"),
    };
    let modes = pbh::uncontrollable_modes(a, b, pbh::DEFAULT_PBH_TOL).map_err(numerical)?;
    if modes.is_empty() {
        return Ok(Controllability::Controllable);
    }
    let unstable = pbh::unstable_of(a, modes.clone());
    // Sorted by real part, descending: the first is the most unstable.
    if let Some(&eigenvalue) = unstable.first() {
        return Err(ModelError::NotStabilizable {
            file: file.to_string(),
            eigenvalue,
        });
    }
    Ok(Controllability::StabilizableOnly {
        uncontrollable_eigenvalues: modes,
    })
}

// ---------------------------------------------------------------------------------------------
// Small helpers.

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    }
}

fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {:?}", s),
        Value::Integer(i) => format!("the integer {i}"),
        Value::Float(f) => format!("the number {f:?}"),
        Value::Boolean(b) => format!("the boolean {b}"),
        Value::Datetime(d) => format!("the date-time {d}"),
        Value::Array(a) if a.is_empty() => "an empty list".into(),
        Value::Array(_) => "a list".into(),
        Value::Table(_) => "a table".into(),
    }
}

/// The keys of every table of the format (`""` is the top level).
const TABLE_KEYS: [(&str, &[&str]); 6] = [
    (
        "",
        &[
            "name",
            "plant",
            "adversary",
            "weights",
            "design",
            "simulation",
        ],
    ),
    ("plant", &["A", "B"]),
    ("adversary", &["C", "states"]),
    ("weights", &["Q", "R", "V"]),
    ("design", &["lambda", "epsilon", "delta", "max_iterations"]),
    ("simulation", &["x0", "observer_poles", "t_end", "seed"]),
];

/// Advice for an unknown key: a case slip, or the table where the key belongs.
fn unknown_key_hint(prefix: &str, key: &str, allowed: &[&str]) -> String {
    if let Some(k) = allowed.iter().find(|a| a.eq_ignore_ascii_case(key)) {
        return format!("; did you mean `{k}`? (keys are case-sensitive)");
    }
    for (table, keys) in TABLE_KEYS {
        if table != prefix && keys.contains(&key) {
            return if table.is_empty() {
                format!("; `{key}` belongs at the top level, before any [table]")
            } else {
                format!("; `{key}` belongs in the [{table}] table")
            };
        }
    }
    String::new()
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// 1-based line and column (in characters) of byte offset `pos` in `text`.
fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..pos].chars().count() + 1)
}

fn location(file: &str, line: usize, column: usize) -> String {
    if line == 0 {
        file.to_string()
    } else {
        format!("{file}:{line}:{column}")
    }
}

fn one_line(msg: &str) -> String {
    msg.split('\n')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// A number with about 6 significant digits (for computed quantities in messages).
fn fmt_g(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((mant, exp)) if mant.contains('.') => {
                format!("{}e{exp}", mant.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// `re`, or `re + im i` / `re - im i`.
fn fmt_complex((re, im): (f64, f64)) -> String {
    if im == 0.0 {
        fmt_g(re)
    } else {
        let sign = if im < 0.0 { '-' } else { '+' };
        format!("{} {sign} {}i", fmt_g(re), fmt_g(im.abs()))
    }
}

/// A finite float in TOML syntax, exactly (Rust's shortest round-trip form: `1.0`, `1e-5`).
fn toml_float(x: f64) -> String {
    format!("{x:?}")
}

fn toml_list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|&x| toml_float(x)).collect();
    format!("[{}]", items.join(", "))
}

fn write_matrix(s: &mut String, key: &str, m: &Mat) {
    let _ = writeln!(s, "{key} = [");
    for i in 0..m.nrows() {
        let row: Vec<f64> = (0..m.ncols()).map(|j| m[(i, j)]).collect();
        let _ = writeln!(s, "  {},", toml_list(&row));
    }
    s.push_str("]\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_characters() {
        let t = "ab\ncdé f\n";
        assert_eq!(line_column(t, 0), (1, 1));
        assert_eq!(line_column(t, 3), (2, 1));
        // 'é' is two bytes: byte 7 is the space after it, the 4th character of line 2.
        assert_eq!(line_column(t, 7), (2, 4));
        assert_eq!(line_column(t, 999), (3, 1));
    }

    #[test]
    fn number_formatting() {
        assert_eq!(fmt_g(0.5), "0.5");
        assert_eq!(fmt_g(-0.5), "-0.5");
        assert_eq!(fmt_g(1.0), "1");
        assert_eq!(fmt_g(123456.7), "123457");
        assert_eq!(fmt_g(1e-12), "1e-12");
        assert_eq!(fmt_g(-2.5e7), "-2.5e7");
        assert_eq!(fmt_complex((0.0, -1.0)), "0 - 1i");
        assert_eq!(toml_float(1e-5), "1e-5");
        assert_eq!(toml_float(2.0), "2.0");
    }
}
