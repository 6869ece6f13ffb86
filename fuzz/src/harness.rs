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
}

/// Decode the solver target's bytes: a header byte fixes `n` (1..=5), `m` (1..=3), `p` (1..=3),
/// a flag byte the weight modes; then the matrices, `K`, `lambda`, `epsilon` and the poles.
pub fn decode(data: &[u8]) -> SolverInput {
    let mut r = Bytes { data, pos: 0 };
    let h = r.byte();
    let (n, m, p) = (
        1 + usize::from(h % 5),
        1 + usize::from((h / 5) % 3),
        1 + usize::from((h / 15) % 3),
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

/// [`solvers`] on an already decoded input (the regression tests build some inputs by hand).
pub fn run_solvers(x: &SolverInput) {
    // Raw linear algebra on unvalidated matrices.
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
    place_checks(x);
    mismatched_shapes(x);

    // The validated path: everything a command would run.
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
        let _ = bounds::certify(&problem, &nominal, &nominal.k, &subsets, x.epsilon, 1e-9);
    }

    let settings = DualSettings {
        max_iterations: 60,
        epsilon: (x.epsilon.is_finite() && x.epsilon > 0.0).then_some(x.epsilon),
        ..DualSettings::default()
    };
    for lambda in [x.lambda, x.lambda.abs() * nominal.cost] {
        let Ok(d) = trace_dual::solve(&problem, &nominal, lambda, &settings) else {
            continue;
        };
        check_dual(&problem, &nominal, lambda, &d, bnds.as_ref());
    }
}

/// Entry points called with operands whose shapes do not fit (unless the decoded sizes happen
/// to make them fit): they must return errors, never panic on a shape mismatch.
fn mismatched_shapes(x: &SolverInput) {
    let _ = linalg::lyap(&x.a, &x.b);
    let _ = linalg::lyap_adjoint(&x.b, &x.q);
    let _ = linalg::care(&x.a, &x.c.transpose(), &x.q, &x.r);
    let _ = linalg::care(&x.a, &x.b, &x.r, &x.q);
    let _ = linalg::care(&x.b, &x.a, &x.q, &x.r);
    let _ = lqr::lqr(&x.a, &x.b, &x.q, &x.r, &x.k);
    let _ = adversary::place::place(&x.a, &x.c.transpose(), &x.poles);
    let _ = adversary::place::place(&x.a, &x.b, &x.poles[1..]);
    let _ = adversary::place::place_observer(&x.a, &x.b.transpose(), &x.poles);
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
    assert!(linalg::is_finite(k), "design returned a non-finite gain");
    assert!(d.metrics.evidence.max_real_closed_loop_eigenvalue < 0.0);
    if d.status != Status::Converged {
        return;
    }
    // Independent excess: P from its own Lyapunov equation, J_s - J*.
    let m = &p.a + &p.b * k;
    let rhs = linalg::symmetrize(&(&p.q + k.transpose() * &p.r * k));
    let Ok(pk) = linalg::lyap_adjoint(&m, &rhs) else {
        return;
    };
    let cost = (&pk.x * &p.v).trace();
    let excess = cost - nominal.cost;
    let slack_tol = 1e-6 * (lambda + nominal.cost.abs());
    if pk.residual < 1e-10 && excess.is_finite() && nominal.cost.is_finite() {
        assert!(
            excess <= lambda + slack_tol,
            "converged design violates the constraint: excess {excess:e} > lambda {lambda:e}"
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
