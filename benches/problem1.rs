//! Problem 1: the dual search (one CARE per step) against the paper's SDP (Algorithm 1).
//!
//! Random stabilizable systems `A = randn/sqrt(n)`, `m = n/2`, `C` = the first `n/2` states,
//! `Q = R = V = I`, `lambda = 0.1 J*`. The dual method runs at n = 5, 50, 200, 500, 1000 and the
//! SDP at n = 5, 10, 20, 40. Set `ADVOBS_BENCH_MAX_N` to skip the larger sizes and
//! `ADVOBS_BENCH_MIN_N` to skip the smaller ones.

use advobs::Mat;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::trace_sdp::{self, SdpDesignSettings};
use advobs::lqr::lqr_for;
use advobs::model::Problem;
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Duration;

fn random_problem(n: usize, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (m, p) = ((n / 2).max(1), (n / 2).max(1));
    let s = 1.0 / (n as f64).sqrt();
    let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
    let a = Mat::from_fn(n, n, |_, _| s * g());
    let b = Mat::from_fn(n, m, |_, _| g());
    let c = Mat::from_fn(p, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let eye = |k| Mat::identity(k, k);
    Problem::new(None, a, b, c, eye(n), eye(m), eye(n), Default::default()).expect("problem")
}

fn max_n() -> usize {
    std::env::var("ADVOBS_BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX)
}

fn min_n() -> usize {
    std::env::var("ADVOBS_BENCH_MIN_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn problem1(c: &mut Criterion) {
    let mut group = c.benchmark_group("problem1");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));
    group.measurement_time(Duration::from_secs(3));
    // One solve per sample (10 solves in all) even where one solve takes a minute: linear sampling
    // would run 55.
    group.sampling_mode(SamplingMode::Flat);
    for n in [5usize, 10, 20, 40, 50, 200, 500, 1000] {
        if n > max_n() || n < min_n() {
            continue;
        }
        let p = random_problem(n, 42 + n as u64);
        let nom = lqr_for(&p).expect("lqr");
        let lambda = 0.1 * nom.cost;
        if [5, 50, 200, 500, 1000, 40].contains(&n) {
            group.bench_with_input(BenchmarkId::new("dual", n), &n, |bch, _| {
                bch.iter(|| {
                    trace_dual::solve(&p, &nom, lambda, &DualSettings::default()).expect("dual")
                })
            });
        }
        if n <= 40 {
            group.bench_with_input(BenchmarkId::new("sdp", n), &n, |bch, _| {
                bch.iter(|| {
                    trace_sdp::solve(&p, &nom, lambda, &SdpDesignSettings::default()).expect("sdp")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, problem1);
criterion_main!(benches);
