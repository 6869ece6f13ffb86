//! Unit tests of [`super`] (the Lyapunov solvers).

use super::*;
use crate::linalg::schur::blocks;
use nalgebra::dmatrix;

#[test]
fn matlab_lyap_example() {
    // MATLAB `lyap` documentation: A = [1 2; -3 -4], Q = [3 1; 1 1].
    let a = dmatrix![1.0, 2.0; -3.0, -4.0];
    let q = dmatrix![3.0, 1.0; 1.0, 1.0];
    let s = lyap(&a, &q).unwrap();
    let want = dmatrix![6.1667, -3.8333; -3.8333, 3.0];
    assert!((s.x - want).abs().max() < 1e-4);
    assert!(s.residual < 1e-14);
}

/// Penzl's heat matrix at n = 144 (below [`SIGN_MIN_N`], so the Schur path): nalgebra's
/// Francis QR does not converge on it; the symmetric fallback solves it, with the residual
/// recomputed here from `A` and `Q`.
#[test]
fn heat_matrix_n144_solves_by_the_symmetric_fallback() {
    let heat = crate::lowrank::generate::heat2d(12, 2, 2).unwrap();
    let a = crate::lowrank::sparse::to_dense(&heat.a);
    let q = &heat.b * heat.b.transpose();
    let s = lyap(&a, &q).unwrap();
    let res = (&a * &s.x + &s.x * a.transpose() + &q).norm();
    let scale = 2.0 * a.norm() * s.x.norm() + q.norm();
    assert!(res <= 1e-12 * scale, "{res:e} vs {scale:e}");
    let care = crate::linalg::care(&a, &heat.b, &(heat.cq.transpose() * &heat.cq), &heat.r);
    assert!(care.is_ok(), "{care:?}");
}

/// The heat model's closed loop `A - BB'P` at n = 100 (non-symmetric; nalgebra's Francis QR
/// does not converge on it): solved by the sign-function fallback, for both equations of
/// [`LyapunovSolver::pair`], residuals recomputed here.
#[test]
fn heat_closed_loop_n100_falls_back_to_the_sign_function() {
    let heat = crate::lowrank::generate::heat2d(10, 2, 2).unwrap();
    let a = crate::lowrank::sparse::to_dense(&heat.a);
    let q = heat.cq.transpose() * &heat.cq;
    let care = crate::linalg::care(&a, &heat.b, &q, &heat.r).unwrap();
    let m = &a - &heat.b * &care.gain;
    let rhs = &heat.b * heat.b.transpose();
    let (fwd, adj) = LyapunovSolver::pair(&m).unwrap();
    let x = fwd.solve(&rhs).unwrap().x;
    let res = (&m * &x + &x * m.transpose() + &rhs).norm();
    assert!(
        res <= 1e-12 * (2.0 * m.norm() * x.norm() + rhs.norm()),
        "{res:e}"
    );
    let y = adj.solve(&q).unwrap().x;
    let res = (m.transpose() * &y + &y * &m + &q).norm();
    assert!(
        res <= 1e-12 * (2.0 * m.norm() * y.norm() + q.norm()),
        "{res:e}"
    );
    let z = LyapunovSolver::adjoint(&m).unwrap().solve(&q).unwrap().x;
    assert!((&z - &y).norm() <= 1e-10 * y.norm());
}

#[test]
fn complex_eigenvalues_and_nonsymmetric_q() {
    let a = dmatrix![-1.0, 5.0, 0.3; -5.0, -1.0, 0.2; 0.1, 0.0, -2.0];
    let q = dmatrix![1.0, 2.0, 0.0; 0.5, 1.0, 0.3; 0.0, -1.0, 2.0];
    let s = lyap(&a, &q).unwrap();
    assert!(s.residual < 1e-14, "{}", s.residual);
}

/// `pair` shares one Schur form: both solvers agree with separately factorised ones, their
/// residuals (recomputed here from `A`, not read from the solver) are at rounding level, and
/// the Hurwitz test is the same. The matrix mixes real eigenvalues and 2x2 blocks.
#[test]
fn pair_shares_the_schur_form() {
    let n = 9;
    let a = Mat::from_fn(n, n, |i, j| {
        let (x, y) = (i as f64, j as f64);
        ((1.3 * x + 0.7 * y).sin() + if i == j { -1.5 } else { 0.0 }) * 0.8
            + if j == i + 1 { 2.0 } else { 0.0 }
            - if i == j + 1 { 2.5 } else { 0.0 }
    });
    let q_sym = Mat::from_fn(n, n, |i, j| 1.0 / (1.0 + (i + j) as f64)) + Mat::identity(n, n);
    let q_gen = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
    let (fwd, adj) = LyapunovSolver::pair(&a).unwrap();
    let schur_t = &fwd.schur().unwrap().t;
    assert!(
        blocks(schur_t).iter().any(|&(_, s)| s == 2),
        "no complex pair"
    );
    assert_eq!(
        fwd.is_hurwitz(),
        LyapunovSolver::new(&a).unwrap().is_hurwitz()
    );
    assert_eq!(adj.is_hurwitz(), fwd.is_hurwitz());
    let at = a.transpose();
    for q in [&q_sym, &q_gen] {
        let xf = fwd.solve(q).unwrap().x;
        let xa = adj.solve(q).unwrap().x;
        assert!(
            lyap_residual(&a, &xf, q) < 1e-13,
            "{}",
            lyap_residual(&a, &xf, q)
        );
        assert!(
            lyap_residual(&at, &xa, q) < 1e-13,
            "{}",
            lyap_residual(&at, &xa, q)
        );
        let xf2 = lyap(&a, q).unwrap().x;
        let xa2 = lyap_adjoint(&a, q).unwrap().x;
        assert!((&xf - &xf2).norm() <= 1e-12 * xf2.norm());
        assert!((&xa - &xa2).norm() <= 1e-12 * xa2.norm());
    }
    // The symmetric-path residual reported by the solver is the true one.
    let s = adj.solve(&q_sym).unwrap();
    assert!((s.residual - lyap_residual(&at, &s.x, &q_sym)).abs() < 1e-15);
}

/// The symmetric quasi-triangular solver agrees with the general one and is exactly
/// symmetric off the diagonal blocks (several block patterns, including a 2x2 block first
/// and last).
#[test]
fn symmetric_triangular_solve_matches_general() {
    let mut pairs = 0;
    for (n, seed) in [
        (1usize, 1.0f64),
        (2, 2.0),
        (5, 3.0),
        (8, 4.0),
        (13, 5.0),
        (40, 6.0),
    ] {
        let a = Mat::from_fn(n, n, |i, j| {
            let (x, y) = (i as f64, j as f64);
            (seed * x + 0.7 * y).sin() - if i == j { 2.0 } else { 0.0 }
                + if i == j + 1 { 1.5 } else { 0.0 }
                - if j == i + 1 { 1.5 } else { 0.0 }
        });
        let RealSchur { t, .. } = real_schur(&a, "test").unwrap();
        pairs += blocks(&t).iter().filter(|&&(_, s)| s == 2).count();
        let g = Mat::from_fn(n, n, |i, j| ((i * 3 + j * 5) % 7) as f64 - 3.0);
        let f = &g + g.transpose();
        let y1 = solve_quasi_triangular(&t, &f, false).unwrap();
        let y2 = solve_quasi_triangular(&t, &f, true).unwrap();
        assert!((&y1 - &y2).norm() <= 1e-12 * y1.norm().max(1.0), "n = {n}");
        let r = &t * &y2 + &y2 * t.transpose() + &f;
        assert!(
            r.norm() <= 1e-12 * (t.norm() * y2.norm() + f.norm()),
            "n = {n}"
        );
    }
    assert!(pairs >= 3, "only {pairs} complex pairs");
}

#[test]
fn singular_operator_is_an_error() {
    let a = dmatrix![0.0, 1.0; -1.0, 0.0]; // eigenvalues +-i: l1 + l2 = 0
    let q = Mat::identity(2, 2);
    assert_eq!(lyap(&a, &q).unwrap_err(), LinalgError::LyapunovSingular);
}

/// A Hurwitz `A` at n >= SIGN_MIN_N goes through the sign function; the scalar-diagonal
/// closed form `X = Q / (2 a)` for `A = -a I` plus a rotation checks it independently.
#[test]
fn sign_function_path_matches_closed_form() {
    let n = SIGN_MIN_N + 4;
    // A = -I + S with S skew: A X + X A' = -2X for X = I (S X + X S' = 0), so Q = 2I gives X = I.
    let s = Mat::from_fn(n, n, |i, j| ((i as f64) - (j as f64)) * 0.01);
    let a = -Mat::identity(n, n) + s;
    let q = Mat::identity(n, n) * 2.0;
    let solver = LyapunovSolver::new(&a).unwrap();
    assert_eq!(solver.method(), LyapunovMethod::SignFunction);
    let sol = solver.solve(&q).unwrap();
    assert_eq!(sol.method, LyapunovMethod::SignFunction);
    assert!((&sol.x - Mat::identity(n, n)).norm() < 1e-12);
    assert!(sol.residual < 1e-14, "{}", sol.residual);
}

/// At n >= SIGN_MIN_N `pair` runs one sign iteration for both solvers: the adjoint's
/// solutions have rounding-level residuals of `A'X + XA + Q = 0` (recomputed here from `A`),
/// for a non-normal `A` whose forward and adjoint solutions differ.
#[test]
fn pair_shares_the_sign_iterates() {
    let n = SIGN_MIN_N + 4;
    let a = Mat::from_fn(n, n, |i, j| {
        let (x, y) = (i as f64, j as f64);
        0.3 * (1.3 * x + 0.7 * y).sin() / (n as f64).sqrt() - if i == j { 1.0 } else { 0.0 }
            + if j == i + 1 { 0.3 } else { 0.0 }
    });
    let q_sym = Mat::from_fn(n, n, |i, j| 1.0 / (1.0 + (i + j) as f64)) + Mat::identity(n, n);
    let q_gen = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
    let (fwd, adj) = LyapunovSolver::pair(&a).unwrap();
    assert_eq!(fwd.method(), LyapunovMethod::SignFunction);
    assert_eq!(adj.method(), LyapunovMethod::SignFunction);
    assert!(Arc::ptr_eq(
        fwd.sign.as_ref().unwrap(),
        adj.sign.as_ref().unwrap()
    ));
    let at = a.transpose();
    for q in [&q_sym, &q_gen] {
        let sf = fwd.solve(q).unwrap();
        let sa = adj.solve(q).unwrap();
        assert_eq!(sa.method, LyapunovMethod::SignFunction);
        let (rf, ra) = (lyap_residual(&a, &sf.x, q), lyap_residual(&at, &sa.x, q));
        assert!(rf < 1e-12 && ra < 1e-12, "{rf:e} {ra:e}");
        assert!((&sf.x - &sa.x).norm() > 1e-3 * sf.x.norm());
    }
}

/// A non-Hurwitz `A` at large n falls back to Bartels–Stewart.
#[test]
fn large_non_hurwitz_uses_schur() {
    let n = SIGN_MIN_N + 4;
    let a = Mat::from_fn(n, n, |i, j| {
        if i == j {
            if i % 3 == 0 { 1.0 } else { -2.0 }
        } else if j == i + 1 {
            0.5
        } else {
            0.0
        }
    });
    let q = Mat::identity(n, n);
    let solver = LyapunovSolver::new(&a).unwrap();
    assert_eq!(solver.method(), LyapunovMethod::BartelsStewart);
    let sol = solver.solve(&q).unwrap();
    assert!(sol.residual < 1e-14, "{}", sol.residual);
}
