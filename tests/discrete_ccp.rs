//! Problem 2 in discrete time by the convex-concave procedure (issue 16;
//! `src/design/discrete_ccp.rs`, `docs/discrete-time.md` (d)): every iterate feasible and Schur
//! stable, the objective non-decreasing (CCP monotonicity), `T >= T(K*)`, the result checked
//! independently (spectral radius by faer's QR algorithm, the excess by a Stein equation solved
//! here as a Kronecker linear system), agreement with the discrete gradient method (a second,
//! independent algorithm) on the sampled intuitive example and a random system, and the
//! `dt -> 0` approach to the continuous Problem 2 value.

use advobs::Mat;
use advobs::design::{self, DesignResult, DesignSpec, Method, Objective, Status};
use advobs::lqr::lqr_for;
use advobs::model::{DesignDefaults, Problem, TimeDomain};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

mod common;

fn spec(lambda: f64, method: Method, epsilon: f64) -> DesignSpec {
    DesignSpec {
        objective: Objective::TraceInverse,
        method: Some(method),
        lambda: Some(lambda),
        epsilon,
        ..DesignSpec::default()
    }
}

/// `X` with `M'XM - X + Q = 0`, by the Kronecker form `(I - M' (x) M') vec X = vec Q` (dense LU;
/// independent of the library's Schur-based Stein solver).
fn stein_kron(m: &Mat, q: &Mat) -> Mat {
    let n = m.nrows();
    let mt = m.transpose();
    let mut big = Mat::identity(n * n, n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                for l in 0..n {
                    // vec(M' X M) = (M' (x) M') vec X with column-major vec.
                    big[(i + n * j, k + n * l)] -= mt[(j, l)] * mt[(i, k)];
                }
            }
        }
    }
    let rhs = Mat::from_column_slice(n * n, 1, q.as_slice());
    let x = big.lu().solve(&rhs).expect("nonsingular");
    Mat::from_column_slice(n, n, x.as_slice())
}

fn spectral_radius(a: &Mat) -> f64 {
    let fa = faer::Mat::<f64>::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)]);
    fa.eigenvalues()
        .expect("eigenvalues")
        .iter()
        .map(|z| z.re.hypot(z.im))
        .fold(0.0, f64::max)
}

/// `T(K)` and the excess `tr((P(K) - P*) V)` of a discrete gain, computed here.
fn independent(p: &Problem, k: &Mat, epsilon: f64) -> (f64, f64) {
    let l = lqr_for(p).unwrap();
    let m = &p.a + &p.b * k;
    let n = p.n();
    let w = stein_kron(
        &m,
        &(p.c.transpose() * &p.c + Mat::identity(n, n) * epsilon),
    );
    let t = (w.try_inverse().unwrap() * p.v.clone().try_inverse().unwrap()).trace();
    let mut stage = &p.q + k.transpose() * &p.r * k;
    if let Some(nw) = &p.cross {
        stage += nw * k + (nw * k).transpose();
    }
    let pk = stein_kron(&m, &stage);
    (t, ((pk - &l.p) * &p.v).trace())
}

/// The checks every discrete CCP result must pass; returns `T`.
fn check_ccp(p: &Problem, r: &DesignResult, lambda: f64, epsilon: f64, what: &str) -> f64 {
    assert_eq!(r.method, Method::Ccp, "{what}");
    assert!(
        matches!(r.status, Status::Converged),
        "{what}: {:?} {:?}",
        r.status,
        r.notes
    );
    assert!(r.verdict().is_certified(), "{what}: {:?}", r.notes);
    let h = r.history.as_ref().expect("history");
    assert!(h.len() >= 2, "{what}: at least one subproblem");
    let t0 = h[0].t;
    for (i, rec) in h.iter().enumerate() {
        assert!(rec.feasible, "{what}: iterate {i} infeasible");
        assert!(
            rec.lq_excess <= lambda * (1.0 + 1e-9),
            "{what}: iterate {i}"
        );
        // T is finite only for a Schur-stable closed loop (the Stein solves refuse otherwise).
        assert!(rec.t.is_finite() && rec.t > 0.0, "{what}: iterate {i}");
        if i > 0 {
            assert!(
                rec.t >= h[i - 1].t * (1.0 - 1e-6),
                "{what}: T decreased at iterate {i}: {} -> {}",
                h[i - 1].t,
                rec.t
            );
        }
    }
    let k = &r.metrics.k;
    let rho = spectral_radius(&(&p.a + &p.b * k));
    assert!(rho < 1.0, "{what}: spectral radius {rho}");
    let (t, excess) = independent(p, k, epsilon);
    assert!(
        excess <= lambda * (1.0 + 1e-6),
        "{what}: excess {excess} > {lambda}"
    );
    assert!(
        (t - r.metrics.trace_weps_inv_vinv.unwrap()).abs() <= 1e-8 * t,
        "{what}: T {t} vs {:?}",
        r.metrics.trace_weps_inv_vinv
    );
    assert!(t >= t0 * (1.0 - 1e-12), "{what}: T {t} < T(K*) {t0}");
    t
}

fn sampled_intuitive(dt: f64) -> Problem {
    common::example("intuitive").c2d(dt).expect("c2d")
}

#[test]
fn ccp_iterates_are_feasible_monotone_and_agree_with_the_gradient_method_on_the_sampled_intuitive_example()
 {
    let p = sampled_intuitive(0.05);
    let (lambda, eps) = (0.1, 1e-3);
    let r = design::solve(&p, &spec(lambda, Method::Ccp, eps)).expect("ccp");
    let t = check_ccp(&p, &r, lambda, eps, "intuitive dt = 0.05");
    let t0 = r.history.as_ref().unwrap()[0].t;
    assert!(t > 1.5 * t0, "the CCP moves: T {t} vs T(K*) {t0}");
    let g = design::solve(&p, &spec(lambda, Method::Gradient, eps)).expect("gradient");
    assert!(g.verdict().is_certified(), "{:?}", g.notes);
    let tg = g.metrics.trace_weps_inv_vinv.unwrap();
    assert!(
        (t - tg).abs() <= 2e-3 * tg,
        "CCP {t} vs gradient {tg}: {:e}",
        (t - tg).abs() / tg
    );
}

/// A random 3-state, 2-input discrete plant (spectral radius of `A` about 1.1, so open-loop
/// unstable), `C` two states, with a cross weight.
fn random_discrete(seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
    let n = 3;
    let a = Mat::from_fn(n, n, |_, _| 0.6 * g());
    let b = Mat::from_fn(n, 2, |_, _| g());
    let c = Mat::from_fn(2, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let q = Mat::identity(n, n);
    let r = Mat::identity(2, 2);
    let nw = Mat::from_fn(n, 2, |i, j| if i == j { 0.2 } else { 0.0 });
    let base = Problem::new(
        None,
        a,
        b,
        c,
        q,
        r,
        Mat::identity(n, n),
        DesignDefaults::default(),
    )
    .expect("problem");
    base.with_time_domain(TimeDomain::Discrete { dt: 0.1 }, Some(nw))
        .expect("discrete")
}

#[test]
fn ccp_agrees_with_the_gradient_method_on_a_random_system_with_a_cross_weight() {
    let p = random_discrete(3);
    let l = lqr_for(&p).unwrap();
    let (lambda, eps) = (0.05 * l.cost, 1e-3);
    let r = design::solve(&p, &spec(lambda, Method::Ccp, eps)).expect("ccp");
    let t = check_ccp(&p, &r, lambda, eps, "random n = 3");
    let g = design::solve(&p, &spec(lambda, Method::Gradient, eps)).expect("gradient");
    let tg = g.metrics.trace_weps_inv_vinv.unwrap();
    assert!(
        (t - tg).abs() <= 2e-3 * tg,
        "CCP {t} vs gradient {tg}: {:e}",
        (t - tg).abs() / tg
    );
}

#[test]
fn ccp_approaches_the_continuous_ccp_value_as_dt_goes_to_zero() {
    // docs/discrete-time.md (e): T_d / h = T - (h/2) tr(Y G Y V^-1) + O(h^2) at the optimiser,
    // Y = W_eps^-1, G = C'C + eps I; T the continuous Problem 2 value (Algorithm 2 here).
    let c = common::example("intuitive");
    let (lambda, eps) = (0.1, 1e-3);
    let spec_c = DesignSpec {
        delta: 1e-6,
        max_iterations: Some(500),
        split: advobs::design::trace_inverse_ccp::Split::Whitened,
        ..spec(lambda, Method::Ccp, eps)
    };
    let rc = design::solve(&c, &spec_c).expect("continuous ccp");
    assert!(rc.verdict().is_certified(), "{:?}", rc.notes);
    let tc = rc.metrics.trace_weps_inv_vinv.unwrap();
    let mut raw = Vec::new();
    let hs = [0.1, 0.05];
    for h in hs {
        let p = c.c2d(h).expect("c2d");
        // tr(Y) of the sampled problem is about h times the continuous one: the same relative
        // stopping rule is delta h.
        let spec_d = DesignSpec {
            delta: 1e-6 * h,
            ..spec_c.clone()
        };
        let r = design::solve(&p, &spec_d).expect("discrete ccp");
        let t = check_ccp(&p, &r, lambda, eps, &format!("h = {h}"));
        raw.push((t / h - tc).abs() / tc);
    }
    // The first-order term dominates: the error halves with h. (Closer to 0 the discrete CCP
    // converges slowly, as the continuous one does with the paper's split: at h = 0.01 it is
    // still 0.7% below the gradient method's value after 500 iterations.)
    let order = (raw[0] / raw[1]).log10() / (hs[0] / hs[1]).log10();
    assert!(
        (0.7..1.3).contains(&order),
        "T_d / h -> T at order {order} (errors {raw:?})"
    );
    assert!(raw[1] < 0.1, "{raw:?}");
}
