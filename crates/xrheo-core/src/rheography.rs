//! Two or three views → the 3-D velocity field, slice by slice (thesis §3.2.3, §4.3.4).
//!
//! Component c is matched from the two views whose beams are the other two axes, slice by
//! slice along c (w = Z from the X and Y views, as in eq. 3.13/4.5). Cells outside the mask
//! are never filled; a window's PDF gives one percentile (eq. 3.14) per masked cell on its ray.

use crate::correlate::Window;
use crate::error::{Error, Result};
use crate::geom::{Axis, Grid, Mask, View};
use crate::matching::{MatchSettings, SliceProblem, match_slice};
use crate::pdf::Pdf;
use crate::warning::Warning;
use ndarray::Array4;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// One view's windows and PDFs (`None` where a window is excluded or its PDF unusable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewPdfs {
    /// The view.
    pub view: View,
    /// Its windows (grid-indexed, see [`crate::correlate::grid_windows`]).
    pub windows: Vec<Window>,
    /// One PDF per window.
    pub pdfs: Vec<Option<Pdf>>,
}

/// What happened in one slice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceReport {
    /// Component (0 = u, 1 = v, 2 = w).
    pub component: usize,
    /// Slice index along the component's axis.
    pub slice: usize,
    /// Mean total matching error E of the best paths (length/s).
    pub total_error: f64,
    /// Median path spread over the candidates' spread.
    pub spread_ratio: f64,
    /// True when `spread_ratio` exceeds the warning level: placement not unique.
    pub non_unique: bool,
    /// Masked cells left undetermined (no usable PDF on one of their rays).
    pub undetermined: usize,
}

/// A reconstructed field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reconstruction {
    /// `[nx, ny, nz, 3]` velocity (length/s), NaN where undetermined or outside the mask.
    pub velocity: Array4<f64>,
    /// `[nx, ny, nz, 3]` mean pair error ε per component (length/s).
    pub matching_error: Array4<f64>,
    /// `[nx, ny, nz, 3]` spread of the best paths' values per component (length/s).
    pub path_spread: Array4<f64>,
    /// Which components were matched.
    pub matched: [bool; 3],
    /// Per-slice reports.
    pub slices: Vec<SliceReport>,
    /// Human-readable notes (components not matched and why).
    pub notes: Vec<String>,
}

impl Reconstruction {
    /// The components whose placement is not unique in some slices
    /// ([`Warning::NonUnique`]).
    pub fn non_unique_warnings(&self) -> Vec<Warning> {
        (0..3)
            .filter_map(|c| {
                let slices: Vec<usize> =
                    self.slices.iter().filter(|r| r.component == c && r.non_unique).map(|r| r.slice).collect();
                (!slices.is_empty()).then_some(Warning::NonUnique { component: c, slices })
            })
            .collect()
    }
}

fn cell_masked(grid: &Grid, mask: Option<&Mask>, idx: [usize; 3]) -> bool {
    mask.is_none_or(|m| m.contains(&grid.center(idx)))
}

/// Matches every component the views allow. `progress(done, total)` after each slice.
///
/// # Errors
/// [`Error::Config`] when views are not axis-aligned or two views share a beam axis;
/// [`Error::Invalid`] for bad settings.
pub fn reconstruct(
    grid: &Grid,
    mask: Option<&Mask>,
    views: &[ViewPdfs],
    set: &MatchSettings,
    progress: &dyn Fn(usize, usize),
) -> Result<Reconstruction> {
    set.validate()?;
    let mut by_beam: HashMap<usize, &ViewPdfs> = HashMap::new();
    for v in views {
        let b = v
            .view
            .beam_axis()
            .ok_or_else(|| Error::config(format!("view `{}`", v.view.name), "matching needs axis-aligned views"))?;
        if by_beam.insert(b.index(), v).is_some() {
            return Err(Error::config(format!("view `{}`", v.view.name), format!("two views have beams along {b}")));
        }
    }
    let [nx, ny, nz] = grid.cells;
    let mut out = Reconstruction {
        velocity: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        matching_error: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        path_spread: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        matched: [false; 3],
        slices: Vec::new(),
        notes: Vec::new(),
    };
    let comps: Vec<usize> =
        (0..3).filter(|&c| by_beam.contains_key(&((c + 1) % 3)) && by_beam.contains_key(&((c + 2) % 3))).collect();
    for c in 0..3 {
        if !comps.contains(&c) {
            let (b1, b2) = (Axis::from_index((c + 1) % 3), Axis::from_index((c + 2) % 3));
            out.notes.push(format!(
                "{} ({}) not matched: it needs views with beams along {b1} and {b2}",
                ["u", "v", "w"][c],
                Axis::from_index(c)
            ));
        }
    }
    let total: usize = comps.iter().map(|&c| grid.cells[c]).sum();
    let mut done = 0;
    for &c in &comps {
        // The other two axes, ascending: view A looks along b1, view B along b2.
        let (b1, b2) = if c == 0 {
            (1, 2)
        } else if c == 1 {
            (0, 2)
        } else {
            (0, 1)
        };
        let (va, vb) = (by_beam[&b1], by_beam[&b2]);
        let lookup = |v: &ViewPdfs| -> HashMap<[usize; 2], usize> {
            v.windows.iter().enumerate().map(|(i, w)| (w.index, i)).collect()
        };
        let (la, lb) = (lookup(va), lookup(vb));
        // Window of view `v` (beam `beam`) at coordinate s along c and t along the third axis.
        let window = |v: &ViewPdfs, l: &HashMap<[usize; 2], usize>, s: usize, t: usize| -> Option<usize> {
            let key = if v.view.columns.axis().map(|a| a.index()) == Some(c) { [s, t] } else { [t, s] };
            l.get(&key).copied()
        };
        for s in 0..grid.cells[c] {
            let (np, nq) = (grid.cells[b1], grid.cells[b2]);
            let at = |p: usize, q: usize| {
                let mut idx = [0; 3];
                idx[c] = s;
                idx[b1] = p;
                idx[b2] = q;
                idx
            };
            let cells: Vec<(usize, usize)> = (0..np)
                .flat_map(|p| (0..nq).map(move |q| (p, q)))
                .filter(|&(p, q)| cell_masked(grid, mask, at(p, q)))
                .collect();
            let (mut ca, mut cb) = (vec![0usize; nq], vec![0usize; np]);
            for &(p, q) in &cells {
                ca[q] += 1;
                cb[p] += 1;
            }
            let cand = |v: &ViewPdfs, l: &HashMap<[usize; 2], usize>, t: usize, n: usize| -> Vec<f64> {
                if n == 0 {
                    return Vec::new();
                }
                window(v, l, s, t)
                    .and_then(|w| v.pdfs[w].as_ref())
                    .and_then(|p| p.percentiles(c, n))
                    .unwrap_or_default()
            };
            // View A has its beam along b1: its window q (along b2) covers cells (·, q).
            let a: Vec<Vec<f64>> = (0..nq).map(|q| cand(va, &la, q, ca[q])).collect();
            let b: Vec<Vec<f64>> = (0..np).map(|p| cand(vb, &lb, p, cb[p])).collect();
            let prob = SliceProblem { shape: [np, nq], a, b, cells: cells.clone() };
            let m = match_slice(&prob, set, (c * 100_003 + s) as u64)?;
            let mut undetermined = 0;
            for &(p, q) in &cells {
                let idx = at(p, q);
                let v = m.value[[p, q]];
                if v.is_nan() {
                    undetermined += 1;
                    continue;
                }
                out.velocity[[idx[0], idx[1], idx[2], c]] = v;
                out.matching_error[[idx[0], idx[1], idx[2], c]] = m.error[[p, q]];
                out.path_spread[[idx[0], idx[1], idx[2], c]] = m.spread[[p, q]];
            }
            let e = m.best_errors.iter().sum::<f64>() / m.best_errors.len().max(1) as f64;
            out.slices.push(SliceReport {
                component: c,
                slice: s,
                total_error: e,
                spread_ratio: m.spread_ratio,
                non_unique: m.spread_ratio > set.spread_warning,
                undetermined,
            });
            done += 1;
            progress(done, total);
        }
        out.matched[c] = true;
    }
    Ok(out)
}
