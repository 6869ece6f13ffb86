//! `advobs simulate` and `advobs compare` (issue 10, the paper's Section V-B / Figure 4).
//!
//! The numbers checked come from independent sources: the CSV the command wrote (RMS, peaks and
//! the running cost recomputed here), the closed-form noise-free trajectory `x(t) = e^{(A+BK)t}
//! x0`, `advobs lqr`'s closed-loop eigenvalues for the default observer poles, and the typed
//! pole-placement errors.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn advobs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json_file(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read JSON")).expect("parse JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("rows").iter().map(floats).collect()
}

/// Parsed CSV: header and numeric rows.
fn csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let s = std::fs::read_to_string(p).expect("read CSV");
    let mut lines = s.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    (header, rows)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// `advobs lqr FILE --json`, saved to `dir/K.json`.
fn lqr_gain(file: &Path, dir: &Path) -> (PathBuf, Value) {
    let o = advobs()
        .arg("lqr")
        .arg(file)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let path = dir.join("K.json");
    std::fs::write(&path, &o.stdout).unwrap();
    (path, serde_json::from_slice(&o.stdout).unwrap())
}

#[test]
fn simulate_with_an_lqr_gain_writes_consistent_files() {
    let dir = tempfile::tempdir().unwrap();
    let file = example("intuitive.toml");
    let (gain, lqr) = lqr_gain(&file, dir.path());
    let out = dir.path().join("sim");
    let o = advobs()
        .arg("simulate")
        .arg(&file)
        .arg("--gain")
        .arg(&gain)
        .args(["--t-end", "10", "--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("RMS error") && stdout.contains("peak error"),
        "{stdout}"
    );
    for f in [
        "simulation.csv",
        "simulation.json",
        "trajectories.svg",
        "trajectories.png",
    ] {
        let len = std::fs::metadata(out.join(f)).map_or(0, |m| m.len());
        assert!(len > 200, "{f}: {len} bytes");
    }
    let png = std::fs::read(out.join("trajectories.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

    // The CSV: t, x1..x2, xhat1..xhat2, e1..e2, cost; ceil(10 / 0.01) + 1 rows.
    let (header, rows) = csv(&out.join("simulation.csv"));
    assert_eq!(
        header,
        ["t", "x1", "x2", "xhat1", "xhat2", "e1", "e2", "cost"]
    );
    assert_eq!(rows.len(), 1001);
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[1000][0] - 10.0).abs() < 1e-12);
    for r in &rows {
        assert!((r[5] - (r[1] - r[3])).abs() <= 1e-12 * r[1].abs().max(1.0));
        assert!((r[6] - (r[2] - r[4])).abs() <= 1e-12 * r[2].abs().max(1.0));
    }
    // The observer starts at 0.
    assert_eq!((rows[0][3], rows[0][4]), (0.0, 0.0));

    // The summary equals the statistics recomputed from the CSV.
    let json = json_file(&out.join("simulation.json"));
    assert_eq!(json["status"], "certified");
    assert_eq!(json["settings"]["seed"], 3);
    let s = &json["summary"];
    let n = rows.len() as f64;
    for i in 0..2 {
        let col = |r: &Vec<f64>| r[5 + i];
        let rms = (rows.iter().map(|r| col(r).powi(2)).sum::<f64>() / n).sqrt();
        let half: Vec<f64> = rows.iter().filter(|r| r[0] >= 5.0).map(col).collect();
        let rms2 = (half.iter().map(|e| e * e).sum::<f64>() / half.len() as f64).sqrt();
        let peak = rows.iter().map(|r| col(r).abs()).fold(0.0, f64::max);
        assert!(rel(floats(&s["rms_error"])[i], rms) < 1e-12, "RMS e{i}");
        assert!(
            rel(floats(&s["rms_error_second_half"])[i], rms2) < 1e-12,
            "RMS2 e{i}"
        );
        assert!(rel(floats(&s["peak_error"])[i], peak) < 1e-12, "peak e{i}");
    }
    assert!(rel(s["final_cost"].as_f64().unwrap(), rows[1000][7]) < 1e-12);

    // The true state does not see the noise: x(t) = exp((A + BK) t) x0 (A = [[0,1],[0,0]],
    // B = [1; 1]), and the running cost is the integral of x'(Q + K'RK)x (Q = 0.2 I, R = 1),
    // here by the trapezoid rule on the CSV's samples.
    let k = matrix(&lqr["K"]);
    let (k1, k2) = (k[0][0], k[0][1]);
    let m = nalgebra::DMatrix::from_row_slice(2, 2, &[k1, 1.0 + k2, k1, k2]);
    let x0 = floats(&json["settings"]["x0"]);
    assert_eq!((x0[0], x0[1]), (rows[0][1], rows[0][2]));
    let x0 = nalgebra::DVector::from_vec(x0);
    let mut worst = 0.0f64;
    for r in rows.iter().step_by(50) {
        let x = (&m * r[0]).exp() * &x0;
        worst = worst.max((x[0] - r[1]).abs().max((x[1] - r[2]).abs()));
    }
    assert!(worst < 1e-10, "x(t) differs from exp(Mt) x0 by {worst}");
    let power = |r: &Vec<f64>| {
        let u = k1 * r[1] + k2 * r[2];
        0.2 * (r[1] * r[1] + r[2] * r[2]) + u * u
    };
    let trapezoid: f64 = rows
        .windows(2)
        .map(|w| 0.5 * (w[1][0] - w[0][0]) * (power(&w[0]) + power(&w[1])))
        .sum();
    assert!(
        rel(rows[1000][7], trapezoid) < 1e-4,
        "cost {} vs trapezoid {trapezoid}",
        rows[1000][7]
    );

    // No [simulation] table: the observer poles default to 3 x eig(A + BK*).
    let obs = &json["observer"];
    assert!(obs["poles_source"].as_str().unwrap().contains("3 x eig"));
    let want: Vec<Vec<f64>> = matrix(&lqr["closed_loop_eigenvalues"])
        .iter()
        .map(|p| vec![3.0 * p[0], 3.0 * p[1]])
        .collect();
    let got = matrix(&obs["poles_requested"]);
    assert_eq!(got.len(), 2);
    for w in &want {
        assert!(
            got.iter()
                .any(|g| (g[0] - w[0]).abs() < 1e-9 && (g[1] - w[1]).abs() < 1e-9),
            "{got:?} vs {want:?}"
        );
    }
    assert!(obs["max_pole_error"].as_f64().unwrap() < 1e-6);
}

#[test]
fn simulate_accepts_design_json_bare_lists_and_x0() {
    let dir = tempfile::tempdir().unwrap();
    let file = example("intuitive.toml");
    // `advobs design --json` output.
    let o = advobs()
        .arg("design")
        .arg(&file)
        .args(["--objective", "trace", "--lambda", "0.01", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let design: Value = serde_json::from_slice(&o.stdout).unwrap();
    let gain = dir.path().join("design.json");
    std::fs::write(&gain, &o.stdout).unwrap();
    let out = dir.path().join("a");
    let o = advobs()
        .arg("simulate")
        .arg(&file)
        .arg("--gain")
        .arg(&gain)
        .args(["--x0", "1,-0.5", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let printed: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed, json_file(&out.join("simulation.json")));
    assert_eq!(matrix(&printed["K"]), matrix(&design["K"]));
    assert_eq!(floats(&printed["settings"]["x0"]), [1.0, -0.5]);
    // A bare list of rows.
    let bare = dir.path().join("bare.json");
    std::fs::write(&bare, design["K"].to_string()).unwrap();
    let o = advobs()
        .arg("simulate")
        .arg(&file)
        .arg("--gain")
        .arg(&bare)
        .args(["--x0", "1,-0.5", "--json", "--out"])
        .arg(dir.path().join("b"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let again: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(again["summary"], printed["summary"]);
}

#[test]
fn bad_gain_files_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let file = example("intuitive.toml");
    let cases: [(&str, &str, &str); 7] = [
        ("wrong_shape", r#"{"K": [[1.0, 2.0, 3.0]]}"#, "must be 1x2"),
        ("transposed", r#"{"K": [[-1.0], [-1.0]]}"#, "got 2x1"),
        ("ragged", r#"{"K": [[1.0, 2.0], [1.0]]}"#, "ragged"),
        ("text", r#"{"K": [["a", 1.0]]}"#, "entry (1,1)"),
        ("no_key", r#"{"gain": [[1.0, 2.0]]}"#, "no \"K\" key"),
        ("scalar", "3", "expected a JSON object"),
        ("not_json", "K = [1, 2]", "not valid JSON"),
    ];
    for (name, body, needle) in cases {
        let path = dir.path().join(format!("{name}.json"));
        std::fs::write(&path, body).unwrap();
        let o = advobs()
            .arg("simulate")
            .arg(&file)
            .arg("--gain")
            .arg(&path)
            .arg("--out")
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            stderr.contains(&format!("{name}.json")) && stderr.contains(needle),
            "{name}: {stderr}"
        );
        if !matches!(name, "no_key" | "scalar" | "not_json") {
            assert!(stderr.contains("key \"K\""), "{name}: {stderr}");
        }
    }
    // Neither --gain nor --objective nor --nominal.
    let o = advobs()
        .arg("simulate")
        .arg(&file)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--gain"));
}

#[test]
fn impossible_observer_requests_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let file = example("intuitive.toml");
    // K = [-1, -1]: A + BK = [[-1, 0], [-1, -1]] is stable, but x2 no longer reaches
    // y = x1, so (A + BK, C) is unobservable (the paper's Section V-A mechanism).
    let gain = dir.path().join("hide.json");
    std::fs::write(&gain, r#"{"K": [[-1.0, -1.0]]}"#).unwrap();
    let sim = |gain: &Path, extra: &[&str]| {
        advobs()
            .arg("simulate")
            .arg(&file)
            .arg("--gain")
            .arg(gain)
            .args(extra)
            .arg("--out")
            .arg(dir.path().join("out"))
            .output()
            .unwrap()
    };
    let o = sim(&gain, &["--observer-poles", "-2,-3"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("is not observable"), "{stderr}");

    // ADMIRE's adversary has three sensors: a pole repeated four times exceeds rank(C) = 3.
    let admire = example("admire.toml");
    let o = advobs()
        .arg("simulate")
        .arg(&admire)
        .args(["--nominal", "--observer-poles=-2,-2,-2,-2,-1", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("repeated 4 times, more than rank(C) = 3"),
        "{stderr}"
    );
    // With one sensor a repeated pole is fine (single output: the gain is unique).
    let (k, _) = lqr_gain(&file, dir.path());
    let o = sim(&k, &["--observer-poles", "-2,-2"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // A complex pair is fine; an unstable pole, an unpaired complex pole or the wrong count
    // are not.
    let o = sim(&k, &["--observer-poles", "-2+1i,-2-1i"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    for (poles, needle) in [
        ("1,-2", "negative real parts"),
        ("-2+1i,-3", "no conjugate partner"),
        ("-1,-2,-3", "expected 2 poles"),
        ("-1,x", "not a number"),
    ] {
        let o = sim(&k, &["--observer-poles", poles]);
        assert_eq!(o.status.code(), Some(2), "{poles}: {}", text(&o));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.contains(needle), "{poles}: {stderr}");
    }
}

/// The issue's done-when: on ADMIRE at lambda = 1 with the paper's observer poles, Problem 2's
/// (CCP) gain multiplies the adversary's RMS estimation error of the pitch rate q (state 4) by
/// at least 3 relative to K*, on three noise seeds. The RMS is over the second half of the 20 s
/// run (the noise-driven part; the first half is dominated by the transient from e(0) = x(0),
/// the same for every gain). The design runs once, inside `compare` (seed 0); seeds 1 and 2
/// reuse its gains through `simulate --gain`.
#[test]
fn compare_on_admire_problem2_hides_the_pitch_rate() {
    let dir = tempfile::tempdir().unwrap();
    let file = example("admire.toml");
    let out = dir.path().join("cmp");
    let o = advobs()
        .arg("compare")
        .arg(&file)
        .args(["--lambda", "1", "--observer-poles=-15,-5,-2,-2,-1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Problem 2 (ccp)"), "{stdout}");
    for f in [
        "compare.csv",
        "compare.json",
        "compare.md",
        "compare.svg",
        "compare.png",
    ] {
        let len = std::fs::metadata(out.join(f)).map_or(0, |m| m.len());
        assert!(len > 200, "{f}: {len} bytes");
    }
    let json = json_file(&out.join("compare.json"));
    assert_eq!(json["status"], "certified");
    let runs = json["runs"].as_array().unwrap();
    let tags: Vec<&str> = runs.iter().map(|r| r["tag"].as_str().unwrap()).collect();
    assert_eq!(tags, ["nominal", "p1", "p2"]);
    assert_eq!(runs[1]["design"]["method"], "dual");
    assert_eq!(runs[2]["design"]["method"], "ccp");
    for r in runs {
        let achieved = matrix(&r["observer"]["poles_achieved"]);
        let mut re: Vec<f64> = achieved.iter().map(|p| p[0]).collect();
        re.sort_by(f64::total_cmp);
        // The paper's observer poles (TeX line 680), ascending.
        for (g, w) in re.iter().zip(advobs::paper::OBSERVER_POLES) {
            assert!((g - w).abs() < 1e-6, "achieved poles {achieved:?}");
        }
    }

    // The CSV: per gain the five errors and the cost, 2001 samples.
    let (header, rows) = csv(&out.join("compare.csv"));
    assert_eq!(header.len(), 1 + 3 * 6);
    assert_eq!(header[1], "nominal_e1");
    assert_eq!(header[18], "p2_cost");
    assert_eq!(rows.len(), 2001);
    // The Markdown table lists every state and gain.
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    for needle in [
        "| x4 |",
        "K* (nominal)",
        "Problem 1 (dual)",
        "Problem 2 (ccp)",
    ] {
        assert!(md.contains(needle), "{needle} not in compare.md:\n{md}");
    }

    let q = 3; // pitch rate, the fourth state
    let ratio_of = |nom: &Value, p2: &Value| {
        floats(&p2["rms_error_second_half"])[q] / floats(&nom["rms_error_second_half"])[q]
    };
    let mut ratios = vec![ratio_of(&runs[0]["summary"], &runs[2]["summary"])];
    // Independent of compare.json's own ratio field: recomputed from the CSV's columns.
    let rms_half = |col: usize| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] >= 10.0)
            .map(|r| r[col])
            .collect();
        (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
    };
    assert!(rel(rms_half(1 + 12 + q) / rms_half(1 + q), ratios[0]) < 1e-9);

    // Seeds 1 and 2 with the same gains.
    for (tag, r) in [("nominal", &runs[0]), ("p2", &runs[2])] {
        std::fs::write(
            dir.path().join(format!("{tag}.json")),
            serde_json::json!({ "K": r["K"] }).to_string(),
        )
        .unwrap();
    }
    for seed in ["0", "1", "2"] {
        let mut summary = Vec::new();
        for tag in ["nominal", "p2"] {
            let o = advobs()
                .arg("simulate")
                .arg(&file)
                .arg("--gain")
                .arg(dir.path().join(format!("{tag}.json")))
                .args(["--seed", seed, "--json", "--out"])
                .arg(dir.path().join(format!("{tag}_{seed}")))
                .output()
                .unwrap();
            assert_eq!(o.status.code(), Some(0), "{}", text(&o));
            let j: Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(j["settings"]["seed"].as_u64().unwrap().to_string(), seed);
            summary.push(j["summary"].clone());
        }
        if seed == "0" {
            // Same seed, gains, x0 and poles: simulate reproduces compare's runs.
            assert_eq!(summary[0], runs[0]["summary"]);
            assert_eq!(summary[1], runs[2]["summary"]);
        } else {
            ratios.push(ratio_of(&summary[0], &summary[1]));
        }
    }
    assert_eq!(ratios.len(), 3);
    for (seed, r) in ratios.iter().enumerate() {
        assert!(
            *r >= 3.0,
            "seed {seed}: Problem 2 / K* RMS error of q is only {r:.2}x ({ratios:?})"
        );
    }
}

/// plotters' own linear ticks can land a hair off zero (`3.47e-18`); the labels snap them.
#[test]
fn zero_ticks_are_labelled_zero() {
    use advobs::report::plot::{Figure, Panel, Series, snap_to_zero, to_svg_string};
    use plotters::coord::ranged1d::Ranged;
    use plotters::coord::types::RangedCoordf64;
    // Find a y range whose plotters ticks include a value within 1e-9 of a tick step of 0 that
    // is not exactly 0.
    let mut found = None;
    'search: for i in 1..400 {
        let lo = -0.013 * f64::from(i);
        for j in 1..40 {
            let hi = 0.0171 * f64::from(j);
            let axis: RangedCoordf64 = (lo..hi).into();
            let ticks = axis.key_points(8);
            if let Some(t) = ticks.iter().find(|t| **t != 0.0 && t.abs() < 1e-12) {
                found = Some((lo, hi, *t));
                break 'search;
            }
        }
    }
    let (lo, hi, t) = found.expect("no near-zero plotters tick found in the search");
    assert_eq!(snap_to_zero(t, (hi - lo) / 8.0), 0.0);
    assert_eq!(snap_to_zero(1e-3, 1e-2), 1e-3);
    let mut panel =
        Panel::new("p", "x", "y").with_series(Series::line("s", vec![(0.0, lo), (1.0, hi)]));
    panel.y_range = Some((lo, hi));
    let svg = to_svg_string(&Figure::row(None, vec![panel])).unwrap();
    let labels: Vec<&str> = svg
        .split('>')
        .filter_map(|s| s.split('<').next())
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    assert!(labels.contains(&"0"), "no 0 tick label in {labels:?}");
    let exp_labels: Vec<&&str> = labels
        .iter()
        .filter(|s| s.contains("e-1") || s.contains("e-2"))
        .collect();
    assert!(exp_labels.is_empty(), "tick labels {exp_labels:?} near 0");
}

/// A design stopped at the iteration limit: exit 1, and every file is still written.
#[test]
fn compare_reports_unconverged_designs_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let o = advobs()
        .arg("compare")
        .arg(example("intuitive.toml"))
        .args([
            "--lambda",
            "0.1",
            "--max-iterations",
            "2",
            "--t-end",
            "5",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("NOT certified"));
    for f in ["compare.csv", "compare.json", "compare.md", "compare.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let json = json_file(&out.join("compare.json"));
    assert_eq!(json["status"], "not_certified");
    assert_eq!(json["runs"].as_array().unwrap().len(), 3);
    assert_eq!(json["runs"][2]["design"]["status"], "max_iterations");
}
