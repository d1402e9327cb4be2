//! Data no one here made: public PIV recordings OpenPIV's wheel ships (`openpiv/data/test1`,
//! two 8-bit frames of 369 × 511 px, the flow ≈ 5 px per frame down the rows; `test2`, the
//! first pair of 1012 × 1008 px, ≈ 7 px along the columns; `test4`, 2304 × 1720 px, a
//! flow of up to 11 px and more), analysed with xrheo's *defaults* and compared window by
//! window with OpenPIV's own correlation peak on the same 32 px blocks.
//!
//! And a real radiograph of grains (DynamiX lab, shipped in PynamiX's repository; a crop of it
//! and of its flat field in `tests/data/dynamix/`) moved as one body by known sub-pixel
//! steps under its static flat, with Poisson counts at its own levels.
//!
//! `scripts/peer_venv.sh` installs OpenPIV 0.26.1 in a virtual environment and
//! `XRHEO_PEER_PYTHON` points to it (`make test` and `.ci/run` set it); without it the test
//! says it is skipped and why on a developer's machine, and fails under `CI=true`.

mod util;

use ndarray::Array2;
use rustfft::{FftPlanner, num_complex::Complex};
use std::path::Path;
use util::{peer_python, root, xrheo};
use xrheo_core::io::pdfs::read_pdfs;
use xrheo_core::io::tiff::{TiffFormat, TiffStack, write_stack};
use xrheo_core::project::shot_noise;
use xrheo_core::stack::FrameSource;

/// The experiment of a pair of `rows` × `cols` px: one view along +X, columns +Y, rows −Z,
/// 1 px = 1 length unit and dt = 1 (velocities in px per frame); the grid's cells project
/// onto OpenPIV's blocks of `window` px (rows `window`·i.., columns `window`·j..).
fn experiment(rows: usize, cols: usize, window: usize) -> String {
    let (nr, nc) = (rows / window, cols / window);
    format!(
        r#"
[time]
dt = 1.0

[grid]
lower = [-0.5, -0.5, {}]
upper = [0.5, {}, {}]
cells = [1, {nc}, {nr}]

[[views]]
name = "x"
stack = "pair.tif"
beam = "+X"
columns = "+Y"
rows = "-Z"
pixel_size = 1.0
origin = [0.0, {}]
size = [{rows}, {cols}]
"#,
        rows as f64 - 0.5 - (window * nr) as f64,
        (window * nc) as f64 - 0.5,
        rows as f64 - 0.5,
        rows - 1
    )
}

/// Runs `scripts/openpiv_pair.py` on `recording` in `dir` (32 px blocks) and writes the
/// experiment of its pair there; returns OpenPIV's peaks.
fn openpiv(py: &str, dir: &Path, recording: &str) -> serde_json::Value {
    let out = std::process::Command::new(py)
        .arg(root().join("scripts/openpiv_pair.py"))
        .arg(dir)
        .arg("32")
        .arg(recording)
        .output()
        .unwrap();
    assert!(out.status.success(), "openpiv_pair.py {recording}: {}", String::from_utf8_lossy(&out.stderr));
    let peer: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("peer.json")).unwrap()).unwrap();
    let dim = |k: &str| peer[k].as_u64().unwrap() as usize;
    std::fs::write(dir.join("experiment.toml"), experiment(dim("rows"), dim("cols"), dim("window"))).unwrap();
    peer
}

#[test]
fn a_public_piv_pair_with_the_defaults_agrees_with_openpiv() {
    let Some(py) = peer_python("OpenPIV") else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let peer = openpiv(&py, d.path(), "test1");
    // The defaults, but for one pair (the stack has two frames) and 32 px windows; then
    // each PDF model forced, for the record.
    let mut defaults = None;
    for model in [None, Some("full"), Some("rigid"), Some("gaussian")] {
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
             reported sampling error RMS {:.3} px; pixel-noise spike, median, {:.1} % of A(0) (the frames leave room for {:.1} %); deconvolution {:.2} s",
            model.unwrap_or("auto (default)"),
            view["rigid_windows"],
            s.usable,
            s.mean_row,
            s.peer_row,
            s.rows[0],
            s.rows[1],
            s.cols[0],
            s.cols[1],
            view["sampling_error_px_rms"].as_f64().unwrap_or(f64::NAN),
            100.0 * view["pixel_noise_median"].as_f64().unwrap_or(f64::NAN),
            100.0 * view["pixel_noise_bound_median"].as_f64().unwrap_or(f64::NAN),
            view["seconds"]["deconvolve"].as_f64().unwrap()
        );
        // The particle images are sharper than the Gaussian through A's neighbours (it reads
        // 28.8 % of A(0) here): the spike removed is held to what the two frames leave
        // incoherent, in most windows at it.
        let (spike, bound) =
            (view["pixel_noise_median"].as_f64().unwrap(), view["pixel_noise_bound_median"].as_f64().unwrap());
        assert!(spike > 0.1 && (spike - bound).abs() < 0.005, "pixel-noise spike {spike}, the frames' bound {bound}");
        if model == Some("gaussian") {
            assert!(
                s.rows[0] < 0.3 && s.cols[0] < 0.3,
                "the Gaussian model against the peer: {:?} {:?}",
                s.rows,
                s.cols
            );
        }
        defaults.get_or_insert(s);
    }
    let s = defaults.unwrap();
    assert!(s.usable >= 150, "{} of 165 windows usable", s.usable);
    assert!(
        s.rows[0] < 0.3 && s.cols[0] < 0.3,
        "median differences from the peer exceed 0.3 px: {:?} {:?}",
        s.rows,
        s.cols
    );
    assert!((s.mean_row - s.peer_row).abs() < 0.3, "the field's mean differs from the peer's by more than 0.3 px");
}

/// Two more of OpenPIV's recordings, each its first pair with the defaults (one pair, 32 px
/// windows): `test2` moves 7–10 px a frame, more than a shift range of half a window holds
/// (the shift range grows to the window where the first pair's peaks ask for it), `test4`
/// holds a flow from still to over 11 px. Their medians of |xrheo − OpenPIV| per axis stay
/// within 0.3 px, as on `test1`.
#[test]
fn more_public_piv_pairs_with_the_defaults_agree_with_openpiv() {
    let Some(py) = peer_python("OpenPIV") else {
        return;
    };
    for recording in ["test2", "test4"] {
        let d = tempfile::tempdir().unwrap();
        let peer = openpiv(&py, d.path(), recording);
        let args = ["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "32"];
        let j = xrheo(d.path(), &[&args[..], &["--pairs", "1", "--json"]].concat()).json();
        let view = &j["views"][0];
        let s = compare(&d.path().join("pdfs.h5"), &peer);
        let blocks = peer["windows"].as_array().unwrap().len();
        eprintln!(
            "OpenPIV {recording}: {}/{blocks} windows compared, shift range ±{} px, {} on a grown support, {} solved again \
             at ±{}, {} with the motion beyond the support; |xrheo − OpenPIV| along the rows median {:.3} / 90 % {:.3} px, along the columns median {:.3} / \
             90 % {:.3} px; mean (rows, columns) xrheo ({:.3}, {:.3}) px, OpenPIV ({:.3}, {:.3}) px; reported sampling \
             error RMS {:.3} px; deconvolution {:.2} s",
            s.usable,
            view["max_shift"],
            view["grown_windows"],
            view["regrown_windows"],
            view["regrown_shift"],
            view["edge_warnings"],
            s.rows[0],
            s.rows[1],
            s.cols[0],
            s.cols[1],
            s.mean_row,
            s.mean_col,
            s.peer_row,
            s.peer_col,
            view["sampling_error_px_rms"].as_f64().unwrap_or(f64::NAN),
            view["seconds"]["deconvolve"].as_f64().unwrap()
        );
        assert_eq!(view["normalisation"]["used"], "log", "{recording}: a two-frame stack is not divided by its mean");
        // test2's motion asks for more than half a window's shift range; test4's fastest
        // windows lie above the percentile that sets it, and most of those that pile up
        // on the support's edge get a larger support, or are correlated again at a larger
        // shift range and solved there, and no longer do.
        let (regrown, piled) = (view["regrown_windows"].as_u64().unwrap(), view["edge_warnings"].as_u64().unwrap());
        match recording {
            "test2" => {
                assert!(view["max_shift"].as_u64().unwrap() > 16, "{recording}: shift range {}", view["max_shift"])
            }
            // test4: 25 still pile up (52 before the automatic support grew where it did).
            _ => assert!(regrown >= 100 && piled < 40, "{recording}: {regrown} regrown, {piled} still piled up"),
        }
        assert!(10 * s.usable >= 9 * blocks, "{recording}: {} of {blocks} windows usable", s.usable);
        assert!(
            s.rows[0] < 0.3 && s.cols[0] < 0.3,
            "{recording}: median differences from the peer exceed 0.3 px: {:?} {:?}",
            s.rows,
            s.cols
        );
    }
}

/// xrheo's PDFs against the peer's peaks on the same blocks.
struct Agreement {
    usable: usize,
    mean_row: f64,
    peer_row: f64,
    mean_col: f64,
    peer_col: f64,
    /// Median and 90th percentile of |xrheo − OpenPIV| along the rows, pixels.
    rows: [f64; 2],
    /// The same along the columns.
    cols: [f64; 2],
}

fn compare(pdfs: &Path, peer: &serde_json::Value) -> Agreement {
    let (_, views) = read_pdfs(pdfs).unwrap();
    let v = &views[0];
    let mut diffs = Vec::new();
    let blocks = (peer["rows"].as_u64().unwrap() / peer["window"].as_u64().unwrap()) as usize;
    for w in peer["windows"].as_array().unwrap() {
        let (i, jj) = (w["row"].as_u64().unwrap() as usize, w["col"].as_u64().unwrap() as usize);
        if !w["drow"].as_f64().is_some_and(f64::is_finite) || !w["dcol"].as_f64().is_some_and(f64::is_finite) {
            continue;
        }
        // Grid index [along columns (y), along rows (z)]; z grows up, rows down.
        let k = v.windows.iter().position(|x| x.index == [jj, blocks - 1 - i]).expect("a window on every block");
        let Some(pdf) = &v.pdfs[k] else { continue };
        let m = pdf.moments_px();
        let (dr, dc) = (w["drow"].as_f64().unwrap(), w["dcol"].as_f64().unwrap());
        diffs.push(((m[0].0 - dr).abs(), (m[1].0 - dc).abs(), m[0].0, dr, m[1].0, dc));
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
        mean_col: diffs.iter().map(|d| d.4).sum::<f64>() / usable as f64,
        peer_col: diffs.iter().map(|d| d.5).sum::<f64>() / usable as f64,
        rows: q(diffs.iter().map(|d| d.0).collect()),
        cols: q(diffs.iter().map(|d| d.1).collect()),
    }
}

/// The radiograph's experiment: the 224 px centre of the 256 px crop (the Fourier shift
/// wraps at most 16 px in from the crop's edge), 3 × 3 cells of 64 px whose windows' search
/// regions stay inside the frames.
const RADIOGRAPH_EXPERIMENT: &str = r#"
[time]
dt = 1.0

[grid]
lower = [-0.5, 16.0, 16.0]
upper = [0.5, 208.0, 208.0]
cells = [1, 3, 3]

[[views]]
name = "x"
stack = "stack.tif"
beam = "+X"
columns = "+Y"
rows = "-Z"
pixel_size = 1.0
origin = [0.0, 223.0]
size = [224, 224]
"#;

/// `img` moved by `d` (rows, columns; pixels, any fraction) by the shift theorem: exact for
/// a band-limited image, periodic at the border.
fn fourier_shift(img: &Array2<f64>, d: [f64; 2]) -> Array2<f64> {
    let (h, w) = img.dim();
    let mut planner = FftPlanner::<f64>::new();
    let (fr, fc) = (planner.plan_fft_forward(w), planner.plan_fft_forward(h));
    let (ir, ic) = (planner.plan_fft_inverse(w), planner.plan_fft_inverse(h));
    let mut z: Vec<Complex<f64>> = img.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let transpose = |z: &[Complex<f64>], h: usize, w: usize| {
        let mut t = vec![Complex::new(0.0, 0.0); h * w];
        for r in 0..h {
            for c in 0..w {
                t[c * h + r] = z[r * w + c];
            }
        }
        t
    };
    fr.process(&mut z);
    let mut t = transpose(&z, h, w);
    fc.process(&mut t);
    let freq = |k: usize, n: usize| if k <= n / 2 { k as f64 / n as f64 } else { k as f64 / n as f64 - 1.0 };
    for c in 0..w {
        for r in 0..h {
            let phase = -2.0 * std::f64::consts::PI * (freq(r, h) * d[0] + freq(c, w) * d[1]);
            t[c * h + r] *= Complex::from_polar(1.0, phase);
        }
    }
    ic.process(&mut t);
    let mut z = transpose(&t, w, h);
    ir.process(&mut z);
    let n = (h * w) as f64;
    Array2::from_shape_fn((h, w), |(r, c)| z[r * w + c].re / n)
}

fn read_fixture(name: &str) -> Array2<f64> {
    let mut s = TiffStack::open_file(&root().join("tests/data/dynamix").join(name)).unwrap();
    s.frame(0).unwrap().mapv(f64::from)
}

/// Mean displacements (rows, columns) of every window of `pdfs.h5`, pixels per frame.
fn window_means(pdfs: &Path) -> Vec<Option<[f64; 2]>> {
    let (_, views) = read_pdfs(pdfs).unwrap();
    views[0].pdfs.iter().map(|p| p.as_ref().map(|p| p.moments_px().map(|m| m.0))).collect()
}

#[test]
fn a_real_radiograph_moved_by_known_sub_pixel_steps_reads_them_with_the_defaults() {
    let (top, flat) = (read_fixture("top.tif"), read_fixture("top_flat.tif"));
    let absorption = (&top / &flat).mapv(f64::ln);
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("experiment.toml"), RADIOGRAPH_EXPERIMENT).unwrap();
    let (mut worst, mut worst_one, mut worst_gauss) = (0.0f64, 0.0f64, 0.0f64);
    for (seed, step) in [(1u64, [0.3, 0.45]), (2, [-0.7, 0.2]), (3, [1.35, -0.55])] {
        // 21 frames (the default 20 pairs): the sample moved k·step under the static flat.
        let frames = (0..21).map(|k| {
            let moved = fourier_shift(&absorption, [k as f64 * step[0], k as f64 * step[1]]);
            let mut f = (&flat * &moved.mapv(f64::exp)).slice(ndarray::s![16..240, 16..240]).mapv(|v| v as f32);
            shot_noise(&mut f, 1.0, 1.0, seed * 1000 + k as u64);
            Ok(f)
        });
        write_stack(&d.path().join("stack.tif"), TiffFormat::F32, frames).unwrap();
        let j = xrheo(
            d.path(),
            &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "64", "--json"],
        )
        .json();
        let view = &j["views"][0];
        assert_eq!(view["rigid_windows"], 0, "20 pairs get the full PDF: {view}");
        // The flat field stays still under the moving sample: `auto` divides by the mean
        // and does not try `log`, which leaves the flat's texture correlating at zero shift.
        assert_eq!(view["normalisation"]["used"], "mean-intensity", "{view}");
        assert_eq!(view["normalisation"]["tried_log"], false, "{view}");
        let means = window_means(&d.path().join("pdfs.h5"));
        assert!(means.iter().all(Option::is_some), "step {step:?}: every window usable: {view}");
        let errors: Vec<[f64; 2]> = means.iter().flatten().map(|m| [m[0] - step[0], m[1] - step[1]]).collect();
        let max = errors.iter().flatten().fold(0.0f64, |a, e| a.max(e.abs()));
        eprintln!(
            "DynamiX radiograph, step {step:?} px per frame, normalisation {}: 9 windows, worst |mean − step| {max:.3} px \
             (rows, columns per window: {:?}); reported sampling error RMS {}; models: {} rigid, {} band",
            view["normalisation"],
            errors
                .iter()
                .map(|e| [(e[0] * 1000.0).round() / 1000.0, (e[1] * 1000.0).round() / 1000.0])
                .collect::<Vec<_>>(),
            view["sampling_error_px_rms"],
            view["rigid_windows"],
            view["band_windows"],
        );
        worst = worst.max(max);
        // The Gaussian model at the same 20 pairs, for the record against the full PDF.
        let args = ["deconvolve", "--experiment", "experiment.toml", "--out", "gauss.h5", "--window", "64"];
        let j = xrheo(d.path(), &[&args[..], &["--model", "gaussian", "--json"]].concat()).json();
        // Each window keeps the Gaussian or, where the blocks' noise rejects it, the full PDF.
        let (kept, rejected) = (&j["views"][0]["gaussian_windows"], &j["views"][0]["gaussian_rejected"]);
        assert_eq!(kept.as_u64().unwrap() + rejected.as_u64().unwrap(), 9, "{j}");
        let gauss = window_means(&d.path().join("gauss.h5"));
        let max_g =
            gauss.iter().flatten().flat_map(|m| [m[0] - step[0], m[1] - step[1]]).fold(0.0f64, |a, e| a.max(e.abs()));
        eprintln!(
            "  the Gaussian model: {kept} windows kept it, {rejected} the full PDF; worst |mean − step| {max_g:.3} px; reported sampling error RMS {}; deconvolution {} s against {} s",
            j["views"][0]["sampling_error_px_rms"],
            j["views"][0]["seconds"]["deconvolve"],
            view["seconds"]["deconvolve"]
        );
        worst_gauss = worst_gauss.max(max_g);
        // The first pair alone: the defaults give it the one-point model.
        let j = xrheo(
            d.path(),
            &[
                "deconvolve",
                "--experiment",
                "experiment.toml",
                "--out",
                "one.h5",
                "--window",
                "64",
                "--pairs",
                "1",
                "--json",
            ],
        )
        .json();
        assert_eq!(j["views"][0]["rigid_windows"], 9, "one pair, the one-point model: {j}");
        let one = window_means(&d.path().join("one.h5"));
        let max1 =
            one.iter().flatten().flat_map(|m| [m[0] - step[0], m[1] - step[1]]).fold(0.0f64, |a, e| a.max(e.abs()));
        eprintln!("  the first pair alone (one-point model): worst |mean − step| {max1:.3} px");
        worst_one = worst_one.max(max1);
    }
    assert!(worst < 0.1, "at 20 pairs a window's mean is {worst:.3} px off the known step (bar 0.1 px)");
    assert!(worst_one < 0.3, "from one pair a window's mean is {worst_one:.3} px off the known step (bar 0.3 px)");
    assert!(worst_gauss < 0.1, "the Gaussian model at 20 pairs: a window's mean {worst_gauss:.3} px off the step");
}
