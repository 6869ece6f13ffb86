//! The adversary in discrete time (issue 16): the exact recursion of the plant and the discrete
//! Luenberger observer, checked against closed forms (a scalar recursion, the error recursion
//! `e_{k+1} = (A + BK - LC) e_k - L v_k` re-run here from the stored noise samples, the running
//! cost as a geometric sum), the observer poles inside the unit disc and recovered as
//! eigenvalues (faer's QR algorithm, independent of the library), the default poles `mu^3`
//! (eigenvalues of the cubed closed loop), and `advobs simulate` / `advobs compare` on a discrete
//! file (exit codes, the time domain in text and JSON, the CSV's sample times).

use advobs::adversary::experiment::{self, ExperimentSpec, GainChoice, Setup};
use advobs::adversary::{
    Sampled, Scenario, SimulationError, SimulationSettings, place_observer, simulate_sampled,
    simulate_sampled_with_noise,
};
use advobs::lqr::lqr_for;
use advobs::{Mat, Vector};
use std::path::Path;
use std::process::{Command, Output};

mod common;

/// Eigenvalues by faer's QR algorithm (independent of the library's nalgebra Schur form).
fn eigenvalues(a: &Mat) -> Vec<(f64, f64)> {
    let fa = faer::Mat::<f64>::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)]);
    fa.eigenvalues()
        .expect("faer eigenvalues converge")
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// Largest distance from each of `want` to the nearest of `got` (both multisets of size n).
fn match_error(want: &[(f64, f64)], got: &[(f64, f64)]) -> f64 {
    assert_eq!(want.len(), got.len());
    let mut used = vec![false; got.len()];
    let mut worst = 0.0f64;
    for &w in want {
        let (j, d) = got
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, g)| (j, (w.0 - g.0).hypot(w.1 - g.1)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("one left");
        used[j] = true;
        worst = worst.max(d);
    }
    worst
}

fn scalar(v: f64) -> Mat {
    Mat::from_element(1, 1, v)
}

#[test]
fn scalar_recursion_has_the_closed_form() {
    // x_{k+1} = (a + b k) x_k, e_{k+1} = (a + b k - l) e_k without noise, e_0 = x_0.
    let (a, b, k, c, l, q, r, nw) = (1.1, 0.5, -0.8, 1.0, 0.4, 2.0, 0.3, 0.25);
    let (am, bm, km, cm, qm, rm, nm) = (
        scalar(a),
        scalar(b),
        scalar(k),
        scalar(c),
        scalar(q),
        scalar(r),
        scalar(nw),
    );
    let sc = Scenario {
        a: &am,
        b: &bm,
        k: &km,
        c: &cm,
        q: &qm,
        r: &rm,
    };
    let dt = 0.05;
    let sampled = Sampled {
        dt,
        cross: Some(&nm),
    };
    let x0 = Vector::from_vec(vec![1.5]);
    let tr =
        simulate_sampled_with_noise(&sc, &sampled, &scalar(l), &x0, 1.0, &|_| Vector::zeros(1))
            .expect("simulates");
    let m = a + b * k; // 0.7
    let mo = m - l * c; // 0.3
    let stage = q + 2.0 * nw * k + r * k * k;
    assert_eq!(tr.t.len(), 21, "N = 1 / 0.05 = 20 steps, 21 samples");
    assert!(tr.sampled);
    assert_eq!(tr.step, dt);
    for (i, &t) in tr.t.iter().enumerate() {
        let kf = i as i32;
        assert!((t - i as f64 * dt).abs() < 1e-15, "t_{i} = {t}");
        let x = 1.5 * m.powi(kf);
        let e = 1.5 * mo.powi(kf);
        let cost = stage * 1.5 * 1.5 * (1.0 - m.powi(2 * kf)) / (1.0 - m * m);
        assert!(
            (tr.x[i][0] - x).abs() <= 1e-14 * x.abs().max(1e-300),
            "x_{i}"
        );
        assert!(
            (tr.error[i][0] - e).abs() <= 1e-13 * (1.5 * m.powi(kf)),
            "e_{i}"
        );
        assert!((tr.x_hat[i][0] - (x - e)).abs() <= 1e-13, "xhat_{i}");
        assert!(
            (tr.cost[i] - cost).abs() <= 1e-13 * cost.abs().max(1.0),
            "J_{i}: {} vs {cost}",
            tr.cost[i]
        );
    }
}

/// A 3-state, 2-sensor discrete plant with a Schur-stable closed loop.
fn plant() -> (Mat, Mat, Mat, Mat, Mat, Mat) {
    let a = Mat::from_row_slice(3, 3, &[1.02, 0.1, 0.0, -0.05, 0.97, 0.08, 0.0, 0.02, 0.9]);
    let b = Mat::from_row_slice(3, 1, &[0.0, 0.05, 0.1]);
    let k = Mat::from_row_slice(1, 3, &[-1.2, -0.9, -0.4]);
    let c = Mat::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    (a, b, k, c, Mat::identity(3, 3) * 0.1, Mat::identity(1, 1))
}

#[test]
fn error_follows_the_error_recursion_with_the_sampled_noise() {
    let (a, b, k, c, q, r) = plant();
    let sc = Scenario {
        a: &a,
        b: &b,
        k: &k,
        c: &c,
        q: &q,
        r: &r,
    };
    let m = &a + &b * &k;
    let poles = [(0.6, 0.0), (0.6, 0.0), (0.3, 0.0)];
    let obs = place_observer(&m, &c, &poles).expect("observable");
    let l = &obs.gain;
    let settings = SimulationSettings {
        t_end: 3.0,
        seed: 7,
        ..SimulationSettings::default()
    };
    let sampled = Sampled {
        dt: 0.1,
        cross: None,
    };
    let x0 = Vector::from_vec(vec![1.0, -0.5, 0.25]);
    let tr = simulate_sampled(&sc, &sampled, l, &x0, &settings).expect("simulates");
    assert_eq!(tr.t.len(), 31);
    // The noise is the sampled sinusoid: v_k = n(k dt), nonzero.
    let noise =
        advobs::adversary::SinusoidNoise::from_settings(2, &settings.noise, 7).expect("noise");
    for (i, row) in tr.noise.iter().enumerate() {
        let v = noise.eval(i as f64 * 0.1);
        assert!((row[0] - v[0]).abs() < 1e-15 && (row[1] - v[1]).abs() < 1e-15);
    }
    assert!(tr.noise.iter().any(|v| v[0].abs() > 1e-3));
    // e_{k+1} = (M - LC) e_k - L v_k, re-run from e_0 = x_0.
    let mo = &m - l * &c;
    let mut e = x0.clone();
    let mut worst = 0.0f64;
    for i in 0..tr.t.len() {
        let got = Vector::from_vec(tr.error[i].clone());
        worst = worst.max((&got - &e).amax());
        let v = Vector::from_vec(tr.noise[i].clone());
        e = &mo * &e - l * v;
    }
    assert!(worst < 1e-13, "error recursion mismatch {worst:e}");
    // x_k = M^k x0 exactly.
    let mut x = x0.clone();
    for row in &tr.x {
        assert!((Vector::from_vec(row.clone()) - &x).amax() < 1e-14);
        x = &m * &x;
    }
}

#[test]
fn unstable_loops_are_refused_with_the_spectral_radius() {
    let (a, b, k, c, q, r) = plant();
    let sc = Scenario {
        a: &a,
        b: &b,
        k: &k,
        c: &c,
        q: &q,
        r: &r,
    };
    let sampled = Sampled {
        dt: 0.1,
        cross: None,
    };
    let x0 = Vector::from_vec(vec![1.0, 0.0, 0.0]);
    let s = SimulationSettings::default();
    // L = 0: the error dynamics are the closed loop itself (stable), fine.
    assert!(simulate_sampled(&sc, &sampled, &Mat::zeros(3, 2), &x0, &s).is_ok());
    // A huge L puts A + BK - LC outside the unit disc.
    let big = Mat::from_element(3, 2, 5.0);
    assert!(matches!(
        simulate_sampled(&sc, &sampled, &big, &x0, &s),
        Err(SimulationError::NotSchurStable {
            what: "A + BK - LC",
            spectral_radius
        }) if spectral_radius >= 1.0
    ));
    // K = 0: A alone has spectral radius > 1.
    let k0 = Mat::zeros(1, 3);
    let sc0 = Scenario { k: &k0, ..sc };
    assert!(matches!(
        simulate_sampled(&sc0, &sampled, &Mat::zeros(3, 2), &x0, &s),
        Err(SimulationError::NotSchurStable { what: "A + BK", .. })
    ));
}

#[test]
fn sampled_examples_place_repeated_poles_inside_the_disc_and_recover_them() {
    // ADMIRE sampled at dt = 0.05 with the paper's continuous poles mapped by z = exp(s dt)
    // (-2 is repeated: rank C allows it).
    let dt = 0.05;
    let p = common::example("admire").c2d(dt).expect("c2d");
    let want: Vec<f64> = advobs::paper::OBSERVER_POLES
        .iter()
        .map(|s| (s * dt).exp())
        .collect();
    let mapped = p
        .simulation
        .observer_poles
        .clone()
        .expect("c2d keeps the observer poles, mapped");
    for (z, w) in mapped.iter().zip(&want) {
        assert!((z - w).abs() < 1e-15 && *z > 0.0 && *z < 1.0);
    }
    let nominal = lqr_for(&p).expect("dlqr");
    let setup = Setup::resolve(&p, &nominal, &ExperimentSpec::default()).expect("setup");
    assert!(setup.time_domain.is_discrete());
    assert_eq!(setup.settings.dt, dt);
    let (record, run) = experiment::simulate_gain(&p, &setup, "K*", &GainChoice::nominal(&nominal))
        .expect("simulates");
    let cl = &p.a + &p.b * &nominal.k;
    let l = &run.observer.gain;
    let got = eigenvalues(&(&cl - l * &p.c));
    let requested: Vec<(f64, f64)> = want.iter().map(|&z| (z, 0.0)).collect();
    let err = match_error(&requested, &got);
    assert!(err < 1e-8, "placed poles recovered to {err:e}");
    assert!(got.iter().all(|z| z.0.hypot(z.1) < 1.0));
    assert!(record.status.is_certified(), "{:?}", record.notes);
    let rho = record
        .evidence
        .closed_loop_spectral_radius
        .expect("discrete");
    let rho_faer = eigenvalues(&cl)
        .iter()
        .map(|z| z.0.hypot(z.1))
        .fold(0.0, f64::max);
    assert!((rho - rho_faer).abs() < 1e-10 && rho < 1.0);
    // The running cost approaches x0' P x0 from below (P = M'PM + Q_K, a Stein equation);
    // after 20 / 0.05 = 400 samples of a loop with spectral radius rho the tail is rho^800.
    let ratio = record.evidence.cost_ratio;
    assert!(ratio <= 1.0 + 1e-12 && ratio > 0.999, "cost ratio {ratio}");
    assert_eq!(run.trajectory.t.len(), 401);
}

#[test]
fn default_observer_poles_are_the_cubes_of_the_closed_loop_eigenvalues() {
    // The intuitive example sampled: A + BK* has a complex pair; its cubes are the eigenvalues
    // of (A + BK*)^3, computed here by faer.
    let p = common::example("intuitive").c2d(0.1).expect("c2d");
    let p = p
        .with_simulation(Default::default())
        .expect("no [simulation]");
    let nominal = lqr_for(&p).expect("dlqr");
    let setup = Setup::resolve(&p, &nominal, &ExperimentSpec::default()).expect("setup");
    let cl = &p.a + &p.b * &nominal.k;
    let cubed = eigenvalues(&(&cl * &cl * &cl));
    assert!(
        match_error(&setup.poles, &cubed) < 1e-12,
        "{:?} vs {cubed:?}",
        setup.poles
    );
    assert!(setup.poles.iter().all(|z| z.0.hypot(z.1) < 1.0));
    assert!(setup.poles_source.contains("default"));
    // And they are the map z = exp(s dt) of 3 x the continuous-time closed-loop eigenvalues of
    // this discrete loop (s = ln(mu) / dt): |z| = |mu|^3.
    let mut moduli: Vec<f64> = setup.poles.iter().map(|z| z.0.hypot(z.1)).collect();
    let mut want: Vec<f64> = eigenvalues(&cl)
        .iter()
        .map(|z| z.0.hypot(z.1).powi(3))
        .collect();
    moduli.sort_by(f64::total_cmp);
    want.sort_by(f64::total_cmp);
    for (a, b) in moduli.iter().zip(&want) {
        assert!((a - b).abs() < 1e-12);
    }
    // A pole outside the unit disc is the caller's error.
    let spec = ExperimentSpec {
        observer_poles: Some(vec![(0.5, 0.0), (1.2, 0.0)]),
        ..ExperimentSpec::default()
    };
    let e = Setup::resolve(&p, &nominal, &spec).expect_err("outside the disc");
    assert!(e.is_input_error());
    assert!(e.to_string().contains("unit disc"), "{e}");
}

// ------------------------------------------------------------------------- CLI

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .output()
        .expect("cannot run the advobs binary")
}

fn fixture() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/discrete/valid.toml")
        .to_string_lossy()
        .into_owned()
}

#[test]
fn cli_simulate_on_a_discrete_file_says_the_time_domain() {
    let d = fixture();
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_string_lossy().into_owned();
    let out = run(&["simulate", &d, "--nominal", "--out", &o, "--t-end", "2"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("Discrete time (dt = 0.05)"), "{stdout}");
    assert!(stdout.contains("discrete Luenberger observer"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("simulation.json")).unwrap())
            .unwrap();
    assert_eq!(json["settings"]["time_domain"], "discrete");
    assert_eq!(json["settings"]["step"], 0.05);
    assert_eq!(json["settings"]["samples"], 41);
    assert_eq!(json["evidence"]["time_domain"], "discrete");
    assert!(
        json["evidence"]["closed_loop_spectral_radius"]
            .as_f64()
            .unwrap()
            < 1.0
    );
    // The CSV has one row per sample t = k dt.
    let csv = std::fs::read_to_string(dir.path().join("simulation.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 41);
    for (k, row) in rows.iter().enumerate() {
        let t: f64 = row.split(',').next().unwrap().parse().unwrap();
        assert!((t - k as f64 * 0.05).abs() < 1e-12, "row {k}: t = {t}");
    }
    assert!(dir.path().join("trajectories.svg").exists());
    // A pole outside the unit disc: exit 2, one line.
    let out = run(&[
        "simulate",
        &d,
        "--nominal",
        "--out",
        &o,
        "--observer-poles",
        "0.5,1.5",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("unit disc"), "{stderr}");
}

#[test]
fn cli_compare_on_a_discrete_file_runs_the_three_gains() {
    let d = fixture();
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_string_lossy().into_owned();
    let out = run(&[
        "compare",
        &d,
        "--out",
        &o,
        "--t-end",
        "5",
        "--p2-method",
        "gradient",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("Discrete time (dt = 0.05)"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["settings"]["time_domain"], "discrete");
    assert_eq!(json["runs"].as_array().unwrap().len(), 3);
}

#[test]
fn cli_discrete_file_with_observer_poles_outside_the_unit_disc_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap()
        + "[simulation]\nobserver_poles = [0.5, -1.0]\n";
    let f = dir.path().join("poles.toml");
    std::fs::write(&f, text).unwrap();
    let f = f.to_string_lossy().into_owned();
    let out = run(&["lqr", &f]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    for frag in [
        f.as_str(),
        "simulation.observer_poles",
        "pole 2 = -1.0",
        "unit disc",
    ] {
        assert!(stderr.contains(frag), "stderr lacks {frag:?}: {stderr}");
    }
    // Inside the disc (negative real poles are fine in discrete time): accepted.
    let text = std::fs::read_to_string(fixture()).unwrap()
        + "[simulation]\nobserver_poles = [0.5, -0.3]\n";
    std::fs::write(dir.path().join("ok.toml"), text).unwrap();
    let o = dir.path().join("out").to_string_lossy().into_owned();
    let ok = dir.path().join("ok.toml").to_string_lossy().into_owned();
    let out = run(&["simulate", &ok, "--nominal", "--out", &o, "--t-end", "1"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("[simulation] observer_poles"));
}
