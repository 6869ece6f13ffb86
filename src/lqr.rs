//! The nominal LQR design (eq. (6), `eq:realARE`): `P*` from the ARE, `K* = -R^-1 B' P*`, `J* = tr(P* V)`.
//!
//! [`lqr_for`] dispatches on the problem: the CARE in continuous time (with the cross weight
//! `N` by [`linalg::care_cross`] when the problem has one), the DARE in discrete time
//! ([`dlqr`], `docs/discrete-time.md`).

use crate::Mat;
use crate::linalg::{self, LinalgError};
use crate::model::TimeDomain;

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
    /// Largest real part of the eigenvalues of `A + B K*` (negative in continuous time).
    pub max_real_closed_loop: f64,
    /// The time domain of the design ([`lqr`]: continuous).
    pub time_domain: TimeDomain,
    /// Spectral radius of `A + B K*` (discrete time: below 1; `None` in continuous time).
    pub spectral_radius: Option<f64>,
}

/// Solve the nominal LQR problem for `(A, B, Q, R)` and the initial covariance `V`.
pub fn lqr(a: &Mat, b: &Mat, q: &Mat, r: &Mat, v: &Mat) -> Result<Lqr, LinalgError> {
    continuous(linalg::care(a, b, q, r)?, a, v)
}

/// The continuous-time [`Lqr`] of a CARE solution: `K* = -gain`, `J* = tr(P* V)`.
fn continuous(sol: linalg::Care, a: &Mat, v: &Mat) -> Result<Lqr, LinalgError> {
    let cost = optimal_cost(&sol.x, a, v)?;
    Ok(Lqr {
        k: -&sol.gain,
        p: sol.x,
        cost,
        riccati_residual: sol.residual,
        max_real_closed_loop: sol.max_real_closed_loop,
        time_domain: TimeDomain::Continuous,
        spectral_radius: None,
    })
}

/// `J* = tr(P* V)` after checking `V` (n x n, finite) and the result (finite).
fn optimal_cost(p: &Mat, a: &Mat, v: &Mat) -> Result<f64, LinalgError> {
    linalg::check_square(v, a.nrows(), "V")?;
    linalg::check_finite(v, "V")?;
    let cost = (p * v).trace();
    if !cost.is_finite() {
        return Err(LinalgError::NonFinite {
            what: "J* = tr(P* V)",
        });
    }
    Ok(cost)
}

/// The nominal design of a validated problem, in its time domain and with its cross weight:
/// [`lqr`] (or the CARE with cross term, `K* = -R^-1 (B'P* + N')`) in continuous time,
/// [`dlqr`] in discrete time.
pub fn lqr_for(problem: &crate::model::Problem) -> Result<Lqr, LinalgError> {
    let (a, b, q, r, v) = (&problem.a, &problem.b, &problem.q, &problem.r, &problem.v);
    match problem.time_domain {
        TimeDomain::Continuous => match &problem.cross {
            None => lqr(a, b, q, r, v),
            Some(nw) => continuous(linalg::care_cross(a, b, q, r, nw)?, a, v),
        },
        TimeDomain::Discrete { .. } => {
            let d = dlqr(a, b, q, r, problem.cross.as_ref(), v)?;
            let m = a + b * &d.k;
            Ok(Lqr {
                max_real_closed_loop: linalg::max_real_eigenvalue(&m),
                k: d.k,
                p: d.p,
                cost: d.cost,
                riccati_residual: d.riccati_residual,
                time_domain: problem.time_domain,
                spectral_radius: Some(d.spectral_radius),
            })
        }
    }
}

/// The optimal discrete-time LQ design for `x_{k+1} = A x_k + B u_k` and the stage cost
/// `x'Qx + 2x'Su + u'Ru`, with its evidence (`docs/discrete-time.md`).
#[derive(Debug, Clone)]
pub struct Dlqr {
    /// Optimal gain in the paper's convention `u = K x`:
    /// `K* = -(R + B'P*B)^-1 (B'P*A + S')`.
    pub k: Mat,
    /// Stabilizing DARE solution `P*`.
    pub p: Mat,
    /// Optimal cost `J* = tr(P* V) = E sum_k (x_k'Qx_k + 2x_k'Su_k + u_k'Ru_k)` for
    /// `x_0 ~ (0, V)`.
    pub cost: f64,
    /// Scaled DARE residual of `P*` ([`linalg::dare`] module docs).
    pub riccati_residual: f64,
    /// First-order estimate of the relative error of `P*` ([`linalg::Dare::error_estimate`]).
    pub error_estimate: f64,
    /// Spectral radius of `A + B K*` (below 1: Schur stable).
    pub spectral_radius: f64,
}

/// Solve the discrete-time LQR problem for `(A, B, Q, R)`, the optional cross term `S` (n x m)
/// and the initial covariance `V`: the DARE
/// `A'PA - P - (A'PB + S)(R + B'PB)^-1 (B'PA + S') + Q = 0` ([`linalg::dare`]).
///
/// `R` itself may be singular, but `R + B'P*B` must be positive definite (otherwise `K*` is a
/// stationary point of the cost, not its minimiser): a [`LinalgError::NotPositive`] names it.
pub fn dlqr(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: Option<&Mat>,
    v: &Mat,
) -> Result<Dlqr, LinalgError> {
    let sol = linalg::dare_with(a, b, q, r, s, &linalg::DareSettings::default())?;
    let cost = optimal_cost(&sol.x, a, v)?;
    let rx = linalg::symmetrize(&(r + b.transpose() * &sol.x * b));
    let ev = linalg::sym_eigenvalues(&rx);
    if let (Some(&max), Some(&min)) = (ev.first(), ev.last())
        && !(min > 1e-14 * max.abs())
    {
        return Err(LinalgError::NotPositive {
            what: "R + B'P*B",
            kind: "",
            min_eig: min,
        });
    }
    Ok(Dlqr {
        k: -&sol.gain,
        p: sol.x,
        cost,
        riccati_residual: sol.residual,
        error_estimate: sol.error_estimate,
        spectral_radius: sol.spectral_radius,
    })
}
