//! The paper's qualitative findings of Section V, each checked on our numbers: a claim, whether
//! it holds, and the numbers behind the verdict. Every finding has a stable [`Finding::id`] so
//! that tests and readers of `results.json` can refer to it.
//!
//! - [`intuitive_findings`]: Section V-A on the intuitive example (TeX lines 586–593);
//! - [`figure1_findings`]: the discussion of Figure 1 (TeX line 595);
//! - [`admire_findings`]: Table I (TeX lines 643–646);
//! - [`figure3_findings`]: Figure 3 (TeX line 643);
//! - [`figure4_findings`]: Figure 4 (TeX line 680).
//!
//! The paper's ADMIRE model is not public, so on `examples/admire.toml` some ADMIRE findings do
//! not hold; `docs/table1.md` and `tests/reproduce.rs` list which and why.

use super::figure4::SimulationRecord;
use super::intuitive::{self, IntuitiveResults};
use crate::design::IterationRecord;
use crate::metrics::GainMetrics;
use crate::paper;
use crate::report::format::{sig, subscript};
use crate::sweep::SweepReport;
use serde::Serialize;

/// A checked qualitative finding.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// Stable identifier, e.g. `alg2_smallest_eigenvalue_down`.
    pub id: String,
    /// The claim.
    pub claim: String,
    /// Whether our numbers support it.
    pub holds: bool,
    /// The numbers.
    pub evidence: String,
}

impl Finding {
    fn new(id: &str, claim: impl Into<String>, holds: bool, evidence: String) -> Finding {
        Finding {
            id: id.to_string(),
            claim: claim.into(),
            holds,
            evidence,
        }
    }
}

/// The index of the first largest entry of `v` (0 when empty).
fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |acc, (i, x)| {
            if *x > acc.1 { (i, *x) } else { acc }
        })
        .0
}

fn last(v: &[f64]) -> f64 {
    v.last().copied().unwrap_or(f64::NAN)
}

/// Relative slack of "at least as good as the paper's printed gain": that gain is rounded to 4
/// decimals, which moves its cost off the constraint (see `paper_gain_lq_excess`).
pub const PAPER_GAIN_SLACK: f64 = 1e-3;

/// Section V-A: the intuitive example's closed loops against the paper's printed matrices, the
/// decoupling of `x_1` from `x_2` as `lambda` grows, and the trade-off itself.
pub fn intuitive_findings(r: &IntuitiveResults) -> Vec<Finding> {
    let mut out = Vec::new();
    let tol = sig(paper::MATRIX_TOLERANCE, 1);
    let matrix = |lambda: Option<f64>| r.matrices.iter().find(|m| m.lambda == lambda);
    if let Some(m) = matrix(None) {
        out.push(Finding::new(
            "intuitive_nominal_matrix",
            format!("A + BK* is the paper's matrix to its printed 4 decimals (within {tol})"),
            m.within_tolerance,
            format!("max |difference| = {:.1e}", m.max_abs_difference),
        ));
    }
    if let Some(m) = matrix(Some(0.01)) {
        out.push(Finding::new(
            "intuitive_lambda_001_matrix",
            format!("λ = 0.01: Algorithm 2's A + BK̂ is the paper's matrix (within {tol})"),
            m.within_tolerance,
            format!("max |difference| = {:.1e}", m.max_abs_difference),
        ));
    }
    if let Some(t) = r.t.iter().find(|t| t.lambda == 0.1) {
        out.push(Finding::new(
            "intuitive_lambda_01_objective",
            format!(
                "λ = 0.1: Algorithm 2 reaches the objective T of the paper's printed gain (within \
                 {}%; T is flat along a ridge of gains, so the matrices are compared through T)",
                100.0 * PAPER_GAIN_SLACK
            ),
            t.ccp >= t.paper_gain * (1.0 - PAPER_GAIN_SLACK),
            format!(
                "T: ours {}, the paper's gain {} (its excess {} for λ = 0.1), brute-force optimum {}",
                sig(t.ccp, 6),
                sig(t.paper_gain, 6),
                sig(t.paper_gain_lq_excess, 4),
                t.brute_force.map_or("—".into(), |v| sig(v, 6))
            ),
        ));
    }
    let d001 = r.design(intuitive::CCP_001);
    let d01 = r.design(intuitive::CCP_01);
    if let (Some(a), Some(b)) = (d001, d01) {
        let m12 = |m: &GainMetrics| m.closed_loop[(0, 1)];
        let (e0, e1, e2) = (m12(&r.nominal), m12(&a.metrics), m12(&b.metrics));
        out.push(Finding::new(
            "intuitive_decoupling",
            "As λ grows, A + BK̂ decouples x₁ from x₂: its upper-right entry falls towards 0 \
             (the paper: 0.3095 → 0.1905 → −0.0018, below 1% of K*'s at λ = 0.1)",
            e0.abs() > e1.abs() && e1.abs() > e2.abs() && e2.abs() <= 0.01 * e0.abs(),
            format!(
                "(A + BK)₁₂: K* {}, λ = 0.01 {}, λ = 0.1 {}",
                sig(e0, 4),
                sig(e1, 4),
                sig(e2, 4)
            ),
        ));
        let t = |m: &GainMetrics| m.trace_weps_inv_vinv.unwrap_or(f64::NAN);
        let (t0, t1, t2) = (t(&r.nominal), t(&a.metrics), t(&b.metrics));
        let within =
            |d: &crate::design::DesignResult| d.metrics.lq_excess <= d.lambda * (1.0 + 1e-9);
        out.push(Finding::new(
            "intuitive_tradeoff",
            "The designs stay within λ of the optimal cost while the pair gets harder to \
             observe as λ grows (T = tr(W_ε⁻¹V⁻¹) increases)",
            within(a) && within(b) && t0 < t1 && t1 < t2,
            format!(
                "excess {} (λ = 0.01), {} (λ = 0.1); T: K* {}, λ = 0.01 {}, λ = 0.1 {}",
                sig(a.metrics.lq_excess, 4),
                sig(b.metrics.lq_excess, 4),
                sig(t0, 4),
                sig(t1, 4),
                sig(t2, 6)
            ),
        ));
    }
    out
}

/// The discussion of Figure 1 (TeX line 595): the bounds of Section III hold on every design,
/// they are tighter for Problem 1 than for Problem 2, and the payoffs of the two problems behave
/// oppositely in `lambda`.
/// `nominal` is `K*`'s metrics (with the sweep's `epsilon`), the origin of the payoffs.
pub fn figure1_findings(s: &SweepReport, nominal: &GainMetrics) -> Vec<Finding> {
    let holds =
        |sel: &dyn Fn(&crate::sweep::SweepPoint) -> Option<&crate::sweep::ObjectiveOutcome>| {
            s.points.iter().all(|p| {
                sel(p).is_none_or(|o| o.bound_holds == Some(true) && o.lemma1_holds == Some(true))
            })
        };
    let holds1 = holds(&|p| p.trace.as_ref());
    let holds2 = holds(&|p| p.trace_inverse.as_ref());
    let ratio1: Vec<f64> = s
        .points
        .iter()
        .filter_map(|p| p.j1.map(|j| p.trace_lower_bound / j))
        .collect();
    let ratio2: Vec<f64> = s
        .points
        .iter()
        .filter_map(|p| p.t.map(|t| t / p.proposition1_bound))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let range = |what: &str, v: &[f64]| {
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = v.iter().copied().fold(0.0, f64::max);
        format!("{what} between {} and {}", sig(min, 3), sig(max, 3))
    };
    let mut out = vec![
        Finding::new(
            "fig1_bounds_problem1",
            "The lower bounds are correct: Theorem 2.1 and Lemma 1 hold on every Problem 1 design",
            holds1,
            range("bound / J₁", &ratio1),
        ),
        Finding::new(
            "fig1_bounds_problem2",
            "…and Theorem 2.2, Proposition 1 and Lemma 1 hold on every Problem 2 design",
            holds2,
            range("T / Proposition 1 bound", &ratio2),
        ),
        Finding::new(
            "fig1_tighter_for_problem1",
            "The bounds are tighter for Problem 1 than for Problem 2 (mean bound/value ratio \
             closer to 1)",
            mean(&ratio1) > mean(&ratio2),
            format!(
                "mean bound/J₁ = {}, mean T/bound = {}",
                sig(mean(&ratio1), 3),
                sig(mean(&ratio2), 3)
            ),
        ),
    ];
    out.extend(payoff_findings(s, nominal));
    out
}

/// Tolerance of the monotonicity of a payoff's growth rate: Algorithm 2 stops at a tolerance
/// `delta` that leaves `T` about `1e-3` relative off its limit, i.e. a few `1e-3` in a growth
/// rate over a quarter decade of `lambda`.
pub const GROWTH_RATE_TOLERANCE: f64 = 0.01;

/// Growth rates `d ln(payoff) / d ln(lambda)` between consecutive points `(lambda, payoff)` with
/// a positive payoff.
fn growth_rates(points: &[(f64, f64)]) -> Vec<f64> {
    points
        .windows(2)
        .map(|w| (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln())
        .collect()
}

fn fmt_rates(r: &[f64]) -> String {
    r.iter()
        .map(|x| format!("{x:.2}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The payoffs of Figure 1 (TeX line 595): "when minimizing the trace of the observability
/// Gramian, smaller performance trade-offs yield a larger payoff ... when maximizing the trace of
/// the Gramian's inverse, the payoff is steeper when the performance trade-off becomes larger".
/// The payoff is `J_1(K*) - J_1(lambda)` and `T(lambda) - T(K*)`, its steepness the growth rate
/// per decade of `lambda`, `d ln(payoff) / d ln(lambda)` (1 for a payoff proportional to
/// `lambda`): Problem 1's must fall as `lambda` grows, Problem 2's rise, up to the point where
/// `T` reaches its cap (99% of its largest value on the sweep: the pair is unobservable up to
/// the regularisation `epsilon`, and `T` cannot grow further).
fn payoff_findings(s: &SweepReport, nominal: &GainMetrics) -> Vec<Finding> {
    let mut out = Vec::new();
    let j1_star = nominal.trace_wv;
    let t_star = nominal.trace_weps_inv_vinv.unwrap_or(f64::NAN);
    let j1: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter_map(|p| p.j1.map(|j| (p.lambda, j1_star - j)))
        .filter(|(_, pay)| *pay > 0.0)
        .collect();
    let r1 = growth_rates(&j1);
    if r1.len() >= 2 {
        let holds =
            r1.windows(2).all(|w| w[1] <= w[0] + GROWTH_RATE_TOLERANCE) && r1[r1.len() - 1] < r1[0];
        out.push(Finding::new(
            "fig1_problem1_diminishing_payoff",
            "Problem 1: smaller trade-offs yield a larger payoff — J₁(K*) − J₁(λ) grows ever more \
             slowly with λ (its growth rate per decade of λ falls)",
            holds,
            format!("growth rates d ln(payoff) / d ln λ: {}", fmt_rates(&r1)),
        ));
    }
    let t_max = s
        .points
        .iter()
        .filter_map(|p| p.t)
        .fold(f64::NEG_INFINITY, f64::max);
    // Up to and including the first point at the cap.
    let mut t: Vec<(f64, f64)> = Vec::new();
    for p in &s.points {
        let Some(v) = p.t else { continue };
        if v - t_star > 0.0 {
            t.push((p.lambda, v - t_star));
        }
        if v >= 0.99 * t_max {
            break;
        }
    }
    let r2 = growth_rates(&t);
    if r2.len() >= 2 {
        let holds =
            r2.windows(2).all(|w| w[1] >= w[0] - GROWTH_RATE_TOLERANCE) && r2[r2.len() - 1] > r2[0];
        out.push(Finding::new(
            "fig1_problem2_steeper_payoff",
            "Problem 2: the payoff is steeper when the trade-off is larger — T(λ) − T(K*) grows \
             ever faster with λ (its growth rate per decade of λ rises) until T reaches its cap \
             (the pair unobservable up to ε)",
            holds,
            format!(
                "growth rates d ln(payoff) / d ln λ up to λ = {} (T = {}, 99% of its largest \
                 value {}): {}",
                t.last().map_or("—".into(), |x| sig(x.0, 3)),
                t.last().map_or("—".into(), |x| sig(x.1 + t_star, 6)),
                sig(t_max, 6),
                fmt_rates(&r2)
            ),
        ));
    }
    out
}

/// Table I (TeX lines 643–646): what Algorithm 1 and Algorithm 2 (and the gradient method, which
/// solves the same Problem 2) do to the eigenvalues of `W`, from `K*`'s.
pub fn admire_findings(
    nom: &GainMetrics,
    a1: Option<&GainMetrics>,
    a2: Option<&GainMetrics>,
    grad: Option<&GainMetrics>,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let n0 = &nom.gramian_eigenvalues;
    if let Some(a1) = a1 {
        let e1 = &a1.gramian_eigenvalues;
        let drops: Vec<f64> = n0.iter().zip(e1).map(|(a, b)| a - b).collect();
        let total = nom.trace_w - a1.trace_w;
        let top2: f64 = drops.iter().take(2).sum();
        out.push(Finding::new(
            "alg1_larger_eigenvalues",
            "Alg. 1 lowers tr(W) mostly through the larger eigenvalues (λ₁, λ₂ account for more \
             than half of the decrease)",
            total > 0.0 && top2 > 0.5 * total,
            format!(
                "tr(W): {} → {} (−{}); decrease of λ₁ + λ₂ = {} ({:.0}% of it)",
                sig(nom.trace_w, 4),
                sig(a1.trace_w, 4),
                sig(total, 3),
                sig(top2, 3),
                100.0 * top2 / total
            ),
        ));
        let rel5 = (last(e1) - last(n0)).abs() / last(n0);
        out.push(Finding::new(
            "alg1_smallest_unchanged",
            "Alg. 1 leaves the smallest eigenvalue λ₅ nearly unchanged (within 10%; the paper: \
             0.00180 → 0.00180)",
            rel5 <= 0.1,
            format!(
                "λ₅: {} → {} ({:+.1}%)",
                sig(last(n0), 3),
                sig(last(e1), 3),
                100.0 * (last(e1) / last(n0) - 1.0)
            ),
        ));
        let rel: Vec<f64> = n0.iter().zip(e1).map(|(a, b)| (a - b) / a).collect();
        let significant: Vec<usize> = rel
            .iter()
            .enumerate()
            .filter(|(_, r)| **r > 0.2)
            .map(|(i, _)| i + 1)
            .collect();
        out.push(Finding::new(
            "alg1_only_l2_l4",
            "Alg. 1: only λ₂ and λ₄ fall significantly (by more than 20%; the paper: −65%, \
             −27%, the others ≤ 5%)",
            significant == vec![2, 4],
            format!(
                "relative decreases {}",
                rel.iter()
                    .enumerate()
                    .map(|(i, r)| format!("λ{}: {:.0}%", subscript(i + 1), 100.0 * r))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    for (tag, label, m) in [
        ("alg2", "Alg. 2", a2),
        ("gradient", "gradient method", grad),
    ] {
        let Some(m) = m else { continue };
        let e = &m.gramian_eigenvalues;
        let ratio = last(n0) / last(e);
        out.push(Finding::new(
            &format!("{tag}_smallest_down"),
            format!(
                "{label} drives the smallest eigenvalue λ₅ down by at least 10x (the paper: \
                 0.00180 → 0.00003, 60x)"
            ),
            ratio >= 10.0,
            format!(
                "λ₅: {} → {} ({}x)",
                sig(last(n0), 3),
                sig(last(e), 3),
                sig(ratio, 3)
            ),
        ));
        let id = format!("{tag}_trace_inverse_up");
        match (nom.trace_winv, m.trace_winv) {
            (Some(a), Some(b)) => {
                let r = b / a;
                out.push(Finding::new(
                    &id,
                    format!(
                        "{label} raises tr(W⁻¹) by at least an order of magnitude (the paper: \
                         558 → 31504, 56x = 1.75 decades)"
                    ),
                    r >= 10.0,
                    format!(
                        "tr(W⁻¹): {} → {} ({}x = {:.2} decades)",
                        sig(a, 4),
                        sig(b, 4),
                        sig(r, 3),
                        r.log10()
                    ),
                ));
            }
            _ => out.push(Finding::new(
                &id,
                format!("{label} raises tr(W⁻¹) by at least an order of magnitude"),
                m.trace_winv.is_none(),
                "tr(W⁻¹) undefined (W numerically singular) for one of the gains".into(),
            )),
        }
        let rel = (m.trace_w - nom.trace_w).abs() / nom.trace_w;
        out.push(Finding::new(
            &format!("{tag}_trace_unchanged"),
            format!("{label} leaves tr(W) nearly unchanged (within 5%; the paper: 13.82 → 13.80)"),
            rel <= 0.05,
            format!(
                "tr(W): {} → {} ({:+.2}%)",
                sig(nom.trace_w, 4),
                sig(m.trace_w, 4),
                100.0 * (m.trace_w / nom.trace_w - 1.0)
            ),
        ));
    }
    out
}

/// Figure 3 (TeX line 643): along Algorithm 2's iterations on ADMIRE, the eigenvalue of `W` that
/// moves most is the smallest one, driven towards zero, and `tr(W^-1)` rises by orders of
/// magnitude.
pub fn figure3_findings(history: &[IterationRecord]) -> Vec<Finding> {
    let (Some(first), Some(end)) = (history.first(), history.last()) else {
        return Vec::new();
    };
    let (e0, e1) = (&first.gramian_eigenvalues, &end.gramian_eigenvalues);
    // How far each eigenvalue moved, in decades.
    let moved: Vec<f64> = e0
        .iter()
        .zip(e1)
        .map(|(a, b)| (b / a).log10().abs())
        .collect();
    let most = argmax(&moved);
    let fmt_moved = moved
        .iter()
        .enumerate()
        .map(|(i, m)| format!("λ{}: {:.2}", subscript(i + 1), m))
        .collect::<Vec<_>>()
        .join(", ");
    let mut out = vec![Finding::new(
        "fig3_smallest_moves_most",
        "Along Algorithm 2's iterations the eigenvalue that moves most is the smallest one, \
         driven towards zero",
        !moved.is_empty() && most + 1 == moved.len() && last(e1) < last(e0),
        format!(
            "decades moved from iteration 0 to {}: {fmt_moved}",
            end.iteration
        ),
    )];
    match (first.trace_winv, end.trace_winv) {
        (Some(a), Some(b)) => out.push(Finding::new(
            "fig3_trace_inverse_rises",
            "…and tr(W⁻¹) rises by at least an order of magnitude",
            b / a >= 10.0,
            format!(
                "tr(W⁻¹): {} → {} ({}x)",
                sig(a, 4),
                sig(b, 4),
                sig(b / a, 3)
            ),
        )),
        _ => out.push(Finding::new(
            "fig3_trace_inverse_rises",
            "…and tr(W⁻¹) rises by at least an order of magnitude",
            end.trace_winv.is_none(),
            "tr(W⁻¹) undefined (W numerically singular) at one end".into(),
        )),
    }
    out
}

/// Figure 4 (TeX line 680): what the designs do to the adversary's estimation error, from the
/// three simulations (`K*`, Algorithm 1, Algorithm 2, in that order).
pub fn figure4_findings(runs: &[SimulationRecord]) -> Vec<Finding> {
    let mut out = Vec::new();
    let [nom, a1, a2] = runs else { return out };
    let ratio = |r: &SimulationRecord| -> Vec<f64> {
        r.rms_error_second_half
            .iter()
            .zip(&nom.rms_error_second_half)
            .map(|(a, b)| a / b)
            .collect()
    };
    let fmt = |v: &[f64]| {
        v.iter()
            .enumerate()
            .map(|(i, r)| format!("x{}: {}x", subscript(i + 1), sig(*r, 3)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let r1 = ratio(a1);
    out.push(Finding::new(
        "fig4_alg1_magnifies_every_state",
        "Alg. 1 magnifies the adversary's estimation error in every state (RMS over t ∈ [10, 20] \
         larger than under K*)",
        r1.iter().all(|r| *r > 1.0),
        format!("RMS error ratio Alg. 1 / K*: {}", fmt(&r1)),
    ));
    let r2 = ratio(a2);
    out.push(Finding::new(
        "fig4_alg2_fourth_state",
        "Alg. 2 hits the fourth state (q, pitch rate) hardest: its estimation error grows most \
         relative to K*",
        argmax(&r2) == 3,
        format!("RMS error ratio Alg. 2 / K*: {}", fmt(&r2)),
    ));
    out.push(Finding::new(
        "fig4_alg2_costs_more",
        "Alg. 2 costs a little more than Alg. 1 (running cost at t = 20)",
        a2.final_cost >= a1.final_cost,
        format!(
            "J(20): K* {}, Alg. 1 {} ({:+.2}%), Alg. 2 {} ({:+.2}%)",
            sig(nom.final_cost, 4),
            sig(a1.final_cost, 4),
            100.0 * (a1.final_cost / nom.final_cost - 1.0),
            sig(a2.final_cost, 4),
            100.0 * (a2.final_cost / nom.final_cost - 1.0)
        ),
    ));
    out
}
