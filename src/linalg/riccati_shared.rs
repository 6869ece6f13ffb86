//! What the CARE ([`super::riccati`]) and DARE ([`super::dare`]) solvers share: the acceptance
//! and Newton-refinement settings ([`RiccatiRefinement`]) and the checks of the equation's data.

use super::{LinalgError, check_square};
use crate::Mat;

/// The acceptance and Newton-refinement settings shared by the CARE and DARE solvers
/// ([`super::CareSettings`], [`super::DareSettings`]).
#[derive(Debug, Clone)]
pub struct RiccatiRefinement {
    /// Maximum Newton steps (refinement after the sign function or the doubling; the whole
    /// iteration in [`super::care_warm`]).
    pub max_newton_steps: usize,
    /// Accept the solution only when the scaled residual is below this.
    pub residual_tolerance: f64,
    /// Stop refining once the scaled residual is below this; `None`: the rounding level
    /// `10 n eps` that a backward-stable solver attains (each further Newton step costs a
    /// Lyapunov or Stein solve for digits that rounding does not support).
    pub target_residual: Option<f64>,
    /// Scale the equation to balance it (each module's docs, step 1).
    pub scale: bool,
}

impl Default for RiccatiRefinement {
    fn default() -> Self {
        Self {
            max_newton_steps: 20,
            residual_tolerance: 1e-10,
            target_residual: None,
            scale: true,
        }
    }
}

impl RiccatiRefinement {
    /// The residual at which refinement of an order-`n` solution stops.
    pub(crate) fn target(&self, n: usize) -> f64 {
        self.target_residual
            .unwrap_or(10.0 * n as f64 * f64::EPSILON)
    }

    /// The acceptance test of the best solution's scaled `residual` (NaN fails).
    pub(crate) fn accept(&self, residual: f64) -> Result<(), LinalgError> {
        if residual.is_nan() || residual > self.residual_tolerance {
            return Err(LinalgError::NoStabilizingSolution {
                reason: format!(
                    "the best solution has scaled residual {residual:.1e} > {:.1e} (the \
                     equation is too ill-conditioned for double precision)",
                    self.residual_tolerance
                ),
            });
        }
        Ok(())
    }
}

/// The shapes of a Riccati equation's data (CARE and DARE): `A` square (`n`), `B` with `n` rows
/// (`m` columns), `Q` `n x n`, `R` `m x m`. Returns `(n, m)`.
pub(crate) fn check_dimensions(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
) -> Result<(usize, usize), LinalgError> {
    let n = a.nrows();
    check_square(a, n, "A")?;
    if b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{} rows", b.nrows()),
        });
    }
    let m = b.ncols();
    check_square(q, n, "Q")?;
    check_square(r, m, "R")?;
    Ok((n, m))
}

/// `Q` and `R` symmetric to [`SYMMETRY_TOL`](super::riccati::SYMMETRY_TOL) (CARE and DARE): a non-symmetric one would be
/// silently symmetrised by the solvers, so the equation solved would not be the one given (which
/// has no symmetric solution), yet the residual would look perfect.
pub(crate) fn check_symmetric(q: &Mat, r: &Mat) -> Result<(), LinalgError> {
    for (mat, what) in [(q, "Q"), (r, "R")] {
        let asymmetry = super::psd::asymmetry(mat);
        if asymmetry > super::riccati::SYMMETRY_TOL {
            return Err(LinalgError::NotSymmetric { what, asymmetry });
        }
    }
    Ok(())
}

/// Test helper of the Riccati solvers: `e` is [`LinalgError::NoStabilizingSolution`].
#[cfg(test)]
pub(crate) fn assert_no_stabilizing_solution(e: &LinalgError) {
    assert!(
        matches!(e, LinalgError::NoStabilizingSolution { .. }),
        "{e:?}"
    );
}
