//! Stress tests (issue 8): large and concurrent designs give the same results as alone (no
//! shared state), and a sweep whose designs fail at some points completes and reports them.
//!
//! The large ones are `#[ignore]`d (minutes in the test profile); run them by hand in release:
//!
//! ```sh
//! cargo test --release --test stress -- --ignored --nocapture
//! ```

use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::trace_inverse_ccp::{self, CcpSettings};
use advobs::design::{DesignResult, Status};
use advobs::linalg;
use advobs::lqr::{self, Lqr};
use advobs::model::Problem;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

mod common;

use common::random_problem;

/// Largest relative difference of the gains and the metrics of two results; `true` if bitwise.
fn compare(a: &DesignResult, b: &DesignResult) -> (f64, bool) {
    let dk = linalg::rel_diff(&a.metrics.k, &b.metrics.k);
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(f64::MIN_POSITIVE);
    let d = dk
        .max(rel(a.metrics.trace_wv, b.metrics.trace_wv))
        .max(rel(a.metrics.lq_excess, b.metrics.lq_excess));
    let bitwise = a.metrics.k.shape() == b.metrics.k.shape()
        && a.metrics
            .k
            .iter()
            .zip(b.metrics.k.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits());
    (d, bitwise && a.status == b.status)
}

/// Run `solve` alone, then twice at the same time on two threads; all three must agree.
fn alone_vs_concurrent<F>(what: &str, solve: F)
where
    F: Fn() -> DesignResult + Send + Sync + 'static,
{
    let t = Instant::now();
    let alone = solve();
    let t_alone = t.elapsed().as_secs_f64();
    let solve = Arc::new(solve);
    let t = Instant::now();
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let s = Arc::clone(&solve);
            std::thread::spawn(move || s())
        })
        .collect();
    let results: Vec<DesignResult> = handles
        .into_iter()
        .map(|h| h.join().expect("no panic"))
        .collect();
    let t_conc = t.elapsed().as_secs_f64();
    for (i, r) in results.iter().enumerate() {
        let (d, bitwise) = compare(r, &alone);
        println!(
            "{what}: concurrent run {i}: status {:?}, max rel diff to alone {d:.2e}, bitwise {bitwise}",
            r.status
        );
        assert_eq!(r.status, alone.status, "{what}: status differs");
        assert!(d <= 1e-12, "{what}: concurrent run {i} differs by {d:e}");
    }
    println!("{what}: alone {t_alone:.1} s, two concurrent {t_conc:.1} s");
}

/// Recompute a design's excess and stability (Lemma 1's equation) and check feasibility.
fn check_feasible(p: &Problem, nominal: &Lqr, lambda: f64, d: &DesignResult) {
    let k = &d.metrics.k;
    let m = &p.a + &p.b * k;
    assert!(linalg::max_real_eigenvalue(&m) < 0.0);
    let kt = k - &nominal.k;
    let pt =
        linalg::lyap_adjoint(&m, &linalg::symmetrize(&(kt.transpose() * &p.r * &kt))).expect("P~");
    assert!(pt.residual < 1e-10, "P~ residual {:e}", pt.residual);
    let excess = (&pt.x * &p.v).trace();
    assert!(
        excess <= lambda * (1.0 + 1e-6),
        "excess {excess:e} > {lambda:e}"
    );
}

/// Problem 1 by the dual search at n = 1000, alone and as two concurrent runs.
#[test]
#[ignore = "minutes: run in release by hand (see the module docs)"]
fn dual_n1000_concurrent_matches_alone() {
    let p = Arc::new(random_problem(1000, 1042));
    let t = Instant::now();
    let nominal = Arc::new(lqr::lqr_for(&p).expect("LQR at n = 1000"));
    println!("LQR at n = 1000: {:.1} s", t.elapsed().as_secs_f64());
    let lambda = 0.1 * nominal.cost;
    let (pp, nn) = (Arc::clone(&p), Arc::clone(&nominal));
    alone_vs_concurrent("dual n=1000", move || {
        trace_dual::solve(&pp, &nn, lambda, &DualSettings::default()).expect("dual")
    });
    let d = trace_dual::solve(&p, &nominal, lambda, &DualSettings::default()).expect("dual");
    assert_eq!(d.status, Status::Converged, "{:?}", d.notes);
    check_feasible(&p, &nominal, lambda, &d);
}

/// Algorithm 2 (CCP) at n = 20 with a few iterations, alone and as two concurrent runs.
#[test]
#[ignore = "minutes: run in release by hand (see the module docs)"]
fn ccp_n20_concurrent_matches_alone() {
    let p = Arc::new(random_problem(20, 2020));
    let nominal = Arc::new(lqr::lqr_for(&p).expect("LQR"));
    let lambda = 0.1 * nominal.cost;
    let settings = CcpSettings {
        max_iterations: 5,
        ..CcpSettings::default()
    };
    let (pp, nn, ss) = (Arc::clone(&p), Arc::clone(&nominal), settings.clone());
    alone_vs_concurrent("ccp n=20", move || {
        trace_inverse_ccp::solve(&pp, &nn, lambda, &ss).expect("ccp")
    });
    let d = trace_inverse_ccp::solve(&p, &nominal, lambda, &settings).expect("ccp");
    check_feasible(&p, &nominal, lambda, &d);
}

/// `advobs sweep` with an iteration cap of 1: the capped designs are not certified, yet the
/// sweep finishes every point, writes its files, reports each point's status with the reason
/// and the evidence, and exits 1.
#[test]
fn sweep_with_failing_points_completes_and_reports_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_advobs"))
        .current_dir(root)
        .args([
            "sweep",
            "examples/intuitive.toml",
            "--objective",
            "both",
            "--points",
            "6",
            "--log",
            "--lambda-min",
            "1e-4",
            "--lambda-max",
            "1",
            "--max-iterations",
            "1",
            "--threads",
            "2",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .expect("run advobs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    let text = std::fs::read_to_string(dir.path().join("sweep.json")).expect("sweep.json");
    let j: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(j["status"], "not_certified");
    let points = j["points"].as_array().expect("points");
    assert_eq!(points.len(), 6);
    let mut not_certified = 0;
    for pt in points {
        let st = pt["status"].as_str().expect("point status");
        assert!(
            ["certified", "not_certified", "failed"].contains(&st),
            "{st}"
        );
        for key in ["trace", "trace_inverse"] {
            let o = &pt[key];
            let s = o["status"].as_str().expect("outcome status");
            match s {
                "certified" => {
                    assert_eq!(o["design_status"], "converged");
                    assert!(o["evidence"]["lyapunov_residual"].as_f64().unwrap() < 1e-8);
                }
                "not_certified" => {
                    not_certified += 1;
                    let notes = o["notes"].as_array().expect("notes");
                    assert!(!notes.is_empty(), "no reason given: {o}");
                    assert!(o["evidence"]["riccati_residual"].is_number(), "{o}");
                    assert!(o["K"].is_array(), "best result missing: {o}");
                }
                "failed" => {
                    not_certified += 1;
                    assert!(o["message"].as_str().is_some_and(|m| !m.is_empty()), "{o}");
                }
                other => panic!("unknown status {other}"),
            }
        }
    }
    assert!(not_certified >= 6, "only {not_certified} capped designs");
    let certified = j["certified_points"].as_u64().unwrap() as usize;
    let counted = points.iter().filter(|p| p["status"] == "certified").count();
    assert_eq!(certified, counted);
    for f in ["sweep.csv", "tradeoff.svg", "tradeoff.png", "f_lambda.svg"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
}
