//! The nominal LQR design: `P*` from the ARE (eq. 10), `K* = -R^-1 B' P*` (eq. 9), `J* = tr(P* V)`.

use crate::Mat;
use crate::linalg::{self, LinalgError};

/// The optimal LQ design (the paper's `lambda = 0` point) with its evidence.
#[derive(Debug, Clone)]
pub struct Lqr {
    /// Optimal gain in the paper's convention `u = K x`: `K* = -R^-1 B' P*`.
    pub k: Mat,
    /// Stabilizing ARE solution `P*`.
    pub p: Mat,
    /// Optimal cost `J* = tr(P* V)`.
    pub cost: f64,
    /// Scaled ARE residual of `P*`.
    pub riccati_residual: f64,
    /// Largest real part of the eigenvalues of `A + B K*` (negative).
    pub max_real_closed_loop: f64,
}

/// Solve the nominal LQR problem for `(A, B, Q, R)` and the initial covariance `V`.
pub fn lqr(a: &Mat, b: &Mat, q: &Mat, r: &Mat, v: &Mat) -> Result<Lqr, LinalgError> {
    let sol = linalg::care(a, b, q, r)?;
    linalg::check_square(v, a.nrows(), "V")?;
    linalg::check_finite(v, "V")?;
    let cost = (&sol.x * v).trace();
    if !cost.is_finite() {
        return Err(LinalgError::NonFinite {
            what: "J* = tr(P* V)",
        });
    }
    Ok(Lqr {
        k: -&sol.gain,
        p: sol.x,
        cost,
        riccati_residual: sol.residual,
        max_real_closed_loop: sol.max_real_closed_loop,
    })
}

/// [`lqr`] for a validated problem.
pub fn lqr_for(problem: &crate::model::Problem) -> Result<Lqr, LinalgError> {
    lqr(&problem.a, &problem.b, &problem.q, &problem.r, &problem.v)
}
