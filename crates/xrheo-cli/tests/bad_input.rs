//! Bad input through the real binary: non-zero exit (2), a one-line message naming the file
//! and what was expected, no panic, and no output left behind.

use std::path::{Path, PathBuf};
use std::process::Command;

struct Run {
    code: i32,
    stderr: String,
}

fn xrheo(dir: &Path, args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_xrheo")).current_dir(dir).args(args).arg("-q").output().unwrap();
    Run { code: out.status.code().unwrap_or(-1), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

fn assert_input_error(r: &Run, needles: &[&str]) {
    assert_eq!(r.code, 2, "exit code; stderr: {}", r.stderr);
    assert!(!r.stderr.contains("panicked") && !r.stderr.contains("RUST_BACKTRACE"), "{}", r.stderr);
    for n in needles {
        assert!(r.stderr.contains(n), "expected `{n}` in: {}", r.stderr);
    }
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn unknown_scene_key_is_an_error_naming_file_and_key() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example()).unwrap().replace("[scene]\n", "[scene]\nframez = 3\n");
    std::fs::write(d.path().join("s.toml"), text).unwrap();
    let r = xrheo(d.path(), &["project", "--scene", "s.toml", "--out", "out"]);
    assert_input_error(&r, &["s.toml", "unknown field `framez`"]);
    assert!(files(&d.path().join("out")).is_empty(), "no output on error");
}

#[test]
fn non_orthogonal_view_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example()).unwrap().replacen("columns = \"+Y\"", "columns = \"+X\"", 1);
    std::fs::write(d.path().join("s.toml"), text).unwrap();
    let r = xrheo(d.path(), &["project", "--scene", "s.toml", "--out", "out"]);
    assert_input_error(&r, &["s.toml", "not orthogonal"]);
}

/// Renders the example once into `dir/ex`.
fn rendered(dir: &Path) -> PathBuf {
    let r = xrheo(dir, &["project", "--scene", example().to_str().unwrap(), "--out", "ex"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    dir.join("ex")
}

#[test]
fn missing_stack_and_short_stack_and_grid_mismatch() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    // Too many pairs for the stack.
    let r = xrheo(
        &ex,
        &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--pairs", "80"],
    );
    assert_input_error(&r, &["x.tif", "frames", "--pairs"]);
    assert!(!ex.join("pdfs.h5").exists());
    // A missing stack file.
    std::fs::rename(ex.join("y.tif"), ex.join("y_moved.tif")).unwrap();
    let r = xrheo(
        &ex,
        &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--pairs", "10"],
    );
    assert!(r.code != 0 && r.stderr.contains("y.tif"), "{}", r.stderr);
    std::fs::rename(ex.join("y_moved.tif"), ex.join("y.tif")).unwrap();
    // PDFs from another experiment (different grid) given to match.
    let r = xrheo(
        &ex,
        &[
            "deconvolve",
            "--experiment",
            "experiment.toml",
            "--out",
            "pdfs.h5",
            "--window",
            "60",
            "--pairs",
            "10",
            "--max-shift",
            "12",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let other = std::fs::read_to_string(ex.join("experiment.toml")).unwrap().replacen(
        "    9,\n    9,\n    9,\n",
        "    7,\n    7,\n    7,\n",
        1,
    );
    std::fs::write(ex.join("other.toml"), other).unwrap();
    let r = xrheo(&ex, &["match", "--experiment", "other.toml", "--pdfs", "pdfs.h5", "--out", "v.vti"]);
    assert_input_error(&r, &["pdfs.h5", "another experiment"]);
    assert!(!ex.join("v.vti").exists());
    // And the right experiment works.
    let r = xrheo(
        &ex,
        &[
            "match",
            "--experiment",
            "experiment.toml",
            "--pdfs",
            "pdfs.h5",
            "--out",
            "v.vti",
            "--paths",
            "200",
            "--best",
            "10",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(ex.join("v.vti").exists());
}

#[test]
fn zero_pixel_names_file_and_frame() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    // Rewrite x.tif with a zero pixel in frame 3 (via the core writer).
    let mut src = xrheo_core::io::tiff::TiffStack::open_file(&ex.join("x.tif")).unwrap();
    use xrheo_core::stack::FrameSource;
    let frames: Vec<_> = (0..src.len())
        .map(|k| {
            let mut f = src.frame(k).unwrap();
            if k == 3 {
                f[[10, 12]] = 0.0;
            }
            Ok(f)
        })
        .collect();
    xrheo_core::io::tiff::write_stack(&ex.join("x.tif"), xrheo_core::io::tiff::TiffFormat::F32, frames.into_iter())
        .unwrap();
    let r = xrheo(
        &ex,
        &[
            "deconvolve",
            "--experiment",
            "experiment.toml",
            "--out",
            "pdfs.h5",
            "--window",
            "60",
            "--pairs",
            "10",
            "--views",
            "x",
        ],
    );
    assert_input_error(&r, &["x.tif: frame 3", "row 10, column 12", "positive"]);
}
