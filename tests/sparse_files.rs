//! Sparse problem files end to end (issue #18): `A = { file = "A.mtx" }` in coordinate format
//! makes the problem sparse, the library's front door (`design::solve_any`) picks the low-rank
//! dual search, and the dense dual search on the same file (`--method dual`) agrees with it.
//! Bad sparse input is an exit-2 error naming the file and the key.
//!
//! The agreement runs at moderate n (heat n = 144 and 400, network 300 nodes) to keep the
//! suite fast; n = 1600 and the 1000-node network are `#[ignore]`d (minutes of dense solves):
//! `cargo test --release --test sparse_files -- --ignored`.

use advobs::design::{self, Design, DesignSpec, Method, Objective};
use advobs::lowrank::generate::{self, SparseModel};
use advobs::model::LoadedProblem;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/sparse")
        .join(rel)
}

/// Write `model` under the test's scratch directory (inside `target/`).
fn write(model: &SparseModel, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("sparse_files")
        .join(name);
    generate::write_problem(model, &dir).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The low-rank front door against the dense dual search on the same file: the issue's
/// done-when tolerances (K 1e-6 relative, J_s and tr(WV) 1e-8 relative, nu* 1e-6).
fn agree(path: &Path, lambda_rel: f64) {
    let loaded = LoadedProblem::load(path).unwrap();
    assert!(matches!(loaded, LoadedProblem::Sparse(_)));
    let spec = DesignSpec {
        objective: Objective::Trace,
        lambda: Some(lambda_rel),
        relative: true,
        ..DesignSpec::default()
    };
    let Design::LowRank(lr) = design::solve_any(&loaded, &spec).unwrap() else {
        panic!("a sparse problem takes the low-rank path by default");
    };
    assert!(lr.verdict().is_certified(), "{:?}", lr.notes);
    assert_eq!(lr.method, Method::DualLowRank);
    let dense_spec = DesignSpec {
        method: Some(Method::Dual),
        ..spec
    };
    let Design::Dense(d) = design::solve_any(&loaded, &dense_spec).unwrap() else {
        panic!("--method dual runs the dense path");
    };
    assert!(d.verdict().is_certified(), "{:?}", d.notes);
    let dk = (&lr.metrics.k - &d.metrics.k).norm() / d.metrics.k.norm();
    assert!(dk <= 1e-6, "K: {dk:e}");
    let m = &d.metrics;
    for (what, a, b) in [
        ("J_s", lr.metrics.lq_cost, m.lq_cost),
        ("J*", lr.metrics.lq_cost_optimal, m.lq_cost_optimal),
        ("tr(WV)", lr.metrics.trace_wv, m.trace_wv),
    ] {
        assert!(rel(a, b) <= 1e-8, "{what}: {a} vs {b} ({:e})", rel(a, b));
    }
    let (nl, nd) = (lr.dual_multiplier.unwrap(), d.dual_multiplier.unwrap());
    assert!(rel(nl, nd) <= 1e-6, "nu*: {nl} vs {nd}");
    // The low-rank evidence: every solve's recomputed residual at most 1e-10.
    let ev = &lr.metrics.evidence;
    assert!(
        ev.riccati_residual <= 1e-10 && ev.lyapunov_residual <= 1e-10,
        "{ev:?}"
    );
}

#[test]
fn heat_144_low_rank_agrees_with_dense_on_the_same_file() {
    agree(&write(&generate::heat2d(12, 2, 2).unwrap(), "heat144"), 0.1);
}

#[test]
fn heat_400_low_rank_agrees_with_dense_on_the_same_file() {
    agree(
        &write(&generate::heat2d(20, 3, 3).unwrap(), "heat400"),
        0.05,
    );
}

#[test]
fn network_300_low_rank_agrees_with_dense_on_the_same_file() {
    agree(
        &write(&generate::network(300, 2, 3, 7).unwrap(), "net300"),
        0.1,
    );
}

#[test]
#[ignore = "dense solves at n = 1600: cargo test --release --test sparse_files -- --ignored"]
fn heat_1600_low_rank_agrees_with_dense_on_the_same_file() {
    agree(
        &write(&generate::heat2d(40, 3, 3).unwrap(), "heat1600"),
        0.1,
    );
}

#[test]
#[ignore = "dense solves at n = 1000: cargo test --release --test sparse_files -- --ignored"]
fn network_1000_low_rank_agrees_with_dense_on_the_same_file() {
    agree(
        &write(&generate::network(1000, 3, 3, 11).unwrap(), "net1000"),
        0.1,
    );
}

/// A dense problem file may give the factors too: `--method dual-lowrank` on it matches the
/// dense dual search, with the dense metrics recomputed from its gain.
#[test]
fn dense_file_with_factors_runs_both_paths() {
    let path = data("dense_factors.toml");
    let loaded = LoadedProblem::load(&path).unwrap();
    let LoadedProblem::Dense(p) = &loaded else {
        panic!("inline A is dense");
    };
    assert!(p.v_is_semidefinite());
    // Written back with V_factor (V is only PSD), read back to the same V.
    let back = advobs::model::Problem::from_toml_str(&p.to_toml_string(), "back").unwrap();
    assert!(back.v_is_semidefinite());
    assert!((&back.v - &p.v).norm() <= 1e-12 * p.v.norm());
    let spec = DesignSpec {
        lambda: Some(0.2),
        relative: true,
        ..DesignSpec::for_problem(p)
    };
    let d = design::solve(p, &spec).unwrap();
    let l = design::solve(
        p,
        &DesignSpec {
            method: Some(Method::DualLowRank),
            ..spec.clone()
        },
    )
    .unwrap();
    assert!(d.verdict().is_certified() && l.verdict().is_certified());
    assert_eq!(l.method, Method::DualLowRank);
    assert!((&l.metrics.k - &d.metrics.k).norm() <= 1e-6 * d.metrics.k.norm());
    assert!(rel(l.metrics.trace_wv, d.metrics.trace_wv) <= 1e-8);
    // Problem 2 needs V > 0: an input error that says so.
    let e = design::solve(
        p,
        &DesignSpec {
            objective: Objective::TraceInverse,
            ..spec
        },
    )
    .unwrap_err();
    assert!(e.is_input_error(), "{e}");
    assert!(e.to_string().contains("V > 0"), "{e}");
}

fn advobs(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .output()
        .expect("cannot run the advobs binary")
}

/// `advobs <args>` exits 2 with one stderr line holding every fragment, no panic.
fn rejects(args: &[&str], fragments: &[&str]) {
    let out = advobs(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    for f in fragments {
        assert!(
            errors[0].contains(f),
            "{args:?}: stderr lacks {f:?}: {stderr}"
        );
    }
}

#[test]
fn bad_sparse_files_are_exit_2_errors() {
    let p = |n: &str| data(n).display().to_string();
    let missing = p("bad/missing_mtx.toml");
    rejects(
        &["design", &missing, "--lambda", "1"],
        &["missing_mtx.toml", "plant.A", "nope.mtx"],
    );
    let rows = p("bad/wrong_rows.toml");
    rejects(&["lqr", &rows], &["wrong_rows.toml", "plant.B", "100 rows"]);
    let nan = p("bad/nan.toml");
    rejects(
        &["design", &nan, "--lambda", "1"],
        &["nan.toml", "adversary.C", "non-finite"],
    );
    let dense_q = p("bad/dense_q.toml");
    rejects(&["lqr", &dense_q], &["dense_q.toml", "weights.Q_factor"]);
    let ok = p("heat100/problem.toml");
    rejects(
        &[
            "design",
            &ok,
            "--objective",
            "trace-inverse",
            "--lambda",
            "1",
        ],
        &["Problem 2", "sparse", "W_eps^-1", "dense"],
    );
}

/// `advobs design` on a sparse file: certified, with the JSON keys of the dense path on the
/// same file (dense-only matrices `null`, the low-rank evidence under `evidence.low_rank`).
#[test]
fn design_json_has_the_dense_schema() {
    let ok = data("heat100/problem.toml").display().to_string();
    let run = |method: &str| {
        let out = advobs(&[
            "design",
            &ok,
            "--lambda",
            "0.1",
            "--relative",
            "--json",
            "--method",
            method,
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (lr, dense) = (run("dual-lowrank"), run("dual"));
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    // The same keys, except `storage` and `n` (low-rank only) and the optional `epsilon` /
    // `trace_Weps_inv_Vinv` (present in the dense JSON when epsilon is known; Problem 2's
    // quantity is not computed in low-rank form).
    let mut lr_keys = keys(&lr);
    lr_keys.retain(|k| k != "storage" && k != "n");
    let mut dense_keys = keys(&dense);
    dense_keys.retain(|k| k != "epsilon" && k != "trace_Weps_inv_Vinv");
    assert_eq!(lr_keys, dense_keys);
    assert!(lr["P"].is_null() && lr["W"].is_null());
    assert!(
        lr["evidence"]["low_rank"]["cost_lyapunov"]["rank"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert!(
        rel(
            lr["trace_WV"].as_f64().unwrap(),
            dense["trace_WV"].as_f64().unwrap()
        ) <= 1e-8
    );
    // `advobs lqr` on the sparse file: K* with the low-rank CARE's evidence, certified.
    let out = advobs(&["lqr", &ok]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(
        text.contains("nominal CARE (RADI)") && text.contains("Status: certified"),
        "{text}"
    );
}
