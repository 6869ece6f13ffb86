//! Problem 2 for a discrete-time plant by a convex-concave procedure: the discrete analogue of
//! the paper's Algorithm 2 (Lemma 4, eq. (17), Theorem 4), derived in `docs/discrete-time.md`,
//! section (d), and re-derived here.
//!
//! **Problem 2d.** Maximise `T(K) = tr(W_eps^-1 V^-1)` over Schur-stabilizing `K`
//! (`M = A + BK`) with `W_eps = M'W_eps M + G`, `G = C'C + eps I ≻ 0`, and the cost matrix
//! `P = M'PM + Q + K'RK` within budget, `tr((P - P*) V) <= lambda`. (A cross weight `N` is
//! eliminated before: `design::solve` hands this module the equivalent problem without it.)
//!
//! **Step 1, relax both equations** to `W ⪰ M'WM + G` and `P ⪰ M'PM + Q_K`. With `W ≻ 0`,
//! `W - M'WM ⪰ G ≻ 0` makes `M` Schur stable (discrete Lyapunov theorem), and then
//! `W - W_eps(K) = M'(W - W_eps(K))M + (W - M'WM - G)` is the Stein solution of a PSD right-hand
//! side, so `W ⪰ W_eps(K)`; likewise `P ⪰ P(K)`. So `Y = W^-1 ⪯ W_eps(K)^-1` gives
//! `tr(Y V^-1) <= T(K)` and the relaxed cost constraint bounds the true one.
//!
//! **Step 2, Schur complements.** With `Y ≻ 0`, `Y^-1 - G - M'Y^-1 M ⪰ 0` is
//! `[[Y^-1 - G, M'], [M, Y]] ⪰ 0`; with `P ≻ 0`, `R ≻ 0`, `P - Q - M'PM - K'RK ⪰ 0` is
//! `[[P - Q, M', K'], [M, P^-1, 0], [K, 0, R^-1]] ⪰ 0`. Both are linear in `(K, P, Y)` but for
//! one block, `Y^-1` or `P^-1`, on the diagonal.
//!
//! **Step 3, the convex majorant** (the role of Lemma 4's linearisation (17)). `X -> X^-1` is
//! operator convex on `X ≻ 0`, so its tangent at `X_j ≻ 0` is a global minorant:
//! `X^-1 ⪰ 2 X_j^-1 - X_j^-1 X X_j^-1`, the difference being
//! `(X_j^-1 X - I) X^-1 (X X_j^-1 - I) ⪰ 0`. Replacing `Y^-1` (and `P^-1`) by the tangent shrinks
//! the left-hand sides, so the LMIs with the tangents define a convex inner approximation of the
//! feasible set, exact at `(P_j, Y_j)`. Unlike the continuous case no DC split of a bilinear
//! term `M'P + PM` is needed: the discrete constraints are quadratic in `M` through a Schur
//! complement, not bilinear in `(M, P)`.
//!
//! **Scaling** (the whitened split of [`super::trace_inverse_ccp`], here exact). With
//! `S = Y_j^{1/2}`, `Y = S Y^ S`, and the congruence `diag(S, S^-1)`, the `Y`-LMI reads
//!
//! ```text
//! [[2I - Y^ - S G S,  M_y'],
//!  [M_y,              Y^  ]] ⪰ 0,        M_y = S^-1 (A + BK) S,
//! ```
//!
//! and with `R_p = P_j^{1/2}`, `P = R_p P^ R_p`, the congruence `diag(R_p^-1, R_p, I)`:
//!
//! ```text
//! [[P^ - R_p^-1 Q R_p^-1,  M_p',    R_p^-1 K'],
//!  [M_p,                   2I - P^, 0        ],
//!  [K R_p^-1,              0,       R^-1     ]] ⪰ 0,   M_p = R_p (A + BK) R_p^-1,
//! ```
//!
//! plus `<P^, R_p V R_p> - tr(P* V) <= lambda (1 - margin)`; maximise `<Y^, S V^-1 S>`. The
//! iterate is `Y^ = P^ = I`, every block is of order one however many decades `W_eps^-1` spans.
//!
//! **Step 4, the iteration.** Start at `K_0 = K*`, `P_0 = P*`, `Y_0 = W_eps(K*)^-1` (Remark 5).
//! Solve the subproblem, take its `K`, recompute `P(K)` and `W_eps(K)^-1` by Stein equations and
//! re-linearise there (so every linearisation point is exact). Because the previous point is
//! feasible for the next subproblem and `tr(Y V^-1) <= T(K)` for its answer,
//! `T(K_{j+1}) >= tr(Y_{j+1} V^-1) >= T(K_j)`: the true objective never decreases (up to the
//! conic solver's tolerance). Stop when `|tr(Y_{j+1}) - tr(Y_j)| < delta` (the paper's rule) or
//! its relative form. The feasible set is bounded (`K` by Lemma 1d, `P` by the budget,
//! `Y ⪯ G^-1` by Proposition 1d), so the convergence result the paper cites for Algorithm 2
//! (Lipp & Boyd) applies: the iterates approach a stationary point, not a certified global
//! optimum.
//!
//! **What is returned.** Every iterate's metrics are recomputed from its `K` (never read off
//! SDP variables); the result is the best feasible iterate (Schur stable,
//! `tr((P(K) - P*) V) <= lambda (1 + 1e-9)`); an iterate a hair over the budget is pulled toward
//! `K*` (`K* + s (K - K*)`). A subproblem the conic solver fails is retried with stronger
//! regularisation, then looser tolerances.

use super::ccp_common::{Evaluated, Fixed, Tally, pulled_note, sdp_ladder};
use super::check_positive;
use super::trace_inverse_ccp::CcpSettings;
use super::{DesignError, DesignResult, IterationRecord, Status};
use crate::Mat;
use crate::cancel::Budget;
use crate::linalg::{self, SteinSolver};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::sdp::{Block, MatExpr, Model, SdpSettings, Solution};
use std::time::Instant;

/// The fixed data of one run, with `R^ = R + B'P*B` (for Lemma 1d's excess) and `tr(P* V)`.
struct Context<'a> {
    fixed: Fixed<'a>,
    r_hat: Mat,
    trace_pstar_v: f64,
}

impl<'a> Context<'a> {
    fn new(fixed: Fixed<'a>) -> Self {
        let (problem, p_star) = (fixed.problem, &fixed.nominal.p);
        Self {
            r_hat: metrics::discrete_r_hat(problem, p_star),
            trace_pstar_v: (p_star * &problem.v).trace(),
            fixed,
        }
    }

    /// Evaluate a gain by Stein equations: `P(K)` (through `P~`, identity (I2), without
    /// cancellation), `W`, `W_eps` and `Y = W_eps^-1` (kept exactly symmetric: it is the next
    /// linearisation point).
    fn evaluate(&self, k: &Mat) -> Evaluated {
        let f = &self.fixed;
        let pr = f.problem;
        let m = &pr.a + &pr.b * k;
        let Ok((fwd, adj)) = SteinSolver::pair(&m) else {
            return Evaluated::unstable(k);
        };
        if !fwd.is_schur_stable() {
            return Evaluated::unstable(k);
        }
        let rhs = metrics::lemma1_rhs(k, &f.nominal.k, &self.r_hat);
        let (Ok(pt), Ok(w), Ok(we)) = (adj.solve(&rhs), adj.solve(&f.ctc), adj.solve(&f.g_eps))
        else {
            return Evaluated::unstable(k);
        };
        let Some(y) = linalg::psd::spd_inverse(&linalg::symmetrize(&we.x)) else {
            return Evaluated::unstable(k);
        };
        Evaluated::stable(f, k, [&pt.x, &w.x, &we.x], y, true)
    }

    /// [`Fixed::pull_inside`] by this run's evaluation.
    fn pull_inside(&self, k: &Mat) -> Option<(f64, Evaluated)> {
        self.fixed.pull_inside(k, |k| self.evaluate(k))
    }
}

/// `X^{1/2}` and its inverse for the congruence of the module docs; `X` is regularised by
/// `1e-12 tr(X) / n` when it is numerically singular (the tangent at any `X_j ≻ 0` is still a
/// minorant, only no longer exact at the iterate).
fn root_pair(x: &Mat) -> Option<(Mat, Mat)> {
    let n = x.nrows();
    let ev = linalg::sym_eigenvalues(x);
    let (max, min) = (ev.first().copied()?, ev.last().copied()?);
    let x = if min > 1e-12 * max {
        x.clone()
    } else {
        x + Mat::identity(n, n) * (1e-12 * x.trace().abs() / n as f64).max(f64::MIN_POSITIVE)
    };
    let s = linalg::sym_sqrt(&x);
    let s_inv = linalg::psd::spd_inverse(&s)?;
    Some((s, s_inv))
}

/// One subproblem's answer (`K` and `tr(Y V^-1)` of the SDP's `Y`).
struct SubSolution {
    k: Mat,
    ccp_objective: f64,
    sol: Solution,
}

/// Build and solve the subproblem of the module docs at the exact point `(K_j, P_j, Y_j)`.
fn subproblem(
    ctx: &Context<'_>,
    p_j: &Mat,
    y_j: &Mat,
    margin: f64,
    settings: &SdpSettings,
    budget: &Budget,
) -> Result<SubSolution, String> {
    let pr = ctx.fixed.problem;
    let (n, m) = (pr.n(), pr.m());
    let sdp = |e: crate::sdp::SdpError| e.to_string();
    let (s, s_inv) = root_pair(y_j).ok_or("Y_j is not positive definite")?;
    let (rp, rp_inv) = root_pair(p_j).ok_or("P_j is not positive definite")?;
    let eye = Mat::identity(n, n);
    let mut model = Model::new();
    let kv = model.mat_var(m, n);
    let pv = model.sym_var(n);
    let yv = model.sym_var(n);
    let (ke, pe, ye) = (kv.expr(), pv.expr(), yv.expr());

    // Y-LMI: [[2I - Y^ - S G S, M_y'], [M_y, Y^]] ⪰ 0, M_y = S^-1 (A + BK) S.
    let my = (&(&s_inv * &pr.b) * &ke).right_mul(&s) + &(&s_inv * &pr.a * &s);
    let my_t = my.transpose();
    let top_y = (-&ye).add_const(
        &linalg::symmetrize(&(&eye * 2.0 - &s * &ctx.fixed.g_eps * &s)),
        1.0,
    );
    let lmi_y = MatExpr::block(&[
        &[Block::Expr(&top_y), Block::Expr(&my_t)],
        &[Block::Expr(&my), Block::Expr(&ye)],
    ]);
    model.psd(&lmi_y).map_err(sdp)?;

    // P-LMI: [[P^ - Q^, M_p', K^'], [M_p, 2I - P^, 0], [K^, 0, R^-1]] ⪰ 0,
    // M_p = R_p (A + BK) R_p^-1, K^ = K R_p^-1, Q^ = R_p^-1 Q R_p^-1.
    let mp = (&(&rp * &pr.b) * &ke).right_mul(&rp_inv) + &(&rp * &pr.a * &rp_inv);
    let mp_t = mp.transpose();
    let khat = ke.right_mul(&rp_inv);
    let khat_t = khat.transpose();
    let top_p = pe.add_const(
        &linalg::symmetrize(&(&rp_inv * &ctx.fixed.q * &rp_inv)),
        -1.0,
    );
    let mid_p = (-&pe).add_const(&(&eye * 2.0), 1.0);
    let r_inv = linalg::symmetrize(&ctx.fixed.r_inv);
    let lmi_p = MatExpr::block(&[
        &[
            Block::Expr(&top_p),
            Block::Expr(&mp_t),
            Block::Expr(&khat_t),
        ],
        &[Block::Expr(&mp), Block::Expr(&mid_p), Block::Zero],
        &[Block::Expr(&khat), Block::Zero, Block::Const(&r_inv)],
    ]);
    model.psd(&lmi_p).map_err(sdp)?;

    // tr((P - P*) V) <= lambda (1 - margin); maximise tr(Y V^-1).
    let excess = pe.dot(&linalg::symmetrize(&(&rp * &pr.v * &rp))) - ctx.trace_pstar_v;
    model
        .less_eq(excess, ctx.fixed.lambda * (1.0 - margin))
        .map_err(sdp)?;
    let weight = linalg::symmetrize(&(&s * &ctx.fixed.v_inv * &s));
    model.maximise(ye.dot(&weight)).map_err(sdp)?;
    let sol = model
        .solve_cancellable(&budget.sdp_settings(settings), budget.token())
        .map_err(sdp)?;
    let k = sol.matrix(&kv);
    let y = linalg::symmetrize(&(&s * sol.matrix(&yv) * &s));
    if !(sol.status.is_solved() && linalg::dense::is_finite(&k) && linalg::dense::is_finite(&y)) {
        return Err(format!(
            "status {} after {} interior-point iterations (primal residual {:.2e}, dual residual \
             {:.2e})",
            sol.status, sol.iterations, sol.primal_residual, sol.dual_residual
        ));
    }
    Ok(SubSolution {
        k,
        ccp_objective: (&y * &ctx.fixed.v_inv).trace(),
        sol,
    })
}

/// Solve one subproblem down the retry ladder; an answer is accepted when, recomputed from its
/// `K`, `A + BK` is Schur stable, the excess is within `lambda (1 + tol)` and
/// `tr(Y V^-1) <= T(K) (1 + tol)` (`tol` = [`CcpSettings::acceptance_tolerance`]).
fn solve_subproblem(
    ctx: &Context<'_>,
    settings: &CcpSettings,
    lin: &Evaluated,
    notes: &mut Vec<String>,
    j: usize,
    budget: &Budget,
) -> Result<(SubSolution, Evaluated, usize), (String, usize)> {
    let (Some(p_j), Some(y_j)) = (&lin.p, &lin.y) else {
        return Err(("the linearisation point is not Schur stable".into(), 0));
    };
    let tol = settings.acceptance_tolerance;
    let mut ip = 0usize;
    let mut last = String::new();
    for (attempt, (s, what)) in sdp_ladder(settings).into_iter().enumerate() {
        if let Some(why) = budget.interrupted() {
            return Err((format!("{why:?}"), ip));
        }
        let sub = match subproblem(ctx, p_j, y_j, settings.constraint_margin, &s, budget) {
            Ok(sub) => sub,
            Err(e) => {
                last = e;
                continue;
            }
        };
        ip += sub.sol.iterations as usize;
        let ev = ctx.evaluate(&sub.k);
        let unstable = "A + BK is not Schur stable";
        if let Some(why) = ctx.fixed.defect(&ev, sub.ccp_objective, tol, unstable) {
            last = format!(
                "status {} but the answer is inaccurate: {why}",
                sub.sol.status
            );
            continue;
        }
        if attempt > 0 {
            notes.push(format!(
                "subproblem {j}: solved on retry {attempt} ({what}) after: {last}"
            ));
        }
        return Ok((sub, ev, ip));
    }
    Err((last, ip))
}

/// Solve Problem 2 of a discrete-time plant (without a cross weight) by the CCP of the module
/// docs. Of `settings`, the split and re-linearisation choices of the continuous Algorithm 2 do
/// not apply (the discrete subproblem is always whitened and re-linearised at the exact point).
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &CcpSettings,
) -> Result<DesignResult, DesignError> {
    solve_budgeted(
        problem,
        nominal,
        lambda,
        settings,
        &mut |_| {},
        &Budget::default(),
    )
}

/// [`solve`] with progress reporting (each iteration's record, `K*` first) under a [`Budget`]
/// (cancellation and a deadline, checked before each subproblem and inside the conic solver):
/// the best feasible iterate so far is then returned with [`Status::Cancelled`] or
/// [`Status::TimeLimit`].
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
    let mut notes = vec![format!(
        "{}: the discrete convex-concave procedure of docs/discrete-time.md (d) \
         (src/design/discrete_ccp.rs; the analogue of Algorithm 2)",
        problem.time_domain.describe()
    )];
    let mut history: Vec<IterationRecord> = Vec::new();
    let mut push = |history: &mut Vec<IterationRecord>, ev: &Evaluated| {
        let trace_y = ev.y.as_ref().map(|y| y.trace());
        let rec = ev.record(history.len(), trace_y, start.elapsed().as_secs_f64());
        on_iteration(&rec);
        history.push(rec);
    };

    let e0 = ctx.evaluate(&nominal.k);
    if e0.y.is_none() || !e0.feasible {
        return Err(DesignError::NominalGramian);
    }
    push(&mut history, &e0);
    let mut lin = e0.clone();
    let mut best = e0;
    let mut best_note: Option<String> = None;
    let mut tally = Tally::new();
    for j in 1..=settings.max_iterations {
        if let Some(why) = budget.interrupted() {
            tally.status = why.into();
            break;
        }
        let (sub, ev, ip) = match solve_subproblem(&ctx, settings, &lin, &mut notes, j, budget) {
            Ok(x) => x,
            Err(failure) => {
                tally.failed(j, failure, budget, &mut notes, |msg| {
                    format!("subproblem {j} failed: {msg}; returning the best feasible iterate")
                })?;
                break;
            }
        };
        tally.solved(j, ip, &sub.sol);
        // A hair over the budget: pull toward K* (the next point must be feasible).
        let (next, pulled) = if ev.feasible {
            (ev, None)
        } else {
            match ctx.pull_inside(&ev.k) {
                Some((s, e)) => (e, Some((s, ev.excess))),
                None => {
                    notes.push(format!(
                        "iterate {j} exceeds the budget (excess {:.6e}) and no point toward K* \
                         is feasible; returning the best feasible iterate",
                        ev.excess
                    ));
                    tally.status = Status::SolverFailedAfterProgress;
                    break;
                }
            }
        };
        push(&mut history, &next);
        let change = match (&next.y, &lin.y) {
            (Some(y1), Some(y0)) => (y1.trace() - y0.trace()).abs(),
            _ => f64::INFINITY,
        };
        let trace_y = next.y.as_ref().map_or(f64::NAN, |y| y.trace());
        if next.t > best.t {
            best_note = pulled.map(|(s, excess)| pulled_note(j, s, excess));
            best = next.clone();
        }
        lin = next;
        if settings.converged(change, trace_y) {
            tally.status = Status::Converged;
            break;
        }
    }
    tally.stop_notes(settings, &mut notes);
    let ccp_iterations = tally.ccp_iterations;
    notes.push(format!(
        "{ccp_iterations} CCP iterations (solver.iterations counts interior-point iterations); \
         T = {:.9e}, T(K*) = {:.9e}",
        best.t,
        history.first().map_or(f64::NAN, |h| h.t)
    ));
    if let Some(n) = best_note {
        notes.push(n);
    }
    tally.result(&ctx.fixed, settings, &best, history, notes, start)
}
