//! Problem 2 by the convex-concave procedure: Lemma 4's DC program (16), linearised as the
//! paper's (17) and iterated by Algorithm 2 (Theorem 4, Remark 5).
//!
//! **Subproblem.** At an iterate `(K_j, P_j, Y_j)`, with `M = A + BK` (affine in `K`),
//! `G = C'C + eps I` and `G^{1/2}` its PSD root, solve for `K` (`m x n`), symmetric `P`, `Y`:
//!
//! ```text
//! min -tr(Y V^-1)
//! LMI1: [[Q - L_j, K', F'], [K, -R^-1, 0], [F, 0, -I]] ⪯ 0,       F = (a M + P) / sqrt(2a),
//!       L_j = (G_j'G_j + G_j'D + D'G_j) / (2a),   G_j = a M_j - P_j,  D = a B(K - K_j) - (P - P_j),
//! LMI2: [[-L'_j, Y G^{1/2}, F2], [G^{1/2} Y, -I, 0], [F2', 0, -I]] ⪯ 0,  F2 = (b M + Y) / sqrt(2b),
//!       L'_j = (H_j H_j' + H_j E' + E H_j') / (2b), H_j = b M_j - Y_j, E = b B(K - K_j) - (Y - Y_j),
//! tr((P - P*) V) <= lambda,  P ⪰ 0,  Y ⪰ 0.
//! ```
//!
//! These come from `M'P + PM = [(aM+P)'(aM+P) - (aM-P)'(aM-P)] / (2a)` and
//! `YM' + MY = [(bM+Y)(bM+Y)' - (bM-Y)(bM-Y)'] / (2b)`: the concave (negated square) parts are
//! linearised at the iterate, giving convex majorants that are tight there. The paper's split is
//! `a = b = 1` ([`Split::Paper`]; its printed `L_j` has the typo `(A+BX_j-X_j)` in the last term,
//! and its LMI2 display prints `I` for the second diagonal block; both are fixed here).
//! [`Split::Scaled`] uses `b_j = tr(Y_j)/n` (and `a_j = tr(P_j)/n` for LMI1), which keeps the LMI
//! blocks of the size of `Y` instead of `||Y||^2` once `Y = W_eps^-1` spreads over decades.
//!
//! **Whitened split** (beyond the paper). For any invertible `N`,
//! `YM' + MY = [(MN + YN^-1)(MN + YN^-1)' - (MN - YN^-1)(MN - YN^-1)'] / 2` (`N = sqrt(b) I` is
//! the scaled split). [`Split::Whitened`] takes `N = Y_j^{1/2}`: written in
//! `Y^ = Y_j^{-1/2} Y Y_j^{-1/2}` (so `Y^_j = I`) and congruence-transformed by `Y_j^{-1/2}`,
//! LMI2 is the paper's LMI2 for `M_y = Y_j^{-1/2} M Y_j^{1/2}`, `G^ = Y_j^{1/2} G Y_j^{1/2}`,
//! with every direction of `Y` of size one however many decades `W_eps^-1` spans. LMI1 likewise
//! with `P^ = P_j^{-1/2} P P_j^{-1/2}`. It is again a convex majorant tight at the iterate, so
//! everything below holds for it. On the intuitive example at `lambda = 0.1` it reaches the
//! brute-force optimum in about ten iterations, where the paper's split needs hundreds.
//!
//! **Why the iterates are feasible.** By Schur complements LMI1 implies
//! `M'P + PM + Q + K'RK ⪯ 0`, so `P ⪰ P(K)` and `tr((P(K) - P*) V) <= lambda`; LMI2 implies
//! `YM' + MY + Y G Y ⪯ 0`, so (for `Y ≻ 0`) `Y ⪯ W_eps(K)^-1` and `tr(Y V^-1) <= T(K)`. Each
//! subproblem contains its linearisation point, so `tr(Y_j V^-1)` never decreases; when
//! re-linearising at `(K_j, P(K_j), W_eps(K_j)^-1)` ([`CcpSettings::relinearize_at_exact`]) the
//! true objective `T(K_j) = tr(W_eps(K_j)^-1 V^-1)` never decreases either.
//!
//! **What is returned.** Every iterate's metrics are recomputed from its `K` by Lyapunov solves
//! (never read off SDP variables); the result is the best *feasible* iterate (`A + BK` Hurwitz and
//! `tr((P(K) - P*) V) <= lambda (1 + 1e-9)`). An iterate that the conic solver leaves a hair over
//! the budget is pulled toward `K*` (`K* + s (K - K*)`, `s` close to 1) to make it feasible.

use super::{Budget, CancelToken, check_positive};
use super::{DesignError, DesignResult, IterationRecord, Method, Objective, SolverInfo, Status};
use crate::Mat;
use crate::linalg::{self, LyapunovSolver};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::sdp::{Block, MatExpr, Model, SdpSettings, Solution};
use std::time::Instant;
use whitening::Whitening;

#[path = "trace_inverse_ccp_whitening.rs"]
mod whitening;

/// Relative tolerance on `lambda` of the feasibility test of an iterate.
pub const FEASIBILITY_TOLERANCE: f64 = 1e-9;

/// At most this many "solved on retry" notes are listed (then a count).
const MAX_RETRY_NOTES: usize = 10;

/// How the bilinear terms `M'P + PM` and `YM' + MY` are split into convex minus convex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// The paper's split (Lemma 4): `YM' + MY = [(M+Y)(M+Y)' - (M-Y)(M-Y)'] / 2`.
    Paper,
    /// Scaled split `[(aM+Y)(aM+Y)' - (aM-Y)(aM-Y)'] / (2a)` with `a_j = tr(Y_j)/n` (for LMI1,
    /// `a_j = tr(P_j)/n`), re-chosen at every iterate.
    Scaled,
    /// Whitened split: the paper's split written in `Y^ = Y_j^{-1/2} Y Y_j^{-1/2}` (for LMI1,
    /// `P^ = P_j^{-1/2} P P_j^{-1/2}`), i.e. `YM' + MY = [(MN + YN^-1)(MN + YN^-1)' -
    /// (MN - YN^-1)(MN - YN^-1)'] / 2` with `N = Y_j^{1/2}`, which balances every direction
    /// of `Y` (the scaled split is `N = sqrt(a) I`).
    Whitened,
}

impl Split {
    /// Every split.
    pub const ALL: [Split; 3] = [Split::Paper, Split::Scaled, Split::Whitened];

    /// The name used in flags and JSON (`paper`, `scaled`, `whitened`).
    pub fn name(self) -> &'static str {
        match self {
            Split::Paper => "paper",
            Split::Scaled => "scaled",
            Split::Whitened => "whitened",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = super::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        super::parse_name("split", s, &Split::ALL, Split::name)
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of Algorithm 2.
#[derive(Debug, Clone, PartialEq)]
pub struct CcpSettings {
    /// Regularisation `eps` of `W_eps` (Problem 2).
    pub epsilon: f64,
    /// The paper's stopping rule: stop when `|tr(Y_j - Y_{j-1})| < delta`.
    pub delta: f64,
    /// Also stop when `|tr(Y_j - Y_{j-1})| < relative_delta * tr(Y_j)` (`None`: paper's rule only).
    pub relative_delta: Option<f64>,
    /// Maximum number of subproblems (CCP iterations).
    pub max_iterations: usize,
    /// The split of `YM' + MY` (LMI2).
    pub split: Split,
    /// The split of `M'P + PM` (LMI1).
    pub p_split: Split,
    /// Re-linearise at `(K_j, P(K_j), W_eps(K_j)^-1)` recomputed from `K_j` by Lyapunov solves,
    /// instead of at the SDP's `(K_j, P_j, Y_j)` (paper).
    pub relinearize_at_exact: bool,
    /// Relative margin `mu`: the subproblem imposes `tr((P - P*) V) <= lambda (1 - mu)`, so that
    /// the solver's feasibility tolerance does not push iterates over the budget.
    pub constraint_margin: f64,
    /// Settings of the conic solver (Clarabel) for each subproblem.
    pub sdp: SdpSettings,
    /// Retries of a failed subproblem (at most 3): 100x stronger static regularisation; then
    /// also 100x looser tolerances; then the subproblem rescaled by the whitened split (unless
    /// it is already in use).
    pub retries: usize,
    /// A subproblem's answer is rejected (and the next retry tried) when, recomputed from its
    /// `K`, `A + BK` is not Hurwitz, the excess exceeds `lambda (1 + tol)`, or
    /// `tr(Y V^-1) > T(K) (1 + tol)` (exact answers give `<= T(K)`); this catches garbage from
    /// a struggling solver, not its ordinary noise.
    pub acceptance_tolerance: f64,
}

impl CcpSettings {
    /// Check the settings (both CCPs, continuous and discrete, call it): `epsilon`, `delta`,
    /// `acceptance_tolerance` and `relative_delta` positive, `constraint_margin` in `[0, 1)`.
    pub fn validate(&self) -> Result<(), DesignError> {
        check_positive("epsilon", self.epsilon)?;
        check_positive("delta", self.delta)?;
        check_positive("acceptance_tolerance", self.acceptance_tolerance)?;
        if let Some(r) = self.relative_delta {
            check_positive("relative_delta", r)?;
        }
        if !(self.constraint_margin.is_finite() && (0.0..1.0).contains(&self.constraint_margin)) {
            return Err(DesignError::BadParameter {
                name: "constraint_margin",
                value: self.constraint_margin,
            });
        }
        Ok(())
    }
}

impl Default for CcpSettings {
    fn default() -> Self {
        Self {
            epsilon: 1e-4,
            delta: 1e-3,
            relative_delta: None,
            max_iterations: 200,
            split: Split::Paper,
            p_split: Split::Paper,
            relinearize_at_exact: false,
            constraint_margin: 1e-7,
            sdp: SdpSettings::default(),
            retries: 3,
            acceptance_tolerance: 0.1,
        }
    }
}

/// The fixed data of one run.
struct Context<'a> {
    problem: &'a Problem,
    nominal: &'a Lqr,
    lambda: f64,
    v_inv: Mat,
    ctc: Mat,
    g_eps: Mat,
    g_sqrt: Mat,
    r_inv: Mat,
    q: Mat,
}

/// A gain evaluated by Lyapunov solves.
#[derive(Debug, Clone)]
struct Evaluated {
    k: Mat,
    /// `P(K)` (`None` when `A + BK` is not Hurwitz).
    p: Option<Mat>,
    /// `W_eps(K)^-1`.
    y: Option<Mat>,
    /// `T(K) = tr(W_eps^-1 V^-1)` (NaN when not Hurwitz).
    t: f64,
    /// `tr((P(K) - P*) V)` (inf when not Hurwitz).
    excess: f64,
    feasible: bool,
    trace_winv: Option<f64>,
    gramian_eigenvalues: Vec<f64>,
    weps_eigenvalues: Vec<f64>,
}

impl<'a> Context<'a> {
    fn new(
        problem: &'a Problem,
        nominal: &'a Lqr,
        lambda: f64,
        epsilon: f64,
    ) -> Result<Self, DesignError> {
        let n = problem.n();
        let v_inv =
            linalg::psd::spd_inverse(&problem.v).ok_or(DesignError::NotPositiveDefinite {
                what: "V",
                context: "",
            })?;
        let r_inv =
            linalg::psd::spd_inverse(&problem.r).ok_or(DesignError::NotPositiveDefinite {
                what: "R",
                context: "",
            })?;
        let ctc = linalg::symmetrize(&(problem.c.transpose() * &problem.c));
        let g_eps = &ctc + Mat::identity(n, n) * epsilon;
        let g_sqrt = linalg::sym_sqrt(&g_eps);
        Ok(Self {
            problem,
            nominal,
            lambda,
            v_inv,
            g_sqrt,
            g_eps,
            ctc,
            r_inv,
            q: linalg::symmetrize(&problem.q),
        })
    }

    fn n(&self) -> usize {
        self.problem.n()
    }

    /// Evaluate a gain: `P(K)` (through Lemma 1's `P~`, without cancellation), `W`, `W_eps`.
    fn evaluate(&self, k: &Mat) -> Evaluated {
        let bad = |k: &Mat| Evaluated {
            k: k.clone(),
            p: None,
            y: None,
            t: f64::NAN,
            excess: f64::INFINITY,
            feasible: false,
            trace_winv: None,
            gramian_eigenvalues: Vec::new(),
            weps_eigenvalues: Vec::new(),
        };
        let pr = self.problem;
        let Ok((m, _)) = metrics::stabilizing_closed_loop(&pr.a, &pr.b, k) else {
            return bad(k);
        };
        let Ok(solver) = LyapunovSolver::adjoint(&m) else {
            return bad(k);
        };
        let rhs = metrics::lemma1_rhs(k, &self.nominal.k, &pr.r);
        let (Ok(pt), Ok(w), Ok(we)) = (
            solver.solve(&rhs),
            solver.solve(&self.ctc),
            solver.solve(&self.g_eps),
        ) else {
            return bad(k);
        };
        let Some(y) = linalg::psd::spd_inverse(&we.x) else {
            return bad(k);
        };
        let excess = (&pt.x * &pr.v).trace();
        let n = self.n();
        Evaluated {
            k: k.clone(),
            p: Some(linalg::symmetrize(&(&self.nominal.p + &pt.x))),
            t: (&y * &self.v_inv).trace(),
            y: Some(y),
            excess,
            feasible: excess <= self.lambda * (1.0 + FEASIBILITY_TOLERANCE),
            trace_winv: metrics::trace_inverse(&w.x, &Mat::identity(n, n)),
            gramian_eigenvalues: linalg::sym_eigenvalues(&w.x),
            weps_eigenvalues: linalg::sym_eigenvalues(&we.x),
        }
    }

    /// A feasible point `K* + s (K - K*)` with `s` as close to 1 as a short ladder finds.
    fn pull_inside(&self, k: &Mat) -> Option<(f64, Evaluated)> {
        let d = k - &self.nominal.k;
        for e in (1..=10).rev() {
            let s = 1.0 - 10f64.powi(-e);
            let ev = self.evaluate(&(&self.nominal.k + &d * s));
            if ev.feasible {
                return Some((s, ev));
            }
        }
        None
    }
}

/// A linearisation point of (17).
#[derive(Debug, Clone)]
struct LinPoint {
    k: Mat,
    p: Mat,
    y: Mat,
}

/// One subproblem's answer.
struct SubSolution {
    k: Mat,
    p: Mat,
    y: Mat,
    sol: Solution,
}

/// The variables of one subproblem (`P` and `Y` themselves for scalar whitenings, else `P^`,
/// `Y^`).
struct Handles {
    k: crate::sdp::MatVar,
    p_hat: crate::sdp::SymVar,
    y_hat: crate::sdp::SymVar,
}

/// Build the subproblem (17) at `lin`, with `P = Sp P^ Sp` and `Y = Sy Y^ Sy`.
///
/// By congruence with `Sp^-1` (LMI1) and `Sy^-1` (LMI2) the constraints become
/// `M_p'P^ + P^M_p + Q^ + K^'RK^ ⪯ 0` and `Y^M_y' + M_yY^ + Y^G^Y^ ⪯ 0` with
/// `M_p = Sp M Sp^-1`, `Q^ = Sp^-1 Q Sp^-1`, `K^ = K Sp^-1`, `M_y = Sy^-1 M Sy`,
/// `G^ = Sy G Sy`, split as in the paper in the hatted variables. `Sp = Sy = I` is the paper's
/// (17) literally; `S = sqrt(a) I` is the scaled split with constant `a`.
fn build(
    ctx: &Context<'_>,
    lin: &LinPoint,
    wp: &Whitening,
    wy: &Whitening,
    margin: f64,
) -> Result<(Model, Handles), DesignError> {
    let pr = ctx.problem;
    let (n, m) = (pr.n(), pr.m());
    let sdp = |source: crate::sdp::SdpError| DesignError::Build {
        what: "(27)",
        source,
    };
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    let mut model = Model::new();
    let kv = model.mat_var(m, n);
    let pv = model.sym_var(n);
    let yv = model.sym_var(n);
    let ke = kv.expr();
    let pe = wp.hat_expr(&pv.expr());
    let ye = wy.hat_expr(&yv.expr());
    let dkk = &ke - &lin.k; // K - K_j
    let mj = &pr.a + &pr.b * &lin.k; // M_j = A + B K_j

    // LMI1 in P^: [[Q^ - L_j, K^', F'], [K^, -R^-1, 0], [F, 0, -I]] ⪯ 0, F = (M_p + P^)/sqrt 2,
    // L_j = (G_j'G_j + G_j'D + D'G_j)/2, G_j = M_p,j - P^_j, D = Sp B (K - K_j) Sp^-1 - (P^ - P^_j).
    let (sp, spi) = (&wp.s, &wp.s_inv);
    let spb = sp * &pr.b;
    let mp = (&spb * &ke).right_mul(spi) + &(sp * &pr.a * spi);
    let mpj = sp * &mj * spi;
    let pj = wp.whiten(&lin.p);
    let gj = &mpj - &pj;
    let d = (&spb * &dkk).right_mul(spi) - (&pe - &pj);
    let gtd = d.left_mul(&gj.transpose());
    let lj = (&gtd + gtd.transpose()) * 0.5;
    let q_hat = wp.whiten(&ctx.q);
    let top = (-&lj).add_const(
        &linalg::symmetrize(&(&q_hat - gj.transpose() * &gj * 0.5)),
        1.0,
    );
    // For S = c I, undo the congruence (first block row and column times c) so that the LMI
    // is the scaled split in P itself.
    let cp = wp.scalar.unwrap_or(1.0);
    let top = top * (cp * cp);
    let khat = ke.right_mul(spi) * cp;
    let kt = khat.transpose();
    let f1 = (&mp + &pe) * (r2 * cp);
    let f1t = f1.transpose();
    let neg_rinv = linalg::symmetrize(&(-&ctx.r_inv));
    let lmi1 = MatExpr::block(&[
        &[Block::Expr(&top), Block::Expr(&kt), Block::Expr(&f1t)],
        &[Block::Expr(&khat), Block::Const(&neg_rinv), Block::Zero],
        &[Block::Expr(&f1), Block::Zero, Block::Identity(-1.0)],
    ]);
    model.nsd(&lmi1).map_err(sdp)?;

    // LMI2 in Y^: [[-L'_j, Y^ G^{1/2}, F2], [G^{1/2} Y^, -I, 0], [F2', 0, -I]] ⪯ 0,
    // F2 = (M_y + Y^)/sqrt 2, L'_j = (H_j H_j' + H_j E' + E H_j')/2, H_j = M_y,j - Y^_j,
    // E = Sy^-1 B (K - K_j) Sy - (Y^ - Y^_j).
    let (sy, syi) = (&wy.s, &wy.s_inv);
    let syib = syi * &pr.b;
    let my = (&syib * &ke).right_mul(sy) + &(syi * &pr.a * sy);
    let myj = syi * &mj * sy;
    let yj = wy.whiten(&lin.y);
    let hj = &myj - &yj;
    let e = (&syib * &dkk).right_mul(sy) - (&ye - &yj);
    let he = e.transpose().left_mul(&hj);
    let lpj = (&he + he.transpose()) * 0.5;
    let top2 = (-&lpj).add_const(&linalg::symmetrize(&(&hj * hj.transpose() * -0.5)), 1.0);
    let g_sqrt = if wy.s == Mat::identity(n, n) {
        ctx.g_sqrt.clone()
    } else {
        linalg::sym_sqrt(&wy.unwhiten(&ctx.g_eps))
    };
    let cy = wy.scalar.unwrap_or(1.0);
    let top2 = top2 * (cy * cy);
    let yg = ye.right_mul(&g_sqrt) * cy;
    let gy = yg.transpose();
    let f2 = (&my + &ye) * (r2 * cy);
    let f2t = f2.transpose();
    let lmi2 = MatExpr::block(&[
        &[Block::Expr(&top2), Block::Expr(&yg), Block::Expr(&f2)],
        &[Block::Expr(&gy), Block::Identity(-1.0), Block::Zero],
        &[Block::Expr(&f2t), Block::Zero, Block::Identity(-1.0)],
    ]);
    model.nsd(&lmi2).map_err(sdp)?;

    // tr((P - P*) V) <= lambda (1 - margin), P ⪰ 0, Y ⪰ 0; maximise tr(Y V^-1).
    let excess = pe.dot(&wp.unwhiten(&pr.v)) - (&ctx.nominal.p * &pr.v).trace();
    model
        .less_eq(excess, ctx.lambda * (1.0 - margin))
        .map_err(sdp)?;
    model.psd(&pe).map_err(sdp)?;
    model.psd(&ye).map_err(sdp)?;
    model
        .maximise(ye.dot(&wy.unwhiten(&ctx.v_inv)))
        .map_err(sdp)?;
    Ok((
        model,
        Handles {
            k: kv,
            p_hat: pv,
            y_hat: yv,
        },
    ))
}

/// One attempt of the retry ladder: solver settings and the splits to use.
fn attempts(settings: &CcpSettings) -> Vec<(SdpSettings, Split, Split, &'static str)> {
    let base = settings.sdp.clone();
    let (sp, sy) = (settings.p_split, settings.split);
    let mut out = vec![(base.clone(), sp, sy, "")];
    let mut s = base.clone();
    for k in 0..settings.retries {
        match k {
            0 => {
                s = s.with_static_regularization(s.static_regularization * 100.0);
                s.max_iter = s.max_iter.max(400);
                out.push((s.clone(), sp, sy, "100x static regularisation"));
            }
            1 => {
                s.eps_abs *= 100.0;
                s.eps_rel *= 100.0;
                s.eps_feas *= 100.0;
                out.push((
                    s.clone(),
                    sp,
                    sy,
                    "100x static regularisation, 100x tolerances",
                ));
            }
            _ if (sp, sy) != (Split::Whitened, Split::Whitened) => {
                // A rescaled subproblem: the whitened split is another convex majorant that is
                // tight at the same point, with every direction of P and Y balanced.
                let mut r = base.clone();
                r.max_iter = r.max_iter.max(400);
                out.push((
                    r,
                    Split::Whitened,
                    Split::Whitened,
                    "rescaled (whitened split)",
                ));
                break;
            }
            _ => break,
        }
    }
    out
}

/// Solve the subproblem at `lin` down the retry ladder of [`attempts`]. An answer is accepted
/// when the solver reports (almost) solved and the answer is sane when checked against its own
/// `K` (see [`CcpSettings::acceptance_tolerance`]). Returns the answer, its evaluation and the
/// interior-point iterations spent, or the last failure and the iterations spent.
fn solve_subproblem(
    ctx: &Context<'_>,
    settings: &CcpSettings,
    lin: &LinPoint,
    notes: &mut Vec<String>,
    retried: &mut usize,
    j: usize,
    budget: &Budget,
) -> Result<(SubSolution, Evaluated, usize), (String, usize)> {
    let mut ip = 0usize;
    let mut last = String::new();
    let tol = settings.acceptance_tolerance;
    for (attempt, (s, sp, sy, what)) in attempts(settings).into_iter().enumerate() {
        if let Some(why) = budget.interrupted() {
            return Err((format!("{why:?}"), ip));
        }
        let (wp, wy) = (Whitening::of(sp, &lin.p), Whitening::of(sy, &lin.y));
        let (model, hv) = match build(ctx, lin, &wp, &wy, settings.constraint_margin) {
            Ok(x) => x,
            Err(e) => {
                last = e.to_string();
                continue;
            }
        };
        let sol = match model.solve_cancellable(&budget.sdp_settings(&s), budget.token()) {
            Ok(sol) => sol,
            Err(e) => {
                last = e.to_string();
                continue;
            }
        };
        ip += sol.iterations as usize;
        if let Some(why) = budget.interrupted()
            && !sol.status.is_solved()
        {
            return Err((format!("{why:?}"), ip));
        }
        let k = sol.matrix(&hv.k);
        let p = wp.value(&sol.matrix(&hv.p_hat));
        let y = wy.value(&sol.matrix(&hv.y_hat));
        let finite = linalg::dense::is_finite(&k)
            && linalg::dense::is_finite(&p)
            && linalg::dense::is_finite(&y);
        if !(sol.status.is_solved() && finite) {
            last = format!(
                "status {} after {} interior-point iterations (primal residual {:.2e}, dual \
                 residual {:.2e})",
                sol.status, sol.iterations, sol.primal_residual, sol.dual_residual
            );
            continue;
        }
        // Sanity of the answer against its own K: stabilizing, within budget, and
        // tr(Y V^-1) <= T(K) (LMI2 gives Y ⪯ W_eps(K)^-1), each up to `tol`.
        let ev = ctx.evaluate(&k);
        let ccp_objective = (&y * &ctx.v_inv).trace();
        let insane = if ev.p.is_none() {
            Some("A + BK is not Hurwitz".to_string())
        } else if ev.excess > ctx.lambda * (1.0 + tol) {
            Some(format!(
                "tr((P(K) - P*) V) = {:.6e} exceeds lambda",
                ev.excess
            ))
        } else if ccp_objective > ev.t * (1.0 + tol) {
            Some(format!(
                "tr(Y V^-1) = {ccp_objective:.6e} exceeds T(K) = {:.6e}",
                ev.t
            ))
        } else {
            None
        };
        if let Some(why) = insane {
            last = format!(
                "status {} but the answer is inaccurate: {why} (primal residual {:.2e}, dual \
                 residual {:.2e})",
                sol.status, sol.primal_residual, sol.dual_residual
            );
            continue;
        }
        if attempt > 0 {
            *retried += 1;
            if *retried <= MAX_RETRY_NOTES {
                notes.push(format!(
                    "subproblem {j}: solved on retry {attempt} ({what}) after: {last}"
                ));
            }
        }
        return Ok((SubSolution { k, p, y, sol }, ev, ip));
    }
    Err((last, ip))
}

/// Solve Problem 2 by Algorithm 2 (no progress reporting). `nominal` is the LQR design of
/// `problem`.
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &CcpSettings,
) -> Result<DesignResult, DesignError> {
    solve_with_progress(problem, nominal, lambda, settings, &mut |_| {})
}

/// Solve Problem 2 by Algorithm 2, calling `on_iteration` with each iteration's record (the
/// starting point `K*` first) as soon as it is known.
pub fn solve_with_progress(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &CcpSettings,
    on_iteration: &mut dyn FnMut(&IterationRecord),
) -> Result<DesignResult, DesignError> {
    solve_cancellable(problem, nominal, lambda, settings, on_iteration, None)
}

/// [`solve_with_progress`] that stops once `cancel` is set: before the next subproblem, or
/// at the conic solver's next interior-point iteration. The best feasible iterate so far (at
/// least `K*`) is returned with [`Status::Cancelled`].
pub fn solve_cancellable(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &CcpSettings,
    on_iteration: &mut dyn FnMut(&IterationRecord),
    cancel: Option<&CancelToken>,
) -> Result<DesignResult, DesignError> {
    let budget = Budget {
        cancel: cancel.cloned(),
        deadline: None,
    };
    solve_budgeted(problem, nominal, lambda, settings, on_iteration, &budget)
}

/// [`solve_cancellable`] under a [`Budget`]: it is checked before every subproblem, and each
/// subproblem's conic solve gets the time left as Clarabel's `time_limit` (and the token). When
/// it stops the run, the best feasible iterate so far (at least `K*`, always feasible) is
/// returned with [`Status::TimeLimit`] or [`Status::Cancelled`], its metrics recomputed.
pub fn solve_budgeted(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &CcpSettings,
    on_iteration: &mut dyn FnMut(&IterationRecord),
    budget: &Budget,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    settings.validate()?;
    let start = Instant::now();
    let ctx = Context::new(problem, nominal, lambda, settings.epsilon)?;
    let mut notes = Vec::new();
    let mut history: Vec<IterationRecord> = Vec::new();
    let mut push = |history: &mut Vec<IterationRecord>, ev: &Evaluated, trace_y: f64| {
        let rec = IterationRecord {
            iteration: history.len(),
            trace_y: Some(trace_y),
            t: ev.t,
            trace_winv: ev.trace_winv,
            gramian_eigenvalues: ev.gramian_eigenvalues.clone(),
            weps_eigenvalues: ev.weps_eigenvalues.clone(),
            lq_excess: ev.excess,
            feasible: ev.feasible,
            seconds: start.elapsed().as_secs_f64(),
        };
        on_iteration(&rec);
        history.push(rec);
    };

    // Remark 5: K_0 = K*, P_0 = P*, Y_0 = W_eps(K*)^-1.
    let e0 = ctx.evaluate(&nominal.k);
    let (Some(y0), true) = (e0.y.clone(), e0.feasible) else {
        return Err(DesignError::NominalGramian);
    };
    let mut lin = LinPoint {
        k: nominal.k.clone(),
        p: linalg::symmetrize(&nominal.p),
        y: y0.clone(),
    };
    let mut prev_trace_y = y0.trace();
    push(&mut history, &e0, prev_trace_y);
    let mut best = e0;
    let mut best_note: Option<String> = None;

    let mut ip_total = 0usize;
    let mut residuals = (None, None);
    let mut status = Status::MaxIterations;
    let mut ccp_iterations = 0usize;
    let mut inaccurate_noted = false;
    let mut retried = 0usize;
    for j in 1..=settings.max_iterations {
        if let Some(why) = budget.interrupted() {
            status = why.into();
            break;
        }
        let (sub, ev, ip) =
            match solve_subproblem(&ctx, settings, &lin, &mut notes, &mut retried, j, budget) {
                Ok(x) => x,
                Err((msg, ip)) => {
                    ip_total += ip;
                    if let Some(why) = budget.interrupted() {
                        status = why.into();
                        break;
                    }
                    if j == 1 {
                        return Err(DesignError::FirstSubproblem { reason: msg });
                    }
                    notes.push(format!(
                    "subproblem {j} failed after {} retries: {msg}; returning the best feasible \
                     iterate",
                    settings.retries
                ));
                    status = Status::SolverFailedAfterProgress;
                    break;
                }
            };
        ip_total += ip;
        ccp_iterations = j;
        residuals = (Some(sub.sol.primal_residual), Some(sub.sol.dual_residual));
        let trace_y = sub.y.trace();
        push(&mut history, &ev, trace_y);
        // Exact subproblems give tr(Y V^-1) <= T(K) (Y ⪯ W_eps(K)^-1); say when that fails.
        let ccp_objective = (&sub.y * &ctx.v_inv).trace();
        if !inaccurate_noted && ev.t.is_finite() && ccp_objective > ev.t * (1.0 + 1e-6) {
            inaccurate_noted = true;
            notes.push(format!(
                "from iteration {j} the subproblems are solved inaccurately: tr(Y V^-1) = \
                 {ccp_objective:.6e} exceeds T(K) = {:.6e} (the SDP's Y violates Y <= \
                 W_eps(K)^-1)",
                ev.t
            ));
        }

        // Best feasible iterate (repairing a hair-over-budget one).
        let repaired = if ev.feasible || ev.p.is_none() {
            None
        } else {
            ctx.pull_inside(&sub.k)
        };
        let candidate = if ev.feasible {
            Some(ev.clone())
        } else {
            repaired.as_ref().map(|(_, e)| e.clone())
        };
        if let Some(c) = candidate
            && c.t > best.t
        {
            best_note = repaired.as_ref().map(|(s, _)| {
                format!(
                    "the returned gain is iterate {j} pulled toward K* by s = {s} (excess \
                     {:.6e} > lambda before)",
                    ev.excess
                )
            });
            best = c;
        }

        // Next linearisation point.
        lin = if settings.relinearize_at_exact {
            let exact = if ev.feasible {
                Some(ev)
            } else {
                repaired.map(|(_, e)| e)
            };
            match exact {
                Some(Evaluated {
                    k,
                    p: Some(p),
                    y: Some(y),
                    ..
                }) => LinPoint { k, p, y },
                _ => {
                    notes.push(format!(
                        "iterate {j}: no feasible exact point; linearised at the SDP's (K, P, Y)"
                    ));
                    LinPoint {
                        k: sub.k,
                        p: sub.p,
                        y: sub.y,
                    }
                }
            }
        } else {
            LinPoint {
                k: sub.k,
                p: sub.p,
                y: sub.y,
            }
        };

        let change = (trace_y - prev_trace_y).abs();
        prev_trace_y = trace_y;
        let relative_ok = settings
            .relative_delta
            .is_some_and(|r| change < r * trace_y.abs());
        if change < settings.delta || relative_ok {
            status = Status::Converged;
            break;
        }
    }
    if status == Status::MaxIterations {
        notes.push(format!(
            "stopped at the iteration limit ({}) before |tr(Y_j - Y_j-1)| < delta = {:e}",
            settings.max_iterations, settings.delta
        ));
    }
    if status == Status::Cancelled {
        notes.push(format!(
            "cancelled after {ccp_iterations} CCP iterations; returning the best feasible iterate"
        ));
    }
    if status == Status::TimeLimit {
        notes.push(format!(
            "time limit reached after {ccp_iterations} CCP iterations; returning the best \
             feasible iterate (K* when no subproblem finished)"
        ));
    }
    if retried > MAX_RETRY_NOTES {
        notes.push(format!(
            "{retried} subproblems were solved only on a retry (the first {MAX_RETRY_NOTES} are \
             listed above)"
        ));
    }
    notes.push(format!(
        "{ccp_iterations} CCP iterations (solver.iterations counts interior-point iterations); \
         split {:?} (LMI1) / {:?} (LMI2)",
        settings.p_split, settings.split
    ));
    if let Some(n) = best_note {
        notes.push(n);
    }

    let metrics = metrics::evaluate(problem, nominal, &best.k, Some(settings.epsilon))?;
    let slack = lambda - metrics.lq_excess;
    if status == Status::Converged && !best.feasible {
        status = Status::NotCertified;
        notes.push(format!(
            "the result violates the constraint: slack {slack:.3e}"
        ));
    }
    Ok(DesignResult {
        objective: Objective::TraceInverse,
        method: Method::Ccp,
        lambda,
        status,
        constraint_slack: slack,
        dual_multiplier: None,
        solver: SolverInfo {
            iterations: ip_total,
            primal_residual: residuals.0,
            dual_residual: residuals.1,
            solve_seconds: start.elapsed().as_secs_f64(),
            riccati_solves: None,
        },
        metrics,
        history: Some(history),
        notes,
    })
}
