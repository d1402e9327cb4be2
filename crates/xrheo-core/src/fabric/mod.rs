//! Fabric: grain orientation and order fields from radiographs by the Fourier structure
//! tensor (thesis §5.2.1, eqs. 5.1–5.4, after Guillard, Marks & Einav 2017).
//!
//! Each radiograph is cut into square patches of `patch` pixels overlapping by `overlap`.
//! Per patch:
//! 1. divide by the patch's mean intensity (the thesis' normalisation; it leaves T unchanged,
//!    T being a ratio of powers, but keeps S comparable between patches), subtract the
//!    window-weighted mean and multiply by the radial Hann window
//!    `W(r) = ½(1 + cos(2πr/w))` for `r ≤ w/2`, 0 outside ([`hann_window`], eq. 5.1);
//! 2. power spectrum `S(k) = |FFT(I·W)|²` (eq. 5.2), one FFT plan per patch size;
//! 3. per-bin structure tensor `Q(k)`, the mean of `k⊗k/|k|²` over the bin's k-space cell
//!    (eq. 5.3), integrated exactly in closed form once per patch size ([`structure_tensors`]);
//! 4. order tensor `T = √2 (Σ S·Q / Σ S − I/2)` (eq. 5.4), order `‖T‖ = √(T_ij T_ij)` in
//!    [0, 1] and the **long-axis director**, perpendicular to the principal eigenvector of T
//!    (that eigenvector is the dominant *wavevector*: density fluctuations vary fastest across
//!    the grains, so the spectrum's energy lies across their long axes).
//!
//! Time averaging (the thesis' T̄) averages T over frames before ‖T‖ and the director.
//!
//! **Conventions.** Image coordinates are (column, row), row 0 at the top. T is stored as
//! its two independent components `(T_cc, T_cr)` (`T_rr = −T_cc`: T is traceless). The
//! director is `(column, row)`; its angle is `atan2(row, column)` in degrees, in [0, 180).
//!
//! **The DC bin.** The mean of a patch carries no orientation, yet after windowing its energy
//! leaks into the bins around k = 0 as the window's own (isotropic) spectrum, and the DC bin
//! itself (whose cell integral is exactly I/2) would add its energy to the denominator of
//! eq. 5.4 only: both bias ‖T‖ towards 0. Subtracting the *window-weighted* mean before
//! windowing makes the DC term of `I·W` exactly zero and removes that leakage; the DC bin
//! is also left out of both sums. Adding a constant to a patch therefore leaves T unchanged
//! (tested).

mod field;
mod plan;
mod spatial;
mod time;
mod window;

pub use field::{ERROR_DRAWS, FabricField, FabricSummary, NULL_WEIGHT, UNIFORM_ANGLE_SD, WITHIN_NOISE, noise_floor};
pub use plan::PatchTensor;
pub use spatial::{MIN_TWIST_SQUARES, twist_gap, twist_ratio};
pub use time::TimeStatistics;
pub use window::{PatchGrid, cell_tensor, director_angle, hann_window, order, structure_tensors};

use crate::error::{Error, Result};
use crate::stack::FrameSource;
use ndarray::{Array2, Array3, Array4, ArrayView2};
use plan::FabricPlan;
use serde::{Deserialize, Serialize};

/// Patch size and overlap; the thesis uses 48 px patches overlapping by 50 %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FabricSettings {
    /// Patch width w in pixels.
    pub patch: usize,
    /// Fraction of a patch shared by neighbours, in [0, 1).
    pub overlap: f64,
}

impl Default for FabricSettings {
    fn default() -> Self {
        FabricSettings { patch: 48, overlap: 0.5 }
    }
}

impl FabricSettings {
    /// Distance between patch origins: `round(w·(1 − overlap))`, at least 1 px.
    pub fn step(&self) -> usize {
        ((self.patch as f64 * (1.0 - self.overlap)).round() as usize).max(1)
    }

    /// Checks `8 ≤ patch ≤ 1024` and `0 ≤ overlap < 1`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if !(8..=1024).contains(&self.patch) {
            return Err(Error::invalid("patch", format!("expected 8 to 1024 pixels, got {}", self.patch)));
        }
        if !(self.overlap.is_finite() && (0.0..1.0).contains(&self.overlap)) {
            return Err(Error::invalid("overlap", format!("expected a fraction in [0, 1), got {}", self.overlap)));
        }
        Ok(())
    }
}

/// The fabric of one image (no time averaging).
///
/// # Errors
/// [`Error::Invalid`] for bad settings or an image smaller than a patch; non-finite pixels.
pub fn fabric_image(img: &ArrayView2<f32>, settings: &FabricSettings) -> Result<FabricField> {
    let (h, w) = img.dim();
    let grid = PatchGrid::new([h, w], settings)?;
    check_finite("image", 0, img)?;
    let mut acc = Average::new(grid, 1);
    acc.add(0, &FabricPlan::new(grid.patch).frame_tensors(img, &grid)?);
    Ok(acc.finish(0..1, false))
}

/// The running sums of a time average: every frame's tensors and covariances, and the
/// frames per patch.
struct Average {
    grid: PatchGrid,
    sum: Array3<f64>,
    counts: Array2<usize>,
    per_frame: Array4<f32>,
}

impl Average {
    /// Sums for `frames` frames of `grid`. Every frame's tensors are kept (8 bytes a patch
    /// a frame: 40 MB for 1000 frames of 5000 patches) for the frames' scatter and
    /// correlation ([`TimeStatistics`]).
    fn new(grid: PatchGrid, frames: usize) -> Self {
        Average {
            grid,
            sum: Array3::zeros((grid.rows, grid.columns, 5)),
            counts: Array2::zeros((grid.rows, grid.columns)),
            per_frame: Array4::from_elem((frames, grid.rows, grid.columns, 2), f32::NAN),
        }
    }

    /// Adds frame `done`'s `[rows, columns, 5]` tensors and covariances (NaN where flat).
    fn add(&mut self, done: usize, t: &Array3<f64>) {
        for ((i, j), c) in self.counts.indexed_iter_mut() {
            let v = t.slice(ndarray::s![i, j, ..]);
            if v.iter().all(|x| x.is_finite()) {
                *c += 1;
                for (s, x) in self.sum.slice_mut(ndarray::s![i, j, ..]).iter_mut().zip(v) {
                    *s += x;
                }
                self.per_frame[[done, i, j, 0]] = v[0] as f32;
                self.per_frame[[done, i, j, 1]] = v[1] as f32;
            }
        }
    }

    /// T̄ = Σ T_f / n; the covariance of T̄ from the frames' own, Σ V_f / n² (frames taken
    /// as independent), scaled by what the frames or the patches say of it
    /// ([`TimeStatistics::apply`]).
    fn finish(self, frames: std::ops::Range<usize>, keep_frames: bool) -> FabricField {
        let Average { grid, sum, counts, per_frame } = self;
        let (mut tensor, mut covariance) = (
            Array3::from_elem((grid.rows, grid.columns, 2), f64::NAN),
            Array3::from_elem((grid.rows, grid.columns, 3), f64::NAN),
        );
        for ((i, j), &c) in counts.indexed_iter() {
            if c > 0 {
                let n = c as f64;
                for k in 0..2 {
                    tensor[[i, j, k]] = sum[[i, j, k]] / n;
                }
                for k in 0..3 {
                    covariance[[i, j, k]] = sum[[i, j, k + 2]] / (n * n);
                }
            }
        }
        let mut covariance = neighbourhood_covariance(&covariance);
        let time = TimeStatistics::of(&per_frame, &tensor, &covariance, &counts, &grid);
        for ((i, j), _) in counts.indexed_iter() {
            let t = [tensor[[i, j, 0]], tensor[[i, j, 1]]];
            let c = [covariance[[i, j, 0]], covariance[[i, j, 1]], covariance[[i, j, 2]]];
            for (k, v) in time.apply(t, c).into_iter().enumerate() {
                covariance[[i, j, k]] = v;
            }
        }
        FabricField { grid, tensor, covariance, counts, frames, per_frame: keep_frames.then_some(per_frame), time }
    }
}

/// Each patch's covariance replaced by the mean over its 3×3 neighbourhood (patches with
/// a value). A patch's own spectrum gives its covariance at its *measured* T, which moves
/// with the error: a patch that happens to read more aligned than it is gets a smaller
/// error, one that reads isotropic a larger. The texture's statistics vary slowly over
/// the image; its neighbours' mean decouples the error bar from the patch's own error.
fn neighbourhood_covariance(c: &Array3<f64>) -> Array3<f64> {
    let (rows, cols, _) = c.dim();
    Array3::from_shape_fn(c.dim(), |(i, j, k)| {
        if !c[[i, j, k]].is_finite() {
            return f64::NAN;
        }
        let (mut s, mut n) = (0.0, 0.0);
        for a in i.saturating_sub(1)..(i + 2).min(rows) {
            for b in j.saturating_sub(1)..(j + 2).min(cols) {
                if (0..3).all(|m| c[[a, b, m]].is_finite()) {
                    s += c[[a, b, k]];
                    n += 1.0;
                }
            }
        }
        s / n
    })
}

/// [`Error::Frame`] naming the first NaN/Inf pixel of frame `k` of `name`.
fn check_finite(name: &str, k: usize, img: &ArrayView2<f32>) -> Result<()> {
    match img.indexed_iter().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some(((r, c), v)) => Err(Error::Frame {
            source_name: name.to_string(),
            frame: k,
            msg: format!("pixel (row {r}, column {c}) is {v}: expected finite intensities"),
        }),
    }
}

/// The time-averaged fabric of frames `frames` (all when `None`) of a stack, streamed one
/// frame at a time; `keep_frames` also keeps every frame's tensors. `progress(done, total)`
/// is called after each frame.
///
/// # Errors
/// [`Error::Invalid`] for bad settings or an empty or out-of-range frame range;
/// [`Error::Frame`] for a frame that cannot be read or holds NaN/Inf pixels.
pub fn fabric_stack(
    src: &mut dyn FrameSource,
    settings: &FabricSettings,
    frames: Option<std::ops::Range<usize>>,
    keep_frames: bool,
    progress: &dyn Fn(usize, usize),
) -> Result<FabricField> {
    let n = src.len();
    let frames = frames.unwrap_or(0..n);
    if frames.is_empty() || frames.end > n {
        return Err(Error::invalid(
            "frames",
            format!("{}..{} is empty or beyond the {n} frames of {}", frames.start, frames.end, src.name()),
        ));
    }
    let shape = src.shape();
    let grid = PatchGrid::new(shape, settings).map_err(|e| match e {
        Error::Invalid { what, msg } => Error::config(src.name(), format!("{what}: {msg}")),
        other => other,
    })?;
    let plan = FabricPlan::new(grid.patch);
    let mut acc = Average::new(grid, frames.len());
    for (done, k) in frames.clone().enumerate() {
        let img = src.frame(k)?;
        crate::stack::check_shape(&src.name(), k, &img.view(), shape)?;
        check_finite(&src.name(), k, &img.view())?;
        acc.add(done, &plan.frame_tensors(&img.view(), &grid)?);
        progress(done + 1, frames.len());
    }
    Ok(acc.finish(frames, keep_frames))
}

#[cfg(test)]
mod tests;
