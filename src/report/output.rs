//! Atomic output files: every file the tool writes appears complete or not at all, and a
//! directory of outputs is complete exactly when its `manifest.json` exists.
//!
//! A file is written to a hidden temporary name in its own directory (`.partial-<pid>-<name>`),
//! flushed to disk and renamed over the final name (a rename within one directory is atomic on
//! POSIX file systems), so a run killed mid-write leaves at most a stray `.partial` file, never a
//! truncated output. [`OutputDir::finish`] writes `manifest.json` last, listing every file with
//! its size and SHA-256; it is removed when the directory is opened, so a killed run leaves none.

use serde::Serialize;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The name of the manifest written last into an output directory.
pub const MANIFEST: &str = "manifest.json";

/// Errors of the output layer.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output directory is not usable.
    #[error("output directory {path}: {reason}")]
    Directory {
        /// The directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be rendered.
    #[error("{name}: {reason}")]
    Render {
        /// The file.
        name: String,
        /// The renderer's account.
        reason: String,
    },
}

/// The temporary name next to `path` that [`write_atomic`] writes before renaming.
fn partial_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The final name stays at the end: writers that pick the format by extension (PNG) agree.
    path.with_file_name(format!(".partial-{}-{name}", std::process::id()))
}

/// Write `path` atomically with `write`, which fills the temporary file it is given.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), OutputError> {
    let tmp = partial_name(path);
    let fail = |source: std::io::Error| OutputError::Write {
        path: path.to_path_buf(),
        source,
    };
    if let Err(reason) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(std::io::Error::other(reason)));
    }
    let synced = std::fs::File::open(&tmp).and_then(|f| f.sync_all());
    if let Err(e) = synced.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    Ok(())
}

/// Write `bytes` to `path` atomically (temporary file in the same directory, flushed, renamed).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
        f.write_all(bytes).map_err(|e| e.to_string())
    })
}

/// One file of a manifest.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ManifestEntry {
    /// Path relative to the output directory.
    pub name: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256 of the contents, lower-case hex.
    pub sha256: String,
}

/// SHA-256 of a file, lower-case hex.
pub fn sha256_file(path: &Path) -> std::io::Result<String> {
    let data = std::fs::read(path)?;
    let digest = Sha256::digest(&data);
    Ok(digest.iter().map(|b| format!("{b:02x}")).collect())
}

/// An output directory: the files written into it and, at the end, its manifest.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    files: Vec<String>,
}

impl OutputDir {
    /// Create `dir` (and `subdirs` in it) if needed, check it is writable, and remove a
    /// manifest left by an earlier run (the directory is incomplete until [`Self::finish`]).
    pub fn open(dir: &Path, subdirs: &[&str]) -> Result<Self, OutputError> {
        prepare_dir(dir, subdirs)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            files: Vec::new(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The files written so far (relative names, in order).
    pub fn files(&self) -> &[String] {
        &self.files
    }

    /// Write `dir/name` atomically and record it.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        write_atomic(&self.dir.join(name), bytes)?;
        self.record(name);
        Ok(())
    }

    /// Write `dir/name` atomically with `write` (given the temporary path) and record it.
    pub fn write_with(
        &mut self,
        name: &str,
        write: impl FnOnce(&Path) -> Result<(), String>,
    ) -> Result<(), OutputError> {
        write_atomic_with(&self.dir.join(name), write)?;
        self.record(name);
        Ok(())
    }

    /// Write a figure as `dir/stem.svg` and `dir/stem.png`, each atomically, and record both.
    pub fn write_figure(
        &mut self,
        stem: &str,
        fig: &crate::report::plot::Figure,
    ) -> Result<(), OutputError> {
        write_figure_files(&self.dir, stem, fig)?;
        self.record(&format!("{stem}.svg"));
        self.record(&format!("{stem}.png"));
        Ok(())
    }

    fn record(&mut self, name: &str) {
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
    }

    /// Write `manifest.json` (last, atomically): every recorded file with its size and SHA-256.
    /// Returns the entries.
    pub fn finish(&self) -> Result<Vec<ManifestEntry>, OutputError> {
        write_manifest(&self.dir, &self.files)
    }
}

/// Create `dir` (and `subdirs` in it) if needed, check it is writable, and remove a manifest left
/// by an earlier run (the directory is incomplete until [`write_manifest`]).
pub fn prepare_dir(dir: &Path, subdirs: &[&str]) -> Result<(), OutputError> {
    let bad = |reason: String| OutputError::Directory {
        path: dir.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(bad("exists and is not a directory".into()));
    }
    for sub in std::iter::once(&"").chain(subdirs) {
        std::fs::create_dir_all(dir.join(sub))
            .map_err(|e| bad(format!("cannot create the directory: {e}")))?;
    }
    let probe = partial_name(&dir.join("write-probe"));
    std::fs::write(&probe, b"").map_err(|e| bad(format!("not writable: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    let manifest = dir.join(MANIFEST);
    if manifest.exists() {
        std::fs::remove_file(&manifest)
            .map_err(|e| bad(format!("cannot remove the old {MANIFEST}: {e}")))?;
    }
    Ok(())
}

/// Write a figure as `dir/stem.svg` and `dir/stem.png`, each atomically.
pub fn write_figure_files(
    dir: &Path,
    stem: &str,
    fig: &crate::report::plot::Figure,
) -> Result<(), OutputError> {
    use crate::report::plot;
    let svg = plot::to_svg_string(fig).map_err(|e| OutputError::Render {
        name: format!("{stem}.svg"),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    write_atomic_with(&dir.join(format!("{stem}.png")), |tmp| {
        plot::write_png(fig, tmp).map_err(|e| e.to_string())
    })
}

/// Write `dir/manifest.json` (last, atomically): every file of `files` (relative names) with its
/// size and SHA-256. Returns the entries.
pub fn write_manifest(dir: &Path, files: &[String]) -> Result<Vec<ManifestEntry>, OutputError> {
    let mut entries = Vec::with_capacity(files.len());
    for name in files {
        let path = dir.join(name);
        let fail = |source| OutputError::Write {
            path: path.clone(),
            source,
        };
        let bytes = std::fs::metadata(&path).map_err(fail)?.len();
        let sha256 = sha256_file(&path).map_err(fail)?;
        entries.push(ManifestEntry {
            name: name.clone(),
            bytes,
            sha256,
        });
    }
    #[derive(Serialize)]
    struct Manifest<'a> {
        program: String,
        files: &'a [ManifestEntry],
    }
    let json = serde_json::to_string_pretty(&Manifest {
        program: format!("advobs {}", env!("CARGO_PKG_VERSION")),
        files: &entries,
    })
    .map_err(|e| OutputError::Write {
        path: dir.join(MANIFEST),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&dir.join(MANIFEST), json.as_bytes())?;
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc_is_the_fips_180_value() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("abc");
        write_atomic(&p, b"abc").unwrap();
        // FIPS 180-2, Appendix B.1.
        assert_eq!(
            sha256_file(&p).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_directory_is_complete_only_after_finish() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(MANIFEST), b"stale").unwrap();
        let mut out = OutputDir::open(dir.path(), &["figures"]).unwrap();
        assert!(!dir.path().join(MANIFEST).exists(), "stale manifest kept");
        out.write("a.txt", b"hello\n").unwrap();
        out.write("figures/b.csv", b"x\n1\n").unwrap();
        let entries = out.finish().unwrap();
        assert_eq!(entries.len(), 2);
        assert_eq!(entries[0].bytes, 6);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(MANIFEST)).unwrap())
                .unwrap();
        assert_eq!(m["files"][1]["name"], "figures/b.csv");
        // No temporary file is left behind.
        let stray: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(".partial-"))
            .collect();
        assert!(stray.is_empty());
    }
}
