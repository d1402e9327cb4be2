//! The one-point model: a rigid, sub-pixel displacement `f = δ(d)`, spread bilinearly over
//! the four support points around `d` (so that its mean is exactly `d`), fitted to the same
//! problem as the full PDF: `min_d ‖C − A * δ(d)‖²`.
//!
//! Why ("model no more than a scene needs"): where a window moves as one body the PDF is a
//! point, and the regularised fit of eq. 3.12 spreads its mass over neighbouring shifts
//! and onto the largest ones, where the residual's noise sits, which pulls the mean
//! towards zero (a public PIV pair: 4.46 px where the peer's correlation peak reads
//! 5.29 px). Two parameters instead of (2M+1)²: no regulariser, no edge, no pull.
//!
//! The fit weighs only the shifts around C's highest point, within the half-maximum
//! extent of A's peak and [`REACH`] px more ([`peak_region`]). Why: at a shift far from the
//! window's displacement, C correlates the window with texture around it, which moves
//! otherwise wherever the flow has a gradient, so the shifts of the whole search region
//! pull the point towards its surroundings' motion, more the wider the region. Measured
//! with the defaults on one pair and 32 px windows against OpenPIV's Gaussian peak on the
//! same blocks, median |difference| along the rows / the columns, whole region → peak
//! region: OpenPIV's `test1` (5 px down the rows) 0.258 / 0.082 → 0.101 / 0.073 px at
//! S = 18 px, where the whole region read 0.234, 0.276 and 0.317 px along the rows at
//! S = 16, 20 and 24 px and the peak region 0.101 px at 16; `test2` (7 px along the
//! columns) 0.112 / 0.088 → 0.082 / 0.089 px; `test4` 0.047 / 0.044 → 0.045 / 0.044 px. A
//! real radiograph moved rigidly by known steps (no gradient), the first pair's worst
//! error over 9 windows at three steps: 0.126 / 0.066 / 0.095 → 0.108 / 0.067 / 0.081 px.
//! [`REACH`] = 1 px measured alike on the PIV pairs, and on the radiograph its worst over
//! the three steps was 0.110 px against 0.108 px.

use super::problem::{Problem, half_width};
use ndarray::Array2;
use std::ops::RangeInclusive;

/// Pixels beyond the half-maximum extent of A's peak, per axis, that the fit weighs around
/// C's highest point ([`peak_region`]); see the module's text for 1 px against 2 px.
pub(super) const REACH: usize = 2;

/// C's highest point within the support, pixels from the support's centre: where the fit
/// starts and [`peak_region`] is centred (C = A * δ(d) peaks at d, A at zero shift).
pub(super) fn start(p: &Problem) -> [f64; 2] {
    let (h, w) = p.c.dim();
    let (s, m) = ([h / 2, w / 2], p.m);
    let (mut best, mut at) = (f64::NEG_INFINITY, [0.0; 2]);
    for i in s[0] - m[0]..=s[0] + m[0] {
        for j in s[1] - m[1]..=s[1] + m[1] {
            if p.c[[i, j]] > best {
                best = p.c[[i, j]];
                at = [i as f64 - s[0] as f64, j as f64 - s[1] as f64];
            }
        }
    }
    at
}

/// The indices of `p.c` per axis that the one-point fit weighs: within the half-maximum
/// extent of A's peak plus [`REACH`] of `centre` (whole pixels from the centre shift).
pub(super) fn peak_region(p: &Problem, centre: [f64; 2]) -> [RangeInclusive<usize>; 2] {
    let extent = half_width(p.a.view(), (p.a.nrows() / 2, p.a.ncols() / 2));
    let dim = [p.c.nrows(), p.c.ncols()];
    std::array::from_fn(|k| {
        let at = (dim[k] / 2) as isize + centre[k].round() as isize;
        let r = (extent[k] + REACH) as isize;
        (at - r).max(0) as usize..=((at + r).max(0) as usize).min(dim[k] - 1)
    })
}

/// Golden-section steps per axis and round (the ±1.5 px bracket shrinks to 3 × 0.618²⁰ ≈
/// 2e-4 px), and rounds over the two axes.
const STEPS: usize = 20;
const ROUNDS: usize = 3;

/// The four support points `(row, column, weight)` of `δ(d)`, `d` in pixels from the
/// support's centre, clamped into the support.
pub(super) fn bilinear(m: [usize; 2], d: [f64; 2]) -> Vec<(usize, usize, f64)> {
    let axis = |k: usize| {
        let x = (d[k] + m[k] as f64).clamp(0.0, 2.0 * m[k] as f64);
        let i = (x.floor() as usize).min(2 * m[k]);
        let t = x - i as f64;
        if i == 2 * m[k] || t == 0.0 { [(i, 1.0), (i, 0.0)] } else { [(i, 1.0 - t), (i + 1, t)] }
    };
    let (r, c) = (axis(0), axis(1));
    let mut out = Vec::with_capacity(4);
    for &(i, wi) in &r {
        for &(j, wj) in &c {
            if wi * wj > 0.0 {
                out.push((i, j, wi * wj));
            }
        }
    }
    out
}

/// `‖K f − c‖²` for a sparse `f` (direct: four shifted copies of A) over the shifts of
/// `region` (indices of `p.c` per axis: [`peak_region`], or [`all_shifts`]).
pub(super) fn sparse_residual(
    p: &Problem,
    pts: &[(usize, usize, f64)],
    [rows, cols]: &[RangeInclusive<usize>; 2],
) -> f64 {
    let mut rr = 0.0;
    for u in rows.clone() {
        for v in cols.clone() {
            let cv = p.c[[u, v]];
            let mut acc = 0.0;
            for &(i, j, w) in pts {
                if let (Some(a), Some(b)) = (p.tap(0, u, i), p.tap(1, v, j)) {
                    acc += w * p.a[[a, b]];
                }
            }
            rr += (acc - cv) * (acc - cv);
        }
    }
    rr
}

/// Every fitted shift of `p.c`, as a region of [`sparse_residual`].
fn all_shifts(p: &Problem) -> [RangeInclusive<usize>; 2] {
    [0..=p.c.nrows() - 1, 0..=p.c.ncols() - 1]
}

/// The rigid fit started from `start` (pixels from the support's centre, C's highest
/// point): `d` minimising `‖C − A * δ(d)‖²` over the [`peak_region`] around the start, by
/// golden sections along each axis in turn within ±1.5 px of it; and that residual over
/// all the fitted shifts.
pub(super) fn fit(p: &Problem, start: [f64; 2]) -> ([f64; 2], f64) {
    let region = peak_region(p, start);
    let cost = |d: [f64; 2]| sparse_residual(p, &bilinear(p.m, d), &region);
    let mut d = start;
    for _ in 0..ROUNDS {
        for k in 0..2 {
            if p.m[k] == 0 {
                d[k] = 0.0;
                continue;
            }
            let lim = p.m[k] as f64;
            let (lo, hi) = ((start[k] - 1.5).max(-lim), (start[k] + 1.5).min(lim));
            let at = |x: f64, d: [f64; 2]| {
                let mut e = d;
                e[k] = x;
                cost(e)
            };
            d[k] = golden(lo, hi, STEPS, |x| at(x, d)).0;
        }
    }
    (d, sparse_residual(p, &bilinear(p.m, d), &all_shifts(p)))
}

/// The least of `f` on `[lo, hi]` by `steps` golden sections: where it is found, and its
/// value.
pub(super) fn golden(mut lo: f64, mut hi: f64, steps: usize, mut f: impl FnMut(f64) -> f64) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..steps {
        if f1 <= f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 <= f2 { (x1, f1) } else { (x2, f2) }
}

/// `δ(d)` on the support as an array.
pub(super) fn point_pdf(m: [usize; 2], d: [f64; 2]) -> Array2<f64> {
    let mut f = Array2::zeros((2 * m[0] + 1, 2 * m[1] + 1));
    for (i, j, w) in bilinear(m, d) {
        f[[i, j]] += w;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bilinear_point_has_unit_mass_and_its_mean_at_d() {
        for d in [[0.3, -1.7], [2.0, 0.0], [-2.0, 1.999], [5.0, -9.0]] {
            let f = point_pdf([2, 2], d);
            let mass: f64 = f.sum();
            let mean: [f64; 2] = std::array::from_fn(|k| {
                f.indexed_iter().map(|(ij, v)| ([ij.0, ij.1][k] as f64 - 2.0) * v).sum::<f64>()
            });
            assert!((mass - 1.0).abs() < 1e-12, "{d:?}: mass {mass}");
            for k in 0..2 {
                assert!((mean[k] - d[k].clamp(-2.0, 2.0)).abs() < 1e-12, "{d:?}: mean {mean:?}");
            }
        }
    }
}
