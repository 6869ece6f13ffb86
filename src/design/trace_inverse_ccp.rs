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

use super::ccp_common::{Evaluated, Fixed, Tally, pulled_note, sdp_ladder};
use super::{Budget, CancelToken, check_positive};
use super::{DesignError, DesignResult, IterationRecord, Status};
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

/// The fixed data of one run, and `G^{1/2}` for LMI2.
struct Context<'a> {
    fixed: Fixed<'a>,
    g_sqrt: Mat,
}

impl<'a> Context<'a> {
    fn new(fixed: Fixed<'a>) -> Self {
        let g_sqrt = linalg::sym_sqrt(&fixed.g_eps);
        Self { fixed, g_sqrt }
    }

    /// Evaluate a gain: `P(K)` (through Lemma 1's `P~`, without cancellation), `W`, `W_eps`.
    fn evaluate(&self, k: &Mat) -> Evaluated {
        let f = &self.fixed;
        let pr = f.problem;
        let Ok((m, _)) = metrics::stabilizing_closed_loop(&pr.a, &pr.b, k) else {
            return Evaluated::unstable(k);
        };
        let Ok(solver) = LyapunovSolver::adjoint(&m) else {
            return Evaluated::unstable(k);
        };
        let rhs = metrics::lemma1_rhs(k, &f.nominal.k, &pr.r);
        let (Ok(pt), Ok(w), Ok(we)) = (
            solver.solve(&rhs),
            solver.solve(&f.ctc),
            solver.solve(&f.g_eps),
        ) else {
            return Evaluated::unstable(k);
        };
        let Some(y) = linalg::psd::spd_inverse(&we.x) else {
            return Evaluated::unstable(k);
        };
        Evaluated::stable(f, k, [&pt.x, &w.x, &we.x], y, false)
    }

    /// [`Fixed::pull_inside`] by this run's evaluation.
    fn pull_inside(&self, k: &Mat) -> Option<(f64, Evaluated)> {
        self.fixed.pull_inside(k, |k| self.evaluate(k))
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

/// The pieces of the linearised split of one LMI of (17) in whitened variables: with the
/// congruence `L (.) R` of the closed loop (`L = Sp`, `R = Sp^-1` for LMI1; `L = Sy^-1`,
/// `R = Sy` for LMI2), the closed loop `M^ = L (A + BK) R` (an expression in `K`),
/// `G_j = M^_j - X^_j` at the iterate, and `D = L B (K - K_j) R - (X^ - X^_j)`, for the
/// whitened variable `X^` (`P^` or `Y^`) and its value `X^_j` at the iterate. `ke` is `K`,
/// `dkk` is `K - K_j`, `mj` is `M_j = A + B K_j`.
fn split_pieces(
    pr: &Problem,
    (l, r): (&Mat, &Mat),
    (ke, dkk): (&MatExpr, &MatExpr),
    mj: &Mat,
    (x_hat, x_hat_j): (&MatExpr, &Mat),
) -> (MatExpr, Mat, MatExpr) {
    let lb = l * &pr.b;
    let m_hat = (&lb * ke).right_mul(r) + &(l * &pr.a * r);
    let g_j = &(l * mj * r) - x_hat_j;
    let d = (&lb * dkk).right_mul(r) - (x_hat - x_hat_j);
    (m_hat, g_j, d)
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
    let pr = ctx.fixed.problem;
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
    let spi = &wp.s_inv;
    let pj = wp.whiten(&lin.p);
    let (mp, gj, d) = split_pieces(pr, (&wp.s, spi), (&ke, &dkk), &mj, (&pe, &pj));
    let gtd = d.left_mul(&gj.transpose());
    let lj = (&gtd + gtd.transpose()) * 0.5;
    let q_hat = wp.whiten(&ctx.fixed.q);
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
    let neg_rinv = linalg::symmetrize(&(-&ctx.fixed.r_inv));
    let lmi1 = MatExpr::block(&[
        &[Block::Expr(&top), Block::Expr(&kt), Block::Expr(&f1t)],
        &[Block::Expr(&khat), Block::Const(&neg_rinv), Block::Zero],
        &[Block::Expr(&f1), Block::Zero, Block::Identity(-1.0)],
    ]);
    model.nsd(&lmi1).map_err(sdp)?;

    // LMI2 in Y^: [[-L'_j, Y^ G^{1/2}, F2], [G^{1/2} Y^, -I, 0], [F2', 0, -I]] ⪯ 0,
    // F2 = (M_y + Y^)/sqrt 2, L'_j = (H_j H_j' + H_j E' + E H_j')/2, H_j = M_y,j - Y^_j,
    // E = Sy^-1 B (K - K_j) Sy - (Y^ - Y^_j).
    let yj = wy.whiten(&lin.y);
    let (my, hj, e) = split_pieces(pr, (&wy.s_inv, &wy.s), (&ke, &dkk), &mj, (&ye, &yj));
    let he = e.transpose().left_mul(&hj);
    let lpj = (&he + he.transpose()) * 0.5;
    let top2 = (-&lpj).add_const(&linalg::symmetrize(&(&hj * hj.transpose() * -0.5)), 1.0);
    let g_sqrt = if wy.s == Mat::identity(n, n) {
        ctx.g_sqrt.clone()
    } else {
        linalg::sym_sqrt(&wy.unwhiten(&ctx.fixed.g_eps))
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
    let excess = pe.dot(&wp.unwhiten(&pr.v)) - (&ctx.fixed.nominal.p * &pr.v).trace();
    model
        .less_eq(excess, ctx.fixed.lambda * (1.0 - margin))
        .map_err(sdp)?;
    model.psd(&pe).map_err(sdp)?;
    model.psd(&ye).map_err(sdp)?;
    model
        .maximise(ye.dot(&wy.unwhiten(&ctx.fixed.v_inv)))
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

/// One attempt of the retry ladder: solver settings and the splits to use. The ladder of
/// [`sdp_ladder`] in the given splits; then, as a third retry, the subproblem rescaled by the
/// whitened split (unless it is already in use): another convex majorant that is tight at the
/// same point, with every direction of `P` and `Y` balanced.
fn attempts(settings: &CcpSettings) -> Vec<(SdpSettings, Split, Split, &'static str)> {
    let (sp, sy) = (settings.p_split, settings.split);
    let mut out: Vec<_> = sdp_ladder(settings)
        .into_iter()
        .map(|(s, what)| (s, sp, sy, what))
        .collect();
    if settings.retries >= 3 && (sp, sy) != (Split::Whitened, Split::Whitened) {
        let mut r = settings.sdp.clone();
        r.max_iter = r.max_iter.max(400);
        out.push((
            r,
            Split::Whitened,
            Split::Whitened,
            "rescaled (whitened split)",
        ));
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
        let ccp_objective = (&y * &ctx.fixed.v_inv).trace();
        if let Some(why) = ctx
            .fixed
            .defect(&ev, ccp_objective, tol, "A + BK is not Hurwitz")
        {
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
    let ctx = Context::new(Fixed::new(problem, nominal, lambda, settings)?);
    let mut notes = Vec::new();
    let mut history: Vec<IterationRecord> = Vec::new();
    let mut push = |history: &mut Vec<IterationRecord>, ev: &Evaluated, trace_y: f64| {
        let rec = ev.record(history.len(), Some(trace_y), start.elapsed().as_secs_f64());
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

    let mut tally = Tally::new();
    let mut inaccurate_noted = false;
    let mut retried = 0usize;
    for j in 1..=settings.max_iterations {
        if let Some(why) = budget.interrupted() {
            tally.status = why.into();
            break;
        }
        let (sub, ev, ip) =
            match solve_subproblem(&ctx, settings, &lin, &mut notes, &mut retried, j, budget) {
                Ok(x) => x,
                Err(failure) => {
                    tally.failed(j, failure, budget, &mut notes, |msg| {
                        format!(
                            "subproblem {j} failed after {} retries: {msg}; returning the best \
                             feasible iterate",
                            settings.retries
                        )
                    })?;
                    break;
                }
            };
        tally.solved(j, ip, &sub.sol);
        let trace_y = sub.y.trace();
        push(&mut history, &ev, trace_y);
        // Exact subproblems give tr(Y V^-1) <= T(K) (Y ⪯ W_eps(K)^-1); say when that fails.
        let ccp_objective = (&sub.y * &ctx.fixed.v_inv).trace();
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
            best_note = repaired
                .as_ref()
                .map(|(s, _)| pulled_note(j, *s, ev.excess));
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
        if settings.converged(change, trace_y) {
            tally.status = Status::Converged;
            break;
        }
    }
    tally.stop_notes(settings, &mut notes);
    if retried > MAX_RETRY_NOTES {
        notes.push(format!(
            "{retried} subproblems were solved only on a retry (the first {MAX_RETRY_NOTES} are \
             listed above)"
        ));
    }
    let ccp_iterations = tally.ccp_iterations;
    notes.push(format!(
        "{ccp_iterations} CCP iterations (solver.iterations counts interior-point iterations); \
         split {:?} (LMI1) / {:?} (LMI2)",
        settings.p_split, settings.split
    ));
    if let Some(n) = best_note {
        notes.push(n);
    }

    tally.result(&ctx.fixed, settings, &best, history, notes, start)
}
