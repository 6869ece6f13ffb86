//! Benchmarks of the adversary's simulation (Section V-B, Figure 4): exact first-order-hold
//! discretisation of the plant and the Luenberger observer over 20 s at `dt = 0.01` (2000 steps)
//! under the nominal gain `K*`, with the seeded sum-of-sinusoids noise.
//!
//! - `simulate/admire`: ADMIRE (n = 5, p = 3) with the paper's observer poles
//!   -15, -5, -2, -2, -1 (pole placement + the two Van Loan exponentials + 2000 steps);
//! - `simulate/rand_n40`: `examples/random/rand_n40.toml` (n = 40, p = 20), observer poles
//!   3 x eig(A + BK*) (`advobs simulate`'s default);
//! - `place_observer/{admire,rand_n40}`: the pole placement alone.
//!
//! `cargo bench --bench simulate` takes about a minute.

use advobs::adversary::{self, Scenario, SimulationSettings};
use advobs::lqr::{Lqr, lqr_for};
use advobs::model::Problem;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

struct Case {
    name: &'static str,
    problem: Problem,
    nominal: Lqr,
    poles: Vec<(f64, f64)>,
}

fn case(name: &'static str, file: &str) -> Case {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let problem = Problem::load(&path).expect("example loads");
    let nominal = lqr_for(&problem).expect("LQR");
    let poles = match &problem.simulation.observer_poles {
        Some(p) => p.iter().map(|&x| (x, 0.0)).collect(),
        None => {
            let cl = &problem.a + &problem.b * &nominal.k;
            advobs::linalg::closed_loop_eigenvalues(&cl)
                .expect("eigenvalues")
                .iter()
                .map(|&(re, im)| (3.0 * re, 3.0 * im))
                .collect()
        }
    };
    Case {
        name,
        problem,
        nominal,
        poles,
    }
}

fn bench(c: &mut Criterion) {
    let cases = [
        case("admire", "examples/admire.toml"),
        case("rand_n40", "examples/random/rand_n40.toml"),
    ];
    let settings = SimulationSettings::default(); // t_end 20, dt 0.01, the paper's noise
    let mut sim = c.benchmark_group("simulate");
    sim.sample_size(10)
        .measurement_time(Duration::from_secs(15));
    for cs in &cases {
        let p = &cs.problem;
        let sc = Scenario {
            a: &p.a,
            b: &p.b,
            k: &cs.nominal.k,
            c: &p.c,
            q: &p.q,
            r: &p.r,
        };
        let x0 = adversary::draw_initial_state(&p.v, 0).expect("x0");
        let run = adversary::simulate_adversary(&sc, &cs.poles, &x0, &settings).expect("runs");
        println!(
            "{}: n = {}, p = {}, {} samples, observer pole error {:.1e}, final cost {:.4}",
            cs.name,
            p.n(),
            p.p(),
            run.trajectory.t.len(),
            run.observer.max_pole_error,
            run.summary.final_cost
        );
        sim.bench_function(cs.name, |b| {
            b.iter(|| {
                black_box(
                    adversary::simulate_adversary(&sc, &cs.poles, &x0, &settings).expect("runs"),
                )
            })
        });
    }
    sim.finish();
    let mut place = c.benchmark_group("place_observer");
    place
        .sample_size(20)
        .measurement_time(Duration::from_secs(5));
    for cs in &cases {
        let p = &cs.problem;
        let cl = &p.a + &p.b * &cs.nominal.k;
        place.bench_function(cs.name, |b| {
            b.iter(|| black_box(adversary::place_observer(&cl, &p.c, &cs.poles).expect("placed")))
        });
    }
    place.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
