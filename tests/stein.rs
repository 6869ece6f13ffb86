//! Stein equations `M X M' - X + Q = 0` / `M'XM - X + Q = 0` (`linalg::stein`): residuals
//! recomputed from `M`, closed forms (scalar, diagonal, the truncated series), a second method
//! (the Kronecker system `(I - M (x) M) vec X = vec Q` solved by LU), and proptest properties.

use advobs::Mat;
use advobs::linalg::stein::stein_residual;
use advobs::linalg::{LinalgError, SteinSolver, stein, stein_adjoint};
use advobs::metrics::{discrete_gramian, discrete_regularized_gramian};
use proptest::prelude::*;

/// `vec(X)` from `(I - M (x) M) vec(X) = vec(Q)` (column-major vec): independent of the Schur
/// route.
fn kronecker_solve(m: &Mat, q: &Mat) -> Mat {
    let n = m.nrows();
    let nn = n * n;
    // vec(M X M') = (M (x) M) vec(X): entry ((i, j), (k, l)) = M(i, k) M(j, l), index i + n j.
    let op = Mat::from_fn(nn, nn, |r, c| {
        let (i, j) = (r % n, r / n);
        let (k, l) = (c % n, c / n);
        (if r == c { 1.0 } else { 0.0 }) - m[(i, k)] * m[(j, l)]
    });
    let rhs = Mat::from_column_slice(nn, 1, q.as_slice());
    let x = op.lu().solve(&rhs).expect("nonsingular");
    Mat::from_column_slice(n, n, x.as_slice())
}

fn random_mat(n: usize, seed: u64) -> Mat {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    Mat::from_fn(n, n, |_, _| {
        rng.sample::<f64, _>(rand_distr::StandardNormal)
    })
}

#[test]
fn diagonal_closed_form() {
    let d = [0.9, -0.5, 0.3, -0.99, 1.7];
    let n = d.len();
    let m = Mat::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 });
    let q = Mat::from_fn(n, n, |i, j| 1.0 + (i * 3 + j) as f64);
    let x = stein(&m, &q).unwrap();
    for i in 0..n {
        for j in 0..n {
            let want = q[(i, j)] / (1.0 - d[i] * d[j]);
            assert!(
                (x.x[(i, j)] - want).abs() <= 1e-13 * want.abs(),
                "({i}, {j}): {} vs {want}",
                x.x[(i, j)]
            );
        }
    }
}

/// For a contraction the series `X = sum_k M^k Q M'^k` converges geometrically.
#[test]
fn series_closed_form() {
    let n = 6;
    let m = random_mat(n, 3) * 0.12;
    assert!(advobs::metrics::spectral_radius(&m) < 0.5);
    let q = Mat::identity(n, n);
    let mut series = Mat::zeros(n, n);
    let mut mk = Mat::identity(n, n);
    for _ in 0..200 {
        series += &mk * &q * mk.transpose();
        mk = &m * mk;
    }
    let x = stein(&m, &q).unwrap().x;
    assert!((&x - &series).norm() < 1e-13 * series.norm());
    // The Gramian form W = sum (M')^k C'C M^k.
    let c = random_mat(n, 4).rows(0, 2).into_owned();
    let mut g = Mat::zeros(n, n);
    let mut mk = Mat::identity(n, n);
    for _ in 0..200 {
        g += mk.transpose() * c.transpose() * &c * &mk;
        mk = &m * mk;
    }
    let w = discrete_gramian(&m, &c).unwrap();
    assert!((&w.x - &g).norm() < 1e-13 * g.norm());
    let eps = 1e-3;
    let we = discrete_regularized_gramian(&m, &c, eps).unwrap();
    let wi = stein_adjoint(&m, &Mat::identity(n, n)).unwrap().x;
    assert!((&we.x - (&w.x + wi * eps)).norm() < 1e-13 * we.x.norm());
}

/// Against the Kronecker system at several sizes, including unstable M (the equation is still
/// uniquely solvable when no l_i l_j = 1) and non-symmetric Q.
#[test]
fn agrees_with_kronecker_solve() {
    for (n, seed, scale) in [(1, 1, 0.5), (3, 2, 0.8), (7, 3, 1.3), (12, 4, 0.95)] {
        let m = random_mat(n, seed) * (scale / (n as f64).sqrt());
        let q = random_mat(n, seed + 100);
        let x = stein(&m, &q).unwrap();
        let want = kronecker_solve(&m, &q);
        assert!(
            (&x.x - &want).norm() < 1e-11 * want.norm(),
            "n = {n}: {:.1e}",
            (&x.x - &want).norm() / want.norm()
        );
        let xa = stein_adjoint(&m, &q).unwrap();
        let want_a = kronecker_solve(&m.transpose(), &q);
        assert!(
            (&xa.x - &want_a).norm() < 1e-11 * want_a.norm(),
            "adjoint n = {n}"
        );
        assert!(stein_residual(&m, &x.x, &q) < 1e-14);
    }
}

#[test]
fn large_order_residual() {
    let n = 150;
    let m = random_mat(n, 9) * (0.97 / (n as f64).sqrt() / 2.0);
    let q = {
        let g = random_mat(n, 10);
        &g * g.transpose()
    };
    let (fwd, adj) = SteinSolver::pair(&m).unwrap();
    let x = fwd.solve(&q).unwrap();
    assert!(stein_residual(&m, &x.x, &q) < 1e-14, "{:.1e}", x.residual);
    let xa = adj.solve(&q).unwrap();
    assert!(stein_residual(&m.transpose(), &xa.x, &q) < 1e-14);
    assert!(fwd.is_schur_stable());
}

#[test]
fn bad_input_is_a_typed_error() {
    let m = Mat::identity(3, 3) * 0.5;
    assert!(matches!(
        stein(&m, &Mat::identity(2, 2)),
        Err(LinalgError::Dimension { .. })
    ));
    let mut q = Mat::identity(3, 3);
    q[(1, 2)] = f64::NAN;
    assert!(matches!(stein(&m, &q), Err(LinalgError::NonFinite { .. })));
    assert!(matches!(
        stein(&Mat::zeros(2, 3), &Mat::identity(2, 2)),
        Err(LinalgError::Dimension { .. })
    ));
    // Eigenvalues 2 and 1/2 (product 1).
    let m = nalgebra::dmatrix![2.0, 5.0; 0.0, 0.5];
    assert_eq!(
        stein(&m, &Mat::identity(2, 2)).unwrap_err(),
        LinalgError::SteinSingular
    );
}

fn stable_matrix() -> impl Strategy<Value = Mat> {
    (1usize..8, any::<u64>(), 0.05f64..0.98).prop_map(|(n, seed, rho)| {
        let m = random_mat(n, seed);
        let r = advobs::metrics::spectral_radius(&m).max(1e-12);
        m * (rho / r)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Residual at rounding level; the adjoint equation is the forward one for `M'`.
    #[test]
    fn residual_and_transpose(m in stable_matrix(), seed in any::<u64>()) {
        let n = m.nrows();
        let g = random_mat(n, seed);
        let q = &g + g.transpose();
        let x = stein(&m, &q).unwrap();
        prop_assert!(stein_residual(&m, &x.x, &q) < 1e-13);
        prop_assert!((x.residual - stein_residual(&m, &x.x, &q)).abs() < 1e-15);
        let xa = stein_adjoint(&m, &q).unwrap();
        let xt = stein(&m.transpose(), &q).unwrap();
        prop_assert!((&xa.x - &xt.x).norm() <= 1e-12 * xt.x.norm().max(1e-300));
        // Symmetric Q gives an exactly symmetric X.
        prop_assert_eq!(&x.x, &x.x.transpose());
    }

    /// For Schur-stable `M` the solution map is positive and monotone: `Q >= 0` gives
    /// `X >= Q`, and `X` is linear in `Q`.
    #[test]
    fn positive_monotone_linear(m in stable_matrix(), s1 in any::<u64>(), s2 in any::<u64>()) {
        let n = m.nrows();
        let g1 = random_mat(n, s1);
        let g2 = random_mat(n, s2);
        let q1 = &g1 * g1.transpose();
        let q2 = &g2 + g2.transpose();
        let x1 = stein(&m, &q1).unwrap().x;
        let min_eig = advobs::linalg::min_sym_eigenvalue(&(&x1 - &q1));
        prop_assert!(min_eig >= -1e-10 * x1.norm(), "{}", min_eig);
        let x2 = stein(&m, &q2).unwrap().x;
        let x12 = stein(&m, &(&q1 * 2.0 - &q2 * 0.5)).unwrap().x;
        let lin = &x1 * 2.0 - &x2 * 0.5;
        prop_assert!((&x12 - &lin).norm() <= 1e-10 * (x1.norm() + x2.norm()));
    }
}
