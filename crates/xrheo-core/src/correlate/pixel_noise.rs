//! The high-pass filter and the pixel-noise spike of A at zero shift.

use super::plan::{CorrelationPlan, Scratch};
use ndarray::{Array2, ArrayView2};
use rustfft::num_complex::Complex32;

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
