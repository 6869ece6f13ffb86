//! Discrete-time core beside its continuous twin, at the same n: `stein` (`M X M' - X + Q = 0`,
//! `M = 0.9 randn/sqrt(n)`, spectral radius ~0.9) next to `lyap` (`A = randn/sqrt(n) - 1.5 I`),
//! and `dare` next to `care` on the same data (`A = randn/sqrt(n)`, about a third of its
//! eigenvalues outside the unit disc and half in the right half-plane, `B` n x n/2,
//! `Q = R = I`).
//!
//! `cargo bench --bench discrete` runs n = 5, 50, 200, 500 (short sample counts: a few minutes
//! on 2 cores); filter with e.g. `-- 'dare/200'`.
//!
//! `problem1_discrete_vs_continuous`: Problem 1 through `design::solve` on the data of
//! `benches/problem1.rs` (`A = randn/sqrt(n)`, `m = p = n/2`, `C` the first `n/2` states,
//! `Q = R = V = I`, `lambda = 0.1 J*`), as a continuous plant and as a discrete one
//! (`dt = 1`), by the dual search at n = 40 and 200 and the SDP at n = 40. Measured once (2
//! shared cores, load ~7, `nice`): dual n = 40 continuous 17.4 ms, discrete 47.2 ms; n = 200
//! continuous 1.23 s, discrete 2.40 s (the DARE steps are cold doubling solves; the continuous
//! search warm-starts its CAREs).

use advobs::Mat;
use advobs::design::{self, DesignSpec, Method, Objective};
use advobs::linalg::{care, dare, lyap, stein};
use advobs::model::{Problem, TimeDomain};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 4] = [5, 50, 200, 500];

fn randn(rng: &mut ChaCha8Rng, n: usize, m: usize) -> Mat {
    Mat::from_fn(n, m, |_, _| rng.sample(StandardNormal))
}

fn configure(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    n: usize,
) {
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(if n >= 200 { 200 } else { 300 }));
    group.measurement_time(Duration::from_secs(match n {
        0..=50 => 1,
        51..=200 => 4,
        _ => 15,
    }));
}

fn bench_lyapunov_pair(c: &mut Criterion) {
    let mut group = c.benchmark_group("stein_vs_lyap");
    for n in SIZES {
        configure(&mut group, n);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let g = randn(&mut rng, n, n) / (n as f64).sqrt();
        let m = &g * 0.9;
        let a = &g - Mat::identity(n, n) * 1.5;
        let q = Mat::identity(n, n);
        group.bench_with_input(BenchmarkId::new("stein", n), &n, |bch, _| {
            bch.iter(|| stein(black_box(&m), black_box(&q)).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("lyap", n), &n, |bch, _| {
            bch.iter(|| lyap(black_box(&a), black_box(&q)).unwrap())
        });
    }
    group.finish();
}

fn bench_riccati_pair(c: &mut Criterion) {
    let mut group = c.benchmark_group("dare_vs_care");
    for n in SIZES {
        configure(&mut group, n);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let m = (n / 2).max(1);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt();
        let b = randn(&mut rng, n, m);
        let (q, r) = (Mat::identity(n, n), Mat::identity(m, m));
        group.bench_with_input(BenchmarkId::new("dare", n), &n, |bch, _| {
            bch.iter(|| dare(black_box(&a), black_box(&b), &q, &r).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("care", n), &n, |bch, _| {
            bch.iter(|| care(black_box(&a), black_box(&b), &q, &r).unwrap())
        });
    }
    group.finish();
}

fn bench_problem1(c: &mut Criterion) {
    let mut group = c.benchmark_group("problem1_discrete_vs_continuous");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));
    group.measurement_time(Duration::from_secs(3));
    group.sampling_mode(criterion::SamplingMode::Flat);
    for n in [40usize, 200] {
        let mut rng = ChaCha8Rng::seed_from_u64(42 + n as u64);
        let m = (n / 2).max(1);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt();
        let b = randn(&mut rng, n, m);
        let cm = Mat::from_fn(m, n, |i, j| if i == j { 1.0 } else { 0.0 });
        let eye = |k| Mat::identity(k, k);
        let cont = Problem::new(None, a, b, cm, eye(n), eye(m), eye(n), Default::default())
            .expect("problem");
        let disc = cont
            .with_time_domain(TimeDomain::Discrete { dt: 1.0 }, None)
            .expect("discrete problem");
        for (label, p) in [("continuous", &cont), ("discrete", &disc)] {
            let methods: &[Method] = if n <= 40 {
                &[Method::Dual, Method::Sdp]
            } else {
                &[Method::Dual]
            };
            for &method in methods {
                let spec = DesignSpec {
                    objective: Objective::Trace,
                    method: Some(method),
                    lambda: Some(0.1),
                    relative: true,
                    ..DesignSpec::default()
                };
                let id = BenchmarkId::new(format!("{label}_{}", method.name()), n);
                group.bench_with_input(id, &n, |bch, _| {
                    bch.iter(|| design::solve(black_box(p), &spec).expect("design"))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_lyapunov_pair,
    bench_riccati_pair,
    bench_problem1
);
criterion_main!(benches);
