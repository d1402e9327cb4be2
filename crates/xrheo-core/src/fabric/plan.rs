//! One FFT plan per patch size: the windowed power spectrum of a patch (eq. 5.2) and its order tensor T (eq. 5.4).

use super::window::{PatchGrid, hann_window, structure_tensors};
use crate::error::{Error, Result};
use ndarray::{Array2, Array3, ArrayView2};
use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// One patch size's window, structure tensors and FFT plan, reused over patches and frames.
pub(super) struct FabricPlan {
    pub(super) w: usize,
    pub(super) window: Vec<f32>,
    pub(super) window_sum: f64,
    /// `(Q_cc − ½, Q_cr)` in the FFT's layout `kc·w + kr`.
    pub(super) q: Vec<[f32; 2]>,
    pub(super) fft: Arc<dyn Fft<f32>>,
    /// `g(x)`: the circular autocorrelation of W² over `(Σ W²)²`, in the FFT's layout.
    leakage: Vec<f64>,
    /// The plug-in correction `Σ G / (Σ G + Σ G²)` of [`FabricPlan::covariance`].
    kappa: f64,
}

/// One patch's order tensor `(T_cc, T_cr)` and its sampling covariance
/// `(Var T_cc, Var T_cr, Cov)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchTensor {
    /// `(T_cc, T_cr)`.
    pub t: [f64; 2],
    /// `(Var T_cc, Var T_cr, Cov(T_cc, T_cr))`.
    pub cov: [f64; 3],
}

/// Per-thread buffers of a [`FabricPlan`].
pub(super) struct FabricScratch {
    pub(super) buf: Vec<Complex32>,
    pub(super) fft: Vec<Complex32>,
    pub(super) patch: Vec<f32>,
    pub(super) spectra: [Vec<f32>; 2],
}

/// The window's leakage `g(x) = (W² ⋆ W²)(x) / (Σ W²)²` (circular, in the FFT's layout
/// `kc·w + kr`; W is symmetric under transposition, so the layout's transpose does not
/// matter) and `κ = Σ G / (Σ G + Σ G²)` with `G = |DFT W²|² / (Σ W²)²`.
fn leakage(win: &Array2<f64>) -> (Vec<f64>, f64) {
    use rustfft::num_complex::Complex64;
    let w = win.nrows();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(w);
    let fft2 = |buf: &mut Vec<Complex64>| {
        for row in buf.chunks_exact_mut(w) {
            fft.process(row);
        }
        for r in 0..w {
            for c in r + 1..w {
                buf.swap(r * w + c, c * w + r);
            }
        }
        for row in buf.chunks_exact_mut(w) {
            fft.process(row);
        }
    };
    let s2: f64 = win.iter().map(|v| v * v).sum();
    let mut buf: Vec<Complex64> = win.iter().map(|v| Complex64::new(v * v, 0.0)).collect();
    fft2(&mut buf);
    let g: Vec<f64> = buf.iter().map(|z| z.norm_sqr() / (s2 * s2)).collect();
    let (sum, sum2) = (g.iter().sum::<f64>(), g.iter().map(|v| v * v).sum::<f64>());
    let mut buf: Vec<Complex64> = g.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft2(&mut buf);
    let n = (w * w) as f64;
    (buf.iter().map(|z| z.re / n).collect(), sum / (sum + sum2))
}

impl FabricPlan {
    /// Plans for `w × w` patches.
    pub fn new(w: usize) -> Self {
        Self::with_window(hann_window(w))
    }

    /// Plans for the patches of a given square window (tests compare window forms).
    pub(super) fn with_window(win: Array2<f64>) -> Self {
        let w = win.nrows();
        let q = structure_tensors(w);
        let mut planner = FftPlanner::<f32>::new();
        let (leakage, kappa) = leakage(&win);
        FabricPlan {
            w,
            leakage,
            kappa,
            window_sum: win.sum(),
            window: win.iter().map(|&v| v as f32).collect(),
            q: (0..w * w).map(|i| [q[[i / w, i % w, 0]] as f32, q[[i / w, i % w, 1]] as f32]).collect(),
            fft: planner.plan_fft_forward(w),
        }
    }

    /// Buffers for one thread.
    pub fn scratch(&self) -> FabricScratch {
        let n = self.w * self.w;
        FabricScratch {
            buf: vec![Complex32::new(0.0, 0.0); n],
            fft: vec![Complex32::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
            patch: vec![0.0; n],
            spectra: [vec![0.0; n], vec![0.0; n]],
        }
    }

    /// Writes `(I/m − μ_W)·W` of the patch at `(r0, c0)` into `out`; false when the patch is
    /// flat (relative variance below 1e-12) or its mean is not positive and finite.
    /// Two passes: `Σ I` and `Σ I·W` first (so `μ_W = Σ I·W / (m Σ W)`), then the output.
    pub(super) fn prepare(&self, img: &ArrayView2<f32>, r0: usize, c0: usize, out: &mut [f32]) -> bool {
        let w = self.w;
        let block = img.slice(ndarray::s![r0..r0 + w, c0..c0 + w]);
        let (mut sum, mut wsum) = (0.0f64, 0.0f64);
        for (row, win) in block.rows().into_iter().zip(self.window.chunks_exact(w)) {
            let (mut a, mut b) = (0.0f32, 0.0f32);
            for (&v, &x) in row.iter().zip(win) {
                a += v;
                b += v * x;
            }
            sum += a as f64;
            wsum += b as f64;
        }
        let mean = sum / (w * w) as f64;
        if !(mean.is_finite() && mean > 0.0) {
            return false;
        }
        let inv = (1.0 / mean) as f32;
        let mu = (wsum / (mean * self.window_sum)) as f32;
        let mut var = 0.0f64;
        for ((row, win), dst) in block.rows().into_iter().zip(self.window.chunks_exact(w)).zip(out.chunks_exact_mut(w))
        {
            let mut v2 = 0.0f32;
            for ((&v, &x), d) in row.iter().zip(win).zip(dst.iter_mut()) {
                *d = (v * inv - mu) * x;
                v2 += *d * *d;
            }
            var += v2 as f64;
        }
        var / (self.window_sum * self.window_sum / (w * w) as f64) > 1e-12
    }

    /// 2-D FFT in place: rows, transpose, rows again, leaving index `kc·w + kr`.
    pub(super) fn fft2(&self, sc: &mut FabricScratch) {
        let w = self.w;
        self.fft.process_with_scratch(&mut sc.buf, &mut sc.fft);
        for r in 0..w {
            for c in r + 1..w {
                sc.buf.swap(r * w + c, c * w + r);
            }
        }
        self.fft.process_with_scratch(&mut sc.buf, &mut sc.fft);
    }

    /// The order tensors `(T_cc, T_cr)` (eq. 5.4) of up to two patches at once, each with
    /// its sampling covariance ([`FabricPlan::covariance`]): both real patches go into one
    /// complex FFT (`z = a + i·b`) and are separated by the symmetry
    /// `A(k) = (Z(k) + Z*(−k))/2`, `B(k) = (Z(k) − Z*(−k))/2i`. `None` for a flat patch.
    pub fn tensors(
        &self,
        img: &ArrayView2<f32>,
        a: (usize, usize),
        b: Option<(usize, usize)>,
        sc: &mut FabricScratch,
    ) -> [Option<PatchTensor>; 2] {
        let w = self.w;
        let mut ok = [false, false];
        let mut patch = std::mem::take(&mut sc.patch);
        ok[0] = self.prepare(img, a.0, a.1, &mut patch);
        for (z, &p) in sc.buf.iter_mut().zip(&patch) {
            *z = Complex32::new(if ok[0] { p } else { 0.0 }, 0.0);
        }
        if let Some(b) = b {
            ok[1] = self.prepare(img, b.0, b.1, &mut patch);
            if ok[1] {
                for (z, &p) in sc.buf.iter_mut().zip(&patch) {
                    z.im = p;
                }
            }
        }
        sc.patch = patch;
        if !ok[0] && !ok[1] {
            return [None, None];
        }
        self.fft2(sc);
        // S(k) of each patch over the whole plane, the DC bin left out (its energy is zero
        // after the window-weighted mean is removed, and it carries no orientation).
        for kc in 0..w {
            let nc = (w - kc) % w;
            for kr in 0..w {
                let (z, zn) = (sc.buf[kc * w + kr], sc.buf[nc * w + (w - kr) % w].conj());
                sc.spectra[0][kc * w + kr] = (z + zn).norm_sqr();
                sc.spectra[1][kc * w + kr] = (z - zn).norm_sqr();
            }
        }
        sc.spectra[0][0] = 0.0;
        sc.spectra[1][0] = 0.0;
        let mut out = [None, None];
        for (p, slot) in out.iter_mut().enumerate() {
            if !ok[p] || (p == 1 && b.is_none()) {
                continue;
            }
            let (mut s, mut sq) = (0.0f64, [0.0f64; 2]);
            for (&v, q) in sc.spectra[p].iter().zip(&self.q) {
                s += v as f64;
                sq[0] += (v * q[0]) as f64;
                sq[1] += (v * q[1]) as f64;
            }
            if s > 0.0 {
                let t = [sq[0] / s, sq[1] / s];
                let cov = self.covariance(p, t, s, sc);
                let r2 = std::f64::consts::SQRT_2;
                *slot = Some(PatchTensor { t: [r2 * t[0], r2 * t[1]], cov });
            }
        }
        out
    }

    /// The sampling covariance `(Var T_cc, Var T_cr, Cov)` of one patch's eq. 5.4 from its
    /// own spectrum, to first order (the delta method on the ratio `t = Σ S q / Σ S`):
    /// `δt = Σ_k δS_k (q_k − t) / Σ S`. A patch of a random texture has periodogram values
    /// whose covariance is `Cov(S_k, S_k′) = S_k S_k′ [G(k − k′) + G(k + k′)]` with
    /// `G(Δ) = |Ŵ²(Δ)|² / (Σ W²)²`, the window's spectral leakage (Percival & Walden 1993,
    /// §6.6, for a spectrum locally flat over the window's width), so with
    /// `a_k = S_k (q_k − t)` (even in k):
    /// `Var t = 2 Σ_k Σ_k′ a_k a_k′ G(k − k′) / (Σ S)² = 2 Σ_x g(x) â(x)² / (Σ S)²`,
    /// `g = DFT⁻¹ G` the circular autocorrelation of W² over `(Σ W²)²`, `â = DFT a`: one
    /// more FFT per patch. The plug-in `S_k S_k′` over-estimates `P_k P_k′` by
    /// `1 + G(k − k′)`, which the factor `κ = Σ G / (Σ G + Σ G²)` removes. T = √2 t.
    fn covariance(&self, p: usize, t: [f64; 2], s: f64, sc: &mut FabricScratch) -> [f64; 3] {
        for ((z, &v), q) in sc.buf.iter_mut().zip(&sc.spectra[p]).zip(&self.q) {
            *z = Complex32::new(v * (q[0] - t[0] as f32), v * (q[1] - t[1] as f32));
        }
        self.fft2(sc);
        let mut d = [0.0f64; 3];
        for (z, &g) in sc.buf.iter().zip(&self.leakage) {
            let (x, y) = (z.re as f64, z.im as f64);
            d[0] += g * x * x;
            d[1] += g * y * y;
            d[2] += g * x * y;
        }
        // Var T = 2 Var t = 4 D / (Σ S)².
        d.map(|v| 4.0 * self.kappa * v / (s * s))
    }
    /// The order tensors of every patch of `img` and their covariances:
    /// `[rows, columns, 5]` = `(T_cc, T_cr, Var T_cc, Var T_cr, Cov)`, NaN for flat patches.
    /// Patches are shared out over rayon's threads two per FFT.
    ///
    /// # Errors
    /// [`Error::Invalid`] when the grid was made for another patch size or does not fit.
    pub fn frame_tensors(&self, img: &ArrayView2<f32>, grid: &PatchGrid) -> Result<Array3<f64>> {
        let (h, wd) = img.dim();
        let last = |n: usize| (n - 1) * grid.step + grid.patch;
        if grid.patch != self.w || grid.is_empty() || last(grid.rows) > h || last(grid.columns) > wd {
            return Err(Error::invalid(
                "patch grid",
                format!("does not fit a {h}×{wd} image with {} px patches", self.w),
            ));
        }
        let origins: Vec<(usize, usize)> =
            (0..grid.rows).flat_map(|i| (0..grid.columns).map(move |j| (i * grid.step, j * grid.step))).collect();
        let out: Vec<[Option<PatchTensor>; 2]> = origins
            .par_chunks(2)
            .map_init(|| self.scratch(), |sc, pair| self.tensors(img, pair[0], pair.get(1).copied(), sc))
            .collect();
        let mut t = Array3::from_elem((grid.rows, grid.columns, 5), f64::NAN);
        for (k, v) in out.iter().flatten().take(grid.len()).enumerate() {
            if let Some(v) = v {
                let cell = [v.t[0], v.t[1], v.cov[0], v.cov[1], v.cov[2]];
                for (c, x) in cell.into_iter().enumerate() {
                    t[[k / grid.columns, k % grid.columns, c]] = x;
                }
            }
        }
        Ok(t)
    }
}
