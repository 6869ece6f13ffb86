//! Shared by the integration tests (`mod common;`): the bundled examples, the random-problem
//! generator, the paper's printed values (re-exported from `advobs::paper`, which gives each its
//! provenance) and [`intuitive2`], an evaluation of the intuitive example that uses none of the
//! crate's solvers (2 x 2 Lyapunov equations solved as 3 x 3 linear systems), with the
//! brute-force search over the gain that is the source of `paper::BRUTE_FORCE_T_01`.
//!
//! Every test binary compiles this module and uses a part of it.
#![allow(dead_code)]

pub use advobs::paper;

use advobs::Mat;
use advobs::lqr::{Lqr, lqr_for};
use advobs::model::Problem;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::PathBuf;

/// The repository's root (where `examples/` and `tests/data/` are).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A problem file of the repository, by its path from the root (`examples/intuitive.toml`).
pub fn problem(rel: &str) -> Problem {
    Problem::load(&root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// A bundled example by name (`intuitive`, `admire`).
pub fn example(name: &str) -> Problem {
    problem(&format!("examples/{name}.toml"))
}

/// A problem file and its nominal LQR design.
pub fn load(rel: &str) -> (Problem, Lqr) {
    let p = problem(rel);
    let l = lqr_for(&p).unwrap_or_else(|e| panic!("{rel}: LQR: {e}"));
    (p, l)
}

/// A random stabilizable system: `A = randn(n, n) / sqrt(n)`, `m = p = max(1, n / 2)`, `B` with
/// standard normal entries, `C` = the first `p` states, `Q = R = V = I`; all draws from
/// `ChaCha8Rng::seed_from_u64(seed)`, `A` first (the family of `benches/problem1.rs`).
pub fn random_problem(n: usize, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (m, p) = ((n / 2).max(1), (n / 2).max(1));
    let s = 1.0 / (n as f64).sqrt();
    let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
    let a = Mat::from_fn(n, n, |_, _| s * g());
    let b = Mat::from_fn(n, m, |_, _| g());
    let c = Mat::from_fn(p, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let eye = |k| Mat::identity(k, k);
    Problem::new(None, a, b, c, eye(n), eye(m), eye(n), Default::default()).expect("problem")
}

/// An `r x c` matrix of standard normal draws from `rng`, row-major order of `Mat::from_fn`
/// (`rand_distr::StandardNormal`; used by `tests/bounds.rs`, `dare_props.rs`, `linalg_props.rs`).
pub fn randn(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat {
    Mat::from_fn(r, c, |_, _| StandardNormal.sample(rng))
}

/// A random symmetric positive definite matrix `L L' / n + shift I`, `L = randn(n, n)`.
pub fn spd(rng: &mut ChaCha8Rng, n: usize, shift: f64) -> Mat {
    let l = randn(rng, n, n);
    advobs::linalg::symmetrize(&(&l * l.transpose() / n as f64 + Mat::identity(n, n) * shift))
}

/// One of the paper's printed 2 x 2 matrices ([`paper::CLOSED_LOOP_STAR`], ...) as a [`Mat`].
pub fn paper_matrix(m: &[[f64; 2]; 2]) -> Mat {
    Mat::from_fn(2, 2, |i, j| m[i][j])
}

/// `max |a - b|` over the entries.
pub fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
    (a - b).abs().max()
}

/// The intuitive example (Section V-A) evaluated from scratch: `A = [[0, 1], [0, 0]]`,
/// `B = [1, 1]'`, `C = [1, 0]`, `Q = 0.2 I`, `R = 1`, `V = I` (from [`paper`]). Every Lyapunov
/// equation `M'X + XM + Q = 0` is three linear equations in `x11, x12, x22`; `K*` comes from
/// Kleinman's iteration on them. Nothing here calls the crate's solvers, so it is an independent
/// check of them.
pub mod intuitive2 {
    use super::paper;
    use nalgebra::{Matrix1x2, Matrix2, Matrix3, RowVector2, Vector3};

    /// A gain `K = [k1 k2]` (paper convention `u = K x`).
    pub type Gain = RowVector2<f64>;

    /// `A + BK`.
    pub fn closed_loop(k: &Gain) -> Matrix2<f64> {
        let a = Matrix2::new(
            paper::INTUITIVE_A[0][0],
            paper::INTUITIVE_A[0][1],
            paper::INTUITIVE_A[1][0],
            paper::INTUITIVE_A[1][1],
        );
        let b = nalgebra::Vector2::new(paper::INTUITIVE_B[0], paper::INTUITIVE_B[1]);
        a + b * k
    }

    /// `true` when both eigenvalues of `m` have negative real parts (trace < 0 < determinant).
    pub fn hurwitz(m: &Matrix2<f64>) -> bool {
        m.trace() < 0.0 && m.determinant() > 0.0
    }

    /// The symmetric `X` with `M'X + XM + Q = 0` (`Q` symmetric, `M` Hurwitz).
    pub fn lyap(m: &Matrix2<f64>, q: &Matrix2<f64>) -> Option<Matrix2<f64>> {
        let (m11, m12, m21, m22) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        #[rustfmt::skip]
        let lhs = Matrix3::new(
            2.0 * m11, 2.0 * m21, 0.0,
            m12, m11 + m22, m21,
            0.0, 2.0 * m12, 2.0 * m22,
        );
        let x = lhs
            .lu()
            .solve(&Vector3::new(-q[(0, 0)], -q[(0, 1)], -q[(1, 1)]))?;
        Some(Matrix2::new(x[0], x[1], x[1], x[2]))
    }

    fn weights() -> (Matrix2<f64>, f64) {
        (Matrix2::identity() * paper::INTUITIVE_Q, 1.0)
    }

    /// The cost matrix `P(K)`: `(A+BK)'P + P(A+BK) + Q + K'RK = 0`; `None` if `K` does not
    /// stabilise.
    pub fn cost_matrix(k: &Gain) -> Option<Matrix2<f64>> {
        let m = closed_loop(k);
        if !hurwitz(&m) {
            return None;
        }
        let (q, r) = weights();
        lyap(&m, &(q + k.transpose() * k * r))
    }

    /// `K* = -R^-1 B'P*` by Kleinman's iteration from the stabilising `K0 = [-1 -1]`.
    pub fn k_star() -> Gain {
        let b = Matrix1x2::new(paper::INTUITIVE_B[0], paper::INTUITIVE_B[1]);
        let (_, r) = weights();
        let mut k = Gain::new(-1.0, -1.0);
        for _ in 0..50 {
            let p = cost_matrix(&k).expect("Kleinman's iterates stabilise");
            k = -(b * p) / r;
        }
        k
    }

    /// Problem 2's objective `T(K) = tr(W_eps^-1 V^-1)` (`V = I`) and the excess
    /// `tr((P(K) - P*) V)`, or `None` if `K` does not stabilise.
    pub fn evaluate(k: &Gain, j_star: f64, eps: f64) -> Option<(f64, f64)> {
        let m = closed_loop(k);
        let p = cost_matrix(k)?;
        let c = nalgebra::Vector2::new(paper::INTUITIVE_C[0], paper::INTUITIVE_C[1]);
        let w_eps = lyap(&m, &(c * c.transpose() + Matrix2::identity() * eps))?;
        let t = w_eps.try_inverse()?.trace();
        Some((t, p.trace() - j_star))
    }

    /// The result of [`brute_force_problem2`].
    #[derive(Debug, Clone)]
    pub struct BruteForce {
        /// The optimum `T`.
        pub t: f64,
        /// The optimal gain.
        pub k: Gain,
        /// Its excess (on the boundary: `lambda` to bisection precision).
        pub excess: f64,
        /// The best `T` of the polar grid over the feasible set (interior and boundary).
        pub grid_best: f64,
        /// The best interior grid point after a local pattern search inside the feasible set.
        pub interior_refined: f64,
    }

    /// Problem 2 on the intuitive example by brute force over the whole gain space
    /// `K = K* + r (cos th, sin th)` with `tr((P - P*) V) <= lambda`:
    ///
    /// 1. along each of 720 directions `th`, the boundary radius `r(th)` (excess = `lambda`) by
    ///    bisection (the feasible set is star-shaped about `K*`: checked by step 3), and `T` there;
    ///    the best direction refined by golden-section search;
    /// 2. a polar grid of 720 directions x 400 radii `rho r(th)`, `rho` in `(0, 1]`, over the
    ///    feasible set;
    /// 3. the best interior grid point refined by a pattern search that stays feasible; neither
    ///    may beat step 1's boundary optimum.
    pub fn brute_force_problem2(lambda: f64, eps: f64) -> BruteForce {
        let ks = k_star();
        let j_star = cost_matrix(&ks).expect("K* stabilises").trace();
        let at = |th: f64, r: f64| ks + Gain::new(th.cos(), th.sin()) * r;
        let feasible = |k: &Gain| matches!(evaluate(k, j_star, eps), Some((_, e)) if e <= lambda);
        let radius = |th: f64| {
            let mut hi = 0.01;
            while feasible(&at(th, hi)) {
                hi *= 2.0;
            }
            let mut lo = 0.0;
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if feasible(&at(th, mid)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        let t_at = |k: &Gain| evaluate(k, j_star, eps).map_or(f64::NEG_INFINITY, |(t, _)| t);
        let on_boundary = |th: f64| t_at(&at(th, radius(th)));
        // 1. The boundary.
        let n = 720;
        let two_pi = 2.0 * std::f64::consts::PI;
        let radii: Vec<f64> = (0..n)
            .map(|i| radius(two_pi * i as f64 / n as f64))
            .collect();
        let (i_best, _) = radii
            .iter()
            .enumerate()
            .map(|(i, &r)| (i, t_at(&at(two_pi * i as f64 / n as f64, r))))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        let h = two_pi / n as f64;
        let (mut a, mut b) = (h * i_best as f64 - h, h * i_best as f64 + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let c = b - g * (b - a);
            let d = a + g * (b - a);
            if on_boundary(c) > on_boundary(d) {
                b = d;
            } else {
                a = c;
            }
        }
        let th = 0.5 * (a + b);
        let k = at(th, radius(th));
        let (t, excess) = evaluate(&k, j_star, eps).expect("the boundary point stabilises");
        // 2. The polar grid over the feasible set.
        let mut grid_best = f64::NEG_INFINITY;
        let mut interior = (f64::NEG_INFINITY, ks);
        let m = 400;
        for (i, &r) in radii.iter().enumerate() {
            let th = two_pi * i as f64 / n as f64;
            for j in 1..=m {
                let kk = at(th, r * j as f64 / m as f64);
                if let Some((tt, e)) = evaluate(&kk, j_star, eps) {
                    assert!(
                        e <= lambda * (1.0 + 1e-9),
                        "star-shapedness: {e} > {lambda}"
                    );
                    grid_best = grid_best.max(tt);
                    if j < m && tt > interior.0 {
                        interior = (tt, kk);
                    }
                }
            }
        }
        // 3. A feasible pattern search from the best interior grid point.
        let (mut best, mut kk) = interior;
        let mut step = 0.01;
        while step > 1e-12 {
            let mut moved = false;
            for d in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                let cand = kk + Gain::new(d.0, d.1) * step;
                if feasible(&cand) && t_at(&cand) > best {
                    (best, kk) = (t_at(&cand), cand);
                    moved = true;
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        BruteForce {
            t,
            k,
            excess,
            grid_best,
            interior_refined: best,
        }
    }
}
