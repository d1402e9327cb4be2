//! Packing grains into a container and advancing them by the scene's flows (periodic re-entry).

use super::scene::{Container, Orientation, SceneSpec};
use crate::error::{Error, Result};
use crate::particle::{Particle, Quaternion, Shape, quaternion_from_axis_angle, quaternion_mul};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use std::collections::HashMap;

/// Spheres standing in for a grain in the overlap test: one for a sphere; a row along
/// the long axis for elongated grains.
pub(super) fn proxy_spheres(shape: &Shape, pos: &Vector3<f64>, axis: &Vector3<f64>) -> (f64, Vec<Vector3<f64>>) {
    match *shape {
        Shape::Sphere { r } => (r, vec![*pos]),
        Shape::Superquadric { a, b, c, .. } => {
            let rs = b.max(c).min(a);
            let reach = (a - rs).max(0.0);
            let n = (reach / rs).ceil() as usize;
            let pts = (0..=2 * n)
                .map(|i| pos + axis * (if n == 0 { 0.0 } else { -reach + reach * i as f64 / n as f64 }))
                .collect();
            (rs, pts)
        }
    }
}

pub(super) fn random_quaternion(rng: &mut Xoshiro256PlusPlus) -> Quaternion {
    // Shoemake's uniform random rotation.
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    [a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos()]
}

/// A quaternion turning body x onto `dir` (unit), with a random roll about it.
pub(super) fn quaternion_onto(dir: &Vector3<f64>, roll: f64) -> Quaternion {
    let x = Vector3::x();
    let c = x.dot(dir).clamp(-1.0, 1.0);
    let axis = x.cross(dir);
    let align = if axis.norm() < 1e-12 {
        if c > 0.0 {
            crate::particle::IDENTITY
        } else {
            quaternion_from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::PI)
        }
    } else {
        quaternion_from_axis_angle(axis.into(), c.acos())
    };
    quaternion_mul(&align, &quaternion_from_axis_angle([1.0, 0.0, 0.0], roll))
}

/// Orientation of a grain at `p` under `o`.
pub(super) fn orient(o: &Orientation, p: &Vector3<f64>, rng: &mut Xoshiro256PlusPlus) -> Quaternion {
    match *o {
        Orientation::Random => random_quaternion(rng),
        Orientation::Director { normal, spread, .. } => {
            let (e1, e2) = Orientation::plane_axes(normal);
            let g: f64 = rng.sample(rand_distr::StandardNormal);
            let th = (o.angle_at(p).unwrap_or(0.0) + spread * g).to_radians();
            let dir = e1.unit() * th.cos() + e2.unit() * th.sin();
            quaternion_onto(&dir, rng.random_range(0.0..std::f64::consts::TAU))
        }
    }
}

/// Non-overlapping random packing by Monte Carlo insertion with a cell list.
///
/// Spheres are exactly non-overlapping; elongated grains are tested by rows of proxy
/// spheres of radius max(b, c) along their long axes (approximately non-overlapping).
///
/// # Errors
/// [`Error::Config`] when the grains do not fit after 2000 attempts per grain.
pub fn pack(spec: &SceneSpec) -> Result<Vec<Particle>> {
    spec.validate()?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(spec.seed);
    let g = &spec.grains;
    let (lo, hi) = spec.container.bounds();
    let (rs, _) = proxy_spheres(&g.shape, &Vector3::zeros(), &Vector3::x());
    let cell = 2.0 * rs;
    let key = |p: &Vector3<f64>| -> [i64; 3] { std::array::from_fn(|a| (p[a] / cell).floor() as i64) };
    let mut cells: HashMap<[i64; 3], Vec<Vector3<f64>>> = HashMap::new();
    let mut out = Vec::with_capacity(g.count);
    let max_attempts = 2000 * g.count.max(1);
    let mut attempts = 0;
    // Keep the grain's body inside the container: insert centres at least `margin` inside.
    let margin = match g.shape {
        Shape::Sphere { r } => r,
        _ => g.shape.bounding_radius().min(rs * 1.5),
    };
    while out.len() < g.count {
        attempts += 1;
        if attempts > max_attempts {
            return Err(Error::config(
                "scene.grains.count",
                format!(
                    "placed only {} of {} grains after {max_attempts} attempts: lower the count or enlarge the container",
                    out.len(),
                    g.count
                ),
            ));
        }
        let p = Vector3::new(
            rng.random_range(lo[0]..hi[0]),
            rng.random_range(lo[1]..hi[1]),
            rng.random_range(lo[2]..hi[2]),
        );
        if !inside_by(&spec.container, &p, margin) {
            continue;
        }
        let q = if matches!(g.shape, Shape::Sphere { .. }) {
            crate::particle::IDENTITY
        } else {
            orient(&g.orientation, &p, &mut rng)
        };
        let axis = crate::particle::rotation_matrix(&q).column(0).into_owned();
        let (_, pts) = proxy_spheres(&g.shape, &p, &axis);
        let clear = pts.iter().all(|s| {
            let k = key(s);
            (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dz| {
                        cells
                            .get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                            .is_none_or(|v| v.iter().all(|o| (o - s).norm_squared() >= cell * cell))
                    })
                })
            })
        });
        if !clear {
            continue;
        }
        for s in &pts {
            cells.entry(key(s)).or_default().push(*s);
        }
        out.push(Particle { pos: p.into(), shape: g.shape, q, mu: g.mu });
    }
    Ok(out)
}

pub(super) fn inside_by(c: &Container, p: &Vector3<f64>, m: f64) -> bool {
    match c {
        Container::Cylinder { center, radius, height } => {
            let r = (p.x - center[0]).hypot(p.y - center[1]);
            r <= radius - m && p.z >= m && p.z <= height - m
        }
        Container::Box { lower, upper } => (0..3).all(|a| p[a] >= lower[a] + m && p[a] <= upper[a] - m),
    }
}

/// Moves particles by one time step `dt` (midpoint rule), with periodic re-entry.
pub fn advance(spec: &SceneSpec, particles: &mut [Particle], dt: f64) {
    for p in particles.iter_mut() {
        let x = Vector3::from(p.pos);
        let v1 = spec.velocity(&x);
        let v = spec.velocity(&(x + v1 * (0.5 * dt)));
        let y = rewrap(&spec.container, x + v * dt, &v);
        p.pos = y.into();
    }
}

pub(super) fn rewrap(c: &Container, mut p: Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    match c {
        Container::Box { lower, upper } => {
            for a in 0..3 {
                let l = upper[a] - lower[a];
                p[a] = lower[a] + (p[a] - lower[a]).rem_euclid(l);
            }
            p
        }
        Container::Cylinder { center, radius, height } => {
            p.z = p.z.rem_euclid(*height);
            let d = Vector3::new(p.x - center[0], p.y - center[1], 0.0);
            if d.norm() > *radius {
                let vh = Vector3::new(v.x, v.y, 0.0);
                let e = if vh.norm() > 0.0 { vh.normalize() } else { d.normalize() };
                // Chord through p along e: |d + s e| = R; re-enter at the far end by the excess.
                let b = d.dot(&e);
                let disc = b * b - (d.norm_squared() - radius * radius);
                if disc > 0.0 {
                    let (s1, s2) = (-b - disc.sqrt(), -b + disc.sqrt());
                    p += e * (s1 - s2);
                }
                let d2 = Vector3::new(p.x - center[0], p.y - center[1], 0.0);
                if d2.norm() > *radius {
                    let s = radius / d2.norm();
                    p.x = center[0] + d2.x * s;
                    p.y = center[1] + d2.y * s;
                }
            }
            p
        }
    }
}
