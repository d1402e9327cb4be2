//! The streamed temporal means, the choice between them and flat-field `log`, and the
//! normalised frames `L = ln(I / mean_t I)` (thesis eq. 3.7).

use super::{FrameSource, check_positive, check_shape};
use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2, Zip};
use rayon::prelude::*;

/// Per-pixel temporal mean of frames `range` (running f64 sum; one frame in memory),
/// checking shape, finiteness and positivity of every frame. `progress(done, total)` is
/// called after each frame.
///
/// # Errors
/// [`Error::Frame`] for a bad frame, [`Error::Invalid`] for an empty range.
pub fn temporal_mean(
    src: &mut dyn FrameSource,
    range: std::ops::Range<usize>,
    progress: &dyn Fn(usize, usize),
) -> Result<Array2<f64>> {
    running_mean(src, range, progress, |v| v as f64)
}

/// Per-pixel temporal mean of `ln I` (streamed like [`temporal_mean`]).
///
/// # Errors
/// As [`temporal_mean`].
pub fn temporal_mean_log(
    src: &mut dyn FrameSource,
    range: std::ops::Range<usize>,
    progress: &dyn Fn(usize, usize),
) -> Result<Array2<f64>> {
    running_mean(src, range, progress, |v| (v as f64).ln())
}

fn running_mean(
    src: &mut dyn FrameSource,
    range: std::ops::Range<usize>,
    progress: &dyn Fn(usize, usize),
    g: fn(f32) -> f64,
) -> Result<Array2<f64>> {
    let range = range.start..range.end.min(src.len());
    if range.is_empty() {
        return Err(Error::invalid("frames", format!("{}: no frames in the range", src.name())));
    }
    let shape = src.shape();
    let name = src.name();
    let mut sum = Array2::<f64>::zeros((shape[0], shape[1]));
    let total = range.len();
    for (i, k) in range.enumerate() {
        let f = src.frame(k)?;
        check_shape(&name, k, &f.view(), shape)?;
        check_positive(&name, k, &f.view())?;
        Zip::from(&mut sum).and(&f).for_each(|s, &v| *s += g(v));
        progress(i + 1, total);
    }
    sum /= total as f64;
    Ok(sum)
}

/// The temporal mean of every frame ([`temporal_mean`]) and what it keeps of a frame's
/// high-passed power ([`Kept`]), in one pass: the power of up to [`AUTO_SAMPLE`] frames
/// spread evenly over the stack against the power of `ln ⟨I⟩_t` and the cross-power of the
/// means of the stack's two halves.
fn temporal_mean_keeps(src: &mut dyn FrameSource, progress: &dyn Fn(usize, usize)) -> Result<(Array2<f64>, Kept)> {
    let n = src.len();
    if n == 0 {
        return Err(Error::invalid("frames", format!("{}: no frames in the range", src.name())));
    }
    let shape = src.shape();
    let name = src.name();
    let samples = n.min(AUTO_SAMPLE);
    let sampled = |k: usize| (0..samples).any(|i| if samples == 1 { k == 0 } else { k == i * (n - 1) / (samples - 1) });
    let mut halves = [Array2::<f64>::zeros((shape[0], shape[1])), Array2::<f64>::zeros((shape[0], shape[1]))];
    let (mut power, mut counted) = (0.0, 0usize);
    for k in 0..n {
        let f = src.frame(k)?;
        check_shape(&name, k, &f.view(), shape)?;
        check_positive(&name, k, &f.view())?;
        Zip::from(&mut halves[usize::from(2 * k >= n)]).and(&f).for_each(|s, &v| *s += v as f64);
        if sampled(k) {
            power += highpass_power(f.view(), |v| (v as f64).ln());
            counted += 1;
        }
        progress(k + 1, n);
    }
    let sum = &halves[0] + &halves[1];
    let ln_of = |s: &Array2<f64>, frames: usize| s.mapv(|v| (v / frames as f64).ln() as f32);
    let mean_power = highpass_power(ln_of(&sum, n).view(), |v| v as f64);
    let still = if n >= 2 {
        // Frames k with 2k < n, ⌈n/2⌉ of them, are the first half.
        let first = n.div_ceil(2);
        let (a, b) = (highpass(ln_of(&halves[0], first).view()), highpass(ln_of(&halves[1], n - first).view()));
        a.iter().zip(b.iter()).map(|(x, y)| x * y).sum::<f64>().max(0.0)
    } else {
        0.0
    };
    let frame = power / counted.max(1) as f64;
    Ok((sum / n as f64, Kept::of(frame, mean_power, still, n)))
}

/// What the temporal mean keeps of a stack's high-passed power (h: the pixel minus its 3×3
/// mean): the share [`Normalisation::Auto`] chooses by, and how it splits.
///
/// Why the split is measured: the mean holds the still structure (walls, detector
/// defects), which it is meant to remove, and about `1/N` of the texture of each of N
/// decorrelated frames, which it removes from each frame too, so that the pair's own
/// texture appears in `L` with a negative copy at every shift the stack holds: on the
/// 44-frame streamed shear (the mean keeps 3.05 % of the moving texture, 0.04–0.06 % of a
/// frame stays still) the RMS error of the window means is 0.134 px divided by the mean
/// against 0.081 px under `log` (seeds 1–5). Why it does not decide alone: `log` leaves
/// what stays still to correlate at zero shift, and the demo's rotation seen across its
/// axis (31 frames; 4.3 % of the moving texture kept, 0.23 % of a frame still; its border
/// windows, which hold the cylinder's edge, read static fractions up to 0.46 under `log`)
/// read 0.125 px under `log` for the whole view against 0.091 px under the mean, while the
/// 44-frame streamed rotation, for which `log` is right, has more still for what the mean
/// takes: the windows' static fractions under `log` tell them apart ([`AUTO_LOG_STILL`]).
/// The still part is what the means of the stack's two halves share,
/// `P_s = Σ h(ln⟨I⟩₁) h(ln⟨I⟩₂)` (moving texture of different frames does not correlate
/// at zero shift); the share of the moving power kept is `(P_m − P_s) / (P_f − P_s)`, with
/// `P_m` the power of `ln⟨I⟩_t` and `P_f` a frame's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kept {
    /// `P_m / P_f`: the share of a frame's high-passed power the mean keeps.
    pub total: f64,
    /// `P_s / P_f`: the share of a frame's high-passed power that is still over the stack.
    pub still: f64,
    /// `(P_m − P_s) / (P_f − P_s)`: the share of the moving texture's power the mean
    /// keeps (1 for a one-frame stack, 0 where nothing moves).
    pub moving: f64,
}

impl Kept {
    /// Whether [`Normalisation::Auto`] divides by the mean (its rule).
    pub fn mean_serves(&self) -> bool {
        self.total <= AUTO_MEAN_KEEPS
    }
    fn of(frame: f64, mean: f64, still: f64, n: usize) -> Kept {
        if frame <= 0.0 {
            return Kept { total: 0.0, still: 0.0, moving: 0.0 };
        }
        let still = still.min(frame);
        let moving = if n < 2 {
            1.0
        } else if frame - still > 1e-9 * frame {
            ((mean - still) / (frame - still)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        Kept { total: mean / frame, still: still / frame, moving }
    }
}

/// Which temporal mean a frame is divided by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Normalisation {
    /// Chosen per stack from the data ([`Normalised::with`]): [`Normalisation::MeanIntensity`]
    /// where the temporal mean keeps at most [`AUTO_MEAN_KEEPS`] of a frame's high-passed
    /// power ([`Kept::total`]), [`Normalisation::Log`] otherwise.
    ///
    /// Why: dividing by the temporal mean removes static structure (walls, the sample's
    /// edge, detector defects, a flat field left in), but it also removes whatever of the
    /// *moving* texture the mean still holds: about 1/N of it over N decorrelated frames,
    /// all of what stays put over the stack. On a two-frame pair the mean is half of each
    /// frame, `L₁ = (ln I₁ − ln I₂)/2 = −L₂`, and every window's PDF collapses towards zero
    /// displacement (a public PIV pair moving 5 px read ≈ 0 px with the mean). Where the
    /// mean keeps that much, flat-field `log` loses nothing, and a static structure left in
    /// is reported per window by the static-texture warning instead of being silently
    /// subtracted. Below it the mean can still bias a short stream ([`Kept`]), and `log`
    /// is tried there ([`NormalisationChoice::tries_log`]): the velocimetry keeps it for
    /// every window whose texture does not stay still under it
    /// (`pipeline::velocimetry::deconvolve_view`).
    #[default]
    Auto,
    /// `L = ln(I / mean_t I)`: the thesis' eq. 3.7.
    MeanIntensity,
    /// `L = ln I − mean_t(ln I)`, i.e. division by the geometric mean. Beer–Lambert makes
    /// ln I linear in depth, so this removes every static part of the depth field exactly;
    /// the arithmetic mean leaves a static residue `ln⟨I⟩ − ⟨ln I⟩` that correlates at
    /// zero shift and shows up as a spurious peak at zero displacement.
    MeanLog,
    /// `L = ln I` (times a constant that the per-window mean removes): no temporal mean.
    /// For flat-fielded stacks (divided by an empty-container image I_e, as the thesis
    /// records it) and synthetic ones with uniform I0; unlike the temporal means it keeps
    /// slow or static grains' texture out of a spurious zero-displacement peak.
    Log,
}

/// Highest share of a frame's high-passed power ([`Kept::total`]) that the temporal mean
/// may keep for [`Normalisation::Auto`] to divide by it (the level at which a window's
/// texture is reported as not moving, `pipeline::velocimetry::STATIC_WARNING`).
pub const AUTO_MEAN_KEEPS: f64 = 0.25;

/// Share of the moving texture's power ([`Kept::moving`]) that the temporal mean may keep
/// before [`Normalisation::Auto`] tries `log` on the windows ([`NormalisationChoice::tries_log`]).
///
/// Why: the mean holds about 1/N of the moving texture of N frames, and subtracting it
/// puts a negative copy of every pair's texture at every shift the stack holds; on the
/// 44-frame streamed shear (the mean keeps 3.05 % of it) the window means' RMS error was
/// 0.134 px under the mean against 0.081 px under `log` (seeds 1–5), at 80 frames (1.67 %)
/// 0.063 against 0.057 px, at 150 (0.83 %) 0.045 against 0.043 px. Restoring what the
/// mean took from A and C does not mend it: adding back `m ⋆ m` (here the whole mean is
/// residue) brought A and C within 0.009 of `log`'s, and the RMS error to 0.115 px only.
/// What `log` risks is texture that stays still (walls, the sample's edge, a flat field
/// left in), which the windows' static fractions show once correlated under it: so `log`
/// is tried there and kept for every window whose static fraction stays within the
/// static-texture warning's level; the others are correlated again under the mean.
pub const AUTO_TRY_LOG: f64 = 0.01;

/// Largest share of what the temporal mean takes ([`Kept::total`]) that may be still
/// ([`Kept::still`]) for [`Normalisation::Auto`] to try `log` ([`AUTO_TRY_LOG`]).
///
/// Why two tests, this before the windows' static fractions under `log`: each alone lets
/// through a stack that `log` biases. The streamed shear and rotation (44 frames, for
/// which `log` is right) hold 0.013–0.019 and 0.033–0.049 of what the mean takes still,
/// and their windows' static fractions under `log` reach 0.11–0.21 (seeds 1–10); the
/// demo's rotation seen across its axis (31 frames) holds 0.054 still, but its windows at
/// the sample's edge read 0.46 under `log` (its means 0.091 → 0.125 px RMS there); a real
/// radiograph moved rigidly under its static flat field (21 frames) holds 0.15–0.30
/// still, while its windows read 0.25–0.32, one step 0.2495, under `log` (worst error
/// 0.018–0.023 px under the mean, 0.137 px under `log` at that step).
pub const AUTO_LOG_STILL: f64 = 0.1;

/// Frames, spread evenly over the stack, whose high-passed power [`Normalisation::Auto`]
/// averages (the temporal mean itself uses every frame).
const AUTO_SAMPLE: usize = 32;

/// The normalisation a stack was given, and for [`Normalisation::Auto`] why.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NormalisationChoice {
    /// What was asked for.
    pub asked: Normalisation,
    /// What was used (never `Auto`).
    pub used: Normalisation,
    /// Under `Auto`: `Σ h(ln ⟨I⟩_t)² / ⟨Σ h(ln I)²⟩_t`, the share of a frame's high-passed
    /// power (h: the pixel minus its 3×3 mean) that the temporal mean keeps ([`Kept::total`]).
    pub mean_keeps: Option<f64>,
    /// Under `Auto`: the share of a frame's high-passed power still over the stack
    /// ([`Kept::still`]); `None` in files written before it was recorded.
    #[serde(default)]
    pub still: Option<f64>,
    /// Under `Auto`: the share of the moving texture's power the mean keeps
    /// ([`Kept::moving`]); reported, not chosen by. `None` as for `still`.
    #[serde(default)]
    pub moving_kept: Option<f64>,
    /// Under `Auto`: whether `log` was tried ([`NormalisationChoice::tries_log`]), and so
    /// is what `used` says for every window but those whose texture stayed still under it
    /// (`pipeline::velocimetry::ViewDeconvolution::mean_windows`), correlated under the
    /// mean. `false` in files written before it was recorded.
    #[serde(default)]
    pub tried_log: bool,
    /// Frames in the stack.
    pub frames: usize,
}

impl NormalisationChoice {
    /// Whether [`Normalisation::Auto`] tries `log` on this stack before it keeps the mean:
    /// the mean was chosen, keeps more than [`AUTO_TRY_LOG`] of the moving texture, and
    /// what stays still is under [`AUTO_LOG_STILL`] of what it takes.
    pub fn tries_log(&self) -> bool {
        self.asked == Normalisation::Auto
            && self.used == Normalisation::MeanIntensity
            && self.moving_kept.is_some_and(|m| m > AUTO_TRY_LOG)
            && self.still.zip(self.mean_keeps).is_some_and(|(s, t)| s < AUTO_LOG_STILL * t)
    }
}

/// Power of the high-pass `h(x) = x − mean_3×3(x)` over the interior pixels of `g(img)`.
fn highpass_power(img: ArrayView2<f32>, g: impl Fn(f32) -> f64 + Sync) -> f64 {
    // Summed in row order: a parallel reduction's order, and so its last bits, would
    // change from run to run, and the shards of one run must choose alike.
    highpass_rows(img, g).iter().flatten().map(|d| d * d).sum()
}

/// The high-pass `h(x) = x − mean_3×3(x)` of `img`'s interior pixels, row by row.
fn highpass(img: ArrayView2<f32>) -> Vec<f64> {
    highpass_rows(img, |v| v as f64).into_iter().flatten().collect()
}

/// `h(g(img))` over the interior pixels, one vector a row (computed in parallel).
fn highpass_rows(img: ArrayView2<f32>, g: impl Fn(f32) -> f64 + Sync) -> Vec<Vec<f64>> {
    let (h, w) = img.dim();
    if h < 3 || w < 3 {
        return Vec::new();
    }
    (1..h - 1)
        .into_par_iter()
        .map(|r| {
            let rows: [Vec<f64>; 3] = std::array::from_fn(|k| img.row(r + k - 1).iter().map(|&v| g(v)).collect());
            (1..w - 1)
                .map(|c| {
                    let box9: f64 = rows.iter().map(|row| row[c - 1] + row[c] + row[c + 1]).sum();
                    rows[1][c] - box9 / 9.0
                })
                .collect()
        })
        .collect()
}

/// A frame source seen through `L = ln(I / mean_t I)` (eq. 3.7) or its geometric-mean
/// variant ([`Normalisation`]).
pub struct Normalised<'a> {
    src: &'a mut dyn FrameSource,
    ln_mean: Array2<f64>,
    choice: NormalisationChoice,
    /// The mean's `ln` set aside while [`Normalised::try_log`] has `log` in its place.
    set_aside: Option<Array2<f64>>,
}

impl<'a> Normalised<'a> {
    /// Streams `src` once to take the mean of all its frames, then normalises on demand.
    ///
    /// # Errors
    /// As [`temporal_mean`].
    pub fn new(src: &'a mut dyn FrameSource, progress: &dyn Fn(usize, usize)) -> Result<Self> {
        Self::with(src, Normalisation::MeanIntensity, progress)
    }
    /// Streams `src` once for the chosen temporal mean.
    ///
    /// # Errors
    /// As [`temporal_mean`].
    pub fn with(src: &'a mut dyn FrameSource, kind: Normalisation, progress: &dyn Fn(usize, usize)) -> Result<Self> {
        let n = src.len();
        let mut choice = NormalisationChoice {
            asked: kind,
            used: kind,
            mean_keeps: None,
            still: None,
            moving_kept: None,
            tried_log: false,
            frames: n,
        };
        let ln_mean = match kind {
            Normalisation::Auto => {
                let (mean, kept) = temporal_mean_keeps(src, progress)?;
                (choice.mean_keeps, choice.still, choice.moving_kept) =
                    (Some(kept.total), Some(kept.still), Some(kept.moving));
                if kept.mean_serves() {
                    choice.used = Normalisation::MeanIntensity;
                    mean.mapv(f64::ln)
                } else {
                    choice.used = Normalisation::Log;
                    Array2::zeros(mean.dim())
                }
            }
            Normalisation::MeanIntensity => temporal_mean(src, 0..n, progress)?.mapv(f64::ln),
            Normalisation::MeanLog => temporal_mean_log(src, 0..n, progress)?,
            Normalisation::Log => {
                // Still stream the stack once: every frame is checked before any work.
                temporal_mean(src, 0..n, progress)?;
                let s = src.shape();
                Array2::zeros((s[0], s[1]))
            }
        };
        Ok(Normalised { src, ln_mean, choice, set_aside: None })
    }
    /// The normalisation used, and under [`Normalisation::Auto`] why.
    pub fn choice(&self) -> NormalisationChoice {
        self.choice
    }
    /// Where [`NormalisationChoice::tries_log`] (or `log` was tried before): frames are
    /// given under flat-field `log` from here on (`true`), or under the mean again
    /// (`false`, for the windows whose texture stays still under `log`). Once tried, the
    /// choice says `log` for the view ([`NormalisationChoice::tried_log`]).
    pub fn try_log(&mut self, log: bool) {
        if log && self.set_aside.is_none() && (self.choice.tried_log || self.choice.tries_log()) {
            let zeros = Array2::zeros(self.ln_mean.dim());
            self.set_aside = Some(std::mem::replace(&mut self.ln_mean, zeros));
            self.choice.tried_log = true;
            self.choice.used = Normalisation::Log;
        } else if !log && let Some(m) = self.set_aside.take() {
            self.ln_mean = m;
        }
    }
    /// With a precomputed mean (e.g. from a different frame range).
    ///
    /// # Errors
    /// [`Error::Invalid`] when shapes differ or the mean is not positive.
    pub fn with_mean(src: &'a mut dyn FrameSource, mean: &Array2<f64>) -> Result<Self> {
        let s = src.shape();
        if mean.dim() != (s[0], s[1]) || mean.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::invalid(
                "mean",
                format!("{}: the mean must be positive with the stack's shape {s:?}", src.name()),
            ));
        }
        let frames = src.len();
        let choice = NormalisationChoice {
            asked: Normalisation::MeanIntensity,
            used: Normalisation::MeanIntensity,
            mean_keeps: None,
            still: None,
            moving_kept: None,
            tried_log: false,
            frames,
        };
        Ok(Normalised { src, ln_mean: mean.mapv(f64::ln), choice, set_aside: None })
    }
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.src.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.src.len() == 0
    }
    /// `[rows, columns]`.
    pub fn shape(&self) -> [usize; 2] {
        self.src.shape()
    }
    /// The source's name.
    pub fn name(&self) -> String {
        self.src.name()
    }
    /// `L_k = ln(I_k) − ln(mean)` of frame `k`.
    ///
    /// # Errors
    /// [`Error::Frame`] for a bad frame.
    pub fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        let f = self.src.frame(k)?;
        let name = self.src.name();
        check_shape(&name, k, &f.view(), self.src.shape())?;
        check_positive(&name, k, &f.view())?;
        let mut out = Array2::<f32>::zeros(f.dim());
        // In parallel: one logarithm per pixel is a sizeable part of the correlation stage
        // (20 pairs on the trade-off chart's 600² layered shear: 0.245 → 0.213 s).
        Zip::from(&mut out).and(&f).and(&self.ln_mean).par_for_each(|o, &i, &m| *o = ((i as f64).ln() - m) as f32);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stack::MemoryStack;
    use ndarray::array;

    #[test]
    fn normalised_frames_have_zero_temporal_mean_log_ratio() {
        let frames = vec![array![[1.0f32, 2.0], [4.0, 8.0]], array![[3.0f32, 2.0], [4.0, 0.5]]];
        let mut s = MemoryStack::new(frames, "m").unwrap();
        let mut n = Normalised::new(&mut s, &|_, _| {}).unwrap();
        let l0 = n.frame(0).unwrap();
        assert!((l0[[0, 0]] - (1.0f32 / 2.0).ln()).abs() < 1e-6);
        assert!(l0[[0, 1]].abs() < 1e-7);
    }

    #[test]
    fn zero_pixel_is_an_error_naming_frame_and_pixel() {
        let frames = vec![array![[1.0f32, 2.0]], array![[1.0f32, 0.0]]];
        let mut s = MemoryStack::new(frames, "stack.tif").unwrap();
        let e = temporal_mean(&mut s, 0..2, &|_, _| {}).unwrap_err().to_string();
        assert!(e.contains("stack.tif: frame 1") && e.contains("column 1"), "{e}");
    }

    /// A still pattern of a given share of the high-passed power plus, in every frame, a
    /// texture of its own (decorrelated frames).
    fn still_and_moving(frames: usize, still_share: f64) -> MemoryStack {
        use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut field = |amp: f64| Array2::from_shape_fn((96, 96), |_| amp * (rng.random::<f64>() - 0.5));
        let still = field(still_share.sqrt());
        let frames = (0..frames)
            .map(|_| (&still + &field((1.0 - still_share).sqrt())).mapv(|v| (-0.2 * v).exp() as f32))
            .collect();
        MemoryStack::new(frames, "m").unwrap()
    }

    fn auto(frames: usize, still_share: f64) -> NormalisationChoice {
        let mut s = still_and_moving(frames, still_share);
        Normalised::with(&mut s, Normalisation::Auto, &|_, _| {}).unwrap().choice()
    }

    #[test]
    fn the_mean_pass_tells_the_moving_texture_it_keeps_from_what_stays_still() {
        // Half the power still over 200 frames: the mean keeps half a frame's power, all
        // of it the still pattern, and 1/200 of the moving texture.
        let c = auto(200, 0.5);
        let [total, still, moving] = [c.mean_keeps, c.still, c.moving_kept].map(Option::unwrap);
        assert!((total - 0.5).abs() < 0.03 && (still - 0.5).abs() < 0.03, "{c:?}");
        assert!((moving - 1.0 / 200.0).abs() < 0.003, "{c:?}");
        assert_eq!(c.used, Normalisation::Log, "more than a quarter kept: {c:?}");
        // Nothing still over 20 frames: 1/20 of each frame's texture kept.
        let c = auto(20, 0.0);
        let [total, still, moving] = [c.mean_keeps, c.still, c.moving_kept].map(Option::unwrap);
        assert!((moving - 0.05).abs() < 0.01 && still < 0.005 && (total - moving).abs() < 0.005, "{c:?}");
        assert_eq!(c.used, Normalisation::MeanIntensity, "{c:?}");
        // A tenth still over the same 20 frames.
        let c = auto(20, 0.1);
        let [total, still, moving] = [c.mean_keeps, c.still, c.moving_kept].map(Option::unwrap);
        assert!((moving - 0.05).abs() < 0.01 && (still - 0.1).abs() < 0.02 && total < AUTO_MEAN_KEEPS, "{c:?}");
        assert_eq!(c.used, Normalisation::MeanIntensity, "{c:?}");
    }

    #[test]
    fn auto_tries_log_where_the_mean_keeps_moving_texture_and_little_is_still() {
        // Nothing still over 20 frames: the mean keeps 5 % of the moving texture, so `log`
        // is tried; its frames are `ln I`, and set back the mean's again.
        let mut s = still_and_moving(20, 0.0);
        let mut n = Normalised::with(&mut s, Normalisation::Auto, &|_, _| {}).unwrap();
        assert!(n.choice().tries_log(), "{:?}", n.choice());
        let under_mean = n.frame(3).unwrap();
        n.try_log(true);
        assert_eq!((n.choice().used, n.choice().tried_log), (Normalisation::Log, true));
        let raw = s_frame(3);
        let under_log = n.frame(3).unwrap();
        assert!(under_log.iter().zip(raw.iter()).all(|(l, i)| (l - i.ln()).abs() < 1e-6));
        // Back to the mean for the windows that need it, and to `log` again.
        n.try_log(false);
        assert_eq!(n.frame(3).unwrap(), under_mean);
        assert_eq!(n.choice().used, Normalisation::Log, "the view's choice stays");
        n.try_log(true);
        assert_eq!(n.frame(3).unwrap(), under_log);
        // A tenth still, over a tenth of what the mean takes: not tried, and asking changes
        // nothing; nor where the mean is asked for.
        let mut s = still_and_moving(20, 0.1);
        let mut n = Normalised::with(&mut s, Normalisation::Auto, &|_, _| {}).unwrap();
        assert!(!n.choice().tries_log(), "{:?}", n.choice());
        n.try_log(true);
        assert_eq!((n.choice().used, n.choice().tried_log), (Normalisation::MeanIntensity, false));
        let mut s = still_and_moving(20, 0.0);
        let n = Normalised::with(&mut s, Normalisation::MeanIntensity, &|_, _| {}).unwrap();
        assert!(!n.choice().tries_log());
    }

    /// Frame `k` of [`still_and_moving`]`(20, 0.0)`.
    fn s_frame(k: usize) -> Array2<f32> {
        still_and_moving(20, 0.0).frame(k).unwrap()
    }
}
