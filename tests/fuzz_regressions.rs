//! Regression tests from fuzzing (issue 8): every input that once crashed, hung or produced a
//! result contradicting its own claims is replayed through the same harness the fuzz targets
//! use (`fuzz/src/harness.rs`, included below), together with the seed inputs.
//!
//! Saved inputs: `tests/data/fuzz/problem_file/*` (raw problem-file bytes) and
//! `tests/data/fuzz/solvers/*` (the `solvers` target's byte encoding, see `harness::decode`).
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
