//! Regular fields on points (the data of VTK ImageData), independent of any file format.

use crate::error::{Error, Result};

/// An image-data field: regular points with named arrays.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImageData {
    /// Position of point (0, 0, 0).
    pub origin: [f64; 3],
    /// Distance between points along x, y, z.
    pub spacing: [f64; 3],
    /// Number of points along x, y, z.
    pub dims: [usize; 3],
    /// Point arrays.
    pub arrays: Vec<DataArray>,
}

/// One named point array with `components` values per point, point-major.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DataArray {
    /// Array name.
    pub name: String,
    /// Components per point (1 scalar, 3 vector).
    pub components: usize,
    /// `dims[0]·dims[1]·dims[2]·components` values, x fastest.
    pub values: Vec<f64>,
}

impl ImageData {
    /// The array called `name`.
    pub fn array(&self, name: &str) -> Option<&DataArray> {
        self.arrays.iter().find(|a| a.name == name)
    }
    /// Number of points.
    pub fn points(&self) -> usize {
        self.dims.iter().product()
    }
    /// Checks each array's length.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the array.
    pub fn validate(&self) -> Result<()> {
        for a in &self.arrays {
            if a.components == 0 || a.values.len() != self.points() * a.components {
                return Err(Error::invalid(
                    format!("array `{}`", a.name),
                    format!(
                        "{} values, expected {} points × {} components",
                        a.values.len(),
                        self.points(),
                        a.components
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// RMS of `a − b` over component `c` of two `[nx, ny, nz, 3]` fields, counting only cells
/// where both are finite; returns `(rms, cells)`.
pub fn rms_difference(a: &ndarray::Array4<f64>, b: &ndarray::Array4<f64>, c: usize) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0usize);
    for (x, y) in a.index_axis(ndarray::Axis(3), c).iter().zip(b.index_axis(ndarray::Axis(3), c).iter()) {
        if x.is_finite() && y.is_finite() {
            s += (x - y).powi(2);
            n += 1;
        }
    }
    (if n > 0 { (s / n as f64).sqrt() } else { f64::NAN }, n)
}

/// Grid-shaped arrays `[nx, ny, nz, c]` as point data on the grid's cell centres.
pub fn field_image(grid: &crate::geom::Grid, arrays: Vec<(&str, &ndarray::Array4<f64>)>) -> ImageData {
    let sp = grid.spacing();
    let [nx, ny, nz] = grid.cells;
    let arrays = arrays
        .into_iter()
        .map(|(name, a)| {
            let c = a.dim().3;
            let mut values = Vec::with_capacity(nx * ny * nz * c);
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        for q in 0..c {
                            values.push(a[[i, j, k, q]]);
                        }
                    }
                }
            }
            DataArray { name: name.to_string(), components: c, values }
        })
        .collect();
    ImageData { origin: std::array::from_fn(|a| grid.lower[a] + 0.5 * sp[a]), spacing: sp, dims: grid.cells, arrays }
}
