//! `xrheo fabric` end to end: render the rice example, measure its fabric in lab
//! coordinates, read the `.vti` back and compare with the prescribed director field.

mod util;

use std::path::{Path, PathBuf};
use util::xrheo;
use xrheo_core::io::vtk::read_vti;

fn rendered(dir: &Path) -> PathBuf {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/rice_scene.toml");
    let o = xrheo(dir, &["project", "--scene", scene.to_str().unwrap(), "--out", "rice"]);
    assert!((o.code == 0), "{}", o.stderr.clone());
    dir.join("rice")
}

/// 32 independent packings of the 60 mm rice slab (director 10° + 2°/mm · x), written as
/// a multi-page TIFF with an experiment file naming its view; returns the folder.
fn independent_packings(dir: &Path) -> PathBuf {
    use xrheo_core::io::{config, tiff};
    use xrheo_core::stack::FrameSource;
    use xrheo_core::synthetic::{director_field, slab_radiographs, slab_view};
    let view = slab_view(60.0, 168).unwrap();
    let mut src =
        slab_radiographs(xrheo_core::particle::Shape::rice(), 60.0, &director_field(10.0, 2.0), &view, 32).unwrap();
    let n = src.len();
    tiff::write_stack(&dir.join("slab.tif"), tiff::TiffFormat::F32, (0..n).map(|k| src.frame(k))).unwrap();
    let grid = xrheo_core::geom::Grid { lower: [0.0; 3], upper: [60.0, 60.0, 16.0], cells: [4, 4, 1] };
    let exp = config::Experiment::new(config::TimeSpec { dt: 0.1, lag: 1 }, grid, None, vec![view]);
    config::write_toml(&dir.join("slab.toml"), &exp).unwrap();
    dir.to_path_buf()
}

#[test]
fn rice_field_in_lab_coordinates_matches_the_prescribed_directors() {
    let d = tempfile::tempdir().unwrap();
    let r = independent_packings(d.path());
    let o = xrheo(
        &r,
        &[
            "fabric",
            "slab.tif",
            "--out",
            "fabric.vti",
            "--png",
            "fabric.png",
            "--view",
            "slab.toml:z",
            "--per-frame",
            "frames.h5",
            "--frames",
            "0..32",
            "--json",
        ],
    );
    assert!((o.code == 0), "{}", o.stderr.clone());
    let json: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(json["frames"], serde_json::json!([0, 32]));
    assert_eq!(json["summary"]["undetermined"], 0);
    let img = read_vti(&r.join("fabric.vti")).unwrap();
    assert_eq!(img.dims, [6, 6, 1]);
    let (angle, order, dir) =
        (img.array("angle").unwrap(), img.array("order").unwrap(), img.array("director").unwrap());
    let mut sq = 0.0;
    for k in 0..img.points() {
        // Lab x of the point; the view's columns are +X and rows +Y, so image angle = lab angle.
        let x = img.origin[0] + (k % 6) as f64 * img.spacing[0];
        let e = (angle.values[k] - (10.0 + 2.0 * x)).rem_euclid(180.0);
        sq += e.min(180.0 - e).powi(2);
        let lab = (dir.values[3 * k + 1]).atan2(dir.values[3 * k]).to_degrees().rem_euclid(180.0);
        assert!((lab - angle.values[k]).abs() < 1e-6, "director and angle disagree at point {k}");
        assert!(order.values[k] > 0.3, "order {} at point {k}", order.values[k]);
    }
    let rms = (sq / img.points() as f64).sqrt();
    assert!(rms < 2.0, "rms angle error {rms:.2}° over 32 frames");
    assert!(std::fs::metadata(r.join("fabric.png")).unwrap().len() > 1000);
    assert!(std::fs::metadata(r.join("frames.h5")).unwrap().len() > 1000);
}

#[test]
fn bad_fabric_input_is_reported_with_no_output() {
    let d = tempfile::tempdir().unwrap();
    let r = rendered(d.path());
    for (args, needle) in [
        (vec!["fabric", "z.tif", "--out", "f.vti", "--frames", "5..100"], "beyond the 2 frames"),
        (vec!["fabric", "z.tif", "--out", "f.vti", "--frames", "five"], "--frames `five`"),
        (vec!["fabric", "z.tif", "--out", "f.vti", "--patch", "400"], "do not fit"),
        (vec!["fabric", "z.tif", "--out", "f.vti", "--overlap", "1.0"], "overlap"),
        (vec!["fabric", "missing.tif", "--out", "f.vti"], "missing.tif"),
        (vec!["fabric", "z.tif", "--out", "f.vti", "--view", "experiment.toml:q"], "q"),
    ] {
        let o = xrheo(&r, &args);
        let err = o.stderr.clone();
        assert_eq!(Some(o.code), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
        assert!(!r.join("f.vti").exists(), "{args:?} left an output");
    }
    let exp = std::fs::read_to_string(r.join("experiment.toml")).unwrap() + "\n[fabric]\npatch = 32\npatches = 3\n";
    std::fs::write(r.join("bad.toml"), exp).unwrap();
    let o = xrheo(&r, &["fabric", "z.tif", "--out", "f.vti", "--view", "bad.toml:z"]);
    let err = o.stderr.clone();
    assert!(Some(o.code) == Some(2) && err.contains("unknown field `patches`"), "{err}");
}
