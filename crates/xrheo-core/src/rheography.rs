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
use ndarray::{Array2, Array4};
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

pub mod footprint;
use footprint::footprint_shifts;

/// One view's windows and PDFs (`None` where a window is excluded or its PDF unusable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewPdfs {
    /// The view.
    pub view: View,
    /// Its windows (grid-indexed, see [`crate::correlate::grid_windows`]).
    pub windows: Vec<Window>,
    /// One PDF per window.
    pub pdfs: Vec<Option<Pdf>>,
    /// Per window the standard error of its PDF's mean, pixels per lag along (rows,
    /// columns), where known (the deconvolution's sampling error); empty when none is.
    #[serde(default)]
    pub mean_errors: Vec<Option<[f64; 2]>>,
    /// Per window where the texture it correlates sits, pixel (row, column)
    /// ([`crate::correlate::WindowCorrelation::centroid`]); empty or `None` where not
    /// measured, and the matching takes the chord-weighted centroid of the mask instead
    /// ([`crate::rheography::footprint`]).
    #[serde(default)]
    pub centroids: Vec<Option<[f64; 2]>>,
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
    /// `[nx, ny, nz, 3]` the velocity's uncertainty from the PDFs' (length/s): the standard
    /// deviation over [`MatchSettings::draws`] matches of the same slices in which each
    /// window's percentiles move together by a normal draw of its mean's error
    /// ([`ViewPdfs::mean_errors`]), the paths' seeds kept. NaN where undetermined; `None`
    /// when no draws were asked or no PDF has an error.
    pub uncertainty: Option<Array4<f64>>,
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
    let mut notes = Vec::new();
    let comps: Vec<usize> =
        (0..3).filter(|&c| by_beam.contains_key(&((c + 1) % 3)) && by_beam.contains_key(&((c + 2) % 3))).collect();
    for c in 0..3 {
        if !comps.contains(&c) {
            let (b1, b2) = (Axis::from_index((c + 1) % 3), Axis::from_index((c + 2) % 3));
            notes.push(format!(
                "{} ({}) not matched: it needs views with beams along {b1} and {b2}",
                ["u", "v", "w"][c],
                Axis::from_index(c)
            ));
        }
    }
    // Each window's mean moved from where its texture sits to its cells' centre.
    let shifts: HashMap<usize, Vec<[f64; 3]>> = by_beam
        .iter()
        .map(|(&b, v)| {
            let s = if set.footprint { footprint_shifts(v, grid, mask) } else { vec![[0.0; 3]; v.windows.len()] };
            (b, s)
        })
        .collect();
    // A point-source view's cell off the central ray sees its motion along the beam as a
    // lateral shift (View::lab_reading): a first match without draws gives that motion, a
    // second, with them, takes it out.
    let cone =
        comps.iter().any(|&c| [(c + 1) % 3, (c + 2) % 3].iter().any(|b| by_beam[b].view.point_source().is_some()));
    let slices: usize = comps.iter().map(|&c| grid.cells[c]).sum();
    let passes = if cone { 2 } else { 1 };
    let prior = if cone {
        let first = MatchSettings { draws: 0, ..*set };
        let p =
            match_components(grid, mask, &by_beam, &shifts, &comps, &first, None, &|d| progress(d, passes * slices))?;
        // Each point-source view whose beam's component went unmatched.
        for b in 0..3 {
            let Some(v) = by_beam.get(&b).filter(|v| v.view.point_source().is_some()) else { continue };
            if !p.matched[b] && comps.iter().any(|&c| c != b) {
                notes.push(format!(
                    "view `{}` has a point source, but {} is not matched: the lateral shift its cells' motion \
                     along its beam gives is left in",
                    v.view.name,
                    ["u", "v", "w"][b]
                ));
            }
        }
        Some(p.velocity)
    } else {
        None
    };
    let done = if cone { slices } else { 0 };
    let out = match_components(grid, mask, &by_beam, &shifts, &comps, set, prior.as_ref(), &|d| {
        progress(done + d, passes * slices)
    })?;
    Ok(Reconstruction { notes, ..out })
}

/// What the cell `idx` adds to view `v`'s candidates of component `c`: nothing for parallel
/// rays; for a point source the lateral shift its motion along the beam gives off the
/// central ray, `coupling · v_beam` ([`View::lab_reading`]) with `v_beam` from `prior`, the
/// cell's velocity component `beam` of a first match (0 where unknown). The magnification
/// factor is not applied per cell: which depth a candidate belongs to is what the matching
/// guesses, and scaling a misplaced candidate by its cell's magnification adds that cell's
/// deviation instead of removing the candidate's (measured in docs/results.md).
fn offset(v: &View, grid: &Grid, idx: [usize; 3], c: usize, beam: usize, prior: Option<&Array4<f64>>) -> f64 {
    let (_, coupling) = v.lab_reading(&grid.center(idx), Axis::from_index(c));
    let along = prior.map_or(0.0, |p| p[[idx[0], idx[1], idx[2], beam]] * v.beam.sign());
    if along.is_finite() { coupling * along } else { 0.0 }
}

/// Matches the components `comps`, every view's candidates moved by its windows' `shifts`
/// (by beam axis, parallel to its windows) and read through `prior` (see [`offset`]);
/// `progress(slices done)`. The fields of [`Reconstruction`] but its notes.
#[allow(clippy::too_many_arguments)]
fn match_components(
    grid: &Grid,
    mask: Option<&Mask>,
    by_beam: &HashMap<usize, &ViewPdfs>,
    shifts: &HashMap<usize, Vec<[f64; 3]>>,
    comps: &[usize],
    set: &MatchSettings,
    prior: Option<&Array4<f64>>,
    progress: &dyn Fn(usize),
) -> Result<Reconstruction> {
    let [nx, ny, nz] = grid.cells;
    let mut out = Reconstruction {
        velocity: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        matching_error: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        path_spread: Array4::from_elem((nx, ny, nz, 3), f64::NAN),
        uncertainty: None,
        matched: [false; 3],
        slices: Vec::new(),
        notes: Vec::new(),
    };
    let has_errors = set.draws >= 2 && by_beam.values().any(|v| v.mean_errors.iter().any(Option::is_some));
    let mut done = 0;
    for &c in comps {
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
            let cone = va.view.point_source().is_some() || vb.view.point_source().is_some();
            let (mut ca, mut cb) = (vec![0usize; nq], vec![0usize; np]);
            for &(p, q) in &cells {
                ca[q] += 1;
                cb[p] += 1;
            }
            // A window's percentiles; in draw `k` moved by k's normal draw of its mean's error.
            let cand = |v: &ViewPdfs, l: &HashMap<[usize; 2], usize>, t: usize, n: usize, k: Option<u64>| {
                if n == 0 {
                    return Vec::new();
                }
                let Some(w) = window(v, l, s, t) else { return Vec::new() };
                let Some(mut x) = v.pdfs[w].as_ref().and_then(|p| p.percentiles(c, n)) else { return Vec::new() };
                let moved = v.view.beam_axis().and_then(|b| shifts.get(&b.index())).map_or(0.0, |s| s[w][c]);
                x.iter_mut().for_each(|v| *v += moved);
                if let (Some(k), Some(Some(e)), Some(p)) = (k, v.mean_errors.get(w), &v.pdfs[w]) {
                    let seed = set.seed ^ (k << 40) ^ ((c as u64) << 32) ^ ((s as u64) << 16) ^ w as u64;
                    let z: f64 = rand_distr::StandardNormal.sample(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
                    let shift = z * p.velocity_spread(*e)[c];
                    x.iter_mut().for_each(|v| *v += shift);
                }
                x
            };
            // What each cell adds to the two views' candidates, the same in every draw.
            let offsets: Vec<[f64; 2]> = if cone {
                let of = |&(p, q): &(usize, usize)| {
                    let idx = at(p, q);
                    [offset(&va.view, grid, idx, c, b1, prior), offset(&vb.view, grid, idx, c, b2, prior)]
                };
                cells.iter().map(of).collect()
            } else {
                Vec::new()
            };
            let slice = |k: Option<u64>| {
                // View A has its beam along b1: its window q (along b2) covers cells (·, q).
                let a: Vec<Vec<f64>> = (0..nq).map(|q| cand(va, &la, q, ca[q], k)).collect();
                let b: Vec<Vec<f64>> = (0..np).map(|p| cand(vb, &lb, p, cb[p], k)).collect();
                let prob = SliceProblem { shape: [np, nq], a, b, cells: cells.clone(), offsets: offsets.clone() };
                match_slice(&prob, set, (c * 100_003 + s) as u64)
            };
            let m = slice(None)?;
            if has_errors {
                let mut sums = Array2::<f64>::zeros((np, nq));
                let mut squares = Array2::<f64>::zeros((np, nq));
                for k in 1..=set.draws as u64 {
                    let d = slice(Some(k))?;
                    ndarray::Zip::from(&mut sums).and(&mut squares).and(&d.value).for_each(|s, q, &v| {
                        *s += v;
                        *q += v * v;
                    });
                }
                let n = set.draws as f64;
                let u = out.uncertainty.get_or_insert_with(|| Array4::from_elem((nx, ny, nz, 3), f64::NAN));
                for &(p, q) in &cells {
                    let idx = at(p, q);
                    let var = (squares[[p, q]] - sums[[p, q]].powi(2) / n) / (n - 1.0);
                    u[[idx[0], idx[1], idx[2], c]] = var.max(0.0).sqrt();
                }
            }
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
            progress(done);
        }
        out.matched[c] = true;
    }
    Ok(out)
}
