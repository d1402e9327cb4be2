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

/// A rigid window: qp_case's A and `C = A * δ(d)` with δ spread bilinearly over the four
/// shifts around `d` (rows, columns, pixels), plus white noise of `noise` × A(0) on C
/// (seeded): returns (A, C).
pub fn rigid_case(d: [f64; 2], noise: f64, seed: u64) -> (Array2<f64>, Array2<f64>) {
    use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
    use rand_distr::{Distribution, StandardNormal};
    let (a, _, _) = qp_case();
    let n = a.nrows() as isize;
    let (fr, fc) = (d[0].floor(), d[1].floor());
    let (tr, tc) = (d[0] - fr, d[1] - fc);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let a0 = a[[a.nrows() / 2, a.ncols() / 2]];
    let at = |i: isize, j: isize| if i >= 0 && j >= 0 && i < n && j < n { a[[i as usize, j as usize]] } else { 0.0 };
    let c = Array2::from_shape_fn(a.dim(), |(i, j)| {
        let (i, j) = (i as isize - fr as isize, j as isize - fc as isize);
        let v = (1.0 - tr) * (1.0 - tc) * at(i, j)
            + tr * (1.0 - tc) * at(i - 1, j)
            + (1.0 - tr) * tc * at(i, j - 1)
            + tr * tc * at(i - 1, j - 1);
        let e: f64 = StandardNormal.sample(&mut rng);
        v + noise * a0 * e
    });
    (a, c)
}
