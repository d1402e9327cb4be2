//! Stages 2–4 for one view: stack → normalised frames → window correlations → PDFs,
//! with the quality flags and warnings of the failure regimes in docs/design.md.

use super::errors::{Blocking, blocking, growth_of, sampling_errors, width_errors};
use super::window::{Solved, solve_window};
use crate::correlate::{CorrelationSettings, correlate_stack, correlate_windows, grid_windows, shift_from_data};
use crate::deconvolve::{Deconvolution, DeconvolveSettings, MeanError, Model, ModelTest, PILE_UP, Status};
use crate::error::Result;
use crate::geom::{Grid, View};
use crate::pdf::Pdf;
use crate::rheography::ViewPdfs;
use crate::stack::{FrameSource, NormalisationChoice, Normalised};
use crate::warning::{Warning, Windows};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Static fraction above which a window's texture is reported as not moving, when it also
/// exceeds `3/pairs` (renewing texture averages to about `1/pairs`).
pub const STATIC_WARNING: f64 = 0.25;

/// Whether a window is usable (`flag`), tested the Gaussian (`test`) and kept the full PDF
/// (`r`).
fn rejects_gaussian(flag: &Option<Flag>, r: &Option<Deconvolution>, test: &Option<ModelTest>) -> bool {
    flag.is_none() && test.is_some() && r.as_ref().is_some_and(|d| d.model == Model::Full)
}

/// Whether `d` piles its probability up on the support's edge: more than `edge_mass` on
/// the outer ring, at densities near the PDF's peak ([`PILE_UP`]), motion beyond the
/// support rather than a tail.
fn piles_up(d: &Deconvolution, dec: &DeconvolveSettings) -> bool {
    d.edge_mass > dec.edge_mass && d.status != Status::NoData && d.edge_peak >= PILE_UP
}

/// Growth of the blocks' sampling error with the block length
/// ([`ViewDeconvolution::blocking`]) above which a warning says that pairs share their
/// configuration. Under independent pairs the ratio of two RMS estimates over a view's
/// windows scatters by some 10–30 % (the independent layered shear: 1.0 at 20 and 80
/// pairs); streamed stacks of 21 frames read 1.7–2.2.
pub const BLOCK_GROWTH: f64 = 1.5;

/// RMS sampling error of a view's per-window means (px per lag) above which a warning says
/// so: the means are then not good to a tenth of a pixel.
pub const SAMPLING_WARNING: f64 = 0.1;

/// Spread of a point-source view's magnification across the grid above which a parallel-ray
/// analysis of it is warned about ([`Warning::ParallelAnalysis`]): 1 %, the size of the
/// matching's own loss on a rigid rotation.
pub const CONE_WARNING: f64 = 0.01;

/// The magnifications of a point-source view at the grid's far and near sides.
pub fn magnification_range(view: &View, grid: &Grid) -> Option<(f64, f64)> {
    view.point_source()?;
    Some(
        grid.corners()
            .map(|c| view.magnification(&c))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| (lo.min(m), hi.max(m))),
    )
}

/// Why a window has no usable PDF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Flag {
    /// Less than half of it inside the image.
    OutsideImage,
    /// Flat in every pair (σ = 0: empty container, outside the sample).
    Flat,
    /// Cross-correlation peak below the quality threshold (texture-poor, noisy).
    LowQuality,
    /// The solver did not converge.
    NotConverged,
    /// Left to another shard of the run ([`deconvolve_shard`]).
    OtherShard,
}

/// One view deconvolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewDeconvolution {
    /// Windows and usable PDFs, ready for matching.
    pub pdfs: ViewPdfs,
    /// Per-window solver results (`None` for windows not solved).
    pub results: Vec<Option<Deconvolution>>,
    /// Per-window correlation quality (peak of C).
    pub quality: Vec<f64>,
    /// Per-window share of A(0) removed as the pixel-noise spike
    /// ([`crate::correlate::WindowCorrelation::pixel_noise`]; 0 where none was removed).
    pub pixel_noise: Vec<f64>,
    /// Per-window upper bound on the pixel noise from the frames' incoherence
    /// ([`crate::correlate::WindowCorrelation::pixel_noise_bound`]).
    #[serde(default)]
    pub pixel_noise_bound: Vec<Option<f64>>,
    /// Per-window share of texture that stays put over the stack (see
    /// [`crate::correlate::WindowCorrelation::static_fraction`]).
    pub static_fraction: Vec<Option<f64>>,
    /// Per-window sampling error of the PDF's mean, pixels per lag along (rows, columns):
    /// the larger of the two estimates of [`MeanError`] — the residual's, and the blocks'
    /// moderated by the view's other windows ([`crate::deconvolve::Prior`]) times the view's
    /// [`ViewDeconvolution::blocking`] growth — each a lower bound under its own blind
    /// spot ([`sampling_errors`]). `None` where a PDF is not usable, the estimate was off
    /// ([`crate::correlate::CorrelationSettings::sampling_error`]) or singular.
    pub sampling_error: Vec<Option<[f64; 2]>>,
    /// Per-window estimates behind [`ViewDeconvolution::sampling_error`].
    pub mean_errors: Vec<Option<MeanError>>,
    /// Per axis the RMS over the windows of the blocks' error at each block length,
    /// shortest first ([`MeanError::blocks`]), and its largest ratio to the first: how far
    /// pairs close in time share their grains' configuration. `None` without blocks.
    pub blocking: Option<Blocking>,
    /// Per-window flags (empty = usable).
    pub flags: Vec<Option<Flag>>,
    /// Per-window motion beyond the support: probability on the support edge above the
    /// warning level, piled up to near the PDF's peak ([`crate::deconvolve::edge_peak`]).
    pub edge: Vec<bool>,
    /// Per-window probability on the support edge above the warning level, but well below
    /// the peak: a tail or noise fitted at the largest shifts, not a pile-up.
    pub edge_tail: Vec<bool>,
    /// What the user should know of this view ([`Warning`]).
    pub warnings: Vec<Warning>,
    /// The normalisation the frames were given, and under `auto` why.
    pub normalisation: NormalisationChoice,
    /// The shift range S the correlations were computed on, and where it came from the
    /// data the first pair's peak offset it holds ([`crate::correlate::shift_from_data`]).
    pub shift: (usize, Option<usize>),
    /// Where the shift range came from the data and some windows' PDFs piled up on the
    /// support's edge that S/2 held them to: the larger shift range
    /// ([`crate::correlate::shift_cap`]) they were correlated and solved again at, and per
    /// window whether it was. Why: the first pair's peaks set S for most of the windows
    /// (their 90th percentile), and a flow that is faster in a few of them piles those
    /// PDFs up on the edge (OpenPIV's `test4`, one pair, 32 px windows: 140 of 3816 at
    /// S = 10 px).
    #[serde(default)]
    pub regrown: Option<(usize, Vec<bool>)>,
    /// Per window, where `auto` tried `log` ([`NormalisationChoice::tried_log`]): whether
    /// the window was correlated under the temporal mean instead, its texture staying
    /// still under `log` (static fraction above [`static_level`]); all `false` elsewhere.
    #[serde(default)]
    pub mean_windows: Vec<bool>,
    /// Per window under [`Model::Gaussian`], where the pairs gave two blocks or more: the
    /// test of the Gaussian against the full PDF by the blocks' noise ([`crate::deconvolve::simplest`]); the
    /// full PDF was kept where [`ModelTest::gaussian_excess`] is above 1. `None` elsewhere.
    #[serde(default)]
    pub model_tests: Vec<Option<ModelTest>>,
    /// Seconds spent normalising (the temporal-mean pass), correlating, deconvolving.
    pub seconds: [f64; 3],
    /// The windows `start..end` this run solved when it is a shard of a larger one
    /// ([`deconvolve_shard`]); `None` when it solved them all.
    #[serde(default)]
    pub shard: Option<[usize; 2]>,
}

impl ViewDeconvolution {
    /// How many usable windows tested the Gaussian ([`ViewDeconvolution::model_tests`])
    /// and kept the full PDF: those [`Warning::GaussianRejected`] names.
    pub fn gaussian_rejected(&self) -> usize {
        (0..self.results.len())
            .filter(|&i| rejects_gaussian(&self.flags[i], &self.results[i], &self.model_tests[i]))
            .count()
    }
    /// RMS over the usable windows (and their image axes with a support wider than one
    /// pixel) of [`ViewDeconvolution::sampling_error`], pixels per lag, with the number of
    /// windows; `None` without estimates.
    pub fn sampling_error_rms(&self) -> Option<(f64, usize)> {
        self.rms_over(&self.sampling_error)
    }
    /// [`ViewDeconvolution::sampling_error_rms`] of the widths' errors
    /// ([`ViewDeconvolution::width_error`]): windows of the one-point model have none.
    pub fn width_error_rms(&self) -> Option<(f64, usize)> {
        self.rms_over(&self.width_error())
    }
    fn rms_over(&self, errors: &[Option<[f64; 2]>]) -> Option<(f64, usize)> {
        let (mut sum, mut n, mut windows) = (0.0, 0usize, 0usize);
        for ((e, r), p) in errors.iter().zip(&self.results).zip(&self.pdfs.pdfs) {
            if let (Some(e), Some(r), Some(_)) = (e, r, p) {
                for (e, _) in e.iter().zip(r.support).filter(|&(_, m)| m > 0) {
                    sum += e * e;
                    n += 1;
                }
                windows += 1;
            }
        }
        (n > 0).then(|| ((sum / n as f64).sqrt(), windows))
    }
    /// How many windows were correlated and solved again at a larger shift range
    /// ([`ViewDeconvolution::regrown`]).
    pub fn regrown_windows(&self) -> usize {
        self.regrown.as_ref().map_or(0, |r| r.1.iter().filter(|&&g| g).count())
    }
    /// How many windows' automatic supports were grown on the correlation they had, their
    /// PDFs piled up on the first one's edge ([`crate::deconvolve::Deconvolution::grown_from`]).
    pub fn grown_windows(&self) -> usize {
        self.results.iter().flatten().filter(|d| d.grown_from.is_some()).count()
    }
    /// Per-window sampling error of the PDF's width ([`width_errors`]).
    pub fn width_error(&self) -> Vec<Option<[f64; 2]>> {
        width_errors(&self.mean_errors, growth_of(self.blocking.as_ref()))
    }
    /// Median over the solved windows of the share of A(0) removed as pixel noise: a
    /// noise figure of the view for summaries. `None` when no window was solved.
    pub fn median_pixel_noise(&self) -> Option<f64> {
        median(self.results.iter().zip(&self.pixel_noise).filter_map(|(r, &n)| r.as_ref().map(|_| n)).collect())
    }
    /// The median over the solved windows of [`ViewDeconvolution::pixel_noise_bound`], where
    /// one was formed.
    pub fn median_pixel_noise_bound(&self) -> Option<f64> {
        median(self.results.iter().zip(&self.pixel_noise_bound).filter_map(|(r, &n)| r.as_ref().and(n)).collect())
    }
}

/// The median of `v`; `None` when empty.
fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    Some(if v.len().is_multiple_of(2) { 0.5 * (v[k - 1] + v[k]) } else { v[k] })
}

/// Where the stage is, for progress bars.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Temporal mean over frames.
    Mean,
    /// Correlation over pairs.
    Correlate,
    /// Deconvolution over windows.
    Deconvolve,
    /// Correlation over pairs again, at the largest shift range, of the windows whose PDF
    /// piled up on the support's edge ([`ViewDeconvolution::regrown`]); not reached where
    /// none did.
    Regrow,
}

/// [`correlate_windows`] of the windows `only`, each under the normalisation it was given:
/// the temporal mean where `mean_windows`, else what `norm` gives now (`log` where it was
/// tried). Results in the order of `only`.
fn correlate_each(
    norm: &mut Normalised,
    active: &[crate::correlate::Window],
    only: &[usize],
    mean_windows: &[bool],
    corr: &CorrelationSettings,
    lag: usize,
    progress: &dyn Fn(usize, usize),
) -> crate::error::Result<Vec<crate::correlate::WindowCorrelation>> {
    let (by_mean, rest): (Vec<usize>, Vec<usize>) = only.iter().partition(|&&i| mean_windows[i]);
    let mut out: Vec<Option<crate::correlate::WindowCorrelation>> = vec![None; mean_windows.len()];
    if !rest.is_empty() {
        for (i, c) in rest.iter().zip(correlate_windows(norm, active, &rest, corr, lag, progress)?) {
            out[*i] = Some(c);
        }
    }
    if !by_mean.is_empty() {
        norm.try_log(false);
        for (i, c) in by_mean.iter().zip(correlate_windows(norm, active, &by_mean, corr, lag, progress)?) {
            out[*i] = Some(c);
        }
        norm.try_log(true);
    }
    Ok(only.iter().filter_map(|&i| out[i].take()).collect())
}

/// The static fraction above which a window's texture is reported as not moving over
/// `pairs` pairs: [`STATIC_WARNING`], or three times what texture that renews every pair
/// shows (1/pairs) where that is more.
pub fn static_level(pairs: usize) -> f64 {
    STATIC_WARNING.max(3.0 / pairs.max(1) as f64)
}

/// Normalises, correlates and deconvolves one view of an experiment.
/// `progress(stage, done, total)` is called as work advances.
///
/// # Errors
/// Frame and configuration errors (naming the stack and frame); bad settings.
#[allow(clippy::too_many_arguments)]
pub fn deconvolve_view(
    src: &mut dyn FrameSource,
    view: &View,
    grid: &Grid,
    dt: f64,
    lag: usize,
    corr: &CorrelationSettings,
    dec: &DeconvolveSettings,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<ViewDeconvolution> {
    deconvolve_shard(src, view, grid, dt, lag, corr, dec, None, progress)
}

/// [`deconvolve_view`] for the windows `shard = start..end` of the view only (in the
/// order of [`grid_windows`]); the others are flagged [`Flag::OtherShard`].
///
/// Why: a grid of thousands of windows, or many experiments, runs as a cluster's job array,
/// one shard a task, joined afterwards ([`crate::io::pdfs::merge_pdfs`]). What a window's
/// PDF depends on beyond its own pixels is computed from the whole view in every shard
/// alike — the temporal mean and the normalisation chosen from it, the shift range from
/// the first pair's peaks over all windows, the correlation plan sized by the largest
/// window — so a window's PDF is the same bit for bit whichever shard solves it. Only the
/// view's blocking growth (an RMS over its windows, [`blocking`]) and the prior that
/// moderates each window's blocks' error ([`sampling_errors`]) need every window; the join
/// recomputes them and the sampling errors they give.
///
/// # Errors
/// As [`deconvolve_view`]; [`crate::Error::Invalid`] for an empty shard or one past the
/// view's windows.
#[allow(clippy::too_many_arguments)]
pub fn deconvolve_shard(
    src: &mut dyn FrameSource,
    view: &View,
    grid: &Grid,
    dt: f64,
    lag: usize,
    corr: &CorrelationSettings,
    dec: &DeconvolveSettings,
    shard: Option<std::ops::Range<usize>>,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<ViewDeconvolution> {
    corr.validate()?;
    dec.validate()?;
    let shape = src.shape();
    if shape != view.size {
        return Err(crate::Error::Frame {
            source_name: src.name(),
            frame: 0,
            msg: format!(
                "{}×{} pixels, but view `{}` has size [{}, {}]",
                shape[0], shape[1], view.name, view.size[0], view.size[1]
            ),
        });
    }
    let windows = grid_windows(view, grid, corr.window)?;
    let part = match shard {
        Some(r) if r.start >= r.end || r.end > windows.len() => {
            return Err(crate::Error::invalid(
                "shard",
                format!("windows {}..{} of view `{}`, which has {} windows", r.start, r.end, view.name, windows.len()),
            ));
        }
        Some(r) => r,
        None => 0..windows.len(),
    };
    let mine = |i: usize| part.contains(&i);
    // The other shards' windows are left out of the correlation, not out of the list: the
    // plan is sized from every window.
    let active: Vec<_> = windows
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let mut w = w.clone();
            if !mine(i) {
                w.excluded = Some("in another shard".into());
            }
            w
        })
        .collect();
    crate::correlate::pair_starts(src.len(), lag, corr.pairs)
        .map_err(|e| crate::Error::invalid("pairs", format!("{}: {e}", src.name())))?;
    let t0 = std::time::Instant::now();
    let mut norm = Normalised::with(src, corr.normalisation, &|d, t| progress(Stage::Mean, d, t))?;
    let t1 = std::time::Instant::now();
    let (shift, reach) = shift_from_data(&mut norm, &windows, corr, lag)?;
    // One pair cannot tell a PDF's spread from the sampled cross terms between grains
    // (there is nothing to average them over): the one-point model is all it supports.
    let dec = &DeconvolveSettings {
        model: if corr.pairs == 1 && dec.model == Model::Auto { Model::Rigid } else { dec.model },
        ..*dec
    };
    let auto_shift = corr.max_shift.is_none();
    let corr = &CorrelationSettings { max_shift: Some(shift), ..*corr };
    let mut mean_windows = vec![false; active.len()];
    let tries_log = corr.pairs > 1 && norm.choice().tries_log();
    // Auto chose the mean on a stack short enough for it to bias the moving texture, with
    // little still: `log` is kept for every window whose texture does not stay still under
    // it, and the rest are correlated again under the mean (one pair shows no static
    // fraction, so it is not tried there). Window by window, so that a shard chooses as the
    // whole run does.
    norm.try_log(tries_log);
    let mut corrs = correlate_stack(&mut norm, &active, corr, lag, &|d, t| progress(Stage::Correlate, d, t))?;
    if tries_log {
        let level = static_level(corr.pairs);
        let still: Vec<usize> =
            (0..corrs.len()).filter(|&i| corrs[i].static_fraction.is_some_and(|f| f > level)).collect();
        still.iter().for_each(|&i| mean_windows[i] = true);
        for (&i, c) in
            still.iter().zip(correlate_each(&mut norm, &active, &still, &mean_windows, corr, lag, &|d, t| {
                progress(Stage::Correlate, d, t)
            })?)
        {
            corrs[i] = c;
        }
    }
    let normalisation = norm.choice();
    let t2 = std::time::Instant::now();
    let n = windows.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let estimate = corr.sampling_error;
    let solve = |w: &crate::correlate::Window, c: &crate::correlate::WindowCorrelation| {
        if w.excluded.is_some() || c.pairs == 0 {
            (None, None, None)
        } else {
            solve_window(c, dec, estimate && c.quality >= corr.min_quality)
        }
    };
    let mut solved: Vec<Solved> = active
        .par_iter()
        .zip(corrs.par_iter())
        .map(|(w, c)| {
            let r = solve(w, c);
            progress(Stage::Deconvolve, done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, part.len());
            r
        })
        .collect();
    // Windows whose PDF piles up on the support's edge where the shift range holds the
    // support to S/2: correlated again at the largest shift range and solved there.
    let wider = crate::correlate::shift_cap(corr.window).max(shift);
    let capped = |r: &Option<Deconvolution>| {
        r.as_ref().is_some_and(|d| piles_up(d, dec) && d.support.iter().any(|&m| 2 * m >= shift))
    };
    let mut regrown = vec![false; n];
    let again: Vec<usize> = (0..n).filter(|&i| capped(&solved[i].0)).collect();
    if auto_shift && wider > shift && !again.is_empty() {
        let at = CorrelationSettings { max_shift: Some(wider), ..*corr };
        let more =
            correlate_each(&mut norm, &active, &again, &mean_windows, &at, lag, &|d, t| progress(Stage::Regrow, d, t))?;
        for (&i, c) in again.iter().zip(more) {
            let r = solve(&active[i], &c);
            if r.0.as_ref().is_some_and(|d| d.status.usable()) {
                (solved[i], corrs[i], regrown[i]) = (r, c, true);
            }
        }
    }
    let (mut results, mut mean_errors, mut model_tests) = (Vec::new(), Vec::new(), Vec::new());
    for (r, e, t) in solved {
        results.push(r);
        mean_errors.push(e);
        model_tests.push(t);
    }
    let supports: Vec<Option<[usize; 2]>> = results.iter().map(|r| r.as_ref().map(|r| r.support)).collect();
    let blocking = blocking(&mean_errors, &supports);
    let sampling_error = sampling_errors(&mean_errors, growth_of(blocking.as_ref()));
    let t3 = std::time::Instant::now();
    let (cu, ru) = view.in_plane();
    let mut flags = Vec::with_capacity(n);
    let mut pdfs = Vec::with_capacity(n);
    let mut edge = Vec::with_capacity(n);
    let mut edge_tail = Vec::with_capacity(n);
    for (i, ((w, c), r)) in windows.iter().zip(&corrs).zip(&results).enumerate() {
        let flag = if !mine(i) {
            Some(Flag::OtherShard)
        } else if w.excluded.is_some() {
            Some(Flag::OutsideImage)
        } else if c.pairs == 0 {
            Some(Flag::Flat)
        } else if c.quality < corr.min_quality {
            Some(Flag::LowQuality)
        } else if !r.as_ref().is_some_and(|d| d.status.usable()) {
            Some(Flag::NotConverged)
        } else {
            None
        };
        let heavy = r.as_ref().filter(|d| d.edge_mass > dec.edge_mass && d.status != Status::NoData);
        edge.push(r.as_ref().is_some_and(|d| piles_up(d, dec)));
        edge_tail.push(heavy.is_some_and(|d| d.edge_peak < PILE_UP));
        pdfs.push(match (&flag, r) {
            (None, Some(d)) => Some(Pdf {
                f: d.f.clone(),
                row_axis: ru.into(),
                col_axis: cu.into(),
                pixel_size: view.pixel_size,
                dt,
                lag,
            }),
            _ => None,
        });
        flags.push(flag);
    }
    let mut warnings = Vec::new();
    let list = |pred: &dyn Fn(usize) -> bool| Windows((0..n).filter(|&i| pred(i)).map(|i| windows[i].index).collect());
    let vname = || view.name.clone();
    let w = list(&|i| flags[i] == Some(Flag::LowQuality));
    if !w.is_empty() {
        warnings.push(Warning::TexturePoor { view: vname(), windows: w, total: n, min_quality: corr.min_quality });
    }
    let w = list(&|i| flags[i] == Some(Flag::Flat));
    if !w.is_empty() {
        warnings.push(Warning::Flat { view: vname(), windows: w, total: n });
    }
    let w = list(&|i| flags[i] == Some(Flag::OutsideImage));
    if !w.is_empty() {
        warnings.push(Warning::OutsideImage { view: vname(), windows: w, total: n });
    }
    let w = list(&|i| {
        let (win, s) = (&windows[i], if regrown[i] { wider } else { corr.shift() });
        flags[i].is_none()
            && (win.rows.0 < s || win.cols.0 < s || win.rows.1 + s > shape[0] || win.cols.1 + s > shape[1])
    });
    if !w.is_empty() {
        warnings.push(Warning::SearchOutside { view: vname(), windows: w, shift: corr.shift() });
    }
    let w = list(&|i| flags[i] == Some(Flag::NotConverged));
    if !w.is_empty() {
        warnings.push(Warning::NotConverged { view: vname(), windows: w });
    }
    let still = static_level(corr.pairs);
    let w = list(&|i| flags[i].is_none() && corrs[i].static_fraction.is_some_and(|f| f > still));
    if !w.is_empty() {
        warnings.push(Warning::StaticTexture { view: vname(), windows: w, threshold: still });
    }
    let w = list(&|i| edge[i]);
    if !w.is_empty() {
        let support = results.iter().flatten().map(|d| d.support[0].max(d.support[1])).max().unwrap_or(0);
        warnings.push(Warning::EdgePileUp { view: vname(), windows: w, support });
    }
    let w = list(&|i| edge_tail[i]);
    if !w.is_empty() {
        warnings.push(Warning::EdgeTail { view: vname(), windows: w, edge_mass: dec.edge_mass, pile_up: PILE_UP });
    }
    let w = list(&|i| rejects_gaussian(&flags[i], &results[i], &model_tests[i]));
    if !w.is_empty() {
        warnings.push(Warning::GaussianRejected { view: vname(), windows: w, total: n });
    }
    if let Some((low, high)) = magnification_range(view, grid)
        && high - low > CONE_WARNING
    {
        warnings.push(Warning::ParallelAnalysis { view: vname(), low, high, level: CONE_WARNING });
    }
    let mut vd = ViewDeconvolution {
        pdfs: ViewPdfs {
            view: view.clone(),
            windows,
            pdfs,
            mean_errors: sampling_error.clone(),
            centroids: corrs.iter().map(|c| c.centroid.map(|(r, c)| [r, c])).collect(),
        },
        results,
        quality: corrs.iter().map(|c| c.quality).collect(),
        pixel_noise: corrs.iter().map(|c| c.pixel_noise).collect(),
        pixel_noise_bound: corrs.iter().map(|c| c.pixel_noise_bound).collect(),
        static_fraction: corrs.iter().map(|c| c.static_fraction).collect(),
        sampling_error,
        mean_errors,
        blocking,
        flags,
        edge,
        edge_tail,
        warnings,
        normalisation,
        shift: (shift, reach),
        regrown: regrown.iter().any(|&g| g).then_some((wider, regrown)),
        mean_windows,
        model_tests,
        seconds: [(t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), (t3 - t2).as_secs_f64()],
        shard: (part.len() < n).then_some([part.start, part.end]),
    };
    if let Some(growth) = vd.blocking.as_ref().map(Blocking::dominant)
        && growth > BLOCK_GROWTH
    {
        vd.warnings.push(Warning::SharedConfiguration {
            view: view.name.clone(),
            growth,
            block: (corr.pairs / crate::correlate::BLOCKS.min(corr.pairs)).max(1),
            pairs: corr.pairs,
        });
    }
    if let Some((rms, k)) = vd.sampling_error_rms()
        && rms > SAMPLING_WARNING
    {
        // 1/√pairs: the pairs that would bring the RMS down to the warning level.
        let needed = (corr.pairs as f64 * (rms / SAMPLING_WARNING).powi(2)).ceil();
        vd.warnings.push(Warning::SamplingError {
            view: view.name.clone(),
            rms,
            windows: k,
            pairs: corr.pairs,
            level: SAMPLING_WARNING,
            needed,
        });
    }
    Ok(vd)
}
