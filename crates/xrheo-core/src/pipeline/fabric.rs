//! Fabric against a known truth: radiographs of still slabs of aligned grains with a
//! prescribed director field, and the angle errors of a measured field against it.

use crate::error::Result;
use crate::fabric::FabricField;
use crate::field::{DataArray, ImageData};
use crate::geom::{Axis, View};
use crate::particle::Shape;
use crate::project::{ProjectionSettings, radiograph};
use crate::scene::{Orientation, SceneSpec, pack};
use crate::stack::MemoryStack;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// The detector of a `side` mm slab seen along +Z: columns +X, rows +Y (image angles
/// equal lab angles from X towards Y), 0.3 mm pixels over the slab's central `n` pixels.
///
/// # Errors
/// Never for sensible sizes; [`crate::Error::Config`] from [`View::centred`].
pub fn slab_view(side: f64, n: usize) -> Result<View> {
    View::centred("z", "+Z", "+X", "+Y", 0.3, n, [side / 2.0, side / 2.0, 8.0])
}

/// Long axes in the XY plane at `angle` degrees from X, turning by `gradient` °/mm along X.
pub fn director_field(angle: f64, gradient: f64) -> Orientation {
    Orientation::Director { normal: Axis::Z, angle, gradient, spread: 0.0 }
}

/// `frames` radiographs of independent packings (seeds 0, 1, …) of a `side` mm slab of
/// `shape` at solid fraction 0.15 oriented by `orientation`: the stand-in for the many
/// configurations a flowing material shows over the averaging time of T̄.
///
/// # Errors
/// [`crate::Error::Config`] when the grains do not fit.
pub fn slab_radiographs(
    shape: Shape,
    side: f64,
    orientation: &Orientation,
    view: &View,
    frames: usize,
) -> Result<MemoryStack> {
    let imgs = (0..frames as u64)
        .map(|seed| {
            let spec = SceneSpec { seed, ..SceneSpec::slab(shape, side, 0.15, orientation.clone()) };
            radiograph(&pack(&spec)?, view, &ProjectionSettings::default())
        })
        .collect::<Result<Vec<_>>>()?;
    MemoryStack::new(imgs, "slab")
}

/// How far a measured director field is from the prescribed one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AngleErrors {
    /// Patches compared.
    pub patches: usize,
    /// RMS of the angle difference (degrees, directions modulo 180°).
    pub rms: f64,
    /// Largest difference (degrees).
    pub worst: f64,
    /// Mean signed difference (degrees): a systematic rotation.
    pub bias: f64,
    /// Mean order ‖T̄‖.
    pub mean_order: f64,
}

/// Truth angle (degrees in [0, 180)) at every patch centre.
pub fn truth_angles(field: &FabricField, view: &View, orientation: &Orientation) -> Array2<f64> {
    Array2::from_shape_fn((field.grid.rows, field.grid.columns), |(i, j)| {
        let (r, c) = field.grid.centre(i, j);
        orientation.angle_at(&view.to_lab(r, c)).map_or(f64::NAN, |a| a.rem_euclid(180.0))
    })
}

/// Compares `field`'s directors with `truth` angles over patches where both are finite.
pub fn angle_errors(field: &FabricField, truth: &Array2<f64>) -> AngleErrors {
    let (got, order) = (field.angle(), field.order());
    let d: Vec<(f64, f64)> = got
        .iter()
        .zip(truth.iter())
        .zip(order.iter())
        .filter(|((a, t), _)| a.is_finite() && t.is_finite())
        .map(|((a, t), &o)| ((a - t + 90.0).rem_euclid(180.0) - 90.0, o))
        .collect();
    let n = d.len().max(1) as f64;
    AngleErrors {
        patches: d.len(),
        rms: (d.iter().map(|x| x.0 * x.0).sum::<f64>() / n).sqrt(),
        worst: d.iter().map(|x| x.0.abs()).fold(0.0, f64::max),
        bias: d.iter().map(|x| x.0).sum::<f64>() / n,
        mean_order: d.iter().map(|x| x.1).sum::<f64>() / n,
    }
}

/// The fabric field as image data (the `xrheo fabric` `.vti` contract): `director` (unit
/// long axis), `angle` (degrees in [0, 180), `atan2(row, column)` in the image), `order`
/// (‖T̄‖) and `frames` (frames that contributed), NaN where undetermined.
///
/// Without a view the points are the patch centres in pixel coordinates (x = column,
/// y = row, z = 0) and the director is `(column, row, 0)`. With an axis-aligned view they
/// are placed in lab coordinates on the image plane through the lab origin (patches
/// reordered so that spacings are positive) and the director is a lab vector.
///
/// # Errors
/// [`crate::Error::Config`] for a view that is not axis-aligned or whose size differs
/// from the field's image.
pub fn fabric_image_data(field: &FabricField, view: Option<&View>, image: [usize; 2]) -> Result<ImageData> {
    let g = &field.grid;
    let (angle, order, dir) = (field.angle(), field.order(), field.director());
    let (c0, r0) = (g.centre(0, 0).1, g.centre(0, 0).0);
    let Some(v) = view else {
        let mut arrays = arrays_with_capacity(g.len());
        for i in 0..g.rows {
            for j in 0..g.columns {
                push_point(
                    &mut arrays,
                    [dir[[i, j, 0]], dir[[i, j, 1]], 0.0],
                    angle[[i, j]],
                    order[[i, j]],
                    field.counts[[i, j]],
                );
            }
        }
        return Ok(ImageData {
            origin: [c0, r0, 0.0],
            spacing: [g.step as f64, g.step as f64, 1.0],
            dims: [g.columns, g.rows, 1],
            arrays,
        });
    };
    if v.size != image {
        return Err(crate::Error::config(
            format!("view `{}`", v.name),
            format!("size {:?} differs from the stack's {image:?} ([rows, columns])", v.size),
        ));
    }
    let (ca, ra) = match (v.columns.axis(), v.rows.axis()) {
        (Some(c), Some(r)) => (c.index(), r.index()),
        _ => {
            return Err(crate::Error::config(
                format!("view `{}`", v.name),
                "lab coordinates need an axis-aligned view",
            ));
        }
    };
    let ba = 3 - ca - ra;
    let (cu, ru) = v.in_plane();
    let mut dims = [1; 3];
    dims[ca] = g.columns;
    dims[ra] = g.rows;
    let corner = v.to_lab(r0, c0);
    let far = v.to_lab(g.centre(g.rows - 1, 0).0, g.centre(0, g.columns - 1).1);
    let mut origin = [0.0; 3];
    origin[ca] = corner[ca].min(far[ca]);
    origin[ra] = corner[ra].min(far[ra]);
    origin[ba] = corner[ba];
    let mut spacing = [1.0; 3];
    spacing[ca] = g.step as f64 * v.pixel_size;
    spacing[ra] = g.step as f64 * v.pixel_size;
    let mut arrays = arrays_with_capacity(g.len());
    for k in 0..dims[2] {
        for jy in 0..dims[1] {
            for ix in 0..dims[0] {
                let idx = [ix, jy, k];
                let (a, b) = (idx[ca], idx[ra]);
                let j = if v.columns.sign() > 0.0 { a } else { g.columns - 1 - a };
                let i = if v.rows.sign() > 0.0 { b } else { g.rows - 1 - b };
                let d = cu * dir[[i, j, 0]] + ru * dir[[i, j, 1]];
                push_point(&mut arrays, [d.x, d.y, d.z], angle[[i, j]], order[[i, j]], field.counts[[i, j]]);
            }
        }
    }
    Ok(ImageData { origin, spacing, dims, arrays })
}

fn arrays_with_capacity(n: usize) -> Vec<DataArray> {
    [("director", 3), ("angle", 1), ("order", 1), ("frames", 1)]
        .iter()
        .map(|&(name, components)| DataArray {
            name: name.into(),
            components,
            values: Vec::with_capacity(n * components),
        })
        .collect()
}

fn push_point(arrays: &mut [DataArray], director: [f64; 3], angle: f64, order: f64, frames: usize) {
    arrays[0].values.extend(director);
    arrays[1].values.push(angle);
    arrays[2].values.push(order);
    arrays[3].values.push(frames as f64);
}
