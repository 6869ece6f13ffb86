//! Algorithm 2 (the sequential SDP for Problem 2: Lemma 4, eq. (17), Theorem 4, Remark 5)
//! against independent numbers: the paper's printed closed loops for the intuitive example
//! (Section V-A), a brute-force optimum over `K` for `lambda = 0.1` (`T = 20003.9`,
//! `paper::BRUTE_FORCE_T_01`, computed from scratch by `tests/brute_force.rs`), the
//! majorisation identities of (17) (`tr(Y V^-1) <= T(K)`, monotone CCP objective), Lyapunov
//! recomputation of every reported metric, and the qualitative ADMIRE pattern of Table I.

use advobs::Mat;
use advobs::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use advobs::design::{DesignError, DesignResult, IterationRecord, Method, Objective, Status};
use advobs::lqr::Lqr;
use advobs::metrics;
use advobs::model::Problem;

mod common;

use common::{max_abs_diff, paper};

fn load(name: &str) -> (Problem, Lqr) {
    common::load(&format!("examples/{name}"))
}

/// The paper's `A + B K_hat` for `lambda = 0.01` (Section V-A).
fn paper_closed_loop_001() -> Mat {
    common::paper_matrix(&paper::CLOSED_LOOP_001)
}

/// Brute-force optimum of Problem 2 on the intuitive example, `lambda = 0.1`, `eps = 1e-4`
/// (`tests/brute_force.rs`).
const BRUTE_FORCE_T_01: f64 = paper::BRUTE_FORCE_T_01;

fn t_of(r: &DesignResult) -> f64 {
    r.metrics
        .trace_weps_inv_vinv
        .expect("T is defined at the result")
}

/// Checks shared by every run: the history is recomputed from each `K_j` (its numbers agree
/// with independent formulas), the result is the best feasible iterate, and it is feasible.
fn check_run(r: &DesignResult, problem: &Problem, nominal: &Lqr, lambda: f64, eps: f64) {
    assert_eq!(r.objective, Objective::TraceInverse);
    assert_eq!(r.method, Method::Ccp);
    let h = r.history.as_ref().expect("CCP records a history");
    assert!(h.len() >= 2, "at least one subproblem was solved");
    // Iteration 0 is K* (Remark 5), evaluated independently here.
    let m0 = metrics::evaluate(problem, nominal, &nominal.k, Some(eps)).unwrap();
    let t0 = m0.trace_weps_inv_vinv.unwrap();
    assert!((h[0].t - t0).abs() <= 1e-9 * t0, "{} vs {t0}", h[0].t);
    assert!(h[0].lq_excess.abs() < 1e-9 && h[0].feasible);
    assert!(
        (h[0].trace_y.unwrap() - t0).abs() <= 1e-9 * t0,
        "Y_0 = W_eps(K*)^-1"
    );
    let v_is_identity = problem.v == Mat::identity(problem.n(), problem.n());
    let mut last_seconds = 0.0;
    for (i, rec) in h.iter().enumerate() {
        assert_eq!(rec.iteration, i);
        assert!(rec.seconds >= last_seconds);
        last_seconds = rec.seconds;
        if !rec.t.is_finite() {
            assert!(!rec.feasible);
            continue;
        }
        assert_eq!(rec.feasible, rec.lq_excess <= lambda * (1.0 + 1e-9));
        // T and tr(W^-1) agree with the reported eigenvalues of W_eps and W.
        if v_is_identity {
            let from_eig: f64 = rec.weps_eigenvalues.iter().map(|l| 1.0 / l).sum();
            assert!(
                (from_eig - rec.t).abs() <= 1e-6 * rec.t,
                "{from_eig} vs {}",
                rec.t
            );
        }
        if let Some(twi) = rec.trace_winv {
            let from_eig: f64 = rec.gramian_eigenvalues.iter().map(|l| 1.0 / l).sum();
            assert!((from_eig - twi).abs() <= 1e-6 * twi);
        }
        // W_eps - W solves a Lyapunov equation with eps I >= 0, so W_eps >= W (Weyl).
        for (we, w) in rec.weps_eigenvalues.iter().zip(&rec.gramian_eigenvalues) {
            assert!(we >= &(w * (1.0 - 1e-9)), "eig W_eps {we} < eig W {w}");
        }
        assert!(rec.gramian_eigenvalues.windows(2).all(|w| w[0] >= w[1]));
    }
    // The result: feasible, its metrics recomputed from K, and the best feasible iterate.
    let m = metrics::evaluate(problem, nominal, &r.metrics.k, Some(eps)).unwrap();
    assert!((m.trace_weps_inv_vinv.unwrap() - t_of(r)).abs() <= 1e-9 * t_of(r));
    assert!(
        m.lq_excess <= lambda * (1.0 + 1e-9),
        "excess {}",
        m.lq_excess
    );
    assert!(r.constraint_slack >= -1e-9 * lambda);
    assert!(r.metrics.evidence.max_real_closed_loop_eigenvalue < 0.0);
    let best = h
        .iter()
        .filter(|x| x.feasible)
        .map(|x| x.t)
        .fold(f64::NEG_INFINITY, f64::max);
    // (A repaired, pulled-inside iterate may be marginally below its raw record.)
    assert!(
        t_of(r) >= best * (1.0 - 1e-5),
        "{} < best feasible {best}",
        t_of(r)
    );
    assert!(r.solver.iterations > 0 && r.solver.primal_residual.is_some());
}

/// `tr(Y_j)` never decreases between iterates beyond solver tolerance (each subproblem contains
/// its linearisation point).
fn assert_trace_y_monotone(h: &[IterationRecord]) {
    for w in h.windows(2) {
        let (a, b) = (w[0].trace_y.unwrap(), w[1].trace_y.unwrap());
        assert!(
            b >= a - 1e-6 * a.abs().max(1.0),
            "tr(Y) fell from {a} to {b} at iteration {}",
            w[1].iteration
        );
    }
}

/// With exact subproblems `tr(Y V^-1) <= T(K)` (Y ⪯ W_eps(K)^-1 by LMI2).
fn assert_majorised(h: &[IterationRecord]) {
    for rec in h {
        let ty = rec.trace_y.unwrap();
        assert!(
            ty <= rec.t * (1.0 + 1e-5),
            "tr(Y) = {ty} > T = {} at iteration {}",
            rec.t,
            rec.iteration
        );
    }
}

#[test]
fn intuitive_lambda_001_reproduces_the_paper() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.01, 1e-4);
    let s = CcpSettings {
        epsilon: eps,
        delta: 1e-3,
        max_iterations: 60,
        ..Default::default()
    };
    assert_eq!(s.split, Split::Paper);
    let mut seen = Vec::new();
    let r = ccp::solve_with_progress(&p, &nominal, lambda, &s, &mut |rec| {
        seen.push((rec.iteration, rec.t))
    })
    .unwrap();
    assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
    let d = max_abs_diff(&r.metrics.closed_loop, &paper_closed_loop_001());
    assert!(
        d < 5e-4,
        "A + BK_hat = {} differs by {d}",
        r.metrics.closed_loop
    );
    // The brute-force optimum at lambda = 0.01 (`paper::BRUTE_FORCE_T_001`, `tests/brute_force.rs`).
    assert!(
        (t_of(&r) - paper::BRUTE_FORCE_T_001).abs() < 5e-3,
        "T = {}",
        t_of(&r)
    );
    let h = r.history.as_ref().unwrap();
    assert!(
        (10..=30).contains(&(h.len() - 1)),
        "{} iterations",
        h.len() - 1
    );
    // The callback saw every record, in order.
    assert_eq!(seen.len(), h.len());
    assert!(
        seen.iter()
            .zip(h)
            .all(|(a, b)| a.0 == b.iteration && a.1.to_bits() == b.t.to_bits())
    );
    check_run(&r, &p, &nominal, lambda, eps);
    assert_trace_y_monotone(h);
    assert_majorised(h);
    // The constraint is active at the paper's solution.
    assert!(
        r.constraint_slack < 1e-6 * lambda + 1e-9,
        "slack {}",
        r.constraint_slack
    );
}

#[test]
fn intuitive_lambda_001_exact_relinearisation_is_monotone_in_t() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.01, 1e-4);
    let s = CcpSettings {
        epsilon: eps,
        max_iterations: 60,
        relinearize_at_exact: true,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
    assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
    check_run(&r, &p, &nominal, lambda, eps);
    let h = r.history.as_ref().unwrap();
    for w in h.windows(2) {
        assert!(
            w[1].t >= w[0].t * (1.0 - 1e-7),
            "T fell {} -> {}",
            w[0].t,
            w[1].t
        );
    }
    assert_majorised(h);
    let d = max_abs_diff(&r.metrics.closed_loop, &paper_closed_loop_001());
    assert!(
        d < 5e-4,
        "A + BK_hat = {} differs by {d}",
        r.metrics.closed_loop
    );
}

#[test]
fn intuitive_lambda_01_scaled_split_reaches_the_brute_force_optimum() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.1, 1e-4);
    let s = CcpSettings {
        epsilon: eps,
        max_iterations: 60,
        split: Split::Scaled,
        p_split: Split::Scaled,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
    assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
    check_run(&r, &p, &nominal, lambda, eps);
    let t = t_of(&r);
    assert!(t >= 0.99 * BRUTE_FORCE_T_01, "T = {t}");
    assert!(
        t <= BRUTE_FORCE_T_01 * 1.001,
        "T = {t} above the brute-force optimum"
    );
    let h = r.history.as_ref().unwrap();
    assert!(h.len() - 1 <= 30, "{} iterations", h.len() - 1);
    assert_trace_y_monotone(h);
    assert_majorised(h);
    // About 2/eps per unobservable direction: the pair is nearly unobservable.
    assert!(*r.metrics.gramian_eigenvalues.last().unwrap() < 1e-6);
}

#[test]
fn intuitive_lambda_01_scaled_split_exact_relinearisation_is_monotone_in_t() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.1, 1e-4);
    let s = CcpSettings {
        epsilon: eps,
        max_iterations: 60,
        split: Split::Scaled,
        relinearize_at_exact: true,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
    check_run(&r, &p, &nominal, lambda, eps);
    let h = r.history.as_ref().unwrap();
    for w in h.windows(2) {
        assert!(
            w[1].t >= w[0].t * (1.0 - 1e-6),
            "T fell {} -> {}",
            w[0].t,
            w[1].t
        );
    }
    assert!(t_of(&r) >= 0.99 * BRUTE_FORCE_T_01, "T = {}", t_of(&r));
}

#[test]
fn intuitive_lambda_01_whitened_split_reaches_the_brute_force_optimum() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.1, 1e-4);
    for exact in [false, true] {
        let s = CcpSettings {
            epsilon: eps,
            max_iterations: 60,
            split: Split::Whitened,
            p_split: Split::Whitened,
            relinearize_at_exact: exact,
            ..Default::default()
        };
        let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
        assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
        check_run(&r, &p, &nominal, lambda, eps);
        let t = t_of(&r);
        assert!(t >= 0.9999 * BRUTE_FORCE_T_01, "T = {t}");
        assert!(
            t <= BRUTE_FORCE_T_01 * 1.0001,
            "T = {t} above the brute-force optimum"
        );
        let h = r.history.as_ref().unwrap();
        assert!(h.len() - 1 <= 30, "{} iterations", h.len() - 1);
        assert_trace_y_monotone(h);
        assert_majorised(h);
        if exact {
            for w in h.windows(2) {
                assert!(
                    w[1].t >= w[0].t * (1.0 - 1e-6),
                    "T fell {} -> {}",
                    w[0].t,
                    w[1].t
                );
            }
        }
        // No subproblem needed a retry.
        assert!(
            !r.notes.iter().any(|n| n.contains("retry")),
            "{:?}",
            r.notes
        );
    }
    // lambda = 0.01: the paper's matrix again.
    let s = CcpSettings {
        split: Split::Whitened,
        p_split: Split::Whitened,
        max_iterations: 60,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, 0.01, &s).unwrap();
    assert_eq!(r.status, Status::Converged);
    check_run(&r, &p, &nominal, 0.01, eps);
    let d = max_abs_diff(&r.metrics.closed_loop, &paper_closed_loop_001());
    assert!(
        d < 5e-4,
        "A + BK_hat = {} differs by {d}",
        r.metrics.closed_loop
    );
}

/// The paper's split at `lambda = 0.1`: `tr(Y)` creeps up by tens per iteration, so the absolute
/// rule is not met within the cap; the best feasible iterate is returned, feasible and below the
/// brute-force optimum. With the relative rule the run stops on its own.
#[test]
fn intuitive_lambda_01_paper_split_hits_the_cap_and_returns_the_best_feasible_iterate() {
    let (p, nominal) = load("intuitive.toml");
    let (lambda, eps) = (0.1, 1e-4);
    let s = CcpSettings {
        epsilon: eps,
        max_iterations: 120,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
    assert_eq!(r.status, Status::MaxIterations);
    assert!(!r.status.is_certified());
    check_run(&r, &p, &nominal, lambda, eps);
    let h = r.history.as_ref().unwrap();
    assert_eq!(h.len(), 121);
    assert_trace_y_monotone(h);
    assert_majorised(h);
    for rec in h.iter().filter(|x| x.feasible) {
        assert!(
            rec.t <= BRUTE_FORCE_T_01 * 1.001,
            "feasible T = {} above the optimum",
            rec.t
        );
    }

    let rel = CcpSettings {
        relative_delta: Some(0.05),
        ..s
    };
    let r = ccp::solve(&p, &nominal, lambda, &rel).unwrap();
    assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
    let h = r.history.as_ref().unwrap();
    assert!(h.len() - 1 < 120);
    let (a, b) = (
        h[h.len() - 2].trace_y.unwrap(),
        h[h.len() - 1].trace_y.unwrap(),
    );
    assert!((b - a).abs() < 0.05 * b);
}

#[test]
fn retries_recover_from_a_failed_subproblem_and_failures_are_reported() {
    let (p, nominal) = load("intuitive.toml");
    // Two interior-point iterations cannot solve a subproblem; the retries raise the limit.
    let mut s = CcpSettings {
        max_iterations: 3,
        ..Default::default()
    };
    s.sdp.max_iter = 2;
    let r = ccp::solve(&p, &nominal, 0.01, &s).unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("solved on retry 1")),
        "{:?}",
        r.notes
    );
    assert_eq!(r.history.as_ref().unwrap().len(), 4);
    // Without retries the first subproblem fails: an error, not a silent K*.
    s.retries = 0;
    match ccp::solve(&p, &nominal, 0.01, &s) {
        Err(DesignError::FirstSubproblem { reason }) => assert!(!reason.is_empty()),
        other => panic!("expected a failure, got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_errors() {
    let (p, nominal) = load("intuitive.toml");
    for lambda in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            ccp::solve(&p, &nominal, lambda, &CcpSettings::default()),
            Err(DesignError::BadParameter { name: "lambda", .. })
        ));
    }
    for (s, name) in [
        (
            CcpSettings {
                epsilon: 0.0,
                ..Default::default()
            },
            "epsilon",
        ),
        (
            CcpSettings {
                delta: -1.0,
                ..Default::default()
            },
            "delta",
        ),
        (
            CcpSettings {
                relative_delta: Some(0.0),
                ..Default::default()
            },
            "relative_delta",
        ),
        (
            CcpSettings {
                constraint_margin: 1.0,
                ..Default::default()
            },
            "constraint_margin",
        ),
    ] {
        match ccp::solve(&p, &nominal, 0.01, &s) {
            Err(DesignError::BadParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected BadParameter, got {other:?}"),
        }
    }
}

/// ADMIRE (Section V-B, Table I): Algorithm 2 with the paper's parameters drives the smallest
/// eigenvalue of `W` down by more than 10x while the other four barely move, and `T` rises with
/// it. (This model's nominal numbers differ from the paper's; see examples/admire.toml.)
fn admire_run(split: Split, p_split: Split) -> DesignResult {
    let (p, nominal) = load("admire.toml");
    let (lambda, eps) = (1.0, 1e-5);
    let s = CcpSettings {
        epsilon: eps,
        delta: 10.0,
        max_iterations: 200,
        split,
        p_split,
        ..Default::default()
    };
    let r = ccp::solve(&p, &nominal, lambda, &s).unwrap();
    assert_eq!(r.status, Status::Converged, "notes: {:?}", r.notes);
    check_run(&r, &p, &nominal, lambda, eps);
    let k0 = metrics::evaluate(&p, &nominal, &nominal.k, Some(eps)).unwrap();
    let h = r.history.as_ref().unwrap();
    eprintln!(
        "ADMIRE ({split:?}/{p_split:?} split): {} iterations; K*: tr W = {:.4}, tr W^-1 = {:.2}, T = {:.2}, \
         eig W = {:.4?}; result: tr W = {:.4}, tr W^-1 = {:.2}, T = {:.2}, eig W = {:.4?}, \
         excess = {:.6}; smallest eigenvalue of W {:.4e} -> {:.4e}",
        h.len() - 1,
        k0.trace_w,
        k0.trace_winv.unwrap(),
        k0.trace_weps_inv_vinv.unwrap(),
        k0.gramian_eigenvalues,
        r.metrics.trace_w,
        r.metrics.trace_winv.unwrap(),
        t_of(&r),
        r.metrics.gramian_eigenvalues,
        r.metrics.lq_excess,
        k0.gramian_eigenvalues[4],
        r.metrics.gramian_eigenvalues[4]
    );
    let (e0, e1) = (&k0.gramian_eigenvalues, &r.metrics.gramian_eigenvalues);
    assert!(
        e1[4] * 10.0 <= e0[4],
        "smallest eigenvalue {} -> {}",
        e0[4],
        e1[4]
    );
    for i in 0..4 {
        assert!(
            (e1[i] - e0[i]).abs() <= 0.1 * e0[i],
            "eigenvalue {i}: {} -> {}",
            e0[i],
            e1[i]
        );
    }
    assert!(t_of(&r) >= 10.0 * k0.trace_weps_inv_vinv.unwrap());
    assert!(r.metrics.trace_winv.unwrap() >= 10.0 * k0.trace_winv.unwrap());
    r
}

#[test]
fn admire_paper_split_drives_the_smallest_eigenvalue_down() {
    let r = admire_run(Split::Paper, Split::Paper);
    assert_trace_y_monotone(r.history.as_ref().unwrap());
}

#[test]
fn admire_scaled_and_whitened_splits_drive_the_smallest_eigenvalue_down() {
    for split in [Split::Scaled, Split::Whitened] {
        let r = admire_run(split, split);
        assert_trace_y_monotone(r.history.as_ref().unwrap());
        assert_majorised(r.history.as_ref().unwrap());
    }
}

/// `advobs design --objective trace-inverse` (Algorithm 2 is its default method): the JSON of
/// `--objective trace` plus `history`; exit code 0 when converged, 1 at the iteration limit.
#[test]
fn cli_design_trace_inverse_json() {
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_advobs"))
            .args([
                "design",
                "examples/intuitive.toml",
                "--objective",
                "trace-inverse",
            ])
            .args([
                "--lambda",
                "0.01",
                "--epsilon",
                "1e-4",
                "--delta",
                "1e-3",
                "--json",
                "--split",
                "paper",
            ])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let out = run(&[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["objective"], "trace-inverse");
    assert_eq!(v["method"], "ccp");
    assert_eq!(v["status"], "converged");
    for key in [
        "K",
        "closed_loop",
        "P",
        "W",
        "lq_excess",
        "trace_Weps_inv_Vinv",
        "solver",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    let cl = &v["closed_loop"];
    let want = paper_closed_loop_001();
    for i in 0..2 {
        for j in 0..2 {
            let got = cl[i][j].as_f64().unwrap();
            assert!(
                (got - want[(i, j)]).abs() < 5e-4,
                "closed_loop[{i}][{j}] = {got}"
            );
        }
    }
    let h = v["history"].as_array().expect("history array");
    assert!(h.len() > 10);
    for key in [
        "iteration",
        "trace_y",
        "T",
        "gramian_eigenvalues",
        "weps_eigenvalues",
    ] {
        assert!(!h[1][key].is_null(), "history record misses {key}");
    }
    assert!(h[1]["feasible"].as_bool().unwrap());

    let out = run(&["--max-iterations", "3"]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "max_iterations");
    assert_eq!(v["history"].as_array().unwrap().len(), 4);
}

/// The CLI's default split (whitened) reaches the brute-force optimum T = 20003.9
/// (`paper::BRUTE_FORCE_T_01`, `tests/brute_force.rs`) at
/// lambda = 0.1 and says so with exit code 0; `--split paper` is Lemma 4 as printed.
#[test]
fn cli_default_split_reaches_the_optimum_at_lambda_01() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args([
            "design",
            "examples/intuitive.toml",
            "--objective",
            "trace-inverse",
            "--lambda",
            "0.1",
            "--json",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "converged");
    let t = v["trace_Weps_inv_Vinv"].as_f64().unwrap();
    assert!(t >= 0.99 * BRUTE_FORCE_T_01, "T = {t}");
    assert!(v["lq_excess"].as_f64().unwrap() <= 0.1 * (1.0 + 1e-9));
    let notes = v["notes"].to_string();
    assert!(notes.contains("Whitened"), "{notes}");
}
