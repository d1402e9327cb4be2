//! The pixel-noise spike removal through the binary: on by default, `--pixel-noise keep`
//! turns it off, and the share removed reaches the `--json` summary and `<view>.vti`. The
//! symmetric pairs likewise: on by default, `--symmetric off` gives the one-way form.

mod util;

use std::path::Path;

fn xrheo(dir: &Path, args: &[&str]) -> String {
    util::xrheo(dir, args).ok().to_owned()
}

#[test]
fn pixel_noise_is_removed_by_default_and_reported() {
    let d = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml");
    xrheo(d.path(), &["project", "--scene", scene.to_str().unwrap(), "--out", "ex"]);
    let ex = d.path().join("ex");
    let dec = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "10", "--max-shift", "12"];
    let run = |extra: &[&str], out: &str| -> serde_json::Value {
        let j = xrheo(&ex, &[&dec[..], extra, &["--out", out, "--json"]].concat());
        serde_json::from_str(&j).unwrap()
    };
    // Measured on this scene (noise-free renders of sharp-edged spheres): 0.019–0.020.
    let removed = run(&[], "removed.h5");
    let kept = run(&["--pixel-noise", "keep"], "kept.h5");
    assert_eq!(removed["correlation"]["pixel_noise"], true);
    assert_eq!(kept["correlation"]["pixel_noise"], false);
    for (r, k) in removed["views"].as_array().unwrap().iter().zip(kept["views"].as_array().unwrap()) {
        let (r, k) = (r["pixel_noise_median"].as_f64().unwrap(), k["pixel_noise_median"].as_f64().unwrap());
        assert!(r > 0.0 && r < 0.1, "removed share {r}");
        assert_eq!(k, 0.0);
    }
    let vti = std::fs::read_to_string(ex.join("x.vti")).unwrap();
    assert!(vti.contains("Name=\"pixel_noise\""), "no pixel_noise array in x.vti");
    // Symmetric pairs: the default, and `off` reaches the settings and changes the PDFs
    // (x.vti is the `kept` run's so far).
    std::fs::rename(ex.join("x.vti"), ex.join("x_symmetric.vti")).unwrap();
    let one_way = run(&["--pixel-noise", "keep", "--symmetric", "off"], "one_way.h5");
    assert_eq!(removed["correlation"]["symmetric"], true);
    assert_eq!(one_way["correlation"]["symmetric"], false);
    let sym = std::fs::read(ex.join("x_symmetric.vti")).unwrap();
    assert_ne!(sym, std::fs::read(ex.join("x.vti")).unwrap(), "--symmetric off changed nothing");
    util::xrheo(&ex, &[&dec[..], &["--out", "bad.h5", "--symmetric", "maybe"]].concat()).input_error(&["symmetric"]);
}

#[test]
fn shot_noise_renders_and_its_share_is_reported() {
    let d = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml");
    let scene = scene.to_str().unwrap();
    xrheo(d.path(), &["project", "--scene", scene, "--out", "clean"]);
    xrheo(d.path(), &["project", "--scene", scene, "--out", "noisy", "--photons", "300"]);
    let dec = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "10", "--max-shift", "12"];
    let share = |dir: &str| -> Vec<f64> {
        let j: serde_json::Value =
            serde_json::from_str(&xrheo(&d.path().join(dir), &[&dec[..], &["--out", "p.h5", "--json"]].concat()))
                .unwrap();
        j["views"].as_array().unwrap().iter().map(|v| v["pixel_noise_median"].as_f64().unwrap()).collect()
    };
    // Measured: 0.019–0.020 noise-free (sharp sphere edges), 0.15 at 300 photons.
    for (c, n) in share("clean").into_iter().zip(share("noisy")) {
        assert!(n > c + 0.02, "noise share {n} against {c} without noise");
    }
    // The same scene renders the same noise twice.
    xrheo(d.path(), &["project", "--scene", scene, "--out", "again", "--photons", "300"]);
    for f in ["x.tif", "y.tif"] {
        assert_eq!(
            std::fs::read(d.path().join("noisy").join(f)).ok(),
            std::fs::read(d.path().join("again").join(f)).ok()
        );
    }
    // A bad photon count is refused by name, and nothing is rendered.
    util::xrheo(d.path(), &["project", "--scene", scene, "--out", "bad", "--photons=-3"]).input_error(&["photons"]);
    let bad = d.path().join("bad");
    assert!(!bad.join("x.tif").exists() && !bad.join("experiment.toml").exists());
}
