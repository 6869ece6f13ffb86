//! Benchmarks of the linear-algebra core: `lyap` (random stable `A = randn/sqrt(n) - 1.5 I`,
//! `Q = I`), `care` (`A = randn/sqrt(n)`, about half its eigenvalues unstable, `m = n/2`,
//! `Q = R = I`), one more right-hand side on a factorised [`LyapunovSolver`], and `care_warm`
//! from the solution of a problem with `Q` 5% smaller.
//!
//! `cargo bench --bench linalg` runs n = 5, 50, 200, 500 in a few minutes on 2 cores; set
//! `ADVOBS_BENCH_LARGE=1` to add n = 1000 (the size of the dual method's problems).
//!
//! `ADVOBS_PEER_DIR=DIR cargo bench --bench linalg -- peer` times `lyap` and `care` on matrices
//! written by `benches/peer/peer.py` (files `DIR/n<N>_{A,B,Alyap}.txt`, whitespace-separated
//! rows; `Q = R = I`) instead of the generated ones, so that scipy and advobs solve the same
//! equations (the script reads criterion's estimates back).

use advobs::Mat;
use advobs::linalg::{LyapunovSolver, care, care_warm, lyap};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::time::Duration;

fn randn(rng: &mut ChaCha8Rng, n: usize, m: usize) -> Mat {
    Mat::from_fn(n, m, |_, _| rng.sample(StandardNormal))
}

fn sizes() -> Vec<usize> {
    let mut s = vec![5, 50, 200, 500];
    if std::env::var_os("ADVOBS_BENCH_LARGE").is_some() {
        s.push(1000);
    }
    s
}

/// Small samples for the big sizes so that the whole bench stays within minutes.
fn configure(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    n: usize,
) {
    if n >= 200 {
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(500));
        group.measurement_time(Duration::from_secs(if n >= 1000 { 60 } else { 8 }));
    } else {
        group.sample_size(30);
        group.warm_up_time(Duration::from_millis(500));
        group.measurement_time(Duration::from_secs(2));
    }
}

fn stable(n: usize, seed: u64) -> Mat {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    randn(&mut rng, n, n) / (n as f64).sqrt() - Mat::identity(n, n) * 1.5
}

fn care_problem(n: usize, seed: u64) -> (Mat, Mat, Mat, Mat) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let m = (n / 2).max(1);
    let a = randn(&mut rng, n, n) / (n as f64).sqrt();
    let b = randn(&mut rng, n, m);
    (a, b, Mat::identity(n, n), Mat::identity(m, m))
}

fn bench_lyap(c: &mut Criterion) {
    let mut group = c.benchmark_group("lyap");
    for n in sizes() {
        configure(&mut group, n);
        let a = stable(n, 1);
        let q = Mat::identity(n, n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| lyap(black_box(&a), black_box(&q)).unwrap())
        });
    }
    group.finish();
}

fn bench_lyap_resolve(c: &mut Criterion) {
    let mut group = c.benchmark_group("lyap_solver_resolve");
    for n in sizes() {
        configure(&mut group, n);
        let a = stable(n, 2);
        let q = Mat::identity(n, n);
        let solver = LyapunovSolver::new(&a).unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| solver.solve(black_box(&q)).unwrap())
        });
    }
    group.finish();
}

fn bench_care(c: &mut Criterion) {
    let mut group = c.benchmark_group("care");
    for n in sizes() {
        configure(&mut group, n);
        let (a, b, q, r) = care_problem(n, 3);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| care(black_box(&a), &b, &q, &r).unwrap())
        });
    }
    group.finish();
}

fn bench_care_warm(c: &mut Criterion) {
    let mut group = c.benchmark_group("care_warm");
    for n in sizes() {
        configure(&mut group, n);
        let (a, b, q, r) = care_problem(n, 4);
        let x0 = care(&a, &b, &(&q * 0.95), &r).unwrap().x;
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| care_warm(black_box(&a), &b, &q, &r, &x0).unwrap())
        });
    }
    group.finish();
}

/// A whitespace-separated matrix file (one row per line), as written by `benches/peer/peer.py`.
fn read_matrix(path: &std::path::Path) -> Mat {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("peer bench: cannot read {}: {e}", path.display()));
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .map(|v| {
                    v.parse()
                        .unwrap_or_else(|e| panic!("peer bench: {}: {v}: {e}", path.display()))
                })
                .collect()
        })
        .collect();
    advobs::linalg::dense::from_rows(&rows)
        .unwrap_or_else(|| panic!("peer bench: {} is ragged", path.display()))
}

/// The side-by-side comparison with scipy (`benches/peer/peer.py` sets `ADVOBS_PEER_DIR`).
fn bench_peer(c: &mut Criterion) {
    let Some(dir) = std::env::var_os("ADVOBS_PEER_DIR") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    let sizes: Vec<usize> = std::env::var("ADVOBS_PEER_SIZES")
        .unwrap_or_else(|_| "200,500,1000".into())
        .split(',')
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    let mut group = c.benchmark_group("peer");
    group.sampling_mode(criterion::SamplingMode::Flat);
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));
    group.measurement_time(Duration::from_secs(1));
    for n in sizes {
        let a = read_matrix(&dir.join(format!("n{n}_A.txt")));
        let b = read_matrix(&dir.join(format!("n{n}_B.txt")));
        let al = read_matrix(&dir.join(format!("n{n}_Alyap.txt")));
        let q = Mat::identity(n, n);
        let r = Mat::identity(b.ncols(), b.ncols());
        group.bench_with_input(BenchmarkId::new("lyap", n), &n, |bch, _| {
            bch.iter(|| lyap(black_box(&al), black_box(&q)).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("care", n), &n, |bch, _| {
            bch.iter(|| care(black_box(&a), &b, &q, &r).unwrap())
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_lyap,
    bench_lyap_resolve,
    bench_care,
    bench_care_warm,
    bench_peer
);
criterion_main!(benches);
