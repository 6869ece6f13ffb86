//! The CLI contract for bad input: `advobs lqr <file>` on one fixture per validation rule
//! (`tests/data/bad/`) exits with code 2 and prints one clear line naming the file and the key,
//! never a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bad")
        .join(name)
}

/// Run `advobs lqr <fixture>`; assert exit code 2, no panic, and that stderr names the file and
/// contains every fragment. Returns stderr.
fn rejects(name: &str, fragments: &[&str]) -> String {
    let path = fixture(name);
    let out = Command::new(env!("CARGO_BIN_EXE_advobs"))
        .arg("lqr")
        .arg(&path)
        .output()
        .expect("cannot run the advobs binary");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{name}: expected exit code 2\nstderr: {stderr}\nstdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(!stderr.contains("panicked"), "{name}: panic: {stderr}");
    assert!(
        stderr.contains(&*path.to_string_lossy()),
        "{name}: stderr does not name the file: {stderr}"
    );
    for f in fragments {
        assert!(stderr.contains(f), "{name}: stderr lacks {f:?}: {stderr}");
    }
    stderr
}

#[test]
fn missing_file() {
    rejects("does_not_exist.toml", &["cannot read problem file"]);
}

#[test]
fn syntax_error() {
    // The fixture's error is on line 3 (after one comment line and `[plant]`).
    let e = rejects("syntax.toml", &["syntax.toml:3:", "TOML syntax error"]);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

#[test]
fn empty_file() {
    rejects("empty_file.toml", &["plant", "missing required key"]);
}

#[test]
fn unknown_key() {
    rejects("unknown_key.toml", &["weights.S", "unknown key"]);
}

#[test]
fn unknown_top_level_key() {
    rejects(
        "unknown_top_key.toml",
        &["lambda", "unknown key", "[design]"],
    );
}

#[test]
fn missing_keys() {
    rejects("missing_b.toml", &["plant.B", "missing required key"]);
    rejects(
        "missing_weights_r.toml",
        &["weights.R", "missing required key"],
    );
    rejects(
        "missing_adversary_c.toml",
        &["adversary.C", "missing required key", "states"],
    );
}

#[test]
fn c_and_states_conflict() {
    rejects("both_c_and_states.toml", &["adversary", "exactly one"]);
}

#[test]
fn ragged_matrix() {
    rejects("ragged.toml", &["plant.A", "ragged", "row 2"]);
}

#[test]
fn empty_matrix() {
    rejects("empty.toml", &["plant.A", "empty matrix"]);
}

#[test]
fn non_numeric_entry() {
    rejects(
        "non_numeric.toml",
        &["adversary.C", "entry (1,2)", "not a number"],
    );
}

#[test]
fn wrong_type() {
    rejects("wrong_type.toml", &["plant.A", "expected a matrix"]);
}

#[test]
fn a_not_square() {
    rejects("not_square.toml", &["plant.A", "square", "2 x 3"]);
}

#[test]
fn dimension_mismatches() {
    rejects("dims_b.toml", &["plant.B", "expected 2 rows", "3 x 1"]);
    rejects(
        "dims_c.toml",
        &["adversary.C", "expected 2 columns", "1 x 3"],
    );
    rejects("dims_q.toml", &["weights.Q", "expected 2 x 2", "3 x 3"]);
    rejects("dims_r.toml", &["weights.R", "expected 1 x 1", "2 x 2"]);
    rejects(
        "dims_v_diag.toml",
        &["weights.V", "expected 2 diagonal entries", "got 3"],
    );
}

#[test]
fn nan_entry() {
    rejects("nan.toml", &["plant.A", "entry (2,1)", "NaN", "not finite"]);
}

#[test]
fn inf_entry() {
    rejects(
        "inf.toml",
        &["weights.V", "entry (2,2)", "inf", "not finite"],
    );
}

#[test]
fn q_not_symmetric() {
    rejects(
        "nonsym_q.toml",
        &["weights.Q: not symmetric: entry (1,2) = 0.3 but (2,1) = 0.1"],
    );
}

#[test]
fn q_not_psd() {
    rejects(
        "q_not_psd.toml",
        &["weights.Q", "not positive semidefinite", "-0.5"],
    );
}

#[test]
fn r_not_pd() {
    rejects("r_not_pd.toml", &["weights.R", "not positive definite"]);
}

#[test]
fn v_not_pd() {
    rejects("v_not_pd.toml", &["weights.V", "not positive definite"]);
}

#[test]
fn unstabilizable() {
    rejects(
        "unstabilizable.toml",
        &["plant", "not stabilizable", "eigenvalue 1 "],
    );
}

#[test]
fn negative_lambda() {
    rejects(
        "neg_lambda.toml",
        &["design.lambda", "must be positive", "-0.01"],
    );
}

#[test]
fn zero_epsilon() {
    rejects("zero_epsilon.toml", &["design.epsilon", "must be positive"]);
}

#[test]
fn nan_delta() {
    rejects(
        "nan_delta.toml",
        &["design.delta", "must be positive", "NaN"],
    );
}

#[test]
fn state_index_out_of_range() {
    rejects(
        "state_index.toml",
        &["adversary.states", "state index 3", "out of range"],
    );
}

#[test]
fn unstable_observer_pole() {
    rejects(
        "bad_pole.toml",
        &["simulation.observer_poles", "pole 2 = 0.5"],
    );
}

#[test]
fn every_fixture_is_rejected_with_exit_code_2() {
    // Fixtures added later are covered too.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("tests/data/bad exists") {
        let path = entry.expect("readable directory").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            rejects(&name, &[]);
            count += 1;
        }
    }
    assert!(count >= 25, "only {count} fixtures");
}
