//! Every `.vti` the commands write, read back by the VTK library itself.
//!
//! xrheo writes VTK XML without linking VTK, so a real reader has to agree with it on
//! dimensions, origin, spacing, array names, component counts and every value (NaN included).
//! The reader is Python's `vtk` in a virtual environment that `scripts/vtk_venv.sh` makes and
//! `.ci/run` points to through `XRHEO_VTK_PYTHON`. Without that variable the test says it is
//! skipped and why on a developer's machine, and fails under `CI=true`, where a missing reader
//! is a broken install, not a reason to pass; with it, any disagreement or VTK error fails.

mod util;

use std::path::Path;
use std::process::Command;
use util::{in_ci, root};
use xrheo_core::io::vtk::read_vti;

fn xrheo(dir: &Path, args: &[&str]) {
    util::xrheo(dir, args).ok();
}

/// Runs every command that writes a `.vti` and returns the files.
fn write_all(ex: &Path) -> Vec<&'static str> {
    let dec = ["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--pairs", "10"];
    xrheo(ex, &dec);
    let m = ["match", "--experiment", "experiment.toml", "--pdfs", "pdfs.h5", "--out", "velocity.vti"];
    xrheo(ex, &[&m[..], &["--paths", "200", "--best", "10"]].concat());
    xrheo(ex, &["fabric", "x.tif", "--out", "fabric.vti", "--patch", "32"]);
    xrheo(ex, &["fabric", "y.tif", "--out", "fabric_lab.vti", "--patch", "32", "--view", "experiment.toml:y"]);
    let dump = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n-20 20\n-20 20\n0 40\n\
                ITEM: ATOMS id type x y z vx vy vz radius\n1 1 0 0 10 1 0 0 1\n2 1 5 0 20 0 1 0 1\n\
                3 1 -5 3 30 0 0 1 1.5\n";
    std::fs::write(ex.join("d.dump"), dump).unwrap();
    xrheo(ex, &["coarse-grain", "--dump", "d.dump", "--experiment", "experiment.toml", "--out", "coarse.vti"]);
    xrheo(ex, &["compare", "coarse.vti", "truth.vti", "--out", "diff.vti"]);
    vec!["truth.vti", "x.vti", "y.vti", "velocity.vti", "fabric.vti", "fabric_lab.vti", "coarse.vti", "diff.vti"]
}

#[test]
fn vtk_reads_every_vti_as_xrheo_wrote_it() {
    let Some(python) = std::env::var_os("XRHEO_VTK_PYTHON").filter(|p| !p.is_empty()) else {
        let why = "XRHEO_VTK_PYTHON is not set (run `bash scripts/vtk_venv.sh` and export the path it prints; \
                   `make test` does)";
        assert!(!in_ci(), "under CI a missing VTK reader fails: {why}");
        eprintln!("SKIPPED vtk_reads_every_vti_as_xrheo_wrote_it: {why}");
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let scene = root().join("data/example_scene.toml");
    xrheo(d.path(), &["project", "--scene", scene.to_str().unwrap(), "--out", "ex"]);
    let ex = d.path().join("ex");
    let files = write_all(&ex);
    let out = Command::new(&python)
        .arg(root().join("scripts/vtk_readback.py"))
        .args(&files)
        .current_dir(&ex)
        .output()
        .expect("run the VTK reader");
    assert!(out.status.success(), "VTK reader failed: {}", String::from_utf8_lossy(&out.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for f in files {
        let ours = read_vti(&ex.join(f)).unwrap();
        let vtk = &seen[f];
        let v3 = |k: &str| -> Vec<f64> { vtk[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let dims: Vec<usize> = v3("dims").iter().map(|&x| x as usize).collect();
        assert_eq!(dims, ours.dims, "{f}: dimensions");
        assert_eq!(v3("origin"), ours.origin, "{f}: origin");
        assert_eq!(v3("spacing"), ours.spacing, "{f}: spacing");
        let points = ours.dims.iter().product::<usize>();
        assert_eq!(vtk["points"].as_u64().unwrap() as usize, points, "{f}: points");
        let arrays = vtk["arrays"].as_array().unwrap();
        let names: Vec<&str> = arrays.iter().map(|a| a["name"].as_str().unwrap()).collect();
        assert_eq!(names, ours.arrays.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(), "{f}: array names");
        for (a, o) in arrays.iter().zip(&ours.arrays) {
            assert_eq!(a["components"].as_u64().unwrap() as usize, o.components, "{f}/{}: components", o.name);
            assert_eq!(a["tuples"].as_u64().unwrap() as usize, points, "{f}/{}: tuples", o.name);
            let values = a["values"].as_array().unwrap();
            assert_eq!(values.len(), o.values.len(), "{f}/{}: value count", o.name);
            for (i, (x, y)) in values.iter().zip(&o.values).enumerate() {
                match x.as_f64() {
                    None => assert!(y.is_nan(), "{f}/{}[{i}]: VTK sees NaN, xrheo wrote {y}", o.name),
                    Some(x) => assert_eq!(x.to_bits(), y.to_bits(), "{f}/{}[{i}]: VTK {x}, xrheo {y}", o.name),
                }
            }
        }
        let finite = ours.arrays.iter().flat_map(|a| &a.values).filter(|v| v.is_finite()).count();
        assert!(finite > 0, "{f}: no finite value to compare");
        eprintln!("{f}: VTK {} agrees on {} arrays, {points} points", vtk["vtk_version"], ours.arrays.len());
    }
}
