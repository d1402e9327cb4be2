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

use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2, s};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Which solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Solver {
    /// Interior-point QP (Clarabel): the reference.
    Clarabel,
    /// Accelerated projected gradient: the same objective, much faster.
    #[default]
    Fast,
}

/// How large the PDF support is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Support {
    /// From where the cross-correlation falls to its noise level, plus a margin.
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
}

impl Default for DeconvolveSettings {
    fn default() -> Self {
        DeconvolveSettings {
            alpha: 0.01,
            solver: Solver::Fast,
            support: Support::Auto,
            kernel: None,
            edge_mass: 0.02,
            max_iter: 20_000,
            tol: 1e-4,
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
}

/// The problem in the form both solvers take: `r = K f − c` with
/// `(K f)[u] = Σ_i f[i] · a[u + off − i]` (indices per axis; terms outside `a` are zero).
struct Problem {
    /// Support radii (rows, columns).
    m: [usize; 2],
    /// Kernel radii of `a`.
    k: [usize; 2],
    /// Kernel A on `(2k+1)` per axis.
    a: Array2<f64>,
    /// C on the fitted shifts.
    c: Array2<f64>,
    /// Offset of the fitted region in the full convolution.
    off: [usize; 2],
    alpha: f64,
}

/// Radius of a "half-maximum" blob around `at`: the largest offset, per axis, of the
/// points above half of `x[at]`.
fn half_width(x: ArrayView2<f64>, at: (usize, usize)) -> [usize; 2] {
    let thr = 0.5 * x[at];
    let mut r = [0usize; 2];
    for ((i, j), &v) in x.indexed_iter() {
        if v > thr {
            r[0] = r[0].max(i.abs_diff(at.0));
            r[1] = r[1].max(j.abs_diff(at.1));
        }
    }
    r
}

/// Chooses the support radius M per axis: the offset of C's peak plus twice the excess of
/// C's half-maximum width over A's (C = A * f is wider than A by about the spread of f),
/// plus a 3 px margin; at least 2 px, at most S/2 (so the valid model keeps a fitted region
/// at least as wide as the support).
pub fn auto_support(a: ArrayView2<f64>, c: ArrayView2<f64>) -> [usize; 2] {
    let (h, w) = c.dim();
    let (sr, sc) = (h / 2, w / 2);
    let peak = c
        .indexed_iter()
        .fold(((sr, sc), f64::NEG_INFINITY), |best, (ij, &v)| if v > best.1 { (ij, v) } else { best })
        .0;
    let (hc, ha) = (half_width(c, peak), half_width(a, (sr, sc)));
    let pick = |off: usize, wc: usize, wa: usize, s: usize| {
        (off + 2 * wc.saturating_sub(wa) + 3).clamp(2.min(s), (s / 2).max(1))
    };
    [pick(peak.0.abs_diff(sr), hc[0], ha[0], sr), pick(peak.1.abs_diff(sc), hc[1], ha[1], sc)]
}

/// Builds the problem from A and C on a common `(2S+1)` grid per axis (S may differ by axis).
fn problem(a: ArrayView2<f64>, c: ArrayView2<f64>, set: &DeconvolveSettings) -> Result<Problem> {
    problem_on(a, c, set, None)
}

/// [`problem`] on the support half-widths `support` when given, else on `set.support`.
fn problem_on(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    support: Option<[usize; 2]>,
) -> Result<Problem> {
    if a.dim() != c.dim() || a.nrows().is_multiple_of(2) || a.ncols().is_multiple_of(2) {
        return Err(Error::invalid(
            "correlations",
            format!("A {:?} and C {:?} must share an odd shape", a.dim(), c.dim()),
        ));
    }
    if a.iter().chain(c.iter()).any(|v| !v.is_finite()) {
        return Err(Error::invalid("correlations", "A and C must be finite"));
    }
    let s = [a.nrows() / 2, a.ncols() / 2];
    let m = support.unwrap_or_else(|| match set.support {
        Support::Fixed(m) => [m, m],
        Support::Auto => auto_support(a, c),
    });
    // 1-D problems (one axis of size 1) keep radius 0 on that axis.
    let axis = |mm: usize, ss: usize, cap: usize| if ss == 0 { 0 } else { mm.clamp(1, cap.max(1)) };
    match set.kernel {
        None => {
            let m = [axis(m[0], s[0], s[0] / 2), axis(m[1], s[1], s[1] / 2)];
            let r = [s[0] - m[0], s[1] - m[1]];
            let cc = c.slice(s![s[0] - r[0]..=s[0] + r[0], s[1] - r[1]..=s[1] + r[1]]).to_owned();
            Ok(Problem { m, k: s, a: a.to_owned(), c: cc, off: [2 * m[0], 2 * m[1]], alpha: set.alpha })
        }
        Some(k) => {
            let m = [axis(m[0], s[0], s[0]), axis(m[1], s[1], s[1])];
            let k = [k.min(s[0] - m[0]), k.min(s[1] - m[1])];
            let ak = a.slice(s![s[0] - k[0]..=s[0] + k[0], s[1] - k[1]..=s[1] + k[1]]).to_owned();
            let (er, ec) = (m[0] + k[0], m[1] + k[1]);
            let cc = c.slice(s![s[0] - er..=s[0] + er, s[1] - ec..=s[1] + ec]).to_owned();
            Ok(Problem { m, k, a: ak, c: cc, off: [0, 0], alpha: set.alpha })
        }
    }
}

impl Problem {
    fn n(&self) -> [usize; 2] {
        [2 * self.m[0] + 1, 2 * self.m[1] + 1]
    }
    /// The kernel index range `lo..hi` along one axis that output `u` meets from support
    /// index `i`: `a[u + off − i]`.
    #[inline]
    fn tap(&self, axis: usize, u: usize, i: usize) -> Option<usize> {
        let t = (u + self.off[axis]) as isize - i as isize;
        (t >= 0 && (t as usize) < 2 * self.k[axis] + 1).then_some(t as usize)
    }
    /// `K f` on the fitted shifts (direct; the reference for the FFT operator).
    fn apply(&self, f: &Array2<f64>) -> Array2<f64> {
        let mut out = Array2::zeros(self.c.dim());
        for ((u, v), o) in out.indexed_iter_mut() {
            let mut acc = 0.0;
            for ((i, j), &fv) in f.indexed_iter() {
                if fv != 0.0
                    && let (Some(p), Some(q)) = (self.tap(0, u, i), self.tap(1, v, j))
                {
                    acc += fv * self.a[[p, q]];
                }
            }
            *o = acc;
        }
        out
    }
    /// `Σ (f(i) − f(i+1))²` along both axes, and `DᵀD f`.
    fn smooth(f: &Array2<f64>) -> (f64, Array2<f64>) {
        let mut g = Array2::zeros(f.dim());
        let v = Self::smooth_into(f, &mut g);
        (v, g)
    }
    /// As [`Problem::smooth`], writing `DᵀD f` into `g`: row by row, then pairs of
    /// neighbouring rows (it is in every gradient of the fast solver).
    fn smooth_into(f: &Array2<f64>, g: &mut Array2<f64>) -> f64 {
        let (h, w) = f.dim();
        g.fill(0.0);
        let mut v = 0.0;
        for i in 0..h {
            let fr = f.row(i);
            let mut gr = g.row_mut(i);
            for j in 1..w {
                let d = fr[j - 1] - fr[j];
                v += d * d;
                gr[j - 1] += d;
                gr[j] -= d;
            }
        }
        for i in 1..h {
            let (up, down) = (f.row(i - 1), f.row(i));
            let (mut gu, mut gd) = g.multi_slice_mut((s![i - 1, ..], s![i, ..]));
            ndarray::Zip::from(&up).and(&down).and(&mut gu).and(&mut gd).for_each(|&a, &b, u, dn| {
                let d = a - b;
                v += d * d;
                *u += d;
                *dn -= d;
            });
        }
        v
    }
    /// As [`Problem::objective`], with `K f` by the FFT operator: the direct sum costs
    /// `|C| · |f|` taps, 7.1–7.9 ms on the bench case against 0.1 ms, the same value
    /// to 12 digits.
    fn objective_by(&self, op: &mut Conv, f: &Array2<f64>) -> (f64, f64) {
        let mut r = Array2::zeros(self.c.dim());
        op.apply(f, &mut r);
        r -= &self.c;
        let rr = r.iter().map(|v| v * v).sum::<f64>();
        let (sm, _) = Self::smooth(f);
        (rr + self.alpha * sm, (rr / self.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt())
    }
    /// The objective of eq. 3.12 and the relative residual `‖C − A*f‖/‖C‖`, by the direct
    /// sum (the reference for the FFT operator and for [`evaluate`]).
    fn objective(&self, f: &Array2<f64>) -> (f64, f64) {
        let r = &self.apply(f) - &self.c;
        let rr = r.iter().map(|v| v * v).sum::<f64>();
        let (sm, _) = Self::smooth(f);
        (rr + self.alpha * sm, (rr / self.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt())
    }
}

/// Deconvolves one window: `a` and `c` are the averaged correlations on `(2S+1)` shifts
/// per axis (a 1-row array gives the 1-D problem of the thesis' chapter 3).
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
    deconvolve_with(a, c, set, None)
}

/// [`deconvolve`] near an earlier solution `near` of a similar problem: on its support
/// ([`Deconvolution::support`]), whatever `set.support` says, and with the fast solver
/// started from its PDF. Why: PDFs that are to be compared — the two halves of a window's
/// pairs against each other, for its sampling error — must share one support, where
/// [`Support::Auto`] picks each its own; and a half's optimum lies close to the whole's.
///
/// # Errors
/// As [`deconvolve`].
pub fn deconvolve_near(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    near: &Deconvolution,
) -> Result<Deconvolution> {
    deconvolve_with(a, c, set, Some((near.support, &near.f)))
}

fn deconvolve_with(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    near: Option<([usize; 2], &Array2<f64>)>,
) -> Result<Deconvolution> {
    set.validate()?;
    let t0 = std::time::Instant::now();
    let p = problem_on(a, c, set, near.map(|n| n.0))?;
    let n = p.n();
    if p.c.iter().all(|&v| v == 0.0) && p.a.iter().all(|&v| v == 0.0) {
        return Ok(Deconvolution {
            f: Array2::from_elem((n[0], n[1]), 1.0 / (n[0] * n[1]) as f64),
            status: Status::NoData,
            iterations: 0,
            objective: 0.0,
            residual: 0.0,
            edge_mass: 0.0,
            edge_peak: 0.0,
            seconds: 0.0,
            support: p.m,
            kernel: p.k,
        });
    }
    // One FFT operator (plans, Â and the preconditioner) serves the solve and the report.
    let mut op = Conv::new(&p);
    let (f, status, iterations) = match set.solver {
        Solver::Clarabel => solve_clarabel(&p, &mut op),
        Solver::Fast => solve_fast_near(&p, &mut op, set.max_iter, set.tol, true, near.map(|n| n.1)),
    };
    let (objective, residual) = p.objective_by(&mut op, &f);
    let edge_mass = edge(&f);
    let edge_peak = edge_peak(&f);
    Ok(Deconvolution {
        f,
        status,
        iterations,
        objective,
        residual,
        edge_mass,
        edge_peak,
        seconds: t0.elapsed().as_secs_f64(),
        support: p.m,
        kernel: p.k,
    })
}

/// Whether `(i, j)` is on the outermost ring of an `h × w` support (per non-trivial axis).
fn on_edge(h: usize, w: usize, i: usize, j: usize) -> bool {
    (h > 1 && (i == 0 || i == h - 1)) || (w > 1 && (j == 0 || j == w - 1))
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
    let (h, w) = f.dim();
    let (edge, all) = f
        .indexed_iter()
        .fold((0.0f64, 0.0f64), |(e, a), ((i, j), &v)| (if on_edge(h, w, i, j) { e.max(v) } else { e }, a.max(v)));
    if all > 0.0 { edge / all } else { 0.0 }
}

/// FISTA iterations that screen the support before the working-set QP.
const SCREEN_ITER: usize = 300;
/// The working set may grow this many times before the full QP takes over.
const SET_ROUNDS: usize = 3;
/// Largest working set, as a fraction of the support, worth solving with a dense Hessian.
const SET_FRACTION: f64 = 0.8;
/// Certified relative gap below which a working-set answer that missed [`CERT_GAP`] is
/// still returned, as [`Status::AlmostSolved`], instead of solving the full QP. At
/// α = 1e-4 on the bench case the working set certified 1.4e-3 while its objective was
/// 5.8e-5 *below* the full QP's: that QP is no more accurate there, and takes seconds.
const ALMOST_GAP: f64 = 2e-3;
/// Largest working set for the dense Hessian: its upper triangle takes ~40 MB at 2500.
const MAX_SET: usize = 2500;
/// Certified relative optimality gap a working-set solution must reach, `(F − D)/F`, with
/// `D` the dual bound of [`dual_bound`]. The full residual-form solve certifies 5.2e-6 on
/// the bench case.
const CERT_GAP: f64 = 1e-5;

/// The QP by Clarabel, on a working set when one can be certified.
///
/// Why: whatever the formulation, `KᵀK` fills Clarabel's factor in densely over the
/// variables it couples, so the cost is the cube of the variables, ~14 times over. The
/// optimum is zero on a good part of the support (on the bench case 608 of 1681
/// points carry mass after screening, 745 with their neighbours), so: screen with [`SCREEN_ITER`] FISTA
/// iterations, take the points with mass and their 8 neighbours, and solve the QP on them
/// with the dense Hessian `H_SS` (built column by column with the FFT operator). The
/// answer is then *certified for the whole support* by the Lagrangian dual bound
/// ([`dual_bound`]); if its gap exceeds [`CERT_GAP`] the set takes in every point whose
/// gradient is below the multiplier and the QP is solved again, and after
/// [`SET_ROUNDS`] rounds (or once the set holds [`SET_FRACTION`] of the support, or more
/// than [`MAX_SET`] points) the best answer is returned as [`Status::AlmostSolved`] if it
/// is certified within [`ALMOST_GAP`], and the full residual-form QP is solved otherwise.
///
/// Measured (2026-12-13): the bench case 2.75–3.29 s → 0.375–0.463 s (criterion medians),
/// objective 8.2e-7 above the best seen against the full form's 1.1e-6, certified to 7.4e-6;
/// the rendered rigid translation (9 windows, 25² support) 1.3 s for the whole view (fast:
/// 7.9 s; the whole-support QP 152 s), moments equal to 5 decimals, certified to ~1e-10.
/// With `H_SS` cut to the pairs within the kernel's reach: bench case
/// 0.293–0.345 s (criterion medians of four rounds).
fn solve_clarabel(p: &Problem, op: &mut Conv) -> (Array2<f64>, Status, usize) {
    let n = p.n();
    let all = n[0] * n[1];
    let (f0, _, _) = solve_fast(p, op, SCREEN_ITER, 0.0, false);
    let mut set = dilate(&f0.mapv(|v| v > 0.0));
    let mut iterations = 0;
    // The lowest objective found, and the highest dual bound: every bound holds for all.
    let mut best: Option<(Array2<f64>, f64)> = None;
    let mut bound = f64::NEG_INFINITY;
    for _ in 0..SET_ROUNDS {
        let idx: Vec<usize> = set.iter().enumerate().filter_map(|(i, &b)| b.then_some(i)).collect();
        if idx.len() as f64 > SET_FRACTION * all as f64 || idx.len() > MAX_SET {
            break;
        }
        let Some((f, status, it)) = solve_clarabel_set(p, op, &idx, &f0) else { break };
        iterations += it;
        if !status.usable() {
            break;
        }
        let cert = dual_bound(p, op, &f);
        let (fval, _) = p.objective_by(op, &f);
        bound = bound.max(fval * (1.0 - cert.gap));
        if best.as_ref().is_none_or(|b| fval < b.1) {
            best = Some((f, fval));
        }
        if let Some((bf, bv)) = &best
            && (bv - bound) / bv <= CERT_GAP
        {
            return (bf.clone(), Status::Solved, iterations);
        }
        // Points that want mass: gradient below the multiplier Σ f w.
        let grow = cert.w.mapv(|v| v < cert.multiplier);
        let before = idx.len();
        ndarray::Zip::from(&mut set).and(&grow).for_each(|s, &g| *s |= g);
        if set.iter().filter(|&&b| b).count() == before {
            break;
        }
    }
    if let Some((f, fval)) = best
        && (fval - bound) / fval <= ALMOST_GAP
    {
        return (f, Status::AlmostSolved, iterations);
    }
    let (f, status, it) = solve_clarabel_full(p);
    (f, status, iterations + it)
}

/// `set` grown by its 8 neighbours.
fn dilate(set: &Array2<bool>) -> Array2<bool> {
    let (h, w) = set.dim();
    Array2::from_shape_fn((h, w), |(i, j)| {
        (i.saturating_sub(1)..(i + 2).min(h)).any(|a| (j.saturating_sub(1)..(j + 2).min(w)).any(|b| set[[a, b]]))
    })
}

/// Clarabel on the whole support in the residual form: variables `[f, r]`, `K f − r = c`,
/// `Σ f = 1`, `f ≥ 0`, so P stays diagonal plus the banded `2α DᵀD`. The
/// fallback when the working set cannot be certified, and the reference in tests.
fn solve_clarabel_full(p: &Problem) -> (Array2<f64>, Status, usize) {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, ZeroConeT};
    let n = p.n();
    let nf = n[0] * n[1];
    let (ch, cw) = p.c.dim();
    let nr = ch * cw;
    // Variables x = [f (nf), r (nr)]; rows: K f − r = c (nr), Σ f = 1 (1), −f ≤ 0 (nf).
    let mut a_col = vec![0usize];
    let (mut a_row, mut a_val) = (Vec::new(), Vec::new());
    let mut p_col = vec![0usize];
    let (mut p_row, mut p_val) = (Vec::new(), Vec::new());
    for i in 0..n[0] {
        for j in 0..n[1] {
            let col = i * n[1] + j;
            for u in 0..ch {
                let Some(tu) = p.tap(0, u, i) else { continue };
                for v in 0..cw {
                    if let Some(tv) = p.tap(1, v, j) {
                        let val = p.a[[tu, tv]];
                        if val != 0.0 {
                            a_row.push(u * cw + v);
                            a_val.push(val);
                        }
                    }
                }
            }
            a_row.push(nr);
            a_val.push(1.0);
            a_row.push(nr + 1 + col);
            a_val.push(-1.0);
            a_col.push(a_row.len());
            // Upper triangle of 2α DᵀD: neighbours with smaller index, then the diagonal.
            let mut deg = 0.0;
            for (di, dj) in [(-1isize, 0isize), (0, -1), (0, 1), (1, 0)] {
                let (ii, jj) = (i as isize + di, j as isize + dj);
                if ii >= 0 && jj >= 0 && (ii as usize) < n[0] && (jj as usize) < n[1] {
                    deg += 1.0;
                    let other = ii as usize * n[1] + jj as usize;
                    if other < col {
                        p_row.push(other);
                        p_val.push(-2.0 * p.alpha);
                    }
                }
            }
            p_row.push(col);
            p_val.push(2.0 * p.alpha * deg + 1e-12);
            p_col.push(p_row.len());
        }
    }
    for m in 0..nr {
        a_row.push(m);
        a_val.push(-1.0);
        a_col.push(a_row.len());
        p_row.push(nf + m);
        p_val.push(2.0);
        p_col.push(p_row.len());
    }
    let nx = nf + nr;
    let pm = CscMatrix::new(nx, nx, p_col, p_row, p_val);
    let am = CscMatrix::new(nr + 1 + nf, nx, a_col, a_row, a_val);
    let mut b: Vec<f64> = p.c.iter().copied().collect();
    b.push(1.0);
    b.extend(std::iter::repeat_n(0.0, nf));
    let q = vec![0.0; nx];
    let cones = [ZeroConeT(nr + 1), NonnegativeConeT(nf)];
    // The objective can be ~1e-6 of ‖C‖² on clean data: Clarabel's default absolute gap
    // (1e-8) would then be a 1e-2 relative error, so tighten the gaps.
    let settings = clarabel_settings(1e-12, 1e-10);
    let mut solver = match DefaultSolver::new(&pm, &q, &am, &b, &cones, settings) {
        Ok(s) => s,
        Err(e) => return (Array2::from_elem((n[0], n[1]), 1.0 / nf as f64), Status::Failed(format!("{e:?}")), 0),
    };
    solver.solve();
    let status = clarabel_status(solver.solution.status);
    let mut f = Array2::from_shape_fn((n[0], n[1]), |(i, j)| solver.solution.x[i * n[1] + j].max(0.0));
    let s = f.sum();
    if s > 0.0 {
        f /= s;
    }
    (f, status, solver.solution.iterations as usize)
}

/// Euclidean projection onto the probability simplex: `v ← max(v − τ, 0)` with `τ` the
/// root of `φ(τ) = Σ max(v − τ, 0) − 1`.
///
/// Michelot's iteration (1986) `τ ← (Σ_{v > τ} v − 1) / |{v > τ}|` is Newton's method on
/// the convex, decreasing, piecewise-linear `φ`; from `τ₀ = (Σ v − 1)/n ≤ τ*` it rises
/// monotonically and stops, exactly, once the set `{v > τ}` no longer changes. Each step
/// here is one branch-free pass over all entries (a sum and a count under a mask), with
/// no index list to filter and no allocation (the index-list version took 18 % of the
/// fast solver's time on the bench case).
pub(crate) fn project_simplex(v: &mut [f64]) {
    if v.is_empty() {
        return;
    }
    let mut tau = (v.iter().sum::<f64>() - 1.0) / v.len() as f64;
    let mut count = v.len();
    // Monotone and finite (at most n distinct sets); the cap only guards rounding.
    for _ in 0..v.len() {
        let (sum, n) = above(v, tau);
        if n == count || n == 0 {
            break;
        }
        count = n;
        tau = (sum - 1.0) / n as f64;
    }
    for x in v.iter_mut() {
        *x = (*x - tau).max(0.0);
    }
}

/// `(Σ_{x > τ} x, |{x > τ}|)`, in four lanes that the compiler vectorises.
fn above(v: &[f64], tau: f64) -> (f64, usize) {
    let (mut s, mut k) = ([0.0f64; 4], [0.0f64; 4]);
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            let m = if c[l] > tau { 1.0 } else { 0.0 };
            s[l] += m * c[l];
            k[l] += m;
        }
    }
    for &x in rest {
        if x > tau {
            s[0] += x;
            k[0] += 1.0;
        }
    }
    (s.iter().sum(), k.iter().sum::<f64>() as usize)
}

/// `K` and `Kᵀ` by FFT: the full convolution of f with A on a P-grid large enough that
/// nothing wraps (`P ≥ n + 2k`), cropped to the fitted region at `off`.
///
/// Real-to-complex transforms along rows (P₁/2 + 1 columns of the spectrum, not P₁), and
/// both directions pruned to the rows that hold data: the forward transform of `f` runs
/// only its n₀ rows (the others are zero), the inverse only the rows read back (the fitted
/// region for `K f`, the support for `Kᵀ r`). Counted in 1-D transforms that is about a
/// third of full complex 2-D transforms; measured on a 41² support with a 17² kernel the
/// fast solve took 216 ms instead of 397 ms. For the full model `KᵀK` is itself a
/// convolution, with the kernel's autocorrelation (spectrum `|Â|²`), so a gradient costs
/// one product instead of two: 206 → 125 ms on the same case, the same iterates.
struct Conv {
    p: [usize; 2],
    /// Columns of the half spectrum, `P₁/2 + 1`.
    h: usize,
    off: [usize; 2],
    /// Â on the half spectrum in column layout (`h` columns of P₀).
    ahat: Vec<Complex64>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    col_fwd: Arc<dyn Fft<f64>>,
    col_inv: Arc<dyn Fft<f64>>,
    row: Vec<f64>,
    row_c: Vec<Complex64>,
    /// The half spectrum transposed: one column after another.
    col: Vec<Complex64>,
    scratch: Vec<Complex64>,
    /// `max |Â|²` = ‖K‖² bound (the fitted region is a restriction of the full convolution).
    lmax: f64,
    /// `|Â|²` on the half spectrum (column layout): `KᵀK` as one convolution when the fit
    /// is the full model.
    gram: Vec<f64>,
    /// Whether the fitted region is the whole convolution (then `KᵀK f` = one product).
    full: bool,
    /// `1 / (|Â|² + α|D̂|²)`: the preconditioner of [`dual_bound`]'s correction.
    pre: Vec<f64>,
}

/// What [`Conv::back`] multiplies the spectrum by.
#[derive(Clone, Copy)]
enum Mult {
    A,
    AConj,
    Gram,
    Pre,
}

impl Conv {
    fn new(pr: &Problem) -> Self {
        let n = pr.n();
        let (kh, kw) = pr.a.dim();
        let fast = crate::correlate::fast_len;
        // Rows of even length: the real transform is cheapest there.
        let p = [fast(n[0] + kh - 1), 2 * fast((n[1] + kw).div_ceil(2))];
        let h = p[1] / 2 + 1;
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let (r2c, c2r) = (rp.plan_fft_forward(p[1]), rp.plan_fft_inverse(p[1]));
        let (col_fwd, col_inv) = (cp.plan_fft_forward(p[0]), cp.plan_fft_inverse(p[0]));
        let sl = [
            r2c.get_scratch_len(),
            c2r.get_scratch_len(),
            col_fwd.get_inplace_scratch_len(),
            col_inv.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        let mut g = Conv {
            p,
            h,
            off: pr.off,
            ahat: Vec::new(),
            r2c,
            c2r,
            col_fwd,
            col_inv,
            row: vec![0.0; p[1]],
            row_c: vec![Complex64::default(); h],
            col: vec![Complex64::default(); p[0] * h],
            scratch: vec![Complex64::default(); sl],
            lmax: 0.0,
            gram: Vec::new(),
            pre: Vec::new(),
            full: pr.c.dim() == (n[0] + kh - 1, n[1] + kw - 1),
        };
        g.forward(pr.a.view(), [0, 0]);
        g.ahat = g.col.clone();
        g.gram = g.ahat.iter().map(|z| z.norm_sqr()).collect();
        g.lmax = g.gram.iter().cloned().fold(0.0, f64::max);
        let d = |k: usize, p: usize| 2.0 - 2.0 * (2.0 * std::f64::consts::PI * k as f64 / p as f64).cos();
        // Column layout: entry `j·P₀ + i` is frequency (i, j).
        g.pre = (0..p[0] * h)
            .map(|ji| 1.0 / (g.gram[ji] + pr.alpha * (d(ji % p[0], p[0]) + d(ji / p[0], p[1])) + 1e-12 * g.lmax))
            .collect();
        g
    }
    /// Spectrum of `x` placed at `at` on the zero P-grid, into `col` (column after column).
    ///
    /// The spectrum stays in column layout until [`Conv::back`] has multiplied it and run
    /// the inverse column transforms: two transposes per product instead of four, and only
    /// of the rows that hold data or are read back.
    fn forward(&mut self, x: ArrayView2<f64>, at: [usize; 2]) {
        let p0 = self.p[0];
        self.col.fill(Complex64::default());
        for i in 0..x.nrows() {
            self.row.fill(0.0);
            for (j, &v) in x.row(i).iter().enumerate() {
                self.row[at[1] + j] = v;
            }
            let r = at[0] + i;
            // Only a length mismatch can fail, and the buffers are sized by the plan.
            let _ = self.r2c.process_with_scratch(&mut self.row, &mut self.row_c, &mut self.scratch);
            for (j, &z) in self.row_c.iter().enumerate() {
                self.col[j * p0 + r] = z;
            }
        }
        self.col_fwd.process_with_scratch(&mut self.col, &mut self.scratch);
    }
    /// Multiplies the spectrum by Â (or its conjugate, `|Â|²`, the preconditioner),
    /// transforms back, and writes the real part of rows `at.0 ..`, columns `at.1 ..`
    /// (scaled) into `out`.
    fn back(&mut self, mult: Mult, at: [usize; 2], out: &mut Array2<f64>) {
        let (h, p0) = (self.h, self.p[0]);
        match mult {
            Mult::A => self.col.iter_mut().zip(&self.ahat).for_each(|(z, a)| *z *= a),
            Mult::AConj => self.col.iter_mut().zip(&self.ahat).for_each(|(z, a)| *z *= a.conj()),
            Mult::Gram => self.col.iter_mut().zip(&self.gram).for_each(|(z, a)| *z *= a),
            Mult::Pre => self.col.iter_mut().zip(&self.pre).for_each(|(z, a)| *z *= a),
        }
        self.col_inv.process_with_scratch(&mut self.col, &mut self.scratch);
        let scale = 1.0 / (p0 * self.p[1]) as f64;
        let (rows, cols) = out.dim();
        for i in 0..rows {
            let r = at[0] + i;
            for (j, z) in self.row_c.iter_mut().enumerate() {
                *z = self.col[j * p0 + r];
            }
            // The spectrum of a real row is Hermitian: DC and Nyquist are real up to rounding.
            self.row_c[0].im = 0.0;
            self.row_c[h - 1].im = 0.0;
            let _ = self.c2r.process_with_scratch(&mut self.row_c, &mut self.row, &mut self.scratch);
            for j in 0..cols {
                out[[i, j]] = self.row[at[1] + j] * scale;
            }
        }
    }
    /// `out = K f` (fitted region).
    fn apply(&mut self, f: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(f.view(), [0, 0]);
        self.back(Mult::A, self.off, out);
    }
    /// `out = Kᵀ r`: the correlation of r (placed at `off`) with A.
    fn adjoint(&mut self, r: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(r.view(), self.off);
        self.back(Mult::AConj, [0, 0], out);
    }
    /// `out = KᵀK f`: one product for the full model, `K` then `Kᵀ` otherwise (`res` is
    /// scratch of the fitted region's shape).
    fn gram(&mut self, f: &Array2<f64>, res: &mut Array2<f64>, out: &mut Array2<f64>) {
        if self.full {
            self.forward(f.view(), [0, 0]);
            self.back(Mult::Gram, [0, 0], out);
        } else {
            self.apply(f, res);
            self.adjoint(res, out);
        }
    }
    /// `out = M⁻¹ v` on the support, `M = |Â|² + α|D̂|²` circulant on the P-grid: an SPD
    /// preconditioner for `H` (exact in the interior for the full model, where `KᵀK` has
    /// the spectrum `|Â|²`).
    fn precondition(&mut self, v: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(v.view(), [0, 0]);
        self.back(Mult::Pre, [0, 0], out);
    }
}

/// `H v = KᵀK v + α DᵀD v` (half the objective's Hessian); `res` is scratch of the fitted
/// region's shape.
fn hess(p: &Problem, op: &mut Conv, v: &Array2<f64>, res: &mut Array2<f64>) -> Array2<f64> {
    let (mut out, mut dtd) = (Array2::zeros(v.dim()), Array2::zeros(v.dim()));
    hess_into(p, op, v, res, &mut dtd, &mut out);
    out
}

/// As [`hess`], into `out` (`dtd` is scratch of the support's shape).
fn hess_into(
    p: &Problem,
    op: &mut Conv,
    v: &Array2<f64>,
    res: &mut Array2<f64>,
    dtd: &mut Array2<f64>,
    out: &mut Array2<f64>,
) {
    op.gram(v, res, out);
    Problem::smooth_into(v, dtd);
    out.scaled_add(p.alpha, dtd);
}

/// Conjugate-gradient iterations for the dual bound's correction.
const CERT_CG: usize = 500;

/// A lower bound on the optimum and what it says about a candidate `f`.
struct Certificate {
    /// `(F(f) − D) / F(f)`: an upper bound on `f`'s relative suboptimality.
    gap: f64,
    /// `H f − b`, half the gradient at `f`.
    w: Array2<f64>,
    /// `Σ f w`: the simplex multiplier at `f`.
    multiplier: f64,
}

/// Certifies `f` for the whole support by weak Lagrangian duality.
///
/// With `F(f) = fᵀHf − 2bᵀf + ‖c‖²` (`b = Kᵀc`), the Lagrangian of `f ≥ 0`, `Σ f = 1` has,
/// for *any* `f̂`, the dual-feasible point `λ = H f̂ − b − ν ≥ 0` with `ν = min (H f̂ − b)`,
/// hence `F* ≥ D(f̂) = ‖c‖² − f̂ᵀHf̂ + 2 min_i (H f̂ − b)_i`. At `f̂ = f` the gap `F(f) − D`
/// is the Frank–Wolfe gap, which stays large while points outside the support have a
/// gradient a little below the multiplier. The correction `f̂ = f + tδ`, `H δ = e` with
/// `e = (Σ f w − w)₊` by preconditioned CG (circulant `|Â|² + α|D̂|²`), lifts those points
/// to the multiplier; the bound holds for any `δ` and `t` (only its tightness depends on
/// them), so `t` is the best of a few.
fn dual_bound(p: &Problem, op: &mut Conv, f: &Array2<f64>) -> Certificate {
    let mut res = Array2::zeros(p.c.dim());
    let mut b = Array2::zeros(f.dim());
    op.adjoint(&p.c, &mut b);
    let cc: f64 = p.c.iter().map(|v| v * v).sum();
    let hf = hess(p, op, f, &mut res);
    let w = &hf - &b;
    let (fval, _) = p.objective_by(op, f);
    let multiplier = (&w * f).sum();
    let fhf = (f * &hf).sum();
    let r = w.mapv(|v| (multiplier - v).max(0.0));
    // The bound from the correction `delta`, best over a few step lengths t.
    let gap_of = |delta: &Array2<f64>, op: &mut Conv, res: &mut Array2<f64>| {
        let hd = hess(p, op, delta, res);
        let (fhd, dhd) = ((f * &hd).sum(), (delta * &hd).sum());
        let bound = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
            .into_iter()
            .map(|t| {
                let low = ndarray::Zip::from(&w).and(&hd).fold(f64::INFINITY, |m, &wv, &hv| m.min(wv + t * hv));
                cc - (fhf + 2.0 * t * fhd + t * t * dhd) + 2.0 * low
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let gap = ((fval - bound) / fval.max(1e-300)).max(0.0);
        if gap.is_finite() { gap } else { f64::INFINITY }
    };
    // Every 50 iterations: stop once certified, or once the bound stops improving.
    let mut gap = f64::INFINITY;
    let delta = pcg(p, op, r, &|_| {}, CERT_CG, &mut |k, delta, op| {
        if k % 50 != 0 {
            return false;
        }
        let g = gap_of(delta, op, &mut res);
        let stop = g <= CERT_GAP || g > 0.9 * gap;
        gap = gap.min(g);
        stop
    });
    let gap = gap.min(gap_of(&delta, op, &mut res));
    Certificate { gap, w, multiplier }
}

/// Preconditioned conjugate gradients for `H x = r` on the subspace `project` maps onto
/// (`H` as in [`hess`], the preconditioner `project ∘ M⁻¹ ∘ project` with the circulant
/// `M` of [`Conv::precondition`], SPD on that subspace, so CG stays valid there): at most
/// `iters` iterations, until `rᵀz` falls by 1e-20 or `stop(k, x)` says so.
fn pcg(
    p: &Problem,
    op: &mut Conv,
    mut r: Array2<f64>,
    project: &dyn Fn(&mut Array2<f64>),
    iters: usize,
    stop: &mut dyn FnMut(usize, &Array2<f64>, &mut Conv) -> bool,
) -> Array2<f64> {
    let shape = r.dim();
    let (mut res, mut dtd) = (Array2::zeros(p.c.dim()), Array2::zeros(shape));
    let (mut z, mut q, mut x) = (Array2::zeros(shape), Array2::zeros(shape), Array2::zeros(shape));
    project(&mut r);
    op.precondition(&r, &mut z);
    project(&mut z);
    let mut d = z.clone();
    let mut rz = (&r * &z).sum();
    let rz0 = rz;
    for k in 1..=iters {
        if rz <= 1e-20 * rz0 || rz <= 0.0 {
            break;
        }
        hess_into(p, op, &d, &mut res, &mut dtd, &mut q);
        project(&mut q);
        let dq = (&d * &q).sum();
        if dq <= 0.0 {
            break;
        }
        let a = rz / dq;
        x.scaled_add(a, &d);
        r.scaled_add(-a, &q);
        op.precondition(&r, &mut z);
        project(&mut z);
        let rz1 = (&r * &z).sum();
        d *= rz1 / rz;
        d += &z;
        rz = rz1;
        if stop(k, &x, op) {
            break;
        }
    }
    x
}

/// Clarabel on the working set `set` (flat support indices) with the dense Hessian
/// `2 H_SS`, `f = 0` elsewhere; `None` if Clarabel rejects the problem.
///
/// Solved for the step `g = f − f0` from the screened `f0`: in `f` the objective
/// `fᵀHf − 2bᵀf` is `F − ‖c‖²`, and `F` can be ~1e-6 of `‖c‖²`, so Clarabel's relative gap
/// would be taken against the larger number (at 1e-10 the bench case came out 7.6e-6 above
/// the optimum, and needed 1e-13 and 18 iterations for 5.4e-7). In `g` it is the size of
/// the remaining improvement: 14 iterations, 8.2e-7.
fn solve_clarabel_set(
    p: &Problem,
    op: &mut Conv,
    set: &[usize],
    f0: &Array2<f64>,
) -> Option<(Array2<f64>, Status, usize)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, ZeroConeT};
    let n = p.n();
    let ns = set.len();
    let at = |i: usize| (i / n[1], i % n[1]);
    let mut res = Array2::zeros(p.c.dim());
    let mut b = Array2::zeros((n[0], n[1]));
    op.adjoint(&p.c, &mut b);
    let mut unit = Array2::<f64>::zeros((n[0], n[1]));
    // Upper triangle of 2 H_SS, one column (one H e_j) at a time. `H` couples only points
    // within twice the kernel radius per axis (both A's in `Σ_u A(u − i) A(u − j)` must
    // be non-zero; `DᵀD` reaches one point): the other entries are zero but for FFT
    // rounding, and are left out. With the full model's compact kernel that keeps 202 713 of
    // the bench case's 277 885 pairs (73 %), and Clarabel's products with P (a symmetric
    // product and three quadratic forms per KKT solve, plus iterative refinement; 42 % of
    // its time before) shrink alike: 0.38 → 0.30 s, the same 14 iterations and objective.
    let reach = [2 * p.k[0], 2 * p.k[1]];
    let near = |i: usize, j: usize| {
        let ((ri, ci), (rj, cj)) = (at(i), at(j));
        ri.abs_diff(rj) <= reach[0] && ci.abs_diff(cj) <= reach[1]
    };
    let (mut pc, mut pr, mut pv) = (vec![0usize], Vec::new(), Vec::new());
    for (cj, &j) in set.iter().enumerate() {
        unit[at(j)] = 1.0;
        let h = hess(p, op, &unit, &mut res);
        unit[at(j)] = 0.0;
        for (ci, &i) in set.iter().enumerate().take(cj + 1) {
            if near(i, j) {
                pr.push(ci);
                pv.push(2.0 * h[at(i)]);
            }
        }
        pc.push(pr.len());
    }
    let pm = CscMatrix::new(ns, ns, pc, pr, pv);
    // In the step g = f − f0 from the screened f0: the objective F(f0 + g) − F(f0) =
    // gᵀHg + 2 w0ᵀg is of the size of the remaining improvement, not of ‖c‖².
    let w0 = &hess(p, op, f0, &mut res) - &b;
    let q: Vec<f64> = set.iter().map(|&i| 2.0 * w0[at(i)]).collect();
    // Rows: Σ g = 0, then −g ≤ f0.
    let (mut ac, mut ar, mut av) = (vec![0usize], Vec::new(), Vec::new());
    for k in 0..ns {
        ar.extend([0, 1 + k]);
        av.extend([1.0, -1.0]);
        ac.push(ar.len());
    }
    let am = CscMatrix::new(ns + 1, ns, ac, ar, av);
    let mut rhs = vec![0.0; ns + 1];
    for (k, &i) in set.iter().enumerate() {
        rhs[1 + k] = f0[at(i)];
    }
    let cones = [ZeroConeT(1), NonnegativeConeT(ns)];
    // Gaps: relative to the step's objective (see above), absolute far below F.
    let settings = clarabel_settings(1e-14, 1e-10);
    let mut solver = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings).ok()?;
    solver.solve();
    let mut f = Array2::zeros((n[0], n[1]));
    for (k, &i) in set.iter().enumerate() {
        f[at(i)] = (f0[at(i)] + solver.solution.x[k]).max(0.0);
    }
    let mass = f.sum();
    if mass > 0.0 {
        f /= mass;
    }
    Some((f, clarabel_status(solver.solution.status), solver.solution.iterations as usize))
}

/// Clarabel's settings with the given gap tolerances (quiet; faer's LDL when built in).
///
/// `KᵀK` fills the factor in densely over the variables it couples, where faer's
/// supernodal LDL beats QDLDL (full residual form on the bench case: 4.7 s → 2.6 s). One
/// thread: windows already run in parallel, and faer's two workers spun against each other
/// (5.4 s, 29 s of system time).
fn clarabel_settings(gap_abs: f64, gap_rel: f64) -> clarabel::solver::DefaultSettings<f64> {
    clarabel::solver::DefaultSettings {
        verbose: false,
        tol_gap_abs: gap_abs,
        tol_gap_rel: gap_rel,
        direct_solve_method: if cfg!(feature = "faer") { "faer" } else { "qdldl" }.into(),
        max_threads: 1,
        ..clarabel::solver::DefaultSettings::default()
    }
}

/// Clarabel's status in ours.
fn clarabel_status(s: clarabel::solver::SolverStatus) -> Status {
    use clarabel::solver::SolverStatus;
    match s {
        SolverStatus::Solved => Status::Solved,
        SolverStatus::AlmostSolved => Status::AlmostSolved,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::MaxIterations,
        other => Status::Failed(format!("{other:?}")),
    }
}

/// Power iterations for the estimate of ‖K‖² in [`solve_fast`].
const POWER_ITER: usize = 30;
/// Margin on the power-iteration estimate of ‖K‖².
const POWER_MARGIN: f64 = 1.25;

/// Power-iteration estimate of ‖K‖² = λ_max(KᵀK) from a pseudo-random start: a lower bound
/// that converges from below.
///
/// Why: FISTA's step is 1/L, and the bound max|Â|² on ‖K‖² ignores that K only reads the
/// fitted shifts from a support-sized f. For the exact valid model on rendered windows the
/// true ‖K‖² was 0.24–0.34 of the bound, so the bound's step was 3–4× too short. After
/// [`POWER_ITER`] iterations, eigenvalues below 0.8 λ_max keep less than 0.8⁶⁰ ≈ 2e-6 of
/// their weight, so the estimate times [`POWER_MARGIN`] is at least about λ_max; the solver
/// also checks that its objective never rises.
fn power_norm(p: &Problem, op: &mut Conv, iterations: usize) -> f64 {
    let n = p.n();
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut v = Array2::from_shape_fn((n[0], n[1]), |_| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    let mut r = Array2::zeros(p.c.dim());
    let mut w = Array2::zeros((n[0], n[1]));
    let mut est = 0.0;
    for _ in 0..iterations {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        v /= norm;
        op.gram(&v, &mut r, &mut w);
        est = (&w * &v).sum();
        std::mem::swap(&mut v, &mut w);
    }
    est
}

/// The fast solver: FISTA, with [`newton_step`]s when `newton` (the Clarabel path's
/// screening runs without them: it wants the support, not the optimum).
///
/// Measured (2026-12-13, one process, medians of 3): the bench case 99 → 30–36 ms,
/// its objective 3.5e-7 above Clarabel's → 5.3e-7 below; over eight bench-like problems
/// (both models, α = 1e-3…0.1, one noisy) 1215 → 665–747 ms in all, every one at or below
/// Clarabel's objective but α = 1e-3 (within 1.7e-6).
fn solve_fast(p: &Problem, op: &mut Conv, max_iter: usize, tol: f64, newton: bool) -> (Array2<f64>, Status, usize) {
    solve_fast_near(p, op, max_iter, tol, newton, None)
}

/// [`solve_fast`] starting from `init` (a PDF on the same support) instead of the uniform
/// PDF: a solve near a known one ends as soon as its certificate does.
fn solve_fast_near(
    p: &Problem,
    op: &mut Conv,
    max_iter: usize,
    tol: f64,
    newton: bool,
    init: Option<&Array2<f64>>,
) -> (Array2<f64>, Status, usize) {
    let start = POWER_MARGIN * power_norm(p, op, POWER_ITER);
    solve_fast_from(p, op, max_iter, tol, start, newton, init)
}

/// A Newton step on the free set of `f`, safeguarded: the new point and its objective if
/// it lowers `F(f) = fval`, `None` otherwise.
///
/// Why: FISTA finds the support within a few hundred iterations, then crawls: on the
/// bench case it needs ~3000 more on the ill-conditioned kernel (α|D̂|² is all that lifts
/// the smallest eigenvalues of `H`). With the support known the QP is the linear system
/// `H_SS f_S = b_S + λ 1` on `Σ f = 1`. The free set `S` is `f > 0` plus the points whose
/// gradient `w = H f − b` is below the multiplier `λ = Σ f w` (they want mass); the step
/// `g` solves `P H P g = −P w` by conjugate gradients ([`face_cg`]). The path
/// `Π(f + t g)`, `t = 1, ½, …` (`Π` the simplex projection) drops the points the step would
/// make negative; the first `t` that lowers `F` is taken.
fn newton_step(
    p: &Problem,
    op: &mut Conv,
    f: &Array2<f64>,
    w: &Array2<f64>,
    (ktc, cc, fval): (&Array2<f64>, f64, f64),
) -> Option<(Array2<f64>, f64)> {
    let lam = (w * f).sum();
    let free = ndarray::Zip::from(f).and(w).map_collect(|&fv, &wv| fv > 0.0 || wv < lam);
    if free.iter().filter(|&&x| x).count() < 2 {
        return None;
    }
    let g = face_cg(p, op, &free, w);
    let (mut res, mut dtd, mut q) = (Array2::zeros(p.c.dim()), Array2::zeros(f.dim()), Array2::zeros(f.dim()));
    let mut t = 1.0;
    for _ in 0..NEWTON_PATH {
        let mut cand = f + &(&g * t);
        if let Some(sl) = cand.as_slice_mut() {
            project_simplex(sl);
        }
        hess_into(p, op, &cand, &mut res, &mut dtd, &mut q);
        let fc = (&cand * &q).sum() - 2.0 * (&cand * ktc).sum() + cc;
        if fc < fval {
            return Some((cand, fc));
        }
        t *= 0.5;
    }
    None
}

/// The step `g` on the face `free` that solves `P H P g = −P w` by [`pcg`], at most
/// [`NEWTON_CG`] iterations; `P` projects onto the face's tangent space (zero outside,
/// mean removed inside).
fn face_cg(p: &Problem, op: &mut Conv, free: &Array2<bool>, w: &Array2<f64>) -> Array2<f64> {
    let nf = free.iter().filter(|&&x| x).count().max(1);
    let tangent = |v: &mut Array2<f64>| {
        let mean = ndarray::Zip::from(&*v).and(free).fold(0.0, |a, &x, &m| if m { a + x } else { a }) / nf as f64;
        ndarray::Zip::from(v).and(free).for_each(|x, &m| *x = if m { *x - mean } else { 0.0 });
    };
    pcg(p, op, w.mapv(|v| -v), &tangent, NEWTON_CG, &mut |_, _, _| false)
}

/// Conjugate-gradient iterations of one [`newton_step`].
const NEWTON_CG: usize = 100;
/// Halvings of the step length a [`newton_step`] tries before giving up.
const NEWTON_PATH: usize = 12;
/// FISTA iterations before the first [`newton_step`], and between two of them
/// ([`NEWTON_EVERY`]). Measured on eight problems (the bench case at α = 1e-3, 1e-2,
/// 0.1 and bench-like ones of both models, one noisy): 300/50/100 CG iterations was the
/// best of the tried settings (start 200–400, every 30–100, 30–150 CG iterations).
const NEWTON_START: usize = 300;
/// See [`NEWTON_START`].
const NEWTON_EVERY: usize = 50;
/// A Newton step that lowers `F` by less than this fraction, [`NEWTON_STALLS`] times in a
/// row, ends the solve as [`Status::AlmostSolved`]: the support has settled and the face
/// solve has nothing left to give. Once (instead of twice) stopped α = 1e-3 at 1.9e-5 above
/// the Clarabel optimum, twice at 1.2e-6 *below* it.
const NEWTON_STALL: f64 = 1e-7;
/// See [`NEWTON_STALL`].
const NEWTON_STALLS: usize = 2;
/// A single Newton step that lowers `F` by less than this fraction ends the solve too: the
/// step solves the face QP, so the iterate is already at the face's optimum to about this
/// much. On the bench case at α = 0.01 the steps at iterations 400 and
/// 450 gained 2.1e-9 and 1.6e-9: the solve now ends at 400 (1134 instead of 1405 FFT
/// products, objective 4.95e-7 below Clarabel's instead of 5.32e-7). At α = 1e-3 and 1e-4
/// no step gains less than 2.6e-8, so nothing changes there.
const NEWTON_SETTLED: f64 = 1e-8;

/// [`solve_fast_near`] from a given estimate of ‖K‖² (tests start it far too low).
fn solve_fast_from(
    p: &Problem,
    op: &mut Conv,
    max_iter: usize,
    tol: f64,
    start: f64,
    newton: bool,
    init: Option<&Array2<f64>>,
) -> (Array2<f64>, Status, usize) {
    let n = p.n();
    let cc: f64 = p.c.iter().map(|v| v * v).sum();
    // Lipschitz constant of ∇F = 2Kᵀ(K f − c) + 2α DᵀD f; ‖DᵀD‖ ≤ 8 in 2-D (4 in 1-D).
    // ‖K‖² from power iteration with a margin (see [`power_norm`]), never above the bound
    // max|Â|²; doubled, up to that bound, if the objective ever rises.
    let dmax = if n[0] > 1 && n[1] > 1 { 8.0 } else { 4.0 };
    let bound = 1.05 * op.lmax;
    let mut knorm = start.min(bound);
    let lip = |knorm: f64| 2.0 * (knorm + p.alpha * dmax) + 1e-300;
    let mut step = 1.0 / lip(knorm);
    let shape = (n[0], n[1]);
    let mut f = match init {
        Some(x) if x.dim() == shape => x.clone(),
        _ => Array2::from_elem(shape, 1.0 / (n[0] * n[1]) as f64),
    };
    let mut y = f.clone();
    let mut next = f.clone();
    let mut res = Array2::zeros(p.c.dim());
    let (mut grad, mut dtd) = (Array2::zeros(shape), Array2::zeros(shape));
    let mut t = 1.0f64;
    let mut gap_rel = f64::INFINITY;
    let mut it = 0;
    // ∇F(x)/2 into `grad`; returns F(x).
    let gradient =
        |x: &Array2<f64>, op: &mut Conv, res: &mut Array2<f64>, grad: &mut Array2<f64>, dtd: &mut Array2<f64>| -> f64 {
            op.apply(x, res);
            *res -= &p.c;
            op.adjoint(res, grad);
            let sm = Problem::smooth_into(x, dtd);
            grad.scaled_add(p.alpha, dtd);
            res.iter().map(|v| v * v).sum::<f64>() + p.alpha * sm
        };
    // Certificate: the Frank–Wolfe gap ∇F(f)·f − min ∇F(f) ≥ F(f) − F*, relative to F(f).
    let certify = |f: &Array2<f64>,
                   op: &mut Conv,
                   res: &mut Array2<f64>,
                   grad: &mut Array2<f64>,
                   dtd: &mut Array2<f64>|
     -> (f64, f64) {
        let fval = gradient(f, op, res, grad, dtd);
        let gap = 2.0 * ((&*grad * f).sum() - grad.iter().cloned().fold(f64::INFINITY, f64::min));
        (gap.max(0.0) / fval.max(1e-14 * cc).max(1e-300), fval)
    };
    let mut history: Vec<f64> = Vec::new();
    // The lowest objective seen, and where.
    let mut best = (gradient(&f, op, &mut res, &mut grad, &mut dtd), f.clone());
    // Kᵀc, so that the iterations need only KᵀK y (one product for the full model).
    let mut ktc = Array2::zeros(shape);
    op.adjoint(&p.c, &mut ktc);
    let mut stalls = 0;
    while it < max_iter {
        it += 1;
        hess_into(p, op, &y, &mut res, &mut dtd, &mut grad);
        grad -= &ktc;
        ndarray::Zip::from(&mut next).and(&y).and(&grad).for_each(|x, &yv, &g| *x = yv - 2.0 * step * g);
        if let Some(sl) = next.as_slice_mut() {
            project_simplex(sl);
        }
        // Gradient-based adaptive restart (O'Donoghue & Candès 2015).
        let restart =
            ndarray::Zip::from(&y).and(&next).and(&f).fold(0.0, |acc, &yv, &x1, &x0| acc + (yv - x1) * (x1 - x0)) > 0.0;
        let t1 = if restart { 1.0 } else { 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt()) };
        let beta = if restart { 0.0 } else { (t - 1.0) / t1 };
        ndarray::Zip::from(&mut y).and(&next).and(&f).for_each(|yv, &x1, &x0| *yv = x1 + beta * (x1 - x0));
        t = t1;
        std::mem::swap(&mut f, &mut next);
        if it % 10 == 0 {
            let (mut g, mut fval) = certify(&f, op, &mut res, &mut grad, &mut dtd);
            if newton && it >= NEWTON_START && it % NEWTON_EVERY == 0 && fval <= best.0 {
                // `grad` holds ∇F(f)/2 = H f − b after `certify`.
                if let Some((fnew, fnv)) = newton_step(p, op, &f, &grad, (&ktc, cc, fval)) {
                    let gain = fval - fnv;
                    stalls = if gain < NEWTON_SETTLED * fval {
                        NEWTON_STALLS
                    } else if gain < NEWTON_STALL * fval {
                        stalls + 1
                    } else {
                        0
                    };
                    f.assign(&fnew);
                    y.assign(&fnew);
                    t = 1.0;
                    (g, fval) = certify(&f, op, &mut res, &mut grad, &mut dtd);
                }
            }
            // A rise means the estimated step is too long: go back to the best iterate with
            // twice the estimate (at most the bound) and no momentum.
            if fval > best.0 * (1.0 + 1e-9) && knorm < bound {
                knorm = (2.0 * knorm).min(bound);
                step = 1.0 / lip(knorm);
                f.assign(&best.1);
                y.assign(&best.1);
                t = 1.0;
                continue;
            }
            if fval < best.0 {
                best.0 = fval;
                best.1.assign(&f);
            }
            gap_rel = g;
            if gap_rel <= tol {
                return (f, Status::Solved, it);
            }
            if stalls >= NEWTON_STALLS {
                return (f, Status::AlmostSolved, it);
            }
            // Stagnation: the objective fell by less than 1e-7 of itself over 100 iterations.
            history.push(fval);
            if history.len() > 10 && history[history.len() - 11] - fval <= 1e-7 * fval.abs() {
                return (f, Status::AlmostSolved, it);
            }
        }
    }
    gap_rel = gap_rel.min(certify(&f, op, &mut res, &mut grad, &mut dtd).0);
    let status = if gap_rel <= tol {
        Status::Solved
    } else if gap_rel <= 1e-2 {
        Status::AlmostSolved
    } else {
        Status::MaxIterations
    };
    (f, status, it)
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
mod tests {
    use super::*;

    fn gauss_kernel(s: usize, w: f64) -> Array2<f64> {
        let n = 2 * s + 1;
        Array2::from_shape_fn((n, n), |(i, j)| {
            let (r, c) = (i as f64 - s as f64, j as f64 - s as f64);
            (-(r * r + c * c) / (2.0 * w * w)).exp()
        })
    }

    /// C = A * f_true on the full grid (2S+1)², A truncated to radius k.
    fn synth(f_true: &Array2<f64>, s: usize, k: usize, w: f64) -> (Array2<f64>, Array2<f64>) {
        let a_full = gauss_kernel(s, w);
        let mut a = Array2::zeros(a_full.dim());
        a.slice_mut(s![s - k..=s + k, s - k..=s + k]).assign(&a_full.slice(s![s - k..=s + k, s - k..=s + k]));
        let m = f_true.nrows() / 2;
        let mut c = Array2::zeros(a.dim());
        for ((i, j), &fv) in f_true.indexed_iter() {
            let (di, dj) = (i as isize - m as isize, j as isize - m as isize);
            for ((u, v), &av) in a.indexed_iter() {
                let (x, y) = (u as isize + di, v as isize + dj);
                if x >= 0 && y >= 0 && (x as usize) < c.nrows() && (y as usize) < c.ncols() {
                    c[[x as usize, y as usize]] += fv * av;
                }
            }
        }
        (a, c)
    }

    fn cases() -> Vec<(&'static str, Array2<f64>)> {
        let m = 6;
        let n = 2 * m + 1;
        let norm = |mut f: Array2<f64>| {
            let s = f.sum();
            f /= s;
            f
        };
        let gauss = norm(Array2::from_shape_fn((n, n), |(i, j)| {
            let (r, c) = (i as f64 - 7.0, j as f64 - 5.0);
            (-(r * r + c * c) / (2.0 * 1.5 * 1.5)).exp()
        }));
        let bimodal = norm(Array2::from_shape_fn((n, n), |(i, j)| {
            let g = |r: f64, c: f64| (-(r * r + c * c) / 2.0).exp();
            g(i as f64 - 3.5, j as f64 - 6.0) + g(i as f64 - 9.0, j as f64 - 6.0)
        }));
        let strip =
            norm(Array2::from_shape_fn(
                (n, n),
                |(i, j)| if (2..=10).contains(&i) && (5..=7).contains(&j) { 1.0 } else { 0.0 },
            ));
        vec![("gaussian", gauss), ("bimodal", bimodal), ("strip", strip)]
    }

    #[test]
    fn exact_cases_recovered_by_both_solvers() {
        for (name, f_true) in cases() {
            let (a, c) = synth(&f_true, 11, 5, 1.2);
            let mut set =
                DeconvolveSettings { support: Support::Fixed(6), kernel: Some(5), alpha: 1e-4, ..Default::default() };
            let fast = deconvolve(a.view(), c.view(), &set).unwrap();
            set.solver = Solver::Clarabel;
            let qp = deconvolve(a.view(), c.view(), &set).unwrap();
            for d in [&fast, &qp] {
                let l1: f64 = (&d.f - &f_true).iter().map(|v| v.abs()).sum();
                assert!(d.status.usable(), "{name}: {:?}", d.status);
                assert!(l1 < 0.02, "{name}: L1 {l1} ({:?})", d.status);
            }
            let rel = (fast.objective - qp.objective).abs() / qp.objective.abs().max(1e-12);
            assert!(
                rel < 1e-4 || (fast.objective - qp.objective).abs() < 1e-9,
                "{name}: objectives {} vs {}",
                fast.objective,
                qp.objective
            );
        }
    }

    #[test]
    fn solvers_agree_at_the_default_alpha() {
        let (_, f_true) = &cases()[1];
        let (a, c) = synth(f_true, 11, 5, 1.2);
        let mut set = DeconvolveSettings { support: Support::Fixed(6), kernel: Some(5), ..Default::default() };
        let fast = deconvolve(a.view(), c.view(), &set).unwrap();
        set.solver = Solver::Clarabel;
        let qp = deconvolve(a.view(), c.view(), &set).unwrap();
        let rel = (fast.objective - qp.objective) / qp.objective;
        assert!(rel.abs() < 1e-4, "fast {} vs clarabel {}", fast.objective, qp.objective);
    }

    #[test]
    fn estimated_step_reaches_the_optimum_on_the_valid_model() {
        // The valid model, where ‖K‖² is well below the bound max|Â|²: the estimate is close
        // to λ_max from below, and the fast solver meets Clarabel's optimum from it — and
        // also from an estimate 1000× too small, which the rising objective corrects.
        let (_, f_true) = &cases()[1];
        let (a, c) = synth(f_true, 11, 5, 1.2);
        let set = DeconvolveSettings { support: Support::Fixed(4), ..Default::default() };
        let p = problem(a.view(), c.view(), &set).unwrap();
        let mut op = Conv::new(&p);
        let est = power_norm(&p, &mut op, POWER_ITER);
        let exact = power_norm(&p, &mut op, 2000);
        assert!(est <= exact * (1.0 + 1e-9) && est * POWER_MARGIN >= exact, "estimate {est}, λ_max {exact}");
        assert!(exact < 0.9 * op.lmax, "λ_max {exact} against the bound {}", op.lmax);
        let qp = deconvolve(a.view(), c.view(), &DeconvolveSettings { solver: Solver::Clarabel, ..set }).unwrap();
        for start in [POWER_MARGIN * est, 1e-3 * est] {
            let (f, status, _) = solve_fast_from(&p, &mut Conv::new(&p), set.max_iter, set.tol, start, true, None);
            let (obj, _) = p.objective(&f);
            let rel = (obj - qp.objective) / qp.objective;
            assert!(
                status.usable() && rel.abs() < 1e-4,
                "start {start}: {status:?}, fast {obj} vs clarabel {}",
                qp.objective
            );
        }
    }

    #[test]
    fn fft_operator_matches_the_direct_convolution_and_its_adjoint() {
        // Valid and full models, square and oblong supports, and the 1-D problem.
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (shape, support, kernel) in [
            ((25, 25), 4, None),
            ((25, 25), 6, Some(5)),
            ((31, 21), 5, Some(3)),
            ((1, 41), 7, Some(9)),
            ((1, 41), 9, None),
        ] {
            let a = Array2::from_shape_fn(shape, |_| rnd());
            let c = Array2::from_shape_fn(shape, |_| rnd());
            let set = DeconvolveSettings { support: Support::Fixed(support), kernel, ..Default::default() };
            let p = problem(a.view(), c.view(), &set).unwrap();
            let n = p.n();
            let f = Array2::from_shape_fn((n[0], n[1]), |_| rnd());
            let r = Array2::from_shape_fn(p.c.dim(), |_| rnd());
            let mut op = Conv::new(&p);
            let (mut kf, mut ktr) = (Array2::zeros(p.c.dim()), Array2::zeros((n[0], n[1])));
            op.apply(&f, &mut kf);
            op.adjoint(&r, &mut ktr);
            let direct = p.apply(&f);
            let err = (&kf - &direct).iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(err < 1e-12, "{shape:?} M {support} K {kernel:?}: K f off by {err}");
            let (lhs, rhs) = ((&kf * &r).sum(), (&f * &ktr).sum());
            assert!((lhs - rhs).abs() < 1e-11 * lhs.abs().max(1.0), "{shape:?}: <Kf, r> {lhs} vs <f, Kᵀr> {rhs}");
            // KᵀK f: one product by |Â|² for the full model, K then Kᵀ for the valid one.
            assert_eq!(op.full, kernel.is_some(), "{shape:?} M {support} K {kernel:?}");
            let (mut gram, mut scratch, mut ktkf) =
                (Array2::zeros((n[0], n[1])), Array2::zeros(p.c.dim()), Array2::zeros((n[0], n[1])));
            op.gram(&f, &mut scratch, &mut gram);
            op.adjoint(&direct, &mut ktkf);
            let err = (&gram - &ktkf).iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(err < 1e-11, "{shape:?} M {support} K {kernel:?}: KᵀK f off by {err}");
        }
    }

    /// A bench-like problem: a Gaussian PDF off centre on a (2M+1)² support, a Gaussian
    /// kernel of radius k, the full model (`kernel: Some(k)`) or the valid one.
    fn bench_like(m: usize, k: usize, full: bool) -> (Problem, Array2<f64>) {
        let n = 2 * m + 1;
        let f_true = Array2::from_shape_fn((n, n), |(i, j)| {
            let (r, c) = (i as f64 - m as f64 - 4.0, j as f64 - m as f64 + 3.0);
            (-(r * r + c * c) / 8.0).exp()
        });
        let f_true = &f_true / f_true.sum();
        let s = if full { m + k } else { m + k + 6 };
        let (a, c) = synth(&f_true, s, k, 3.0);
        let set = DeconvolveSettings { support: Support::Fixed(m), kernel: full.then_some(k), ..Default::default() };
        (problem(a.view(), c.view(), &set).unwrap(), f_true)
    }

    #[test]
    fn working_set_qp_is_certified_for_the_whole_support() {
        // The working set (screened support + neighbours) holds well under the whole support;
        // its QP reaches the full residual-form QP's objective, the dual bound certifies it
        // for the whole support within CERT_GAP, and the PDFs' moments agree.
        for full in [true, false] {
            let (p, _) = bench_like(14, 6, full);
            let n = p.n();
            let mut op = Conv::new(&p);
            let (fq, sq, _) = solve_clarabel_full(&p);
            assert_eq!(sq, Status::Solved);
            let (fq_obj, _) = p.objective(&fq);
            let (f0, _, _) = solve_fast(&p, &mut op, SCREEN_ITER, 0.0, false);
            let set = dilate(&f0.mapv(|v| v > 0.0));
            let idx: Vec<usize> = set.iter().enumerate().filter_map(|(i, &b)| b.then_some(i)).collect();
            assert!(
                (idx.len() as f64) < 0.7 * (n[0] * n[1]) as f64,
                "full {full}: set {} of {}",
                idx.len(),
                n[0] * n[1]
            );
            let (fw, sw, _) = solve_clarabel_set(&p, &mut op, &idx, &f0).unwrap();
            assert!(sw.usable(), "{sw:?}");
            let (fw_obj, _) = p.objective(&fw);
            let cert = dual_bound(&p, &mut op, &fw);
            let bound = fw_obj * (1.0 - cert.gap);
            eprintln!(
                "full model {full}: set {} of {}, F {fw_obj:.9e} (full QP {fq_obj:.9e}), certified gap {:.2e}",
                idx.len(),
                n[0] * n[1],
                cert.gap
            );
            assert!(cert.gap <= CERT_GAP, "full {full}: gap {}", cert.gap);
            assert!(fw_obj <= fq_obj * (1.0 + CERT_GAP), "full {full}: {fw_obj} against {fq_obj}");
            // Soundness: the bound never exceeds an objective any feasible point reaches.
            assert!(bound <= fq_obj * (1.0 + 1e-9), "full {full}: bound {bound} above {fq_obj}");
            let mean = |f: &Array2<f64>, axis: usize| {
                f.indexed_iter().map(|(ij, v)| [ij.0, ij.1][axis] as f64 * v).sum::<f64>()
            };
            for axis in 0..2 {
                let d = (mean(&fw, axis) - mean(&fq, axis)).abs();
                assert!(d < 1e-3, "full {full}: mean along {axis} differs by {d} px");
            }
            // The entry point takes this path and certifies what it returns.
            let (fe, se, _) = solve_clarabel(&p, &mut op);
            assert!(se.usable() && dual_bound(&p, &mut op, &fe).gap <= CERT_GAP);
        }
    }

    #[test]
    fn newton_steps_reach_the_optimum_in_far_fewer_iterations() {
        // The same FISTA with and without the free-set Newton steps, on both models: with
        // them it must stop in at most a third of the iterations, at an objective no worse,
        // and within 1e-6 of Clarabel's (measured: 500 against 4060 iterations on the full
        // model, 750 against 3530 on the valid one, both 1e-8 below Clarabel).
        let set = DeconvolveSettings::default();
        for full in [true, false] {
            let (p, _) = bench_like(14, 6, full);
            let (fc, sc, _) = solve_clarabel(&p, &mut Conv::new(&p));
            assert!(sc.usable(), "{sc:?}");
            let fref = p.objective(&fc).0;
            let (f0, s0, it0) = solve_fast(&p, &mut Conv::new(&p), set.max_iter, set.tol, false);
            let (f1, s1, it1) = solve_fast(&p, &mut Conv::new(&p), set.max_iter, set.tol, true);
            let (o0, o1) = (p.objective(&f0).0, p.objective(&f1).0);
            eprintln!(
                "full {full}: FISTA {it0} iterations {o0:.9e} {s0:?}; Newton {it1} {o1:.9e} {s1:?}; Clarabel {fref:.9e}"
            );
            assert!(s1.usable(), "full {full}: {s1:?}");
            assert!(3 * it1 <= it0, "full {full}: {it1} iterations against {it0}");
            assert!(o1 <= o0 * (1.0 + 1e-7), "full {full}: {o1} against {o0}");
            assert!(o1 <= fref * (1.0 + 1e-6), "full {full}: {o1} against Clarabel's {fref}");
        }
    }

    #[test]
    fn hessian_vanishes_beyond_twice_the_kernel_radius() {
        // What the working set's sparse H_SS relies on: H e_j is zero (to FFT rounding) at
        // points more than 2k away along either axis, and not at 2k, on both models.
        for full in [true, false] {
            let (p, _) = bench_like(14, 6, full);
            let n = p.n();
            let mut op = Conv::new(&p);
            let mut res = Array2::zeros(p.c.dim());
            for j in [(0, 0), (n[0] / 2, n[1] / 2), (3, n[1] - 4), (n[0] - 1, 9)] {
                let mut e = Array2::zeros((n[0], n[1]));
                e[j] = 1.0;
                let h = hess(&p, &mut op, &e, &mut res);
                let top = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for ((r, c), &v) in h.indexed_iter() {
                    let (dr, dc) = (r.abs_diff(j.0), c.abs_diff(j.1));
                    if dr > 2 * p.k[0] || dc > 2 * p.k[1] {
                        assert!(v.abs() <= 1e-12 * top, "full {full}, column {j:?}: {v} at ({r}, {c})");
                    } else if (dr == 2 * p.k[0] && dc == 0) || (dr == 0 && dc == 2 * p.k[1]) {
                        assert!(v.abs() > 1e-6 * top, "full {full}, column {j:?}: nothing at reach ({r}, {c})");
                    }
                }
            }
        }
    }

    #[test]
    fn dual_bound_never_exceeds_the_optimum() {
        // For arbitrary feasible points, near and far, the bound stays below the optimum
        // (Clarabel's full QP), and it is tight only near the optimum.
        for full in [true, false] {
            let (p, f_true) = bench_like(8, 4, full);
            let mut op = Conv::new(&p);
            let (fq, _, _) = solve_clarabel_full(&p);
            let (fq_obj, _) = p.objective(&fq);
            let n = p.n();
            let mut seed = 11u64;
            let mut rnd = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64
            };
            let random = Array2::from_shape_fn((n[0], n[1]), |_| rnd());
            let uniform = Array2::from_elem((n[0], n[1]), 1.0);
            let mut spike = Array2::zeros((n[0], n[1]));
            spike[[1, 2]] = 1.0;
            for (name, f) in
                [("random", random), ("uniform", uniform), ("spike", spike), ("truth", f_true), ("optimum", fq.clone())]
            {
                let f = &f / f.sum();
                let (fv, _) = p.objective(&f);
                let cert = dual_bound(&p, &mut op, &f);
                let bound = fv * (1.0 - cert.gap);
                assert!(
                    bound <= fq_obj * (1.0 + 1e-9),
                    "full {full}, {name}: bound {bound} above the optimum {fq_obj}"
                );
                if name == "optimum" {
                    assert!(cert.gap < 1e-4, "full {full}: the optimum certifies only to {}", cert.gap);
                } else if name != "truth" {
                    assert!(cert.gap > 1e-2, "full {full}, {name}: far point certified to {}", cert.gap);
                }
            }
        }
    }

    #[test]
    fn simplex_projection_is_exact() {
        let mut v = vec![0.5, 0.9, -0.2, 0.3];
        project_simplex(&mut v);
        assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(v.iter().all(|&x| x >= 0.0));
        // KKT: the positive entries share v_i - x_i = θ = (0.5 + 0.9 + 0.3 - 1) / 3.
        let th = 0.7 / 3.0;
        assert!((v[0] - (0.5 - th)).abs() < 1e-12 && (v[1] - (0.9 - th)).abs() < 1e-12 && v[2] == 0.0);
        assert!((v[3] - (0.3 - th)).abs() < 1e-12);
        // Against the sort-based projection (Held, Wolfe & Crowder 1974) on random vectors
        // of several sizes and scales, with ties and all-negative inputs among them.
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut rand = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..300 {
            let n = 1 + trial % 97;
            let scale = [1e-3, 0.1, 1.0, 30.0][trial % 4];
            let shift = [-1.0, 0.0, 0.5][trial % 3];
            let mut v: Vec<f64> =
                (0..n).map(|k| if trial % 5 == 0 && k % 3 == 0 { 0.25 } else { scale * (rand() + shift) }).collect();
            let mut u = v.clone();
            u.sort_by(|a, b| b.total_cmp(a));
            let (mut sum, mut tau) = (0.0, 0.0);
            for (k, &uk) in u.iter().enumerate() {
                sum += uk;
                let t = (sum - 1.0) / (k + 1) as f64;
                if uk > t {
                    tau = t;
                }
            }
            let want: Vec<f64> = v.iter().map(|&x| (x - tau).max(0.0)).collect();
            project_simplex(&mut v);
            for (got, want) in v.iter().zip(&want) {
                assert!((got - want).abs() < 1e-12 * (1.0 + scale), "trial {trial}: {got} against {want}");
            }
        }
    }

    #[test]
    fn zero_correlations_give_no_data_not_nan() {
        let z = Array2::<f64>::zeros((11, 11));
        let d = deconvolve(z.view(), z.view(), &DeconvolveSettings::default()).unwrap();
        assert_eq!(d.status, Status::NoData);
        assert!(d.f.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn one_dimensional_variant() {
        let s = 12;
        let a = Array2::from_shape_fn((1, 2 * s + 1), |(_, j)| (-((j as f64 - s as f64).powi(2)) / 3.0).exp());
        let c = Array2::from_shape_fn((1, 2 * s + 1), |(_, j)| {
            0.5 * (-((j as f64 - s as f64 - 2.0).powi(2)) / 3.0).exp()
                + 0.5 * (-((j as f64 - s as f64 + 3.0).powi(2)) / 3.0).exp()
        });
        let set = DeconvolveSettings { support: Support::Fixed(5), kernel: Some(6), alpha: 1e-5, ..Default::default() };
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        assert_eq!(d.f.dim(), (1, 11));
        assert!((d.f[[0, 7]] - 0.5).abs() < 0.05 && (d.f[[0, 2]] - 0.5).abs() < 0.05, "{:?}", d.f);
    }

    #[test]
    fn mass_beyond_the_support_piles_on_the_edge() {
        let n = 13;
        let mut f_true = Array2::zeros((n + 8, n + 8));
        f_true[[10, 19]] = 1.0; // displacement (0, +9): beyond a support of half-width 6
        let (a, c) = synth(&f_true, 16, 4, 1.2);
        let set = DeconvolveSettings { support: Support::Fixed(6), kernel: Some(4), ..Default::default() };
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        assert!(d.edge_mass > set.edge_mass, "edge mass {}", d.edge_mass);
        assert!(d.edge_peak >= PILE_UP, "edge peak {}", d.edge_peak);
        // The same motion inside the support: no pile-up.
        let mut f_in = Array2::zeros((n + 8, n + 8));
        f_in[[10, 13]] = 1.0;
        let (a, c) = synth(&f_in, 16, 4, 1.2);
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        assert!(d.edge_peak < PILE_UP, "edge peak {}", d.edge_peak);
    }

    #[test]
    fn an_isolated_edge_point_is_not_a_pile_up() {
        // A PDF with its peak inside and 3 % in one edge point (the demo's noise spikes), and
        // one whose peak density sits on the edge (truncated motion); and 1-D alike.
        let mut f = Array2::zeros((9, 9));
        f[[4, 4]] = 0.5;
        f[[4, 5]] = 0.47;
        f[[0, 7]] = 0.03;
        assert!(edge(&f) > 0.02);
        approx::assert_abs_diff_eq!(edge_peak(&f), 0.06, epsilon = 1e-12);
        f[[4, 8]] = 0.4;
        assert!(edge_peak(&f) >= PILE_UP, "{}", edge_peak(&f));
        let line = Array2::from_shape_vec((1, 5), vec![0.0, 0.1, 0.2, 0.3, 0.4]).unwrap();
        approx::assert_abs_diff_eq!(edge_peak(&line), 1.0);
        approx::assert_abs_diff_eq!(edge_peak(&Array2::zeros((3, 3))), 0.0);
    }
}
