//! The reproduction report as a [`Document`] (rendered to `report.md` and `report.html` by
//! [`crate::report::paper`]), `table1.md`, and the list of the report's figures with their
//! captions.

use super::admire::{self, AdmireResults};
use super::findings::Finding;
use super::intuitive::t_of;
use super::{FigureFile, Results, StageRecord, agreement, ccp_iterations, sweep};
use crate::Mat;
use crate::design::{DesignResult, Method};
use crate::linalg;
use crate::report::figures;
use crate::report::format::{matrix_inline, sig, subscript};
use crate::report::paper::{self, Block, Check, Document, FigureRef, Table};
use crate::report::plot;

fn opt_sig(v: Option<f64>, digits: usize) -> String {
    v.map_or("undefined".into(), |x| sig(x, digits))
}

fn heading(level: u8, text: &str, id: &str) -> Block {
    Block::Heading {
        level,
        text: text.into(),
        id: id.into(),
    }
}

fn p(text: impl Into<String>) -> Block {
    Block::Paragraph(text.into())
}

/// A report section: its heading (level 2, anchor `id`) and the status of the stage whose name
/// starts with `stage`.
fn section(b: &mut Vec<Block>, res: &Results, (title, id): (&str, &str), stage: &str) {
    b.push(heading(2, title, id));
    stage_status(b, res.stage(stage));
}

/// The adversary's runs as a table: the gain and its RMS estimation errors over `t ≥ 10`, then
/// the columns `tail` with each run's `cells` for them.
fn runs_table<'a>(
    caption: String,
    tail: &[&str],
    runs: impl Iterator<Item = (&'a str, &'a [f64], Vec<String>)>,
) -> Block {
    let runs: Vec<_> = runs.collect();
    let n = runs.first().map_or(0, |r| r.1.len());
    let mut header = vec!["gain".to_string()];
    header.extend((1..=n).map(|i| format!("RMS e{} (t ≥ 10)", subscript(i))));
    header.extend(tail.iter().map(|h| h.to_string()));
    let rows = runs
        .into_iter()
        .map(|(gain, rms, cells)| {
            let mut row = vec![gain.to_string()];
            row.extend(rms.iter().map(|v| sig(*v, 3)));
            row.extend(cells);
            row
        })
        .collect();
    Block::Table(Table::new(header, rows).captioned(caption))
}

fn stage_status(blocks: &mut Vec<Block>, rec: Option<&StageRecord>) {
    if let Some(r) = rec {
        let ok = r.status.is_certified();
        let mut text = format!(
            "Stage **{}**: {} in {:.2} s.",
            r.name,
            r.status.as_str().replace('_', " "),
            r.seconds
        );
        if !r.notes.is_empty() {
            text.push_str(&format!(" Notes: {}", r.notes.join(" · ")));
        }
        blocks.push(Block::Status { ok, text });
    }
}

fn findings_block(f: &[Finding]) -> Block {
    Block::Checks(
        f.iter()
            .map(|x| Check {
                claim: x.claim.clone(),
                holds: x.holds,
                evidence: x.evidence.clone(),
            })
            .collect(),
    )
}

/// A design's iterations in words: Algorithm 2's CCP iterations, else the solver's.
fn iterations(r: &DesignResult) -> usize {
    if r.method == Method::Ccp {
        ccp_iterations(r)
    } else {
        r.solver.iterations
    }
}

/// Table I as rows of cells: ours, then the paper's (shaded).
pub fn table1(ad: &AdmireResults) -> Table {
    let mut rows = Vec::new();
    for r in &ad.table {
        let mut row = vec![r.gain.clone(), sig(r.trace_w, 4), opt_sig(r.trace_winv, 4)];
        row.extend(r.eigenvalues.iter().map(|v| sig(*v, 3)));
        row.push(sig(r.lq_excess.max(0.0), 3));
        rows.push(row);
    }
    let first_ref = rows.len();
    for (label, v) in &ad.paper_table {
        let mut row = vec![format!("paper: {label}")];
        row.extend(v.iter().map(|x| format!("{x}")));
        row.push(String::new());
        rows.push(row);
    }
    let n = ad.table.first().map_or(5, |r| r.eigenvalues.len());
    let mut header = vec!["gain".to_string(), "tr(W)".into(), "tr(W⁻¹)".into()];
    header.extend((1..=n).map(|i| format!("λ{}", subscript(i))));
    header.push("tr((P − P*)V)".into());
    Table {
        caption: Some(format!(
            "Table I — ADMIRE, λ = {}, ε = {}, δ = {}: eigenvalues λ₁ ≥ … ≥ λ₅ of W and the traces (shaded: the paper's printed values, its own ADMIRE model)",
            sig(ad.lambda, 2),
            plot::tick_label(ad.epsilon),
            sig(ad.delta, 2)
        )),
        header,
        reference_rows: (first_ref..rows.len()).collect(),
        rows,
    }
}

/// `table1.md`: Table I, the caveat and the checked findings.
pub fn table1_markdown(ad: &AdmireResults) -> String {
    let doc = Document {
        title: "Table I (ADMIRE) — advobs reproduce".into(),
        blocks: vec![
            Block::Table(table1(ad)),
            p(admire::CAVEAT),
            findings_block(&ad.findings),
        ],
    };
    paper::to_markdown(&doc)
}

/// Figure 1's title and Problem 2's legend label in the reproduction.
const FIGURE1_TITLE: &str =
    "Figure 1 — intuitive example: minimum values of Problems 1 and 2 and the Section III bounds";

/// The report's figures that these results can draw, in order, with their captions.
pub fn figure_files(res: &Results) -> Vec<FigureFile> {
    let mut out = Vec::new();
    if let Some(s) = &res.sweep.report {
        out.push(FigureFile {
            stem: "fig1_tradeoff",
            figure: figures::figure1(
                s,
                &format!(
                    "{FIGURE1_TITLE} (ε = {})",
                    plot::tick_label(s.epsilon)
                ),
                "T(λ) (Algorithm 2, CCP, scaled split)",
                Some(("T(λ) (gradient method)", &res.sweep.gradient)),
            ),
            alt: "Figure 1: trade-off between observability and performance, with the Section III bounds",
            caption: "**Figure 1.** Minimum values of Problem 1 (left, `J₁ = min tr(WV)`) and Problem 2 (right, `T = max tr(W_ε⁻¹V⁻¹)`) over λ on the intuitive example, with the bounds of Section III: Theorem 2.1's lower bound on J₁, Theorem 2.2's and Proposition 1's upper bounds on T.",
        });
        out.push(FigureFile {
            stem: "fig2_f_lambda",
            figure: figures::figure2(
                s,
                "Figure 2 — intuitive example: Lemma 1's bound f(λ) on ||K − K*||",
            ),
            alt: "Figure 2: Lemma 1's bound f(lambda)",
            caption: "**Figure 2.** Lemma 1's bound `f(λ)` on `||K − K*||` (with its `O(√λ)` and `O(λ)` regimes) and the measured distances of the designed gains.",
        });
    }
    if let Some(r) = res.admire.as_ref().and_then(|a| a.algorithm2.as_ref()) {
        out.push(FigureFile {
            stem: "fig3_iterations",
            figure: figures::figure3(
                r.history.as_deref().unwrap_or(&[]),
                "Figure 3 — ADMIRE: the Gramian over Algorithm 2's iterations (λ = 1)",
            ),
            alt: "Figure 3: Gramian eigenvalues and tr(W^-1) over Algorithm 2's iterations",
            caption: "**Figure 3.** Eigenvalues `λᵢ(W)` (left, log scale) and `tr(W⁻¹)` (right) of the observability Gramian of `(A + BK_j, C)` over the iterations of Algorithm 2 on ADMIRE (λ = 1, ε = 10⁻⁵, δ = 10).",
        });
    }
    if let Some(d) = &res.discrete {
        out.push(FigureFile {
            stem: "figd_adversary",
            figure: d.figure(),
            alt: "Sampled Figure 4: the adversary's estimation errors and the running cost at dt = 0.05",
            caption: "**Figure D.** Figure 4 for ADMIRE sampled at dt = 0.05: the discrete adversary's estimation errors `e_k = x_k − x̂_k` (stairs at the samples `t = k dt`), the same for t ≥ 5 zoomed, and the running cost `Σ x'Qx + 2x'Nu + u'Ru`, under (a) the DLQR gain `K*`, (b) discrete Problem 1 (dual search) and (c) discrete Problem 2 (CCP), all at λ = 1; observer poles `z = exp(s dt)` of the paper's.",
        });
    }
    if let Some(f) = &res.figure4 {
        out.push(FigureFile {
            stem: "fig4_adversary",
            figure: f.figure(),
            alt: "Figure 4: the adversary's estimation errors and the running cost",
            caption: "**Figure 4.** The adversary's estimation errors `e = x − x̂` per state (left; the transient from `e(0) = x(0)`), the same for t ≥ 5 on a zoomed axis (middle: the noise-driven part, where the designs differ) and the running LQ cost (right), under (a) the nominal gain `K*`, (b) Algorithm 1 and (c) Algorithm 2, all at λ = 1. Axes are shared down each column.",
        });
    }
    out
}

fn intuitive_section(b: &mut Vec<Block>, res: &Results) {
    section(
        b,
        res,
        ("Intuitive example (Section V-A)", "intuitive"),
        "intuitive",
    );
    let Some(it) = &res.intuitive else { return };
    b.push(p(format!(
        "`dx/dt = [[0, 1], [0, 0]] x + [1, 1]' u`, `y = [1, 0] x`, `Q = 0.2 I`, `R = 1`, `V = I`, ε = {}, δ = {}. Algorithm 2 starts from `K*`. At λ = 0.01 it runs with the paper's DC split; at λ = 0.1 the paper's split makes `tr(Y)` creep up by tens per iteration and misses δ = 10⁻³ within {} iterations, so the reported design uses the scaled split (`Split::Scaled`, same subproblem family, blocks rescaled), which converges to the brute-force optimum.",
        plot::tick_label(it.epsilon),
        plot::tick_label(it.delta),
        it.ccp_max_iterations
    )));
    let rows: Vec<Vec<String>> = it
        .matrices
        .iter()
        .map(|m| {
            let ours = linalg::dense::from_rows(&m.ours).unwrap_or_else(|| Mat::zeros(0, 0));
            let paper_m = linalg::dense::from_rows(&m.paper).unwrap_or_else(|| Mat::zeros(0, 0));
            vec![
                m.label.clone(),
                format!("`{}`", matrix_inline(&ours, 4)),
                format!("`{}`", matrix_inline(&paper_m, 4)),
                format!("{:.1e}", m.max_abs_difference),
                if !m.meaningful {
                    "not comparable (ridge; compare T)".into()
                } else if m.within_tolerance {
                    "within 5e-4".into()
                } else {
                    "**differs**".into()
                },
            ]
        })
        .collect();
    b.push(Block::Table(
        Table::new(
            ["matrix", "ours", "paper", "max |difference|", "verdict"],
            rows,
        )
        .captioned("Closed-loop matrices: ours vs the paper's printed ones"),
    ));
    b.push(p("At λ = 0.1 the objective `T = tr(W_ε⁻¹V⁻¹)` is flat along a ridge of gains that nearly decouple x₁ from x₂ (upper-right entry of `A + BK` near 0), so different solvers stop at visibly different `K` with almost the same `T`; the meaningful comparison is `T`:"));
    let trows: Vec<Vec<String>> =
        it.t.iter()
            .map(|t| {
                vec![
                    sig(t.lambda, 2),
                    format!("{} ({} split)", sig(t.ccp, 6), t.ccp_split),
                    format!(
                        "{} (excess {})",
                        sig(t.paper_gain, 6),
                        sig(t.paper_gain_lq_excess, 6)
                    ),
                    opt_sig(t.gradient, 6),
                    t.brute_force.map_or("—".into(), |v| sig(v, 6)),
                ]
            })
            .collect();
    let theader = [
        "λ",
        "T, our Algorithm 2",
        "T of the paper's gain",
        "T, gradient method",
        "brute-force optimum",
    ];
    b.push(Block::Table(Table::new(theader, trows).captioned(
        "Problem 2's objective T = tr(W_ε⁻¹V⁻¹) (larger is better)",
    )));
    let items: Vec<String> = it
        .designs
        .iter()
        .map(|d| {
            format!(
                "{}{} — {}: status `{}`, {} iterations, T = {}, excess {} (λ = {}), {:.2} s",
                d.label,
                if d.counts { "" } else { " [not counted]" },
                d.settings,
                d.result.status.name(),
                iterations(&d.result),
                opt_sig(t_of(&d.result.metrics), 6),
                sig(d.result.metrics.lq_excess, 4),
                sig(d.result.lambda, 2),
                d.result.solver.solve_seconds
            )
        })
        .collect();
    b.push(p("The designs:"));
    b.push(Block::List(items));
    b.push(p("The findings of Section V-A, checked on our numbers:"));
    b.push(findings_block(&it.findings));
}

fn sweep_section(b: &mut Vec<Block>, res: &Results, figs: &[FigureRef]) {
    let title = "Figures 1 and 2: the trade-off and the bounds of Section III";
    section(b, res, (title, "fig12"), "Figures 1-2");
    if let Some(s) = &res.sweep.report {
        b.push(p(format!(
            "{} values of λ from {} to {} (log-spaced; the range starts below λ* so that Theorem 2.2's bound shows). Problem 1 by the dual search (exact; it agrees with Algorithm 1, see below), Problem 2 by Algorithm 2 (scaled split) with the gradient method's values as extra markers; the bounds are Theorem 2 and Proposition 1, checked on every designed gain ({} of {} points certified). λ* of Theorem 2.2 is {}: above it the Theorem 2.2 bound on T is infinite.",
            s.points.len(),
            plot::tick_label(sweep::LAMBDA_MIN),
            plot::tick_label(sweep::LAMBDA_MAX),
            s.certified_points,
            s.points.len(),
            sig(s.lambda_star, 4)
        )));
    }
    for id in ["fig1_tradeoff", "fig2_f_lambda"] {
        if let Some(f) = figs.iter().find(|f| f.id == id) {
            b.push(Block::Figure(f.clone()));
        }
    }
    if res.sweep.report.is_some() {
        b.push(findings_block(&res.sweep.findings));
    }
}

fn admire_section(b: &mut Vec<Block>, res: &Results, figs: &[FigureRef]) {
    let title = "ADMIRE aircraft: Table I (Section V-B)";
    section(b, res, (title, "table1"), "ADMIRE");
    if let Some(ad) = &res.admire {
        b.push(p(format!(
            "n = 5 states, m = 7 inputs, the adversary measures states 1, 3, 5 (α, p, r); `Q = I`, `R = 10 I`, `V = I`, λ = {}, ε = {}, Algorithm 2 with the paper's split and δ = {} (\"scaled according to this setup's cost function\"), started at `K*`.",
            sig(ad.lambda, 2),
            plot::tick_label(ad.epsilon),
            sig(ad.delta, 2)
        )));
        b.push(Block::Table(table1(ad)));
        b.push(p(format!("**Why the numbers differ.** {}", admire::CAVEAT)));
        b.push(p(
            "The qualitative findings of Section V-B, checked on our numbers:",
        ));
        b.push(findings_block(&ad.findings));
        for (label, r) in [
            ("Algorithm 1", &ad.algorithm1),
            ("Algorithm 2", &ad.algorithm2),
            ("gradient method", &ad.gradient),
        ] {
            if let Some(r) = r {
                b.push(p(format!(
                    "{label}: status `{}`, {}, {:.2} s, constraint slack {:.1e}.",
                    r.status.name(),
                    if r.method == Method::Ccp {
                        format!("{} CCP iterations", ccp_iterations(r))
                    } else {
                        format!("{} iterations", r.solver.iterations)
                    },
                    r.solver.solve_seconds,
                    r.constraint_slack
                )));
            }
        }
    }
    b.push(heading(
        2,
        "Figure 3: Algorithm 2's iterations on ADMIRE",
        "fig3",
    ));
    match figs.iter().find(|f| f.id == "fig3_iterations") {
        Some(f) => {
            b.push(p("The paper's observations on Figure 3, checked on our iterations. Data: `figures/fig3_iterations.csv`."));
            if let Some(ad) = &res.admire {
                b.push(findings_block(&ad.figure3_findings));
            }
            b.push(Block::Figure(f.clone()));
        }
        None => b.push(Block::Status {
            ok: false,
            text: "Algorithm 2 did not return a history on ADMIRE; no Figure 3.".into(),
        }),
    }
}

fn figure4_section(b: &mut Vec<Block>, res: &Results, figs: &[FigureRef]) {
    let title = "Figure 4: the adversary's observer under the three gains";
    section(b, res, (title, "fig4"), "Figure 4");
    let Some(f4) = &res.figure4 else { return };
    b.push(p(format!(
        "The adversary knows `A + BK` and runs a Luenberger observer with poles {} on `y = Cx + n(t)`, `n` = {} sinusoids per sensor with amplitude {} and frequencies in (0, {}] (seed {}), from `x̂(0) = 0`; `x(0)` is {}: `{}`. Exact first-order-hold simulation on t ∈ [0, {}] with step {}. Data: `figures/fig4_trajectories.csv`.",
        f4.observer_poles.iter().map(|x| plot::tick_label(*x)).collect::<Vec<_>>().join(", "),
        f4.sinusoids,
        plot::tick_label(f4.magnitude),
        sig(f4.max_frequency, 3),
        f4.seed,
        f4.x0_source,
        matrix_inline(&Mat::from_row_slice(1, f4.x0.len(), &f4.x0), 3),
        plot::tick_label(f4.t_end),
        plot::tick_label(f4.dt)
    )));
    if let Some(f) = figs.iter().find(|f| f.id == "fig4_adversary") {
        b.push(Block::Figure(f.clone()));
    }
    b.push(runs_table(
        "Noise-driven estimation error (RMS over t ∈ [10, 20]) and running cost".into(),
        &["J(20)", "‖L‖ (observer gain)"],
        f4.adversary.runs.iter().map(|r| {
            let cells = vec![sig(r.final_cost, 4), sig(r.observer_gain_norm, 3)];
            (r.gain.as_str(), r.rms_error_second_half.as_slice(), cells)
        }),
    ));
    b.push(findings_block(&f4.adversary.findings));
    b.push(p("The initial transient is set by `x(0)` and the observer poles, the same for every gain; the designs act on the noise-driven part: the nearer `(A + BK, C)` is to unobservable, the larger the observer gain `L` that places the same poles, and the more the sensor noise is amplified into the estimate. These RMS values depend on the noise draw and on `x(0)` (see `results.json`), the verdicts above on this draw only."));
}

fn discrete_section(b: &mut Vec<Block>, res: &Results, figs: &[FigureRef]) {
    let title = "Appendix: discrete time (the sampled examples at dt = 0.05)";
    section(b, res, (title, "discrete"), "Discrete time");
    let Some(d) = &res.discrete else { return };
    b.push(p(format!(
        "Beyond the paper (issue 16, derivations in `docs/discrete-time.md`): both examples sampled by zero-order hold at dt = {} (`advobs c2d`: exact `e^(A dt)`, the sampled-data weights `Q_d`, `N_d`, `R_d` of the continuous cost by Van Loan's integral), so that the discrete cost equals the continuous cost of the held input and λ carries over. The adversary reads the samples `y_k = C x_k`. Problem 1 by the dual search (one DARE per step) and the Schur-complement SDP; Problem 2 by the gradient method (adjoint Stein gradients) and the discrete CCP (the analogue of Algorithm 2: the tangent of `X ↦ X⁻¹` as the convex majorant, section (d)), whose stopping tolerance is the continuous δ times dt. The intuitive example runs at λ = 0.1.",
        plot::tick_label(d.dt)
    )));
    let mut rows = Vec::new();
    for e in &d.examples {
        for x in &e.designs {
            rows.push(vec![
                e.example.clone(),
                x.label.clone(),
                opt_sig(x.value, 7),
                opt_sig(x.lq_excess, 3),
                opt_sig(x.spectral_radius, 4),
                match x.bounds_hold {
                    Some(true) => "hold".into(),
                    Some(false) => "**violated**".into(),
                    None => "—".into(),
                },
                x.iterations.to_string(),
                if x.certified {
                    "certified".into()
                } else {
                    format!("**not certified** {}", x.error.clone().unwrap_or_default())
                },
            ]);
        }
    }
    let header = [
        "example",
        "design",
        "value",
        "tr((P − P*)V)",
        "ρ(A + BK)",
        "bounds",
        "iterations",
        "status",
    ];
    b.push(Block::Table(Table::new(header, rows).captioned(format!(
        "The sampled designs (dt = {}): Problem 1's value is tr(W V), Problem 2's T = tr(W_ε⁻¹ V⁻¹); the bounds are Lemma 1d with Theorem 2d (Problem 1) or Theorem 2d and Proposition 1d (Problem 2)",
        plot::tick_label(d.dt)
    ))));
    let header = [
        "example",
        "J*_d",
        "‖K*_d − K*‖/‖K*‖",
        "‖K*_d − K*(I + hM*/2)‖/‖K*‖",
        "h J1_d",
        "J1 (continuous)",
        "O(h²) remainder",
        "T(K*_d)",
        "T_d / h",
    ];
    let rows = d
        .examples
        .iter()
        .map(|e| {
            vec![
                e.example.clone(),
                sig(e.j_star, 6),
                sig(e.gain_difference, 3),
                sig(e.gain_remainder, 3),
                opt_sig(e.problem1_scaled, 6),
                opt_sig(e.problem1_continuous, 6),
                opt_sig(e.problem1_remainder, 2),
                opt_sig(e.t_star, 6),
                opt_sig(e.problem2_scaled, 6),
            ]
        })
        .collect();
    b.push(Block::Table(Table::new(header, rows).captioned("The sampled problems against the continuous ones (docs/discrete-time.md (e)): `h J1_d = J1 + (h/2) tr(CVC') + O(h²)`, `K*_d = K*(I + (h/2) M*) + O(h²)`")));
    if let Some(f) = figs.iter().find(|f| f.id == "figd_adversary") {
        b.push(Block::Figure(f.clone()));
    }
    b.push(runs_table(
        format!(
            "The sampled adversary on ADMIRE ({} samples, observer poles {}; data: `figures/figd_trajectories.csv`)",
            d.samples,
            d.observer_poles
                .iter()
                .map(|z| sig(*z, 3))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        &["J_N", "‖L‖", "max |z| (observer)"],
        d.adversary.runs.iter().map(|r| {
            let cells = vec![
                sig(r.final_cost, 4),
                sig(r.observer_gain_norm, 3),
                sig(r.observer_pole_radius, 4),
            ];
            (r.gain.as_str(), r.rms_error_second_half.as_slice(), cells)
        }),
    ));
    b.push(findings_block(&d.adversary.findings));
}

fn agreement_section(b: &mut Vec<Block>, res: &Results) {
    let title = "Problem 1 both ways: Algorithm 1 (SDP) vs the dual search";
    section(b, res, (title, "problem1"), "Problem 1");
    b.push(p(format!(
        "Problem 1 is convex (Theorem 3), so the SDP of Algorithm 1 and the scalar dual search (an LQR gain with the adversary's outputs penalised, one Riccati solve per step) must give the same optimum. Agreement required: {} relative on tr(WV), {} relative on K (Frobenius).",
        plot::tick_label(agreement::AGREEMENT_TRACE),
        plot::tick_label(agreement::AGREEMENT_GAIN)
    )));
    let header = [
        "example",
        "λ",
        "tr(WV), dual",
        "tr(WV), SDP",
        "rel. diff tr(WV)",
        "rel. diff K",
        "seconds dual / SDP",
        "agree",
    ];
    let rows = res
        .problem1_agreement
        .iter()
        .map(|r| {
            vec![
                r.example.clone(),
                sig(r.lambda, 2),
                opt_sig(r.trace_wv_dual, 8),
                opt_sig(r.trace_wv_sdp, 8),
                r.trace_wv_relative_difference
                    .map_or("—".into(), |x| format!("{x:.1e}")),
                r.gain_relative_difference
                    .map_or("—".into(), |x| format!("{x:.1e}")),
                format!("{:.4} / {:.4}", r.dual_seconds, r.sdp_seconds),
                if r.agree {
                    "yes".into()
                } else {
                    "**no**".into()
                },
            ]
        })
        .collect();
    b.push(Block::Table(
        Table::new(header, rows).captioned("Problem 1 optimum by both methods"),
    ));
}

/// The report: the stages, then Section V-A, Figures 1–2, Table I, Figures 3 and 4 and the
/// Problem 1 comparison, with the figures `figs` (as written by the caller, by stem) inline.
pub fn document(res: &Results, figs: &[FigureRef]) -> Document {
    let mut b = Vec::new();
    let ok_all = res.status.is_certified();
    b.push(p(format!(
        "Every numerical result of Fotiadis & Topcu, \"Adversarial Observability and Performance Trade-offs in Optimal Control\" (Section V), recomputed by `advobs reproduce`{} with {} ({} threads, {:.1} s). All numbers are in `results.json`; figures are under `figures/` as SVG and PNG.",
        if res.quick { " --quick" } else { "" },
        res.program,
        res.threads,
        res.wall_seconds
    )));
    b.push(Block::Status {
        ok: ok_all,
        text: if ok_all {
            "Every stage is certified (designs converged; residuals, constraint slack and stability checked).".into()
        } else {
            "Some stage is **not certified** (see below); the report shows the best results found.".into()
        },
    });
    let rows = res
        .stages
        .iter()
        .map(|s| {
            vec![
                s.name.clone(),
                s.status.as_str().replace('_', " "),
                format!("{:.2}", s.seconds),
            ]
        })
        .collect();
    b.push(Block::Table(
        Table::new(["stage", "status", "seconds"], rows).captioned("Stages"),
    ));
    intuitive_section(&mut b, res);
    sweep_section(&mut b, res, figs);
    admire_section(&mut b, res, figs);
    figure4_section(&mut b, res, figs);
    agreement_section(&mut b, res);
    discrete_section(&mut b, res, figs);
    b.push(heading(2, "Files", "files"));
    b.push(Block::List(
        res.files.iter().map(|f| format!("`{f}`")).collect(),
    ));
    Document {
        title: "advobs reproduce — Adversarial Observability and Performance Trade-offs in Optimal Control".into(),
        blocks: b,
    }
}
