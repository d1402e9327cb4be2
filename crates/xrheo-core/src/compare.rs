//! Cell-by-cell comparison of two fields on one grid (rheography against coarse-grained
//! DEM, a run against a reference): the difference field and its statistics.

use crate::error::{Error, Result};
use crate::field::{DataArray, ImageData};
use crate::pdf::Pdf;
use ndarray::Array2;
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

/// How one component of two fields differs, over the points where that component is
/// finite in both: a two-view match determines only the component its views share, so its
/// other components are NaN and the magnitude statistics have no point to use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentStats {
    /// Points where this component is finite in both fields.
    pub cells: usize,
    /// RMS of `a − b`.
    pub rms: f64,
    /// Mean of `a − b`.
    pub mean: f64,
    /// Pearson correlation of a and b.
    pub correlation: f64,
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
    /// Per component, each over the points where it is finite in both fields.
    pub per_component: Vec<ComponentStats>,
}

/// Running sums of a Pearson correlation and an RMS.
#[derive(Default, Clone, Copy)]
struct Sums {
    n: f64,
    x: f64,
    y: f64,
    xx: f64,
    yy: f64,
    xy: f64,
    /// Σ(x − y)², summed directly (no cancellation when a ≈ b).
    dd: f64,
}

impl Sums {
    fn add(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        self.x += x;
        self.y += y;
        self.xx += x * x;
        self.yy += y * y;
        self.xy += x * y;
        self.dd += (x - y) * (x - y);
    }
    /// Pearson correlation; NaN when either side has no variance or nothing was added.
    fn correlation(&self) -> f64 {
        let m = self.n.max(1.0);
        let cov = self.xy / m - self.x * self.y / (m * m);
        let (vx, vy) = (self.xx / m - (self.x / m).powi(2), self.yy / m - (self.y / m).powi(2));
        if vx > 0.0 && vy > 0.0 { cov / (vx * vy).sqrt() } else { f64::NAN }
    }
    fn component(&self) -> ComponentStats {
        let nan_if_empty = |v: f64| if self.n > 0.0 { v } else { f64::NAN };
        let m = self.n.max(1.0);
        ComponentStats {
            cells: self.n as usize,
            rms: nan_if_empty((self.dd / m).sqrt()),
            mean: nan_if_empty((self.x - self.y) / m),
            correlation: self.correlation(),
        }
    }
}

/// Compares array `name` of `a` and `b`; returns the statistics and the difference field:
/// `difference` = a − b per component, NaN where that component is undetermined in either,
/// and `abs_difference` = |a − b|, NaN where any component is.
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
                "array",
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
            "array",
            format!("`{name}` has {} components in the first field and {} in the second", da.components, db.components),
        ));
    }
    let c = da.components;
    let [nx, ny, nz] = a.dims;
    let mut diff = vec![f64::NAN; da.values.len()];
    let mut abs = vec![f64::NAN; nx * ny * nz];
    let (mut cells, mut sq, mut sabs) = (0usize, 0.0, 0.0);
    let mut mean = vec![0.0; c];
    let mut all = Sums::default();
    let mut each = vec![Sums::default(); c];
    let mut slices = Vec::with_capacity(nz);
    for k in 0..nz {
        let (mut kc, mut ksq, mut kabs) = (0usize, 0.0, 0.0);
        for p in k * nx * ny..(k + 1) * nx * ny {
            let (x, y) = (&da.values[p * c..(p + 1) * c], &db.values[p * c..(p + 1) * c]);
            for q in 0..c {
                if x[q].is_finite() && y[q].is_finite() {
                    diff[p * c + q] = x[q] - y[q];
                    each[q].add(x[q], y[q]);
                }
            }
            if !x.iter().chain(y).all(|v| v.is_finite()) {
                continue;
            }
            let mut n2 = 0.0;
            for q in 0..c {
                let d = x[q] - y[q];
                n2 += d * d;
                kabs += d.abs();
                mean[q] += d;
                all.add(x[q], y[q]);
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
    let stats = Comparison {
        array: name.into(),
        components: c,
        cells,
        points: nx * ny * nz,
        rms: nan_if_empty((sq / cells.max(1) as f64).sqrt()),
        mean_abs: nan_if_empty(sabs / (cells * c).max(1) as f64),
        mean: mean.iter().map(|s| nan_if_empty(s / cells.max(1) as f64)).collect(),
        correlation: all.correlation(),
        slices,
        per_component: each.iter().map(Sums::component).collect(),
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

/// Per-window errors of the PDFs' moments in pixels per lag against a truth PDF, over both
/// image axes or only `axis` (0 rows, 1 columns): `[mean, standard deviation]` sums of
/// squares, worst values and the count: how a demo, a test or a bench scores PDFs
/// against a truth PDF on the same support.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MomentErrors {
    /// Sums of squared errors of `[mean, standard deviation]`.
    pub sq: [f64; 2],
    /// Worst absolute errors of `[mean, standard deviation]`.
    pub worst: [f64; 2],
    /// Window-axis pairs counted.
    pub n: usize,
    /// Only this image axis (0 rows, 1 columns), or both.
    pub axis: Option<usize>,
}

impl MomentErrors {
    /// Errors along image axis `axis` only.
    pub fn along(axis: usize) -> Self {
        MomentErrors { axis: Some(axis), ..Default::default() }
    }
    /// Adds `pdf`'s moments against `truth`'s (same support and axes).
    pub fn add(&mut self, pdf: &Pdf, truth: &Array2<f64>) {
        let t = Pdf { f: truth.clone(), ..pdf.clone() }.moments_px();
        let axes = pdf.moments_px().into_iter().zip(t).enumerate();
        for (_, (a, b)) in axes.filter(|(k, _)| self.axis.is_none_or(|x| x == *k)) {
            for (k, e) in [(a.0 - b.0).abs(), (a.1 - b.1).abs()].into_iter().enumerate() {
                self.sq[k] += e * e;
                self.worst[k] = self.worst[k].max(e);
            }
            self.n += 1;
        }
    }
    /// RMS of moment `k` (0 mean, 1 standard deviation).
    pub fn rms(&self, k: usize) -> f64 {
        (self.sq[k] / self.n.max(1) as f64).sqrt()
    }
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

    #[test]
    fn a_two_view_field_is_compared_per_component() {
        // Only w determined (as two views give): no magnitude, but w's statistics.
        let mut a = field([0.0, 0.0, 0.5]);
        for p in 0..24 {
            a.arrays[0].values[3 * p] = f64::NAN;
            a.arrays[0].values[3 * p + 1] = f64::NAN;
        }
        a.arrays[0].values[3 * 5 + 2] = f64::NAN;
        let (s, d) = compare(&a, &field([0.0; 3]), "velocity").unwrap();
        assert!(s.cells == 0 && s.rms.is_nan());
        assert_eq!(s.per_component.iter().map(|q| q.cells).collect::<Vec<_>>(), vec![0, 0, 23]);
        let w = &s.per_component[2];
        assert!((w.rms - 0.5).abs() < 1e-12 && (w.mean - 0.5).abs() < 1e-12 && (w.correlation - 1.0).abs() < 1e-12);
        assert!(s.per_component[0].rms.is_nan() && s.per_component[0].correlation.is_nan());
        assert_eq!(d.arrays[0].values[3 * 7 + 2], 0.5);
        assert!(
            d.arrays[0].values[3 * 7].is_nan()
                && d.arrays[0].values[3 * 5 + 2].is_nan()
                && d.arrays[1].values[7].is_nan()
        );
    }
}
