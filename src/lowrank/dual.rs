//! Problem 1 for large sparse plants: the dual search of [`crate::design::trace_dual`] with
//! every matrix equation solved in low-rank form.
//!
//! The derivation is that of [`crate::design::trace_dual`]: the optimum of Problem 1 is the LQR
//! gain `K_nu = LQR(A, B, Q + C'C/nu, R)` at the multiplier `nu*` where the excess
//! `tr((P_K - P*) V)` equals `lambda`. In the low-rank setting ([`super`]):
//!
//! - each `K_nu` is one low-rank CARE ([`super::radi`]) with the factor `[Cq; C/sqrt(nu)]` of
//!   `Q + C'C/nu`; all of them share the [`ShiftPool`] of `A`, so a CARE at a new `nu` starts
//!   with the factorisations (and hence the shifts) of every earlier solve: after the first
//!   few multipliers no new sparse factorisation is needed at all;
//! - the excess is computed **without cancellation** from Lemma 1 in low-rank form:
//!   `(A+BK)'P~ + P~(A+BK) + K~'R K~ = 0` with `K~ = K - K*`, solved by LR-ADI with the factor
//!   `K~'L` (`R = LL'`), and `tr(P~ V) = ||Z~' E||_F^2`;
//! - at `nu*`: `J_s = tr(E'PE) = ||Z_P' E||_F^2` from the cost equation (3) with the factor
//!   `[Cq', K'L]`, `tr(W V) = ||Z_W' E||_F^2` from the Gramian equation (5) with the factor
//!   `C'`, and `tr(W) = ||Z_W||_F^2`;
//! - the root search is the dense one (bracketing in steps of 2 in `s = ln nu` from the natural
//!   scale `||C C'||_2 / ||Cq Cq'||_2`, then Brent's method on `ln(excess) - ln(lambda)`), so both
//!   paths visit the same multipliers and agree on `nu*`.
//!
//! Not warm-started from the previous `X_nu`: RADI can continue from `X_nu'` only when
//! `nu < nu'` (the new residual `R R' + (1/nu - 1/nu') C'C` must stay positive semidefinite),
//! and then it still has to reduce a residual of relative size `|nu'/nu - 1|` with a residual
//! factor `p` columns wider; over a bracketing step (`nu' / nu = e^2`) that saves nothing, and the
//! certified result at `nu*` would need a cold solve anyway for its factor. The reuse of the
//! factorisations is where the time goes, and that is shared.
//!
//! **What is checked, and what cannot be at this size.** Shapes, finiteness, `R` symmetric
//! positive definite. `A` is not checked for stability up front (its rightmost eigenvalue
//! would need an iterative eigensolver); RADI starts from `X = 0` and needs `A` Hurwitz, and an
//! unstable `A` makes it diverge, reported as [`LowRankError::NotConverged`]. The closed loops
//! `A + BK` are certified stable by the converged Lyapunov solves of `P~`, `P` and `W` with
//! `P, W >= 0` (an unstable mode excited by the right-hand side makes LR-ADI diverge); their
//! eigenvalues are not computed.

use super::adi::{AdiSettings, LowRankLyapunov, Operator, lyap_lr_faer};
use super::dense::{check_matrix, hcat, sym_norm2, to_faer};
use super::radi::{LowRankCare, RadiSettings, b_hat, care_lr_faer};
use super::sparse::{PoolStats, ShiftPool, ShiftPoolSettings, SparseMat};
use super::{LowRankError, check_positive};
use crate::Mat;
use crate::design::Status;
use serde::Serialize;
use std::sync::Mutex;
use std::time::Instant;

/// A validated Problem 1 in the low-rank setting ([`super`]): sparse `A`, dense `B`, `C`, the
/// factors `Cq` (`Q = Cq'Cq`) and `E` (`V = EE'`), and `R`. It owns the [`ShiftPool`] of `A`,
/// so repeated solves (a sweep over `lambda`) reuse the factorisations.
#[derive(Debug)]
pub struct LowRankProblem {
    /// Optional name.
    pub name: Option<String>,
    a: SparseMat,
    b: Mat,
    c: Mat,
    cq: Mat,
    r: Mat,
    e: Mat,
    bh: faer::Mat<f64>,
    l: Mat,
    pool: Mutex<ShiftPool>,
}

impl LowRankProblem {
    /// Validate the matrices `A` and `[B, C, Cq, R, E]` (module docs: what is checked) and set
    /// up the factorisation pool.
    pub fn new(
        name: Option<String>,
        a: SparseMat,
        [b, c, cq, r, e]: [Mat; 5],
        pool: ShiftPoolSettings,
    ) -> Result<Self, LowRankError> {
        let pool = ShiftPool::new(&a, pool)?;
        let n = a.nrows();
        check_matrix(&b, "B", Some(n), None)?;
        if b.ncols() == 0 {
            return Err(LowRankError::Dimension {
                what: "B".into(),
                expected: format!("{n}x(m >= 1)"),
                got: format!("{n}x0"),
            });
        }
        check_matrix(&c, "C", None, Some(n))?;
        check_matrix(&cq, "Q_factor (Cq)", None, Some(n))?;
        check_matrix(&e, "V_factor (E)", Some(n), None)?;
        let (bh, l) = b_hat(&b, &r)?;
        Ok(Self {
            name,
            a,
            b,
            c,
            cq,
            r,
            e,
            bh,
            l,
            pool: Mutex::new(pool),
        })
    }

    /// A problem from a generated model.
    pub fn from_model(
        model: &super::generate::SparseModel,
        pool: ShiftPoolSettings,
    ) -> Result<Self, LowRankError> {
        let dense = [&model.b, &model.c, &model.cq, &model.r, &model.e].map(Mat::clone);
        Self::new(Some(model.name.clone()), model.a.clone(), dense, pool)
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }
    /// Number of adversary outputs.
    pub fn p(&self) -> usize {
        self.c.nrows()
    }
    /// `A`.
    pub fn a(&self) -> &SparseMat {
        &self.a
    }
    /// `B`.
    pub fn b(&self) -> &Mat {
        &self.b
    }
    /// `C`.
    pub fn c(&self) -> &Mat {
        &self.c
    }
    /// `Cq` (`Q = Cq'Cq`).
    pub fn cq(&self) -> &Mat {
        &self.cq
    }
    /// `R`.
    pub fn r(&self) -> &Mat {
        &self.r
    }
    /// `E` (`V = EE'`).
    pub fn e(&self) -> &Mat {
        &self.e
    }

    /// Statistics of the factorisation pool.
    pub fn pool_stats(&self) -> PoolStats {
        self.pool.lock().map(|p| p.stats()).unwrap_or_default()
    }

    fn lock(&self) -> Result<std::sync::MutexGuard<'_, ShiftPool>, LowRankError> {
        self.pool.lock().map_err(|_| {
            LowRankError::Failed("the factorisation pool was poisoned by a panic".into())
        })
    }

    /// `tr(E' Z Z' E) = ||Z'E||_F^2`.
    fn trace_v(&self, z: &Mat) -> f64 {
        (z.transpose() * &self.e).norm_squared()
    }
}

/// The nominal LQR design `K* = -R^-1 B'P*` (eq. (6), `eq:realARE`), `P* = Z* Z*'`,
/// `J* = tr(P* V) = ||Z*'E||_F^2`, in low-rank form.
#[derive(Debug, Clone)]
pub struct LowRankLqr {
    /// The CARE solution (factor and evidence) and `K*`.
    pub care: LowRankCare,
    /// `J* = tr(E' P* E)`.
    pub cost: f64,
}

impl LowRankLqr {
    /// `K*` (paper convention).
    pub fn k(&self) -> &Mat {
        &self.care.k
    }
}

/// Solve the nominal LQR problem of `problem` by RADI.
pub fn lqr(problem: &LowRankProblem, settings: &RadiSettings) -> Result<LowRankLqr, LowRankError> {
    let mut pool = problem.lock()?;
    let c0 = to_faer(&problem.cq.transpose());
    let care = care_lr_faer(
        &mut pool,
        problem.bh.as_ref(),
        &problem.l,
        c0.as_ref(),
        settings,
    )?;
    let cost = problem.trace_v(&care.z);
    Ok(LowRankLqr { care, cost })
}

/// Settings of the low-rank dual search.
#[derive(Debug, Clone)]
pub struct LowRankDualSettings {
    /// Relative tolerance on `|ln(excess / lambda)|` (as [`crate::design::trace_dual::DualSettings`]).
    pub tolerance: f64,
    /// Maximum root-finding iterations after bracketing.
    pub max_iterations: usize,
    /// Search range for `nu` relative to the natural scale `||CC'|| / ||Cq Cq'||`.
    pub range: f64,
    /// The CARE solver's settings.
    pub radi: RadiSettings,
    /// The Lyapunov solver's settings.
    pub adi: AdiSettings,
    /// Deadline and cancellation, checked before every CARE solve; when they stop the search the
    /// feasible end of the bracket (or `K*`) is returned with [`Status::TimeLimit`] or
    /// [`Status::Cancelled`].
    pub budget: crate::cancel::Budget,
}

impl Default for LowRankDualSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 100,
            range: 1e12,
            radi: RadiSettings::default(),
            adi: AdiSettings::default(),
            budget: crate::cancel::Budget::default(),
        }
    }
}

/// The evidence of one low-rank solve.
#[derive(Debug, Clone, Serialize)]
pub struct SolveEvidence {
    /// Normalised residual recomputed from the returned factor.
    pub residual: f64,
    /// Its rounding floor.
    pub residual_floor: f64,
    /// The iteration's own residual estimate when it stopped.
    pub iteration_residual: f64,
    /// Rank of the returned factor.
    pub rank: usize,
    /// Columns before compression.
    pub raw_rank: usize,
    /// Iterations (ADI/RADI steps).
    pub iterations: usize,
    /// Distinct shifts used.
    pub distinct_shifts: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

fn distinct(shifts: &[faer::c64]) -> usize {
    let mut v: Vec<(u64, u64)> = shifts
        .iter()
        .map(|s| (s.re.to_bits(), s.im.to_bits()))
        .collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

impl From<&LowRankCare> for SolveEvidence {
    fn from(c: &LowRankCare) -> Self {
        Self {
            residual: c.residual,
            residual_floor: c.residual_floor,
            iteration_residual: c.radi_residual,
            rank: c.rank(),
            raw_rank: c.raw_rank,
            iterations: c.iterations,
            distinct_shifts: distinct(&c.shifts),
            seconds: c.seconds,
        }
    }
}

impl From<&LowRankLyapunov> for SolveEvidence {
    fn from(c: &LowRankLyapunov) -> Self {
        Self {
            residual: c.residual,
            residual_floor: c.residual_floor,
            iteration_residual: c.adi_residual,
            rank: c.rank(),
            raw_rank: c.raw_rank,
            iterations: c.iterations,
            distinct_shifts: distinct(&c.shifts),
            seconds: c.seconds,
        }
    }
}

/// The evidence of a low-rank Problem 1 design.
#[derive(Debug, Clone, Serialize)]
pub struct LowRankEvidence {
    /// The nominal CARE for `P*`.
    pub nominal_riccati: SolveEvidence,
    /// The CARE at `nu*` (absent when `C = 0` and `K*` is returned).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub riccati: Option<SolveEvidence>,
    /// Lemma 1's equation for `P~` at the returned gain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excess_lyapunov: Option<SolveEvidence>,
    /// The cost equation (3) for `P`.
    pub cost_lyapunov: SolveEvidence,
    /// The Gramian equation (5) for `W`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gramian_lyapunov: Option<SolveEvidence>,
    /// `|J_s - (J* + excess)| / J_s`: the cost equation against Lemma 1 (two independent
    /// routes to the same number).
    pub cost_consistency: f64,
    /// Largest normalised residual of all the solves above.
    pub max_residual: f64,
    /// Factorisation pool statistics (cumulative over the problem's lifetime).
    pub pool: PoolStats,
}

/// A low-rank Problem 1 design with its evidence. The field names follow the JSON of
/// `advobs design` where the quantity exists there (`K`, `lq_cost`, `trace_WV`, ...).
#[derive(Debug, Clone, Serialize)]
pub struct LowRankDesign {
    /// Trade-off parameter.
    pub lambda: f64,
    /// How the search stopped ([`Status::Converged`] only when certified).
    pub status: Status,
    /// The gain (paper convention `u = Kx`), `m x n`.
    #[serde(rename = "K", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub k: Mat,
    /// `lambda - tr((P - P*) V)` with the excess from Lemma 1.
    pub constraint_slack: f64,
    /// `nu*`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dual_multiplier: Option<f64>,
    /// `J_s(K) = tr(E'PE)`.
    pub lq_cost: f64,
    /// `J* = tr(E'P*E)`.
    pub lq_cost_optimal: f64,
    /// `tr((P - P*) V) = tr(E' P~ E)` (Lemma 1, no cancellation).
    pub lq_excess: f64,
    /// `tr(W V) = ||Z_W'E||_F^2`.
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W) = ||Z_W||_F^2`.
    #[serde(rename = "trace_W")]
    pub trace_w: f64,
    /// The nonzero eigenvalues of `W` (descending), from its factor.
    pub gramian_eigenvalues: Vec<f64>,
    /// Root-finding iterations after bracketing.
    pub iterations: usize,
    /// CARE solves (including the nominal one).
    pub riccati_solves: usize,
    /// Wall-clock seconds (excluding the nominal design).
    pub solve_seconds: f64,
    /// Residuals, ranks, iterations of every solve.
    pub evidence: LowRankEvidence,
    /// Remarks (why a status is not `converged`, edge cases met).
    pub notes: Vec<String>,
}

struct Point {
    nu: f64,
    k: Mat,
    excess: f64,
    care: LowRankCare,
    lyap: LowRankLyapunov,
}

struct Search<'a> {
    problem: &'a LowRankProblem,
    nominal: &'a LowRankLqr,
    settings: &'a LowRankDualSettings,
    pool: std::sync::MutexGuard<'a, ShiftPool>,
    solves: usize,
}

impl Search<'_> {
    /// `K_nu` by RADI and its excess by Lemma 1 (module docs).
    fn eval(&mut self, s: f64) -> Result<Point, LowRankError> {
        self.solves += 1;
        let nu = s.exp();
        let p = self.problem;
        let n = p.n();
        let weight = Mat::from_fn(p.cq.nrows() + p.c.nrows(), n, |i, j| {
            if i < p.cq.nrows() {
                p.cq[(i, j)]
            } else {
                p.c[(i - p.cq.nrows(), j)] / nu.sqrt()
            }
        });
        let c0 = to_faer(&weight.transpose());
        let care = care_lr_faer(
            &mut self.pool,
            p.bh.as_ref(),
            &p.l,
            c0.as_ref(),
            &self.settings.radi,
        )?;
        let k = care.k.clone();
        let (excess, lyap) = excess(&mut self.pool, p, self.nominal, &k, &self.settings.adi)?;
        Ok(Point {
            nu,
            k,
            excess,
            care,
            lyap,
        })
    }
}

/// `tr(P~ V)` by Lemma 1 in low-rank form, with the Lyapunov solve's evidence.
fn excess(
    pool: &mut ShiftPool,
    p: &LowRankProblem,
    nominal: &LowRankLqr,
    k: &Mat,
    settings: &AdiSettings,
) -> Result<(f64, LowRankLyapunov), LowRankError> {
    let kt = k - nominal.k();
    let g = kt.transpose() * &p.l;
    let op = Operator::closed_loop_adjoint(&p.b, k);
    let lyap = lyap_lr_faer(pool, &op, to_faer(&g).as_ref(), settings)?;
    Ok((p.trace_v(&lyap.z), lyap))
}

/// Solve Problem 1 by the low-rank dual search (module docs). `nominal` is [`lqr`] of
/// `problem`.
pub fn solve(
    problem: &LowRankProblem,
    nominal: &LowRankLqr,
    lambda: f64,
    settings: &LowRankDualSettings,
) -> Result<LowRankDesign, LowRankError> {
    check_positive("lambda", lambda)?;
    if nominal.care.z.nrows() != problem.n() || nominal.k().nrows() != problem.m() {
        return Err(LowRankError::Dimension {
            what: "nominal design".into(),
            expected: format!("n = {}, m = {}", problem.n(), problem.m()),
            got: format!(
                "n = {}, m = {}",
                nominal.care.z.nrows(),
                nominal.k().nrows()
            ),
        });
    }
    let start = Instant::now();
    let mut notes = Vec::new();
    let pool = problem.lock()?;
    let mut search = Search {
        problem,
        nominal,
        settings,
        pool,
        solves: 0,
    };
    let cnorm = sym_norm2(to_faer(&(&problem.c * problem.c.transpose())).as_ref());
    if cnorm == 0.0 {
        notes.push("C = 0: the adversary sees nothing and K* is optimal".to_string());
        let k = nominal.k().clone();
        let mut d = finish(
            &mut search,
            lambda,
            k,
            None,
            Status::Converged,
            (0, start),
            notes,
        )?;
        certify(&mut d, lambda);
        return Ok(d);
    }
    let qnorm = sym_norm2(to_faer(&(&problem.cq * problem.cq.transpose())).as_ref());
    let scale = if qnorm > 0.0 { cnorm / qnorm } else { cnorm };
    let (s_lo, s_hi) = ((scale / settings.range).ln(), (scale * settings.range).ln());
    if !(s_lo.is_finite() && s_hi.is_finite() && s_lo < s_hi) {
        return Err(LowRankError::Failed(format!(
            "dual search: the multiplier range [{:e}, {:e}] (scale ||CC'|| / ||Cq Cq'|| = \
             {scale:e}, range {:e}) is not finite",
            scale / settings.range,
            scale * settings.range,
            settings.range
        )));
    }
    let target = lambda.ln();
    let f = |p: &Point| p.excess.max(f64::MIN_POSITIVE).ln() - target;
    // When the budget stops the search: the feasible end of the bracket, else K* (excess 0).
    let stop = |search: &mut Search<'_>,
                why: crate::cancel::Interrupt,
                feasible: Option<Point>,
                its: usize,
                mut notes: Vec<String>|
     -> Result<LowRankDesign, LowRankError> {
        let status = crate::design::root::stopped_status(why, feasible.is_some(), &mut notes);
        let solves = search.solves;
        match feasible {
            Some(p) => finish_point(search, lambda, p, status, (solves, its, start), notes),
            None => {
                let k = search.nominal.k().clone();
                let mut d = finish(search, lambda, k, None, status, (solves, start), notes)?;
                certify(&mut d, lambda);
                Ok(d)
            }
        }
    };

    // Bracket: f decreasing in s; need f(a) >= 0 >= f(b).
    let s0 = scale.ln();
    let p0 = search.eval(s0)?;
    let (mut a, mut pa, mut b, mut pb);
    if f(&p0) > 0.0 {
        (a, pa) = (s0, p0);
        let mut s = s0;
        loop {
            if let Some(why) = settings.budget.interrupted() {
                return stop(&mut search, why, None, 0, notes);
            }
            s += 2.0;
            if s > s_hi {
                return Err(LowRankError::Failed(format!(
                    "dual search: the excess stays above lambda = {lambda:e} up to nu = {:.3e}",
                    s_hi.exp()
                )));
            }
            let p = search.eval(s)?;
            if f(&p) <= 0.0 {
                (b, pb) = (s, p);
                break;
            }
            (a, pa) = (s, p);
        }
    } else {
        (b, pb) = (s0, p0);
        let mut s = s0;
        loop {
            if let Some(why) = settings.budget.interrupted() {
                return stop(&mut search, why, Some(pb), 0, notes);
            }
            s -= 2.0;
            let p = if s < s_lo { None } else { search.eval(s).ok() };
            match p {
                Some(p) if f(&p) >= 0.0 => {
                    (a, pa) = (s, p);
                    break;
                }
                Some(p) => {
                    (b, pb) = (s, p);
                }
                None => {
                    notes.push(format!(
                        "the performance constraint is inactive in the search range: the \
                         excess reached only {:.6e} < lambda = {lambda:e} at nu = {:.3e}; the \
                         returned gain is that point (tr(W V) keeps decreasing as nu -> 0)",
                        pb.excess, pb.nu
                    ));
                    let solves = search.solves;
                    return finish_point(
                        &mut search,
                        lambda,
                        pb,
                        Status::ConstraintInactive,
                        (solves, 0, start),
                        notes,
                    );
                }
            }
        }
    }

    // Brent's method on [a, b] (f(a) >= 0 >= f(b)), as the dense search.
    let (_, pb, iterations, converged, why) = crate::design::root::brent(
        (a, pa),
        (b, pb),
        &f,
        settings.tolerance,
        (settings.max_iterations, &settings.budget),
        &mut |s| search.eval(s),
    )?;
    if let Some(why) = why {
        return stop(&mut search, why, Some(pb), iterations, notes);
    }
    let status =
        crate::design::root::search_status(converged, iterations, pb.excess, lambda, &mut notes);
    let solves = search.solves;
    finish_point(
        &mut search,
        lambda,
        pb,
        status,
        (solves, iterations, start),
        notes,
    )
}

fn finish_point(
    search: &mut Search<'_>,
    lambda: f64,
    point: Point,
    status: Status,
    (solves, iterations, start): (usize, usize, Instant),
    notes: Vec<String>,
) -> Result<LowRankDesign, LowRankError> {
    let mut d = finish(
        search,
        lambda,
        point.k.clone(),
        Some(point.nu),
        status,
        (solves, start),
        notes,
    )?;
    d.iterations = iterations;
    d.lq_excess = point.excess;
    d.constraint_slack = lambda - point.excess;
    d.evidence.riccati = Some(SolveEvidence::from(&point.care));
    d.evidence.excess_lyapunov = Some(SolveEvidence::from(&point.lyap));
    d.evidence.cost_consistency = (d.lq_cost - (d.lq_cost_optimal + point.excess)).abs()
        / d.lq_cost.abs().max(f64::MIN_POSITIVE);
    certify(&mut d, lambda);
    Ok(d)
}

/// The cost and the adversary's Gramian of one gain, in low-rank form (the metrics of
/// [`crate::metrics::GainMetrics`] that have one).
#[derive(Debug, Clone, Serialize)]
pub struct LowRankGain {
    /// `J_s(K) = tr(E'PE)` from the cost equation (3).
    pub lq_cost: f64,
    /// `tr(W V) = ||Z_W'E||_F^2` from the Gramian equation (5).
    pub trace_wv: f64,
    /// `tr(W) = ||Z_W||_F^2`.
    pub trace_w: f64,
    /// The nonzero eigenvalues of `W` (descending), from its factor.
    pub gramian_eigenvalues: Vec<f64>,
    /// The cost equation's solve.
    pub cost_lyapunov: SolveEvidence,
    /// The Gramian equation's solve (absent when `C` has no rows).
    pub gramian_lyapunov: Option<SolveEvidence>,
}

/// [`LowRankGain`] of the gain `k` (`m x n`, paper convention) on `problem`: two LR-ADI solves
/// with the closed loop `A + BK` (eq. 3 with the factor `[Cq', K'L]`, eq. 5 with `C'`). An
/// unstable closed loop makes them fail ([`LowRankError::NotConverged`]).
pub fn evaluate_gain(
    problem: &LowRankProblem,
    k: &Mat,
    settings: &AdiSettings,
) -> Result<LowRankGain, LowRankError> {
    check_matrix(k, "K", Some(problem.m()), Some(problem.n()))?;
    let mut pool = problem.lock()?;
    gain_of(&mut pool, problem, k, settings)
}

fn gain_of(
    pool: &mut ShiftPool,
    p: &LowRankProblem,
    k: &Mat,
    adi: &AdiSettings,
) -> Result<LowRankGain, LowRankError> {
    let n = p.n();
    let op = Operator::closed_loop_adjoint(&p.b, k);
    let kl = k.transpose() * &p.l;
    let g = hcat(
        &[to_faer(&p.cq.transpose()).as_ref(), to_faer(&kl).as_ref()],
        n,
    );
    let cost = lyap_lr_faer(pool, &op, g.as_ref(), adi)?;
    let gram = if p.c.nrows() > 0 {
        Some(lyap_lr_faer(
            pool,
            &op,
            to_faer(&p.c.transpose()).as_ref(),
            adi,
        )?)
    } else {
        None
    };
    let lq_cost = p.trace_v(&cost.z);
    let (trace_wv, trace_w, eig) = match &gram {
        Some(w) => {
            let zz = w.z.transpose() * &w.z;
            let mut ev = crate::linalg::sym_eigenvalues(&zz);
            ev.retain(|v| *v > 0.0);
            (p.trace_v(&w.z), w.z.norm_squared(), ev)
        }
        None => (0.0, 0.0, Vec::new()),
    };
    Ok(LowRankGain {
        lq_cost,
        trace_wv,
        trace_w,
        gramian_eigenvalues: eig,
        cost_lyapunov: SolveEvidence::from(&cost),
        gramian_lyapunov: gram.as_ref().map(SolveEvidence::from),
    })
}

/// The cost and Gramian of the returned gain, and the assembled result.
fn finish(
    search: &mut Search<'_>,
    lambda: f64,
    k: Mat,
    nu: Option<f64>,
    status: Status,
    (solves, start): (usize, Instant),
    notes: Vec<String>,
) -> Result<LowRankDesign, LowRankError> {
    let p = search.problem;
    let g = gain_of(&mut search.pool, p, &k, &search.settings.adi)?;
    let (lq_cost, trace_wv, trace_w, eig) =
        (g.lq_cost, g.trace_wv, g.trace_w, g.gramian_eigenvalues);
    let nominal_ev = SolveEvidence::from(&search.nominal.care);
    let cost_ev = g.cost_lyapunov;
    let gram_ev = g.gramian_lyapunov;
    let j_star = search.nominal.cost;
    let mut d = LowRankDesign {
        lambda,
        status,
        k,
        constraint_slack: lambda,
        dual_multiplier: nu,
        lq_cost,
        lq_cost_optimal: j_star,
        lq_excess: 0.0,
        trace_wv,
        trace_w,
        gramian_eigenvalues: eig,
        iterations: 0,
        riccati_solves: solves + 1,
        solve_seconds: 0.0,
        evidence: LowRankEvidence {
            nominal_riccati: nominal_ev,
            riccati: None,
            excess_lyapunov: None,
            cost_lyapunov: cost_ev,
            gramian_lyapunov: gram_ev,
            cost_consistency: (lq_cost - j_star).abs() / lq_cost.abs().max(f64::MIN_POSITIVE),
            max_residual: 0.0,
            pool: search.pool.stats(),
        },
        notes,
    };
    d.solve_seconds = start.elapsed().as_secs_f64();
    Ok(d)
}

/// The certification rule: converged search, the constraint met (the dense rule's slack
/// tolerance), the two routes to `J_s` in agreement, every residual within its tolerance.
fn certify(d: &mut LowRankDesign, lambda: f64) {
    let ev = &mut d.evidence;
    let all: Vec<&SolveEvidence> = [
        Some(&ev.nominal_riccati),
        ev.riccati.as_ref(),
        ev.excess_lyapunov.as_ref(),
        Some(&ev.cost_lyapunov),
        ev.gramian_lyapunov.as_ref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    ev.max_residual = all.iter().fold(0.0, |m, e| m.max(e.residual));
    if d.status != Status::Converged {
        return;
    }
    let slack_tol = 1e-7 * lambda.max(d.lq_cost_optimal * 1e-12);
    if d.constraint_slack < -slack_tol {
        d.status = Status::NotCertified;
        d.notes.push(format!(
            "constraint violated: slack {:.3e}",
            d.constraint_slack
        ));
    }
    if !(ev.cost_consistency <= 1e-6) {
        d.status = Status::NotCertified;
        d.notes.push(format!(
            "J_s from the cost equation and J* + excess (Lemma 1) disagree: relative difference \
             {:.3e}",
            ev.cost_consistency
        ));
    }
}
