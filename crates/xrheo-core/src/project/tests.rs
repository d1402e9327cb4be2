//! Tests of the projection: chords against closed forms, volumes, supersampling, noise.

use super::chord::superquadric_chord;
use super::*;
use crate::particle::{Particle, quaternion_from_axis_angle};
use crate::particle::{Shape, rotation_matrix};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};

#[test]
fn shot_noise_is_poisson_and_reproducible() {
    // Three transmissions at N = 400 photons: mean N·T and variance N·T per pixel, to
    // within 4 standard errors of 40 000 pixels each.
    let n = 400.0;
    for t in [1.0f32, 0.5, 0.05] {
        let mut img = Array2::from_elem((200, 200), 2.0 * t);
        shot_noise(&mut img, 2.0, n, 7);
        let counts: Vec<f64> = img.iter().map(|&v| v as f64 / 2.0 * n).collect();
        let m = counts.iter().sum::<f64>() / counts.len() as f64;
        let var = counts.iter().map(|c| (c - m).powi(2)).sum::<f64>() / (counts.len() - 1) as f64;
        let lambda = n * t as f64;
        let se = (lambda / counts.len() as f64).sqrt();
        assert!((m - lambda).abs() < 4.0 * se, "T {t}: mean count {m} against {lambda}");
        assert!((var / lambda - 1.0).abs() < 0.04, "T {t}: variance {var} against {lambda}");
        assert!(counts.iter().all(|c| (c - c.round()).abs() < 1e-3 && *c >= 1.0 - 1e-3), "T {t}: not whole counts");
    }
    // The same seed gives the same noise; another seed, other noise; zero intensity reads
    // one photon, never 0.
    let base = Array2::from_elem((64, 64), 0.3f32);
    let noisy = |seed: u64| {
        let mut x = base.clone();
        shot_noise(&mut x, 1.0, 100.0, seed);
        x
    };
    assert_eq!(noisy(3), noisy(3));
    assert_ne!(noisy(3), noisy(4));
    let mut dark = Array2::zeros((4, 4));
    shot_noise(&mut dark, 1.0, 100.0, 1);
    assert!(dark.iter().all(|&v| v == 0.01f32), "{dark:?}");
    // Bad photon counts are refused by name.
    for bad in [0.0, -5.0, f64::NAN, 1e13] {
        let e = ProjectionSettings { photons: Some(bad), ..Default::default() }.validate().unwrap_err();
        assert!(e.to_string().contains("photons"), "{e}");
    }
}

fn view(beam: &str, cols: &str, rows: &str, n: usize, ps: f64) -> View {
    let half = (n as f64 - 1.0) / 2.0 * ps;
    let mut v = View {
        name: "t".into(),
        stack: None,
        beam: beam.parse().unwrap(),
        columns: cols.parse().unwrap(),
        rows: rows.parse().unwrap(),
        pixel_size: ps,
        source_distance: None,
        detector_distance: None,
        centre: None,
        origin: [0.0, 0.0],
        size: [n, n],
    };
    v.origin = [-half * v.columns.sign(), -half * v.rows.sign()];
    v
}

#[test]
fn sphere_volume_from_radiograph_within_0_1_percent() {
    let v = view("+X", "+Y", "-Z", 64, 1.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut worst = 0.0f64;
    for _ in 0..5 {
        let r = rng.random_range(5.0..12.0);
        let p = Particle::sphere([0.0, rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)], r, 0.02);
        let a = attenuation(&[p], &v, &ProjectionSettings { i0: 1.0, supersample: 4, photons: None }).unwrap();
        let vol = a.sum() / 0.02;
        let exact = p.shape.volume();
        assert!(((vol - exact) / exact).abs() < 1e-3, "r={r}: {vol} vs {exact}");
        worst = worst.max(((vol - exact) / exact).abs());
    }
    eprintln!("sphere volume from the radiograph (k = 4): worst relative error {worst:.2e}");
}

#[test]
fn row_spans_touch_exactly_the_covered_pixels() {
    // The k = 1 path visits only each row's exact span; every pixel must still agree
    // with the chord of its own ray, for spheres and rotated ellipsoids alike.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    let view = View::centred("x", "+X", "+Y", "-Z", 0.37, 64, [0.0; 3]).unwrap();
    // Centres up to 3 px beyond the image's edges: rows whose span misses the image
    // while the grain's box still touches it.
    let ps: Vec<Particle> = (0..400)
        .map(|i| {
            let pos = [rng.random_range(-3.0..3.0), rng.random_range(-13.0..13.0), rng.random_range(-13.0..13.0)];
            if i % 2 == 0 {
                Particle::sphere(pos, rng.random_range(0.5..3.0), 1.0)
            } else {
                let q = crate::particle::quaternion_from_axis_angle(
                    random_unit(&mut rng).into(),
                    rng.random_range(0.0..std::f64::consts::TAU),
                );
                Particle { pos, shape: Shape::ellipsoid(3.0, 1.2, 0.7), q, mu: 0.5 }
            }
        })
        .collect();
    let img = attenuation(&ps, &view, &ProjectionSettings::default()).unwrap();
    let d = view.beam_unit();
    for ((r, c), &v) in img.indexed_iter() {
        let o = view.to_lab(r as f64, c as f64);
        let want: f64 = ps.iter().map(|p| p.mu * chord(p, o.into(), d.into())).sum();
        assert!((v - want).abs() < 1e-9, "pixel ({r}, {c}): {v} vs {want}");
    }
}

#[test]
fn branch_free_exponential_matches_f64_exp() {
    let mut worst = 0.0f64;
    for k in 0..2_000_000 {
        let v = k as f32 * 4.4e-5;
        let want = (-(v as f64)).exp();
        let got = exp_neg(v) as f64;
        if v < 87.0 {
            worst = worst.max((got - want).abs() / want);
        } else {
            assert!(got == 0.0 && want < 1.7e-38, "v {v}: {got} vs {want}");
        }
    }
    assert!(worst < 3e-7, "worst relative error {worst:e}");
    assert_eq!(exp_neg(0.0), 1.0);
    assert_eq!(exp_neg(90.0), 0.0);
    assert_eq!(exp_neg(f32::INFINITY), 0.0);
}

#[test]
fn central_ray_is_the_diameter() {
    let p = Particle::sphere([1.0, 2.0, 3.0], 4.5, 1.0);
    assert_eq!(chord(&p, [-10.0, 2.0, 3.0], [1.0, 0.0, 0.0]), 9.0);
    let v = view("+Y", "+Z", "+X", 11, 1.0);
    let p0 = Particle::sphere([0.0, 0.0, 0.0], 4.5, 1.0);
    let a = attenuation(&[p0], &v, &Default::default()).unwrap();
    assert_eq!(a[[5, 5]], 9.0);
}

fn random_unit(rng: &mut Xoshiro256PlusPlus) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.norm() > 0.1 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

#[test]
fn superquadric_n2_matches_ellipsoid_chord() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let (mut compared, mut worst) = (0, 0.0f64);
    for _ in 0..2000 {
        let axis = random_unit(&mut rng);
        let q = quaternion_from_axis_angle([axis.x, axis.y, axis.z], rng.random_range(0.0..6.3));
        let p = Particle { pos: [0.3, -0.2, 0.1], shape: Shape::ellipsoid(3.0, 1.5, 0.8), q, mu: 1.0 };
        let d = random_unit(&mut rng);
        let o = Vector3::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        let exact = chord(&p, o.into(), d.into());
        let rt = rotation_matrix(&q).transpose();
        let ob = rt * (o - Vector3::from(p.pos));
        let ob = ob - (rt * d) * ob.dot(&(rt * d));
        let solved = superquadric_chord(ob, rt * d, [3.0, 1.5, 0.8], 2.0, 2.0);
        if exact > 0.05 {
            compared += 1;
            assert!(((solved - exact) / exact).abs() < 1e-6, "{solved} vs {exact}");
            worst = worst.max(((solved - exact) / exact).abs());
        } else {
            assert!(solved < 0.2, "{solved} vs {exact}");
        }
    }
    assert!(compared > 300);
    eprintln!("superquadric n = 2 against the ellipsoid chord: {compared} rays, worst relative {worst:.2e}");
}

#[test]
fn blocky_superquadric_approaches_box_chord() {
    let p = Particle {
        pos: [0.0; 3],
        shape: Shape::Superquadric { a: 2.0, b: 1.0, c: 1.0, n1: 10.0, n2: 10.0 },
        q: crate::particle::IDENTITY,
        mu: 1.0,
    };
    let c = chord(&p, [-5.0, 0.3, 0.2], [1.0, 0.0, 0.0]);
    assert!((c - 4.0).abs() / 4.0 < 0.01, "{c}");
    eprintln!("n1 = n2 = 10: chord {c:.5} against the box's 4");
    let p8 = Particle { shape: Shape::Superquadric { a: 2.0, b: 1.0, c: 1.0, n1: 4.0, n2: 4.0 }, ..p };
    let c8 = chord(&p8, [-5.0, 0.3, 0.2], [1.0, 0.0, 0.0]);
    assert!(c8 < c && c8 > 3.5, "{c8}");
}

#[test]
fn rotated_ellipsoid_equals_rotated_image() {
    // Rotating the grain by 90° about the beam rotates its image by 90°.
    let v = view("+Z", "+X", "+Y", 41, 0.25);
    let base =
        Particle { pos: [0.0; 3], shape: Shape::ellipsoid(3.0, 1.5, 1.0), q: crate::particle::IDENTITY, mu: 1.0 };
    let rot = Particle { q: quaternion_from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2), ..base };
    let a = attenuation(&[base], &v, &Default::default()).unwrap();
    let b = attenuation(&[rot], &v, &Default::default()).unwrap();
    // Image (row=y, col=x): rotating +90° about Z maps (x, y) -> (-y, x).
    let n = 41;
    for r in 0..n {
        for c in 0..n {
            let (x, y) = (c as isize - 20, r as isize - 20);
            let (xr, yr) = (-y, x);
            assert!((b[[(yr + 20) as usize, (xr + 20) as usize]] - a[[r, c]]).abs() < 1e-9);
        }
    }
}

#[test]
fn opposite_beams_give_mirror_images_and_45_degree_equals_rotated_scene() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let ps: Vec<Particle> = (0..30)
        .map(|_| Particle {
            pos: [rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0)],
            shape: Shape::ellipsoid(1.2, 0.6, 0.5),
            q: quaternion_from_axis_angle(random_unit(&mut rng).into(), 1.0),
            mu: 0.3,
        })
        .collect();
    let plus = view("+X", "+Y", "-Z", 48, 0.25);
    let minus = view("-X", "-Y", "-Z", 48, 0.25);
    let a = attenuation(&ps, &plus, &Default::default()).unwrap();
    let b = attenuation(&ps, &minus, &Default::default()).unwrap();
    for r in 0..48 {
        for c in 0..48 {
            assert!((a[[r, c]] - b[[r, 47 - c]]).abs() < 1e-9);
        }
    }
    // A 45° beam in the XY plane equals the scene rotated by -45° about Z seen along +X.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let mut diag = view("+X", "+Y", "-Z", 48, 0.25);
    diag.beam = crate::geom::Direction::Vector([s, s, 0.0]);
    diag.columns = crate::geom::Direction::Vector([-s, s, 0.0]);
    diag.origin = [-(47.0 / 2.0) * 0.25, diag.origin[1]];
    let q = quaternion_from_axis_angle([0.0, 0.0, 1.0], -std::f64::consts::FRAC_PI_4);
    let rm = rotation_matrix(&q);
    let rotated: Vec<Particle> = ps
        .iter()
        .map(|p| Particle {
            pos: (rm * Vector3::from(p.pos)).into(),
            q: crate::particle::quaternion_mul(&q, &p.q),
            ..*p
        })
        .collect();
    let d = attenuation(&ps, &diag, &Default::default()).unwrap();
    let e = attenuation(&rotated, &plus, &Default::default()).unwrap();
    let diff = (&d - &e).mapv(f64::abs).fold(0.0f64, |m, &v| m.max(v));
    assert!(diff < 1e-9, "{diff}");
}
