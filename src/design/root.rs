//! Brent's root finder on a bracket, shared by the three dual searches of Problem 1 (dense,
//! discrete and low-rank: `trace_dual`, `discrete`, `crate::lowrank::dual`), which look for the
//! multiplier `s = ln nu` where the excess meets `lambda`; with it the other pieces those
//! searches share: the search range of `s` ([`multiplier_range`]) and the result of a Problem 1
//! gain ([`Problem1Run`]).
//!
//! Written by hand because the searches need the evaluated point (the gain, the Riccati solution
//! and its evidence), not just the abscissa, and an evaluation that can fail with the caller's
//! error type; the root-finding crates return only the abscissa of a plain `Fn(f64) -> f64`.

use super::{DesignError, DesignResult, DualSearchError, Method, Objective, SolverInfo, Status};
use crate::Mat;
use crate::cancel::{Budget, Interrupt};
use crate::linalg;
use crate::linalg::riccati::FactorisedClosedLoop;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use std::time::Instant;

/// The note of a dual search on a problem with `C = 0`.
pub(crate) const BLIND_ADVERSARY: &str = "C = 0: the adversary sees nothing and K* is optimal";

/// The search range of the dual searches (dense and discrete): `C'C`, and, unless `C = 0`
/// (then `K*` is optimal: `None`), the natural scale `scale = ||C'C|| / ||Q||` of the
/// multiplier (`||C'C||` when `Q = 0`) and `s = ln nu` in
/// `[ln(scale / range), ln(scale * range)]` as `(scale, s_lo, s_hi)`. Fails with
/// [`DualSearchError::RangeNotFinite`] when the range is not finite and increasing (this also
/// guards the bracketing loops, which step `s` by 2 until they pass `s_hi`).
#[allow(clippy::type_complexity)]
pub(crate) fn multiplier_range(
    problem: &Problem,
    range: f64,
) -> Result<(Mat, Option<(f64, f64, f64)>), DesignError> {
    let ctc = problem.c.transpose() * &problem.c;
    // Both symmetric: their norms from eigenvalues, not an SVD.
    let cnorm = linalg::eig::sym_spectral_norm(&ctc);
    if cnorm == 0.0 {
        return Ok((ctc, None));
    }
    let qnorm = linalg::eig::sym_spectral_norm(&problem.q);
    let scale = if qnorm > 0.0 { cnorm / qnorm } else { cnorm };
    let (s_lo, s_hi) = ((scale / range).ln(), (scale * range).ln());
    if !(s_lo.is_finite() && s_hi.is_finite() && s_lo < s_hi) {
        return Err(DesignError::DualSearch(DualSearchError::RangeNotFinite {
            lo: scale / range,
            hi: scale * range,
            scale,
            range,
        }));
    }
    Ok((ctc, Some((scale, s_lo, s_hi))))
}

/// The fixed data of a Problem 1 run whose answer is a gain (the dual searches and the discrete
/// SDP): every result goes through [`Problem1Run::result`], which recomputes the metrics from
/// the gain and applies one rule for the constraint.
pub(crate) struct Problem1Run<'a> {
    /// The problem.
    pub problem: &'a Problem,
    /// Its LQR design (`K*`, `P*`, `J*`).
    pub nominal: &'a Lqr,
    /// The budget of the performance constraint.
    pub lambda: f64,
    /// `epsilon` for reporting `tr(W_eps^-1 V^-1)` (optional).
    pub epsilon: Option<f64>,
    /// The method reported.
    pub method: Method,
    /// When the run started.
    pub start: Instant,
}

impl<'a> Problem1Run<'a> {
    /// A run of `method` starting now.
    pub(crate) fn new(
        (problem, nominal): (&'a Problem, &'a Lqr),
        lambda: f64,
        epsilon: Option<f64>,
        method: Method,
    ) -> Self {
        Problem1Run {
            problem,
            nominal,
            lambda,
            epsilon,
            method,
            start: Instant::now(),
        }
    }

    /// The result for the gain `k` (multiplier `nu`): its metrics recomputed from `k`
    /// ([`metrics::evaluate_factorised`], reusing the factorisation of its closed loop when the
    /// caller has one), and a [`Status::Converged`] demoted to
    /// [`Status::NotCertified`] with a note when the slack `lambda - tr((P - P*) V)` is below
    /// `-1e-7 max(lambda, 1e-12 J*)`. `solver` is called after the metrics.
    pub(crate) fn result(
        &self,
        (k, factorised): (&Mat, Option<&FactorisedClosedLoop>),
        nu: Option<f64>,
        mut status: Status,
        mut notes: Vec<String>,
        solver: impl FnOnce() -> SolverInfo,
    ) -> Result<DesignResult, DesignError> {
        let (lambda, nominal) = (self.lambda, self.nominal);
        let m = metrics::evaluate_factorised(self.problem, nominal, k, self.epsilon, factorised)?;
        let slack = lambda - m.lq_excess;
        if status == Status::Converged && slack < -1e-7 * lambda.max(nominal.cost * 1e-12) {
            status = Status::NotCertified;
            notes.push(format!("constraint violated: slack {slack:.3e}"));
        }
        Ok(DesignResult {
            objective: Objective::Trace,
            method: self.method,
            lambda,
            status,
            constraint_slack: slack,
            dual_multiplier: nu,
            solver: solver(),
            metrics: m,
            history: None,
            notes,
        })
    }

    /// [`Problem1Run::result`] of a dual search that took `riccati_solves` Riccati solves and
    /// `iterations` root-finding iterations, timed from [`Problem1Run::start`].
    pub(crate) fn dual(
        &self,
        k: (&Mat, Option<&FactorisedClosedLoop>),
        nu: Option<f64>,
        status: Status,
        (riccati_solves, iterations): (usize, usize),
        notes: Vec<String>,
    ) -> Result<DesignResult, DesignError> {
        self.result(k, nu, status, notes, || {
            SolverInfo::dual(
                iterations,
                self.start.elapsed().as_secs_f64(),
                riccati_solves,
            )
        })
    }
}

/// Brent's method on the bracket `[a.0, b.0]` with `f(a.1) >= 0 >= f(b.1)` (Brent 1973,
/// ch. 4: inverse quadratic interpolation or the secant step, bisection when they leave the
/// bracket or stall). `eval(s)` evaluates a new point at `s`, `f` its signed residual.
///
/// Stops when `|f| <= tol` or the bracket has shrunk to `1e-15` relative, or after
/// `max_iterations` evaluations, or when `budget` says so (checked before every evaluation).
/// Returns the best point's abscissa and the point, the number of evaluations, whether it
/// converged, and why the budget stopped it: then the point is the bracket's feasible end
/// (`f <= 0`: excess within `lambda`).
#[allow(clippy::type_complexity)]
pub(crate) fn brent<P, E>(
    a: (f64, P),
    b: (f64, P),
    f: &impl Fn(&P) -> f64,
    tol: f64,
    (max_iterations, budget): (usize, &Budget),
    eval: &mut impl FnMut(f64) -> Result<P, E>,
) -> Result<(f64, P, usize, bool, Option<Interrupt>), E> {
    let ((mut a, mut pa), (mut b, mut pb)) = (a, b);
    let (mut fa, mut fb) = (f(&pa), f(&pb));
    if fa.abs() < fb.abs() {
        std::mem::swap(&mut a, &mut b);
        std::mem::swap(&mut fa, &mut fb);
        std::mem::swap(&mut pa, &mut pb);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut mflag = true;
    let mut iterations = 0;
    let mut converged = fb.abs() <= tol;
    while !converged && iterations < max_iterations {
        if let Some(why) = budget.interrupted() {
            let (s, p) = if fb <= 0.0 { (b, pb) } else { (a, pa) };
            return Ok((s, p, iterations, false, Some(why)));
        }
        iterations += 1;
        let mut s = if fa != fc && fb != fc {
            a * fb * fc / ((fa - fb) * (fa - fc))
                + b * fa * fc / ((fb - fa) * (fb - fc))
                + c * fa * fb / ((fc - fa) * (fc - fb))
        } else {
            b - fb * (b - a) / (fb - fa)
        };
        let lo = ((3.0 * a + b) / 4.0).min(b);
        let hi = ((3.0 * a + b) / 4.0).max(b);
        let bisect = !(s > lo && s < hi)
            || (mflag && (s - b).abs() >= (b - c).abs() / 2.0)
            || (!mflag && (s - b).abs() >= (c - d).abs() / 2.0)
            || (mflag && (b - c).abs() < 1e-14)
            || (!mflag && (c - d).abs() < 1e-14);
        if bisect {
            s = (a + b) / 2.0;
        }
        mflag = bisect;
        let ps = eval(s)?;
        let fs = f(&ps);
        d = c;
        c = b;
        fc = fb;
        if fa * fs < 0.0 {
            b = s;
            fb = fs;
            pb = ps;
        } else {
            a = s;
            fa = fs;
            pa = ps;
        }
        if fa.abs() < fb.abs() {
            std::mem::swap(&mut a, &mut b);
            std::mem::swap(&mut fa, &mut fb);
            std::mem::swap(&mut pa, &mut pb);
        }
        converged = fb.abs() <= tol || (a - b).abs() <= 1e-15 * b.abs().max(1.0);
    }
    Ok((b, pb, iterations, converged, None))
}

/// The status of a dual search that its budget stopped ([`Status::TimeLimit`] or
/// [`Status::Cancelled`]), with a note saying what it returns: the feasible end of the bracket
/// (`feasible`), else `K*` (excess 0, always feasible).
pub(crate) fn stopped_status(why: Interrupt, feasible: bool, notes: &mut Vec<String>) -> Status {
    let what = if feasible {
        "dual search: returning the feasible end of the bracket"
    } else {
        "dual search: returning K* (no feasible multiplier evaluated yet)"
    };
    super::stopped_status(why, notes, what)
}

/// The status of a dual search that ran `iterations` steps and ended at `excess`:
/// [`Status::Converged`], or [`Status::MaxIterations`] with a note of how far it was.
pub(crate) fn search_status(
    converged: bool,
    iterations: usize,
    excess: f64,
    lambda: f64,
    notes: &mut Vec<String>,
) -> Status {
    if converged {
        return Status::Converged;
    }
    notes.push(format!(
        "dual search stopped after {iterations} iterations with |excess/lambda - 1| = {:.2e}",
        (excess / lambda - 1.0).abs()
    ));
    Status::MaxIterations
}

#[cfg(test)]
mod tests {
    use super::brent;
    use crate::cancel::{Budget, Interrupt};

    /// `f(s) = 2 - s^3` on `[1, 2]`: `f(1) = 1 >= 0 >= f(2) = -6`; the root is `2^(1/3)`.
    fn cube(p: &f64) -> f64 {
        2.0 - p * p * p
    }

    #[test]
    fn finds_the_cube_root_of_two() {
        let mut eval = |s: f64| Ok::<f64, ()>(s);
        let none = Budget::default();
        let (s, p, its, ok, why) = brent(
            (1.0, 1.0),
            (2.0, 2.0),
            &cube,
            1e-14,
            (100, &none),
            &mut eval,
        )
        .unwrap();
        assert_eq!(why, None);
        assert!(ok && its < 20);
        assert_eq!(s, p);
        assert!((s - 2f64.cbrt()).abs() < 1e-13);
    }

    #[test]
    fn reports_the_iteration_limit_and_passes_errors_on() {
        let f = cube;
        let mut eval = |s: f64| Ok::<f64, ()>(s);
        let none = Budget::default();
        let (_, _, its, ok, _) =
            brent((1.0, 1.0), (2.0, 2.0), &f, 0.0, (2, &none), &mut eval).unwrap();
        assert!(!ok && its == 2);
        let mut fail = |_: f64| Err::<f64, &str>("no");
        assert_eq!(
            brent((1.0, 1.0), (2.0, 2.0), &f, 1e-14, (10, &none), &mut fail).unwrap_err(),
            "no"
        );
        // A passed deadline stops it before the first evaluation, at the feasible end f <= 0.
        let past = Budget::until(Some(std::time::Instant::now()));
        let (s, _, its, ok, why) =
            brent((1.0, 1.0), (2.0, 2.0), &f, 1e-14, (10, &past), &mut eval).unwrap();
        assert_eq!(
            (s, its, ok, why),
            (2.0, 0, false, Some(Interrupt::TimeLimit))
        );
    }
}
