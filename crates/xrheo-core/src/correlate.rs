//! Interrogation windows and their normalised auto- and cross-correlations
//! (thesis eqs. 3.8/3.9 in 1-D, 4.6/4.7 in 2-D), by real-to-complex FFTs, averaged over pairs.
//!
//! # Normalisation and shift convention
//! The window W of frame 1 (N pixels) is correlated against its *search region* — W grown
//! by S on every side — of frame 1 (for A) and of frame 2 (for C). With `a = L1 − mean_W(L1)`
//! and `b = L2 − mean_W(L2)`,
//!
//! - `A(m) = Σ_{p∈W} a(p)·a(p+m) / Σ_{p∈W} a(p)²` (so `A(0) = 1`; eq. 4.6 divided by N),
//! - `C(m) = Σ_{p∈W} a(p)·b(p+m) / Σ_{p∈W} a(p)²`.
//!
//! C is divided by σ1² rather than the thesis' σ1σ2 (eq. 4.7): with the search region, a
//! rigid translation by `d` then gives `C(m) = A(m − d)` *exactly*, and extra noise in frame 2
//! does not scale C down (which would bias `C = A * f` under `Σ f = 1`). If frame 2 is frame
//! 1 moved by `d` pixels, the PDF of `C = A * f` (eq. 4.8) peaks at `+d`. Arrays are indexed
//! `[S + m_row, S + m_col]` for shifts `−S ≤ m ≤ S` (rows first, then columns).
//!
//! Averaging over pairs is done on the spectra (the correlation is linear in them), so each
//! window pays one inverse transform per stack, not per pair.

use crate::error::{Error, Result};
use crate::geom::{Grid, View};
use crate::stack::Normalised;
use ndarray::{Array2, ArrayView2, s};
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Correlation parameters (thesis defaults: 180 px windows, 20 pairs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorrelationSettings {
    /// Square window side in pixels.
    pub window: usize,
    /// Number of frame pairs (t, t + lag) averaged, spread evenly over the stack.
    pub pairs: usize,
    /// Largest shift S computed (pixels); `None` = window / 4.
    pub max_shift: Option<usize>,
    /// Windows whose averaged cross-correlation peak is below this are flagged as
    /// texture-poor and excluded.
    pub min_quality: f64,
    /// High-pass filter applied to both A and C: `G(k) = 1 − exp(−2π²σ²|k|²)` with σ in
    /// pixels (`None` = off). Because `g*C = (g*A)*f` for any linear filter g, the PDF is
    /// unchanged in expectation, but A becomes narrow and the deconvolution well-posed
    /// when grains are many pixels wide.
    pub highpass: Option<f64>,
    /// How frames are normalised before correlating.
    pub normalisation: crate::stack::Normalisation,
    /// Removes the spike that pixel noise adds to A at zero shift ([`pixel_noise_spike`]).
    /// Noise independent between pixels and frames adds its variance to `A(0)` alone and
    /// nothing to C, so `C = A * f` fails by exactly that spike; left in, it broadens the
    /// PDFs (`tests/stability.rs`: at 5 % intensity noise the nine PDFs moved by a mean L1
    /// of 0.665 from the noiseless ones with the spike kept, 0.011 with it removed).
    pub pixel_noise: bool,
    /// Adds each pair's time-reversed correlations, flipped, to A and C: the window of frame
    /// t + lag against the search region of frame t, `Σ_W L₂(x) L₂(x−s) / σ₂²` and
    /// `Σ_W L₂(x) L₁(x−s) / σ₂²` beside eqs. 4.6/4.7's `Σ_W L₁(x) L₁(x+s) / σ₁²` and
    /// `Σ_W L₁(x) L₂(x+s) / σ₁²` (L₁ = frame t, L₂ = frame t + lag). Each half satisfies
    /// `C = A * f` in expectation, so the PDF's expectation is unchanged; `false` is the
    /// one-way form of eqs. 4.6/4.7. Why: relative to frame t's A alone, the cross term of
    /// two grains i, j in C sits at the displacement of one of them, `d_j`; relative to the
    /// mean of the two frames' auto-correlations it sits at their mean `(d_i + d_j)/2`.
    /// Where grains at one spot move differently (shear through the depth) the one-way
    /// form's cross terms scatter the fitted spread. On the layered shear (20 pairs)
    /// the worst std error against the grains fell from 0.400 to 0.094 px and the L1 from
    /// 0.52 to 0.38, more than the √2 of twice the samples (`tests/velocimetry.rs`). Cost:
    /// a fourth window spectrum per pair.
    pub symmetric: bool,
    /// Also correlates the first and the second half of the pairs on their own
    /// ([`WindowCorrelation::halves`]), so that the deconvolution can estimate each window's
    /// sampling error from the two halves' PDFs. Why: with 20 pairs the sampled cross terms
    /// between grains move a PDF's mean by ~0.1 px (the layered shear: 0.109 px worst
    /// over 20 decorrelated pairs, 0.035 over 200), and nothing else in the output shows it.
    /// The halves are the two ends of the stack, the most decorrelated split the pairs
    /// allow. Cost: two more (2S+1)² inverse transforms per window, none per pair; the
    /// deconvolution solves each usable window twice more.
    pub sampling_error: bool,
}

impl Default for CorrelationSettings {
    fn default() -> Self {
        CorrelationSettings {
            window: 180,
            pairs: 20,
            max_shift: None,
            min_quality: 0.15,
            highpass: Some(2.0),
            normalisation: crate::stack::Normalisation::MeanIntensity,
            pixel_noise: true,
            symmetric: true,
            sampling_error: true,
        }
    }
}

impl CorrelationSettings {
    /// The shift range S.
    pub fn shift(&self) -> usize {
        self.max_shift.unwrap_or(self.window / 4).max(1)
    }
    /// Checks ranges.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if self.window < 8 {
            return Err(Error::invalid("window", format!("expected at least 8 pixels, got {}", self.window)));
        }
        if self.pairs == 0 {
            return Err(Error::invalid("pairs", "expected at least one pair"));
        }
        if self.highpass.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
            return Err(Error::invalid("highpass", "expected a positive filter width σ in pixels"));
        }
        if self.shift() >= self.window {
            return Err(Error::invalid(
                "max_shift",
                format!("{} must be smaller than the window {}", self.shift(), self.window),
            ));
        }
        Ok(())
    }
}

/// One interrogation window on an image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Grid indices `[along the columns axis, along the rows axis]` (or a running index).
    pub index: [usize; 2],
    /// Centre in continuous pixel coordinates (row, column).
    pub center: (f64, f64),
    /// Pixel rows `start..end` after clipping to the image.
    pub rows: (usize, usize),
    /// Pixel columns `start..end` after clipping.
    pub cols: (usize, usize),
    /// Why the window is excluded, if it is.
    pub excluded: Option<String>,
}

/// The windows of an axis-aligned view centred on the projections of the grid's cell
/// centres (docs/design.md). A window with less than half its area inside the image is excluded.
///
/// # Errors
/// [`Error::Config`] when the view is not axis-aligned or its image misses the grid.
pub fn grid_windows(view: &View, grid: &Grid, window: usize) -> Result<Vec<Window>> {
    let (ca, ra) = match (view.columns.axis(), view.rows.axis(), view.beam.axis()) {
        (Some(c), Some(r), Some(_)) => (c.index(), r.index()),
        _ => {
            return Err(Error::config(
                format!("view `{}`", view.name),
                "reconstruction needs axis-aligned beam, columns and rows",
            ));
        }
    };
    let [nr, nc] = view.size;
    let mut out = Vec::new();
    for ir in 0..grid.cells[ra] {
        for ic in 0..grid.cells[ca] {
            let mut idx = [0usize; 3];
            idx[ca] = ic;
            idx[ra] = ir;
            let (r, c) = view.to_pixel(&grid.center(idx));
            let (r0, c0) =
                ((r - window as f64 / 2.0 + 0.5).floor() as isize, (c - window as f64 / 2.0 + 0.5).floor() as isize);
            let clip = |a: isize, n: usize| {
                (a.clamp(0, n as isize) as usize, (a + window as isize).clamp(0, n as isize) as usize)
            };
            let (rows, cols) = (clip(r0, nr), clip(c0, nc));
            let area = (rows.1 - rows.0) * (cols.1 - cols.0);
            let excluded = (2 * area < window * window)
                .then(|| format!("only {area} of {} pixels inside the image", window * window));
            out.push(Window { index: [ic, ir], center: (r, c), rows, cols, excluded });
        }
    }
    if out.iter().all(|w| w.excluded.is_some()) {
        let name = match &view.stack {
            Some(stack) => format!("view `{}` (stack {stack})", view.name),
            None => format!("view `{}`", view.name),
        };
        let msg = if window > nr.min(nc) {
            format!(
                "the {window}×{window} px interrogation windows are larger than the {nr}×{nc} px image: expected a \
                 correlation window of at most {} px",
                nr.min(nc)
            )
        } else {
            "no interrogation window lies inside the image: the grid falls outside the view".to_string()
        };
        return Err(Error::config(name, msg));
    }
    Ok(out)
}

/// Regular windows of side `window` every `step` pixels over an image (for benchmarks and
/// image-only analyses); `index` is `[column number, row number]`.
pub fn regular_windows(shape: [usize; 2], window: usize, step: usize) -> Vec<Window> {
    let step = step.max(1);
    let mut out = Vec::new();
    let (mut ir, mut r0) = (0, 0);
    while r0 + window <= shape[0] {
        let (mut ic, mut c0) = (0, 0);
        while c0 + window <= shape[1] {
            let center = (r0 as f64 + (window as f64 - 1.0) / 2.0, c0 as f64 + (window as f64 - 1.0) / 2.0);
            out.push(Window {
                index: [ic, ir],
                center,
                rows: (r0, r0 + window),
                cols: (c0, c0 + window),
                excluded: None,
            });
            c0 += step;
            ic += 1;
        }
        r0 += step;
        ir += 1;
    }
    out
}

/// The next size ≥ n whose prime factors are all ≤ 7 (fast FFT lengths).
pub(crate) fn fast_len(n: usize) -> usize {
    (n..)
        .find(|&m| {
            let mut k = m;
            for p in [2, 3, 5, 7] {
                while k % p == 0 {
                    k /= p;
                }
            }
            k == 1
        })
        .unwrap_or(n)
}

/// FFT plans for windows up to `h × w` pixels and shifts up to `S`, built once and shared
/// by every window, pair and worker.
///
/// The window W of frame 1 is correlated against the *search region* W grown by S on every
/// side (clipped to the image) of frame 1 (for A) and of frame 2 (for C), both
/// mean-subtracted with the window's own means. For a rigid translation by d this makes
/// `C(m) = A(m − d)` exact for every |m| ≤ S: no overlap bias, unlike correlating two
/// equal windows. The padded transform is `(h + 2S) × (w + 2S)` (next 7-smooth sizes), so
/// the circular correlation equals the linear one on the shifts kept.
#[derive(Clone)]
pub(crate) struct CorrelationPlan {
    ph: usize,
    pw: usize,
    s: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    col_fwd: Arc<dyn Fft<f32>>,
    col_inv: Arc<dyn Fft<f32>>,
}

/// Per-worker buffers of a [`CorrelationPlan`].
pub(crate) struct Scratch {
    row: Vec<f32>,
    row_out: Vec<Complex32>,
    fft: Vec<Complex32>,
    out_row: Vec<f32>,
    tmp: Vec<Complex32>,
    spec: [Vec<Complex32>; 4],
}

impl CorrelationPlan {
    /// Plans for windows of at most `h × w` pixels and shifts `|m| ≤ s`.
    pub fn new(h: usize, w: usize, s: usize) -> Self {
        let (ph, pw) = (fast_len(h + 2 * s), fast_len(w + 2 * s));
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
        CorrelationPlan {
            ph,
            pw,
            s,
            r2c: rp.plan_fft_forward(pw),
            c2r: rp.plan_fft_inverse(pw),
            col_fwd: cp.plan_fft_forward(ph),
            col_inv: cp.plan_fft_inverse(ph),
        }
    }
    /// Length of a spectrum buffer.
    pub(crate) fn spectrum_len(&self) -> usize {
        (self.pw / 2 + 1) * self.ph
    }
    /// Fresh per-worker buffers.
    pub(crate) fn scratch(&self) -> Scratch {
        let n = self
            .r2c
            .get_scratch_len()
            .max(self.c2r.get_scratch_len())
            .max(self.col_fwd.get_inplace_scratch_len())
            .max(self.col_inv.get_inplace_scratch_len());
        let z = || vec![Complex32::default(); self.spectrum_len()];
        Scratch {
            row: vec![0.0; self.pw],
            row_out: vec![Complex32::default(); self.pw / 2 + 1],
            fft: vec![Complex32::default(); n],
            out_row: vec![0.0; self.pw],
            tmp: vec![Complex32::default(); self.ph],
            spec: [z(), z(), z(), z()],
        }
    }

    /// Spectrum of `x − mean` placed with its top-left pixel at `at` of the zero-padded
    /// array, stored column-major (`[column frequency][row frequency]`) in `out`.
    pub(crate) fn spectrum_with_scratch(
        &self,
        x: ArrayView2<f32>,
        mean: f32,
        at: (usize, usize),
        out: &mut [Complex32],
        sc: &mut Scratch,
    ) {
        let nf = self.pw / 2 + 1;
        let (nr, nc) = x.dim();
        for (r, row) in x.outer_iter().enumerate() {
            // The transform uses its input as scratch, so the padding is cleared each row.
            sc.row.fill(0.0);
            let dst = &mut sc.row[at.1..at.1 + nc];
            // A contiguous row is copied as a slice, which vectorises.
            match row.as_slice() {
                Some(src) => dst.iter_mut().zip(src).for_each(|(d, &v)| *d = v - mean),
                None => dst.iter_mut().zip(row.iter()).for_each(|(d, &v)| *d = v - mean),
            }
            let _ = self.r2c.process_with_scratch(&mut sc.row, &mut sc.row_out, &mut sc.fft);
            for (f, v) in sc.row_out.iter().enumerate() {
                out[f * self.ph + at.0 + r] = *v;
            }
        }
        for col in out.chunks_exact_mut(self.ph).take(nf) {
            // Only the rows outside the image's rows are left to clear.
            col[..at.0].fill(Complex32::default());
            col[at.0 + nr..].fill(Complex32::default());
        }
        // One call transforms every column (the buffer holds them back to back).
        self.col_fwd.process_with_scratch(&mut out[..nf * self.ph], &mut sc.fft);
    }

    /// The correlation for shifts `|m| ≤ S` from a (cross-)power spectrum
    /// `conj(F_window)·F_region`: inverse transforms of the columns, then only the 2S+1
    /// rows needed. Index `[S + m_row, S + m_col]`.
    pub(crate) fn shifts_with_scratch(&self, spec: &[Complex32], sc: &mut Scratch) -> Array2<f64> {
        let s = self.s;
        let nf = self.pw / 2 + 1;
        let n = 2 * s + 1;
        let scale = 1.0 / (self.ph * self.pw) as f64;
        let mut cols = vec![Complex32::default(); nf * n];
        for f in 0..nf {
            sc.tmp.copy_from_slice(&spec[f * self.ph..(f + 1) * self.ph]);
            self.col_inv.process_with_scratch(&mut sc.tmp, &mut sc.fft);
            for (i, m) in (-(s as isize)..=s as isize).enumerate() {
                cols[f * n + i] = sc.tmp[m.rem_euclid(self.ph as isize) as usize];
            }
        }
        let mut out = Array2::<f64>::zeros((n, n));
        for i in 0..n {
            for f in 0..nf {
                sc.row_out[f] = cols[f * n + i];
            }
            sc.row_out[0].im = 0.0;
            if self.pw.is_multiple_of(2) {
                sc.row_out[nf - 1].im = 0.0;
            }
            let _ = self.c2r.process_with_scratch(&mut sc.row_out, &mut sc.out_row, &mut sc.fft);
            for (j, m) in (-(s as isize)..=s as isize).enumerate() {
                out[[i, j]] = sc.out_row[m.rem_euclid(self.pw as isize) as usize] as f64 * scale;
            }
        }
        out
    }
}

/// Auto- and cross-correlation of one window, averaged over pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowCorrelation {
    /// `A`, `(2S+1)²`, `A[S, S] = 1` (all zero when no pair was usable).
    pub auto: Array2<f64>,
    /// `C`, `(2S+1)²`.
    pub cross: Array2<f64>,
    /// Pairs averaged.
    pub pairs: usize,
    /// Pairs skipped because a window was flat (σ = 0).
    pub flat_pairs: usize,
    /// Peak of the averaged cross-correlation: the window's texture/quality measure. It is
    /// taken relative to A(0) *before* the pixel-noise spike is removed, so noise lowers it.
    pub quality: f64,
    /// Share of the unfiltered `A(0)` removed as the pixel-noise spike
    /// ([`pixel_noise_spike`]; 0 when off or when none was found).
    #[serde(default)]
    pub pixel_noise: f64,
    /// Share of the window's texture that does not move over the stack, as the correlation
    /// sees it: `Σ_k g²|⟨F⟩|² / Σ_k g²⟨|F|²⟩` over the window spectra F of the pairs' first
    /// frames, g the high-pass. About 1/pairs for texture that renews; towards 1 for static
    /// structure (walls, the sample's edge, detector defects) and for grains slower than
    /// the stack is long. `None` where it is undetermined rather than a NaN: from
    /// [`correlate_pair`] (one frame says nothing) and for windows with no textured pair.
    pub static_fraction: Option<f64>,
    /// A and C of the first and of the second half of the pairs, normalised alike
    /// (`A[S, S] = 1`), when [`CorrelationSettings::sampling_error`] asks and each half has
    /// a textured pair.
    #[serde(default)]
    pub halves: Option<Box<[HalfCorrelation; 2]>>,
}

/// The correlations of one half of a window's pairs ([`CorrelationSettings::sampling_error`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HalfCorrelation {
    /// `A`, `(2S+1)²`, `A[S, S] = 1`.
    pub auto: Array2<f64>,
    /// `C`, `(2S+1)²`.
    pub cross: Array2<f64>,
    /// Pairs averaged.
    pub pairs: usize,
}

/// A window's correlations summed over some pairs, filtered, back at the shifts `|m| ≤ S`
/// but not yet normalised: sums over disjoint pairs add ([`Sums::plus`]), which is how the
/// first half of the pairs is kept while the accumulator goes on with the second.
struct Sums {
    /// Σ A before the high-pass, where the pixel-noise spike is measured.
    raw_auto: Option<Array2<f64>>,
    /// Σ A, Σ C after the high-pass.
    auto: Array2<f64>,
    cross: Array2<f64>,
    pairs: usize,
}

impl Sums {
    /// The sums over both sets of pairs.
    fn plus(&self, o: &Sums) -> Sums {
        Sums {
            raw_auto: self.raw_auto.as_ref().zip(o.raw_auto.as_ref()).map(|(a, b)| a + b),
            auto: &self.auto + &o.auto,
            cross: &self.cross + &o.cross,
            pairs: self.pairs + o.pairs,
        }
    }
}

/// Accumulates spectra of one window over pairs.
struct Accumulator {
    auto: Vec<Complex32>,
    cross: Vec<Complex32>,
    pairs: usize,
    flat: usize,
    /// Σ over pairs of the first frame's window spectrum, and of its power; empty (and
    /// skipped) where no static fraction is wanted.
    still: Vec<Complex32>,
    power: Vec<f32>,
    /// Pairs counted before the last [`Accumulator::split`] (their A and C sums were handed
    /// out and cleared).
    before: usize,
}

impl Accumulator {
    /// Hands out the A and C sums so far ([`sums`]) and clears them, so that the rest of the
    /// pairs sum on their own; the pair count and the static sums go on.
    fn split(&mut self, plan: &CorrelationPlan, sc: &mut Scratch, gains: Option<&[f32]>, raw: bool) -> Sums {
        let out = sums(plan, self, sc, gains, raw);
        self.auto.fill(Complex32::default());
        self.cross.fill(Complex32::default());
        self.before = self.pairs;
        out
    }
    fn new(len: usize, track_static: bool) -> Self {
        let kept = if track_static { len } else { 0 };
        Accumulator {
            auto: vec![Complex32::default(); len],
            cross: vec![Complex32::default(); len],
            pairs: 0,
            flat: 0,
            still: vec![Complex32::default(); kept],
            power: vec![0.0; kept],
            before: 0,
        }
    }
}

/// A window's variance (per pixel) below this counts as flat.
const FLAT: f64 = 1e-10;

/// `Σ f(x)` over a view in f64, row by row in eight lanes: independent lanes let the loop
/// vectorise, where one running sum is a chain of dependent additions (that chain was a
/// fifth of the correlation's time).
fn lane_sum(x: ArrayView2<f32>, f: impl Fn(f32) -> f64) -> f64 {
    let mut lanes = [0.0f64; 8];
    for row in x.outer_iter() {
        match row.as_slice() {
            Some(s) => {
                let mut chunks = s.chunks_exact(8);
                for c in &mut chunks {
                    lanes.iter_mut().zip(c).for_each(|(l, &v)| *l += f(v));
                }
                lanes.iter_mut().zip(chunks.remainder()).for_each(|(l, &v)| *l += f(v));
            }
            None => row.iter().enumerate().for_each(|(i, &v)| lanes[i % 8] += f(v)),
        }
    }
    lanes.iter().sum()
}

/// A window's mean and sum of squared deviations (two passes, for accuracy).
fn mean_ss(x: ArrayView2<f32>) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = lane_sum(x, |v| v as f64) / n;
    (mean, lane_sum(x, |v| (v as f64 - mean).powi(2)))
}

/// The search region of a window: W grown by S, clipped to the image, and its top-left in
/// the padded array.
fn region(win: &Window, s: usize, shape: (usize, usize)) -> ((usize, usize), (usize, usize), (usize, usize)) {
    let (r0, c0) = (win.rows.0.saturating_sub(s), win.cols.0.saturating_sub(s));
    let (r1, c1) = ((win.rows.1 + s).min(shape.0), (win.cols.1 + s).min(shape.1));
    ((r0, r1), (c0, c1), (r0 + s - win.rows.0, c0 + s - win.cols.0))
}

/// Adds one pair (`l1` = frame t, `l2` = frame t + lag) to a window's sums. One way (eqs.
/// 4.6/4.7): `A(s) = Σ_W L₁(x) L₁(x+s) / σ₁²` and `C(s) = Σ_W L₁(x) L₂(x+s) / σ₁²`, the
/// window W on frame t and the shifts reaching into its search region. With `symmetric`,
/// also the time-reversed pair flipped, `Σ_W L₂(x) L₂(x−s) / σ₂²` and
/// `Σ_W L₂(x) L₁(x−s) / σ₂²`: in spectra `F_W,₂·conj(F₂)` and `F_W,₂·conj(F₁)` (a flip of
/// the shift is a conjugate spectrum, the window and regions sharing one origin).
fn accumulate(
    plan: &CorrelationPlan,
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    win: &Window,
    symmetric: bool,
    acc: &mut Accumulator,
    sc: &mut Scratch,
) {
    let w = s![win.rows.0..win.rows.1, win.cols.0..win.cols.1];
    let (a, b) = (l1.slice(w), l2.slice(w));
    let n = a.len() as f64;
    let ((m1, sa), (m2, sb)) = (mean_ss(a), mean_ss(b));
    if !(sa / n > FLAT && sb / n > FLAT && sa.is_finite() && sb.is_finite()) {
        acc.flat += 1;
        return;
    }
    let ((er0, er1), (ec0, ec1), at) = region(win, plan.s, l1.dim());
    let e = s![er0..er1, ec0..ec1];
    let [mut fa, mut f1, mut f2, mut fb] = std::mem::take(&mut sc.spec);
    plan.spectrum_with_scratch(a, m1 as f32, (plan.s, plan.s), &mut fa, sc);
    plan.spectrum_with_scratch(l1.slice(e), m1 as f32, at, &mut f1, sc);
    plan.spectrum_with_scratch(l2.slice(e), m2 as f32, at, &mut f2, sc);
    let k = (1.0 / sa) as f32;
    for (((au, cr), x), (y1, y2)) in
        acc.auto.iter_mut().zip(acc.cross.iter_mut()).zip(fa.iter()).zip(f1.iter().zip(f2.iter()))
    {
        let xc = x.conj();
        *au += xc * y1 * k;
        *cr += xc * y2 * k;
    }
    if symmetric {
        plan.spectrum_with_scratch(b, m2 as f32, (plan.s, plan.s), &mut fb, sc);
        let k = (1.0 / sb) as f32;
        for (((au, cr), x), (y1, y2)) in
            acc.auto.iter_mut().zip(acc.cross.iter_mut()).zip(fb.iter()).zip(f1.iter().zip(f2.iter()))
        {
            *au += x * y2.conj() * k;
            *cr += x * y1.conj() * k;
        }
    }
    for ((st, pw), x) in acc.still.iter_mut().zip(acc.power.iter_mut()).zip(fa.iter()) {
        *st += x;
        *pw += x.norm_sqr();
    }
    sc.spec = [fa, f1, f2, fb];
    acc.pairs += 1;
}

/// The high-pass `G(k) = 1 − exp(−2π²σ²|k|²)` of width `sigma` px on the plan's spectrum
/// layout (`[column frequency][row frequency]`), computed once per stack.
fn highpass_gains(plan: &CorrelationPlan, sigma: f64) -> Vec<f32> {
    let c = -2.0 * (std::f64::consts::PI * sigma).powi(2);
    let kr = |r: usize| if r <= plan.ph / 2 { r as f64 } else { r as f64 - plan.ph as f64 } / plan.ph as f64;
    (0..plan.pw / 2 + 1)
        .flat_map(|f| {
            let kc = f as f64 / plan.pw as f64;
            (0..plan.ph).map(move |r| (1.0 - (c * (kr(r).powi(2) + kc * kc)).exp()) as f32)
        })
        .collect()
}

/// A unit spike at zero shift after the high-pass `gains` (none: no filter): what
/// [`finish`] subtracts, times the spike's height, from the filtered A. A spike's spectrum
/// is constant, so this is the filter's own impulse response on the shifts.
fn spike_image(plan: &CorrelationPlan, gains: Option<&[f32]>, sc: &mut Scratch) -> Array2<f64> {
    let spec: Vec<Complex32> = match gains {
        Some(g) => g.iter().map(|&g| Complex32::new(g, 0.0)).collect(),
        None => vec![Complex32::new(1.0, 0.0); plan.spectrum_len()],
    };
    plan.shifts_with_scratch(&spec, sc)
}

/// The height of the pixel-noise spike on an unfiltered auto-correlation `raw` (indexed
/// `[S + m_row, S + m_col]`): `A(0)` less its extrapolation from the shifts ±1 and ±2
/// along each axis, at least 0.
///
/// Why: noise independent from pixel to pixel (detector, photon counting, rendering
/// round-off) correlates with itself only at zero shift, so it adds its variance to
/// `A(0)` and to no other shift, and to no shift of C (the noise of two frames is
/// independent). The texture's own A is smooth at the grain scale, so its `A(0)` follows
/// from the neighbouring shifts. Per axis, with `a₁`, `a₂` the means at ±1 and ±2, the
/// Gaussian through them gives `ln A(0) = (4 ln a₁ − ln a₂)/3`, exact for a Gaussian-
/// correlated texture. It needs `0 < a₂ < a₁`; otherwise (no smooth peak: noise or texture
/// finer than a pixel, or S < 2) nothing is removed. Noise correlated over neighbouring
/// pixels raises `a₁` too, and the spike is then under-estimated rather than over. Texture
/// that is sharp at the pixel scale also stands above that Gaussian and is removed with
/// the noise: the unblurred edges of the demo's small rendered spheres read 1.7–3.3 % of
/// `A(0)` with no noise at all.
pub fn pixel_noise_spike(raw: ArrayView2<f64>) -> f64 {
    let (h, w) = raw.dim();
    if h < 5 || w < 5 {
        return 0.0;
    }
    let (sr, sc) = (h / 2, w / 2);
    let a0 = raw[[sr, sc]];
    let peak = |a1: f64, a2: f64| (0.0 < a2 && a2 < a1 && a1 < a0).then(|| a1.powf(4.0 / 3.0) / a2.powf(1.0 / 3.0));
    let rows = peak(0.5 * (raw[[sr - 1, sc]] + raw[[sr + 1, sc]]), 0.5 * (raw[[sr - 2, sc]] + raw[[sr + 2, sc]]));
    let cols = peak(0.5 * (raw[[sr, sc - 1]] + raw[[sr, sc + 1]]), 0.5 * (raw[[sr, sc - 2]] + raw[[sr, sc + 2]]));
    match (rows, cols) {
        (Some(r), Some(c)) => (a0 - 0.5 * (r + c)).max(0.0),
        _ => 0.0,
    }
}

/// The spectra of `acc` since its last reset back at the shifts: filtered by `gains` (the
/// high-pass of [`highpass_gains`]; none: no filter), and unfiltered too when `raw` (the
/// pixel-noise spike is measured there, before the high-pass spreads it over the shifts).
fn sums(plan: &CorrelationPlan, acc: &Accumulator, sc: &mut Scratch, gains: Option<&[f32]>, raw: bool) -> Sums {
    let raw_auto = raw.then(|| plan.shifts_with_scratch(&acc.auto, sc));
    let filtered = |x: &[Complex32], sc: &mut Scratch| match gains {
        Some(g) => {
            let y: Vec<Complex32> = x.iter().zip(g).map(|(v, &g)| v * g).collect();
            plan.shifts_with_scratch(&y, sc)
        }
        None => plan.shifts_with_scratch(x, sc),
    };
    Sums { raw_auto, auto: filtered(&acc.auto, sc), cross: filtered(&acc.cross, sc), pairs: acc.pairs - acc.before }
}

/// Normalised A and C of `sums` (`A[S, S] = 1`, C scaled alike), with the pixel-noise spike
/// removed when `spike` (the filtered unit spike of [`spike_image`]) is given; also C's peak
/// over A(0) as measured (the quality) and the share of A(0) removed as the spike.
fn normalise(plan: &CorrelationPlan, sums: Sums, spike: Option<&Array2<f64>>) -> (Array2<f64>, Array2<f64>, f64, f64) {
    let c0 = (plan.s, plan.s);
    let noise = sums.raw_auto.as_ref().map(|raw| (pixel_noise_spike(raw.view()), raw[c0]));
    let (mut auto, mut cross) = (sums.auto, sums.cross);
    // The quality is C's peak relative to A(0) as measured, noise included.
    let a0 = auto[c0].max(1e-300);
    let quality = cross.iter().cloned().fold(f64::NEG_INFINITY, f64::max) / a0;
    let mut pixel_noise = 0.0;
    if let (Some(h), Some((height, raw0))) = (spike, noise)
        && height > 0.0
        && auto[c0] - height * h[c0] > 0.0
    {
        auto.scaled_add(-height, h);
        pixel_noise = height / raw0;
    }
    // Keep A(0) = 1 after averaging and filtering (C scaled alike).
    let k = 1.0 / auto[c0].max(1e-300);
    auto *= k;
    cross *= k;
    (auto, cross, quality, pixel_noise)
}

/// The averaged, filtered and normalised correlations of one window. `gains` is the
/// high-pass of [`highpass_gains`] (none: no filter); `spike` the filtered unit spike of
/// [`spike_image`] when the pixel-noise spike is to be removed; `first` the sums of the
/// first half of the pairs when `acc` was reset after them ([`Accumulator::split`]).
fn finish(
    plan: &CorrelationPlan,
    acc: &Accumulator,
    sc: &mut Scratch,
    gains: Option<&[f32]>,
    spike: Option<&Array2<f64>>,
    first: Option<Sums>,
) -> WindowCorrelation {
    let n = 2 * plan.s + 1;
    if acc.pairs == 0 {
        return WindowCorrelation {
            auto: Array2::zeros((n, n)),
            cross: Array2::zeros((n, n)),
            pairs: 0,
            flat_pairs: acc.flat,
            quality: 0.0,
            pixel_noise: 0.0,
            static_fraction: None,
            halves: None,
        };
    }
    let (mut still, mut total) = (0.0f64, 0.0f64);
    for (i, (st, &pw)) in acc.still.iter().zip(&acc.power).enumerate() {
        let g2 = gains.map_or(1.0, |g| (g[i] as f64).powi(2));
        still += g2 * st.norm_sqr() as f64;
        total += g2 * pw as f64;
    }
    let p = acc.pairs as f64;
    let (still, total) = (still / (p * p), total / p);
    let second = sums(plan, acc, sc, gains, spike.is_some());
    let (all, halves) = match first {
        Some(first) => {
            let all = first.plus(&second);
            let halves = (first.pairs > 0 && second.pairs > 0).then(|| {
                Box::new([first, second].map(|h| {
                    let pairs = h.pairs;
                    let (auto, cross, _, _) = normalise(plan, h, spike);
                    HalfCorrelation { auto, cross, pairs }
                }))
            });
            (all, halves)
        }
        None => (second, None),
    };
    let (auto, cross, quality, pixel_noise) = normalise(plan, all, spike);
    let static_fraction = (acc.pairs > 1 && total > 0.0).then(|| still / total);
    WindowCorrelation {
        auto,
        cross,
        pairs: acc.pairs,
        flat_pairs: acc.flat,
        quality,
        pixel_noise,
        static_fraction,
        halves,
    }
}

fn plan_for(windows: &[Window], s: usize) -> CorrelationPlan {
    let (h, w) =
        windows.iter().fold((1, 1), |(h, w), win| (h.max(win.rows.1 - win.rows.0), w.max(win.cols.1 - win.cols.0)));
    CorrelationPlan::new(h, w, s)
}

/// Correlations of the windows of one pair of frames (no averaging, no high-pass, no
/// pixel-noise spike removal): the building block; `symmetric` as in
/// [`CorrelationSettings::symmetric`]. `l1`, `l2` are whole frames, so each window sees its
/// search region.
pub fn correlate_pair(
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    windows: &[Window],
    max_shift: usize,
    symmetric: bool,
) -> Vec<WindowCorrelation> {
    let plan = plan_for(windows, max_shift);
    windows
        .par_iter()
        .map_init(
            || plan.scratch(),
            |sc, win| {
                let mut acc = Accumulator::new(plan.spectrum_len(), false);
                accumulate(&plan, l1, l2, win, symmetric, &mut acc, sc);
                finish(&plan, &acc, sc, None, None, None)
            },
        )
        .collect()
}

/// The frame indices t of `pairs` pairs (t, t + lag) spread evenly over `n` frames.
///
/// # Errors
/// [`Error::Invalid`] when the stack is too short for distinct pairs.
pub fn pair_starts(n: usize, lag: usize, pairs: usize) -> Result<Vec<usize>> {
    if n < lag + pairs {
        return Err(Error::invalid(
            "pairs",
            format!(
                "the stack has {n} frames but {pairs} distinct pairs at lag {lag} need at least {}: lower --pairs or --lag",
                lag + pairs
            ),
        ));
    }
    let last = n - lag - 1;
    Ok((0..pairs).map(|i| if pairs == 1 { 0 } else { (i * last + (pairs - 1) / 2) / (pairs - 1) }).collect())
}

/// The frames whose windows a correlation over the pairs `starts` (t, t + lag) reads: each
/// t, and with [`CorrelationSettings::symmetric`] also each t + lag, a frame listed as often
/// as it is read. What [`crate::scene::grain_pdfs`] weights the grains by.
pub fn window_frames(starts: &[usize], lag: usize, symmetric: bool) -> Vec<usize> {
    let second = starts.iter().filter(|_| symmetric).map(|t| t + lag);
    starts.iter().copied().chain(second).collect()
}

/// Averaged correlations of every window over `settings.pairs` pairs of a normalised stack,
/// streaming two frames at a time. Excluded windows get zero correlations and quality 0.
/// `progress(done, total)` after each pair.
///
/// # Errors
/// Frame errors from the stack; [`Error::Invalid`] for bad settings or a too-short stack.
pub fn correlate_stack(
    norm: &mut Normalised,
    windows: &[Window],
    settings: &CorrelationSettings,
    lag: usize,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<WindowCorrelation>> {
    settings.validate()?;
    let starts = pair_starts(norm.len(), lag, settings.pairs)?;
    let plan = plan_for(windows, settings.shift());
    let mut accs: Vec<Accumulator> =
        windows.iter().map(|_| Accumulator::new(plan.spectrum_len(), starts.len() > 1)).collect();
    let gains = settings.highpass.map(|sigma| highpass_gains(&plan, sigma));
    let spike = settings.pixel_noise.then(|| spike_image(&plan, gains.as_deref(), &mut plan.scratch()));
    // The first half of the pairs: the first ⌊P/2⌋ starts, the early end of the stack.
    let split = (settings.sampling_error && starts.len() >= 2).then_some(starts.len() / 2);
    let mut first: Vec<Option<Sums>> = windows.iter().map(|_| None).collect();
    let active = |w: &Window| w.excluded.is_none();
    for (i, &t) in starts.iter().enumerate() {
        if split == Some(i) {
            first
                .par_iter_mut()
                .zip(accs.par_iter_mut())
                .zip(windows.par_iter())
                .filter(|(_, w)| active(w))
                .for_each_init(
                    || plan.scratch(),
                    |sc, ((h, acc), _)| *h = Some(acc.split(&plan, sc, gains.as_deref(), spike.is_some())),
                );
        }
        let l1 = norm.frame(t)?;
        let l2 = norm.frame(t + lag)?;
        accs.par_iter_mut().zip(windows.par_iter()).filter(|(_, w)| active(w)).for_each_init(
            || plan.scratch(),
            |sc, (acc, win)| accumulate(&plan, l1.view(), l2.view(), win, settings.symmetric, acc, sc),
        );
        progress(i + 1, starts.len());
    }
    Ok(accs
        .par_iter()
        .zip(first.into_par_iter())
        .map_init(|| plan.scratch(), |sc, (acc, h)| finish(&plan, acc, sc, gains.as_deref(), spike.as_ref(), h))
        .collect())
}

#[cfg(test)]
/// Direct O(N·S²) correlation of one window against its search region (the test oracle
/// of the FFT path), same definitions as [`CorrelationPlan`].
pub(crate) fn correlate_direct(
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    win: &Window,
    s: usize,
) -> (Array2<f64>, Array2<f64>) {
    let w = s![win.rows.0..win.rows.1, win.cols.0..win.cols.1];
    let ((m1, sa), (m2, _)) = (mean_ss(l1.slice(w)), mean_ss(l2.slice(w)));
    let (nr, nc) = (l1.nrows() as isize, l1.ncols() as isize);
    let k = 2 * s + 1;
    let mut aa = Array2::zeros((k, k));
    let mut cc = Array2::zeros((k, k));
    for (i, dr) in (-(s as isize)..=s as isize).enumerate() {
        for (j, dc) in (-(s as isize)..=s as isize).enumerate() {
            let (mut x, mut y) = (0.0, 0.0);
            for r in win.rows.0 as isize..win.rows.1 as isize {
                for c in win.cols.0 as isize..win.cols.1 as isize {
                    let (r2, c2) = (r + dr, c + dc);
                    if r2 < 0 || c2 < 0 || r2 >= nr || c2 >= nc {
                        continue;
                    }
                    let p = l1[[r as usize, c as usize]] as f64 - m1;
                    x += p * (l1[[r2 as usize, c2 as usize]] as f64 - m1);
                    y += p * (l2[[r2 as usize, c2 as usize]] as f64 - m2);
                }
            }
            aa[[i, j]] = x / sa;
            cc[[i, j]] = y / sa;
        }
    }
    (aa, cc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};

    #[test]
    fn pixel_noise_removal_and_symmetric_pairs_are_settings_on_by_default() {
        let on: CorrelationSettings = toml::from_str("window = 64").unwrap();
        let off: CorrelationSettings = toml::from_str("window = 64\npixel_noise = false\nsymmetric = false").unwrap();
        assert!(on.pixel_noise && !off.pixel_noise);
        assert!(on.symmetric && !off.symmetric);
        assert!(toml::from_str::<CorrelationSettings>("pixel_noize = false").is_err());
    }

    #[test]
    fn pixel_noise_spike_is_found_on_a_smooth_peak_and_nowhere_else() {
        // A Gaussian-correlated texture (widths differ per axis) plus a spike at zero shift:
        // the extrapolation is exact there, so the spike comes back to rounding.
        let gauss = |sr: f64, sc: f64| {
            Array2::from_shape_fn((21, 21), |(i, j)| {
                let (r, c) = (i as f64 - 10.0, j as f64 - 10.0);
                (-(r * r) / (2.0 * sr * sr) - (c * c) / (2.0 * sc * sc)).exp()
            })
        };
        for (sr, sc) in [(3.0, 3.0), (2.0, 5.0), (8.0, 1.5)] {
            let clean = gauss(sr, sc);
            assert!(pixel_noise_spike(clean.view()) < 1e-12, "{sr} {sc}");
            for eps in [1e-3, 0.1, 2.0] {
                let mut a = clean.clone();
                a[[10, 10]] += eps;
                let got = pixel_noise_spike(a.view());
                assert!((got - eps).abs() < 1e-9, "widths {sr}, {sc}: spike {eps} read as {got}");
            }
        }
        // No smooth peak: a lone spike (texture finer than a pixel, or pure noise), a flat
        // neighbourhood, a peak off zero shift, or too few shifts: nothing is removed.
        let mut lone = Array2::zeros((21, 21));
        lone[[10, 10]] = 1.0;
        let flat = Array2::from_elem((21, 21), 0.5);
        let off = gauss(3.0, 3.0).slice(s![1.., ..20]).to_owned();
        for (name, a) in [
            ("lone", lone),
            ("flat", flat),
            ("off", off),
            ("small", gauss(1.0, 1.0).slice(s![8..12, 8..12]).to_owned()),
        ] {
            assert_eq!(pixel_noise_spike(a.view()), 0.0, "{name}");
        }
    }

    fn noise(h: usize, w: usize, seed: u64) -> Array2<f32> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        Array2::from_shape_fn((h, w), |_| rng.random_range(-1.0..1.0))
    }

    fn win(rows: (usize, usize), cols: (usize, usize)) -> Window {
        Window { index: [0, 0], center: (0.0, 0.0), rows, cols, excluded: None }
    }

    #[test]
    fn fft_matches_direct_correlation_inside_and_at_the_border() {
        let a = noise(40, 36, 1);
        let b = noise(40, 36, 2);
        let flip = |x: &Array2<f64>| x.slice(s![..;-1, ..;-1]).to_owned();
        for w in [win((8, 31), (6, 25)), win((0, 17), (20, 36))] {
            // One way: the oracle itself. Symmetric: the mean of the one-way pair and the
            // reversed pair (window on b, region of a) flipped in the shift.
            let (da, dc) = correlate_direct(a.view(), b.view(), &w, 5);
            let (ra, rc) = correlate_direct(b.view(), a.view(), &w, 5);
            let sym = ((&da + &flip(&ra)) / 2.0, (&dc + &flip(&rc)) / 2.0);
            for (symmetric, (ea, ec)) in [(false, (da.clone(), dc.clone())), (true, sym)] {
                let r = &correlate_pair(a.view(), b.view(), std::slice::from_ref(&w), 5, symmetric)[0];
                for (x, y) in r.auto.iter().zip(ea.iter()).chain(r.cross.iter().zip(ec.iter())) {
                    assert!((x - y).abs() < 1e-5, "symmetric {symmetric}: {x} vs {y}");
                }
                assert!((r.auto[[5, 5]] - 1.0).abs() < 1e-6);
            }
            // The reversed pair is new information: it differs from the one-way pair.
            assert!((&dc - &flip(&rc)).iter().any(|v| v.abs() > 0.05));
        }
    }

    #[test]
    fn translation_gives_c_equal_to_shifted_a_exactly() {
        // L2(p) = L1(p - d), d = (2 rows, -3 columns): C(m) = A(m - d) for every kept shift.
        let big = noise(90, 90, 3);
        let l1 = big.slice(s![10..80, 10..80]).to_owned();
        let l2 = big.slice(s![8..78, 13..83]).to_owned();
        let w = win((20, 50), (20, 50));
        for symmetric in [false, true] {
            let r = &correlate_pair(l1.view(), l2.view(), std::slice::from_ref(&w), 8, symmetric)[0];
            for i in 0..17usize {
                for j in 0..17usize {
                    let (ii, jj) = (i as isize - 2, j as isize + 3);
                    if (0..17).contains(&ii) && (0..17).contains(&jj) {
                        assert!((r.cross[[i, j]] - r.auto[[ii as usize, jj as usize]]).abs() < 1e-5);
                    }
                }
            }
            assert!((r.cross[[8 + 2, 8 - 3]] - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn window_sums_match_a_plain_sum_on_contiguous_and_strided_views() {
        // Rows of 35: four chunks of 8 lanes and a remainder; an offset mean to stress the
        // second pass. The transposed view has no contiguous rows (the fallback path).
        let x = noise(29, 37, 5).mapv(|v| v + 3.0);
        for v in [x.slice(s![2..27, 1..36]), x.t().slice(s![1..36, 2..27])] {
            let n = v.len() as f64;
            let mean = v.iter().map(|&a| a as f64).sum::<f64>() / n;
            let ss: f64 = v.iter().map(|&a| (a as f64 - mean).powi(2)).sum();
            let (m, q) = mean_ss(v);
            assert!((m - mean).abs() < 1e-12 && (q - ss).abs() < 1e-9 * ss, "{m} {mean} {q} {ss}");
        }
        let flat = Array2::<f32>::from_elem((9, 11), 0.25);
        assert_eq!(mean_ss(flat.view()), (0.25, 0.0));
    }

    #[test]
    fn flat_window_is_excluded_not_nan() {
        let a = Array2::<f32>::from_elem((16, 16), 0.5);
        let r = &correlate_pair(a.view(), a.view(), &[win((0, 16), (0, 16))], 3, true)[0];
        assert_eq!(r.pairs, 0);
        assert_eq!(r.flat_pairs, 1);
        assert!(r.auto.iter().chain(r.cross.iter()).all(|v| v.is_finite()));
    }

    #[test]
    fn halves_are_the_correlations_of_the_two_ends_of_the_stack() {
        // 7 pairs at lag 2 on 9 frames start at 0…6: the halves are pairs 0–2 and 3–6. With
        // `log` normalisation a frame does not depend on the others, so each half must equal
        // the same stack cut to its own frames (bit for bit: the same sums in the same
        // order), and the whole must equal the run without halves (to f32 rounding).
        use crate::stack::{MemoryStack, Normalisation};
        let frames: Vec<Array2<f32>> = (0..9).map(|k| noise(40, 48, 10 + k).mapv(|v| (v + 2.0).exp())).collect();
        let windows = regular_windows([40, 48], 24, 12);
        let set = CorrelationSettings {
            window: 24,
            pairs: 7,
            max_shift: Some(5),
            normalisation: Normalisation::Log,
            ..Default::default()
        };
        let run = |fr: &[Array2<f32>], pairs: usize, sampling_error: bool| {
            let mut st = MemoryStack::new(fr.to_vec(), "t").unwrap();
            let mut norm = Normalised::with(&mut st, Normalisation::Log, &|_, _| {}).unwrap();
            correlate_stack(&mut norm, &windows, &CorrelationSettings { pairs, sampling_error, ..set }, 2, &|_, _| {})
                .unwrap()
        };
        let (whole, plain) = (run(&frames, 7, true), run(&frames, 7, false));
        let (first, second) = (run(&frames[..5], 3, false), run(&frames[3..], 4, false));
        assert!(plain.iter().all(|w| w.halves.is_none()));
        for (i, w) in whole.iter().enumerate() {
            let h = w.halves.as_ref().unwrap();
            for (half, alone) in h.iter().zip([&first[i], &second[i]]) {
                assert_eq!((&half.auto, &half.cross, half.pairs), (&alone.auto, &alone.cross, alone.pairs));
            }
            let close = |a: &Array2<f64>, b: &Array2<f64>| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
            assert!(close(&w.auto, &plain[i].auto) && close(&w.cross, &plain[i].cross), "window {i}");
            assert_eq!((w.pairs, w.static_fraction), (plain[i].pairs, plain[i].static_fraction));
        }
        // One pair has no halves.
        assert!(run(&frames[..3], 1, true).iter().all(|w| w.halves.is_none()));
    }

    #[test]
    fn pair_starts_are_spread_and_checked() {
        assert_eq!(pair_starts(100, 1, 3).unwrap(), vec![0, 49, 98]);
        assert_eq!(window_frames(&[0, 1, 5], 1, false), vec![0, 1, 5]);
        assert_eq!(window_frames(&[0, 1, 5], 1, true), vec![0, 1, 5, 1, 2, 6]);
        assert!(pair_starts(10, 5, 6).is_err());
    }
}
