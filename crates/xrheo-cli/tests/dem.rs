//! The DEM comparison loop through the binary: dumps → `coarse-grain` → `profile` and
//! `compare` against the prescribed field.

mod util;

use std::fmt::Write as _;
use std::path::Path;
use util::{ok, xrheo};
use xrheo_core::io::vtk::read_vti;

/// Two dump files of a jittered lattice of 1 mm grains in a 40 mm cylinder turning at
/// ω = 0.5 rad/s, two timesteps each, and a DEM-only experiment whose grid covers it.
fn scene(dir: &Path) {
    let (omega, radius) = (0.5, 20.0);
    let mut state = 7u64;
    let mut jitter = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.3
    };
    for file in 0..2 {
        let mut text = String::new();
        for step in 0..2 {
            let mut atoms = Vec::new();
            for i in 0..40 {
                for j in 0..40 {
                    for k in 0..12 {
                        let (x, y, z) = (i as f64 - 19.5 + jitter(), j as f64 - 19.5 + jitter(), k as f64 + 0.5);
                        if x.hypot(y) < radius - 0.5 {
                            atoms.push(format!("{x} {y} {z} {} {} 0 0.45", -omega * y, omega * x));
                        }
                    }
                }
            }
            let _ = write!(
                text,
                "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n-20 20\n-20 20\n0 12\n\
                 ITEM: ATOMS x y z vx vy vz radius\n{}\n",
                1000 * (2 * file + step),
                atoms.len(),
                atoms.join("\n")
            );
        }
        std::fs::write(dir.join(format!("dump{file}.liggghts")), text).unwrap();
    }
    // What a user with DEM dumps only writes: time, grid and mask, no [[views]].
    let exp = "[time]\ndt = 0.1\n\n[grid]\nlower = [-20.0, -20.0, 0.0]\nupper = [20.0, 20.0, 12.0]\ncells = [40, 40, 3]\n\n\
               [mask]\nkind = \"cylinder\"\nradius = 20.0\n";
    std::fs::write(dir.join("exp.toml"), exp).unwrap();
}

#[test]
fn coarse_grain_profile_and_compare_recover_a_rigid_rotation() {
    let d = tempfile::tempdir().unwrap();
    scene(d.path());
    let j = ok(&xrheo(
        d.path(),
        &["coarse-grain", "--dump", "dump*.liggghts", "--experiment", "exp.toml", "--out", "cg.vti", "--json"],
    ));
    let j: serde_json::Value = serde_json::from_str(&j).unwrap();
    assert_eq!(j["timesteps"], 4);
    assert!((j["width"].as_f64().unwrap() - 1.8).abs() < 1e-9, "l = 2d with d = 0.9: {j}");
    let cg = read_vti(&d.path().join("cg.vti")).unwrap();
    assert!(cg.array("solid_fraction").is_some() && cg.array("velocity").is_some() && cg.array("order").is_none());
    // Profile at mid-height: the slope of v_θ over the rigid-body slope.
    let j = ok(&xrheo(
        d.path(),
        &[
            "profile",
            "cg.vti",
            "--out",
            "p.csv",
            "--radius",
            "17",
            "--omega",
            "0.5",
            "--heights",
            "6",
            "--png",
            "p.png",
            "--json",
        ],
    ));
    let j: serde_json::Value = serde_json::from_str(&j).unwrap();
    let ratio = j["heights"][0]["slope_ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.01, "m/m_RBM = {ratio}");
    let csv = std::fs::read_to_string(d.path().join("p.csv")).unwrap();
    assert!(csv.starts_with("height,r_over_R") && csv.lines().count() == 11, "{csv}");
    assert!(std::fs::metadata(d.path().join("p.png")).unwrap().len() > 1000);
    // Compare with itself, then with the field shifted by a known offset (built by hand).
    let j = ok(&xrheo(d.path(), &["compare", "cg.vti", "cg.vti", "--out", "same.vti", "--json"]));
    let j: serde_json::Value = serde_json::from_str(&j).unwrap();
    assert_eq!(j["comparison"]["rms"], 0.0);
    let mut shifted = cg.clone();
    let v = shifted.arrays.iter_mut().find(|a| a.name == "velocity").unwrap();
    for (i, x) in v.values.iter_mut().enumerate() {
        *x += [0.25, -0.5, 1.0][i % 3];
    }
    xrheo_core::io::vtk::write_vti(&d.path().join("shifted.vti"), &shifted).unwrap();
    let j = ok(&xrheo(d.path(), &["compare", "shifted.vti", "cg.vti", "--out", "diff.vti", "--json"]));
    let j: serde_json::Value = serde_json::from_str(&j).unwrap();
    let mean: Vec<f64> = j["comparison"]["mean"].as_array().unwrap().iter().map(|m| m.as_f64().unwrap()).collect();
    assert!((mean[0] - 0.25).abs() < 1e-9 && (mean[1] + 0.5).abs() < 1e-9 && (mean[2] - 1.0).abs() < 1e-9, "{mean:?}");
    // A two-view result holds w only: compared per component, with a warning saying so.
    let v = shifted.arrays.iter_mut().find(|a| a.name == "velocity").unwrap();
    for (i, x) in v.values.iter_mut().enumerate() {
        if i % 3 != 2 {
            *x = f64::NAN;
        }
    }
    xrheo_core::io::vtk::write_vti(&d.path().join("w_only.vti"), &shifted).unwrap();
    let o = xrheo(d.path(), &["compare", "w_only.vti", "cg.vti", "--out", "diff_w.vti", "--json"]);
    let j: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    let per = j["comparison"]["per_component"].as_array().unwrap();
    assert_eq!(per.iter().map(|q| q["cells"].as_u64().unwrap()).collect::<Vec<_>>()[..2], [0, 0]);
    assert_eq!(per[2]["cells"], j["comparison"]["points"].as_u64().unwrap() - nan_w(&cg));
    assert!((per[2]["mean"].as_f64().unwrap() - 1.0).abs() < 1e-9 && per[2]["rms"].as_f64().unwrap() > 0.99);
    assert!(o.stderr.contains("compared per component only"), "{:?}", o);
}

/// Points whose w is NaN in a velocity field.
fn nan_w(f: &xrheo_core::field::ImageData) -> u64 {
    f.array("velocity").unwrap().values.iter().skip(2).step_by(3).filter(|v| v.is_nan()).count() as u64
}

#[test]
fn dem_commands_report_bad_input() {
    let d = tempfile::tempdir().unwrap();
    scene(d.path());
    for (args, needle) in [
        (vec!["coarse-grain", "--dump", "none*.x", "--experiment", "exp.toml", "--out", "o.vti"], "no file matches"),
        (
            vec!["coarse-grain", "--dump", "dump*", "--experiment", "exp.toml", "--out", "o.vti", "--frames", "9.."],
            "selects none",
        ),
        (
            vec!["coarse-grain", "--dump", "dump*", "--experiment", "exp.toml", "--out", "o.vti", "--width", "0"],
            "width",
        ),
        (vec!["profile", "missing.vti", "--out", "o.csv", "--radius", "5"], "missing.vti"),
        (vec!["compare", "exp.toml", "exp.toml", "--out", "o.vti"], "not a VTK ImageData"),
    ] {
        let o = xrheo(d.path(), &args);
        let err = o.stderr.clone();
        assert_eq!(Some(o.code), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
        assert!(!d.path().join("o.vti").exists() && !d.path().join("o.csv").exists());
    }
    std::fs::write(d.path().join("bad.liggghts"), "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n2\nnonsense\n").unwrap();
    let o = xrheo(d.path(), &["coarse-grain", "--dump", "bad.liggghts", "--experiment", "exp.toml", "--out", "o.vti"]);
    let err = o.stderr.clone();
    assert!(Some(o.code) == Some(2) && err.contains("bad.liggghts:5"), "{err}");
}
