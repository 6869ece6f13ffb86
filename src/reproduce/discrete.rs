//! Stage 6, the discrete-time appendix (issue 16; `docs/discrete-time.md`): the intuitive example
//! and ADMIRE sampled by zero-order hold at `dt = 0.05` (`Problem::c2d` of the bundled files),
//! with the DLQR gain `K*`, Problem 1 by the dual search and the SDP, Problem 2 by the gradient
//! method and the discrete CCP, the discrete bounds of section (c) checked on the designs, the
//! comparison with the continuous optimum through the `dt -> 0` expansion of section (e), and the
//! sampled Figure 4 experiment on ADMIRE (the paper's observer poles mapped by `z = exp(s dt)`).
//!
//! The continuous designs' parameters carry over: the same `lambda` (the sampled cost equals the
//! continuous cost of the held input, section (e)) and `epsilon`; the CCP's absolute stopping
//! tolerance is scaled by `dt` (`tr(Y)` of the sampled problem is about `dt` times the continuous
//! one, `h W_d ~ W`), so it stops at the same relative change.

use super::StageRecord;
use super::figure4::{AdversaryRuns, run_notes, simulate_gains};
use super::findings::Finding;
use crate::adversary::AdversaryRun;
use crate::adversary::experiment::{self, ExperimentSpec, RunRecord, Setup};
use crate::bounds::Bounds;
use crate::design::{self, DesignResult, DesignSpec, Method, Objective};
use crate::lqr::{self, Lqr};
use crate::model::Problem;
use crate::report::format::sig;
use crate::report::plot::Figure;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The stage's name.
pub const NAME: &str = "Discrete time: the sampled examples at dt = 0.05";

/// The sample time of the appendix.
pub const DT: f64 = 0.05;

/// Relative agreement required between the dual search and the SDP on `tr(W V)`.
pub const PROBLEM1_AGREEMENT: f64 = 1e-6;

/// Relative agreement required between the CCP and the gradient method on `T` (two local
/// methods on a nonconvex problem, each stopped by its own rule). The CCP stops by the file's
/// `delta` times `dt`: ADMIRE's is the paper's loose `delta = 10` of Table I, which leaves the
/// discrete CCP 1.7% below the gradient method's KKT point at `dt = 0.05` (the intuitive
/// example's `delta = 1e-3` gives agreement to 2.5e-7).
pub const PROBLEM2_AGREEMENT: f64 = 2e-2;

/// Largest relative `O(h^2)` remainder accepted in the `dt -> 0` check of Problem 1,
/// `|h J1_d - (h/2) tr(C V C') - J1| / J1` (section (e) measures 7e-4 on the intuitive example
/// and 1e-3 on ADMIRE at this `dt`).
pub const DT_REMAINDER_LIMIT: f64 = 1e-2;

/// One design's outcome in the appendix.
#[derive(Debug, Clone, Serialize)]
pub struct DiscreteDesign {
    /// `"Problem 1 (dual)"`, ...
    pub label: String,
    /// Its objective value: `tr(W V)` (Problem 1) or `T = tr(W_eps^-1 V^-1)` (Problem 2).
    pub value: Option<f64>,
    /// `tr((P - P*) V)`.
    pub lq_excess: Option<f64>,
    /// Spectral radius of `A + BK`.
    pub spectral_radius: Option<f64>,
    /// `certified` when the design converged with its evidence.
    pub certified: bool,
    /// Lemma 1d and the bound of its problem (Theorem 2d / Proposition 1d) hold on the gain.
    pub bounds_hold: Option<bool>,
    /// Iterations (CCP iterations for the CCP).
    pub iterations: usize,
    /// Seconds.
    pub seconds: f64,
    /// Why it failed, when it did.
    pub error: Option<String>,
}

/// One sampled example.
#[derive(Debug, Clone, Serialize)]
pub struct DiscreteExample {
    /// `intuitive` or `admire`.
    pub example: String,
    /// Sample time.
    pub dt: f64,
    /// Trade-off `lambda` (the continuous one).
    pub lambda: f64,
    /// Regularisation of Problem 2.
    pub epsilon: f64,
    /// The CCP's stopping tolerance (the continuous `delta` times `dt`).
    pub delta: f64,
    /// The DLQR gain `K*` (rows).
    pub k_star: Vec<Vec<f64>>,
    /// `J* = tr(P* V)`.
    pub j_star: f64,
    /// Spectral radius of `A + BK*`.
    pub spectral_radius_star: f64,
    /// `||K*_d - K*|| / ||K*||` against the continuous `K*`.
    pub gain_difference: f64,
    /// `||K*_d - K*(I + (h/2) M*)|| / ||K*||` (section (e): `O(h^2)`).
    pub gain_remainder: f64,
    /// Problem 1 by the dual search, the SDP; Problem 2 by the gradient method, the CCP.
    pub designs: Vec<DiscreteDesign>,
    /// `|SDP - dual| / dual` on `tr(W V)`.
    pub problem1_relative_difference: Option<f64>,
    /// `|CCP - gradient| / gradient` on `T`.
    pub problem2_relative_difference: Option<f64>,
    /// `T(K*)` of the sampled problem.
    pub t_star: Option<f64>,
    /// The CCP's `T` over its iterations (`K*` first).
    pub ccp_history: Vec<f64>,
    /// The continuous Problem 1 optimum `J1` (dual search on the continuous file).
    pub problem1_continuous: Option<f64>,
    /// `h J1_d`.
    pub problem1_scaled: Option<f64>,
    /// `|h J1_d - (h/2) tr(C V C') - J1| / J1`, the `O(h^2)` remainder of section (e).
    pub problem1_remainder: Option<f64>,
    /// `T_d / h` (to compare with the continuous `T` of the main report, up to `O(h)`).
    pub problem2_scaled: Option<f64>,
}

/// The sampled Figure 4 run of one gain.
#[derive(Debug, Clone, Serialize)]
pub struct SampledRun {
    /// Gain label.
    pub gain: String,
    /// RMS estimation error per state over the samples with `t >= t_end / 2`.
    pub rms_error_second_half: Vec<f64>,
    /// Running cost `J_N`.
    pub final_cost: f64,
    /// Largest relative observer-pole error.
    pub observer_pole_error: f64,
    /// Largest modulus of the achieved observer poles.
    pub observer_pole_radius: f64,
    /// `||L||`.
    pub observer_gain_norm: f64,
    /// Whether the run is certified.
    pub certified: bool,
}

/// The discrete-time appendix.
#[derive(Debug, Clone, Serialize)]
pub struct DiscreteResults {
    /// Sample time.
    pub dt: f64,
    /// The two sampled examples.
    pub examples: Vec<DiscreteExample>,
    /// The observer poles of the sampled Figure 4 (ADMIRE).
    pub observer_poles: Vec<f64>,
    /// Samples of each run.
    pub samples: usize,
    /// The sampled Figure 4 runs (`K*`, Problem 1 (dual), Problem 2 (CCP)), the appendix's
    /// findings checked on them and on the examples, and the runs' trajectories.
    #[serde(flatten)]
    pub adversary: AdversaryRuns<SampledRun>,
}

const TAGS: [&str; 3] = ["nominal", "p1", "p2"];

impl SampledRun {
    /// The summary of a simulated run.
    fn of(record: &RunRecord, run: &AdversaryRun) -> Self {
        SampledRun {
            gain: record.label.clone(),
            rms_error_second_half: record.summary.rms_error_second_half.clone(),
            final_cost: record.summary.final_cost,
            observer_pole_error: record.observer.max_pole_error,
            observer_pole_radius: run
                .observer
                .achieved_poles
                .iter()
                .map(|z| z.0.hypot(z.1))
                .fold(0.0, f64::max),
            observer_gain_norm: record.observer.gain_norm,
            certified: record.status.is_certified(),
        }
    }
}

impl DiscreteResults {
    /// The sampled Figure 4 (stairs at the samples, time axis `k dt`).
    pub fn figure(&self) -> Figure {
        self.adversary.figure(format!(
            "Sampled Figure 4 — ADMIRE at dt = {DT}: the adversary's estimation errors and the running cost (λ = 1)"
        ))
    }

    /// The trajectories as CSV (`figures/figd_trajectories.csv`).
    pub fn csv(&self) -> String {
        self.adversary.csv()
    }
}

fn design_of(
    problem: &Problem,
    nominal: &Lqr,
    bounds: Option<&Bounds>,
    spec: &DesignSpec,
    label: &str,
    deadline: Option<Instant>,
) -> (DiscreteDesign, Option<DesignResult>) {
    let t = Instant::now();
    let r = spec
        .validate()
        .and_then(|_| design::solve_with(problem, nominal, spec, super::hooks(deadline)));
    let seconds = t.elapsed().as_secs_f64();
    match r {
        Ok(r) => {
            let value = match spec.objective {
                Objective::Trace => Some(r.metrics.trace_wv),
                Objective::TraceInverse => r.metrics.trace_weps_inv_vinv,
            };
            let check = bounds.map(|b| b.check(problem, nominal, &r));
            (
                DiscreteDesign {
                    label: label.to_string(),
                    value,
                    lq_excess: Some(r.metrics.lq_excess),
                    spectral_radius: r.metrics.evidence.spectral_radius,
                    certified: r.verdict().is_certified(),
                    bounds_hold: check.map(|c| c.lemma1_holds && c.bound_holds),
                    iterations: if r.method == Method::Ccp {
                        super::ccp_iterations(&r)
                    } else {
                        r.solver.iterations
                    },
                    seconds,
                    error: None,
                },
                Some(r),
            )
        }
        Err(e) => (
            DiscreteDesign {
                label: label.to_string(),
                value: None,
                lq_excess: None,
                spectral_radius: None,
                certified: false,
                bounds_hold: None,
                iterations: 0,
                seconds,
                error: Some(e.to_string()),
            },
            None,
        ),
    }
}

fn rel(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => Some((a - b).abs() / b.abs()),
        _ => None,
    }
}

/// A sampled example's record, the sampled problem, its DLQR design and the designed gains of
/// Problem 1 (dual) and Problem 2 (CCP).
type Sampled = (DiscreteExample, Problem, Lqr, [Option<DesignResult>; 2]);

/// One sampled example: its designs and the comparison with the continuous problem `cont`.
/// Returns the designed gains (Problem 1 dual, Problem 2 CCP) for the sampled Figure 4.
/// `deadline`: the run's ([`super::ReproduceSpec::time_limit`]); a design still running at it
/// returns its best feasible point with status `time_limit` (not certified).
fn example(
    cont: &Problem,
    cont_nominal: &Lqr,
    lambda: f64,
    deadline: Option<Instant>,
) -> Result<Sampled, String> {
    let name = cont.name.clone().unwrap_or_default();
    let d = cont.c2d(DT).map_err(|e| e.to_string())?;
    let nominal = lqr::lqr_for(&d).map_err(|e| format!("{name}: DLQR: {e}"))?;
    let base = DesignSpec::for_problem(cont);
    let (epsilon, delta) = (base.epsilon, base.delta * DT);
    let bounds = Bounds::new(&d, &nominal, epsilon).ok();
    let spec = |objective, method| DesignSpec {
        objective,
        method: Some(method),
        lambda: Some(lambda),
        relative: false,
        epsilon,
        delta,
        ..DesignSpec::for_problem(&d)
    };
    let cases = [
        (Objective::Trace, Method::Dual, "Problem 1 (dual)"),
        (Objective::Trace, Method::Sdp, "Problem 1 (SDP)"),
        (
            Objective::TraceInverse,
            Method::Gradient,
            "Problem 2 (gradient)",
        ),
        (Objective::TraceInverse, Method::Ccp, "Problem 2 (CCP)"),
    ];
    let mut out: Vec<(DiscreteDesign, Option<DesignResult>)> = cases
        .par_iter()
        .map(|&(o, m, label)| {
            design_of(&d, &nominal, bounds.as_ref(), &spec(o, m), label, deadline)
        })
        .collect();
    let value = |i: usize| out[i].0.value;
    let p1_rel = rel(value(1), value(0));
    let p2_rel = rel(value(3), value(2));
    let ccp_history: Vec<f64> = out[3]
        .1
        .as_ref()
        .and_then(|r| r.history.as_ref())
        .map(|h| h.iter().map(|r| r.t).collect())
        .unwrap_or_default();
    // The continuous Problem 1 optimum and the dt -> 0 expansion of section (e).
    let j1_cont = design::solve_with(
        cont,
        cont_nominal,
        &DesignSpec {
            objective: Objective::Trace,
            method: Some(Method::Dual),
            lambda: Some(lambda),
            relative: false,
            ..DesignSpec::for_problem(cont)
        },
        super::hooks(deadline),
    )
    .ok()
    .filter(|r| r.verdict().is_certified())
    .map(|r| r.metrics.trace_wv);
    let first_sample = (&cont.c * &cont.v * cont.c.transpose()).trace();
    let scaled = value(0).map(|j| DT * j);
    let remainder = match (scaled, j1_cont) {
        (Some(s), Some(j)) => Some((s - 0.5 * DT * first_sample - j).abs() / j),
        _ => None,
    };
    let mstar = &cont.a + &cont.b * &cont_nominal.k;
    let kn = cont_nominal.k.norm();
    let gain_difference = (&nominal.k - &cont_nominal.k).norm() / kn;
    let gain_remainder =
        (&nominal.k - &cont_nominal.k - &cont_nominal.k * &mstar * (DT / 2.0)).norm() / kn;
    let t_star = crate::bounds::trace_inverse_of(&d, &nominal.k, epsilon);
    let problem2_scaled = value(3).map(|t| t / DT);
    let p1 = out[0].1.take();
    let p2 = out[3].1.take();
    let designs = out.into_iter().map(|(d, _)| d).collect();
    let rec = DiscreteExample {
        example: name,
        dt: DT,
        lambda,
        epsilon,
        delta,
        k_star: crate::linalg::to_rows(&nominal.k),
        j_star: nominal.cost,
        spectral_radius_star: crate::metrics::spectral_radius(&(&d.a + &d.b * &nominal.k)),
        gain_difference,
        gain_remainder,
        designs,
        problem1_relative_difference: p1_rel,
        problem2_relative_difference: p2_rel,
        t_star,
        ccp_history,
        problem1_continuous: j1_cont,
        problem1_scaled: scaled,
        problem1_remainder: remainder,
        problem2_scaled,
    };
    Ok((rec, d, nominal, [p1, p2]))
}

/// Run the stage on the continuous intuitive example (at `lambda = 0.1`) and ADMIRE (at its
/// file's `lambda`), every design bounded by `deadline` (the run's
/// [`super::ReproduceSpec::time_limit`]).
pub fn stage(
    intuitive: (&Problem, &Lqr),
    admire: (&Problem, &Lqr),
    deadline: Option<Instant>,
) -> (Option<DiscreteResults>, StageRecord) {
    let start = Instant::now();
    let fail = |msg: String| (None, StageRecord::new(NAME, start, false, true, vec![msg]));
    let admire_lambda = admire
        .0
        .design
        .lambda
        .unwrap_or(crate::paper::ADMIRE_LAMBDA);
    let (ri, ra) = rayon::join(
        || example(intuitive.0, intuitive.1, 0.1, deadline),
        || example(admire.0, admire.1, admire_lambda, deadline),
    );
    let (ri, ra) = match (ri, ra) {
        (Ok(i), Ok(a)) => (i, a),
        (Err(e), _) | (_, Err(e)) => return fail(e),
    };
    let mut notes = Vec::new();
    for (ex, _, _, _) in [&ri, &ra] {
        for d in &ex.designs {
            if !d.certified {
                notes.push(format!(
                    "{} {}: not certified{}",
                    ex.example,
                    d.label,
                    d.error
                        .as_deref()
                        .map_or(String::new(), |e| format!(" ({e})"))
                ));
            }
        }
    }
    // The sampled Figure 4 on ADMIRE.
    let (ad, ad_problem, ad_nominal, [p1, p2]) = &ra;
    let setup = match Setup::resolve(ad_problem, ad_nominal, &ExperimentSpec::default()) {
        Ok(s) => s,
        Err(e) => return fail(format!("sampled Figure 4: {e}")),
    };
    let mut gains = vec![("K* (nominal)", &ad_nominal.k)];
    for (label, r) in [("Problem 1 (dual)", p1), ("Problem 2 (CCP)", p2)] {
        match r {
            Some(r) => gains.push((label, &r.metrics.k)),
            None => notes.push(format!("sampled Figure 4: {label} is missing")),
        }
    }
    let mut runs = Vec::new();
    let mut trajectories = Vec::new();
    for s in simulate_gains(ad_problem, &setup, &gains) {
        match s {
            Ok((record, run)) => {
                notes.extend(run_notes(&record));
                runs.push(SampledRun::of(&record, &run));
                trajectories.push((record.label, run.trajectory));
            }
            Err(e) => notes.push(format!("sampled Figure 4: {e}")),
        }
    }
    let samples = trajectories.first().map_or(0, |(_, t)| t.t.len());
    let examples = vec![ri.0.clone(), ad.clone()];
    let findings = findings(&examples, &runs);
    notes.extend(
        findings
            .iter()
            .filter(|f| !f.holds)
            .map(|f| format!("finding {} does not hold: {}", f.id, f.evidence)),
    );
    let ok = notes.is_empty();
    let results = DiscreteResults {
        dt: DT,
        examples,
        observer_poles: setup.poles.iter().map(|z| z.0).collect(),
        samples,
        adversary: AdversaryRuns {
            runs,
            findings,
            trajectories,
            tags: TAGS,
        },
    };
    (
        Some(results),
        StageRecord::new(NAME, start, ok, false, notes),
    )
}

/// The appendix's checked findings.
fn findings(examples: &[DiscreteExample], runs: &[SampledRun]) -> Vec<Finding> {
    let mut out = Vec::new();
    let each = |f: &dyn Fn(&DiscreteExample) -> (bool, String)| {
        let parts: Vec<(bool, String)> = examples.iter().map(f).collect();
        (
            parts.iter().all(|p| p.0),
            parts
                .iter()
                .zip(examples)
                .map(|(p, e)| format!("{}: {}", e.example, p.1))
                .collect::<Vec<_>>()
                .join("; "),
        )
    };
    let opt = |v: Option<f64>| v.map_or("undefined".to_string(), |x| sig(x, 3));
    let mut push = |id: &str, claim: &str, (holds, evidence): (bool, String)| {
        out.push(Finding {
            id: id.to_string(),
            claim: claim.to_string(),
            holds,
            evidence,
        })
    };
    push(
        "discrete_problem1_dual_equals_sdp",
        "Discrete Problem 1 is convex: the dual search (DLQR for Q + C'C/nu) and the SDP reach the same optimum",
        each(&|e| {
            (
                e.problem1_relative_difference
                    .is_some_and(|x| x <= PROBLEM1_AGREEMENT),
                format!(
                    "tr(WV) relative difference {}",
                    opt(e.problem1_relative_difference)
                ),
            )
        }),
    );
    push(
        "discrete_problem2_ccp_equals_gradient",
        "The discrete CCP (Algorithm 2's analogue, stopped by the file's δ times dt) and the gradient method reach the same Problem 2 value, to 2%",
        each(&|e| {
            (
                e.problem2_relative_difference
                    .is_some_and(|x| x <= PROBLEM2_AGREEMENT),
                format!(
                    "T relative difference {}",
                    opt(e.problem2_relative_difference)
                ),
            )
        }),
    );
    push(
        "discrete_ccp_monotone",
        "The discrete CCP never decreases T, and ends above T(K*)",
        each(&|e| {
            let h = &e.ccp_history;
            let mono = h.len() >= 2 && h.windows(2).all(|w| w[1] >= w[0] * (1.0 - 1e-7));
            (
                mono,
                format!(
                    "T from {} to {} in {} iterations",
                    opt(h.first().copied()),
                    opt(h.last().copied()),
                    h.len().saturating_sub(1)
                ),
            )
        }),
    );
    push(
        "discrete_bounds_hold",
        "Lemma 1d, Theorem 2d and Proposition 1d hold on every discrete design",
        each(&|e| {
            (
                e.designs.iter().all(|d| d.bounds_hold == Some(true)),
                e.designs
                    .iter()
                    .map(|d| {
                        format!(
                            "{} {}",
                            d.label,
                            match d.bounds_hold {
                                Some(true) => "holds",
                                Some(false) => "VIOLATED",
                                None => "unchecked",
                            }
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        }),
    );
    push(
        "discrete_approaches_continuous",
        "At dt = 0.05 the sampled optima follow the continuous ones to first order: h J1_d = J1 + (h/2) tr(CVC') + O(h^2) and K*_d = K*(I + (h/2) M*) + O(h^2) (docs/discrete-time.md (e))",
        each(&|e| {
            (
                e.problem1_remainder
                    .is_some_and(|x| x <= DT_REMAINDER_LIMIT)
                    && e.gain_remainder < 0.2 * e.gain_difference,
                format!(
                    "Problem 1 remainder {} (limit {}), K*: raw difference {} and first-order remainder {}",
                    opt(e.problem1_remainder),
                    sig(DT_REMAINDER_LIMIT, 1),
                    sig(e.gain_difference, 3),
                    sig(e.gain_remainder, 3)
                ),
            )
        }),
    );
    let poles_ok = !runs.is_empty()
        && runs.iter().all(|r| {
            r.observer_pole_radius < 1.0
                && r.observer_pole_error <= experiment::POLE_ERROR_LIMIT
                && r.certified
        });
    push(
        "discrete_adversary_observer",
        "The sampled adversary's observer poles are placed inside the unit disc, and every sampled run is certified",
        (
            poles_ok,
            runs.iter()
                .map(|r| {
                    format!(
                        "{}: largest |z| {}, pole error {}",
                        r.gain,
                        sig(r.observer_pole_radius, 4),
                        sig(r.observer_pole_error, 2)
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        ),
    );
    out
}
