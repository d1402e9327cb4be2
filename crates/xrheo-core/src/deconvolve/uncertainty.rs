//! The standard error of a PDF's mean, from the noise its own residual shows and from how
//! blocks of the pairs move it.
//!
//! To first order the mean `m = Σ x f(x)` of the solution responds linearly to a change
//! `δc` of C: `δm = gᵀ δc`. For the full PDF, with the points of zero probability held at
//! zero (the active set) and `Σ f = 1`, the KKT conditions of eq. 3.12 give
//! `δf = (P H P)⁺ P Kᵀ δc` on the free set (`H = KᵀK + α DᵀD`, `P` the projection onto
//! zero-sum changes of the free points), so `g = K (P H P)⁺ P x`. For the one-point model
//! (Gauss–Newton) `g = J (JᵀJ)⁻¹ e_k`, `J = ∂(A * δ(d))/∂d`. A change of A enters as
//! `δc − δA * f`. The full PDF's width `σ` alike, with `(x − m)²/(2σ)` for `x`
//! ([`MeanError::width`]).
//!
//! Two estimates, each blind where the other sees ([`MeanError`]):
//!
//! - **the residual**: the part of C the model does not explain, `r = K f − c`, holds the
//!   cross terms between grains that the pairs did not average out, and pixel noise —
//!   whether or not the pairs share them. Taken as stationary over the shifts with the
//!   autocovariance `R̂(τ) = (1/N) Σ_u r(u) r(u+τ)` (the biased, positive-definite
//!   estimate), `var(δm) = Σ_{u,v} g(u) g(v) R̂(v − u)`, computed on a zero-padded grid as
//!   `Σ_k |ĝ(k)|² |r̂(k)|² / (N N_p)`. The fit takes up part of the noise; probes with the
//!   residual's spectrum and random phases, fitted by the same linearised model, measure
//!   how much, and their ratio `‖z‖² / ‖z − fit(z)‖²` scales the variance back up. Blind
//!   to noise the model can fit: cross terms shaped like a grain's own term at a
//!   displacement inside the support.
//! - **the blocks**: each block of consecutive pairs moves the mean by `gᵀ` of its excess
//!   over the whole; the batch-means error of those moves, at the blocks' length and with
//!   neighbouring blocks merged. Blind to what all blocks share.
//!
//! Why both, and not the PDFs of two halves of the pairs: pairs of one stack share their
//! grain configuration for as long as the grains take to rearrange, and two halves of a
//! short stack carry the same cross terms (a streamed layered shear, 44 frames: the
//! split-half estimate read half the error it was meant to bound); a half's PDF also
//! costs a second solve. Measured on streamed scenes (44 frames, 20 pairs, five seeds
//! each; `tests/velocimetry.rs`): the residual alone read 0.46–0.95 of the RMS error, the
//! larger of the two (with the blocks' growth) 1.05–1.28 of it, 90–93 % of the errors
//! within twice it; with each window's blocks' error moderated by the view's
//! ([`super::Prior`]), 93.1 % and 94.7 % over twenty seeds (fixed ±12 px support; on the
//! default support, with each axis' own blocks' growth, 94.4 % and 93.3 %). Cost: a few
//! conjugate-gradient solves and FFTs per window.

use super::fista::face_cg;
use super::operator::Conv;
use super::problem::{Problem, problem_on};
use super::{Deconvolution, DeconvolveSettings, Model, gaussian, rigid};
use crate::dft::Fft2;
use crate::error::Result;
use ndarray::{Array2, ArrayView2};
use rustfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Points below this share of the PDF's highest count as held at zero (the active set):
/// the fast solver's projection gives exact zeros, an interior point tiny positive values.
const ACTIVE: f64 = 1e-6;

/// Step in pixels of the central differences of the one-point model's Jacobian (the model
/// is bilinear in `d` within a pixel, so any step inside one is exact there).
const STEP: f64 = 1e-3;

/// The standard errors of one window's PDF mean, pixels per lag along (rows, columns);
/// 0 on an axis of one support point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanError {
    /// From the noise the residual `C − A*f` shows, propagated to first order (see the
    /// module's text). Blind to noise the model can fit: cross terms shaped like a grain's
    /// own term at a displacement inside the support.
    pub residual: [f64; 2],
    /// From the blocks of the pairs: the batch-means error of the mean with the blocks as
    /// given (first), then with neighbouring blocks merged in pairs, and so on while two
    /// or more remain. Each block's mean is the whole's moved to first order by the
    /// block's correlations, `δm_b = gᵀ((C_b − C) − (A_b − A) * f)`; with weights `w_b`
    /// (their pairs' share) `var = B/(B−1) Σ w_b² (δm_b − Σ w δm)²` over B blocks. Blind to
    /// what all blocks share (a configuration the grains keep for longer than a block);
    /// where the errors grow from one entry to the next, blocks that long still share it.
    /// Empty without blocks.
    pub blocks: Vec<[f64; 2]>,
    /// The same two estimates of the PDF's standard deviation per axis (its width), `None`
    /// for the one-point model (whose width is not fitted). To first order
    /// `δσ² = Σ (x − m)² δf` (the mean's own change drops out, `Σ (x − m) f = 0`), so the
    /// width takes the gains of `(x − m)²/(2σ)` in place of `x`. Why: a width the pairs
    /// leave uncertain must say so as the mean does (a streamed shear's full PDF spread
    /// over 1 px across a motion that has none).
    #[serde(default)]
    pub width: Option<MomentError>,
    /// How far the full PDF's mean lies from the Gaussian model's fitted to the same C, per
    /// axis ([`super::disagreement`]); `None` for the other models and where not measured.
    /// Why: the two estimates above linearise the full PDF about its free points, and the
    /// constraint `f ≥ 0` that holds the rest at zero turns noise into one-signed spread
    /// (0.43 px across streamed motions that have none), which moves the mean where
    /// neither estimate looks; the Gaussian's parameters have no such bound. The reported
    /// error is at least it ([`crate::pipeline::errors::sampling_errors`]).
    #[serde(default)]
    pub model: Option<[f64; 2]>,
}

/// The two standard errors of one moment of a PDF per axis, as in [`MeanError`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MomentError {
    /// From the residual's noise ([`MeanError::residual`]).
    pub residual: [f64; 2],
    /// From the blocks, shortest first ([`MeanError::blocks`]).
    pub blocks: Vec<[f64; 2]>,
    /// The full PDF's distance to the Gaussian model ([`MeanError::model`]).
    #[serde(default)]
    pub model: Option<[f64; 2]>,
}

impl MomentError {
    /// The shortest blocks' error per axis, 0 without blocks.
    pub fn shortest(&self) -> [f64; 2] {
        self.blocks.first().copied().unwrap_or([0.0; 2])
    }
    /// Degrees of freedom of the shortest blocks' error, `B − 1` for `B` blocks, taken as
    /// `2^L − 1` from its `L` levels (exact where the blocks halve evenly, as the
    /// [`crate::correlate::BLOCKS`] blocks of any stack of that many pairs do).
    pub fn dof(&self) -> f64 {
        (1u64 << self.blocks.len().min(62)) as f64 - 1.0
    }
    fn widen(&mut self, other: &MomentError) {
        for k in 0..2 {
            self.residual[k] = self.residual[k].max(other.residual[k]);
            for (b, o) in self.blocks.iter_mut().zip(&other.blocks) {
                b[k] = b[k].max(o[k]);
            }
        }
    }
}

impl MeanError {
    /// Each estimate at least `other`'s, axis by axis (block levels that `other` lacks are
    /// kept as they are).
    /// The width's estimates are widened alike where both have them.
    pub fn widen(&mut self, other: &MeanError) {
        let mut mean = self.moment();
        mean.widen(&other.moment());
        (self.residual, self.blocks) = (mean.residual, mean.blocks);
        if let (Some(w), Some(o)) = (self.width.as_mut(), other.width.as_ref()) {
            w.widen(o);
        }
    }
    /// The width's estimates across `axis` raised, estimate by estimate, to
    /// `√(e(1 − e))` of the mean's `e` there (e at most ½): for a PDF on two lines across
    /// that axis (the band model, [`super::Model::Band`]; a Gaussian narrower than a tenth
    /// of a pixel, [`super::Model::Gaussian`]).
    ///
    /// Why: the two lines' width is not a spread but the sub-pixel offset `t` of the mean
    /// between them, `√(t(1 − t))`, which changes by up to `√(e(1 − e))` when the mean
    /// moves by `e` (its largest change over an interval of length e, next to a line);
    /// the linearised width error, taken at t, cannot see it. Without this bound the
    /// band's width across the 44-frame streamed shear's motion (no spread, 0.20 px read)
    /// lay within twice its error in 82 % of the windows on the default support.
    pub fn bound_two_line_width(&mut self, axis: usize) {
        let bound = |e: f64| {
            let e = e.min(0.5);
            (e * (1.0 - e)).sqrt()
        };
        let Some(w) = self.width.as_mut() else { return };
        w.residual[axis] = w.residual[axis].max(bound(self.residual[axis]));
        for (wb, mb) in w.blocks.iter_mut().zip(&self.blocks) {
            wb[axis] = wb[axis].max(bound(mb[axis]));
        }
    }
    /// The mean's two estimates as a [`MomentError`].
    pub fn moment(&self) -> MomentError {
        MomentError { residual: self.residual, blocks: self.blocks.clone(), model: self.model }
    }
}

/// The correlations of one block of a window's pairs: A, C (normalised as the whole's)
/// and its pairs.
pub type Block<'a> = (ArrayView2<'a, f64>, ArrayView2<'a, f64>, usize);

/// The standard errors of the mean of the deconvolution `d` of `a`, `c` (as
/// [`super::deconvolve`] gave it with `set`), from its residual and from `blocks` of the
/// pairs ([`MeanError`]). `None` where `d` is not usable or the propagation is singular.
///
/// # Errors
/// As [`super::deconvolve`]; [`crate::Error::Invalid`] for a block whose shape differs
/// from `a`'s.
pub fn mean_error(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    blocks: &[Block],
    d: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<Option<MeanError>> {
    if let Some((ab, cb, _)) = blocks.iter().find(|(ab, cb, _)| ab.dim() != a.dim() || cb.dim() != a.dim()) {
        return Err(crate::Error::invalid(
            "blocks",
            format!("a block's A {:?} and C {:?} must have the whole's shape {:?}", ab.dim(), cb.dim(), a.dim()),
        ));
    }
    if !d.status.usable() {
        return Ok(None);
    }
    let p = problem_on(a, c, set, Some(d.support))?;
    let mut op = Conv::new(&p);
    let rigid = (d.model == Model::Rigid).then(|| d.rigid.map(|r| r.displacement)).flatten();
    let gaussian = (d.model == Model::Gaussian).then_some(d.gaussian).flatten();
    let free = match d.band {
        Some(band) => band_free(&d.f, band),
        None => free_set(&d.f),
    };
    let (gains, widths, jac) = match (rigid, gaussian) {
        (Some(d), _) => {
            let Some((g, j)) = rigid_gains(&p, &mut op, d) else { return Ok(None) };
            (g, None, Some(j))
        }
        (None, Some(fit)) => {
            let Some((g, w, j)) = gaussian::gains(&p, &mut op, fit) else { return Ok(None) };
            (g, Some(w), Some(j))
        }
        _ => (
            full_gains(&p, &mut op, &d.f, &free, Moment::Mean),
            Some(full_gains(&p, &mut op, &d.f, &free, Moment::Width)),
            None,
        ),
    };
    let noise = ResidualNoise::new(&p, &mut op, &d.f, &free, jac.as_deref());
    let residual = noise.error(&gains);
    if !residual.iter().all(|v| v.is_finite()) {
        return Ok(None);
    }
    let parts = block_residuals(a, c, blocks, &d.f, set, d.support)?;
    let width =
        widths.map(|g| MomentError { residual: noise.error(&g), blocks: block_levels(&parts, &g), model: None });
    let width = width.filter(|w| w.residual.iter().all(|v| v.is_finite()));
    let mut e = MeanError { residual, blocks: block_levels(&parts, &gains), width, model: None };
    for axis in d.two_line_axes() {
        e.bound_two_line_width(axis);
    }
    Ok(Some(e))
}

/// The batch-means errors of the moment with the gains `gains` over the blocks' residuals
/// `parts` ([`block_residuals`]), with the blocks as given, then merged in pairs while two
/// or more remain ([`MeanError::blocks`]). Each block moves the moment by −gᵀ r_b.
fn block_levels(parts: &[(f64, Array2<f64>)], gains: &Gains) -> Vec<[f64; 2]> {
    let mut shifts: Vec<(f64, [f64; 2])> = parts
        .iter()
        .map(|(w, r)| (*w, std::array::from_fn(|k| gains[k].as_ref().map_or(0.0, |g| -(g * r).sum()))))
        .collect();
    let mut levels = Vec::new();
    while shifts.len() >= 2 {
        levels.push(batch_error(&shifts));
        shifts = shifts
            .chunks(2)
            .map(|ch| {
                let w: f64 = ch.iter().map(|x| x.0).sum();
                (w, std::array::from_fn(|k| ch.iter().map(|x| x.0 * x.1[k]).sum::<f64>() / w.max(1e-300)))
            })
            .collect();
    }
    levels
}

/// Per block, its share of the pairs and the residual of `f` on its excess over the whole,
/// `(A_b − A) * f − (C_b − C)` over the fitted shifts of the support `support`.
pub(super) fn block_residuals(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    blocks: &[Block],
    f: &Array2<f64>,
    set: &DeconvolveSettings,
    support: [usize; 2],
) -> Result<Vec<(f64, Array2<f64>)>> {
    let total = blocks.iter().map(|b| b.2).sum::<usize>().max(1) as f64;
    blocks
        .iter()
        .map(|(ab, cb, pairs)| {
            let pb = problem_on((ab - &a).view(), (cb - &c).view(), set, Some(support))?;
            let mut r = Array2::zeros(pb.c.dim());
            Conv::new(&pb).apply(f, &mut r);
            r -= &pb.c;
            Ok((*pairs as f64 / total, r))
        })
        .collect()
}

/// The batch-means standard error of weighted block shifts `(w_b, δm_b)`.
fn batch_error(shifts: &[(f64, [f64; 2])]) -> [f64; 2] {
    let b = shifts.len() as f64;
    let wsum: f64 = shifts.iter().map(|x| x.0).sum();
    std::array::from_fn(|k| {
        let mean = shifts.iter().map(|x| x.0 * x.1[k]).sum::<f64>() / wsum;
        let ss = shifts.iter().map(|x| (x.0 / wsum).powi(2) * (x.1[k] - mean).powi(2)).sum::<f64>();
        (ss * b / (b - 1.0)).sqrt()
    })
}

/// The noise the residual of `f` on `p` shows ([`MeanError::residual`]): its power
/// spectrum and how much of noise like it the fit takes up (`jac`, the columns of a
/// parametric model's Jacobian, for the one-point and Gaussian models; else the full PDF's
/// linearised fit on the free set `free`).
struct ResidualNoise {
    spectrum: Spectrum,
    power: Vec<f64>,
    kappa: f64,
    n: f64,
}

impl ResidualNoise {
    fn new(p: &Problem, op: &mut Conv, f: &Array2<f64>, free: &Array2<bool>, jac: Option<&[Array2<f64>]>) -> Self {
        let mut kf = Array2::zeros(p.c.dim());
        op.apply(f, &mut kf);
        let r = &kf - &p.c;
        let spectrum = Spectrum::new(r.dim());
        let power = spectrum.power(&r);
        // How much of noise like r's the fit takes up: probes with r's spectrum and random
        // phases, fitted by the same linearised model.
        let (mut total, mut left) = (0.0, 0.0);
        for k in 0..PROBES {
            let z = spectrum.surrogate(&power, 0x5DEE_CE66_D1CE_u64.wrapping_add(k as u64));
            let fit = match jac {
                Some(j) => project_onto(j, &z),
                None => {
                    let mut b = Array2::zeros(f.dim());
                    op.adjoint(&z, &mut b);
                    let w = face_cg(p, op, free, &b.mapv(|v| -v));
                    let mut out = Array2::zeros(p.c.dim());
                    op.apply(&w, &mut out);
                    out
                }
            };
            total += z.iter().map(|v| v * v).sum::<f64>();
            left += (&z - &fit).iter().map(|v| v * v).sum::<f64>();
        }
        let kappa = if left > 0.0 { (total / left).min(MAX_KAPPA) } else { MAX_KAPPA };
        ResidualNoise { spectrum, power, kappa, n: r.len() as f64 }
    }

    /// The standard error per axis of the moment whose gains are `gains` (0 on an axis
    /// without).
    fn error(&self, gains: &Gains) -> [f64; 2] {
        std::array::from_fn(|k| {
            gains[k].as_ref().map_or(0.0, |g| {
                let var = self.spectrum.power(g).iter().zip(&self.power).map(|(a, b)| a * b).sum::<f64>()
                    / (self.n * self.spectrum.len());
                (var * self.kappa).sqrt()
            })
        })
    }
}

/// Probes of the share of the noise the fit takes up.
const PROBES: usize = 4;

/// The largest factor the taken-up share may raise the residual's variance by (a fit that
/// takes up nearly all of it leaves no residual to measure the noise from).
const MAX_KAPPA: f64 = 100.0;

/// The free points of `f`: above [`ACTIVE`] of its highest.
fn free_set(f: &Array2<f64>) -> Array2<bool> {
    let top = f.iter().cloned().fold(0.0, f64::max);
    f.mapv(|v| v > ACTIVE * top)
}

/// The free points of a band PDF ([`Deconvolution::band`]): both of its lines wherever
/// either holds mass. Why not [`free_set`]: where the band's mass sits on one line, the
/// other's points are at zero and the linearisation would hold the band's offset across
/// its lines fixed, which the fit is free to move (a streamed rotation: an error of 0.20 px
/// across the rows reported as 0.000).
fn band_free(f: &Array2<f64>, [axis, first]: [usize; 2]) -> Array2<bool> {
    let held = free_set(f);
    let mut free = Array2::from_elem(f.dim(), false);
    for ((i, j), &h) in held.indexed_iter() {
        if h {
            for line in [first, first + 1] {
                let at = if axis == 0 { (line, j) } else { (i, line) };
                if at.0 < f.nrows() && at.1 < f.ncols() {
                    free[at] = true;
                }
            }
        }
    }
    free
}

/// The part of `z` in the span of the columns `jac` (least squares); zero where `JᵀJ` is
/// singular.
fn project_onto(jac: &[Array2<f64>], z: &Array2<f64>) -> Array2<f64> {
    let along: Vec<f64> = jac.iter().map(|j| (j * z).sum()).collect();
    normal_solution(jac, &along).unwrap_or_else(|| Array2::zeros(z.dim()))
}

/// The Gauss–Newton gains of the combination `target` of a parametric model's parameters:
/// `g = J (JᵀJ)⁻¹ t`, `J`'s columns `jac` (∂ of the model's `A * f` over the fitted
/// shifts, per parameter); `None` where `JᵀJ` is singular.
pub(super) fn gauss_newton(jac: &[Array2<f64>], target: &[f64]) -> Option<Array2<f64>> {
    normal_solution(jac, target).filter(|g| g.iter().all(|v| v.is_finite()))
}

/// `J (JᵀJ)⁻¹ b` for the columns `jac` of `J`; `None` where `JᵀJ` is singular or there
/// are no columns.
fn normal_solution(jac: &[Array2<f64>], b: &[f64]) -> Option<Array2<f64>> {
    let n = jac.len();
    let gram = nalgebra::DMatrix::from_fn(n, n, |i, j| (&jac[i] * &jac[j]).sum());
    let x = gram.cholesky()?.solve(&nalgebra::DVector::from_column_slice(b));
    let mut g = Array2::zeros(jac.first()?.dim());
    for (j, &xj) in jac.iter().zip(x.iter()) {
        g.scaled_add(xj, j);
    }
    Some(g)
}

/// Which moment of the PDF the gains are of.
#[derive(Clone, Copy)]
enum Moment {
    /// The mean, `Σ x f`.
    Mean,
    /// The standard deviation, to first order `Σ (x − m)² δf / (2σ)`.
    Width,
}

/// Widths below this (pixels) are taken at it in the width's gains, `1/(2σ)`: a PDF on a
/// single line has no first-order width change to speak of.
const MIN_WIDTH: f64 = 0.1;

/// `g` per axis for the moment `moment` of the full PDF on the free set `free` (`None` on
/// an axis of radius 0).
fn full_gains(p: &Problem, op: &mut Conv, f: &Array2<f64>, free: &Array2<bool>, moment: Moment) -> Gains {
    let params = free.iter().filter(|&&x| x).count().saturating_sub(1);
    let mass = f.sum().max(1e-300);
    std::array::from_fn(|axis| {
        (p.m[axis] > 0 && params > 0).then(|| {
            let at = |i: usize, j: usize| [i, j][axis] as f64;
            // `face_cg` solves P H P w = −P v: with v = −x, w = (P H P)⁺ P x (the sign
            // does not matter to a variance).
            let x = match moment {
                Moment::Mean => Array2::from_shape_fn(f.dim(), |(i, j)| p.m[axis] as f64 - at(i, j)),
                Moment::Width => {
                    let m = f.indexed_iter().map(|((i, j), v)| at(i, j) * v).sum::<f64>() / mass;
                    let var = f.indexed_iter().map(|((i, j), v)| (at(i, j) - m).powi(2) * v).sum::<f64>() / mass;
                    let half = 0.5 / var.sqrt().max(MIN_WIDTH);
                    Array2::from_shape_fn(f.dim(), |(i, j)| -(at(i, j) - m).powi(2) * half)
                }
            };
            let w = face_cg(p, op, free, &x);
            let mut g = Array2::zeros(p.c.dim());
            op.apply(&w, &mut g);
            g
        })
    })
}

/// One array per image axis (`None` on an axis of radius 0).
pub(super) type Gains = [Option<Array2<f64>>; 2];

/// `g` per axis for the one-point model at `d`: the Gauss–Newton `J (JᵀJ)⁻¹ e_k` with `J`
/// held to the fit's peak region ([`rigid::peak_region`]); and `J`.
fn rigid_gains(p: &Problem, op: &mut Conv, d: [f64; 2]) -> Option<(Gains, Vec<Array2<f64>>)> {
    let mut model = |d: [f64; 2]| {
        let mut out = Array2::zeros(p.c.dim());
        op.apply(&rigid::point_pdf(p.m, d), &mut out);
        out
    };
    // The fit weighs the shifts of its peak region only, and so do its gains.
    let [rows, cols] = rigid::peak_region(p, rigid::start(p));
    let jac: [Option<Array2<f64>>; 2] = std::array::from_fn(|k| {
        (p.m[k] > 0).then(|| {
            let (mut lo, mut hi) = (d, d);
            // A one-sided difference on the support's edge, where the point is clamped.
            lo[k] = (d[k] - STEP).max(-(p.m[k] as f64));
            hi[k] = (d[k] + STEP).min(p.m[k] as f64);
            let mut j = (model(hi) - model(lo)) / (hi[k] - lo[k]);
            j.indexed_iter_mut()
                .filter(|((u, v), _)| !rows.contains(u) || !cols.contains(v))
                .for_each(|(_, x)| *x = 0.0);
            j
        })
    });
    let cols: Vec<Array2<f64>> = jac.into_iter().flatten().collect();
    let mut at = 0;
    let mut g: Gains = [None, None];
    for (k, gk) in g.iter_mut().enumerate() {
        if p.m[k] > 0 {
            let mut t = vec![0.0; cols.len()];
            t[at] = 1.0;
            at += 1;
            *gk = Some(gauss_newton(&cols, &t)?);
        }
    }
    Some((g, cols))
}

/// Power spectra `|x̂(k)|²` of arrays of one shape on a grid padded to twice it (so the
/// correlations they give do not wrap).
struct Spectrum {
    shape: (usize, usize),
    padded: (usize, usize),
    fft: Fft2,
    inverse: Fft2,
}

impl Spectrum {
    fn new(shape: (usize, usize)) -> Self {
        let padded = (2 * shape.0, 2 * shape.1);
        Spectrum { shape, padded, fft: Fft2::forward(padded), inverse: Fft2::inverse(padded) }
    }
    /// Number of frequencies `N_p`.
    fn len(&self) -> f64 {
        (self.padded.0 * self.padded.1) as f64
    }
    /// A stationary field on the unpadded shape whose power spectrum is `power` (of
    /// [`Spectrum::power`]) times that of white noise: Gaussian noise from `seed`,
    /// filtered by `√power`, back-transformed and cropped.
    fn surrogate(&self, power: &[f64], seed: u64) -> Array2<f64> {
        let (h, w) = self.padded;
        let mut state = seed | 1;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let noise = Array2::from_shape_fn((h, w), |_| {
            (-2.0 * uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * uniform()).cos()
        });
        let mut z = self.transform(&noise, true);
        z.iter_mut().zip(power).for_each(|(c, p)| *c *= p.sqrt());
        self.inverse.process(&mut z, h);
        Array2::from_shape_fn(self.shape, |(i, j)| z[i * w + j].re)
    }
    /// The 2-D transform of `x` placed at the origin of the padded grid (all rows when
    /// `full`, else only `x`'s: the others are zero).
    fn transform(&self, x: &Array2<f64>, full: bool) -> Vec<Complex64> {
        let (h, w) = self.padded;
        let mut z = vec![Complex64::default(); h * w];
        for ((i, j), &v) in x.indexed_iter() {
            z[i * w + j] = Complex64::new(v, 0.0);
        }
        self.fft.process(&mut z, if full { h } else { x.nrows() });
        z
    }
    fn power(&self, x: &Array2<f64>) -> Vec<f64> {
        self.transform(x, false).iter().map(|c| c.norm_sqr()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The padded power spectra give the lagged sums: `Σ_k |ĝ|²|r̂|² / N_p = Σ_τ G(τ) ρ(τ)`
    /// with `G, ρ` the linear autocorrelations, checked against the direct sums.
    #[test]
    fn the_spectral_form_is_the_sum_over_lags_of_the_two_autocorrelations() {
        let (h, w) = (5usize, 7usize);
        let g = Array2::from_shape_fn((h, w), |(i, j)| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let r = Array2::from_shape_fn((h, w), |(i, j)| ((i * 2 + j * 5) % 7) as f64 * 0.3 - 1.0);
        let auto = |x: &Array2<f64>, di: isize, dj: isize| {
            let mut s = 0.0;
            for ((i, j), &v) in x.indexed_iter() {
                let (a, b) = (i as isize + di, j as isize + dj);
                if a >= 0 && b >= 0 && (a as usize) < h && (b as usize) < w {
                    s += v * x[[a as usize, b as usize]];
                }
            }
            s
        };
        let mut direct = 0.0;
        for di in -(h as isize - 1)..h as isize {
            for dj in -(w as isize - 1)..w as isize {
                direct += auto(&g, di, dj) * auto(&r, di, dj);
            }
        }
        let sp = Spectrum::new((h, w));
        let spectral = sp.power(&g).iter().zip(&sp.power(&r)).map(|(a, b)| a * b).sum::<f64>() / sp.len();
        assert!((spectral - direct).abs() < 1e-9 * direct.abs().max(1.0), "{spectral} against {direct}");
    }

    /// Two lines' width `√(t(1 − t))` moves by `√(e(1 − e))` from t = 0 to t = e: the bound
    /// each of the width's estimates across the lines is raised to, the other axis and a
    /// larger own estimate left alone, a mean error above ½ held at ½.
    #[test]
    fn two_lines_width_error_is_at_least_what_the_mean_error_moves_it_by() {
        let width = MomentError { residual: [0.01, 0.02], blocks: vec![[0.01, 0.02], [0.9, 0.02]], model: None };
        let mut e =
            MeanError { residual: [0.04, 0.1], blocks: vec![[0.09, 0.1], [0.7, 0.1]], width: Some(width), model: None };
        e.bound_two_line_width(0);
        let w = e.width.unwrap();
        let two_lines = |t: f64| (t * (1.0 - t)).sqrt();
        assert!((w.residual[0] - (two_lines(0.04) - two_lines(0.0))).abs() < 1e-12, "{w:?}");
        assert!((w.blocks[0][0] - two_lines(0.09)).abs() < 1e-12 && w.blocks[1][0] == 0.9, "{w:?}");
        assert_eq!((w.residual[1], w.blocks[0][1], w.blocks[1][1]), (0.02, 0.02, 0.02));
        let mut far = MeanError { residual: [0.8, 0.0], blocks: vec![], width: Some(w), model: None };
        far.bound_two_line_width(0);
        assert_eq!(far.width.unwrap().residual[0], 0.5);
    }
}
