//! Library support for interfaces (the Python package, issue 15): cancellation through
//! `design::Hooks::cancel`, problems built in memory with a named origin, LQR-only validation,
//! the default covariance and the experiment set-up's defaults.

use advobs::Mat;
use advobs::adversary::experiment::{DEFAULT_POLE_FACTOR, ExperimentSpec, Setup};
use advobs::design::{
    self, CancelToken, DesignError, DesignSpec, Hooks, Method, Objective, Status,
};
use advobs::lqr::lqr_for;
use advobs::model::{self, DesignDefaults, Problem};
use std::path::Path;
use std::time::{Duration, Instant};

fn load(name: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name);
    Problem::load(&path).expect("example file loads")
}

fn spec(objective: Objective, method: Method, lambda: f64, relative: bool) -> DesignSpec {
    DesignSpec {
        objective,
        method: Some(method),
        lambda: Some(lambda),
        relative,
        ..DesignSpec::default()
    }
}

fn run(
    p: &Problem,
    s: &DesignSpec,
    cancel: &CancelToken,
) -> Result<design::DesignResult, DesignError> {
    let nominal = lqr_for(p).unwrap();
    let hooks = Hooks {
        cancel: Some(cancel.clone()),
        ..Hooks::default()
    };
    design::solve_with(p, &nominal, s, hooks)
}

#[test]
fn a_cancelled_token_stops_every_method_before_it_starts() {
    let p = load("intuitive.toml");
    let token = CancelToken::new();
    token.cancel();
    for (o, m) in [
        (Objective::Trace, Method::Dual),
        (Objective::Trace, Method::Sdp),
        (Objective::TraceInverse, Method::Ccp),
        (Objective::TraceInverse, Method::Gradient),
    ] {
        let r = run(&p, &spec(o, m, 0.01, false), &token);
        assert_eq!(r.unwrap_err(), DesignError::Cancelled, "{m}");
    }
    // Bad parameters are still reported as such.
    let r = run(
        &p,
        &spec(Objective::Trace, Method::Dual, -1.0, false),
        &token,
    );
    assert!(r.unwrap_err().is_input_error());
}

#[test]
fn an_unset_token_changes_nothing() {
    let p = load("intuitive.toml");
    let s = spec(Objective::TraceInverse, Method::Ccp, 0.01, false);
    let a = run(&p, &s, &CancelToken::new()).unwrap();
    let b = design::solve(&p, &s).unwrap();
    assert_eq!(a.status, Status::Converged);
    assert_eq!(a.metrics.k, b.metrics.k);
}

#[test]
fn ccp_cancelled_mid_run_returns_its_best_feasible_iterate_promptly() {
    // Algorithm 2 on rand_n10 with a tolerance it cannot meet runs for minutes; cancel after
    // 0.5 s from another thread.
    let p = load("random/rand_n10.toml");
    let s = DesignSpec {
        delta: 1e-12,
        max_iterations: Some(10_000),
        ..spec(Objective::TraceInverse, Method::Ccp, 0.1, true)
    };
    let token = CancelToken::new();
    let t2 = token.clone();
    let canceller = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        t2.cancel();
        Instant::now()
    });
    let r = run(&p, &s, &token).unwrap();
    let cancelled_at = canceller.join().unwrap();
    let lag = cancelled_at.elapsed();
    assert_eq!(r.status, Status::Cancelled);
    assert!(!r.verdict().is_certified());
    assert!(
        r.notes.iter().any(|n| n.contains("cancelled")),
        "{:?}",
        r.notes
    );
    // The returned gain is feasible (recomputed slack) and no worse than K*.
    assert!(r.constraint_slack >= 0.0, "slack {}", r.constraint_slack);
    let h = r.history.as_ref().unwrap();
    let t = r.metrics.trace_weps_inv_vinv.unwrap();
    assert!(t >= h[0].t * (1.0 - 1e-12));
    // One interior-point iteration at n = 10 takes milliseconds; allow for a loaded machine.
    assert!(
        lag < Duration::from_secs(3),
        "stopped {lag:?} after the request"
    );
}

#[test]
fn gradient_cancelled_mid_run_returns_its_best_feasible_iterate_promptly() {
    // The gradient method on rand_n20 runs for seconds (several starts, thousands of
    // iterations); cancel after 0.3 s from another thread.
    let p = load("random/rand_n20.toml");
    let s = DesignSpec {
        max_iterations: Some(1_000_000),
        ..spec(Objective::TraceInverse, Method::Gradient, 0.1, true)
    };
    let token = CancelToken::new();
    let t2 = token.clone();
    let started = Instant::now();
    let canceller = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        t2.cancel();
        Instant::now()
    });
    let r = run(&p, &s, &token).unwrap();
    let cancelled_at = canceller.join().unwrap();
    if r.status != Status::Cancelled {
        // Finished before the request: only acceptable if it really was that fast.
        assert!(
            started.elapsed() < Duration::from_millis(300),
            "{:?}",
            r.status
        );
        return;
    }
    let lag = cancelled_at.elapsed();
    assert!(!r.verdict().is_certified());
    assert!(
        r.notes.iter().any(|n| n.contains("cancelled")),
        "{:?}",
        r.notes
    );
    // The returned gain is feasible (recomputed slack) and no worse than K* (the first record).
    assert!(r.constraint_slack >= 0.0, "slack {}", r.constraint_slack);
    let h = r.history.as_ref().unwrap();
    let t = r.metrics.trace_weps_inv_vinv.unwrap();
    assert!(t >= h[0].t * (1.0 - 1e-12));
    // The check is before every iteration (milliseconds at n = 20); the final boundary search and
    // the re-evaluation come on top. Allow for a loaded machine.
    assert!(
        lag < Duration::from_secs(3),
        "stopped {lag:?} after the request"
    );
}

#[test]
fn sdp_cancelled_mid_solve_is_an_error() {
    let p = load("random/rand_n20.toml");
    let s = spec(Objective::Trace, Method::Sdp, 0.1, true);
    let token = CancelToken::new();
    let t2 = token.clone();
    let canceller = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        t2.cancel();
    });
    let r = run(&p, &s, &token);
    canceller.join().unwrap();
    // Algorithm 1 at n = 20 takes ~0.2 s uncancelled; a cancelled one has nothing to return.
    match r {
        Err(DesignError::Cancelled) => {}
        Ok(r) => assert_eq!(r.status, Status::Converged, "finished before the cancel"),
        Err(e) => panic!("unexpected error {e}"),
    }
}

fn intuitive_matrices() -> (Mat, Mat, Mat, Mat, Mat, Mat) {
    (
        Mat::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        Mat::from_row_slice(2, 1, &[1.0, 1.0]),
        Mat::from_row_slice(1, 2, &[1.0, 0.0]),
        Mat::identity(2, 2) * 0.2,
        Mat::identity(1, 1),
        model::default_covariance(2),
    )
}

#[test]
fn new_in_names_its_origin_and_validates_like_a_file() {
    let (a, b, c, q, r, v) = intuitive_matrices();
    let p = Problem::new_in(
        "f()",
        None,
        a.clone(),
        b.clone(),
        c.clone(),
        q,
        r.clone(),
        v.clone(),
        DesignDefaults::default(),
    )
    .unwrap();
    assert_eq!(p.origin, "f()");
    assert_eq!(p.v, Mat::identity(2, 2));
    let bad_q = Mat::from_row_slice(2, 2, &[1.0, 0.3, 0.1, 1.0]);
    let e =
        Problem::new_in("f()", None, a, b, c, bad_q, r, v, DesignDefaults::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "f(): weights.Q: not symmetric: entry (1,2) = 0.3 but (2,1) = 0.1"
    );
}

#[test]
fn lqr_data_is_validated_with_the_files_messages() {
    let (a, b, _, q, r, _) = intuitive_matrices();
    let (q2, r2) = model::validate_lqr_data("g()", &a, &b, q.clone(), r.clone()).unwrap();
    assert_eq!((q2, r2), (q.clone(), r.clone()));
    let e = model::validate_lqr_data("g()", &a, &b, -q.clone(), r.clone()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("g(): weights.Q: not positive semidefinite"),
        "{e}"
    );
    let e = model::validate_lqr_data("g()", &a, &b, q.clone(), Mat::identity(2, 2)).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("g(): weights.R: wrong dimensions: expected 1 x 1"),
        "{e}"
    );
    let unstab = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let e = model::validate_lqr_data(
        "g()",
        &unstab,
        &Mat::from_row_slice(2, 1, &[0.0, 1.0]),
        q,
        r,
    )
    .unwrap_err();
    assert!(e.to_string().contains("is not stabilizable"), "{e}");
}

#[test]
fn experiment_setup_defaults() {
    // ADMIRE's file gives the paper's observer poles; the intuitive example gives none.
    let admire = load("admire.toml");
    let nominal = lqr_for(&admire).unwrap();
    let s = Setup::resolve(&admire, &nominal, &ExperimentSpec::default()).unwrap();
    let mut re: Vec<f64> = s.poles.iter().map(|p| p.0).collect();
    re.sort_by(f64::total_cmp);
    assert_eq!(re, vec![-15.0, -5.0, -2.0, -2.0, -1.0]);
    let p = load("intuitive.toml");
    let nominal = lqr_for(&p).unwrap();
    let s = Setup::resolve(&p, &nominal, &ExperimentSpec::default()).unwrap();
    // 3 x eig(A + BK*), with eig computed here by the 2 x 2 closed form.
    let m = &p.a + &p.b * &nominal.k;
    let (tr, det) = (m.trace(), m.determinant());
    let disc = tr * tr / 4.0 - det;
    assert!(disc < 0.0);
    let (re, im) = (tr / 2.0, (-disc).sqrt());
    for &(pr, pi) in &s.poles {
        assert!((pr - DEFAULT_POLE_FACTOR * re).abs() < 1e-12);
        assert!((pi.abs() - DEFAULT_POLE_FACTOR * im).abs() < 1e-12);
    }
    assert_eq!(s.x0.len(), 2);
    // Given values win; wrong counts are errors.
    let given = ExperimentSpec {
        observer_poles: Some(vec![(-1.0, 0.0), (-2.0, 0.0)]),
        x0: Some(vec![1.0, 2.0]),
        ..ExperimentSpec::default()
    };
    let s = Setup::resolve(&p, &nominal, &given).unwrap();
    assert_eq!(s.poles, vec![(-1.0, 0.0), (-2.0, 0.0)]);
    assert_eq!(s.x0.as_slice(), &[1.0, 2.0]);
    let one_pole = ExperimentSpec {
        observer_poles: Some(vec![(-1.0, 0.0)]),
        ..ExperimentSpec::default()
    };
    assert!(Setup::resolve(&p, &nominal, &one_pole).is_err());
    let short_x0 = ExperimentSpec {
        x0: Some(vec![1.0]),
        ..ExperimentSpec::default()
    };
    assert!(Setup::resolve(&p, &nominal, &short_x0).is_err());
}
