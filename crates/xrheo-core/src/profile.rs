//! Cylindrical profiles of a velocity field, the thesis' comparison of rheography with
//! coarse-grained DEM (eqs. 4.9–4.11, Figs. 4.14–4.17 and 5.12).
//!
//! About an axis (Z for a mixer) through `center`, with θ measured from the first in-plane
//! axis towards the second (Z → (X, Y), X → (Y, Z), Y → (Z, X)) and `(u₁, u₂, u_a)` the
//! velocity along (first, second, axis):
//! `v_r = u₁ cos θ + u₂ sin θ` (4.9), `v_θ = −u₁ sin θ + u₂ cos θ` (4.10), `v_z = u_a` (4.11).
//!
//! At each height (a grid plane normal to the axis) the cells inside the radius R are
//! averaged circumferentially in bins of r/R. The best-fit line `v_θ = m·r + b` over those
//! cells gives `m`, an angular speed (1/s). Normalised by the rigid-body speed at the wall
//! (ω R), the rigid-body profile has slope 1, so `m/ω` is the ratio of the measured slope
//! to the rigid-body one (the thesis' m / m_RBM). The axial component gets its mean,
//! standard deviation and histogram (Fig. 5.12).

use crate::error::{Error, Result};
use crate::field::ImageData;
use crate::geom::Axis;
use serde::{Deserialize, Serialize};

/// What to profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSettings {
    /// The cylinder's axis.
    pub axis: Axis,
    /// The axis' position in the plane normal to it (first, second in-plane coordinate).
    pub center: [f64; 2],
    /// The radius R.
    pub radius: f64,
    /// Radial bins over [0, R].
    pub bins: usize,
    /// Rigid-body angular speed ω (rad/s) for the slope ratio, if known.
    pub omega: Option<f64>,
    /// Bins of the axial-velocity histogram.
    pub histogram_bins: usize,
}

impl ProfileSettings {
    /// A profile about Z through `center` with radius `radius`, 10 radial bins, 20
    /// histogram bins, no rigid-body speed.
    pub fn about_z(center: [f64; 2], radius: f64) -> Self {
        ProfileSettings { axis: Axis::Z, center, radius, bins: 10, omega: None, histogram_bins: 20 }
    }
}

/// One radial bin at one height: circumferential means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadialBin {
    /// Bin centre, r/R.
    pub r_over_r: f64,
    /// Mean r/R of the cells in the bin (what the means below belong to).
    pub r_mean: f64,
    /// Cells averaged.
    pub cells: usize,
    /// Mean radial velocity.
    pub v_r: f64,
    /// Mean tangential velocity.
    pub v_theta: f64,
    /// Mean axial velocity.
    pub v_z: f64,
}

/// The profile at one height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeightProfile {
    /// Coordinate along the axis.
    pub height: f64,
    /// Cells inside R with a finite velocity.
    pub cells: usize,
    /// Radial bins (NaN means where a bin has no cell).
    pub bins: Vec<RadialBin>,
    /// Best-fit slope m of v_θ against r (1/s).
    pub slope: f64,
    /// Best-fit intercept b of v_θ (length/s).
    pub intercept: f64,
    /// `m/ω`: the measured slope over the rigid-body slope, when ω was given.
    pub slope_ratio: Option<f64>,
    /// Mean of v_z over the cells.
    pub v_z_mean: f64,
    /// Standard deviation of v_z over the cells.
    pub v_z_std: f64,
    /// Histogram of v_z: bin edges (`histogram_bins + 1`) and counts.
    pub v_z_edges: Vec<f64>,
    /// Counts per histogram bin.
    pub v_z_counts: Vec<usize>,
}

/// Profiles of the 3-component array `array` of `field` at the grid planes nearest to
/// `heights` (every plane when `None`).
///
/// # Errors
/// [`Error::Invalid`] for a missing or non-vector array, bad settings, or a height
/// outside the field.
pub fn profiles(
    field: &ImageData,
    array: &str,
    set: &ProfileSettings,
    heights: Option<&[f64]>,
) -> Result<Vec<HeightProfile>> {
    field.validate()?;
    let data = field.array(array).ok_or_else(|| {
        Error::invalid(
            "array",
            format!(
                "no array `{array}` in the field (it has {})",
                field.arrays.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    if data.components != 3 {
        return Err(Error::invalid("array", format!("`{array}` has {} components, expected 3", data.components)));
    }
    if !(set.radius.is_finite() && set.radius > 0.0) || set.bins == 0 || set.histogram_bins == 0 {
        return Err(Error::invalid("profile", "expected a positive radius and at least one bin"));
    }
    let a = set.axis.index();
    let (e1, e2) = ((a + 1) % 3, (a + 2) % 3);
    let n = field.dims;
    let coord = |ax: usize, i: usize| field.origin[ax] + i as f64 * field.spacing[ax];
    let planes: Vec<usize> = match heights {
        None => (0..n[a]).collect(),
        Some(hs) => hs
            .iter()
            .map(|&h| {
                let i = ((h - field.origin[a]) / field.spacing[a]).round();
                if !(h.is_finite() && i >= 0.0 && (i as usize) < n[a]) {
                    Err(Error::invalid(
                        "heights",
                        format!("{h} lies outside the field ({} … {})", coord(a, 0), coord(a, n[a] - 1)),
                    ))
                } else {
                    Ok(i as usize)
                }
            })
            .collect::<Result<_>>()?,
    };
    let mut out = Vec::new();
    for plane in planes {
        let mut cells = Vec::new();
        let mut idx = [0usize; 3];
        idx[a] = plane;
        for i in 0..n[e1] {
            for j in 0..n[e2] {
                idx[e1] = i;
                idx[e2] = j;
                let p = idx[0] + n[0] * (idx[1] + n[1] * idx[2]);
                let u = [data.values[3 * p + e1], data.values[3 * p + e2], data.values[3 * p + a]];
                let (x, y) = (coord(e1, i) - set.center[0], coord(e2, j) - set.center[1]);
                let r = x.hypot(y);
                if r <= set.radius && u.iter().all(|v| v.is_finite()) {
                    let th = y.atan2(x);
                    let (s, c) = th.sin_cos();
                    cells.push((r, u[0] * c + u[1] * s, -u[0] * s + u[1] * c, u[2]));
                }
            }
        }
        out.push(height_profile(coord(a, plane), &cells, set));
    }
    Ok(out)
}

/// One cell of a plane: `(r, v_r, v_θ, v_z)`.
type Cell = (f64, f64, f64, f64);

/// Bins, fit and histogram of one plane's cells.
fn height_profile(height: f64, cells: &[Cell], set: &ProfileSettings) -> HeightProfile {
    let nb = set.bins;
    let mut acc = vec![(0usize, 0.0, 0.0, 0.0, 0.0); nb];
    for &(r, vr, vt, vz) in cells {
        let b = ((r / set.radius * nb as f64) as usize).min(nb - 1);
        acc[b].0 += 1;
        acc[b].1 += vr;
        acc[b].2 += vt;
        acc[b].3 += vz;
        acc[b].4 += r / set.radius;
    }
    let bins = acc
        .iter()
        .enumerate()
        .map(|(b, &(k, vr, vt, vz, r))| {
            let m = |s: f64| if k > 0 { s / k as f64 } else { f64::NAN };
            RadialBin {
                r_over_r: (b as f64 + 0.5) / nb as f64,
                r_mean: m(r),
                cells: k,
                v_r: m(vr),
                v_theta: m(vt),
                v_z: m(vz),
            }
        })
        .collect();
    let n = cells.len() as f64;
    let mean = |f: &dyn Fn(&Cell) -> f64| cells.iter().map(f).sum::<f64>() / n;
    let (mr, mt, mz) = (mean(&|c| c.0), mean(&|c| c.2), mean(&|c| c.3));
    let sxx: f64 = cells.iter().map(|c| (c.0 - mr).powi(2)).sum();
    let sxy: f64 = cells.iter().map(|c| (c.0 - mr) * (c.2 - mt)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    let std = (cells.iter().map(|c| (c.3 - mz).powi(2)).sum::<f64>() / n).sqrt();
    let (lo, hi) = cells.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.3), b.max(c.3)));
    let (lo, hi) = if lo < hi { (lo, hi) } else { (lo - 0.5, lo + 0.5) };
    let hb = set.histogram_bins;
    let edges: Vec<f64> = (0..=hb).map(|i| lo + (hi - lo) * i as f64 / hb as f64).collect();
    let mut counts = vec![0; hb];
    for c in cells {
        counts[(((c.3 - lo) / (hi - lo) * hb as f64) as usize).min(hb - 1)] += 1;
    }
    HeightProfile {
        height,
        cells: cells.len(),
        bins,
        slope,
        intercept: mt - slope * mr,
        slope_ratio: set.omega.map(|w| slope / w),
        v_z_mean: mz,
        v_z_std: std,
        v_z_edges: if cells.is_empty() { Vec::new() } else { edges },
        v_z_counts: if cells.is_empty() { Vec::new() } else { counts },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::field_image;
    use crate::geom::Grid;
    use crate::synthetic::{Flow, SceneSpec, truth_field};

    fn grid(n: usize) -> Grid {
        Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [n, n, 5] }
    }

    #[test]
    fn rigid_rotation_has_slope_ratio_one() {
        let scene = SceneSpec {
            flows: vec![Flow::Rotation { omega: 0.4, center: [0.0, 0.0] }],
            ..SceneSpec::chapter3(0.0, 0.0)
        };
        let g = grid(41);
        let img = field_image(&g, vec![("velocity", &truth_field(&scene, &g, Some(&scene.container.mask())))]);
        let set = ProfileSettings { omega: Some(0.4), ..ProfileSettings::about_z([0.0, 0.0], 50.0) };
        let ps = profiles(&img, "velocity", &set, Some(&[50.0, 90.0])).unwrap();
        assert_eq!(ps.len(), 2);
        for p in &ps {
            let ratio = p.slope_ratio.unwrap();
            assert!((ratio - 1.0).abs() < 0.005, "slope ratio {ratio}");
            assert!(p.intercept.abs() < 1e-9 && p.bins.iter().all(|b| b.v_r.abs() < 1e-9));
            let last = p.bins.last().unwrap();
            assert!((last.v_theta - 0.4 * 50.0 * last.r_mean).abs() < 1e-9, "{last:?}");
        }
    }

    #[test]
    fn antisymmetric_flow_has_no_swirl_and_the_analytic_axial_spread() {
        // U_z = U (r/R) sin 2(θ − φ0): mean 0, and over the disc E[U_z²] = U² E[(r/R)²] E[sin²] = U²/4.
        let u = 10.0;
        let scene = SceneSpec::chapter3(30.0, u);
        let g = grid(81);
        let img = field_image(&g, vec![("velocity", &truth_field(&scene, &g, Some(&scene.container.mask())))]);
        let ps = profiles(&img, "velocity", &ProfileSettings::about_z([0.0, 0.0], 50.0), None).unwrap();
        assert_eq!(ps.len(), 5);
        for p in &ps {
            assert!(p.bins.iter().all(|b| b.v_theta.abs() < 1e-9 && b.v_r.abs() < 1e-9));
            assert!(p.v_z_mean.abs() < 0.02 * u, "mean {}", p.v_z_mean);
            assert!((p.v_z_std / (u / 2.0) - 1.0).abs() < 0.02, "std {} vs {}", p.v_z_std, u / 2.0);
            assert_eq!(p.v_z_counts.iter().sum::<usize>(), p.cells);
        }
    }

    #[test]
    fn bad_requests_are_named() {
        let g = grid(5);
        let img = field_image(&g, vec![("velocity", &ndarray::Array4::zeros((5, 5, 5, 3)))]);
        let set = ProfileSettings::about_z([0.0, 0.0], 50.0);
        assert!(profiles(&img, "speed", &set, None).unwrap_err().to_string().contains("no array `speed`"));
        assert!(profiles(&img, "velocity", &set, Some(&[500.0])).unwrap_err().to_string().contains("outside"));
    }
}
