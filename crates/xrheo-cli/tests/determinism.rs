//! the same seed gives a bit-identical `velocity.vti` for any thread count.

mod util;

use std::path::Path;

fn xrheo(dir: &Path, threads: &str, args: &[&str]) {
    util::xrheo_env(dir, &[("RAYON_NUM_THREADS", threads)], args).ok();
}

#[test]
fn velocity_vti_is_bit_identical_with_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml");
    xrheo(d.path(), "2", &["project", "--scene", scene.to_str().unwrap(), "--out", "ex"]);
    let ex = d.path().join("ex");
    let dec = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "10", "--max-shift", "12"];
    xrheo(&ex, "1", &[&dec[..], &["--out", "p1.h5"]].concat());
    xrheo(&ex, "2", &[&dec[..], &["--out", "p2.h5"]].concat());
    let m = |pdfs: &str, out: &str| {
        ["match", "--experiment", "experiment.toml", "--pdfs", pdfs, "--out", out, "--paths", "500", "--best", "20"]
            .map(String::from)
    };
    let m1 = m("p1.h5", "v1.vti");
    let m2 = m("p2.h5", "v2.vti");
    xrheo(&ex, "1", &m1.iter().map(String::as_str).collect::<Vec<_>>());
    xrheo(&ex, "2", &m2.iter().map(String::as_str).collect::<Vec<_>>());
    let (a, b) = (std::fs::read(ex.join("v1.vti")).unwrap(), std::fs::read(ex.join("v2.vti")).unwrap());
    assert!(a.len() > 1000);
    assert!(a == b, "velocity.vti differs between 1 and 2 threads");
}
