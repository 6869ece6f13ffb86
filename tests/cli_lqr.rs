//! `advobs lqr` on the paper's intuitive example prints the paper's A + BK* (Section V-A).

use std::process::Command;

mod common;

use common::paper;

fn advobs(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run advobs")
}

#[test]
fn lqr_prints_the_papers_closed_loop() {
    // The paper: A + BK* = [[-0.4472, 0.3095], [-0.4472, -0.6905]].
    let printed = paper::CLOSED_LOOP_STAR;
    let out = advobs(&["lqr", "examples/intuitive.toml", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (i, row) in printed.iter().enumerate() {
        for (j, want) in row.iter().enumerate() {
            let got = v["closed_loop"][i][j].as_f64().unwrap();
            assert!((got - want).abs() < 5e-5, "({i},{j}): {got} vs {want}");
        }
    }
    for key in [
        "K",
        "closed_loop",
        "P",
        "lq_cost",
        "lq_cost_optimal",
        "lq_excess",
        "trace_WV",
        "trace_Winv_Vinv",
        "trace_Weps_inv_Vinv",
        "gramian_eigenvalues",
        "closed_loop_eigenvalues",
        "evidence",
        "status",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    for key in [
        "riccati_residual",
        "lyapunov_residual",
        "max_real_closed_loop_eigenvalue",
    ] {
        assert!(
            v["evidence"][key].as_f64().is_some(),
            "missing evidence.{key}"
        );
    }
    // The table output shows the same numbers to 4 decimals.
    let text = advobs(&["lqr", "examples/intuitive.toml"]);
    let s = String::from_utf8_lossy(&text.stdout);
    assert!(s.contains("-0.447214   0.309485"), "{s}");
    assert!(s.contains("-0.447214  -0.690515"), "{s}");
}
