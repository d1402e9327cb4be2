//! Tests of cone-beam projection: each pixel's ray against the closed form written out
//! here, the parallel limit, and the magnification of a grain at a known depth.

use super::*;
use crate::particle::{Particle, Shape, quaternion_from_axis_angle};
use nalgebra::Vector3;

/// A square `n × n` view along +X, rows down Z, pixel `ps` in the centre plane through
/// `centre`, its image centred there; a point source `s` before it when given.
fn view(n: usize, ps: f64, centre: [f64; 3], s: Option<f64>) -> View {
    let mut v = View::centred("c", "+X", "+Y", "-Z", ps, n, centre).unwrap();
    v.source_distance = s;
    v.detector_distance = s.map(|s| 1.6 * s);
    v.centre = s.map(|_| centre);
    v.validate().unwrap();
    v
}

#[test]
fn a_spheres_cone_beam_image_is_the_chord_of_each_pixels_ray_from_the_source() {
    let centre = [1.0, -2.0, 3.0];
    let (n, ps, s) = (81, 0.25, 60.0);
    let v = view(n, ps, centre, Some(s));
    // Off the central ray and nearer the source than the centre plane.
    let (pos, r, mu) = ([-6.0, 4.0, 0.5], 3.0, 0.7);
    let img = attenuation(&[Particle::sphere(pos, r, mu)], &v, &ProjectionSettings::default()).unwrap();
    let source = Vector3::from(centre) - Vector3::x() * s;
    let (mut worst, mut hit) = (0.0f64, 0);
    for row in 0..n {
        for col in 0..n {
            // Written out: pixel (row, col) sits at y = centre.y + (col − 40)·ps and
            // z = centre.z − (row − 40)·ps in the plane x = centre.x.
            let half = (n as f64 - 1.0) / 2.0;
            let q = Vector3::new(centre[0], centre[1] + (col as f64 - half) * ps, centre[2] - (row as f64 - half) * ps);
            let d = (q - source).normalize();
            let w = Vector3::from(pos) - source;
            let miss2 = (w - d * w.dot(&d)).norm_squared();
            let expected = if miss2 < r * r { 2.0 * mu * (r * r - miss2).sqrt() } else { 0.0 };
            hit += usize::from(expected > 0.0);
            worst = worst.max((img[[row, col]] - expected).abs());
        }
    }
    assert!(hit > 300, "the sphere covers {hit} pixels");
    assert!(worst < 1e-9, "largest difference from the closed form {worst}");
}

#[test]
fn far_sources_give_the_parallel_beam_image_to_1e_6() {
    let centre = [0.0, 0.0, 0.0];
    let q = quaternion_from_axis_angle([0.3, 1.0, -0.4], 0.8);
    let grains = [
        Particle::sphere([2.0, -3.0, 1.5], 2.5, 0.4),
        Particle { pos: [-1.0, 4.0, -2.0], shape: Shape::ellipsoid(4.0, 1.5, 1.0), q, mu: 0.3 },
        Particle {
            pos: [0.5, -4.5, -5.0],
            shape: Shape::Superquadric { a: 2.0, b: 1.5, c: 1.2, n1: 0.8, n2: 1.4 },
            q,
            mu: 0.5,
        },
    ];
    let set = ProjectionSettings { supersample: 2, ..Default::default() };
    let parallel = attenuation(&grains, &view(64, 0.25, centre, None), &set).unwrap();
    let top = parallel.iter().fold(0.0f64, |m, v| m.max(*v));
    for s in [1e9, 1e12] {
        let cone = attenuation(&grains, &view(64, 0.25, centre, Some(s)), &set).unwrap();
        let worst = cone.iter().zip(&parallel).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-6 * top, "source at {s}: {worst} of {top}");
    }
}

#[test]
fn a_grain_at_a_known_depth_is_imaged_at_its_magnification() {
    // A small sphere 5 lateral units off the central ray at depths d before and beyond
    // the centre plane: its image's centroid sits M = s / (s + d) times 5 from the central
    // ray's pixel, and its integrated attenuation is μ V M² / cos θ (the rays' density in
    // the plane, s² dΩ / cos³ θ, against L² dΩ at the grain, L = D / cos θ, D = s + d).
    let (centre, s, ps) = ([0.0, 0.0, 0.0], 100.0, 0.05);
    let v = view(401, ps, centre, Some(s));
    let set = ProjectionSettings { supersample: 4, ..Default::default() };
    let (r, mu, lateral) = (0.8, 1.0, 5.0);
    for d in [-30.0, -10.0, 0.0, 20.0] {
        let img = attenuation(&[Particle::sphere([d, lateral, 0.0], r, mu)], &v, &set).unwrap();
        let total: f64 = img.sum();
        let col: f64 = img.indexed_iter().map(|((_, c), v)| c as f64 * v).sum::<f64>() / total;
        let m = s / (s + d);
        let offset = (col - 200.0) * ps;
        assert!((offset - lateral * m).abs() < 0.002, "depth {d}: image at {offset:.4} where M·5 = {:.4}", lateral * m);
        assert!((v.magnification(&Vector3::new(d, lateral, 0.0)) - m).abs() < 1e-12);
        let cos = (s + d) / ((s + d).powi(2) + lateral * lateral).sqrt();
        let expected = mu * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * m * m / cos;
        let got = total * ps * ps;
        assert!((got / expected - 1.0).abs() < 2e-3, "depth {d}: integral {got:.5} against {expected:.5}");
    }
}

#[test]
fn point_source_views_are_checked_by_name() {
    let mut v = View::centred("c", "+X", "+Y", "-Z", 0.1, 16, [0.0; 3]).unwrap();
    v.source_distance = Some(100.0);
    let e = v.validate().unwrap_err().to_string();
    assert!(e.contains("view `c`") && e.contains("both source_distance and detector_distance"), "{e}");
    v.detector_distance = Some(50.0);
    let e = v.validate().unwrap_err().to_string();
    assert!(e.contains("source_distance < detector_distance"), "{e}");
    v.detector_distance = Some(150.0);
    let e = v.validate().unwrap_err().to_string();
    assert!(e.contains("needs `centre`"), "{e}");
    v.centre = Some([0.0; 3]);
    v.validate().unwrap();
}

/// `View::lab_reading` against finite differences of `project_point`: a small lateral
/// displacement shows magnified by 1/scale, and one along the beam off the central ray
/// shows as the lateral shift `−coupling/scale` per unit (x = v_axis/scale −
/// coupling·v_beam/scale in the centre plane's length).
#[test]
fn a_cells_reading_of_its_motion_is_what_its_image_does() {
    let centre = [0.0, 0.0, 10.0];
    let (ps, s) = (0.1, 300.0);
    let v = view(401, ps, centre, Some(s));
    let p = Vector3::new(-25.0, 12.0, 30.0);
    let h = 1e-4;
    // Lateral along +Y, the columns: image moves along the columns in the plane's length.
    let (scale, coupling) = v.lab_reading(&p, crate::geom::Axis::Y);
    let col = |q: Vector3<f64>| v.project_point(&q).1 * ps;
    let lateral = (col(p + Vector3::y() * h) - col(p)) / h;
    let along = (col(p + Vector3::x() * h) - col(p)) / h;
    assert!((lateral - 1.0 / scale).abs() < 1e-6, "lateral {lateral} against {}", 1.0 / scale);
    assert!((along + coupling / scale).abs() < 1e-6, "along the beam {along} against {}", -coupling / scale);
    assert!((1.0 / scale - s / (s - 25.0)).abs() < 1e-12 && (coupling - 12.0 / (s - 25.0)).abs() < 1e-12);
    // Parallel rays read as they are.
    assert_eq!(view(401, ps, centre, None).lab_reading(&p, crate::geom::Axis::Y), (1.0, 0.0));
}
