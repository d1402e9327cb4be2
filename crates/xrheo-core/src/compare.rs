//! Cell-by-cell comparison of two fields on one grid (rheography against coarse-grained
//! DEM, a run against a reference): the difference field and its statistics.

use crate::error::{Error, Result};
use crate::field::{DataArray, ImageData};
use serde::{Deserialize, Serialize};

/// Statistics of one z-slice of the difference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceStats {
    /// z coordinate of the slice.
    pub z: f64,
    /// Points where both fields are finite.
    pub cells: usize,
    /// RMS of the difference's magnitude.
    pub rms: f64,
    /// Mean absolute difference (per component, averaged).
    pub mean_abs: f64,
}

/// How two fields differ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The array compared.
    pub array: String,
    /// Its components.
    pub components: usize,
    /// Points where both fields are finite (the others are left out and stay NaN).
    pub cells: usize,
    /// Points of the grid.
    pub points: usize,
    /// RMS of the difference's magnitude over the cells: `√(mean |a − b|²)`.
    pub rms: f64,
    /// Mean absolute difference, over cells and components.
    pub mean_abs: f64,
    /// Mean difference `a − b` per component (a uniform offset shows here).
    pub mean: Vec<f64>,
    /// Pearson correlation of a and b over all finite components.
    pub correlation: f64,
    /// Per z-slice statistics.
    pub slices: Vec<SliceStats>,
}

/// Compares array `name` of `a` and `b`; returns the statistics and the difference field
/// (`difference` = a − b and `abs_difference` = |a − b|, NaN where either is undetermined).
///
/// # Errors
/// [`Error::Invalid`] when the grids differ (dimensions, origin or spacing beyond a part
/// in 10⁹ of the extent), or the array is missing or of different components.
pub fn compare(a: &ImageData, b: &ImageData, name: &str) -> Result<(Comparison, ImageData)> {
    a.validate()?;
    b.validate()?;
    let tol = 1e-9 * (0..3).map(|i| a.spacing[i] * a.dims[i] as f64).fold(1.0, f64::max);
    let close = |x: &[f64; 3], y: &[f64; 3]| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol);
    if a.dims != b.dims || !close(&a.origin, &b.origin) || !close(&a.spacing, &b.spacing) {
        return Err(Error::invalid(
            "compare",
            format!(
                "the grids differ: dims {:?} vs {:?}, origin {:?} vs {:?}, spacing {:?} vs {:?}",
                a.dims, b.dims, a.origin, b.origin, a.spacing, b.spacing
            ),
        ));
    }
    let get = |f: &'_ ImageData, which: &str| -> Result<DataArray> {
        f.array(name).cloned().ok_or_else(|| {
            Error::invalid(
                "--array",
                format!(
                    "the {which} field has no array `{name}` (it has {})",
                    f.arrays.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
            )
        })
    };
    let (da, db) = (get(a, "first")?, get(b, "second")?);
    if da.components != db.components {
        return Err(Error::invalid(
            "--array",
            format!("`{name}` has {} components in the first field and {} in the second", da.components, db.components),
        ));
    }
    let c = da.components;
    let [nx, ny, nz] = a.dims;
    let mut diff = vec![f64::NAN; da.values.len()];
    let mut abs = vec![f64::NAN; nx * ny * nz];
    let (mut cells, mut sq, mut sabs) = (0usize, 0.0, 0.0);
    let mut mean = vec![0.0; c];
    let (mut sx, mut sy, mut sxx, mut syy, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0f64);
    let mut slices = Vec::with_capacity(nz);
    for k in 0..nz {
        let (mut kc, mut ksq, mut kabs) = (0usize, 0.0, 0.0);
        for p in k * nx * ny..(k + 1) * nx * ny {
            let (x, y) = (&da.values[p * c..(p + 1) * c], &db.values[p * c..(p + 1) * c]);
            if !x.iter().chain(y).all(|v| v.is_finite()) {
                continue;
            }
            let mut n2 = 0.0;
            for q in 0..c {
                let d = x[q] - y[q];
                diff[p * c + q] = d;
                n2 += d * d;
                kabs += d.abs();
                mean[q] += d;
                sx += x[q];
                sy += y[q];
                sxx += x[q] * x[q];
                syy += y[q] * y[q];
                sxy += x[q] * y[q];
                m += 1.0;
            }
            abs[p] = n2.sqrt();
            kc += 1;
            ksq += n2;
        }
        cells += kc;
        sq += ksq;
        sabs += kabs;
        let nan_if_empty = |v: f64| if kc > 0 { v } else { f64::NAN };
        slices.push(SliceStats {
            z: a.origin[2] + k as f64 * a.spacing[2],
            cells: kc,
            rms: nan_if_empty((ksq / kc.max(1) as f64).sqrt()),
            mean_abs: nan_if_empty(kabs / (kc * c).max(1) as f64),
        });
    }
    let nan_if_empty = |v: f64| if cells > 0 { v } else { f64::NAN };
    let m = m.max(1.0);
    let cov = sxy / m - sx * sy / (m * m);
    let (vx, vy) = (sxx / m - (sx / m).powi(2), syy / m - (sy / m).powi(2));
    let stats = Comparison {
        array: name.into(),
        components: c,
        cells,
        points: nx * ny * nz,
        rms: nan_if_empty((sq / cells.max(1) as f64).sqrt()),
        mean_abs: nan_if_empty(sabs / (cells * c).max(1) as f64),
        mean: mean.iter().map(|s| nan_if_empty(s / cells.max(1) as f64)).collect(),
        correlation: if vx > 0.0 && vy > 0.0 { cov / (vx * vy).sqrt() } else { f64::NAN },
        slices,
    };
    let img = ImageData {
        origin: a.origin,
        spacing: a.spacing,
        dims: a.dims,
        arrays: vec![
            DataArray { name: "difference".into(), components: c, values: diff },
            DataArray { name: "abs_difference".into(), components: 1, values: abs },
        ],
    };
    Ok((stats, img))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(offset: [f64; 3]) -> ImageData {
        let dims = [4, 3, 2];
        let values = (0..24)
            .flat_map(|p| {
                let v = [p as f64, (p * p) as f64 * 0.1, -(p as f64)];
                (0..3).map(move |q| v[q] + offset[q])
            })
            .collect();
        ImageData {
            origin: [0.5, 0.5, 0.5],
            spacing: [1.0; 3],
            dims,
            arrays: vec![DataArray { name: "velocity".into(), components: 3, values }],
        }
    }

    #[test]
    fn itself_gives_zeros_and_an_offset_gives_the_offset() {
        let (s, d) = compare(&field([0.0; 3]), &field([0.0; 3]), "velocity").unwrap();
        assert!(s.rms == 0.0 && s.mean_abs == 0.0 && s.cells == 24 && (s.correlation - 1.0).abs() < 1e-12);
        assert!(d.arrays[0].values.iter().all(|&v| v == 0.0));
        let (s, _) = compare(&field([1.5, -2.0, 0.25]), &field([0.0; 3]), "velocity").unwrap();
        assert!((s.mean[0] - 1.5).abs() < 1e-12 && (s.mean[1] + 2.0).abs() < 1e-12 && (s.mean[2] - 0.25).abs() < 1e-12);
        let mag = (1.5f64 * 1.5 + 4.0 + 0.0625).sqrt();
        assert!((s.rms - mag).abs() < 1e-12 && s.slices.iter().all(|z| (z.rms - mag).abs() < 1e-12));
    }

    #[test]
    fn undetermined_cells_are_left_out_and_mismatches_are_errors() {
        let mut a = field([0.0; 3]);
        a.arrays[0].values[0] = f64::NAN;
        let (s, d) = compare(&a, &field([0.0; 3]), "velocity").unwrap();
        assert_eq!(s.cells, 23);
        assert!(d.arrays[1].values[0].is_nan() && d.arrays[1].values[1] == 0.0);
        let mut b = field([0.0; 3]);
        b.spacing[2] = 2.0;
        assert!(compare(&a, &b, "velocity").unwrap_err().to_string().contains("grids differ"));
        assert!(compare(&a, &a, "speed").unwrap_err().to_string().contains("no array `speed`"));
    }
}
