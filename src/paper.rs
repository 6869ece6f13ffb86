//! The paper's printed values and the reference optima the reproduction is checked against, each
//! with its provenance.
//!
//! "TeX line N" is a line of the bundled source `adversarial-observability.tex` (the project's
//! copy of Fotiadis & Topcu, *Adversarial Observability and Performance Trade-offs in Optimal
//! Control*; the numbering of equations and results is in `docs/equations.md`). Values computed
//! here rather than printed in the paper (the brute-force optima) name the test that computes
//! them from scratch, independently of every design method of this crate.
//!
//! The engines ([`crate::reproduce`], the CLI's defaults) and the tests read these constants from
//! here; nothing else in the crate spells them out.

// ---------------------------------------------------------------------------------------------
// Section V-A: the intuitive example
// ---------------------------------------------------------------------------------------------

/// The intuitive example's `A` (TeX line 573; `examples/intuitive.toml`).
pub const INTUITIVE_A: [[f64; 2]; 2] = [[0.0, 1.0], [0.0, 0.0]];
/// The intuitive example's `B` (TeX line 573).
pub const INTUITIVE_B: [f64; 2] = [1.0, 1.0];
/// The adversary's `C = [1 0]` (TeX line 573).
pub const INTUITIVE_C: [f64; 2] = [1.0, 0.0];
/// `Q = 0.2 I` (TeX line 584; `R = 1`, `V = I`).
pub const INTUITIVE_Q: f64 = 0.2;
/// Problem 2's regularisation `epsilon = 1e-4` on the intuitive example (TeX line 584).
pub const INTUITIVE_EPSILON: f64 = 1e-4;
/// Algorithm 2's tolerance `delta = 1e-3` on the intuitive example (TeX line 584).
pub const INTUITIVE_DELTA: f64 = 1e-3;

/// The paper's `A + B K*` on the intuitive example (TeX lines 590–591).
pub const CLOSED_LOOP_STAR: [[f64; 2]; 2] = [[-0.4472, 0.3095], [-0.4472, -0.6905]];
/// The paper's `A + B K_hat` from Algorithm 2 at `lambda = 0.01` (TeX line 586).
pub const CLOSED_LOOP_001: [[f64; 2]; 2] = [[-0.4873, 0.1905], [-0.4873, -0.8095]];
/// The paper's `A + B K_hat` from Algorithm 2 at `lambda = 0.1` (TeX line 586).
pub const CLOSED_LOOP_01: [[f64; 2]; 2] = [[-0.8572, -0.0018], [-0.8572, -1.0018]];
/// Tolerance of a comparison with the paper's matrices: they are printed to 4 decimals, so a
/// correctly rounded entry is within `5e-5`; `5e-4` also allows for the paper's solver (CVX)
/// stopping at its own tolerance.
pub const MATRIX_TOLERANCE: f64 = 5e-4;

/// Problem 2's optimum `T = tr(W_eps^-1 V^-1)` on the intuitive example at `lambda = 0.1`,
/// `eps = 1e-4`: the maximum over the whole 2-dimensional gain space `K = [k1 k2]` subject to
/// `tr((P - P*) V) <= lambda`, by brute force (a scan of the constraint boundary in 720
/// directions from `K*`, golden-section refinement, and a 201 x 201 grid of the feasible box
/// that must not beat it), with the Lyapunov and Riccati equations solved in closed form for
/// 2 x 2 matrices; no design method of this crate is involved. Computed by
/// `tests/brute_force.rs` (`problem2_lambda_01`), which asserts this value to its printed
/// precision.
pub const BRUTE_FORCE_T_01: f64 = 20003.9;
/// The same optimum at `lambda = 0.01` (`tests/brute_force.rs`, `problem2_lambda_001`).
pub const BRUTE_FORCE_T_001: f64 = 83.815;

// ---------------------------------------------------------------------------------------------
// Section V-B: ADMIRE, Table I, Figures 3 and 4
// ---------------------------------------------------------------------------------------------

/// The states the adversary measures on ADMIRE, 1-based: the first, third and fifth (TeX line
/// 599).
pub const ADMIRE_SENSED_STATES: [usize; 3] = [1, 3, 5];
/// The trade-off on ADMIRE, `lambda = 1` (TeX line 641).
pub const ADMIRE_LAMBDA: f64 = 1.0;
/// Problem 2's regularisation on ADMIRE, `epsilon = 1e-5` (TeX line 641).
pub const ADMIRE_EPSILON: f64 = 1e-5;
/// Algorithm 2's tolerance on ADMIRE, `delta = 10` ("scaled according to this setup's cost
/// function", TeX line 641).
pub const ADMIRE_DELTA: f64 = 10.0;
/// The weight `R = 10 I_7` on ADMIRE (TeX line 641; `Q = I_5`, `V = I_5`).
pub const ADMIRE_R: f64 = 10.0;

/// One row of the paper's Table I: a label and `tr(W)`, `tr(W^-1)`, `lambda_1 .. lambda_5`.
pub type TableIRow = (&'static str, [f64; 7]);

/// The paper's Table I (TeX lines 633–635, its own ADMIRE model, which it does not print): rows
/// Nominal `K*`, Algorithm 1, Algorithm 2; columns `tr(W)`, `tr(W^-1)`, the eigenvalues
/// `lambda_1 >= .. >= lambda_5` of `W`. (`tests/data/admire.json` keeps a copy under
/// `paper_table_I`.)
pub const TABLE_I: [TableIRow; 3] = [
    (
        "Nominal K*",
        [13.82, 558.0, 9.79, 3.63, 0.341, 0.0709, 0.0018],
    ),
    ("Alg. 1", [11.01, 598.0, 9.34, 1.28, 0.331, 0.0520, 0.0018]),
    (
        "Alg. 2",
        [13.80, 31504.0, 9.78, 3.60, 0.351, 0.0707, 0.00003],
    ),
];

/// The adversary's Luenberger observer poles for Figure 4 (TeX line 680).
pub const OBSERVER_POLES: [f64; 5] = [-15.0, -5.0, -2.0, -2.0, -1.0];
/// Sinusoids per sensor in the adversary's noise (TeX line 680).
pub const NOISE_SINUSOIDS: usize = 5;
/// Amplitude of each sinusoid of the noise (TeX line 680: "magnitudes equal to 0.01").
pub const NOISE_MAGNITUDE: f64 = 0.01;
/// Largest noise frequency in cycles per unit time (TeX line 680: "frequencies between 0 to
/// 1/(2 pi)").
pub const NOISE_MAX_FREQUENCY: f64 = 1.0 / (2.0 * std::f64::consts::PI);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_intuitive_example_is_the_papers() {
        let p = crate::model::Problem::from_toml_str(
            include_str!("../examples/intuitive.toml"),
            "intuitive",
        )
        .unwrap();
        let eye = crate::Mat::identity(2, 2);
        assert_eq!(p.a, crate::Mat::from_fn(2, 2, |i, j| INTUITIVE_A[i][j]));
        assert_eq!(p.b, crate::Mat::from_column_slice(2, 1, &INTUITIVE_B));
        assert_eq!(p.c, crate::Mat::from_row_slice(1, 2, &INTUITIVE_C));
        assert_eq!(p.q, &eye * INTUITIVE_Q);
        assert_eq!(p.v, eye);
        assert_eq!(p.r[(0, 0)], 1.0);
        assert_eq!(p.design.epsilon, Some(INTUITIVE_EPSILON));
        assert_eq!(p.design.delta, Some(INTUITIVE_DELTA));
    }

    #[test]
    fn the_bundled_admire_example_has_the_papers_settings() {
        let p =
            crate::model::Problem::from_toml_str(include_str!("../examples/admire.toml"), "admire")
                .unwrap();
        assert_eq!((p.n(), p.m(), p.c.nrows()), (5, 7, 3));
        for (row, &state) in ADMIRE_SENSED_STATES.iter().enumerate() {
            for j in 0..5 {
                assert_eq!(p.c[(row, j)], if j + 1 == state { 1.0 } else { 0.0 });
            }
        }
        assert_eq!(p.r, crate::Mat::identity(7, 7) * ADMIRE_R);
        assert_eq!(p.q, crate::Mat::identity(5, 5));
        assert_eq!(p.design.lambda, Some(ADMIRE_LAMBDA));
        assert_eq!(p.design.epsilon, Some(ADMIRE_EPSILON));
        assert_eq!(p.design.delta, Some(ADMIRE_DELTA));
        assert_eq!(
            p.simulation.observer_poles.as_deref(),
            Some(&OBSERVER_POLES[..])
        );
    }

    #[test]
    fn the_default_noise_is_the_papers() {
        let d = crate::adversary::NoiseSettings::default();
        assert_eq!(d.count, NOISE_SINUSOIDS);
        assert_eq!(d.magnitude, NOISE_MAGNITUDE);
        assert_eq!(d.max_freq_hz, NOISE_MAX_FREQUENCY);
    }
}
