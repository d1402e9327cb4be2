//! `cargo bench --bench scale`: the thesis-scale scene (`data/thesis_scene.toml`: 6000 beads
//! of 6 mm in a 70 mm cylinder, rotation plus the blade flow, three views) scaled down —
//! detectors at half the resolution over the same field (768×960 px of 0.2 mm), 40 frames,
//! 90 px windows — timed stage by stage (render, temporal mean, correlation, deconvolution,
//! matching) at three sizes, so that the cost per frame, per pair-window and per window can
//! be read and its growth checked: the base (4³ grid), twice the frames, and a 6³ grid
//! (2.25× the windows). Prints one row per size and the matched field's RMS error against
//! the truth. Medians of 3 repeats of each size; the machine has 2 cores and is noisy, so
//! compare within one run. The full-scale run and its commands are in docs/results.md.

use std::time::Instant;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::DeconvolveSettings;
use xrheo_core::field::rms_difference;
use xrheo_core::io::config::{SceneFile, parse_toml};
use xrheo_core::matching::MatchSettings;
use xrheo_core::pipeline::project::scene_frames;
use xrheo_core::pipeline::velocimetry::deconvolve_view;
use xrheo_core::rheography::reconstruct;
use xrheo_core::stack::MemoryStack;
use xrheo_core::synthetic::{pack, truth_field};

/// One size's seconds per stage (summed over the views) and the matched field's error.
struct Timing {
    render: f64,
    mean: f64,
    correlate: f64,
    deconvolve: f64,
    matching: f64,
    windows: usize,
    frames: usize,
    rms: [f64; 3],
}

fn scaled(frames: usize, cells: usize) -> SceneFile {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/thesis_scene.toml");
    let text = std::fs::read_to_string(&path).expect("data/thesis_scene.toml");
    let mut sf: SceneFile = parse_toml(&text, &path).expect("the thesis scene parses");
    sf.scene.frames = frames;
    sf.grid.cells = [cells; 3];
    for v in &mut sf.views {
        v.pixel_size *= 2.0;
        v.size = [v.size[0] / 2, v.size[1] / 2];
    }
    sf.validate().expect("the scaled scene is valid");
    sf
}

fn run(sf: &SceneFile) -> Timing {
    let exp = sf.experiment();
    let corr = CorrelationSettings { window: 90, ..Default::default() };
    let dec = DeconvolveSettings::default();
    let particles = pack(&sf.scene).expect("packing");
    let mut t = Timing {
        render: 0.0,
        mean: 0.0,
        correlate: 0.0,
        deconvolve: 0.0,
        matching: 0.0,
        windows: 0,
        frames: sf.scene.frames,
        rms: [0.0; 3],
    };
    let mut views = Vec::new();
    for v in &exp.views {
        let t0 = Instant::now();
        let frames: Vec<_> =
            scene_frames(&sf.scene, &sf.projection, &particles, v).collect::<Result<_, _>>().expect("render");
        t.render += t0.elapsed().as_secs_f64();
        let mut src = MemoryStack::new(frames, v.name.clone()).expect("stack");
        let vd = deconvolve_view(&mut src, v, &exp.grid, exp.time.dt, exp.time.lag, &corr, &dec, &|_, _, _| {})
            .expect("deconvolve");
        t.mean += vd.seconds[0];
        t.correlate += vd.seconds[1];
        t.deconvolve += vd.seconds[2];
        t.windows += vd.pdfs.windows.len();
        views.push(vd.pdfs);
    }
    let t0 = Instant::now();
    let rec = reconstruct(&exp.grid, exp.mask.as_ref(), &views, &MatchSettings::default(), &|_, _| {}).expect("match");
    t.matching = t0.elapsed().as_secs_f64();
    let truth = truth_field(&sf.scene, &exp.grid, exp.mask.as_ref());
    let vmax = truth.iter().filter(|v| v.is_finite()).fold(0.0f64, |m, v| m.max(v.abs()));
    t.rms = std::array::from_fn(|c| rms_difference(&rec.velocity, &truth, c).0 / vmax);
    t
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("scale: bench");
        return;
    }
    println!("thesis scene at half resolution (768×960 px, 3 views), 90 px windows, 20 pairs; medians of 3");
    println!(
        "{:<22} {:>8} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8} | {:>10} {:>10} {:>12} | RMS u/v/w of v_max",
        "size",
        "windows",
        "render s",
        "mean s",
        "corr. s",
        "deconv. s",
        "match s",
        "total s",
        "ms/frame",
        "ms/window",
        "µs/pair·win"
    );
    for (label, frames, cells) in
        [("base (40 frames, 4³)", 40, 4), ("2× frames (80, 4³)", 80, 4), ("2.25× windows (40, 6³)", 40, 6)]
    {
        let sf = scaled(frames, cells);
        let runs: Vec<Timing> = (0..3).map(|_| run(&sf)).collect();
        let m = |f: &dyn Fn(&Timing) -> f64| median(runs.iter().map(f).collect());
        let (render, mean, corr, dec, mat) =
            (m(&|t| t.render), m(&|t| t.mean), m(&|t| t.correlate), m(&|t| t.deconvolve), m(&|t| t.matching));
        let last = &runs[runs.len() - 1];
        let pairs = CorrelationSettings::default().pairs as f64;
        println!(
            "{label:<22} {:>8} {render:>9.2} {mean:>9.2} {corr:>9.2} {dec:>10.2} {mat:>10.2} {:>8.1} | {:>10.1} {:>10.1} {:>12.1} | {:.3}/{:.3}/{:.3}",
            last.windows,
            render + mean + corr + dec + mat,
            1e3 * (render + mean) / (3 * last.frames) as f64,
            1e3 * dec / last.windows as f64,
            1e6 * corr / (pairs * last.windows as f64),
            last.rms[0],
            last.rms[1],
            last.rms[2]
        );
    }
}
