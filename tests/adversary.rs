//! The adversary in action (Section V-B): pole placement, sensor noise and the closed-loop
//! simulation, checked against closed forms, hand-derived gains and a second method.

use advobs::adversary::{
    NoiseError, NoiseSettings, PlaceError, Scenario, SimulationError, SimulationSettings,
    SinusoidNoise, ackermann, draw_initial_state, place, place_observer, simulate,
    simulate_adversary, simulate_with_noise,
};
use advobs::linalg::{LinalgError, care, lyap_adjoint};
use advobs::{Mat, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

mod common;

use common::paper;

fn m(rows: &[&[f64]]) -> Mat {
    let r = rows.len();
    let c = rows.first().map_or(0, |x| x.len());
    Mat::from_fn(r, c, |i, j| rows[i][j])
}

fn randn(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat {
    // Box-Muller, so the test does not depend on the code under test for its draws.
    Mat::from_fn(r, c, |_, _| {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    })
}

/// Eigenvalues computed here by faer's QR algorithm, independent of the library (which uses
/// nalgebra's real Schur form).
fn eigenvalues(a: &Mat) -> Vec<(f64, f64)> {
    let fa = faer::Mat::<f64>::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)]);
    fa.eigenvalues()
        .expect("faer eigenvalues converge")
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// `max_i kappa_i * eps * scale / min |pole|`, with `kappa_i = ||x_i|| ||y_i|| / |y_i^H x_i|`
/// the eigenvalue condition numbers of `m` (faer's eigenvectors): the first-order bound on the
/// relative eigenvalue error caused by a perturbation of size `eps * scale`.
fn rounding_bound(m: &Mat, scale: f64, poles: &[(f64, f64)]) -> f64 {
    use nalgebra::{Complex, DMatrix};
    let n = m.nrows();
    let fm = faer::Mat::<f64>::from_fn(n, n, |i, j| m[(i, j)]);
    let evd = fm.eigen().expect("faer eigendecomposition");
    let u = evd.U();
    let x = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(u[(i, j)].re, u[(i, j)].im));
    let y = x.clone().try_inverse().expect("diagonalisable");
    let kappa = (0..n)
        .map(|i| x.column(i).norm() * y.row(i).norm())
        .fold(0.0, f64::max);
    let smallest = poles
        .iter()
        .map(|p| p.0.hypot(p.1))
        .fold(f64::INFINITY, f64::min);
    kappa * f64::EPSILON * scale / smallest
}

/// Largest relative error after greedily matching each requested pole to the nearest unused
/// computed eigenvalue.
fn pole_error(requested: &[(f64, f64)], achieved: &[(f64, f64)]) -> f64 {
    assert_eq!(requested.len(), achieved.len());
    let mut used = vec![false; achieved.len()];
    let mut worst: f64 = 0.0;
    for &p in requested {
        let (j, d) = achieved
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, q)| (j, (p.0 - q.0).hypot(p.1 - q.1)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .expect("as many eigenvalues as poles");
        used[j] = true;
        worst = worst.max(d / p.0.hypot(p.1).max(1e-300));
    }
    worst
}

fn rel(a: &Mat, b: &Mat) -> f64 {
    (a - b).norm() / b.norm()
}

// ---------------------------------------------------------------- pole placement: known answers

fn double_integrator() -> (Mat, Mat) {
    (m(&[&[0.0, 1.0], &[0.0, 0.0]]), m(&[&[0.0], &[1.0]]))
}

#[test]
fn double_integrator_double_pole() {
    // A - BF = [[0, 1], [-f1, -f2]]: s^2 + f2 s + f1 = (s + 1)^2 gives F = [1, 2].
    let (a, b) = double_integrator();
    let p = place(&a, &b, &[(-1.0, 0.0), (-1.0, 0.0)]).expect("placeable");
    assert!(rel(&p.gain, &m(&[&[1.0, 2.0]])) < 1e-12, "F = {}", p.gain);
    // A double pole (a Jordan block) is only computed to ~sqrt(eps).
    assert!(p.max_pole_error < 1e-7, "{}", p.max_pole_error);
    assert!(
        pole_error(
            &[(-1.0, 0.0), (-1.0, 0.0)],
            &eigenvalues(&(&a - &b * &p.gain))
        ) < 1e-7
    );
}

#[test]
fn double_integrator_complex_pair() {
    // (s + 2)^2 + 1 = s^2 + 4 s + 5 gives F = [5, 4].
    let (a, b) = double_integrator();
    for poles in [[(-2.0, 1.0), (-2.0, -1.0)], [(-2.0, -1.0), (-2.0, 1.0)]] {
        let p = place(&a, &b, &poles).expect("placeable");
        assert!(rel(&p.gain, &m(&[&[5.0, 4.0]])) < 1e-12, "F = {}", p.gain);
        assert!(p.max_pole_error < 1e-12, "{}", p.max_pole_error);
    }
}

#[test]
fn double_integrator_observer() {
    // A - LC = [[-l1, 1], [-l2, 0]]: s^2 + l1 s + l2 = (s + 2)^2 gives L = [4; 4].
    let (a, _) = double_integrator();
    let c = m(&[&[1.0, 0.0]]);
    let p = place_observer(&a, &c, &[(-2.0, 0.0), (-2.0, 0.0)]).expect("placeable");
    assert_eq!(p.gain.shape(), (2, 1));
    assert!(
        rel(&p.gain, &m(&[&[4.0], &[4.0]])) < 1e-12,
        "L = {}",
        p.gain
    );
    assert!(
        pole_error(
            &[(-2.0, 0.0), (-2.0, 0.0)],
            &eigenvalues(&(&a - &p.gain * &c))
        ) < 1e-7
    );
}

#[test]
fn ackermann_known_answers() {
    let (a, b) = double_integrator();
    let f = ackermann(&a, &b, &[(-1.0, 0.0), (-1.0, 0.0)]).expect("controllable");
    assert!(rel(&f, &m(&[&[1.0, 2.0]])) < 1e-14);
    let f = ackermann(&a, &b, &[(-2.0, 1.0), (-2.0, -1.0)]).expect("controllable");
    assert!(rel(&f, &m(&[&[5.0, 4.0]])) < 1e-14);
}

/// Random poles: distinct reals and complex pairs in the open left half plane.
fn random_distinct_poles(rng: &mut ChaCha8Rng, n: usize) -> Vec<(f64, f64)> {
    let mut poles = Vec::new();
    while poles.len() < n {
        let re = -rng.random_range(0.3..4.0);
        if n - poles.len() >= 2 && rng.random::<f64>() < 0.4 {
            let im = rng.random_range(0.2..3.0);
            poles.push((re, im));
            poles.push((re, -im));
        } else {
            poles.push((re, 0.0));
        }
    }
    poles
}

#[test]
fn place_agrees_with_ackermann_on_single_input_systems() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..40 {
        let n = 2 + trial % 5; // 2..=6
        let a = randn(&mut rng, n, n);
        let b = randn(&mut rng, n, 1);
        let poles = random_distinct_poles(&mut rng, n);
        let p = place(&a, &b, &poles).expect("random pair is controllable");
        let f = ackermann(&a, &b, &poles).expect("random pair is controllable");
        assert!(
            rel(&p.gain, &f) < 1e-7,
            "trial {trial}: {} vs {}",
            p.gain,
            f
        );
        let err = pole_error(&poles, &eigenvalues(&(&a - &b * &p.gain)));
        assert!(
            err < 1e-6,
            "trial {trial}: pole error {err:e}, reported {:e}, cond {:e}",
            p.max_pole_error,
            p.eigenvector_condition
        );
    }
}

#[test]
fn random_observers_reach_their_poles() {
    // 100 seeded random (A, C), n in 2..=8, p in 1..=4, with complex pairs and poles repeated
    // up to rank C times.
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut repeated_cases = 0;
    let mut ill_conditioned = 0;
    let mut worst: f64 = 0.0;
    for trial in 0..100 {
        let n = rng.random_range(2..=8usize);
        let p = rng.random_range(1..=4usize).min(n);
        let a = randn(&mut rng, n, n);
        let c = randn(&mut rng, p, n);
        let mut poles: Vec<(f64, f64)> = Vec::new();
        while poles.len() < n {
            let room = n - poles.len();
            let re = -rng.random_range(0.3..6.0);
            let pair = room >= 2 && rng.random::<f64>() < 0.4;
            let slot = if pair { 2 } else { 1 };
            let max_mult = p.min(room / slot).max(1);
            let mult = if rng.random::<f64>() < 0.5 {
                rng.random_range(1..=max_mult)
            } else {
                1
            };
            if mult > 1 {
                repeated_cases += 1;
            }
            let im = rng.random_range(0.2..3.0);
            for _ in 0..mult {
                if pair {
                    poles.push((re, im));
                    poles.push((re, -im));
                } else {
                    poles.push((re, 0.0));
                }
            }
        }
        let pl = place_observer(&a, &c, &poles)
            .unwrap_or_else(|e| panic!("trial {trial} (n={n}, p={p}): {e}"));
        let closed = &a - &pl.gain * &c;
        let err = pole_error(&poles, &eigenvalues(&closed));
        // The reported evidence agrees with the independent check (up to the rounding of
        // two different eigenvalue solvers).
        let (lo, hi) = (err.min(pl.max_pole_error), err.max(pl.max_pole_error));
        assert!(
            hi <= 1e-9 || hi <= 10.0 * lo,
            "trial {trial}: reported {:e} vs {err:e}",
            pl.max_pole_error
        );
        if p >= 2 {
            // With several sensors the eigenvector freedom keeps the closed loop well
            // conditioned, and the poles are met far more tightly than 1e-6.
            assert!(err < 1e-8, "trial {trial} (n={n}, p={p}): error {err:e}");
        }
        if err < 1e-6 {
            worst = worst.max(err);
            continue;
        }
        // A single sensor leaves no freedom (L is unique): the closed loop can be so badly
        // conditioned that even the exact L, rounded to double precision, misses the poles by
        // more than 1e-6. Such a case must then be within the first-order perturbation bound
        // of a backward-stable computation, kappa * eps * (||A|| + ||L|| ||C||) / |pole|.
        let bound = rounding_bound(&closed, a.norm() + pl.gain.norm() * c.norm(), &poles);
        assert!(
            p == 1 && err <= bound,
            "trial {trial} (n={n}, p={p}): error {err:e} (bound {bound:e}), poles {poles:?}"
        );
        ill_conditioned += 1;
        eprintln!("trial {trial} (n={n}, p=1): error {err:e} within rounding bound {bound:e}");
    }
    assert!(
        repeated_cases >= 10,
        "only {repeated_cases} repeated-pole cases drawn"
    );
    assert!(ill_conditioned <= 3, "{ill_conditioned} cases beyond 1e-6");
    eprintln!(
        "random observers: worst relative pole error {worst:e} (excluding {ill_conditioned})"
    );
}

#[test]
fn repeated_poles_up_to_rank_b() {
    // Three inputs: a pole of multiplicity 3 is fine (diagonalisable closed loop), 4 is not.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let a = randn(&mut rng, 5, 5);
    let b = randn(&mut rng, 5, 3);
    let poles = [
        (-1.0, 0.0),
        (-1.0, 0.0),
        (-1.0, 0.0),
        (-2.0, 0.0),
        (-3.0, 0.0),
    ];
    let p = place(&a, &b, &poles).expect("multiplicity 3 = rank B");
    assert!(pole_error(&poles, &eigenvalues(&(&a - &b * &p.gain))) < 1e-10);
    let too_many = [
        (-1.0, 0.0),
        (-1.0, 0.0),
        (-1.0, 0.0),
        (-1.0, 0.0),
        (-3.0, 0.0),
    ];
    assert!(matches!(
        place(&a, &b, &too_many),
        Err(PlaceError::MultiplicityExceedsRank {
            multiplicity: 4,
            rank: 3,
            matrix: "B",
            ..
        })
    ));
    // A repeated complex pair with two inputs.
    let b2 = randn(&mut rng, 5, 2);
    let poles = [
        (-1.0, 2.0),
        (-1.0, -2.0),
        (-1.0, 2.0),
        (-1.0, -2.0),
        (-0.5, 0.0),
    ];
    let p = place(&a, &b2, &poles).expect("pair multiplicity 2 = rank B");
    assert!(pole_error(&poles, &eigenvalues(&(&a - &b2 * &p.gain))) < 1e-10);
    assert!(p.eigenvector_condition < 1e6);
}

#[test]
fn single_input_jordan_chains() {
    // A single input forces a Jordan block for a repeated pole; the gain is unique, so it
    // must equal Ackermann's.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let a = randn(&mut rng, 5, 5);
    let b = randn(&mut rng, 5, 1);
    let poles = [
        (-1.0, 1.0),
        (-1.0, -1.0),
        (-1.0, 1.0),
        (-1.0, -1.0),
        (-2.0, 0.0),
    ];
    let p = place(&a, &b, &poles).expect("controllable");
    let f = ackermann(&a, &b, &poles).expect("controllable");
    assert!(rel(&p.gain, &f) < 1e-7, "{} vs {}", p.gain, f);
    let poles = [(-1.5, 0.0); 5];
    let p = place(&a, &b, &poles).expect("controllable");
    let f = ackermann(&a, &b, &poles).expect("controllable");
    assert!(rel(&p.gain, &f) < 1e-7, "{} vs {}", p.gain, f);
}

// ---------------------------------------------------------------- ADMIRE

fn admire() -> (Mat, Mat) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/admire.json"
    ))
    .expect("read tests/data/admire.json (a copy of the shared ADMIRE data)");
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let mat = |key: &str| {
        let rows: Vec<Vec<f64>> = serde_json::from_value(v[key].clone()).expect("matrix");
        Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    };
    (mat("A"), mat("B"))
}

fn admire_c() -> Mat {
    // The adversary measures the first, third and fifth states (alpha, p, r).
    let mut c = Mat::zeros(3, 5);
    for (i, state) in paper::ADMIRE_SENSED_STATES.into_iter().enumerate() {
        c[(i, state - 1)] = 1.0;
    }
    c
}

/// The paper's observer poles for Figure 4 (`paper::OBSERVER_POLES`), as (re, im) pairs.
const ADMIRE_OBSERVER_POLES: [(f64, f64); 5] = [
    (paper::OBSERVER_POLES[0], 0.0),
    (paper::OBSERVER_POLES[1], 0.0),
    (paper::OBSERVER_POLES[2], 0.0),
    (paper::OBSERVER_POLES[3], 0.0),
    (paper::OBSERVER_POLES[4], 0.0),
];

#[test]
fn admire_observer_poles() {
    let (a, b) = admire();
    let c = admire_c();
    let lq = care(&a, &b, &Mat::identity(5, 5), &(Mat::identity(7, 7) * 10.0)).expect("CARE");
    let k_star = -&lq.gain; // the paper's K* = -R^-1 B'P*
    let a_cl = &a + &b * &k_star;
    for (what, amat) in [("A + BK*", &a_cl), ("open-loop A", &a)] {
        let p = place_observer(amat, &c, &ADMIRE_OBSERVER_POLES).expect("observable");
        let err = pole_error(&ADMIRE_OBSERVER_POLES, &eigenvalues(&(amat - &p.gain * &c)));
        assert!(err < 1e-6, "{what}: error {err:e}");
        assert!(p.max_pole_error < 1e-6, "{what}: {}", p.max_pole_error);
        assert_eq!(p.gain.shape(), (5, 3));
        eprintln!(
            "ADMIRE observer for {what}: error {err:e}, cond(X) {:.3}, {} sweeps",
            p.eigenvector_condition, p.iterations
        );
    }
}

// ---------------------------------------------------------------- placement errors

#[test]
fn placement_errors_are_typed() {
    let (a, b) = double_integrator();
    assert!(matches!(
        place(&a, &b, &[(-1.0, 0.0)]),
        Err(PlaceError::PoleCount {
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        place(&a, &b, &[(-1.0, 1.0), (-1.0, 0.0)]),
        Err(PlaceError::UnpairedComplexPole { .. })
    ));
    assert!(matches!(
        place(&a, &b, &[(-1.0, 1.0), (-1.0, -2.0)]),
        Err(PlaceError::UnpairedComplexPole { .. })
    ));
    assert!(matches!(
        place(&a, &b, &[(f64::NAN, 0.0), (-1.0, 0.0)]),
        Err(PlaceError::Input(LinalgError::NonFinite { .. }))
    ));
    let mut an = a.clone();
    an[(0, 0)] = f64::INFINITY;
    assert!(matches!(
        place(&an, &b, &[(-1.0, 0.0), (-2.0, 0.0)]),
        Err(PlaceError::Input(LinalgError::NonFinite { what: "A" }))
    ));
    assert!(matches!(
        place(&a, &Mat::zeros(3, 1), &[(-1.0, 0.0), (-2.0, 0.0)]),
        Err(PlaceError::Input(LinalgError::Dimension { .. }))
    ));
    // Input on the first state of a chain x1' = x2: x2 is uncontrollable.
    let b1 = m(&[&[1.0], &[0.0]]);
    match place(&a, &b1, &[(-1.0, 0.0), (-2.0, 0.0)]) {
        Err(PlaceError::Uncontrollable { modes }) => {
            assert_eq!(modes.len(), 1);
            assert!(modes[0].0.abs() < 1e-12);
        }
        other => panic!("expected Uncontrollable, got {other:?}"),
    }
    // Measuring the velocity only: the position is unobservable.
    let c2 = m(&[&[0.0, 1.0]]);
    assert!(matches!(
        place_observer(&a, &c2, &[(-1.0, 0.0), (-2.0, 0.0)]),
        Err(PlaceError::Unobservable { .. })
    ));
    // Repeated beyond rank C for an observer with two sensors.
    let a3 = m(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[-1.0, -2.0, -3.0]]);
    let c3 = m(&[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0]]);
    assert!(matches!(
        place_observer(&a3, &c3, &[(-1.0, 0.0); 3]),
        Err(PlaceError::MultiplicityExceedsRank {
            matrix: "C",
            rank: 2,
            ..
        })
    ));
    assert!(matches!(
        ackermann(
            &a,
            &m(&[&[1.0, 0.0], &[0.0, 1.0]]),
            &[(-1.0, 0.0), (-2.0, 0.0)]
        ),
        Err(PlaceError::Input(LinalgError::Dimension { .. }))
    ));
}

// ---------------------------------------------------------------- noise

#[test]
fn sinusoid_noise_law_and_determinism() {
    let fmax = 1.0 / (2.0 * PI);
    let noise = SinusoidNoise::new(3, 5, fmax, 0.01, 42).expect("valid");
    assert_eq!(noise.sensors(), 3);
    for (f, ph) in noise.frequencies().iter().zip(noise.phases()) {
        assert_eq!(f.len(), 5);
        assert!(f.iter().all(|&x| x > 0.0 && x <= fmax));
        assert!(ph.iter().all(|&x| (0.0..2.0 * PI).contains(&x)));
    }
    // eval follows the documented formula.
    for &t in &[0.0, 0.37, 12.5] {
        let v = noise.eval(t);
        for i in 0..3 {
            let expect: f64 = (0..5)
                .map(|k| {
                    0.01 * (2.0 * PI * noise.frequencies()[i][k] * t + noise.phases()[i][k]).sin()
                })
                .sum();
            assert!((v[i] - expect).abs() < 1e-15);
            assert!(v[i].abs() <= 0.05 + 1e-15);
        }
    }
    // Same seed, same noise; another seed, another noise.
    assert_eq!(
        noise,
        SinusoidNoise::new(3, 5, fmax, 0.01, 42).expect("valid")
    );
    assert_ne!(
        noise,
        SinusoidNoise::new(3, 5, fmax, 0.01, 43).expect("valid")
    );
    let from_settings =
        SinusoidNoise::from_settings(3, &NoiseSettings::default(), 42).expect("valid");
    assert_eq!(noise, from_settings);
    // Over many draws the frequencies fill (0, fmax] uniformly (mean fmax / 2).
    let many = SinusoidNoise::new(200, 50, 1.0, 1.0, 7).expect("valid");
    let all: Vec<f64> = many.frequencies().iter().flatten().copied().collect();
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    assert!((mean - 0.5).abs() < 0.02, "mean frequency {mean}");
    assert!(matches!(
        SinusoidNoise::new(1, 5, 0.0, 0.01, 0),
        Err(NoiseError::InvalidSetting { .. })
    ));
}

// ---------------------------------------------------------------- simulation

struct Fixture {
    a: Mat,
    b: Mat,
    k: Mat,
    c: Mat,
    q: Mat,
    r: Mat,
}

impl Fixture {
    fn scenario(&self) -> Scenario<'_> {
        Scenario {
            a: &self.a,
            b: &self.b,
            k: &self.k,
            c: &self.c,
            q: &self.q,
            r: &self.r,
        }
    }
}

fn random_fixture(seed: u64) -> Fixture {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = randn(&mut rng, 4, 4);
    let b = randn(&mut rng, 4, 2);
    let c = randn(&mut rng, 2, 4);
    let q = Mat::identity(4, 4);
    let r = Mat::identity(2, 2) * 2.0;
    let k = -care(&a, &b, &q, &r).expect("CARE").gain;
    Fixture { a, b, k, c, q, r }
}

#[test]
fn noiseless_simulation_matches_matrix_exponentials() {
    let fx = random_fixture(3);
    let s = fx.scenario();
    let m_cl = s.closed_loop();
    let l = place_observer(
        &m_cl,
        &fx.c,
        &[(-3.0, 0.0), (-2.0, 1.0), (-2.0, -1.0), (-4.0, 0.0)],
    )
    .expect("observable")
    .gain;
    let x0 = Vector::from_vec(vec![1.0, -0.5, 0.25, 2.0]);
    let settings = SimulationSettings {
        t_end: 10.0,
        dt: 0.01,
        ..Default::default()
    };
    let zero = |_t: f64| Vector::zeros(2);
    let traj = simulate_with_noise(&s, &l, &x0, &settings, &zero).expect("simulates");
    assert_eq!(traj.t.len(), 1001);
    assert!((traj.step - 0.01).abs() < 1e-15);
    let m_obs = &m_cl - &l * &fx.c;
    let qbar = &fx.q + fx.k.transpose() * &fx.r * &fx.k;
    let p = lyap_adjoint(&m_cl, &qbar).expect("Hurwitz").x;
    let j_inf = (x0.transpose() * &p * &x0)[(0, 0)];
    let x0n = x0.norm();
    for (k, &t) in traj.t.iter().enumerate() {
        let phi = (&m_cl * t).exp();
        let x_exact = &phi * &x0;
        let x = Vector::from_vec(traj.x[k].clone());
        assert!((&x - &x_exact).norm() <= 1e-8 * x0n, "x at t = {t}");
        // x_hat(0) = 0 and no noise: e(t) = e^{(A+BK-LC) t} x0.
        let e_exact = (&m_obs * t).exp() * &x0;
        let e = Vector::from_vec(traj.error[k].clone());
        assert!((&e - &e_exact).norm() <= 1e-8 * x0n, "e at t = {t}");
        // Running cost: x0'(P - e^{M't} P e^{Mt}) x0.
        let j_exact = j_inf - (x_exact.transpose() * &p * &x_exact)[(0, 0)];
        assert!(
            (traj.cost[k] - j_exact).abs() <= 1e-8 * j_inf,
            "cost at t = {t}"
        );
    }
    // The cost converges to x0' P x0; for the optimal K, P is the CARE solution.
    let long = SimulationSettings {
        t_end: 60.0,
        dt: 0.05,
        ..Default::default()
    };
    let traj = simulate_with_noise(&s, &l, &x0, &long, &zero).expect("simulates");
    let summary = traj.summary();
    assert!((summary.final_cost - j_inf).abs() <= 1e-9 * j_inf);
    let p_care = care(&fx.a, &fx.b, &fx.q, &fx.r).expect("CARE").x;
    let j_care = (x0.transpose() * &p_care * &x0)[(0, 0)];
    assert!((summary.final_cost - j_care).abs() <= 1e-8 * j_care);
}

/// Forced response of `e' = -s e - l A sin(w t + phi)`, `e(0) = e0` (variation of constants).
fn scalar_forced(s: f64, l: f64, amp: f64, w: f64, phi: f64, e0: f64, t: f64) -> f64 {
    let d = s * s + w * w;
    let alpha = -l * amp * s / d;
    let beta = l * amp * w / d;
    let ep = |t: f64| alpha * (w * t + phi).sin() + beta * (w * t + phi).cos();
    ep(t) + (e0 - ep(0.0)) * (-s * t).exp()
}

#[test]
fn sinusoidal_noise_matches_closed_form() {
    // Diagonal plant A + BK = diag(-1.5, -3), sensors C = I, observer L = diag(2, 1):
    // e_1' = -3.5 e_1 - 2 n_1(t), e_2' = -4 e_2 (no noise on sensor 2).
    let fx = Fixture {
        a: m(&[&[-1.0, 0.0], &[0.0, -2.0]]),
        b: Mat::identity(2, 2),
        k: m(&[&[-0.5, 0.0], &[0.0, -1.0]]),
        c: Mat::identity(2, 2),
        q: Mat::identity(2, 2),
        r: Mat::identity(2, 2),
    };
    let l = m(&[&[2.0, 0.0], &[0.0, 1.0]]);
    let (amp, w, phi) = (0.01, 1.0, 0.7); // the paper's amplitude and largest frequency
    let noise = move |t: f64| Vector::from_vec(vec![amp * (w * t + phi).sin(), 0.0]);
    let x0 = Vector::from_vec(vec![0.8, -0.3]);
    let run = |dt: f64| {
        let settings = SimulationSettings {
            t_end: 10.0,
            dt,
            ..Default::default()
        };
        let traj =
            simulate_with_noise(&fx.scenario(), &l, &x0, &settings, &noise).expect("simulates");
        let mut worst: f64 = 0.0;
        for (k, &t) in traj.t.iter().enumerate() {
            let e1 = scalar_forced(3.5, 2.0, amp, w, phi, 0.8, t);
            let e2 = -0.3 * (-4.0 * t).exp();
            let x1 = 0.8 * (-1.5 * t).exp();
            assert!((traj.x[k][0] - x1).abs() < 1e-12);
            assert!((traj.error[k][1] - e2).abs() < 1e-12);
            assert!((traj.x_hat[k][0] - (x1 - e1)).abs() < 1e-8 + (traj.error[k][0] - e1).abs());
            worst = worst.max((traj.error[k][0] - e1).abs());
        }
        worst
    };
    // dt = 1e-3: the linear interpolation of the noise is accurate to (w h)^2 / 8 ~ 1e-7 of
    // its amplitude, far below 1e-8 absolute in the response.
    let fine = run(1e-3);
    assert!(fine < 1e-8, "error {fine:e}");
    // The only error is the interpolation, which is second order in h.
    let (e1, e2) = (run(0.04), run(0.02));
    let ratio = e1 / e2;
    assert!(
        (3.5..4.5).contains(&ratio),
        "ratio {ratio} ({e1:e} / {e2:e})"
    );
}

#[test]
fn seeded_simulation_is_reproducible() {
    let fx = random_fixture(9);
    let s = fx.scenario();
    let l = place_observer(
        &s.closed_loop(),
        &fx.c,
        &[(-1.0, 0.0), (-2.0, 0.0), (-3.0, 0.0), (-4.0, 0.0)],
    )
    .expect("observable")
    .gain;
    let x0 = draw_initial_state(&Mat::identity(4, 4), 1).expect("PD");
    let settings = SimulationSettings {
        t_end: 5.0,
        seed: 77,
        ..Default::default()
    };
    let a = simulate(&s, &l, &x0, &settings).expect("simulates");
    let b = simulate(&s, &l, &x0, &settings).expect("simulates");
    assert_eq!(a, b);
    let noise = SinusoidNoise::from_settings(2, &settings.noise, 77).expect("valid");
    let c = simulate_with_noise(&s, &l, &x0, &settings, &|t| noise.eval(t)).expect("simulates");
    assert_eq!(a, c);
    assert!((a.noise[100][0] - noise.eval(a.t[100])[0]).abs() < 1e-15);
    let other = simulate(
        &s,
        &l,
        &x0,
        &SimulationSettings {
            seed: 78,
            ..settings.clone()
        },
    )
    .expect("simulates");
    assert_ne!(a.error, other.error);
    // The true state does not depend on the adversary's noise.
    assert_eq!(a.x, other.x);
}

#[test]
fn initial_state_draws_have_covariance_v() {
    let v = m(&[&[4.0, 1.0], &[1.0, 2.0]]);
    let x = draw_initial_state(&v, 5).expect("PD");
    assert_eq!(x, draw_initial_state(&v, 5).expect("PD"));
    let n = 20_000;
    let mut cov = Mat::zeros(2, 2);
    for seed in 0..n {
        let x = draw_initial_state(&v, seed).expect("PD");
        cov += &x * x.transpose();
    }
    cov /= n as f64;
    assert!(rel(&cov, &v) < 0.05, "sample covariance {cov}");
    assert!(matches!(
        draw_initial_state(&m(&[&[1.0, 2.0], &[2.0, 1.0]]), 0),
        Err(SimulationError::NotPositiveDefinite)
    ));
    assert!(matches!(
        draw_initial_state(&m(&[&[1.0, 0.5], &[0.0, 1.0]]), 0),
        Err(SimulationError::NotPositiveDefinite)
    ));
}

#[test]
fn simulation_errors_are_typed() {
    let fx = random_fixture(3);
    let s = fx.scenario();
    let l = place_observer(
        &s.closed_loop(),
        &fx.c,
        &[(-1.0, 0.0), (-2.0, 0.0), (-3.0, 0.0), (-4.0, 0.0)],
    )
    .expect("observable")
    .gain;
    let x0 = Vector::from_element(4, 1.0);
    let ok = SimulationSettings::default();
    let with = |t_end: f64, dt: f64| SimulationSettings {
        t_end,
        dt,
        ..Default::default()
    };
    for bad in [with(0.0, 0.01), with(-1.0, 0.01), with(f64::NAN, 0.01)] {
        assert!(matches!(
            simulate(&s, &l, &x0, &bad),
            Err(SimulationError::InvalidSetting { what: "t_end", .. })
        ));
    }
    for bad in [with(1.0, 0.0), with(1.0, -0.1), with(1.0, f64::INFINITY)] {
        assert!(matches!(
            simulate(&s, &l, &x0, &bad),
            Err(SimulationError::InvalidSetting { what: "dt", .. })
        ));
    }
    assert!(matches!(
        simulate(&s, &l, &x0, &with(1e6, 1e-3)),
        Err(SimulationError::TooManySteps { .. })
    ));
    // Open loop (K = 0) of a random A: not Hurwitz here.
    let zero_k = Mat::zeros(2, 4);
    assert!(
        advobs::linalg::max_real_eigenvalue(&fx.a) > 0.0,
        "fixture A should be unstable"
    );
    let s0 = Scenario { k: &zero_k, ..s };
    assert!(matches!(
        simulate(&s0, &l, &x0, &ok),
        Err(SimulationError::NotHurwitz { what: "A + BK", .. })
    ));
    // An observer with poles placed in the right half plane.
    let bad_l = place_observer(
        &s.closed_loop(),
        &fx.c,
        &[(1.0, 0.0), (-2.0, 0.0), (-3.0, 0.0), (-4.0, 0.0)],
    )
    .expect("observable")
    .gain;
    assert!(matches!(
        simulate(&s, &bad_l, &x0, &ok),
        Err(SimulationError::NotHurwitz {
            what: "A + BK - LC",
            ..
        })
    ));
    let mut x_nan = x0.clone();
    x_nan[2] = f64::NAN;
    assert!(matches!(
        simulate(&s, &l, &x_nan, &ok),
        Err(SimulationError::Input(LinalgError::NonFinite {
            what: "x0"
        }))
    ));
    assert!(matches!(
        simulate(&s, &Mat::zeros(4, 3), &x0, &ok),
        Err(SimulationError::Input(LinalgError::Dimension {
            what: "L",
            ..
        }))
    ));
    assert!(matches!(
        simulate(&s, &l, &Vector::zeros(3), &ok),
        Err(SimulationError::Input(LinalgError::Dimension {
            what: "x0",
            ..
        }))
    ));
    assert!(matches!(
        simulate_adversary(&s, &[(-1.0, 0.0)], &x0, &ok),
        Err(SimulationError::Place(PlaceError::PoleCount { .. }))
    ));
}

#[test]
fn admire_adversary_run() {
    // Figure 4(a) set-up: nominal K*, observer poles -15, -5, -2, -2, -1, paper noise.
    let (a, b) = admire();
    let c = admire_c();
    let q = Mat::identity(5, 5);
    let r = Mat::identity(7, 7) * 10.0;
    let lq = care(&a, &b, &q, &r).expect("CARE");
    let k = -&lq.gain;
    let s = Scenario {
        a: &a,
        b: &b,
        k: &k,
        c: &c,
        q: &q,
        r: &r,
    };
    let x0 = draw_initial_state(&Mat::identity(5, 5), 0).expect("PD");
    let run = simulate_adversary(
        &s,
        &ADMIRE_OBSERVER_POLES,
        &x0,
        &SimulationSettings::default(),
    )
    .expect("simulates");
    assert!(run.observer.max_pole_error < 1e-6);
    assert_eq!(run.trajectory.t.len(), 2001);
    assert!((run.trajectory.t[2000] - 20.0).abs() < 1e-12);
    // The LQ cost: x0'P*x0 minus what remains at t = 20.
    let x_end = Vector::from_vec(run.trajectory.x[2000].clone());
    let expect =
        (x0.transpose() * &lq.x * &x0)[(0, 0)] - (x_end.transpose() * &lq.x * &x_end)[(0, 0)];
    assert!((run.summary.final_cost - expect).abs() <= 1e-8 * expect);
    eprintln!("ADMIRE nominal run: {:?}", run.summary);
    for (rms, peak) in run
        .summary
        .rms_error_second_half_per_state
        .iter()
        .zip(&run.summary.peak_error_per_state)
    {
        assert!(rms.is_finite() && *rms <= *peak);
    }
    // The RMS of the estimation error over t in [10, 20], predicted independently: the error
    // obeys e' = F e - L n(t), F = A + BK - LC, e(0) = x0, and for the sinusoidal noise
    // n_j(t) = a sum_k sin(w_jk t + phi_jk) its exact solution is the steady-state response
    // e_ss(t) = sum_jk Im[(i w_jk I - F)^-1 (-a L_j) e^(i (w_jk t + phi_jk))] plus the transient
    // exp(F t) (x0 - e_ss(0)) (matrix exponential, nalgebra). The simulator is exact for
    // piecewise-linear noise; linear interpolation of a sinusoid with w <= 1 at h = 0.01 is off by
    // at most w^2 h^2 / 8 = 1.25e-5 of its amplitude, so the simulated RMS must match the
    // prediction to well within 1e-4 relative (the old bound, 0.5 ||L||_F, was ~600x too loose
    // to fail).
    let predicted =
        predicted_rms_second_half(&s, &run.observer.gain, &x0, &SimulationSettings::default());
    for (i, (got, want)) in run
        .summary
        .rms_error_second_half_per_state
        .iter()
        .zip(&predicted)
        .enumerate()
    {
        assert!(
            (got - want).abs() <= 1e-4 * want,
            "state {}: simulated RMS {got} vs predicted {want}",
            i + 1
        );
    }
}

/// The RMS per state of the estimation error over the samples `t_k = k h >= t_end / 2`, from the
/// exact solution of `e' = (A + BK - LC) e - L n(t)`, `e(0) = x0`, for the seeded sinusoidal
/// noise of `settings` (see `admire_adversary_run`).
fn predicted_rms_second_half(
    s: &Scenario,
    l: &Mat,
    x0: &Vector,
    settings: &SimulationSettings,
) -> Vec<f64> {
    use nalgebra::{Complex, DMatrix, DVector};
    let n = s.a.nrows();
    let f = s.closed_loop() - l * s.c;
    let noise = SinusoidNoise::from_settings(s.c.nrows(), &settings.noise, settings.seed).unwrap();
    let fc = f.map(|v| Complex::new(v, 0.0));
    // One complex amplitude z per sinusoid: e_ss(t) = sum Im[z e^(i w t)].
    let mut terms: Vec<(f64, DVector<Complex<f64>>)> = Vec::new();
    for (j, (freqs, phases)) in noise.frequencies().iter().zip(noise.phases()).enumerate() {
        for (&fr, &ph) in freqs.iter().zip(phases) {
            let w = 2.0 * PI * fr;
            let lhs = DMatrix::<Complex<f64>>::identity(n, n) * Complex::new(0.0, w) - &fc;
            let rhs = l
                .column(j)
                .map(|v| Complex::new(-noise.magnitude() * v, 0.0))
                * Complex::new(ph.cos(), ph.sin());
            terms.push((
                w,
                lhs.lu().solve(&rhs).expect("i w is not an eigenvalue of F"),
            ));
        }
    }
    let steady = |t: f64| -> Vector {
        let mut e = Vector::zeros(n);
        for (w, z) in &terms {
            let rot = Complex::new((w * t).cos(), (w * t).sin());
            e += z.map(|c| (c * rot).im);
        }
        e
    };
    let v0 = x0 - steady(0.0);
    // The simulator's grid: N = ceil(t_end / dt) steps of h = t_end / N (here 2000 of 0.01).
    let steps = (settings.t_end / settings.dt * (1.0 - 1e-12)).ceil() as usize;
    let h = settings.t_end / steps as f64;
    let mut sq = vec![0.0; n];
    let mut count = 0usize;
    for k in steps / 2..=steps {
        let t = k as f64 * h;
        let e = steady(t) + (&f * t).exp() * &v0;
        for i in 0..n {
            sq[i] += e[i] * e[i];
        }
        count += 1;
    }
    sq.iter().map(|v| (v / count as f64).sqrt()).collect()
}
