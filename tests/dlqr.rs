//! Discrete-time LQR (`lqr::dlqr`) against SciPy on 20 random systems: the committed reference
//! values in `tests/data/dlqr/dlqr_reference.json` were written by
//! `tests/data/dlqr/make_dlqr_reference.py` (`scipy.linalg.solve_discrete_are`, the QZ method on
//! the extended pencil: independent of the doubling + Newton solver tested here). Half the
//! systems have a cross term `S`, a third an open-loop unstable `A`.

use advobs::Mat;
use advobs::linalg::dense::from_rows;
use advobs::lqr::dlqr;
use advobs::metrics::{discrete_cost_matrix, schur_stabilizing_closed_loop};
use serde::Deserialize;
use std::path::PathBuf;

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct Case {
    A: Vec<Vec<f64>>,
    B: Vec<Vec<f64>>,
    Q: Vec<Vec<f64>>,
    R: Vec<Vec<f64>>,
    S: Vec<Vec<f64>>,
    V: Vec<Vec<f64>>,
    P: Vec<Vec<f64>>,
    K: Vec<Vec<f64>>,
    J: f64,
    spectral_radius: f64,
}

#[derive(Deserialize)]
struct Reference {
    cases: Vec<Case>,
}

fn rel(a: &Mat, b: &Mat) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn dlqr_matches_scipy_on_20_random_systems() {
    let path: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "tests",
        "data",
        "dlqr",
        "dlqr_reference.json",
    ]
    .iter()
    .collect();
    let text = std::fs::read_to_string(path).expect("reference file");
    let reference: Reference = serde_json::from_str(&text).expect("reference json");
    assert_eq!(reference.cases.len(), 20);
    let m = |rows: &Vec<Vec<f64>>| from_rows(rows).expect("rectangular");
    let mut with_cross = 0;
    let mut unstable = 0;
    for (i, c) in reference.cases.iter().enumerate() {
        let (a, b, q, r, s, v) = (m(&c.A), m(&c.B), m(&c.Q), m(&c.R), m(&c.S), m(&c.V));
        let (p_ref, k_ref) = (m(&c.P), m(&c.K));
        if s.norm() > 0.0 {
            with_cross += 1;
        }
        if advobs::metrics::spectral_radius(&a) > 1.0 {
            unstable += 1;
        }
        let sol = dlqr(&a, &b, &q, &r, Some(&s), &v).unwrap_or_else(|e| panic!("case {i}: {e}"));
        let (ek, ep) = (rel(&sol.k, &k_ref), rel(&sol.p, &p_ref));
        let ej = (sol.cost - c.J).abs() / c.J.abs();
        assert!(ek < 1e-9, "case {i}: K relative error {ek:.1e}");
        assert!(ep < 1e-9, "case {i}: P relative error {ep:.1e}");
        assert!(ej < 1e-9, "case {i}: J relative error {ej:.1e}");
        assert!(
            (sol.spectral_radius - c.spectral_radius).abs() < 1e-9,
            "case {i}: spectral radius {} vs {}",
            sol.spectral_radius,
            c.spectral_radius
        );
        assert!(sol.riccati_residual < 1e-13, "case {i}");
        assert!(
            sol.error_estimate < 1e-10,
            "case {i}: {:.1e}",
            sol.error_estimate
        );
        // At the optimum the cost matrix of K* (a Stein solve) is P* itself.
        let (mcl, rho) = schur_stabilizing_closed_loop(&a, &b, &sol.k).unwrap();
        assert!(rho < 1.0);
        let p = discrete_cost_matrix(&mcl, &sol.k, &q, &r, Some(&s)).unwrap();
        assert!(p.residual < 1e-13);
        assert!(rel(&p.x, &p_ref) < 1e-9, "case {i}: cost matrix of K*");
    }
    assert!(with_cross >= 10 && unstable >= 6, "{with_cross} {unstable}");
}

/// The scalar DLQR in closed form: `p` is the positive root of
/// `b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0`, `k = -a b p / (r + b^2 p)`.
#[test]
fn scalar_dlqr_closed_form() {
    use nalgebra::dmatrix;
    let (a, b, q, r) = (1.2f64, 0.5f64, 2.0f64, 0.3f64);
    let (c2, c1, c0) = (b * b, r * (1.0 - a * a) - q * b * b, -q * r);
    let p = (-c1 + (c1 * c1 - 4.0 * c2 * c0).sqrt()) / (2.0 * c2);
    let k = -a * b * p / (r + b * b * p);
    let sol = dlqr(
        &dmatrix![a],
        &dmatrix![b],
        &dmatrix![q],
        &dmatrix![r],
        None,
        &dmatrix![2.0],
    )
    .unwrap();
    assert!((sol.p[(0, 0)] - p).abs() < 1e-13 * p);
    assert!((sol.k[(0, 0)] - k).abs() < 1e-13 * k.abs());
    assert!((sol.cost - 2.0 * p).abs() < 1e-12 * p);
    assert!((sol.spectral_radius - (a + b * k).abs()).abs() < 1e-14);
}

/// `R + B'P*B` must be positive definite for `K*` to minimise the cost. With `a = 0.5, b = 1,
/// q = -1, r = -0.5` the stabilizing DARE root is `p = (-0.625 - sqrt(2.390625)) / 2 = -1.086`
/// (closed loop 0.158), so `r + b^2 p = -1.586 < 0`: a typed error naming it.
#[test]
fn indefinite_r_plus_bpb_is_refused() {
    use nalgebra::dmatrix;
    let e = dlqr(
        &dmatrix![0.5],
        &dmatrix![1.0],
        &dmatrix![-1.0],
        &dmatrix![-0.5],
        None,
        &dmatrix![1.0],
    );
    match e {
        Err(advobs::linalg::LinalgError::NotPositive { what, min_eig, .. }) => {
            assert_eq!(what, "R + B'P*B");
            let p = (-0.625 - 2.390625f64.sqrt()) / 2.0;
            assert!((min_eig - (-0.5 + p)).abs() < 1e-12, "{min_eig}");
        }
        other => panic!("{other:?}"),
    }
}
