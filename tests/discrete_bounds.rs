//! The discrete-time trade-off limits (`advobs::bounds` on a discrete problem; Lemma 1d,
//! Theorem 2d, Propositions 1d and 3 of `docs/discrete-time.md` (c)), tested as
//! `tests/bounds.rs` tests the continuous ones: random Schur-stabilizing gains near `K*` on
//! random systems, each feasible for its own excess (no solver involved), must satisfy every
//! bound at that `lambda`; the designed Problem 1 gains pass [`Bounds::check`]; the closed-form
//! inverse of `f` agrees with bisection; Proposition 3 holds on every sensor subset.

use advobs::Mat;
use advobs::bounds::{self, Bounds};
use advobs::design::{self, DesignSpec, Method, Objective};
use advobs::linalg;
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::{DesignDefaults, Problem, TimeDomain};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Relative slack for rounding.
const TOL: f64 = 1e-9;

fn randn(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat {
    Mat::from_fn(r, c, |_, _| StandardNormal.sample(rng))
}

fn spd(rng: &mut ChaCha8Rng, n: usize, shift: f64) -> Mat {
    let l = randn(rng, n, n);
    linalg::symmetrize(&(&l * l.transpose() / n as f64 + Mat::identity(n, n) * shift))
}

/// A random discrete problem with open-loop spectral radius 0.6, 0.95 or 1.3.
fn random_problem(rng: &mut ChaCha8Rng) -> Option<(Problem, Lqr)> {
    let n = rng.random_range(2..=5usize);
    let m = rng.random_range(1..=2usize.min(n));
    let p = rng.random_range(1..=3usize.min(n));
    let a0 = randn(rng, n, n);
    let rho = [0.6, 0.95, 1.3][rng.random_range(0..3usize)];
    let a = &a0 * (rho / metrics::spectral_radius(&a0));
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
        .with_time_domain(TimeDomain::Discrete { dt: 1.0 }, None)
        .ok()?;
    let l = lqr_for(&prob).ok()?;
    Some((prob, l))
}

/// `T = tr(W_eps^-1 V^-1)` and `tr(W V)` of a Schur-stabilizing gain, by Stein solves.
fn t_and_j1(p: &Problem, l: &Lqr, k: &Mat, eps: f64) -> (f64, f64) {
    let m = metrics::evaluate(p, l, k, Some(eps)).unwrap();
    (m.trace_weps_inv_vinv.unwrap(), m.trace_wv)
}

/// Every bound at `lambda` on a gain with excess `<= lambda`; returns whether Theorem 2d.2 was
/// finite (and so checked).
fn check_gain(p: &Problem, l: &Lqr, bd: &Bounds, k: &Mat, lambda: f64, what: &str) -> bool {
    let at = bd.at(lambda);
    let dist = linalg::spectral_norm(&(k - &l.k));
    assert!(
        dist <= at.f * (1.0 + TOL),
        "{what}: Lemma 1d: {dist} > {}",
        at.f
    );
    let (t, j1) = t_and_j1(p, l, k, bd.epsilon);
    assert!(
        j1 >= at.trace_lower_bound * (1.0 - TOL),
        "{what}: Theorem 2d.1: {j1} < {}",
        at.trace_lower_bound
    );
    assert!(
        t <= at.proposition1_bound * (1.0 + TOL),
        "{what}: Proposition 1d: {t} > {}",
        at.proposition1_bound
    );
    // The lambda-free form of Proposition 1d.
    let n = p.n();
    let g = p.c.transpose() * &p.c + Mat::identity(n, n) * bd.epsilon;
    // Cholesky inverses (nalgebra's cofactor inverse for n <= 3 loses digits here).
    let inv = |m: &Mat| linalg::psd::spd_inverse(m).unwrap();
    let free = (inv(&g) * inv(&p.v)).trace();
    assert!(
        at.proposition1_bound <= free * (1.0 + TOL),
        "{what}: {} > {free}",
        at.proposition1_bound
    );
    match at.trace_inverse_upper_bound {
        Some(b) => {
            assert!(t <= b * (1.0 + TOL), "{what}: Theorem 2d.2: {t} > {b}");
            true
        }
        None => false,
    }
}

#[test]
fn random_gains_near_k_star_satisfy_every_discrete_bound_for_their_own_excess() {
    let mut rng = ChaCha8Rng::seed_from_u64(1616);
    let (mut gains, mut theorem22, mut systems) = (0, 0, 0);
    while systems < 200 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        systems += 1;
        let eps = 10f64.powf(rng.random_range(-5.0..-1.0));
        let bd = Bounds::new(&p, &l, eps).unwrap();
        assert!(bd.verdict(&l).is_certified());
        let scale = linalg::spectral_norm(&l.k).max(1.0);
        for _ in 0..10 {
            let g = randn(&mut rng, p.m(), p.n());
            let delta = scale * 10f64.powf(rng.random_range(-7.0..0.0)) / linalg::spectral_norm(&g);
            let k = &l.k + g * delta;
            let Ok(lambda) = bounds::lq_excess(&p, &l, &k) else {
                continue; // not Schur stable
            };
            gains += 1;
            if check_gain(&p, &l, &bd, &k, lambda, &format!("system {systems}")) {
                theorem22 += 1;
            }
        }
    }
    assert!(gains > 1000, "only {gains} stabilizing gains");
    assert!(
        theorem22 > 30,
        "Theorem 2d.2 was finite in only {theorem22} cases"
    );
}

#[test]
fn designed_problem1_gains_pass_the_bounds_check_and_proposition_3() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut systems = 0;
    while systems < 15 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        systems += 1;
        let bd = Bounds::new(&p, &l, 1e-3).unwrap();
        for rel in [1e-4, 1e-2, 0.3] {
            let spec = DesignSpec {
                objective: Objective::Trace,
                method: Some(Method::Dual),
                lambda: Some(rel),
                relative: true,
                epsilon: 1e-3,
                ..DesignSpec::default()
            };
            let r = design::solve(&p, &spec).unwrap();
            let check = bd.check(&p, &l, &r);
            assert!(
                check.lemma1_holds && check.bound_holds,
                "system {systems}: {check:?}"
            );
            let subsets = bounds::nonempty_subsets(p.p(), p.p(), 100).unwrap();
            let cert = bounds::certify(&p, &l, &r.metrics.k, &subsets, 1e-3, 1e-9).unwrap();
            assert!(cert.holds, "system {systems}: Proposition 3");
            assert!(cert.spectral_radius.unwrap() < 1.0);
            assert!(cert.verdict(&l).is_certified());
        }
    }
}

#[test]
fn discrete_f_inverse_in_closed_form_matches_bisection() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut systems = 0;
    while systems < 10 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        systems += 1;
        let bd = Bounds::new(&p, &l, 1e-3).unwrap();
        let d = bd.discrete.as_ref().unwrap();
        for lambda in [1e-8, 1e-4, 1e-1, 10.0, 1e4] {
            let f = bd.f(lambda);
            // f = min(f_s, f_p) with f_s from (I2) and S_K >= V.
            let f_s = (lambda / (d.min_eig_v * d.min_eig_rhat)).sqrt();
            assert!(f <= f_s * (1.0 + 1e-15));
            let back = bd.lambda_of_f(f);
            let bis = bd.lambda_of_f_bisection(f);
            assert!(
                (back - lambda).abs() <= 1e-12 * lambda,
                "{back} vs {lambda}"
            );
            assert!((bis - lambda).abs() <= 1e-10 * lambda, "{bis} vs {lambda}");
        }
        // lambda*: where a = b (h(f*) = 1 / (alpha + beta)).
        if bd.lambda_star.is_finite() && bd.lambda_star > 0.0 {
            let (a, b) = bd.theorem2_ab(bd.lambda_star);
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "a = {a}, b = {b}");
        }
    }
}
