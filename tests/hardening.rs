//! Hard numerical cases (issue 8): each one ends either in a result whose numbers are recomputed
//! here independently (residuals from scratch, closed forms where they exist) and agree, or in a
//! typed error / non-converged status that says which condition failed. Never a wrong answer with
//! a good-looking status.
//!
//! The CAREX benchmark cases live in `tests/carex.rs` and are not repeated here.

use advobs::Mat;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::trace_inverse_ccp::{self, CcpSettings};
use advobs::design::trace_inverse_gradient::{self, GradientSettings};
use advobs::design::{DesignError, DesignResult, Status};
use advobs::linalg::{self, LinalgError};
use advobs::lqr::{self, Lqr};
use advobs::model::{Controllability, DesignDefaults, ModelError, Problem};

// ---------------------------------------------------------------------------------------------
// Independent checks.

fn mat(rows: &[&[f64]]) -> Mat {
    let v: Vec<Vec<f64>> = rows.iter().map(|r| r.to_vec()).collect();
    linalg::dense::from_rows(&v).expect("rectangular")
}

fn diag(d: &[f64]) -> Mat {
    Mat::from_diagonal(&advobs::Vector::from_row_slice(d))
}

fn rotation(theta: f64) -> Mat {
    let (s, c) = theta.sin_cos();
    mat(&[&[c, -s], &[s, c]])
}

/// Largest real part of the eigenvalues, recomputed.
fn max_re(m: &Mat) -> f64 {
    linalg::closed_loop_eigenvalues(m)
        .expect("eigenvalues")
        .iter()
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Scaled CARE residual `||A'X + XA - XBR^-1B'X + Q|| / (2||XA|| + ||XBR^-1B'X|| + ||Q||)`,
/// formed with the explicit inverse of `R` (the solver uses a Cholesky factor).
fn care_residual(a: &Mat, b: &Mat, q: &Mat, r: &Mat, x: &Mat) -> f64 {
    let rinv = r.clone().try_inverse().expect("R invertible");
    let xa = x * a;
    let xgx = x * b * rinv * b.transpose() * x;
    let res = &xa + xa.transpose() - &xgx + q;
    res.norm() / (2.0 * xa.norm() + xgx.norm() + q.norm())
}

/// `||M'X + XM + Q|| / (2||M|| ||X|| + ||Q||)` of an adjoint Lyapunov solution.
fn lyap_adjoint_residual(m: &Mat, x: &Mat, q: &Mat) -> f64 {
    let res = m.transpose() * x + x * m + q;
    res.norm() / (2.0 * m.norm() * x.norm() + q.norm())
}

/// Check the nominal design: stabilizing, small residual (recomputed), `J* = tr(P* V)`.
fn check_nominal(p: &Problem, l: &Lqr) {
    let res = care_residual(&p.a, &p.b, &p.q, &p.r, &l.p);
    assert!(res < 1e-9, "recomputed CARE residual {res:e}");
    assert!(l.riccati_residual < 1e-10);
    let cl = &p.a + &p.b * &l.k;
    assert!(max_re(&cl) < 0.0, "K* does not stabilize");
    let cost = (&l.p * &p.v).trace();
    assert!((cost - l.cost).abs() <= 1e-12 * cost.abs().max(1e-300));
}

/// What the independent recomputation found for a design.
struct Recomputed {
    /// `tr((P - P*) V)` from Lemma 1's equation `M'P~ + P~M + K~'RK~ = 0` (no cancellation).
    excess: f64,
    /// `tr(W V)`.
    trace_wv: f64,
    /// `tr(W_eps^-1 V^-1)`.
    t: Option<f64>,
}

/// Recompute a design's claims from its `K` alone and compare them with what it reports; return
/// the recomputed numbers. Every design result, converged or not, must be stabilizing and
/// feasible (the methods return only feasible iterates) with truthful metrics.
fn verify(p: &Problem, nominal: &Lqr, lambda: f64, d: &DesignResult, eps: f64) -> Recomputed {
    let k = &d.metrics.k;
    assert!(linalg::is_finite(k));
    let m = &p.a + &p.b * k;
    let mr = max_re(&m);
    assert!(mr < 0.0, "design is not stabilizing: max Re = {mr:e}");
    // P~ (Lemma 1) and P.
    let kt = k - &nominal.k;
    let qt = linalg::symmetrize(&(kt.transpose() * &p.r * &kt));
    let pt = linalg::lyap_adjoint(&m, &qt).expect("P~");
    let rt = lyap_adjoint_residual(&m, &pt.x, &qt);
    assert!(rt < 1e-9, "P~ residual {rt:e}");
    let excess = (&pt.x * &p.v).trace();
    let qk = linalg::symmetrize(&(&p.q + k.transpose() * &p.r * k));
    let pk = linalg::lyap_adjoint(&m, &qk).expect("P");
    assert!(lyap_adjoint_residual(&m, &pk.x, &qk) < 1e-9);
    let cost = (&pk.x * &p.v).trace();
    // The two ways of computing the excess agree to the cancellation error of the second one.
    assert!(
        (cost - nominal.cost - excess).abs() <= 1e-9 * nominal.cost.abs() + 1e-9 * excess.abs(),
        "excess {excess:e} vs J - J* = {:e}",
        cost - nominal.cost
    );
    assert!(
        (d.metrics.lq_excess - excess).abs() <= 1e-8 * excess.abs() + 1e-10 * nominal.cost.abs(),
        "reported excess {:e}, recomputed {excess:e}",
        d.metrics.lq_excess
    );
    assert!(
        excess <= lambda * (1.0 + 1e-6) + 1e-12 * nominal.cost.abs(),
        "design violates the constraint: excess {excess:e} > lambda {lambda:e} (status {:?})",
        d.status
    );
    assert!((d.constraint_slack - (lambda - d.metrics.lq_excess)).abs() <= 1e-12 * lambda.max(1.0));
    // Gramians.
    let ctc = p.c.transpose() * &p.c;
    let w = linalg::lyap_adjoint(&m, &ctc).expect("W");
    assert!(lyap_adjoint_residual(&m, &w.x, &ctc) < 1e-9);
    let trace_wv = (&w.x * &p.v).trace();
    assert!(
        (d.metrics.trace_wv - trace_wv).abs() <= 1e-8 * trace_wv.abs(),
        "reported tr(WV) {:e}, recomputed {trace_wv:e}",
        d.metrics.trace_wv
    );
    let n = p.n();
    let qe = &ctc + Mat::identity(n, n) * eps;
    let we = linalg::lyap_adjoint(&m, &qe).expect("W_eps");
    assert!(lyap_adjoint_residual(&m, &we.x, &qe) < 1e-9);
    let t = we.x.clone().try_inverse().map(|wi| {
        let vi = p.v.clone().try_inverse().expect("V invertible");
        (wi * vi).trace()
    });
    if let (Some(t), Some(rep)) = (t, d.metrics.trace_weps_inv_vinv) {
        assert!(
            (rep - t).abs() <= 1e-6 * t.abs(),
            "reported T {rep:e}, recomputed {t:e}"
        );
    }
    // A non-converged status must say why.
    if d.status != Status::Converged {
        assert!(
            !d.notes.is_empty(),
            "status {:?} without an explanation",
            d.status
        );
    }
    Recomputed {
        excess,
        trace_wv,
        t,
    }
}

/// Problem 1 by the dual method: besides [`verify`], a converged result has an active constraint
/// (complementary slackness: `excess = lambda`), an inactive one says so.
fn check_dual(p: &Problem, nominal: &Lqr, lambda: f64, d: &DesignResult) -> Recomputed {
    let r = verify(p, nominal, lambda, d, 1e-4);
    match d.status {
        Status::Converged => assert!(
            (r.excess - lambda).abs() <= 1e-6 * lambda,
            "converged but excess {:e} != lambda {lambda:e}",
            r.excess
        ),
        Status::ConstraintInactive => assert!(r.excess < lambda),
        s => assert!(!d.notes.is_empty(), "{s:?}"),
    }
    r
}

fn problem(a: Mat, b: Mat, c: Mat, q: Mat, r: Mat, v: Mat) -> Result<Problem, ModelError> {
    Problem::new(None, a, b, c, q, r, v, DesignDefaults::default())
}

/// The paper's intuitive example (Section V-A) with a given `V`.
fn intuitive(v: Mat) -> Problem {
    problem(
        mat(&[&[0.0, 1.0], &[0.0, 0.0]]),
        mat(&[&[1.0], &[1.0]]),
        mat(&[&[1.0, 0.0]]),
        Mat::identity(2, 2) * 0.2,
        mat(&[&[1.0]]),
        v,
    )
    .expect("valid problem")
}

fn dual(p: &Problem, nominal: &Lqr, lambda: f64) -> DesignResult {
    trace_dual::solve(p, nominal, lambda, &DualSettings::default()).expect("dual design")
}

fn gradient(p: &Problem, nominal: &Lqr, lambda: f64, eps: f64, its: usize) -> DesignResult {
    let s = GradientSettings {
        epsilon: eps,
        max_iterations: its,
        record_history: false,
        ..GradientSettings::default()
    };
    trace_inverse_gradient::solve(p, nominal, lambda, &s).expect("gradient design")
}

fn ccp(p: &Problem, nominal: &Lqr, lambda: f64, eps: f64, its: usize) -> DesignResult {
    let s = CcpSettings {
        epsilon: eps,
        max_iterations: its,
        ..CcpSettings::default()
    };
    trace_inverse_ccp::solve(p, nominal, lambda, &s).expect("CCP design")
}

// ---------------------------------------------------------------------------------------------
// Near-singular V.

const NEAR_SINGULAR_V: &str = r#"
[plant]
A = [[0.0, 1.0], [0.0, 0.0]]
B = [[1.0], [1.0]]
[adversary]
C = [[1.0, 0.0]]
[weights]
Q = 0.2
R = 1.0
V = [[0.5, 0.499999999999], [0.499999999999, 0.5]]
"#;

/// `V` with condition number 1e12 (eigenvalues 1 and 1e-12, rotated by 45 degrees) from a
/// problem file: accepted, and Problem 1 is solved with numbers that check out.
#[test]
fn near_singular_v_cond_1e12() {
    let p = Problem::from_toml_str(NEAR_SINGULAR_V, "near_singular_v.toml").expect("valid");
    let ev = linalg::sym_eigenvalues(&p.v);
    let cond = ev[0] / ev[1];
    assert!((cond / 1e12 - 1.0).abs() < 1e-3, "cond(V) = {cond:e}");
    let nominal = lqr::lqr_for(&p).expect("LQR");
    check_nominal(&p, &nominal);
    // P* does not depend on V: the same as with V = I.
    let plain = lqr::lqr_for(&intuitive(Mat::identity(2, 2))).expect("LQR");
    assert!(linalg::rel_diff(&nominal.p, &plain.p) < 1e-13);
    for rel in [1e-3, 0.1] {
        let lambda = rel * nominal.cost;
        let d = dual(&p, &nominal, lambda);
        check_dual(&p, &nominal, lambda, &d);
    }
    // The same matrix through Problem::new.
    let q = intuitive(p.v.clone());
    assert_eq!(q.v, p.v);
}

/// `V` with condition number 1e15 is beyond the PD tolerance: a typed error naming the key.
#[test]
fn v_cond_1e15_is_rejected_with_the_reason() {
    let e = problem(
        mat(&[&[0.0, 1.0], &[0.0, 0.0]]),
        mat(&[&[1.0], &[1.0]]),
        mat(&[&[1.0, 0.0]]),
        Mat::identity(2, 2),
        mat(&[&[1.0]]),
        diag(&[1.0, 1e-15]),
    )
    .unwrap_err();
    match &e {
        ModelError::NotPd { key, min_eig, .. } => {
            assert_eq!(key, "weights.V");
            assert!((min_eig - 1e-15).abs() < 1e-20);
        }
        other => panic!("expected NotPd, got {other:?}"),
    }
    assert!(e.to_string().contains("not positive definite"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Ill-conditioned R.

/// `R = diag(1, 1e-12)` on a rotated pair of decoupled scalar plants: the CARE has the closed
/// form `P = U diag(p_i) U'`, `p_i = r_i (a_i + sqrt(a_i^2 + q_i / r_i))`.
#[test]
fn r_cond_1e12_closed_form() {
    let (a1, a2, r1, r2) = (1.0, -0.5, 1.0, 1e-12);
    let u = rotation(0.3);
    let a = &u * diag(&[a1, a2]) * u.transpose();
    let b = u.clone();
    let r = diag(&[r1, r2]);
    let q = Mat::identity(2, 2);
    let c = mat(&[&[1.0, 0.5]]);
    let p = problem(a, b, c, q, r, Mat::identity(2, 2)).expect("valid");
    let nominal = lqr::lqr_for(&p).expect("LQR with cond(R) = 1e12");
    check_nominal(&p, &nominal);
    let pi = |a: f64, r: f64| r * (a + (a * a + 1.0 / r).sqrt());
    let exact = &u * diag(&[pi(a1, r1), pi(a2, r2)]) * u.transpose();
    let err = linalg::rel_diff(&nominal.p, &exact);
    assert!(err < 1e-9, "P* vs closed form: {err:e}");
    for rel in [1e-2, 1.0] {
        let lambda = rel * nominal.cost;
        let d = dual(&p, &nominal, lambda);
        check_dual(&p, &nominal, lambda, &d);
    }
}

// ---------------------------------------------------------------------------------------------
// Problem 2 with a tiny epsilon.

/// `eps = 1e-9` with a small iteration cap: the gradient method and the CCP return a feasible,
/// stabilizing gain whose `T = tr(W_eps^-1 V^-1)` recomputes; a capped run says so.
#[test]
fn problem2_eps_1e9_small_iteration_cap() {
    let p = intuitive(Mat::identity(2, 2));
    let nominal = lqr::lqr_for(&p).expect("LQR");
    let (lambda, eps) = (0.01, 1e-9);
    let g = gradient(&p, &nominal, lambda, eps, 25);
    let rg = verify(&p, &nominal, lambda, &g, eps);
    let c = ccp(&p, &nominal, lambda, eps, 3);
    let rc = verify(&p, &nominal, lambda, &c, eps);
    // `solver.iterations` counts interior-point iterations; the CCP iterates are the history
    // (starting point included).
    let ccp_iterates = c.history.as_ref().map_or(0, |h| h.len());
    assert!(
        ccp_iterates <= 4,
        "{ccp_iterates} CCP iterates with a cap of 3"
    );
    if c.status != Status::Converged {
        assert_eq!(c.status, Status::MaxIterations, "{:?}", c.notes);
    }
    // Both improve on K* (T is maximised), which is feasible with excess 0.
    let t0 = advobs::metrics::evaluate(&p, &nominal, &nominal.k, Some(eps))
        .expect("metrics at K*")
        .trace_weps_inv_vinv
        .expect("W_eps invertible at K*");
    for (name, r) in [("gradient", &rg), ("ccp", &rc)] {
        let t = r.t.expect("T finite");
        assert!(t >= t0 * (1.0 - 1e-9), "{name}: T = {t:e} < T(K*) = {t0:e}");
    }
}

// ---------------------------------------------------------------------------------------------
// Extreme lambda.

/// `lambda = 1e-12 J*`: the design stays within 1e-12 J* of the optimum (recomputed without
/// cancellation), for both problems.
#[test]
fn lambda_tiny_both_problems() {
    let p = intuitive(Mat::identity(2, 2));
    let nominal = lqr::lqr_for(&p).expect("LQR");
    let lambda = 1e-12 * nominal.cost;
    let d = dual(&p, &nominal, lambda);
    let r = check_dual(&p, &nominal, lambda, &d);
    // Lemma 1 / Theorem 2 scale: K moves by O(sqrt(lambda)) at most.
    let dist = linalg::spectral_norm(&(&d.metrics.k - &nominal.k));
    assert!(dist < 1e-4, "||K - K*|| = {dist:e}");
    assert!(r.trace_wv > 0.0);
    let eps = 1e-4;
    let g = gradient(&p, &nominal, lambda, eps, 200);
    verify(&p, &nominal, lambda, &g, eps);
    let c = ccp(&p, &nominal, lambda, eps, 5);
    verify(&p, &nominal, lambda, &c, eps);
}

/// `lambda = 1e6 J*`: the constraint is far from binding. Problem 1's dual search reports that
/// (or converges with an active constraint); Problem 2's methods stay feasible and stabilizing.
#[test]
fn lambda_huge_both_problems() {
    let p = intuitive(Mat::identity(2, 2));
    let nominal = lqr::lqr_for(&p).expect("LQR");
    let lambda = 1e6 * nominal.cost;
    match trace_dual::solve(&p, &nominal, lambda, &DualSettings::default()) {
        Ok(d) => {
            check_dual(&p, &nominal, lambda, &d);
        }
        Err(e) => assert!(matches!(e, DesignError::DualSearch(_)), "{e}"),
    }
    let eps = 1e-4;
    let g = gradient(&p, &nominal, lambda, eps, 200);
    verify(&p, &nominal, lambda, &g, eps);
    let c = ccp(&p, &nominal, lambda, eps, 5);
    verify(&p, &nominal, lambda, &c, eps);
}

// ---------------------------------------------------------------------------------------------
// Stabilizable but not controllable.

/// `A = diag(-1, 1)`, `B = [0; 1]`: mode -1 is uncontrollable but stable. Accepted (recorded as
/// not controllable); `P*` has the closed form `diag(1/2, 1 + sqrt 2)` for `Q = R = I`; pole
/// placement refuses to move the uncontrollable mode with a typed error.
#[test]
fn stabilizable_not_controllable() {
    let a = diag(&[-1.0, 1.0]);
    let b = mat(&[&[0.0], &[1.0]]);
    let c = mat(&[&[1.0, 1.0]]);
    let p = problem(
        a.clone(),
        b.clone(),
        c,
        Mat::identity(2, 2),
        mat(&[&[1.0]]),
        Mat::identity(2, 2),
    )
    .expect("stabilizable: accepted");
    match p.controllability() {
        Controllability::StabilizableOnly {
            uncontrollable_eigenvalues,
        } => {
            assert_eq!(uncontrollable_eigenvalues.len(), 1);
            let (re, im) = uncontrollable_eigenvalues[0];
            assert!((re + 1.0).abs() < 1e-9 && im.abs() < 1e-12);
        }
        other => panic!("expected StabilizableOnly, got {other:?}"),
    }
    let nominal = lqr::lqr_for(&p).expect("LQR");
    check_nominal(&p, &nominal);
    let exact = diag(&[0.5, 1.0 + 2f64.sqrt()]);
    assert!(linalg::rel_diff(&nominal.p, &exact) < 1e-12);
    assert!((nominal.k[(0, 0)]).abs() < 1e-12);
    assert!((nominal.k[(0, 1)] + 1.0 + 2f64.sqrt()).abs() < 1e-12);
    for rel in [1e-2, 1.0] {
        let lambda = rel * nominal.cost;
        let d = dual(&p, &nominal, lambda);
        check_dual(&p, &nominal, lambda, &d);
    }
    let err = advobs::adversary::place::place(&a, &b, &[(-2.0, 0.0), (-3.0, 0.0)]).unwrap_err();
    assert!(
        matches!(
            err,
            advobs::adversary::place::PlaceError::Uncontrollable { .. }
        ),
        "{err}"
    );
    // An unstable uncontrollable mode is rejected at validation, naming the eigenvalue.
    let e = problem(
        diag(&[1.0, -1.0]),
        mat(&[&[0.0], &[1.0]]),
        mat(&[&[1.0, 0.0]]),
        Mat::identity(2, 2),
        mat(&[&[1.0]]),
        Mat::identity(2, 2),
    )
    .unwrap_err();
    assert!(
        matches!(e, ModelError::NotStabilizable { eigenvalue, .. } if (eigenvalue.0 - 1.0).abs() < 1e-9),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Closed-loop eigenvalues near the imaginary axis.

/// An undamped oscillator `A = [[0, 1], [-1, 0]]`, `B = I`, `R = I`, `Q = q I`: `P* = sqrt(q) I`
/// and the closed-loop eigenvalues are `-sqrt(q) +- i`. With `q = 1e-16` they sit 1e-8 from the
/// imaginary axis: either solved to the closed form or refused with a typed error.
#[test]
fn closed_loop_eigenvalue_near_imaginary_axis() {
    let a = mat(&[&[0.0, 1.0], &[-1.0, 0.0]]);
    for q in [1e-4, 1e-10, 1e-16] {
        let p = problem(
            a.clone(),
            Mat::identity(2, 2),
            mat(&[&[1.0, 0.0]]),
            Mat::identity(2, 2) * q,
            Mat::identity(2, 2),
            Mat::identity(2, 2),
        )
        .expect("valid");
        match lqr::lqr_for(&p) {
            Ok(l) => {
                assert!(l.riccati_residual < 1e-10);
                let exact = Mat::identity(2, 2) * q.sqrt();
                let err = linalg::rel_diff(&l.p, &exact);
                assert!(err < 1e-6, "q = {q:e}: P* vs closed form {err:e}");
                let mr = max_re(&(&p.a + &p.b * &l.k));
                assert!(
                    (mr + q.sqrt()).abs() <= 1e-6 * q.sqrt(),
                    "q = {q:e}: max Re {mr:e}"
                );
                // A design on top of it is either verified or refused with a reason.
                let lambda = 0.1 * l.cost;
                match trace_dual::solve(&p, &l, lambda, &DualSettings::default()) {
                    Ok(d) => {
                        check_dual(&p, &l, lambda, &d);
                    }
                    Err(e) => assert!(!e.to_string().is_empty()),
                }
            }
            Err(e) => assert!(
                matches!(
                    e,
                    LinalgError::NoStabilizingSolution { .. } | LinalgError::NotConverged { .. }
                ),
                "q = {q:e}: {e}"
            ),
        }
    }
    // q = 0: the oscillator's modes are unobservable through Q and on the axis, so no
    // stabilizing solution exists (the Hamiltonian has imaginary eigenvalues): a typed error.
    let p = problem(
        a,
        Mat::identity(2, 2),
        mat(&[&[1.0, 0.0]]),
        Mat::zeros(2, 2),
        Mat::identity(2, 2),
        Mat::identity(2, 2),
    )
    .expect("Q = 0 is PSD");
    match lqr::lqr_for(&p) {
        Err(LinalgError::NoStabilizingSolution { reason }) => assert!(!reason.is_empty()),
        Err(e) => panic!("expected NoStabilizingSolution, got {e}"),
        Ok(l) => panic!(
            "no stabilizing solution exists, got P = {} (max Re {:e})",
            l.p, l.max_real_closed_loop
        ),
    }
}

/// A stable but uncontrollable mode at `-1e-9`: the closed loop keeps it, so `P*`, `W` and the
/// costs are of order `1e9` (closed form `P*_11 = q / (2e-9)`).
#[test]
fn uncontrollable_mode_near_imaginary_axis() {
    let a = diag(&[-1e-9, 1.0]);
    let b = mat(&[&[0.0], &[1.0]]);
    let p = problem(
        a,
        b,
        mat(&[&[1.0, 1.0]]),
        Mat::identity(2, 2),
        mat(&[&[1.0]]),
        Mat::identity(2, 2),
    )
    .expect("stabilizable");
    assert!(!p.is_controllable());
    match lqr::lqr_for(&p) {
        Ok(l) => {
            check_nominal(&p, &l);
            assert!(
                (l.p[(0, 0)] / 5e8 - 1.0).abs() < 1e-6,
                "P11 = {:e}",
                l.p[(0, 0)]
            );
            assert!((l.p[(1, 1)] - (1.0 + 2f64.sqrt())).abs() < 1e-9);
            let lambda = 1e-3 * l.cost;
            match trace_dual::solve(&p, &l, lambda, &DualSettings::default()) {
                Ok(d) => {
                    check_dual(&p, &l, lambda, &d);
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
        Err(e) => assert!(
            matches!(e, LinalgError::NoStabilizingSolution { .. }),
            "{e}"
        ),
    }
}

// ---------------------------------------------------------------------------------------------
// The CLI: every command's JSON carries a status and its residuals; exit 0 only when certified,
// 1 when a solver did not converge (the best feasible result still printed, with the reason),
// 2 for bad input.

mod cli {
    use std::path::{Path, PathBuf};
    use std::process::{Command, Output};

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn advobs(args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_advobs"))
            .current_dir(root())
            .args(args)
            .output()
            .expect("cannot run advobs")
    }

    /// Exit code and parsed stdout JSON; no panic on stderr.
    fn json(args: &[&str]) -> (i32, serde_json::Value) {
        let out = advobs(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let v = serde_json::from_str(&stdout)
            .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON ({e}): {stdout}\n{stderr}"));
        (out.status.code().expect("exit code"), v)
    }

    fn num(v: &serde_json::Value, key: &str) -> f64 {
        v[key]
            .as_f64()
            .unwrap_or_else(|| panic!("no number {key:?} in {v}"))
    }

    /// The `lqr`/`design` evidence keys, and the exit code that matches the status.
    fn check_design_json(code: i32, j: &serde_json::Value, what: &str) {
        let status = j["status"]
            .as_str()
            .unwrap_or_else(|| panic!("{what}: no status"));
        let ev = &j["evidence"];
        let (rr, lr) = (num(ev, "riccati_residual"), num(ev, "lyapunov_residual"));
        assert!(num(ev, "max_real_closed_loop_eigenvalue") < 0.0, "{what}");
        assert!(j["K"].is_array(), "{what}: no gain");
        assert!(j["constraint_slack"].is_number(), "{what}: no slack");
        let certified = status == "converged" && rr <= 1e-8 && lr <= 1e-8;
        assert_eq!(
            code,
            if certified { 0 } else { 1 },
            "{what}: exit code {code} for status {status}"
        );
        if status != "converged" {
            let notes = j["notes"].as_array().expect("notes");
            assert!(
                !notes.is_empty(),
                "{what}: status {status} without a reason"
            );
        }
    }

    #[test]
    fn lqr_json() {
        let (code, j) = json(&["lqr", "examples/intuitive.toml", "--json"]);
        assert_eq!(code, 0);
        assert_eq!(j["status"], "certified");
        let ev = &j["evidence"];
        assert!(num(ev, "riccati_residual") < 1e-10);
        assert!(num(ev, "lyapunov_residual") < 1e-10);
        assert!(num(ev, "max_real_closed_loop_eigenvalue") < 0.0);
    }

    #[test]
    fn design_json_every_method() {
        for (objective, method) in [
            ("trace", "dual"),
            ("trace", "sdp"),
            ("trace-inverse", "ccp"),
            ("trace-inverse", "gradient"),
        ] {
            let what = format!("{objective}/{method}");
            let (code, j) = json(&[
                "design",
                "examples/intuitive.toml",
                "--objective",
                objective,
                "--method",
                method,
                "--json",
            ]);
            check_design_json(code, &j, &what);
            assert_eq!(j["method"], method);
            assert!(j["solver"]["iterations"].is_number(), "{what}");
            assert!(num(&j, "constraint_slack") >= -1e-9, "{what}: infeasible");
        }
    }

    /// An iteration cap of 1 on Problem 2: exit 1, status `max_iterations` with the reason, and
    /// the best feasible gain is still printed.
    #[test]
    fn design_capped_iterations_exit_1_with_best_feasible_result() {
        for method in ["ccp", "gradient"] {
            let (code, j) = json(&[
                "design",
                "examples/intuitive.toml",
                "--objective",
                "trace-inverse",
                "--method",
                method,
                "--max-iterations",
                "1",
                "--json",
            ]);
            assert_eq!(code, 1, "{method}: {j}");
            assert_eq!(j["status"], "max_iterations", "{method}");
            check_design_json(code, &j, method);
            assert!(num(&j, "constraint_slack") >= 0.0, "{method}: infeasible");
            assert!(j["trace_Weps_inv_Vinv"].is_number(), "{method}");
        }
    }

    #[test]
    fn bounds_json() {
        let (code, j) = json(&["bounds", "examples/intuitive.toml", "--json"]);
        assert_eq!(code, 0);
        assert_eq!(j["status"], "certified");
        assert!(num(&j, "riccati_residual") < 1e-10);
        assert!(num(&j, "lyapunov_residual") < 1e-10);
    }

    #[test]
    fn certify_json() {
        let dir = tempfile::tempdir().expect("tempdir");
        let gain = dir.path().join("gain.json");
        let g = gain.to_str().expect("utf-8 path");
        let out = advobs(&["design", "examples/admire.toml", "--out", g]);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        let (code, j) = json(&["certify", "examples/admire.toml", "--gain", g, "--json"]);
        assert_eq!(code, 0, "{j}");
        assert_eq!(j["status"], "certified");
        assert!(num(&j, "riccati_residual") < 1e-10);
        assert!(num(&j["superset"], "lyapunov_residual") < 1e-10);
        for s in j["subsets"].as_array().expect("subsets") {
            assert!(num(s, "lyapunov_residual") < 1e-10);
        }
    }

    /// Bad input of every kind exits 2 with one message and no panic.
    #[test]
    fn bad_input_exits_2() {
        let dir = tempfile::tempdir().expect("tempdir");
        let wrong = dir.path().join("wrong_shape.json");
        std::fs::write(&wrong, r#"{"K": [[1.0, 2.0, 3.0]]}"#).expect("write");
        let w = wrong.to_str().expect("utf-8 path");
        let cases: Vec<Vec<&str>> = vec![
            vec!["lqr", "tests/data/bad/does_not_exist.toml"],
            vec!["lqr", "tests/data/bad/nan.toml", "--json"],
            vec!["design", "examples/intuitive.toml", "--lambda=-1"],
            vec!["design", "examples/intuitive.toml", "--lambda", "nan"],
            vec!["design", "examples/intuitive.toml", "--epsilon", "0"],
            vec![
                "design",
                "examples/intuitive.toml",
                "--objective",
                "trace",
                "--method",
                "ccp",
            ],
            vec!["design", "examples/intuitive.toml", "--no-such-flag"],
            vec!["bounds", "examples/intuitive.toml", "--lambda", "inf"],
            vec!["certify", "examples/intuitive.toml", "--gain", w],
            vec!["lqr", "examples/intuitive.toml", "--epsilon=-1e-4"],
        ];
        for args in cases {
            let out = advobs(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
            assert!(!stderr.trim().is_empty(), "{args:?}: no message");
        }
        assert!(Path::new(&root()).join("examples/intuitive.toml").is_file());
    }

    /// A problem with no stabilizing Riccati solution (an undamped oscillator with `Q = 0`):
    /// a one-line error, no panic, and no "certified" anywhere.
    #[test]
    fn unsolvable_riccati_is_reported() {
        let dir = tempfile::tempdir().expect("tempdir");
        let f = dir.path().join("oscillator.toml");
        std::fs::write(
            &f,
            "[plant]\nA = [[0.0, 1.0], [-1.0, 0.0]]\nB = [[1.0, 0.0], [0.0, 1.0]]\n\
             [adversary]\nC = [[1.0, 0.0]]\n[weights]\nQ = 0.0\nR = 1.0\nV = 1.0\n",
        )
        .expect("write");
        let path = f.to_str().expect("utf-8 path");
        for cmd in ["lqr", "bounds", "design"] {
            let mut args = vec![cmd, path];
            if cmd != "lqr" {
                args.extend(["--lambda", "0.1"]);
            }
            let out = advobs(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(!stderr.contains("panicked"), "{cmd}: {stderr}");
            assert_ne!(
                out.status.code(),
                Some(0),
                "{cmd}: exit 0 without a solution"
            );
            assert!(stderr.contains("Riccati"), "{cmd}: {stderr}");
            assert!(!stdout.contains("certified"), "{cmd}: {stdout}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Simulation with extreme dynamics.

/// `A = -1e40 I` (stable, with a valid LQR design): one step's matrix exponential is beyond what
/// nalgebra's `exp` can scale, which used to loop forever. Now a typed error naming `dt`, within
/// a deadline.
#[test]
fn simulation_with_huge_dynamics_is_refused_not_hung() {
    use advobs::adversary::simulate::{Scenario, SimulationError, SimulationSettings, simulate};
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let a = Mat::identity(2, 2) * -1e40;
        let b = Mat::identity(2, 2);
        let k = Mat::zeros(2, 2);
        let c = mat(&[&[1.0, 0.0]]);
        let q = Mat::identity(2, 2);
        let r = Mat::identity(2, 2);
        let l = mat(&[&[1.0], &[0.0]]);
        let s = Scenario {
            a: &a,
            b: &b,
            k: &k,
            c: &c,
            q: &q,
            r: &r,
        };
        let x0 = advobs::Vector::from_row_slice(&[1.0, -1.0]);
        let settings = SimulationSettings {
            t_end: 0.1,
            ..SimulationSettings::default()
        };
        let _ = tx.send(simulate(&s, &l, &x0, &settings).map(|_| ()));
    });
    match rx.recv_timeout(std::time::Duration::from_secs(60)) {
        Ok(Err(SimulationError::InvalidSetting { what, .. })) => assert!(what.starts_with("dt")),
        Ok(other) => panic!("expected InvalidSetting for dt, got {other:?}"),
        Err(_) => panic!("simulate did not return within 60 s"),
    }
}

// ---------------------------------------------------------------------------------------------
// Eigenvalue iterations that stall.

/// Run `f` on another thread; a hang fails the test after `secs` instead of blocking the run.
fn within<T: Send + 'static>(what: &str, secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(secs)) {
        Ok(v) => v,
        Err(_) => panic!("{what}: no result within {secs} s (panicked or hung)"),
    }
}

/// `n x n` matrix with ones on the first subdiagonal (nilpotent; `x_{i+1}' = x_i`).
fn lower_shift(n: usize) -> Mat {
    Mat::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 })
}

/// The permutation matrix of an `n`-cycle: its eigenvalues are the `n`-th roots of unity.
fn cycle(n: usize) -> Mat {
    Mat::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 })
}

/// nalgebra's real Schur iteration (no exceptional shifts) never converges on the 3 x 3 lower
/// shift or a 10-cycle: its uncapped `schur()` / `complex_eigenvalues()` spin for ever (checked
/// under `timeout 20`), and with the iteration cap `closed_loop_eigenvalues` returned `None`, so
/// such a closed loop counted as not stabilizing and the PBH test of a problem file failed. Now
/// faer's QR algorithm is the fallback. Expected values: closed forms (0, roots of unity, the
/// trace for a Jordan block, whose computed eigenvalues spread by `eps^(1/k)`).
#[test]
fn eigenvalues_of_matrices_that_stall_qr() {
    let ev = within("3 x 3 shift", 60, || {
        linalg::closed_loop_eigenvalues(&lower_shift(3))
    });
    let ev = ev.expect("eigenvalues of the 3 x 3 lower shift");
    assert_eq!(ev.len(), 3);
    for (re, im) in &ev {
        assert!(re.hypot(*im) < 1e-4, "{ev:?}");
    }
    for n in [10, 20, 40] {
        let ev = within("cycle", 60, move || {
            linalg::closed_loop_eigenvalues(&cycle(n))
        });
        let ev = ev.expect("eigenvalues of a cycle");
        let mut want: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                (t.cos(), t.sin())
            })
            .collect();
        want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        for (got, want) in ev.iter().zip(&want) {
            let d = (got.0 - want.0).hypot(got.1 - want.1);
            assert!(d < 1e-10, "{n}-cycle: {got:?} vs {want:?}");
        }
        assert!(linalg::max_real_eigenvalue(&cycle(n)) > 0.999);
    }
    // A 63 x 63 nilpotent Jordan block (the largest order on the nalgebra path), and 5 x 5
    // Jordan blocks at -1 scaled to 1e150 and 1e-150: defective, so only the trace is sharp.
    let ev = within("63 x 63 shift", 60, || {
        linalg::closed_loop_eigenvalues(&lower_shift(63))
    });
    let ev = ev.expect("eigenvalues of the 63 x 63 lower shift");
    assert_eq!(ev.len(), 63);
    let (sr, si) = ev.iter().fold((0.0, 0.0), |s, e| (s.0 + e.0, s.1 + e.1));
    assert!(sr.abs() < 1e-10 && si.abs() < 1e-10, "trace {sr} {si}");
    for s in [1e150, 1e-150, 1.0] {
        let j = (lower_shift(5) - Mat::identity(5, 5)) * s;
        let ev = within("scaled Jordan block", 60, move || {
            linalg::closed_loop_eigenvalues(&j)
        });
        let ev = ev.expect("eigenvalues of a scaled Jordan block");
        for (re, im) in &ev {
            assert!((re + s).hypot(*im) < 1e-2 * s, "{s:e}: {ev:?}");
        }
        let sum: f64 = ev.iter().map(|e| e.0).sum();
        assert!((sum + 5.0 * s).abs() < 1e-12 * s, "{s:e}: trace {sum:e}");
    }
}

/// A chain of integrators written with the lower shift (`x_1' = u`, `x_{i+1}' = x_i`) used to be
/// refused by the problem validation, whose PBH test needs the eigenvalues of `A`. Now it
/// validates, and its LQR design is checked by the residual recomputed here.
#[test]
fn integrator_chain_validates_and_solves() {
    let a = lower_shift(3);
    let b = mat(&[&[1.0], &[0.0], &[0.0]]);
    let c = mat(&[&[0.0, 0.0, 1.0]]);
    let p = within("validation", 60, move || {
        Problem::new(
            None,
            a,
            b,
            c,
            Mat::identity(3, 3),
            Mat::identity(1, 1),
            Mat::identity(3, 3),
            DesignDefaults::default(),
        )
    })
    .expect("a controllable chain of integrators is a valid problem");
    assert_eq!(*p.controllability(), Controllability::Controllable);
    let l = lqr::lqr_for(&p).expect("LQR");
    check_nominal(&p, &l);
    // The observability test goes through the transpose: the upper shift, observed at x_3.
    let modes = linalg::pbh::unobservable_modes(&p.a, &p.c, linalg::pbh::DEFAULT_PBH_TOL);
    assert_eq!(modes, Ok(Vec::new()));
    let modes =
        linalg::pbh::unobservable_modes(&p.a, &mat(&[&[1.0, 0.0, 0.0]]), 1e-10).expect("PBH");
    assert_eq!(modes.len(), 1, "x_1 alone does not see x_2, x_3: {modes:?}");
    assert!(modes[0].0.hypot(modes[0].1) < 1e-4);
}

/// Symmetric spectra of non-finite matrices are NaN (nalgebra's uncapped symmetric QR is not
/// run on them), and `(M + M') / 2` no longer overflows for entries near `f64::MAX`.
#[test]
fn symmetric_eigenvalues_extreme_entries() {
    let nan = mat(&[&[1.0, f64::NAN], &[f64::NAN, 1.0]]);
    let ev = within("NaN", 60, move || linalg::sym_eigenvalues(&nan));
    assert!(ev.len() == 2 && ev.iter().all(|e| e.is_nan()), "{ev:?}");
    let inf = mat(&[&[1.0, f64::INFINITY], &[0.0, 1.0]]);
    let ev = within("inf", 60, move || linalg::sym_eigenvalues(&inf));
    assert!(ev.iter().all(|e| e.is_nan()), "{ev:?}");
    // [[1, 1/2], [1/2, 1]] * 1e308: eigenvalues 1.5e308 and 5e307.
    let big = mat(&[&[1e308, 5e307], &[5e307, 1e308]]);
    let ev = linalg::sym_eigenvalues(&big);
    assert!((ev[0] / 1.5e308 - 1.0).abs() < 1e-14, "{ev:?}");
    assert!((ev[1] / 5e307 - 1.0).abs() < 1e-14, "{ev:?}");
    assert!((linalg::min_sym_eigenvalue(&big) / 5e307 - 1.0).abs() < 1e-14);
}
