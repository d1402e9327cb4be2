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

use crate::error::{Error, Result};
use crate::stack::FrameSource;
use ndarray::{Array2, Array3, Array4, ArrayView2};
use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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

/// The patches of an image: `rows × columns` patches of `patch` px every `step` px, the
/// first at pixel (0, 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PatchGrid {
    /// Patches down the image.
    pub rows: usize,
    /// Patches across the image.
    pub columns: usize,
    /// Patch width in pixels.
    pub patch: usize,
    /// Pixels between patch origins.
    pub step: usize,
}

impl PatchGrid {
    /// The patches that fit an image of `shape = [rows, columns]`.
    ///
    /// # Errors
    /// [`Error::Invalid`] for bad settings or an image smaller than one patch.
    pub fn new(shape: [usize; 2], settings: &FabricSettings) -> Result<Self> {
        settings.validate()?;
        let (w, step) = (settings.patch, settings.step());
        if shape[0] < w || shape[1] < w {
            return Err(Error::invalid(
                "patch",
                format!("{w} px patches do not fit a {}×{} image", shape[0], shape[1]),
            ));
        }
        Ok(PatchGrid { rows: (shape[0] - w) / step + 1, columns: (shape[1] - w) / step + 1, patch: w, step })
    }
    /// Number of patches.
    pub fn len(&self) -> usize {
        self.rows * self.columns
    }
    /// True when there are no patches (never, for a grid made by [`PatchGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `(row, column)` of patch `(i, j)`'s centre in pixels (pixel centres at integers).
    pub fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        let h = (self.patch as f64 - 1.0) / 2.0;
        ((i * self.step) as f64 + h, (j * self.step) as f64 + h)
    }
}

/// The radial Hann window of eq. 5.1, `W(r) = ½(1 + cos(2πr/w))` for `r ≤ w/2`, else 0,
/// with `r` measured from the patch's true centre `((w−1)/2, (w−1)/2)`.
///
/// The thesis prints `W = cos(2πr/w)/2`, which is negative beyond `r = w/4` and jumps to
/// −½ at the patch's inscribed circle; the published method (Guillard et al. 2017) and
/// its implementations use the Hann form, which falls smoothly to 0 there. A test shows
/// the printed form losing order on clean stripes.
pub fn hann_window(w: usize) -> Array2<f64> {
    let c = (w as f64 - 1.0) / 2.0;
    Array2::from_shape_fn((w, w), |(r, col)| {
        let d = (r as f64 - c).hypot(col as f64 - c);
        if d <= w as f64 / 2.0 { 0.5 * (1.0 + (std::f64::consts::TAU * d / w as f64).cos()) } else { 0.0 }
    })
}

/// Antiderivative `∬ x²/(x²+y²) dx dy = x²/2·atan(y/x) + xy/2 − y²/2·atan(x/y)`, continuous
/// with its first derivatives across the axes (so corner differences integrate any cell).
fn antiderivative_xx(x: f64, y: f64) -> f64 {
    let a = if x == 0.0 { 0.0 } else { 0.5 * x * x * (y / x).atan() };
    let b = if y == 0.0 { 0.0 } else { 0.5 * y * y * (x / y).atan() };
    a + 0.5 * x * y - b
}

/// Antiderivative `∬ xy/(x²+y²) dx dy = ¼ (x²+y²) ln(x²+y²)` (0 at the origin).
fn antiderivative_xy(x: f64, y: f64) -> f64 {
    let r2 = x * x + y * y;
    if r2 == 0.0 { 0.0 } else { 0.25 * r2 * r2.ln() }
}

/// Eq. 5.3 for the unit cell centred on `(kx, ky)` (bin units): `(Q_xx, Q_xy)`, exactly.
pub fn cell_tensor(kx: f64, ky: f64) -> (f64, f64) {
    let corners = |f: fn(f64, f64) -> f64| {
        f(kx + 0.5, ky + 0.5) - f(kx - 0.5, ky + 0.5) - f(kx + 0.5, ky - 0.5) + f(kx - 0.5, ky - 0.5)
    };
    (corners(antiderivative_xx), corners(antiderivative_xy))
}

/// The signed frequencies (bin units) an FFT index stands for: one, or both ±w/2 at the
/// Nyquist index of an even size (whose cell straddles the alias; averaging both keeps Q
/// symmetric under 90° rotations and mirrors).
fn frequencies(k: usize, w: usize) -> Vec<f64> {
    if 2 * k == w {
        vec![k as f64, -(k as f64)]
    } else if 2 * k < w {
        vec![k as f64]
    } else {
        vec![k as f64 - w as f64]
    }
}

/// Eq. 5.3 for every bin of a `w × w` FFT: `[kc][kr] → (Q_cc − ½, Q_cr)` (column, row
/// frequencies), the DC entry `(0, 0)` (its Q is exactly I/2).
pub fn structure_tensors(w: usize) -> Array3<f64> {
    let mut q = Array3::zeros((w, w, 2));
    for kc in 0..w {
        for kr in 0..w {
            let (fc, fr) = (frequencies(kc, w), frequencies(kr, w));
            let n = (fc.len() * fr.len()) as f64;
            let (mut xx, mut xy) = (0.0, 0.0);
            for &c in &fc {
                for &r in &fr {
                    let (a, b) = cell_tensor(c, r);
                    xx += a;
                    xy += b;
                }
            }
            q[[kc, kr, 0]] = xx / n - 0.5;
            q[[kc, kr, 1]] = xy / n;
        }
    }
    q[[0, 0, 0]] = 0.0;
    q[[0, 0, 1]] = 0.0;
    q
}

/// `‖T‖ = √(T_ij T_ij) = √(2(T_cc² + T_cr²))` of a traceless 2×2 tensor `(T_cc, T_cr)`.
pub fn order(t: [f64; 2]) -> f64 {
    (2.0 * (t[0] * t[0] + t[1] * t[1])).sqrt()
}

/// The long-axis director's angle in degrees, in [0, 180): the principal eigenvector of
/// `[[a, b], [b, −a]]` is at `½ atan2(b, a)` (the dominant wavevector); the director is
/// perpendicular to it.
pub fn director_angle(t: [f64; 2]) -> f64 {
    let wave = 0.5 * t[1].atan2(t[0]).to_degrees();
    (wave + 90.0).rem_euclid(180.0)
}

/// One patch size's window, structure tensors and FFT plan, reused over patches and frames.
pub(crate) struct FabricPlan {
    w: usize,
    window: Vec<f32>,
    window_sum: f64,
    /// `(Q_cc − ½, Q_cr)` in the FFT's layout `kc·w + kr`.
    q: Vec<[f32; 2]>,
    fft: Arc<dyn Fft<f32>>,
}

/// Per-thread buffers of a [`FabricPlan`].
pub(crate) struct FabricScratch {
    buf: Vec<Complex32>,
    fft: Vec<Complex32>,
    patch: Vec<f32>,
}

impl FabricPlan {
    /// Plans for `w × w` patches.
    pub fn new(w: usize) -> Self {
        Self::with_window(hann_window(w))
    }

    /// Plans for the patches of a given square window (tests compare window forms).
    fn with_window(win: Array2<f64>) -> Self {
        let w = win.nrows();
        let q = structure_tensors(w);
        let mut planner = FftPlanner::<f32>::new();
        FabricPlan {
            w,
            window_sum: win.sum(),
            window: win.iter().map(|&v| v as f32).collect(),
            q: (0..w * w).map(|i| [q[[i / w, i % w, 0]] as f32, q[[i / w, i % w, 1]] as f32]).collect(),
            fft: planner.plan_fft_forward(w),
        }
    }

    /// Buffers for one thread.
    pub fn scratch(&self) -> FabricScratch {
        let n = self.w * self.w;
        FabricScratch {
            buf: vec![Complex32::new(0.0, 0.0); n],
            fft: vec![Complex32::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
            patch: vec![0.0; n],
        }
    }

    /// Writes `(I/m − μ_W)·W` of the patch at `(r0, c0)` into `out`; false when the patch is
    /// flat (relative variance below 1e-12) or its mean is not positive and finite.
    /// Two passes: `Σ I` and `Σ I·W` first (so `μ_W = Σ I·W / (m Σ W)`), then the output.
    fn prepare(&self, img: &ArrayView2<f32>, r0: usize, c0: usize, out: &mut [f32]) -> bool {
        let w = self.w;
        let block = img.slice(ndarray::s![r0..r0 + w, c0..c0 + w]);
        let (mut sum, mut wsum) = (0.0f64, 0.0f64);
        for (row, win) in block.rows().into_iter().zip(self.window.chunks_exact(w)) {
            let (mut a, mut b) = (0.0f32, 0.0f32);
            for (&v, &x) in row.iter().zip(win) {
                a += v;
                b += v * x;
            }
            sum += a as f64;
            wsum += b as f64;
        }
        let mean = sum / (w * w) as f64;
        if !(mean.is_finite() && mean > 0.0) {
            return false;
        }
        let inv = (1.0 / mean) as f32;
        let mu = (wsum / (mean * self.window_sum)) as f32;
        let mut var = 0.0f64;
        for ((row, win), dst) in block.rows().into_iter().zip(self.window.chunks_exact(w)).zip(out.chunks_exact_mut(w))
        {
            let mut v2 = 0.0f32;
            for ((&v, &x), d) in row.iter().zip(win).zip(dst.iter_mut()) {
                *d = (v * inv - mu) * x;
                v2 += *d * *d;
            }
            var += v2 as f64;
        }
        var / (self.window_sum * self.window_sum / (w * w) as f64) > 1e-12
    }

    /// 2-D FFT in place: rows, transpose, rows again, leaving index `kc·w + kr`.
    fn fft2(&self, sc: &mut FabricScratch) {
        let w = self.w;
        self.fft.process_with_scratch(&mut sc.buf, &mut sc.fft);
        for r in 0..w {
            for c in r + 1..w {
                sc.buf.swap(r * w + c, c * w + r);
            }
        }
        self.fft.process_with_scratch(&mut sc.buf, &mut sc.fft);
    }

    /// The order tensors `(T_cc, T_cr)` (eq. 5.4) of up to two patches at once: both real
    /// patches go into one complex FFT (`z = a + i·b`) and are separated by the symmetry
    /// `A(k) = (Z(k) + Z*(−k))/2`, `B(k) = (Z(k) − Z*(−k))/2i`. `None` for a flat patch.
    pub fn tensors(
        &self,
        img: &ArrayView2<f32>,
        a: (usize, usize),
        b: Option<(usize, usize)>,
        sc: &mut FabricScratch,
    ) -> [Option<[f64; 2]>; 2] {
        let w = self.w;
        let mut ok = [false, false];
        let mut patch = std::mem::take(&mut sc.patch);
        ok[0] = self.prepare(img, a.0, a.1, &mut patch);
        for (z, &p) in sc.buf.iter_mut().zip(&patch) {
            *z = Complex32::new(if ok[0] { p } else { 0.0 }, 0.0);
        }
        if let Some(b) = b {
            ok[1] = self.prepare(img, b.0, b.1, &mut patch);
            if ok[1] {
                for (z, &p) in sc.buf.iter_mut().zip(&patch) {
                    z.im = p;
                }
            }
        }
        sc.patch = patch;
        if !ok[0] && !ok[1] {
            return [None, None];
        }
        self.fft2(sc);
        // S(k) = S(−k) and Q(k) = Q(−k): sum columns kc ≤ w/2, the others twice over
        // through their mirrors; columns 0 and w/2 (their own mirrors) once.
        let mut acc = [[0.0f64; 3]; 2];
        for kc in 0..=w / 2 {
            let nc = (w - kc) % w;
            let weight = if kc == 0 || 2 * kc == w { 1.0 } else { 2.0 };
            let (row, mirror, q) =
                (&sc.buf[kc * w..kc * w + w], &sc.buf[nc * w..nc * w + w], &self.q[kc * w..kc * w + w]);
            let (mut sa, mut sb) = ([0.0f32; 3], [0.0f32; 3]);
            let mut add = |z: Complex32, zn: Complex32, q: &[f32; 2]| {
                let (pa, pb) = ((z + zn).norm_sqr(), (z - zn).norm_sqr());
                sa[0] += pa;
                sa[1] += pa * q[0];
                sa[2] += pa * q[1];
                sb[0] += pb;
                sb[1] += pb * q[0];
                sb[2] += pb * q[1];
            };
            if kc != 0 {
                add(row[0], mirror[0].conj(), &q[0]);
            }
            for ((&z, &zn), q) in row[1..].iter().zip(mirror[1..].iter().rev()).zip(&q[1..]) {
                add(z, zn.conj(), q);
            }
            for k in 0..3 {
                acc[0][k] += weight * sa[k] as f64;
                acc[1][k] += weight * sb[k] as f64;
            }
        }
        let t = |s: [f64; 3], ok: bool| {
            (ok && s[0] > 0.0).then(|| [std::f64::consts::SQRT_2 * s[1] / s[0], std::f64::consts::SQRT_2 * s[2] / s[0]])
        };
        [t(acc[0], ok[0]), t(acc[1], ok[1] && b.is_some())]
    }

    /// The order tensors of every patch of `img`: `[rows, columns, 2]`, NaN for flat patches.
    /// Patches are shared out over rayon's threads two per FFT.
    ///
    /// # Errors
    /// [`Error::Invalid`] when the grid was made for another patch size or does not fit.
    pub fn frame_tensors(&self, img: &ArrayView2<f32>, grid: &PatchGrid) -> Result<Array3<f64>> {
        let (h, wd) = img.dim();
        let last = |n: usize| (n - 1) * grid.step + grid.patch;
        if grid.patch != self.w || grid.is_empty() || last(grid.rows) > h || last(grid.columns) > wd {
            return Err(Error::invalid(
                "patch grid",
                format!("does not fit a {h}×{wd} image with {} px patches", self.w),
            ));
        }
        let origins: Vec<(usize, usize)> =
            (0..grid.rows).flat_map(|i| (0..grid.columns).map(move |j| (i * grid.step, j * grid.step))).collect();
        let out: Vec<[Option<[f64; 2]>; 2]> = origins
            .par_chunks(2)
            .map_init(|| self.scratch(), |sc, pair| self.tensors(img, pair[0], pair.get(1).copied(), sc))
            .collect();
        let mut t = Array3::from_elem((grid.rows, grid.columns, 2), f64::NAN);
        for (k, v) in out.iter().flatten().take(grid.len()).enumerate() {
            if let Some(v) = v {
                t[[k / grid.columns, k % grid.columns, 0]] = v[0];
                t[[k / grid.columns, k % grid.columns, 1]] = v[1];
            }
        }
        Ok(t)
    }
}

/// A fabric field over a patch grid: the time-averaged order tensor T̄ per patch.
#[derive(Debug, Clone, PartialEq)]
pub struct FabricField {
    /// The patches.
    pub grid: PatchGrid,
    /// T̄ = mean over frames of `(T_cc, T_cr)`, `[rows, columns, 2]`; NaN where no frame
    /// gave a value (flat patches).
    pub tensor: Array3<f64>,
    /// Frames that contributed to each patch.
    pub counts: Array2<usize>,
    /// The frames averaged.
    pub frames: std::ops::Range<usize>,
    /// Per-frame tensors `[frames, rows, columns, 2]`, when asked for.
    pub per_frame: Option<Array4<f32>>,
}

/// What a fabric field says in numbers (for summaries and reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FabricSummary {
    /// Patches in the grid.
    pub patches: usize,
    /// Patches with no value (flat in every frame).
    pub undetermined: usize,
    /// Mean ‖T̄‖ over determined patches.
    pub mean_order: f64,
    /// Patches whose ‖T̄‖ lies below the white-noise floor (no detectable orientation).
    pub below_noise_floor: usize,
    /// The floor: mean ‖T‖ of one frame of white noise at this patch size.
    pub noise_floor: f64,
    /// Counts of director angles in 18 bins of 10° from 0°, over patches above the floor.
    pub angle_histogram: Vec<usize>,
}

impl FabricField {
    /// ‖T̄‖ per patch (NaN where undetermined).
    pub fn order(&self) -> Array2<f64> {
        self.map(order)
    }
    /// Director angle per patch, degrees in [0, 180) (NaN where undetermined).
    pub fn angle(&self) -> Array2<f64> {
        self.map(director_angle)
    }
    /// Unit long-axis director `(column, row)` per patch, `[rows, columns, 2]`.
    pub fn director(&self) -> Array3<f64> {
        let a = self.angle();
        Array3::from_shape_fn((self.grid.rows, self.grid.columns, 2), |(i, j, k)| {
            let t = a[[i, j]].to_radians();
            if k == 0 { t.cos() } else { t.sin() }
        })
    }
    fn map(&self, f: fn([f64; 2]) -> f64) -> Array2<f64> {
        Array2::from_shape_fn((self.grid.rows, self.grid.columns), |(i, j)| {
            let t = [self.tensor[[i, j, 0]], self.tensor[[i, j, 1]]];
            if t[0].is_finite() && t[1].is_finite() { f(t) } else { f64::NAN }
        })
    }
    /// Mean order, the noise floor and the angle histogram.
    pub fn summary(&self) -> FabricSummary {
        let floor = noise_floor(self.grid.patch);
        let (o, a) = (self.order(), self.angle());
        let det: Vec<(f64, f64)> =
            o.iter().zip(a.iter()).filter(|(o, _)| o.is_finite()).map(|(&o, &a)| (o, a)).collect();
        let mut hist = vec![0; 18];
        for &(_, a) in det.iter().filter(|(o, _)| *o >= floor) {
            hist[((a / 10.0) as usize).min(17)] += 1;
        }
        FabricSummary {
            patches: self.grid.len(),
            undetermined: self.grid.len() - det.len(),
            mean_order: det.iter().map(|d| d.0).sum::<f64>() / det.len().max(1) as f64,
            below_noise_floor: det.iter().filter(|d| d.0 < floor).count(),
            noise_floor: floor,
            angle_histogram: hist,
        }
    }
}

/// Mean ‖T‖ of one frame of white noise in `w` px patches: 64 patches of a fixed-seed
/// uniform noise (the level below which a patch shows no detectable orientation).
pub fn noise_floor(w: usize) -> f64 {
    let plan = FabricPlan::new(w);
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let img = Array2::from_shape_simple_fn((8 * w, 8 * w), || 1.0 + next());
    let grid = PatchGrid { rows: 8, columns: 8, patch: w, step: w };
    plan.frame_tensors(&img.view(), &grid)
        .map(|t| {
            let o: Vec<f64> =
                t.outer_iter().flat_map(|r| r.outer_iter().map(|v| order([v[0], v[1]])).collect::<Vec<_>>()).collect();
            o.iter().sum::<f64>() / o.len() as f64
        })
        .unwrap_or(f64::NAN)
}

/// The fabric of one image (no time averaging).
///
/// # Errors
/// [`Error::Invalid`] for bad settings or an image smaller than a patch; non-finite pixels.
pub fn fabric_image(img: &ArrayView2<f32>, settings: &FabricSettings) -> Result<FabricField> {
    let (h, w) = img.dim();
    let grid = PatchGrid::new([h, w], settings)?;
    check_finite("image", 0, img)?;
    let tensor = FabricPlan::new(grid.patch).frame_tensors(img, &grid)?;
    let counts = tensor.index_axis(ndarray::Axis(2), 0).mapv(|v| usize::from(v.is_finite()));
    Ok(FabricField { grid, tensor, counts, frames: 0..1, per_frame: None })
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
    let mut sum = Array3::<f64>::zeros((grid.rows, grid.columns, 2));
    let mut counts = Array2::<usize>::zeros((grid.rows, grid.columns));
    let mut per_frame =
        keep_frames.then(|| Array4::<f32>::from_elem((frames.len(), grid.rows, grid.columns, 2), f32::NAN));
    for (done, k) in frames.clone().enumerate() {
        let img = src.frame(k)?;
        crate::stack::check_shape(&src.name(), k, &img.view(), shape)?;
        check_finite(&src.name(), k, &img.view())?;
        let t = plan.frame_tensors(&img.view(), &grid)?;
        for ((i, j), c) in counts.indexed_iter_mut() {
            let v = [t[[i, j, 0]], t[[i, j, 1]]];
            if v[0].is_finite() && v[1].is_finite() {
                *c += 1;
                sum[[i, j, 0]] += v[0];
                sum[[i, j, 1]] += v[1];
                if let Some(pf) = per_frame.as_mut() {
                    pf[[done, i, j, 0]] = v[0] as f32;
                    pf[[done, i, j, 1]] = v[1] as f32;
                }
            }
        }
        progress(done + 1, frames.len());
    }
    let tensor = Array3::from_shape_fn(sum.dim(), |(i, j, k)| {
        let c = counts[[i, j]];
        if c == 0 { f64::NAN } else { sum[[i, j, k]] / c as f64 }
    });
    Ok(FabricField { grid, tensor, counts, frames, per_frame })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stripes `1 + 0.5 sin(2π k·x)` whose wavevector is at `wave` degrees (so their long
    /// axis is at `wave + 90°`), wavelength `lambda` px.
    fn stripes(n: usize, wave: f64, lambda: f64) -> Array2<f32> {
        let (c, s) = (wave.to_radians().cos(), wave.to_radians().sin());
        Array2::from_shape_fn((n, n), |(r, col)| {
            (1.0 + 0.5 * (std::f64::consts::TAU * (col as f64 * c + r as f64 * s) / lambda).sin()) as f32
        })
    }

    fn angle_diff(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(180.0);
        d.min(180.0 - d)
    }

    fn noise(n: usize, seed: u64) -> Array2<f32> {
        let mut s = seed | 1;
        Array2::from_shape_simple_fn((n, n), || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            1.0 + (s >> 40) as f32 / (1u64 << 24) as f32
        })
    }

    #[test]
    fn cell_integral_matches_converged_quadrature() {
        let m = 800;
        for &(kx, ky) in &[(0.0, 1.0), (1.0, 1.0), (3.0, -2.0), (-5.0, 0.0), (0.0, 0.0), (12.0, 7.0)] {
            let (mut xx, mut xy) = (0.0, 0.0);
            for i in 0..m {
                for j in 0..m {
                    let x = kx - 0.5 + (i as f64 + 0.5) / m as f64;
                    let y = ky - 0.5 + (j as f64 + 0.5) / m as f64;
                    let r2 = x * x + y * y;
                    xx += x * x / r2;
                    xy += x * y / r2;
                }
            }
            let n = (m * m) as f64;
            let (a, b) = cell_tensor(kx, ky);
            assert!(
                (a - xx / n).abs() < 2e-5 && (b - xy / n).abs() < 2e-5,
                "({kx},{ky}): {a} {b} vs {} {}",
                xx / n,
                xy / n
            );
        }
        // The DC cell is isotropic; far cells tend to k⊗k/|k|².
        let (a, b) = cell_tensor(0.0, 0.0);
        assert!((a - 0.5).abs() < 1e-12 && b.abs() < 1e-12);
        let (a, b) = cell_tensor(30.0, 40.0);
        assert!((a - 0.36).abs() < 1e-3 && (b - 0.48).abs() < 1e-3);
    }

    #[test]
    fn hann_window_is_radial_centred_and_vanishes_at_the_edge() {
        for w in [48, 49] {
            let win = hann_window(w);
            assert_eq!(win, win.t().to_owned());
            let rot = Array2::from_shape_fn((w, w), |(r, c)| win[[c, w - 1 - r]]);
            assert!(win.iter().zip(rot.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
            assert_eq!(win[[0, 0]], 0.0);
            assert!(win[[0, w / 2]] < 0.01, "edge value {}", win[[0, w / 2]]);
            let max = win.iter().cloned().fold(0.0, f64::max);
            assert!(max > 0.99 && max <= 1.0);
        }
        // Odd sizes have a centre pixel with W = 1.
        assert_eq!(hann_window(49)[[24, 24]], 1.0);
    }

    #[test]
    fn stripes_at_every_angle_give_the_long_axis_to_half_a_degree() {
        let settings = FabricSettings::default();
        let mut worst = (0.0f64, 1.0f64);
        for step in 0..24 {
            let wave = step as f64 * 7.5;
            let f = fabric_image(&stripes(96, wave, 6.0).view(), &settings).unwrap();
            for (&a, &o) in f.angle().iter().zip(f.order().iter()) {
                worst.0 = worst.0.max(angle_diff(a, wave + 90.0));
                worst.1 = worst.1.min(o);
            }
        }
        eprintln!("stripes: worst angle error {:.4}°, lowest order {:.4}", worst.0, worst.1);
        assert!(worst.0 < 0.5, "worst angle error {:.3}°", worst.0);
        assert!(worst.1 > 0.9, "lowest order {:.3}", worst.1);
    }

    #[test]
    fn white_noise_has_no_order() {
        let floor = noise_floor(48);
        eprintln!("white-noise floor (48 px): {floor:.4}");
        assert!(floor < 0.06, "white-noise floor {floor:.4}");
        let f = fabric_image(&noise(480, 7).view(), &FabricSettings::default()).unwrap();
        let s = f.summary();
        assert!(s.mean_order < 0.06, "mean order {:.4}", s.mean_order);
        assert_eq!(s.undetermined, 0);
    }

    #[test]
    fn a_constant_offset_leaves_the_tensor_unchanged() {
        let img = stripes(48, 30.0, 9.0) + &(noise(48, 3) * 0.3);
        let t0 = fabric_image(&img.view(), &FabricSettings::default()).unwrap().tensor;
        for off in [5.0f32, 200.0] {
            let t = fabric_image(&(&img + off).view(), &FabricSettings::default()).unwrap().tensor;
            assert!((&t - &t0).iter().all(|d| d.abs() < 2e-4), "offset {off}: {t} vs {t0}");
        }
    }

    #[test]
    fn the_printed_window_loses_order_the_hann_window_keeps() {
        let w = 48;
        let c = (w as f64 - 1.0) / 2.0;
        let printed = Array2::from_shape_fn((w, w), |(r, col)| {
            let d = (r as f64 - c).hypot(col as f64 - c);
            (std::f64::consts::TAU * d / w as f64).cos() / 2.0
        });
        let img = stripes(w, 20.0, 7.0);
        let grid = PatchGrid { rows: 1, columns: 1, patch: w, step: w };
        let ord = |plan: &FabricPlan| {
            let t = plan.frame_tensors(&img.view(), &grid).unwrap();
            order([t[[0, 0, 0]], t[[0, 0, 1]]])
        };
        let (hann, thesis) = (ord(&FabricPlan::new(w)), ord(&FabricPlan::with_window(printed)));
        eprintln!("order of stripes: Hann {hann:.4}, printed eq. 5.1 {thesis:.4}");
        assert!(hann > 0.9 && thesis < hann - 0.1, "Hann {hann:.3}, printed eq. 5.1 {thesis:.3}");
    }

    #[test]
    fn two_patches_in_one_fft_equal_one_at_a_time() {
        let img = stripes(96, 50.0, 8.0) + &noise(96, 11);
        let plan = FabricPlan::new(48);
        let mut sc = plan.scratch();
        let [a, b] = plan.tensors(&img.view(), (0, 0), Some((40, 17)), &mut sc);
        let [a1, _] = plan.tensors(&img.view(), (0, 0), None, &mut sc);
        let [b1, _] = plan.tensors(&img.view(), (40, 17), None, &mut sc);
        for (x, y) in [(a.unwrap(), a1.unwrap()), (b.unwrap(), b1.unwrap())] {
            assert!((x[0] - y[0]).abs() < 1e-4 && (x[1] - y[1]).abs() < 1e-4, "{x:?} vs {y:?}");
        }
    }

    #[test]
    fn rotating_or_transposing_the_image_rotates_or_mirrors_every_director() {
        let img = stripes(144, 20.0, 7.0) + &(noise(144, 5) * 0.8);
        let s = FabricSettings::default();
        let a = fabric_image(&img.view(), &s).unwrap().angle();
        // Rotating the image 90° (new (r, c) = old (n−1−c, r)) turns directions by +90°.
        let n = img.nrows();
        let rot = Array2::from_shape_fn((n, n), |(r, c)| img[[n - 1 - c, r]]);
        let ar = fabric_image(&rot.view(), &s).unwrap().angle();
        let at = fabric_image(&img.t().to_owned().view(), &s).unwrap().angle();
        let g = a.nrows();
        for i in 0..g {
            for j in 0..g {
                // Patch (i, j) of the original is patch (j, g−1−i) after rotation, (j, i) after transposing.
                let d = angle_diff(ar[[j, g - 1 - i]], a[[i, j]] + 90.0);
                assert!(d < 1e-3, "rotated patch ({i},{j}) off by {d}°");
                let d = angle_diff(at[[j, i]], 90.0 - a[[i, j]]);
                assert!(d < 1e-3, "transposed patch ({i},{j}) off by {d}°");
            }
        }
    }

    #[test]
    fn flat_patches_are_undetermined_and_bad_frames_are_errors() {
        let mut img = stripes(96, 0.0, 6.0);
        img.slice_mut(ndarray::s![..48, ..48]).fill(3.0);
        let f = fabric_image(&img.view(), &FabricSettings::default()).unwrap();
        assert!(f.order()[[0, 0]].is_nan() && f.order()[[2, 2]] > 0.9);
        assert_eq!(f.summary().undetermined, 1);
        img[[60, 61]] = f32::NAN;
        let e = fabric_image(&img.view(), &FabricSettings::default()).unwrap_err().to_string();
        assert!(e.contains("row 60, column 61"), "{e}");
        let e = fabric_image(&stripes(40, 0.0, 6.0).view(), &FabricSettings::default()).unwrap_err().to_string();
        assert!(e.contains("do not fit"), "{e}");
        let mut src = crate::stack::MemoryStack::new(vec![img.clone()], "m").unwrap();
        let e = fabric_stack(&mut src, &FabricSettings::default(), Some(0..3), false, &|_, _| {}).unwrap_err();
        assert!(e.to_string().contains("beyond the 1 frames"), "{e}");
    }

    #[test]
    fn time_averaging_averages_tensors_and_keeps_frames_on_request() {
        let frames = vec![stripes(96, 0.0, 6.0), stripes(96, 90.0, 6.0), stripes(96, 0.0, 6.0)];
        let mut src = crate::stack::MemoryStack::new(frames, "m").unwrap();
        let f = fabric_stack(&mut src, &FabricSettings::default(), Some(0..2), true, &|_, _| {}).unwrap();
        // Crossed stripes average to an isotropic tensor.
        assert!(f.order().iter().all(|&o| o < 0.05), "{}", f.order());
        assert_eq!(f.per_frame.as_ref().unwrap().dim(), (2, 3, 3, 2));
        assert!(f.counts.iter().all(|&c| c == 2));
    }
}
