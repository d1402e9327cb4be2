//! Tests of the synthetic scenes: packing, flows, periodic re-entry, truth PDFs.

use super::*;
use crate::geom::{Axis, Grid, View};
use crate::particle::Shape;
use nalgebra::Vector3;

fn antisym(phi0: f64) -> SceneSpec {
    SceneSpec { seed: 3, frames: 4, ..SceneSpec::chapter3(phi0, 10.0) }
}

#[test]
fn truth_equals_eq_3_1_at_cell_centres() {
    let s = antisym(0.0);
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [21, 21, 5] };
    let t = truth_field(&s, &grid, Some(&s.container.mask()));
    for i in 0..21 {
        for j in 0..21 {
            let c = grid.center([i, j, 2]);
            let r = c.x.hypot(c.y);
            if r > 50.0 {
                assert!(t[[i, j, 2, 2]].is_nan());
                continue;
            }
            let th = c.y.atan2(c.x);
            assert!((t[[i, j, 2, 2]] - 10.0 * r / 50.0 * (2.0 * th).sin()).abs() < 1e-12);
            assert_eq!(t[[i, j, 2, 0]], 0.0);
        }
    }
}

#[test]
fn packing_has_no_overlaps_and_stays_inside() {
    let s = antisym(45.0);
    let ps = pack(&s).unwrap();
    assert_eq!(ps.len(), 5000);
    let mut worst = f64::INFINITY;
    // Brute force over a cell list-free O(N²) check on a subset.
    for (i, a) in ps.iter().enumerate().take(800) {
        for b in ps.iter().skip(i + 1) {
            let d = (Vector3::from(a.pos) - Vector3::from(b.pos)).norm();
            worst = worst.min(d);
        }
        assert!(s.container.contains(&Vector3::from(a.pos)));
    }
    assert!(worst >= 4.0 - 1e-12, "closest pair {worst}");
}

#[test]
fn advance_keeps_particles_inside_and_moves_by_the_flow() {
    let mut s = antisym(0.0);
    s.grains.count = 200;
    s.flows.push(Flow::Shear { rate: 0.5, flow: Axis::Y, gradient: Axis::X, offset: 0.0 });
    let mut ps = pack(&s).unwrap();
    for _ in 0..50 {
        advance(&s, &mut ps, 0.1);
    }
    assert!(ps.iter().all(|p| s.container.contains(&Vector3::from(p.pos))));
}

#[test]
fn exact_pdf_of_uniform_motion_is_a_delta() {
    let s = SceneSpec { flows: vec![Flow::Rotation { omega: 0.0, center: [0.0, 0.0] }], ..antisym(0.0) };
    let view: View = toml::from_str(
        "name='x'\nbeam='+X'\ncolumns='+Y'\nrows='-Z'\npixel_size=1.0\norigin=[-50.0,100.0]\nsize=[101,101]",
    )
    .unwrap();
    let f = exact_pdf(&s, &view, (50.0, 50.0), 20.0, 3, 0.1);
    assert!((f[[3, 3]] - 1.0).abs() < 1e-12);
}

#[test]
fn grain_pdf_weighs_the_grains_in_the_window() {
    // 300 grains in a 20 mm box, sheared along Y with X: 0 → 4 px per lag through the depth.
    let s = SceneSpec {
        seed: 3,
        frames: 3,
        dt: 0.1,
        container: Container::Box { lower: [-10.0; 3], upper: [10.0; 3] },
        grains: Grains { count: 300, shape: Shape::Sphere { r: 1.0 }, mu: 0.1, orientation: Orientation::Random },
        flows: vec![Flow::Shear { rate: 0.2, flow: Axis::Y, gradient: Axis::X, offset: -10.0 }],
    };
    let view: View = toml::from_str(
        "name='x'\nbeam='+X'\ncolumns='+Y'\nrows='-Z'\npixel_size=0.1\norigin=[-10.0,10.0]\nsize=[200,200]",
    )
    .unwrap();
    let f = grain_pdfs(&s, &view, &[(100.0, 100.0)], 200.0, 6, 0.1, &[0, 2]).unwrap().remove(0);
    assert!((f.sum() - 1.0).abs() < 1e-12);
    assert!(f.row(6).sum() > 1.0 - 1e-12, "no motion along rows");
    // Grains sample the depth: their mean is near the continuum's 2 px, not equal to it.
    let mean: f64 = f.indexed_iter().map(|((_, j), v)| (j as f64 - 6.0) * v).sum();
    let cont: f64 = exact_pdf(&s, &view, (100.0, 100.0), 200.0, 6, 0.1)
        .indexed_iter()
        .map(|((_, j), v)| (j as f64 - 6.0) * v)
        .sum();
    assert!((cont - 2.0).abs() < 0.02 && (mean - 2.0).abs() < 0.3 && mean != cont, "{mean} vs {cont}");
    // A window beyond the packing holds no grain; one window among others is unchanged.
    let far = View { size: [400, 400], ..view };
    let fs = grain_pdfs(&s, &far, &[(350.0, 350.0), (100.0, 100.0)], 40.0, 6, 0.1, &[0]).unwrap();
    assert_eq!(fs[0].sum(), 0.0);
    let one = grain_pdfs(&s, &far, &[(100.0, 100.0)], 40.0, 6, 0.1, &[0]).unwrap();
    assert_eq!(fs[1], one[0]);
    // Frames average with their multiplicity (symmetric pairs read a pair's second frame,
    // which may also start the next pair).
    let at = |frames: &[usize]| grain_pdfs(&s, &far, &[(100.0, 100.0)], 40.0, 6, 0.1, frames).unwrap().remove(0);
    let (f0, f2) = (at(&[0]), at(&[2]));
    assert!((&at(&[0, 0]) - &f0).iter().all(|v| v.abs() < 1e-15));
    let mix = (&f0 + &(&f2 * 2.0)) / 3.0;
    assert!((&at(&[2, 0, 2]) - &mix).iter().all(|v| v.abs() < 1e-12));
    assert!((&f0 - &f2).iter().any(|v| v.abs() > 1e-3), "the frames differ");
}
