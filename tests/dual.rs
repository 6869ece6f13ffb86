//! Problem 1 by the dual search: known answers and edge cases.

use advobs::design::Status;
use advobs::design::trace_dual::{DualSettings, solve};
use advobs::lqr::lqr_for;
use advobs::metrics;
use advobs::model::Problem;
use nalgebra::dmatrix;

mod common;

fn intuitive() -> Problem {
    common::example("intuitive")
}

#[test]
fn intuitive_example_matches_the_sdp_values() {
    // Values from a tightly solved SDP of Theorem 3 (issue 3/4): tr(WV) = 0.805505716 at
    // lambda = 0.01 (nu* = 8.712) and 0.512694753 at lambda = 0.1.
    let p = intuitive();
    let nom = lqr_for(&p).unwrap();
    let r = solve(&p, &nom, 0.01, &DualSettings::default()).unwrap();
    assert_eq!(r.status, Status::Converged);
    assert!(
        (r.metrics.trace_wv - 0.805505716).abs() < 1e-8 * 0.805505716,
        "{}",
        r.metrics.trace_wv
    );
    let nu = r.dual_multiplier.unwrap();
    assert!((nu - 8.712).abs() < 1e-3 * 8.712, "nu* = {nu}");
    assert!((r.metrics.lq_excess - 0.01).abs() <= 1e-10 * 0.01 + 1e-15);
    let r = solve(&p, &nom, 0.1, &DualSettings::default()).unwrap();
    assert!(
        (r.metrics.trace_wv - 0.512694753).abs() < 1e-8,
        "{}",
        r.metrics.trace_wv
    );
}

#[test]
fn intuitive_example_matches_a_brute_force_search_over_the_gain() {
    // Independent second method: the optimum lies on the boundary excess(K) = lambda, so scan
    // directions d(theta) in the 2-D gain space, find the boundary point K* + t d by bisection on
    // the excess, and minimise tr(WV) over theta by repeated grid refinement.
    let p = intuitive();
    let nom = lqr_for(&p).unwrap();
    let lambda = 0.01;
    let excess_and_trace = |k: &nalgebra::DMatrix<f64>| -> Option<(f64, f64)> {
        let m = metrics::evaluate(&p, &nom, k, None).ok()?;
        Some((m.lq_excess, m.trace_wv))
    };
    let boundary = |theta: f64| -> Option<f64> {
        let d = dmatrix![theta.cos(), theta.sin()];
        let (mut lo, mut hi) = (0.0, 1e-3);
        loop {
            match excess_and_trace(&(&nom.k + &d * hi)) {
                Some((e, _)) if e < lambda => {
                    lo = hi;
                    hi *= 2.0;
                    if hi > 1e3 {
                        return None;
                    }
                }
                _ => break,
            }
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            match excess_and_trace(&(&nom.k + &d * mid)) {
                Some((e, _)) if e < lambda => lo = mid,
                _ => hi = mid,
            }
        }
        excess_and_trace(&(&nom.k + &d * lo)).map(|(_, t)| t)
    };
    let (mut center, mut width) = (std::f64::consts::PI, std::f64::consts::PI);
    let mut best = f64::INFINITY;
    for _ in 0..8 {
        let mut arg = center;
        for i in -50..=50 {
            let th = center + width * i as f64 / 50.0;
            if let Some(v) = boundary(th)
                && v < best
            {
                best = v;
                arg = th;
            }
        }
        center = arg;
        width /= 10.0;
    }
    let r = solve(&p, &nom, lambda, &DualSettings::default()).unwrap();
    let got = r.metrics.trace_wv;
    assert!(
        got <= best * (1.0 + 1e-9),
        "dual {got} > brute force {best}"
    );
    assert!(
        (got - best).abs() < 1e-8 * best,
        "dual {got} vs brute force {best}"
    );
}

#[test]
fn zero_sensing_matrix_returns_k_star() {
    let p = intuitive();
    let p = Problem::new(
        None,
        p.a.clone(),
        p.b.clone(),
        dmatrix![0.0, 0.0],
        p.q.clone(),
        p.r.clone(),
        p.v.clone(),
        Default::default(),
    )
    .unwrap();
    let nom = lqr_for(&p).unwrap();
    let r = solve(&p, &nom, 0.1, &DualSettings::default()).unwrap();
    assert_eq!(r.status, Status::Converged);
    assert!((&r.metrics.k - &nom.k).norm() < 1e-14);
    assert!(r.metrics.trace_wv.abs() < 1e-14);
}

#[test]
fn singular_q_is_handled() {
    // Q = diag(1, 0): the LQR problem is still well posed ((A, Q^1/2) detectable).
    let p = intuitive();
    let p = Problem::new(
        None,
        p.a.clone(),
        p.b.clone(),
        p.c.clone(),
        dmatrix![1.0, 0.0; 0.0, 0.0],
        p.r.clone(),
        p.v.clone(),
        Default::default(),
    )
    .unwrap();
    let nom = lqr_for(&p).unwrap();
    let r = solve(&p, &nom, 0.05, &DualSettings::default()).unwrap();
    assert_eq!(r.status, Status::Converged);
    assert!((r.metrics.lq_excess - 0.05).abs() < 1e-9);
}

#[test]
fn huge_lambda_is_reported_not_garbage() {
    let p = intuitive();
    let nom = lqr_for(&p).unwrap();
    match solve(&p, &nom, 1e9, &DualSettings::default()) {
        Ok(r) => {
            assert!(r.constraint_slack >= 0.0);
            if r.status == Status::ConstraintInactive {
                assert!(!r.notes.is_empty());
            } else {
                assert_eq!(r.status, Status::Converged);
                assert!((r.metrics.lq_excess / 1e9 - 1.0).abs() < 1e-8);
            }
        }
        Err(e) => panic!("huge lambda should give a documented result, got {e}"),
    }
}

#[test]
fn nonpositive_lambda_is_an_error() {
    let p = intuitive();
    let nom = lqr_for(&p).unwrap();
    assert!(solve(&p, &nom, 0.0, &DualSettings::default()).is_err());
    assert!(solve(&p, &nom, f64::NAN, &DualSettings::default()).is_err());
}

/// The iteration limit reached before a bracket of the multiplier: a result marked
/// `MaxIterations` (not certified) with a stabilising gain, never an error or a "converged" answer.
#[test]
fn the_iteration_limit_before_a_bracket_is_reported_not_failed() {
    let p = intuitive();
    let nom = lqr_for(&p).unwrap();
    let settings = DualSettings {
        max_iterations: 1,
        ..DualSettings::default()
    };
    let r = solve(&p, &nom, 0.1, &settings).unwrap();
    assert_eq!(r.status, Status::MaxIterations, "{:?}", r.notes);
    assert!(r.metrics.evidence.max_real_closed_loop_eigenvalue < 0.0);
    assert!(!r.verdict().is_certified());
}
