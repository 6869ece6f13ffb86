//! Discrete-time core beside its continuous twin, at the same n: `stein` (`M X M' - X + Q = 0`,
//! `M = 0.9 randn/sqrt(n)`, spectral radius ~0.9) next to `lyap` (`A = randn/sqrt(n) - 1.5 I`),
//! and `dare` next to `care` on the same data (`A = randn/sqrt(n)`, about a third of its
//! eigenvalues outside the unit disc and half in the right half-plane, `B` n x n/2,
//! `Q = R = I`).
//!
//! `cargo bench --bench discrete` runs n = 5, 50, 200, 500 (short sample counts: a few minutes
//! on 2 cores); filter with e.g. `-- 'dare/200'`.

use advobs::Mat;
use advobs::linalg::{care, dare, lyap, stein};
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

criterion_group!(benches, bench_lyapunov_pair, bench_riccati_pair);
criterion_main!(benches);
