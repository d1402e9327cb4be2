//! Grain shapes and poses: spheres and superquadrics (thesis eq. 5.5) with a unit
//! quaternion orientation (eq. 5.6/5.7).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The shape of a grain in its body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// A sphere of radius `r`.
    Sphere {
        /// Radius.
        r: f64,
    },
    /// The superquadric of eq. 5.5,
    /// `(|x/a|^n2 + |y/b|^n2)^(n1/n2) + |z/c|^n1 = 1`; `n1 = n2 = 2` is an ellipsoid.
    Superquadric {
        /// Half-axis along body x.
        a: f64,
        /// Half-axis along body y.
        b: f64,
        /// Half-axis along body z.
        c: f64,
        /// Blockiness exponent n1 (0.5 … 10).
        n1: f64,
        /// Blockiness exponent n2 (0.5 … 10).
        n2: f64,
    },
}

impl Shape {
    /// An ellipsoid with half-axes a, b, c.
    pub fn ellipsoid(a: f64, b: f64, c: f64) -> Shape {
        Shape::Superquadric { a, b, c, n1: 2.0, n2: 2.0 }
    }
    /// The thesis' jasmine rice (§5.2): an ellipsoid 7.22 × 2.07 × 1.69 mm (full lengths).
    pub fn rice() -> Shape {
        Shape::ellipsoid(7.22 / 2.0, 2.07 / 2.0, 1.69 / 2.0)
    }
    /// The thesis' barley-like grain (§5.2): an ellipsoid 6.94 × 3.62 × 2.66 mm.
    pub fn barley() -> Shape {
        Shape::ellipsoid(6.94 / 2.0, 3.62 / 2.0, 2.66 / 2.0)
    }
    /// The thesis' 3 mm glass beads (§5.2).
    pub fn glass_bead() -> Shape {
        Shape::Sphere { r: 1.5 }
    }
    /// Radius of a sphere that contains the shape about its centre.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Shape::Sphere { r } => r,
            Shape::Superquadric { a, b, c, n1, n2 } => {
                if n1 == 2.0 && n2 == 2.0 {
                    a.max(b).max(c)
                } else {
                    (a * a + b * b + c * c).sqrt()
                }
            }
        }
    }
    /// True for a superquadric with `n1 = n2 = 2` (solved in closed form).
    pub fn is_ellipsoid(&self) -> bool {
        matches!(*self, Shape::Superquadric { n1, n2, .. } if n1 == 2.0 && n2 == 2.0)
    }
    /// Volume (exact for spheres and ellipsoids; by the superquadric beta-function formula otherwise).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Shape::Sphere { r } => 4.0 / 3.0 * PI * r.powi(3),
            Shape::Superquadric { a, b, c, n1, n2 } => {
                // V = 2abc e1 e2 B(e1/2+1, e1) B(e2/2, e2/2) with e1 = 2/n1, e2 = 2/n2 (Jaklič et al. 2000).
                let (e1, e2) = (2.0 / n1, 2.0 / n2);
                2.0 * a * b * c * e1 * e2 * beta(e1 / 2.0 + 1.0, e1) * beta(e2 / 2.0, e2 / 2.0)
            }
        }
    }
    /// Checks positive finite half-axes and exponents in [0.5, 10].
    ///
    /// # Errors
    /// [`crate::Error::Invalid`] naming the bad parameter.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |w: &str, v: f64| {
            crate::Error::invalid(format!("shape {w}"), format!("expected a positive finite value, got {v}"))
        };
        match *self {
            Shape::Sphere { r } => {
                if !(r.is_finite() && r > 0.0) {
                    return Err(bad("r", r));
                }
            }
            Shape::Superquadric { a, b, c, n1, n2 } => {
                for (w, v) in [("a", a), ("b", b), ("c", c)] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(bad(w, v));
                    }
                }
                for (w, v) in [("n1", n1), ("n2", n2)] {
                    if !(0.5..=10.0).contains(&v) {
                        return Err(crate::Error::invalid(
                            format!("shape {w}"),
                            format!("expected a blockiness in [0.5, 10], got {v}"),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos approximation (g = 7, n = 9), accurate to ~1e-15 for x > 0.
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

fn beta(x: f64, y: f64) -> f64 {
    (ln_gamma(x) + ln_gamma(y) - ln_gamma(x + y)).exp()
}

/// A unit quaternion `(q0, q1, q2, q3)` = (w, x, y, z), eq. 5.6.
pub type Quaternion = [f64; 4];

/// The identity orientation.
pub const IDENTITY: Quaternion = [1.0, 0.0, 0.0, 0.0];

/// Rotation matrix of eq. 5.7 (body → lab) of a quaternion; normalised first.
pub fn rotation_matrix(q: &Quaternion) -> Matrix3<f64> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let [q0, q1, q2, q3] = if n > 0.0 { [q[0] / n, q[1] / n, q[2] / n, q[3] / n] } else { IDENTITY };
    Matrix3::new(
        1.0 - 2.0 * (q2 * q2 + q3 * q3),
        2.0 * (q1 * q2 - q0 * q3),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q1 * q2 + q0 * q3),
        1.0 - 2.0 * (q1 * q1 + q3 * q3),
        2.0 * (q2 * q3 - q0 * q1),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q2 * q3 + q0 * q1),
        1.0 - 2.0 * (q1 * q1 + q2 * q2),
    )
}

/// The quaternion of a rotation by `angle` (radians) about the unit `axis`.
pub fn quaternion_from_axis_angle(axis: [f64; 3], angle: f64) -> Quaternion {
    let v = Vector3::from(axis).normalize();
    let (s, c) = (0.5 * angle).sin_cos();
    [c, v.x * s, v.y * s, v.z * s]
}

/// Hamilton product `p ⊗ q` (apply q first, then p).
pub fn quaternion_mul(p: &Quaternion, q: &Quaternion) -> Quaternion {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// One grain: centre, shape, orientation and attenuation per length of solid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Particle {
    /// Centre in lab coordinates.
    pub pos: [f64; 3],
    /// Shape in the body frame.
    pub shape: Shape,
    /// Orientation (body → lab), a unit quaternion.
    pub q: Quaternion,
    /// Linear attenuation coefficient μ (per length unit).
    pub mu: f64,
}

impl Particle {
    /// A sphere at `pos`.
    pub fn sphere(pos: [f64; 3], r: f64, mu: f64) -> Self {
        Particle { pos, shape: Shape::Sphere { r }, q: IDENTITY, mu }
    }
    /// The body's long axis (body x for a superquadric with a ≥ b, c) in lab coordinates.
    pub fn long_axis(&self) -> Vector3<f64> {
        let r = rotation_matrix(&self.q);
        match self.shape {
            Shape::Sphere { .. } => Vector3::x(),
            Shape::Superquadric { a, b, c, .. } => {
                let col = if a >= b && a >= c {
                    0
                } else if b >= c {
                    1
                } else {
                    2
                };
                r.column(col).into_owned()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_matches_axis_angle() {
        let q = quaternion_from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let r = rotation_matrix(&q);
        let x = r * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn superquadric_volume_formula() {
        let e = Shape::ellipsoid(3.0, 2.0, 1.0);
        assert!((e.volume() - 4.0 / 3.0 * std::f64::consts::PI * 6.0).abs() < 1e-9);
        // n -> large tends to the box 8abc.
        let b = Shape::Superquadric { a: 1.0, b: 1.0, c: 1.0, n1: 10.0, n2: 10.0 };
        assert!(b.volume() < 8.0 && b.volume() > 7.0);
    }
}
