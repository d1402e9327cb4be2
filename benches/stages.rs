//! Criterion benches of each stage at the sizes their goals quote.
//!
//! - projection: 20 000 spheres of radius 6–14 px on 1536×1920 ( numpy: 0.32 s);
//!   2 000 "jasmine rice" ellipsoids (a = 3.6, b = 1.0, c = 0.85 mm);
//! - correlation: one 1536×1920 pair, 180² windows at 50 % overlap (320 windows), and the
//!   pixel-noise bound of one window (S = 20);
//! - deconvolution: one 41×41-support problem with a 17×17 kernel, Clarabel and fast; a
//!   rigid window (17×17 support) by the one-point model and by both QP solvers; the band
//!   model on the 41×41 case after its full PDF; the 41×41 case on the automatic support,
//!   grown where it piles up; the
//!   sampling error of the 41×41 window (residual and eight blocks) against two more solves;
//! - matching: one 21×21 slice with 5000 paths (×63 slices for a 21³ field, 3 components);
//! - fabric: one 1536×1920 radiograph of 2000 rice grains, 64 px patches every 32 px
//!   ( PynamiX 0.35: 0.59 s per frame plus 32 s on first use), planning included;
//! - coarse graining: 100 000 grains of d = 2 mm (solid fraction 0.6, random) onto 62 500
//!   nodes (50 × 50 × 25) with l = 2d, velocities included ( a scipy cKDTree Lucy
//!   coarse graining takes 0.48 s here).
//!
//! Setup (scenes, plans, frames) stays outside the timed closures.

mod common;

use common::{qp_case, rigid_case};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use std::hint::black_box;
use xrheo_core::coarse::coarse_grain;
use xrheo_core::correlate::{correlate_pair, regular_windows};
use xrheo_core::deconvolve::{DeconvolveSettings, Model, Solver, Support, deconvolve};
use xrheo_core::fabric::{FabricSettings, PatchGrid, fabric_image};
use xrheo_core::geom::View;
use xrheo_core::geom::{Axis, Grid};
use xrheo_core::matching::{MatchSettings, SliceProblem, match_slice};
use xrheo_core::particle::{Particle, Shape, quaternion_from_axis_angle};
use xrheo_core::project::{ProjectionSettings, radiograph};
use xrheo_core::rheography::reconstruct;
use xrheo_core::synthetic::exact_view_pdfs;
use xrheo_core::synthetic::{Flow, SceneSpec};

fn detector(ps: f64) -> View {
    View {
        name: "x".into(),
        stack: None,
        beam: "+X".parse().unwrap(),
        columns: "+Y".parse().unwrap(),
        rows: "-Z".parse().unwrap(),
        pixel_size: ps,
        source_distance: None,
        detector_distance: None,
        centre: None,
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
    // One way is the work OpenPIV does (one cross-correlation per window, plus A here);
    // symmetric, the default, adds the reversed pair's window spectrum.
    for (name, symmetric) in [("one way", false), ("symmetric", true)] {
        g.bench_function(format!("pair 1536x1920, 320 windows of 180 px, S = 20, {name}"), |b| {
            b.iter(|| black_box(correlate_pair(l1.view(), l2.view(), &wins, 20, symmetric)))
        });
    }
    // The pixel-noise bound, once per window of a stack: three DFTs of the 41² shifts.
    let w = &correlate_pair(l1.view(), l2.view(), &wins[..1], 20, true)[0];
    let mut unit = ndarray::Array2::zeros(w.auto.dim());
    unit[[20, 20]] = 1.0;
    g.bench_function("pixel-noise bound of one window, S = 20", |b| {
        b.iter(|| black_box(xrheo_core::correlate::incoherent_bound(w.auto.view(), w.cross.view(), unit.view())))
    });
    g.finish();
}

fn bench_deconvolution(c: &mut Criterion) {
    let mut g = c.benchmark_group("deconvolve");
    g.sample_size(10);
    let (a, cc, _) = qp_case();
    for solver in [Solver::Clarabel, Solver::Fast] {
        let set = DeconvolveSettings { solver, support: Support::Fixed(20), kernel: Some(8), ..Default::default() };
        g.bench_function(format!("41x41 support, 17x17 kernel, {solver:?}"), |b| {
            b.iter(|| black_box(deconvolve(a.view(), cc.view(), &set).unwrap()))
        });
    }
    // A window that moves as one body: the one-point model against the full PDF's QP.
    let (a, cc) = rigid_case([3.3, -2.6], 0.01, 1);
    for (name, model, solver) in [
        ("rigid one-point", Model::Rigid, Solver::Fast),
        ("Gaussian", Model::Gaussian, Solver::Fast),
        ("full, fast", Model::Full, Solver::Fast),
        ("full, Clarabel", Model::Full, Solver::Clarabel),
    ] {
        let set =
            DeconvolveSettings { solver, model, support: Support::Fixed(8), kernel: Some(8), ..Default::default() };
        g.bench_function(format!("rigid window, 17x17 support, {name}"), |b| {
            b.iter(|| black_box(deconvolve(a.view(), cc.view(), &set).unwrap()))
        });
    }
    // The same case on the automatic support: sized from C, then grown by 2 px a step on
    // each axis where its PDF piles up on the edge, every step a solve.
    let (a, cc, _) = qp_case();
    let set = DeconvolveSettings { kernel: Some(8), ..Default::default() };
    g.bench_function("41x41 case, 17x17 kernel, automatic support grown where it piles up", |b| {
        b.iter(|| black_box(deconvolve(a.view(), cc.view(), &set).unwrap()))
    });
    // The band model: the full PDF (its centre) and then the two lines' QP.
    let set = DeconvolveSettings { support: Support::Fixed(20), kernel: Some(8), ..Default::default() };
    let full = deconvolve(a.view(), cc.view(), &set).unwrap();
    g.bench_function("41x41 support, 17x17 kernel, the band from the full PDF", |b| {
        b.iter(|| black_box(xrheo_core::deconvolve::band(a.view(), cc.view(), &full, &set).unwrap()))
    });
    g.finish();
    bench_sampling_error(c);
}

/// The sampling error of one window's mean on the 41×41 case at Clarabel's default
/// solver settings: the residual and eight blocks (first-order, no solve) against the two
/// extra solves, warm-started, that two halves of the pairs would need.
fn bench_sampling_error(c: &mut Criterion) {
    use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
    use rand_distr::{Distribution, StandardNormal};
    use xrheo_core::deconvolve::{Block, deconvolve_near, mean_error};
    let mut g = c.benchmark_group("sampling error");
    g.sample_size(10);
    let (a, c0, _) = qp_case();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let a0 = a[[a.nrows() / 2, a.ncols() / 2]];
    let blocks: Vec<_> = (0..8)
        .map(|_| {
            c0.mapv(|v| {
                let e: f64 = StandardNormal.sample(&mut rng);
                v + 0.01 * a0 * e
            })
        })
        .collect();
    let whole = blocks.iter().fold(ndarray::Array2::zeros(c0.dim()), |s, b| s + b) / 8.0;
    let set = DeconvolveSettings {
        solver: Solver::Clarabel,
        support: Support::Fixed(20),
        kernel: Some(8),
        ..Default::default()
    };
    let d = deconvolve(a.view(), whole.view(), &set).unwrap();
    let views: Vec<Block> = blocks.iter().map(|b| (a.view(), b.view(), 1)).collect();
    g.bench_function("41x41 support: the whole's solve", |b| {
        b.iter(|| black_box(deconvolve(a.view(), whole.view(), &set).unwrap()))
    });
    g.bench_function("41x41 support: residual and 8 blocks", |b| {
        b.iter(|| black_box(mean_error(a.view(), whole.view(), &views, &d, &set).unwrap()))
    });
    let halves =
        [&blocks[..4], &blocks[4..]].map(|h| h.iter().fold(ndarray::Array2::zeros(c0.dim()), |s, b| s + b) / 4.0);
    g.bench_function("41x41 support: two halves solved near the whole", |b| {
        b.iter(|| {
            for h in &halves {
                black_box(deconvolve_near(a.view(), h.view(), &set, &d).unwrap());
            }
        })
    });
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
        offsets: Vec::new(),
    };
    let set = MatchSettings::default();
    g.bench_function("one 21x21 slice, 5000 paths", |b| b.iter(|| black_box(match_slice(&prob, &set, 0).unwrap())));
    // the whole 21³ field, three components, cylinder mask, exact PDFs.
    let scene = SceneSpec {
        flows: vec![
            Flow::Rotation { omega: 0.2, center: [0.0, 0.0] },
            Flow::Shear { rate: 0.1, flow: Axis::Z, gradient: Axis::X, offset: 0.0 },
        ],
        ..SceneSpec::chapter3(0.0, 0.0)
    };
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [21, 21, 21] };
    let mask = scene.container.mask();
    let c = [0.0, 0.0, 50.0];
    let views: Vec<_> = [("x", "+X", "+Y", "-Z"), ("y", "+Y", "-X", "-Z"), ("z", "-Z", "+X", "+Y")]
        .iter()
        .map(|(n, b, co, r)| {
            exact_view_pdfs(&scene, &View::centred(n, b, co, r, 0.0667, 1500, c).unwrap(), &grid, 180, 1).unwrap()
        })
        .collect();
    g.bench_function("21^3 field, 3 components, 5000 paths", |b| {
        b.iter(|| black_box(reconstruct(&grid, Some(&mask), &views, &set, &|_, _| {}).unwrap()))
    });
    // The same without moving each window's mean to its cells' centre first.
    let kept = MatchSettings { footprint: false, ..set };
    g.bench_function("21^3 field, 3 components, 5000 paths, means kept where they are", |b| {
        b.iter(|| black_box(reconstruct(&grid, Some(&mask), &views, &kept, &|_, _| {}).unwrap()))
    });
    g.finish();
}

fn bench_fabric(c: &mut Criterion) {
    let mut g = c.benchmark_group("fabric");
    g.sample_size(20);
    let img = radiograph(&rice(2000), &detector(0.0667), &ProjectionSettings::default()).unwrap();
    let set = FabricSettings { patch: 64, overlap: 0.5 };
    let n = PatchGrid::new([1536, 1920], &set).unwrap().len();
    g.bench_function(format!("frame 1536x1920, {n} patches of 64 px every 32 px"), |b| {
        b.iter(|| black_box(fabric_image(&img.view(), &set).unwrap()))
    });
    g.finish();
}

fn bench_coarse(c: &mut Criterion) {
    let mut g = c.benchmark_group("coarse");
    g.sample_size(20);
    let side = (100_000.0 * Shape::Sphere { r: 1.0 }.volume() / 0.6f64).cbrt();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let ps: Vec<Particle> = (0..100_000)
        .map(|_| Particle::sphere(std::array::from_fn(|_| rng.random_range(0.0..side)), 1.0, 1.0))
        .collect();
    let vel: Vec<[f64; 3]> = ps.iter().map(|p| [p.pos[1], -p.pos[0], 0.1]).collect();
    let grid = Grid { lower: [0.0; 3], upper: [side; 3], cells: [50, 50, 25] };
    g.bench_function("100000 grains onto 62500 nodes, l = 2d", |b| {
        b.iter(|| black_box(coarse_grain(&grid, Some(4.0), [(&ps[..], Some(&vel[..]))]).unwrap()))
    });
    g.finish();
}

criterion_group!(
    stages,
    bench_projection,
    bench_correlation,
    bench_deconvolution,
    bench_matching,
    bench_fabric,
    bench_coarse
);
criterion_main!(stages);
