//! Property tests of the DARE solver on random systems: every `Ok` is certified by checks
//! recomputed here (gain, scaled residual, closed-loop spectral radius from the eigenvalues,
//! and the DLQR optimality identity `J(K) - J* = tr(S_K K~'R^K~) >= 0` for a perturbed gain);
//! generic random systems (controllable with probability 1) must be solved; a typed error is
//! the only other outcome allowed.

use advobs::Mat;
use advobs::linalg::{DareSettings, LinalgError, closed_loop_eigenvalues, dare_with};
use proptest::prelude::*;
use rand::SeedableRng;

mod common;

use common::randn;

struct Sys {
    a: Mat,
    b: Mat,
    q: Mat,
    r: Mat,
    s: Mat,
}

fn system(n: usize, m: usize, seed: u64, rho: f64, scale: f64, singular_r: bool) -> Sys {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let a0 = randn(&mut rng, n, n);
    let r0 = advobs::metrics::spectral_radius(&a0).max(1e-12);
    let a = a0 * (rho / r0);
    let b = randn(&mut rng, n, m);
    // Weight [[Q, S], [S', R]] = L L' >= 0; a singular R keeps only rank m - 1 of it.
    let l = randn(&mut rng, n + m, n + m);
    let mut w = &l * l.transpose() / (n + m) as f64;
    if singular_r {
        // Zero the last row/column of the R block (R singular, S's last column 0).
        for i in 0..n + m {
            w[(n + m - 1, i)] = 0.0;
            w[(i, n + m - 1)] = 0.0;
        }
    }
    let w = w * scale;
    Sys {
        q: w.view((0, 0), (n, n)).into_owned(),
        s: w.view((0, n), (n, m)).into_owned(),
        r: w.view((n, n), (m, m)).into_owned(),
        a,
        b,
    }
}

fn check(sys: &Sys) -> Result<(), TestCaseError> {
    let Sys { a, b, q, r, s } = sys;
    let d = match dare_with(a, b, q, r, Some(s), &DareSettings::default()) {
        Ok(d) => d,
        Err(e @ (LinalgError::NoStabilizingSolution { .. } | LinalgError::NotConverged { .. })) => {
            return Err(TestCaseError::fail(format!("generic system refused: {e}")));
        }
        Err(e) => return Err(TestCaseError::fail(format!("unexpected error {e:?}"))),
    };
    let x = &d.x;
    let rx = r + b.transpose() * x * b;
    let f = b.transpose() * x * a + s.transpose();
    let k = rx.clone().lu().solve(&f).expect("R + B'XB invertible");
    prop_assert!((&k - &d.gain).norm() <= 1e-7 * k.norm().max(1.0));
    let axa = a.transpose() * x * a;
    let fk = f.transpose() * &k;
    let res = &axa - x - &fk + q;
    let rel = res.norm() / (axa.norm() + x.norm() + fk.norm() + q.norm());
    prop_assert!(rel < 1e-11, "residual {rel:.1e}");
    let ev = closed_loop_eigenvalues(&(a - b * &k)).expect("eigenvalues");
    let rho = ev.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max);
    prop_assert!(rho < 1.0, "radius {rho}");
    prop_assert!(d.error_estimate < 1e-6, "estimate {:.1e}", d.error_estimate);
    // Optimality (identity I2 of docs/discrete-time.md): a perturbed stabilizing gain costs
    // more, by tr(S_K K~' R^ K~) with R^ = R + B'XB.
    let n = a.nrows();
    let kstar = -&d.gain;
    let kt = Mat::from_fn(kstar.nrows(), n, |i, j| {
        1e-3 * ((i * 7 + j * 3) % 5) as f64 - 2e-3
    });
    let kp = &kstar + &kt;
    let mp = a + b * &kp;
    if advobs::metrics::spectral_radius(&mp) < 1.0 {
        let v = Mat::identity(n, n);
        let p_k = advobs::metrics::discrete_cost_matrix(&mp, &kp, q, r, Some(s))
            .unwrap()
            .x;
        let s_k = advobs::linalg::stein(&mp, &v).unwrap().x;
        let excess = (&p_k - x).trace();
        let predicted = (&s_k * kt.transpose() * &rx * &kt).trace();
        // `excess` is a difference of traces (cancellation ~ eps ||P_K|| n / (1 - rho^2)).
        let tol = 1e-6 * predicted.abs() + 1e-11 * p_k.norm() * (n as f64) / (1.0 - rho * rho);
        prop_assert!(
            predicted >= 0.0 && (excess - predicted).abs() <= tol,
            "excess {excess:.3e} vs {predicted:.3e} (tol {tol:.1e})"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_systems_are_solved_and_certified(
        n in 1usize..7,
        m_frac in 0.0f64..1.0,
        seed in any::<u64>(),
        rho in prop::sample::select(vec![0.3, 0.9, 1.0, 1.2, 2.5]),
        scale in prop::sample::select(vec![1e-8, 1.0, 1e8]),
        singular_r in any::<bool>(),
    ) {
        let m = 1 + ((n as f64 * m_frac) as usize).min(n - 1);
        // A singular R needs B'XB to make R + B'XB invertible: keep it to m >= 1 columns of a
        // generic B (full column rank when m <= n).
        let sys = system(n, m, seed, rho, scale, singular_r);
        check(&sys)?;
    }
}
