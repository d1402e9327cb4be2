//! Criterion benches of each stage at the sizes the issues quote.
//!
//! - projection: 20 000 spheres of radius 6–14 px on 1536×1920 (issue 2; numpy: 0.32 s);
//!   2 000 "jasmine rice" ellipsoids (a = 3.6, b = 1.0, c = 0.85 mm);
//! - correlation: one 1536×1920 pair, 180² windows at 50 % overlap (320 windows; issue 3);
//! - deconvolution: one 41×41-support problem with a 17×17 kernel, Clarabel and fast;
//! - matching: one 21×21 slice with 5000 paths (×63 slices for a 21³ field, 3 components).
//!
//! Setup (scenes, plans, frames) stays outside the timed closures.

use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Array2;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use std::hint::black_box;
use xrheo_core::correlate::{correlate_pair, regular_windows};
use xrheo_core::deconvolve::{DeconvolveSettings, Solver, Support, deconvolve};
use xrheo_core::geom::View;
use xrheo_core::matching::{MatchSettings, SliceProblem, match_slice};
use xrheo_core::particle::{Particle, Shape, quaternion_from_axis_angle};
use xrheo_core::project::{ProjectionSettings, radiograph};

fn detector(ps: f64) -> View {
    View {
        name: "x".into(),
        stack: None,
        beam: "+X".parse().unwrap(),
        columns: "+Y".parse().unwrap(),
        rows: "-Z".parse().unwrap(),
        pixel_size: ps,
        origin: [0.0, 1535.0 * ps],
        size: [1536, 1920],
    }
}

fn spheres(n: usize) -> Vec<Particle> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    (0..n)
        .map(|_| {
            Particle::sphere(
                [rng.random_range(-500.0..500.0), rng.random_range(0.0..1920.0), rng.random_range(0.0..1536.0)],
                rng.random_range(6.0..14.0),
                0.01,
            )
        })
        .collect()
}

fn rice(n: usize) -> Vec<Particle> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    (0..n)
        .map(|_| Particle {
            pos: [rng.random_range(-20.0..20.0), rng.random_range(0.0..128.0), rng.random_range(0.0..102.4)],
            shape: Shape::ellipsoid(3.6, 1.0, 0.85),
            q: quaternion_from_axis_angle(
                [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 1.0],
                rng.random_range(0.0..std::f64::consts::TAU),
            ),
            mu: 0.1,
        })
        .collect()
}

fn bench_projection(c: &mut Criterion) {
    let mut g = c.benchmark_group("project");
    g.sample_size(20);
    let (v, ps) = (detector(1.0), spheres(20_000));
    let set = ProjectionSettings::default();
    g.bench_function("20000 spheres 1536x1920", |b| b.iter(|| black_box(radiograph(&ps, &v, &set).unwrap())));
    let (v2, rs) = (detector(1.0 / 15.0), rice(2_000));
    g.bench_function("2000 rice ellipsoids 1536x1920", |b| b.iter(|| black_box(radiograph(&rs, &v2, &set).unwrap())));
    g.finish();
}

fn bench_correlation(c: &mut Criterion) {
    let mut g = c.benchmark_group("correlate");
    g.sample_size(10);
    let (v, ps) = (detector(1.0), spheres(20_000));
    let l1 = radiograph(&ps, &v, &ProjectionSettings::default()).unwrap().mapv(|x| x.ln());
    let l2 = l1.clone();
    let wins = regular_windows([1536, 1920], 180, 90);
    assert_eq!(wins.len(), 320);
    g.bench_function("pair 1536x1920, 320 windows of 180 px, S = 20", |b| {
        b.iter(|| black_box(correlate_pair(l1.view(), l2.view(), &wins, 20)))
    });
    g.finish();
}

/// C = A * f on a 57×57 grid from a 17×17 Gaussian kernel and a blob-like f on 41×41.
pub fn qp_case() -> (Array2<f64>, Array2<f64>) {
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
    (a, cc)
}

fn bench_deconvolution(c: &mut Criterion) {
    let mut g = c.benchmark_group("deconvolve");
    g.sample_size(10);
    let (a, cc) = qp_case();
    for solver in [Solver::Clarabel, Solver::Fast] {
        let set = DeconvolveSettings { solver, support: Support::Fixed(20), kernel: Some(8), ..Default::default() };
        g.bench_function(format!("41x41 support, 17x17 kernel, {solver:?}"), |b| {
            b.iter(|| black_box(deconvolve(a.view(), cc.view(), &set).unwrap()))
        });
    }
    g.finish();
}

fn bench_matching(c: &mut Criterion) {
    let mut g = c.benchmark_group("match");
    g.sample_size(10);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let n = 21;
    let prob = SliceProblem {
        shape: [n, n],
        a: (0..n).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect(),
        b: (0..n).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect(),
        cells: (0..n).flat_map(|p| (0..n).map(move |q| (p, q))).collect(),
    };
    let set = MatchSettings::default();
    g.bench_function("one 21x21 slice, 5000 paths", |b| b.iter(|| black_box(match_slice(&prob, &set, 0).unwrap())));
    g.finish();
}

criterion_group!(stages, bench_projection, bench_correlation, bench_deconvolution, bench_matching);
criterion_main!(stages);
