//! Dense linear algebra for the paper's matrix equations.
//!
//! `nalgebra` is the core matrix type ([`crate::Mat`]); it has a real Schur decomposition and
//! symmetric eigendecomposition, which `faer` 0.24 keeps private or lacks (its matrix exponential
//! panics when its Padé solve fails, so [`expm`] is written here).
//! `faer` (zero-copy views, [`dense::as_faer`]) is the kernel for the large dense work: blocked
//! parallel products and LU/Bunch–Kaufman inverses ([`dense::inverse`], [`dense::matmul`]), singular
//! values of large matrices, and the Newton iterations of the sign-function solvers.
//! What no crate provides is written here: the Bartels–Stewart and sign-function Lyapunov solvers
//! ([`lyapunov`]), the CARE solver ([`riccati`]) and its cross-term wrapper ([`care_cross`]), the
//! discrete-time Stein ([`stein`]) and DARE ([`dare`]) solvers, the PBH tests ([`pbh`]) and PSD
//! helpers ([`psd`]).

pub mod care_cross;
pub mod dare;
pub mod dense;
pub mod eig;
pub mod expm;
pub mod lyapunov;
pub mod pbh;
pub mod psd;
pub(crate) mod recsy;
pub mod riccati;
mod riccati_shared;
pub(crate) mod schur;
mod sign_kernels;
pub mod stein;

pub use care_cross::care_cross;
pub use dare::{Dare, DareSettings, dare, dare_cross, dare_with};
pub use dense::{inverse, is_finite, rel_diff, spectral_norm, symmetrize, to_rows, trace_product};
pub use eig::{closed_loop_eigenvalues, max_real_eigenvalue, sym_eigenvalues};
pub use expm::expm;
pub use lyapunov::{Lyapunov, LyapunovSolver, lyap, lyap_adjoint};
pub use psd::{min_sym_eigenvalue, sym_sqrt};
pub use riccati::{Care, CareSettings, care, care_warm, care_with};
pub use riccati_shared::RiccatiRefinement;
pub use stein::{Stein, SteinSolver, stein, stein_adjoint};

/// Errors of the linear-algebra layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    /// Matrix dimensions do not fit together.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which operand.
        what: &'static str,
        /// Expected shape.
        expected: String,
        /// Actual shape.
        got: String,
    },
    /// An input holds NaN or infinity.
    #[error("{what} contains NaN or infinite entries")]
    NonFinite {
        /// Which operand.
        what: &'static str,
    },
    /// The Lyapunov/Sylvester operator is singular (eigenvalues with `l_i + l_j = 0`).
    #[error("Lyapunov equation is singular: A has eigenvalues l_i, l_j with l_i + l_j ~ 0")]
    LyapunovSingular,
    /// The Stein operator `X -> M X M' - X` is singular (eigenvalues with `l_i l_j = 1`).
    #[error("Stein equation is singular: M has eigenvalues l_i, l_j with l_i l_j ~ 1")]
    SteinSingular,
    /// A matrix that must be invertible is (numerically) singular.
    #[error("{what} is singular to working precision")]
    Singular {
        /// Which operand.
        what: &'static str,
    },
    /// The CARE has no stabilizing solution (or none could be computed reliably).
    #[error("no stabilizing Riccati solution: {reason}")]
    NoStabilizingSolution {
        /// Which condition failed.
        reason: String,
    },
    /// An iteration did not converge.
    #[error("{what} did not converge after {iterations} iterations")]
    NotConverged {
        /// Which iteration.
        what: &'static str,
        /// Iterations used.
        iterations: usize,
    },
    /// A matrix required to be Hurwitz is not.
    #[error("closed loop is not Hurwitz: max real part of eigenvalues = {max_real:.3e}")]
    NotHurwitz {
        /// Largest real part of the eigenvalues.
        max_real: f64,
    },
    /// A matrix required to be Schur stable (spectral radius < 1) is not.
    #[error("closed loop is not Schur stable: spectral radius = {spectral_radius:.6e} >= 1")]
    NotSchurStable {
        /// Largest eigenvalue modulus.
        spectral_radius: f64,
    },
    /// A matrix required to be symmetric is not (relative asymmetry above the tolerance).
    #[error("{what} is not symmetric (relative asymmetry ||M - M'||/||M|| = {asymmetry:.3e})")]
    NotSymmetric {
        /// Which operand.
        what: &'static str,
        /// `||M - M'||_F / ||M||_F`.
        asymmetry: f64,
    },
    /// A symmetric matrix required to be positive (semi)definite is not.
    #[error("{what} is not positive {kind}definite (smallest eigenvalue {min_eig:.3e})")]
    NotPositive {
        /// Which operand.
        what: &'static str,
        /// "" or "semi".
        kind: &'static str,
        /// Smallest eigenvalue.
        min_eig: f64,
    },
}

/// A solved linear matrix equation (Lyapunov [`Lyapunov`], Stein [`Stein`]) with its evidence:
/// the solution, its relative residual recomputed from it, and the algorithm (`M`) that
/// produced it.
#[derive(Debug, Clone)]
pub struct SolvedEquation<M> {
    /// The solution `X`.
    pub x: crate::Mat,
    /// The relative residual of the equation actually solved (each alias says its formula).
    pub residual: f64,
    /// The algorithm that produced `x`.
    pub method: M,
}

/// Check that `m` is square with `n` rows, naming it in the error.
pub fn check_square(m: &crate::Mat, n: usize, what: &'static str) -> Result<(), LinalgError> {
    check_shape(m, n, n, what)
}

/// Check that `m` is `rows x cols`, naming it in the error ([`LinalgError::Dimension`]); the
/// shape check of every layer that reports a misshapen operand (linear algebra, pole placement,
/// simulation).
pub fn check_shape(
    m: &crate::Mat,
    rows: usize,
    cols: usize,
    what: &'static str,
) -> Result<(), LinalgError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(LinalgError::Dimension {
            what,
            expected: format!("{rows}x{cols}"),
            got: format!("{}x{}", m.nrows(), m.ncols()),
        });
    }
    Ok(())
}

/// Check that every entry of `m` is finite, naming it in the error.
pub fn check_finite(m: &crate::Mat, what: &'static str) -> Result<(), LinalgError> {
    if is_finite(m) {
        Ok(())
    } else {
        Err(LinalgError::NonFinite { what })
    }
}
