//! Problem 1 for large sparse plants (issue #18): Penzl's heat model, `n = N^2`, 3 inputs and
//! 3 adversary outputs, `V = EE'` with 3 columns, `lambda = 0.1 J*`. One sample is the whole
//! certified design from the matrices: the factorisation pool, the nominal CARE (RADI), the
//! dual search (one RADI CARE and one LR-ADI excess solve per multiplier) and the final cost and
//! Gramian solves. Sizes n = 1600 and 10,000 (target: under 30 s); set `ADVOBS_BENCH_MAX_N` to
//! skip the larger one. The n = 100,000 run is `examples/lowrank_heat.rs` (see its docs).

use advobs::design::Status;
use advobs::lowrank::dual::{self, LowRankDualSettings, LowRankProblem};
use advobs::lowrank::generate;
use advobs::lowrank::radi::RadiSettings;
use advobs::lowrank::sparse::ShiftPoolSettings;
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::Duration;

fn max_n() -> usize {
    std::env::var("ADVOBS_BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX)
}

fn problem1_heat(c: &mut Criterion) {
    let mut group = c.benchmark_group("lowrank_problem1_heat");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));
    group.measurement_time(Duration::from_secs(5));
    group.sampling_mode(SamplingMode::Flat);
    for grid in [40usize, 100] {
        let n = grid * grid;
        if n > max_n() {
            continue;
        }
        let model = generate::heat2d(grid, 3, 3).expect("model");
        group.bench_with_input(BenchmarkId::new("dual", n), &n, |bch, _| {
            bch.iter(|| {
                let p = LowRankProblem::from_model(&model, ShiftPoolSettings::default())
                    .expect("problem");
                let nominal = dual::lqr(&p, &RadiSettings::default()).expect("lqr");
                let d = dual::solve(
                    &p,
                    &nominal,
                    0.1 * nominal.cost,
                    &LowRankDualSettings::default(),
                )
                .expect("dual");
                assert_eq!(d.status, Status::Converged);
                d
            })
        });
    }
    group.finish();
}

criterion_group!(benches, problem1_heat);
criterion_main!(benches);
