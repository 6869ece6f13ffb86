//! The paper's Figure 4 experiment (Section V-B) as a library: resolve the setup (the adversary's
//! observer poles, `x(0)`, the horizon and the sensor noise, with one set of defaults), simulate a
//! gain under it with the checks that make a run certified, and compare `K*`, Problem 1's and
//! Problem 2's gains under the same setup. `advobs simulate`, `advobs compare`, the reproduce
//! engine and the Python package all call these.
//!
//! **Both time domains.** A discrete-time plant (`[plant] dt`) is simulated by the exact
//! recursion of [`super::simulate_sampled`] at its own sample time (the `dt` of the spec, the
//! continuous integrator's step, does not apply), the adversary's observer poles lie inside the
//! unit disc, and the evidence is the spectral radius and the Stein residual of the cost matrix.
//! The default observer poles are the discrete counterpart of the continuous default: there the
//! poles are `s = 3 l` for the eigenvalues `l` of `A + BK*`; a discrete closed-loop eigenvalue
//! `mu = exp(l dt)` of a sampled plant corresponds to `l = ln(mu) / dt`, and the map
//! `z = exp(s dt)` of `s = 3 l` gives `z = mu^3` (a principal-branch-free formula that also
//! covers eigenvalues with no continuous counterpart, `mu <= 0`). Observer poles given in a
//! discrete problem file or on the command line are `z`-plane poles; `advobs c2d` maps a
//! continuous file's poles by `z = exp(s dt)`.

use super::{
    AdversaryRun, NoiseSettings, Sampled, Scenario, SimulationError, SimulationSettings,
    draw_initial_state, simulate_adversary, simulate_adversary_sampled,
};
use crate::design::{
    self, DesignError, DesignResult, DesignSpec, Hooks, Method, Objective, Status,
};
use crate::lqr::Lqr;
use crate::model::{Problem, TimeDomain};
use crate::verdict::{Certification, RESIDUAL_LIMIT};
use crate::{Mat, Vector, linalg, metrics};
use serde::Serialize;

/// Largest relative observer-pole error accepted as certified.
pub const POLE_ERROR_LIMIT: f64 = 1e-6;

/// The paper's observer poles for ADMIRE (Section V-B; [`crate::paper::OBSERVER_POLES`]).
pub use crate::paper::OBSERVER_POLES as PAPER_OBSERVER_POLES;

/// How much faster than the nominal closed loop the default observer poles are.
pub const DEFAULT_POLE_FACTOR: f64 = 3.0;

/// Default horizon.
pub const DEFAULT_T_END: f64 = 20.0;

/// Default largest step of the exact discretisation.
pub const DEFAULT_DT: f64 = 0.01;

/// What the experiment's setup is made of; `None` fields fall back to the problem file's
/// `[simulation]` table, then to the defaults ([`Setup::resolve`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentSpec {
    /// Poles of the adversary's observer `(re, im)`; default: the file's, else
    /// [`DEFAULT_POLE_FACTOR`] times the eigenvalues of `A + BK*` (the same poles for every gain,
    /// so that runs are comparable); in discrete time `mu^3` for the eigenvalues `mu` of
    /// `A + BK*` (module docs).
    pub observer_poles: Option<Vec<(f64, f64)>>,
    /// Final time; default: the file's, else [`DEFAULT_T_END`].
    pub t_end: Option<f64>,
    /// Largest time step of the exact discretisation ([`DEFAULT_DT`]); continuous time only (a
    /// discrete plant runs at its sample time).
    pub dt: f64,
    /// Seed of the noise and of the `x(0)` draw; default: the file's, else 0.
    pub seed: Option<u64>,
    /// Initial state; default: the file's, else a seeded draw `x0 ~ N(0, V)`.
    pub x0: Option<Vec<f64>>,
    /// The sensor noise (the paper's: 5 sinusoids of amplitude 0.01 up to `1/(2 pi)`).
    pub noise: NoiseSettings,
}

impl Default for ExperimentSpec {
    fn default() -> Self {
        Self {
            observer_poles: None,
            t_end: None,
            dt: DEFAULT_DT,
            seed: None,
            x0: None,
            noise: NoiseSettings::default(),
        }
    }
}

/// Errors of the experiment layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// A setting is out of range (the message names it).
    #[error("{0}")]
    Setting(String),
    /// The number of observer poles is not the number of states.
    #[error("observer poles: expected {expected} poles (one per state), got {got}")]
    PoleCount {
        /// `n`.
        expected: usize,
        /// Poles given.
        got: usize,
    },
    /// `x(0)` has the wrong length.
    #[error("x0: expected {expected} entries (one per state), got {got}")]
    InitialState {
        /// `n`.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The eigenvalues of `A + BK*` (for the default poles) did not converge.
    #[error("eigenvalues of A + BK* did not converge")]
    Eigenvalues,
    /// A simulation failed or was refused.
    #[error("{label}: {}", simulation_text(.source, *.user_gain))]
    Simulation {
        /// Which gain.
        label: String,
        /// Why.
        source: SimulationError,
        /// Whether the gain came from the user (a non-stabilizing one is then bad input).
        user_gain: bool,
    },
    /// A design of the comparison failed.
    #[error(transparent)]
    Design(#[from] DesignError),
}

fn simulation_text(e: &SimulationError, user_gain: bool) -> String {
    match e {
        SimulationError::Place(p) => {
            format!("the adversary's observer cannot be placed for (A + BK, C): {p}")
        }
        SimulationError::NotHurwitz { what, .. } | SimulationError::NotSchurStable { what, .. }
            if *what == "A + BK" && user_gain =>
        {
            format!("the gain does not stabilize the plant: {e}")
        }
        SimulationError::InvalidSetting { .. }
        | SimulationError::TooManySteps { .. }
        | SimulationError::NotPositiveDefinite
        | SimulationError::Input(_) => e.to_string(),
        _ => format!("simulation failed: {e}"),
    }
}

impl ExperimentError {
    /// `true` when the caller's input is at fault (a setting, an impossible observer request, a
    /// user's gain that does not stabilize): exit code 2, `InputError` in Python.
    pub fn is_input_error(&self) -> bool {
        match self {
            ExperimentError::Setting(_)
            | ExperimentError::PoleCount { .. }
            | ExperimentError::InitialState { .. } => true,
            ExperimentError::Eigenvalues => false,
            ExperimentError::Simulation {
                source, user_gain, ..
            } => match source {
                SimulationError::Place(_)
                | SimulationError::InvalidSetting { .. }
                | SimulationError::TooManySteps { .. }
                | SimulationError::NotPositiveDefinite
                | SimulationError::Input(_) => true,
                SimulationError::NotHurwitz { what, .. }
                | SimulationError::NotSchurStable { what, .. } => *what == "A + BK" && *user_gain,
            },
            ExperimentError::Design(e) => e.is_input_error(),
        }
    }
}

/// The resolved experiment: everything but the gain.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Observer poles `(re, im)`.
    pub poles: Vec<(f64, f64)>,
    /// Where the poles come from.
    pub poles_source: String,
    /// Initial state.
    pub x0: Vector,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Horizon, step, seed and noise (for a discrete plant `settings.dt` is its sample time).
    pub settings: SimulationSettings,
    /// The plant's time domain (a discrete plant is simulated by its exact recursion).
    pub time_domain: TimeDomain,
}

/// A continuous-time simulation has the stage cost `x'Qx + u'Ru`: a continuous plant with a cross
/// weight `N` is refused (a setting error, exit code 2), never simulated as if it had none. A
/// discrete plant's stage cost carries `N` (the `c2d` of a continuous problem always has one).
fn supported(problem: &Problem) -> Result<(), ExperimentError> {
    if !problem.is_discrete() && problem.cross.is_some() {
        return Err(ExperimentError::Setting(format!(
            "{}: weights.N: the continuous-time adversary experiment (simulate, compare) does not \
             support a cross weight N",
            problem.origin
        )));
    }
    Ok(())
}

/// The default observer poles: `3 l` for the eigenvalues `l` of `A + BK*` in continuous time,
/// `mu^3` for the eigenvalues `mu` of the sampled `A + BK*` (module docs: `z = exp(3 l dt)`).
fn default_poles(problem: &Problem, nominal: &Lqr) -> Result<Vec<(f64, f64)>, ExperimentError> {
    let cl = &problem.a + &problem.b * &nominal.k;
    let ev = linalg::closed_loop_eigenvalues(&cl).ok_or(ExperimentError::Eigenvalues)?;
    let f = DEFAULT_POLE_FACTOR;
    Ok(ev
        .iter()
        .map(|&(re, im)| {
            if problem.is_discrete() && im == 0.0 {
                // Real eigenvalues stay real (also negative ones: f64::powf of an integer power).
                (re.powf(f), 0.0)
            } else if problem.is_discrete() {
                let z = nalgebra::Complex::new(re, im).powf(f);
                (z.re, z.im)
            } else {
                (f * re, f * im)
            }
        })
        .collect())
}

/// Observer poles of a discrete plant must lie inside the unit disc.
fn check_disc(problem: &Problem, poles: &[(f64, f64)]) -> Result<(), ExperimentError> {
    if !problem.is_discrete() {
        return Ok(());
    }
    match poles.iter().position(|&(re, im)| !(re.hypot(im) < 1.0)) {
        Some(j) => {
            let (re, im) = poles[j];
            Err(ExperimentError::Setting(format!(
                "observer poles: pole {} = {re}{im:+}i has modulus {} >= 1; a discrete-time \
                 observer needs its poles inside the unit disc ({})",
                j + 1,
                re.hypot(im),
                problem.time_domain.describe()
            )))
        }
        None => Ok(()),
    }
}

fn positive(name: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ExperimentError::Setting(format!(
            "{name} must be a positive finite number, got {v}"
        )))
    }
}

impl Setup {
    /// Resolve `spec` against the problem file's `[simulation]` table and the defaults.
    pub fn resolve(
        problem: &Problem,
        nominal: &Lqr,
        spec: &ExperimentSpec,
    ) -> Result<Setup, ExperimentError> {
        supported(problem)?;
        let n = problem.n();
        let (poles, poles_source) = match (&spec.observer_poles, &problem.simulation.observer_poles)
        {
            (Some(p), _) => (p.clone(), "--observer-poles".to_string()),
            (None, Some(p)) => (
                p.iter().map(|&x| (x, 0.0)).collect(),
                "the problem file's [simulation] observer_poles".to_string(),
            ),
            (None, None) => (
                default_poles(problem, nominal)?,
                if problem.is_discrete() {
                    format!("eig(A + BK*)^{DEFAULT_POLE_FACTOR}, the default (z = exp(3 s dt))")
                } else {
                    format!("{DEFAULT_POLE_FACTOR} x eig(A + BK*), the default")
                },
            ),
        };
        if poles.len() != n {
            return Err(ExperimentError::PoleCount {
                expected: n,
                got: poles.len(),
            });
        }
        check_disc(problem, &poles)?;
        let t_end = positive(
            "t-end",
            spec.t_end
                .or(problem.simulation.t_end)
                .unwrap_or(DEFAULT_T_END),
        )?;
        let dt = match problem.time_domain {
            TimeDomain::Continuous => positive("dt", spec.dt)?,
            TimeDomain::Discrete { dt } => dt,
        };
        if spec.noise.count == 0 {
            return Err(ExperimentError::Setting(
                "noise-sinusoids must be at least 1".into(),
            ));
        }
        if !(spec.noise.magnitude.is_finite() && spec.noise.magnitude >= 0.0) {
            return Err(ExperimentError::Setting(format!(
                "noise-magnitude must be a finite number >= 0, got {}",
                spec.noise.magnitude
            )));
        }
        positive("noise-max-freq", spec.noise.max_freq_hz)?;
        let seed = spec.seed.or(problem.simulation.seed).unwrap_or(0);
        let settings = SimulationSettings {
            t_end,
            dt,
            seed,
            noise: spec.noise.clone(),
        };
        let (x0, x0_source) = match (&spec.x0, &problem.simulation.x0) {
            (Some(x), _) => {
                if x.len() != n {
                    return Err(ExperimentError::InitialState {
                        expected: n,
                        got: x.len(),
                    });
                }
                (Vector::from_vec(x.clone()), "--x0".to_string())
            }
            (None, Some(x)) => (
                Vector::from_vec(x.clone()),
                "the problem file's [simulation] x0".to_string(),
            ),
            (None, None) => (
                draw_initial_state(&problem.v, seed)
                    .map_err(|e| ExperimentError::Setting(format!("drawing x0 ~ N(0, V): {e}")))?,
                format!("a draw x0 ~ N(0, V) with seed {seed}"),
            ),
        };
        Ok(Setup {
            poles,
            poles_source,
            x0,
            x0_source,
            settings,
            time_domain: problem.time_domain,
        })
    }
}

/// A gain with where it comes from.
#[derive(Debug, Clone)]
pub struct GainChoice {
    /// The gain (paper convention `u = K x`).
    pub k: Mat,
    /// `"file K.json"`, `"nominal K*"`, `"design ..."`.
    pub source: String,
    /// The design result, when the gain was designed here.
    pub design: Option<DesignResult>,
    /// `true` when the gain came from the user (a bad gain is bad input).
    pub user_supplied: bool,
}

impl GainChoice {
    /// The nominal LQR gain `K*`.
    pub fn nominal(nominal: &Lqr) -> GainChoice {
        GainChoice {
            k: nominal.k.clone(),
            source: "nominal LQR gain K*".into(),
            design: None,
            user_supplied: false,
        }
    }

    /// A designed gain.
    pub fn designed(r: DesignResult) -> GainChoice {
        GainChoice {
            k: r.metrics.k.clone(),
            source: format!("designed here: {}, lambda = {}", design_label(&r), r.lambda),
            design: Some(r),
            user_supplied: false,
        }
    }
}

/// A label for a designed gain, e.g. `"Problem 2 (ccp)"`.
pub fn design_label(r: &DesignResult) -> String {
    format!("{} ({})", r.objective.problem(), r.method.name())
}

/// A design's outcome in brief (the full result is `advobs design`'s JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DesignBrief {
    /// The problem solved.
    pub objective: Objective,
    /// The algorithm.
    pub method: Method,
    /// Trade-off parameter (absolute).
    pub lambda: f64,
    /// How it stopped.
    pub status: Status,
    /// `true` when converged and the evidence passed.
    pub certified: bool,
    /// `tr((P - P*) V)` of the designed gain.
    pub lq_excess: f64,
    /// `lambda - tr((P - P*) V)`.
    pub constraint_slack: f64,
    /// `tr(W V)`.
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W^-1)` (`null` when `W` is singular).
    #[serde(rename = "trace_Winv")]
    pub trace_winv: Option<f64>,
    /// Eigenvalues of the Gramian `W`, descending.
    pub gramian_eigenvalues: Vec<f64>,
    /// Iterations.
    pub iterations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// The design's notes.
    pub notes: Vec<String>,
}

impl DesignBrief {
    /// The brief of a design result.
    pub fn of(r: &DesignResult) -> DesignBrief {
        DesignBrief {
            objective: r.objective,
            method: r.method,
            lambda: r.lambda,
            status: r.status,
            certified: r.verdict().is_certified(),
            lq_excess: r.metrics.lq_excess,
            constraint_slack: r.constraint_slack,
            trace_wv: r.metrics.trace_wv,
            trace_winv: r.metrics.trace_winv,
            gramian_eigenvalues: r.metrics.gramian_eigenvalues.clone(),
            iterations: r.solver.iterations,
            seconds: r.solver.solve_seconds,
            notes: r.notes.clone(),
        }
    }
}

/// The adversary's observer as placed (`eig(A + BK - LC)` = the poles).
#[derive(Debug, Clone, Serialize)]
pub struct ObserverRecord {
    /// Requested poles `[re, im]`.
    pub poles_requested: Vec<[f64; 2]>,
    /// Where they come from.
    pub poles_source: String,
    /// Eigenvalues of `A + BK - LC`, recomputed.
    pub poles_achieved: Vec<[f64; 2]>,
    /// Largest relative mismatch between requested and achieved poles.
    pub max_pole_error: f64,
    /// Condition number of the eigenvector matrix of `A + BK - LC`.
    pub eigenvector_condition: f64,
    /// The observer gain `L` (n x p).
    #[serde(rename = "L", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub gain: Mat,
    /// `||L||_2`: large when `(A + BK, C)` is nearly unobservable (the noise is amplified).
    pub gain_norm: f64,
}

/// Summary statistics of the estimation error `e = x - x_hat`.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryRecord {
    /// RMS of `e_i` over all samples, per state.
    pub rms_error: Vec<f64>,
    /// RMS of `e_i` over the samples with `t >= t_end / 2` (the noise-driven part).
    pub rms_error_second_half: Vec<f64>,
    /// Start of the second half, `t_end / 2`.
    pub second_half_from: f64,
    /// `max |e_i|`, per state.
    pub peak_error: Vec<f64>,
    /// Running cost at `t_end`, `int_0^t_end x'Qx + u'Ru dt` (eq. (2)'s integrand).
    pub final_cost: f64,
}

/// Checks of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunEvidence {
    /// `continuous` or `discrete`.
    pub time_domain: TimeDomain,
    /// Largest real part of `eig(A + BK)` (the stability margin in continuous time).
    pub max_real_closed_loop_eigenvalue: f64,
    /// Spectral radius of `A + BK` (the stability margin in discrete time; absent in
    /// continuous time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop_spectral_radius: Option<f64>,
    /// `x0' P x0` with `P` of eq. (3) (in discrete time of `P = M'PM + Q_K`): the limit of the
    /// running cost as `t -> inf` (the final cost must approach it from below).
    pub infinite_horizon_cost: f64,
    /// `final_cost / infinite_horizon_cost` (at most 1; near 1 when the run has settled).
    pub cost_ratio: f64,
    /// Relative residual of the Lyapunov (discrete time: Stein) solve for `P`.
    pub lyapunov_residual: f64,
    /// Largest relative observer-pole error (certified below [`POLE_ERROR_LIMIT`]).
    pub observer_pole_error: f64,
}

/// One gain's simulation, as written to `simulation.json` and `compare.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    /// Label (`"K* (nominal)"`, `"Problem 1 (dual)"`, ..).
    pub label: String,
    /// Where the gain comes from.
    pub gain_source: String,
    /// The gain `K` (u = Kx).
    #[serde(rename = "K", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub k: Mat,
    /// The design, when the gain was designed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignBrief>,
    /// The adversary's observer.
    pub observer: ObserverRecord,
    /// Estimation error and cost.
    pub summary: SummaryRecord,
    /// Checks.
    pub evidence: RunEvidence,
    /// `certified` or `not_certified`.
    pub status: Certification,
    /// Why it is not certified, and other remarks.
    pub notes: Vec<String>,
}

/// The experiment's settings, as written to the JSON files.
#[derive(Debug, Clone, Serialize)]
pub struct SettingsRecord {
    /// Final time.
    pub t_end: f64,
    /// Requested largest step.
    pub dt: f64,
    /// Step used, `t_end / ceil(t_end / dt)`.
    pub step: f64,
    /// Number of time samples (rows of the CSV).
    pub samples: usize,
    /// Noise seed (also of the `x0` draw when it is drawn).
    pub seed: u64,
    /// Sinusoids per sensor.
    pub noise_sinusoids: usize,
    /// Amplitude of each sinusoid.
    pub noise_magnitude: f64,
    /// Largest noise frequency (cycles per unit time).
    pub noise_max_frequency: f64,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Integrator.
    pub integrator: &'static str,
    /// `continuous` or `discrete` (then `step` is the plant's sample time).
    pub time_domain: TimeDomain,
}

impl SettingsRecord {
    /// The record of a setup and one of its trajectories.
    pub fn of(setup: &Setup, tr: &super::Trajectory) -> SettingsRecord {
        let s = &setup.settings;
        SettingsRecord {
            t_end: s.t_end,
            dt: s.dt,
            step: tr.step,
            samples: tr.t.len(),
            seed: s.seed,
            noise_sinusoids: s.noise.count,
            noise_magnitude: s.noise.magnitude,
            noise_max_frequency: s.noise.max_freq_hz,
            x0: setup.x0.iter().copied().collect(),
            x0_source: setup.x0_source.clone(),
            integrator: if setup.time_domain.is_discrete() {
                "exact discrete-time recursion at the plant's sample time"
            } else {
                "exact first-order-hold discretisation (Van Loan matrix exponential)"
            },
            time_domain: setup.time_domain,
        }
    }
}

/// Simulate one gain under a setup and summarise it, with the checks that make the run
/// certified: the observer poles placed to [`POLE_ERROR_LIMIT`], the cost matrix's Lyapunov
/// residual within [`RESIDUAL_LIMIT`], and the design (if any) certified.
pub fn simulate_gain(
    problem: &Problem,
    setup: &Setup,
    label: &str,
    gain: &GainChoice,
) -> Result<(RunRecord, AdversaryRun), ExperimentError> {
    supported(problem)?;
    let sc = Scenario {
        a: &problem.a,
        b: &problem.b,
        k: &gain.k,
        c: &problem.c,
        q: &problem.q,
        r: &problem.r,
    };
    let run = match problem.time_domain {
        TimeDomain::Continuous => simulate_adversary(&sc, &setup.poles, &setup.x0, &setup.settings),
        TimeDomain::Discrete { dt } => {
            let sampled = Sampled {
                dt,
                cross: problem.cross.as_ref(),
            };
            simulate_adversary_sampled(&sc, &sampled, &setup.poles, &setup.x0, &setup.settings)
        }
    }
    .map_err(|source| ExperimentError::Simulation {
        label: label.to_string(),
        source,
        user_gain: gain.user_supplied,
    })?;
    let cl = sc.closed_loop();
    let max_real = linalg::max_real_eigenvalue(&cl);
    let cost = if problem.is_discrete() {
        metrics::discrete_cost_matrix(&cl, &gain.k, &problem.q, &problem.r, problem.cross.as_ref())
            .map(|s| (s.x, s.residual))
    } else {
        metrics::cost_matrix(&cl, &gain.k, &problem.q, &problem.r).map(|l| (l.x, l.residual))
    };
    let (inf_cost, lyap_res) = match cost {
        Ok((p, res)) => ((setup.x0.transpose() * &p * &setup.x0)[(0, 0)], res),
        Err(_) => (f64::NAN, f64::NAN),
    };
    let s = &run.summary;
    let mut notes = Vec::new();
    if !(run.observer.max_pole_error <= POLE_ERROR_LIMIT) {
        notes.push(format!(
            "observer poles placed with relative error {:.2e} (> {POLE_ERROR_LIMIT:e})",
            run.observer.max_pole_error
        ));
    }
    if !(lyap_res <= RESIDUAL_LIMIT) {
        notes.push(format!(
            "Lyapunov residual of the cost matrix P is {lyap_res:.2e}"
        ));
    }
    if let Some(d) = &gain.design
        && !d.verdict().is_certified()
    {
        notes.push(format!(
            "the design is not certified (status {:?}){}",
            d.status,
            if d.notes.is_empty() {
                String::new()
            } else {
                format!(": {}", d.notes.join("; "))
            }
        ));
    }
    let record = RunRecord {
        label: label.to_string(),
        gain_source: gain.source.clone(),
        k: gain.k.clone(),
        design: gain.design.as_ref().map(DesignBrief::of),
        observer: ObserverRecord {
            poles_requested: setup.poles.iter().map(|&(a, b)| [a, b]).collect(),
            poles_source: setup.poles_source.clone(),
            poles_achieved: run
                .observer
                .achieved_poles
                .iter()
                .map(|&(a, b)| [a, b])
                .collect(),
            max_pole_error: run.observer.max_pole_error,
            eigenvector_condition: run.observer.eigenvector_condition,
            gain: run.observer.gain.clone(),
            gain_norm: linalg::spectral_norm(&run.observer.gain),
        },
        summary: SummaryRecord {
            rms_error: s.rms_error_per_state.clone(),
            rms_error_second_half: s.rms_error_second_half_per_state.clone(),
            second_half_from: setup.settings.t_end / 2.0,
            peak_error: s.peak_error_per_state.clone(),
            final_cost: s.final_cost,
        },
        evidence: RunEvidence {
            time_domain: problem.time_domain,
            max_real_closed_loop_eigenvalue: max_real,
            closed_loop_spectral_radius: problem
                .is_discrete()
                .then(|| metrics::spectral_radius(&cl)),
            infinite_horizon_cost: inf_cost,
            cost_ratio: s.final_cost / inf_cost,
            lyapunov_residual: lyap_res,
            observer_pole_error: run.observer.max_pole_error,
        },
        status: if notes.is_empty() {
            Certification::Certified
        } else {
            Certification::NotCertified
        },
        notes,
    };
    Ok((record, run))
}

/// One gain of a comparison, simulated.
#[derive(Debug, Clone)]
pub struct ComparedRun {
    /// Tag used in CSV columns (`nominal`, `p1`, `p2`).
    pub tag: &'static str,
    /// The run's record.
    pub record: RunRecord,
    /// The trajectory and summary.
    pub run: AdversaryRun,
}

/// A gain of a comparison that could not be designed or simulated.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    /// Which gain.
    pub label: String,
    /// Why.
    pub error: String,
}

/// The three gains of Figure 4 under one setup.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The absolute `lambda` of both designs.
    pub lambda: f64,
    /// The runs, `K*` first.
    pub runs: Vec<ComparedRun>,
    /// Gains that could not be designed or simulated.
    pub failures: Vec<Failure>,
    /// Certified when both designs converged and every run is certified.
    pub status: Certification,
}

/// Compare `K*`, Problem 1's gain (`p1`) and Problem 2's gain (`p2`) under `setup` (the paper's
/// Figure 4). `spec` carries `lambda` and the other design parameters; its `time_limit` is one
/// deadline for both designs (a design cut short returns its best feasible gain with status
/// `time_limit`, which is simulated like any other and makes the comparison not certified).
/// A nominal run that cannot be simulated is an error (the setup is at fault); a design that
/// fails is recorded as a [`Failure`] unless its error is the caller's input.
pub fn compare(
    problem: &Problem,
    nominal: &Lqr,
    setup: &Setup,
    spec: &DesignSpec,
    p1: Method,
    p2: Method,
) -> Result<Comparison, ExperimentError> {
    let lambda = spec.absolute_lambda(nominal.cost)?;
    // One deadline for both designs (they run in parallel).
    let deadline = spec
        .time_limit
        .and_then(|d| std::time::Instant::now().checked_add(d));
    let nominal_gain = GainChoice::nominal(nominal);
    let (nom_record, nom_run) = simulate_gain(problem, setup, "K* (nominal)", &nominal_gain)?;
    let design = |objective, method| {
        let s = DesignSpec {
            objective,
            method: Some(method),
            ..spec.clone()
        };
        s.validate()?;
        let hooks = Hooks {
            deadline,
            ..Hooks::default()
        };
        design::solve_with(problem, nominal, &s, hooks)
    };
    let (d1, d2) = rayon::join(
        || design(Objective::Trace, p1),
        || design(Objective::TraceInverse, p2),
    );
    let mut failures = Vec::new();
    let mut certified = nom_record.status.is_certified();
    let mut runs = vec![ComparedRun {
        tag: "nominal",
        record: nom_record,
        run: nom_run,
    }];
    for (tag, fallback, d) in [
        ("p1", format!("Problem 1 ({p1})"), d1),
        ("p2", format!("Problem 2 ({p2})"), d2),
    ] {
        let r = match d {
            Ok(r) => r,
            Err(e) if e.is_input_error() => return Err(e.into()),
            Err(e) => {
                certified = false;
                failures.push(Failure {
                    label: fallback,
                    error: format!("design failed: {e}"),
                });
                continue;
            }
        };
        let label = design_label(&r);
        let gain = GainChoice {
            source: format!("designed here: {label}, lambda = {lambda}"),
            ..GainChoice::designed(r)
        };
        match simulate_gain(problem, setup, &label, &gain) {
            Ok((record, run)) => {
                certified &= record.status.is_certified();
                runs.push(ComparedRun { tag, record, run });
            }
            Err(e) => {
                certified = false;
                failures.push(Failure {
                    label,
                    error: e.to_string(),
                });
            }
        }
    }
    Ok(Comparison {
        lambda,
        runs,
        failures,
        status: if certified {
            Certification::Certified
        } else {
            Certification::NotCertified
        },
    })
}
