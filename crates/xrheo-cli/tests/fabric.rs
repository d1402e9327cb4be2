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

/// Rendered frames of `shape` (the packings of `seeds`, one frame each) given to PynamiX
/// 0.35's `orientation_map` and to xrheo, on the same 48 px patches every 24 px (PynamiX's
/// grid stops one patch short of xrheo's at the far edges): xrheo's field, and PynamiX's
/// order and orientation per patch.
fn with_pynamix(
    py: &str,
    dir: &Path,
    shape: xrheo_core::particle::Shape,
    o: &xrheo_core::synthetic::Orientation,
    seeds: std::ops::Range<u64>,
) -> (xrheo_core::fabric::FabricField, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    use xrheo_core::fabric::{FabricSettings, fabric_stack};
    use xrheo_core::io::tiff;
    use xrheo_core::stack::FrameSource;
    use xrheo_core::synthetic::{slab_packings, slab_view};
    let view = slab_view(60.0, 168).unwrap();
    let mut src = slab_packings(shape, 60.0, o, &view, seeds).unwrap();
    let stack = dir.join("frames.tif");
    tiff::write_stack(&stack, tiff::TiffFormat::F32, (0..src.len()).map(|k| src.frame(k))).unwrap();
    let out = std::process::Command::new(py)
        .arg(util::root().join("scripts/pynamix_fabric.py"))
        .args([stack.to_str().unwrap(), "48", "24", dir.join("peer.json").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "pynamix_fabric.py: {}", String::from_utf8_lossy(&out.stderr));
    let peer: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("peer.json")).unwrap()).unwrap();
    let grid = |k: &str| -> Vec<Vec<f64>> {
        peer[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect())
            .collect()
    };
    let field = fabric_stack(&mut src, &FabricSettings::default(), None, false, &|_, _| {}).unwrap();
    (field, grid("order"), grid("orient"))
}

#[test]
fn floor_and_angle_error_beside_pynamix_on_the_same_frames() {
    use xrheo_core::particle::Shape;
    use xrheo_core::synthetic::{director_field, slab_view, truth_angles};
    let Some(py) = util::peer_python("PynamiX") else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    // Three seeds of 4 frames each.
    let groups = (0..3u64).map(|g| 100 + 4 * g..104 + 4 * g);
    let (mut ours, mut debiased, mut theirs, mut m) = (0.0, 0.0, 0.0, 0.0);
    let (mut e_ours, mut e_theirs) = (Vec::new(), Vec::new());
    let o = director_field(10.0, 2.0);
    let diff = |x: f64, y: f64| ((x - y + 90.0).rem_euclid(180.0) - 90.0).abs();
    for seeds in groups {
        // Spheres: no alignment, so every order read is floor.
        let (f, peer, _) = with_pynamix(&py, d.path(), Shape::glass_bead(), &director_field(60.0, 0.0), seeds.clone());
        let (raw, deb) = (f.order(), f.order_debiased());
        for (i, row) in peer.iter().enumerate() {
            for (j, &p) in row.iter().enumerate() {
                ours += raw[[i, j]];
                debiased += deb[[i, j]];
                theirs += p;
                m += 1.0;
            }
        }
        // Prolate grains, the director turning 2°/mm across the image. PynamiX's
        // orientation is the dominant wavevector's angle atan2(row, column): the long
        // axis lies 90° from it.
        let (f, _, orient) = with_pynamix(&py, d.path(), Shape::rice(), &o, seeds);
        let truth = truth_angles(&f, &slab_view(60.0, 168).unwrap(), &o);
        let a = f.angle();
        for (i, row) in orient.iter().enumerate() {
            for (j, &w) in row.iter().enumerate() {
                e_ours.push(diff(a[[i, j]], truth[[i, j]]));
                e_theirs.push(diff(w + 90.0, truth[[i, j]]));
            }
        }
    }
    let (ours, debiased, theirs) = (ours / m, debiased / m, theirs / m);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (e_ours, e_theirs) = (median(e_ours), median(e_theirs));
    eprintln!(
        "3 seeds × 4 frames, {m} patches: spheres' mean order xrheo {ours:.3} raw, {debiased:+.3} debiased, \
         PynamiX {theirs:.3}; rice median angle error xrheo {e_ours:.2}°, PynamiX {e_theirs:.2}°"
    );
    assert!(debiased.abs() < 0.03 && theirs > 0.05, "floor: debiased {debiased:+.3}, PynamiX {theirs:.3}");
    assert!(e_theirs < 5.0, "PynamiX's angle read in another convention: {e_theirs:.2}°");
    assert!(e_ours <= 1.2 * e_theirs, "angle: xrheo {e_ours:.2}°, PynamiX {e_theirs:.2}°");
}
