//! Pole placement for state feedback and for the adversary's Luenberger observer (Section V-B).
//!
//! **Sign convention.** [`place`] returns `F` such that the eigenvalues of `A - B F` are the
//! requested poles, i.e. the feedback is `u = -F x` (MATLAB's and SciPy's convention). This is
//! the opposite of the paper's `u = K x`: the paper's gain is `K = -F`. [`place_observer`]
//! returns `L` such that the eigenvalues of `A - L C` are the requested poles.
//!
//! **Method.** The robust eigenvector method of Kautsky, Nichols & Van Dooren (1985, "method
//! 0") for real poles, with the Tits–Yang (1996, Section 6.2) update for complex-conjugate pairs,
//! the same combination SciPy's `place_poles` uses:
//! 1. `B = U_r S_r V_r'` (SVD; `r = rank B`), `U_1` the orthogonal complement of `U_r`;
//! 2. for each pole `l`, the admissible closed-loop eigenvectors are
//!    `S_l = null(U_1' (A - l I))` (dimension `r` when `(A, B)` is controllable);
//! 3. one eigenvector `x_j` is chosen in each `S_l` so that `X = [x_1 .. x_n]` is as well
//!    conditioned as possible: sweeps replace `x_j` by the projection onto `S_j` of the
//!    direction orthogonal to all other columns (for a pair `x, conj(x)`: the vector of `S_l`
//!    that best aligns with the 2-dimensional orthogonal complement while staying away from its
//!    own conjugate), until `|det X|` (unit columns) stops growing;
//! 4. `M = X L X^-1` (`L` the real block-diagonal pole matrix) and `F = B^+ (A - M)`.
//!
//! A real pole may be repeated up to `rank B` times (for observers: `rank C`); the closed loop
//! is then diagonalisable. Beyond `rank B` the closed loop must have a Jordan block; this is
//! refused for `rank B >= 2` (the gain is not unique and no choice is robust), but accepted for
//! `rank B = 1`, where the gain is unique anyway: the eigenvector of a pole of multiplicity `k`
//! is extended by a Jordan chain `(A - B F - l I) x_{i+1} = e_i x_i`, each link the minimum-norm
//! solution scaled to unit length. Poles are grouped as equal when they agree to a relative
//! `1e-10` ([`PlaceSettings::group_tolerance`]).
//!
//! The achieved poles are recomputed from `eig(A - B F)` and matched to the requested ones; the
//! largest relative mismatch is returned as evidence ([`Placement::max_pole_error`]).
//!
//! [`ackermann`] is the closed-form single-input formula, kept as an independent cross-check.
//!
//! Files: `robust.rs` (the eigenvector method and the gain), `poles.rs` (grouping the requested
//! poles, matching the achieved ones), `ackermann.rs`; the achieved poles are computed by
//! [`crate::linalg::closed_loop_eigenvalues`].

mod ackermann;
mod poles;
mod robust;

pub use ackermann::ackermann;

use crate::Mat;
use crate::linalg::{LinalgError, check_finite, check_square};
use robust::place_impl;

/// Errors of pole placement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaceError {
    /// An operand is misshapen or holds NaN or infinity ([`LinalgError::Dimension`],
    /// [`LinalgError::NonFinite`], the checks every layer shares).
    #[error(transparent)]
    Input(#[from] LinalgError),
    /// The number of requested poles differs from the state dimension.
    #[error("wrong number of poles: expected {expected} (the state dimension), got {got}")]
    PoleCount {
        /// The state dimension `n`.
        expected: usize,
        /// Poles given.
        got: usize,
    },
    /// A complex pole without its conjugate.
    #[error("complex pole {re} {im:+}i has no conjugate partner; complex poles must come in pairs")]
    UnpairedComplexPole {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// A pole is repeated more often than the rank of `B` (or `C`) allows.
    #[error(
        "pole {re} {im:+}i is repeated {multiplicity} times, more than rank({matrix}) = {rank}"
    )]
    MultiplicityExceedsRank {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
        /// Requested multiplicity.
        multiplicity: usize,
        /// `rank B` (or `rank C`).
        rank: usize,
        /// `"B"` or `"C"`.
        matrix: &'static str,
    },
    /// `(A, B)` is not controllable: some modes cannot be moved.
    #[error("(A, B) is not controllable: uncontrollable mode(s) {modes:?}")]
    Uncontrollable {
        /// The uncontrollable eigenvalues `(re, im)` (PBH test), each reported once.
        modes: Vec<(f64, f64)>,
    },
    /// `(A, C)` is not observable: some modes cannot be moved.
    #[error("(A, C) is not observable: unobservable mode(s) {modes:?}")]
    Unobservable {
        /// The unobservable eigenvalues `(re, im)` (dual PBH test), each reported once.
        modes: Vec<(f64, f64)>,
    },
    /// The closed-loop eigenvector matrix is singular to working precision.
    #[error("the closed-loop eigenvector matrix is singular; the poles cannot be placed reliably")]
    SingularEigenvectors,
    /// An eigenvalue or singular-value iteration did not converge.
    #[error("{what} did not converge")]
    NotConverged {
        /// Which computation.
        what: &'static str,
    },
}

/// Settings of [`place_with`] / [`place_observer_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceSettings {
    /// Maximum number of eigenvector sweeps.
    pub max_iterations: usize,
    /// Stop when `|det X|` changes by less than this, relatively, over one sweep.
    pub rtol: f64,
    /// Relative tolerance for `rank B` and for the controllability test.
    pub rank_tolerance: f64,
    /// Poles closer than this (relative to `max(1, |pole|)`) are one repeated pole, and a
    /// complex pole and its conjugate must agree to this.
    pub group_tolerance: f64,
}

impl Default for PlaceSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            rtol: 1e-6,
            rank_tolerance: 1e-10,
            group_tolerance: 1e-10,
        }
    }
}

/// A placed gain with its evidence.
#[derive(Debug, Clone)]
pub struct Placement {
    /// `F` (m x n) with `eig(A - B F)` = poles (`u = -F x`), or for observers `L` (n x p) with
    /// `eig(A - L C)` = poles.
    pub gain: Mat,
    /// Eigenvalues of `A - B F` (or `A - L C`), recomputed, sorted by real then imaginary part.
    pub achieved_poles: Vec<(f64, f64)>,
    /// Largest `|requested - achieved| / |requested|` over the best one-to-one matching
    /// (absolute for a requested pole at 0).
    pub max_pole_error: f64,
    /// Eigenvector sweeps performed (0 when there is no freedom, e.g. single input).
    pub iterations: usize,
    /// 2-norm condition number of the eigenvector matrix `X` with unit columns (a measure of
    /// the robustness of the placed closed loop; 1 is ideal).
    pub eigenvector_condition: f64,
}

/// Which pair the placement is for; only changes error messages.
#[derive(Clone, Copy)]
enum Role {
    Feedback,
    Observer,
}

impl Role {
    fn input(self) -> &'static str {
        match self {
            Role::Feedback => "B",
            Role::Observer => "C",
        }
    }
}

/// State-feedback gain `F` with `eig(A - B F)` = `poles` (`u = -F x`; the paper's `K = -F`).
///
/// `poles` are `(re, im)`; complex poles must come in conjugate pairs. See the module docs for
/// the method and the multiplicity rules.
pub fn place(a: &Mat, b: &Mat, poles: &[(f64, f64)]) -> Result<Placement, PlaceError> {
    place_with(a, b, poles, &PlaceSettings::default())
}

/// [`place`] with explicit settings.
pub fn place_with(
    a: &Mat,
    b: &Mat,
    poles: &[(f64, f64)],
    settings: &PlaceSettings,
) -> Result<Placement, PlaceError> {
    check_shapes(a, b.nrows(), Role::Feedback)?;
    place_impl(a, b, poles, settings, Role::Feedback)
}

/// Observer gain `L` with `eig(A - L C)` = `poles` (Luenberger observer
/// `dx_hat/dt = A x_hat + L (y - C x_hat)`), by duality: `L = F'` with `F` placed on `(A', C')`.
pub fn place_observer(a: &Mat, c: &Mat, poles: &[(f64, f64)]) -> Result<Placement, PlaceError> {
    place_observer_with(a, c, poles, &PlaceSettings::default())
}

/// [`place_observer`] with explicit settings.
pub fn place_observer_with(
    a: &Mat,
    c: &Mat,
    poles: &[(f64, f64)],
    settings: &PlaceSettings,
) -> Result<Placement, PlaceError> {
    check_shapes(a, c.ncols(), Role::Observer)?;
    let mut p = place_impl(
        &a.transpose(),
        &c.transpose(),
        poles,
        settings,
        Role::Observer,
    )?;
    p.gain = p.gain.transpose();
    Ok(p)
}

/// `A` square, and `B` with `n` rows (`len = B.nrows()`) or `C` with `n` columns
/// (`len = C.ncols()`).
fn check_shapes(a: &Mat, len: usize, role: Role) -> Result<(), PlaceError> {
    let n = a.nrows();
    check_square(a, n, "A")?;
    if len != n {
        let unit = match role {
            Role::Feedback => "rows",
            Role::Observer => "columns",
        };
        return Err(LinalgError::Dimension {
            what: role.input(),
            expected: format!("{n} {unit}"),
            got: format!("{len} {unit}"),
        }
        .into());
    }
    Ok(())
}

fn check_inputs(a: &Mat, b: &Mat, poles: &[(f64, f64)], role: Role) -> Result<(), PlaceError> {
    let n = a.nrows();
    check_finite(a, "A")?;
    check_finite(b, role.input())?;
    if poles.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
        return Err(LinalgError::NonFinite { what: "poles" }.into());
    }
    if poles.len() != n {
        return Err(PlaceError::PoleCount {
            expected: n,
            got: poles.len(),
        });
    }
    Ok(())
}
