//! Exact PDFs from a synthetic scene's prescribed flow, so matching can be tested and
//! charted without the deconvolution (thesis Fig. 3.8b "exact PDF").

use crate::correlate::grid_windows;
use crate::error::Result;
use crate::geom::{Grid, View};
use crate::pdf::Pdf;
use crate::rheography::ViewPdfs;
use crate::scene::{SceneSpec, exact_pdf};
use rayon::prelude::*;

/// Exact PDFs of every window of `view` over `window`-pixel windows, on a support sized to
/// the scene's fastest motion (plus 2 px): "no more than the scene needs".
///
/// # Errors
/// [`crate::Error::Config`] when the view is not axis-aligned or misses the grid.
pub fn exact_view_pdfs(scene: &SceneSpec, view: &View, grid: &Grid, window: usize, lag: usize) -> Result<ViewPdfs> {
    let windows = grid_windows(view, grid, window)?;
    let lag_time = lag as f64 * scene.dt;
    let m = (scene.max_speed() * lag_time / view.pixel_size).ceil() as usize + 2;
    let (cu, ru) = view.in_plane();
    let pdfs = windows
        .par_iter()
        .map(|w| {
            if w.excluded.is_some() {
                return None;
            }
            let f = exact_pdf(scene, view, w.center, window as f64, m, lag_time);
            (f.sum() > 0.0).then(|| Pdf {
                f,
                row_axis: ru.into(),
                col_axis: cu.into(),
                pixel_size: view.pixel_size,
                dt: scene.dt,
                lag,
            })
        })
        .collect();
    Ok(ViewPdfs { view: view.clone(), windows, pdfs })
}
