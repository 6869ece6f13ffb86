//! Regression tests from fuzzing (issue 8): every input that once crashed, hung or produced a
//! result contradicting its own claims is replayed through the same harness the fuzz targets
//! use (`fuzz/src/harness.rs`, included below), together with the seed inputs.
//!
//! Saved inputs: `tests/data/fuzz/problem_file/*` (raw problem-file bytes) and
//! `tests/data/fuzz/{solvers,sweep_bounds,discrete}/*` (those targets' byte encoding, see
//! `harness::decode_with`).
//! The tests below spell out what each found bug was, on the decoded matrices.

#[allow(dead_code, clippy::neg_cmp_op_on_partial_ord)]
#[path = "../fuzz/src/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

fn files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut out: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
        Err(_) => Vec::new(),
    };
    out.retain(|p| p.is_file() && p.extension().is_none_or(|e| e != "md" && e != "py"));
    out.sort();
    out
}

/// Run `f` on another thread with a deadline: a hang is a failure, not a stuck test run.
fn within<F: FnOnce() + Send + 'static>(what: &str, secs: u64, f: F) {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        f();
        let _ = tx.send(());
    });
    match rx.recv_timeout(Duration::from_secs(secs)) {
        Ok(()) => {}
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{what}: panicked"),
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{what}: still running after {secs} s"),
    }
}

fn replay(dirs: &[&str], target: fn(&[u8])) -> usize {
    let mut count = 0;
    for dir in dirs {
        for path in files(dir) {
            let data = std::fs::read(&path).expect("readable");
            within(&path.display().to_string(), 60, move || target(&data));
            count += 1;
        }
    }
    count
}

/// Every saved problem-file input (regressions and seeds) passes the harness.
#[test]
fn replay_problem_file_inputs() {
    let n = replay(
        &[
            "tests/data/fuzz/problem_file",
            "fuzz/seeds/problem_file",
            "examples",
        ],
        harness::problem_file,
    );
    assert!(n >= 3, "only {n} inputs found");
}

/// Every saved solver input (regressions and seeds) passes the harness.
#[test]
fn replay_solver_inputs() {
    let n = replay(
        &["tests/data/fuzz/solvers", "fuzz/seeds/solvers"],
        harness::solvers,
    );
    assert!(n >= 4, "only {n} inputs found");
}

/// Every saved `sweep_bounds` input (regressions and seeds) passes the harness.
#[test]
fn replay_sweep_bounds_inputs() {
    let n = replay(
        &["tests/data/fuzz/sweep_bounds", "fuzz/seeds/sweep_bounds"],
        harness::sweep_bounds,
    );
    assert!(n >= 3, "only {n} inputs found");
}

/// Every saved `discrete` input (regressions and seeds) passes the harness.
#[test]
fn replay_discrete_inputs() {
    let n = replay(
        &["tests/data/fuzz/discrete", "fuzz/seeds/discrete"],
        harness::discrete,
    );
    assert!(n >= 3, "only {n} inputs found");
}

/// Replay the local, uncommitted fuzz corpus (`fuzz/corpus/<target>`, grown by `cargo fuzz run`)
/// through the harness and list every input that fails, instead of stopping at the first as
/// libFuzzer does. By hand: `cargo test --release --test fuzz_regressions -- --ignored`.
#[test]
#[ignore = "needs a local fuzz corpus; minutes"]
fn replay_local_corpus() {
    let mut failed = Vec::new();
    let mut count = 0;
    for (dir, target) in [
        ("fuzz/corpus/solvers", harness::solvers as fn(&[u8])),
        ("fuzz/corpus/problem_file", harness::problem_file),
        ("fuzz/corpus/sweep_bounds", harness::sweep_bounds),
        ("fuzz/corpus/discrete", harness::discrete),
    ] {
        for path in files(dir) {
            let data = std::fs::read(&path).expect("readable");
            let (tx, rx) = mpsc::channel();
            std::thread::spawn(move || {
                target(&data);
                let _ = tx.send(());
            });
            count += 1;
            if rx.recv_timeout(Duration::from_secs(60)).is_err() {
                failed.push(path.display().to_string());
            }
        }
    }
    eprintln!("replayed {count} corpus inputs");
    assert!(
        failed.is_empty(),
        "{} failing inputs:\n{}",
        failed.len(),
        failed.join("\n")
    );
}

/// The decoder never reads past the data (it pads with zeros) and fixes the sizes from the
/// header byte.
#[test]
fn decoder_is_total() {
    for h in 0..=255u8 {
        let x = harness::decode(&[h]);
        let n = x.a.nrows();
        assert!((1..=5).contains(&n));
        assert_eq!(x.b.nrows(), n);
        assert_eq!(x.c.ncols(), n);
        assert_eq!(x.poles.len(), n);
    }
    let x = harness::decode(&[]);
    assert_eq!(x.a.shape(), (1, 1));
}

// ---------------------------------------------------------------------------------------------
// The bugs the fuzzer found, on the decoded inputs.

use advobs::Mat;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::design::{DesignError, DualSearchError};
use advobs::linalg::{self, LinalgError};
use advobs::model::Problem;

fn mat(rows: &[&[f64]]) -> Mat {
    let v: Vec<Vec<f64>> = rows.iter().map(|r| r.to_vec()).collect();
    linalg::dense::from_rows(&v).expect("rectangular")
}

/// `care` symmetrised a non-symmetric `Q` silently and claimed a residual of 4e-16 for an
/// equation that has no symmetric solution (found as `care_nonsymmetric_q`). Now a typed error.
#[test]
fn care_rejects_non_symmetric_q() {
    let a = mat(&[&[-8.0, 0.0], &[1.0, -0.125]]);
    let b = mat(&[&[-8.0], &[-8.0]]);
    let r = mat(&[&[0.5]]);
    let q = mat(&[&[0.5, -0.125], &[0.5, 0.5]]);
    match linalg::care(&a, &b, &q, &r) {
        Err(LinalgError::NotSymmetric { what, asymmetry }) => {
            assert_eq!(what, "Q");
            assert!(asymmetry > 0.1, "{asymmetry}");
        }
        other => panic!("expected NotSymmetric, got {other:?}"),
    }
    // Its symmetric part is solved, with a residual recomputed here.
    let qs = linalg::symmetrize(&q);
    let s = linalg::care(&a, &b, &qs, &r).expect("symmetric Q");
    let xa = &s.x * &a;
    let res = &xa + xa.transpose() - &s.x * &b * b.transpose() * &s.x / 0.5 + &qs;
    assert!(
        res.norm() < 1e-12 * (xa.norm() + qs.norm()),
        "{}",
        res.norm()
    );
}

/// A singular `R` (rank-deficient PSD) passed Cholesky on a rounding-level pivot, and the CARE
/// for a different `R` came back with a perfect-looking residual (`care_singular_r`). Now a typed
/// error naming `R`.
#[test]
fn care_rejects_singular_r() {
    let a = mat(&[&[1e-304, -5.25], &[-8.0, 3.9e-304]]);
    let b = mat(&[&[-8.0, 0.0], &[6.3e-226, -0.25]]);
    let q = Mat::from_element(2, 2, 0.5);
    for r in [Mat::from_element(2, 2, 0.5), Mat::from_element(2, 2, 2.0)] {
        match linalg::care(&a, &b, &q, &r) {
            Err(LinalgError::NotPositive { what, .. }) => assert_eq!(what, "R"),
            other => panic!("expected NotPositive for R, got {other:?}"),
        }
    }
    // The validation of problem files refuses it too.
    let e = Problem::new(
        None,
        a,
        b,
        mat(&[&[1.0, 0.0]]),
        q,
        Mat::from_element(2, 2, 0.5),
        Mat::identity(2, 2),
        Default::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("weights.R"), "{e}");
}

/// `spectral_norm` called nalgebra's SVD on `C'C = inf` (C = [4.2e298, 0]): "Singular value was
/// NaN" panic inside the dual search (`dual_ctc_overflow_svd`). Non-finite matrices now have
/// norm NaN / inf, and the search reports that it cannot run.
#[test]
fn dual_search_with_overflowing_c_is_an_error() {
    let nan = Mat::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
    assert!(linalg::spectral_norm(&nan).is_nan());
    let inf = Mat::from_row_slice(2, 2, &[1.0, f64::INFINITY, 0.0, 1.0]);
    assert_eq!(linalg::spectral_norm(&inf), f64::INFINITY);
    let p = Problem::new(
        None,
        mat(&[&[1.9e-319, 1.0], &[-1.0, 0.0]]),
        mat(&[&[1.046630859375, 0.0], &[0.0, 1.0]]),
        mat(&[&[4.185580496821357e298, 0.0]]),
        Mat::identity(2, 2) * 1e-16,
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        Default::default(),
    )
    .expect("finite entries: accepted");
    let nominal = advobs::lqr::lqr_for(&p).expect("LQR does not involve C");
    within("dual search", 60, move || {
        let r = trace_dual::solve(&p, &nominal, 1e-3, &DualSettings::default());
        assert!(matches!(r, Err(DesignError::DualSearch(_))), "{r:?}");
    });
}

/// `Q` subnormal (1.1e-321): the multiplier scale `||C'C|| / ||Q||` overflowed to inf and the
/// bracketing loop `s += 2` never passed `s_hi = inf` (`dual_bracket_hang`, a timeout). Now the
/// range is checked first.
#[test]
fn dual_search_with_subnormal_q_terminates() {
    let p = Problem::new(
        None,
        mat(&[&[-0.125]]),
        mat(&[&[-8.0]]),
        mat(&[&[-8.0], &[-0.125], &[-6.875]]),
        mat(&[&[1.117e-321]]),
        mat(&[&[56.0]]),
        mat(&[&[56.0]]),
        Default::default(),
    )
    .expect("valid");
    let nominal = advobs::lqr::lqr_for(&p).expect("LQR");
    within("dual search", 60, move || {
        let r = trace_dual::solve(&p, &nominal, 1.125, &DualSettings::default());
        match r {
            Err(DesignError::DualSearch(DualSearchError::RangeNotFinite { .. })) => {}
            other => panic!("expected a typed failure, got {other:?}"),
        }
    });
}

/// `lqr::lqr` returned `J* = -inf` for `V = -f64::MAX I` (`lqr_cost_overflow`): an `Ok` whose
/// cost is not a number. `V` is now checked and a non-finite cost is an error.
#[test]
fn lqr_rejects_a_non_finite_cost() {
    // P* = -a + sqrt(a^2 + q) = 2 for a = -1, q = 8, so J* = 2 V overflows for V = f64::MIN.
    let a = mat(&[&[-1.0]]);
    let b = mat(&[&[1.0]]);
    let q = mat(&[&[8.0]]);
    let r = mat(&[&[1.0]]);
    for v in [f64::MIN, f64::NAN, f64::INFINITY] {
        let e = advobs::lqr::lqr(&a, &b, &q, &r, &mat(&[&[v]])).unwrap_err();
        assert!(matches!(e, LinalgError::NonFinite { .. }), "{v}: {e}");
    }
}

/// The PBH test built `[A - lI, B]` with entries near 1e307 and subnormals: nalgebra's complex
/// SVD produced NaN and panicked (`pbh_huge_and_subnormal_entries`; also reachable from a
/// problem file, whose validation runs the PBH test). The pencil is now scaled and flushed.
#[test]
fn pbh_test_with_extreme_magnitudes() {
    use advobs::linalg::pbh;
    // ([[1, 1], [-1, tiny]], e1) * 1e307 is controllable (the rank test is relative to
    // ||[A, B]||, so B must be of the same size to count).
    let a = mat(&[&[1e307, 1e307], &[-1e307, 1e-320]]);
    let b = mat(&[&[1e307], &[0.0]]);
    let modes = pbh::uncontrollable_modes(&a, &b, pbh::DEFAULT_PBH_TOL).expect("no panic");
    assert!(modes.is_empty(), "{modes:?}");
    // diag(2e307, -1e-300) with B = 1e307 e1: the tiny stable mode is uncontrollable.
    let a = mat(&[&[2e307, 0.0], &[0.0, -1e-300]]);
    let modes = pbh::uncontrollable_modes(&a, &b, pbh::DEFAULT_PBH_TOL).expect("no panic");
    assert_eq!(modes.len(), 1, "{modes:?}");
    // Through a problem file: a typed answer, never a panic.
    let text = "[plant]\nA = [[1e307, 1e307], [-1e307, 1e-320]]\nB = [[1e307], [0.0]]\n\
                [adversary]\nC = [[1.0, 0.0]]\n[weights]\nQ = 1.0\nR = 1.0\nV = 1.0\n";
    let _ = Problem::from_toml_str(text, "huge.toml");
}

/// A quoted key holding a newline (`"\n" = ''`) made the unknown-key message two lines
/// (`unknown_key_with_newline`); messages are documented to be one line. The key is escaped.
#[test]
fn unknown_key_message_stays_one_line() {
    for text in [
        "\"\\n\" = ''",
        "[plant]\n\"A\\r\\nB\" = 1",
        "[\"we\\tights\"]\nQ = 1",
    ] {
        let e = Problem::from_toml_str(text, "keys.toml").unwrap_err();
        let msg = e.to_string();
        assert!(!msg.contains('\n') && !msg.contains('\r'), "{msg:?}");
        assert!(msg.contains("unknown key"), "{msg}");
        assert!(msg.contains("\\n") || msg.contains("\\t"), "{msg}");
    }
}

/// A pole near `f64::MAX` overflowed `U_1'(A - l I)` to infinity inside the observer placement
/// (`U_1` the complement of range C'), and nalgebra's SVD of the eigenvector equations panicked
/// ("Singular value was NaN") (`place_pole_overflow`). Now a typed error naming the overflow.
#[test]
fn place_with_a_pole_near_f64_max_is_an_error() {
    use advobs::adversary::place::{self, PlaceError};
    let a = mat(&[&[-5.5, -8.0], &[-5.5, -8.0]]);
    let b = mat(&[&[-5.5], &[f64::MAX]]);
    let c = mat(&[&[-8.0, -5.5]]);
    let poles = [(f64::MAX, -8.0), (f64::MAX, 8.0)];
    // (A, C) is observable: the overflow is met (this call used to panic).
    let r = place::place_observer(&a, &c, &poles);
    assert!(
        matches!(
            r,
            Err(PlaceError::Input(
                advobs::linalg::LinalgError::NonFinite { .. }
            ))
        ),
        "{r:?}"
    );
    // (A, B) is not controllable relative to ||B|| ~ 1e308: refused before that.
    let r = place::place(&a, &b, &poles);
    assert!(matches!(r, Err(PlaceError::Uncontrollable { .. })), "{r:?}");
}

/// The harness wrongly demanded a finite `max_pole_error` (`place_subnormal_pole_relative_error`):
/// placing the pole `5e-324` for `A = -6.875`, `B = [-8, -8, 5e-324]` achieves `-1.8e-15`, and
/// the documented relative error `|p - q| / |p|` really is beyond `f64::MAX`. An infinite error
/// is honest evidence (the CLI refuses a placement whose error exceeds its limit); only NaN or a
/// value the recomputed distances contradict would be a false claim.
#[test]
fn place_relative_error_of_a_subnormal_pole_is_infinite() {
    use advobs::adversary::place;
    let a = mat(&[&[-6.875]]);
    let b = mat(&[&[-8.0, -8.0, 5e-324]]);
    let pl = place::place(&a, &b, &[(5e-324, 0.0)]).expect("controllable");
    let (re, im) = pl.achieved_poles[0];
    assert!(re.abs() < 1e-13 && im == 0.0, "{:?}", pl.achieved_poles);
    assert_eq!(pl.max_pole_error, f64::INFINITY);
    // The closed loop A - B F has that eigenvalue (1 x 1: it is the matrix).
    let cl = &a - &b * &pl.gain;
    assert!((cl[(0, 0)] - re).abs() < 1e-15);
    // C = 5e-324 (3 x 1) does not observe A relative to ||A||: refused.
    let c = mat(&[&[5e-324], &[5e-324], &[5e-324]]);
    let r = place::place_observer(&a, &c, &[(5e-324, 0.0)]);
    assert!(
        matches!(r, Err(place::PlaceError::Unobservable { .. })),
        "{r:?}"
    );
}

/// Placing `-2.26e197` and `-8` for `A = [[5e-324, -8], [-8, -8]]`, `B = [0.5; 0.5]` gives a
/// closed loop with entries ~1e197; the unscaled Schur iteration of its eigenvalues overflowed
/// and the placement came back `Ok` with poles `(-1.1e197, NaN)` and `max_pole_error = NaN`
/// (`place_huge_closed_loop_nan_poles`). The eigenvalues are now computed on `M / max|M_ij|`.
#[test]
fn place_with_a_huge_pole_reports_finite_poles() {
    use advobs::adversary::place;
    let a = mat(&[&[5e-324, -8.0], &[-8.0, -8.0]]);
    let b = mat(&[&[0.5], &[0.5]]);
    let poles = [(-2.256706579972963e197, 0.0), (-8.0, 0.0)];
    let f = place::place(&a, &b, &poles).expect("controllable");
    let l = place::place_observer(&a, &b.transpose(), &poles).expect("observable");
    for (pl, cl) in [(&f, &a - &b * &f.gain), (&l, &a - &l.gain * b.transpose())] {
        let ev = &pl.achieved_poles;
        assert!(
            ev.iter().all(|z| z.0.is_finite() && z.1.is_finite()),
            "{ev:?}"
        );
        assert!(!pl.max_pole_error.is_nan());
        // The huge pole is placed to a relative 1e-12 (the -8 is lost in rounding at 1e197,
        // which max_pole_error reports); the sum of the poles is the trace of the closed loop.
        let big = ev.iter().map(|z| z.0).fold(f64::INFINITY, f64::min);
        assert!((big / poles[0].0 - 1.0).abs() < 1e-12, "{ev:?}");
        let sum: f64 = ev.iter().map(|z| z.0).sum();
        assert!((sum - cl.trace()).abs() <= 1e-12 * big.abs(), "{sum:e}");
        assert!(
            pl.max_pole_error > 1.0,
            "the pole -8 is not achieved: {pl:?}"
        );
    }
}

/// `zero_order_hold` copied its operands into the augmented generator without checking their
/// shapes: a `B` with the wrong number of rows panicked in nalgebra ("Unable to copy from a
/// matrix with a different shape"; the `discrete` target's first input,
/// `tests/data/fuzz/discrete/zoh_mismatched_shapes` is the single header byte 1: n = 2, m = 1,
/// every number zero, and the harness calls it with `B'`). A mismatch is now `None`.
#[test]
fn zero_order_hold_with_mismatched_shapes_is_none() {
    use advobs::model::zero_order_hold;
    let a = Mat::zeros(2, 2);
    let b = Mat::zeros(2, 1);
    let q = Mat::zeros(2, 2);
    let r = Mat::zeros(1, 1);
    let nw = Mat::zeros(2, 1);
    let bt = b.transpose();
    assert!(zero_order_hold(&a, &bt, &q, &r, &nw, 0.5).is_none());
    assert!(zero_order_hold(&a, &b, &r, &q, &nw, 0.5).is_none());
    assert!(zero_order_hold(&a, &b, &q, &r, &bt, 0.5).is_none());
    assert!(zero_order_hold(&b, &a, &q, &r, &nw, 0.5).is_none());
    // The fitting call: A = 0 gives A_d = I and B_d = h B; Q = R = 0 gives zero weights.
    let z = zero_order_hold(&a, &mat(&[&[1.0], &[2.0]]), &q, &r, &nw, 0.5).expect("shapes fit");
    assert_eq!(z.a, Mat::identity(2, 2));
    assert!((z.b - mat(&[&[0.5], &[1.0]])).norm() < 1e-15);
    assert_eq!(z.q.norm() + z.r.norm() + z.n.norm(), 0.0);
}

/// `nalgebra`'s matrix exponential unwraps the LU solve of its Padé denominator, and a fuzzed
/// zero-order hold made that solve fail: a panic (`tests/data/fuzz/discrete/zoh_exp_pade_panic`:
/// `A` 3x3 with entries up to 8, `B` with entries `-1.35e28` beside a subnormal `4.2e-312`,
/// `Q = R = 0`, `h = 0.125`). `linalg::expm` reports failure as `None`; here it succeeds, and the
/// samples satisfy the closed-form identity `A B_d = (A_d - I) B`.
#[test]
fn zero_order_hold_with_a_huge_b_does_not_panic() {
    use advobs::model::zero_order_hold;
    let col = |d: &[f64]| Mat::from_column_slice(3, 3, d);
    let a = col(&[
        1.678466796874954e-5,
        0.0,
        -8.0,
        0.2,
        -8.0,
        0.9,
        0.0,
        -8.0,
        0.1,
    ]);
    let big = -1.3476555094338099e28;
    let b = col(&[
        big,
        big,
        4.196725165877e-312,
        big,
        big,
        -8.0,
        big,
        big,
        -8.0,
    ]);
    let k = col(&[
        -8.0,
        1.9195608474074095e-307,
        -8.0,
        -4.875,
        -8.0,
        -8.0,
        -8.0,
        -8.0,
        0.0,
    ]);
    let zero = Mat::zeros(3, 3);
    for nw in [zero.clone(), k.transpose() * 0.125] {
        let z = zero_order_hold(&a, &b, &zero, &zero, &nw, 0.125).expect("a finite sample");
        let lhs = &a * &z.b;
        let rhs = (&z.a - Mat::identity(3, 3)) * &b;
        assert!(
            (&lhs - &rhs).norm() <= 1e-12 * rhs.norm(),
            "A B_d = (A_d - I) B"
        );
        assert!((&z.a - advobs::linalg::expm(&(&a * 0.125)).unwrap()).norm() <= 1e-12);
    }
}

/// The DARE's scaled residual read nalgebra's Frobenius norms, which square the entries: for a
/// solution ~1e-189 of the scaled problem every norm underflowed to 0, and a scale of 0 was
/// reported as residual 0 for an `X` off by 2.4e-4 (`tests/data/fuzz/discrete/
/// dare_residual_norm_underflow`: `A = -0.125`, `B = [1.3e-314, -8]`, `Q = 0`,
/// `R = 1.9e96 I`, `S = [64, 64]`). Closed form (`B'XB` and `A'XB` are below rounding against
/// `R` and `S`): `X = -S R^-1 S' / (1 - A^2)`. The solution is now that, or an error.
#[test]
fn dare_residual_does_not_underflow() {
    let a = mat(&[&[-0.125]]);
    let b = mat(&[&[1.2712547296e-314, -8.0]]);
    let q = mat(&[&[0.0]]);
    let r = Mat::identity(2, 2) * 1.922388332319045e96;
    let s = mat(&[&[64.0, 64.0]]);
    let want = -(2.0 * 64.0 * 64.0 / 1.922388332319045e96) / (1.0 - 0.125 * 0.125);
    if let Ok(d) = advobs::linalg::dare_cross(&a, &b, &q, &r, &s) {
        assert!(
            (d.x[(0, 0)] - want).abs() <= 1e-12 * want.abs(),
            "X = {}",
            d.x
        );
        let recomputed = advobs::linalg::dare::dare_residual(&a, &b, &q, &r, Some(&s), &d.x);
        assert!(
            recomputed <= 1e-12 && d.residual <= 1e-12,
            "{recomputed:e} {:e}",
            d.residual
        );
    }
}

/// nalgebra's real Schur form of the closed loop `[[-8, -17], [-1.2e-159, -8]]` of a fuzzed
/// single-input placement (`tests/data/fuzz/solvers/nalgebra_schur_trace`: `A = [[-8, -8],
/// [-2.4e-159, 1]]`, `B = [1; 1]`, both poles at -8) is not a similarity: `-8.0000041` twice on
/// its diagonal against the trace -16. `place` reported those as its achieved poles. Eigenvalues
/// that do not sum to the trace are now refused and the next method is tried; the achieved poles
/// are the true `-8 +- 1.4e-79`.
#[test]
fn placement_reports_poles_that_sum_to_the_trace() {
    let a = Mat::from_column_slice(
        2,
        2,
        &[-8.0, -2.416694499695712e-159, -8.0, 1.0000000000000002],
    );
    let b = mat(&[&[1.0000000000000002], &[1.0000000000000002]]);
    let p = advobs::adversary::place::place(&a, &b, &[(-8.0, 0.0), (-8.0, 0.0)]).expect("place");
    for pole in &p.achieved_poles {
        assert!(
            (pole.0 + 8.0).abs() <= 1e-9 && pole.1.abs() <= 1e-9,
            "{:?}",
            p.achieved_poles
        );
    }
}

/// A harness false positive of the `solvers` target (`dual_stiff_closed_loop_excess`), kept so
/// the gate that fixed it stays: `A = [[0, 1], [-1, 0]]`, `B = [[1, 0], [3.2e-319, 4.2e-314]]`,
/// `C = [-8, -8]`, `Q = 7.48e20 I`, `R = V = I / 2`, `lambda = 0.5`. The design converges with
/// excess `lambda` (Lemma 1's identity, no cancellation), but the closed loop is stiff
/// (eigenvalues near `-3.9e10` and `-1`) and `J* = 3.7e20`, so the harness's recomputation
/// `tr(P_K V) - J*` was off by `8e14` (2e-6 of `J*`, rounding amplified by the Lyapunov
/// operator's condition), which is more than the `1e-6 J*` it allowed. The harness now asserts
/// the recomputed excess only where the Lyapunov operator's condition estimate is at most 1e8.
#[test]
fn dual_search_on_a_stiff_closed_loop() {
    let p = Problem::new(
        None,
        mat(&[&[0.0, 1.0], &[-1.0, 0.0]]),
        mat(&[&[1.0, 0.0], &[3.22837e-319, 4.2440238657e-314]]),
        mat(&[&[-8.0, -8.0]]),
        Mat::identity(2, 2) * 7.477699038443665e20,
        Mat::identity(2, 2) * 0.5,
        Mat::identity(2, 2) * 0.5,
        Default::default(),
    )
    .expect("valid");
    let nominal = advobs::lqr::lqr_for(&p).expect("LQR");
    assert!(nominal.cost > 1e20, "J* = {}", nominal.cost);
    let d = trace_dual::solve(&p, &nominal, 0.5, &DualSettings::default()).expect("design");
    assert_eq!(d.status, advobs::design::Status::Converged);
    // Lemma 1's excess in the primal form (the search uses the dual one): a second method.
    let k = &d.metrics.k;
    let m = &p.a + &p.b * k;
    let kt = k - &nominal.k;
    let pt = linalg::lyap_adjoint(&m, &linalg::symmetrize(&(kt.transpose() * &p.r * &kt)))
        .expect("stable closed loop");
    let excess = (&pt.x * &p.v).trace();
    assert!(excess <= 0.5 * (1.0 + 1e-3), "excess {excess}");
    // The closed loop is stiff: that is what made tr(P_K V) - J* inaccurate.
    let ev = linalg::closed_loop_eigenvalues(&m).expect("eigenvalues");
    let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), e| {
        (lo.min(e.0.abs()), hi.max(e.0.abs()))
    });
    assert!(hi / lo > 1e9, "eigenvalues {ev:?}");
}

/// `nonempty_subsets(p, p, _)` lists every subset but the empty and the full one: `2^p - 2`
/// (a harness assertion expected `2^p - 1` and failed on the first one-sensor input of the
/// `sweep_bounds` target, `tests/data/fuzz/sweep_bounds/one_sensor_no_subsets`).
#[test]
fn nonempty_subsets_count() {
    for p in 1..=5usize {
        let s = advobs::bounds::nonempty_subsets(p, p, 64).expect("small");
        assert_eq!(s.len(), (1 << p) - 2, "p = {p}");
        assert!(s.iter().all(|r| !r.is_empty() && r.len() < p));
    }
}

/// `zero_order_hold` refused `||F|| h > 1e30` by `f.norm() * h <= 1e30`, which a negative `h`
/// always passes: for `A = [[-5.5e303, 2], [-2, 0.5]]`, `B = [0.5; 0.5]` and
/// `h = -1.86e-184` (`||F|| |h| ~ 1e120`) nalgebra's matrix exponential squared for minutes
/// (`zoh_negative_step_hang`, a timeout of the `discrete` target). A step that is not finite
/// and nonnegative is now `None` (`Problem::c2d` already refused it).
#[test]
fn zero_order_hold_with_a_negative_step_is_none() {
    use advobs::model::zero_order_hold;
    within("zero_order_hold", 10, || {
        let a = mat(&[&[-5.486124068793689e303, 2.0], &[-2.0, 0.5]]);
        let b = mat(&[&[0.5], &[0.5]]);
        let q = Mat::identity(2, 2) * -0.125;
        let r = mat(&[&[0.0]]);
        let nw = Mat::zeros(2, 1);
        assert!(zero_order_hold(&a, &b, &q, &r, &nw, -1.8568942594622377e-184).is_none());
        let i = Mat::identity(2, 2);
        for h in [-0.5, f64::NAN, f64::NEG_INFINITY, f64::INFINITY] {
            assert!(zero_order_hold(&i, &b, &q, &r, &nw, h).is_none(), "h = {h}");
        }
        // h = 0: e^0 = I, no integral.
        let z = zero_order_hold(&i, &b, &q, &r, &nw, 0.0).expect("h = 0");
        assert_eq!(z.a, i);
        assert_eq!(z.b.norm(), 0.0);
    });
}

/// The PBH test's symmetric path (used for a symmetric `A`) formed `G_N R^-1` from
/// `G = U'B` with entries near `f64::MAX`: it overflowed to NaN and nalgebra's SVD panicked
/// ("Singular value was NaN") inside `place_observer` for `A = [[9.1e-310, -8], [-8, -8]]`,
/// `C = [-f64::MAX, -f64::MAX]` (`pbh_symmetric_near_block_overflow`, the `solvers` target).
/// A non-finite near block is now a typed error, and the placement fails with it.
#[test]
fn pbh_symmetric_path_with_overflowing_input_is_an_error() {
    use advobs::linalg::pbh;
    let a = mat(&[&[9.12627949778344e-310, -8.0], &[-8.0, -8.0]]);
    let ct = mat(&[&[-f64::MAX], &[-f64::MAX]]);
    within("PBH", 10, move || {
        let _ = pbh::uncontrollable_modes(&a, &ct, pbh::DEFAULT_PBH_TOL);
        let c = ct.transpose();
        let poles = [(-f64::MAX, 0.0), (-f64::MAX, 0.0)];
        assert!(advobs::adversary::place::place_observer(&a, &c, &poles).is_err());
    });
}

/// `lambda_grid(min, max, points, true)` started at `exp(ln(min))`, which is not `min` in
/// floating point: `--lambda-min 0.01 --log` swept `lambda = 0.010000000000000004` first (the
/// `sweep_bounds` target's check that the grid starts at `min`, on the seed
/// `lambda_grid_log_first_point`: min 0.01, max 0.5, 4 points). Both ends are now exact.
#[test]
fn lambda_grid_ends_are_exact() {
    assert_ne!((0.01f64).ln().exp(), 0.01);
    for (min, max) in [(0.01, 0.5), (1e-3, 1.0), (0.3, 7.0)] {
        for log in [true, false] {
            let g = advobs::sweep::lambda_grid(min, max, 4, log);
            assert_eq!(g.len(), 4);
            assert_eq!(g[0], min, "{g:?}");
            assert_eq!(g[3], max, "{g:?}");
            assert!(g.windows(2).all(|w| w[0] < w[1]), "{g:?}");
        }
    }
}

/// A harness false positive of the `solvers` target (`dual_excess_rounding_floor`):
/// `A = [[7.1e-304, -8, -8], [-7.75, -8, -8], [-8, -8, 5.4e-312]]`,
/// `B = [[-8, -8], [-8, -8], [-7.875, -8]]`, `C = [[6.375, 5.125, 5.125], [5.125, 5.125, 5.125]]`,
/// `Q = V = 5.125 I`, `R = 5.125 I`, `lambda = 1e-9` against `J* = 9.6e4` (the harness's cap of
/// 20 iterations, after which Brent's method finishes). The converged design's excess is
/// `1.0000047e-9`, 4.7e-15 above lambda: within the design's own rule
/// (`1e-7 max(lambda, 1e-12 J*)`, the rounding floor of an excess against `J*`), not within the
/// `1e-6 lambda` the harness allowed; the harness now uses the same floor.
#[test]
fn dual_search_excess_at_the_rounding_floor() {
    let c = 5.125;
    let p = Problem::new(
        None,
        mat(&[
            &[7.119367177747065e-304, -8.0, -8.0],
            &[-7.75, -8.0, -8.0],
            &[-8.0, -8.0, 5.41108926696e-312],
        ]),
        mat(&[&[-8.0, -8.0], &[-8.0, -8.0], &[-7.875, -8.0]]),
        mat(&[&[6.375, c, c], &[c, c, c]]),
        Mat::identity(3, 3) * c,
        Mat::identity(2, 2) * c,
        Mat::identity(3, 3) * c,
        Default::default(),
    )
    .expect("valid");
    let nominal = advobs::lqr::lqr_for(&p).expect("LQR");
    let settings = DualSettings {
        max_iterations: 20,
        ..DualSettings::default()
    };
    let lambda = 1e-9;
    let d = trace_dual::solve(&p, &nominal, lambda, &settings).expect("design");
    let floor = 1e-7 * lambda.max(1e-12 * nominal.cost);
    // Lemma 1's excess in the primal form, a second method (the search uses the dual form).
    let k = &d.metrics.k;
    let m = &p.a + &p.b * k;
    let kt = k - &nominal.k;
    let pt = linalg::lyap_adjoint(&m, &linalg::symmetrize(&(kt.transpose() * &p.r * &kt)))
        .expect("stable closed loop");
    let excess = (&pt.x * &p.v).trace();
    if d.status == advobs::design::Status::Converged {
        assert!(
            excess <= lambda + 10.0 * floor,
            "excess {excess:e}, floor {floor:e}"
        );
    }
    assert!(
        (excess - d.metrics.lq_excess).abs() <= 1e-9 * excess,
        "{excess:e}"
    );
}

/// Lemma 1's `f(lambda) = (c lambda + sqrt(c^2 lambda^2 + q lambda)) / q` squared its terms:
/// for `A = Q = R = V = 1e-150`, `B = -5.375`, `C = [-8; 1e-150; 1e-150]` and
/// `lambda = 8 J* = 1.5e-300` (`q = 9.3e-302`) both squares underflowed to 0, `f` came out 8
/// instead of 16.9, and Theorem 2.1's lower bound on `tr(W V)` twice too high: a converged
/// design "beat" it (`theorem2_bound_underflow`, the `solvers` target). The root is now a hypot
/// of unsquared terms.
#[test]
fn lemma1_f_without_underflow() {
    let tiny = 1e-150;
    let p = Problem::new(
        None,
        mat(&[&[tiny]]),
        mat(&[&[-5.375]]),
        mat(&[&[-8.0], &[tiny], &[tiny]]),
        mat(&[&[tiny]]),
        mat(&[&[tiny]]),
        mat(&[&[tiny]]),
        Default::default(),
    )
    .expect("valid");
    let nominal = advobs::lqr::lqr_for(&p).expect("LQR");
    let b = advobs::bounds::Bounds::new(&p, &nominal, tiny).expect("bounds");
    let lambda = 8.0 * nominal.cost;
    assert!(lambda < 1e-299, "{lambda:e}");
    // f is homogeneous of degree 0 in (lambda, q): evaluate it with both scaled by 1e300.
    let c = b.norm_zstar * b.norm_vinv * b.norm_b;
    let (ls, qs) = (lambda * 1e300, b.min_eig_zstar * b.min_eig_r * 1e300);
    let f = (c * ls + ((c * ls).powi(2) + qs * ls).sqrt()) / qs;
    assert!(
        (b.f(lambda) - f).abs() <= 1e-12 * f,
        "f = {} vs {f}",
        b.f(lambda)
    );
    // The designed gain respects Theorem 2.1 at its lambda.
    let d = trace_dual::solve(&p, &nominal, lambda, &DualSettings::default()).expect("design");
    let lb = b.trace_lower_bound(lambda);
    assert!(
        d.metrics.trace_wv >= lb * (1.0 - 1e-9),
        "{:e} < {lb:e}",
        d.metrics.trace_wv
    );
}

/// Lemma 1d's `f_s = sqrt(lambda / (lambda_min(V) lambda_min(R^)))` formed the product of the
/// two weights, which overflowed (`discrete/lemma1_weight_product_overflow`, the `discrete`
/// target): for the discrete plant (`dt = 1`)
/// `A = [[1.03e-305, 1000, -8, 5.75], [5.75, 5.75, 5.75, -7.625], [-2.3e-156, 1, 1, 1],
/// [1, 1, 1, 1]]`, `B = [1; 5.75; 5.75; 5.75]`, `C = [[-7.625, -2.3e-156, 1, 1], [1, 1, 1, 1],
/// [1, 1, 1, 1]]`, `Q = I`, `R = 1e150`, `V = 1e150 I` and `lambda = 8 J* = 4.4e307`,
/// `lambda_min(V) lambda_min(R + B'P*B) = 1e150 * 1.8e158 = inf`, so `f_s = 0` and `f = 0`:
/// Theorem 2d's bound read `J_1 >= tr(W^0 V) = 1.58e161`, which the converged design
/// (`||K - K*|| = 0.2`, `tr(W V) = 1.30e159`) "beat". A library bug in `Bounds::f` (also
/// `lambda_min(Z*) lambda_min(R^)` overflowed); the products are now of square roots.
#[test]
fn lemma1d_f_with_overflowing_weight_products() {
    use advobs::model::TimeDomain;
    let e = 1.0000000000000002;
    let plant = |v: f64| {
        Problem::new(
            None,
            mat(&[
                &[1.0324342703473414e-305, 1000.0, -8.0, 5.75],
                &[5.75, 5.75, 5.75, -7.625],
                &[-2.303311108164745e-156, e, e, e],
                &[e, e, e, e],
            ]),
            mat(&[&[e], &[5.75], &[5.75], &[5.75]]),
            mat(&[
                &[-7.625, -2.303311108164745e-156, e, e],
                &[e, e, e, e],
                &[e, e, e, e],
            ]),
            Mat::identity(4, 4) * e,
            mat(&[&[1e150]]),
            Mat::identity(4, 4) * v,
            Default::default(),
        )
        .expect("valid")
        .with_time_domain(TimeDomain::Discrete { dt: 1.0 }, None)
        .expect("a valid discrete plant")
    };
    let p = plant(1e150);
    let nominal = advobs::lqr::lqr_for(&p).expect("DLQR");
    let b = advobs::bounds::Bounds::new(&p, &nominal, 1e-3).expect("bounds");
    let lambda = 8.0 * nominal.cost;
    assert!(lambda > 1e307, "{lambda:e}");
    // Second method: V -> t V scales Z*, J* and lambda by t and V^-1 by 1/t, so f(8 J*) is the
    // same for V = I, where no product overflows.
    let p1 = plant(1.0);
    let nominal1 = advobs::lqr::lqr_for(&p1).expect("DLQR");
    let b1 = advobs::bounds::Bounds::new(&p1, &nominal1, 1e-3).expect("bounds");
    let f1 = b1.f(8.0 * nominal1.cost);
    let f = b.f(lambda);
    assert!((f1 - 0.4941).abs() < 1e-4, "f = {f1} at V = I");
    assert!((f - f1).abs() <= 1e-9 * f1, "f = {f:e} vs {f1:e} at V = I");
    // The design is within Lemma 1d's radius and above Theorem 2d's bound.
    let settings = DualSettings {
        max_iterations: 10,
        ..DualSettings::default()
    };
    let d = advobs::design::discrete::solve_dual(&p, &nominal, lambda, &settings).expect("design");
    assert_eq!(d.status, advobs::design::Status::Converged);
    let dk = linalg::spectral_norm(&(&d.metrics.k - &nominal.k));
    assert!(dk <= f, "||K - K*|| = {dk} > f = {f}");
    let lb = b.trace_lower_bound(lambda);
    assert!(
        lb < b.j1_0 && d.metrics.trace_wv >= lb,
        "{:e} < {lb:e}",
        d.metrics.trace_wv
    );
}

/// `dare_cross` returned `Ok` with a non-finite solution (`dare_cross_nonfinite_solution`, the
/// `discrete` target): `A = [[1.1, 0.2, 0], [0, 0.9, 0.1], [0, 0, 1.5]]` (unstable mode 1.5
/// reached only through `B[2][1] = 7.5e-155`), `B = [[1, 0], [0, 0], [0, 7.5e-155]]`,
/// `Q = R = -8 I` and the cross weight `S = -8 K'` with `K = [[3.2e-319, -8, -8], [0, 0, 0]]`.
/// A solution is finite or an error.
#[test]
fn dare_cross_with_a_nearly_uncontrollable_unstable_mode_is_finite_or_an_error() {
    let a = mat(&[&[1.1, 0.2, 0.0], &[0.0, 0.9, 0.1], &[0.0, 0.0, 1.5]]);
    let b = mat(&[&[1.0, 0.0], &[0.0, 0.0], &[0.0, 7.458340731200207e-155]]);
    let q = Mat::identity(3, 3) * -8.0;
    let r = Mat::identity(2, 2) * -8.0;
    let k = mat(&[&[3.22837e-319, -8.0, -8.0], &[0.0, 0.0, 0.0]]);
    let s = k.transpose() * -8.0;
    within("dare_cross", 10, move || {
        if let Ok(d) = advobs::linalg::dare_cross(&a, &b, &q, &r, &s) {
            assert!(
                advobs::linalg::is_finite(&d.x) && advobs::linalg::is_finite(&d.gain),
                "X = {}, gain = {}",
                d.x,
                d.gain
            );
        }
    });
}

/// A harness false positive of the `solvers` target (`dual_excess_care_conditioning`): for
/// `A` (4 x 4, entries -8..1 and subnormals), `B` with a 1e6 entry, `C` with 1e12 entries,
/// `Q = 4e24 11' + 1e12 I` (cond ~1.6e13), `R = V = 1e12 I`, the harness recomputed a
/// converged dual design's excess as `tr(P_K V) - J*` = 7.0775099e25 against lambda =
/// 7.0774889e25. A 60-digit Newton–Kleinman solution (mpmath, started from the design's gain)
/// gives `J* = 8.84697930380699e24`: the CARE's `J*` (8.846861e24) is off by 1.3e-5, which the
/// recomputation inherits, while the true excess of the design's gain, 7.0774931e25, is within
/// the harness's slack `1e-6 (lambda + J*)`. The harness now skips the subtracted check when
/// the first-order bound on `J*`'s error (`harness::care_cost_error`) exceeds a tenth of the
/// slack; here the bound must cover the actual error.
#[test]
fn care_cost_error_bound_covers_an_ill_conditioned_cost() {
    let col = |d: &[f64], r: usize, c: usize| Mat::from_column_slice(r, c, d);
    let a = col(
        &[
            -5.375,
            1.385686295048365e-309,
            -8.0,
            0.0,
            0.0,
            -8.0,
            3.22837e-319,
            0.0,
            1.0,
            -8.0,
            -7.25,
            1.0,
            0.0,
            -8.0,
            -8.0,
            0.0,
        ],
        4,
        4,
    );
    let b = col(
        &[
            -8.0,
            2.7516420536594796e-135,
            3.22837e-319,
            -2.0000000000001137,
            1e6,
            0.0,
            -6.0,
            1.4912109375,
            1.257546e-317,
            -8.0,
            1.0,
            -8.0,
        ],
        4,
        3,
    );
    let c = col(
        &[
            1.26e-321,
            -1.4664329504408496e-238,
            3.22837e-319,
            1e12,
            3.2347e-319,
            1e12,
            1.940219506e-314,
            1e12,
        ],
        2,
        4,
    );
    let q = Mat::from_element(4, 4, 4e24) + Mat::identity(4, 4) * 1e12;
    let r = Mat::identity(3, 3) * 1e12;
    let v = Mat::identity(4, 4) * 1e12;
    let p = advobs::model::Problem::new(None, a, b, c, q, r, v, Default::default()).unwrap();
    let nominal = advobs::lqr::lqr_for(&p).unwrap();
    let j_star_60_digits = 8.846_979_303_806_991e24;
    let actual = (nominal.cost - j_star_60_digits).abs();
    let bound = harness::care_cost_error(&p, &nominal);
    assert!(
        actual > 1e-6 * j_star_60_digits,
        "J* error {actual:e} (no longer inexact?)"
    );
    assert!(bound >= actual, "bound {bound:e} < actual error {actual:e}");
}

/// `dare_cross` returned a gain that is not `(R + B'XB)^-1 (B'XA + S')` for its own `X`
/// (`discrete/dare_cross_indefinite_weight`): `A = [[-2.3e-156, 1], [1, 1]]`, `B = [1; 1]`,
/// `Q = I`, `R = 1`, `S = [1; 1]`, so that `[Q S; S' R]` is indefinite. Its `X =
/// [[1, -1], [-1, 4e-16]]` makes `R + B'XB = 1 - 1 - 1 + 1 + 4e-16` vanish to rounding, and the
/// gain `[0.5, 1]` was the quotient of two rounding errors (the recomputation gave `[0, 1]`).
/// A solution whose `R + B'XB` is singular to working precision is now an error.
#[test]
fn dare_cross_with_singular_r_plus_bxb_is_an_error() {
    let one = 1.0000000000000002;
    let a = mat(&[&[-2.303133705866458e-156, one], &[one, one]]);
    let b = mat(&[&[one], &[one]]);
    let q = Mat::identity(2, 2) * one;
    let r = mat(&[&[one]]);
    let s = b.clone();
    match linalg::dare_cross(&a, &b, &q, &r, &s) {
        Ok(d) => {
            // Only a gain consistent with its solution may come back.
            let rx = &r + b.transpose() * &d.x * &b;
            let g = rx.clone().try_inverse().expect("nonsingular")
                * (b.transpose() * &d.x * &a + s.transpose());
            assert!(
                (&g - &d.gain).norm() <= 1e-10 * g.norm(),
                "gain {} vs {g}",
                d.gain
            );
        }
        Err(e) => assert!(e.to_string().contains("R + B'XB is singular"), "{e}"),
    }
}

/// A harness false positive of the `discrete` target (`tests/data/fuzz/discrete/
/// psd_check_cross_norm_underflow`: `A = -0.125`, `B = -0.5`, `Q = 3.2e-319`, `R = 3.2e-319`,
/// `h = 1e-3`, cross weight `N = 4.8e-302`): the harness took `||N||_F = 0` (the norm squares
/// the entries) for `N = 0` and asserted `R_d >= 0` for a weight that is indefinite; the sample
/// `R_d = -2.4e-308` is right. Without the cross weight the samples of these subnormal weights
/// are PSD and of the size `R h`, to the subnormal range's resolution.
#[test]
fn zero_order_hold_of_subnormal_weights_stays_psd() {
    use advobs::model::zero_order_hold;
    let z = zero_order_hold(
        &mat(&[&[-0.125]]),
        &mat(&[&[-0.5]]),
        &mat(&[&[3.22526e-319]]),
        &mat(&[&[3.22837e-319]]),
        &mat(&[&[0.0]]),
        1e-3,
    )
    .expect("a finite sample");
    assert!(
        z.r[(0, 0)] >= 0.0 && z.q[(0, 0)] >= 0.0,
        "Q_d = {}, R_d = {}",
        z.q,
        z.r
    );
    assert!(z.r[(0, 0)] <= 1e-300, "R_d = {}", z.r);
}
