//! Benchmarks of Algorithm 2 (the sequential SDP for Problem 2, eq. (17)) on random systems:
//! `A = randn/sqrt(n)`, `B = randn` (`m = n/2`), the adversary sees the first `n/2` states,
//! `Q = R = V = I`, `lambda = 0.1 J*`, `eps = 1e-4` (the files `examples/random/rand_n{5,10,20}.toml`
//! when present, otherwise the same recipe with a fixed seed).
//!
//! - `ccp_iteration/n`: one subproblem (17) from `K*` (build + Clarabel + Lyapunov re-evaluation),
//!   i.e. the time per CCP iteration;
//! - `ccp_total/n`: a whole run with the scaled split (`delta = 1e-3`, relative rule `1e-6`,
//!   at most 100 iterations); the iteration count and status of each size are printed once.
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

fn settings() -> CcpSettings {
    CcpSettings {
        epsilon: 1e-4,
        split: Split::Scaled,
        p_split: Split::Scaled,
        relative_delta: Some(1e-6),
        max_iterations: 100,
        ..Default::default()
    }
}

fn configure(group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(200));
    group.measurement_time(Duration::from_secs(5));
}

fn bench_iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("ccp_iteration");
    configure(&mut group);
    for n in sizes() {
        let (p, nominal) = problem(n);
        let lambda = 0.1 * nominal.cost;
        let s = CcpSettings {
            max_iterations: 1,
            ..settings()
        };
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| black_box(ccp::solve(&p, &nominal, lambda, &s).ok()))
        });
    }
    group.finish();
}

fn bench_total(c: &mut Criterion) {
    let mut group = c.benchmark_group("ccp_total");
    configure(&mut group);
    for n in sizes() {
        let (p, nominal) = problem(n);
        let lambda = 0.1 * nominal.cost;
        let s = settings();
        let t0 = Instant::now();
        match ccp::solve(&p, &nominal, lambda, &s) {
            Ok(r) => {
                let h = r.history.as_ref().map_or(0, |h| h.len().saturating_sub(1));
                let secs = t0.elapsed().as_secs_f64();
                eprintln!(
                    "ccp n = {n}: {h} iterations, {:?}, {secs:.2} s total, {:.3} s/iteration, \
                     {} interior-point iterations, T: {:.4e} -> {:.4e}",
                    r.status,
                    secs / h.max(1) as f64,
                    r.solver.iterations,
                    r.history
                        .as_ref()
                        .and_then(|h| h.first())
                        .map_or(f64::NAN, |x| x.t),
                    r.metrics.trace_weps_inv_vinv.unwrap_or(f64::NAN)
                );
            }
            Err(e) => eprintln!("ccp n = {n}: failed: {e}"),
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| black_box(ccp::solve(&p, &nominal, lambda, &s).ok()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_iteration, bench_total);
criterion_main!(benches);
