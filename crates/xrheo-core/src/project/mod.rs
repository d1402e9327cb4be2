//! Forward projection: parallel-beam Beer–Lambert radiographs of particles.
//!
//! `I = I0 · exp(−Σ_p μ_p · chord_p)` (thesis eq. 3.4–3.6 and 4.1) where `chord_p` is the
//! length of the ray inside particle p. The model grows only as a scene needs:
//! spheres get the exact chord `2√(r² − d²)`; ellipsoids (superquadrics with n1 = n2 = 2)
//! a closed-form quadratic; only general superquadrics pay for a 1-D root solve of the
//! inside–outside function (eq. 5.5) along each ray.
//!
//! Output order: row-major `[rows, columns]`, row 0 at the view's first row (the top for
//! `rows = "-Z"`). Each particle touches only the pixels of its projected bounding box; rows
//! are split into bands processed in parallel, each band adding its particles in input
//! order, so the result is deterministic for any thread count.

mod chord;
mod noise;
mod raster;

pub use chord::chord;
pub use noise::{MAX_PHOTONS, shot_noise};

use crate::error::{Error, Result};
use crate::geom::View;
use crate::particle::Particle;
use ndarray::Array2;
use raster::{exp_neg, project};
use serde::{Deserialize, Serialize};

/// Projection parameters. Every key may be left out of a `[projection]` table: it then
/// takes its [`Default`] value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProjectionSettings {
    /// Source intensity I0 (eq. 3.4); 1 as in the thesis.
    pub i0: f64,
    /// k×k rays per pixel, averaged (anti-aliasing); 1 = one ray through the pixel centre.
    pub supersample: usize,
    /// Photons per pixel of the unattenuated beam, for shot noise on rendered stacks
    /// ([`shot_noise`]); `None` renders noise-free radiographs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photons: Option<f64>,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        ProjectionSettings { i0: 1.0, supersample: 1, photons: None }
    }
}

impl ProjectionSettings {
    /// Checks `i0 > 0`, `1 ≤ supersample ≤ 16` and `photons > 0`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.i0.is_finite() && self.i0 > 0.0) {
            return Err(Error::invalid("i0", format!("expected a positive source intensity, got {}", self.i0)));
        }
        if !(1..=16).contains(&self.supersample) {
            return Err(Error::invalid(
                "supersample",
                format!("expected 1 to 16 rays per pixel side, got {}", self.supersample),
            ));
        }
        if let Some(n) = self.photons
            && !(n.is_finite() && n > 0.0 && n <= MAX_PHOTONS)
        {
            return Err(Error::invalid(
                "photons",
                format!("expected a photon count per pixel in (0, {MAX_PHOTONS:e}], got {n}"),
            ));
        }
        Ok(())
    }
}

/// Σ μ·chord per pixel: the line integral of attenuation, `−ln(I/I0)` (eq. 3.6).
///
/// # Errors
/// [`Error::Config`] for an invalid view, [`Error::Invalid`] for a bad particle or setting.
pub fn attenuation(particles: &[Particle], view: &View, settings: &ProjectionSettings) -> Result<Array2<f64>> {
    project::<f64>(particles, view, settings, |_| {})
}

/// The radiograph `I = I0·exp(−Σ μ·chord)` of `particles` on `view` (eq. 3.6), as f32.
///
/// # Errors
/// As [`attenuation`].
///
/// # Example
/// ```
/// use xrheo_core::{geom::View, particle::Particle, project::{radiograph, ProjectionSettings}};
/// let view: View = toml::from_str(r#"
///     name = "x"
///     beam = "+X"
///     columns = "+Y"
///     rows = "-Z"
///     pixel_size = 0.1
///     origin = [-1.0, 1.0]
///     size = [21, 21]
/// "#).unwrap();
/// let img = radiograph(&[Particle::sphere([0.0, 0.0, 0.0], 0.5, 1.0)], &view, &Default::default()).unwrap();
/// // The central ray crosses the full diameter: I = exp(-1.0).
/// approx::assert_abs_diff_eq!(img[[10, 10]] as f64, (-1.0f64).exp(), epsilon = 1e-6);
/// ```
pub fn radiograph(particles: &[Particle], view: &View, settings: &ProjectionSettings) -> Result<Array2<f32>> {
    // The output is f32, so the sums and the exponential are taken in f32 too (relative
    // error ~1e-7 of the attenuation), each band while it is in cache.
    let i0 = settings.i0 as f32;
    project::<f32>(particles, view, settings, |band| band.mapv_inplace(|v| i0 * exp_neg(v)))
}

#[cfg(test)]
mod cone_tests;
#[cfg(test)]
mod tests;
