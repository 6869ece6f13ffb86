//! The trade-off limits of Section III: Lemma 1 (`||K - K*|| <= f(lambda)`), Theorem 2 (lower
//! bounds on the values of Problems 1 and 2), Proposition 1 (a global bound for Problem 2) and
//! Proposition 3 (certificates against every subset of the adversary's sensors).
//!
//! Notation: `A* = A + B K*` (paper convention `u = K x`, `K* = -R^-1 B' P*`), norms are spectral
//! norms, `lambda_min` is the smallest eigenvalue, `kappa(V) = ||V|| ||V^-1||`,
//! `T = tr(W_eps^-1 V^-1) = -J_2` is Problem 2's objective written as a positive number, and
//! `J_1 = tr(W V)` is Problem 1's. Every bound of Lemma 1, Theorem 2 and Proposition 1 holds for
//! **every** stabilizing `K` with `tr((P - P*) V) <= lambda`, not only for the optimisers: the
//! proofs use nothing else. So `T(K) <= bound` and `tr(W_K V) >= bound` can be checked on any
//! feasible gain.
//!
//! [`Bounds::new`] computes the `lambda`-independent constants once (five Lyapunov solves);
//! the per-`lambda` bounds ([`Bounds::at`]) are a few flops each.
//!
//! # Theorem 2, item 2: statement versus proof
//!
//! The statement (eq. trade2) has `a = 2 kappa(V) f ||V|| ||B|| ||U*|| tr(W_eps^0) tr((W_eps^0)^-1)`,
//! the proof's last step (eq. th1end1 combined with th1end2) has `tr((W_eps^0)^-1 V^-1)` in place
//! of `tr((W_eps^0)^-1)` (both carry the `||V||` factor, which enters through
//! `tr(W_eps^-1) <= ||V|| tr(W_eps^-1 V^-1)`). The two agree when `V = I` (both of the paper's
//! examples). Checking the proof step by step: `|tr((W^0)^-1 X W^-1 V^-1)| <= tr((W^0)^-1)
//! ||X W^-1|| ||V^-1|| <= kappa(V) T0 ||X W^-1||` (with `tr(M) <= ||V|| tr(M V^-1)` for
//! `M >= 0`), `||X|| <= 2 f ||B|| ||W_eps|| ||U*||`, `||W_eps|| ||W_eps^-1|| <= tr(W_eps)
//! tr(W_eps^-1)`, `tr(W_eps^-1) <= ||V|| T` and `tr(W_eps) <= tr(W_eps^0) / b`; regrouping
//! `T <= T0 + (a / b) T` gives `T <= T0 / (1 - a / b)` with
//! **`a = 2 kappa(V) f ||V|| ||B|| ||U*|| tr(W_eps^0) T0`, `T0 = tr((W_eps^0)^-1 V^-1)`**, which is
//! what this module uses. The statement's factor is not a valid replacement in general: when
//! `tr((W_eps^0)^-1) < tr((W_eps^0)^-1 V^-1)` (e.g. `V = I/2`) it gives a smaller `a` and a bound
//! that the proof does not support. The statement's factor is reported separately
//! ([`Bounds::theorem2_alpha_statement`]) for comparison only.

use crate::Mat;
use crate::design::{DesignResult, Objective};
use crate::linalg::{self, LinalgError};
use crate::lqr::Lqr;
use crate::metrics::{self, AnalysisError};
use crate::model::{ModelError, Problem};
use crate::verdict::{Reason, Verdict};
use serde::Serialize;

mod robustness;
pub use robustness::{Certificate, SensorSetMetrics, SubsetCheck, certify, nonempty_subsets};

/// Relative slack allowed when checking a bound on a designed gain (the solvers' tolerance).
pub const BOUND_TOLERANCE: f64 = 1e-7;

/// Relative tolerance of Proposition 3's comparisons in [`certify`] (rounding of the Gramians).
pub const CERTIFY_TOLERANCE: f64 = 1e-9;

/// Most sensor subsets [`nonempty_subsets`] lists for a certificate by default.
pub const MAX_SUBSETS: usize = 100_000;

/// Errors of the bounds layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundsError {
    /// A matrix equation could not be solved.
    #[error(transparent)]
    Linalg(#[from] LinalgError),
    /// A gain could not be analysed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A sensor subset is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A parameter is out of range.
    #[error("{name} must be a positive finite number, got {value}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A quantity the bounds need is degenerate (e.g. a singular matrix).
    #[error("{0}")]
    Degenerate(String),
}

/// `Z*`, `S*`, `U*` of Section III-A, with the largest relative residual of the three solves.
#[derive(Debug, Clone)]
pub struct NominalLyapunov {
    /// `Z*`: `(A+BK*) Z* + Z* (A+BK*)' + V = 0` (eq. ZLE).
    pub z: Mat,
    /// `S*`: `(A+BK*) S* + S* (A+BK*)' + I = 0` (eq. SLE).
    pub s: Mat,
    /// `U*`: `(A+BK*)' U* + U* (A+BK*) + I = 0`.
    pub u: Mat,
    /// Largest relative residual of the three Lyapunov solves.
    pub residual: f64,
}

/// Solve the three Lyapunov equations at the start of Section III-A for `A* = A + B K*`:
/// `A* Z* + Z* A*' + V = 0`, `A* S* + S* A*' + I = 0`, `A*' U* + U* A* + I = 0` (for a discrete
/// plant their Stein twins `Z* = A* Z* A*' + V`, `S* = A* S* A*' + I`, `U* = A*' U* A* + I`).
pub fn nominal_lyapunov(problem: &Problem, nominal: &Lqr) -> Result<NominalLyapunov, BoundsError> {
    let n = problem.n();
    let m = metrics::closed_loop(&problem.a, &problem.b, &nominal.k);
    let eye = Mat::identity(n, n);
    if problem.is_discrete() {
        // Z* = M* Z* M*' + V, S* = M* S* M*' + I, U* = M*' U* M* + I (docs/discrete-time.md (c)).
        let (fwd, adj) = linalg::SteinSolver::pair(&m)?;
        let z = fwd.solve(&problem.v)?;
        let s = fwd.solve(&eye)?;
        let u = adj.solve(&eye)?;
        return Ok(NominalLyapunov {
            residual: z.residual.max(s.residual).max(u.residual),
            z: linalg::symmetrize(&z.x),
            s: linalg::symmetrize(&s.x),
            u: linalg::symmetrize(&u.x),
        });
    }
    let z = linalg::lyap(&m, &problem.v)?;
    let s = linalg::lyap(&m, &eye)?;
    let u = linalg::lyap_adjoint(&m, &eye)?;
    let residual = z.residual.max(s.residual).max(u.residual);
    Ok(NominalLyapunov {
        z: linalg::symmetrize(&z.x),
        s: linalg::symmetrize(&s.x),
        u: linalg::symmetrize(&u.x),
        residual,
    })
}

/// The constants of Lemma 1, Theorem 2 and Proposition 1, computed once per problem and `epsilon`.
/// Serialised field names are a public interface (the JSON of `advobs bounds` / `advobs sweep`).
#[derive(Debug, Clone, Serialize)]
pub struct Bounds {
    /// Regularisation `epsilon` of Problem 2 used for `W_eps^0`, `T0` and Proposition 1.
    pub epsilon: f64,
    /// `||Z*||`.
    #[serde(rename = "norm_Zstar")]
    pub norm_zstar: f64,
    /// `tr(Z*)`.
    #[serde(rename = "trace_Zstar")]
    pub trace_zstar: f64,
    /// `lambda_min(Z*)`.
    #[serde(rename = "min_eig_Zstar")]
    pub min_eig_zstar: f64,
    /// `||U*||`.
    #[serde(rename = "norm_Ustar")]
    pub norm_ustar: f64,
    /// `tr(S*)`.
    #[serde(rename = "trace_Sstar")]
    pub trace_sstar: f64,
    /// `||B||`.
    #[serde(rename = "norm_B")]
    pub norm_b: f64,
    /// `lambda_min(R)`.
    #[serde(rename = "min_eig_R")]
    pub min_eig_r: f64,
    /// `||V||`.
    #[serde(rename = "norm_V")]
    pub norm_v: f64,
    /// `||V^-1||`.
    #[serde(rename = "norm_Vinv")]
    pub norm_vinv: f64,
    /// `kappa(V) = ||V|| ||V^-1||`.
    #[serde(rename = "kappa_V")]
    pub kappa_v: f64,
    /// `tr(V^-1)`.
    #[serde(rename = "trace_Vinv")]
    pub trace_vinv: f64,
    /// `||A + B K*||`.
    #[serde(rename = "norm_closed_loop_star")]
    pub norm_closed_loop_star: f64,
    /// `tr(W_eps^0)`, `W_eps^0` the regularised Gramian at `K = K*`.
    #[serde(rename = "trace_Weps0")]
    pub trace_weps0: f64,
    /// `tr((W_eps^0)^-1)` (the statement's factor in Theorem 2, item 2).
    #[serde(rename = "trace_Weps0_inv")]
    pub trace_weps0_inv: f64,
    /// `J_1(0) = tr(W^0 V)`, `W^0` the Gramian at `K = K*`.
    #[serde(rename = "J1_0")]
    pub j1_0: f64,
    /// `T0 = T(0) = tr((W_eps^0)^-1 V^-1) = -J_2(0)`.
    #[serde(rename = "T0")]
    pub t0: f64,
    /// `tr((W^0)^-1 V^-1)` (unregularised; `None` when `W^0` is singular).
    #[serde(rename = "trace_W0inv_Vinv")]
    pub trace_w0inv_vinv: Option<f64>,
    /// Theorem 2, item 2: `a(lambda) = theorem2_alpha * f(lambda)`, with
    /// `theorem2_alpha = 2 kappa(V) ||V|| ||B|| ||U*|| tr(W_eps^0) T0` (the proof's, valid, factor).
    pub theorem2_alpha: f64,
    /// The statement's version, `2 kappa(V) ||V|| ||B|| ||U*|| tr(W_eps^0) tr((W_eps^0)^-1)`, for
    /// comparison only (see the module docs: not used in any bound).
    pub theorem2_alpha_statement: f64,
    /// Theorem 2, item 2: `b(lambda) = 1 - theorem2_beta * f(lambda)`, `theorem2_beta = 2 tr(S*) ||B||`.
    pub theorem2_beta: f64,
    /// `f* = 1 / (alpha + beta)`: the item-2 bound is finite exactly while `f(lambda) < f*`.
    pub f_star: f64,
    /// `lambda*` of Theorem 2, item 2: `f(lambda*) = f*` (where `a = b`); the bound is finite for
    /// `lambda < lambda*`.
    pub lambda_star: f64,
    /// Largest relative residual of the Lyapunov solves behind the constants.
    pub lyapunov_residual: f64,
    /// The time domain of the constants (for a discrete plant the `theorem2_alpha` and
    /// `theorem2_beta` multiply `h(lambda)`, see [`DiscreteConstants`]).
    pub time_domain: crate::model::TimeDomain,
    /// The extra constants of the discrete-time bounds (absent in continuous time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discrete: Option<DiscreteConstants>,
}

/// The constants of the discrete-time Lemma 1d, Theorem 2d and Proposition 1d
/// (`docs/discrete-time.md` (c)). With `M* = A + BK*`, `R^ = R + B'P*B` and `Z*`, `S*`, `U*`
/// the Stein solutions of [`nominal_lyapunov`]:
///
/// - Lemma 1d: `||K - K*|| <= f(lambda) = min(f_s, f_p)`,
///   `f_s = sqrt(lambda / (lambda_min(V) lambda_min(R^)))` (from (I2) and `S_K >= V`),
///   `f_p = (a lambda + sqrt(a^2 lambda^2 + q lambda)) / q`, `a = ||Z* M*'|| ||V^-1|| ||B||`,
///   `q = lambda_min(Z*) lambda_min(R^)` (the paper's argument, `R^` for `R`);
/// - Theorem 2d, item 1: `J_1 >= tr(W^0 V) / (1 + 2 tr(Z*) ||M*|| ||B|| ||V^-1|| f)`;
/// - Theorem 2d, item 2: with `h = ||B|| f (2 ||M*|| + ||B|| f)`, `a = theorem2_alpha h`
///   (`theorem2_alpha = kappa(V) ||V|| ||U*|| tr(W_eps^0) T0`), `b = 1 - theorem2_beta h`
///   (`theorem2_beta = tr(S*)`): `T <= T0 / (1 - a / b)` while `b > 0`, `a < b`;
/// - Proposition 1d: `T <= tr((C'C + eps / (1 - s^2) I)^-1 V^-1)`,
///   `s = max(0, sigma_min(M*) - ||B|| f)`, which never exceeds `tr((C'C + eps I)^-1 V^-1)`.
#[derive(Debug, Clone, Serialize)]
pub struct DiscreteConstants {
    /// `lambda_min(R + B'P*B)`.
    #[serde(rename = "min_eig_Rhat")]
    pub min_eig_rhat: f64,
    /// `lambda_min(V)`.
    #[serde(rename = "min_eig_V")]
    pub min_eig_v: f64,
    /// `||Z* M*'||`.
    #[serde(rename = "norm_Zstar_Mstar_t")]
    pub norm_zstar_mstar_t: f64,
    /// `sigma_min(M*)`.
    #[serde(rename = "sigma_min_closed_loop_star")]
    pub sigma_min_closed_loop_star: f64,
    /// `C'C` (for Proposition 1d).
    #[serde(skip)]
    pub ctc: Mat,
    /// `V^-1` (for Proposition 1d).
    #[serde(skip)]
    pub vinv: Mat,
}

/// The bounds at one `lambda` (the JSON of `advobs bounds`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BoundsAt {
    /// Trade-off parameter.
    pub lambda: f64,
    /// Lemma 1: `f(lambda) >= ||K - K*||` for every feasible `K`.
    pub f: f64,
    /// Theorem 2, item 1: `J_1(lambda) >= trace_lower_bound`.
    pub trace_lower_bound: f64,
    /// Theorem 2, item 2 written for `T`: `T(lambda) <= trace_inverse_upper_bound`, i.e.
    /// `J_2(lambda) >= -trace_inverse_upper_bound`; `None` where the bound is not finite
    /// (`lambda >= lambda*`).
    pub trace_inverse_upper_bound: Option<f64>,
    /// Proposition 1 written for `T`: `T(lambda) <= proposition1_bound` for all `lambda`.
    pub proposition1_bound: f64,
    /// `a(lambda)` of Theorem 2, item 2.
    pub theorem2_a: f64,
    /// `b(lambda)` of Theorem 2, item 2.
    pub theorem2_b: f64,
}

impl Bounds {
    /// Compute the `lambda`-independent constants for `problem`, its LQR design `nominal` and
    /// Problem 2's `epsilon` (Section III-A: `Z*`, `S*`, `U*`, `W^0`, `W_eps^0` and the norms).
    pub fn new(problem: &Problem, nominal: &Lqr, epsilon: f64) -> Result<Bounds, BoundsError> {
        if !(epsilon.is_finite() && epsilon > 0.0) {
            return Err(BoundsError::BadParameter {
                name: "epsilon",
                value: epsilon,
            });
        }
        let nl = nominal_lyapunov(problem, nominal)?;
        let mstar = metrics::closed_loop(&problem.a, &problem.b, &nominal.k);
        let discrete = problem.is_discrete();
        let (w0, we0) = if discrete {
            let w0 = metrics::discrete_gramian(&mstar, &problem.c)?;
            let we0 = metrics::discrete_regularized_gramian(&mstar, &problem.c, epsilon)?;
            ((w0.x, w0.residual), (we0.x, we0.residual))
        } else {
            let w0 = metrics::gramian(&mstar, &problem.c)?;
            let we0 = metrics::regularized_gramian(&mstar, &problem.c, epsilon)?;
            ((w0.x, w0.residual), (we0.x, we0.residual))
        };
        let (w0, w0_res) = (linalg::symmetrize(&w0.0), w0.1);
        let (we0x, we0_res) = (linalg::symmetrize(&we0.0), we0.1);
        let v = &problem.v;
        let vinv = linalg::psd::spd_inverse(v)
            .ok_or_else(|| BoundsError::Degenerate("V is singular".into()))?;
        let we0inv = linalg::psd::spd_inverse(&we0x).ok_or_else(|| {
            BoundsError::Degenerate("W_eps at K* is singular to working precision".into())
        })?;
        let norm_v = linalg::spectral_norm(v);
        let norm_vinv = linalg::spectral_norm(&vinv);
        let norm_b = linalg::spectral_norm(&problem.b);
        let norm_ustar = linalg::spectral_norm(&nl.u);
        let trace_sstar = nl.s.trace();
        let trace_weps0 = we0x.trace();
        let trace_weps0_inv = we0inv.trace();
        let t0 = (&we0inv * &vinv).trace();
        let kappa_v = norm_v * norm_vinv;
        // Continuous: a = alpha f, b = 1 - beta f; discrete: a = alpha h, b = 1 - beta h.
        let common = if discrete {
            kappa_v * norm_v * norm_ustar * trace_weps0
        } else {
            2.0 * kappa_v * norm_v * norm_b * norm_ustar * trace_weps0
        };
        let theorem2_alpha = common * t0;
        let theorem2_alpha_statement = common * trace_weps0_inv;
        let theorem2_beta = if discrete {
            trace_sstar
        } else {
            2.0 * trace_sstar * norm_b
        };
        let min_eig_zstar = linalg::min_sym_eigenvalue(&nl.z);
        let min_eig_r = linalg::min_sym_eigenvalue(&problem.r);
        let discrete_constants = if discrete {
            let r_hat = metrics::discrete_r_hat(problem, &nominal.p);
            let min_eig_rhat = linalg::min_sym_eigenvalue(&r_hat);
            let svd = mstar.clone().svd(false, false);
            Some(DiscreteConstants {
                min_eig_rhat,
                min_eig_v: linalg::min_sym_eigenvalue(v),
                norm_zstar_mstar_t: linalg::spectral_norm(&(&nl.z * mstar.transpose())),
                sigma_min_closed_loop_star: svd.singular_values.min(),
                ctc: problem.c.transpose() * &problem.c,
                vinv: vinv.clone(),
            })
        } else {
            None
        };
        let min_eig_weight = discrete_constants
            .as_ref()
            .map_or(min_eig_r, |d| d.min_eig_rhat);
        if !(min_eig_zstar > 0.0 && min_eig_weight > 0.0) {
            return Err(BoundsError::Degenerate(format!(
                "Lemma 1 needs lambda_min(Z*) > 0 and lambda_min({}) > 0, got {min_eig_zstar:e} \
                 and {min_eig_weight:e}",
                if discrete { "R + B'P*B" } else { "R" }
            )));
        }
        let mut b = Bounds {
            epsilon,
            norm_zstar: linalg::spectral_norm(&nl.z),
            trace_zstar: nl.z.trace(),
            min_eig_zstar,
            norm_ustar,
            trace_sstar,
            norm_b,
            min_eig_r,
            norm_v,
            norm_vinv,
            kappa_v,
            trace_vinv: vinv.trace(),
            norm_closed_loop_star: linalg::spectral_norm(&mstar),
            trace_weps0,
            trace_weps0_inv,
            j1_0: (&w0 * v).trace(),
            t0,
            trace_w0inv_vinv: metrics::trace_inverse(&w0, v),
            theorem2_alpha,
            theorem2_alpha_statement,
            theorem2_beta,
            f_star: 0.0,
            lambda_star: 0.0,
            lyapunov_residual: nl.residual.max(w0_res).max(we0_res),
            time_domain: problem.time_domain,
            discrete: discrete_constants,
        };
        b.f_star = theorem2_f_star(theorem2_alpha, theorem2_beta);
        if b.discrete.is_some() {
            // f_star above is the threshold on h = ||B|| f (2 ||M*|| + ||B|| f): solve for f.
            let (nb, nm) = (b.norm_b, b.norm_closed_loop_star);
            let h_star = b.f_star;
            b.f_star = if nb > 0.0 {
                h_star / (nm + (nm * nm + h_star).sqrt()) / nb
            } else {
                f64::INFINITY
            };
        }
        b.lambda_star = b.lambda_of_f(b.f_star);
        Ok(b)
    }

    /// Lemma 1's `c = ||Z*|| ||V^-1|| ||B||` (the linear coefficient of its quadratic).
    fn lemma1_c(&self) -> f64 {
        match &self.discrete {
            Some(d) => d.norm_zstar_mstar_t * self.norm_vinv * self.norm_b,
            None => self.norm_zstar * self.norm_vinv * self.norm_b,
        }
    }

    /// `sqrt(q)` for Lemma 1's `q = lambda_min(Z*) lambda_min(R)` (the quadratic coefficient;
    /// `R^ = R + B'P*B` for `R` in discrete time), as the product of the two square roots: `q`
    /// itself overflows where `f` does not (fuzz: `discrete/lemma1_weight_product_overflow`,
    /// `lambda_min(Z*) = 1e150`, `lambda_min(R^) = 1.8e158`).
    fn lemma1_sqrt_q(&self) -> f64 {
        let weight = match &self.discrete {
            Some(d) => d.min_eig_rhat,
            None => self.min_eig_r,
        };
        self.min_eig_zstar.sqrt() * weight.sqrt()
    }

    /// `sqrt(lambda_min(V) lambda_min(R^))`, the denominator of Lemma 1d's `f_s` (`None` in
    /// continuous time), as the product of the square roots: with `V = 1e150 I` and
    /// `lambda_min(R^) = 1.8e158` the product overflowed to `inf` and `f_s` came out 0, so
    /// Theorem 2d's bound read `J_1 >= tr(W^0 V)` for a gain 0.2 away from `K*` (fuzz:
    /// `discrete/lemma1_weight_product_overflow`).
    fn lemma1_sqrt_s(&self) -> Option<f64> {
        self.discrete
            .as_ref()
            .map(|d| d.min_eig_v.sqrt() * d.min_eig_rhat.sqrt())
    }

    /// Discrete Lemma 1d's `f_s = sqrt(lambda / (lambda_min(V) lambda_min(R^)))` (`None` in
    /// continuous time), evaluated as `sqrt(lambda) / sqrt(lambda_min(V) lambda_min(R^))`.
    fn lemma1_f_s(&self, lambda: f64) -> Option<f64> {
        self.lemma1_sqrt_s().map(|s| lambda.sqrt() / s)
    }

    /// `h(lambda) = ||B|| f (2 ||M*|| + ||B|| f)` of Theorem 2d (discrete); `2 ||B|| f` in
    /// continuous time (the quantity `theorem2_alpha` and `theorem2_beta` multiply, up to the
    /// factor 2 kept in them there).
    fn theorem2_h(&self, lambda: f64) -> f64 {
        let f = self.f(lambda);
        match &self.discrete {
            Some(_) => self.norm_b * f * (2.0 * self.norm_closed_loop_star + self.norm_b * f),
            None => f,
        }
    }

    /// Lemma 1: `||K - K*|| <= f(lambda)` with
    /// `f(lambda) = lambda ||Z*|| ||V^-1|| ||B|| / (lambda_min(Z*) lambda_min(R)) * (1 + sqrt(1 +
    /// lambda_min(Z*) lambda_min(R) / (lambda ||Z*||^2 ||V^-1||^2 ||B||^2)))`, evaluated as the
    /// positive root `(c lambda + sqrt(c^2 lambda^2 + q lambda)) / q` of the proof's quadratic
    /// `q x^2 - 2 c lambda x - lambda = 0` (`c = ||Z*|| ||V^-1|| ||B||`, `q = lambda_min(Z*)
    /// lambda_min(R)`); the same number without the division by `lambda c^2` (valid for `B = 0`).
    /// `f ~ sqrt(lambda / q)` as `lambda -> 0` and `f ~ 2 c lambda / q` as `lambda -> inf`.
    pub fn f(&self, lambda: f64) -> f64 {
        if lambda.is_nan() || lambda <= 0.0 {
            return 0.0;
        }
        let (c, sq) = (self.lemma1_c(), self.lemma1_sqrt_q());
        // With y = sqrt(lambda / q) and z = c y the root is f_p = y (z + sqrt(1 + z^2)): no
        // square and no product of two weights is formed, so nothing overflows or underflows
        // unless f itself does (fuzz: for lambda ~ 1e-300 and q ~ 1e-301 the squares of
        // `c^2 lambda^2 + q lambda` underflowed to 0, `theorem2_bound_underflow`; with
        // q = 1e150 * 1.8e158 the product q overflowed, `discrete/lemma1_weight_product_overflow`).
        let y = lambda.sqrt() / sq;
        let z = if c == 0.0 { 0.0 } else { c * y };
        let f_p = if z.is_infinite() {
            f64::INFINITY
        } else {
            y * (z + z.hypot(1.0))
        };
        match self.lemma1_f_s(lambda) {
            Some(f_s) => f_s.min(f_p),
            None => f_p,
        }
    }

    /// The inverse of Lemma 1's `f` in closed form: `f(lambda) = x` for
    /// `lambda = q x^2 / (1 + 2 c x)` (the proof's quadratic solved for `lambda`).
    pub fn lambda_of_f(&self, x: f64) -> f64 {
        if let Some(end) = inverse_at_ends(x) {
            return end;
        }
        let (c, sq) = (self.lemma1_c(), self.lemma1_sqrt_q());
        // `q x^2 = (sqrt(q) x)^2` alone can overflow or underflow where the quotient does not
        // (`q ~ 1e300` from weights at 1e-300: fuzz regressions `sweep_bounds/lambda_of_f_overflow`
        // and `lambda_of_f_underflow`; `q` itself overflowing:
        // `discrete/lemma1_weight_product_overflow`): outside the normal range, the same
        // quotient in logarithms.
        let d = 1.0 + 2.0 * c * x;
        let t = sq * x;
        let direct = t * t / d;
        let lambda_p = if direct.is_normal() || sq == 0.0 {
            direct
        } else {
            let ln_d = if d.is_finite() {
                d.ln()
            } else {
                (2.0 * c).ln() + x.ln()
            };
            let ln_t = if t.is_normal() {
                t.ln()
            } else {
                sq.ln() + x.ln()
            };
            (2.0 * ln_t - ln_d).exp()
        };
        match self.lemma1_sqrt_s() {
            // f = min(f_s, f_p) >= x exactly when lambda is at least both inverses; (x s)^2
            // overflows only where the inverse does.
            Some(s) => lambda_p.max((x * s) * (x * s)),
            None => lambda_p,
        }
    }

    /// The inverse of `f` by bisection on the monotone `f` (a second method for
    /// [`Bounds::lambda_of_f`]): the `lambda` with `f(lambda) = x`, to a relative tolerance of
    /// `1e-14`.
    pub fn lambda_of_f_bisection(&self, x: f64) -> f64 {
        if let Some(end) = inverse_at_ends(x) {
            return end;
        }
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        while self.f(hi) < x {
            hi *= 2.0;
            if hi > 1e300 {
                return f64::INFINITY;
            }
        }
        for _ in 0..2000 {
            let mid = 0.5 * (lo + hi);
            if self.f(mid) < x {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-14 * hi {
                break;
            }
        }
        0.5 * (lo + hi)
    }

    /// Theorem 2, item 1 (eq. trade1): `J_1(lambda) >= J_1(0) / (1 + 2 tr(Z*) f(lambda) ||V^-1|| ||B||)`.
    /// Discrete (Theorem 2d, item 1): `J_1 >= J_1(0) / (1 + 2 tr(Z*) ||M*|| ||B|| ||V^-1|| f)`.
    pub fn trace_lower_bound(&self, lambda: f64) -> f64 {
        let mstar = if self.discrete.is_some() {
            self.norm_closed_loop_star
        } else {
            1.0
        };
        self.j1_0
            / (1.0 + 2.0 * self.trace_zstar * mstar * self.f(lambda) * self.norm_vinv * self.norm_b)
    }

    /// Theorem 2, item 2 (eqs. th1end1, th1end2) written for `T = tr(W_eps^-1 V^-1) = -J_2`:
    /// `T(lambda) <= T(0) / (1 - a / b)` with `a = 2 kappa(V) f ||V|| ||B|| ||U*|| tr(W_eps^0)
    /// tr((W_eps^0)^-1 V^-1)` (the proof's factor, see the module docs) and
    /// `b = 1 - 2 tr(S*) f ||B||`; `None` unless `b > 0` and `a < b` (i.e. `lambda < lambda*`).
    pub fn trace_inverse_upper_bound(&self, lambda: f64) -> Option<f64> {
        let (a, b) = self.theorem2_ab(lambda);
        if b > 0.0 && a < b {
            Some(self.t0 / (1.0 - a / b))
        } else {
            None
        }
    }

    /// `(a(lambda), b(lambda))` of Theorem 2, item 2.
    /// Discrete (Theorem 2d): `a = theorem2_alpha h`, `b = 1 - theorem2_beta h`,
    /// `h = ||B|| f (2 ||M*|| + ||B|| f)` ([`DiscreteConstants`]).
    pub fn theorem2_ab(&self, lambda: f64) -> (f64, f64) {
        let h = self.theorem2_h(lambda);
        (self.theorem2_alpha * h, 1.0 - self.theorem2_beta * h)
    }

    /// Proposition 1 written for `T`: `T(lambda) <= 2 tr(V^-1) (||A + B K*|| + ||B|| f(lambda)) / epsilon`
    /// (i.e. `J_2(lambda) >= -` that), for all `lambda >= 0`.
    /// Discrete (Proposition 1d): `T <= tr((C'C + eps / (1 - s^2) I)^-1 V^-1)` with
    /// `s = max(0, sigma_min(M*) - ||B|| f)` ([`DiscreteConstants`]).
    pub fn proposition1_bound(&self, lambda: f64) -> f64 {
        if let Some(d) = &self.discrete {
            let s = (d.sigma_min_closed_loop_star - self.norm_b * self.f(lambda)).max(0.0);
            let n = d.ctc.nrows();
            let g = &d.ctc + Mat::identity(n, n) * (self.epsilon / (1.0 - s * s));
            return linalg::psd::spd_inverse(&g).map_or(f64::INFINITY, |gi| (gi * &d.vinv).trace());
        }
        2.0 * self.trace_vinv * (self.norm_closed_loop_star + self.norm_b * self.f(lambda))
            / self.epsilon
    }

    /// All bounds at one `lambda`.
    pub fn at(&self, lambda: f64) -> BoundsAt {
        let (a, b) = self.theorem2_ab(lambda);
        BoundsAt {
            lambda,
            f: self.f(lambda),
            trace_lower_bound: self.trace_lower_bound(lambda),
            trace_inverse_upper_bound: self.trace_inverse_upper_bound(lambda),
            proposition1_bound: self.proposition1_bound(lambda),
            theorem2_a: a,
            theorem2_b: b,
        }
    }
}

impl Bounds {
    /// Certified when the constants rest on good numbers: the Lyapunov solves behind them and
    /// the nominal Riccati solution within [`RESIDUAL_LIMIT`](crate::verdict::RESIDUAL_LIMIT).
    pub fn verdict(&self, nominal: &Lqr) -> Verdict {
        let reasons = [
            Reason::lyapunov_residual(self.lyapunov_residual),
            Reason::riccati_residual(nominal.riccati_residual),
        ];
        Verdict::from_reasons(reasons.into_iter().flatten().collect())
    }

    /// Check Section III's limits on a designed gain: Lemma 1 (`||K - K*|| <= f`) and Theorem 2
    /// (`tr(W V) >=` item 1's bound for Problem 1; `T <=` item 2's and Proposition 1's bounds for
    /// Problem 2), at `max(lambda, excess)` (the bounds hold for every gain whose excess is at most
    /// the `lambda` they are evaluated at), to the relative tolerance [`BOUND_TOLERANCE`].
    /// `problem` and `nominal` are the ones the bounds and the design were computed for.
    pub fn check(&self, problem: &Problem, nominal: &Lqr, design: &DesignResult) -> BoundsCheck {
        let k = &design.metrics.k;
        let excess = lq_excess(problem, nominal, k).unwrap_or(design.metrics.lq_excess);
        let lam = design.lambda.max(excess);
        let at = self.at(lam);
        let dist = linalg::spectral_norm(&(k - &nominal.k));
        let lemma1_holds = dist <= at.f * (1.0 + BOUND_TOLERANCE);
        let (value, bound_holds) = match design.objective {
            Objective::Trace => {
                let v = design.metrics.trace_wv;
                (Some(v), v >= at.trace_lower_bound * (1.0 - BOUND_TOLERANCE))
            }
            Objective::TraceInverse => match trace_inverse_of(problem, k, self.epsilon) {
                Some(t) => {
                    let thm = at
                        .trace_inverse_upper_bound
                        .is_none_or(|b| t <= b * (1.0 + BOUND_TOLERANCE));
                    let prop = t <= at.proposition1_bound * (1.0 + BOUND_TOLERANCE);
                    (Some(t), thm && prop)
                }
                None => (None, false),
            },
        };
        let mut reasons = Vec::new();
        if !lemma1_holds {
            reasons.push(Reason::Check {
                what: format!(
                    "Lemma 1 violated on the designed gain: ||K - K*|| = {dist:e} > f = {:e}",
                    at.f
                ),
            });
        }
        if !bound_holds {
            reasons.push(Reason::Check {
                what: "a Section III bound is violated on the designed gain".into(),
            });
        }
        BoundsCheck {
            value,
            lq_excess: excess,
            gain_distance: dist,
            checked_lambda: lam,
            lemma1_holds,
            bound_holds,
            reasons,
        }
    }
}

/// `T = tr(W_eps^-1 V^-1)` for `K`, recomputed by a Lyapunov solve (`None` when `K` does not
/// stabilize or `W_eps` is singular).
pub fn trace_inverse_of(problem: &Problem, k: &Mat, epsilon: f64) -> Option<f64> {
    if problem.is_discrete() {
        let (m, _) = metrics::schur_stabilizing_closed_loop(&problem.a, &problem.b, k).ok()?;
        let we = metrics::discrete_regularized_gramian(&m, &problem.c, epsilon).ok()?;
        return metrics::trace_inverse(&linalg::symmetrize(&we.x), &problem.v);
    }
    let (m, _) = metrics::stabilizing_closed_loop(&problem.a, &problem.b, k).ok()?;
    let we = metrics::regularized_gramian(&m, &problem.c, epsilon).ok()?;
    metrics::trace_inverse(&linalg::symmetrize(&we.x), &problem.v)
}

/// Section III's limits checked on one designed gain ([`Bounds::check`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundsCheck {
    /// The objective at the designed `K`: `J_1 = tr(W V)` or `T = tr(W_eps^-1 V^-1)`
    /// (`None` when `T` could not be recomputed).
    pub value: Option<f64>,
    /// `tr((P - P*) V)` of the designed `K`, without cancellation.
    pub lq_excess: f64,
    /// `||K - K*||`.
    pub gain_distance: f64,
    /// The `lambda` the bounds were checked at: `max(lambda, excess)`.
    pub checked_lambda: f64,
    /// Lemma 1 holds on the designed gain.
    pub lemma1_holds: bool,
    /// Theorem 2 / Proposition 1 hold on the designed gain.
    pub bound_holds: bool,
    /// What failed (empty when both hold).
    pub reasons: Vec<Reason>,
}

impl BoundsCheck {
    /// The design's verdict with these checks added: certified when the design is and both
    /// Lemma 1 and the bound hold.
    pub fn verdict(&self, design: &DesignResult) -> Verdict {
        let mut reasons = design.verdict().reasons().to_vec();
        reasons.extend(self.reasons.iter().cloned());
        Verdict::from_reasons(reasons)
    }
}

/// Theorem 2, item 2: with `a = alpha f` and `b = 1 - beta f`, the bound is finite exactly while
/// `a < b` (which implies `b > 0`), i.e. `f < f* = 1 / (alpha + beta)`; `lambda* = f^-1(f*)`.
pub fn theorem2_f_star(alpha: f64, beta: f64) -> f64 {
    let s = alpha + beta;
    if s > 0.0 { 1.0 / s } else { f64::INFINITY }
}

/// `tr((P_K - P*) V)` for a stabilizing `K`, computed without cancellation from Lemma 1's
/// identity `(A+BK)' P~ + P~ (A+BK) + K~' R K~ = 0`, `K~ = K - K*` (in discrete time its
/// twin (I2) of `docs/discrete-time.md`, `P~ = M'P~M + K~'(R + B'P*B)K~`).
pub fn lq_excess(problem: &Problem, nominal: &Lqr, k: &Mat) -> Result<f64, BoundsError> {
    if problem.is_discrete() {
        let (m, _) = metrics::schur_stabilizing_closed_loop(&problem.a, &problem.b, k)?;
        let r_hat = metrics::discrete_r_hat(problem, &nominal.p);
        let pt = linalg::stein_adjoint(&m, &metrics::lemma1_rhs(k, &nominal.k, &r_hat))?;
        return Ok((&pt.x * &problem.v).trace());
    }
    let (m, _) = metrics::stabilizing_closed_loop(&problem.a, &problem.b, k)?;
    Ok(metrics::lq_excess_of(&m, k, &nominal.k, &problem.r, &problem.v)?.0)
}

/// The inverse of Lemma 1's `f` where it is fixed by the ends of its range: `0` for `x <= 0`
/// (or NaN), `inf` for `x = inf` (`f` is increasing from `f(0) = 0` without bound).
fn inverse_at_ends(x: f64) -> Option<f64> {
    if x.is_nan() || x <= 0.0 {
        Some(0.0)
    } else if x.is_infinite() {
        Some(f64::INFINITY)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{DesignDefaults, TimeDomain};

    /// Lemma 1d's `f` where the weight products overflow: the scalar plant `a = 2`, `b = 10`,
    /// `q = 1`, `r = 1e150`, `v = 1e158` (discrete) has `lambda_min(V) lambda_min(R^) = 4e308`
    /// and `lambda_min(Z*) lambda_min(R^) = 5.3e308`, while `f(J*)` is 8.7e-2. The expected value
    /// is the scalar DARE in closed form, in the units of `r` and `v` (no large numbers): with
    /// `p^ = P*/r` the root of `b^2 p^2 - (a^2 - 1 + b^2 q/r) p - q/r = 0`, `R^/r = 1 + b^2 p^`,
    /// `M* = a r / R^`, `Z*/v = 1 / (1 - M*^2)` and `lambda = J* = p^ r v`.
    #[test]
    fn lemma1_f_when_the_weight_products_overflow() {
        let (a, b, q, r, v) = (2.0_f64, 10.0_f64, 1.0_f64, 1e150_f64, 1e158_f64);
        let m1 = |x: f64| Mat::from_element(1, 1, x);
        let p = Problem::new(
            None,
            m1(a),
            m1(b),
            m1(1.0),
            m1(q),
            m1(r),
            m1(v),
            DesignDefaults::default(),
        )
        .expect("a valid problem")
        .with_time_domain(TimeDomain::Discrete { dt: 1.0 }, None)
        .expect("a valid discrete problem");
        let nominal = crate::lqr::lqr_for(&p).expect("a stabilizing DLQR gain");
        let bd = Bounds::new(&p, &nominal, 1e-3).expect("bounds");

        let eps = q / r;
        let lin = a * a - 1.0 + b * b * eps;
        let p_hat = (lin + (lin * lin + 4.0 * b * b * eps).sqrt()) / (2.0 * b * b);
        let rhat_r = 1.0 + b * b * p_hat;
        let m = a / rhat_r;
        let z_v = 1.0 / (1.0 - m * m);
        let f_s = (p_hat / rhat_r).sqrt();
        let y = (p_hat / (z_v * rhat_r)).sqrt();
        let c = z_v * m * b;
        let f_p = y * (c * y + (1.0 + c * c * y * y).sqrt());
        let expected = f_s.min(f_p);
        assert!((expected - 8.660254e-2).abs() < 1e-7, "{expected}");

        let lambda = nominal.cost;
        assert!(
            (lambda - p_hat * r * v).abs() <= 1e-12 * lambda,
            "J* = {lambda:e}"
        );
        let f = bd.f(lambda);
        assert!(
            (f - expected).abs() <= 1e-10 * expected,
            "f = {f:e}, expected {expected:e}"
        );
        let back = bd.lambda_of_f(f);
        assert!(
            (back - lambda).abs() <= 1e-10 * lambda,
            "{back:e} vs {lambda:e}"
        );
        // Theorem 2d.1 with this f: J_1(0) / (1 + 2 tr(Z*) |M*| |B| |V^-1| f).
        let lb = bd.trace_lower_bound(lambda);
        let lb_expected = bd.j1_0 / (1.0 + 2.0 * z_v * m * b * expected);
        assert!(
            (lb - lb_expected).abs() <= 1e-10 * lb_expected,
            "{lb:e} vs {lb_expected:e}"
        );
    }
}
