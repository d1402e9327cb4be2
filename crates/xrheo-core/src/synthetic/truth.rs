//! The truth a reconstruction is judged against: the prescribed velocity on a grid and the exact displacement PDFs of windows (thesis Fig. 3.8b), from the flow or from the grains.

use super::pack::{advance, pack};
use super::scene::SceneSpec;
use crate::correlate::grid_windows;
use crate::error::Result;
use crate::geom::{Grid, Mask, View};
use crate::particle::Particle;
use crate::pdf::Pdf;
use crate::rheography::ViewPdfs;
use nalgebra::Vector3;
use ndarray::{Array2, Array4};
use rayon::prelude::*;

/// The truth velocity at every cell centre: `[nx, ny, nz, 3]`, NaN outside the mask.
pub fn truth_field(spec: &SceneSpec, grid: &Grid, mask: Option<&Mask>) -> Array4<f64> {
    let [nx, ny, nz] = grid.cells;
    let mut out = Array4::from_elem((nx, ny, nz, 3), f64::NAN);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let c = grid.center([i, j, k]);
                if mask.is_none_or(|m| m.contains(&c)) {
                    let v = spec.velocity(&c);
                    for a in 0..3 {
                        out[[i, j, k, a]] = v[a];
                    }
                }
            }
        }
    }
    out
}

/// The exact in-plane displacement PDF of one interrogation window, on the
/// `(2m+1) × (2m+1)` support of displacements −m…m pixels (rows, columns).
///
/// The material in the window's footprint is sampled uniformly (`lateral`² rays, 200 steps
/// along the beam through the container), each sample's displacement over `lag_time`
/// converted to pixels and spread bilinearly onto the support: the distribution of
/// displacements the radiograph integrates along its beam (thesis Fig. 3.8b "exact PDF").
/// Samples outside the support are dropped; the result sums to 1 (or is all zero when no
/// material is in the window). A point-source view's samples lie on the rays from its
/// source, and each displaces by where its image moves ([`View::project_point`]).
pub fn exact_pdf(
    spec: &SceneSpec,
    view: &View,
    center: (f64, f64),
    window: f64,
    m: usize,
    lag_time: f64,
) -> Array2<f64> {
    let n = 2 * m + 1;
    let mut f = Array2::<f64>::zeros((n, n));
    let beam = view.beam_unit();
    let (lo, hi) = spec.container.bounds();
    let depth = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    let mid = Vector3::new(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]));
    let lateral = 24;
    let steps = 200;
    let (cu, ru) = view.in_plane();
    let ps = view.pixel_size;
    let cone = view.point_source().is_some();
    for a in 0..lateral {
        for b in 0..lateral {
            let r = center.0 + window * ((a as f64 + 0.5) / lateral as f64 - 0.5);
            let c = center.1 + window * ((b as f64 + 0.5) / lateral as f64 - 0.5);
            // A point source's ray fans out from it; each sample's displacement is then
            // where its image moves, magnified by its depth.
            let (base, dir) = match view.point_source() {
                None => (view.to_lab(r, c), beam),
                Some(_) => {
                    let (q, d) = view.ray(r, c);
                    (q, d.normalize())
                }
            };
            let base = base + dir * (mid - base).dot(&dir);
            for s in 0..steps {
                let t = depth * ((s as f64 + 0.5) / steps as f64 - 0.5);
                let p = base + dir * t;
                if !spec.container.contains(&p) {
                    continue;
                }
                if cone {
                    let ((r0, c0), (r1, c1)) =
                        (view.project_point(&p), view.project_point(&(p + spec.velocity(&p) * lag_time)));
                    spread(&mut f, r1 - r0, c1 - c0, 1.0);
                    continue;
                }
                let d = spec.velocity(&p) * lag_time / ps;
                spread(&mut f, d.dot(&ru), d.dot(&cu), 1.0);
            }
        }
    }
    let s = f.sum();
    if s > 0.0 {
        f /= s;
    }
    f
}

/// Adds `weight` at displacement (`dr`, `dc`) pixels to `f` (indexed from −m), split
/// bilinearly between the four nearest support points; what falls outside is dropped.
pub(super) fn spread(f: &mut Array2<f64>, dr: f64, dc: f64, weight: f64) {
    let (n, m) = (f.nrows(), (f.nrows() / 2) as f64);
    let (dr, dc) = (dr + m, dc + m);
    let (r0, c0) = (dr.floor(), dc.floor());
    let (fr, fc) = (dr - r0, dc - c0);
    for (ir, wr) in [(r0 as isize, 1.0 - fr), (r0 as isize + 1, fr)] {
        for (ic, wc) in [(c0 as isize, 1.0 - fc), (c0 as isize + 1, fc)] {
            if ir >= 0 && ic >= 0 && (ir as usize) < n && (ic as usize) < n {
                f[[ir as usize, ic as usize]] += weight * wr * wc;
            }
        }
    }
}

/// The displacement PDFs of the *grains* that windows hold in the frame pairs a correlation
/// uses: the truth the deconvolution can reach, where [`exact_pdf`] is the continuum truth
/// of the thesis (Fig. 3.8b) that a finite packing only samples.
///
/// The scene is replayed once to each frame `t` of `frames`: the frames whose windows the
/// correlation reads, as [`crate::correlate::window_frames`] gives them (the pairs' first
/// frames, and with symmetric pairs their second frames too; a frame listed twice counts
/// twice). Under `C = A * f` each grain enters a window's f with the weight of its own term
/// in the window's auto-correlation at zero shift, `∫_W p_i(x)² dx` with `p_i` its projected
/// chord (the cross terms between grains are what the model leaves out). A grain's chord is that of the sphere of equal volume,
/// sampled on a 24 × 24 grid over its projected disc; its displacement is its velocity times
/// `lag_time`, at its position in that frame (forward in time for a pair's second frame
/// too: the reversed correlation is flipped back). Each frame's distribution is normalised
/// before the frames are averaged, as the correlations are. Displacements outside the
/// `(2m+1)²` support are dropped; each result sums to 1, or is all zero when no grain
/// touches its window (`window` pixels square around each of `centers`).
///
/// # Errors
/// As [`pack`].
pub fn grain_pdfs(
    spec: &SceneSpec,
    view: &View,
    centers: &[(f64, f64)],
    window: f64,
    m: usize,
    lag_time: f64,
    frames: &[usize],
) -> Result<Vec<Array2<f64>>> {
    Ok(grain_pdfs_from(spec, pack(spec)?, view, centers, window, m, lag_time, frames))
}

/// [`grain_pdfs`] from `particles`, the scene's grains at frame 0 (as [`pack`] gives them):
/// for callers that hold the packing already (packing near the jamming density is the
/// expensive part).
#[allow(clippy::too_many_arguments)]
pub fn grain_pdfs_from(
    spec: &SceneSpec,
    mut particles: Vec<Particle>,
    view: &View,
    centers: &[(f64, f64)],
    window: f64,
    m: usize,
    lag_time: f64,
    frames: &[usize],
) -> Vec<Array2<f64>> {
    const G: usize = 24;
    let n = 2 * m + 1;
    let mut out = vec![Array2::<f64>::zeros((n, n)); centers.len()];
    let (cu, ru) = view.in_plane();
    let ps = view.pixel_size;
    let last = frames.iter().copied().max().unwrap_or(0);
    // Offsets (in radii) and chord² (in radii²) of the disc samples.
    let samples: Vec<(f64, f64, f64)> = (0..G * G)
        .map(|k| {
            let (u, v) = (2.0 * ((k / G) as f64 + 0.5) / G as f64 - 1.0, 2.0 * ((k % G) as f64 + 0.5) / G as f64 - 1.0);
            (u, v, 4.0 * (1.0 - u * u - v * v).max(0.0))
        })
        .filter(|s| s.2 > 0.0)
        .collect();
    let h = 0.5 * window;
    for t in 0..=last {
        if t > 0 {
            advance(spec, &mut particles, spec.dt);
        }
        // A frame listed twice (a pair's second frame that starts another pair) counts twice.
        let times = frames.iter().filter(|&&s| s == t).count();
        if times == 0 {
            continue;
        }
        let mut fs = vec![Array2::<f64>::zeros((n, n)); centers.len()];
        for p in &particles {
            let r = (0.75 * p.shape.volume() / std::f64::consts::PI).cbrt() / ps;
            let x = Vector3::from(p.pos);
            let (pr, pc) = view.to_pixel(&x);
            let d = spec.velocity(&x) * lag_time / ps;
            for (f, &(wr, wc)) in fs.iter_mut().zip(centers) {
                let (dr, dc) = ((pr - wr).abs(), (pc - wc).abs());
                if dr >= h + r || dc >= h + r {
                    continue;
                }
                let all_in = dr + r < h && dc + r < h;
                let weight: f64 = samples
                    .iter()
                    .filter(|(u, v, _)| all_in || ((pr + r * u - wr).abs() < h && (pc + r * v - wc).abs() < h))
                    .map(|s| s.2 * r * r)
                    .sum();
                if weight > 0.0 {
                    spread(f, d.dot(&ru), d.dot(&cu), weight);
                }
            }
        }
        for (o, f) in out.iter_mut().zip(&fs) {
            let s = f.sum();
            if s > 0.0 {
                o.scaled_add(times as f64 / (s * frames.len() as f64), f);
            }
        }
    }
    for o in &mut out {
        let s = o.sum();
        if s > 0.0 {
            *o /= s;
        }
    }
    out
}

/// Exact PDFs of every window of `view` over `window`-pixel windows, on a support sized to
/// the scene's fastest motion (plus 2 px): "no more than the scene needs".
///
/// # Errors
/// [`crate::Error::Config`] when the view is not axis-aligned or misses the grid.
pub fn exact_view_pdfs(scene: &SceneSpec, view: &View, grid: &Grid, window: usize, lag: usize) -> Result<ViewPdfs> {
    let windows = grid_windows(view, grid, window)?;
    let lag_time = lag as f64 * scene.dt;
    let mut speed = scene.max_speed() * lag_time / view.pixel_size;
    if view.point_source().is_some() {
        // The nearest material's magnification M, squared: a margin for the shift that
        // motion along the beam adds off the central ray.
        let (lo, hi) = scene.container.bounds();
        let corner = |k: usize| Vector3::from_fn(|a, _| if k >> a & 1 == 1 { hi[a] } else { lo[a] });
        speed *= (0..8).map(|k| view.magnification(&corner(k))).fold(1.0, f64::max).powi(2);
    }
    let m = speed.ceil() as usize + 2;
    let (cu, ru) = view.in_plane();
    let pdfs = windows
        .par_iter()
        .map(|w| {
            if w.excluded.is_some() {
                return None;
            }
            let f = exact_pdf(scene, view, w.center, window as f64, m, lag_time);
            (f.sum() > 0.0).then(|| Pdf {
                f,
                row_axis: ru.into(),
                col_axis: cu.into(),
                pixel_size: view.pixel_size,
                dt: scene.dt,
                lag,
            })
        })
        .collect();
    Ok(ViewPdfs { view: view.clone(), windows, pdfs, mean_errors: Vec::new(), centroids: Vec::new() })
}
