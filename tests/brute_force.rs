//! The source of the reference optima `paper::BRUTE_FORCE_T_01` (`T = 20003.9`, Problem 2 on the
//! intuitive example at `lambda = 0.1`, `eps = 1e-4`) and `paper::BRUTE_FORCE_T_001`
//! (`T = 83.815` at `lambda = 0.01`): a brute-force search over the whole 2-dimensional gain space
//! `K = [k1 k2]` with the excess constraint (`common::intuitive2::brute_force_problem2`), with
//! every Lyapunov and Riccati equation solved from scratch for 2 x 2 matrices. Nothing here calls
//! a design method or a solver of the crate; `tests/ccp.rs`, `tests/gradient.rs` and
//! `advobs reproduce` compare their designs with these values.

mod common;

use common::intuitive2::{self, Gain};
use common::paper;

/// The independent evaluator reproduces the paper's `A + BK*` (and so its `K*`).
#[test]
fn the_independent_evaluator_reproduces_the_papers_nominal_closed_loop() {
    let k = intuitive2::k_star();
    let m = intuitive2::closed_loop(&k);
    for i in 0..2 {
        for j in 0..2 {
            let d = (m[(i, j)] - paper::CLOSED_LOOP_STAR[i][j]).abs();
            assert!(
                d <= 5e-5,
                "A + BK* = {m} vs the paper's (entry {i},{j}: {d})"
            );
        }
    }
    // K* satisfies the Riccati equation through its Lyapunov solve: P* is stationary.
    let p = intuitive2::cost_matrix(&k).unwrap();
    let k_next = Gain::new(-(p[(0, 0)] + p[(1, 0)]), -(p[(0, 1)] + p[(1, 1)]));
    assert!((k_next - k).norm() <= 1e-12, "{k} vs {k_next}");
}

fn check(lambda: f64, target: f64, printed_decimals: i32) {
    let bf = intuitive2::brute_force_problem2(lambda, paper::INTUITIVE_EPSILON);
    eprintln!("lambda = {lambda}: {bf:?}");
    // On the boundary of the constraint.
    assert!(
        (bf.excess - lambda).abs() <= 1e-9 * lambda,
        "excess {} vs lambda {lambda}",
        bf.excess
    );
    // Nothing in the feasible set beats the boundary optimum: not a grid point, not a local
    // search from the best interior one.
    assert!(
        bf.grid_best <= bf.t * (1.0 + 1e-9),
        "grid {} > boundary {}",
        bf.grid_best,
        bf.t
    );
    assert!(
        bf.interior_refined <= bf.t * (1.0 + 1e-9),
        "interior {} > boundary {}",
        bf.interior_refined,
        bf.t
    );
    // The value in `advobs::paper`, to its printed precision.
    let half_unit = 0.5 * 10f64.powi(-printed_decimals);
    assert!(
        (bf.t - target).abs() <= half_unit,
        "brute force T = {} vs paper::BRUTE_FORCE {target}",
        bf.t
    );
}

/// `paper::BRUTE_FORCE_T_01 = 20003.9`.
#[test]
fn problem2_lambda_01() {
    check(0.1, paper::BRUTE_FORCE_T_01, 1);
}

/// `paper::BRUTE_FORCE_T_001 = 83.815`.
#[test]
fn problem2_lambda_001() {
    check(0.01, paper::BRUTE_FORCE_T_001, 3);
}
