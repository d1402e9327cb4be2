//! The problem both solvers take (eq. 3.12 in residual form) and the automatic support.

use super::operator::Conv;
use super::{DeconvolveSettings, Support};
use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2, s};

/// The problem in the form both solvers take: `r = K f − c` with
/// `(K f)[u] = Σ_i f[i] · a[u + off − i]` (indices per axis; terms outside `a` are zero).
pub(super) struct Problem {
    /// Support radii (rows, columns).
    pub(super) m: [usize; 2],
    /// Kernel radii of `a`.
    pub(super) k: [usize; 2],
    /// Kernel A on `(2k+1)` per axis.
    pub(super) a: Array2<f64>,
    /// C on the fitted shifts.
    pub(super) c: Array2<f64>,
    /// Offset of the fitted region in the full convolution.
    pub(super) off: [usize; 2],
    pub(super) alpha: f64,
}

/// Pixels [`auto_support`] adds beyond the spread C shows.
///
/// Why 1 and not more: every support point beyond the PDF is room for noise, which the
/// constraint `f ≥ 0` can only turn into spread and, on one side, into a pull of the mean.
/// On the 44-frame streamed layered shear and rotation (20 pairs, 180 px windows, seeds
/// 1–5, 45 windows each) a 3 px margin read the widths along the motion 0.104 / 0.111 px
/// RMS off the grains' (worst 0.214 / 0.387 px) and 1 px 0.082 / 0.093 px (worst 0.162 /
/// 0.277 px), both before supports were grown; none at all began to cut the PDFs' tails (widths 0.015–0.022 px short on
/// average). A PDF that runs beyond the support piles up on its edge and is given more.
pub const AUTO_MARGIN: usize = 1;

/// Radius of a "half-maximum" blob around `at`: the largest offset, per axis, of the
/// points above half of `x[at]`.
pub(super) fn half_width(x: ArrayView2<f64>, at: (usize, usize)) -> [usize; 2] {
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
/// plus [`AUTO_MARGIN`]; at least 2 px, at most S/2 (so the valid model keeps a fitted
/// region at least as wide as the support). Where the PDF piles up on this support's edge,
/// [`super::deconvolve`] grows it.
pub fn auto_support(a: ArrayView2<f64>, c: ArrayView2<f64>) -> [usize; 2] {
    let (h, w) = c.dim();
    let (sr, sc) = (h / 2, w / 2);
    let peak = c
        .indexed_iter()
        .fold(((sr, sc), f64::NEG_INFINITY), |best, (ij, &v)| if v > best.1 { (ij, v) } else { best })
        .0;
    let (hc, ha) = (half_width(c, peak), half_width(a, (sr, sc)));
    let pick = |off: usize, wc: usize, wa: usize, s: usize| {
        (off + 2 * wc.saturating_sub(wa) + AUTO_MARGIN).clamp(2.min(s), (s / 2).max(1))
    };
    [pick(peak.0.abs_diff(sr), hc[0], ha[0], sr), pick(peak.1.abs_diff(sc), hc[1], ha[1], sc)]
}

/// The largest support half-widths the shifts of `a` leave room for under `set`: S/2 per
/// axis for the exact valid model (a fitted region at least as wide as the support), S
/// with a truncated kernel.
pub(super) fn support_cap(a: ArrayView2<f64>, set: &DeconvolveSettings) -> [usize; 2] {
    let s = [a.nrows() / 2, a.ncols() / 2];
    if set.kernel.is_none() { [s[0] / 2, s[1] / 2] } else { s }
}

/// Builds the problem from A and C on a common `(2S+1)` grid per axis (S may differ by axis).
pub(super) fn problem(a: ArrayView2<f64>, c: ArrayView2<f64>, set: &DeconvolveSettings) -> Result<Problem> {
    problem_on(a, c, set, None)
}

/// [`problem`] on the support half-widths `support` when given, else on `set.support`.
pub(super) fn problem_on(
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
    let cap = support_cap(a, set);
    let axis = |mm: usize, ss: usize, cap: usize| if ss == 0 { 0 } else { mm.clamp(1, cap.max(1)) };
    match set.kernel {
        None => {
            let m = [axis(m[0], s[0], cap[0]), axis(m[1], s[1], cap[1])];
            let r = [s[0] - m[0], s[1] - m[1]];
            let cc = c.slice(s![s[0] - r[0]..=s[0] + r[0], s[1] - r[1]..=s[1] + r[1]]).to_owned();
            Ok(Problem { m, k: s, a: a.to_owned(), c: cc, off: [2 * m[0], 2 * m[1]], alpha: set.alpha })
        }
        Some(k) => {
            let m = [axis(m[0], s[0], cap[0]), axis(m[1], s[1], cap[1])];
            let k = [k.min(s[0] - m[0]), k.min(s[1] - m[1])];
            let ak = a.slice(s![s[0] - k[0]..=s[0] + k[0], s[1] - k[1]..=s[1] + k[1]]).to_owned();
            let (er, ec) = (m[0] + k[0], m[1] + k[1]);
            let cc = c.slice(s![s[0] - er..=s[0] + er, s[1] - ec..=s[1] + ec]).to_owned();
            Ok(Problem { m, k, a: ak, c: cc, off: [0, 0], alpha: set.alpha })
        }
    }
}

impl Problem {
    pub(super) fn n(&self) -> [usize; 2] {
        [2 * self.m[0] + 1, 2 * self.m[1] + 1]
    }
    /// The kernel index range `lo..hi` along one axis that output `u` meets from support
    /// index `i`: `a[u + off − i]`.
    #[inline]
    pub(super) fn tap(&self, axis: usize, u: usize, i: usize) -> Option<usize> {
        let t = (u + self.off[axis]) as isize - i as isize;
        (t >= 0 && (t as usize) < 2 * self.k[axis] + 1).then_some(t as usize)
    }
    /// `K f` on the fitted shifts (direct; the reference for the FFT operator).
    pub(super) fn apply(&self, f: &Array2<f64>) -> Array2<f64> {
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
    pub(super) fn smooth(f: &Array2<f64>) -> (f64, Array2<f64>) {
        let mut g = Array2::zeros(f.dim());
        let v = Self::smooth_into(f, &mut g);
        (v, g)
    }
    /// As [`Problem::smooth`], writing `DᵀD f` into `g`: row by row, then pairs of
    /// neighbouring rows (it is in every gradient of the fast solver).
    pub(super) fn smooth_into(f: &Array2<f64>, g: &mut Array2<f64>) -> f64 {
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
    pub(super) fn objective_by(&self, op: &mut Conv, f: &Array2<f64>) -> (f64, f64) {
        let mut r = Array2::zeros(self.c.dim());
        op.apply(f, &mut r);
        r -= &self.c;
        let rr = r.iter().map(|v| v * v).sum::<f64>();
        let (sm, _) = Self::smooth(f);
        (rr + self.alpha * sm, (rr / self.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt())
    }
    /// The objective of eq. 3.12 and the relative residual `‖C − A*f‖/‖C‖`, by the direct
    /// sum (the reference for the FFT operator and for [`evaluate`]).
    pub(super) fn objective(&self, f: &Array2<f64>) -> (f64, f64) {
        let r = &self.apply(f) - &self.c;
        let rr = r.iter().map(|v| v * v).sum::<f64>();
        let (sm, _) = Self::smooth(f);
        (rr + self.alpha * sm, (rr / self.c.iter().map(|v| v * v).sum::<f64>().max(1e-300)).sqrt())
    }
}
