//! Complex 2-D DFTs of small row-major grids, rows first: for the places that need a
//! whole complex spectrum of a few arrays per window (the pixel-noise bound, the sampling
//! error's residual spectra and surrogates), where the correlation and the deconvolution
//! keep their own real-to-complex half spectra with scratch buffers.

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// The plans of a `(rows, columns)` grid's transform, one direction.
pub(crate) struct Fft2 {
    shape: (usize, usize),
    rows: Arc<dyn Fft<f64>>,
    cols: Arc<dyn Fft<f64>>,
}

impl Fft2 {
    /// The forward transform `Σ x e^{−2πi k·n/N}` of a `shape` grid.
    pub(crate) fn forward(shape: (usize, usize)) -> Self {
        let mut p = FftPlanner::new();
        Fft2 { shape, rows: p.plan_fft_forward(shape.1), cols: p.plan_fft_forward(shape.0) }
    }
    /// The unnormalised inverse transform of a `shape` grid.
    pub(crate) fn inverse(shape: (usize, usize)) -> Self {
        let mut p = FftPlanner::new();
        Fft2 { shape, rows: p.plan_fft_inverse(shape.1), cols: p.plan_fft_inverse(shape.0) }
    }
    /// Transforms `z` (row-major, the plans' shape) in place: the first `rows` rows (the
    /// others must be zero, and stay so along the rows), then every column.
    pub(crate) fn process(&self, z: &mut [Complex64], rows: usize) {
        let (h, w) = self.shape;
        debug_assert_eq!(z.len(), h * w);
        for row in z.chunks_exact_mut(w).take(rows) {
            self.rows.process(row);
        }
        let mut col = vec![Complex64::default(); h];
        for j in 0..w {
            col.iter_mut().enumerate().for_each(|(i, c)| *c = z[i * w + j]);
            self.cols.process(&mut col);
            col.iter().enumerate().for_each(|(i, c)| z[i * w + j] = *c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward then inverse gives the grid back times its size, and the forward transform
    /// of a unit impulse at (1, 2) is `e^{−2πi (k₀/h + 2k₁/w)}`.
    #[test]
    fn the_transform_inverts_and_moves_an_impulse_by_its_phase() {
        let (h, w) = (4usize, 6usize);
        let mut z = vec![Complex64::default(); h * w];
        z[w + 2] = Complex64::new(1.0, 0.0);
        Fft2::forward((h, w)).process(&mut z, h);
        for (k, c) in z.iter().enumerate() {
            let phase = -2.0 * std::f64::consts::PI * ((k / w) as f64 / h as f64 + 2.0 * (k % w) as f64 / w as f64);
            assert!((c - Complex64::from_polar(1.0, phase)).norm() < 1e-12, "{k}: {c}");
        }
        Fft2::inverse((h, w)).process(&mut z, h);
        for (k, c) in z.iter().enumerate() {
            let want = if k == w + 2 { (h * w) as f64 } else { 0.0 };
            assert!((c - Complex64::new(want, 0.0)).norm() < 1e-10, "{k}: {c}");
        }
    }
}
