//! The scene description: container, grains, flows and frames, with the checks and
//! named scenes (chapter 3's antisymmetric flow, the layered shear) the tests and demo use.

use crate::error::{Error, Result};
use crate::geom::{Axis, Mask};
use crate::particle::Shape;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The container the grains are packed in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Container {
    /// A cylinder about Z, axis at `center`, from z = 0 to `height`.
    Cylinder {
        /// Axis position `[x, y]`.
        #[serde(default)]
        center: [f64; 2],
        /// Radius R.
        radius: f64,
        /// Height H.
        height: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Lower corner.
        lower: [f64; 3],
        /// Upper corner.
        upper: [f64; 3],
    },
}

impl Container {
    /// True when `p` is inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        match self {
            Container::Cylinder { center, radius, height } => {
                let (dx, dy) = (p.x - center[0], p.y - center[1]);
                dx * dx + dy * dy <= radius * radius && p.z >= 0.0 && p.z <= *height
            }
            Container::Box { lower, upper } => (0..3).all(|a| p[a] >= lower[a] && p[a] <= upper[a]),
        }
    }
    /// Bounding box `(lower, upper)`.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Container::Cylinder { center, radius, height } => {
                ([center[0] - radius, center[1] - radius, 0.0], [center[0] + radius, center[1] + radius, *height])
            }
            Container::Box { lower, upper } => (*lower, *upper),
        }
    }
    /// The matching material mask.
    pub fn mask(&self) -> Mask {
        match self {
            Container::Cylinder { center, radius, .. } => Mask::Cylinder { center: *center, radius: *radius },
            Container::Box { lower, upper } => Mask::Box { lower: *lower, upper: *upper },
        }
    }
    /// Volume.
    pub fn volume(&self) -> f64 {
        match self {
            Container::Cylinder { radius, height, .. } => std::f64::consts::PI * radius * radius * height,
            Container::Box { lower, upper } => (0..3).map(|a| upper[a] - lower[a]).product(),
        }
    }
}

/// A prescribed velocity field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Flow {
    /// Eq. 3.1 rotated by φ0: `U_z = u_max (r/R) sin(2(θ − φ0))`.
    Antisymmetric {
        /// U_max (length/s).
        u_max: f64,
        /// R, the radius at which |U_z| reaches u_max.
        radius: f64,
        /// φ0 in degrees: 0 puts the antisymmetry lines on the X and Y axes.
        #[serde(default)]
        phi0: f64,
        /// Axis position `[x, y]`.
        #[serde(default)]
        center: [f64; 2],
    },
    /// Rigid-body rotation about Z with angular velocity ω (rad/s, counter-clockwise).
    Rotation {
        /// ω (rad/s).
        omega: f64,
        /// Axis position `[x, y]`.
        #[serde(default)]
        center: [f64; 2],
    },
    /// Simple shear: velocity along `flow` equal to `rate · (coordinate along gradient − offset)`.
    Shear {
        /// Shear rate (1/s).
        rate: f64,
        /// The velocity component's axis.
        flow: Axis,
        /// The axis the velocity varies along.
        gradient: Axis,
        /// Coordinate where the velocity is zero.
        #[serde(default)]
        offset: f64,
    },
    /// A plug sliding past still grains: velocity `speed` along `flow` where the coordinate
    /// along `gradient` exceeds `at`, none below it (a silo's plug against its stagnant
    /// zone, a shear band thinner than a grain). Seen along `gradient`, every window then
    /// holds two velocities through the depth: a PDF of two peaks, the shape that a mean
    /// and a width cannot hold.
    Plug {
        /// The plug's speed (length/s).
        speed: f64,
        /// The velocity component's axis.
        flow: Axis,
        /// The axis across the interface.
        gradient: Axis,
        /// The interface's coordinate along `gradient`.
        #[serde(default)]
        at: f64,
    },
}

impl Flow {
    /// Velocity at `p` (length/s).
    pub fn velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Flow::Antisymmetric { u_max, radius, phi0, center } => {
                let (x, y) = (p.x - center[0], p.y - center[1]);
                let r = x.hypot(y);
                let theta = y.atan2(x);
                Vector3::new(0.0, 0.0, u_max * (r / radius) * (2.0 * (theta - phi0.to_radians())).sin())
            }
            Flow::Rotation { omega, center } => {
                Vector3::new(-omega * (p.y - center[1]), omega * (p.x - center[0]), 0.0)
            }
            Flow::Shear { rate, flow, gradient, offset } => {
                let mut v = Vector3::zeros();
                v[flow.index()] = rate * (p[gradient.index()] - offset);
                v
            }
            Flow::Plug { speed, flow, gradient, at } => {
                let mut v = Vector3::zeros();
                if p[gradient.index()] > at {
                    v[flow.index()] = speed;
                }
                v
            }
        }
    }
}

/// How grains are oriented.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Orientation {
    /// Uniformly random orientations.
    #[default]
    Random,
    /// Long axes in the plane normal to `normal`, at `angle` degrees from the plane's first
    /// axis towards its second (normal X → (Y, Z); Y → (X, Z); Z → (X, Y)), changing by
    /// `gradient` degrees per length along the first axis, with a Gaussian `spread` (degrees).
    Director {
        /// Plane normal.
        normal: Axis,
        /// Angle at coordinate 0 of the first in-plane axis (degrees).
        angle: f64,
        /// Change of angle per length along the first in-plane axis (degrees/length).
        #[serde(default)]
        gradient: f64,
        /// Standard deviation of the angle (degrees).
        #[serde(default)]
        spread: f64,
    },
}

impl Orientation {
    /// The in-plane axes `(first, second)` of a director plane with this normal.
    pub fn plane_axes(normal: Axis) -> (Axis, Axis) {
        match normal {
            Axis::X => (Axis::Y, Axis::Z),
            Axis::Y => (Axis::X, Axis::Z),
            Axis::Z => (Axis::X, Axis::Y),
        }
    }
    /// The prescribed director angle (degrees) at `p`, if any.
    pub fn angle_at(&self, p: &Vector3<f64>) -> Option<f64> {
        match *self {
            Orientation::Random => None,
            Orientation::Director { normal, angle, gradient, .. } => {
                Some(angle + gradient * p[Self::plane_axes(normal).0.index()])
            }
        }
    }
}

/// The grains of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grains {
    /// Number of grains.
    pub count: usize,
    /// Shape (body frame; for superquadrics the long axis is body x, so give a ≥ b, c).
    pub shape: Shape,
    /// Attenuation per length of solid, μ.
    pub mu: f64,
    /// Orientation of non-spherical grains.
    #[serde(default)]
    pub orientation: Orientation,
}

/// A complete synthetic scene: container, grains, flows and time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// RNG seed of the packing.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Number of frames to render.
    pub frames: usize,
    /// Time between frames (s).
    pub dt: f64,
    /// The container.
    pub container: Container,
    /// The grains.
    pub grains: Grains,
    /// Prescribed flows (velocities add).
    #[serde(default)]
    pub flows: Vec<Flow>,
}

fn default_seed() -> u64 {
    1
}

impl SceneSpec {
    /// The thesis' chapter-3 scene (§3.2.1): a cylinder R = 50 mm, H = 100 mm with 5000
    /// grains of 4 mm moving by eq. 3.1 rotated by `phi0` degrees, `dt` = 0.1 s.
    pub fn chapter3(phi0: f64, u_max: f64) -> SceneSpec {
        SceneSpec {
            seed: 1,
            frames: 40,
            dt: 0.1,
            container: Container::Cylinder { center: [0.0, 0.0], radius: 50.0, height: 100.0 },
            grains: Grains { count: 5000, shape: Shape::Sphere { r: 2.0 }, mu: 0.05, orientation: Orientation::Random },
            flows: vec![Flow::Antisymmetric { u_max, radius: 50.0, phi0, center: [0.0, 0.0] }],
        }
    }

    /// The rendered layered-shear case: a box 20 (X, the depth) × 40 × 40 mm of 700 grains of 3 mm,
    /// μ = 0.1 per mm, `dt` = 0.1 s, sheared so that v_y grows linearly with x from 0 at the
    /// front (x = −10) to `px_per_lag` pixels of 1/15 mm per frame at the back. Seen along
    /// +X at 15 px/mm, the grains are 45 px wide and each window column holds ~64 of them.
    pub fn layered_shear(px_per_lag: f64, frames: usize) -> SceneSpec {
        let (ps, dt) = (1.0 / 15.0, 0.1);
        SceneSpec {
            seed: 4,
            frames,
            dt,
            container: Container::Box { lower: [-10.0, -20.0, -20.0], upper: [10.0, 20.0, 20.0] },
            grains: Grains { count: 700, shape: Shape::Sphere { r: 1.5 }, mu: 0.1, orientation: Orientation::Random },
            flows: vec![Flow::Shear {
                rate: px_per_lag * ps / dt / 20.0,
                flow: crate::geom::Axis::Y,
                gradient: crate::geom::Axis::X,
                offset: -10.0,
            }],
        }
    }

    /// A still slab of grains for fabric tests: a box `side × side × 16` mm (thin along Z,
    /// to be seen along Z) filled to the solid fraction `fill` with `shape`, oriented by
    /// `orientation`, μ = 0.3 per mm, 2 frames.
    pub fn slab(shape: Shape, side: f64, fill: f64, orientation: Orientation) -> SceneSpec {
        let container = Container::Box { lower: [0.0; 3], upper: [side, side, 16.0] };
        let count = (fill * container.volume() / shape.volume()).round() as usize;
        SceneSpec {
            seed: 5,
            frames: 2,
            dt: 0.1,
            container,
            grains: Grains { count, shape, mu: 0.3, orientation },
            flows: Vec::new(),
        }
    }

    /// Checks the numbers are in range.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key.
    pub fn validate(&self) -> Result<()> {
        if self.frames < 2 {
            return Err(Error::config("scene.frames", format!("expected at least 2 frames, got {}", self.frames)));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::config("scene.dt", format!("expected a positive time step, got {}", self.dt)));
        }
        self.grains.shape.validate().map_err(|e| Error::config("scene.grains.shape", e.to_string()))?;
        if !(self.grains.mu.is_finite() && self.grains.mu > 0.0) {
            return Err(Error::config("scene.grains.mu", "expected a positive attenuation"));
        }
        self.container.mask().validate().map_err(|e| Error::config("scene.container", e.to_string()))?;
        Ok(())
    }

    /// Velocity of the summed flows at `p`.
    pub fn velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.flows.iter().fold(Vector3::zeros(), |v, f| v + f.velocity(p))
    }

    /// The largest speed over the container (sampled), for normalising errors.
    pub fn max_speed(&self) -> f64 {
        let (lo, hi) = self.container.bounds();
        let mut m = 0.0f64;
        let n = 24;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let p = Vector3::new(
                        lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64,
                        lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64,
                        lo[2] + (hi[2] - lo[2]) * k as f64 / n as f64,
                    );
                    if self.container.contains(&p) {
                        m = m.max(self.velocity(&p).norm());
                    }
                }
            }
        }
        m
    }
}
