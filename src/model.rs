//! The plant `(A, B)`, the adversary's sensors `C` and the weights `(Q, R, V)`: the paper's
//! Section II set-up, validated once at construction. Problem files (TOML) are parsed here.
//!
//! (skeleton: the problem-file parser and validation are being written)

use crate::Mat;

/// A validated problem: plant, adversary, weights and optional design defaults.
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
}
