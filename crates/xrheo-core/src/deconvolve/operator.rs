//! The convolution operator `K f` and its adjoint by real FFTs, the Hessian `2(KᵀK + αDᵀD)` applied, and ‖K‖² by power iteration.

use super::problem::Problem;
use ndarray::{Array2, ArrayView2};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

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
pub(super) struct Conv {
    pub(super) p: [usize; 2],
    /// Columns of the half spectrum, `P₁/2 + 1`.
    pub(super) h: usize,
    pub(super) off: [usize; 2],
    /// Â on the half spectrum in column layout (`h` columns of P₀).
    pub(super) ahat: Vec<Complex64>,
    pub(super) r2c: Arc<dyn RealToComplex<f64>>,
    pub(super) c2r: Arc<dyn ComplexToReal<f64>>,
    pub(super) col_fwd: Arc<dyn Fft<f64>>,
    pub(super) col_inv: Arc<dyn Fft<f64>>,
    pub(super) row: Vec<f64>,
    pub(super) row_c: Vec<Complex64>,
    /// The half spectrum transposed: one column after another.
    pub(super) col: Vec<Complex64>,
    pub(super) scratch: Vec<Complex64>,
    /// `max |Â|²` = ‖K‖² bound (the fitted region is a restriction of the full convolution).
    pub(super) lmax: f64,
    /// `|Â|²` on the half spectrum (column layout): `KᵀK` as one convolution when the fit
    /// is the full model.
    pub(super) gram: Vec<f64>,
    /// Whether the fitted region is the whole convolution (then `KᵀK f` = one product).
    pub(super) full: bool,
    /// `1 / (|Â|² + α|D̂|²)`: the preconditioner of [`dual_bound`]'s correction.
    pub(super) pre: Vec<f64>,
}

/// What [`Conv::back`] multiplies the spectrum by.
#[derive(Clone, Copy)]
pub(super) enum Mult {
    A,
    AConj,
    Gram,
    Pre,
}

impl Conv {
    pub(super) fn new(pr: &Problem) -> Self {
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
    pub(super) fn forward(&mut self, x: ArrayView2<f64>, at: [usize; 2]) {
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
    pub(super) fn back(&mut self, mult: Mult, at: [usize; 2], out: &mut Array2<f64>) {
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
    pub(super) fn apply(&mut self, f: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(f.view(), [0, 0]);
        self.back(Mult::A, self.off, out);
    }
    /// `out = Kᵀ r`: the correlation of r (placed at `off`) with A.
    pub(super) fn adjoint(&mut self, r: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(r.view(), self.off);
        self.back(Mult::AConj, [0, 0], out);
    }
    /// `out = KᵀK f`: one product for the full model, `K` then `Kᵀ` otherwise (`res` is
    /// scratch of the fitted region's shape).
    pub(super) fn gram(&mut self, f: &Array2<f64>, res: &mut Array2<f64>, out: &mut Array2<f64>) {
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
    pub(super) fn precondition(&mut self, v: &Array2<f64>, out: &mut Array2<f64>) {
        self.forward(v.view(), [0, 0]);
        self.back(Mult::Pre, [0, 0], out);
    }
}

/// `H v = KᵀK v + α DᵀD v` (half the objective's Hessian); `res` is scratch of the fitted
/// region's shape.
pub(super) fn hess(p: &Problem, op: &mut Conv, v: &Array2<f64>, res: &mut Array2<f64>) -> Array2<f64> {
    let (mut out, mut dtd) = (Array2::zeros(v.dim()), Array2::zeros(v.dim()));
    hess_into(p, op, v, res, &mut dtd, &mut out);
    out
}

/// As [`hess`], into `out` (`dtd` is scratch of the support's shape).
pub(super) fn hess_into(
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

/// Power iterations for the estimate of ‖K‖² in [`solve_fast`].
pub(super) const POWER_ITER: usize = 30;
/// Margin on the power-iteration estimate of ‖K‖².
pub(super) const POWER_MARGIN: f64 = 1.25;

/// Power-iteration estimate of ‖K‖² = λ_max(KᵀK) from a pseudo-random start: a lower bound
/// that converges from below.
///
/// Why: FISTA's step is 1/L, and the bound max|Â|² on ‖K‖² ignores that K only reads the
/// fitted shifts from a support-sized f. For the exact valid model on rendered windows the
/// true ‖K‖² was 0.24–0.34 of the bound, so the bound's step was 3–4× too short. After
/// [`POWER_ITER`] iterations, eigenvalues below 0.8 λ_max keep less than 0.8⁶⁰ ≈ 2e-6 of
/// their weight, so the estimate times [`POWER_MARGIN`] is at least about λ_max; the solver
/// also checks that its objective never rises.
pub(super) fn power_norm(p: &Problem, op: &mut Conv, iterations: usize) -> f64 {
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
