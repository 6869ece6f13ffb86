//! Stage 4: Figure 4 (Section V-B). The adversary's Luenberger observer (poles `-15, -5, -2, -2,
//! -1`) on noisy sensors under `K*`, Algorithm 1's and Algorithm 2's ADMIRE gains, from the same
//! initial state and noise; the figure itself is [`crate::report::trajectories::figure4`].

use super::StageRecord;
use super::admire::AdmireResults;
use super::findings::{self, Finding};
use crate::Mat;
use crate::adversary::experiment::{
    self, ExperimentError, ExperimentSpec, GainChoice, RunRecord, Setup,
};
use crate::adversary::{AdversaryRun, Trajectory};
use crate::lqr::Lqr;
use crate::model::Problem;
use crate::paper;
use crate::report::plot::{self, Figure};
use crate::report::trajectories;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The stage's name.
pub const NAME: &str = "Figure 4: adversary's observer under K*, Alg. 1, Alg. 2";

/// Start of the zoomed window of Figure 4's middle column (after the observer's transient).
pub const ZOOM_FROM: f64 = 5.0;

/// Figure 4: one gain's simulation summary.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationRecord {
    /// Gain label.
    pub gain: String,
    /// RMS estimation error per state over `[0, t_end]`.
    pub rms_error: Vec<f64>,
    /// RMS estimation error per state over `[t_end/2, t_end]` (noise-driven part).
    pub rms_error_second_half: Vec<f64>,
    /// Peak `|e_i|`.
    pub peak_error: Vec<f64>,
    /// Running cost at `t_end`.
    pub final_cost: f64,
    /// Largest relative mismatch of the observer poles.
    pub observer_pole_error: f64,
    /// Spectral norm of the adversary's observer gain `L` (large when the pair is nearly
    /// unobservable: the observer must amplify the noisy measurements).
    pub observer_gain_norm: f64,
}

/// Figure 4's experiment.
#[derive(Debug, Clone, Serialize)]
pub struct Figure4Results {
    /// Observer poles.
    pub observer_poles: Vec<f64>,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Horizon.
    pub t_end: f64,
    /// Time step.
    pub dt: f64,
    /// Noise seed.
    pub seed: u64,
    /// Sinusoids per sensor.
    pub sinusoids: usize,
    /// Amplitude of each sinusoid.
    pub magnitude: f64,
    /// Largest frequency (cycles per unit time).
    pub max_frequency: f64,
    /// The three runs, the findings checked on them and their trajectories.
    #[serde(flatten)]
    pub adversary: AdversaryRuns<SimulationRecord>,
}

/// The adversary's runs of a stage (Figure 4 or its sampled twin): a summary per gain, the
/// findings checked on them and the labelled trajectories.
#[derive(Debug, Clone, Serialize)]
pub struct AdversaryRuns<R> {
    /// The runs' summaries, one per gain.
    pub runs: Vec<R>,
    /// The paper's observations (or the appendix's), checked.
    pub findings: Vec<Finding>,
    /// The trajectories of the runs, labelled (the figure's and the CSV's data; not in the
    /// JSON).
    #[serde(skip)]
    pub trajectories: Vec<(String, Trajectory)>,
    /// The CSV column tags of the runs, in order (not in the JSON).
    #[serde(skip)]
    pub tags: [&'static str; 3],
}

impl<R> AdversaryRuns<R> {
    fn tagged(&self) -> Vec<trajectories::Run<'_>> {
        self.trajectories
            .iter()
            .zip(self.tags)
            .map(|((label, trajectory), tag)| trajectories::Run {
                label,
                tag,
                trajectory,
            })
            .collect()
    }

    /// The figure titled `title`: the estimation errors (whole run, and zoomed after
    /// [`ZOOM_FROM`]) and the running cost, one row per gain.
    pub fn figure(&self, title: String) -> Figure {
        trajectories::figure4(Some(title), &self.tagged(), Some(ZOOM_FROM))
    }

    /// The trajectories as CSV.
    pub fn csv(&self) -> String {
        trajectories::runs_csv(&self.tagged())
    }
}

/// CSV column tags of the three runs.
const TAGS: [&str; 3] = ["nominal", "alg1", "alg2"];

/// Simulate the adversary of `setup` under each labelled gain `(label, K)`, in parallel, with no
/// design attached (the stage that designed the gains reports their certification; these runs
/// certify the simulations: observer poles, cost matrix).
pub(super) fn simulate_gains(
    problem: &Problem,
    setup: &Setup,
    gains: &[(&str, &Mat)],
) -> Vec<Result<(RunRecord, AdversaryRun), ExperimentError>> {
    gains
        .par_iter()
        .map(|&(label, k)| {
            let gain = GainChoice {
                k: k.clone(),
                source: label.to_string(),
                design: None,
                user_supplied: false,
            };
            experiment::simulate_gain(problem, setup, label, &gain)
        })
        .collect()
}

/// A run's notes, each prefixed with its label (for the stage's notes).
pub(super) fn run_notes(record: &RunRecord) -> impl Iterator<Item = String> + '_ {
    record
        .notes
        .iter()
        .map(|n| format!("{}: {n}", record.label))
}

impl SimulationRecord {
    /// The summary of a simulated run.
    fn of(record: &RunRecord) -> Self {
        SimulationRecord {
            gain: record.label.clone(),
            rms_error: record.summary.rms_error.clone(),
            rms_error_second_half: record.summary.rms_error_second_half.clone(),
            peak_error: record.summary.peak_error.clone(),
            final_cost: record.summary.final_cost,
            observer_pole_error: record.observer.max_pole_error,
            observer_gain_norm: record.observer.gain_norm,
        }
    }
}

impl Figure4Results {
    /// Figure 4: the estimation errors (whole run, and zoomed after [`ZOOM_FROM`]) and the
    /// running cost, one row per gain.
    pub fn figure(&self) -> Figure {
        self.adversary.figure(format!(
            "Figure 4 — ADMIRE: the adversary's estimation errors and the running cost (λ = 1, observer poles {})",
            self.observer_poles
                .iter()
                .map(|p| plot::tick_label(*p))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    }

    /// The trajectories as CSV (`figures/fig4_trajectories.csv`).
    pub fn csv(&self) -> String {
        self.adversary.csv()
    }
}

/// Run the stage on ADMIRE `problem` with its nominal design `nominal` and the designs of the
/// ADMIRE stage.
pub fn stage(
    problem: &Problem,
    nominal: &Lqr,
    admire: Option<&AdmireResults>,
) -> (Option<Figure4Results>, StageRecord) {
    let start = Instant::now();
    let fail = |msg: String| (None, StageRecord::new(NAME, start, false, true, vec![msg]));
    let Some(ad) = admire else {
        return fail("the ADMIRE designs are missing".into());
    };
    let (Some(a1), Some(a2)) = (&ad.algorithm1, &ad.algorithm2) else {
        return fail("Algorithm 1 or Algorithm 2 failed on ADMIRE; nothing to simulate".into());
    };
    // The setup of `advobs simulate`/`compare` (adversary::experiment), with the paper's observer
    // poles when the problem file has none (the experiment's own default is 3 x eig(A + BK*)).
    let spec = ExperimentSpec {
        observer_poles: match problem.simulation.observer_poles {
            Some(_) => None,
            None => Some(paper::OBSERVER_POLES.iter().map(|&p| (p, 0.0)).collect()),
        },
        ..ExperimentSpec::default()
    };
    let setup = match Setup::resolve(problem, nominal, &spec) {
        Ok(s) => s,
        Err(e) => return fail(e.to_string()),
    };
    let gains = [
        ("K* (nominal)", &nominal.k),
        ("Algorithm 1", &a1.metrics.k),
        ("Algorithm 2", &a2.metrics.k),
    ];
    let mut records = Vec::new();
    let mut trajectories = Vec::new();
    let mut notes = Vec::new();
    for run in simulate_gains(problem, &setup, &gains) {
        let (record, run) = match run {
            Ok(r) => r,
            Err(e) => return fail(e.to_string()),
        };
        notes.extend(run_notes(&record));
        records.push(SimulationRecord::of(&record));
        trajectories.push((record.label, run.trajectory));
    }
    let findings = findings::figure4_findings(&records);
    let ok = notes.is_empty();
    let rec = StageRecord::new(NAME, start, ok, false, notes);
    (
        Some(Figure4Results {
            observer_poles: setup.poles.iter().map(|&(re, _)| re).collect(),
            x0: setup.x0.iter().copied().collect(),
            x0_source: setup.x0_source,
            t_end: setup.settings.t_end,
            dt: setup.settings.dt,
            seed: setup.settings.seed,
            sinusoids: setup.settings.noise.count,
            magnitude: setup.settings.noise.magnitude,
            max_frequency: setup.settings.noise.max_freq_hz,
            adversary: AdversaryRuns {
                runs: records,
                findings,
                trajectories,
                tags: TAGS,
            },
        }),
        rec,
    )
}
