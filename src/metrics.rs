//! The paper's quantities for a given gain `K` (eqs. (2)–(5) and Problem 2's `W_eps`):
//! the LQ cost matrix `P`, `J_s(K) = tr(P V)`, the observability Gramian `W`, the regularised
//! Gramian `W_eps`, and the metrics `tr(W V)`, `tr(W^-1 V^-1)`, `tr(W_eps^-1 V^-1)`.
//!
//! [`evaluate`] dispatches on the problem's time domain: Lyapunov equations and a Hurwitz closed
//! loop in continuous time, Stein equations (`P = M'PM + Q_K`, `W = M'WM + C'C`) and a Schur
//! stable closed loop (spectral radius below 1) in discrete time (`docs/discrete-time.md`). The
//! cross weight `N` enters the stage weight `Q_K = Q + NK + K'N' + K'RK` in both.

use crate::Mat;
use crate::linalg::dense::matmul;
use crate::linalg::{self, LinalgError, Lyapunov};
use crate::lqr::Lqr;
use crate::model::{Problem, TimeDomain};
use crate::verdict::{Reason, Verdict};
use serde::Serialize;

/// Errors of the analysis layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// A matrix equation could not be solved.
    #[error(transparent)]
    Linalg(#[from] LinalgError),
    /// The gain does not fit the plant.
    #[error("gain K must be {expected}, got {got}")]
    GainShape {
        /// Expected shape `m x n`.
        expected: String,
        /// Actual shape.
        got: String,
    },
    /// `A + BK` is not Hurwitz: the metrics are not defined.
    #[error(
        "A + BK is not Hurwitz (max real part of eigenvalues {max_real:.3e}): the LQ cost and the \
         Gramian are not defined"
    )]
    NotHurwitz {
        /// Largest real part of the closed-loop eigenvalues.
        max_real: f64,
    },
}

/// The closed-loop matrix `A + B K`.
pub fn closed_loop(a: &Mat, b: &Mat, k: &Mat) -> Mat {
    a + b * k
}

/// `A + BK` after checking that `K` is `m x n` and finite.
fn checked_closed_loop(a: &Mat, b: &Mat, k: &Mat) -> Result<Mat, AnalysisError> {
    if k.nrows() != b.ncols() || k.ncols() != a.nrows() {
        return Err(AnalysisError::GainShape {
            expected: format!("{}x{}", b.ncols(), a.nrows()),
            got: format!("{}x{}", k.nrows(), k.ncols()),
        });
    }
    linalg::check_finite(k, "K")?;
    Ok(closed_loop(a, b, k))
}

/// Check that `K` is `m x n`, finite, and that `A + BK` is Hurwitz; returns `(A + BK, max Re)`.
pub fn stabilizing_closed_loop(a: &Mat, b: &Mat, k: &Mat) -> Result<(Mat, f64), AnalysisError> {
    let m = checked_closed_loop(a, b, k)?;
    let max_real = linalg::max_real_eigenvalue(&m);
    if !(max_real < 0.0) {
        return Err(AnalysisError::NotHurwitz { max_real });
    }
    Ok((m, max_real))
}

/// The right side `Q + K'RK` of the cost equation (3) (`eq:LE`).
pub fn cost_rhs(k: &Mat, q: &Mat, r: &Mat) -> Mat {
    linalg::symmetrize(&(q + k.transpose() * r * k))
}

/// The stage weight `Q_K = Q + NK + K'N' + K'RK` of the cost `x'Qx + 2x'Nu + u'Ru` under
/// `u = Kx` (`N = 0` when `None`): the right side of the cost equation in either time domain.
pub fn stage_weight(k: &Mat, q: &Mat, r: &Mat, n: Option<&Mat>) -> Mat {
    let kt = k.transpose();
    let mut stage = q + matmul(&matmul(&kt, r), k);
    if let Some(n) = n {
        let nk = n * k;
        stage += &nk + nk.transpose();
    }
    linalg::symmetrize(&stage)
}

/// The right side `C'C + eps I` of Problem 2's regularised Gramian equation (`eps = 0`: the
/// Gramian equation (5), `eq:lyapW`).
pub fn gramian_rhs(c: &Mat, epsilon: f64) -> Mat {
    let n = c.ncols();
    c.transpose() * c + Mat::identity(n, n) * epsilon
}

/// `P` of eq. (3) (`eq:LE`): `(A+BK)'P + P(A+BK) + Q + K'RK = 0` (so `J_s(K) = tr(P V)`, eq. (2)).
pub fn cost_matrix(m: &Mat, k: &Mat, q: &Mat, r: &Mat) -> Result<Lyapunov, LinalgError> {
    linalg::lyap_adjoint(m, &cost_rhs(k, q, r))
}

/// Observability Gramian of eq. (5) (`eq:lyapW`): `(A+BK)'W + W(A+BK) + C'C = 0`.
pub fn gramian(m: &Mat, c: &Mat) -> Result<Lyapunov, LinalgError> {
    linalg::lyap_adjoint(m, &gramian_rhs(c, 0.0))
}

/// Regularised Gramian of Problem 2: `(A+BK)'W_eps + W_eps(A+BK) + C'C + eps I = 0`.
pub fn regularized_gramian(m: &Mat, c: &Mat, epsilon: f64) -> Result<Lyapunov, LinalgError> {
    linalg::lyap_adjoint(m, &gramian_rhs(c, epsilon))
}

/// `tr(W^-1 V^-1)`, or `None` when `W` is numerically singular (the pair is unobservable).
pub fn trace_inverse(w: &Mat, v: &Mat) -> Option<f64> {
    let wi = gramian_inverse(w, &linalg::sym_eigenvalues(w))?;
    let vi = linalg::psd::spd_inverse(v)?;
    Some(linalg::trace_product(&wi, &vi))
}

/// `W^-1` of a Gramian with eigenvalues `ev` (descending, [`linalg::sym_eigenvalues`]), or `None`
/// when `W` is numerically singular (`lambda_min <= 1e-13 lambda_max`: the pair is unobservable).
fn gramian_inverse(w: &Mat, ev: &[f64]) -> Option<Mat> {
    let max = ev.first().cloned().unwrap_or(0.0);
    let min = ev.last().cloned().unwrap_or(0.0);
    if !(max > 0.0) || min <= 1e-13 * max {
        return None;
    }
    linalg::psd::spd_inverse(w)
}

/// Everything the paper measures for one gain, with the evidence. The serialised field names
/// are a public interface (the JSON of `advobs lqr` / `advobs design`).
#[derive(Debug, Clone, Serialize)]
pub struct GainMetrics {
    /// `continuous` or `discrete`: which equations the metrics below solve.
    pub time_domain: TimeDomain,
    /// Sample time of a discrete plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// The gain (paper convention `u = K x`).
    #[serde(rename = "K", serialize_with = "linalg::dense::serialize_rows")]
    pub k: Mat,
    /// `A + B K`.
    #[serde(serialize_with = "linalg::dense::serialize_rows")]
    pub closed_loop: Mat,
    /// LQ cost matrix `P` (eq. (3)).
    #[serde(rename = "P", serialize_with = "linalg::dense::serialize_rows")]
    pub p: Mat,
    /// Observability Gramian `W` (eq. (5)).
    #[serde(rename = "W", serialize_with = "linalg::dense::serialize_rows")]
    pub w: Mat,
    /// `J_s(K) = tr(P V)`.
    pub lq_cost: f64,
    /// `J* = tr(P* V)`.
    pub lq_cost_optimal: f64,
    /// `tr((P - P*) V)`, the left side of the performance constraint, computed without
    /// cancellation ([`lq_excess_of`]).
    pub lq_excess: f64,
    /// `J_o1 = tr(W V)` (eq. (4)).
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W)` (Table I).
    #[serde(rename = "trace_W")]
    pub trace_w: f64,
    /// `tr(W^-1 V^-1)` (`-J_o2`, eq. (4)); `None` when `W` is singular.
    #[serde(rename = "trace_Winv_Vinv")]
    pub trace_winv_vinv: Option<f64>,
    /// `tr(W^-1)` (Table I); `None` when `W` is singular.
    #[serde(rename = "trace_Winv")]
    pub trace_winv: Option<f64>,
    /// `tr(W_eps^-1 V^-1)`, Problem 2's objective, when `epsilon` is known.
    #[serde(
        rename = "trace_Weps_inv_Vinv",
        skip_serializing_if = "Option::is_none"
    )]
    pub trace_weps_inv_vinv: Option<f64>,
    /// `epsilon` used for `W_eps`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
    /// Eigenvalues of `W`, descending.
    pub gramian_eigenvalues: Vec<f64>,
    /// Eigenvalues of `A + BK` as `[re, im]`.
    #[serde(serialize_with = "serialize_pairs")]
    pub closed_loop_eigenvalues: Vec<(f64, f64)>,
    /// Residuals and the stability margin.
    pub evidence: Evidence,
}

/// The evidence attached to a gain's metrics.
#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    /// Scaled residual of the ARE solution `P*`.
    pub riccati_residual: f64,
    /// Largest relative residual among the Lyapunov solves (P, W, W_eps).
    pub lyapunov_residual: f64,
    /// Largest real part of the eigenvalues of `A + BK` (negative: stable in continuous time;
    /// in discrete time reported, not checked: see `spectral_radius`).
    pub max_real_closed_loop_eigenvalue: f64,
    /// Discrete time: spectral radius of `A + BK` (below 1: Schur stable), the stability
    /// margin that is checked. Absent in continuous time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spectral_radius: Option<f64>,
}

impl Evidence {
    /// The checks of [`crate::verdict`] that this evidence fails (empty: it passes): residuals
    /// at most [`crate::verdict::RESIDUAL_LIMIT`], a strictly stable closed loop. NaN fails.
    pub fn check(&self) -> Vec<Reason> {
        let mut reasons = Reason::residuals(self.riccati_residual, self.lyapunov_residual);
        match self.spectral_radius {
            Some(rho) => {
                if !(rho < 1.0) {
                    reasons.push(Reason::NotSchurStable {
                        spectral_radius: rho,
                    });
                }
            }
            None => {
                if !(self.max_real_closed_loop_eigenvalue < 0.0) {
                    reasons.push(Reason::Unstable {
                        margin: self.max_real_closed_loop_eigenvalue,
                    });
                }
            }
        }
        reasons
    }

    /// The verdict of this evidence alone (no solver status involved: the nominal design).
    pub fn verdict(&self) -> Verdict {
        Verdict::from_reasons(self.check())
    }
}

/// The right side `K~' R K~` (`K~ = K - K*`) of Lemma 1's identity
/// `(A+BK)' P~ + P~ (A+BK) + K~' R K~ = 0`, whose solution is `P~ = P_K - P*`.
pub fn lemma1_rhs(k: &Mat, k_star: &Mat, r: &Mat) -> Mat {
    let kt = k - k_star;
    linalg::symmetrize(&matmul(&matmul(&kt.transpose(), r), &kt))
}

/// `tr((P_K - P*) V)` for a gain `k` with Hurwitz closed loop `m = A + BK`, without cancellation:
/// `P~ = P_K - P*` from Lemma 1's identity ([`lemma1_rhs`]) directly (the difference
/// `tr(P_K V) - J*` loses the digits the two share). Returns the excess and the Lyapunov solve
/// (for its residual).
pub fn lq_excess_of(
    m: &Mat,
    k: &Mat,
    k_star: &Mat,
    r: &Mat,
    v: &Mat,
) -> Result<(f64, Lyapunov), LinalgError> {
    let pt = linalg::lyap_adjoint(m, &lemma1_rhs(k, k_star, r))?;
    Ok((linalg::trace_product(&pt.x, v), pt))
}

fn serialize_pairs<S: serde::Serializer>(v: &[(f64, f64)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for (re, im) in v {
        seq.serialize_element(&[*re, *im])?;
    }
    seq.end()
}

/// Evaluate all metrics for gain `k` on `problem`, relative to the nominal design `lqr`.
pub fn evaluate(
    problem: &Problem,
    lqr: &Lqr,
    k: &Mat,
    epsilon: Option<f64>,
) -> Result<GainMetrics, AnalysisError> {
    evaluate_with(problem, lqr, k, epsilon, &problem.c)
}

/// [`evaluate`] reusing a factorisation of the closed loop that a solver already holds (the CARE
/// of the dual search keeps one, [`linalg::riccati::FactorisedClosedLoop`]): used only when its
/// matrix is `A + BK` as [`closed_loop`] forms it, bit for bit, else the closed loop is
/// factorised anew. Saves the Schur decomposition, the dominant cost at large `n`.
pub fn evaluate_factorised(
    problem: &Problem,
    lqr: &Lqr,
    k: &Mat,
    epsilon: Option<f64>,
    factorised: Option<&linalg::riccati::FactorisedClosedLoop>,
) -> Result<GainMetrics, AnalysisError> {
    evaluate_impl(problem, lqr, k, epsilon, &problem.c, factorised)
}

/// [`evaluate`] with another sensing matrix `c` (Proposition 3 certificates).
///
/// Continuous time: one factorisation of `A + BK` for the Lyapunov equations of `P` (eq. (3)),
/// `W` (eq. (5)), `W_eps` and Lemma 1's `P~`. Discrete time: the Stein equations
/// `P = M'PM + Q_K`, `W = M'WM + C'C`, `W_eps = M'W_eps M + C'C + eps I` and, for the excess
/// without cancellation, identity (I2) of `docs/discrete-time.md`:
/// `P~ = M'P~M + K~'(R + B'P*B)K~`, `tr((P - P*) V) = tr(P~ V)`, `K~ = K - K*`.
pub fn evaluate_with(
    problem: &Problem,
    lqr: &Lqr,
    k: &Mat,
    epsilon: Option<f64>,
    c: &Mat,
) -> Result<GainMetrics, AnalysisError> {
    evaluate_impl(problem, lqr, k, epsilon, c, None)
}

fn evaluate_impl(
    problem: &Problem,
    lqr: &Lqr,
    k: &Mat,
    epsilon: Option<f64>,
    c: &Mat,
    factorised: Option<&linalg::riccati::FactorisedClosedLoop>,
) -> Result<GainMetrics, AnalysisError> {
    type Solve = Box<dyn Fn(&Mat) -> Result<(Mat, f64), LinalgError>>;
    let m = checked_closed_loop(&problem.a, &problem.b, k)?;
    // The eigenvalues (stability check and evidence) come from the solver's own Schur form
    // where it has one: at n = 1000 a second and third eigenvalue decomposition cost more than
    // the Lyapunov solves.
    let (r_lemma, stability, solve): (Mat, Stability, Solve) = if problem.is_discrete() {
        let solver = linalg::SteinSolver::adjoint(&m);
        let ev = solver.as_ref().ok().and_then(|s| s.schur_eigenvalues());
        let stability = Stability::of(&m, ev);
        let rho = stability.spectral_radius();
        if !(rho < 1.0) {
            let spectral_radius = rho;
            return Err(LinalgError::NotSchurStable { spectral_radius }.into());
        }
        let solver = solver?;
        let r_hat = discrete_r_hat(problem, &lqr.p);
        let solve = Box::new(move |q: &Mat| solver.solve(q).map(|s| (s.x, s.residual)));
        (r_hat, stability, solve)
    } else {
        let solver = match factorised.filter(|f| f.m == m) {
            Some(f) => Ok(std::sync::Arc::clone(&f.adjoint)),
            None => linalg::LyapunovSolver::adjoint(&m).map(std::sync::Arc::new),
        };
        let ev = solver.as_ref().ok().and_then(|s| s.schur_eigenvalues());
        let stability = Stability::of(&m, ev);
        let max_real = stability.max_real();
        if !(max_real < 0.0) {
            return Err(AnalysisError::NotHurwitz { max_real });
        }
        let solver = solver?;
        let solve = Box::new(move |q: &Mat| solver.solve(q).map(|s| (s.x, s.residual)));
        (problem.r.clone(), stability, solve)
    };
    assemble(problem, lqr, k, epsilon, c, m, &r_lemma, stability, solve)
}

/// The closed loop's eigenvalues, sorted as [`linalg::closed_loop_eigenvalues`] sorts them
/// (`None`: they could not be computed).
struct Stability(Option<Vec<(f64, f64)>>);

impl Stability {
    /// From a solver's Schur form when it has one and `m`'s entries are moderate
    /// ([`linalg::eig::moderate_entries`]), else by [`linalg::closed_loop_eigenvalues`].
    fn of(m: &Mat, schur: Option<Vec<(f64, f64)>>) -> Self {
        let schur = schur.filter(|_| linalg::eig::moderate_entries(m));
        let ev = schur.map(|mut ev| {
            ev.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            ev
        });
        Self(ev.or_else(|| linalg::closed_loop_eigenvalues(m)))
    }

    /// Largest real part (`+inf` when unknown), as [`linalg::max_real_eigenvalue`].
    fn max_real(&self) -> f64 {
        self.0
            .as_ref()
            .map_or(f64::INFINITY, |ev| linalg::eig::max_real_part(ev))
    }

    /// Largest modulus (`+inf` when unknown), as [`spectral_radius`].
    fn spectral_radius(&self) -> f64 {
        self.0.as_ref().map_or(f64::INFINITY, |ev| {
            ev.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max)
        })
    }
}

/// The metrics of both time domains from one factorised solver of the closed loop `m`'s
/// (Lyapunov or Stein) equation: `solve(Q)` returns `(X, residual)` for the right side `Q`;
/// `r_lemma` is Lemma 1's input weight (`R`, or `R + B'P*B` in discrete time) and `stability`
/// the closed loop's eigenvalues.
#[allow(clippy::too_many_arguments)]
fn assemble(
    problem: &Problem,
    lqr: &Lqr,
    k: &Mat,
    epsilon: Option<f64>,
    c: &Mat,
    m: Mat,
    r_lemma: &Mat,
    stability: Stability,
    solve: impl Fn(&Mat) -> Result<(Mat, f64), LinalgError>,
) -> Result<GainMetrics, AnalysisError> {
    let (p, p_res) = solve(&stage_weight(
        k,
        &problem.q,
        &problem.r,
        problem.cross.as_ref(),
    ))?;
    let (w, w_res) = solve(&gramian_rhs(c, 0.0))?;
    let v = &problem.v;
    let (pt, pt_res) = solve(&lemma1_rhs(k, &lqr.k, r_lemma))?;
    let mut residual = p_res.max(w_res).max(pt_res);
    // V^-1 once for tr(W^-1 V^-1) and tr(W_eps^-1 V^-1).
    let v_inv = linalg::psd::spd_inverse(v);
    let with_v_inv = |wi: &Mat| Some(linalg::trace_product(wi, v_inv.as_ref()?));
    let trace_weps_inv_vinv = match epsilon {
        Some(eps) => {
            let (we, we_res) = solve(&gramian_rhs(c, eps))?;
            residual = residual.max(we_res);
            gramian_inverse(&we, &linalg::sym_eigenvalues(&we)).and_then(|wi| with_v_inv(&wi))
        }
        None => None,
    };
    // A stabilizing gain can still overflow the metrics (a closed loop at the edge of the range
    // of floating point); no result may carry an infinite cost or observability.
    let (lq_cost, lq_excess, trace_wv) = (
        linalg::trace_product(&p, v),
        linalg::trace_product(&pt, v),
        linalg::trace_product(&w, v),
    );
    for (value, what) in [
        (lq_cost, "J_s(K) = tr(P V)"),
        (lq_excess, "tr((P - P*) V)"),
        (trace_wv, "tr(W V)"),
    ] {
        if !value.is_finite() {
            return Err(LinalgError::NonFinite { what }.into());
        }
    }
    let gramian_eigenvalues = linalg::sym_eigenvalues(&w);
    let w_inv = gramian_inverse(&w, &gramian_eigenvalues);
    let max_real = stability.max_real();
    let spectral_radius = problem.is_discrete().then(|| stability.spectral_radius());
    Ok(GainMetrics {
        time_domain: problem.time_domain,
        dt: problem.time_domain.dt(),
        k: k.clone(),
        closed_loop_eigenvalues: stability.0.unwrap_or_default(),
        closed_loop: m,
        lq_excess,
        lq_cost,
        lq_cost_optimal: lqr.cost,
        trace_wv,
        trace_w: w.trace(),
        trace_winv_vinv: w_inv.as_ref().and_then(with_v_inv),
        trace_winv: w_inv.as_ref().map(|wi| wi.trace()),
        trace_weps_inv_vinv,
        epsilon,
        gramian_eigenvalues,
        p,
        w,
        evidence: Evidence {
            riccati_residual: lqr.riccati_residual,
            lyapunov_residual: residual,
            max_real_closed_loop_eigenvalue: max_real,
            spectral_radius,
        },
    })
}

/// `R^ = R + B'P*B`, the discrete input weight of Lemma 1d (`docs/discrete-time.md`, (I1)).
pub fn discrete_r_hat(problem: &Problem, p_star: &Mat) -> Mat {
    linalg::symmetrize(&(&problem.r + problem.b.transpose() * p_star * &problem.b))
}

// ---------------------------------------------------------------------------------------------
// Discrete time (`x_{k+1} = A x_k + B u_k`, `u_k = K x_k`; docs/discrete-time.md).

/// Spectral radius (largest eigenvalue modulus) of `m`: the discrete-time stability margin is
/// `1 - spectral_radius`. `+inf` when the eigenvalues cannot be computed (non-finite entries).
pub fn spectral_radius(m: &Mat) -> f64 {
    match linalg::closed_loop_eigenvalues(m) {
        Some(ev) => ev.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max),
        None => f64::INFINITY,
    }
}

/// Check that `K` is `m x n`, finite, and that `A + BK` is Schur stable (spectral radius < 1);
/// returns `(A + BK, spectral radius)`. The discrete twin of [`stabilizing_closed_loop`].
pub fn schur_stabilizing_closed_loop(
    a: &Mat,
    b: &Mat,
    k: &Mat,
) -> Result<(Mat, f64), AnalysisError> {
    let m = checked_closed_loop(a, b, k)?;
    let rho = spectral_radius(&m);
    if !(rho < 1.0) {
        return Err(LinalgError::NotSchurStable {
            spectral_radius: rho,
        }
        .into());
    }
    Ok((m, rho))
}

/// Discrete LQ cost matrix: `P = M'PM + Q + K'RK + SK + K'S'` for the closed loop `M = A + BK`
/// and the stage cost `x'Qx + 2x'Su + u'Ru` (`S = 0` when `None`), so that
/// `J(K) = E sum_k x_k'(Q + SK + K'S' + K'RK)x_k = tr(P V)` for `x_0 ~ (0, V)` (the discrete
/// eq. (3)).
pub fn discrete_cost_matrix(
    m: &Mat,
    k: &Mat,
    q: &Mat,
    r: &Mat,
    s: Option<&Mat>,
) -> Result<linalg::Stein, LinalgError> {
    let mut stage = q + k.transpose() * r * k;
    if let Some(s) = s {
        let sk = s * k;
        stage += &sk + sk.transpose();
    }
    linalg::stein_adjoint(m, &linalg::symmetrize(&stage))
}

/// Discrete observability Gramian: `W = M'WM + C'C`, i.e. `W = sum_k (M^k)' C'C M^k` (the
/// discrete eq. (5)), so `E sum_k |y_k|^2 = tr(W V)`.
pub fn discrete_gramian(m: &Mat, c: &Mat) -> Result<linalg::Stein, LinalgError> {
    linalg::stein_adjoint(m, &(c.transpose() * c))
}

/// Regularised discrete Gramian of Problem 2: `W_eps = M'W_eps M + C'C + eps I`.
pub fn discrete_regularized_gramian(
    m: &Mat,
    c: &Mat,
    epsilon: f64,
) -> Result<linalg::Stein, LinalgError> {
    let n = m.nrows();
    linalg::stein_adjoint(m, &(c.transpose() * c + Mat::identity(n, n) * epsilon))
}
