//! Random-path matching of two orthogonal views, slice by slice (thesis eqs. 3.15–3.17,
//! after Baker et al. 2018).
//!
//! In one slice, cell (p, q) must take one unused candidate of view A's window q (whose ray
//! runs along p) and one of view B's window p (ray along q). A path visits the cells in a
//! random order and at each takes the closest remaining pair, `ε = |a − b|` (eq. 3.16),
//! assigning `(a + b)/2` (eq. 3.17); its error is `E = Σ ε` (eq. 3.15). Each window's
//! remaining candidates stay sorted, so the closest pair is found by a linear merge:
//! O(N) per cell and O(N³) per path instead of O(N⁴).
//!
//! `paths` paths run in parallel (rayon); the `best` of lowest E are averaged. Every path's
//! random order comes from `(seed, slice, path index)` alone, so the result is bit-identical
//! for any number of threads. `path_spread` — the standard deviation of a cell's value over
//! the best paths — measures how non-unique the placement is.

use crate::error::{Error, Result};
use ndarray::Array2;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus, seq::SliceRandom};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Matching parameters (thesis defaults: 5000 paths, best 50).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MatchSettings {
    /// Random paths per slice.
    pub paths: usize,
    /// Lowest-error paths averaged.
    pub best: usize,
    /// Seed of every path's random order.
    pub seed: u64,
    /// A slice whose median path spread exceeds this fraction of its candidates' spread
    /// is reported as non-unique. Calibrated on the thesis' chapter-3 flow from exact PDFs:
    /// the median ratio is 0.29 with beams at 45° to the antisymmetry lines and 0.79 along
    /// them; 0.5 separates the two.
    pub spread_warning: f64,
    /// Matches of every slice with the PDFs moved by draws of their means' errors, for
    /// the velocity's uncertainty ([`crate::rheography::Reconstruction::uncertainty`]);
    /// fewer than 2: none. Each draw costs one more match.
    pub draws: usize,
    /// What a cell's value is over the best paths.
    pub statistic: PathStatistic,
    /// Shift the matched values so that every window's cells average to its candidates'
    /// mean, in both views ([`honour_window_means`]); on by default (exact PDFs of a rigid
    /// rotation: m/m_RBM 0.90 without, 0.964 with, which is what the windows' own means
    /// give).
    pub window_means: bool,
    /// Move each window's mean from its material's centroid to its cells' centre before
    /// matching ([`crate::rheography::footprint::footprint_shifts`]); on by default.
    pub footprint: bool,
}

/// A cell's value from its values on the best paths.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PathStatistic {
    /// Their mean (the thesis' eq. 3.17 averaged over the best paths).
    #[default]
    Mean,
    /// Their median.
    Median,
    /// The value on the single lowest-error path.
    Best,
}

impl Default for MatchSettings {
    fn default() -> Self {
        MatchSettings {
            paths: 5000,
            best: 50,
            seed: 2018,
            spread_warning: 0.5,
            draws: 10,
            statistic: PathStatistic::Mean,
            window_means: true,
            footprint: true,
        }
    }
}

impl MatchSettings {
    /// Checks `1 ≤ best ≤ paths`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if self.paths == 0 || self.best == 0 || self.best > self.paths {
            return Err(Error::invalid(
                "paths/best",
                format!("expected 1 ≤ best ≤ paths, got best {} and paths {}", self.best, self.paths),
            ));
        }
        Ok(())
    }
}

/// One slice to match.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceProblem {
    /// `[np, nq]`.
    pub shape: [usize; 2],
    /// View A's candidates per window q (cells (·, q)), any order; empty when the window
    /// is excluded (its cells stay undetermined).
    pub a: Vec<Vec<f64>>,
    /// View B's candidates per window p (cells (p, ·)).
    pub b: Vec<Vec<f64>>,
    /// The cells with material, `(p, q)`.
    pub cells: Vec<(usize, usize)>,
    /// Per cell (in `cells` order) what it adds to view A's and view B's candidates before
    /// comparing them; empty: nothing (parallel rays). A cone-beam view's cell off the
    /// central ray sees its motion along the beam as a lateral shift
    /// ([`crate::geom::View::lab_reading`]), the same whichever candidate it takes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub offsets: Vec<[f64; 2]>,
}

/// The matched slice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceMatch {
    /// The best paths' values by [`MatchSettings::statistic`] (their mean by default); NaN
    /// where there is no cell or no candidate.
    pub value: Array2<f64>,
    /// Mean `ε` of the cell over the best paths.
    pub error: Array2<f64>,
    /// Standard deviation of the cell's value over the best paths.
    pub spread: Array2<f64>,
    /// `E` of the best paths, ascending.
    pub best_errors: Vec<f64>,
    /// Standard deviation of all candidates (the scale `spread` is compared with).
    pub candidate_spread: f64,
    /// Median of `spread` over cells relative to `candidate_spread`.
    pub spread_ratio: f64,
}

struct Flat {
    data: Vec<f64>,
    start: Vec<usize>,
    len: Vec<usize>,
}

impl Flat {
    fn new(v: &[Vec<f64>]) -> Flat {
        let mut data = Vec::new();
        let mut start = Vec::new();
        let mut len = Vec::new();
        for w in v {
            start.push(data.len());
            len.push(w.len());
            let mut s = w.clone();
            s.sort_by(f64::total_cmp);
            data.extend(s);
        }
        Flat { data, start, len }
    }
}

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// One path; writes `(value, ε)` per cell (in `cells` order) into `out` when given.
///
/// On x86-64 CPUs with AVX2 the same code runs compiled for AVX2 (4 f64 lanes instead of
/// SSE2's 2 in [`closest_pair`]). Only exact operations (subtract, abs, compare) decide the
/// pairs and the sums run in the same order, so both builds give bit-identical results.
fn run_path(prob: &SliceProblem, a0: &Flat, b0: &Flat, seed: u64, out: Option<&mut [(f64, f64)]>) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { run_path_avx2(prob, a0, b0, seed, out) };
    }
    path_body(prob, a0, b0, seed, out)
}

/// [`path_body`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_path_avx2(prob: &SliceProblem, a0: &Flat, b0: &Flat, seed: u64, out: Option<&mut [(f64, f64)]>) -> f64 {
    path_body(prob, a0, b0, seed, out)
}

#[inline(always)]
fn path_body(prob: &SliceProblem, a0: &Flat, b0: &Flat, seed: u64, mut out: Option<&mut [(f64, f64)]>) -> f64 {
    let mut order: Vec<usize> = (0..prob.cells.len()).collect();
    order.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
    let mut a = a0.data.clone();
    let mut b = b0.data.clone();
    let mut la = a0.len.clone();
    let mut lb = b0.len.clone();
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    let mut total = 0.0;
    for &ci in &order {
        let (p, q) = prob.cells[ci];
        let (sa, na, sb, nb) = (a0.start[q], la[q], b0.start[p], lb[p]);
        if na == 0 || nb == 0 {
            if let Some(o) = out.as_deref_mut() {
                o[ci] = (f64::NAN, f64::NAN);
            }
            continue;
        }
        let (mut wa, mut wb) = (&a[sa..sa + na], &b[sb..sb + nb]);
        if let Some(&[oa, ob]) = prob.offsets.get(ci) {
            ta.clear();
            ta.extend(wa.iter().map(|&x| x + oa));
            tb.clear();
            tb.extend(wb.iter().map(|&x| x + ob));
            (wa, wb) = (&ta, &tb);
        }
        let (best, bi, bj) = closest_pair(wa, wb);
        let v = 0.5 * (wa[bi] + wb[bj]);
        remove(&mut a[sa..sa + na], bi, a0.len[q]);
        remove(&mut b[sb..sb + nb], bj, b0.len[p]);
        la[q] -= 1;
        lb[p] -= 1;
        total += best;
        if let Some(o) = out.as_deref_mut() {
            o[ci] = (v, best);
        }
    }
    total
}

/// The pair `(i, j)` with the smallest `|a_i − b_j|` (both lists ascending when the merge is
/// taken; see [`remove`]).
///
/// The linear merge is O(na + nb), but it is one dependency chain (load, compare, step:
/// ~10 cycles a step); all na·nb pairs vectorise into independent lanes at under a cycle
/// a pair. So small windows take all pairs and large ones the merge: O(N) per cell, O(N³)
/// per path, as for the merge alone. The choice depends only on the list lengths, so
/// results stay deterministic; ties go to the first pair found (smallest j, then i, for all
/// pairs).
#[inline(always)]
fn closest_pair(a: &[f64], b: &[f64]) -> (f64, usize, usize) {
    if a.len() * b.len() > PAIRS_PER_MERGE_STEP * (a.len() + b.len()) {
        return closest_by_merge(a, b);
    }
    // m_j = min_i |a_i − b_j| over a block of LANES b's held in registers (padding +∞ never
    // wins): every lane is independent and nothing goes back to memory inside the loop over
    // a; then the block's smallest m_j, ties to the smallest j.
    const LANES: usize = 16;
    let (mut best, mut bj) = (f64::INFINITY, 0);
    for (c, chunk) in b.chunks(LANES).enumerate() {
        let mut y = [f64::INFINITY; LANES];
        y[..chunk.len()].copy_from_slice(chunk);
        let mut m = [f64::INFINITY; LANES];
        for &x in a {
            for (ml, &yl) in m.iter_mut().zip(&y) {
                let v = (x - yl).abs();
                *ml = if v < *ml { v } else { *ml };
            }
        }
        for (l, &v) in m[..chunk.len()].iter().enumerate() {
            if v < best {
                best = v;
                bj = c * LANES + l;
            }
        }
    }
    let y = b[bj];
    let bi = a.iter().position(|&x| (x - y).abs() == best).unwrap_or(0);
    (best, bi, bj)
}

/// Removes candidate `i` of a window that started with `len` candidates. Only a window
/// that started with more than [`PAIRS_PER_MERGE_STEP`] can ever take the merge of
/// [`closest_pair`] (both lists must be longer than that), so only such a window is kept
/// sorted by shifting; the others let the last candidate take the freed place.
fn remove(w: &mut [f64], i: usize, len: usize) {
    if len > PAIRS_PER_MERGE_STEP {
        w.copy_within(i + 1.., i);
    } else {
        w[i] = w[w.len() - 1];
    }
}

/// Pairs that cost about one merge step: all pairs won at every size measured (21 and 41
/// candidates per window, 26 % and 10 % faster), so the merge only takes over beyond ~48.
const PAIRS_PER_MERGE_STEP: usize = 24;

/// The linear merge of two ascending lists (eq. 3.15's closest pair in O(na + nb)).
fn closest_by_merge(a: &[f64], b: &[f64]) -> (f64, usize, usize) {
    let (mut i, mut j, mut best, mut bi, mut bj) = (0, 0, f64::INFINITY, 0, 0);
    while i < a.len() && j < b.len() {
        let d = a[i] - b[j];
        if d.abs() < best {
            best = d.abs();
            bi = i;
            bj = j;
        }
        if d < 0.0 { i += 1 } else { j += 1 }
    }
    (best, bi, bj)
}

/// Matches one slice; `slice_id` decorrelates the paths of different slices.
///
/// # Errors
/// [`Error::Invalid`] when a window's candidate count differs from its number of cells,
/// or the settings are out of range.
pub fn match_slice(prob: &SliceProblem, set: &MatchSettings, slice_id: u64) -> Result<SliceMatch> {
    set.validate()?;
    let [np, nq] = prob.shape;
    if prob.a.len() != nq || prob.b.len() != np {
        return Err(Error::invalid(
            "slice",
            format!("{} A windows and {} B windows for a {np}×{nq} slice", prob.a.len(), prob.b.len()),
        ));
    }
    let (mut ca, mut cb) = (vec![0usize; nq], vec![0usize; np]);
    for &(p, q) in &prob.cells {
        if p >= np || q >= nq {
            return Err(Error::invalid("slice", format!("cell ({p}, {q}) outside {np}×{nq}")));
        }
        ca[q] += 1;
        cb[p] += 1;
    }
    for (q, w) in prob.a.iter().enumerate() {
        if !w.is_empty() && w.len() != ca[q] {
            return Err(Error::invalid("slice", format!("window A{q} has {} candidates for {} cells", w.len(), ca[q])));
        }
    }
    for (p, w) in prob.b.iter().enumerate() {
        if !w.is_empty() && w.len() != cb[p] {
            return Err(Error::invalid("slice", format!("window B{p} has {} candidates for {} cells", w.len(), cb[p])));
        }
    }
    if prob.a.iter().chain(prob.b.iter()).flatten().any(|v| !v.is_finite()) {
        return Err(Error::invalid("slice", "candidates must be finite"));
    }
    if !prob.offsets.is_empty() && prob.offsets.len() != prob.cells.len() {
        return Err(Error::invalid("slice", format!("{} offsets for {} cells", prob.offsets.len(), prob.cells.len())));
    }
    if prob.offsets.iter().flatten().any(|o| !o.is_finite()) {
        return Err(Error::invalid("slice", "offsets must be finite"));
    }
    let (fa, fb) = (Flat::new(&prob.a), Flat::new(&prob.b));
    let base = splitmix(set.seed ^ splitmix(slice_id));
    let seed_of = |k: usize| splitmix(base ^ (k as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
    let mut errs: Vec<(f64, usize)> =
        (0..set.paths).into_par_iter().map(|k| (run_path(prob, &fa, &fb, seed_of(k), None), k)).collect();
    errs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    errs.truncate(set.best);
    let n = prob.cells.len();
    let runs: Vec<Vec<(f64, f64)>> = errs
        .par_iter()
        .map(|&(_, k)| {
            let mut o = vec![(f64::NAN, f64::NAN); n];
            run_path(prob, &fa, &fb, seed_of(k), Some(&mut o));
            o
        })
        .collect();
    let mut value = Array2::from_elem((np, nq), f64::NAN);
    let mut error = Array2::from_elem((np, nq), f64::NAN);
    let mut spread = Array2::from_elem((np, nq), f64::NAN);
    let kb = runs.len() as f64;
    let mut spreads = Vec::new();
    for (ci, &(p, q)) in prob.cells.iter().enumerate() {
        if runs.iter().any(|r| r[ci].0.is_nan()) {
            continue;
        }
        let m = runs.iter().map(|r| r[ci].0).sum::<f64>() / kb;
        let e = runs.iter().map(|r| r[ci].1).sum::<f64>() / kb;
        let s = (runs.iter().map(|r| (r[ci].0 - m).powi(2)).sum::<f64>() / kb).sqrt();
        value[[p, q]] = match set.statistic {
            PathStatistic::Mean => m,
            PathStatistic::Best => runs[0][ci].0,
            PathStatistic::Median => {
                let mut v: Vec<f64> = runs.iter().map(|r| r[ci].0).collect();
                v.sort_by(f64::total_cmp);
                let h = v.len() / 2;
                if v.len() % 2 == 1 { v[h] } else { 0.5 * (v[h - 1] + v[h]) }
            }
        };
        error[[p, q]] = e;
        spread[[p, q]] = s;
        spreads.push(s);
    }
    if set.window_means {
        honour_window_means(&mut value, prob);
    }
    let all: Vec<f64> = prob.a.iter().chain(prob.b.iter()).flatten().copied().collect();
    let mean = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let candidate_spread = (all.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / all.len().max(1) as f64).sqrt();
    spreads.sort_by(f64::total_cmp);
    let med = spreads.get(spreads.len() / 2).copied().unwrap_or(0.0);
    let spread_ratio = if candidate_spread > 0.0 { med / candidate_spread } else { 0.0 };
    Ok(SliceMatch {
        value,
        error,
        spread,
        best_errors: errs.iter().map(|e| e.0).collect(),
        candidate_spread,
        spread_ratio,
    })
}

/// Shifts the matched values so that the cells of every window average to the mean of
/// its candidates (its PDF's mean; a cell's value less its offset, [`SliceProblem::offsets`]), in both views: alternating projections onto the two
/// sets of window means (each window's cells shifted by what their mean lacks), as
/// simultaneous-iteration tomography does with ray sums. Eq. 3.17 gives a cell
/// `(a + b)/2`, and where a window's closest partners run out its cells take partners
/// from nearer the other window's middle, which pulls gradients flat; the window means,
/// which the PDFs carry exactly, undo that. Stops when no window moves by more than 1e-9
/// of the candidates' spread, or after 200 rounds.
pub fn honour_window_means(value: &mut Array2<f64>, prob: &SliceProblem) {
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let (ma, mb): (Vec<Option<f64>>, Vec<Option<f64>>) =
        (prob.a.iter().map(|w| mean(w)).collect(), prob.b.iter().map(|w| mean(w)).collect());
    let scale = prob.a.iter().chain(&prob.b).flatten().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    let (np, nq) = value.dim();
    let mut offsets = Array2::from_elem((np, nq), [0.0; 2]);
    for (&c, o) in prob.cells.iter().zip(&prob.offsets) {
        offsets[c] = *o;
    }
    for _ in 0..200 {
        let mut moved = 0.0f64;
        for (q, target) in ma.iter().enumerate() {
            let Some(t) = target else { continue };
            moved = moved.max(shift_to(value, (0..np).map(|p| ((p, q), offsets[[p, q]][0])), *t));
        }
        for (p, target) in mb.iter().enumerate() {
            let Some(t) = target else { continue };
            moved = moved.max(shift_to(value, (0..nq).map(|q| ((p, q), offsets[[p, q]][1])), *t));
        }
        if moved <= 1e-9 * scale {
            break;
        }
    }
}

/// Adds to the finite values of `cells` what the candidates they stand for (the value less
/// the cell's offset) lack of `target` on average; returns the shift.
fn shift_to(value: &mut Array2<f64>, cells: impl Iterator<Item = ((usize, usize), f64)> + Clone, target: f64) -> f64 {
    let (sum, n) = cells
        .clone()
        .filter(|&(c, _)| value[c].is_finite())
        .fold((0.0, 0usize), |(s, n), (c, o)| (s + (value[c] - o), n + 1));
    if n == 0 {
        return 0.0;
    }
    let d = target - sum / n as f64;
    for (c, _) in cells {
        if value[c].is_finite() {
            value[c] += d;
        }
    }
    d.abs()
}

#[cfg(test)]
mod tests;
