//! The fuzz harness: decode bytes into inputs, call the library, check what a result claims.
//!
//! Shared by the cargo-fuzz targets (`fuzz/fuzz_targets/*.rs`) and the regression tests
//! (`tests/fuzz_regressions.rs` includes this file with `#[path]`), so a saved crash input is
//! replayed through exactly the code that found it. A panic here is a bug: either the library
//! panicked, or it returned a result whose claims (converged, certified, stabilizing, small
//! residual, feasible) an independent recomputation contradicts.
//!
//! Only `advobs` and `nalgebra` are used, and no `unsafe`.

use advobs::Mat;
use advobs::design::Status;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::linalg;
use advobs::model::{DesignDefaults, Problem};
use advobs::{adversary, bounds, lqr, metrics};

// ---------------------------------------------------------------------------------------------
// Target 1: problem files.

/// Parse arbitrary bytes as a problem file. On success the problem must satisfy the documented
/// validation and survive a round trip through [`Problem::to_toml_string`] bit for bit; on
/// failure the message must name the file.
pub fn problem_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Problem::from_toml_str(text, "fuzz.toml") {
        Ok(p) => {
            check_problem(&p);
            let back = p.to_toml_string();
            let q = match Problem::from_toml_str(&back, "roundtrip.toml") {
                Ok(q) => q,
                Err(e) => panic!("to_toml_string output does not parse back: {e}\n{back}"),
            };
            assert_eq!(p.name, q.name, "name changed in the round trip");
            for (x, y, what) in [
                (&p.a, &q.a, "A"),
                (&p.b, &q.b, "B"),
                (&p.c, &q.c, "C"),
                (&p.q, &q.q, "Q"),
                (&p.r, &q.r, "R"),
                (&p.v, &q.v, "V"),
            ] {
                assert!(bit_equal(x, y), "{what} changed in the round trip");
            }
            assert_eq!(p.design, q.design, "[design] changed in the round trip");
            assert_eq!(
                p.simulation, q.simulation,
                "[simulation] changed in the round trip"
            );
            assert_eq!(p.controllability(), q.controllability());
        }
        Err(e) => {
            let msg = e.to_string();
            assert_eq!(e.file(), "fuzz.toml");
            assert!(
                msg.starts_with("fuzz.toml"),
                "message must name the file: {msg}"
            );
            assert!(!msg.contains('\n'), "messages are one line: {msg:?}");
        }
    }
}

/// The documented invariants of a validated problem.
fn check_problem(p: &Problem) {
    let (n, m) = (p.n(), p.m());
    assert!(n >= 1 && m >= 1 && p.p() >= 1);
    assert_eq!(p.a.shape(), (n, n));
    assert_eq!(p.b.shape(), (n, m));
    assert_eq!(p.c.ncols(), n);
    assert_eq!(p.q.shape(), (n, n));
    assert_eq!(p.r.shape(), (m, m));
    assert_eq!(p.v.shape(), (n, n));
    for (x, what) in [
        (&p.a, "A"),
        (&p.b, "B"),
        (&p.c, "C"),
        (&p.q, "Q"),
        (&p.r, "R"),
        (&p.v, "V"),
    ] {
        assert!(
            linalg::is_finite(x),
            "{what} of a validated problem is not finite"
        );
    }
    for (x, what) in [(&p.q, "Q"), (&p.r, "R"), (&p.v, "V")] {
        assert!(
            bit_equal(x, &x.transpose()),
            "{what} is not exactly symmetric"
        );
    }
}

fn bit_equal(x: &Mat, y: &Mat) -> bool {
    x.shape() == y.shape()
        && x.iter()
            .zip(y.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits())
}

// ---------------------------------------------------------------------------------------------
// Target 2: solver entry points.

/// Values that break numerical code: signed zeros, non-finite values, extreme magnitudes.
const SPECIAL: [f64; 32] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    1e150,
    -1e150,
    1e-150,
    1e12,
    1e-12,
    -1e12,
    1e6,
    1e-6,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    1e-9,
    1e9,
    0.5,
    2.0,
    -2.0,
    1e-3,
    1e3,
    1e-15,
    1.0 + f64::EPSILON,
];

/// A byte reader that yields zeros once the data runs out.
struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    /// One number: a small multiple of 1/8 (tags 0..=127, 64 is zero), a special value
    /// (128..=191) or 8 raw little-endian bytes (192..=255).
    fn num(&mut self) -> f64 {
        match self.byte() {
            t @ 0..=127 => (f64::from(t) - 64.0) / 8.0,
            t @ 128..=191 => SPECIAL[usize::from(t - 128) % SPECIAL.len()],
            _ => {
                let mut b = [0u8; 8];
                for x in &mut b {
                    *x = self.byte();
                }
                f64::from_le_bytes(b)
            }
        }
    }

    fn mat(&mut self, rows: usize, cols: usize) -> Mat {
        let mut m = Mat::zeros(rows, cols);
        for i in 0..rows {
            for j in 0..cols {
                m[(i, j)] = self.num();
            }
        }
        m
    }

    /// A `d x d` weight: mode 0 a raw matrix, 1 a diagonal, 2 `M M' + diag`, 3 a multiple of I.
    fn weight(&mut self, d: usize, mode: u8) -> Mat {
        match mode % 4 {
            0 => self.mat(d, d),
            1 => Mat::from_diagonal(&advobs::Vector::from_fn(d, |_, _| self.num())),
            2 => {
                let f = self.mat(d, d);
                let diag = advobs::Vector::from_fn(d, |_, _| self.num());
                &f * f.transpose() + Mat::from_diagonal(&diag)
            }
            _ => Mat::identity(d, d) * self.num(),
        }
    }
}

/// Decoded inputs of the solver target.
#[derive(Debug, Clone)]
pub struct SolverInput {
    /// State matrix (n x n).
    pub a: Mat,
    /// Input matrix (n x m).
    pub b: Mat,
    /// Adversary's sensors (p x n).
    pub c: Mat,
    /// State weight.
    pub q: Mat,
    /// Input weight.
    pub r: Mat,
    /// Initial-state covariance.
    pub v: Mat,
    /// A gain to analyse (m x n), added to `K*` when `perturb_nominal`.
    pub k: Mat,
    /// Whether `k` is a perturbation of `K*` (else it is used as is).
    pub perturb_nominal: bool,
    /// Trade-off parameter (any value, also invalid ones).
    pub lambda: f64,
    /// Regularisation (any value).
    pub epsilon: f64,
    /// Requested poles for pole placement.
    pub poles: Vec<(f64, f64)>,
    /// More numbers after the poles (zero when the data runs out): the `sweep_bounds` target's
    /// second `lambda` and sweep options, the `discrete` target's sample time and cross-weight
    /// scale.
    pub extra: [f64; EXTRA],
}

/// Decode the solver target's bytes: a header byte fixes `n` (1..=5), `m` (1..=3), `p` (1..=3),
/// a flag byte the weight modes; then the matrices, `K`, `lambda`, `epsilon`, the poles and
/// [`EXTRA`] more numbers.
pub fn decode(data: &[u8]) -> SolverInput {
    decode_with(data, 5)
}

/// How many numbers [`SolverInput::extra`] holds.
pub const EXTRA: usize = 3;

/// [`decode`] with `n` in `1..=max_n`: `n = 1 + h % max_n`, `m = 1 + (h / max_n) % 3`,
/// `p = 1 + (h / (3 max_n)) % 3` for the header byte `h` (`max_n = 5` is [`decode`]).
pub fn decode_with(data: &[u8], max_n: usize) -> SolverInput {
    let mut r = Bytes { data, pos: 0 };
    let h = usize::from(r.byte());
    let max_n = max_n.max(1);
    let (n, m, p) = (
        1 + h % max_n,
        1 + (h / max_n) % 3,
        1 + (h / (3 * max_n)) % 3,
    );
    let flags = r.byte();
    let a = r.mat(n, n);
    let b = r.mat(n, m);
    let c = r.mat(p, n);
    let q = r.weight(n, flags);
    let rw = r.weight(m, flags >> 2);
    let v = r.weight(n, flags >> 4);
    let k = r.mat(m, n);
    let perturb_nominal = flags & 0x40 == 0;
    let lambda = r.num();
    let epsilon = r.num();
    let complex = flags & 0x80 != 0;
    let mut poles = Vec::with_capacity(n);
    while poles.len() < n {
        let re = r.num();
        if complex && poles.len() + 1 < n {
            let im = r.num();
            poles.push((re, im));
            poles.push((re, -im));
        } else {
            poles.push((re, 0.0));
        }
    }
    let extra = std::array::from_fn(|_| r.num());
    SolverInput {
        a,
        b,
        c,
        q,
        r: rw,
        v,
        k,
        perturb_nominal,
        lambda,
        epsilon,
        poles,
        extra,
    }
}

/// Run every solver entry point on the decoded input and check the claims of what succeeds.
pub fn solvers(data: &[u8]) {
    let x = decode(data);
    if debug() {
        eprintln!("{x:#?}");
    }
    run_solvers(&x);
}

/// `ADVOBS_FUZZ_DEBUG` is set: print the decoded input and intermediate results.
fn debug() -> bool {
    std::env::var_os("ADVOBS_FUZZ_DEBUG").is_some()
}

/// The `solvers` fuzz target: [`solvers`] on inputs with `n <= 4` (`decode`'s `n = 5` is
/// skipped, so that an execution stays around a millisecond: the CARE, Lyapunov and
/// eigenvalue solves are `O(n^3)` and the dual search runs up to [`FUZZ_DUAL_ITERATIONS`] of
/// them). Saved regression inputs with `n = 5` are still replayed by [`solvers`] itself.
pub fn solvers_fuzz(data: &[u8]) {
    if data.first().is_some_and(|h| h % 5 == 4) {
        return;
    }
    solvers(data);
}

/// Iteration cap of the dual search in the harness. The search converges in a handful of
/// Newton steps on a well-posed input; the cap keeps a pathological one from costing hundreds of
/// CARE solves (a capped search reports `MaxIterations`, and its result is still checked).
pub const FUZZ_DUAL_ITERATIONS: usize = 20;

/// Iteration cap of the discrete dual search (regula falsi after the bracket) in the harness:
/// each step is a DARE and a Stein solve, the bulk of a `discrete` execution.
pub const FUZZ_DISCRETE_DUAL_ITERATIONS: usize = 10;

/// Stages of an execution, timed when `ADVOBS_FUZZ_PROFILE` is set (see [`profile`]).
const STAGES: [&str; 10] = [
    "raw",
    "place",
    "mismatched",
    "validated",
    "bounds",
    "dual",
    "sweep",
    "robustness",
    "c2d",
    "discrete",
];

/// Cumulative nanoseconds per stage and the number of executions.
static PROFILE: std::sync::Mutex<([u128; STAGES.len()], u64)> =
    std::sync::Mutex::new(([0; STAGES.len()], 0));

fn profiling() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("ADVOBS_FUZZ_PROFILE").is_some())
}

/// Run `f` as stage `i`; with `ADVOBS_FUZZ_PROFILE` set, its time is added to stage `i`.
fn stage<T>(i: usize, f: impl FnOnce() -> T) -> T {
    if !profiling() {
        return f();
    }
    let t = std::time::Instant::now();
    let out = f();
    let dt = t.elapsed().as_nanos();
    if let Ok(mut p) = PROFILE.lock() {
        p.0[i] += dt;
    }
    out
}

/// Count one execution; every 1000 (with `ADVOBS_FUZZ_PROFILE` set) print the mean time per
/// execution of each stage to stderr, to see what dominates a target's executions.
fn profile() {
    if !profiling() {
        return;
    }
    let Ok(mut p) = PROFILE.lock() else {
        return;
    };
    p.1 += 1;
    if p.1 % 1000 == 0 {
        let total: u128 = p.0.iter().sum();
        let mut line = format!(
            "profile after {} executions: {:.1} us/exec;",
            p.1,
            total as f64 / p.1 as f64 / 1e3
        );
        for (name, t) in STAGES.iter().zip(p.0.iter()) {
            if *t > 0 {
                line += &format!(" {name} {:.1}", *t as f64 / p.1 as f64 / 1e3);
            }
        }
        eprintln!("{line}");
    }
}

/// [`solvers`] on an already decoded input (the regression tests build some inputs by hand).
pub fn run_solvers(x: &SolverInput) {
    stage(0, || raw_solvers(x));
    stage(1, || place_checks(x));
    stage(2, || mismatched_shapes(x));
    stage(3, || validated_solvers(x));
    profile();
}

/// Raw linear algebra on unvalidated matrices.
fn raw_solvers(x: &SolverInput) {
    if let Ok(l) = linalg::lyap(&x.a, &x.q) {
        assert_eq!(l.x.shape(), x.a.shape());
        assert!(linalg::is_finite(&l.x), "lyap returned a non-finite X");
    }
    if let Ok(l) = linalg::lyap_adjoint(&x.a, &x.q) {
        assert!(
            linalg::is_finite(&l.x),
            "lyap_adjoint returned a non-finite X"
        );
    }
    if let Ok(s) = linalg::care(&x.a, &x.b, &x.q, &x.r) {
        check_care(
            &x.a,
            &x.b,
            &x.q,
            &x.r,
            &s.x,
            &s.gain,
            s.residual,
            s.max_real_closed_loop,
        );
    }
    if let Ok(l) = lqr::lqr(&x.a, &x.b, &x.q, &x.r, &x.v) {
        assert!(
            l.cost.is_finite(),
            "lqr returned a non-finite cost {}",
            l.cost
        );
        check_care(
            &x.a,
            &x.b,
            &x.q,
            &x.r,
            &l.p,
            &(-&l.k),
            l.riccati_residual,
            l.max_real_closed_loop,
        );
    }
}

/// The validated path: everything a command would run.
fn validated_solvers(x: &SolverInput) {
    let Ok(problem) = Problem::new(
        None,
        x.a.clone(),
        x.b.clone(),
        x.c.clone(),
        x.q.clone(),
        x.r.clone(),
        x.v.clone(),
        DesignDefaults::default(),
    ) else {
        return;
    };
    check_problem(&problem);
    let Ok(nominal) = lqr::lqr_for(&problem) else {
        return;
    };
    check_care(
        &problem.a,
        &problem.b,
        &problem.q,
        &problem.r,
        &nominal.p,
        &(-&nominal.k),
        nominal.riccati_residual,
        nominal.max_real_closed_loop,
    );
    let eps = Some(x.epsilon);
    if let Ok(m) = metrics::evaluate(&problem, &nominal, &nominal.k, eps) {
        assert!(m.evidence.max_real_closed_loop_eigenvalue < 0.0);
    }
    let k = if x.perturb_nominal {
        &nominal.k + &x.k
    } else {
        x.k.clone()
    };
    if let Ok(m) = metrics::evaluate(&problem, &nominal, &k, eps) {
        assert!(m.evidence.max_real_closed_loop_eigenvalue < 0.0);
        assert_eq!(m.k.shape(), k.shape());
    }
    let _ = metrics::evaluate(&problem, &nominal, &k.transpose(), eps);
    let _ = metrics::evaluate_with(&problem, &nominal, &k, eps, &problem.b.transpose());
    let _ = bounds::lq_excess(&problem, &nominal, &k);

    let bnds = stage(4, || {
        let bnds = bounds::Bounds::new(&problem, &nominal, x.epsilon).ok();
        if let Some(b) = &bnds {
            for l in [
                x.lambda,
                -x.lambda,
                0.0,
                f64::NAN,
                f64::INFINITY,
                1e-300,
                1e300,
            ] {
                let at = b.at(l);
                let _ = (at.f, at.trace_lower_bound, at.trace_inverse_upper_bound);
                let _ = b.lambda_of_f(l);
                let _ = b.lambda_of_f_bisection(l);
            }
        }
        if let Some(subsets) = bounds::nonempty_subsets(problem.p(), problem.p(), 64) {
            let _ = bounds::certify(&problem, &nominal, &k, &subsets, x.epsilon, 1e-9);
        }
        bnds
    });

    let settings = DualSettings {
        max_iterations: FUZZ_DUAL_ITERATIONS,
        epsilon: (x.epsilon.is_finite() && x.epsilon > 0.0).then_some(x.epsilon),
        ..DualSettings::default()
    };
    stage(5, || {
        for lambda in [x.lambda, x.lambda.abs() * nominal.cost] {
            let Ok(d) = trace_dual::solve(&problem, &nominal, lambda, &settings) else {
                continue;
            };
            check_dual(&problem, &nominal, lambda, &d, bnds.as_ref());
        }
    });
}

/// Entry points called with operands whose shapes do not fit: they must return errors, never
/// panic on a shape mismatch. A call whose operands happen to fit (the decoded sizes make `B`
/// square, say) is skipped: it would be a full, unchecked solve on an input the checked calls
/// already cover, and it cost a third of an execution.
fn mismatched_shapes(x: &SolverInput) {
    let (a, b, c, q, r, k) = (&x.a, &x.b, &x.c, &x.q, &x.r, &x.k);
    let n = a.nrows();
    let ct = c.transpose();
    if b.ncols() != n {
        let _ = linalg::lyap(a, b);
        let _ = linalg::lyap_adjoint(b, q);
        let _ = linalg::care(a, b, r, q);
        let _ = linalg::care(b, a, q, r);
        let _ = lqr::lqr(a, b, q, r, k);
    }
    if ct.ncols() != b.ncols() {
        let _ = linalg::care(a, &ct, q, r);
    }
    if b.ncols() != n {
        // A not square; C (here B) with the wrong number of columns.
        let _ = adversary::place::place(b, b, &x.poles);
        let _ = adversary::place::place_observer(a, b, &x.poles);
    }
    if n > 1 {
        let _ = adversary::place::place(a, &b.rows(1, n - 1).into_owned(), &x.poles);
    }
    let _ = adversary::place::place(a, b, &x.poles[1..]);
}

/// A CARE solution that was returned as `Ok` must be what it claims: finite, symmetric,
/// stabilizing, with a small residual, recomputed here from the gain (`X B R^-1 B' X` as
/// `gain' R gain`) rather than with the solver's factored form. `claimed_max_re` is the
/// solver's own evidence (largest real part of the closed-loop eigenvalues).
#[allow(clippy::too_many_arguments)]
fn check_care(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    x: &Mat,
    gain: &Mat,
    claimed: f64,
    claimed_max_re: f64,
) {
    let n = a.nrows();
    assert_eq!(x.shape(), (n, n));
    assert_eq!(gain.shape(), (b.ncols(), n));
    assert!(
        linalg::is_finite(x) && linalg::is_finite(gain),
        "non-finite CARE solution"
    );
    // The evidence must be what `CareSettings::default()` certifies.
    assert!(
        claimed <= 1e-10,
        "CARE returned Ok with claimed residual {claimed:e}"
    );
    assert!(
        claimed_max_re < 0.0,
        "CARE returned Ok with claimed closed-loop max Re = {claimed_max_re:e}"
    );
    // Both recomputations below go through the gain `R^-1 B'X`, which carries a relative error
    // of about cond(R) eps: they say nothing for badly conditioned R (the solver certifies the
    // factored form `A - F F'X` instead), so there only the evidence above is checked.
    let ev = linalg::sym_eigenvalues(r);
    let cond_r = ev.first().copied().unwrap_or(1.0) / ev.last().copied().unwrap_or(1.0);
    if !(cond_r.abs() <= 1e8) {
        return;
    }
    let cl = a - b * gain;
    if let Some(ev) = linalg::closed_loop_eigenvalues(&cl) {
        let scale = a.norm() + (b * gain).norm();
        let (max_re, tol) = rightmost_with_tolerance(&ev, scale);
        assert!(
            max_re < tol,
            "CARE returned Ok but A - B gain has an eigenvalue with Re = {max_re:e} (tolerance \
             {tol:e})"
        );
    }
    let xa = x * a;
    let quad = gain.transpose() * r * gain;
    let res = &xa + xa.transpose() - &quad + q;
    let scale = 2.0 * xa.norm() + quad.norm() + q.norm();
    let rel = res.norm() / scale;
    if rel.is_finite() && scale.is_finite() && scale > 1e-250 && scale < 1e250 {
        // Loose: the recomputation goes through the gain, which loses digits when R is
        // ill-conditioned; a wrong solution has a residual of order 1.
        assert!(
            rel <= 1e-5,
            "CARE returned Ok with claimed residual {claimed:e} but recomputed {rel:e}"
        );
    }
}

/// The rightmost eigenvalue's real part and how far right of the axis rounding can move it.
///
/// A simple eigenvalue of a matrix of size `scale` moves by about `eps scale` (times its
/// condition number) under rounding; one in a (nearly) defective cluster of `k` eigenvalues by
/// about `eps^(1/k) scale`. A stabilizing solution whose closed loop has such a cluster near the
/// axis (an uncontrollable Jordan block at `-1e-12`, say) may legitimately show `Re > 0` here,
/// whereas a wrong (non-stabilizing) solution mirrors an eigenvalue to `Re ~ |l|`.
fn rightmost_with_tolerance(ev: &[(f64, f64)], scale: f64) -> (f64, f64) {
    let Some(&(re, im)) = ev.iter().max_by(|x, y| x.0.total_cmp(&y.0)) else {
        return (f64::NEG_INFINITY, 0.0);
    };
    let radius = 1e-3 * scale;
    let k = ev
        .iter()
        .filter(|&&(r2, i2)| (r2 - re).hypot(i2 - im) <= radius)
        .count()
        .max(1);
    let tol = if k == 1 {
        1e-9
    } else {
        (1e-13f64).powf(1.0 / k as f64) * 10.0
    };
    (re, tol * scale)
}

/// A converged Problem 1 design must be feasible (recomputed excess within lambda), stabilizing
/// and respect Theorem 2's lower bound `tr(W V) >= J_1 lower bound`.
fn check_dual(
    p: &Problem,
    nominal: &advobs::lqr::Lqr,
    lambda: f64,
    d: &advobs::design::DesignResult,
    bnds: Option<&bounds::Bounds>,
) {
    let k = &d.metrics.k;
    if debug() {
        eprintln!(
            "dual at lambda = {lambda:e}: {:?}, nu = {:?}, excess {:e}, J* = {:e}, K = {k}, \
             notes {:?}",
            d.status, d.dual_multiplier, d.metrics.lq_excess, nominal.cost, d.notes
        );
    }
    assert!(linalg::is_finite(k), "design returned a non-finite gain");
    assert!(d.metrics.evidence.max_real_closed_loop_eigenvalue < 0.0);
    if d.status != Status::Converged {
        return;
    }
    // Independent excess, twice: J_s - J* with P from its own Lyapunov equation, and Lemma 1's
    // `tr(P~ V)`, `(A+BK)'P~ + P~(A+BK) + K~'RK~ = 0` (the primal form; the search uses the dual
    // one). Asserted only where the recomputation is trustworthy: a Lyapunov operator with
    // condition estimate `2 ||M|| ||X|| / ||rhs||` at most 1e8 (a stiff closed loop, e.g.
    // eigenvalues at -4e10 and -1, loses ~1e-6 of J* to rounding, more than a tight lambda).
    let m = &p.a + &p.b * k;
    let kt = k - &nominal.k;
    let excesses = [
        (linalg::symmetrize(&(&p.q + k.transpose() * &p.r * k)), true),
        (linalg::symmetrize(&(kt.transpose() * &p.r * &kt)), false),
    ];
    let j_error = care_cost_error(p, nominal);
    // `||Omega_K^-1|| = ||Omega_K^-1(I)||` of the closed loop's Lyapunov operator (a positive
    // map attains its norm at the identity), for the forward error of each recomputation.
    let omega_inv = linalg::lyap_adjoint(&m, &Mat::identity(p.n(), p.n()))
        .map_or(f64::INFINITY, |y| y.x.norm());
    for (rhs, subtract) in excesses {
        let Ok(pk) = linalg::lyap_adjoint(&m, &rhs) else {
            continue;
        };
        let cond = 2.0 * m.norm() * pk.x.norm() / rhs.norm();
        // First-order bound on the error of tr(X V): a backward-stable solve leaves a residual
        // of about eps (2 ||M|| ||X|| + ||rhs||), which Omega_K^-1 maps to X
        // (`solvers/dual_excess_lyapunov_forward_error`: `K ~ 1e12` with nearly parallel rows,
        // condition estimate 2, the recomputed excess off by 4e-4 against 60 digits).
        let x_error = p.v.trace().abs()
            * omega_inv
            * 16.0
            * f64::EPSILON
            * (2.0 * m.norm() * pk.x.norm() + rhs.norm());
        let error = x_error + if subtract { j_error } else { 0.0 };
        excess_within_budget(
            &pk.x,
            pk.residual,
            cond,
            subtract,
            error,
            p,
            nominal,
            lambda,
            "",
        );
    }
    if let Some(b) = bnds
        && b.lyapunov_residual < 1e-10
        && d.metrics.evidence.lyapunov_residual < 1e-10
    {
        let lb = b.trace_lower_bound(lambda);
        let j1 = d.metrics.trace_wv;
        if lb.is_finite() && j1.is_finite() && lb > 1e-200 {
            assert!(
                j1 >= lb * (1.0 - 1e-6),
                "converged design beats Theorem 2's lower bound: tr(WV) = {j1:e} < {lb:e}"
            );
        }
    }
}

/// First-order bound on the rounding error of `J* = tr(P* V)` from the CARE's conditioning:
/// `tr(V) ||Omega^-1|| 16 eps (2 ||A'P*|| + ||P* B R^-1 B' P*|| + ||Q||)`, where
/// `Omega(Y) = M*'Y + Y M*` is the closed loop's Lyapunov operator and
/// `||Omega^-1|| = ||Omega^-1(I)||` (a positive map attains its norm at the identity). A
/// backward-stable CARE solve leaves a residual of about `eps` times the bracket, which
/// `Omega^-1` maps to the error of `P*` (`solvers/dual_excess_care_conditioning`: `Q = 4e24 11'
/// + 1e12 I`, `J*` off by 1.3e-5 relative against a 60-digit Newton–Kleinman solution).
pub fn care_cost_error(p: &Problem, nominal: &lqr::Lqr) -> f64 {
    let n = p.n();
    let m = &p.a + &p.b * &nominal.k;
    let Ok(y) = linalg::lyap_adjoint(&m, &Mat::identity(n, n)) else {
        return f64::INFINITY;
    };
    let bk = &p.b * &nominal.k;
    let bracket =
        2.0 * (p.a.transpose() * &nominal.p).norm() + (nominal.p.clone() * &bk).norm() + p.q.norm();
    let e = p.v.trace().abs() * y.x.norm() * 16.0 * f64::EPSILON * bracket;
    if e.is_finite() { e } else { f64::INFINITY }
}

/// Assert that the excess recomputed from `x` (the cost matrix `P_K` when `subtract`, so the
/// excess is `tr(P_K V) - J*`; else Lemma 1's `P~`, the excess `tr(P~ V)`) is within `lambda`,
/// when the solve that produced `x` (residual `residual`, condition estimate `cond`) is
/// trustworthy and the bound `error` on the recomputation's error (of `tr(X V)`, and of the `J*`
/// it subtracts, [`care_cost_error`]) is below a tenth of the allowed slack.
#[allow(clippy::too_many_arguments)]
fn excess_within_budget(
    x: &Mat,
    residual: f64,
    cond: f64,
    subtract: bool,
    error: f64,
    p: &Problem,
    nominal: &lqr::Lqr,
    lambda: f64,
    what: &str,
) {
    let j = nominal.cost;
    // `K'RK` in the right-hand side loses ~cond(R) eps of `||K||^2 ||R||`
    // (`dual_excess_ill_conditioned_r`: cond(R) ~ 1e13, the recomputed excess off by 3e-4).
    if !(residual < 1e-10 && cond <= 1e8 && j.is_finite() && spd_cond(&p.r) <= 1e8) {
        return;
    }
    let trace = (x * &p.v).trace();
    let (excess, slack) = if subtract {
        (trace - j, 1e-6 * (lambda + j.abs()))
    } else if lambda >= 1e-16 * j.abs() {
        // The design's own rule (`trace_dual::finish`): a converged excess may exceed lambda by
        // 1e-7 max(lambda, 1e-12 J*), the rounding floor of an excess against J*
        // (`dual_excess_rounding_floor`: lambda = 1e-9, J* = 9.6e4, excess 1.0000047e-9).
        (trace, 1e-6 * lambda.max(1e-12 * j.abs()))
    } else {
        return;
    };
    if excess.is_finite() && error <= 0.1 * slack {
        assert!(
            excess <= lambda + slack,
            "converged {what}design violates the constraint: excess {excess:e} > lambda \
             {lambda:e} ({}, condition estimate {cond:e})",
            if subtract {
                "tr(P_K V) - J*"
            } else {
                "Lemma 1's tr(P~ V)"
            }
        );
    }
}

/// Pole placement on `(A, B)` and the observer on `(A, C)`: what an `Ok` placement promises
/// ([`adversary::place::Placement`]) is checked, nothing more: `achieved_poles` are the
/// eigenvalues of the closed loop, and `max_pole_error` bounds the distance of each requested
/// pole to them. Whether the requested poles *can* be placed accurately is not asserted: a
/// repeated pole (a Jordan block) or a nearly repeated one is placed only to about
/// `eps^(1/k)`, which the placement reports in `max_pole_error`; a request it cannot honour at
/// all must be a typed error, which any `Err` is.
fn place_checks(x: &SolverInput) {
    if debug() {
        eprintln!("place: {:?}", adversary::place::place(&x.a, &x.b, &x.poles));
        eprintln!(
            "place_observer: {:?}",
            adversary::place::place_observer(&x.a, &x.c, &x.poles)
        );
    }
    if let Ok(pl) = adversary::place::place(&x.a, &x.b, &x.poles) {
        assert_eq!(pl.gain.shape(), (x.b.ncols(), x.a.nrows()));
        check_placement(&(&x.a - &x.b * &pl.gain), &x.poles, &pl);
    }
    if let Ok(pl) = adversary::place::place_observer(&x.a, &x.c, &x.poles) {
        assert_eq!(pl.gain.shape(), (x.a.nrows(), x.c.nrows()));
        check_placement(&(&x.a - &pl.gain * &x.c), &x.poles, &pl);
    }
}

fn check_placement(cl: &Mat, poles: &[(f64, f64)], pl: &adversary::place::Placement) {
    let n = cl.nrows();
    assert!(
        linalg::is_finite(&pl.gain) && linalg::is_finite(cl),
        "placement returned a non-finite gain"
    );
    let achieved = &pl.achieved_poles;
    assert_eq!(
        achieved.len(),
        n,
        "placement reports {} poles",
        achieved.len()
    );
    assert!(
        achieved.iter().all(|p| p.0.is_finite() && p.1.is_finite()),
        "placement reports non-finite poles {achieved:?}"
    );
    let reported = pl.max_pole_error;
    // +inf is a legitimate value: the relative error to a subnormal requested pole overflows.
    assert!(
        reported >= 0.0,
        "placement reported pole error {reported:e}"
    );
    // max_pole_error is the bottleneck of a one-to-one matching of requested to achieved poles
    // (relative distance): every requested pole has an achieved one within it and vice versa.
    let rel = |p: (f64, f64), q: (f64, f64)| {
        let s = p.0.hypot(p.1);
        let d = (p.0 - q.0).hypot(p.1 - q.1);
        if s > 0.0 { d / s } else { d }
    };
    let slack = reported * (1.0 + 1e-12) + 1e-300;
    for &p in poles {
        let d = achieved
            .iter()
            .map(|&q| rel(p, q))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= slack,
            "placement reported pole error {reported:e} but requested {p:?} is {d:e} from every \
             achieved pole {achieved:?}"
        );
    }
    for &q in achieved {
        let d = poles
            .iter()
            .map(|&p| rel(p, q))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= slack,
            "placement reported pole error {reported:e} but achieved {q:?} is {d:e} from every \
             requested pole"
        );
    }
    // The achieved poles are eigenvalues of the closed loop, checked by backward error (valid
    // for defective eigenvalues too, unlike a comparison with another eigenvalue solver): a
    // computed eigenvalue l of `M` is an exact one of `M + E`, `||E|| ~ eps ||M||`, so
    // `sigma_min(M - l I) <= ||E||`. Their sum is the trace, also for a Jordan block.
    let norm = cl.norm();
    if !(norm.is_finite() && norm > 1e-250 && norm < 1e250) {
        return;
    }
    for &(re, im) in achieved {
        let shifted = cl.map(|v| nalgebra::Complex::new(v, 0.0))
            - nalgebra::DMatrix::<nalgebra::Complex<f64>>::identity(n, n)
                * nalgebra::Complex::new(re, im);
        let Some(svd) = shifted.try_svd(false, false, f64::EPSILON, 10_000) else {
            continue;
        };
        let smin = svd
            .singular_values
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let size = norm + re.hypot(im);
        assert!(
            smin <= 1e-9 * size,
            "placement reports pole ({re}, {im}), but sigma_min(A - BF - pI) = {smin:e} \
             (||A - BF|| = {norm:e}): not an eigenvalue"
        );
    }
    let sum_re: f64 = achieved.iter().map(|p| p.0).sum();
    let sum_im: f64 = achieved.iter().map(|p| p.1).sum();
    let size = norm + achieved.iter().map(|p| p.0.hypot(p.1)).sum::<f64>();
    assert!(
        (sum_re - cl.trace()).abs() <= 1e-9 * size && sum_im.abs() <= 1e-9 * size,
        "placement's achieved poles sum to ({sum_re:e}, {sum_im:e}), trace(A - BF) = {:e}",
        cl.trace()
    );
}

// ---------------------------------------------------------------------------------------------
// Target 3: the sweep engine, the bounds of Section III and Proposition 3.

/// Relative slack of the bound checks below: far above rounding on the inputs they are asserted
/// on (well-conditioned, small residuals), far below the gap a wrong constant or formula leaves.
const BOUND_SLACK: f64 = 1e-6;

/// The validated problem and its nominal design for `x`, or `None` when the input is refused
/// (every refusal is an error, checked by the `solvers` target).
fn problem_of(x: &SolverInput) -> Option<(Problem, lqr::Lqr)> {
    let problem = Problem::new(
        None,
        x.a.clone(),
        x.b.clone(),
        x.c.clone(),
        x.q.clone(),
        x.r.clone(),
        x.v.clone(),
        DesignDefaults::default(),
    )
    .ok()?;
    let nominal = lqr::lqr_for(&problem).ok()?;
    Some((problem, nominal))
}

/// Condition number of a symmetric positive definite matrix (`inf` when it is not).
fn spd_cond(m: &Mat) -> f64 {
    let ev = linalg::sym_eigenvalues(m);
    match (ev.first(), ev.last()) {
        (Some(&max), Some(&min)) if min > 0.0 => max / min,
        _ => f64::INFINITY,
    }
}

/// A finite positive number in a range where the checks below are not at the mercy of
/// overflow and underflow.
fn moderate(v: f64) -> bool {
    v.is_finite() && v.abs() > 1e-100 && v.abs() < 1e100
}

/// Whether a problem is well enough conditioned for the bound checks to be asserted: `R` and
/// `V` with condition numbers at most `1e6`, the nominal design with a small residual and a
/// closed loop at a distance from the axis, and a nominal cost in a moderate range.
fn well_conditioned(problem: &Problem, nominal: &lqr::Lqr) -> bool {
    let m = &problem.a + &problem.b * &nominal.k;
    let scale = m.norm();
    spd_cond(&problem.r) <= 1e6
        && spd_cond(&problem.v) <= 1e6
        && nominal.riccati_residual <= 1e-12
        && moderate(nominal.cost)
        && moderate(scale)
        && nominal.max_real_closed_loop < -1e-6 * scale
}

/// The `sweep_bounds` target: small problems (`n <= 3`) through [`bounds::Bounds`] (Lemma 1,
/// Theorem 2, Proposition 1: monotone in `lambda`, the closed-form and bisection inverses of `f`
/// agree, and every achieved value of a stabilizing gain respects them), [`bounds::certify`]
/// (Proposition 3: no subset of the sensors sees more, and the Gramian is additive over the
/// sensors) and the sweep engine [`advobs::sweep::sweep`] (every certified point respects its
/// bounds, Problem 1's optimum does not increase with `lambda`, bad grids are errors).
pub fn sweep_bounds(data: &[u8]) {
    let x = decode_with(data, 3);
    if debug() {
        eprintln!("{x:#?}");
    }
    stage(6, || sweep_grid(&x));
    if let Some((problem, nominal)) = problem_of(&x) {
        stage(4, || bounds_checks(&x, &problem, &nominal));
        stage(7, || robustness_checks(&x, &problem, &nominal));
        stage(6, || sweep_checks(&x, &problem, &nominal));
    }
    profile();
}

/// `lambda_grid` on the parameters `check_grid` accepts: the promised number of finite,
/// positive, nondecreasing points from `min` to `max`.
fn sweep_grid(x: &SolverInput) {
    use advobs::sweep::{check_grid, lambda_grid};
    let (min, max) = (x.lambda, x.extra[0]);
    let points = 1 + usize::from(x.epsilon.to_bits() as u8 % 6);
    let log = x.extra[1].is_sign_negative();
    if check_grid(min, max, points).is_err() {
        return;
    }
    let grid = lambda_grid(min, max, points, log);
    assert_eq!(grid.len(), points, "lambda_grid returned {grid:?}");
    assert_eq!(grid[0], min, "grid starts at {} not {min}", grid[0]);
    if points > 1 {
        assert_eq!(grid[points - 1], max);
    }
    for w in grid.windows(2) {
        assert!(
            w[0].is_finite() && w[0] > 0.0 && w[1] >= w[0] * (1.0 - 1e-12),
            "lambda_grid({min:e}, {max:e}, {points}, {log}) is not increasing: {grid:?}"
        );
    }
}

/// The lambdas the bound checks are evaluated at: the decoded ones (absolute and relative to
/// `J*`) and a fixed ladder, increasing.
fn lambda_ladder(x: &SolverInput, nominal: &lqr::Lqr) -> Vec<f64> {
    let mut l: Vec<f64> = [
        x.lambda.abs(),
        x.extra[0].abs(),
        x.lambda.abs() * nominal.cost,
        1e-12,
        1e-6,
        1e-3,
        1.0,
        1e3,
        1e6,
        1e12,
    ]
    .into_iter()
    .filter(|v| moderate(*v))
    .collect();
    l.sort_by(f64::total_cmp);
    l.dedup();
    l
}

fn bounds_checks(x: &SolverInput, problem: &Problem, nominal: &lqr::Lqr) {
    let Ok(b) = bounds::Bounds::new(problem, nominal, x.epsilon) else {
        return;
    };
    // Lemma 1's f, Theorem 2 and Proposition 1 at lambda = 0: f = 0, the bounds are J_1(0), T(0).
    assert_eq!(b.f(0.0), 0.0, "f(0) = {}", b.f(0.0));
    let ladder = lambda_ladder(x, nominal);
    let at: Vec<bounds::BoundsAt> = ladder.iter().map(|&l| b.at(l)).collect();
    for w in at.windows(2) {
        let (lo, hi) = (&w[0], &w[1]);
        let ctx = || format!("between lambda = {:e} and {:e}", lo.lambda, hi.lambda);
        // f is increasing, the lower bound on J_1 decreasing, the upper bounds on T increasing
        // (Theorem 2.2's is finite only below lambda*).
        if lo.f.is_finite() && hi.f.is_finite() {
            assert!(
                hi.f >= lo.f * (1.0 - 1e-12),
                "Lemma 1's f decreases {}: {:e} -> {:e}",
                ctx(),
                lo.f,
                hi.f
            );
        }
        if lo.trace_lower_bound.is_finite() && hi.trace_lower_bound.is_finite() {
            assert!(
                hi.trace_lower_bound <= lo.trace_lower_bound * (1.0 + 1e-12),
                "Theorem 2.1's bound increases {}: {:e} -> {:e}",
                ctx(),
                lo.trace_lower_bound,
                hi.trace_lower_bound
            );
        }
        if lo.proposition1_bound.is_finite() && hi.proposition1_bound.is_finite() {
            assert!(
                hi.proposition1_bound >= lo.proposition1_bound * (1.0 - 1e-12),
                "Proposition 1's bound decreases {}: {:e} -> {:e}",
                ctx(),
                lo.proposition1_bound,
                hi.proposition1_bound
            );
        }
        match (lo.trace_inverse_upper_bound, hi.trace_inverse_upper_bound) {
            (Some(u), Some(v)) if u.is_finite() && v.is_finite() => assert!(
                v >= u * (1.0 - 1e-12),
                "Theorem 2.2's bound decreases {}: {u:e} -> {v:e}",
                ctx()
            ),
            (None, Some(v)) => panic!(
                "Theorem 2.2's bound is infinite at {:e} but {v:e} at {:e} (lambda* = {:e})",
                lo.lambda, hi.lambda, b.lambda_star
            ),
            _ => {}
        }
    }
    // The closed-form inverse of f and the bisection agree, and both invert f.
    for (&l, a) in ladder.iter().zip(&at) {
        if !(moderate(a.f) && l > 1e-50 && l < 1e50) {
            continue;
        }
        let closed = b.lambda_of_f(a.f);
        let bisect = b.lambda_of_f_bisection(a.f);
        assert!(
            (closed - l).abs() <= 1e-6 * l,
            "lambda_of_f(f({l:e}) = {:e}) = {closed:e}",
            a.f
        );
        assert!(
            (bisect - l).abs() <= 1e-6 * l,
            "lambda_of_f_bisection(f({l:e}) = {:e}) = {bisect:e}",
            a.f
        );
    }
    // Every stabilizing gain with excess e <= lambda obeys the bounds at lambda, so at e itself:
    // Lemma 1 (||K - K*|| <= f(e)), Theorem 2.1 (tr(W V) >= bound) and Theorem 2.2 and
    // Proposition 1 on T = tr(W_eps^-1 V^-1).
    if !(well_conditioned(problem, nominal) && b.lyapunov_residual <= 1e-12) {
        return;
    }
    for t in [1.0, 1e-2] {
        let k = if x.perturb_nominal {
            &nominal.k + &x.k * t
        } else {
            &x.k * t
        };
        achieved_within_bounds(problem, nominal, &b, &k);
    }
}

/// The bounds of `b` at the excess of `k` against the metrics of `k` (see [`bounds_checks`]).
fn achieved_within_bounds(problem: &Problem, nominal: &lqr::Lqr, b: &bounds::Bounds, k: &Mat) {
    let Ok(m) = metrics::evaluate(problem, nominal, k, Some(b.epsilon)) else {
        return;
    };
    let ev = &m.evidence;
    let cl_scale = m.closed_loop.norm();
    if !(ev.lyapunov_residual <= 1e-12
        && moderate(cl_scale)
        && ev.max_real_closed_loop_eigenvalue < -1e-6 * cl_scale
        && moderate(m.trace_wv))
    {
        return;
    }
    let excess = m.lq_excess.max(0.0);
    let at = b.at(excess);
    let dist = linalg::spectral_norm(&(k - &nominal.k));
    // The excess `tr(P~ V)` is quadratic in `K - K*` and scales with `R` and `V`: it can
    // underflow to 0 (or lose its digits as a subnormal), where `f(0) = 0`
    // (`sweep_bounds/lemma1_excess_underflow`: `||K - K*|| = 1.4e-300`, excess 0;
    // `sweep_bounds/lemma1_excess_underflow_weights`: `R = 1e-300 I`, `V = 1e-24`,
    // `||K - K*|| = 3.9`, excess 2e-324). Lemma 1 is asserted at a normal excess only.
    if at.f.is_finite() && dist.is_finite() && excess.is_normal() {
        assert!(
            dist <= at.f * (1.0 + BOUND_SLACK) + 1e-12 * nominal.k.norm(),
            "Lemma 1 fails: ||K - K*|| = {dist:e} > f({excess:e}) = {:e}",
            at.f
        );
    }
    if at.trace_lower_bound.is_finite() {
        assert!(
            m.trace_wv >= at.trace_lower_bound * (1.0 - BOUND_SLACK),
            "Theorem 2.1 fails: tr(W V) = {:e} < bound {:e} at excess {excess:e}",
            m.trace_wv,
            at.trace_lower_bound
        );
    }
    if let Some(t) = m.trace_weps_inv_vinv.filter(|t| moderate(*t)) {
        if let Some(u) = at.trace_inverse_upper_bound.filter(|u| u.is_finite()) {
            assert!(
                t <= u * (1.0 + BOUND_SLACK),
                "Theorem 2.2 fails: T = {t:e} > bound {u:e} at excess {excess:e}"
            );
        }
        if at.proposition1_bound.is_finite() {
            assert!(
                t <= at.proposition1_bound * (1.0 + BOUND_SLACK),
                "Proposition 1 fails: T = {t:e} > bound {:e} at excess {excess:e}",
                at.proposition1_bound
            );
        }
    }
}

/// Proposition 3 through [`bounds::certify`] on `K*` and the decoded gain: a certificate on good
/// numbers says the inequalities hold (they are a theorem for every stabilizing gain), and the
/// Gramian is additive over the sensors (`tr(W V)` of all rows is the sum over single rows).
fn robustness_checks(x: &SolverInput, problem: &Problem, nominal: &lqr::Lqr) {
    let p = problem.p();
    let Some(subsets) = bounds::nonempty_subsets(p, p, 64) else {
        return;
    };
    // Every subset but the empty and the full one.
    assert!(
        subsets.len() + 2 == (1usize << p),
        "nonempty_subsets({p}) returned {} subsets",
        subsets.len()
    );
    let k = if x.perturb_nominal {
        &nominal.k + &x.k
    } else {
        x.k.clone()
    };
    let eps = x.epsilon;
    for k in [&nominal.k, &k] {
        let Ok(cert) = bounds::certify(problem, nominal, k, &subsets, eps, 1e-9) else {
            continue;
        };
        assert_eq!(cert.subsets.len(), subsets.len());
        assert!(
            cert.max_real_closed_loop_eigenvalue < 0.0,
            "certificate for a gain with Re = {:e}",
            cert.max_real_closed_loop_eigenvalue
        );
        let m = &problem.a + &problem.b * k;
        let scale = m.norm();
        let sup = &cert.superset;
        let worst = cert
            .subsets
            .iter()
            .map(|s| s.metrics.lyapunov_residual)
            .fold(sup.lyapunov_residual, f64::max);
        if !(worst <= 1e-12
            && moderate(scale)
            && cert.max_real_closed_loop_eigenvalue < -1e-6 * scale
            && moderate(sup.trace_wv))
        {
            continue;
        }
        for s in &cert.subsets {
            assert!(
                s.metrics.trace_wv <= sup.trace_wv * (1.0 + BOUND_SLACK),
                "Proposition 3 fails: tr(W V) through rows {:?} = {:e} > {:e} through all",
                s.metrics.rows,
                s.metrics.trace_wv,
                sup.trace_wv
            );
        }
        // First-order bound on the rounding of the Gramians' traces (`||Omega^-1|| =
        // ||Omega^-1(I)||`, the residual's rounding `eps (2 ||M|| ||W|| + ||C'C||)` with
        // `||W|| <= ||Omega^-1|| ||C'C||`; `sweep_bounds/gramian_additivity_conditioning`:
        // traces ~1.8e-10, 1e-3 apart).
        let omega_inv = linalg::lyap_adjoint(&m, &Mat::identity(m.nrows(), m.nrows()))
            .map_or(f64::INFINITY, |y| y.x.norm());
        let ctc = (problem.c.transpose() * &problem.c).norm();
        let w_error = p as f64
            * problem.v.trace().abs()
            * omega_inv
            * 16.0
            * f64::EPSILON
            * ctc
            * (2.0 * scale * omega_inv + 1.0);
        if p > 1 && w_error <= 0.1 * BOUND_SLACK * sup.trace_wv.abs() {
            let sum: f64 = cert
                .subsets
                .iter()
                .filter(|s| s.metrics.rows.len() == 1)
                .map(|s| s.metrics.trace_wv)
                .sum();
            assert!(
                (sum - sup.trace_wv).abs() <= BOUND_SLACK * sup.trace_wv.abs().max(sum.abs()),
                "the Gramian is not additive over the sensors: sum over rows {sum:e}, all rows \
                 {:e}",
                sup.trace_wv
            );
        }
    }
}

/// The sweep engine on two lambdas. Problem 1 by the dual search always; Problem 2 by the
/// gradient method (a few iterations) when the flag bit asks for it.
fn sweep_checks(x: &SolverInput, problem: &Problem, nominal: &lqr::Lqr) {
    use advobs::design::{DesignSpec, Method, Objective};
    use advobs::sweep::{SweepObjective, SweepSpec, sweep, sweep_csv};
    use advobs::verdict::Certification;
    let j = nominal.cost;
    let mut lambdas: Vec<f64> = [x.lambda.abs() * j, x.extra[0].abs() * j]
        .into_iter()
        .filter(|l| l.is_finite() && *l > 0.0)
        .collect();
    lambdas.sort_by(f64::total_cmp);
    lambdas.dedup();
    let both = x.extra[1].is_sign_negative();
    let design = DesignSpec {
        epsilon: if x.epsilon.is_finite() && x.epsilon > 0.0 {
            x.epsilon
        } else {
            DesignSpec::default().epsilon
        },
        max_iterations: Some(if both {
            3
        } else {
            FUZZ_DISCRETE_DUAL_ITERATIONS
        }),
        ..DesignSpec::default()
    };
    let mut spec = SweepSpec::new(lambdas.clone(), design);
    spec.objective = if both {
        SweepObjective::Both
    } else {
        SweepObjective::Trace
    };
    spec.trace_method = Method::Dual;
    spec.trace_inverse_method = Method::Gradient;
    // Invalid lambdas are refused.
    for bad in [-x.lambda.abs(), f64::NAN, 0.0, f64::INFINITY] {
        let s = SweepSpec {
            lambdas: vec![bad],
            ..spec.clone()
        };
        assert!(
            sweep(problem, &s, &|| {}).is_err(),
            "sweep accepted lambda = {bad}"
        );
    }
    if lambdas.is_empty() {
        assert!(
            sweep(problem, &spec, &|| {}).is_err(),
            "empty sweep accepted"
        );
        return;
    }
    let Ok(report) = sweep(problem, &spec, &|| {}) else {
        return;
    };
    assert_eq!(report.points.len(), lambdas.len());
    let certified = report
        .points
        .iter()
        .filter(|p| p.status.is_certified())
        .count();
    assert_eq!(report.certified_points, certified);
    let csv = sweep_csv(&report.points);
    assert_eq!(csv.lines().count(), lambdas.len() + 1, "sweep CSV:\n{csv}");
    let good = well_conditioned(problem, nominal) && report.constants.lyapunov_residual <= 1e-12;
    let mut converged_j1: Vec<(f64, f64)> = Vec::new();
    for (pt, &lambda) in report.points.iter().zip(&lambdas) {
        assert_eq!(pt.lambda, lambda);
        for (o, objective) in [
            (&pt.trace, Objective::Trace),
            (&pt.trace_inverse, Objective::TraceInverse),
        ] {
            let Some(o) = o else {
                continue;
            };
            if o.status != Certification::Certified {
                continue;
            }
            // A certified point: its gain is stabilizing, within budget and respects the bounds
            // it was checked against, recomputed here from the gain.
            let k = o.k.as_ref().expect("a certified point has a gain");
            assert_eq!(o.bound_holds, Some(true));
            assert_eq!(o.lemma1_holds, Some(true));
            let Ok(m) = metrics::evaluate(problem, nominal, k, Some(report.epsilon)) else {
                panic!("certified sweep point at lambda = {lambda:e} has a non-stabilizing gain");
            };
            if !good || m.evidence.lyapunov_residual > 1e-12 {
                continue;
            }
            assert!(
                m.lq_excess <= lambda * (1.0 + BOUND_SLACK) + 1e-12 * j,
                "certified sweep point at lambda = {lambda:e} has excess {:e}",
                m.lq_excess
            );
            let checked = o.checked_lambda.unwrap_or(lambda);
            match objective {
                Objective::Trace => {
                    let v = o.value.expect("a certified Problem 1 point has a value");
                    assert!(
                        (v - m.trace_wv).abs() <= BOUND_SLACK * m.trace_wv.abs(),
                        "sweep reports J_1 = {v:e}, the gain gives {:e}",
                        m.trace_wv
                    );
                    let lb = report.constants.trace_lower_bound(checked);
                    assert!(
                        m.trace_wv >= lb * (1.0 - BOUND_SLACK),
                        "certified sweep point below Theorem 2.1's bound: {:e} < {lb:e}",
                        m.trace_wv
                    );
                    if o.design_status == Some(Status::Converged) {
                        converged_j1.push((lambda, m.trace_wv));
                    }
                }
                Objective::TraceInverse => {}
            }
        }
    }
    // Problem 1's optimum is nonincreasing in lambda (a larger budget admits more gains).
    for w in converged_j1.windows(2) {
        let ((l0, j0), (l1, j1)) = (w[0], w[1]);
        assert!(
            j1 <= j0 * (1.0 + BOUND_SLACK),
            "Problem 1's optimum increases with lambda: J_1({l0:e}) = {j0:e}, J_1({l1:e}) = \
             {j1:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Target 4: discrete time (zero-order hold, Stein, DARE, DLQR, Problem 1's discrete dual).

/// The `discrete` target: small matrices (`n <= 4`) through `zero_order_hold` / `Problem::c2d`
/// (identities of the exact exponential), `linalg::stein` / `stein_adjoint` (residual recomputed
/// from the returned `X`), `linalg::dare` / `dare_cross` and `lqr::dlqr` (residual and gain
/// recomputed from `X`, Schur stability of the closed loop recomputed), and Problem 1's dual
/// search for the decoded matrices read as a discrete plant and for the sampled continuous one
/// (a converged design is Schur stable, within budget, and above both `tr(C V C')` and Theorem
/// 2d's lower bound), also with operands of mismatched shapes.
pub fn discrete(data: &[u8]) {
    let x = decode_with(data, 4);
    if debug() {
        eprintln!("{x:#?}");
    }
    stage(8, || c2d_checks(&x));
    stage(0, || discrete_raw(&x));
    stage(2, || discrete_mismatched(&x));
    stage(9, || discrete_problems(&x));
    profile();
}

/// The cross weight the discrete target uses: `extra[1] K'` (n x m).
fn cross_of(x: &SolverInput) -> Mat {
    x.k.transpose() * x.extra[1]
}

fn c2d_checks(x: &SolverInput) {
    use advobs::model::zero_order_hold;
    let h = x.extra[0];
    let (n, m) = (x.a.nrows(), x.b.ncols());
    let zero = Mat::zeros(n, m);
    for nw in [&zero, &cross_of(x)] {
        let Some(z) = zero_order_hold(&x.a, &x.b, &x.q, &x.r, nw, h) else {
            continue;
        };
        assert_eq!(z.a.shape(), (n, n));
        assert_eq!(z.b.shape(), (n, m));
        assert_eq!(z.q.shape(), (n, n));
        assert_eq!(z.n.shape(), (n, m));
        assert_eq!(z.r.shape(), (m, m));
        for (v, what) in [(&z.a, "A_d"), (&z.b, "B_d"), (&z.q, "Q_d"), (&z.n, "N_d")] {
            assert!(
                linalg::is_finite(v),
                "zero_order_hold returned a non-finite {what}"
            );
        }
        assert!(
            linalg::is_finite(&z.r),
            "zero_order_hold returned a non-finite R_d"
        );
        // Identities of A_d = e^{Ah} and B_d = int_0^h e^{As} ds B, asserted where the
        // exponential is accurate to rounding (||F|| h <= 1, every entry moderate).
        let fnorm = (x.a.norm().powi(2) + x.b.norm().powi(2)).sqrt();
        let gnorm = x.q.norm() + x.r.norm() + 2.0 * nw.norm();
        if !(h > 0.0 && fnorm * h <= 1.0 && gnorm * h <= 1e100 && h > 1e-100) {
            continue;
        }
        if !(x
            .a
            .iter()
            .chain(x.b.iter())
            .all(|v| *v == 0.0 || moderate(*v)))
        {
            continue;
        }
        let ah = &x.a * h;
        let comm = &ah * &z.a - &z.a * &ah;
        let tol = 1e-12 * (1.0 + ah.norm() * z.a.norm());
        assert!(
            comm.norm() <= tol,
            "A_d = e^(Ah) does not commute with A: ||[Ah, A_d]|| = {:e}",
            comm.norm()
        );
        // A B_d = (A_d - I) B.
        let lhs = &x.a * &z.b;
        let rhs = (&z.a - Mat::identity(n, n)) * &x.b;
        let scale = x.a.norm() * z.b.norm() + (z.a.norm() + 1.0) * x.b.norm();
        assert!(
            (&lhs - &rhs).norm() <= 1e-12 * scale.max(f64::MIN_POSITIVE),
            "A B_d != (A_d - I) B: {:e} (scale {scale:e})",
            (&lhs - &rhs).norm()
        );
        // G >= 0 implies G_d >= 0 (an integral of congruences of G).
        let ev_q = linalg::sym_eigenvalues(&x.q);
        let ev_r = linalg::sym_eigenvalues(&x.r);
        let psd = |ev: &[f64]| ev.last().is_some_and(|&l| l >= 0.0);
        let symmetric = bit_equal(&x.q, &x.q.transpose()) && bit_equal(&x.r, &x.r.transpose());
        // `nw.norm() == 0` is not "N = 0": the norm squares the entries, so `N = 4.8e-302` has
        // norm 0 (`discrete/psd_check_cross_norm_underflow`: with `Q = R = 3.2e-319` that
        // weight is indefinite and `R_d = -2.4e-308` is right).
        let no_cross = nw.iter().all(|v| *v == 0.0);
        if no_cross && symmetric && psd(&ev_q) && psd(&ev_r) && gnorm.is_finite() {
            for (v, what) in [(&z.q, "Q_d"), (&z.r, "R_d")] {
                let min = linalg::sym_eigenvalues(v).last().copied().unwrap_or(0.0);
                // The eigensolver's own rounding (relative to the matrix) and the subnormal
                // range bound the floor when the scale `gnorm h` underflows.
                let floor = 16.0 * f64::EPSILON * v.norm() + f64::MIN_POSITIVE;
                assert!(
                    min >= -1e-12 * gnorm * h * (1.0 + z.a.norm().powi(2)) - floor,
                    "{what} of a PSD weight has eigenvalue {min:e}"
                );
            }
        }
    }
}

/// The rightmost eigenvalue modulus and how far beyond it rounding can move it (the discrete
/// twin of [`rightmost_with_tolerance`]).
fn spectral_radius_with_tolerance(ev: &[(f64, f64)], scale: f64) -> (f64, f64) {
    let Some(&(re, im)) = ev
        .iter()
        .max_by(|x, y| x.0.hypot(x.1).total_cmp(&y.0.hypot(y.1)))
    else {
        return (0.0, 0.0);
    };
    let radius = 1e-3 * scale.max(1.0);
    let k = ev
        .iter()
        .filter(|&&(r2, i2)| (r2 - re).hypot(i2 - im) <= radius)
        .count()
        .max(1);
    let tol = if k == 1 {
        1e-9
    } else {
        (1e-13f64).powf(1.0 / k as f64) * 10.0
    };
    (re.hypot(im), tol * scale.max(1.0))
}

/// A DARE solution returned as `Ok` (`u = -gain x`, cross term `s`): finite, symmetric, with the
/// solver's own evidence within its defaults, a closed loop whose eigenvalues (recomputed) are
/// inside the unit circle, and, for a well-conditioned `R + B'XB`, the gain and the residual
/// recomputed from `X`.
#[allow(clippy::too_many_arguments)]
fn check_dare(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: Option<&Mat>,
    x: &Mat,
    gain: &Mat,
    claimed: f64,
    claimed_rho: f64,
) {
    let (n, m) = (a.nrows(), b.ncols());
    assert_eq!(x.shape(), (n, n));
    assert_eq!(gain.shape(), (m, n));
    assert!(
        linalg::is_finite(x) && linalg::is_finite(gain),
        "non-finite DARE solution"
    );
    assert!(
        bit_equal(x, &x.transpose()),
        "DARE solution is not symmetric"
    );
    assert!(
        claimed <= 1e-10,
        "DARE returned Ok with claimed residual {claimed:e}"
    );
    assert!(
        claimed_rho < 1.0,
        "DARE returned Ok with claimed spectral radius {claimed_rho:e}"
    );
    let cl = a - b * gain;
    if let Some(ev) = linalg::closed_loop_eigenvalues(&cl) {
        let (rho, tol) = spectral_radius_with_tolerance(&ev, cl.norm());
        assert!(
            rho < 1.0 + tol,
            "DARE returned Ok but A - B gain has spectral radius {rho:e} (tolerance {tol:e})"
        );
    }
    let zero = Mat::zeros(n, m);
    let s = s.unwrap_or(&zero);
    let rx = linalg::symmetrize(&(r + b.transpose() * x * b));
    // Subnormal operands carry fewer digits (`discrete/dare_subnormal_gain`: `B = [4.5e-317; 0]`,
    // `R = 1.4e-309` gave a gain off by 1e-5): the recomputations need moderate magnitudes.
    if !(spd_cond(&rx) <= 1e8 && moderate(rx.norm()) && moderate(b.norm()) && moderate(x.norm())) {
        return;
    }
    let bxa_s = b.transpose() * x * a + s.transpose();
    let Some(ch) = nalgebra::Cholesky::new(rx.clone()) else {
        return;
    };
    let g2 = ch.solve(&bxa_s);
    let gscale = gain.norm() + g2.norm();
    // Forming `R + B'XB` and `B'XA + S'` cancels when the weight `[Q S; S' R]` is indefinite:
    // the gain then carries rounding amplified by the ratio of the terms to the result
    // (`discrete/dare_gain_cancellation`: amplification ~1e10, two evaluations 1.4e-6 apart).
    let rx_min = linalg::sym_eigenvalues(&rx)
        .iter()
        .fold(f64::INFINITY, |m, v| m.min(v.abs()));
    let amplification = (r.norm() + b.norm_squared() * x.norm()) / rx_min
        + (b.norm() * x.norm() * a.norm() + s.norm()) / bxa_s.norm();
    if moderate(gscale) && 16.0 * f64::EPSILON * amplification <= 1e-7 {
        assert!(
            (&g2 - gain).norm() <= 1e-6 * gscale,
            "DARE gain {gain} is not (R + B'XB)^-1 (B'XA + S') = {g2}"
        );
    }
    let axa = a.transpose() * x * a;
    let corr = bxa_s.transpose() * &g2;
    let res = &axa - x - &corr + q;
    let scale = axa.norm() + x.norm() + corr.norm() + q.norm();
    let rel = res.norm() / scale;
    if rel.is_finite() && scale > 1e-250 && scale < 1e250 {
        assert!(
            rel <= 1e-6,
            "DARE returned Ok with claimed residual {claimed:e} but recomputed {rel:e}"
        );
    }
}

/// A Stein solution returned as `Ok`: finite, exactly symmetric for a symmetric `Q` (documented),
/// and with the residual of the equation `M X M' - X + Q = 0` (`adjoint`: `M'XM - X + Q = 0`)
/// recomputed here consistent with the claimed one; positive semidefinite for a Schur-stable `M`
/// and a PSD `Q`.
fn check_stein(m: &Mat, q: &Mat, s: &linalg::Stein, adjoint: bool) {
    let x = &s.x;
    assert_eq!(x.shape(), m.shape());
    assert!(linalg::is_finite(x), "stein returned a non-finite X");
    let symmetric_q = bit_equal(q, &q.transpose());
    if symmetric_q {
        assert!(
            bit_equal(x, &x.transpose()),
            "stein returned a non-symmetric X for a symmetric Q"
        );
    }
    let mt = m.transpose();
    let (l, r) = if adjoint { (&mt, m) } else { (m, &mt) };
    let res = l * x * r - x + q;
    let mn = m.norm();
    let scale = mn * mn * x.norm() + x.norm() + q.norm();
    if !(moderate(scale) && mn < 1e100) {
        return;
    }
    let rel = res.norm() / scale;
    assert!(
        rel <= 10.0 * s.residual + 1e-13,
        "stein claims residual {:e}, recomputed {rel:e}",
        s.residual
    );
    if !symmetric_q {
        return;
    }
    let rho = metrics::spectral_radius(m);
    let ev_q = linalg::sym_eigenvalues(q);
    // Forward error ~ cond eps ||X||, cond ~ (1 + ||M||^2) ||X|| / ||Q|| (a non-normal M).
    let cond = (1.0 + mn * mn) * x.norm() / q.norm();
    if rho < 1.0 - 1e-3
        && ev_q.last().is_some_and(|&e| e >= 0.0)
        && s.residual <= 1e-12
        && cond <= 1e6
    {
        let min = linalg::sym_eigenvalues(x).last().copied().unwrap_or(0.0);
        assert!(
            min >= -1e-8 * x.norm(),
            "Stein solution for a Schur-stable M (rho = {rho}) and Q >= 0 has eigenvalue {min:e}"
        );
    }
}

fn discrete_raw(x: &SolverInput) {
    for adjoint in [false, true] {
        let r = if adjoint {
            linalg::stein_adjoint(&x.a, &x.q)
        } else {
            linalg::stein(&x.a, &x.q)
        };
        if let Ok(s) = r {
            check_stein(&x.a, &x.q, &s, adjoint);
        }
    }
    if let Ok(solver) = linalg::SteinSolver::new(&x.a) {
        let rho = solver.spectral_radius();
        assert_eq!(solver.is_schur_stable(), rho < 1.0);
        assert!(rho >= 0.0, "spectral radius {rho}");
        if let Ok(s) = solver.solve(&x.v) {
            check_stein(&x.a, &x.v, &s, false);
        }
    }
    if let Ok(d) = linalg::dare(&x.a, &x.b, &x.q, &x.r) {
        check_dare(
            &x.a,
            &x.b,
            &x.q,
            &x.r,
            None,
            &d.x,
            &d.gain,
            d.residual,
            d.spectral_radius,
        );
        assert!(d.stein_condition >= 0.0 && d.error_estimate >= 0.0);
    }
    // With a zero cross weight `dare_cross` is `dare` again: skipped (an execution's time is
    // mostly DARE solves). `lqr::dlqr` is checked on the validated path (`lqr_for`).
    let s = cross_of(x);
    if s.norm() != 0.0
        && let Ok(d) = linalg::dare_cross(&x.a, &x.b, &x.q, &x.r, &s)
    {
        check_dare(
            &x.a,
            &x.b,
            &x.q,
            &x.r,
            Some(&s),
            &d.x,
            &d.gain,
            d.residual,
            d.spectral_radius,
        );
    }
}

/// Discrete entry points on operands whose shapes do not fit: errors (or `None`), no panic.
fn discrete_mismatched(x: &SolverInput) {
    use advobs::model::zero_order_hold;
    let (a, b, q, r, k) = (&x.a, &x.b, &x.q, &x.r, &x.k);
    let n = a.nrows();
    let bt = b.transpose();
    // As in `mismatched_shapes`: only calls whose operands really do not fit (a fitting call
    // would be a full, unchecked DARE solve).
    if b.ncols() != n {
        let _ = linalg::stein(a, b);
        let _ = linalg::stein(b, q);
        let _ = linalg::dare(a, b, r, q);
        let _ = linalg::dare(b, a, q, r);
        // dlqr solves the DARE before it looks at V: with the wrong S it fails first.
        let _ = lqr::dlqr(a, b, q, r, Some(k), &x.v);
    }
    if r.nrows() != n {
        let _ = linalg::stein_adjoint(a, r);
    }
    let _ = linalg::dare(a, &bt, q, r);
    let _ = linalg::dare_cross(a, b, q, r, k);
    let h = x.extra[0];
    let nw = cross_of(x);
    let _ = zero_order_hold(a, &bt, q, r, &nw, h);
    let _ = zero_order_hold(a, b, r, q, &nw, h);
    let _ = zero_order_hold(a, b, q, r, k, h);
    let _ = zero_order_hold(b, a, q, r, &nw, h);
}

fn discrete_problems(x: &SolverInput) {
    use advobs::model::TimeDomain;
    let Ok(continuous) = Problem::new(
        None,
        x.a.clone(),
        x.b.clone(),
        x.c.clone(),
        x.q.clone(),
        x.r.clone(),
        x.v.clone(),
        DesignDefaults::default(),
    ) else {
        // The matrices may still be a valid discrete plant (no continuous stabilizability).
        return;
    };
    // The decoded matrices as a discrete plant (sample time 1, no cross weight).
    if let Ok(pd) = continuous.with_time_domain(TimeDomain::Discrete { dt: 1.0 }, None) {
        check_problem(&pd);
        discrete_design(x, &pd, true);
    }
    // The sampled continuous problem.
    let dt = x.extra[0];
    match continuous.c2d(dt) {
        Ok(pd) => {
            assert!(dt.is_finite() && dt > 0.0, "c2d accepted dt = {dt}");
            assert_eq!(pd.time_domain, TimeDomain::Discrete { dt });
            check_problem(&pd);
            assert!(pd.c2d(dt).is_err(), "c2d of a discrete problem succeeded");
            discrete_design(x, &pd, false);
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n'), "messages are one line: {msg:?}");
        }
    }
}

/// The nominal DLQR design, the metrics of a gain and Problem 1 on a discrete problem `pd`:
/// `direct` runs the dual search of `design::discrete` itself (`pd` has no cross weight), else
/// through `design::solve` (which removes the cross weight first).
fn discrete_design(x: &SolverInput, pd: &Problem, direct: bool) {
    use advobs::design::{DesignSpec, Method, discrete};
    let Ok(nominal) = lqr::lqr_for(pd) else {
        return;
    };
    let rho = nominal
        .spectral_radius
        .expect("a discrete nominal design has a spectral radius");
    let cost = (&nominal.p * &pd.v).trace();
    assert!(
        nominal.cost.is_finite()
            && ((cost - nominal.cost).abs() <= 1e-12 * cost.abs().max(nominal.cost.abs())
                || !moderate(cost)),
        "dlqr cost {} is not tr(P V) = {cost}",
        nominal.cost
    );
    if pd.cross.is_none() {
        check_dare(
            &pd.a,
            &pd.b,
            &pd.q,
            &pd.r,
            None,
            &nominal.p,
            &(-&nominal.k),
            nominal.riccati_residual,
            rho,
        );
    }
    let eps = (x.epsilon.is_finite() && x.epsilon > 0.0).then_some(x.epsilon);
    let k = if x.perturb_nominal {
        &nominal.k + &x.k
    } else {
        x.k.clone()
    };
    for k in [&nominal.k, &k] {
        if let Ok(m) = metrics::evaluate(pd, &nominal, k, eps) {
            let rho = m
                .evidence
                .spectral_radius
                .expect("discrete metrics have a spectral radius");
            assert!(rho < 1.0, "metrics of a gain with spectral radius {rho}");
            check_schur_stable(&m.closed_loop);
        }
    }
    let bnds = bounds::Bounds::new(pd, &nominal, eps.unwrap_or(1e-3)).ok();
    let settings = DualSettings {
        max_iterations: FUZZ_DISCRETE_DUAL_ITERATIONS,
        epsilon: eps,
        ..DualSettings::default()
    };
    // The decoded lambda itself only when it is invalid (the error path); a design at the
    // relative lambda |lambda| J*.
    let invalid = !(x.lambda.is_finite() && x.lambda > 0.0);
    let lambdas = [x.lambda, x.lambda.abs() * nominal.cost];
    for &lambda in &lambdas[usize::from(!invalid)..] {
        let r = if direct {
            discrete::solve_dual(pd, &nominal, lambda, &settings)
        } else {
            let spec = DesignSpec {
                method: Some(Method::Dual),
                lambda: Some(lambda),
                max_iterations: Some(FUZZ_DISCRETE_DUAL_ITERATIONS),
                ..DesignSpec::default()
            };
            advobs::design::solve(pd, &spec)
        };
        let Ok(d) = r else {
            continue;
        };
        check_discrete_dual(pd, &nominal, lambda, &d, bnds.as_ref());
    }
}

/// The closed loop `m` of a gain reported stabilizing is Schur stable (recomputed eigenvalues,
/// with room for rounding in a defective cluster).
fn check_schur_stable(m: &Mat) {
    if let Some(ev) = linalg::closed_loop_eigenvalues(m) {
        let (rho, tol) = spectral_radius_with_tolerance(&ev, m.norm());
        assert!(
            rho < 1.0 + tol,
            "a gain reported Schur stabilizing has spectral radius {rho:e} (tolerance {tol:e})"
        );
    }
}

/// A discrete Problem 1 design: finite, Schur stable; converged: within budget (excess
/// recomputed through the cost's Stein equation), `tr(W V) >= tr(C V C')` (`W >= C'C`) and
/// above Theorem 2d's lower bound.
fn check_discrete_dual(
    p: &Problem,
    nominal: &lqr::Lqr,
    lambda: f64,
    d: &advobs::design::DesignResult,
    bnds: Option<&bounds::Bounds>,
) {
    let k = &d.metrics.k;
    assert!(linalg::is_finite(k), "design returned a non-finite gain");
    let rho = d
        .metrics
        .evidence
        .spectral_radius
        .expect("discrete design has a spectral radius");
    assert!(
        rho < 1.0,
        "design returned a gain with spectral radius {rho}"
    );
    let m = &p.a + &p.b * k;
    check_schur_stable(&m);
    if d.status != Status::Converged {
        return;
    }
    let nw = p.cross_weight();
    let nk = &nw * k;
    let stage = linalg::symmetrize(&(&p.q + k.transpose() * &p.r * k + &nk + nk.transpose()));
    if let Ok(pk) = linalg::stein_adjoint(&m, &stage)
        && rho < 1.0 - 1e-6
    {
        let cond = (1.0 + m.norm().powi(2)) * pk.x.norm() / stage.norm();
        // First-order bounds on the errors of tr(P_K V) and of J* through the Stein operators
        // `X - M'XM` of the two closed loops (`||S^-1|| = ||S^-1(I)||`, a positive map;
        // `discrete/dare_excess_stein_conditioning`: excess 1.2e-5 over lambda at condition
        // estimate 1.3e3).
        // The DARE's residual rounds in `A'XA` and `B'XB`, not in the closed loop's products
        // (`discrete/dare_excess_sampled_conditioning`: `A_d ~ 1.3e6` after `c2d`, `J*` off by
        // 9e-6 against an 80-digit Hewer iteration; the design's own excess is within lambda).
        let stein_error = |m: &Mat, x: &Mat, rhs: &Mat, products: f64| {
            let s_inv = linalg::stein_adjoint(m, &Mat::identity(p.n(), p.n()))
                .map_or(f64::INFINITY, |y| y.x.norm());
            p.v.trace().abs()
                * s_inv
                * 16.0
                * f64::EPSILON
                * ((1.0 + products) * x.norm() + rhs.norm())
        };
        let mstar = &p.a + &p.b * &nominal.k;
        let kstar = &nominal.k;
        let nks = &nw * kstar;
        let stage_star = &p.q + kstar.transpose() * &p.r * kstar + &nks + nks.transpose();
        let dare_products = p.a.norm().powi(2) + (p.b.norm() * kstar.norm()).powi(2);
        let error = stein_error(&m, &pk.x, &stage, m.norm().powi(2))
            + stein_error(&mstar, &nominal.p, &stage_star, dare_products);
        excess_within_budget(
            &pk.x,
            pk.residual,
            cond,
            true,
            error,
            p,
            nominal,
            lambda,
            "discrete ",
        );
    }
    let j1 = d.metrics.trace_wv;
    // The floor is tr(fl(C'C) V), the floor of the Gramian as the design forms it: `C'C`
    // underflows where `C V C'` need not (`discrete/gramian_ctc_underflow`: `C = 4.5e-187`,
    // `C'C = 0`, `V ~ 1e150`, `tr(C V C') = 2.1e-223`, `W = 0`); it is asserted when normal.
    let ctc = p.c.transpose() * &p.c;
    let floor = (&ctc * &p.v).trace();
    // First-order bound on the error of the computed tr(W V): ||S^-1|| = ||S^-1(I)|| for the
    // Stein operator S(X) = X - M'XM (a positive map's inverse attains its norm at I), times
    // the rounding of the residual, eps (||M||^2 ||W|| + ||W|| + ||C'C||)
    // (`discrete/gramian_floor_stein_conditioning`: tr(W V) 5.6e-8 below its floor tr(C V C')).
    let s_inv = linalg::stein_adjoint(&m, &Mat::identity(p.n(), p.n()))
        .map_or(f64::INFINITY, |y| y.x.norm());
    let w_norm = d.metrics.w.norm();
    let w_error = p.v.trace().abs()
        * s_inv
        * 16.0
        * f64::EPSILON
        * ((1.0 + m.norm().powi(2)) * w_norm + ctc.norm());
    if j1.is_finite()
        && floor.is_normal()
        && d.metrics.evidence.lyapunov_residual < 1e-10
        && w_error <= 1e-10 * floor
    {
        assert!(
            j1 >= floor * (1.0 - 1e-9),
            "discrete design has tr(W V) = {j1:e} < tr(C V C') = {floor:e}"
        );
    }
    // Near the unit circle the Gramians' digits go (`1 / (1 - rho^2)` of rounding;
    // `discrete/theorem2d_near_marginal`: `A = 1`, `Q = -6e-39`, `rho = 1 - 2.5e-13`, `tr(W V)`
    // 4e-4 under the bound): the bound is asserted with both loops at least 1e-6 inside.
    let margin = |r: f64| r < 1.0 - 1e-6;
    if let Some(b) = bnds
        && b.lyapunov_residual < 1e-10
        && d.metrics.evidence.lyapunov_residual < 1e-10
        && margin(rho)
        && nominal.spectral_radius.is_some_and(margin)
    {
        let lb = b.trace_lower_bound(lambda);
        if lb.is_finite() && j1.is_finite() && lb > 1e-200 {
            assert!(
                j1 >= lb * (1.0 - 1e-6),
                "converged discrete design beats Theorem 2d's lower bound: tr(WV) = {j1:e} < \
                 {lb:e}"
            );
        }
    }
}
