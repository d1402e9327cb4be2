//! A fabric field over a patch grid with each patch's sampling error, its summary, and the
//! white-noise floor of the order.
//!
//! **Debiasing.** A patch's ‖T‖ is biased up by the sampling noise of its spectrum (few
//! grains fill few independent wavevectors): with `T̂ = T + ε`, `E‖T̂‖² = ‖T‖² + σ∥² + σ⊥²`,
//! σ∥² and σ⊥² the variances of ‖T‖'s vector `x = √2 (T_cc, T_cr)` along T̂ and across it
//! (`σ∥² = 2 uᵀΣu`, Σ the covariance of `(T_cc, T_cr)`). Subtracting both (the
//! noise-subtracted power of polarimetry, Wardle & Kronberg 1974) makes ‖T̂‖² unbiased but
//! its square root biased low by `σ∥²/(2‖T‖)` where the order is well measured (the
//! along-noise enters the root linearly); subtracting σ⊥² alone is unbiased there to first
//! order but leaves isotropic patches reading high. The debiased order is
//! `sign(q)·√|q|`, `q = ‖T̂‖² − σ⊥² − a·σ∥²·p`, p = `exp(−m²/2)` the chance that noise alone
//! shows the measured order ([`FabricField::order_p_value`]), which weighs the along
//! subtraction in where the order is within noise and out where it is not; `a` =
//! [`NULL_WEIGHT`] makes the mean over isotropic patches zero. Negative values say that
//! noise explains more than the measured order.
//!
//! **Its error.** The estimator is not linear in T̂ where the order is within a few
//! standard errors of zero (its spread reaches 1.5× the linear `σ∥` there), so its standard
//! error is its own scatter over [`ERROR_DRAWS`] draws of T̂ from `N(T̂, Σ)` (a parametric
//! bootstrap with the same draws for every patch, so the field is reproducible).

use super::plan::FabricPlan;
use super::time::TimeStatistics;
use super::window::{PatchGrid, director_angle, order};
use crate::warning::Warning;
use ndarray::{Array2, Array3, Array4};
use serde::{Deserialize, Serialize};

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
    /// The covariance of T̄ per patch, `(Var T_cc, Var T_cr, Cov)`, `[rows, columns, 3]`:
    /// the frames' own ([`super::PatchTensor`]) over n², scaled by [`TimeStatistics::apply`].
    pub covariance: Array3<f64>,
    /// Per-frame tensors `[frames, rows, columns, 2]`, when asked for.
    pub per_frame: Option<Array4<f32>>,
    /// What the frames' scatter and correlation say of the per-frame error model.
    pub time: TimeStatistics,
}

/// The weight `a` of the along-noise subtraction in the debiased order (module notes):
/// `E[sign(q)√|q|] = 0` for isotropic Gaussian noise about T = 0, solved numerically
/// (2·10⁶ draws; a unit test checks it).
pub const NULL_WEIGHT: f64 = 1.398;

/// Draws of the parametric bootstrap behind [`FabricField::order_error`].
pub const ERROR_DRAWS: usize = 256;

/// A patch's order is *within noise* when isotropic noise of its covariance would show at
/// least as much with probability above this.
pub const WITHIN_NOISE: f64 = 0.01;

/// The director's uncertainty where it is not determined at all: the standard deviation
/// of an angle uniform over 180°, `180°/√12`.
pub const UNIFORM_ANGLE_SD: f64 = 51.961_524_227_066_32;

/// What a fabric field says in numbers (for summaries and reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FabricSummary {
    /// Patches in the grid.
    pub patches: usize,
    /// Patches with no value (flat in every frame).
    pub undetermined: usize,
    /// Mean ‖T̄‖ over determined patches (eq. 5.4 as printed, biased up by noise).
    pub mean_order: f64,
    /// Mean debiased order over determined patches ([`FabricField::order_debiased`]).
    pub mean_order_debiased: f64,
    /// Median standard error of the order over determined patches.
    pub median_order_error: f64,
    /// Median director uncertainty over patches whose order is not within noise, degrees.
    pub median_angle_error: f64,
    /// Patches whose order is within noise ([`WITHIN_NOISE`]), as `[row, column]`.
    pub within_noise: Vec<[usize; 2]>,
    /// The frames' scatter and correlation.
    pub time: TimeStatistics,
    /// Frames averaged.
    pub frames: usize,
    /// Patches whose ‖T̄‖ lies below the white-noise floor (no detectable orientation).
    pub below_noise_floor: usize,
    /// The floor: mean ‖T‖ of one frame of white noise at this patch size.
    pub noise_floor: f64,
    /// Counts of director angles in 18 bins of 10° from 0°, over patches above the floor.
    pub angle_histogram: Vec<usize>,
}

impl FabricSummary {
    /// What a user should know of the field: patches flat in every frame, and patches
    /// whose order is within their own noise (named, for `patch` px patches).
    pub fn warnings(&self, patch: usize) -> Vec<Warning> {
        let mut out = Vec::new();
        if self.undetermined > 0 {
            out.push(Warning::FlatPatches { count: self.undetermined, patches: self.patches });
        }
        if self.time.checked_ratio().is_none() && self.patches > self.undetermined {
            out.push(Warning::UncheckedFabricErrors { frames: self.frames });
        }
        if !self.within_noise.is_empty() {
            out.push(Warning::OrderWithinNoise {
                count: self.within_noise.len(),
                determined: self.patches - self.undetermined,
                first: self.within_noise.iter().take(8).copied().collect(),
                patch,
                level: super::WITHIN_NOISE,
            });
        }
        out
    }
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
    /// The debiased order `sign(q)·√|q|`, `q = ‖T̄‖² − σ⊥² − a·σ∥²·p` (see the module's notes).
    pub fn order_debiased(&self) -> Array2<f64> {
        self.map_cov(debiased)
    }
    /// Standard error of the debiased order: its scatter over [`ERROR_DRAWS`] draws of T̄
    /// from `N(T̄, Σ)` (see the module's notes).
    pub fn order_error(&self) -> Array2<f64> {
        let draws = standard_normal_pairs(ERROR_DRAWS);
        self.map_cov(|t, c| {
            // Σ = L Lᵀ (lower Cholesky; a covariance that is not positive definite, as
            // from rounding, is clamped).
            let l00 = c[0].max(0.0).sqrt();
            let l10 = if l00 > 0.0 { c[2] / l00 } else { 0.0 };
            let l11 = (c[1] - l10 * l10).max(0.0).sqrt();
            let (mut s, mut s2) = (0.0, 0.0);
            for z in &draws {
                let d = debiased([t[0] + l00 * z[0], t[1] + l10 * z[0] + l11 * z[1]], c);
                s += d;
                s2 += d * d;
            }
            let n = draws.len() as f64;
            ((s2 - s * s / n) / (n - 1.0)).max(0.0).sqrt()
        })
    }
    /// The director's standard uncertainty in degrees: the angle is `½ atan2(T_cr, T_cc)`,
    /// so `δθ = ½ (T_cc δT_cr − T_cr δT_cc) / (T_cc² + T_cr²)`; capped at
    /// [`UNIFORM_ANGLE_SD`], where the linearisation has long stopped meaning anything.
    pub fn angle_error(&self) -> Array2<f64> {
        self.map_cov(|t, c| {
            let n2 = t[0] * t[0] + t[1] * t[1];
            let v = t[1] * t[1] * c[0] + t[0] * t[0] * c[1] - 2.0 * t[0] * t[1] * c[2];
            let sd = (0.5 * v.max(0.0).sqrt() / n2).to_degrees();
            if sd.is_finite() { sd.min(UNIFORM_ANGLE_SD) } else { UNIFORM_ANGLE_SD }
        })
    }
    /// The chance that noise of the patch's covariance about an isotropic patch shows at
    /// least the measured order: `exp(−m²/2)`, m² = T̄ᵀΣ⁻¹T̄ (χ² with 2 degrees of freedom).
    pub fn order_p_value(&self) -> Array2<f64> {
        self.map_cov(p_value)
    }
    fn map_cov(&self, f: impl Fn([f64; 2], [f64; 3]) -> f64) -> Array2<f64> {
        Array2::from_shape_fn((self.grid.rows, self.grid.columns), |(i, j)| {
            let t = [self.tensor[[i, j, 0]], self.tensor[[i, j, 1]]];
            let c = [self.covariance[[i, j, 0]], self.covariance[[i, j, 1]], self.covariance[[i, j, 2]]];
            if t.iter().chain(&c).all(|v| v.is_finite()) { f(t, c) } else { f64::NAN }
        })
    }
    fn map(&self, f: fn([f64; 2]) -> f64) -> Array2<f64> {
        Array2::from_shape_fn((self.grid.rows, self.grid.columns), |(i, j)| {
            let t = [self.tensor[[i, j, 0]], self.tensor[[i, j, 1]]];
            if t[0].is_finite() && t[1].is_finite() { f(t) } else { f64::NAN }
        })
    }
    /// Mean order raw and debiased, the errors, the patches within noise, the white-noise
    /// floor and the angle histogram.
    pub fn summary(&self) -> FabricSummary {
        let floor = noise_floor(self.grid.patch);
        let (o, a) = (self.order(), self.angle());
        let (d, oe, ae, p) = (self.order_debiased(), self.order_error(), self.angle_error(), self.order_p_value());
        let within: Vec<[usize; 2]> =
            p.indexed_iter().filter(|(_, p)| **p > WITHIN_NOISE).map(|((i, j), _)| [i, j]).collect();
        let finite = |a: &Array2<f64>| a.iter().copied().filter(|v| v.is_finite()).collect::<Vec<f64>>();
        let significant_angle_errors: Vec<f64> =
            ae.iter().zip(p.iter()).filter(|(e, p)| e.is_finite() && **p <= WITHIN_NOISE).map(|(e, _)| *e).collect();
        let deb = finite(&d);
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
            mean_order_debiased: deb.iter().sum::<f64>() / deb.len().max(1) as f64,
            median_order_error: median(finite(&oe)),
            median_angle_error: median(significant_angle_errors),
            within_noise: within,
            time: self.time,
            frames: self.frames.len(),
            below_noise_floor: det.iter().filter(|d| d.0 < floor).count(),
            noise_floor: floor,
            angle_histogram: hist,
        }
    }
}

/// [`FabricField::order_p_value`] of one patch.
fn p_value(t: [f64; 2], c: [f64; 3]) -> f64 {
    let det = c[0] * c[1] - c[2] * c[2];
    let m2 = if det > 0.0 {
        (c[1] * t[0] * t[0] - 2.0 * c[2] * t[0] * t[1] + c[0] * t[1] * t[1]) / det
    } else {
        2.0 * (t[0] * t[0] + t[1] * t[1]) / (c[0] + c[1])
    };
    if m2.is_nan() { 1.0 } else { (-0.5 * m2).exp() }
}

/// [`FabricField::order_debiased`] of one patch: `q = ‖T‖² − σ⊥² − a·σ∥²·p` with
/// `σ∥² = 2uᵀΣu`, `σ⊥² = 2vᵀΣv` (u along `(T_cc, T_cr)`, v across; `σ∥² = σ⊥² = tr Σ`
/// where T = 0).
fn debiased(t: [f64; 2], c: [f64; 3]) -> f64 {
    let n2 = t[0] * t[0] + t[1] * t[1];
    let (along, across) = if n2 > 0.0 {
        let a = (t[0] * t[0] * c[0] + t[1] * t[1] * c[1] + 2.0 * t[0] * t[1] * c[2]) / n2;
        (2.0 * a, 2.0 * (c[0] + c[1]) - 2.0 * a)
    } else {
        (c[0] + c[1], c[0] + c[1])
    };
    let q = 2.0 * n2 - across - NULL_WEIGHT * along * p_value(t, c);
    q.signum() * q.abs().sqrt()
}

/// `n` pairs of standard normal deviates from a fixed seed (Box–Muller over xorshift).
pub(super) fn standard_normal_pairs(n: usize) -> Vec<[f64; 2]> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (r, a) = ((-2.0 * u().ln()).sqrt(), std::f64::consts::TAU * u());
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// The median of finite values (NaN for none).
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Isotropic Gaussian noise `(T_cc, T_cr) ~ N(T, s² I)` over `n` draws: the debiased
    /// order's mean minus the truth ‖T‖, in units of σ = √(2 s²).
    fn bias(order: f64, n: usize) -> f64 {
        let s2 = 0.005f64;
        let c = [s2, s2, 0.0];
        let t0 = order / std::f64::consts::SQRT_2;
        let sd = s2.sqrt();
        let mean =
            standard_normal_pairs(n).iter().map(|z| debiased([t0 + sd * z[0], sd * z[1]], c)).sum::<f64>() / n as f64;
        (mean - order) / (2.0 * s2).sqrt()
    }

    #[test]
    fn the_debiased_order_has_no_mean_on_isotropic_noise_and_none_where_well_measured() {
        // NULL_WEIGHT was solved for a zero mean about T = 0 (mean's standard error here
        // 0.003 σ); the signed Wardle–Kronberg root (a = 1 on both) reads −0.19 σ there.
        let b0 = bias(0.0, 200_000);
        assert!(b0.abs() < 0.01, "isotropic: {b0:+.4} σ");
        // Four and six standard errors out: within 0.02 σ (Wardle–Kronberg: −0.15 σ at four, −0.11 σ at five).
        for snr in [4.0, 6.0] {
            let b = bias(snr * 0.1, 200_000);
            assert!(b.abs() < 0.02, "{snr} σ: {b:+.4} σ");
        }
    }
}
