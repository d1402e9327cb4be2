//! What a point source costs the matched field, from exact PDFs of a known flow: the same
//! views given a source before the grid centre, matched as point sources and as if their
//! rays were parallel, against the truth.

use super::scene::{Flow, SceneSpec};
use super::truth::{exact_view_pdfs, truth_field};
use crate::error::Result;
use crate::field::rms_difference;
use crate::geom::{Grid, View};
use crate::matching::MatchSettings;
use crate::rheography::{ViewPdfs, reconstruct};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The matched field's error for one source distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSourceErrors {
    /// The source's distance before the grid centre (`None`: parallel rays).
    pub source_distance: Option<f64>,
    /// RMS error of u, v, w over the scene's fastest speed, matched as point sources.
    pub modelled: [f64; 3],
    /// The same PDFs matched as if the rays were parallel.
    pub as_parallel: [f64; 3],
    /// Seconds of the two matches.
    pub seconds: [f64; 2],
}

impl PointSourceErrors {
    /// `|RMS(u, v, w)|`: the three components' errors in quadrature, modelled and as parallel.
    pub fn norms(&self) -> [f64; 2] {
        let n = |e: &[f64; 3]| e.iter().map(|x| x * x).sum::<f64>().sqrt();
        [n(&self.modelled), n(&self.as_parallel)]
    }
}

/// The case point sources are judged on: rigid rotation (ω = 0.1 rad/s) plus the
/// antisymmetric flow at 45° (U_max = 5 mm/s) in the chapter-3 cylinder (R = 50 mm), an
/// 11³ grid, three parallel views of 1400 px at 0.1 mm (150 px windows fit its cells).
///
/// # Errors
/// None in practice: the views are axis-aligned ([`View::centred`]).
pub fn point_source_case() -> Result<(SceneSpec, Grid, Vec<View>)> {
    let mut scene = SceneSpec::chapter3(45.0, 5.0);
    scene.flows.push(Flow::Rotation { omega: 0.1, center: [0.0, 0.0] });
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [11; 3] };
    let views = [("x", "+X", "+Y", "-Z"), ("y", "+Y", "-X", "-Z"), ("z", "-Z", "+X", "+Y")]
        .iter()
        .map(|&(n, b, cols, rows)| View::centred(n, b, cols, rows, 0.1, 1400, grid.middle()))
        .collect::<Result<Vec<View>>>()?;
    Ok((scene, grid, views))
}

/// Exact PDFs of `scene` through `views` (their parallel geometry) over `window`-pixel
/// windows, each view given a point source `source` before the grid centre (detector at
/// 1.5 × that), matched by `set` as point sources and as parallel rays. The views must
/// allow all three components.
///
/// # Errors
/// What [`exact_view_pdfs`] and [`reconstruct`] return.
pub fn point_source_errors(
    scene: &SceneSpec,
    grid: &Grid,
    views: &[View],
    window: usize,
    source: Option<f64>,
    set: &MatchSettings,
) -> Result<PointSourceErrors> {
    let centre = grid.middle();
    let pdfs = views
        .iter()
        .map(|v| {
            let mut v = v.clone();
            if let Some(s) = source {
                (v.source_distance, v.detector_distance, v.centre) = (Some(s), Some(1.5 * s), Some(centre));
            }
            exact_view_pdfs(scene, &v, grid, window, 1)
        })
        .collect::<Result<Vec<ViewPdfs>>>()?;
    let parallel: Vec<ViewPdfs> = pdfs
        .iter()
        .cloned()
        .map(|mut v| {
            (v.view.source_distance, v.view.detector_distance, v.view.centre) = (None, None, None);
            v
        })
        .collect();
    let mask = scene.container.mask();
    let truth = truth_field(scene, grid, Some(&mask));
    let vmax = scene.max_speed();
    let errors = |views: &[ViewPdfs]| -> Result<([f64; 3], f64)> {
        let t0 = Instant::now();
        let rec = reconstruct(grid, Some(&mask), views, set, &|_, _| {})?;
        let secs = t0.elapsed().as_secs_f64();
        Ok((std::array::from_fn(|c| rms_difference(&rec.velocity, &truth, c).0 / vmax), secs))
    };
    let ((modelled, t1), (as_parallel, t2)) = (errors(&pdfs)?, errors(&parallel)?);
    Ok(PointSourceErrors { source_distance: source, modelled, as_parallel, seconds: [t1, t2] })
}
