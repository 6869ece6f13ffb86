//! Discrete time through the library's front door (issue 16): `c2d` against closed forms and a
//! second method (quadrature), the cross weight `N` against a closed-form CARE, and discrete
//! Problem 1 — the dual search against the SDP (two independent methods,
//! `docs/discrete-time.md` (a) and (b)) on the sampled examples and 20 random systems, both
//! beating random feasible gains.

use advobs::Mat;
use advobs::design::{self, DesignSpec, Method, Objective};
use advobs::linalg;
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::{DesignDefaults, Problem, TimeDomain, zero_order_hold};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::PathBuf;

fn example(name: &str) -> Problem {
    Problem::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(name),
    )
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn scalar(x: f64) -> Mat {
    Mat::from_element(1, 1, x)
}

#[test]
fn c2d_of_a_scalar_system_matches_the_closed_forms() {
    // dx/dt = a x + b u, cost q x^2 + r u^2, held input over h.
    for (a, b, q, r, h) in [(-0.7, 1.3, 2.0, 0.5, 0.1), (0.4, -2.0, 0.3, 1.7, 0.5)] {
        let z = zero_order_hold(
            &scalar(a),
            &scalar(b),
            &scalar(q),
            &scalar(r),
            &scalar(0.0),
            h,
        )
        .unwrap();
        let e = (a * h).exp();
        let e2 = (2.0 * a * h).exp();
        let i1 = (e - 1.0) / a; // int_0^h e^{as} ds
        let i2 = (e2 - 1.0) / (2.0 * a); // int_0^h e^{2as} ds
        // x(s) = e^{as} x + b (e^{as} - 1)/a u.
        let qd = q * i2;
        let nd = q * b / a * (i2 - i1);
        let rd = r * h + q * b * b / (a * a) * (i2 - 2.0 * i1 + h);
        for (got, want, what) in [
            (z.a[(0, 0)], e, "A_d"),
            (z.b[(0, 0)], b * i1, "B_d"),
            (z.q[(0, 0)], qd, "Q_d"),
            (z.n[(0, 0)], nd, "N_d"),
            (z.r[(0, 0)], rd, "R_d"),
        ] {
            assert!(rel(got, want) < 1e-13, "{what}: {got} vs {want}");
        }
    }
}

/// `e^{Fs}` of the augmented generator by a Taylor series (a method independent of the Padé
/// approximant `c2d` uses), for small `||F s||`.
fn taylor_exp(f: &Mat, s: f64) -> Mat {
    let d = f.nrows();
    let mut term = Mat::identity(d, d);
    let mut sum = term.clone();
    for k in 1..40 {
        term = &term * f * (s / k as f64);
        sum += &term;
    }
    sum
}

#[test]
fn c2d_weights_match_fine_quadrature_of_the_held_input_cost() {
    // A 2-state, 2-input plant with a continuous cross weight; Simpson's rule on 2000 panels of
    // int_0^h e^{F's} G e^{Fs} ds, with e^{Fs} from a Taylor series.
    let a = Mat::from_row_slice(2, 2, &[-0.3, 1.0, -2.0, -0.5]);
    let b = Mat::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.5]);
    let q = Mat::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
    let r = Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.1, 0.8]);
    let nw = Mat::from_row_slice(2, 2, &[0.2, -0.1, 0.05, 0.3]);
    let h = 0.2;
    let z = zero_order_hold(&a, &b, &q, &r, &nw, h).unwrap();
    let mut f = Mat::zeros(4, 4);
    f.view_mut((0, 0), (2, 2)).copy_from(&a);
    f.view_mut((0, 2), (2, 2)).copy_from(&b);
    let mut g = Mat::zeros(4, 4);
    g.view_mut((0, 0), (2, 2)).copy_from(&q);
    g.view_mut((0, 2), (2, 2)).copy_from(&nw);
    g.view_mut((2, 0), (2, 2)).copy_from(&nw.transpose());
    g.view_mut((2, 2), (2, 2)).copy_from(&r);
    let panels = 2000;
    let ds = h / panels as f64;
    let mut integral = Mat::zeros(4, 4);
    for i in 0..=panels {
        let w = if i == 0 || i == panels {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let e = taylor_exp(&f, i as f64 * ds);
        integral += e.transpose() * &g * &e * (w * ds / 3.0);
    }
    let ef = taylor_exp(&f, h);
    let close = |x: &Mat, y: &Mat, what: &str| {
        let d = (x - y).norm() / y.norm();
        assert!(d < 1e-12, "{what}: relative difference {d:e}");
    };
    close(&z.a, &ef.view((0, 0), (2, 2)).into_owned(), "A_d");
    close(&z.b, &ef.view((0, 2), (2, 2)).into_owned(), "B_d");
    close(&z.q, &integral.view((0, 0), (2, 2)).into_owned(), "Q_d");
    close(&z.n, &integral.view((0, 2), (2, 2)).into_owned(), "N_d");
    close(&z.r, &integral.view((2, 2), (2, 2)).into_owned(), "R_d");
}

#[test]
fn c2d_problem_keeps_c_v_and_design_and_is_discrete() {
    let p = example("intuitive.toml");
    let d = p.c2d(0.05).unwrap();
    assert_eq!(d.time_domain, TimeDomain::Discrete { dt: 0.05 });
    assert_eq!(d.c, p.c);
    assert_eq!(d.v, p.v);
    assert_eq!(d.design, p.design);
    // Round trip through the problem-file writer, bit for bit.
    let back = Problem::from_toml_str(&d.to_toml_string(), "round trip").unwrap();
    assert_eq!(back.a, d.a);
    assert_eq!(back.cross, d.cross);
    assert_eq!(back.time_domain, d.time_domain);
    assert!(d.c2d(0.1).is_err(), "c2d of a discrete plant");
}

#[test]
fn continuous_cross_weight_matches_the_scalar_care_closed_form() {
    // 2 a P - (P b + n)^2 / r + q = 0: b^2 P^2 + 2(n b - a r) P + n^2 - q r = 0.
    let (a, b, q, r, n) = (0.5, 2.0, 3.0, 0.7, 0.4);
    let base = Problem::new(
        None,
        scalar(a),
        scalar(b),
        scalar(1.0),
        scalar(q),
        scalar(r),
        scalar(1.0),
        DesignDefaults::default(),
    )
    .unwrap();
    let p = base
        .with_time_domain(TimeDomain::Continuous, Some(scalar(n)))
        .unwrap();
    let l = lqr_for(&p).unwrap();
    let disc = (a * r - n * b).powi(2) + b * b * (q * r - n * n);
    let p_star = ((a * r - n * b) + disc.sqrt()) / (b * b);
    assert!(
        rel(l.p[(0, 0)], p_star) < 1e-12,
        "{} vs {p_star}",
        l.p[(0, 0)]
    );
    let k_star = -(b * p_star + n) / r;
    assert!(rel(l.k[(0, 0)], k_star) < 1e-12);
    // The metrics use the stage weight with the cross term: P(K*) = P*.
    let m = metrics::evaluate(&p, &l, &l.k, None).unwrap();
    assert!(rel(m.p[(0, 0)], p_star) < 1e-12);
    assert!(m.lq_excess.abs() < 1e-14);
}

fn randn(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat {
    Mat::from_fn(r, c, |_, _| StandardNormal.sample(rng))
}

fn spd(rng: &mut ChaCha8Rng, n: usize, shift: f64) -> Mat {
    let l = randn(rng, n, n);
    linalg::symmetrize(&(&l * l.transpose() / n as f64 + Mat::identity(n, n) * shift))
}

/// A random discrete problem: spectral radius of `A` drawn from [0.5, 1.4], `C` with fewer rows
/// than inputs so that `C(A + BK) = 0` is usually out of reach... no: any `p`; half of them with
/// a cross weight inside the PSD cone.
fn random_problem(rng: &mut ChaCha8Rng) -> Option<(Problem, Lqr)> {
    let n = rng.random_range(2..=4usize);
    let m = rng.random_range(1..=2usize);
    let p = rng.random_range(1..=2usize);
    let a0 = randn(rng, n, n);
    let rho = metrics::spectral_radius(&a0);
    let a = a0 * (rng.random_range(0.5..1.4) / rho);
    let b = randn(rng, n, m);
    let c = randn(rng, p, n);
    let q = spd(rng, n, 0.1);
    let r = spd(rng, m, 0.5);
    let v = spd(rng, n, 0.2);
    let base = Problem::new(None, a, b, c, q.clone(), r, v, DesignDefaults::default()).ok()?;
    let cross = rng.random_bool(0.5).then(|| {
        // N = Q^{1/2} E R^{1/2} / 2 with ||E|| <= 1 keeps [[Q, N], [N', R]] >= 0.
        let e = randn(rng, n, m);
        let e = &e / linalg::spectral_norm(&e);
        linalg::sym_sqrt(&q) * e * linalg::sym_sqrt(&base.r) * 0.5
    });
    let prob = base
        .with_time_domain(TimeDomain::Discrete { dt: 0.1 }, cross)
        .ok()?;
    let l = lqr_for(&prob).ok()?;
    Some((prob, l))
}

fn spec(lambda: f64, method: Method) -> DesignSpec {
    DesignSpec {
        objective: Objective::Trace,
        method: Some(method),
        lambda: Some(lambda),
        ..DesignSpec::default()
    }
}

/// Random gains `K* + t D` with excess at most `lambda` (`t` below the Lemma-1d bound
/// `sqrt(lambda / (lambda_min(V) lambda_min(R^)))`, rejected when infeasible): the smallest
/// `tr(W V)` among `count` feasible ones, and how many were drawn.
fn best_random_feasible(
    rng: &mut ChaCha8Rng,
    p: &Problem,
    l: &Lqr,
    lambda: f64,
    count: usize,
) -> f64 {
    let r_hat = metrics::discrete_r_hat(p, &l.p);
    let f_s = (lambda
        / (linalg::sym_eigenvalues(&p.v).last().unwrap()
            * linalg::sym_eigenvalues(&r_hat).last().unwrap()))
    .sqrt();
    let mut best = f64::INFINITY;
    let mut found = 0;
    let mut tries = 0;
    while found < count {
        tries += 1;
        assert!(tries < 100 * count, "too few feasible random gains");
        let d = randn(rng, p.m(), p.n());
        let d = &d / linalg::spectral_norm(&d);
        let k = &l.k + d * (f_s * rng.random_range(0.0..1.0f64));
        let Ok(m) = metrics::evaluate(p, l, &k, None) else {
            continue;
        };
        if m.lq_excess <= lambda {
            found += 1;
            best = best.min(m.trace_wv);
        }
    }
    best
}

/// Dual and SDP on one problem: both certified, `tr(W V)` equal to 1e-6, below every random
/// feasible gain's.
fn check_problem1(p: &Problem, l: &Lqr, lambda: f64, rng: &mut ChaCha8Rng, what: &str) {
    let dual = design::solve(p, &spec(lambda, Method::Dual)).unwrap();
    let sdp = design::solve(p, &spec(lambda, Method::Sdp)).unwrap();
    for r in [&dual, &sdp] {
        assert!(
            r.verdict().is_certified(),
            "{what}: {} not certified: {:?} {:?}",
            r.method,
            r.status,
            r.notes
        );
        assert_eq!(r.metrics.time_domain, p.time_domain);
        assert!(r.metrics.evidence.spectral_radius.unwrap() < 1.0);
        // The SDP's certification rule: slack >= -1e-7 (J* + lambda).
        let tol = 1e-7 * (l.cost + lambda);
        assert!(r.metrics.lq_excess <= lambda + tol, "{what}: {}", r.method);
    }
    let (a, b) = (dual.metrics.trace_wv, sdp.metrics.trace_wv);
    assert!(
        rel(a, b) < 1e-6,
        "{what}: dual {a} vs SDP {b} ({:?})",
        dual.notes
    );
    let floor = (&p.c * &p.v * p.c.transpose()).trace();
    assert!(
        a >= floor * (1.0 - 1e-12),
        "{what}: below the floor tr(CVC')"
    );
    let random = best_random_feasible(rng, p, l, lambda, 50);
    assert!(
        a <= random * (1.0 + 1e-9) && b <= random * (1.0 + 1e-9),
        "{what}: a random gain beats the optimum: {random} < {a}"
    );
}

#[test]
fn problem1_dual_and_sdp_agree_on_the_sampled_examples() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for (file, dt, lambdas) in [
        ("intuitive.toml", 0.05, [0.01, 0.1]),
        ("admire.toml", 0.05, [0.1, 1.0]),
    ] {
        let p = example(file).c2d(dt).unwrap();
        let l = lqr_for(&p).unwrap();
        for lambda in lambdas {
            check_problem1(
                &p,
                &l,
                lambda,
                &mut rng,
                &format!("{file} dt {dt} lambda {lambda}"),
            );
        }
    }
}

#[test]
fn problem1_dual_and_sdp_agree_on_20_random_systems_and_beat_1000_random_gains() {
    let mut rng = ChaCha8Rng::seed_from_u64(2016);
    let mut done = 0;
    let mut inactive = 0;
    while done < 20 {
        let Some((p, l)) = random_problem(&mut rng) else {
            continue;
        };
        let lambda = 0.05 * l.cost;
        let what = format!("random system {done}");
        check_problem1(&p, &l, lambda, &mut rng, &what);
        let dual = design::solve(&p, &spec(lambda, Method::Dual)).unwrap();
        if dual.dual_multiplier == Some(0.0) {
            inactive += 1;
        }
        done += 1;
    }
    // Some of the 20 have an inactive constraint (the nu = 0 optimum, module docs of
    // `design::discrete`), most an active one.
    assert!(inactive <= 10, "{inactive} inactive");
}

/// `log10(e1 / e2) / log10(h1 / h2)`: the measured order of `e(h)`.
fn order(e1: f64, e2: f64, h1: f64, h2: f64) -> f64 {
    (e1 / e2).log10() / (h1 / h2).log10()
}

#[test]
fn c2d_problem_approaches_the_continuous_one_at_the_derived_rates() {
    // docs/discrete-time.md (e): K_d = K* (I + (h/2) M*) + O(h^2), P_d = P* + O(h^2),
    // h J1_d(lambda) = J1(lambda) + (h/2) tr(C V C') + O(h^2), at h = 1e-1, 1e-2, 1e-3.
    let hs = [1e-1, 1e-2, 1e-3];
    for (file, lambda) in [("intuitive.toml", 0.1), ("admire.toml", 1.0)] {
        let p = example(file);
        let l = lqr_for(&p).unwrap();
        let mstar = &p.a + &p.b * &l.k;
        let j1 = design::solve(&p, &spec(lambda, Method::Dual)).unwrap();
        assert!(j1.verdict().is_certified());
        let j1 = j1.metrics.trace_wv;
        let first_sample = (&p.c * &p.v * p.c.transpose()).trace();
        let (mut k_raw, mut k_rem, mut p_raw, mut j_raw, mut j_rem) =
            (vec![], vec![], vec![], vec![], vec![]);
        for h in hs {
            let d = p.c2d(h).unwrap();
            let ld = lqr_for(&d).unwrap();
            let kn = l.k.norm();
            k_raw.push((&ld.k - &l.k).norm() / kn);
            k_rem.push((&ld.k - &l.k - &l.k * &mstar * (h / 2.0)).norm() / kn);
            p_raw.push((&ld.p - &l.p).norm() / l.p.norm());
            let rd = design::solve(&d, &spec(lambda, Method::Dual)).unwrap();
            assert!(
                rd.verdict().is_certified(),
                "{file} h = {h}: {:?}",
                rd.notes
            );
            let hj = h * rd.metrics.trace_wv;
            j_raw.push((hj - j1).abs() / j1);
            j_rem.push((hj - j1 - 0.5 * h * first_sample).abs() / j1);
        }
        for i in 0..2 {
            let (h1, h2) = (hs[i], hs[i + 1]);
            let what = format!("{file} h = {h1} -> {h2}");
            let k1 = order(k_raw[i], k_raw[i + 1], h1, h2);
            let k2 = order(k_rem[i], k_rem[i + 1], h1, h2);
            let j1o = order(j_raw[i], j_raw[i + 1], h1, h2);
            let j2o = order(j_rem[i], j_rem[i + 1], h1, h2);
            assert!((0.9..1.1).contains(&k1), "{what}: K_d - K* order {k1}");
            assert!(
                (1.8..2.2).contains(&k2),
                "{what}: K_d - K*(I + hM*/2) order {k2}"
            );
            assert!((0.9..1.1).contains(&j1o), "{what}: Problem 1 order {j1o}");
            assert!(
                (1.8..2.2).contains(&j2o),
                "{what}: Problem 1 remainder order {j2o}"
            );
        }
        // P_d - P* = O(h^2) (its h^4 remainder hits rounding at h = 1e-3: first decade only).
        let po = order(p_raw[0], p_raw[1], hs[0], hs[1]);
        assert!((1.9..2.1).contains(&po), "{file}: P_d - P* order {po}");
    }
}

#[test]
fn c2d_problem2_value_approaches_the_continuous_one_at_the_derived_rate() {
    // docs/discrete-time.md (e): T_d / h = T - (h/2) tr(Y G Y V^-1) + O(h^2) at the optimiser
    // (Y = W_eps^-1 of the continuous optimal gain, G = C'C + eps I), at h = 1e-1, 1e-2, 1e-3;
    // Problem 2 by the gradient method in both time domains (KKT points to its tolerance).
    let hs = [1e-1, 1e-2, 1e-3];
    let p = example("intuitive.toml");
    let (lambda, eps) = (0.1, 1e-3);
    let spec2 = DesignSpec {
        objective: Objective::TraceInverse,
        method: Some(Method::Gradient),
        lambda: Some(lambda),
        epsilon: eps,
        ..DesignSpec::default()
    };
    let rc = design::solve(&p, &spec2).unwrap();
    assert!(rc.verdict().is_certified(), "{:?}", rc.notes);
    let t = rc.metrics.trace_weps_inv_vinv.unwrap();
    let m = &p.a + &p.b * &rc.metrics.k;
    let n = p.n();
    let g = p.c.transpose() * &p.c + Mat::identity(n, n) * eps;
    let we = metrics::regularized_gramian(&m, &p.c, eps).unwrap().x;
    let y = linalg::symmetrize(&we).try_inverse().unwrap();
    let vinv = p.v.clone().try_inverse().unwrap();
    let first = 0.5 * (&y * &g * &y * &vinv).trace();
    let (mut raw, mut rem) = (vec![], vec![]);
    for h in hs {
        let d = p.c2d(h).unwrap();
        let rd = design::solve(&d, &spec2).unwrap();
        assert!(rd.verdict().is_certified(), "h = {h}: {:?}", rd.notes);
        let td = rd.metrics.trace_weps_inv_vinv.unwrap() / h;
        raw.push((td - t).abs() / t);
        rem.push((td - t + h * first).abs() / t);
    }
    for i in 0..2 {
        let (h1, h2) = (hs[i], hs[i + 1]);
        let o1 = order(raw[i], raw[i + 1], h1, h2);
        let o2 = order(rem[i], rem[i + 1], h1, h2);
        assert!(
            (0.9..1.1).contains(&o1),
            "h = {h1} -> {h2}: T order {o1} ({raw:?})"
        );
        assert!(
            (1.7..2.3).contains(&o2),
            "h = {h1} -> {h2}: T remainder order {o2} ({rem:?})"
        );
    }
}
