//! Proposition 3 (`prop:robustness`): a gain certified against every subset of the adversary's
//! sensors (a superset `C` of rows): each subset observes no more than the whole set, in both
//! metrics.

use super::{BoundsError, lq_excess};
use crate::Mat;
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::verdict::{Reason, Verdict};
use serde::Serialize;

/// The metrics of one gain seen through one set of sensors (rows of the superset `C`).
#[derive(Debug, Clone, Serialize)]
pub struct SensorSetMetrics {
    /// The rows of the superset `C` (1-based, as on the command line).
    pub rows: Vec<usize>,
    /// `J_o1 = tr(W V)`.
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W^-1 V^-1) = -J_o2`; `None` (infinite) when `W` is singular.
    #[serde(rename = "trace_Winv_Vinv")]
    pub trace_winv_vinv: Option<f64>,
    /// `tr(W_eps^-1 V^-1)`, Problem 2's objective for these sensors.
    #[serde(rename = "trace_Weps_inv_Vinv")]
    pub trace_weps_inv_vinv: Option<f64>,
    /// Largest relative residual of the Gramian solves.
    pub lyapunov_residual: f64,
}

/// One subset checked against the superset (Proposition 3).
#[derive(Debug, Clone, Serialize)]
pub struct SubsetCheck {
    /// The subset's metrics.
    #[serde(flatten)]
    pub metrics: SensorSetMetrics,
    /// `tr(W_hat V) <= tr(W V)` (`J_o1(K; C_hat) <= J_o1(K; C)`), within the tolerance.
    pub trace_holds: bool,
    /// `tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1)` (`J_o2(K; C_hat) <= J_o2(K; C)`), within the tolerance.
    pub trace_inverse_holds: bool,
    /// `tr(W_eps_hat^-1 V^-1) >= tr(W_eps^-1 V^-1)` (the same for Problem 2's regularised Gramian).
    pub trace_eps_inverse_holds: bool,
}

/// Proposition 3 as a certificate for a designed `K`: for every listed subset `C_hat` of the
/// adversary's possible sensors `C`, `tr(W_hat V) <= tr(W V)` and `tr(W_hat^-1 V^-1) >=
/// tr(W^-1 V^-1)`: the adversary observes no more through any subset than through `C`.
#[derive(Debug, Clone, Serialize)]
pub struct Certificate {
    /// `epsilon` used for `W_eps`.
    pub epsilon: f64,
    /// Relative tolerance of the comparisons.
    pub tolerance: f64,
    /// `tr((P - P*) V)` of the gain.
    pub lq_excess: f64,
    /// Largest real part of the eigenvalues of `A + BK` (negative in continuous time).
    pub max_real_closed_loop_eigenvalue: f64,
    /// Discrete time: the spectral radius of `A + BK` (below 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spectral_radius: Option<f64>,
    /// The superset's metrics.
    pub superset: SensorSetMetrics,
    /// Every subset, checked.
    pub subsets: Vec<SubsetCheck>,
    /// `true` when every inequality holds for every subset.
    pub holds: bool,
}

impl Certificate {
    /// Certified when every inequality holds on trustworthy numbers: the nominal Riccati residual
    /// and every Gramian's Lyapunov residual within [`RESIDUAL_LIMIT`](crate::verdict::RESIDUAL_LIMIT).
    pub fn verdict(&self, nominal: &Lqr) -> Verdict {
        let mut reasons = Vec::new();
        if !self.holds {
            reasons.push(Reason::Check {
                what: "a Proposition 3 inequality fails for a sensor subset".into(),
            });
        }
        reasons.extend(Reason::riccati_residual(nominal.riccati_residual));
        let worst = std::iter::once(&self.superset)
            .chain(self.subsets.iter().map(|s| &s.metrics))
            .map(|m| m.lyapunov_residual)
            .fold(0.0, |a: f64, r| if r.is_nan() { r } else { a.max(r) });
        reasons.extend(Reason::lyapunov_residual(worst));
        Verdict::from_reasons(reasons)
    }
}

/// All nonempty subsets of `0..p` with at most `max_size` elements (0-based, in lexicographic
/// order by size then rows), excluding the full set. `None` when there would be more than `limit`.
pub fn nonempty_subsets(p: usize, max_size: usize, limit: usize) -> Option<Vec<Vec<usize>>> {
    fn push_combinations(
        p: usize,
        size: usize,
        cur: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
        limit: usize,
    ) -> bool {
        if cur.len() == size {
            out.push(cur.clone());
            return out.len() <= limit;
        }
        let first = cur.last().map_or(0, |&l| l + 1);
        // Leave room for the remaining elements.
        let last = p - (size - cur.len());
        for i in first..=last {
            cur.push(i);
            let ok = push_combinations(p, size, cur, out, limit);
            cur.pop();
            if !ok {
                return false;
            }
        }
        true
    }
    let max_size = max_size.min(p.saturating_sub(1));
    let mut out = Vec::new();
    for size in 1..=max_size {
        if !push_combinations(p, size, &mut Vec::with_capacity(size), &mut out, limit) {
            return None;
        }
    }
    Some(out)
}

fn sensor_metrics(
    m: &Mat,
    c: &Mat,
    v: &Mat,
    epsilon: f64,
    rows: Vec<usize>,
    discrete: bool,
) -> Result<SensorSetMetrics, BoundsError> {
    let ((wx, wr), (wex, wer)) = if discrete {
        let w = metrics::discrete_gramian(m, c)?;
        let we = metrics::discrete_regularized_gramian(m, c, epsilon)?;
        ((w.x, w.residual), (we.x, we.residual))
    } else {
        let w = metrics::gramian(m, c)?;
        let we = metrics::regularized_gramian(m, c, epsilon)?;
        ((w.x, w.residual), (we.x, we.residual))
    };
    let wx = linalg::symmetrize(&wx);
    let wex = linalg::symmetrize(&wex);
    Ok(SensorSetMetrics {
        rows,
        trace_wv: (&wx * v).trace(),
        trace_winv_vinv: metrics::trace_inverse(&wx, v),
        trace_weps_inv_vinv: metrics::trace_inverse(&wex, v),
        lyapunov_residual: wr.max(wer),
    })
}

/// `hat >= sup` for possibly infinite (`None`) trace-inverse values, within relative `tol`.
fn inverse_holds(hat: Option<f64>, sup: Option<f64>, tol: f64) -> bool {
    match (hat, sup) {
        (None, _) => true,
        (Some(_), None) => false,
        (Some(h), Some(s)) => h >= s * (1.0 - tol),
    }
}

/// Proposition 3: evaluate `K` through the superset `C` of `problem` and through each subset of
/// its rows (`subsets`: 0-based row lists), and check `J_oj(K; C_hat) <= J_oj(K; C)`, i.e.
/// `tr(W_hat V) <= tr(W V)` and `tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1)` (also for `W_eps`), to the
/// relative tolerance `tolerance`.
pub fn certify(
    problem: &Problem,
    nominal: &Lqr,
    k: &Mat,
    subsets: &[Vec<usize>],
    epsilon: f64,
    tolerance: f64,
) -> Result<Certificate, BoundsError> {
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(BoundsError::BadParameter {
            name: "epsilon",
            value: epsilon,
        });
    }
    // Proposition 3 carries over to discrete time unchanged (docs/discrete-time.md (c)): the
    // Stein solution map of a Schur-stable M is positive, as the Lyapunov one of a Hurwitz M.
    let discrete = problem.is_discrete();
    let (m, max_real, spectral_radius) = if discrete {
        let (m, rho) = metrics::schur_stabilizing_closed_loop(&problem.a, &problem.b, k)?;
        let max_real = linalg::max_real_eigenvalue(&m);
        (m, max_real, Some(rho))
    } else {
        let (m, max_real) = metrics::stabilizing_closed_loop(&problem.a, &problem.b, k)?;
        (m, max_real, None)
    };
    let lq_excess = lq_excess(problem, nominal, k)?;
    let v = &problem.v;
    let all: Vec<usize> = (1..=problem.p()).collect();
    let superset = sensor_metrics(&m, &problem.c, v, epsilon, all, discrete)?;
    let mut checks = Vec::with_capacity(subsets.len());
    for rows in subsets {
        let sub = problem.with_sensors(rows)?;
        let sm = sensor_metrics(
            &m,
            &sub.c,
            v,
            epsilon,
            rows.iter().map(|r| r + 1).collect(),
            discrete,
        )?;
        let scale = superset.trace_wv.abs().max(f64::MIN_POSITIVE);
        let trace_holds = sm.trace_wv <= superset.trace_wv + tolerance * scale;
        let trace_inverse_holds =
            inverse_holds(sm.trace_winv_vinv, superset.trace_winv_vinv, tolerance);
        let trace_eps_inverse_holds = inverse_holds(
            sm.trace_weps_inv_vinv,
            superset.trace_weps_inv_vinv,
            tolerance,
        );
        checks.push(SubsetCheck {
            metrics: sm,
            trace_holds,
            trace_inverse_holds,
            trace_eps_inverse_holds,
        });
    }
    let holds = checks
        .iter()
        .all(|c| c.trace_holds && c.trace_inverse_holds && c.trace_eps_inverse_holds);
    Ok(Certificate {
        epsilon,
        tolerance,
        lq_excess,
        max_real_closed_loop_eigenvalue: max_real,
        spectral_radius,
        superset,
        subsets: checks,
        holds,
    })
}
