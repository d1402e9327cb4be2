//! Fabric against a known truth: radiographs of still slabs of aligned grains with a
//! prescribed director field, and the angle errors of a measured field against it.

use crate::error::Result;
use crate::fabric::FabricField;
use crate::geom::{Axis, View};
use crate::particle::Shape;
use crate::project::{ProjectionSettings, radiograph};
use crate::stack::MemoryStack;
use crate::synthetic::{Orientation, SceneSpec, pack};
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
    slab_packings(shape, side, orientation, view, 0..frames as u64)
}

/// [`slab_radiographs`] of the packings with the given seeds, one frame each.
///
/// # Errors
/// [`crate::Error::Config`] when the grains do not fit.
pub fn slab_packings(
    shape: Shape,
    side: f64,
    orientation: &Orientation,
    view: &View,
    seeds: std::ops::Range<u64>,
) -> Result<MemoryStack> {
    let imgs = seeds
        .map(|seed| {
            let spec = SceneSpec { seed, ..SceneSpec::slab(shape, side, 0.15, orientation.clone()) };
            radiograph(&pack(&spec)?, view, &ProjectionSettings::default())
        })
        .collect::<Result<Vec<_>>>()?;
    MemoryStack::new(imgs, "slab")
}

/// `frames` radiographs of one packing (seed `seed`) of the slab carried along +X by
/// `step` mm a frame: a streamed stack, whose frames share their grains as a real
/// recording's do, where [`slab_radiographs`]' frames are independent. The slab's margin
/// beyond the view (5 mm a side for a 60 mm slab on 168 px) bounds `frames · step`.
///
/// # Errors
/// [`crate::Error::Config`] when the grains do not fit.
pub fn slab_stream(
    shape: Shape,
    side: f64,
    orientation: &Orientation,
    view: &View,
    seed: u64,
    frames: usize,
    step: f64,
) -> Result<MemoryStack> {
    let spec = SceneSpec { seed, ..SceneSpec::slab(shape, side, 0.15, orientation.clone()) };
    let grains = pack(&spec)?;
    let imgs = (0..frames)
        .map(|f| {
            let moved: Vec<_> = grains
                .iter()
                .map(|g| {
                    let mut g = *g;
                    g.pos[0] += f as f64 * step;
                    g
                })
                .collect();
            radiograph(&moved, view, &ProjectionSettings::default())
        })
        .collect::<Result<Vec<_>>>()?;
    MemoryStack::new(imgs, "slab stream")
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
