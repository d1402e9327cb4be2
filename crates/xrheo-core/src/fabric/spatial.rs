//! What far-apart patches of one field say of its error: the twist contrast.
//!
//! The per-frame covariance is a model (a Gaussian texture, its spectrum flat over the
//! window's leakage) that under-states grain textures' scatter by 1.4–1.5× (grains' number
//! fluctuations change ‖T‖ over all wavevectors at once; docs/results.md, Fabric). Frames
//! check it from two on ([`super::TimeStatistics`]); one frame can only be checked against
//! itself, by patches that do not overlap. Their differences carry the field's own
//! variation, which the *twist contrast* of four patches at the corners of a square `g`
//! steps on a side removes wherever it is a sum of a function of rows and one of columns
//! (a uniform field, a gradient along any direction, a director turning along one axis):
//!
//! `c = ½ (T_{i,j} − T_{i,j+g} − T_{i+g,j} + T_{i+g,j+g})`, `Var c = ¼ Σ Var T` over the
//! four patches when their errors are independent (patches `g = ⌈w/step⌉` steps apart do
//! not overlap). What remains of a smooth field is its mixed second derivative times
//! `(g·step)²`, which only adds to the scatter: the check errs towards larger error bars.
//! Pooled over every square of the grid and both components, `Σ c² / Σ Var c` is the
//! observed-over-model ratio of the field's variance. It is one ratio, not one along T and
//! one across as the frames give: a square's corners need not share T's direction (a
//! director turning 2°/mm turns T by 58° over a square of 48 px patches at 0.3 mm), and
//! projecting their contrast on the mean's direction mixes the two.

use super::window::PatchGrid;
use ndarray::{Array2, Array3};

/// Squares needed before the twist contrast is used (fewer say too little to scale by).
pub const MIN_TWIST_SQUARES: usize = 4;

/// Patches between the corners of a twist square: the fewest steps at which patches of
/// `grid` do not overlap, `⌈patch/step⌉`.
pub fn twist_gap(grid: &PatchGrid) -> usize {
    grid.patch.div_ceil(grid.step.max(1))
}

/// The observed-over-model variance of a field's `(T_cc, T_cr)` `[rows, columns, 2]` with
/// covariance `(Var T_cc, Var T_cr, Cov)` `[rows, columns, 3]`, from the twist contrasts
/// of every square of patches [`twist_gap`] steps apart whose corners all have a value
/// (`counts` > 0), both components pooled: `Σ c² / Σ Var c` with
/// `c = ½ (T_{i,j} − T_{i,j+g} − T_{i+g,j} + T_{i+g,j+g})` and `Var c = ¼ Σ Var T` over the
/// four corners. Why: one frame has no frames' scatter to check the per-frame model; the
/// contrast removes any field that is a sum of a function of rows and one of columns, so
/// what is left is noise (and, of a smooth field, its mixed second derivative, which only
/// adds to the ratio). `None` when fewer than [`MIN_TWIST_SQUARES`] squares have values or the
/// model's variance is not positive.
pub fn twist_ratio(
    mean: &Array3<f64>,
    covariance: &Array3<f64>,
    counts: &Array2<usize>,
    grid: &PatchGrid,
) -> Option<f64> {
    let g = twist_gap(grid);
    if grid.rows <= g || grid.columns <= g {
        return None;
    }
    let (mut seen, mut model, mut squares) = (0.0f64, 0.0f64, 0usize);
    for i in 0..grid.rows - g {
        for j in 0..grid.columns - g {
            let corners = [(i, j, 1.0), (i, j + g, -1.0), (i + g, j, -1.0), (i + g, j + g, 1.0)];
            let ok = corners.iter().all(|&(a, b, _)| {
                counts[[a, b]] > 0
                    && (0..2).all(|k| mean[[a, b, k]].is_finite())
                    && (0..3).all(|k| covariance[[a, b, k]].is_finite())
            });
            if !ok {
                continue;
            }
            for k in 0..2 {
                let c: f64 = corners.iter().map(|&(a, b, s)| 0.5 * s * mean[[a, b, k]]).sum();
                seen += c * c;
                model += corners.iter().map(|&(a, b, _)| 0.25 * covariance[[a, b, k]]).sum::<f64>();
            }
            squares += 1;
        }
    }
    (squares >= MIN_TWIST_SQUARES && model > 0.0).then(|| seen / model)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: usize, columns: usize) -> PatchGrid {
        PatchGrid { rows, columns, patch: 48, step: 24 }
    }

    #[test]
    fn a_separable_field_leaves_no_twist_and_noise_is_measured_against_its_model() {
        let gr = grid(12, 12);
        assert_eq!(twist_gap(&gr), 2);
        assert_eq!(twist_gap(&PatchGrid { step: 48, ..gr }), 1);
        assert_eq!(twist_gap(&PatchGrid { step: 20, ..gr }), 3);
        // T = f(row) + h(column), far from zero: the contrast is exactly zero.
        let mean = Array3::from_shape_fn((12, 12, 2), |(i, j, k)| {
            if k == 0 { 0.3 + 0.02 * (i as f64).powi(2) + (j as f64).sin() } else { 0.1 * i as f64 - 0.05 * j as f64 }
        });
        let cov = Array3::from_shape_fn((12, 12, 3), |(_, _, k)| if k < 2 { 1e-3 } else { 0.0 });
        let counts = Array2::from_elem((12, 12), 1);
        let r = twist_ratio(&mean, &cov, &counts, &gr).unwrap();
        assert!(r.abs() < 1e-20, "{r}");
        // Independent noise of variance 2σ² on a model of σ²: the ratio reads 2.
        let draws = crate::fabric::field::standard_normal_pairs(80 * 80);
        let gr = grid(80, 80);
        let sigma2 = 1e-3f64;
        let noisy = Array3::from_shape_fn((80, 80, 2), |(i, j, k)| {
            (if k == 0 { 0.4 + 0.001 * i as f64 } else { 0.2 }) + (2.0 * sigma2).sqrt() * draws[80 * i + j][k]
        });
        let cov = Array3::from_shape_fn((80, 80, 3), |(_, _, k)| if k < 2 { sigma2 } else { 0.0 });
        let counts = Array2::from_elem((80, 80), 1);
        let r = twist_ratio(&noisy, &cov, &counts, &gr).unwrap();
        assert!((r - 2.0).abs() < 0.1, "{r}");
        // Too small a grid: none. A 4×4 grid holds exactly the 4 squares needed; a patch
        // without a value leaves out the square it is a corner of, and then there are too few.
        assert!(twist_ratio(&noisy, &cov, &Array2::from_elem((2, 2), 1), &grid(2, 2)).is_none());
        let mut counts = Array2::from_elem((4, 4), 1);
        assert!(twist_ratio(&noisy, &cov, &counts, &grid(4, 4)).is_some());
        counts[[0, 0]] = 0;
        assert!(twist_ratio(&noisy, &cov, &counts, &grid(4, 4)).is_none());
    }
}
