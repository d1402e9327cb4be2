//! The Gaussian model: `f` an axis-aligned Gaussian of its own mean and width per axis,
//! binned onto the support bilinearly (as the grains' own displacements are,
//! `synthetic::truth`), fitted to the same problem as the full PDF: four parameters.
//!
//! Why ("model no more than a scene needs"): where grains are many pixels wide, A is
//! smooth on the scale of the PDF, and `C = A * f ≈ A(· − μ) + ½ Σ_kl σ_kl ∂_k∂_l A(· − μ)`
//! (the cumulant expansion of f): C holds f's mean and covariance, little of its shape.
//! The full PDF of eq. 3.12 fits `(2M+1)²` points to it, and where f has no spread along
//! an axis, the constraint `f ≥ 0` turns the noise the pairs share into spread there and
//! never into less (44-frame streamed shear and rotation: widths across the motion
//! +0.43 px on average where the grains have none; a rigid stream's +0.35–0.55 px). The
//! Gaussian's width is fitted as a number that noise moves both ways, and reaches zero.
//!
//! Binning: the continuous Gaussian `N(μ, σ²)` binned by the hat function `Λ` of the
//! support's points: `w_i = ∫ N(x; μ, σ²) Λ(x − i) dx = Δ² h(i − μ)`, the second central
//! difference (step 1 px) of `h(x) = x Φ(x/σ) + σ φ(x/σ)`, the integral of the Gaussian's
//! distribution function (`Λ` is the second difference of the ramp `max(x, 0)`). At σ = 0
//! `h` is the ramp and the weights are the bilinear point of [`super::rigid`].

use super::GaussianFit;
use super::operator::Conv;
use super::problem::Problem;
use super::rigid::{self, golden, peak_region};
use super::uncertainty::{Gains, gauss_newton};
use ndarray::Array2;
use std::ops::RangeInclusive;

/// `h(x) = x Φ(x/σ) + σ φ(x/σ)`; the ramp `max(x, 0)` at σ = 0.
fn ramp(x: f64, sigma: f64) -> f64 {
    if sigma <= 0.0 {
        return x.max(0.0);
    }
    let z = x / sigma;
    let cdf = 0.5 * libm::erfc(-z / std::f64::consts::SQRT_2);
    let pdf = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    x * cdf + sigma * pdf
}

/// The weights of `N(mean, sigma²)` (pixels from the support's centre) binned onto the
/// `2m + 1` points of one axis, `(index, weight)`, summing to 1: mass beyond the support
/// is dropped and the rest scaled up.
pub(super) fn binned(m: usize, mean: f64, sigma: f64) -> Vec<(usize, f64)> {
    let n = 2 * m + 1;
    let reach = 6.0 * sigma + 2.0;
    let lo = ((mean - reach).floor() + m as f64).max(0.0) as usize;
    let hi = (((mean + reach).ceil() + m as f64).max(0.0) as usize).min(n - 1);
    let mut out: Vec<(usize, f64)> = (lo..=hi)
        .map(|i| {
            let d = i as f64 - m as f64 - mean;
            (i, (ramp(d + 1.0, sigma) - 2.0 * ramp(d, sigma) + ramp(d - 1.0, sigma)).max(0.0))
        })
        .filter(|&(_, w)| w > 1e-12)
        .collect();
    let total: f64 = out.iter().map(|w| w.1).sum();
    if total > 0.0 {
        out.iter_mut().for_each(|w| w.1 /= total);
    } else {
        // All of it beyond the support: the nearest edge point.
        out = vec![(if mean < 0.0 { 0 } else { n - 1 }, 1.0)];
    }
    out
}

/// The Gaussian PDF on the support of half-widths `m`, of correlation `rho` between its
/// two axes.
///
/// With `rho = 0` (or either width zero) the product of the two axes' [`binned`] weights.
/// Otherwise the rows' weights are [`binned`]'s, exactly, and each row `i` takes the
/// columns of the Gaussian that matches the columns' mean and variance given a row
/// coordinate `x` in that row's hat: `y | x ~ N(μ₁ + b (x − μ₀), s²)`, `b = ρσ₁/σ₀`,
/// `s² = σ₁²(1 − ρ²)`, so the row's columns are `N(μ₁ + b E_i[x − μ₀], s² + b² Var_i[x])`
/// binned, with `E_i`, `Var_i` the moments of `x` under `N(μ₀, σ₀²) Λ(x − i)`
/// ([`hat_moments`]). Why: bilinear binning (the grains' displacements are binned so)
/// keeps the means and the covariance `ρσ₀σ₁` and adds each axis its bins' spread; these
/// rows keep the same means and covariance exactly, and the columns' variance up to the
/// bins' spread of each row's columns. It is the product at `rho = 0`, and continuous there.
pub(super) fn gaussian_pdf(m: [usize; 2], mean: [f64; 2], sigma: [f64; 2], rho: f64) -> Array2<f64> {
    let rows = binned(m[0], mean[0], sigma[0]);
    let mut f = Array2::zeros((2 * m[0] + 1, 2 * m[1] + 1));
    let product = rho == 0.0 || sigma[0] <= 0.0 || sigma[1] <= 0.0;
    let cols = product.then(|| binned(m[1], mean[1], sigma[1]));
    let (slope, spread2) = (rho * sigma[1] / sigma[0], sigma[1] * sigma[1] * (1.0 - rho * rho).max(0.0));
    for &(i, wi) in &rows {
        let own;
        let given = match &cols {
            Some(c) => c,
            None => {
                let (e, var) = hat_moments(i as f64 - m[0] as f64 - mean[0], sigma[0]);
                own = binned(m[1], mean[1] + slope * e, (spread2 + slope * slope * var).sqrt());
                &own
            }
        };
        given.iter().for_each(|&(j, wj)| f[[i, j]] = wi * wj);
    }
    f
}

/// The mean and variance of `z` under `φ_σ(z) Λ(z − d)` (a Gaussian of width `σ` about
/// zero, in the hat of the bin `d` pixels away): `∫ zᵏ φ_σ(z) Λ(z − d) dz` is the second
/// difference over `d` of `∫ zᵏ φ_σ(z) max(z − a, 0) dz`, which is `σ² Q(a/σ)` for `k = 1`
/// and `σ³ (2φ(a/σ) − (a/σ) Q(a/σ))` for `k = 2` (`Q = 1 − Φ`), and of [`ramp`] for `k = 0`.
/// At `d` itself, with no variance, where the bin holds no mass.
fn hat_moments(d: f64, sigma: f64) -> (f64, f64) {
    let q = |b: f64| 0.5 * libm::erfc(b / std::f64::consts::SQRT_2);
    let phi = |b: f64| (-0.5 * b * b).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let diff = |g: &dyn Fn(f64) -> f64| g(d - 1.0) - 2.0 * g(d) + g(d + 1.0);
    let w = ramp(d + 1.0, sigma) - 2.0 * ramp(d, sigma) + ramp(d - 1.0, sigma);
    if w <= 1e-12 {
        return (d, 0.0);
    }
    let first = diff(&|a| sigma * sigma * q(a / sigma)) / w;
    let second = diff(&|a| sigma.powi(3) * (2.0 * phi(a / sigma) - a / sigma * q(a / sigma))) / w;
    (first, (second - first * first).max(0.0))
}

/// A convolved with one axis' weights over a region of the fitted shifts, so that the
/// residual of the other axis' weights is a 1-D convolution: with the rows' weights free
/// (`free = 0`), `t[a_row, v] = Σ_j w_j a[a_row, tap₁(v, j)]`; with the columns',
/// `t[u, a_col] = Σ_i w_i a[tap₀(u, i), a_col]`.
struct Partial<'a> {
    p: &'a Problem,
    free: usize,
    t: Array2<f64>,
    region: [RangeInclusive<usize>; 2],
}

impl<'a> Partial<'a> {
    fn new(p: &'a Problem, free: usize, held: &[(usize, f64)], region: &[RangeInclusive<usize>; 2]) -> Self {
        let (ka, kb) = p.a.dim();
        let [rows, cols] = region;
        let t = if free == 0 {
            let mut t = Array2::<f64>::zeros((ka, cols.clone().count()));
            for (n, v) in cols.clone().enumerate() {
                for &(j, wj) in held {
                    if let Some(b) = p.tap(1, v, j) {
                        t.column_mut(n).scaled_add(wj, &p.a.column(b));
                    }
                }
            }
            t
        } else {
            let mut t = Array2::<f64>::zeros((rows.clone().count(), kb));
            for (n, u) in rows.clone().enumerate() {
                for &(i, wi) in held {
                    if let Some(a) = p.tap(0, u, i) {
                        t.row_mut(n).scaled_add(wi, &p.a.row(a));
                    }
                }
            }
            t
        };
        Partial { p, free, t, region: region.clone() }
    }

    /// `‖K f − c‖²` over the region with the free axis' weights `w`.
    fn residual(&self, w: &[(usize, f64)]) -> f64 {
        let [rows, cols] = &self.region;
        let mut rr = 0.0;
        for (nu, u) in rows.clone().enumerate() {
            for (nv, v) in cols.clone().enumerate() {
                let mut acc = 0.0;
                for &(i, wi) in w {
                    let a = if self.free == 0 {
                        self.p.tap(0, u, i).map_or(0.0, |r| self.t[[r, nv]])
                    } else {
                        self.p.tap(1, v, i).map_or(0.0, |c| self.t[[nu, c]])
                    };
                    acc += wi * a;
                }
                let e = acc - self.p.c[[u, v]];
                rr += e * e;
            }
        }
        rr
    }
}

/// Golden-section steps per search (a 3 px bracket shrinks to 3 × 0.618²⁴ ≈ 3e-5 px), and
/// rounds over the two axes.
const STEPS: usize = 24;
const ROUNDS: usize = 2;

/// The Gaussian fit started from `start` (pixels from the support's centre, the one-point
/// fit): per axis in turn, the width in `[0, M]` that leaves the least `‖C − A * f‖²` with
/// that axis' mean at its best for it within ±1.5 px of the start, over the one-point
/// fit's [`peak_region`], then [`polish`] (which also fits the axes' correlation); with
/// that residual over all the fitted shifts. Returns the means, the widths, the
/// correlation and the residual.
///
/// Why the residual profiled over the mean: a narrow Gaussian trades its width against its
/// mean, and searching the two in turn stalled in that valley (0.16 px wide, the mean
/// 0.0015 px off, on exact data with no width). Why the peak region (as the one-point
/// fit): over all the fitted shifts the texture around the window pulls the fit as it
/// does the point's, and the widths with it. On the 44-frame streamed shear and rotation
/// (seeds 1–2, measured before the joint iterations of [`polish`]) all the shifts read the
/// widths along the motion 0.145 / 0.184 px RMS off the grains' and across it 0.236 /
/// 0.261 px, the peak region 0.104 / 0.126 and 0.196 / 0.238 px.
pub(super) fn fit(p: &Problem, op: &mut Conv, start: [f64; 2]) -> ([f64; 2], [f64; 2], f64, f64) {
    let all = [0..=p.c.nrows() - 1, 0..=p.c.ncols() - 1];
    let region = peak_region(p, rigid::start(p));
    let (mut mean, mut width) = ([0.0; 2], [0.0; 2]);
    for k in 0..2 {
        if p.m[k] > 0 {
            mean[k] = start[k];
        }
    }
    for _ in 0..ROUNDS {
        for k in 0..2 {
            if p.m[k] == 0 {
                continue;
            }
            let o = 1 - k;
            let part = Partial::new(p, k, &binned(p.m[o], mean[o], width[o]), &region);
            let lim = p.m[k] as f64;
            let (lo, hi) = ((start[k] - 1.5).max(-lim), (start[k] + 1.5).min(lim));
            let best_mean = |s: f64| golden(lo, hi, STEPS, |mu| part.residual(&binned(p.m[k], mu, s)));
            let (s, at) = golden(0.0, lim, STEPS, |s| best_mean(s).1);
            // A width of zero is a bracket end that golden sections never evaluate.
            let (mu0, at0) = best_mean(0.0);
            (mean[k], width[k]) = if at0 <= at { (mu0, 0.0) } else { (best_mean(s).0, s) };
        }
    }
    let (mean, width, rho) = polish(p, op, mean, width, &region);
    let rr = if rho == 0.0 {
        let part = Partial::new(p, 0, &binned(p.m[1], mean[1], width[1]), &all);
        part.residual(&binned(p.m[0], mean[0], width[0]))
    } else {
        let r = model(p, op, [mean[0], mean[1], width[0] * width[0], width[1] * width[1], rho]) - &p.c;
        r.iter().map(|v| v * v).sum()
    };
    (mean, width, rho, rr)
}

/// Whether the axes' correlation is a parameter of a fit of widths `width`: both axes
/// spread by at least [`MIN_WIDTH`] (a narrower axis bins as a point, whose correlation
/// with the other moves nothing and leaves `JᵀJ` singular).
fn correlates(p: &Problem, width: [f64; 2]) -> bool {
    (0..2).all(|k| p.m[k] > 0 && width[k] >= MIN_WIDTH)
}

/// The largest correlation the fit takes between the axes.
const MAX_CORRELATION: f64 = 0.95;

/// The model's `A * f` over the fitted shifts at the parameters `x` = (mean rows, mean
/// columns, variance rows, variance columns, correlation).
fn model(p: &Problem, op: &mut Conv, x: [f64; 5]) -> Array2<f64> {
    let f = gaussian_pdf(p.m, [x[0], x[1]], [x[2].max(0.0).sqrt(), x[3].max(0.0).sqrt()], x[4]);
    let mut out = Array2::zeros(p.c.dim());
    op.apply(&f, &mut out);
    out
}

/// The standard deviation of the binned weights along one axis (what the PDF's width
/// reads, the bins' spread included).
fn binned_width(m: usize, mean: f64, var: f64) -> f64 {
    let w = binned(m, mean, var.max(0.0).sqrt());
    let mu: f64 = w.iter().map(|&(i, v)| i as f64 * v).sum();
    w.iter().map(|&(i, v)| (i as f64 - mu).powi(2) * v).sum::<f64>().sqrt()
}

/// Steps of the central differences: the mean (px), the variance (px²; one-sided at
/// zero, where the fit's variance may sit) and the correlation.
const MEAN_STEP: f64 = 1e-3;
const VAR_STEP: f64 = 1e-3;
const RHO_STEP: f64 = 1e-3;

/// Widths below this (pixels) are taken at it in the width's gains, `1/(2σ)` (as the full
/// PDF's).
pub(super) const MIN_WIDTH: f64 = 0.1;

/// The columns of `∂(A * f)/∂x_q` at `x` (mean rows, mean columns, variance rows,
/// variance columns, correlation) for the parameters `params`, by central differences
/// (one-sided at a variance of zero), held to `region`'s shifts.
fn jacobian(
    p: &Problem,
    op: &mut Conv,
    x: [f64; 5],
    params: &[usize],
    region: &[RangeInclusive<usize>; 2],
) -> Vec<Array2<f64>> {
    params
        .iter()
        .map(|&q| {
            let step = [MEAN_STEP, MEAN_STEP, VAR_STEP, VAR_STEP, RHO_STEP][q];
            let (mut lo, mut hi) = (x, x);
            lo[q] = if (2..4).contains(&q) { (x[q] - step).max(0.0) } else { x[q] - step };
            hi[q] = x[q] + step;
            let mut j = (model(p, op, hi) - model(p, op, lo)) / (hi[q] - lo[q]);
            held_to(&mut j, region);
            j
        })
        .collect()
}

/// `a` (over the fitted shifts) with every shift outside `region` set to zero.
fn held_to(a: &mut Array2<f64>, [rows, cols]: &[RangeInclusive<usize>; 2]) {
    a.indexed_iter_mut().filter(|((u, v), _)| !rows.contains(u) || !cols.contains(v)).for_each(|(_, v)| *v = 0.0);
}

/// Levenberg–Marquardt iterations that finish [`fit`]'s search on all four parameters at
/// once. Why: the search takes one axis at a time, and where both axes' widths lower C's
/// peak it trades one against the other slowly (exact data: 0.15 px across the rows where
/// there is none after four rounds, L1 0.004 off the PDF).
const POLISH: usize = 8;

/// [`fit`]'s result finished by [`POLISH`] Levenberg–Marquardt iterations over its region,
/// with the axes' correlation a fifth parameter from zero where [`correlates`]. Why the
/// correlation: where the velocity along both image axes changes along the beam (a
/// rotation seen across its axis, with a shear), the grains' displacements lie along a
/// diagonal (their correlation −0.8 to −0.9 on the demo's view x), which an axis-aligned
/// Gaussian holds only by narrowing both widths, and the blocks' test then rejected it
/// in 22 of that view's 36 windows.
fn polish(
    p: &Problem,
    op: &mut Conv,
    mean: [f64; 2],
    width: [f64; 2],
    region: &[RangeInclusive<usize>; 2],
) -> ([f64; 2], [f64; 2], f64) {
    let params: Vec<usize> = (0..4).filter(|&q| p.m[q % 2] > 0).chain(correlates(p, width).then_some(4)).collect();
    let residual = |op: &mut Conv, x: [f64; 5]| {
        let mut r = model(p, op, x) - &p.c;
        held_to(&mut r, region);
        r
    };
    let ss = |r: &Array2<f64>| r.iter().map(|v| v * v).sum::<f64>();
    let mut x = [mean[0], mean[1], width[0] * width[0], width[1] * width[1], 0.0];
    let (mut r, mut lambda) = (residual(op, x), 1e-3);
    for _ in 0..POLISH {
        let jac = jacobian(p, op, x, &params, region);
        let n = params.len();
        let gram = nalgebra::DMatrix::from_fn(n, n, |i, j| (&jac[i] * &jac[j]).sum());
        let grad = nalgebra::DVector::from_fn(n, |i, _| (&jac[i] * &r).sum());
        let cost = ss(&r);
        let mut improved = false;
        for _ in 0..6 {
            let damped = &gram + nalgebra::DMatrix::from_diagonal(&gram.diagonal().map(|d| lambda * d.max(1e-300)));
            let Some(step) = damped.cholesky().map(|c| c.solve(&grad)) else { break };
            let mut y = x;
            for (&q, dq) in params.iter().zip(step.iter()) {
                let lim = p.m[q % 2] as f64;
                y[q] = match q {
                    0 | 1 => (x[q] - dq).clamp(-lim, lim),
                    2 | 3 => (x[q] - dq).clamp(0.0, lim * lim),
                    _ => (x[q] - dq).clamp(-MAX_CORRELATION, MAX_CORRELATION),
                };
            }
            let ry = residual(op, y);
            let new = ss(&ry);
            if new < cost {
                // Gains below a part in 10⁹ end the iterations.
                improved = new < cost * (1.0 - 1e-9);
                (x, r, lambda) = (y, ry, lambda * 0.1);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    ([x[0], x[1]], [x[2].sqrt(), x[3].sqrt()], x[4])
}

/// The Gauss–Newton gains of `fit`'s mean and width (the binned PDF's, as it is read)
/// per axis, with `J` over the fitted shifts of the peak region the fit weighs, the
/// parameters each axis' mean and, where its width is at least [`MIN_WIDTH`], its
/// variance, and the axes' correlation where [`correlates`]; and `J`'s columns. `None`
/// where `JᵀJ` is singular.
///
/// Why a narrower width is held where the fit put it (as the full PDF's points at zero
/// are): a Gaussian that narrow between two whole shifts bins as the point does, its
/// variance moves nothing, and a free variance there made `JᵀJ` singular (the quick
/// demo's views read sampling errors of 2.5–2.9 px RMS).
pub(super) fn gains(p: &Problem, op: &mut Conv, fit: GaussianFit) -> Option<(Gains, Gains, Vec<Array2<f64>>)> {
    let x0 = [fit.mean[0], fit.mean[1], fit.width[0].powi(2), fit.width[1].powi(2), fit.correlation];
    let [rows, cols] = peak_region(p, rigid::start(p));
    let axes: Vec<usize> = (0..2).filter(|&k| p.m[k] > 0).collect();
    let params: Vec<usize> = axes
        .iter()
        .copied()
        .chain(axes.iter().filter(|&&k| fit.width[k] >= MIN_WIDTH).map(|k| k + 2))
        .chain(correlates(p, fit.width).then_some(4))
        .collect();
    let jac = jacobian(p, op, x0, &params, &[rows, cols]);
    let (mut mean, mut width): (Gains, Gains) = ([None, None], [None, None]);
    for &k in &axes {
        let unit = |q: usize, v: f64| params.iter().map(|&r| if r == q { v } else { 0.0 }).collect::<Vec<_>>();
        mean[k] = Some(gauss_newton(&jac, &unit(k, 1.0))?);
        // ∂σ/∂(mean, variance) of the binned width, by the same differences.
        let (m, v) = (x0[k], x0[k + 2]);
        let scale = 2.0 * binned_width(p.m[k], m, v).max(MIN_WIDTH);
        let sq = |m: f64, v: f64| binned_width(p.m[k], m, v).powi(2);
        let vlo = (v - VAR_STEP).max(0.0);
        let by_mean = unit(k, (sq(m + MEAN_STEP, v) - sq(m - MEAN_STEP, v)) / (2.0 * MEAN_STEP * scale));
        let by_var = unit(k + 2, (sq(m, v + VAR_STEP) - sq(m, vlo)) / ((v + VAR_STEP - vlo) * scale));
        let t: Vec<f64> = by_mean.iter().zip(&by_var).map(|(a, b)| a + b).collect();
        width[k] = Some(gauss_newton(&jac, &t)?);
    }
    Some((mean, width, jac))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_binned_gaussian_keeps_its_mean_and_adds_the_bins_spread() {
        for (mean, sigma) in [(0.3, 0.0), (-1.7, 0.4), (0.0, 1.0), (2.25, 1.8)] {
            let w = binned(12, mean, sigma);
            let mass: f64 = w.iter().map(|w| w.1).sum();
            let mu: f64 = w.iter().map(|&(i, v)| (i as f64 - 12.0) * v).sum();
            let var: f64 = w.iter().map(|&(i, v)| (i as f64 - 12.0 - mu).powi(2) * v).sum();
            assert!((mass - 1.0).abs() < 1e-12 && (mu - mean).abs() < 1e-6, "{mean}, {sigma}: {mass}, {mu}");
            // Bilinear binning adds E[t(1 − t)] of the fractional positions: t(1 − t) for a
            // point, 1/6 for a Gaussian wide against a pixel.
            let t = mean - mean.floor();
            let extra = if sigma == 0.0 { t * (1.0 - t) } else { var - sigma * sigma };
            assert!((-1e-9..=0.25 + 1e-9).contains(&extra), "{mean}, {sigma}: variance {var}");
            if sigma >= 1.0 {
                assert!((extra - 1.0 / 6.0).abs() < 2e-3, "{mean}, {sigma}: {extra}");
            }
            if sigma == 0.0 {
                assert!((var - t * (1.0 - t)).abs() < 1e-12, "{var}");
            }
        }
    }

    /// A correlated Gaussian binned: its rows' weights are those of the product, its means
    /// kept, its covariance that of the continuous Gaussian (the bilinear bins add none),
    /// each axis' variance the bins' spread added; and it is the product at no correlation.
    #[test]
    fn the_correlated_gaussian_keeps_its_covariance_when_binned() {
        for (mean, sigma, rho) in
            [([0.3, -1.2], [0.3, 1.1], 0.8), ([-1.7, 0.45], [1.4, 0.6], -0.9), ([0.0, 0.0], [1.0, 1.0], 0.5)]
        {
            let f = gaussian_pdf([8, 8], mean, sigma, rho);
            let g = gaussian_pdf([8, 8], mean, sigma, 0.0);
            let moments = |f: &Array2<f64>| {
                let (mut s, mut mr, mut mc) = (0.0, 0.0, 0.0);
                f.indexed_iter().for_each(|((i, j), &v)| {
                    (s, mr, mc) = (s + v, mr + v * (i as f64 - 8.0), mc + v * (j as f64 - 8.0))
                });
                let (mut vr, mut vc, mut cov) = (0.0, 0.0, 0.0);
                f.indexed_iter().for_each(|((i, j), &v)| {
                    let (a, b) = (i as f64 - 8.0 - mr, j as f64 - 8.0 - mc);
                    (vr, vc, cov) = (vr + v * a * a, vc + v * b * b, cov + v * a * b);
                });
                [s, mr, mc, vr, vc, cov]
            };
            let (m, m0) = (moments(&f), moments(&g));
            let want = rho * sigma[0] * sigma[1];
            eprintln!(
                "binned {mean:?} {sigma:?} {rho}: column variance {:+.2e}, covariance {:+.2e}, column mean {:+.2e}",
                m[4] - m0[4],
                m[5] - want,
                m[2] - mean[1]
            );
            assert!((m[0] - 1.0).abs() < 1e-12, "{:?}", m);
            // Against the product's: the support drops the same tails from both.
            assert!((m[1] - m0[1]).abs() < 1e-9 && (m[2] - m0[2]).abs() < 1e-4, "means {m:?} against {m0:?}");
            assert!((m[3] - m0[3]).abs() < 1e-9, "rows' variance {} against the product's {}", m[3], m0[3]);
            assert!((m[4] - m0[4]).abs() < 1e-4, "columns' variance {} against the product's {}", m[4], m0[4]);
            assert!((m[5] - want).abs() < 1e-4, "covariance {} against {want}", m[5]);
            assert!(m0[5].abs() < 1e-12);
            for (r, &v) in f.rows().into_iter().zip(g.rows().into_iter().map(|r| r.sum()).collect::<Vec<_>>().iter()) {
                assert!((r.sum() - v).abs() < 1e-12);
            }
            assert!(f.iter().all(|&v| v >= 0.0));
        }
        // Continuous at no correlation.
        let (a, b) =
            (gaussian_pdf([6, 6], [0.2, 0.4], [0.7, 0.9], 1e-6), gaussian_pdf([6, 6], [0.2, 0.4], [0.7, 0.9], 0.0));
        assert!((&a - &b).iter().all(|v| v.abs() < 1e-5));
    }

    /// Exact data of a correlated Gaussian (a diagonal spread): the fit reads its means,
    /// widths and correlation.
    #[test]
    fn the_gaussian_fit_reads_a_diagonal_spread() {
        use super::super::tests::synth;
        use super::super::{DeconvolveSettings, Model, Support, deconvolve};
        let (mean, width, rho) = ([0.6, -0.4], [0.8, 1.3], -0.85);
        let (a, c) = synth(&gaussian_pdf([6, 6], mean, width, rho), 12, 12, 1.6);
        let set = DeconvolveSettings { model: Model::Gaussian, support: Support::Fixed(6), ..Default::default() };
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        let g = d.gaussian.expect("the Gaussian fit");
        eprintln!("diagonal spread: mean {:?}, width {:?}, correlation {:.4}", g.mean, g.width, g.correlation);
        for k in 0..2 {
            assert!((g.mean[k] - mean[k]).abs() < 2e-3, "mean {:?}", g.mean);
            assert!((g.width[k] - width[k]).abs() < 0.02, "width {:?}", g.width);
        }
        assert!((g.correlation - rho).abs() < 0.02, "correlation {}", g.correlation);
    }

    /// Exact data of a binned Gaussian (spread along the columns, none across the rows):
    /// the fit reads its mean and width; under white noise on C (1 % of A(0), 40 draws) the
    /// residual's first-order errors of the mean and of the binned width match their spread
    /// over the draws (within 0.6–1.6× of it; the width across the rows, two lines, held
    /// to its two-line bound).
    #[test]
    fn the_gaussian_fit_reads_a_binned_gaussian_and_its_errors_match_noise_draws() {
        use super::super::tests::{noisy, pdf_mean, pdf_width, spread_and_reported, synth};
        use super::super::{DeconvolveSettings, Model, Support, deconvolve, mean_error};
        let (mean, width) = ([1.3, -0.6], [0.0, 1.1]);
        let (a, c0) = synth(&gaussian_pdf([6, 6], mean, width, 0.0), 12, 12, 1.6);
        let set = DeconvolveSettings { model: Model::Gaussian, support: Support::Fixed(6), ..Default::default() };
        let d = deconvolve(a.view(), c0.view(), &set).unwrap();
        let g = d.gaussian.expect("the Gaussian fit");
        // A width under ~0.15 px between whole shifts bins as the point does: across the
        // rows the binned PDF is what the data determine, not the width itself.
        let truth = gaussian_pdf([6, 6], mean, width, 0.0);
        let l1: f64 = (&d.f - &truth).iter().map(|v| v.abs()).sum();
        assert!(l1 < 2e-3, "L1 {l1}: mean {:?}, width {:?}", g.mean, g.width);
        for (got, want) in g.mean.iter().zip(mean) {
            assert!((got - want).abs() < 1e-3, "mean {:?}, width {:?}", g.mean, g.width);
        }
        assert!((g.width[1] - width[1]).abs() < 0.01 && g.width[0] < 0.15, "width {:?}", g.width);
        let (mut means, mut reported, mut widths, mut width_reported) = (vec![], vec![], vec![], vec![]);
        for draw in 0..40u64 {
            let c = noisy(&c0, 0.01, 1000 + draw);
            let d = deconvolve(a.view(), c.view(), &set).unwrap();
            let e = mean_error(a.view(), c.view(), &[], &d, &set).unwrap().unwrap();
            means.push(pdf_mean(&d.f));
            reported.push(e.residual);
            widths.push(pdf_width(&d.f));
            width_reported.push(e.width.expect("the Gaussian's width error").residual);
        }
        for (what, v, r) in [("mean", &means, &reported), ("width", &widths, &width_reported)] {
            for (k, (sd, rep)) in spread_and_reported(v, r).into_iter().enumerate() {
                eprintln!("Gaussian model, {what}, axis {k}: spread {sd:.4} px, reported {rep:.4} px");
                // Across the rows the Gaussian has no width: its PDF lies on two lines, and
                // the error is held to at least √(e(1 − e)) of the mean's e
                // (`MeanError::bound_two_line_width`), the most a line's neighbourhood
                // moves it, three times what it moves at this offset (0.3 px).
                let most = if what == "width" && k == 0 { 4.0 } else { 1.6 };
                assert!(rep > 0.6 * sd && rep < most * sd, "{what}, axis {k}: reported {rep} against a spread {sd}");
            }
        }
    }
}
