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
}

/// Per-thread buffers of a [`FabricPlan`].
pub(super) struct FabricScratch {
    pub(super) buf: Vec<Complex32>,
    pub(super) fft: Vec<Complex32>,
    pub(super) patch: Vec<f32>,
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
        FabricPlan {
            w,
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

    /// The order tensors `(T_cc, T_cr)` (eq. 5.4) of up to two patches at once: both real
    /// patches go into one complex FFT (`z = a + i·b`) and are separated by the symmetry
    /// `A(k) = (Z(k) + Z*(−k))/2`, `B(k) = (Z(k) − Z*(−k))/2i`. `None` for a flat patch.
    pub fn tensors(
        &self,
        img: &ArrayView2<f32>,
        a: (usize, usize),
        b: Option<(usize, usize)>,
        sc: &mut FabricScratch,
    ) -> [Option<[f64; 2]>; 2] {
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
        // S(k) = S(−k) and Q(k) = Q(−k): sum columns kc ≤ w/2, the others twice over
        // through their mirrors; columns 0 and w/2 (their own mirrors) once.
        let mut acc = [[0.0f64; 3]; 2];
        for kc in 0..=w / 2 {
            let nc = (w - kc) % w;
            let weight = if kc == 0 || 2 * kc == w { 1.0 } else { 2.0 };
            let (row, mirror, q) =
                (&sc.buf[kc * w..kc * w + w], &sc.buf[nc * w..nc * w + w], &self.q[kc * w..kc * w + w]);
            let (mut sa, mut sb) = ([0.0f32; 3], [0.0f32; 3]);
            let mut add = |z: Complex32, zn: Complex32, q: &[f32; 2]| {
                let (pa, pb) = ((z + zn).norm_sqr(), (z - zn).norm_sqr());
                sa[0] += pa;
                sa[1] += pa * q[0];
                sa[2] += pa * q[1];
                sb[0] += pb;
                sb[1] += pb * q[0];
                sb[2] += pb * q[1];
            };
            if kc != 0 {
                add(row[0], mirror[0].conj(), &q[0]);
            }
            for ((&z, &zn), q) in row[1..].iter().zip(mirror[1..].iter().rev()).zip(&q[1..]) {
                add(z, zn.conj(), q);
            }
            for k in 0..3 {
                acc[0][k] += weight * sa[k] as f64;
                acc[1][k] += weight * sb[k] as f64;
            }
        }
        let t = |s: [f64; 3], ok: bool| {
            (ok && s[0] > 0.0).then(|| [std::f64::consts::SQRT_2 * s[1] / s[0], std::f64::consts::SQRT_2 * s[2] / s[0]])
        };
        [t(acc[0], ok[0]), t(acc[1], ok[1] && b.is_some())]
    }

    /// The order tensors of every patch of `img`: `[rows, columns, 2]`, NaN for flat patches.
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
        let out: Vec<[Option<[f64; 2]>; 2]> = origins
            .par_chunks(2)
            .map_init(|| self.scratch(), |sc, pair| self.tensors(img, pair[0], pair.get(1).copied(), sc))
            .collect();
        let mut t = Array3::from_elem((grid.rows, grid.columns, 2), f64::NAN);
        for (k, v) in out.iter().flatten().take(grid.len()).enumerate() {
            if let Some(v) = v {
                t[[k / grid.columns, k % grid.columns, 0]] = v[0];
                t[[k / grid.columns, k % grid.columns, 1]] = v[1];
            }
        }
        Ok(t)
    }
}
