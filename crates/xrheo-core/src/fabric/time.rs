//! What the frames of a time average say of its error: their scatter against the per-frame
//! model's, and their correlation; and, for one frame, what its far-apart patches say.

use super::spatial::twist_ratio;
use super::window::PatchGrid;
use ndarray::{Array2, Array3, Array4};
use serde::{Deserialize, Serialize};

/// What the frames of a time average say of its error, pooled over patches.
///
/// The per-frame covariance is a model (first order, a spectrum locally flat over the
/// window's leakage, a Gaussian texture); the frames test it. Their scatter about T̄
/// over the scatter the model predicts is `scatter_ratio` (≈ 1 for independent frames
/// when the model holds); their integrated autocorrelation `1 + 2 Σ_l ρ_l` (summed while
/// ρ_l > 0, Geyer's initial positive sequence, corrected for the frames' own mean and at
/// most n) is `correlation`, which says how many frames share their configuration (a
/// slowly moving packing); the scatter is then divided by `1 − correlation/n`, what the
/// mean took from it. The scatter is taken along each patch's T̄ and across it, because
/// the model errs more on the order than on the director (grains' number fluctuations
/// change ‖T‖, which a Gaussian texture does not show). The covariance of T̄ is the
/// model's over n², its variance along T̄ times `max(1, scatter_ratio[0]) ·
/// max(1, correlation)` and across it times `max(1, scatter_ratio[1]) · max(1, correlation)`.
/// One frame has no frames' scatter; `spatial_ratio` (the twist contrast of patches that
/// do not overlap, [`super::twist_ratio`]) stands in for `scatter_ratio` there.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeStatistics {
    /// Observed over predicted frame-to-frame variance of T (from 2 frames on), along each
    /// patch's T̄ (its order) and across it (its director), pooled over patches.
    pub scatter_ratio: Option<[f64; 2]>,
    /// Integrated autocorrelation time of T in frames (from 8 frames on).
    pub correlation: Option<f64>,
    /// Observed over predicted variance of T̄ from the twist contrast of patches that do
    /// not overlap ([`super::twist_ratio`]), both components pooled: used, along
    /// T̄ and across it alike, where the frames give no scatter (one frame).
    #[serde(default)]
    pub spatial_ratio: Option<f64>,
}

impl TimeStatistics {
    /// Frames needed before their scatter is used.
    pub const MIN_SCATTER_FRAMES: usize = 2;
    /// Frames needed before their correlation is estimated.
    pub const MIN_CORRELATION_FRAMES: usize = 8;

    /// The factors applied to the model's variance of T̄ along and across T̄.
    pub fn scales(&self) -> [f64; 2] {
        let tau = self.correlation.unwrap_or(1.0).max(1.0);
        self.checked_ratio().unwrap_or([1.0; 2]).map(|r| r.max(1.0) * tau)
    }

    /// The observed-over-model ratio the covariance is scaled by: the frames' scatter, or
    /// the patches' twist contrast where there is none; `None` when neither checks the model.
    pub fn checked_ratio(&self) -> Option<[f64; 2]> {
        self.scatter_ratio.or(self.spatial_ratio.map(|r| [r; 2]))
    }

    /// The model's covariance `(Var T_cc, Var T_cr, Cov)` of a patch whose T̄ is `t`, scaled
    /// by [`TimeStatistics::scales`] along and across `t` (isotropically where `t` = 0).
    pub fn apply(&self, t: [f64; 2], c: [f64; 3]) -> [f64; 3] {
        let [sa, sx] = self.scales();
        let m = t[0].hypot(t[1]);
        if m.is_nan() || m <= 0.0 || sa == sx {
            return c.map(|v| v * 0.5 * (sa + sx));
        }
        let (u, v) = ([t[0] / m, t[1] / m], [-t[1] / m, t[0] / m]);
        // Σ in the (along, across) basis, scaled, and back.
        let quad =
            |a: [f64; 2], b: [f64; 2]| a[0] * b[0] * c[0] + a[1] * b[1] * c[1] + (a[0] * b[1] + a[1] * b[0]) * c[2];
        let (puu, pvv, puv) = (sa * quad(u, u), sx * quad(v, v), (sa * sx).sqrt() * quad(u, v));
        [
            puu * u[0] * u[0] + pvv * v[0] * v[0] + 2.0 * puv * u[0] * v[0],
            puu * u[1] * u[1] + pvv * v[1] * v[1] + 2.0 * puv * u[1] * v[1],
            puu * u[0] * u[1] + pvv * v[0] * v[1] + puv * (u[0] * v[1] + u[1] * v[0]),
        ]
    }

    /// From every frame's tensors `[frames, rows, columns, 2]` (NaN where undetermined),
    /// T̄, the model's covariance of T̄ (Σ V_f / n²), the frames per patch and the grid.
    pub fn of(
        per_frame: &Array4<f32>,
        mean: &Array3<f64>,
        covariance: &Array3<f64>,
        counts: &Array2<usize>,
        grid: &PatchGrid,
    ) -> Self {
        let n = per_frame.shape()[0];
        let dev = |f: usize, i: usize, j: usize| -> Option<[f64; 2]> {
            let v = [per_frame[[f, i, j, 0]] as f64, per_frame[[f, i, j, 1]] as f64];
            (v[0].is_finite() && v[1].is_finite()).then(|| [v[0] - mean[[i, j, 0]], v[1] - mean[[i, j, 1]]])
        };
        let patches: Vec<(usize, usize)> = counts.indexed_iter().filter(|(_, c)| **c >= 2).map(|(ij, _)| ij).collect();
        let scatter_ratio = (n >= Self::MIN_SCATTER_FRAMES && !patches.is_empty()).then(|| {
            let (mut seen, mut model) = ([0.0; 2], [0.0; 2]);
            for &(i, j) in &patches {
                let (a, b) = (mean[[i, j, 0]], mean[[i, j, 1]]);
                let m = a.hypot(b);
                let (u, v) = if m > 0.0 { ([a / m, b / m], [-b / m, a / m]) } else { ([1.0, 0.0], [0.0, 1.0]) };
                let c = counts[[i, j]] as f64;
                let cov = [covariance[[i, j, 0]], covariance[[i, j, 1]], covariance[[i, j, 2]]];
                for (k, e) in [u, v].into_iter().enumerate() {
                    let ss: f64 =
                        (0..n).filter_map(|f| dev(f, i, j)).map(|d| (d[0] * e[0] + d[1] * e[1]).powi(2)).sum();
                    seen[k] += ss / (c - 1.0);
                    model[k] += (e[0] * e[0] * cov[0] + e[1] * e[1] * cov[1] + 2.0 * e[0] * e[1] * cov[2]) * c;
                }
            }
            [seen[0] / model[0], seen[1] / model[1]]
        });
        let correlation = (n >= Self::MIN_CORRELATION_FRAMES && !patches.is_empty()).then(|| {
            let gamma = |l: usize| -> f64 {
                let mut s = 0.0;
                for &(i, j) in &patches {
                    for f in 0..n - l {
                        if let (Some(a), Some(b)) = (dev(f, i, j), dev(f + l, i, j)) {
                            s += a[0] * b[0] + a[1] * b[1];
                        }
                    }
                }
                s
            };
            let g0 = gamma(0);
            let (mut sum, mut lags) = (0.0, 0.0);
            for l in 1..n / 2 {
                let rho = gamma(l) / g0;
                if rho.is_nan() || rho <= 0.0 {
                    break;
                }
                sum += rho;
                lags += 1.0;
            }
            // About the frames' own mean, γ̂_l ≈ γ_l − γ_0 τ/n and γ̂_0 ≈ γ_0 (1 − τ/n),
            // so ρ_l = ρ̂_l (1 − τ/n) + τ/n; summed over the lags kept,
            // τ = (1 + 2 Σ ρ̂) / (1 + 2 (Σ ρ̂ − lags) / n), at most n (all frames one).
            let nf = n as f64;
            let den = 1.0 + 2.0 * (sum - lags) / nf;
            let tau = (1.0 + 2.0 * sum) / den;
            if den > 0.0 && tau < nf { tau } else { nf }
        });
        // The frames' scatter about their own mean is short by 1 − τ/n: restored.
        let shared = correlation.map_or(1.0, |t| 1.0 - t / n as f64);
        let scatter_ratio = scatter_ratio
            .filter(|r| r.iter().all(|v| v.is_finite()))
            .map(|r| if shared > 1e-3 { r.map(|v| v / shared) } else { r });
        let spatial_ratio = twist_ratio(mean, covariance, counts, grid);
        TimeStatistics { scatter_ratio, correlation, spatial_ratio }
    }
}
