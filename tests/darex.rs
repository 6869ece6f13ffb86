//! The DARE solver on the SLICOT DAREX benchmark collection (Abels & Benner 1999, as defined by
//! BB02AD), shipped in `tests/data/darex/` (copied from the project's shared data; see its
//! README). Known answers: `X_exact` (closed forms) where the collection has one, else the
//! scaled residual recomputed here from the data; a typed error where no stabilizing solution
//! exists. Every `Ok` is checked independently: the residual and the gain are recomputed from
//! `X` and the closed loop's spectral radius from its eigenvalues.

use advobs::Mat;
use advobs::linalg::{
    Dare, DareSettings, LinalgError, closed_loop_eigenvalues, dare_with, dense::from_rows,
};
use serde::Deserialize;
use std::path::PathBuf;

#[derive(Deserialize)]
struct Darex {
    name: String,
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "Q")]
    q: Vec<Vec<f64>>,
    #[serde(rename = "R")]
    r: Vec<Vec<f64>>,
    #[serde(rename = "S", default)]
    s: Option<Vec<Vec<f64>>>,
    #[serde(rename = "X_exact")]
    x_exact: Option<Vec<Vec<f64>>>,
}

struct Case {
    name: String,
    a: Mat,
    b: Mat,
    q: Mat,
    r: Mat,
    s: Option<Mat>,
    x_exact: Option<Mat>,
}

fn load(file: &str) -> Case {
    let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "tests", "data", "darex", file]
        .iter()
        .collect();
    let text = std::fs::read_to_string(&path).expect("darex data file");
    let c: Darex = serde_json::from_str(&text).expect("darex json");
    let m = |rows: &Vec<Vec<f64>>| from_rows(rows).expect("rectangular");
    let b = m(&c.b);
    // A 1 x 1 R is stored as [[r]]; an n x 1 B as [[b1], [b2], ...].
    Case {
        name: c.name,
        a: m(&c.a),
        q: m(&c.q),
        r: m(&c.r),
        s: c.s.as_ref().map(m),
        x_exact: c.x_exact.as_ref().map(m),
        b,
    }
}

fn solve(c: &Case) -> Result<Dare, LinalgError> {
    dare_with(
        &c.a,
        &c.b,
        &c.q,
        &c.r,
        c.s.as_ref(),
        &DareSettings::default(),
    )
}

/// Independent checks of an `Ok`: gain and residual recomputed from `X`, spectral radius from
/// the eigenvalues of `A - B gain`. Returns the relative error against `X_exact` (0 if none).
fn check_ok(file: &str, c: &Case, d: &Dare) -> f64 {
    let (n, m) = (c.a.nrows(), c.b.ncols());
    let s = c.s.clone().unwrap_or_else(|| Mat::zeros(n, m));
    let x = &d.x;
    assert!((x - x.transpose()).norm() == 0.0, "{file}: X not symmetric");
    let rx = &c.r + c.b.transpose() * x * &c.b;
    let f = c.b.transpose() * x * &c.a + s.transpose();
    let k = rx.clone().lu().solve(&f).expect("R + B'XB invertible");
    let gain_err = (&k - &d.gain).norm() / k.norm().max(1e-300);
    assert!(
        gain_err < 1e-8,
        "{file}: gain differs from (R+B'XB)^-1 F by {gain_err:.1e}"
    );
    let axa = c.a.transpose() * x * &c.a;
    let fk = f.transpose() * &k;
    let res = &axa - x - &fk + &c.q;
    let scale = axa.norm() + x.norm() + fk.norm() + c.q.norm();
    let rel = res.norm() / scale;
    assert!(rel < 1e-12, "{file}: recomputed scaled residual {rel:.2e}");
    assert!(
        d.residual < 1e-12,
        "{file}: reported residual {:.2e}",
        d.residual
    );
    let ev = closed_loop_eigenvalues(&(&c.a - &c.b * &k)).expect("eigenvalues");
    let rho = ev.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max);
    assert!(rho < 1.0, "{file}: closed loop spectral radius {rho}");
    assert!(
        (rho - d.spectral_radius).abs() < 1e-8,
        "{file}: reported radius {} vs {rho}",
        d.spectral_radius
    );
    assert!(
        d.error_estimate < 1.0,
        "{file}: error estimate {:.1e}",
        d.error_estimate
    );
    match &c.x_exact {
        Some(xe) => {
            let err = (x - xe).norm() / xe.norm();
            eprintln!(
                "{file}: error vs X_exact {err:.1e}, estimate {:.1e}, residual {:.1e}, radius {:.12}",
                d.error_estimate, d.residual, d.spectral_radius
            );
            // The first-order estimate (2-norm) must not understate the error by more than
            // the norm-equivalence factor.
            assert!(
                err <= 1e-14 + (n as f64).sqrt() * 10.0 * d.error_estimate,
                "{file}: error {err:.2e} above 10 sqrt(n) x estimate {:.2e}",
                d.error_estimate
            );
            err
        }
        None => {
            eprintln!(
                "{file}: estimate {:.1e}, residual {:.1e}, radius {:.12}",
                d.error_estimate, d.residual, d.spectral_radius
            );
            0.0
        }
    }
}

/// Solved, checked, and `X_exact` to `tol` where known.
fn check_solved(file: &str, tol: f64) -> Dare {
    let c = load(file);
    let d = solve(&c).unwrap_or_else(|e| panic!("{} ({file}): {e}", c.name));
    let err = check_ok(file, &c, &d);
    assert!(err < tol, "{file}: relative error {err:.2e} vs X_exact");
    d
}

#[test]
fn darex_1_1_zero_r_jordan_block_at_one() {
    check_solved("darex_1_1.json", 1e-8);
}
#[test]
fn darex_1_2_singular_r_cross_term_indefinite_q() {
    let c = load("darex_1_2.json");
    assert!(c.s.is_some());
    check_solved("darex_1_2.json", 1e-8);
}
#[test]
fn darex_1_3_rank_one_q() {
    check_solved("darex_1_3.json", 1e-8);
}
#[test]
fn darex_1_5_unstable_satellite() {
    check_solved("darex_1_5.json", 1e-8);
}
#[test]
fn darex_1_6_slow_and_fast_modes() {
    check_solved("darex_1_6.json", 1e-8);
}
#[test]
fn darex_1_7_eigenvalue_near_minus_one() {
    let d = check_solved("darex_1_7.json", 1e-8);
    // The closed loop keeps the eigenvalue -0.999982 (data note).
    assert!(
        (d.spectral_radius - 0.999982).abs() < 1e-6,
        "{}",
        d.spectral_radius
    );
}
#[test]
fn darex_1_8_chemical_plant() {
    check_solved("darex_1_8.json", 1e-8);
}
#[test]
fn darex_1_9_cross_term_nilpotent_a() {
    check_solved("darex_1_9.json", 1e-8);
}
#[test]
fn darex_1_10_ammonia_reactor() {
    check_solved("darex_1_10.json", 1e-8);
}
#[test]
fn darex_1_11_paper_machine_integrators() {
    check_solved("darex_1_11.json", 1e-8);
}
#[test]
fn darex_1_12_paper_machine_disturbances() {
    check_solved("darex_1_12.json", 1e-8);
}
/// X = (1 + sqrt(1 + 4r))/2 Q; the closed-loop pole replacing 1 is about 1 - 1/sqrt(r).
#[test]
fn darex_2_1_pole_near_one() {
    let d = check_solved("darex_2_1.json", 1e-8);
    assert!(
        (d.spectral_radius - (1.0 - 1e-3)).abs() < 1e-6,
        "{}",
        d.spectral_radius
    );
}
#[test]
fn darex_2_2_ill_conditioned_r() {
    check_solved("darex_2_2.json", 1e-8);
}
/// X = diag(1, 1 + eps^2) and the optimal gain is 0 (closed loop = A, nilpotent).
#[test]
fn darex_2_3_badly_scaled() {
    let d = check_solved("darex_2_3.json", 1e-8);
    assert!(d.gain.norm() < 1e-8, "gain {}", d.gain);
}
#[test]
fn darex_2_4_pure_scaling() {
    check_solved("darex_2_4.json", 1e-8);
}
/// X = diag(x11, 1, 1, 1); closed-loop pole alpha r / (r + beta^2 x11) at 1 - 2.2e-8.
#[test]
fn darex_2_5_paper_machine() {
    let c = load("darex_2_5.json");
    let d = check_solved("darex_2_5.json", 1e-8);
    let (alpha, beta, r) = (c.a[(0, 0)], c.b[(0, 0)], c.r[(0, 0)]);
    let x11 = c.x_exact.as_ref().unwrap()[(0, 0)];
    let pole = alpha * r / (r + beta * beta * x11);
    assert!(
        (d.spectral_radius - pole).abs() < 1e-12,
        "{} vs {pole}",
        d.spectral_radius
    );
}
/// X = diag(1, ..., n), gain 0; the closed loop is a 100 x 100 nilpotent Jordan block.
#[test]
fn darex_4_1_nilpotent_chain() {
    let d = check_solved("darex_4_1.json", 1e-8);
    assert!(d.gain.norm() < 1e-8, "gain norm {:.1e}", d.gain.norm());
}

/// The harder parameter values: a certified solution (every check above, `X_exact` to 1e-8),
/// or a typed refusal; never an `Ok` holding a wrong answer.
#[test]
fn darex_hard_parameters_solved_or_refused() {
    let mut solved = Vec::new();
    for file in [
        "darex_2_1_r1e10.json",
        "darex_2_2_eps1e8.json",
        "darex_2_3_eps1e12.json",
        "darex_2_4_eps1e12.json",
        "darex_2_5_tau1e10.json",
    ] {
        let c = load(file);
        match solve(&c) {
            Ok(d) => {
                let err = check_ok(file, &c, &d);
                assert!(
                    err < 1e-8,
                    "{file}: Ok but relative error {err:.2e} vs X_exact"
                );
                solved.push(file);
            }
            Err(
                e @ (LinalgError::NoStabilizingSolution { .. } | LinalgError::NotConverged { .. }),
            ) => eprintln!("{file}: refused: {e}"),
            Err(e) => panic!("{file}: unexpected error kind {e:?}"),
        }
    }
    // The doubling solves all of them (measured); a regression that starts refusing them shows
    // here rather than passing silently.
    assert_eq!(solved.len(), 5, "solved only {solved:?}");
}

/// DAREX 2.1 with its unit-circle mode made uncontrollable (B orthogonal to the eigenvector of
/// eigenvalue 1): no stabilizing solution exists; a typed error.
#[test]
fn darex_2_1_made_unstabilizable_is_refused() {
    let c = load("darex_2_1.json");
    // A = [[4, 3], [-4.5, -3.5]] has the left eigenvector w = [3, 2] for eigenvalue 1 (w'A =
    // w'); B with w'B = 0 cannot move that mode, and Q = [[9, 6], [6, 4]] observes it.
    let b = nalgebra::dmatrix![2.0; -3.0];
    match dare_with(&c.a, &b, &c.q, &c.r, None, &DareSettings::default()) {
        Err(LinalgError::NoStabilizingSolution { .. } | LinalgError::NotConverged { .. }) => {}
        other => panic!("must be refused, got {other:?}"),
    }
}
