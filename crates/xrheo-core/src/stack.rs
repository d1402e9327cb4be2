//! Frame sources, the streamed temporal mean and log-normalisation (thesis eq. 3.7).
//!
//! Stacks are gigabytes (1000 frames of 1920×1536 u16 per view), so nothing here holds a
//! stack: a [`FrameSource`] hands out one frame at a time, [`temporal_mean`] keeps a running
//! sum, and [`Normalised`] yields `L = ln(I / mean_t I)` frame by frame.

use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2, Zip};
use rayon::prelude::*;

/// Anything that yields frames by index: files, an HDF5 dataset, a camera SDK, memory.
///
/// Frames are `[rows, columns]` f32 intensities. Implementors must return every frame at
/// the same shape; callers check it.
pub trait FrameSource: Send {
    /// Number of frames.
    fn len(&self) -> usize;
    /// True when there are no frames.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `[rows, columns]` of every frame.
    fn shape(&self) -> [usize; 2];
    /// Frame `k` (0-based).
    ///
    /// # Errors
    /// Whatever reading the frame can fail with, naming the source and frame.
    fn frame(&mut self, k: usize) -> Result<Array2<f32>>;
    /// A name for messages (a path, or `"memory"`).
    fn name(&self) -> String;
}

/// Frames held in memory (tests, synthetic pipelines, small embedders).
#[derive(Debug, Clone)]
pub struct MemoryStack {
    frames: Vec<Array2<f32>>,
    name: String,
}

impl MemoryStack {
    /// A stack of equal-shape frames.
    ///
    /// # Errors
    /// [`Error::Frame`] when a frame's shape differs from the first's, [`Error::Invalid`] when empty.
    pub fn new(frames: Vec<Array2<f32>>, name: impl Into<String>) -> Result<Self> {
        let name = name.into();
        let first = frames.first().ok_or_else(|| Error::invalid("stack", format!("{name}: no frames")))?.dim();
        for (k, f) in frames.iter().enumerate() {
            if f.dim() != first {
                return Err(Error::Frame {
                    source_name: name,
                    frame: k,
                    msg: format!("shape {:?}, expected {:?} like frame 0", f.dim(), first),
                });
            }
        }
        Ok(MemoryStack { frames, name })
    }
}

impl FrameSource for MemoryStack {
    fn len(&self) -> usize {
        self.frames.len()
    }
    fn shape(&self) -> [usize; 2] {
        let (r, c) = self.frames[0].dim();
        [r, c]
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        self.frames.get(k).cloned().ok_or_else(|| Error::Frame {
            source_name: self.name.clone(),
            frame: k,
            msg: format!("out of range: the stack has {} frames", self.frames.len()),
        })
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Frames produced on demand by a closure `k -> frame` (e.g. a renderer or a camera SDK).
pub struct FnSource<F> {
    len: usize,
    shape: [usize; 2],
    name: String,
    f: F,
}

impl<F: FnMut(usize) -> Result<Array2<f32>> + Send> FnSource<F> {
    /// `len` frames of `shape`, frame `k` computed by `f(k)`.
    pub fn new(len: usize, shape: [usize; 2], name: impl Into<String>, f: F) -> Self {
        FnSource { len, shape, name: name.into(), f }
    }
}

impl<F: FnMut(usize) -> Result<Array2<f32>> + Send> FrameSource for FnSource<F> {
    fn len(&self) -> usize {
        self.len
    }
    fn shape(&self) -> [usize; 2] {
        self.shape
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        let f = (self.f)(k)?;
        check_shape(&self.name, k, &f.view(), self.shape)?;
        Ok(f)
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Checks a frame's shape.
///
/// # Errors
/// [`Error::Frame`] naming source and frame.
pub(crate) fn check_shape(name: &str, k: usize, f: &ArrayView2<f32>, shape: [usize; 2]) -> Result<()> {
    let (r, c) = f.dim();
    if [r, c] != shape {
        return Err(Error::Frame {
            source_name: name.into(),
            frame: k,
            msg: format!("{r}×{c} pixels, expected {}×{} like the first frame", shape[0], shape[1]),
        });
    }
    Ok(())
}

/// Checks every pixel is finite and positive (the log of eq. 3.7 needs I > 0).
///
/// # Errors
/// [`Error::Frame`] naming the first bad pixel.
pub(crate) fn check_positive(name: &str, k: usize, f: &ArrayView2<f32>) -> Result<()> {
    if let Some(((r, c), v)) = f.indexed_iter().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
        return Err(Error::Frame {
            source_name: name.into(),
            frame: k,
            msg: format!("pixel (row {r}, column {c}) is {v}: intensities must be finite and positive to take the log"),
        });
    }
    Ok(())
}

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

/// The temporal mean of every frame ([`temporal_mean`]) and the share of a frame's
/// high-passed power it keeps ([`NormalisationChoice::mean_keeps`]), in one pass: the power
/// of up to [`AUTO_SAMPLE`] frames spread evenly over the stack against the power of
/// `ln ⟨I⟩_t`.
fn temporal_mean_keeps(src: &mut dyn FrameSource, progress: &dyn Fn(usize, usize)) -> Result<(Array2<f64>, f64)> {
    let n = src.len();
    if n == 0 {
        return Err(Error::invalid("frames", format!("{}: no frames in the range", src.name())));
    }
    let shape = src.shape();
    let name = src.name();
    let samples = n.min(AUTO_SAMPLE);
    let sampled = |k: usize| (0..samples).any(|i| if samples == 1 { k == 0 } else { k == i * (n - 1) / (samples - 1) });
    let mut sum = Array2::<f64>::zeros((shape[0], shape[1]));
    let (mut power, mut counted) = (0.0, 0usize);
    for k in 0..n {
        let f = src.frame(k)?;
        check_shape(&name, k, &f.view(), shape)?;
        check_positive(&name, k, &f.view())?;
        Zip::from(&mut sum).and(&f).for_each(|s, &v| *s += v as f64);
        if sampled(k) {
            power += highpass_power(f.view(), |v| (v as f64).ln());
            counted += 1;
        }
        progress(k + 1, n);
    }
    sum /= n as f64;
    let ln_mean = sum.mapv(|v| v.ln() as f32);
    let kept = highpass_power(ln_mean.view(), |v| v as f64);
    let frame = power / counted.max(1) as f64;
    Ok((sum, if frame > 0.0 { kept / frame } else { 0.0 }))
}

/// Which temporal mean a frame is divided by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Normalisation {
    /// Chosen per stack from the data ([`Normalised::with`]): [`Normalisation::MeanIntensity`]
    /// where the temporal mean keeps at most [`AUTO_MEAN_KEEPS`] of a frame's high-passed
    /// power, [`Normalisation::Log`] otherwise.
    ///
    /// Why: dividing by the temporal mean removes static structure (walls, the sample's
    /// edge, detector defects), but it also removes whatever of the *moving* texture the
    /// mean still holds: about 1/N of it over N decorrelated frames, all of what stays put
    /// over the stack. On a two-frame pair the mean is half of each frame, `L₁ = (ln I₁ −
    /// ln I₂)/2 = −L₂`, and every window's PDF collapses towards zero displacement (a
    /// public PIV pair moving 5 px read ≈ 0 px with the mean). Where the mean keeps that
    /// much, flat-field `log` loses nothing, and a static structure left in is reported
    /// per window by the static-texture warning instead of being silently subtracted.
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

/// Highest share of a frame's high-passed power that the temporal mean may keep for
/// [`Normalisation::Auto`] to divide by it (the level at which a window's texture is
/// reported as not moving, `pipeline::velocimetry::STATIC_WARNING`).
pub const AUTO_MEAN_KEEPS: f64 = 0.25;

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
    /// power (h: the pixel minus its 3×3 mean) that the temporal mean keeps.
    pub mean_keeps: Option<f64>,
    /// Frames in the stack.
    pub frames: usize,
}

/// Power of the high-pass `h(x) = x − mean_3×3(x)` over the interior pixels of `g(img)`.
fn highpass_power(img: ArrayView2<f32>, g: impl Fn(f32) -> f64 + Sync) -> f64 {
    let (h, w) = img.dim();
    if h < 3 || w < 3 {
        return 0.0;
    }
    (1..h - 1)
        .into_par_iter()
        .map(|r| {
            let rows: [Vec<f64>; 3] = std::array::from_fn(|k| img.row(r + k - 1).iter().map(|&v| g(v)).collect());
            let mut p = 0.0;
            for c in 1..w - 1 {
                let mut box9 = 0.0;
                for row in &rows {
                    box9 += row[c - 1] + row[c] + row[c + 1];
                }
                let d = rows[1][c] - box9 / 9.0;
                p += d * d;
            }
            p
        })
        .collect::<Vec<f64>>()
        .iter()
        // Summed in row order: a parallel reduction's order, and so its last bits, would
        // change from run to run, and the shards of one run must choose alike.
        .sum()
}

/// A frame source seen through `L = ln(I / mean_t I)` (eq. 3.7) or its geometric-mean
/// variant ([`Normalisation`]).
pub struct Normalised<'a> {
    src: &'a mut dyn FrameSource,
    ln_mean: Array2<f64>,
    choice: NormalisationChoice,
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
        let mut choice = NormalisationChoice { asked: kind, used: kind, mean_keeps: None, frames: n };
        let ln_mean = match kind {
            Normalisation::Auto => {
                let (mean, keeps) = temporal_mean_keeps(src, progress)?;
                choice.mean_keeps = Some(keeps);
                if keeps <= AUTO_MEAN_KEEPS {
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
        Ok(Normalised { src, ln_mean, choice })
    }
    /// The normalisation used, and under [`Normalisation::Auto`] why.
    pub fn choice(&self) -> NormalisationChoice {
        self.choice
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
            frames,
        };
        Ok(Normalised { src, ln_mean: mean.mapv(f64::ln), choice })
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
}
