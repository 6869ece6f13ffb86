//! Benchmarks of Algorithm 2 (the sequential SDP for Problem 2, eq. (17)) on random systems:
//! `A = randn/sqrt(n)`, `B = randn` (`m = n/2`), the adversary sees the first `n/2` states,
//! `Q = R = V = I`, `lambda = 0.1 J*`, `eps = 1e-4` (the files `examples/random/rand_n{5,10,20}.toml`
//! when present, otherwise the same recipe with a fixed seed).
//!
//! - `ccp_iteration/{paper,whitened}/n`: one subproblem (17) from `K*` (build + Clarabel +
//!   Lyapunov re-evaluation), i.e. the time per CCP iteration, for two splits;
//! - `ccp_total/n`: a whole run with the whitened split (`delta = 1e-3`, relative rule `1e-3`,
//!   at most 100 iterations); each size's iterations, status and seconds are printed once, and
//!   runs longer than 20 s are only timed once.
//!
//! `cargo bench --bench ccp` takes a few minutes on 2 cores; `ADVOBS_BENCH_SIZES=5,10` picks sizes.

use advobs::Mat;
use advobs::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use advobs::lqr::{Lqr, lqr_for};
use advobs::model::{DesignDefaults, Problem};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

fn randn(rng: &mut ChaCha8Rng, n: usize, m: usize) -> Mat {
    Mat::from_fn(n, m, |_, _| rng.sample(StandardNormal))
}

fn sizes() -> Vec<usize> {
    std::env::var("ADVOBS_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![5, 10, 20])
}

/// The random problem of size `n`, from `examples/random/rand_n{n}.toml` when present.
fn problem(n: usize) -> (Problem, Lqr) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/random")
        .join(format!("rand_n{n}.toml"));
    let p = if file.exists() {
        Problem::load(&file).expect("random example loads")
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(20 + n as u64);
        let m = (n / 2).max(1);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt();
        let b = randn(&mut rng, n, m);
        let c = Mat::from_fn(m, n, |i, j| if i == j { 1.0 } else { 0.0 });
        let eye = Mat::identity(n, n);
        Problem::new(
            Some(format!("rand_n{n}")),
            a,
            b,
            c,
            eye.clone(),
            Mat::identity(m, m),
            eye,
            DesignDefaults::default(),
        )
        .expect("random problem validates")
    };
    let nominal = lqr_for(&p).expect("LQR solves");
    (p, nominal)
}

fn settings(split: Split) -> CcpSettings {
    CcpSettings {
        epsilon: 1e-4,
        split,
        p_split: split,
        relative_delta: Some(1e-3),
        max_iterations: 100,
        ..Default::default()
    }
}

fn configure(group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(200));
    group.measurement_time(Duration::from_secs(5));
}

/// One subproblem from `K*` (the first iteration), for the paper's and the whitened split.
fn bench_iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("ccp_iteration");
    configure(&mut group);
    for n in sizes() {
        let (p, nominal) = problem(n);
        let lambda = 0.1 * nominal.cost;
        for split in [Split::Paper, Split::Whitened] {
            let s = CcpSettings {
                max_iterations: 1,
                ..settings(split)
            };
            let id = BenchmarkId::new(format!("{split:?}").to_lowercase(), n);
            group.bench_with_input(id, &n, |bch, _| {
                bch.iter(|| black_box(ccp::solve(&p, &nominal, lambda, &s).ok()))
            });
        }
    }
    group.finish();
}

/// Print one whole run's iterations, status, seconds and T.
fn report_run(n: usize, split: Split) -> f64 {
    let (p, nominal) = problem(n);
    let lambda = 0.1 * nominal.cost;
    let t0 = Instant::now();
    let r = ccp::solve(&p, &nominal, lambda, &settings(split));
    let secs = t0.elapsed().as_secs_f64();
    match r {
        Ok(r) => {
            let hist = r.history.as_deref().unwrap_or(&[]);
            let its = hist.len().saturating_sub(1);
            eprintln!(
                "ccp n = {n} ({split:?} split): {its} iterations, {:?}, {secs:.2} s total, \
                 {:.3} s/iteration, {} interior-point iterations, T: {:.4e} -> {:.4e}, \
                 slack/lambda {:.2e}",
                r.status,
                secs / its.max(1) as f64,
                r.solver.iterations,
                hist.first().map_or(f64::NAN, |x| x.t),
                r.metrics.trace_weps_inv_vinv.unwrap_or(f64::NAN),
                r.constraint_slack / lambda
            );
        }
        Err(e) => eprintln!("ccp n = {n} ({split:?} split): failed after {secs:.2} s: {e}"),
    }
    secs
}

/// Whole runs (whitened split, relative rule 1e-3). Runs longer than 20 s are timed once and
/// printed instead of sampled.
fn bench_total(c: &mut Criterion) {
    let mut group = c.benchmark_group("ccp_total");
    configure(&mut group);
    for n in sizes() {
        let secs = report_run(n, Split::Whitened);
        if secs > 20.0 {
            continue;
        }
        let (p, nominal) = problem(n);
        let lambda = 0.1 * nominal.cost;
        let s = settings(Split::Whitened);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| black_box(ccp::solve(&p, &nominal, lambda, &s).ok()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_iteration, bench_total);
criterion_main!(benches);
