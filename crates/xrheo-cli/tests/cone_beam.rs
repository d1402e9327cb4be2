//! Point-source (cone-beam) views from the scene file to the matched field: the example
//! scene rendered with its two sources at R/s = 0 (parallel), 0.07 (the thesis' 70 mm
//! sample 1 m from the source) and 0.14. Its two views match w only, so the shift a cell's
//! motion along a beam gives (which matching takes out with three views) is left in and the
//! PDFs are read at the centre plane's scale: the error that adds is measured (on the
//! windows' means as they are) and warned about; moving the means to their cells' centres
//! (the default) gains more than it costs. Bad geometry is refused by name.

mod util;

use std::path::Path;
use util::xrheo;

/// The example scene with a wider image (the near side magnifies) and, for `Some(s)`, a
/// point source `s` before the grid centre in both views.
fn scene(dir: &Path, name: &str, source: Option<f64>) -> String {
    let text = std::fs::read_to_string(util::data("example_scene.toml")).unwrap();
    let mut t = text
        .replace("origin = [-20.0, 40.0]\nsize = [201, 201]", "origin = [-24.0, 44.0]\nsize = [241, 241]")
        .replace("origin = [20.0, 40.0]\nsize = [201, 201]", "origin = [24.0, 44.0]\nsize = [241, 241]");
    assert_eq!(t.matches("size = [241, 241]").count(), 2, "the example scene's views");
    if let Some(s) = source {
        t = t.replace(
            "size = [241, 241]",
            &format!("size = [241, 241]\nsource_distance = {s}\ndetector_distance = {}", 1.5 * s),
        );
    }
    std::fs::write(dir.join(name), t).unwrap();
    name.to_string()
}

/// Renders, deconvolves and matches; returns RMS(w) against the truth with the windows'
/// means kept where they are and moved to their cells' centres (the default), and whether
/// the parallel-analysis warning was given.
fn analyse(dir: &Path, source: Option<f64>) -> (f64, f64, bool) {
    let tag = source.map_or("parallel".to_string(), |s| format!("{s}"));
    let file = scene(dir, &format!("scene_{tag}.toml"), source);
    let out = format!("s_{tag}");
    xrheo(dir, &["project", "--scene", &file, "--out", &out]).ok();
    let ex = dir.join(&out);
    let text = std::fs::read_to_string(ex.join("experiment.toml")).unwrap();
    assert_eq!(text.contains("source_distance") && text.contains("centre"), source.is_some(), "{text}");
    let dec = xrheo(
        &ex,
        &[
            "deconvolve",
            "--experiment",
            "experiment.toml",
            "--window",
            "60",
            "--pairs",
            "10",
            "--out",
            "pdfs.h5",
            "--json",
        ],
    )
    .json();
    let warned = dec["views"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v["warnings"].as_array().unwrap().iter().any(|w| w["kind"] == "parallel_analysis"));
    // The PDFs as they are, and (the default) with each window's mean moved to its cells'
    // centre first.
    std::fs::write(ex.join("kept.toml"), text + "\n[matching]\nfootprint = false\n").unwrap();
    let rms = |experiment: &str, out: &str| {
        xrheo(&ex, &["match", "--experiment", experiment, "--pdfs", "pdfs.h5", "--out", out]).ok();
        let cmp = xrheo(&ex, &["compare", "truth.vti", out, "--out", "d.vti", "--json"]).json();
        cmp["comparison"]["per_component"][2]["rms"].as_f64().unwrap()
    };
    (rms("kept.toml", "kept.vti"), rms("experiment.toml", "v.vti"), warned)
}

#[test]
fn a_parallel_analysis_of_cone_beam_radiographs_is_warned_and_its_error_measured() {
    let d = tempfile::tempdir().unwrap();
    let (parallel, moved0, w0) = analyse(d.path(), None);
    let (thesis, moved1, w1) = analyse(d.path(), Some(286.0));
    let (near, moved2, w2) = analyse(d.path(), Some(143.0));
    eprintln!(
        "RMS(w)/U_max, the windows' means as they are: parallel {:.4}, R/s 0.07 {:.4}, R/s 0.14 {:.4}; moved to \
         their cells' centres: {:.4}, {:.4}, {:.4}",
        parallel / 10.0,
        thesis / 10.0,
        near / 10.0,
        moved0 / 10.0,
        moved1 / 10.0,
        moved2 / 10.0
    );
    assert!(!w0 && w1 && w2, "warned: parallel {w0}, 0.07 {w1}, 0.14 {w2}");
    assert!(parallel < 0.2 * 10.0, "the parallel scene itself: RMS(w) {parallel}");
    // The assumption costs accuracy, more the nearer the source: measured on the PDFs'
    // means as they are, where nothing else moves them.
    assert!(near > 1.02 * parallel && near >= thesis, "RMS(w) {parallel} / {thesis} / {near}");
    // Moving the means gains more than the assumption costs here, at every distance.
    for (m, k) in [(moved0, parallel), (moved1, thesis), (moved2, near)] {
        assert!(m < k, "moved {m} against kept {k}");
    }
}

#[test]
fn point_source_geometry_that_cannot_be_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    for (s, det, needle) in [
        ("15.0", "40.0", "the source"),
        ("100.0", "110.0", "detector_distance 110 is within the grid"),
        ("100.0", "80.0", "source_distance < detector_distance"),
    ] {
        let file = scene(d.path(), "bad.toml", None);
        let text = std::fs::read_to_string(d.path().join(&file)).unwrap().replacen(
            "size = [241, 241]",
            &format!("size = [241, 241]\nsource_distance = {s}\ndetector_distance = {det}"),
            1,
        );
        std::fs::write(d.path().join(&file), text).unwrap();
        xrheo(d.path(), &["project", "--scene", &file, "--out", "bad"]).input_error(&["bad.toml", "view", needle]);
        assert!(!d.path().join("bad/experiment.toml").exists());
    }
}
