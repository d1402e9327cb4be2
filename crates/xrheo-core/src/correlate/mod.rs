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

mod accumulate;
mod pairs;
mod pixel_noise;
mod plan;
mod windows;

pub use pairs::{pair_starts, window_frames};
pub use pixel_noise::{incoherent_bound, pixel_noise_spike};
pub(crate) use plan::fast_len;
pub use windows::{Window, grid_windows, regular_windows};

use crate::error::{Error, Result};
use crate::stack::Normalised;
use accumulate::{Accumulator, Sums, accumulate, finish, plan_for};
use ndarray::{Array2, ArrayView2};
use pixel_noise::{highpass_gains, spike_image};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Correlation parameters (thesis defaults: 180 px windows, 20 pairs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorrelationSettings {
    /// Square window side in pixels.
    pub window: usize,
    /// Number of frame pairs (t, t + lag) averaged, spread evenly over the stack.
    pub pairs: usize,
    /// Largest shift S computed (pixels); `None` = from the data ([`shift_from_data`]):
    /// window / 4, grown to twice the first pair's correlation peak offset plus a margin
    /// where the motion needs it, up to the window itself.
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
    /// Also correlates [`BLOCKS`] consecutive blocks of the pairs on their own
    /// ([`WindowCorrelation::blocks`]), so that the deconvolution can estimate each window's
    /// sampling error from how the blocks' correlations move its mean. Why: with 20 pairs
    /// the sampled cross terms between grains move a PDF's mean by ~0.1 px (the layered
    /// shear: 0.109 px worst over 20 decorrelated pairs, 0.035 over 200), and nothing else
    /// in the output shows it. Blocks of consecutive pairs, not pairs one by one: pairs
    /// close in time share their grain configuration, and comparing the estimates of
    /// blocks of 1/8, 1/4 and 1/2 of the stack shows how far that reaches
    /// (`deconvolve::mean_error`). Cost: [`BLOCKS`] more (2S+1)² inverse transforms per
    /// window, none per pair, and memory for [`BLOCKS`] pairs of correlations per window.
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
            normalisation: crate::stack::Normalisation::Auto,
            pixel_noise: true,
            symmetric: true,
            sampling_error: true,
        }
    }
}

impl CorrelationSettings {
    /// The shift range S (the smallest one, window / 4, when it comes from the data).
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
    /// ([`pixel_noise_spike`], at most [`WindowCorrelation::pixel_noise_bound`]; 0 when off
    /// or when none was found).
    #[serde(default)]
    pub pixel_noise: f64,
    /// Share of the unfiltered `A(0)` that the two frames leave incoherent at the highest
    /// frequencies ([`incoherent_bound`]): an upper bound on the pixel noise's share, about
    /// equal to it where the window moves rigidly, and the most that is removed; `None`
    /// where no spike was found.
    #[serde(default)]
    pub pixel_noise_bound: Option<f64>,
    /// Share of the window's texture that does not move over the stack, as the correlation
    /// sees it: `Σ_k g²|⟨F⟩|² / Σ_k g²⟨|F|²⟩` over the window spectra F of the pairs' first
    /// frames, g the high-pass. About 1/pairs for texture that renews; towards 1 for static
    /// structure (walls, the sample's edge, detector defects) and for grains slower than
    /// the stack is long. `None` where it is undetermined rather than a NaN: from
    /// [`correlate_pair`] (one frame says nothing) and for windows with no textured pair.
    pub static_fraction: Option<f64>,
    /// A and C of consecutive blocks of the pairs, in time order, each normalised alike
    /// (`A[S, S] = 1`), when [`CorrelationSettings::sampling_error`] asks and there are at
    /// least two pairs (at most [`BLOCKS`] blocks, as even as the pairs allow; a block
    /// whose pairs were all flat is left out). Empty otherwise.
    #[serde(default)]
    pub blocks: Vec<BlockCorrelation>,
    /// Where the texture the window correlates sits: the centroid of its pixels, each
    /// weighted by its squared deviation from the window's mean over that deviation's sum
    /// (the weight a pixel has in A and C, eqs. 4.6/4.7), averaged over the pairs' first
    /// frames; continuous pixel (row, column). `None` with no textured pair. The matching
    /// moves the window's mean from there to its cells' centre
    /// ([`crate::rheography::footprint`]).
    #[serde(default)]
    pub centroid: Option<(f64, f64)>,
}

/// Blocks of consecutive pairs a window's correlations are also kept for
/// ([`CorrelationSettings::sampling_error`]).
pub const BLOCKS: usize = 8;

/// The correlations of one block of a window's pairs ([`CorrelationSettings::sampling_error`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockCorrelation {
    /// `A`, `(2S+1)²`, `A[S, S] = 1`.
    pub auto: Array2<f64>,
    /// `C`, `(2S+1)²`.
    pub cross: Array2<f64>,
    /// Pairs averaged.
    pub pairs: usize,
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
                finish(&plan, &acc, sc, None, None, Vec::new())
            },
        )
        .collect()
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
    let all: Vec<usize> = (0..windows.len()).collect();
    correlate_windows(norm, windows, &all, settings, lag, progress)
}

/// [`correlate_stack`] for the windows `only` (indices into `windows`), in that order: the
/// same correlations as the whole list gives them, since the plan (transform sizes) is
/// still taken from every window of `windows`.
///
/// Why: the accumulators live over the whole stream, one per window, and a window's search
/// region grows as `(w + 2S)²`; correlating a few windows again at a larger shift range, or
/// one shard's windows, should hold memory for those alone. Excluded windows hold none.
///
/// # Errors
/// As [`correlate_stack`]; [`Error::Invalid`] for an index past the list.
pub fn correlate_windows(
    norm: &mut Normalised,
    windows: &[Window],
    only: &[usize],
    settings: &CorrelationSettings,
    lag: usize,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<WindowCorrelation>> {
    settings.validate()?;
    if let Some(&i) = only.iter().find(|&&i| i >= windows.len()) {
        return Err(Error::invalid("windows", format!("window {i} asked for, only {} in the list", windows.len())));
    }
    let starts = pair_starts(norm.len(), lag, settings.pairs)?;
    let plan = plan_for(windows, settings.shift());
    let windows: Vec<&Window> = only.iter().map(|&i| &windows[i]).collect();
    let active = |w: &Window| w.excluded.is_none();
    let mut accs: Vec<Accumulator> = windows
        .iter()
        .map(|w| Accumulator::new(if active(w) { plan.spectrum_len() } else { 0 }, starts.len() > 1))
        .collect();
    let gains = settings.highpass.map(|sigma| highpass_gains(&plan, sigma));
    let spike = settings.pixel_noise.then(|| spike_image(&plan, gains.as_deref(), &mut plan.scratch()));
    // Blocks of consecutive starts: block b begins at start ⌊b·P/K⌋.
    let k = if settings.sampling_error && starts.len() >= 2 { BLOCKS.min(starts.len()) } else { 1 };
    let boundary = |i: usize| i > 0 && (1..k).any(|b| b * starts.len() / k == i);
    let mut blocks: Vec<Vec<Sums>> = windows.iter().map(|_| Vec::new()).collect();
    for (i, &t) in starts.iter().enumerate() {
        if boundary(i) {
            blocks
                .par_iter_mut()
                .zip(accs.par_iter_mut())
                .zip(windows.par_iter())
                .filter(|(_, w)| active(w))
                .for_each_init(
                    || plan.scratch(),
                    |sc, ((h, acc), _)| h.push(acc.split(&plan, sc, gains.as_deref(), spike.is_some())),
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
        .zip(blocks.into_par_iter())
        .map_init(|| plan.scratch(), |sc, (acc, b)| finish(&plan, acc, sc, gains.as_deref(), spike.as_ref(), b))
        .collect())
}

/// Margin in pixels between a window's correlation peak and the support edge that
/// [`shift_from_data`] leaves (the PDF's spread around its peak).
pub const SHIFT_MARGIN: usize = 3;

/// Share of the textured windows whose motion the shift range chosen from the data must
/// hold (the rest are taken as spurious peaks of texture-poor windows).
pub const SHIFT_QUANTILE: f64 = 0.9;

/// The shift range S for `settings.max_shift = None`: the first pair `(t, t + lag)`
/// correlated at S = window / 2; over the windows whose cross-correlation peak reaches
/// `min_quality`, the [`SHIFT_QUANTILE`] of `2 (|d|∞ + SHIFT_MARGIN)` with d the peak's
/// offset, at least window / 4. Where that asks for more than window / 2, the first pair is
/// correlated again at S = window − 1 ([`shift_cap`]) and the quantile taken there, up to it.
/// Returns that S and the quantile's offset `|d|∞` (`None` where no window was textured).
///
/// Why: the support M is chosen within S/2 (the valid model keeps a fitted region
/// `|m| ≤ S − M` at least as wide as the support), so a fixed S = window/4 caps the motion
/// a PDF can hold at window/8: 4 px on 32 px windows, where a real PIV pair moves 5 px;
/// S = window/2 caps it at window/4 less the margin, and a second public PIV pair (OpenPIV's
/// `test2`, 32 px windows) moves 7–10 px: at S = 16 px 620 of its 961 windows piled their
/// probability on the support's edge. The first pair's peak says how far the motion
/// reaches before any PDF is fitted; the second correlation is paid only where it reaches
/// that far. A given `max_shift` is kept as it is.
///
/// # Errors
/// Frame errors; a stack too short for one pair.
pub fn shift_from_data(
    norm: &mut Normalised,
    windows: &[Window],
    settings: &CorrelationSettings,
    lag: usize,
) -> Result<(usize, Option<usize>)> {
    if let Some(s) = settings.max_shift {
        return Ok((s.max(1), None));
    }
    let low = settings.shift();
    let starts = pair_starts(norm.len(), lag, 1)?;
    let (l1, l2) = (norm.frame(starts[0])?, norm.frame(starts[0] + lag)?);
    let mut high = (settings.window / 2).max(low);
    loop {
        let Some(d) = peak_reach(l1.view(), l2.view(), windows, settings, high) else { return Ok((low, None)) };
        let wanted = 2 * (d + SHIFT_MARGIN);
        let cap = shift_cap(settings.window).max(high);
        if wanted <= high || high == cap {
            return Ok((wanted.clamp(low, high), Some(d)));
        }
        high = cap;
    }
}

/// The largest shift range [`shift_from_data`] grows to: S = window − 1 (the largest
/// [`CorrelationSettings::validate`] takes), a search region three windows wide, which holds
/// motion up to about half a window (PIV's one-quarter rule keeps it below a quarter).
pub fn shift_cap(window: usize) -> usize {
    window.saturating_sub(1).max(1)
}

/// The [`SHIFT_QUANTILE`] over the textured windows of the offset `|d|∞` of the
/// correlation peak of the pair `l1`, `l2` computed at the shift range `s`; `None` where
/// no window is textured.
fn peak_reach(
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    windows: &[Window],
    settings: &CorrelationSettings,
    s: usize,
) -> Option<usize> {
    let corrs = correlate_pair(l1, l2, windows, s, settings.symmetric);
    let mut reach: Vec<usize> = windows
        .iter()
        .zip(&corrs)
        .filter(|(w, c)| w.excluded.is_none() && c.pairs > 0 && c.quality >= settings.min_quality)
        .map(|(_, c)| {
            let peak = c
                .cross
                .indexed_iter()
                .fold(((s, s), f64::NEG_INFINITY), |b, (ij, &v)| if v > b.1 { (ij, v) } else { b })
                .0;
            peak.0.abs_diff(s).max(peak.1.abs_diff(s))
        })
        .collect();
    if reach.is_empty() {
        return None;
    }
    reach.sort_unstable();
    Some(reach[((SHIFT_QUANTILE * reach.len() as f64).ceil() as usize).clamp(1, reach.len()) - 1])
}

#[cfg(test)]
mod tests;
