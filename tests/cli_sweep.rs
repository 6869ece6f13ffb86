//! The command-line contract of `advobs bounds`, `advobs certify` and `advobs sweep`: exit codes,
//! JSON keys, the CSV, the figures (real PNG/SVG files with drawn text), and that a failed point
//! is reported and does not stop a sweep.

use advobs::bounds::Bounds;
use advobs::cli::sweep::write_outputs;
use advobs::design::{DesignSpec, Method};
use advobs::lqr::lqr_for;
use advobs::model::Problem;
use advobs::report::figures;
use advobs::report::plot;
use advobs::sweep::{self, SweepObjective, SweepReport, SweepSpec};
use advobs::verdict::Certification;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn advobs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run advobs")
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}):\n{}\nstderr:\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 10_000)
}

#[test]
fn bounds_json_has_the_documented_keys_and_the_library_values() {
    let out = advobs(&[
        "bounds",
        "examples/intuitive.toml",
        "--lambda",
        "1e-5",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    for key in [
        "f",
        "trace_lower_bound",
        "trace_inverse_upper_bound",
        "proposition1_bound",
        "lambda_star",
        "norm_Zstar",
        "trace_Zstar",
        "min_eig_Zstar",
        "norm_Ustar",
        "trace_Sstar",
        "norm_B",
        "norm_Vinv",
        "kappa_V",
        "trace_Weps0",
        "trace_Weps0_inv",
        "J1_0",
        "T0",
        "epsilon",
        "lambda",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    let p = Problem::load(&root().join("examples/intuitive.toml")).unwrap();
    let l = lqr_for(&p).unwrap();
    let b = Bounds::new(&p, &l, 1e-4).unwrap();
    let at = b.at(1e-5);
    let close = |k: &str, x: f64| {
        let y = v[k].as_f64().unwrap();
        assert!((x - y).abs() <= 1e-12 * x.abs(), "{k}: {y} vs {x}");
    };
    close("f", at.f);
    close("trace_lower_bound", at.trace_lower_bound);
    close(
        "trace_inverse_upper_bound",
        at.trace_inverse_upper_bound.unwrap(),
    );
    close("proposition1_bound", at.proposition1_bound);
    close("lambda_star", b.lambda_star);
    // Beyond lambda*, Theorem 2.2 is not finite: null.
    let out = advobs(&[
        "bounds",
        "examples/intuitive.toml",
        "--lambda",
        "0.5",
        "--json",
    ]);
    assert!(json(&out)["trace_inverse_upper_bound"].is_null());
    // Tables by default.
    let out = advobs(&["bounds", "examples/admire.toml"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Lemma 1") && text.contains("Proposition 1") && text.contains("lambda*"));
    // Bad input.
    let out = advobs(&["bounds", "examples/intuitive.toml", "--lambda", "-1"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn certify_reads_a_design_and_checks_subsets() {
    let dir = tempfile::tempdir().unwrap();
    let gain = dir.path().join("k.json");
    let out = advobs(&[
        "design",
        "examples/admire.toml",
        "--objective",
        "trace",
        "--json",
        "--out",
        gain.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let g = gain.to_str().unwrap();
    let out = advobs(&["certify", "examples/admire.toml", "--gain", g, "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["status"], "certified");
    assert_eq!(v["subsets"].as_array().unwrap().len(), 6);
    let sup = v["superset"]["trace_WV"].as_f64().unwrap();
    for s in v["subsets"].as_array().unwrap() {
        assert!(s["trace_WV"].as_f64().unwrap() <= sup);
        assert_eq!(s["trace_holds"], true);
        assert_eq!(s["trace_inverse_holds"], true);
    }
    // Listed subsets (1-based), tables.
    let out = advobs(&[
        "certify",
        "examples/admire.toml",
        "--gain",
        g,
        "--subsets",
        "1,3;2",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("{1,3}") && text.contains("{2}"), "{text}");
    assert!(text.contains("tr(W_hat V) <= tr(W V)"));
    // --max-size 1: singletons only.
    let out = advobs(&[
        "certify",
        "examples/admire.toml",
        "--gain",
        g,
        "--max-size",
        "1",
        "--json",
    ]);
    assert_eq!(json(&out)["subsets"].as_array().unwrap().len(), 3);
    // A bare {"K": ...} works too.
    let bare = dir.path().join("bare.json");
    let k = serde_json::json!({"K": v["K"].clone()});
    std::fs::write(&bare, k.to_string()).unwrap();
    let out = advobs(&[
        "certify",
        "examples/admire.toml",
        "--gain",
        bare.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));

    // Bad input: wrong shape, bad rows, not stabilizing: exit 2 with a clear message.
    let wrong = dir.path().join("wrong.json");
    std::fs::write(&wrong, r#"{"K": [[1.0, 2.0], [3.0, 4.0]]}"#).unwrap();
    let out = advobs(&[
        "certify",
        "examples/intuitive.toml",
        "--gain",
        wrong.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("K must be 1x2") && err.contains("got 2x2"),
        "{err}"
    );
    let out = advobs(&[
        "certify",
        "examples/admire.toml",
        "--gain",
        g,
        "--subsets",
        "1,4",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("out of range 1..=3"));
    let unstable = dir.path().join("unstable.json");
    std::fs::write(&unstable, r#"{"K": [[1.0, 1.0]]}"#).unwrap();
    let out = advobs(&[
        "certify",
        "examples/intuitive.toml",
        "--gain",
        unstable.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Hurwitz"));
    let nokey = dir.path().join("nokey.json");
    std::fs::write(&nokey, r#"{"gain": 1}"#).unwrap();
    let out = advobs(&[
        "certify",
        "examples/intuitive.toml",
        "--gain",
        nokey.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"K\""));
}

#[test]
fn sweep_writes_tables_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let out = advobs(&[
        "sweep",
        "examples/intuitive.toml",
        "--objective",
        "trace",
        "--points",
        "5",
        "--log",
        "--out",
        d,
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // No progress bar when stderr is not a terminal.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("designs,") && !err.contains("ETA"), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("sweep.json")).unwrap())
            .unwrap();
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 5);
    assert!((pts[0]["lambda"].as_f64().unwrap() - 1e-3).abs() < 1e-15);
    assert!((pts[4]["lambda"].as_f64().unwrap() - 1.0).abs() < 1e-15);
    for p in pts {
        assert_eq!(p["status"], "certified");
        let (j1, b1) = (
            p["J_1"].as_f64().unwrap(),
            p["trace_lower_bound"].as_f64().unwrap(),
        );
        assert!(j1 >= b1);
        assert_eq!(p["trace"]["lemma1_holds"], true);
    }
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("lambda,J_1,bound_1,T,bound_2,proposition_1,f,status")
    );
    assert_eq!(lines.count(), 5);
    for f in ["tradeoff", "f_lambda"] {
        assert!(is_png(&dir.path().join(format!("{f}.png"))), "{f}.png");
        let svg = std::fs::read_to_string(dir.path().join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{f}.svg");
    }
    // Bad ranges are input errors.
    let out = advobs(&[
        "sweep",
        "examples/intuitive.toml",
        "--lambda-min",
        "0",
        "--out",
        d,
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = advobs(&[
        "sweep",
        "examples/intuitive.toml",
        "--objective",
        "trace",
        "--method",
        "ccp",
        "--out",
        d,
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_failed_point_is_reported_and_does_not_stop_the_sweep() {
    // Method::Ccp cannot solve Problem 1: every Problem 1 design fails with a message, while
    // the points are still all there, with their bounds, in the JSON, the CSV and the figure.
    let p = Problem::load(&root().join("examples/intuitive.toml")).unwrap();
    let l = lqr_for(&p).unwrap();
    let b = Bounds::new(&p, &l, 1e-4).unwrap();
    let lambdas = sweep::lambda_grid(1e-3, 1.0, 4, true);
    let spec = SweepSpec {
        objective: SweepObjective::Trace,
        trace_method: Method::Ccp,
        trace_inverse_method: Method::Ccp,
        lambdas,
        design: DesignSpec::default(),
    };
    let points = sweep::run_points(&p, &l, &b, &spec, &|| {});
    assert_eq!(points.len(), 4);
    for pt in &points {
        assert_eq!(pt.status, Certification::Failed);
        let o = pt.trace.as_ref().unwrap();
        assert!(o.message.as_deref().unwrap().contains("does not solve"));
        assert!(pt.trace_lower_bound > 0.0 && pt.f > 0.0);
    }
    let report = SweepReport {
        name: Some("intuitive".into()),
        status: Certification::NotCertified,
        objective: SweepObjective::Trace,
        trace_method: Some(Method::Ccp),
        trace_inverse_method: None,
        epsilon: 1e-4,
        delta: 1e-3,
        lambda_star: b.lambda_star,
        constants: b,
        points,
        certified_points: 0,
        failed_points: 4,
        wall_seconds: 0.0,
        threads: 1,
    };
    let csv = sweep::sweep_csv(&report.points);
    assert_eq!(csv.lines().filter(|l| l.contains(",failed,")).count(), 4);
    let fig = figures::tradeoff_figure(&report);
    let legend: Vec<&str> = fig.panels[0]
        .series
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert!(
        legend
            .iter()
            .any(|l| l.starts_with("design failed (4 of 4)")),
        "{legend:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    let files = write_outputs(&report, dir.path()).unwrap();
    assert_eq!(files.len(), 6);
    assert!(is_png(&dir.path().join("tradeoff.png")));
}

#[test]
fn png_text_is_drawn_without_system_fonts() {
    // The same figure with and without text: the text must change many pixels (the embedded
    // font is used; a missing font would draw nothing).
    let series = plot::Series::line("a curve", vec![(1e-3, 1.0), (1e-2, 3.0), (1.0, 10.0)]);
    let mk = |title: &str, label: &str| {
        let panel = plot::Panel::new(title, label, label)
            .log_axes(true, true)
            .with_series(series.clone());
        plot::Figure::row(None, vec![panel])
    };
    let (with, _) = plot::to_rgb_pixels(&mk("A long title with λ and ε", "axis label")).unwrap();
    let (without, _) = plot::to_rgb_pixels(&mk("", "")).unwrap();
    let changed = with
        .chunks(3)
        .zip(without.chunks(3))
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 800,
        "only {changed} pixels differ: is text being drawn?"
    );
    // Log ticks: readable labels for a range narrower than two decades.
    let ticks = plot::Log10Axis::new(3.5e4, 2.9e5).ticks(8);
    assert!(ticks.len() >= 3, "{ticks:?}");
    assert_eq!(plot::tick_label(1e-3), "0.001");
    assert_eq!(plot::tick_label(2e-5), "2e-5");
    assert_eq!(plot::tick_label(250000.0), "2.5e5");
}
