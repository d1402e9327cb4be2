//! Checks of a stage against the grains it was given: the solid volume a radiograph shows,
//! the per-window errors of deconvolved PDFs.

use super::scene::SceneSpec;
use super::truth::{exact_pdf, grain_pdfs};
use crate::compare::MomentErrors;
use crate::correlate::{pair_starts, window_frames};
use crate::error::Result;
use crate::particle::Particle;
use crate::pdf::Pdf;
use crate::rheography::ViewPdfs;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Relative error of the solid a radiograph shows, `Σ_pixels −ln(I/I0)·a²` (eq. 3.6 summed
/// over the detector, a the pixel size), against the grains' `Σ μ_i V_i`: the projection's
/// own accuracy figure (goal: within 0.1 % at 4×4 supersampling), for grains wholly
/// inside the view. Signed; without grains, the solid shown (0 for a blank image).
pub fn projected_volume_error(
    image: ndarray::ArrayView2<f32>,
    i0: f64,
    pixel_size: f64,
    particles: &[Particle],
) -> f64 {
    let ln = |i: f32| ((i as f64).max(f64::MIN_POSITIVE) / i0).ln();
    let shown: f64 = image.iter().map(|&i| -ln(i)).sum::<f64>() * pixel_size * pixel_size;
    let solid: f64 = particles.iter().map(|p| p.mu * p.shape.volume()).sum();
    if solid > 0.0 { (shown - solid) / solid } else { shown }
}

/// Per-window errors of a deconvolved scene against its two truths
/// ([`window_errors`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowErrors {
    /// RMS over usable windows of the mean velocity's error against the exact PDF (the flow
    /// averaged along the beam, thesis Fig. 3.8b), over the scene's top speed.
    pub mean_vs_exact: f64,
    /// The same against the grains' PDF: the window's own grains in the frames the pairs
    /// read, which is what a correlation can see.
    pub mean_vs_grains: f64,
    /// Mean and standard deviation errors in pixels per lag against the grains' PDF, per
    /// window and image axis.
    pub px: MomentErrors,
}

/// Scores the usable PDFs of `views`, deconvolved from `scene`'s stacks with `pairs` pairs
/// (`symmetric` as [`crate::correlate::CorrelationSettings::symmetric`]) and `window` px
/// windows, against the exact and the grains' PDFs on a support that holds the scene's
/// fastest motion over one lag plus 2 px. The difference of the two truths is the
/// packing's sampling.
///
/// # Errors
/// When the scene's stack is too short for the pairs.
pub fn window_errors(
    scene: &SceneSpec,
    views: &[ViewPdfs],
    pairs: usize,
    symmetric: bool,
    window: f64,
) -> Result<WindowErrors> {
    let vmax = scene.max_speed();
    let mut px = MomentErrors::default();
    let (mut s, mut g, mut k) = (0.0, 0.0, 0usize);
    for d in views {
        let lag = d.pdfs.iter().flatten().map(|q| q.lag).next().unwrap_or(1);
        let lag_time = lag as f64 * scene.dt;
        let m = (vmax * lag_time / d.view.pixel_size).ceil() as usize + 2;
        let starts = pair_starts(scene.frames, lag, pairs)?;
        let frames = window_frames(&starts, lag, symmetric);
        let centers: Vec<_> = d.windows.iter().map(|w| w.center).collect();
        let grains = grain_pdfs(scene, &d.view, &centers, window, m, lag_time, &frames)?;
        for ((w, pdf), gf) in d.windows.iter().zip(&d.pdfs).zip(grains) {
            if let Some(pdf) = pdf {
                let ex = exact_pdf(scene, &d.view, w.center, window, m, lag_time);
                let a1 = pdf.mean_velocity();
                let sq = |f: &Array2<f64>| {
                    let b1 = Pdf { f: f.clone(), ..pdf.clone() }.mean_velocity();
                    (0..3).map(|i| (a1[i] - b1[i]).powi(2)).sum::<f64>()
                };
                s += sq(&ex);
                g += sq(&gf);
                k += 1;
                px.add(pdf, &gf);
            }
        }
    }
    Ok(WindowErrors {
        mean_vs_exact: (s / k.max(1) as f64).sqrt() / vmax,
        mean_vs_grains: (g / k.max(1) as f64).sqrt() / vmax,
        px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::View;
    use crate::project::{ProjectionSettings, radiograph};
    use ndarray::Array2;

    #[test]
    fn a_sphere_shows_its_volume() {
        // r = 5 px at 0.1 mm/px, μ = 0.2 /mm: within 0.1 % with 4×4 rays per pixel, and
        // the sign shows a missing grain.
        let view = View::centred("x", "+X", "+Y", "-Z", 0.1, 40, [0.0; 3]).unwrap();
        let p = [Particle::sphere([0.0, 0.013, -0.021], 0.5, 0.2)];
        let set = ProjectionSettings { i0: 2.0, supersample: 4, photons: None };
        let img = radiograph(&p, &view, &set).unwrap();
        let e = projected_volume_error(img.view(), 2.0, 0.1, &p);
        assert!(e.abs() < 1e-3, "{e}");
        let two = [p[0], Particle::sphere([0.0, 0.0, 1.0], 0.5, 0.2)];
        assert!((projected_volume_error(img.view(), 2.0, 0.1, &two) + 0.5).abs() < 1e-3);
        let blank = Array2::<f32>::from_elem((8, 8), 2.0);
        assert_eq!(projected_volume_error(blank.view(), 2.0, 0.1, &[]), 0.0);
    }
}
