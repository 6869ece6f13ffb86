//! Problem 1 on Penzl's heat model at large `n` with the low-rank solvers (issue #18).
//!
//! ```sh
//! cargo build --release --example lowrank_heat
//! /usr/bin/time -v nice -n 10 target/release/examples/lowrank_heat 100000
//! ```
//!
//! Arguments (all optional): `n` (rounded to the nearest `N^2`, default 100000), `m` inputs
//! (default 3), `p` adversary outputs (default 3), `lambda / J*` (default 0.1). Prints the
//! timings, the result and its evidence (residuals recomputed from the factors, ranks,
//! iterations, factorisations).

use advobs::lowrank::dual::{self, LowRankDualSettings, LowRankProblem};
use advobs::lowrank::generate;
use advobs::lowrank::radi::RadiSettings;
use advobs::lowrank::sparse::ShiftPoolSettings;
use std::time::Instant;

fn arg<T: std::str::FromStr>(k: usize, default: T) -> T {
    std::env::args()
        .nth(k)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let n: usize = arg(1, 100_000);
    let m: usize = arg(2, 3);
    let p: usize = arg(3, 3);
    let lambda_rel: f64 = arg(4, 0.1);
    let grid = generate::grid_for(n);
    let t0 = Instant::now();
    let model = match generate::heat2d(grid, m, p) {
        Ok(model) => model,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let problem = match LowRankProblem::from_model(&model, ShiftPoolSettings::default()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let t_setup = t0.elapsed().as_secs_f64();
    println!("model: {} (nnz(A) = {})", model.name, model.a.compute_nnz());
    println!("setup (model + symbolic LU): {t_setup:.2} s");
    let t1 = Instant::now();
    let nominal = match dual::lqr(&problem, &RadiSettings::default()) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("nominal LQR failed: {e}");
            std::process::exit(1);
        }
    };
    let c = &nominal.care;
    println!(
        "nominal CARE: {:.2} s, J* = {:.12e}, residual {:.2e} (floor {:.1e}), rank {} (raw {}), {} RADI steps",
        t1.elapsed().as_secs_f64(),
        nominal.cost,
        c.residual,
        c.residual_floor,
        c.rank(),
        c.raw_rank,
        c.iterations
    );
    let lambda = lambda_rel * nominal.cost;
    let d = match dual::solve(&problem, &nominal, lambda, &LowRankDualSettings::default()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("dual search failed: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "dual search: {:.2} s, status {:?}, nu* = {:.12e}, {} iterations, {} CARE solves",
        d.solve_seconds,
        d.status,
        d.dual_multiplier.unwrap_or(f64::NAN),
        d.iterations,
        d.riccati_solves
    );
    println!(
        "J_s = {:.12e}, excess = {:.12e} (lambda = {:.12e}, slack {:.2e}), tr(WV) = {:.12e}, tr(W) = {:.12e}",
        d.lq_cost, d.lq_excess, lambda, d.constraint_slack, d.trace_wv, d.trace_w
    );
    match serde_json::to_string_pretty(&d.evidence) {
        Ok(s) => println!("evidence: {s}"),
        Err(e) => eprintln!("cannot serialise the evidence: {e}"),
    }
    for note in &d.notes {
        println!("note: {note}");
    }
    println!("total: {:.2} s", t0.elapsed().as_secs_f64());
    if !d.status.is_certified() {
        std::process::exit(1);
    }
}
