//! Shared scenes and helpers of the end-to-end tests.
#![allow(dead_code)]

use ndarray::Array2;
use xrheo_core::geom::{Axis, Grid, View};
use xrheo_core::project::ProjectionSettings;
use xrheo_core::stack::MemoryStack;
use xrheo_core::synthetic::{Flow, SceneSpec, advance, pack};

/// An axis-aligned `n × n` view centred on `centre`.
pub fn view(name: &str, beam: &str, cols: &str, rows: &str, ps: f64, n: usize, centre: [f64; 3]) -> View {
    View::centred(name, beam, cols, rows, ps, n, centre).unwrap()
}

/// The thesis' chapter-3 scene: cylinder R = 50, H = 100, 5000 grains of 4 mm, eq. 3.1.
pub fn antisymmetric(phi0: f64, u_max: f64) -> SceneSpec {
    SceneSpec::chapter3(phi0, u_max)
}

/// The grid of the chapter-3 scene.
pub fn cylinder_grid(n: usize) -> Grid {
    Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [n, n, n] }
}

/// RMS of `a - b` over finite pairs, and the count.
pub fn rms(a: impl Iterator<Item = (f64, f64)>) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0);
    for (x, y) in a {
        if x.is_finite() && y.is_finite() {
            s += (x - y).powi(2);
            n += 1;
        }
    }
    ((s / n.max(1) as f64).sqrt(), n)
}

/// [`SceneSpec::layered_shear`] (the layered-shear case), seen along +X by a 600 px view at 1/15 mm
/// per pixel, with a 1 × 3 × 3 grid of 10 mm cells (nine 150 px cells, 180 px windows).
pub fn layered_shear(px_per_lag: f64, frames: usize) -> (SceneSpec, xrheo_core::geom::View, Grid) {
    let scene = SceneSpec::layered_shear(px_per_lag, frames);
    let v = view("x", "+X", "+Y", "-Z", 1.0 / 15.0, 600, [0.0, 0.0, 0.0]);
    let grid = Grid { lower: [-10.0, -15.0, -15.0], upper: [10.0, 15.0, 15.0], cells: [1, 3, 3] };
    (scene, v, grid)
}

/// [`layered_shear`]'s box and grains in a nearly rigid translation: v_y is
/// `px_per_lag` pixels per lag at the box centre and varies by ±1 % through the depth (a shear
/// whose zero lies 1000 mm behind the box), so every window holds one sharp displacement.
pub fn translation(px_per_lag: f64, frames: usize) -> (SceneSpec, xrheo_core::geom::View, Grid) {
    let (mut scene, v, grid) = layered_shear(px_per_lag, frames);
    let offset = -1000.0;
    let rate = px_per_lag * v.pixel_size / scene.dt / (0.0 - offset);
    scene.flows = vec![Flow::Shear { rate, flow: Axis::Y, gradient: Axis::X, offset }];
    (scene, v, grid)
}

pub fn render(scene: &SceneSpec, v: &xrheo_core::geom::View) -> MemoryStack {
    render_noisy(scene, v, None)
}

/// As [`render`], with photon shot noise of `photons` per unattenuated pixel when given.
pub fn render_noisy(scene: &SceneSpec, v: &xrheo_core::geom::View, photons: Option<f64>) -> MemoryStack {
    let mut ps = pack(scene).unwrap();
    let mut frames = Vec::new();
    for t in 0..scene.frames {
        if t > 0 {
            advance(scene, &mut ps, scene.dt);
        }
        let settings = ProjectionSettings { photons, ..Default::default() };
        let img: Array2<f32> = xrheo_core::pipeline::project::render_frame(&ps, v, &settings, scene.seed, t).unwrap();
        frames.push(img);
    }
    MemoryStack::new(frames, "rendered").unwrap()
}

/// The grains' PDFs of `r`'s windows, over the frames whose windows `corr` read.
pub fn grain_truth(
    scene: &SceneSpec,
    v: &xrheo_core::geom::View,
    r: &xrheo_core::pipeline::velocimetry::ViewDeconvolution,
    corr: &xrheo_core::correlate::CorrelationSettings,
) -> Vec<ndarray::Array2<f64>> {
    let starts = xrheo_core::correlate::pair_starts(scene.frames, 1, corr.pairs).unwrap();
    let frames = xrheo_core::correlate::window_frames(&starts, 1, corr.symmetric);
    let centers: Vec<_> = r.pdfs.windows.iter().map(|w| w.center).collect();
    xrheo_core::synthetic::grain_pdfs(scene, v, &centers, 180.0, 12, scene.dt, &frames).unwrap()
}

/// RMS over the windows and both image axes of the error of the PDFs' means against the
/// grain truth `truth`, px per lag: what `ViewDeconvolution::sampling_error_rms` estimates.
pub fn rms_mean_error(r: &xrheo_core::pipeline::velocimetry::ViewDeconvolution, truth: &[ndarray::Array2<f64>]) -> f64 {
    let mut sq = Vec::new();
    for (pdf, t) in r.pdfs.pdfs.iter().zip(truth) {
        let pdf = pdf.as_ref().unwrap();
        let tm = xrheo_core::pdf::Pdf { f: t.clone(), ..pdf.clone() }.moments_px();
        sq.extend(pdf.moments_px().iter().zip(tm).map(|(a, b)| (a.0 - b.0).powi(2)));
    }
    (sq.iter().sum::<f64>() / sq.len() as f64).sqrt()
}

/// The layered shear's box and grains turning about an axis along Z through its back face
/// (`x = −10` mm), 8 px per lag at the front: the displacement seen along the columns
/// grows through the depth as in the shear, while the grains also cross the depth (along
/// the beam), so each window's PDF changes over the stack.
pub fn rotation(frames: usize) -> (SceneSpec, View, Grid) {
    let (mut scene, v, grid) = layered_shear(8.0, frames);
    let omega = 8.0 * v.pixel_size / scene.dt / 20.0;
    scene.flows = vec![Flow::Rotation { omega, center: [-10.0, 0.0] }];
    (scene, v, grid)
}
