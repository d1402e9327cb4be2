//! The one-point model: a rigid, sub-pixel displacement `f = δ(d)`, spread bilinearly over
//! the four support points around `d` (so that its mean is exactly `d`), fitted to the same
//! problem as the full PDF: `min_d ‖C − A * δ(d)‖²`.
//!
//! Why ("model no more than a scene needs"): where a window moves as one body the PDF is a
//! point, and the regularised fit of eq. 3.12 spreads its mass over neighbouring shifts
//! and onto the largest ones, where the residual's noise sits, which pulls the mean
//! towards zero (a public PIV pair: 4.46 px where the peer's correlation peak reads
//! 5.29 px). Two parameters instead of (2M+1)²: no regulariser, no edge, no pull.

use super::problem::Problem;
use ndarray::Array2;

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

/// `‖K f − c‖²` for a sparse `f` (direct: four shifted copies of A).
fn sparse_residual(p: &Problem, pts: &[(usize, usize, f64)]) -> f64 {
    let mut rr = 0.0;
    for ((u, v), &cv) in p.c.indexed_iter() {
        let mut acc = 0.0;
        for &(i, j, w) in pts {
            if let (Some(a), Some(b)) = (p.tap(0, u, i), p.tap(1, v, j)) {
                acc += w * p.a[[a, b]];
            }
        }
        rr += (acc - cv) * (acc - cv);
    }
    rr
}

/// The rigid fit started from `start` (pixels from the support's centre, e.g. C's highest
/// point): `(d, ‖C − A * δ(d)‖²)`, by golden sections along each axis in turn within
/// ±1.5 px of the start.
pub(super) fn fit(p: &Problem, start: [f64; 2]) -> ([f64; 2], f64) {
    let cost = |d: [f64; 2]| sparse_residual(p, &bilinear(p.m, d));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut d = start;
    for _ in 0..ROUNDS {
        for k in 0..2 {
            if p.m[k] == 0 {
                d[k] = 0.0;
                continue;
            }
            let lim = p.m[k] as f64;
            let (mut lo, mut hi) = ((start[k] - 1.5).max(-lim), (start[k] + 1.5).min(lim));
            let at = |x: f64, d: [f64; 2]| {
                let mut e = d;
                e[k] = x;
                cost(e)
            };
            let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
            let (mut f1, mut f2) = (at(x1, d), at(x2, d));
            for _ in 0..STEPS {
                if f1 <= f2 {
                    hi = x2;
                    (x2, f2) = (x1, f1);
                    x1 = hi - g * (hi - lo);
                    f1 = at(x1, d);
                } else {
                    lo = x1;
                    (x1, f1) = (x2, f2);
                    x2 = lo + g * (hi - lo);
                    f2 = at(x2, d);
                }
            }
            d[k] = if f1 <= f2 { x1 } else { x2 };
        }
    }
    (d, cost(d))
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
