//! The CARE solver on the SLICOT CAREX benchmark collection (Abels & Benner 1999), as shipped in
//! `tests/data/carex/` (copied from the project's shared data). Known answers: `X_exact` where the
//! collection has a closed form; the scaled residual otherwise; a typed error where no
//! stabilizing solution exists (CAREX 2.5 at eps = 0).

use advobs::Mat;
use advobs::linalg::{LinalgError, care, dense::from_rows, max_real_eigenvalue, riccati::riccati_g};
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
    let s = care(&c.a, &c.b, &c.q, &c.r)
        .unwrap_or_else(|e| panic!("{} ({file}): {e}", c.name));
    assert!(s.residual < 1e-10, "{file}: residual {:.2e}", s.residual);
    let g = riccati_g(&c.b, &c.r).unwrap();
    assert!(max_real_eigenvalue(&(&c.a - &g * &s.x)) < 0.0, "{file}: not stabilizing");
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
    assert!((s.x[(0, n - 1)] - 1.0).abs() < 1e-8, "X(1,n) = {}", s.x[(0, n - 1)]);
}
