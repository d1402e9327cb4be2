//! Interrogation windows: where each sits on a view's image, and which are excluded.

use crate::error::{Error, Result};
use crate::geom::{Grid, View};
use serde::{Deserialize, Serialize};

/// One interrogation window on an image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Grid indices `[along the columns axis, along the rows axis]` (or a running index).
    pub index: [usize; 2],
    /// Centre in continuous pixel coordinates (row, column).
    pub center: (f64, f64),
    /// Pixel rows `start..end` after clipping to the image.
    pub rows: (usize, usize),
    /// Pixel columns `start..end` after clipping.
    pub cols: (usize, usize),
    /// Why the window is excluded, if it is.
    pub excluded: Option<String>,
}

/// The windows of an axis-aligned view centred on the projections of the grid's cell
/// centres (docs/design.md). A window with less than half its area inside the image is excluded.
///
/// # Errors
/// [`Error::Config`] when the view is not axis-aligned or its image misses the grid.
pub fn grid_windows(view: &View, grid: &Grid, window: usize) -> Result<Vec<Window>> {
    let (ca, ra) = match (view.columns.axis(), view.rows.axis(), view.beam.axis()) {
        (Some(c), Some(r), Some(_)) => (c.index(), r.index()),
        _ => {
            return Err(Error::config(
                format!("view `{}`", view.name),
                "reconstruction needs axis-aligned beam, columns and rows",
            ));
        }
    };
    let [nr, nc] = view.size;
    let mut out = Vec::new();
    for ir in 0..grid.cells[ra] {
        for ic in 0..grid.cells[ca] {
            let mut idx = [0usize; 3];
            idx[ca] = ic;
            idx[ra] = ir;
            let (r, c) = view.to_pixel(&grid.center(idx));
            let (r0, c0) =
                ((r - window as f64 / 2.0 + 0.5).floor() as isize, (c - window as f64 / 2.0 + 0.5).floor() as isize);
            let clip = |a: isize, n: usize| {
                (a.clamp(0, n as isize) as usize, (a + window as isize).clamp(0, n as isize) as usize)
            };
            let (rows, cols) = (clip(r0, nr), clip(c0, nc));
            let area = (rows.1 - rows.0) * (cols.1 - cols.0);
            let excluded = (2 * area < window * window)
                .then(|| format!("only {area} of {} pixels inside the image", window * window));
            out.push(Window { index: [ic, ir], center: (r, c), rows, cols, excluded });
        }
    }
    if out.iter().all(|w| w.excluded.is_some()) {
        let name = match &view.stack {
            Some(stack) => format!("view `{}` (stack {stack})", view.name),
            None => format!("view `{}`", view.name),
        };
        let msg = if window > nr.min(nc) {
            format!(
                "the {window}×{window} px interrogation windows are larger than the {nr}×{nc} px image: expected a \
                 correlation window of at most {} px",
                nr.min(nc)
            )
        } else {
            "no interrogation window lies inside the image: the grid falls outside the view".to_string()
        };
        return Err(Error::config(name, msg));
    }
    Ok(out)
}

/// Regular windows of side `window` every `step` pixels over an image (for benchmarks and
/// image-only analyses); `index` is `[column number, row number]`.
pub fn regular_windows(shape: [usize; 2], window: usize, step: usize) -> Vec<Window> {
    let step = step.max(1);
    let mut out = Vec::new();
    let (mut ir, mut r0) = (0, 0);
    while r0 + window <= shape[0] {
        let (mut ic, mut c0) = (0, 0);
        while c0 + window <= shape[1] {
            let center = (r0 as f64 + (window as f64 - 1.0) / 2.0, c0 as f64 + (window as f64 - 1.0) / 2.0);
            out.push(Window {
                index: [ic, ir],
                center,
                rows: (r0, r0 + window),
                cols: (c0, c0 + window),
                excluded: None,
            });
            c0 += step;
            ic += 1;
        }
        r0 += step;
        ir += 1;
    }
    out
}
