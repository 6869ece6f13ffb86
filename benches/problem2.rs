//! Problem 2 on the random family `examples/random/rand_n{5,10,20,40,100}.toml`
//! (`lambda = 0.1 J*`, `eps = 1e-4`): time and objective `T = tr(W_eps^-1 V^-1)` of the barrier
//! Newton method on `K` (`design::trace_inverse_gradient`), next to `T(K*)` and the Problem 1
//! optimum. Run with `cargo bench --bench problem2`; the table of `T` values is printed first.

use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::trace_inverse_gradient::{self as grad, GradientSettings};
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::Problem;
use criterion::{Criterion, criterion_group, criterion_main};
use std::path::PathBuf;
use std::time::Duration;

const SIZES: [usize; 5] = [5, 10, 20, 40, 100];

fn load(n: usize) -> (Problem, Lqr, f64) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("examples/random/rand_n{n}.toml"));
    let p = Problem::load(&path).expect("problem file");
    let l = lqr_for(&p).expect("lqr");
    let lambda = p.design.lambda.expect("lambda in [design]");
    (p, l, lambda)
}

fn settings() -> GradientSettings {
    GradientSettings {
        epsilon: 1e-4,
        record_history: false,
        ..Default::default()
    }
}

/// One run per size, printed as a table (the numbers the benchmark is about).
fn table() {
    println!(
        "{:>4} {:>12} {:>12} {:>14} {:>8} {:>10} {:>16}",
        "n", "T(K*)", "T(Problem1)", "T(gradient)", "iters", "seconds", "status"
    );
    for n in SIZES {
        let (p, l, lambda) = load(n);
        let t_star = metrics::evaluate(&p, &l, &l.k, Some(1e-4))
            .ok()
            .and_then(|m| m.trace_weps_inv_vinv)
            .unwrap_or(f64::NAN);
        let ds = DualSettings {
            epsilon: Some(1e-4),
            ..Default::default()
        };
        let t_p1 = trace_dual::solve(&p, &l, lambda, &ds)
            .ok()
            .and_then(|r| r.metrics.trace_weps_inv_vinv)
            .unwrap_or(f64::NAN);
        match grad::solve(&p, &l, lambda, &settings()) {
            Ok(r) => println!(
                "{n:>4} {t_star:>12.4e} {t_p1:>12.4e} {:>14.6e} {:>8} {:>10.2} {:>16}",
                r.metrics.trace_weps_inv_vinv.unwrap_or(f64::NAN),
                r.solver.iterations,
                r.solver.solve_seconds,
                format!("{:?}", r.status)
            ),
            Err(e) => println!("{n:>4} {t_star:>12.4e} {t_p1:>12.4e} failed: {e}"),
        }
    }
}

fn bench(c: &mut Criterion) {
    table();
    let mut group = c.benchmark_group("problem2_gradient");
    group.sample_size(10);
    for n in SIZES {
        let (p, l, lambda) = load(n);
        if n >= 40 {
            group.measurement_time(Duration::from_secs(1));
        }
        group.bench_function(format!("n{n}"), |b| {
            b.iter(|| grad::solve(&p, &l, lambda, &settings()).expect("design"))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(100));
    targets = bench
}
criterion_main!(benches);
