//! Numerical hygiene: for finite inputs, the core stages never return NaN or Inf
//! as data. Degenerate inputs (constant windows, zero correlations, identical candidates,
//! constant patches) are the cases where a division by a variance or a norm would produce
//! one; the stages must flag them instead. Property tests over random sizes and scales.

use ndarray::Array2;
use proptest::prelude::*;
use xrheo_core::correlate::{correlate_pair, regular_windows};
use xrheo_core::deconvolve::{DeconvolveSettings, Solver, Support, deconvolve};
use xrheo_core::fabric::{FabricSettings, fabric_image};
use xrheo_core::matching::{MatchSettings, SliceProblem, match_slice};

/// A deterministic texture in [-1, 1] (a hash of the pixel index and the seed).
fn texture(h: usize, w: usize, seed: u64) -> Array2<f32> {
    Array2::from_shape_fn((h, w), |(r, c)| {
        let mut x = (r as u64 * 73_856_093) ^ (c as u64 * 19_349_663) ^ seed.wrapping_mul(83_492_791);
        x ^= x >> 13;
        x = x.wrapping_mul(0x5bd1e995);
        x ^= x >> 15;
        (x % 2001) as f32 / 1000.0 - 1.0
    })
}

fn all_finite<'a>(v: impl IntoIterator<Item = &'a f64>) -> bool {
    v.into_iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Constant windows have σ = 0: excluded as flat, their correlations finite (zero), never
    /// 0/0. Textured windows at any scale give finite, bounded correlations.
    #[test]
    fn correlation_is_finite_for_constant_and_any_scale(
        value in -1.0e6f32..1.0e6, window in 16usize..48, max_shift in 2usize..8,
        exp in -20i32..15, seed in 0u64..1000, symmetric in any::<bool>(),
    ) {
        let (h, w) = (window + 17, window + 9);
        let windows = regular_windows([h, w], window, window / 2);
        let flat = Array2::from_elem((h, w), value);
        for wc in correlate_pair(flat.view(), flat.view(), &windows, max_shift, symmetric) {
            prop_assert!(all_finite(&wc.auto) && all_finite(&wc.cross));
            prop_assert_eq!((wc.pairs, wc.flat_pairs), (0, 1), "a constant window is one flat pair, none used");
            prop_assert!(wc.quality.is_finite() && wc.static_fraction.is_none());
        }
        let scale = 10f32.powi(exp);
        let a = texture(h, w, seed).mapv(|v| v * scale + value);
        let b = texture(h, w, seed + 1).mapv(|v| v * scale + value);
        for wc in correlate_pair(a.view(), b.view(), &windows, max_shift, symmetric) {
            prop_assert!(all_finite(&wc.auto) && all_finite(&wc.cross), "scale {scale}, offset {value}");
            prop_assert!(wc.auto.iter().chain(&wc.cross).all(|v| v.abs() <= 1.0 + 1e-6));
            prop_assert!(wc.quality.is_finite() && wc.static_fraction.is_none_or(f64::is_finite));
        }
    }

    /// Zero correlations (and a zero auto-correlation) carry no information: both solvers
    /// return a finite point of the simplex, never NaN.
    #[test]
    fn deconvolution_of_zero_or_tiny_correlations_stays_on_the_simplex(
        m in 1usize..5, half in 3usize..8, zero_a in any::<bool>(), tiny in -300i32..0, clarabel in any::<bool>(),
    ) {
        let n = 2 * half + 1;
        let g = |i: usize, j: usize| (-((i as f64 - half as f64).powi(2) + (j as f64 - half as f64).powi(2)) / 4.0).exp();
        let a = if zero_a { Array2::zeros((n, n)) } else { Array2::from_shape_fn((n, n), |(i, j)| g(i, j)) };
        let s = 10f64.powi(tiny);
        for c in [Array2::zeros((n, n)), Array2::from_shape_fn((n, n), |(i, j)| s * g(i, j))] {
            let solver = if clarabel { Solver::Clarabel } else { Solver::Fast };
            let set = DeconvolveSettings { support: Support::Fixed(m.min(half)), solver, ..Default::default() };
            let d = deconvolve(a.view(), c.view(), &set).unwrap();
            prop_assert!(all_finite(&d.f), "f has a non-finite value: {:?}", d.status);
            prop_assert!(d.f.iter().all(|&v| v >= -1e-9));
            prop_assert!((d.f.sum() - 1.0).abs() < 1e-6, "mass {}", d.f.sum());
            prop_assert!(d.objective.is_finite() && d.residual.is_finite() && d.edge_mass.is_finite() && d.edge_peak.is_finite());
        }
    }

    /// Identical candidates: every path ties, the matched value is that candidate, the spread
    /// is zero and the spread ratio finite (0/0 avoided).
    #[test]
    fn matching_identical_candidates_gives_that_value(v in -1.0e12f64..1.0e12, n in 1usize..9, paths in 1usize..40) {
        let prob = SliceProblem {
            shape: [n, n],
            a: vec![vec![v; n]; n],
            b: vec![vec![v; n]; n],
            cells: (0..n).flat_map(|p| (0..n).map(move |q| (p, q))).collect(),
        offsets: Vec::new(),
        };
        let set = MatchSettings { paths, best: paths.min(5), ..Default::default() };
        let m = match_slice(&prob, &set, 3).unwrap();
        // The mean of the best paths: equal to v up to the rounding of a sum of equal terms.
        prop_assert!(m.value.iter().all(|&x| (x - v).abs() <= 1e-12 * v.abs().max(1.0)));
        prop_assert!(all_finite(&m.error) && all_finite(&m.spread) && all_finite(&m.best_errors));
        prop_assert!(m.candidate_spread.is_finite() && m.spread_ratio.is_finite());
    }

    /// Constant patches have no orientation: they are counted undetermined (count 0), and the
    /// summary stays finite. Textured patches at any scale give an order in [0, 1].
    #[test]
    fn fabric_of_constant_or_any_scale_patches(value in -1.0e6f32..1.0e6, exp in -20i32..20, seed in 0u64..1000) {
        let set = FabricSettings { patch: 32, overlap: 0.5 };
        let flat = Array2::from_elem((80, 96), value);
        let f = fabric_image(&flat.view(), &set).unwrap();
        prop_assert!(f.counts.iter().all(|&c| c == 0));
        let s = f.summary();
        prop_assert_eq!(s.undetermined, s.patches);
        prop_assert!(s.mean_order.is_finite() && s.noise_floor.is_finite());
        let img = texture(80, 96, seed).mapv(|v| v * 10f32.powi(exp) + value);
        let f = fabric_image(&img.view(), &set).unwrap();
        let o = f.order();
        for (k, c) in o.iter().zip(&f.counts) {
            prop_assert!(*c == 0 || (k.is_finite() && (0.0..=1.0 + 1e-9).contains(k)), "order {k} count {c}");
        }
        prop_assert!(f.summary().mean_order.is_finite());
    }
}
