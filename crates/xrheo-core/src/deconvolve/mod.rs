//! Displacement PDFs from `C = A * f` (thesis eq. 3.10/4.8) by Tikhonov-regularised,
//! constrained least squares (eq. 3.12 with p = 2):
//!
//! `min_f  Σ_m (C(m) − (A*f)(m))² + α Σ (f(i) − f(i+1))²   s.t.  f ≥ 0,  Σ f = 1`,
//!
//! the differences taken between neighbours along both axes of the support.
//!
//! `f` lives on displacements `−M…M` (rows, columns); A and C are known on shifts `−S…S`.
//! Two models of the convolution, both exact where they apply:
//!
//! - **valid** (default, `kernel = None`): all of A is used, and the residual runs only over
//!   the shifts `|m| ≤ S − M`, where every term `A(m − i)` of `(A*f)(m)` is known. No
//!   assumption on how fast A decays — for grains many pixels wide A does not decay inside
//!   any practical shift range, and truncating it biases f badly.
//! - **full** (`kernel = Some(K)`): A is taken as zero beyond `|m| ≤ K`, and the residual
//!   runs over every shift where `A*f` can be non-zero, `|m| ≤ M + K`. Right for compact
//!   kernels (fine grains, a high-pass filter), with a larger fitted region.
//!
//! Two solvers reach the same optimum:
//! - [`Solver::Clarabel`]: the interior-point QP on a *working set* — the points a short
//!   FISTA screening gives mass, and their neighbours — with the dense Hessian of those
//!   points only, certified for the whole support by a Lagrangian dual bound; when the
//!   bound does not certify it within 1e-5, or the set would be most of the support, the
//!   QP on the whole support in the residual form (`r = K f − c` a variable, so the Hessian
//!   is `2·diag(α DᵀD, I)`, banded, and `KᵀK` is never formed);
//! - [`Solver::Fast`]: FISTA with gradient-based adaptive restart and exact Euclidean
//!   projection onto the simplex; `K f` and `Kᵀ r` are applied by FFT, the step comes from a
//!   power-iteration estimate of ‖K‖², and a Frank–Wolfe duality gap certifies the accuracy.
//!   Once FISTA has found the support, a Newton step on the free set (conjugate gradients
//!   with a circulant preconditioner) every 50 iterations does what FISTA would take
//!   thousands of iterations for.

mod alpha;
mod certificate;
mod fista;
mod gaussian;
mod growth;
mod interior;
mod moderate;
mod operator;
mod problem;
mod rigid;
mod select;
mod simplex;
mod uncertainty;

pub use alpha::{ALPHAS, AlphaChoice, AlphaRule, cross_validated, with_cross_validated_alpha};
pub use growth::GROWTH;
pub use moderate::Prior;
pub use problem::{AUTO_MARGIN, auto_support};
pub use select::{ModelTest, band, disagreement, simplest};
pub use uncertainty::{Block, MeanError, MomentError, mean_error};

use crate::error::{Error, Result};
use fista::solve_fast_near;
use interior::solve_clarabel;
use ndarray::{Array2, ArrayView2};
use operator::Conv;
use problem::{problem, problem_on};
use serde::{Deserialize, Serialize};

/// Which solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Solver {
    /// Interior-point QP (Clarabel): the reference.
    Clarabel,
    /// Accelerated projected gradient: the same objective, much faster.
    Fast,
    /// Clarabel on its certified working set where that certifies, the fast solver
    /// (started from the working set's best) where it does not, instead of Clarabel on the
    /// whole support. Why: neither is faster on every window. On the thesis-scale scene
    /// (5³ grid, 180 px windows, 25 windows a view) Clarabel took 9.0 / 10.0 / 41.3 s for
    /// the views x / y / z and the fast solver 55.2 / 47.3 / 6.1 s: where the PDFs are
    /// compact the working set certifies quickly, where they spread over most of the
    /// support Clarabel ends in the whole-support QP, the slow case, and FISTA's Newton
    /// steps are quick. Both together: 35.3 s for the three views' deconvolution against
    /// 123.4 s (fast) and 76.2 s (Clarabel), the matched field's RMS error the same.
    #[default]
    Auto,
}

/// How large the PDF support is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Support {
    /// Per axis from how far C spreads beyond A, plus [`AUTO_MARGIN`] ([`auto_support`]),
    /// grown where the PDF piles up on its edge ([`deconvolve`]).
    #[default]
    Auto,
    /// A fixed half-width M (pixels): the support is (2M+1)².
    #[serde(untagged)]
    Fixed(usize),
}

impl std::str::FromStr for Support {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == "auto" {
            Ok(Support::Auto)
        } else {
            s.parse().map(Support::Fixed).map_err(|_| format!("`{s}`: expected `auto` or a half-width in pixels"))
        }
    }
}

/// Which model of the displacement PDF a window gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The one-point model where the data cannot support more: a single pair, whose
    /// correlation cannot tell a PDF's spread from the sampled cross terms between grains
    /// (the pipeline decides, `pipeline::velocimetry`); the full PDF otherwise.
    ///
    /// Why not by residual: the full PDF has (2M+1)² free points and fits part of the noise
    /// the point leaves, so the two residuals differ even for rigid motion. Measured
    /// ratios rigid/full: a public PIV pair (one pair, 32 px windows) 1.00 / 1.13 / 1.46
    /// at the 10th / 50th / 90th percentile of its windows; the example antisymmetric flow
    /// (10 pairs) 3.4 / 6.7–7.4 / 9.6–10.3. A ratio threshold that took most of the PIV
    /// pair (1.5) also took windows of the demo's rotating scene, whose PDFs are spread
    /// through the depth, and the quick demo's matched rotation fell from above 0.6 to 0.59
    /// of the truth. Nor by the noise the blocks of pairs show ([`simplest`], measured
    /// there): it keeps the point wherever a spread is below the noise, and the demo's
    /// rotation lost 5 % of its tangential slope.
    ///
    /// Nor the Gaussian ([`Model::Gaussian`]), though on the streamed scenes it read the
    /// means closer and the widths far closer (docs/results.md), and the same test by the
    /// blocks' noise rejects it where a window holds two velocities through the depth: C
    /// cannot tell a flat-topped spread from a Gaussian of its width within that noise, but
    /// the matching of orthogonal views reads the shape. Chosen by that test on the quick
    /// demo's three views, the matched field came closer (u 0.059 → 0.038 of v_max) but
    /// the widths' RMS error grew from 0.078 to 0.124 px and the tangential slope moved from
    /// 1.025 to 0.903 of the truth's ([`simplest`]).
    #[default]
    Auto,
    /// Always the full, regularised PDF of eq. 3.12.
    Full,
    /// Always the one-point model.
    Rigid,
    /// The PDF confined to the two neighbouring rows or columns of the support that hold
    /// its mean: no spread across one image axis ([`band`]). Asked for, never chosen by
    /// [`Model::Auto`].
    Band,
    /// A Gaussian of its own mean and width per axis and the correlation between the axes,
    /// binned onto the support as the grains' displacements are, fitted around C's peak:
    /// four or five parameters, which the noise the pairs share moves both ways, where it
    /// can only spread the full PDF. Asked
    /// for, never chosen by [`Model::Auto`]. In the pipeline, where a window's pairs give
    /// two blocks or more, it is tested against the full PDF by their noise and the full
    /// PDF kept where C holds more shape than a mean and a width ([`simplest`]);
    /// [`deconvolve`] alone, which has no blocks, fits it everywhere.
    Gaussian,
}

/// The one-point model's fit of a window ([`Model`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidFit {
    /// The displacement, pixels per lag (rows, columns).
    pub displacement: [f64; 2],
    /// `‖C − A * δ(d)‖ / ‖C‖` over the fitted shifts.
    pub residual: f64,
}

/// The Gaussian model's fit of a window ([`Model::Gaussian`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaussianFit {
    /// The mean displacement, pixels per lag (rows, columns).
    pub mean: [f64; 2],
    /// The Gaussian's standard deviation per axis before binning, pixels per lag: the
    /// PDF's own width, where `f`'s includes the bins' spread.
    pub width: [f64; 2],
    /// The correlation of its two axes: 0 where either width is under 0.1 px (an axis that
    /// narrow bins as a point, and its correlation moves nothing).
    #[serde(default)]
    pub correlation: f64,
}

/// Deconvolution parameters (thesis defaults: α = 0.01, p = 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeconvolveSettings {
    /// Regularisation weight α of eq. 3.12.
    pub alpha: f64,
    /// Solver.
    pub solver: Solver,
    /// PDF support.
    pub support: Support,
    /// `None`: the exact "valid" model using all of A. `Some(K)`: A truncated to half-width
    /// K, the "full" model.
    pub kernel: Option<usize>,
    /// Mass on the support's outer ring above this raises the edge warning.
    pub edge_mass: f64,
    /// Iteration limit of the fast solver.
    pub max_iter: usize,
    /// Stopping tolerance of the fast solver: the Frank–Wolfe duality gap relative to the
    /// objective, an upper bound on `(F(f) − F*) / F(f)`.
    pub tol: f64,
    /// Which model a window gets ([`Model`]).
    pub model: Model,
    /// How α is set per window ([`AlphaRule`]; `alpha` where it is fixed or undetermined).
    pub alpha_rule: AlphaRule,
}

impl Default for DeconvolveSettings {
    fn default() -> Self {
        DeconvolveSettings {
            alpha: 0.01,
            solver: Solver::Auto,
            support: Support::Auto,
            kernel: None,
            edge_mass: 0.02,
            max_iter: 20_000,
            tol: 1e-4,
            model: Model::Auto,
            alpha_rule: AlphaRule::Fixed,
        }
    }
}

impl DeconvolveSettings {
    /// Checks ranges.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(Error::invalid("alpha", format!("expected α ≥ 0, got {}", self.alpha)));
        }
        if matches!(self.support, Support::Fixed(0)) {
            return Err(Error::invalid("support", "expected a half-width of at least 1 pixel"));
        }
        if self.max_iter == 0 {
            return Err(Error::invalid("max_iter", "expected at least one iteration"));
        }
        Ok(())
    }
}

/// Outcome of a solve: a status, never an `Err`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Status {
    /// Converged to the requested accuracy (for Clarabel on a working set: converged there
    /// and certified for the whole support within a relative gap of 1e-5).
    Solved,
    /// Converged to reduced accuracy: Clarabel's reduced tolerances, or a Clarabel
    /// working-set answer certified within 2e-3 but not 1e-5; for the fast solver a
    /// Frank–Wolfe certificate within 1e-2, or an objective that stopped decreasing
    /// (relative change below 1e-7 over 100 iterations, or two Newton steps in a row that
    /// gained less than 1e-7 of it) before the certificate reached `tol`.
    AlmostSolved,
    /// Stopped at the iteration limit.
    MaxIterations,
    /// The solver failed; the PDF must not be used.
    Failed(String),
    /// Nothing to solve (no usable correlation).
    NoData,
}

impl Status {
    /// True when the PDF can be used.
    pub fn usable(&self) -> bool {
        matches!(self, Status::Solved | Status::AlmostSolved)
    }
}

/// A deconvolved PDF with its diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Deconvolution {
    /// `f` on `(2Mr+1) × (2Mc+1)` displacements, rows then columns; sums to 1.
    pub f: Array2<f64>,
    /// Solver outcome.
    pub status: Status,
    /// Iterations taken.
    pub iterations: usize,
    /// Objective value of eq. 3.12 at `f`.
    pub objective: f64,
    /// `‖C − A*f‖ / ‖C‖` over the fitted shifts.
    pub residual: f64,
    /// Probability on the outermost ring of the support.
    pub edge_mass: f64,
    /// Highest density on the outermost ring over the highest anywhere ([`edge_peak`]).
    pub edge_peak: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Support half-widths M (rows, columns) used.
    pub support: [usize; 2],
    /// Kernel half-widths K (rows, columns) of A used.
    pub kernel: [usize; 2],
    /// The model `f` is: [`Model::Full`], [`Model::Rigid`], [`Model::Band`] or
    /// [`Model::Gaussian`].
    pub model: Model,
    /// The one-point fit, where it was kept.
    pub rigid: Option<RigidFit>,
    /// Where the band model was kept: the axis it has no spread across (0: the PDF lies on
    /// two neighbouring rows) and the first of its two lines (a support index).
    #[serde(default)]
    pub band: Option<[usize; 2]>,
    /// The Gaussian fit, where that model was kept.
    #[serde(default)]
    pub gaussian: Option<GaussianFit>,
    /// The α of eq. 3.12 `f` was fitted with ([`DeconvolveSettings::alpha_rule`]).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Where [`Support::Auto`]'s support was grown because the PDF piled up on its edge:
    /// the half-widths it was first fitted on ([`deconvolve`]).
    #[serde(default)]
    pub grown_from: Option<[usize; 2]>,
}

/// α of files and records that predate [`Deconvolution::alpha`]: the default's.
fn default_alpha() -> f64 {
    DeconvolveSettings::default().alpha
}

impl Deconvolution {
    /// The axes across which `f` lies on two neighbouring lines, so that its width there is
    /// the sub-pixel offset of its mean between them ([`MeanError::bound_two_line_width`]):
    /// the band's, and the Gaussian's where its width is under 0.1 px (binned as a point).
    pub fn two_line_axes(&self) -> Vec<usize> {
        let gaussian = self.gaussian.map_or(vec![], |g| (0..2).filter(|&k| g.width[k] < gaussian::MIN_WIDTH).collect());
        self.band.map(|[axis, _]| axis).into_iter().chain(gaussian).collect()
    }
    /// `f` of `model` on the problem `p`, with its objective and residual, the seconds it
    /// took and its edge figures; no iterations, rigid fit or band (a caller sets its own).
    fn of(p: &problem::Problem, f: Array2<f64>, status: Status, fit: (f64, f64), seconds: f64, model: Model) -> Self {
        Deconvolution {
            edge_mass: edge(&f),
            edge_peak: edge_peak(&f),
            f,
            status,
            iterations: 0,
            objective: fit.0,
            residual: fit.1,
            seconds,
            support: p.m,
            kernel: p.k,
            model,
            rigid: None,
            band: None,
            gaussian: None,
            alpha: p.alpha,
            grown_from: None,
        }
    }
}

/// Deconvolves one window: `a` and `c` are the averaged correlations on `(2S+1)` shifts
/// per axis (a 1-row array gives the 1-D problem of the thesis' chapter 3). Under
/// [`Support::Auto`] a PDF that piles up on its support's edge is solved again on a larger
/// one ([`Deconvolution::grown_from`]).
///
/// # Errors
/// [`Error::Invalid`] for mismatched or non-finite inputs or bad settings (solver
/// trouble is a [`Status`], not an error).
///
/// # Example
/// ```
/// use ndarray::Array2;
/// use xrheo_core::deconvolve::{deconvolve, DeconvolveSettings, Support};
/// // A Gaussian auto-correlation on shifts −12…12, and C = A shifted by (+1 row, −2 columns).
/// let g = |r: f64, c: f64| (-(r * r + c * c) / 4.0).exp();
/// let a = Array2::from_shape_fn((25, 25), |(i, j)| g(i as f64 - 12.0, j as f64 - 12.0));
/// let c = Array2::from_shape_fn((25, 25), |(i, j)| g(i as f64 - 13.0, j as f64 - 10.0));
/// let set = DeconvolveSettings { support: Support::Fixed(4), ..Default::default() };
/// let d = deconvolve(a.view(), c.view(), &set).unwrap();
/// assert!(d.status.usable());
/// // Mean displacement (rows, columns) of the recovered PDF: f is indexed from −4.
/// let mean = |axis: usize| d.f.indexed_iter().map(|(ij, v)| ([ij.0, ij.1][axis] as f64 - 4.0) * v).sum::<f64>();
/// approx::assert_abs_diff_eq!(mean(0), 1.0, epsilon = 0.05);
/// approx::assert_abs_diff_eq!(mean(1), -2.0, epsilon = 0.05);
/// ```
pub fn deconvolve(a: ArrayView2<f64>, c: ArrayView2<f64>, set: &DeconvolveSettings) -> Result<Deconvolution> {
    let first = fit_with(a, c, set, None, None)?;
    // The support is grown on the full PDF, and the band fitted once on the support it ends on.
    let d = if set.support == Support::Auto { growth::grown(a, c, set, first)? } else { first };
    banded(a, c, d, set)
}

/// [`deconvolve`] near an earlier solution `near` of a similar problem: on its support
/// ([`Deconvolution::support`]), whatever `set.support` says, and with the fast solver
/// started from its PDF. Why: PDFs that are to be compared — a window's PDF over part of
/// its pairs against the whole's — must share one support, where
/// [`Support::Auto`] picks each its own; and the part's optimum lies close to the whole's.
///
/// # Errors
/// As [`deconvolve`].
pub fn deconvolve_near(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    near: &Deconvolution,
) -> Result<Deconvolution> {
    deconvolve_with(a, c, set, Some(near.support), Some(&near.f))
}

/// [`deconvolve`] on the half-widths `support` when given (else `set.support`'s), the fast
/// solver started from `start` when given, never grown.
fn deconvolve_with(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    support: Option<[usize; 2]>,
    start: Option<&Array2<f64>>,
) -> Result<Deconvolution> {
    let d = fit_with(a, c, set, support, start)?;
    banded(a, c, d, set)
}

/// Under [`Model::Band`] the band fitted from the full PDF `d`; otherwise `d`.
fn banded(a: ArrayView2<f64>, c: ArrayView2<f64>, d: Deconvolution, set: &DeconvolveSettings) -> Result<Deconvolution> {
    if set.model == Model::Band { select::band(a, c, &d, set) } else { Ok(d) }
}

/// [`deconvolve_with`] before the band: the one-point model under [`Model::Rigid`], the
/// full PDF otherwise.
fn fit_with(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    support: Option<[usize; 2]>,
    start: Option<&Array2<f64>>,
) -> Result<Deconvolution> {
    set.validate()?;
    let t0 = std::time::Instant::now();
    let p = problem_on(a, c, set, support)?;
    let n = p.n();
    if p.c.iter().all(|&v| v == 0.0) && p.a.iter().all(|&v| v == 0.0) {
        let f = Array2::from_elem((n[0], n[1]), 1.0 / (n[0] * n[1]) as f64);
        let none = Deconvolution::of(&p, f, Status::NoData, (0.0, 0.0), 0.0, Model::Full);
        return Ok(Deconvolution { edge_mass: 0.0, edge_peak: 0.0, ..none });
    }
    if set.model == Model::Rigid {
        return Ok(rigid_only(&p, t0));
    }
    if set.model == Model::Gaussian {
        return Ok(gaussian_only(&p, t0));
    }
    // One FFT operator (plans, Â and the preconditioner) serves the solve and the report.
    let mut op = Conv::new(&p);
    let (f, status, iterations) = match set.solver {
        Solver::Clarabel => solve_clarabel(&p, &mut op, None),
        Solver::Auto => solve_clarabel(&p, &mut op, Some((set.max_iter, set.tol))),
        Solver::Fast => solve_fast_near(&p, &mut op, set.max_iter, set.tol, true, start),
    };
    let fit = p.objective_by(&mut op, &f);
    Ok(Deconvolution { iterations, ..Deconvolution::of(&p, f, status, fit, t0.elapsed().as_secs_f64(), Model::Full) })
}

/// The one-point model alone ([`Model::Rigid`]), without the QP: started from C's highest
/// point within the support (C = A * δ(d) peaks at d, A at zero shift) and fitted by
/// [`rigid::fit`]. A point on the support's edge then shows as a pile-up.
fn rigid_only(p: &problem::Problem, t0: std::time::Instant) -> Deconvolution {
    let (d, rr) = rigid::fit(p, rigid::start(p));
    let f = rigid::point_pdf(p.m, d);
    // Eq. 3.12 at the point, its residual by the direct sum over the point's four shifts.
    let objective = rr + p.alpha * problem::Problem::smooth(&f).0;
    let residual = (rr / p.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt();
    let status = if residual.is_finite() { Status::Solved } else { Status::Failed("non-finite residual".into()) };
    Deconvolution {
        rigid: Some(RigidFit { displacement: d, residual }),
        ..Deconvolution::of(p, f, status, (objective, residual), t0.elapsed().as_secs_f64(), Model::Rigid)
    }
}

/// The Gaussian model alone ([`Model::Gaussian`]), started from the one-point fit.
fn gaussian_only(p: &problem::Problem, t0: std::time::Instant) -> Deconvolution {
    gaussian_from(p, &mut Conv::new(p), rigid::fit(p, rigid::start(p)).0, t0)
}

/// The Gaussian model started from the one-point fit's displacement `start`, with `op`
/// the operator of `p`.
fn gaussian_from(p: &problem::Problem, op: &mut Conv, start: [f64; 2], t0: std::time::Instant) -> Deconvolution {
    let (mean, sigma, correlation, rr) = gaussian::fit(p, op, start);
    let f = gaussian::gaussian_pdf(p.m, mean, sigma, correlation);
    let objective = rr + p.alpha * problem::Problem::smooth(&f).0;
    let residual = (rr / p.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt();
    let status = if residual.is_finite() { Status::Solved } else { Status::Failed("non-finite residual".into()) };
    Deconvolution {
        gaussian: Some(GaussianFit { mean, width: sigma, correlation }),
        ..Deconvolution::of(p, f, status, (objective, residual), t0.elapsed().as_secs_f64(), Model::Gaussian)
    }
}

/// Whether `(i, j)` is on the two outer lines of `axis` (0: the first and last rows) of an
/// `h × w` support, where that axis has more than one point.
fn on_outer_lines(axis: usize, h: usize, w: usize, i: usize, j: usize) -> bool {
    if axis == 0 { h > 1 && (i == 0 || i == h - 1) } else { w > 1 && (j == 0 || j == w - 1) }
}

/// Whether `(i, j)` is on the outermost ring of an `h × w` support (per non-trivial axis).
fn on_edge(h: usize, w: usize, i: usize, j: usize) -> bool {
    on_outer_lines(0, h, w, i, j) || on_outer_lines(1, h, w, i, j)
}

/// The highest probability on the two outer lines of `axis` ([`on_outer_lines`]).
fn outer_peak(f: &Array2<f64>, axis: usize) -> f64 {
    let (h, w) = f.dim();
    f.indexed_iter().filter(|((i, j), _)| on_outer_lines(axis, h, w, *i, *j)).fold(0.0f64, |m, (_, &v)| m.max(v))
}

/// Probability on the outermost ring of the support (per non-trivial axis).
pub fn edge(f: &Array2<f64>) -> f64 {
    let (h, w) = f.dim();
    f.indexed_iter().filter(|((i, j), _)| on_edge(h, w, *i, *j)).map(|(_, v)| v).sum()
}

/// An edge peak at or above this share of the PDF's peak is a pile-up: motion beyond the
/// support ([`edge_peak`]).
pub const PILE_UP: f64 = 0.75;

/// The highest probability on the support's outermost ring over the highest anywhere
/// (0 for an all-zero f).
///
/// Why: when the motion runs beyond the support, the fit puts the missing mass on the
/// nearest admissible shifts, so the edge holds the PDF's peak or close to it (1.0 in
/// `tests/stability.rs`, 9 px per frame against ±4 px). A few per cent of probability on the
/// edge also appears without any such motion: isolated points of noise fitted at the
/// largest shifts, far below the peak (0.04–0.69 of it in the demo's scene (b), where a
/// larger support made the PDFs worse, not better). Only the first is worth a larger
/// support.
pub fn edge_peak(f: &Array2<f64>) -> f64 {
    let all = f.iter().fold(0.0f64, |m, &v| m.max(v));
    if all > 0.0 { outer_peak(f, 0).max(outer_peak(f, 1)) / all } else { 0.0 }
}

/// The objective of eq. 3.12 and the relative residual `‖C − A*f‖/‖C‖` of a given `f`
/// under the same problem set-up as [`deconvolve`] (support and kernel chosen alike), for
/// diagnostics and tests.
///
/// # Errors
/// As [`deconvolve`], or when `f` does not have the support's shape.
pub fn evaluate(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    f: &Array2<f64>,
    set: &DeconvolveSettings,
) -> Result<(f64, f64)> {
    let p = problem(a, c, set)?;
    let n = p.n();
    if f.dim() != (n[0], n[1]) {
        return Err(Error::invalid("f", format!("shape {:?}, expected {:?}", f.dim(), n)));
    }
    Ok(p.objective(f))
}

#[cfg(test)]
mod tests;
