//! Atomic outputs (issue 19): a run killed halfway leaves no truncated output file and no
//! `manifest.json`; a finished run's manifest lists every file with its true size and SHA-256.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn advobs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
}

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// Every regular output file under `dir` (temporary `.partial-*` files excluded).
fn outputs(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(outputs(&p));
        } else if !e.file_name().to_string_lossy().starts_with(".partial-") {
            out.push(p);
        }
    }
    out
}

/// A file is complete by its format's own end marker.
fn assert_complete(p: &Path) {
    let bytes = std::fs::read(p).unwrap();
    let name = p.display();
    assert!(!bytes.is_empty(), "{name} is empty");
    match p.extension().and_then(|e| e.to_str()) {
        Some("json") => {
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("{name} is not complete JSON: {e}"));
        }
        Some("png") => {
            // The last chunk of a PNG is IEND (length 0, type, CRC): the file ends with it.
            assert!(bytes.starts_with(b"\x89PNG"), "{name}: no PNG signature");
            assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND", "{name}");
        }
        Some("svg") => {
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.trim_end().ends_with("</svg>"), "{name} is truncated");
        }
        Some("html") => {
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.trim_end().ends_with("</html>"), "{name} is truncated");
        }
        Some("csv" | "md") => assert_eq!(bytes.last(), Some(&b'\n'), "{name} is truncated"),
        _ => {}
    }
}

#[test]
fn a_killed_reproduce_leaves_complete_files_and_no_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let mut child = advobs()
        .args(["reproduce", "--quick", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill (SIGKILL) as soon as the first output files exist: mid-way through writing them.
    let start = Instant::now();
    let mut killed_running = false;
    while start.elapsed() < Duration::from_secs(600) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if !outputs(&out).is_empty() {
            child.kill().unwrap();
            killed_running = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.wait().unwrap();
    assert!(killed_running, "reproduce ended before any file appeared");
    assert!(
        !out.join("manifest.json").exists(),
        "a killed run left a manifest"
    );
    let files = outputs(&out);
    assert!(!files.is_empty());
    for f in &files {
        assert_complete(f);
    }
}

#[test]
fn a_finished_run_lists_every_file_in_its_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = advobs()
        .args([
            "simulate",
            &example("intuitive.toml"),
            "--nominal",
            "--t-end",
            "2",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let listed: Vec<&serde_json::Value> = manifest["files"].as_array().unwrap().iter().collect();
    let mut on_disk: Vec<String> = outputs(&out)
        .iter()
        .map(|p| p.strip_prefix(&out).unwrap().to_string_lossy().into_owned())
        .filter(|n| n != "manifest.json")
        .collect();
    on_disk.sort();
    let mut names: Vec<String> = listed
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect();
    names.sort();
    assert_eq!(names, on_disk);
    for e in listed {
        let p = out.join(e["name"].as_str().unwrap());
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(e["bytes"].as_u64(), Some(bytes.len() as u64));
        assert_eq!(e["sha256"].as_str().unwrap().len(), 64);
        assert_complete(&p);
    }
    // A second run into the same directory first removes the manifest, then rewrites it.
    let again = advobs()
        .args([
            "simulate",
            &example("intuitive.toml"),
            "--nominal",
            "--t-end",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(0));
    assert!(out.join("manifest.json").exists());
}

#[test]
fn generate_writes_its_files_atomically_with_a_manifest_last() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("net");
    let o = advobs()
        .args(["generate", "network", "--nodes", "60", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let mut names: Vec<String> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["A.mtx", "B.mtx", "C.mtx", "Cq.mtx", "E.mtx", "problem.toml"]
    );
    // Nothing else on disk (no temporary file left), and every listed file is whole: its size
    // and SHA-256 are the manifest's, and the problem file loads.
    let mut on_disk: Vec<String> = outputs(&out)
        .iter()
        .map(|p| p.strip_prefix(&out).unwrap().to_string_lossy().into_owned())
        .filter(|n| n != "manifest.json")
        .collect();
    on_disk.sort();
    assert_eq!(on_disk, names);
    let partial = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".partial-"))
        .count();
    assert_eq!(partial, 0, "temporary files left");
    for e in manifest["files"].as_array().unwrap() {
        let p = out.join(e["name"].as_str().unwrap());
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(e["bytes"].as_u64(), Some(bytes.len() as u64));
        assert_eq!(
            e["sha256"].as_str().unwrap(),
            advobs::report::output::sha256_file(&p).unwrap()
        );
    }
    advobs::model::LoadedProblem::load(&out.join("problem.toml")).expect("the problem loads");
    // A file in the way of the directory is a one-line input error (exit 2), nothing written.
    let blocked = dir.path().join("blocked");
    std::fs::write(&blocked, b"x").unwrap();
    let o = advobs()
        .args(["generate", "network", "--nodes", "60", "--out"])
        .arg(&blocked)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(String::from_utf8_lossy(&o.stderr).lines().count(), 1);
}
