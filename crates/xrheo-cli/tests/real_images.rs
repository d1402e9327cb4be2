//! Data no one here made: the public PIV recording OpenPIV's wheel ships
//! (`openpiv/data/test1`, two 8-bit frames of 369 × 511 px, the flow ≈ 5 px per frame down
//! the rows), analysed with xrheo's *defaults* and compared window by window with
//! OpenPIV's own correlation peak on the same 32 px blocks.
//!
//! `scripts/peer_venv.sh` installs OpenPIV 0.26.1 in a virtual environment and
//! `XRHEO_PEER_PYTHON` points to it (`make test` and `.ci/run` set it); without it the test
//! says it is skipped and why on a developer's machine, and fails under `CI=true`.

mod util;

use std::path::Path;
use util::{in_ci, root, xrheo};
use xrheo_core::io::pdfs::read_pdfs;

/// The experiment of the pair: one view along +X, columns +Y, rows −Z, 1 px = 1 length
/// unit and dt = 1 (velocities in px per frame); the grid's cells project onto OpenPIV's
/// blocks (rows 32i.., columns 32j..), 11 × 15 of them.
const EXPERIMENT: &str = r#"
[time]
dt = 1.0

[grid]
lower = [-0.5, -0.5, 16.5]
upper = [0.5, 479.5, 368.5]
cells = [1, 15, 11]

[[views]]
name = "x"
stack = "pair.tif"
beam = "+X"
columns = "+Y"
rows = "-Z"
pixel_size = 1.0
origin = [0.0, 368.0]
size = [369, 511]
"#;

fn peer_python() -> Option<String> {
    std::env::var("XRHEO_PEER_PYTHON").ok().filter(|p| !p.is_empty() && Path::new(p).exists())
}

#[test]
fn a_public_piv_pair_with_the_defaults_agrees_with_openpiv() {
    let Some(py) = peer_python() else {
        let why = "XRHEO_PEER_PYTHON is not set to a Python with OpenPIV (scripts/peer_venv.sh makes one)";
        assert!(!in_ci(), "under CI a missing peer fails: {why}");
        eprintln!("SKIPPED: {why}");
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(&py)
        .arg(root().join("scripts/openpiv_pair.py"))
        .arg(d.path())
        .arg("32")
        .output()
        .unwrap();
    assert!(out.status.success(), "openpiv_pair.py: {}", String::from_utf8_lossy(&out.stderr));
    std::fs::write(d.path().join("experiment.toml"), EXPERIMENT).unwrap();
    let peer: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("peer.json")).unwrap()).unwrap();
    // The defaults, but for one pair (the stack has two frames) and 32 px windows; then
    // each PDF model forced, for the record.
    let mut defaults = None;
    for model in [None, Some("full"), Some("rigid")] {
        let mut args = vec!["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "32"];
        args.extend(["--pairs", "1", "--json"]);
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        let j = xrheo(d.path(), &args).json();
        let view = &j["views"][0];
        assert_eq!(view["normalisation"]["used"], "log", "a two-frame stack is not divided by its mean: {view}");
        let s = compare(&d.path().join("pdfs.h5"), &peer);
        eprintln!(
            "OpenPIV test1, model {}: {} of 165 windows rigid, {}/165 usable; mean displacement down the rows xrheo {:.3} px, \
             OpenPIV {:.3} px; |xrheo − OpenPIV| along the rows median {:.3} / 90 % {:.3} px, across median {:.3} / 90 % {:.3} px; \
             deconvolution {:.2} s",
            model.unwrap_or("auto (default)"),
            view["rigid_windows"],
            s.usable,
            s.mean_row,
            s.peer_row,
            s.along[0],
            s.along[1],
            s.across[0],
            s.across[1],
            view["seconds"]["deconvolve"].as_f64().unwrap()
        );
        defaults.get_or_insert(s);
    }
    let s = defaults.unwrap();
    assert!(s.usable >= 150, "{} of 165 windows usable", s.usable);
    assert!(
        s.along[0] < 0.3 && s.across[0] < 0.3,
        "median differences from the peer exceed 0.3 px: {:?} {:?}",
        s.along,
        s.across
    );
    assert!((s.mean_row - s.peer_row).abs() < 0.3, "the field's mean differs from the peer's by more than 0.3 px");
}

/// xrheo's PDFs against the peer's peaks on the same blocks.
struct Agreement {
    usable: usize,
    mean_row: f64,
    peer_row: f64,
    /// Median and 90th percentile of |xrheo − OpenPIV| along the rows, pixels.
    along: [f64; 2],
    /// The same across (along the columns).
    across: [f64; 2],
}

fn compare(pdfs: &Path, peer: &serde_json::Value) -> Agreement {
    let (_, views) = read_pdfs(pdfs).unwrap();
    let v = &views[0];
    let mut diffs = Vec::new();
    for w in peer["windows"].as_array().unwrap() {
        let (i, jj) = (w["row"].as_u64().unwrap() as usize, w["col"].as_u64().unwrap() as usize);
        // Grid index [along columns (y), along rows (z)]; z grows up, rows down.
        let k = v.windows.iter().position(|x| x.index == [jj, 10 - i]).expect("a window on every block");
        let Some(pdf) = &v.pdfs[k] else { continue };
        let m = pdf.moments_px();
        let (dr, dc) = (w["drow"].as_f64().unwrap(), w["dcol"].as_f64().unwrap());
        diffs.push(((m[0].0 - dr).abs(), (m[1].0 - dc).abs(), m[0].0, dr));
    }
    let usable = diffs.len();
    let q = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        [v[v.len() / 2], v[((0.9 * v.len() as f64) as usize).min(v.len() - 1)]]
    };
    Agreement {
        usable,
        mean_row: diffs.iter().map(|d| d.2).sum::<f64>() / usable as f64,
        peer_row: diffs.iter().map(|d| d.3).sum::<f64>() / usable as f64,
        along: q(diffs.iter().map(|d| d.0).collect()),
        across: q(diffs.iter().map(|d| d.1).collect()),
    }
}
