//! Problem 2 on the random family `examples/random/rand_n{5,10,20,40,100}.toml` (`m = n/2`, the
//! adversary sees the first `n/2` states, `Q = R = V = I`, `lambda = 0.1 J*`, `eps = 1e-4`):
//! time and objective `T = tr(W_eps^-1 V^-1)` of the gradient method
//! (`design::trace_inverse_gradient`, default settings) side by side with Algorithm 2 (the CCP,
//! `design::trace_inverse_ccp`, whitened split, relative rule `1e-3`, at most 100 subproblems),
//! and `T(K*)` for reference.
//!
//! Each size is first run once and its row printed (stderr), then timed by criterion
//! (`sample_size(10)`); a run that took longer than [`SAMPLE_MAX_SECONDS`] is timed by that
//! single run only (criterion's ten samples would take minutes). The CCP is skipped above
//! n = 20: one subproblem takes ~3.4 s at n = 20 (`benches/ccp.rs`), its SDP has `O(n^2)` blocks
//! and a whole run at n = 40 does not finish in minutes. A Markdown table of all rows is
//! printed at the end.
//!
//! `cargo bench --bench problem2`; `ADVOBS_BENCH_MAX_N=20` stops after n = 20.

use advobs::design::DesignResult;
use advobs::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use advobs::design::trace_inverse_gradient::{self as grad, GradientSettings};
use advobs::lqr::{Lqr, lqr_for};
use advobs::metrics;
use advobs::model::Problem;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

const SIZES: [usize; 5] = [5, 10, 20, 40, 100];
/// The CCP runs only up to this size.
const CCP_MAX_N: usize = 20;
/// Runs longer than this are timed once instead of sampled.
const SAMPLE_MAX_SECONDS: f64 = 20.0;

fn sizes() -> Vec<usize> {
    let max = std::env::var("ADVOBS_BENCH_MAX_N")
        .ok()
        .and_then(|s| s.trim().parse::<usize>().ok())
        .unwrap_or(usize::MAX);
    SIZES.into_iter().filter(|&n| n <= max).collect()
}

fn load(n: usize) -> (Problem, Lqr, f64) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("examples/random/rand_n{n}.toml"));
    let p = Problem::load(&path).expect("problem file");
    let l = lqr_for(&p).expect("lqr");
    let lambda = p.design.lambda.expect("lambda in [design]");
    (p, l, lambda)
}

fn gradient_settings() -> GradientSettings {
    GradientSettings {
        epsilon: 1e-4,
        record_history: false,
        ..Default::default()
    }
}

fn ccp_settings() -> CcpSettings {
    CcpSettings {
        epsilon: 1e-4,
        split: Split::Whitened,
        p_split: Split::Whitened,
        relative_delta: Some(1e-3),
        max_iterations: 100,
        ..Default::default()
    }
}

/// One method's single run: `T`, seconds, and a short status (or the error).
struct Run {
    t: f64,
    seconds: f64,
    what: String,
}

fn run_once(f: impl FnOnce() -> Result<DesignResult, advobs::design::DesignError>) -> Run {
    let t0 = Instant::now();
    let r = f();
    let seconds = t0.elapsed().as_secs_f64();
    match r {
        Ok(r) => Run {
            t: r.metrics.trace_weps_inv_vinv.unwrap_or(f64::NAN),
            seconds,
            what: format!(
                "{:?}, {} its, slack/lambda {:.1e}",
                r.status,
                r.history
                    .as_ref()
                    .filter(|_| r.method == advobs::design::Method::Ccp)
                    .map_or(r.solver.iterations, |h| h.len().saturating_sub(1)),
                r.constraint_slack / r.lambda
            ),
        },
        Err(e) => Run {
            t: f64::NAN,
            seconds,
            what: format!("failed: {e}"),
        },
    }
}

fn bench(c: &mut Criterion) {
    let mut rows = Vec::new();
    let mut group = c.benchmark_group("problem2");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));
    for n in sizes() {
        let (p, l, lambda) = load(n);
        let t_star = metrics::evaluate(&p, &l, &l.k, Some(1e-4))
            .ok()
            .and_then(|m| m.trace_weps_inv_vinv)
            .unwrap_or(f64::NAN);
        let gs = gradient_settings();
        let g = run_once(|| grad::solve(&p, &l, lambda, &gs));
        let cs = ccp_settings();
        let c_run = (n <= CCP_MAX_N).then(|| run_once(|| ccp::solve(&p, &l, lambda, &cs)));
        eprintln!(
            "problem2 n = {n}: T(K*) = {t_star:.4e}; gradient T = {:.6e} in {:.2} s ({}); {}",
            g.t,
            g.seconds,
            g.what,
            match &c_run {
                Some(r) => format!("CCP T = {:.6e} in {:.2} s ({})", r.t, r.seconds, r.what),
                None => format!("CCP skipped (n > {CCP_MAX_N})"),
            }
        );
        if g.seconds <= SAMPLE_MAX_SECONDS {
            group.bench_function(BenchmarkId::new("gradient", n), |b| {
                b.iter(|| black_box(grad::solve(&p, &l, lambda, &gs).ok()))
            });
        }
        if let Some(r) = &c_run
            && r.seconds <= SAMPLE_MAX_SECONDS
        {
            group.bench_function(BenchmarkId::new("ccp", n), |b| {
                b.iter(|| black_box(ccp::solve(&p, &l, lambda, &cs).ok()))
            });
        }
        rows.push((n, t_star, g, c_run));
    }
    group.finish();
    eprintln!("\n| n | T(K*) | gradient T | gradient s | gradient | CCP T | CCP s | CCP |");
    eprintln!("|---|---|---|---|---|---|---|---|");
    for (n, t_star, g, c_run) in rows {
        let (ct, cs, cw) = match c_run {
            Some(r) => (format!("{:.4e}", r.t), format!("{:.2}", r.seconds), r.what),
            None => ("—".into(), "—".into(), format!("skipped (n > {CCP_MAX_N})")),
        };
        eprintln!(
            "| {n} | {t_star:.4e} | {:.4e} | {:.2} | {} | {ct} | {cs} | {cw} |",
            g.t, g.seconds, g.what
        );
    }
    eprintln!(
        "(seconds: the single run above; criterion's estimates are for runs under \
         {SAMPLE_MAX_SECONDS} s)"
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
