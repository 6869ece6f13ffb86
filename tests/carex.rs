//! The CARE solver on the SLICOT CAREX benchmark collection (Abels & Benner 1999), as shipped in
//! `tests/data/carex/` (copied from the project's shared data). Known answers: `X_exact` where the
//! collection has a closed form; the scaled residual otherwise; a typed error where no
//! stabilizing solution exists (CAREX 2.5 at eps = 0).

use advobs::Mat;
use advobs::linalg::{
    LinalgError, care, dense::from_rows, max_real_eigenvalue, riccati::riccati_g,
};
use serde::Deserialize;
use std::path::PathBuf;

#[derive(Deserialize)]
struct Carex {
    name: String,
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "Q")]
    q: Vec<Vec<f64>>,
    #[serde(rename = "R")]
    r: Vec<Vec<f64>>,
    #[serde(rename = "X_exact")]
    x_exact: Option<Vec<Vec<f64>>>,
}

struct Case {
    name: String,
    a: Mat,
    b: Mat,
    q: Mat,
    r: Mat,
    x_exact: Option<Mat>,
}

fn load(file: &str) -> Case {
    let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "tests", "data", "carex", file]
        .iter()
        .collect();
    let text = std::fs::read_to_string(&path).expect("carex data file");
    let c: Carex = serde_json::from_str(&text).expect("carex json");
    Case {
        name: c.name,
        a: from_rows(&c.a).unwrap(),
        b: from_rows(&c.b).unwrap(),
        q: from_rows(&c.q).unwrap(),
        r: from_rows(&c.r).unwrap(),
        x_exact: c.x_exact.map(|x| from_rows(&x).unwrap()),
    }
}

/// Solve and check: stabilizing, small scaled residual, and `X_exact` to `tol` where known.
fn check_solved(file: &str, tol: f64) {
    let c = load(file);
    let s = care(&c.a, &c.b, &c.q, &c.r).unwrap_or_else(|e| panic!("{} ({file}): {e}", c.name));
    assert!(s.residual < 1e-10, "{file}: residual {:.2e}", s.residual);
    let g = riccati_g(&c.b, &c.r).unwrap();
    assert!(
        max_real_eigenvalue(&(&c.a - &g * &s.x)) < 0.0,
        "{file}: not stabilizing"
    );
    if let Some(x) = &c.x_exact {
        let rel = (&s.x - x).norm() / x.norm();
        assert!(rel < tol, "{file}: relative error {rel:.2e} vs X_exact");
    }
}

#[test]
fn carex_1_1_double_integrator() {
    check_solved("carex_1_1.json", 1e-8);
}
#[test]
fn carex_1_2_uncontrollable_stable_mode() {
    check_solved("carex_1_2.json", 1e-8);
}
#[test]
fn carex_1_3_indefinite_q() {
    check_solved("carex_1_3.json", 1e-8);
}
#[test]
fn carex_1_4_distillation_column() {
    check_solved("carex_1_4.json", 1e-8);
}
#[test]
fn carex_1_5_ammonia_reactor() {
    check_solved("carex_1_5.json", 1e-8);
}
#[test]
fn carex_2_1_near_unstabilizable() {
    check_solved("carex_2_1.json", 1e-8);
}
#[test]
fn carex_2_2_nearly_singular_r() {
    check_solved("carex_2_2.json", 1e-8);
}
#[test]
fn carex_2_3_ill_conditioned() {
    check_solved("carex_2_3.json", 1e-8);
}
#[test]
fn carex_2_4_hamiltonian_eigenvalues_near_zero() {
    check_solved("carex_2_4.json", 1e-8);
}
#[test]
fn carex_2_5_no_stabilizing_solution() {
    let c = load("carex_2_5.json");
    match care(&c.a, &c.b, &c.q, &c.r) {
        Err(LinalgError::NoStabilizingSolution { .. }) => {}
        other => panic!("CAREX 2.5 at eps = 0 must be refused, got {other:?}"),
    }
}
#[test]
fn carex_2_6_badly_scaled() {
    check_solved("carex_2_6.json", 1e-6);
}
#[test]
fn carex_2_7_singularly_perturbed() {
    check_solved("carex_2_7.json", 1e-8);
}
#[test]
fn carex_2_8_poles_near_imaginary_axis() {
    check_solved("carex_2_8.json", 1e-8);
}
#[test]
fn carex_3_2_circulant_n64() {
    check_solved("carex_3_2.json", 1e-8);
}
#[test]
fn carex_4_1_integrator_chain() {
    let c = load("carex_4_1.json");
    let s = care(&c.a, &c.b, &c.q, &c.r).unwrap();
    assert!(s.residual < 1e-10, "residual {:.2e}", s.residual);
    let n = c.a.nrows();
    // Closed form for one entry: X(1, n) = sqrt(q r) = 1.
    assert!(
        (s.x[(0, n - 1)] - 1.0).abs() < 1e-8,
        "X(1,n) = {}",
        s.x[(0, n - 1)]
    );
}

/// The non-default, harder parameter files: the solver must either return a certified solution
/// (stabilizing, scaled residual < 1e-10, `X_exact` to 1e-6 where known) or a typed refusal;
/// never an `Ok` holding a wrong answer.
fn check_solved_or_refused(file: &str) -> bool {
    let c = load(file);
    match care(&c.a, &c.b, &c.q, &c.r) {
        Ok(s) => {
            assert!(
                s.residual < 1e-10,
                "{file}: Ok with residual {:.2e}",
                s.residual
            );
            let g = riccati_g(&c.b, &c.r).unwrap();
            let max_real = max_real_eigenvalue(&(&c.a - &g * &s.x));
            assert!(
                max_real < 0.0,
                "{file}: Ok but not stabilizing ({max_real:.2e})"
            );
            if let Some(x) = &c.x_exact {
                let rel = (&s.x - x).norm() / x.norm();
                assert!(
                    rel < 1e-6,
                    "{file}: Ok but relative error {rel:.2e} vs X_exact"
                );
            }
            true
        }
        Err(LinalgError::NoStabilizingSolution { .. } | LinalgError::NotConverged { .. }) => false,
        Err(e) => panic!("{file}: unexpected error kind {e:?}"),
    }
}

#[test]
fn carex_hard_parameters_solved_or_refused() {
    for file in [
        "carex_2_1_eps1e-8.json",
        "carex_2_2_eps1e-12.json",
        "carex_2_3_eps1e10.json",
        "carex_2_4_eps1e-9.json",
        "carex_2_5_eps1e-4.json",
        "carex_2_6_eps1e7.json",
        "carex_2_7_eps1e-8.json",
    ] {
        check_solved_or_refused(file);
    }
}

/// CAREX 2.5 at eps = 1e-4: `X_exact = [[2, 1], [1, 1]]` for every eps and the closed loop has
/// eigenvalues `-eps +- i` (Laub 1992), a stabilizing solution 1e-4 away from the axis.
#[test]
fn carex_2_5_eps1e_4_closed_loop_poles() {
    let c = load("carex_2_5_eps1e-4.json");
    let s = care(&c.a, &c.b, &c.q, &c.r).unwrap();
    let g = riccati_g(&c.b, &c.r).unwrap();
    let ev = advobs::linalg::closed_loop_eigenvalues(&(&c.a - &g * &s.x)).unwrap();
    for (re, im) in ev {
        assert!(
            (re + 1e-4).abs() < 1e-9 && (im.abs() - 1.0).abs() < 1e-9,
            "{re} {im}"
        );
    }
}

/// CAREX 2.8: if a solution is returned, its closed-loop poles near `+-i` must have the real part
/// `-eps^2/2 = -5e-13` that the return-difference factorisation predicts (data note); refusing
/// is also correct.
#[test]
fn carex_2_8_pole_real_part_matches_theory() {
    let c = load("carex_2_8.json");
    match care(&c.a, &c.b, &c.q, &c.r) {
        Ok(s) => {
            assert!(s.residual < 1e-10);
            let predicted = -0.5 * 1e-6f64.powi(2);
            let rel = (s.max_real_closed_loop - predicted).abs() / predicted.abs();
            assert!(rel < 0.05, "max real part {:.3e}", s.max_real_closed_loop);
        }
        Err(e) => assert!(
            matches!(e, LinalgError::NoStabilizingSolution { .. }),
            "{e:?}"
        ),
    }
}

/// Warm start from the solution of a nearby problem (CAREX 1.5 with Q scaled by 1.1): Newton–
/// Kleinman reaches the cold solver's answer in a few steps.
#[test]
fn carex_1_5_warm_start_continuation() {
    let c = load("carex_1_5.json");
    let cold = care(&c.a, &c.b, &c.q, &c.r).unwrap();
    let q2 = &c.q * 1.1;
    let target = care(&c.a, &c.b, &q2, &c.r).unwrap();
    let warm = advobs::linalg::care_warm(&c.a, &c.b, &q2, &c.r, &cold.x).unwrap();
    assert!(warm.residual < 1e-12, "residual {:.2e}", warm.residual);
    assert!(warm.newton_steps <= 6, "{} steps", warm.newton_steps);
    let rel = (&warm.x - &target.x).norm() / target.x.norm();
    assert!(rel < 1e-10, "warm vs cold {rel:.2e}");
}
