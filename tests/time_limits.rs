//! Bounded runs (issue 19): a wall-clock deadline for every design method and every iterating
//! command, and the size guard before the SDP methods.
//!
//! A run cut short returns its best feasible result with status `time_limit` (exit 1). The
//! feasibility of every such result is checked here independently of the design code: the
//! closed loop's eigenvalues (`linalg::max_real_eigenvalue`) and the excess
//! `tr((P - P*) V)` from the Lyapunov equation `M'P + PM + Q + K'RK = 0` (`linalg::lyap`),
//! against `lambda`.

use advobs::Mat;
use advobs::design::{
    self, Budget, DesignSpec, Hooks, Method, Objective, Status, trace_dual, trace_inverse_ccp,
    trace_sdp,
};
use advobs::linalg;
use advobs::lqr::{Lqr, lqr_for};
use advobs::model::Problem;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn load(name: &str) -> (Problem, Lqr) {
    let p = Problem::load(&example(name)).expect("example loads");
    let l = lqr_for(&p).expect("LQR");
    (p, l)
}

/// `tr((P_K - P*) V)` and the largest real part of `eig(A + BK)`, from the Lyapunov equation
/// of the cost (independent of `advobs::metrics`).
fn excess_and_margin(p: &Problem, l: &Lqr, k: &Mat) -> (f64, f64) {
    let m = &p.a + &p.b * k;
    let margin = linalg::max_real_eigenvalue(&m);
    assert!(margin < 0.0, "A + BK is not Hurwitz: {margin}");
    let w = &p.q + k.transpose() * &p.r * k;
    let pk = linalg::lyap(&m.transpose(), &w).expect("Lyapunov").x;
    (((pk - &l.p) * &p.v).trace(), margin)
}

/// A time-limited library result: status `time_limit`, not certified, feasible.
fn check_feasible(p: &Problem, l: &Lqr, r: &design::DesignResult) {
    assert_eq!(r.status, Status::TimeLimit, "{:?}", r.notes);
    assert!(!r.verdict().is_certified());
    assert!(
        r.notes.iter().any(|n| n.contains("time limit")),
        "{:?}",
        r.notes
    );
    let (excess, _) = excess_and_margin(p, l, &r.metrics.k);
    let scale = r.lambda.max(l.cost);
    assert!(
        excess <= r.lambda + 1e-8 * scale,
        "excess {excess} > lambda {}",
        r.lambda
    );
    assert!((excess - r.metrics.lq_excess).abs() <= 1e-6 * scale);
    assert!(r.constraint_slack >= -1e-8 * scale);
}

fn past() -> Budget {
    Budget::until(Some(Instant::now()))
}

#[test]
fn the_dual_search_at_its_deadline_returns_a_feasible_gain() {
    let (p, l) = load("admire.toml");
    let lambda = 0.1 * l.cost;
    let settings = trace_dual::DualSettings {
        budget: past(),
        ..Default::default()
    };
    let r = trace_dual::solve(&p, &l, lambda, &settings).unwrap();
    check_feasible(&p, &l, &r);
    assert_eq!(
        r.solver.riccati_solves,
        Some(2),
        "one evaluation, then the check"
    );
}

#[test]
fn the_sdp_at_its_deadline_returns_a_verified_gain_or_k_star() {
    let (p, l) = load("random/rand_n10.toml");
    let lambda = 0.1 * l.cost;
    let r = trace_sdp::solve_budgeted(&p, &l, lambda, &Default::default(), &past()).unwrap();
    check_feasible(&p, &l, &r);
    // The deadline passed while the program was built: Clarabel did not start, K* returned.
    assert_eq!(r.metrics.k, l.k);
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("before Clarabel started"))
    );
}

#[test]
fn the_sdp_stopped_by_clarabels_time_limit_returns_a_feasible_gain() {
    // Clarabel at n = 20 needs ~16 interior-point iterations of ~0.1-0.3 s; 0.3 s stops it.
    let (p, l) = load("random/rand_n20.toml");
    let lambda = 0.1 * l.cost;
    let budget = Budget::until(Some(Instant::now() + Duration::from_millis(300)));
    let start = Instant::now();
    let r = trace_sdp::solve_budgeted(&p, &l, lambda, &Default::default(), &budget).unwrap();
    if r.status == Status::Converged {
        return; // an idle machine finished first: nothing to check
    }
    check_feasible(&p, &l, &r);
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn algorithm_2_at_its_deadline_returns_its_best_feasible_iterate() {
    // rand_n10 with an unreachable tolerance runs for minutes; 1 s allows a few subproblems.
    let (p, l) = load("random/rand_n10.toml");
    let lambda = 0.1 * l.cost;
    let settings = trace_inverse_ccp::CcpSettings {
        delta: 1e-12,
        ..Default::default()
    };
    let budget = Budget::until(Some(Instant::now() + Duration::from_secs(1)));
    let start = Instant::now();
    let r =
        trace_inverse_ccp::solve_budgeted(&p, &l, lambda, &settings, &mut |_| {}, &budget).unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(6),
        "{:?}",
        start.elapsed()
    );
    check_feasible(&p, &l, &r);
    let t_star = r.history.as_ref().unwrap()[0].t;
    assert!(r.metrics.trace_weps_inv_vinv.unwrap() >= t_star * (1.0 - 1e-12));
}

#[test]
fn every_method_honours_the_spec_time_limit() {
    let (p, l) = load("random/rand_n20.toml");
    for (objective, method, limit) in [
        (Objective::Trace, Method::Dual, 1e-4),
        (Objective::Trace, Method::Sdp, 0.2),
        (Objective::TraceInverse, Method::Ccp, 0.5),
        (Objective::TraceInverse, Method::Gradient, 0.05),
        (Objective::Trace, Method::DualLowRank, 1e-4),
    ] {
        let spec = DesignSpec {
            objective,
            method: Some(method),
            lambda: Some(0.1),
            relative: true,
            delta: 1e-12,
            time_limit: Some(Duration::from_secs_f64(limit)),
            ..DesignSpec::default()
        };
        let start = Instant::now();
        let r = design::solve_with(&p, &l, &spec, Hooks::default()).unwrap();
        if r.status == Status::Converged {
            continue; // finished within the limit (the dual search may)
        }
        assert!(start.elapsed() < Duration::from_secs(10), "{method}");
        check_feasible(&p, &l, &r);
    }
}

#[test]
fn a_passed_deadline_returns_k_star_for_every_method() {
    let (p, l) = load("intuitive.toml");
    for (objective, method) in [
        (Objective::Trace, Method::Dual),
        (Objective::Trace, Method::Sdp),
        (Objective::TraceInverse, Method::Ccp),
        (Objective::TraceInverse, Method::Gradient),
    ] {
        let spec = DesignSpec {
            objective,
            method: Some(method),
            lambda: Some(0.1),
            ..DesignSpec::default()
        };
        let hooks = Hooks {
            deadline: Some(Instant::now()),
            ..Hooks::default()
        };
        let r = design::solve_with(&p, &l, &spec, hooks).unwrap();
        check_feasible(&p, &l, &r);
        assert_eq!(r.metrics.k, l.k, "{method}");
        assert_eq!(r.method, method);
    }
}

#[test]
fn the_discrete_methods_honour_their_deadline() {
    let p = Problem::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/discrete/valid.toml"),
    )
    .unwrap();
    let l = lqr_for(&p).unwrap();
    for (objective, method, limit) in [
        (Objective::Trace, Method::Dual, 1e-7),
        (Objective::Trace, Method::Sdp, 1e-7),
        (Objective::TraceInverse, Method::Gradient, 1e-7),
    ] {
        let spec = DesignSpec {
            objective,
            method: Some(method),
            lambda: Some(0.1),
            relative: true,
            time_limit: Some(Duration::from_secs_f64(limit)),
            ..DesignSpec::default()
        };
        let r = design::solve_with(&p, &l, &spec, Hooks::default()).unwrap();
        assert_eq!(r.status, Status::TimeLimit, "{method}: {:?}", r.notes);
        assert!(r.constraint_slack >= -1e-9 * r.lambda, "{method}");
        assert!(r.metrics.evidence.check().is_empty(), "{method}");
        assert!(
            r.metrics.evidence.spectral_radius.unwrap() < 1.0,
            "{method}"
        );
    }
}

// ---- the CLI ----

fn advobs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .output()
        .expect("cannot run the advobs binary")
}

fn text(o: &Output) -> String {
    format!(
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json_file(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A design's JSON: status `time_limit`, the constraint met (its recomputed slack), a Hurwitz
/// closed loop.
fn check_json_design(v: &Value) {
    assert_eq!(v["status"], "time_limit", "{v}");
    let slack = v["constraint_slack"].as_f64().unwrap();
    let lambda = v["lambda"].as_f64().unwrap();
    assert!(slack >= -1e-8 * lambda.max(1.0), "slack {slack}");
    let margin = v["evidence"]["max_real_closed_loop_eigenvalue"]
        .as_f64()
        .unwrap();
    assert!(margin < 0.0);
}

#[test]
fn design_with_a_tiny_time_limit_exits_1_with_a_feasible_gain() {
    let file = example("random/rand_n10.toml");
    let file = file.to_str().unwrap();
    for method in ["dual", "sdp", "ccp", "gradient"] {
        let objective = if matches!(method, "dual" | "sdp") {
            "trace"
        } else {
            "trace-inverse"
        };
        let o = advobs(&[
            "design",
            file,
            "--objective",
            objective,
            "--method",
            method,
            "--lambda",
            "0.1",
            "--relative",
            "--delta",
            "1e-12",
            "--time-limit",
            "0.000001",
            "--json",
        ]);
        assert_eq!(o.status.code(), Some(1), "{method}: {}", text(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        check_json_design(&v);
        // Independent check of the gain: the excess from the Lyapunov equation.
        let (p, l) = load("random/rand_n10.toml");
        let k = Mat::from_row_iterator(
            p.m(),
            p.n(),
            v["K"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|row| row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap())),
        );
        let (excess, _) = excess_and_margin(&p, &l, &k);
        assert!(excess <= 0.1 * l.cost * (1.0 + 1e-9), "{method}: {excess}");
    }
}

#[test]
fn sweep_with_a_tiny_time_limit_returns_every_point_with_its_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let file = example("intuitive.toml");
    let o = advobs(&[
        "sweep",
        file.to_str().unwrap(),
        "--points",
        "6",
        "--delta",
        "1e-12",
        "--time-limit",
        "0.000001",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v = json_file(&out.join("sweep.json"));
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 6);
    for pt in points {
        assert!(pt["trace_lower_bound"].as_f64().unwrap().is_finite());
        assert!(pt["f"].as_f64().unwrap() > 0.0);
        for key in ["trace", "trace_inverse"] {
            let o = &pt[key];
            assert_eq!(o["design_status"], "time_limit", "{o}");
            assert!(o["lq_excess"].as_f64().unwrap() <= pt["lambda"].as_f64().unwrap());
            // Lemma 1 and the bound checked on the returned gain.
            assert_eq!(o["lemma1_holds"], true);
            assert_eq!(o["bound_holds"], true);
        }
    }
    assert!(out.join("manifest.json").exists());
}

#[test]
fn compare_with_a_tiny_time_limit_simulates_the_feasible_gains() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let file = example("intuitive.toml");
    let o = advobs(&[
        "compare",
        file.to_str().unwrap(),
        "--lambda",
        "0.1",
        "--time-limit",
        "0.000001",
        "--t-end",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v = json_file(&out.join("compare.json"));
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3, "{v}");
    for r in &runs[1..] {
        assert_eq!(r["design"]["status"], "time_limit", "{r}");
        assert!(
            r["evidence"]["max_real_closed_loop_eigenvalue"]
                .as_f64()
                .unwrap()
                < 0.0
        );
    }
}

#[test]
fn simulate_with_a_tiny_time_limit_simulates_the_feasible_gain() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let file = example("intuitive.toml");
    let o = advobs(&[
        "simulate",
        file.to_str().unwrap(),
        "--objective",
        "trace-inverse",
        "--lambda",
        "0.1",
        "--time-limit",
        "0.000001",
        "--t-end",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v = json_file(&out.join("simulation.json"));
    assert_eq!(v["design"]["status"], "time_limit", "{v}");
    assert!(
        v["evidence"]["max_real_closed_loop_eigenvalue"]
            .as_f64()
            .unwrap()
            < 0.0
    );
    // Flags of the design without a design are refused.
    let o = advobs(&[
        "simulate",
        file.to_str().unwrap(),
        "--nominal",
        "--time-limit",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn reproduce_with_a_tiny_time_limit_is_not_certified_but_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let o = advobs(&[
        "reproduce",
        "--quick",
        "--time-limit",
        "0.000001",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v = json_file(&out.join("results.json"));
    assert_eq!(v["status"], "not_certified");
    // Table I's designs were cut short and returned feasible gains.
    let a2 = &v["admire"]["algorithm2"];
    assert_eq!(a2["status"], "time_limit", "{a2}");
    assert!(a2["constraint_slack"].as_f64().unwrap() >= 0.0);
    // The discrete appendix's designs are bounded by the same deadline: none of them ran to
    // its certificate (without the limit all eight are certified).
    let examples = v["discrete"]["examples"].as_array().unwrap();
    assert_eq!(examples.len(), 2);
    for ex in examples {
        for d in ex["designs"].as_array().unwrap() {
            assert_eq!(d["certified"], false, "{d}");
        }
    }
    assert!(out.join("manifest.json").exists());
}

// ---- the size guard ----

/// An n = 200 problem file (a symmetric tridiagonal `A`, the 1-D heat chain, so that the
/// controllability test takes its fast symmetric path), two inputs at the ends, two sensors.
fn write_n200(dir: &Path) -> PathBuf {
    let n = 200;
    let row = |i: usize| -> String {
        let v: Vec<String> = (0..n)
            .map(|j| match i.abs_diff(j) {
                0 => "-2.0".into(),
                1 => "1.0".into(),
                _ => "0.0".into(),
            })
            .collect();
        format!("  [{}],", v.join(", "))
    };
    let b: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "  [{}, {}],",
                if i == 0 { 1.0 } else { 0.0 },
                if i == n - 1 { 1.0 } else { 0.0 }
            )
        })
        .collect();
    let a: Vec<String> = (0..n).map(row).collect();
    let text = format!(
        "name = \"chain200\"\n\n[plant]\nA = [\n{}\n]\nB = [\n{}\n]\n\n[adversary]\nstates = [1, \
         {n}]\n\n[weights]\nQ = 1.0\nR = 1.0\nV = 1.0\n",
        a.join("\n"),
        b.join("\n")
    );
    let path = dir.join("chain200.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_size_guard_refuses_the_sdp_at_n_200_at_once_and_force_bypasses_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_n200(dir.path());
    let file = file.to_str().unwrap();
    let start = Instant::now();
    let o = advobs(&["design", file, "--method", "sdp", "--lambda", "1"]);
    let took = start.elapsed();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    for part in ["n = 200", "GiB", "--method dual", "--force"] {
        assert!(err.contains(part), "{part}: {err}");
    }
    assert!(took < Duration::from_secs(1), "refused after {took:?}");
    // Problem 2's method points to the gradient method.
    let o = advobs(&[
        "design",
        file,
        "--objective",
        "trace-inverse",
        "--method",
        "ccp",
        "--lambda",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--method gradient"));
    // --force runs it; a tiny time limit ends it with K*, status time_limit, exit 1.
    let o = advobs(&[
        "design",
        file,
        "--method",
        "sdp",
        "--lambda",
        "1",
        "--force",
        "--time-limit",
        "0.000001",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    check_json_design(&v);
    assert_eq!(v["method"], "sdp");
}

#[test]
fn the_estimate_names_the_programs_size() {
    let (p, _) = load("random/rand_n40.toml");
    let spec = DesignSpec {
        method: Some(Method::Sdp),
        lambda: Some(1.0),
        ..DesignSpec::default()
    };
    let e = design::estimate(&p, &spec).unwrap();
    // X (20 x 40), S (40 x 40 symmetric), Z (20 x 20 symmetric).
    assert_eq!(e.variables, 800 + 820 + 210);
    assert_eq!(e.psd_cones, vec![60, 20, 40]);
    assert!(!e.too_large(), "{e}");
    assert!(design::check_size(&p, &spec).is_ok());
    let dual = DesignSpec {
        method: Some(Method::Dual),
        ..spec
    };
    assert!(design::estimate(&p, &dual).is_none());
}
