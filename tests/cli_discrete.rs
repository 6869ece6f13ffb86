//! The CLI contract for discrete-time problems (issue 16): every bad-input rule of `[plant] dt`,
//! `[weights] N`, discrete stabilizability and `c2d` exits with code 2 and one line naming the
//! file and the key; valid discrete files print their time domain.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/discrete")
        .join(name)
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .output()
        .expect("cannot run the advobs binary")
}

/// Assert exit code 2, no panic, one line on stderr containing every fragment.
fn exit2(args: &[&str], fragments: &[&str]) -> String {
    let out = run(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: expected exit code 2\nstderr: {stderr}\nstdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(!stderr.contains("panicked"), "{args:?}: panic: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
    for f in fragments {
        assert!(stderr.contains(f), "{args:?}: stderr lacks {f:?}: {stderr}");
    }
    stderr
}

fn lqr_rejects(name: &str, fragments: &[&str]) {
    let path = fixture(name);
    let p = path.to_string_lossy().into_owned();
    let e = exit2(&["lqr", &p], fragments);
    assert!(e.contains(&p), "{name}: stderr does not name the file: {e}");
}

#[test]
fn dt_zero_negative_infinite_or_not_a_number_is_an_input_error() {
    lqr_rejects(
        "dt_zero.toml",
        &["plant.dt", "must be positive and finite", "got 0"],
    );
    lqr_rejects(
        "dt_negative.toml",
        &["plant.dt", "must be positive and finite", "-0.1"],
    );
    lqr_rejects(
        "dt_infinite.toml",
        &["plant.dt", "must be positive and finite", "inf"],
    );
    lqr_rejects("dt_string.toml", &["plant.dt", "expected a number"]);
}

#[test]
fn uncontrollable_mode_outside_the_unit_disc_is_an_input_error() {
    lqr_rejects(
        "not_schur_stabilizable.toml",
        &[
            "plant.A, plant.B",
            "discrete-time (A, B) is not stabilizable",
            "eigenvalue 1.5",
        ],
    );
}

#[test]
fn uncontrollable_mode_inside_the_unit_disc_is_stabilizable() {
    // Eigenvalue 0.5 is uncontrollable: unstable in continuous time, stable in discrete time.
    let out = run(&[
        "lqr",
        &fixture("stable_uncontrollable.toml").to_string_lossy(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("stabilizable but not controllable"),
        "{stderr}"
    );
}

#[test]
fn cross_weight_of_the_wrong_shape_or_indefinite_is_an_input_error() {
    lqr_rejects(
        "cross_shape.toml",
        &["weights.N", "expected 2 x 1", "got 1 x 2"],
    );
    lqr_rejects(
        "cross_not_psd.toml",
        &[
            "weights.N",
            "[[Q, N], [N', R]] is not positive semidefinite",
        ],
    );
}

#[test]
fn lqr_on_a_discrete_file_prints_the_dare_solution_and_its_time_domain() {
    let path = fixture("valid.toml");
    let out = run(&["lqr", &path.to_string_lossy()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    for f in [
        "Nominal DLQR design for sampled",
        "discrete time, dt = 0.05",
        "P (2x2):",
        "DARE residual",
        "spectral radius of A + BK",
        "Status: certified",
    ] {
        assert!(stdout.contains(f), "lacks {f:?}:\n{stdout}");
    }
    let out = run(&["lqr", &path.to_string_lossy(), "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["time_domain"], "discrete");
    assert_eq!(v["dt"], 0.05);
    let rho = v["evidence"]["spectral_radius"].as_f64().unwrap();
    assert!(rho < 1.0 && rho > 0.9, "{rho}");
    // P is the DARE solution: A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0 (residual recomputed
    // here from the printed numbers).
    let m = |key: &str| -> Vec<Vec<f64>> { serde_json::from_value(v[key].clone()).unwrap() };
    let (p, k) = (m("P"), m("K"));
    let (a, b, q, r) = ([[1.0, 0.05], [0.0, 1.0]], [0.05, 0.05], 0.01, 0.05);
    let pb = [
        p[0][0] * b[0] + p[0][1] * b[1],
        p[1][0] * b[0] + p[1][1] * b[1],
    ];
    let rx = r + b[0] * pb[0] + b[1] * pb[1];
    // B'PA (1 x 2) and K = -(R + B'PB)^-1 B'PA.
    let bpa = [
        pb[0] * a[0][0] + pb[1] * a[1][0],
        pb[0] * a[0][1] + pb[1] * a[1][1],
    ];
    for j in 0..2 {
        assert!((k[0][j] + bpa[j] / rx).abs() < 1e-12, "K");
    }
    for i in 0..2 {
        for j in 0..2 {
            let mut apa = 0.0;
            for s in 0..2 {
                for t in 0..2 {
                    apa += a[s][i] * p[s][t] * a[t][j];
                }
            }
            let res = apa - p[i][j] - bpa[i] * bpa[j] / rx + if i == j { q } else { 0.0 };
            assert!(res.abs() < 1e-12, "DARE residual ({i},{j}) = {res}");
        }
    }
}

#[test]
fn c2d_of_a_discrete_plant_or_a_bad_dt_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.toml");
    let o = out.to_string_lossy().into_owned();
    let d = fixture("valid.toml").to_string_lossy().into_owned();
    exit2(
        &["c2d", &d, "--dt", "0.1", "--out", &o],
        &["plant.dt", "already discrete time"],
    );
    let c = example("intuitive.toml").to_string_lossy().into_owned();
    exit2(
        &["c2d", &c, "--dt", "0", "--out", &o],
        &["--dt", "must be positive and finite"],
    );
    exit2(
        &["c2d", &c, "--dt=-0.5", "--out", &o],
        &["--dt", "must be positive and finite"],
    );
    exit2(
        &["c2d", &c, "--dt", "nan", "--out", &o],
        &["--dt", "must be positive and finite"],
    );
    exit2(
        &["c2d", &c, "--dt", "1e40", "--out", &o],
        &["--dt", "matrix exponential"],
    );
    assert!(!out.exists());
}

#[test]
fn c2d_writes_a_discrete_problem_that_every_command_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("intuitive_d.toml");
    let o = out.to_string_lossy().into_owned();
    let c = example("intuitive.toml").to_string_lossy().into_owned();
    let r = run(&["c2d", &c, "--dt", "0.05", "--out", &o]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("dt = 0.05") && text.contains("N = ["),
        "{text}"
    );
    let p = advobs::model::Problem::load(&out).unwrap();
    assert_eq!(p.time_domain.dt(), Some(0.05));
    assert!(p.cross.is_some());
    let lqr = run(&["lqr", &o]);
    assert_eq!(lqr.status.code(), Some(0));
    let d = run(&["design", &o, "--lambda", "0.1"]);
    let stdout = String::from_utf8_lossy(&d.stdout);
    assert_eq!(d.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("Time domain: discrete time, dt = 0.05"),
        "{stdout}"
    );
}

#[test]
fn methods_not_available_in_discrete_time_are_input_errors_and_the_ccp_is_available() {
    let d = fixture("valid.toml").to_string_lossy().into_owned();
    exit2(
        &[
            "design",
            &d,
            "--objective",
            "trace",
            "--method",
            "dual-lowrank",
            "--lambda",
            "0.1",
        ],
        &["not available for a discrete-time plant", "ccp or gradient"],
    );
    // Problem 2's default method in discrete time is the gradient method; the CCP on request.
    for (method, expect) in [(None, "gradient"), (Some("ccp"), "ccp")] {
        let mut args = vec![
            "design",
            &d,
            "--objective",
            "trace-inverse",
            "--lambda",
            "0.1",
            "--json",
        ];
        if let Some(m) = method {
            args.extend(["--method", m]);
        }
        let out = run(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["method"], expect);
        assert_eq!(v["time_domain"], "discrete");
    }
    // compare's default Problem-2 method is the CCP: it runs in discrete time.
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_string_lossy().into_owned();
    let out = run(&[
        "compare", &d, "--lambda", "0.1", "--out", &o, "--t-end", "2",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn design_on_a_discrete_file_states_the_time_domain_in_text_and_json() {
    let d = fixture("valid.toml").to_string_lossy().into_owned();
    for method in ["dual", "sdp"] {
        let out = run(&["design", &d, "--method", method, "--json"]);
        assert_eq!(out.status.code(), Some(0), "{method}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["time_domain"], "discrete", "{method}");
        assert_eq!(v["method"], method);
        assert!(v["evidence"]["spectral_radius"].as_f64().unwrap() < 1.0);
    }
}

#[test]
fn bounds_certify_and_sweep_accept_a_discrete_problem() {
    let d = fixture("valid.toml").to_string_lossy().into_owned();
    let out = run(&["bounds", &d, "--lambda", "0.1"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("(discrete time, dt = 0.05)"), "{stdout}");
    assert!(stdout.contains("lambda_min(R + B'P*B)"), "{stdout}");
    let dir = tempfile::tempdir().unwrap();
    let gain = dir.path().join("k.json");
    std::fs::write(&gain, r#"{"K": [[-0.4, -0.7]]}"#).unwrap();
    let out = run(&["certify", &d, "--gain", &gain.to_string_lossy(), "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["spectral_radius"].as_f64().unwrap() < 1.0, "{v}");
    let o = dir.path().join("sweep").to_string_lossy().into_owned();
    // The default sweep (both problems; Problem 2 by the discrete CCP) runs.
    let out = run(&["sweep", &d, "--out", &o, "--points", "3"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&[
        "sweep",
        &d,
        "--out",
        &o,
        "--points",
        "3",
        "--objective",
        "trace",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
