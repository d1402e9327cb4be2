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
