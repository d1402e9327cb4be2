//! Inputs that the fuzz targets (`fuzz/`) once crashed on, kept as regression tests: each
//! file in `fuzz/regressions/<target>/` goes through the same code as its target and must
//! give a result or an error, never a panic or a runaway allocation.

use std::path::{Path, PathBuf};
use xrheo_core::io::config::{Experiment, SceneFile, parse_toml};
use xrheo_core::io::dump::parse_dump;
use xrheo_core::io::tiff::TiffStack;
use xrheo_core::stack::FrameSource;

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions").join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    v.sort();
    v
}

#[test]
fn tiff_stack_regressions_are_errors() {
    let files = inputs("tiff_stack");
    assert!(!files.is_empty());
    for f in files {
        let r = TiffStack::open_file(&f).and_then(|mut s| (0..s.len().min(4)).try_for_each(|k| s.frame(k).map(drop)));
        let e = r.expect_err("a corrupt TIFF must be an error");
        let msg = e.to_string();
        assert!(msg.contains(&*f.to_string_lossy()), "the message names the file: {msg}");
        assert!(msg.contains("TIFF") || msg.contains("page"), "and what is wrong: {msg}");
        eprintln!("{msg}");
    }
}

/// `natoms-9e17.dump` claims 9·10¹⁷ atoms: the parser once reserved memory for them before
/// reading a line (found by reading the code while fuzzing); now it is a line-numbered error.
#[test]
fn dump_regressions_are_errors() {
    let files = inputs("dump");
    assert!(!files.is_empty());
    for f in files {
        let text = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
        let msg = parse_dump(&text, &f, 1.0).expect_err("a corrupt dump must be an error").to_string();
        assert!(msg.contains(&*f.to_string_lossy()), "the message names the file: {msg}");
        eprintln!("{msg}");
    }
}

/// Fuzzing has found no crashing configuration yet, so `fuzz/regressions/config/` is empty
/// and this replays nothing until it does.
#[test]
fn config_regressions_are_errors_or_valid() {
    for f in inputs("config") {
        let text = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
        if let Ok(e) = parse_toml::<Experiment>(&text, &f) {
            let _ = e.validate();
        }
        if let Ok(s) = parse_toml::<SceneFile>(&text, &f) {
            let _ = s.validate();
        }
    }
}
