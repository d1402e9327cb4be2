//! A view's per-window sampling errors: the blocks' growth over the view
//! ([`blocking`]), and each window's residual and blocks' estimates combined, the blocks'
//! moderated by the view's other windows ([`sampling_errors`], [`width_errors`]).
//!
//! Why a module of its own: one run and the join of a run's shards
//! ([`super::table::ViewTable::join`]) compute them alike, over all of a view's windows.

use crate::deconvolve::{MeanError, MomentError, Prior};
use serde::{Deserialize, Serialize};

/// How a view's blocks' error of the means grows with the block length, per image axis
/// (rows, columns): Flyvbjerg–Petersen blocking, observable by observable.
///
/// Why per axis: what pairs close in time share moves the two components of a mean
/// unequally. On the 44-frame streamed shear and rotation (seeds 1–10, default support)
/// the growth across the motion exceeded the pooled one in 14 of 20 views (up to 1.91
/// against 1.16), and one growth for both axes left the errors across the motion 85.6–91.1 %
/// within twice their bars, per axis 91.1–92.2 % (docs/results.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Blocking {
    /// Per block length, shortest first ([`MeanError::blocks`]), the RMS of the blocks'
    /// error along (rows, columns) over the windows with a support wider than one pixel on
    /// that axis.
    pub rms: Vec<[f64; 2]>,
    /// Per axis the largest ratio of `rms` to its first entry, at least 1 (1 on an axis
    /// without error).
    pub growth: [f64; 2],
}

impl Blocking {
    /// The growth of the axis whose shortest blocks' error is the larger: where the view's
    /// error lies. Why not the larger growth: an axis whose errors are negligible (no motion
    /// along it, no noise) grows by a ratio of near-zero figures (1.94 across a clean rigid
    /// film moving 2 px a frame, whose means are exact to 0.15 px).
    pub fn dominant(&self) -> f64 {
        let first = self.rms.first().copied().unwrap_or([0.0; 2]);
        if first[1] > first[0] { self.growth[1] } else { self.growth[0] }
    }
}

/// The growth per axis of an optional [`Blocking`], 1 without one.
pub fn growth_of(b: Option<&Blocking>) -> [f64; 2] {
    b.map_or([1.0; 2], |b| b.growth)
}

/// [`super::velocimetry::ViewDeconvolution::blocking`] from the windows' estimates and their
/// supports (half widths along rows, columns).
pub fn blocking(errors: &[Option<MeanError>], supports: &[Option<[usize; 2]>]) -> Option<Blocking> {
    let levels = errors.iter().flatten().map(|e| e.blocks.len()).max().filter(|&l| l > 0)?;
    let rms: Vec<[f64; 2]> = (0..levels)
        .map(|l| {
            std::array::from_fn(|k| {
                let (mut sum, mut n) = (0.0, 0usize);
                for (e, m) in errors.iter().zip(supports) {
                    if let (Some(e), Some(m)) = (e, m)
                        && let Some(b) = e.blocks.get(l)
                        && m[k] > 0
                    {
                        sum += b[k] * b[k];
                        n += 1;
                    }
                }
                (sum / n.max(1) as f64).sqrt()
            })
        })
        .collect();
    let growth = std::array::from_fn(|k| {
        if rms[0][k] > 0.0 { rms.iter().fold(1.0f64, |g, v| g.max(v[k] / rms[0][k])) } else { 1.0 }
    });
    Some(Blocking { rms, growth })
}

/// [`super::velocimetry::ViewDeconvolution::sampling_error`] from the windows' estimates and the view's
/// blocking `growth` per axis: per axis the larger of the residual's error and the shortest
/// blocks' error, moderated by the view's other windows ([`Prior`]), times that axis'
/// growth. Each is a lower bound under its own blind spot. Where the full PDF's distance
/// to the Gaussian model was measured ([`MeanError::model`]) the error is at least that
/// distance: within the noise it says nothing more, beyond it it bounds what the
/// constraint `f ≥ 0` moved. (Added in quadrature instead, it read the 201-frame
/// streamed shear's error 2.0× over, against 1.8× without it.)
pub fn sampling_errors(errors: &[Option<MeanError>], growth: [f64; 2]) -> Vec<Option<[f64; 2]>> {
    combined(&errors.iter().map(|e| e.as_ref().map(MeanError::moment)).collect::<Vec<_>>(), growth)
}

/// The sampling error of each window's width (standard deviation, px per lag along rows,
/// columns) from its estimates ([`MeanError::width`]) and the view's blocking `growth` of
/// the mean, combined as [`sampling_errors`]; `None` where there is none (the one-point
/// model's width is not fitted).
pub fn width_errors(errors: &[Option<MeanError>], growth: [f64; 2]) -> Vec<Option<[f64; 2]>> {
    combined(&errors.iter().map(|e| e.as_ref().and_then(|e| e.width.clone())).collect::<Vec<_>>(), growth)
}

/// Per window and axis `max(residual, growth · s̃, model)`, `s̃` the shortest blocks' error
/// moderated by a prior fitted, axis by axis, to the windows with the most block levels.
fn combined(moments: &[Option<MomentError>], growth: [f64; 2]) -> Vec<Option<[f64; 2]>> {
    let levels = moments.iter().flatten().map(|m| m.blocks.len()).max().unwrap_or(0);
    let priors: [Option<Prior>; 2] = std::array::from_fn(|k| {
        let fitted = moments.iter().flatten().filter(|m| m.blocks.len() == levels);
        let s2: Vec<f64> = fitted.clone().map(|m| m.shortest()[k].powi(2)).collect();
        Prior::fit(&s2, fitted.map(MomentError::dof).next().unwrap_or(0.0))
    });
    moments
        .iter()
        .map(|m| {
            m.as_ref().map(|m| {
                std::array::from_fn(|k| {
                    let own = m.shortest()[k];
                    let blocks = match priors[k] {
                        Some(p) if own > 0.0 => p.moderate(own * own, m.dof()).sqrt(),
                        _ => own,
                    };
                    let sampled = m.residual[k].max(growth[k] * blocks);
                    m.model.map_or(sampled, |d| sampled.max(d[k]))
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate(residual: f64, shortest: f64) -> Option<MeanError> {
        let blocks = vec![[shortest, shortest], [shortest * 1.2; 2], [shortest * 1.3; 2]];
        Some(MeanError { residual: [residual; 2], blocks, width: None, model: None })
    }

    /// Windows of one view whose blocks' errors scatter about one level take errors close
    /// to it (the low ones raised, the high ones lowered); windows at levels a hundred
    /// times apart keep nearly their own; the residual's error and the growth still set a
    /// floor and a scale, and an axis of one support point (no blocks' error) stays 0.
    #[test]
    fn the_blocks_errors_are_moderated_by_the_views_windows() {
        let alike: Vec<_> = [0.07, 0.1, 0.13, 0.09, 0.11, 0.1, 0.12, 0.08].iter().map(|&b| estimate(0.0, b)).collect();
        let e = sampling_errors(&alike, [1.0; 2]);
        let spread = |v: &[Option<[f64; 2]>]| {
            let x: Vec<f64> = v.iter().flatten().map(|e| e[1]).collect();
            x.iter().cloned().fold(0.0, f64::max) / x.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        assert!(spread(&e) < 13.0 / 7.0 * 0.9, "{e:?}");
        let unlike: Vec<_> = [0.001, 0.1, 0.0012, 0.09, 0.0009, 0.11].iter().map(|&b| estimate(0.0, b)).collect();
        let u = sampling_errors(&unlike, [1.0; 2]);
        for (w, e) in unlike.iter().zip(&u) {
            let own = w.as_ref().unwrap().blocks[0][1];
            let got = e.unwrap()[1];
            assert!(got / own > 0.5 && got / own < 3.0, "{own} → {got}");
        }
        let floor = sampling_errors(&[estimate(0.5, 0.1), estimate(0.0, 0.1), estimate(0.0, 0.1)], [2.0; 2]);
        // Three equal estimates scatter less than seven degrees of freedom would: each
        // takes the prior's level, their own corrected for the mean log of a χ² variance
        // being low (`exp(−(ψ(7/2) − ln(7/2))/2)` = 1.078 times it), times the growth.
        assert!((floor[0].unwrap()[0] - 0.5).abs() < 1e-12, "{floor:?}");
        assert!((floor[1].unwrap()[0] / (2.0 * 0.1) - 1.0776).abs() < 1e-3, "{floor:?}");
        let mut one_row = estimate(0.0, 0.1);
        one_row.as_mut().unwrap().blocks.iter_mut().for_each(|b| b[0] = 0.0);
        let rows = sampling_errors(&[one_row, estimate(0.0, 0.1), estimate(0.0, 0.2)], [1.0; 2]);
        assert_eq!(rows[0].unwrap()[0], 0.0);
        assert_eq!(sampling_errors(&[None, estimate(0.0, 0.1)], [1.0; 2])[0], None);
    }

    /// The full PDF's distance to the Gaussian is a floor of its error, not added to it:
    /// where it is below the noise's estimate the error is that estimate.
    #[test]
    fn the_distance_to_the_gaussian_is_the_errors_floor() {
        let with = |model: [f64; 2]| estimate(0.2, 0.0).map(|e| MeanError { model: Some(model), ..e });
        let e = sampling_errors(&[with([0.5, 0.1]), estimate(0.2, 0.0)], [1.0; 2]);
        assert_eq!(e[0], Some([0.5, 0.2]));
        assert_eq!(e[1], Some([0.2, 0.2]));
    }

    /// Each axis grows by its own blocks' errors: rows that double with the block length
    /// and columns that stay put give growths 2 and 1; a window with one support point
    /// along the rows leaves the rows' RMS alone, and the axis' growth scales that axis'
    /// errors only; the view's warning takes the growth of the axis with the larger errors.
    #[test]
    fn each_axis_grows_by_its_own_blocks() {
        let e = |b: [f64; 2]| {
            Some(MeanError { residual: [0.0; 2], blocks: vec![b, [2.0 * b[0], b[1]]], width: None, model: None })
        };
        let errors = [e([0.1, 0.1]), e([0.1, 0.1]), e([5.0, 0.1])];
        let b = blocking(&errors, &[Some([3, 3]), Some([3, 3]), Some([0, 3])]).unwrap();
        assert_eq!(b.growth, [2.0, 1.0]);
        assert!((b.rms[0][0] - 0.1).abs() < 1e-12 && (b.rms[1][0] - 0.2).abs() < 1e-12, "{b:?}");
        // The warning's growth is the axis' with the larger errors.
        let quiet_rows = Blocking { rms: vec![[0.001, 0.1], [0.002, 0.1]], growth: [2.0, 1.0] };
        assert_eq!(quiet_rows.dominant(), 1.0);
        assert_eq!(Blocking { rms: vec![[0.2, 0.1], [0.4, 0.1]], ..quiet_rows }.dominant(), 2.0);
        let s = sampling_errors(&errors[..2], b.growth);
        assert!((s[0].unwrap()[0] - 2.0 * s[0].unwrap()[1]).abs() < 1e-12, "{s:?}");
        assert_eq!(growth_of(None), [1.0; 2]);
    }
}
