//! The FFT plan of a window size and shift range, and the per-thread scratch it runs in.

use ndarray::{Array2, ArrayView2};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// The next size ≥ n whose prime factors are all ≤ 7 (fast FFT lengths).
pub(crate) fn fast_len(n: usize) -> usize {
    (n..)
        .find(|&m| {
            let mut k = m;
            for p in [2, 3, 5, 7] {
                while k % p == 0 {
                    k /= p;
                }
            }
            k == 1
        })
        .unwrap_or(n)
}

/// FFT plans for windows up to `h × w` pixels and shifts up to `S`, built once and shared
/// by every window, pair and worker.
///
/// The window W of frame 1 is correlated against the *search region* W grown by S on every
/// side (clipped to the image) of frame 1 (for A) and of frame 2 (for C), both
/// mean-subtracted with the window's own means. For a rigid translation by d this makes
/// `C(m) = A(m − d)` exact for every |m| ≤ S: no overlap bias, unlike correlating two
/// equal windows. The padded transform is `(h + 2S) × (w + 2S)` (next 7-smooth sizes), so
/// the circular correlation equals the linear one on the shifts kept.
#[derive(Clone)]
pub(super) struct CorrelationPlan {
    pub(super) ph: usize,
    pub(super) pw: usize,
    pub(super) s: usize,
    pub(super) r2c: Arc<dyn RealToComplex<f32>>,
    pub(super) c2r: Arc<dyn ComplexToReal<f32>>,
    pub(super) col_fwd: Arc<dyn Fft<f32>>,
    pub(super) col_inv: Arc<dyn Fft<f32>>,
}

/// Per-worker buffers of a [`CorrelationPlan`].
pub(super) struct Scratch {
    pub(super) row: Vec<f32>,
    pub(super) row_out: Vec<Complex32>,
    pub(super) fft: Vec<Complex32>,
    pub(super) out_row: Vec<f32>,
    pub(super) tmp: Vec<Complex32>,
    pub(super) spec: [Vec<Complex32>; 4],
}

impl CorrelationPlan {
    /// Plans for windows of at most `h × w` pixels and shifts `|m| ≤ s`.
    pub fn new(h: usize, w: usize, s: usize) -> Self {
        let (ph, pw) = (fast_len(h + 2 * s), fast_len(w + 2 * s));
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
        CorrelationPlan {
            ph,
            pw,
            s,
            r2c: rp.plan_fft_forward(pw),
            c2r: rp.plan_fft_inverse(pw),
            col_fwd: cp.plan_fft_forward(ph),
            col_inv: cp.plan_fft_inverse(ph),
        }
    }
    /// Length of a spectrum buffer.
    pub(crate) fn spectrum_len(&self) -> usize {
        (self.pw / 2 + 1) * self.ph
    }
    /// Fresh per-worker buffers.
    pub(crate) fn scratch(&self) -> Scratch {
        let n = self
            .r2c
            .get_scratch_len()
            .max(self.c2r.get_scratch_len())
            .max(self.col_fwd.get_inplace_scratch_len())
            .max(self.col_inv.get_inplace_scratch_len());
        let z = || vec![Complex32::default(); self.spectrum_len()];
        Scratch {
            row: vec![0.0; self.pw],
            row_out: vec![Complex32::default(); self.pw / 2 + 1],
            fft: vec![Complex32::default(); n],
            out_row: vec![0.0; self.pw],
            tmp: vec![Complex32::default(); self.ph],
            spec: [z(), z(), z(), z()],
        }
    }

    /// Spectrum of `x − mean` placed with its top-left pixel at `at` of the zero-padded
    /// array, stored column-major (`[column frequency][row frequency]`) in `out`.
    pub(crate) fn spectrum_with_scratch(
        &self,
        x: ArrayView2<f32>,
        mean: f32,
        at: (usize, usize),
        out: &mut [Complex32],
        sc: &mut Scratch,
    ) {
        let nf = self.pw / 2 + 1;
        let (nr, nc) = x.dim();
        for (r, row) in x.outer_iter().enumerate() {
            // The transform uses its input as scratch, so the padding is cleared each row.
            sc.row.fill(0.0);
            let dst = &mut sc.row[at.1..at.1 + nc];
            // A contiguous row is copied as a slice, which vectorises.
            match row.as_slice() {
                Some(src) => dst.iter_mut().zip(src).for_each(|(d, &v)| *d = v - mean),
                None => dst.iter_mut().zip(row.iter()).for_each(|(d, &v)| *d = v - mean),
            }
            let _ = self.r2c.process_with_scratch(&mut sc.row, &mut sc.row_out, &mut sc.fft);
            for (f, v) in sc.row_out.iter().enumerate() {
                out[f * self.ph + at.0 + r] = *v;
            }
        }
        for col in out.chunks_exact_mut(self.ph).take(nf) {
            // Only the rows outside the image's rows are left to clear.
            col[..at.0].fill(Complex32::default());
            col[at.0 + nr..].fill(Complex32::default());
        }
        // One call transforms every column (the buffer holds them back to back).
        self.col_fwd.process_with_scratch(&mut out[..nf * self.ph], &mut sc.fft);
    }

    /// The correlation for shifts `|m| ≤ S` from a (cross-)power spectrum
    /// `conj(F_window)·F_region`: inverse transforms of the columns, then only the 2S+1
    /// rows needed. Index `[S + m_row, S + m_col]`.
    pub(crate) fn shifts_with_scratch(&self, spec: &[Complex32], sc: &mut Scratch) -> Array2<f64> {
        let s = self.s;
        let nf = self.pw / 2 + 1;
        let n = 2 * s + 1;
        let scale = 1.0 / (self.ph * self.pw) as f64;
        let mut cols = vec![Complex32::default(); nf * n];
        for f in 0..nf {
            sc.tmp.copy_from_slice(&spec[f * self.ph..(f + 1) * self.ph]);
            self.col_inv.process_with_scratch(&mut sc.tmp, &mut sc.fft);
            for (i, m) in (-(s as isize)..=s as isize).enumerate() {
                cols[f * n + i] = sc.tmp[m.rem_euclid(self.ph as isize) as usize];
            }
        }
        let mut out = Array2::<f64>::zeros((n, n));
        for i in 0..n {
            for f in 0..nf {
                sc.row_out[f] = cols[f * n + i];
            }
            sc.row_out[0].im = 0.0;
            if self.pw.is_multiple_of(2) {
                sc.row_out[nf - 1].im = 0.0;
            }
            let _ = self.c2r.process_with_scratch(&mut sc.row_out, &mut sc.out_row, &mut sc.fft);
            for (j, m) in (-(s as isize)..=s as isize).enumerate() {
                out[[i, j]] = sc.out_row[m.rem_euclid(self.pw as isize) as usize] as f64 * scale;
            }
        }
        out
    }
}
