//! The trade-off limits of Section III (`advobs::bounds`): Lemma 1, Theorem 2, Propositions 1, 3.
//!
//! Independent checks: closed forms for a scalar system (every constant, the exact feasible set
//! and the exact optima of both problems), random stabilizing gains near `K*` (each feasible for
//! its own excess, so no solver is involved), the designed gains of Problem 1 (dual method) and
//! Problem 2 (whatever `advobs::design::solve_with` offers: gradient or CCP) on 200 random
//! systems and on both examples, the additivity of Gramians over sensor rows (Proposition 3), a
//! bisection for `lambda*`, and the asymptotic slopes of `f`.

use advobs::Mat;
use advobs::bounds::{self, Bounds};
use advobs::design::{DesignSpec, Hooks, Method, Objective, solve_with};
use advobs::linalg;
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::{DesignDefaults, Problem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Relative slack for comparisons that involve a solver's tolerance.
const TOL: f64 = 1e-7;

mod common;

use common::{load, randn, spd};

/// A random problem with `n` states (1..=8), up to 3 inputs and up to `n` sensors.
fn random_problem(rng: &mut ChaCha8Rng) -> Option<(Problem, Lqr)> {
    let n = rng.random_range(1..=8usize);
    let m = rng.random_range(1..=3usize.min(n));
    let p = rng.random_range(1..=n.min(4));
    let a = randn(rng, n, n) * (0.8 / (n as f64).sqrt())
        - Mat::identity(n, n) * rng.random_range(-0.3..0.5);
    let b = randn(rng, n, m);
    let c = if rng.random_bool(0.5) {
        randn(rng, p, n)
    } else {
        // Rows of the identity: the adversary measures some states.
        let mut idx: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            idx.swap(i, rng.random_range(0..=i));
        }
        Mat::from_fn(p, n, |i, j| if idx[i] == j { 1.0 } else { 0.0 })
    };
    let q = spd(rng, n, 0.1);
    let r = spd(rng, m, 0.5);
    let v = spd(rng, n, 0.2);
    let prob = Problem::new(None, a, b, c, q, r, v, DesignDefaults::default()).ok()?;
    let l = lqr_for(&prob).ok()?;
    Some((prob, l))
}

/// `T = tr(W_eps^-1 V^-1)` and `tr(W V)` of a stabilizing gain.
fn t_and_j1(p: &Problem, k: &Mat, eps: f64) -> (f64, f64) {
    let (m, _) = metrics::stabilizing_closed_loop(&p.a, &p.b, k).unwrap();
    let we = metrics::regularized_gramian(&m, &p.c, eps).unwrap();
    let w = metrics::gramian(&m, &p.c).unwrap();
    let t = metrics::trace_inverse(&linalg::symmetrize(&we.x), &p.v).unwrap();
    (t, (&w.x * &p.v).trace())
}

/// Check every bound on a gain `k` that is feasible for `lambda` (excess <= lambda).
/// Returns whether Theorem 2.2 was finite (so its check was made).
fn check_feasible_gain(p: &Problem, l: &Lqr, b: &Bounds, k: &Mat, lambda: f64, what: &str) -> bool {
    let at = b.at(lambda);
    let dist = linalg::spectral_norm(&(k - &l.k));
    assert!(
        dist <= at.f * (1.0 + TOL),
        "{what}: Lemma 1: ||K - K*|| = {dist:e} > f = {:e}",
        at.f
    );
    let (t, j1) = t_and_j1(p, k, b.epsilon);
    assert!(
        j1 >= at.trace_lower_bound * (1.0 - TOL),
        "{what}: Theorem 2.1: tr(WV) = {j1:e} < bound {:e}",
        at.trace_lower_bound
    );
    assert!(
        t <= at.proposition1_bound * (1.0 + TOL),
        "{what}: Proposition 1: T = {t:e} > {:e}",
        at.proposition1_bound
    );
    match at.trace_inverse_upper_bound {
        Some(ub) => {
            assert!(
                t <= ub * (1.0 + TOL),
                "{what}: Theorem 2.2: T = {t:e} > {ub:e}"
            );
            true
        }
        None => false,
    }
}

/// Problem 2 through the CLI's dispatcher: the gradient method, else the CCP; `None` while
/// neither is available.
fn problem2(p: &Problem, l: &Lqr, lambda: f64, eps: f64) -> Option<(Method, Mat)> {
    problem2_with(p, l, lambda, eps, &[Method::Gradient, Method::Ccp])
}

/// Problem 2 by the first available of `methods`.
fn problem2_with(
    p: &Problem,
    l: &Lqr,
    lambda: f64,
    eps: f64,
    methods: &[Method],
) -> Option<(Method, Mat)> {
    for &method in methods {
        let spec = DesignSpec {
            objective: Objective::TraceInverse,
            method: Some(method),
            lambda: Some(lambda),
            epsilon: eps,
            ..DesignSpec::default()
        };
        match solve_with(p, l, &spec, Hooks::default()) {
            Ok(r) => return Some((method, r.metrics.k)),
            Err(e) if e.is_input_error() => continue, // method not available
            Err(e) => panic!("Problem 2 ({method:?}) failed at lambda = {lambda}: {e}"),
        }
    }
    None
}

fn problem1(p: &Problem, l: &Lqr, lambda: f64, eps: f64) -> (Mat, f64) {
    let spec = DesignSpec {
        objective: Objective::Trace,
        method: Some(Method::Dual),
        lambda: Some(lambda),
        epsilon: eps,
        ..DesignSpec::default()
    };
    let r = solve_with(p, l, &spec, Hooks::default()).unwrap();
    (r.metrics.k, r.metrics.trace_wv)
}

// ---------------------------------------------------------------------------------------------
// Closed forms: a scalar system.

#[test]
fn scalar_system_matches_closed_forms() {
    // dx/dt = a x + b u, y = c x: P* = r (a + s) / b^2 with s = sqrt(a^2 + q b^2 / r), and
    // A + B K* = -s. Then Z* = v / (2 s), S* = U* = 1 / (2 s), W^0 = c^2 / (2 s),
    // W_eps^0 = (c^2 + eps) / (2 s).
    let (a, b, c, q, r, v, eps) = (0.5, 2.0, 1.5, 1.0, 3.0, 2.0, 1e-3);
    let m = |x: f64| Mat::from_element(1, 1, x);
    let p = Problem::new(
        None,
        m(a),
        m(b),
        m(c),
        m(q),
        m(r),
        m(v),
        DesignDefaults::default(),
    )
    .unwrap();
    let l = lqr_for(&p).unwrap();
    let s = (a * a + q * b * b / r).sqrt();
    let bd = Bounds::new(&p, &l, eps).unwrap();
    let close = |x: f64, y: f64, what: &str| {
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1.0),
            "{what}: {x} vs {y}"
        );
    };
    close(bd.norm_zstar, v / (2.0 * s), "||Z*||");
    close(bd.trace_zstar, v / (2.0 * s), "tr Z*");
    close(bd.min_eig_zstar, v / (2.0 * s), "min eig Z*");
    close(bd.trace_sstar, 1.0 / (2.0 * s), "tr S*");
    close(bd.norm_ustar, 1.0 / (2.0 * s), "||U*||");
    close(bd.norm_closed_loop_star, s, "||A+BK*||");
    close(bd.j1_0, c * c * v / (2.0 * s), "J1(0)");
    close(bd.trace_weps0, (c * c + eps) / (2.0 * s), "tr W_eps^0");
    close(bd.t0, 2.0 * s / ((c * c + eps) * v), "T0");
    close(bd.kappa_v, 1.0, "kappa(V)");

    for &lambda in &[1e-6, 1e-3, 0.1, 1.0, 10.0, 1e3] {
        // Lemma 1's f exactly as printed in the paper.
        let (nz, nvi, nb, lz, lr) = (v / (2.0 * s), 1.0 / v, b, v / (2.0 * s), r);
        let printed = lambda * nz * nvi * nb / (lz * lr)
            * (1.0 + (1.0 + lz * lr / (lambda * nz * nz * nvi * nvi * nb * nb)).sqrt());
        close(bd.f(lambda), printed, "f(lambda) vs the printed formula");

        // The exact feasible set: excess(k~) = v r k~^2 / (2 (s - b k~)) <= lambda, an interval
        // [k_lo, k_hi] from r v k^2 + 2 lambda b k - 2 lambda s = 0.
        let disc = (lambda * lambda * b * b + 2.0 * r * v * lambda * s).sqrt();
        let k_lo = (-lambda * b - disc) / (r * v);
        let k_hi = (-lambda * b + disc) / (r * v);
        let max_dist = k_lo.abs().max(k_hi.abs());
        assert!(
            bd.f(lambda) >= max_dist * (1.0 - 1e-12),
            "Lemma 1 at {lambda}"
        );
        // J_1 and T are monotone in s - b k~, maximal at k_lo (b > 0): exact optima.
        let gap = s - b * k_lo;
        let j1_exact = c * c * v / (2.0 * gap);
        let t_exact = 2.0 * gap / ((c * c + eps) * v);
        let at = bd.at(lambda);
        assert!(
            at.trace_lower_bound <= j1_exact * (1.0 + 1e-12),
            "Theorem 2.1 at {lambda}"
        );
        assert!(
            at.proposition1_bound >= t_exact * (1.0 - 1e-12),
            "Proposition 1 at {lambda}"
        );
        if let Some(ub) = at.trace_inverse_upper_bound {
            assert!(ub >= t_exact * (1.0 - 1e-12), "Theorem 2.2 at {lambda}");
        }
        // The dual method's Problem 1 optimum is the closed form.
        let (_, j1) = problem1(&p, &l, lambda, eps);
        assert!(
            (j1 - j1_exact).abs() <= 1e-8 * j1_exact,
            "J_1({lambda}) = {j1} vs {j1_exact}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// lambda* and the shape of f.

#[test]
fn lambda_star_closed_form_matches_bisection_and_is_where_a_equals_b() {
    for rel in ["examples/intuitive.toml", "examples/admire.toml"] {
        let (p, l) = load(rel);
        let bd = Bounds::new(&p, &l, p.design.epsilon.unwrap()).unwrap();
        let ls = bd.lambda_star;
        let lb = bd.lambda_of_f_bisection(bd.f_star);
        assert!(
            (ls - lb).abs() <= 1e-10 * ls,
            "{rel}: lambda* = {ls:e} vs bisection {lb:e}"
        );
        assert!(
            (bd.f(ls) - bd.f_star).abs() <= 1e-12 * bd.f_star,
            "{rel}: f(lambda*) != f*"
        );
        let (a, b) = bd.theorem2_ab(ls);
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(a),
            "{rel}: a = {a}, b = {b} at lambda*"
        );
        assert!(b > 0.0);
        assert!(bd.trace_inverse_upper_bound(ls * (1.0 - 1e-6)).is_some());
        assert!(bd.trace_inverse_upper_bound(ls * (1.0 + 1e-6)).is_none());
        // The bound equals T(0) at lambda = 0 and grows with lambda.
        assert!((bd.trace_inverse_upper_bound(0.0).unwrap() - bd.t0).abs() <= 1e-12 * bd.t0);
        let u1 = bd.trace_inverse_upper_bound(0.1 * ls).unwrap();
        let u2 = bd.trace_inverse_upper_bound(0.5 * ls).unwrap();
        assert!(bd.t0 < u1 && u1 < u2);
        // V = I in both examples: the statement's and the proof's factor coincide.
        assert!(
            (bd.theorem2_alpha - bd.theorem2_alpha_statement).abs() <= 1e-12 * bd.theorem2_alpha
        );
    }
}

#[test]
fn f_is_order_sqrt_lambda_small_and_order_lambda_large() {
    let (p, l) = load("examples/intuitive.toml");
    let bd = Bounds::new(&p, &l, 1e-4).unwrap();
    let slope = |lam: f64| (bd.f(lam * 1.01).ln() - bd.f(lam).ln()) / 1.01f64.ln();
    // Crossover lambda_c = q / (4 c^2) between the two regimes.
    let c = bd.norm_zstar * bd.norm_vinv * bd.norm_b;
    let q = bd.min_eig_zstar * bd.min_eig_r;
    let lc = q / (4.0 * c * c);
    for k in [1e-6, 1e-8] {
        let s = slope(lc * k);
        assert!((s - 0.5).abs() < 2e-3, "slope at {:e}: {s}", lc * k);
    }
    for k in [1e6, 1e8] {
        let s = slope(lc * k);
        assert!((s - 1.0).abs() < 2e-3, "slope at {:e}: {s}", lc * k);
    }
    // Monotone and the closed-form inverse round-trips.
    let mut prev = 0.0;
    for i in -30..=30 {
        let lam = 10f64.powf(i as f64 / 5.0);
        let f = bd.f(lam);
        assert!(f > prev);
        prev = f;
        assert!((bd.lambda_of_f(f) - lam).abs() <= 1e-12 * lam);
    }
}

// ---------------------------------------------------------------------------------------------
// Random systems.

#[test]
fn random_gains_near_k_star_satisfy_every_bound_for_their_own_excess() {
    // No solver: K = K* + delta G is feasible for lambda = tr((P_K - P*) V), so Lemma 1,
    // Theorem 2 and Proposition 1 must hold for it at that lambda.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mut gains, mut theorem22_checks, mut systems) = (0, 0, 0);
    while systems < 200 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        systems += 1;
        let eps = 10f64.powf(rng.random_range(-5.0..-1.0));
        let bd = Bounds::new(&p, &l, eps).unwrap();
        let scale = linalg::spectral_norm(&l.k).max(1.0);
        for _ in 0..4 {
            let g = randn(&mut rng, p.m(), p.n());
            let delta = scale * 10f64.powf(rng.random_range(-7.0..0.0)) / linalg::spectral_norm(&g);
            let k = &l.k + g * delta;
            let Ok(lambda) = bounds::lq_excess(&p, &l, &k) else {
                continue;
            };
            gains += 1;
            if check_feasible_gain(&p, &l, &bd, &k, lambda, &format!("system {systems}")) {
                theorem22_checks += 1;
            }
        }
    }
    assert!(gains > 600, "only {gains} stabilizing gains");
    assert!(
        theorem22_checks > 30,
        "Theorem 2.2 was finite in only {theorem22_checks} cases"
    );
}

#[test]
fn random_systems_designed_gains_satisfy_the_bounds_and_proposition_3() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut cases = Vec::new();
    while cases.len() < 200 {
        let seed: u64 = rng.random();
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        if random_problem(&mut r).is_some() {
            cases.push(seed);
        }
    }
    let p2_done: usize = cases
        .par_iter()
        .enumerate()
        .map(|(i, &seed)| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            let (p, l) = random_problem(&mut r).unwrap();
            let eps = 1e-3;
            let bd = Bounds::new(&p, &l, eps).unwrap();
            // lambda as a fraction of J*.
            let lambda = l.cost * 10f64.powf(r.random_range(-4.0..0.0));
            let (k, j1) = problem1(&p, &l, lambda, eps);
            let excess = bounds::lq_excess(&p, &l, &k).unwrap();
            assert!(
                excess <= lambda * (1.0 + 1e-8),
                "case {i}: dual excess {excess} > {lambda}"
            );
            check_feasible_gain(&p, &l, &bd, &k, lambda, &format!("case {i} (Problem 1)"));
            assert!(j1 >= bd.trace_lower_bound(lambda) * (1.0 - TOL));
            // Proposition 3 on the designed gain, all proper subsets of C's rows.
            let subsets = bounds::nonempty_subsets(p.p(), p.p(), 1000).unwrap();
            let cert = bounds::certify(&p, &l, &k, &subsets, eps, 1e-9).unwrap();
            assert!(cert.holds, "case {i}: Proposition 3 failed: {cert:?}");
            // Independent path for one subset: the metrics layer with the subset's C.
            if let Some(s) = cert.subsets.first() {
                let rows: Vec<usize> = s.metrics.rows.iter().map(|r| r - 1).collect();
                let sub = p.with_sensors(&rows).unwrap();
                let m = metrics::evaluate_with(&p, &l, &k, None, &sub.c).unwrap();
                assert!((m.trace_wv - s.metrics.trace_wv).abs() <= 1e-10 * m.trace_wv.max(1e-300));
            }
            // Problem 2 on a subset of the systems (the solver is heavier).
            if i % 10 == 0
                && p.n() <= 5
                && let Some((method, k2)) = problem2(&p, &l, lambda, eps)
            {
                let e2 = bounds::lq_excess(&p, &l, &k2).unwrap();
                let lam2 = lambda.max(e2);
                check_feasible_gain(&p, &l, &bd, &k2, lam2, &format!("case {i} ({method:?})"));
                return 1;
            }
            0
        })
        .sum();
    eprintln!(
        "Problem 2 checked on {p2_done} random systems (0: no Problem 2 method available yet)"
    );
}

// ---------------------------------------------------------------------------------------------
// The paper's examples at 10 lambdas.

#[test]
fn examples_at_ten_lambdas() {
    for rel in ["examples/intuitive.toml", "examples/admire.toml"] {
        let (p, l) = load(rel);
        let eps = p.design.epsilon.unwrap();
        let bd = Bounds::new(&p, &l, eps).unwrap();
        let lambdas: Vec<f64> = (0..10).map(|i| 1e-3 * 10f64.powf(i as f64 / 3.0)).collect();
        let p2: Vec<bool> = lambdas
            .par_iter()
            .map(|&lambda| {
                let (k, j1) = problem1(&p, &l, lambda, eps);
                check_feasible_gain(
                    &p,
                    &l,
                    &bd,
                    &k,
                    lambda,
                    &format!("{rel} P1 lambda={lambda}"),
                );
                assert!(j1 >= bd.trace_lower_bound(lambda) * (1.0 - TOL));
                assert!(
                    j1 <= bd.j1_0 * (1.0 + TOL),
                    "{rel}: J_1({lambda}) above J_1(0)"
                );
                if let Some((method, k2)) = problem2(&p, &l, lambda, eps) {
                    let e2 = bounds::lq_excess(&p, &l, &k2).unwrap();
                    assert!(
                        e2 <= lambda * (1.0 + 1e-6),
                        "{rel}: {method:?} excess {e2} > {lambda}"
                    );
                    check_feasible_gain(
                        &p,
                        &l,
                        &bd,
                        &k2,
                        lambda.max(e2),
                        &format!("{rel} {method:?} lambda={lambda}"),
                    );
                    true
                } else {
                    false
                }
            })
            .collect();
        eprintln!(
            "{rel}: Problem 2 checked at {} of 10 lambdas",
            p2.iter().filter(|x| **x).count()
        );
    }
}

#[test]
fn algorithm2_ccp_designs_satisfy_the_bounds_on_the_intuitive_example() {
    // The paper's Algorithm 2 itself (when available), including lambda < lambda* where
    // Theorem 2.2 is finite.
    let (p, l) = load("examples/intuitive.toml");
    let eps = p.design.epsilon.unwrap();
    let bd = Bounds::new(&p, &l, eps).unwrap();
    let lambdas = [0.5 * bd.lambda_star, 1e-3, 1e-2];
    let done: Vec<bool> = lambdas
        .par_iter()
        .map(
            |&lambda| match problem2_with(&p, &l, lambda, eps, &[Method::Ccp]) {
                Some((_, k)) => {
                    let e = bounds::lq_excess(&p, &l, &k).unwrap();
                    assert!(e <= lambda * (1.0 + 1e-6), "CCP excess {e} > {lambda}");
                    let finite = check_feasible_gain(&p, &l, &bd, &k, lambda.max(e), "CCP");
                    assert_eq!(finite, lambda < bd.lambda_star);
                    true
                }
                None => false,
            },
        )
        .collect();
    eprintln!(
        "CCP checked at {} of {} lambdas",
        done.iter().filter(|d| **d).count(),
        lambdas.len()
    );
}

// ---------------------------------------------------------------------------------------------
// Proposition 3.

#[test]
fn proposition3_gramians_add_over_rows_and_subsets_see_less() {
    // W is linear in C'C = sum_i c_i' c_i, so tr(W_C V) is the sum over singleton rows; and
    // every subset sees no more: tr(W_hat V) <= tr(W V), tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1).
    let (p, l) = load("examples/admire.toml");
    let eps = 1e-5;
    let (k, _) = problem1(&p, &l, 1.0, eps);
    let all = bounds::nonempty_subsets(3, 3, 100).unwrap();
    assert_eq!(all.len(), 6); // 3 singletons + 3 pairs (the full set is the superset)
    let cert = bounds::certify(&p, &l, &k, &all, eps, 1e-9).unwrap();
    assert!(cert.holds);
    let singles: f64 = cert
        .subsets
        .iter()
        .filter(|s| s.metrics.rows.len() == 1)
        .map(|s| s.metrics.trace_wv)
        .sum();
    assert!((singles - cert.superset.trace_wv).abs() <= 1e-10 * cert.superset.trace_wv);
    for s in &cert.subsets {
        assert!(s.metrics.trace_wv <= cert.superset.trace_wv);
        let (hat, sup) = (
            s.metrics.trace_weps_inv_vinv.unwrap(),
            cert.superset.trace_weps_inv_vinv.unwrap(),
        );
        assert!(hat >= sup, "{:?}: {hat} < {sup}", s.metrics.rows);
        // One sensor of a 5-state system leaves the Gramian singular or nearly so.
        if let (Some(h), Some(c)) = (s.metrics.trace_winv_vinv, cert.superset.trace_winv_vinv) {
            assert!(h >= c);
        }
    }
    // The excess reported is the design's.
    assert!((cert.lq_excess - 1.0).abs() < 1e-8);
}

#[test]
fn subsets_are_enumerated_once_each() {
    for p in 1..=7usize {
        for max in 1..=p {
            let s = bounds::nonempty_subsets(p, max, 10_000).unwrap();
            let binom = |n: usize, k: usize| -> usize {
                (0..k).fold(1usize, |acc, i| acc * (n - i) / (i + 1))
            };
            let expected: usize = (1..=max.min(p - 1)).map(|k| binom(p, k)).sum();
            assert_eq!(s.len(), expected, "p = {p}, max = {max}");
            let mut seen = std::collections::HashSet::new();
            for sub in &s {
                assert!(sub.windows(2).all(|w| w[0] < w[1]));
                assert!(sub.iter().all(|&r| r < p));
                assert!(seen.insert(sub.clone()));
            }
        }
    }
    assert!(bounds::nonempty_subsets(20, 20, 1000).is_none());
}
