//! Discrete-time Problem 2 by the gradient method (`advobs::design::discrete_gradient`):
//! its adjoint-Stein gradients against central finite differences, and designed gains that are
//! Schur stable, strictly feasible, at least as good as `K*` and within Proposition 1d.

use advobs::Mat;
use advobs::bounds::Bounds;
use advobs::design::{self, DesignSpec, Method, Objective, Status, discrete_gradient};
use advobs::linalg;
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::{DesignDefaults, Problem, TimeDomain};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::PathBuf;

fn randn(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat {
    Mat::from_fn(r, c, |_, _| StandardNormal.sample(rng))
}

fn spd(rng: &mut ChaCha8Rng, n: usize, shift: f64) -> Mat {
    let l = randn(rng, n, n);
    linalg::symmetrize(&(&l * l.transpose() / n as f64 + Mat::identity(n, n) * shift))
}

fn random_problem(rng: &mut ChaCha8Rng) -> Option<(Problem, Lqr)> {
    let n = rng.random_range(2..=4usize);
    let m = rng.random_range(1..=2usize);
    let p = rng.random_range(1..=2usize);
    let a0 = randn(rng, n, n);
    let a = &a0 * (rng.random_range(0.5..1.3) / metrics::spectral_radius(&a0));
    let base = Problem::new(
        None,
        a,
        randn(rng, n, m),
        randn(rng, p, n),
        spd(rng, n, 0.1),
        spd(rng, m, 0.5),
        spd(rng, n, 0.2),
        DesignDefaults::default(),
    )
    .ok()?;
    let prob = base
        .with_time_domain(TimeDomain::Discrete { dt: 0.1 }, None)
        .ok()?;
    let l = lqr_for(&prob).ok()?;
    Some((prob, l))
}

#[test]
fn adjoint_stein_gradients_match_central_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(216);
    let mut checked = 0;
    while checked < 20 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        let eps = 1e-2;
        let k = &l.k + randn(&mut rng, p.m(), p.n()) * 0.05;
        let Some(e) = discrete_gradient::evaluate(&p, &l, &k, eps) else {
            continue;
        };
        checked += 1;
        for _ in 0..3 {
            let d = randn(&mut rng, p.m(), p.n());
            let d = &d / d.norm();
            let h = 1e-6;
            let ep = discrete_gradient::evaluate(&p, &l, &(&k + &d * h), eps).unwrap();
            let em = discrete_gradient::evaluate(&p, &l, &(&k - &d * h), eps).unwrap();
            let fd_t = (ep.t - em.t) / (2.0 * h);
            let fd_e = (ep.excess - em.excess) / (2.0 * h);
            let (an_t, an_e) = (e.grad_t.dot(&d), e.grad_excess.dot(&d));
            let scale_t = e.grad_t.norm().max(1e-12);
            let scale_e = e.grad_excess.norm().max(1e-12);
            assert!(
                (fd_t - an_t).abs() <= 1e-6 * scale_t,
                "grad T: {an_t} vs finite difference {fd_t} (scale {scale_t})"
            );
            assert!(
                (fd_e - an_e).abs() <= 1e-6 * scale_e,
                "grad E: {an_e} vs finite difference {fd_e} (scale {scale_e})"
            );
        }
        // E itself is the excess of the metrics layer.
        let m = metrics::evaluate(&p, &l, &k, Some(eps)).unwrap();
        assert!((m.lq_excess - e.excess).abs() <= 1e-12 * m.lq_cost);
        assert!((m.trace_weps_inv_vinv.unwrap() - e.t).abs() <= 1e-10 * e.t);
    }
}

fn check_design(p: &Problem, l: &Lqr, lambda: f64, what: &str) -> Status {
    let eps = 1e-3;
    let spec = DesignSpec {
        objective: Objective::TraceInverse,
        lambda: Some(lambda),
        epsilon: eps,
        ..DesignSpec::default()
    };
    let r = design::solve(p, &spec).unwrap();
    assert_eq!(r.method, Method::Gradient, "{what}");
    let rho = r.metrics.evidence.spectral_radius.unwrap();
    assert!(rho < 1.0, "{what}: spectral radius {rho}");
    assert!(
        r.metrics.lq_excess < lambda,
        "{what}: excess {}",
        r.metrics.lq_excess
    );
    let t = r.metrics.trace_weps_inv_vinv.unwrap();
    let t0 = metrics::evaluate(p, l, &l.k, Some(eps))
        .unwrap()
        .trace_weps_inv_vinv
        .unwrap();
    assert!(t >= t0, "{what}: T = {t} < T(K*) = {t0}");
    let bd = Bounds::new(p, l, eps).unwrap();
    let at = bd.at(lambda);
    assert!(
        t <= at.proposition1_bound * (1.0 + 1e-9),
        "{what}: Proposition 1d"
    );
    if let Some(b) = at.trace_inverse_upper_bound {
        assert!(t <= b * (1.0 + 1e-9), "{what}: Theorem 2d.2");
    }
    r.status
}

#[test]
fn designed_gains_are_schur_stable_feasible_and_improve_on_k_star() {
    let p =
        Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/intuitive.toml"))
            .unwrap()
            .c2d(0.05)
            .unwrap();
    let l = lqr_for(&p).unwrap();
    for lambda in [0.01, 0.1] {
        let s = check_design(
            &p,
            &l,
            lambda,
            &format!("sampled intuitive, lambda {lambda}"),
        );
        assert_eq!(s, Status::Converged, "sampled intuitive, lambda {lambda}");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut done, mut converged) = (0, 0);
    while done < 10 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        done += 1;
        if check_design(&p, &l, 0.05 * l.cost, &format!("random system {done}"))
            == Status::Converged
        {
            converged += 1;
        }
    }
    assert!(converged >= 5, "only {converged} of 10 converged");
}
