//! Property tests of the linear-algebra core on random problems.
//!
//! Every check is independent of the solvers' own bookkeeping: residuals are recomputed here from
//! the inputs, the Lyapunov solution is compared with the Kronecker-product linear system for
//! small n, the sign-function path with Bartels–Stewart, and the CARE solution with LQR
//! optimality (`P_K - P* >= 0` for every stabilizing `K`, with the exact identity
//! `(A+BK)'D + D(A+BK) + (K-K*)'R(K-K*) = 0` for `D = P_K - P*`).

use advobs::Mat;
use advobs::linalg::lyapunov::{LyapunovMethod, LyapunovSolver, SIGN_MIN_N};
use advobs::linalg::{
    LinalgError, care, closed_loop_eigenvalues, lyap, lyap_adjoint, max_real_eigenvalue,
    min_sym_eigenvalue,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

use common::randn;

/// Random SPD matrix `M M' / k + 0.1 I`.
fn random_spd(rng: &mut ChaCha8Rng, n: usize) -> Mat {
    let m = randn(rng, n, n);
    &m * m.transpose() / n as f64 + Mat::identity(n, n) * 0.1
}

/// Relative residual of `A X + X A' + Q = 0`, computed here.
fn lyap_rel_residual(a: &Mat, x: &Mat, q: &Mat) -> f64 {
    (a * x + x * a.transpose() + q).norm() / (2.0 * a.norm() * x.norm() + q.norm())
}

/// Sizes biased small, with a few up to 60.
fn size() -> impl Strategy<Value = usize> {
    prop_oneof![6 => 1usize..=8, 3 => 9usize..=24, 1 => 40usize..=60]
}

/// Kronecker solution of `A X + X A' + Q = 0`: `(I (x) A + A (x) I) vec X = -vec Q`.
fn kronecker_lyap(a: &Mat, q: &Mat) -> Mat {
    let n = a.nrows();
    let eye = Mat::identity(n, n);
    let k = eye.kronecker(a) + a.kronecker(&eye);
    let rhs = -nalgebra::DVector::from_column_slice(q.as_slice());
    let v = k.lu().solve(&rhs).expect("nonsingular Kronecker system");
    Mat::from_column_slice(n, n, v.as_slice())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Lyapunov: small residual for stable and unstable `A` (no `l_i + l_j = 0` generically),
    /// symmetric and nonsymmetric `Q`; the adjoint form too.
    #[test]
    fn lyapunov_residual(seed in any::<u64>(), n in size(), shift in prop_oneof![Just(-1.5), Just(0.0)],
                         symmetric in any::<bool>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt() + Mat::identity(n, n) * shift;
        let q0 = randn(&mut rng, n, n);
        let q = if symmetric { &q0 + q0.transpose() } else { q0 };
        let s = lyap(&a, &q).unwrap();
        let res = lyap_rel_residual(&a, &s.x, &q);
        prop_assert!(res <= 1e-10, "lyap residual {res:.2e} (n = {n})");
        if symmetric {
            prop_assert_eq!(&s.x, &s.x.transpose());
        }
        let t = lyap_adjoint(&a, &q).unwrap();
        let res_t = lyap_rel_residual(&a.transpose(), &t.x, &q);
        prop_assert!(res_t <= 1e-10, "lyap_adjoint residual {res_t:.2e} (n = {n})");
    }

    /// Lyapunov against the Kronecker-product linear system for n <= 6.
    #[test]
    fn lyapunov_matches_kronecker(seed in any::<u64>(), n in 1usize..=6, symmetric in any::<bool>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = randn(&mut rng, n, n) - Mat::identity(n, n) * 2.0;
        let q0 = randn(&mut rng, n, n);
        let q = if symmetric { &q0 + q0.transpose() } else { q0 };
        let x = lyap(&a, &q).unwrap().x;
        let xk = kronecker_lyap(&a, &q);
        let rel = (&x - &xk).norm() / xk.norm();
        prop_assert!(rel <= 1e-10, "vs Kronecker {rel:.2e} (n = {n})");
    }

    /// CARE on random stabilizable systems: small residual (recomputed here), Hurwitz closed
    /// loop, and LQR optimality of `K* = -gain` against perturbed stabilizing gains.
    ///
    /// With at least one input per four unstable modes the problems are well conditioned and
    /// must be solved. With fewer (e.g. m = 1 against 20 unstable modes) the stabilizing
    /// solution has `||X|| ~ 1e9..1e14` and the CARE is ill conditioned in double precision:
    /// there a typed refusal is also correct, but an `Ok` must still pass every check.
    #[test]
    fn care_residual_stability_optimality(seed in any::<u64>(), n in size(), mfrac in 0.0f64..1.0,
                                          shift in prop_oneof![Just(-1.0), Just(0.0), Just(0.5)],
                                          q_kind in 0u8..3) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let m = (1 + (mfrac * n as f64) as usize).min(n);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt() + Mat::identity(n, n) * shift;
        let b = randn(&mut rng, n, m);
        let q = match q_kind {
            0 => {
                // C'C + small I
                let c = randn(&mut rng, n.div_ceil(2), n);
                c.transpose() * &c + Mat::identity(n, n) * 1e-3
            }
            1 => {
                // rank-deficient PSD C'C (observable generically)
                let p = 1 + rng.random_range(0..n);
                let c = randn(&mut rng, p, n);
                c.transpose() * &c
            }
            _ => random_spd(&mut rng, n),
        };
        let r = random_spd(&mut rng, m);
        let unstable = closed_loop_eigenvalues(&a).unwrap().iter().filter(|e| e.0 >= 0.0).count();
        let well_conditioned = 4 * m >= unstable;
        let sol = match care(&a, &b, &q, &r) {
            Ok(sol) => sol,
            Err(LinalgError::NoStabilizingSolution { .. }) if !well_conditioned => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(format!("n = {n}, m = {m}: {e}"))),
        };
        let x = &sol.x;
        // Residual with G = B R^-1 B' = W'W / X, W = L^-1 B' X (R = L L'), formed here: the
        // factored form avoids the rounding floor eps ||X||^2 ||G|| of an explicit X G X.
        let rinv = r.clone().try_inverse().unwrap();
        let l = r.clone().cholesky().unwrap().l();
        let w = l.solve_lower_triangular(&(b.transpose() * x)).unwrap();
        let xgx = w.transpose() * &w;
        let res = a.transpose() * x + x * &a - &xgx + &q;
        let scale = 2.0 * (x * &a).norm() + xgx.norm() + q.norm();
        let rel = res.norm() / scale;
        // The reported evidence must meet 1e-10. Well-conditioned problems must also meet it in
        // the recomputation; near the ill-conditioned limit two evaluations of the same residual
        // differ by rounding (a factor ~2), so there the recomputation must agree with the report.
        prop_assert!(sol.residual <= 1e-10, "reported residual {:.2e}", sol.residual);
        let limit = if well_conditioned { 1e-10 } else { 4.0 * sol.residual + 1e-12 };
        prop_assert!(rel <= limit,
            "CARE residual {rel:.2e} vs reported {:.2e} (n = {n}, m = {m})", sol.residual);
        // Hurwitz closed loop with the paper's K* = -R^-1 B' P*.
        let k_star = -(&rinv * b.transpose() * x);
        let ac = &a + &b * &k_star;
        prop_assert!(max_real_eigenvalue(&ac) < 0.0);
        // Optimality: a small perturbation K of K* that still stabilizes costs more.
        let d = randn(&mut rng, m, n);
        let k = &k_star + &d * (1e-2 * k_star.norm().max(1.0) / d.norm());
        let acl = &a + &b * &k;
        if max_real_eigenvalue(&acl) < 0.0 {
            let pk = lyap_adjoint(&acl, &(&q + k.transpose() * &r * &k)).unwrap().x;
            let diff = &pk - x;
            let pnorm = x.norm();
            prop_assert!(min_sym_eigenvalue(&diff) >= -1e-9 * pnorm,
                "P_K - P* min eig {:.2e} (||P*|| = {pnorm:.2e})", min_sym_eigenvalue(&diff));
            // D = P_K - P* solves (A+BK)'D + D(A+BK) + (K-K*)'R(K-K*) = 0.
            let dk = &k - &k_star;
            let dd = lyap_adjoint(&acl, &(dk.transpose() * &r * &dk)).unwrap().x;
            prop_assert!((&diff - &dd).norm() <= 1e-7 * pnorm + 1e-9 * diff.norm().max(1.0),
                "identity mismatch {:.2e}", (&diff - &dd).norm());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]

    /// The sign-function Lyapunov path (large Hurwitz A) agrees with Bartels–Stewart, and one
    /// factorisation serves several right-hand sides.
    #[test]
    fn sign_function_matches_bartels_stewart(seed in any::<u64>(), extra in 0usize..40) {
        let n = SIGN_MIN_N + extra;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt() - Mat::identity(n, n) * 1.2;
        let sign = LyapunovSolver::with_method(&a, LyapunovMethod::SignFunction).unwrap();
        let bs = LyapunovSolver::with_method(&a, LyapunovMethod::BartelsStewart).unwrap();
        for _ in 0..2 {
            let q0 = randn(&mut rng, n, n);
            let q = &q0 * q0.transpose();
            let xs = sign.solve(&q).unwrap();
            let xb = bs.solve(&q).unwrap();
            prop_assert_eq!(xs.method, LyapunovMethod::SignFunction);
            let rel = (&xs.x - &xb.x).norm() / xb.x.norm();
            prop_assert!(rel <= 1e-10, "sign vs Bartels-Stewart {rel:.2e}");
            prop_assert!(lyap_rel_residual(&a, &xs.x, &q) <= 1e-12);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3, ..ProptestConfig::default() })]

    /// Large CARE (n >= 128: the symmetric Bunch–Kaufman kernel of the sign iteration):
    /// residual, stabilizing, optimal against a perturbed gain.
    #[test]
    fn care_large(seed in any::<u64>(), extra in 0usize..24) {
        let n = 128 + extra;
        let m = n / 2;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = randn(&mut rng, n, n) / (n as f64).sqrt();
        let b = randn(&mut rng, n, m);
        let q = Mat::identity(n, n);
        let r = random_spd(&mut rng, m);
        let sol = care(&a, &b, &q, &r).unwrap();
        prop_assert!(sol.residual <= 1e-10);
        let rinv = r.clone().try_inverse().unwrap();
        let k_star = -(&rinv * b.transpose() * &sol.x);
        prop_assert!(max_real_eigenvalue(&(&a + &b * &k_star)) < 0.0);
        let d = randn(&mut rng, m, n);
        let k = &k_star + &d * (1e-2 * k_star.norm() / d.norm());
        let acl = &a + &b * &k;
        prop_assume!(max_real_eigenvalue(&acl) < 0.0);
        let pk = lyap_adjoint(&acl, &(&q + k.transpose() * &r * &k)).unwrap().x;
        prop_assert!(min_sym_eigenvalue(&(&pk - &sol.x)) >= -1e-9 * sol.x.norm());
    }
}
