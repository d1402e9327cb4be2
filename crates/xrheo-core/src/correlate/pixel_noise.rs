//! The high-pass filter and the pixel-noise spike of A at zero shift: its height from A's
//! peak ([`pixel_noise_spike`]), held to an upper bound on the noise from what A and C
//! leave incoherent between the frames ([`incoherent_bound`]).

use super::plan::{CorrelationPlan, Scratch};
use crate::dft::Fft2;
use ndarray::{Array2, ArrayView2};
use rustfft::num_complex::{Complex32, Complex64};

/// The high-pass `G(k) = 1 − exp(−2π²σ²|k|²)` of width `sigma` px on the plan's spectrum
/// layout (`[column frequency][row frequency]`), computed once per stack.
pub(super) fn highpass_gains(plan: &CorrelationPlan, sigma: f64) -> Vec<f32> {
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
pub(super) fn spike_image(plan: &CorrelationPlan, gains: Option<&[f32]>, sc: &mut Scratch) -> Array2<f64> {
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
/// that is sharp at the pixel scale also stands above that Gaussian (the unblurred edges
/// of the demo's small rendered spheres read 1.7–3.3 % of `A(0)` with no noise at all), so
/// the correlation removes at most [`incoherent_bound`], what the frames leave room for.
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

/// Frequencies (cycles per pixel, `|f|`) above which the incoherent power of A and C
/// bounds the pixel noise ([`incoherent_bound`]): where a texture smooth at the grain
/// scale has little power left, and the high-pass none of its own.
const HIGH: f64 = 0.45;

/// An upper bound on the pixel-noise spike's height from A and C themselves: `auto` and
/// `cross` (filtered, indexed `[S + m_row, S + m_col]`) and `unit` the filtered unit spike
/// (the high-pass's impulse response) on the same shifts; `None` where it cannot be formed.
///
/// Why: [`pixel_noise_spike`] takes what stands above a Gaussian peak for noise, and
/// texture sharp at the pixel scale stands above it too (a public PIV recording's particle
/// images: 29 % of A(0) extrapolated where the two frames leave at most 23 %). Noise
/// independent from frame to frame adds its height `N` times the filter's gain to A's
/// spectrum at every frequency and nothing to C's, while C is the texture's A moved by the
/// displacement `d`: `Ĉ(f) = Â_tex(f) φ(f)` with `|φ| ≤ 1` (e^{−2πi f·d} for a rigid
/// window). So per frequency `Re Â(f) − Re(Ĉ(f) e^{2πi f·d}) ≥ N ĥ(f)` in expectation,
/// the excess being texture that changes between the frames. Summed over the highest
/// frequencies and divided by the unit spike's `Σ ĥ`, the bound is tight where the window
/// moves rigidly (texture coherent to the pixel scale) and loose where the PDF spreads;
/// `d` is C's highest point refined by a three-point Gaussian (or parabola) per axis. On
/// the DFT of the (2S+1)² shifts, periodic: the truncation leaks power between
/// frequencies, little where A has decayed by the edge (rigid test windows: within 0.02 of
/// the noise's share).
///
/// The spike removed is held to this bound (`correlate::accumulate::normalise`), so that
/// texture standing above the Gaussian is not taken for noise: on the public PIV pair
/// the spike removed fell from 28.8 to 22.3 % of A(0), the median difference from OpenPIV's
/// peak along the rows went 0.101 → 0.108 px (along the columns 0.073 → 0.074) and the
/// field's mean 5.320 → 5.315 px (OpenPIV 5.286); on OpenPIV's `test2` and `test4` the 90th
/// percentiles fell 0.624 → 0.540 and 0.614 → 0.580 px along the rows; the streamed scenes'
/// errors within twice their bars 92.2 → 92.8 % (shear) and 92.8 → 92.2 % (rotation), RMS
/// mean errors 0.092 → 0.091 and 0.113 → 0.112 px. (Held to it before the shift range
/// was chosen from the data and the error bars moderated, it had cost the rotation's
/// coverage 90.0 → 88.9 %.)
pub fn incoherent_bound(auto: ArrayView2<f64>, cross: ArrayView2<f64>, unit: ArrayView2<f64>) -> Option<f64> {
    let n = auto.dim();
    if n.0 < 5 || n.1 < 5 || cross.dim() != n || unit.dim() != n {
        return None;
    }
    let d = peak_offset(cross);
    let fft = Fft2::forward(n);
    let (fa, fc, fh) = (centred_dft(auto, &fft), centred_dft(cross, &fft), centred_dft(unit, &fft));
    let freq = |u: usize, len: usize| if u <= len / 2 { u as f64 } else { u as f64 - len as f64 } / len as f64;
    let (mut excess, mut gain) = (0.0, 0.0);
    for u in 0..n.0 {
        for v in 0..n.1 {
            let (fr, fcol) = (freq(u, n.0), freq(v, n.1));
            if fr.hypot(fcol) <= HIGH {
                continue;
            }
            let i = u * n.1 + v;
            let phase = Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * (fr * d[0] + fcol * d[1]));
            excess += fa[i].re - (fc[i] * phase).re;
            gain += fh[i].re;
        }
    }
    (gain > 0.0 && excess.is_finite()).then(|| (excess / gain).max(0.0))
}

/// The offset of `c`'s highest point from the centre shift `[S, S]`, pixels, refined per
/// axis by the Gaussian through it and its neighbours (a parabola where one is not
/// positive); no refinement on the grid's edge.
fn peak_offset(c: ArrayView2<f64>) -> [f64; 2] {
    let (h, w) = c.dim();
    let (mut at, mut top) = ((0, 0), f64::NEG_INFINITY);
    for ((i, j), &v) in c.indexed_iter() {
        if v > top {
            (at, top) = ((i, j), v);
        }
    }
    let refine = |m: f64, z: f64, p: f64| {
        let (m, z, p) = if m > 0.0 && z > 0.0 && p > 0.0 { (m.ln(), z.ln(), p.ln()) } else { (m, z, p) };
        let curv = m - 2.0 * z + p;
        if curv < 0.0 { (0.5 * (m - p) / curv).clamp(-0.5, 0.5) } else { 0.0 }
    };
    let (i, j) = at;
    let dr = if i > 0 && i + 1 < h { refine(c[[i - 1, j]], c[[i, j]], c[[i + 1, j]]) } else { 0.0 };
    let dc = if j > 0 && j + 1 < w { refine(c[[i, j - 1]], c[[i, j]], c[[i, j + 1]]) } else { 0.0 };
    [i as f64 - (h / 2) as f64 + dr, j as f64 - (w / 2) as f64 + dc]
}

/// The 2-D DFT of `x` with its centre `[h/2, w/2]` as the origin, row-major (`fft` of
/// `x`'s shape).
fn centred_dft(x: ArrayView2<f64>, fft: &Fft2) -> Vec<Complex64> {
    let (h, w) = x.dim();
    let mut z: Vec<Complex64> =
        (0..h * w).map(|k| Complex64::new(x[[(k / w + h / 2) % h, (k % w + w / 2) % w]], 0.0)).collect();
    fft.process(&mut z, h);
    z
}
