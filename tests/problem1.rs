//! Problem 1 by both methods: the paper's SDP (Algorithm 1) and the dual search must agree, and
//! the SDP optimum must beat every random feasible gain (a check that does not trust the solver).

use advobs::Mat;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::trace_sdp::{self, SdpDesignSettings};
use advobs::design::{DesignResult, Status};
use advobs::lqr::lqr_for;
use advobs::metrics;
use advobs::model::Problem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

use common::{example, random_problem};

fn agree(p: &Problem, lambda: f64, what: &str) -> (DesignResult, DesignResult) {
    let nom = lqr_for(p).unwrap();
    let d = trace_dual::solve(p, &nom, lambda, &DualSettings::default()).unwrap();
    let s = trace_sdp::solve(p, &nom, lambda, &SdpDesignSettings::default()).unwrap();
    assert_eq!(d.status, Status::Converged, "{what}: dual {:?}", d.notes);
    assert_eq!(s.status, Status::Converged, "{what}: sdp {:?}", s.notes);
    let (td, ts) = (d.metrics.trace_wv, s.metrics.trace_wv);
    assert!(
        (td - ts).abs() <= 1e-6 * ts.abs(),
        "{what}: tr(WV) dual {td} vs sdp {ts}"
    );
    let dk = (&d.metrics.k - &s.metrics.k).norm() / s.metrics.k.norm();
    assert!(dk <= 1e-4, "{what}: K differs by {dk:.2e} relative");
    (d, s)
}

#[test]
fn intuitive_example_sdp_values() {
    // Issue 3's reference values (a tightly solved SDP of eq. (14)).
    let p = example("intuitive");
    for (lambda, want) in [(0.01, 0.805505716), (0.1, 0.512694753)] {
        let (_, s) = agree(&p, lambda, "intuitive");
        assert!(
            (s.metrics.trace_wv - want).abs() <= 1e-6 * want,
            "{}",
            s.metrics.trace_wv
        );
        assert!(
            (s.metrics.lq_excess - lambda).abs() <= 1e-6 * lambda,
            "constraint active"
        );
    }
}

#[test]
fn both_examples_agree_at_four_lambdas_absolute_and_relative() {
    for name in ["intuitive", "admire"] {
        let p = example(name);
        let j = lqr_for(&p).unwrap().cost;
        for l in [1e-3, 1e-2, 1e-1, 1.0] {
            agree(&p, l, &format!("{name} lambda = {l}"));
            agree(&p, l * j, &format!("{name} lambda = {l} J*"));
        }
    }
}

#[test]
fn random_systems_agree() {
    for i in 0..20u64 {
        let n = 2 + (i as usize * 18) / 19; // 2..=20
        let p = random_problem(n, 100 + i);
        let j = lqr_for(&p).unwrap().cost;
        agree(&p, 0.1 * j, &format!("random n = {n} seed {}", 100 + i));
    }
}

#[test]
fn sdp_optimum_beats_random_feasible_gains() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (n, seed) in [(3, 1u64), (6, 2), (12, 3), (20, 4)] {
        let p = random_problem(n, seed);
        let nom = lqr_for(&p).unwrap();
        let lambda = 0.1 * nom.cost;
        let s = trace_sdp::solve(&p, &nom, lambda, &SdpDesignSettings::default()).unwrap();
        assert!(s.constraint_slack >= -1e-7 * (nom.cost + lambda));
        assert!(s.metrics.evidence.max_real_closed_loop_eigenvalue < 0.0);
        let k_star = metrics::evaluate(&p, &nom, &nom.k, None).unwrap();
        assert!(s.metrics.trace_wv <= k_star.trace_wv * (1.0 + 1e-9));
        let mut tested = 0;
        let mut scale = 0.3;
        while tested < 1000 {
            let dk = Mat::from_fn(p.m(), n, |_, _| rng.random_range(-1.0..1.0));
            let k = &nom.k + dk * (scale * nom.k.norm().max(1.0) / (n as f64));
            match metrics::evaluate(&p, &nom, &k, None) {
                Ok(m) if m.lq_excess <= lambda => {
                    tested += 1;
                    assert!(
                        s.metrics.trace_wv <= m.trace_wv * (1.0 + 1e-8),
                        "n = {n}: random feasible gain has tr(WV) {} < SDP {}",
                        m.trace_wv,
                        s.metrics.trace_wv
                    );
                }
                _ => scale *= 0.98,
            }
        }
    }
}

#[test]
fn cli_design_sdp_json_schema() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args([
            "design",
            "examples/intuitive.toml",
            "--objective",
            "trace",
            "--method",
            "sdp",
        ])
        .args(["--lambda", "0.01", "--json"])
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
    for key in [
        "K",
        "closed_loop",
        "P",
        "lq_cost",
        "lq_cost_optimal",
        "lq_excess",
        "trace_WV",
        "trace_Winv_Vinv",
        "trace_Weps_inv_Vinv",
        "gramian_eigenvalues",
        "closed_loop_eigenvalues",
        "evidence",
        "objective",
        "method",
        "lambda",
        "status",
        "solver",
        "constraint_slack",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    for key in [
        "iterations",
        "primal_residual",
        "dual_residual",
        "solve_seconds",
    ] {
        assert!(v["solver"].get(key).is_some(), "missing solver.{key}");
    }
    assert_eq!(v["method"], "sdp");
    assert_eq!(v["status"], "converged");
    let t = v["trace_WV"].as_f64().unwrap();
    assert!((t - 0.805505716).abs() < 1e-6);
}
