//! Shared cases of the benches.
#![allow(dead_code)]

use ndarray::Array2;

/// C = A * f on a 57×57 grid from a 17×17 Gaussian kernel and a blob-like f on 41×41:
/// returns (A, C, f).
pub fn qp_case() -> (Array2<f64>, Array2<f64>, Array2<f64>) {
    let (s, k, m) = (28usize, 8usize, 20usize);
    let n = 2 * s + 1;
    let a = Array2::from_shape_fn((n, n), |(i, j)| {
        let (r, c) = (i as f64 - s as f64, j as f64 - s as f64);
        if r.abs() <= k as f64 && c.abs() <= k as f64 { (-(r * r + c * c) / 18.0).exp() } else { 0.0 }
    });
    let f = Array2::from_shape_fn((2 * m + 1, 2 * m + 1), |(i, j)| {
        (-(((i as f64 - 24.0).powi(2) + (j as f64 - 17.0).powi(2)) / 20.0)).exp()
    });
    let f = &f / f.sum();
    let mut cc = Array2::zeros((n, n));
    for ((i, j), &fv) in f.indexed_iter() {
        for ((u, v), &av) in a.indexed_iter() {
            let (x, y) = (u as isize + i as isize - m as isize, v as isize + j as isize - m as isize);
            if x >= 0 && y >= 0 && (x as usize) < n && (y as usize) < n {
                cc[[x as usize, y as usize]] += fv * av;
            }
        }
    }
    (a, cc, f)
}
