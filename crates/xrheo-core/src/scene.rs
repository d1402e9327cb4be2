//! Synthetic scenes: a random packing of grains in a container, moved frame by frame by
//! prescribed flows, with the truth a reconstruction is judged against.
//!
//! Flows (velocities add):
//! - `antisymmetric`: the thesis' vertical flow `U_z = U_max (r/R) sin(2(θ − φ0))`
//!   (eq. 3.1/3.2, with a rotation φ0 so the 0° and 45° alignments are one parameter);
//! - `rotation`: rigid-body rotation about Z, `(u, v) = ω (−(y − y0), x − x0)`;
//! - `shear`: simple shear `v_flow = rate · (x_gradient − offset)`.
//!
//! Particles leave and re-enter periodically (along Z for the cylinder's height; along
//! their chord for a cylinder wall; modulo the box for a box).

use crate::error::{Error, Result};
use crate::geom::{Axis, Grid, Mask, View};
use crate::particle::{Particle, Quaternion, Shape, quaternion_from_axis_angle, quaternion_mul};
use nalgebra::Vector3;
use ndarray::{Array2, Array4};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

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

/// Spheres standing in for a grain in the overlap test: one for a sphere; a row along
/// the long axis for elongated grains.
fn proxy_spheres(shape: &Shape, pos: &Vector3<f64>, axis: &Vector3<f64>) -> (f64, Vec<Vector3<f64>>) {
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

fn random_quaternion(rng: &mut Xoshiro256PlusPlus) -> Quaternion {
    // Shoemake's uniform random rotation.
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    [a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos()]
}

/// A quaternion turning body x onto `dir` (unit), with a random roll about it.
fn quaternion_onto(dir: &Vector3<f64>, roll: f64) -> Quaternion {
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
fn orient(o: &Orientation, p: &Vector3<f64>, rng: &mut Xoshiro256PlusPlus) -> Quaternion {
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

fn inside_by(c: &Container, p: &Vector3<f64>, m: f64) -> bool {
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

fn rewrap(c: &Container, mut p: Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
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

/// The truth velocity at every cell centre: `[nx, ny, nz, 3]`, NaN outside the mask.
pub fn truth_field(spec: &SceneSpec, grid: &Grid, mask: Option<&Mask>) -> Array4<f64> {
    let [nx, ny, nz] = grid.cells;
    let mut out = Array4::from_elem((nx, ny, nz, 3), f64::NAN);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let c = grid.center([i, j, k]);
                if mask.is_none_or(|m| m.contains(&c)) {
                    let v = spec.velocity(&c);
                    for a in 0..3 {
                        out[[i, j, k, a]] = v[a];
                    }
                }
            }
        }
    }
    out
}

/// The exact in-plane displacement PDF of one interrogation window, on the
/// `(2m+1) × (2m+1)` support of displacements −m…m pixels (rows, columns).
///
/// The material in the window's footprint is sampled uniformly (`lateral`² rays, 200 steps
/// along the beam through the container), each sample's displacement over `lag_time`
/// converted to pixels and spread bilinearly onto the support: the distribution of
/// displacements the radiograph integrates along its beam (thesis Fig. 3.8b "exact PDF").
/// Samples outside the support are dropped; the result sums to 1 (or is all zero when no
/// material is in the window).
pub fn exact_pdf(
    spec: &SceneSpec,
    view: &View,
    center: (f64, f64),
    window: f64,
    m: usize,
    lag_time: f64,
) -> Array2<f64> {
    let n = 2 * m + 1;
    let mut f = Array2::<f64>::zeros((n, n));
    let beam = view.beam_unit();
    let (lo, hi) = spec.container.bounds();
    let depth = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    let mid = Vector3::new(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]));
    let lateral = 24;
    let steps = 200;
    let (cu, ru) = view.in_plane();
    let ps = view.pixel_size;
    for a in 0..lateral {
        for b in 0..lateral {
            let r = center.0 + window * ((a as f64 + 0.5) / lateral as f64 - 0.5);
            let c = center.1 + window * ((b as f64 + 0.5) / lateral as f64 - 0.5);
            let base = view.to_lab(r, c);
            let base = base + beam * (mid - base).dot(&beam);
            for s in 0..steps {
                let t = depth * ((s as f64 + 0.5) / steps as f64 - 0.5);
                let p = base + beam * t;
                if !spec.container.contains(&p) {
                    continue;
                }
                let d = spec.velocity(&p) * lag_time / ps;
                spread(&mut f, d.dot(&ru), d.dot(&cu), 1.0);
            }
        }
    }
    let s = f.sum();
    if s > 0.0 {
        f /= s;
    }
    f
}

/// Adds `weight` at displacement (`dr`, `dc`) pixels to `f` (indexed from −m), split
/// bilinearly between the four nearest support points; what falls outside is dropped.
fn spread(f: &mut Array2<f64>, dr: f64, dc: f64, weight: f64) {
    let (n, m) = (f.nrows(), (f.nrows() / 2) as f64);
    let (dr, dc) = (dr + m, dc + m);
    let (r0, c0) = (dr.floor(), dc.floor());
    let (fr, fc) = (dr - r0, dc - c0);
    for (ir, wr) in [(r0 as isize, 1.0 - fr), (r0 as isize + 1, fr)] {
        for (ic, wc) in [(c0 as isize, 1.0 - fc), (c0 as isize + 1, fc)] {
            if ir >= 0 && ic >= 0 && (ir as usize) < n && (ic as usize) < n {
                f[[ir as usize, ic as usize]] += weight * wr * wc;
            }
        }
    }
}

/// The displacement PDFs of the *grains* that windows hold in the frame pairs a correlation
/// uses: the truth the deconvolution can reach, where [`exact_pdf`] is the continuum truth
/// of the thesis (Fig. 3.8b) that a finite packing only samples.
///
/// The scene is replayed once to each frame `t` of `frames`: the frames whose windows the
/// correlation reads, as [`crate::correlate::window_frames`] gives them (the pairs' first
/// frames, and with symmetric pairs their second frames too; a frame listed twice counts
/// twice). Under `C = A * f` each grain enters a window's f with the weight of its own term
/// in the window's auto-correlation at zero shift, `∫_W p_i(x)² dx` with `p_i` its projected
/// chord (the cross terms between grains are what the model leaves out). A grain's chord is that of the sphere of equal volume,
/// sampled on a 24 × 24 grid over its projected disc; its displacement is its velocity times
/// `lag_time`, at its position in that frame (forward in time for a pair's second frame
/// too: the reversed correlation is flipped back). Each frame's distribution is normalised
/// before the frames are averaged, as the correlations are. Displacements outside the
/// `(2m+1)²` support are dropped; each result sums to 1, or is all zero when no grain
/// touches its window (`window` pixels square around each of `centers`).
///
/// # Errors
/// As [`pack`].
pub fn grain_pdfs(
    spec: &SceneSpec,
    view: &View,
    centers: &[(f64, f64)],
    window: f64,
    m: usize,
    lag_time: f64,
    frames: &[usize],
) -> Result<Vec<Array2<f64>>> {
    Ok(grain_pdfs_from(spec, pack(spec)?, view, centers, window, m, lag_time, frames))
}

/// [`grain_pdfs`] from `particles`, the scene's grains at frame 0 (as [`pack`] gives them):
/// for callers that hold the packing already (packing near the jamming density is the
/// expensive part).
#[allow(clippy::too_many_arguments)]
pub fn grain_pdfs_from(
    spec: &SceneSpec,
    mut particles: Vec<Particle>,
    view: &View,
    centers: &[(f64, f64)],
    window: f64,
    m: usize,
    lag_time: f64,
    frames: &[usize],
) -> Vec<Array2<f64>> {
    const G: usize = 24;
    let n = 2 * m + 1;
    let mut out = vec![Array2::<f64>::zeros((n, n)); centers.len()];
    let (cu, ru) = view.in_plane();
    let ps = view.pixel_size;
    let last = frames.iter().copied().max().unwrap_or(0);
    // Offsets (in radii) and chord² (in radii²) of the disc samples.
    let samples: Vec<(f64, f64, f64)> = (0..G * G)
        .map(|k| {
            let (u, v) = (2.0 * ((k / G) as f64 + 0.5) / G as f64 - 1.0, 2.0 * ((k % G) as f64 + 0.5) / G as f64 - 1.0);
            (u, v, 4.0 * (1.0 - u * u - v * v).max(0.0))
        })
        .filter(|s| s.2 > 0.0)
        .collect();
    let h = 0.5 * window;
    for t in 0..=last {
        if t > 0 {
            advance(spec, &mut particles, spec.dt);
        }
        // A frame listed twice (a pair's second frame that starts another pair) counts twice.
        let times = frames.iter().filter(|&&s| s == t).count();
        if times == 0 {
            continue;
        }
        let mut fs = vec![Array2::<f64>::zeros((n, n)); centers.len()];
        for p in &particles {
            let r = (0.75 * p.shape.volume() / std::f64::consts::PI).cbrt() / ps;
            let x = Vector3::from(p.pos);
            let (pr, pc) = view.to_pixel(&x);
            let d = spec.velocity(&x) * lag_time / ps;
            for (f, &(wr, wc)) in fs.iter_mut().zip(centers) {
                let (dr, dc) = ((pr - wr).abs(), (pc - wc).abs());
                if dr >= h + r || dc >= h + r {
                    continue;
                }
                let all_in = dr + r < h && dc + r < h;
                let weight: f64 = samples
                    .iter()
                    .filter(|(u, v, _)| all_in || ((pr + r * u - wr).abs() < h && (pc + r * v - wc).abs() < h))
                    .map(|s| s.2 * r * r)
                    .sum();
                if weight > 0.0 {
                    spread(f, d.dot(&ru), d.dot(&cu), weight);
                }
            }
        }
        for (o, f) in out.iter_mut().zip(&fs) {
            let s = f.sum();
            if s > 0.0 {
                o.scaled_add(times as f64 / (s * frames.len() as f64), f);
            }
        }
    }
    for o in &mut out {
        let s = o.sum();
        if s > 0.0 {
            *o /= s;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
