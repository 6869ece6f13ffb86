//! `advobs reproduce` end to end (issue 7): the report's files, the finiteness of every number in
//! `results.json` (with a reason for every `null`), the paper's printed matrices of Section V-A,
//! every finding the paper makes about its intuitive example (all must hold), the expected
//! verdict of every ADMIRE finding (the known non-matches listed with the reason), the nominal
//! row of Table I against the data file's caveat, and a self-contained HTML page that shows every
//! figure. Also: a bad `--out` is exit code 2.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

mod common;

use common::paper;

fn advobs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
}

/// The paper's `A + B K*` and `A + B K_hat` at `lambda = 0.01` (Section V-A).
const PAPER_STAR: [[f64; 2]; 2] = paper::CLOSED_LOOP_STAR;
const PAPER_001: [[f64; 2]; 2] = paper::CLOSED_LOOP_001;

/// The findings the paper makes about its intuitive example (Section V-A, TeX lines 586–593, and
/// Figure 1, TeX line 595), by id: every one must hold on our numbers.
const INTUITIVE_FINDINGS: [&str; 5] = [
    "intuitive_nominal_matrix",
    "intuitive_lambda_001_matrix",
    "intuitive_lambda_01_objective",
    "intuitive_decoupling",
    "intuitive_tradeoff",
];
/// See [`INTUITIVE_FINDINGS`]: the discussion of Figure 1.
const FIGURE1_FINDINGS: [&str; 5] = [
    "fig1_bounds_problem1",
    "fig1_bounds_problem2",
    "fig1_tighter_for_problem1",
    "fig1_problem1_diminishing_payoff",
    "fig1_problem2_steeper_payoff",
];

/// The paper's findings on ADMIRE (Table I, Figures 3 and 4) with the verdict expected on
/// `examples/admire.toml`, the public linearisation (the paper's own model is not public, so its
/// Table I cannot be matched number for number; `docs/table1.md`). `false` marks a known
/// non-match, with the reason.
const ADMIRE_EXPECTED: [(&str, bool, &str); 14] = [
    ("alg1_larger_eigenvalues", true, ""),
    ("alg1_smallest_unchanged", true, ""),
    (
        "alg1_only_l2_l4",
        false,
        "on the public model Algorithm 1 lowers lambda_1 (56%) and lambda_3 (33%) as well; the \
         paper's lambda_1 barely moves because its lambda_1 (9.79) is 2.7x its lambda_2, ours \
         (3.55) 6.9x, so here the largest eigenvalue is the cheapest to lower",
    ),
    ("alg2_smallest_down", true, ""),
    ("alg2_trace_inverse_up", true, ""),
    ("alg2_trace_unchanged", true, ""),
    ("gradient_smallest_down", true, ""),
    ("gradient_trace_inverse_up", true, ""),
    ("gradient_trace_unchanged", true, ""),
    ("fig3_smallest_moves_most", true, ""),
    ("fig3_trace_inverse_rises", true, ""),
    (
        "fig4_alg1_magnifies_every_state",
        false,
        "on the public model Algorithm 1's gain lowers the adversary's error in x1 (0.96x) and \
         x3 (p, roll rate; 0.69x) while raising it elsewhere (x5 2.1x): its observer gain norm \
         is smaller than K*'s (11.1 vs 12.4), so the noise is amplified less in those directions",
    ),
    ("fig4_alg2_fourth_state", true, ""),
    ("fig4_alg2_costs_more", true, ""),
];

/// The findings under `key` in `v` as `(id, holds, evidence)`.
fn findings(v: &Value) -> Vec<(String, bool, String)> {
    v.as_array()
        .expect("a list of findings")
        .iter()
        .map(|f| {
            (
                f["id"].as_str().expect("id").to_string(),
                f["holds"].as_bool().expect("holds"),
                format!("{}: {}", f["claim"], f["evidence"]),
            )
        })
        .collect()
}

fn walk(v: &Value, path: &str, numbers: &mut usize, nulls: &mut Vec<String>) {
    match v {
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite(), "{path} = {n} is not finite");
            *numbers += 1;
        }
        Value::Null => nulls.push(path.to_string()),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                walk(x, &format!("{path}[{i}]"), numbers, nulls);
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                walk(x, &p, numbers, nulls);
            }
        }
        _ => {}
    }
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("matrix rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

fn max_diff(ours: &[Vec<f64>], paper: &[[f64; 2]; 2]) -> f64 {
    let mut d = 0.0f64;
    for i in 0..2 {
        for j in 0..2 {
            d = d.max((ours[i][j] - paper[i][j]).abs());
        }
    }
    d
}

#[test]
fn reproduce_writes_a_complete_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let run = advobs()
        .args(["reproduce", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(
        run.status.code(),
        Some(0),
        "stderr:\n{stderr}\nstdout:\n{stdout}"
    );
    // One progress line per stage on stderr, with the elapsed time.
    for stage in [
        "intuitive example",
        "Figures 1-2",
        "ADMIRE",
        "Figure 4",
        "Problem 1",
    ] {
        assert!(
            stderr
                .lines()
                .any(|l| l.starts_with('[') && l.contains(" s] ") && l.contains(stage)),
            "no progress line for {stage}:\n{stderr}"
        );
    }

    // Every file is there and non-trivial.
    let figures = [
        "fig1_tradeoff",
        "fig2_f_lambda",
        "fig3_iterations",
        "fig4_adversary",
    ];
    let mut expected: Vec<String> = ["report.md", "report.html", "results.json", "table1.md"]
        .map(String::from)
        .to_vec();
    for f in figures {
        expected.push(format!("figures/{f}.svg"));
        expected.push(format!("figures/{f}.png"));
    }
    for f in &expected {
        let p = out.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 200, "{f} missing or empty ({len} bytes)");
    }
    for f in figures {
        let png = std::fs::read(out.join(format!("figures/{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png is not a PNG");
        let svg = std::fs::read_to_string(out.join(format!("figures/{f}.svg"))).unwrap();
        assert!(svg.trim_start().starts_with("<svg") || svg.trim_start().starts_with("<?xml"));
    }

    // results.json: every number finite, every null explained, every listed file present.
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let mut numbers = 0;
    let mut nulls = Vec::new();
    let mut body = json.clone();
    let reasons = body
        .as_object_mut()
        .unwrap()
        .remove("nulls")
        .expect("nulls list");
    walk(&body, "", &mut numbers, &mut nulls);
    assert!(numbers > 1000, "only {numbers} numbers");
    let explained: Vec<&str> = reasons
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            assert!(!r["reason"].as_str().unwrap().is_empty());
            r["path"].as_str().unwrap()
        })
        .collect();
    for n in &nulls {
        assert!(explained.contains(&n.as_str()), "null at {n} has no reason");
    }
    assert_eq!(json["status"], "certified");
    for f in json["files"].as_array().unwrap() {
        let f = f.as_str().unwrap();
        assert!(Path::new(&out.join(f)).exists(), "listed file {f} missing");
    }
    for e in &expected {
        assert!(
            json["files"]
                .as_array()
                .unwrap()
                .iter()
                .any(|f| f == e.as_str()),
            "{e} not listed"
        );
    }

    // Section V-A: A + BK* and A + B K_hat (lambda = 0.01) match the paper to its 4 decimals.
    let m = json["intuitive"]["matrices"].as_array().unwrap();
    let star = m
        .iter()
        .find(|x| x["lambda"].is_null())
        .expect("K* comparison");
    let l001 = m
        .iter()
        .find(|x| x["lambda"] == 0.01)
        .expect("lambda = 0.01 comparison");
    let d_star = max_diff(&matrix(&star["ours"]), &PAPER_STAR);
    let d_001 = max_diff(&matrix(&l001["ours"]), &PAPER_001);
    assert!(d_star <= 5e-4, "A + BK* differs from the paper by {d_star}");
    assert!(
        d_001 <= 5e-4,
        "A + B K_hat (0.01) differs from the paper by {d_001}"
    );
    // At lambda = 0.1, T of our design is at least the paper's gain's T (the ridge).
    let t01 = json["intuitive"]["t"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["lambda"] == 0.1)
        .expect("T comparison at 0.1")
        .clone();
    assert!(t01["ccp"].as_f64().unwrap() >= t01["paper_gain"].as_f64().unwrap() * 0.999);

    // Table I, nominal row: the data file's caveat gives tr W ~ 4.66, eig W ~ 3.55, 0.517, 0.475,
    // 0.111, 0.0058 for this ADMIRE model.
    let row = &json["admire"]["table"][0];
    assert!(
        (row["trace_W"].as_f64().unwrap() - 4.66).abs() < 0.01,
        "{row}"
    );
    let ev: Vec<f64> = row["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in ev.iter().zip([3.55, 0.517, 0.475, 0.111, 0.0058]) {
        assert!((got / want - 1.0).abs() < 0.01, "eig W {got} vs {want}");
    }
    assert!(json["admire"]["findings"].as_array().unwrap().len() >= 5);

    // Every finding the paper makes about its intuitive example holds.
    let intuitive = findings(&json["intuitive"]["findings"]);
    let figure1 = findings(&json["sweep_findings"]);
    for (list, ids) in [
        (&intuitive, &INTUITIVE_FINDINGS),
        (&figure1, &FIGURE1_FINDINGS),
    ] {
        let got: Vec<&str> = list.iter().map(|f| f.0.as_str()).collect();
        assert_eq!(got, ids.to_vec(), "the intuitive example's findings");
        for (id, holds, text) in list {
            assert!(holds, "{id} does not hold: {text}");
        }
    }
    // ADMIRE: every finding has its expected verdict (the known non-matches included).
    let mut admire = findings(&json["admire"]["findings"]);
    admire.extend(findings(&json["admire"]["figure3_findings"]));
    admire.extend(findings(&json["figure4"]["findings"]));
    let got: Vec<&str> = admire.iter().map(|f| f.0.as_str()).collect();
    let want: Vec<&str> = ADMIRE_EXPECTED.iter().map(|e| e.0).collect();
    assert_eq!(got, want, "the ADMIRE findings");
    for ((id, holds, text), (_, expected, why)) in admire.iter().zip(ADMIRE_EXPECTED) {
        assert_eq!(
            *holds,
            expected,
            "{id}: expected {} ({why}): {text}",
            if expected { "to hold" } else { "not to hold" }
        );
    }

    // The HTML page: self-contained and showing every figure inline.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for f in figures {
        assert!(
            html.contains(&format!("id=\"{f}\"")),
            "figure {f} not in the HTML"
        );
        assert!(
            html.contains(&format!("figures/{f}.png")),
            "figure {f} not referenced"
        );
    }
    assert!(html.matches("<svg").count() >= figures.len());
    assert!(!html.contains("<script") && !html.contains("<link"));
    assert!(!html.contains("src=\"http") && !html.contains("url(http"));
    assert!(html.contains("Table I"));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for f in figures {
        assert!(
            md.contains(&format!("(figures/{f}.png)")),
            "figure {f} not in report.md"
        );
    }
}

#[test]
fn reproduce_rejects_an_unusable_out_directory() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let run = advobs()
        .args(["reproduce", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("not a directory"), "{stderr}");
}
