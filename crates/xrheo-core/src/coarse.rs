//! Coarse graining of particle data onto the grid (thesis eqs. 4.2–4.4, after Goldhirsch
//! 2010 and Weinhart et al. 2012): continuum fields from DEM output, to compare with what
//! rheography recovers.
//!
//! With the Lucy kernel `w` of width `l` (unit volume integral) and grain volumes `V_i`:
//! - solid fraction `φ(r) = Σ V_i w(r − r_i)`;
//! - velocity `v(r) = Σ V_i v_i w(r − r_i) / Σ V_i w(r − r_i)`: momentum over mass for
//!   grains of one material (eq. 4.2 weights every grain alike, which is the same for
//!   equal grains);
//! - orientation tensor `⟨n⊗n⟩(r) = Σ V_i n_i⊗n_i w / Σ V_i w` of the grains' long axes
//!   (over the non-spherical grains)
//!   (the 3-D fabric of thesis §5.3.4), its nematic order `S = (3λ_max − 1)/2` (1 when
//!   aligned, 0 when isotropic) and the director (eigenvector of λ_max).
//!
//! Every sum is averaged over the frames added. Each node gathers from the particles of
//! the 27 cells of a cell list (cell side ≥ l) around it; nodes are shared out over rayon's
//! threads, and each writes only its own values, so there are no races and the result does
//! not depend on the thread count.

use crate::error::{Error, Result};
use crate::geom::Grid;
use crate::particle::{Particle, Shape};
use ndarray::{Array3, Array4};
use rayon::prelude::*;

/// The Lucy kernel in 3-D, `w(r) = 105/(16πl³) (1 + 3s)(1 − s)³` with `s = r/l` for `r < l`,
/// 0 beyond (eqs. 4.3–4.4).
///
/// Expanded, `(1 + 3s)(1 − s)³ = 1 − 6s² + 8s³ − 3s⁴`; the thesis prints `+6s²`, which
/// does not vanish at `s = 1` and does not integrate to 1. The tests check both properties.
pub fn lucy(r: f64, l: f64) -> f64 {
    if r >= l {
        return 0.0;
    }
    lucy_norm(l) * lucy_shape(r / l)
}

/// `105/(16πl³)`, the normalisation of eq. 4.3.
fn lucy_norm(l: f64) -> f64 {
    105.0 / (16.0 * std::f64::consts::PI * l * l * l)
}

/// `(1 + 3s)(1 − s)³` for `s = r/l < 1`.
fn lucy_shape(s: f64) -> f64 {
    (1.0 + 3.0 * s) * (1.0 - s).powi(3)
}

/// The thesis' default kernel width: `l = 2d` with `d` the mean volume-equivalent
/// diameter of the grains.
pub fn default_width(particles: &[Particle]) -> f64 {
    let d: f64 = particles.iter().map(|p| (6.0 * p.shape.volume() / std::f64::consts::PI).cbrt()).sum::<f64>()
        / particles.len().max(1) as f64;
    2.0 * d
}

/// Sums over frames at every grid node; [`CoarseAccumulator::finish`] turns them into fields.
pub struct CoarseAccumulator {
    grid: Grid,
    width: f64,
    frames: usize,
    with_velocity: bool,
    /// Per node: Σ V w, Σ V v w (3), Σ V n⊗n w (6: xx, yy, zz, xy, yz, xz) and Σ V w of
    /// the elongated grains alone (spheres have no long axis), summed over frames.
    sums: Vec<[f64; 11]>,
    elongated: bool,
}

/// Coarse-grained fields on the grid's cell centres, `[nx, ny, nz, …]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseField {
    /// The grid.
    pub grid: Grid,
    /// Kernel width l.
    pub width: f64,
    /// Frames averaged.
    pub frames: usize,
    /// Solid fraction φ, `[nx, ny, nz, 1]`.
    pub solid_fraction: Array4<f64>,
    /// Velocity (lab axes, length/s), `[nx, ny, nz, 3]`; NaN where no grain reaches the
    /// node; `None` when the input had no velocities.
    pub velocity: Option<Array4<f64>>,
    /// `⟨n⊗n⟩` of the long axes, `[nx, ny, nz, 6]` (xx, yy, zz, xy, yz, xz, the VTK order);
    /// `None` when every grain is a sphere.
    pub orientation: Option<Array4<f64>>,
    /// Nematic order `S = (3λ_max − 1)/2`, `[nx, ny, nz, 1]`.
    pub order: Option<Array4<f64>>,
    /// Director (unit eigenvector of λ_max), `[nx, ny, nz, 3]`.
    pub director: Option<Array4<f64>>,
}

impl CoarseAccumulator {
    /// An empty accumulator for `grid` with kernel width `width` (length units).
    ///
    /// # Errors
    /// [`Error::Config`] for a bad grid; [`Error::Invalid`] for a non-positive width.
    pub fn new(grid: &Grid, width: f64, with_velocity: bool) -> Result<Self> {
        grid.validate()?;
        if !(width.is_finite() && width > 0.0) {
            return Err(Error::invalid("width", format!("expected a positive kernel width, got {width}")));
        }
        Ok(CoarseAccumulator {
            grid: grid.clone(),
            width,
            frames: 0,
            with_velocity,
            sums: vec![[0.0; 11]; grid.len()],
            elongated: false,
        })
    }

    /// Adds one frame: particles and, when the accumulator was made `with_velocity`,
    /// their velocities (same order).
    ///
    /// # Errors
    /// [`Error::Invalid`] when velocities are missing, of the wrong count, or any
    /// position or velocity is not finite.
    pub fn add(&mut self, particles: &[Particle], velocities: Option<&[[f64; 3]]>) -> Result<()> {
        let frame = self.frames;
        let vel = match (self.with_velocity, velocities) {
            (false, _) => None,
            (true, Some(v)) if v.len() == particles.len() => Some(v),
            (true, v) => {
                return Err(Error::invalid(
                    format!("frame {frame}"),
                    format!(
                        "{} velocities for {} particles: expected one (vx, vy, vz) per particle",
                        v.map_or(0, |v| v.len()),
                        particles.len()
                    ),
                ));
            }
        };
        if let Some(i) = particles.iter().position(|p| p.pos.iter().any(|x| !x.is_finite())) {
            return Err(Error::invalid(format!("frame {frame}"), format!("particle {i} has a non-finite position")));
        }
        if let Some(i) = vel.and_then(|v| v.iter().position(|x| x.iter().any(|c| !c.is_finite()))) {
            return Err(Error::invalid(format!("frame {frame}"), format!("particle {i} has a non-finite velocity")));
        }
        self.elongated |= particles.iter().any(|p| !matches!(p.shape, Shape::Sphere { .. }));
        let cells = CellList::new(particles, self.width);
        // What each grain contributes, once per frame, in cell order (contiguous reads below).
        let packed: Vec<Packed> = cells
            .items
            .iter()
            .map(|&i| {
                let p = &particles[i];
                let nn = (!matches!(p.shape, Shape::Sphere { .. })).then(|| {
                    let n = p.long_axis();
                    [n.x * n.x, n.y * n.y, n.z * n.z, n.x * n.y, n.y * n.z, n.x * n.z]
                });
                Packed { pos: p.pos, volume: p.shape.volume(), velocity: vel.map_or([0.0; 3], |v| v[i]), nn }
            })
            .collect();
        let (g, l) = (&self.grid, self.width);
        let (l2, norm) = (l * l, lucy_norm(l));
        let with_velocity = vel.is_some();
        let [nx, ny, _] = g.cells;
        self.sums.par_chunks_mut(nx * ny).enumerate().for_each(|(k, plane)| {
            for (ij, s) in plane.iter_mut().enumerate() {
                let x = g.center([ij % nx, ij / nx, k]);
                cells.for_near(&[x.x, x.y, x.z], |run| {
                    for p in &packed[run] {
                        let d2 = (p.pos[0] - x.x).powi(2) + (p.pos[1] - x.y).powi(2) + (p.pos[2] - x.z).powi(2);
                        if d2 >= l2 {
                            continue;
                        }
                        let w = norm * lucy_shape(d2.sqrt() / l) * p.volume;
                        s[0] += w;
                        if with_velocity {
                            for c in 0..3 {
                                s[1 + c] += w * p.velocity[c];
                            }
                        }
                        if let Some(nn) = &p.nn {
                            for c in 0..6 {
                                s[4 + c] += w * nn[c];
                            }
                            s[10] += w;
                        }
                    }
                });
            }
        });
        self.frames += 1;
        Ok(())
    }

    /// The frame-averaged fields.
    ///
    /// # Errors
    /// [`Error::Invalid`] when no frame was added.
    pub fn finish(self) -> Result<CoarseField> {
        if self.frames == 0 {
            return Err(Error::invalid("coarse graining", "no frame was added"));
        }
        let [nx, ny, nz] = self.grid.cells;
        let f = self.frames as f64;
        let at = |i: usize, j: usize, k: usize| &self.sums[i + nx * (j + ny * k)];
        let phi = Array4::from_shape_fn((nx, ny, nz, 1), |(i, j, k, _)| at(i, j, k)[0] / f);
        // Nodes that no grain reaches have no velocity or fabric (never a 0/0 written as data).
        let ratio = |i, j, k, c: usize, by: usize| {
            let s = at(i, j, k);
            if s[by] > 0.0 { s[c] / s[by] } else { f64::NAN }
        };
        let velocity =
            self.with_velocity.then(|| Array4::from_shape_fn((nx, ny, nz, 3), |(i, j, k, c)| ratio(i, j, k, 1 + c, 0)));
        let (mut orientation, mut order, mut director) = (None, None, None);
        if self.elongated {
            let nn = Array4::from_shape_fn((nx, ny, nz, 6), |(i, j, k, c)| ratio(i, j, k, 4 + c, 10));
            let mut s = Array4::from_elem((nx, ny, nz, 1), f64::NAN);
            let mut d = Array4::from_elem((nx, ny, nz, 3), f64::NAN);
            for ((i, j, k), _) in Array3::<()>::from_elem((nx, ny, nz), ()).indexed_iter() {
                let t: Vec<f64> = (0..6).map(|c| nn[[i, j, k, c]]).collect();
                if t.iter().any(|v| !v.is_finite()) {
                    continue;
                }
                let m = nalgebra::Matrix3::new(t[0], t[3], t[5], t[3], t[1], t[4], t[5], t[4], t[2]);
                let e = m.symmetric_eigen();
                let top = e.eigenvalues.imax();
                s[[i, j, k, 0]] = (3.0 * e.eigenvalues[top] - 1.0) / 2.0;
                let v = e.eigenvectors.column(top);
                // A director has no sign: make its largest component positive.
                let sign = if v[v.iamax()] < 0.0 { -1.0 } else { 1.0 };
                for c in 0..3 {
                    d[[i, j, k, c]] = sign * v[c];
                }
            }
            (orientation, order, director) = (Some(nn), Some(s), Some(d));
        }
        Ok(CoarseField {
            grid: self.grid,
            width: self.width,
            frames: self.frames,
            solid_fraction: phi,
            velocity,
            orientation,
            order,
            director,
        })
    }
}

/// One grain's contribution: position, volume, velocity and long-axis dyad.
struct Packed {
    pos: [f64; 3],
    volume: f64,
    velocity: [f64; 3],
    nn: Option<[f64; 6]>,
}

/// Particles sorted into cubic cells of side ≥ l (counting sort), for gathering the
/// particles within l of a point from the 27 cells around it.
struct CellList {
    side: f64,
    lo: [f64; 3],
    n: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl CellList {
    fn new(particles: &[Particle], l: f64) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in particles {
            for a in 0..3 {
                lo[a] = lo[a].min(p.pos[a]);
                hi[a] = hi[a].max(p.pos[a]);
            }
        }
        if particles.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        // At most ~2²⁴ cells: widen the cells for sparse, far-flung particles.
        let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        let side = l.max(extent / 256.0);
        let n: [usize; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / side).floor() as usize + 1);
        let key = |p: &Particle| -> usize {
            let c: [usize; 3] = std::array::from_fn(|a| (((p.pos[a] - lo[a]) / side) as usize).min(n[a] - 1));
            c[0] + n[0] * (c[1] + n[1] * c[2])
        };
        let mut start = vec![0usize; n[0] * n[1] * n[2] + 1];
        for p in particles {
            start[key(p) + 1] += 1;
        }
        for i in 1..start.len() {
            start[i] += start[i - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0; particles.len()];
        for (i, p) in particles.iter().enumerate() {
            let k = key(p);
            items[fill[k]] = i;
            fill[k] += 1;
        }
        CellList { side, lo, n, start, items }
    }

    /// Calls `f(range)` with the positions in [`CellList::items`] of the particles in the
    /// 27 cells around `x` (a superset of those within l of it), one contiguous run per row
    /// of cells.
    fn for_near(&self, x: &[f64; 3], mut f: impl FnMut(std::ops::Range<usize>)) {
        let c: [i64; 3] = std::array::from_fn(|a| ((x[a] - self.lo[a]) / self.side).floor() as i64);
        for dz in -1..=1 {
            let z = c[2] + dz;
            if z < 0 || z >= self.n[2] as i64 {
                continue;
            }
            for dy in -1..=1 {
                let y = c[1] + dy;
                if y < 0 || y >= self.n[1] as i64 {
                    continue;
                }
                let row = self.n[0] * (y as usize + self.n[1] * z as usize);
                let (x0, x1) = ((c[0] - 1).max(0), (c[0] + 1).min(self.n[0] as i64 - 1));
                if x0 > x1 {
                    continue;
                }
                f(self.start[row + x0 as usize]..self.start[row + x1 as usize + 1]);
            }
        }
    }
}

/// Coarse grains frames of particles (and velocities) onto `grid` with kernel width
/// `width` (the thesis' `2d` when `None`, from the first frame's grains).
///
/// # Errors
/// As [`CoarseAccumulator::new`], [`CoarseAccumulator::add`] and
/// [`CoarseAccumulator::finish`].
pub fn coarse_grain<'a>(
    grid: &Grid,
    width: Option<f64>,
    frames: impl IntoIterator<Item = (&'a [Particle], Option<&'a [[f64; 3]]>)>,
) -> Result<CoarseField> {
    let mut it = frames.into_iter().peekable();
    let Some(&(first, v)) = it.peek() else { return Err(Error::invalid("coarse graining", "no frame was given")) };
    let mut acc = CoarseAccumulator::new(grid, width.unwrap_or_else(|| default_width(first)), v.is_some())?;
    for (p, v) in it {
        acc.add(p, v)?;
    }
    acc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::{IDENTITY, quaternion_from_axis_angle};
    use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};

    #[test]
    fn lucy_has_unit_integral_and_vanishes_at_its_width() {
        let l = 2.5;
        let m = 20000;
        // ∫ 4πr² w dr by the midpoint rule.
        let integral: f64 = (0..m)
            .map(|i| {
                let r = (i as f64 + 0.5) * l / m as f64;
                4.0 * std::f64::consts::PI * r * r * lucy(r, l) * l / m as f64
            })
            .sum();
        assert!((integral - 1.0).abs() < 1e-8, "{integral}");
        assert!(lucy(l * 0.999_999, l) < 1e-12 && lucy(l, l) == 0.0 && lucy(3.0 * l, l) == 0.0);
        assert!(lucy(0.0, l) > lucy(0.5 * l, l));
    }

    fn lattice(n: usize, spacing: f64, r: f64) -> Vec<Particle> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let jit = |rng: &mut Xoshiro256PlusPlus| rng.random_range(-0.2..0.2) * spacing;
                    v.push(Particle::sphere(
                        [
                            (i as f64 + 0.5) * spacing + jit(&mut rng),
                            (j as f64 + 0.5) * spacing + jit(&mut rng),
                            (k as f64 + 0.5) * spacing + jit(&mut rng),
                        ],
                        r,
                        1.0,
                    ));
                }
            }
        }
        v
    }

    fn random_spheres(n: usize, side: f64, r: f64, seed: u64) -> Vec<Particle> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        (0..n).map(|_| Particle::sphere(std::array::from_fn(|_| rng.random_range(0.0..side)), r, 1.0)).collect()
    }

    #[test]
    fn uniform_packing_solid_fraction_and_mass_conservation() {
        // 27 000 grains of r = 0.4 in a 30³ box: φ = 27 000 · (4/3)π 0.4³ / 30³ = 0.268.
        let ps = lattice(30, 1.0, 0.4);
        let phi0 = 4.0 / 3.0 * std::f64::consts::PI * 0.4f64.powi(3);
        // Mass: a grid reaching l beyond every grain, spacing l/4.
        let l = 1.6;
        let big = Grid { lower: [-2.0; 3], upper: [32.0; 3], cells: [85; 3] };
        let f = coarse_grain(&big, Some(l), [(&ps[..], None)]).unwrap();
        let cell = big.spacing().iter().product::<f64>();
        let mass = f.solid_fraction.sum() * cell;
        let total: f64 = ps.iter().map(|p| p.shape.volume()).sum();
        eprintln!("∫φ dV / Σ V = {:.5}", mass / total);
        assert!((mass / total - 1.0).abs() < 0.005, "∫φ = {mass}, Σ V = {total}");
        // Interior (more than l from the faces), uniform random packings, 4 frames, l = 2d:
        // the mean is right to 2 %; single nodes scatter with the few grains a kernel holds.
        let frames: Vec<Vec<Particle>> = (0..4).map(|s| random_spheres(27_000, 30.0, 0.4, s)).collect();
        let inner = Grid { lower: [3.0; 3], upper: [27.0; 3], cells: [12; 3] };
        let f = coarse_grain(&inner, None, frames.iter().map(|p| (&p[..], None))).unwrap();
        let mean = f.solid_fraction.mean().unwrap();
        let spread = (f.solid_fraction.mapv(|p| (p - mean).powi(2)).mean().unwrap()).sqrt();
        eprintln!("interior φ: mean {mean:.4} (exact {phi0:.4}), node-to-node std {spread:.4}");
        assert!((mean / phi0 - 1.0).abs() < 0.02, "mean solid fraction {mean} vs {phi0}");
        assert!(f.velocity.is_none() && f.orientation.is_none());
    }

    #[test]
    fn rigid_rotation_is_recovered_away_from_walls() {
        // A jittered lattice of 30³ grains (d = 0.8) turning at ω about the box's axis; l = 2d.
        let ps = lattice(30, 1.0, 0.4);
        let (omega, c) = (0.7, 15.0);
        let vel: Vec<[f64; 3]> = ps.iter().map(|p| [-omega * (p.pos[1] - c), omega * (p.pos[0] - c), 0.1]).collect();
        let g = Grid { lower: [1.0, 1.0, 4.0], upper: [29.0, 29.0, 26.0], cells: [28, 28, 11] };
        let f = coarse_grain(&g, None, [(&ps[..], Some(&vel[..]))]).unwrap();
        assert!((f.width - 2.0 * 0.8).abs() < 1e-12);
        let v = f.velocity.unwrap();
        assert!(v.index_axis(ndarray::Axis(3), 2).iter().all(|w| (w - 0.1).abs() < 1e-12));
        // Circumferential averages (the thesis' comparison) within 1 % of ω r for r from
        // 0.3 R to 0.9 R, R = 13 (l inside the faces); single nodes err by ω·|x̄_w − x|.
        let img = crate::field::field_image(&g, vec![("velocity", &v)]);
        let set = crate::profile::ProfileSettings {
            omega: Some(omega),
            bins: 10,
            ..crate::profile::ProfileSettings::about_z([c, c], 13.0)
        };
        let ps = crate::profile::profiles(&img, "velocity", &set, None).unwrap();
        let mut worst: f64 = 0.0;
        for p in &ps {
            for b in p.bins.iter().filter(|b| (0.3..0.9).contains(&b.r_over_r)) {
                worst = worst.max((b.v_theta / (omega * 13.0 * b.r_mean) - 1.0).abs());
            }
            assert!((p.slope_ratio.unwrap() - 1.0).abs() < 0.01, "slope ratio {:?}", p.slope_ratio);
        }
        // Single nodes, for the record: their error is ω·|x̄_w − x|, the kernel-weighted
        // centroid's offset from the node.
        let mut node: f64 = 0.0;
        for ((i, j, k, _), _) in v.indexed_iter().filter(|(ix, _)| ix.3 == 0) {
            let x = g.center([i, j, k]);
            let r = (x.x - c).hypot(x.y - c);
            if (0.3 * 13.0..0.9 * 13.0).contains(&r) {
                let e = (v[[i, j, k, 0]] + omega * (x.y - c)).hypot(v[[i, j, k, 1]] - omega * (x.x - c));
                node = node.max(e / (omega * r));
            }
        }
        eprintln!("rigid rotation: worst circumferential-mean error {worst:.4} of ω r; worst single node {node:.4}");
        assert!(worst < 0.01, "worst relative error {worst}");
    }

    #[test]
    fn aligned_rods_give_order_one_along_their_axis_and_random_ones_little() {
        let mut ps = lattice(16, 1.0, 0.3);
        let q = quaternion_from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        for p in &mut ps {
            p.shape = Shape::ellipsoid(0.45, 0.15, 0.15);
            p.q = q; // body x onto lab y
        }
        let g = Grid { lower: [4.0; 3], upper: [12.0; 3], cells: [4; 3] };
        let f = coarse_grain(&g, Some(2.0), [(&ps[..], None)]).unwrap();
        assert!(f.order.as_ref().unwrap().iter().all(|&s| (s - 1.0).abs() < 1e-9));
        assert!(f.director.as_ref().unwrap().index_axis(ndarray::Axis(3), 1).iter().all(|&d| (d - 1.0).abs() < 1e-9));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        for p in &mut ps {
            let axis = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            p.q = if axis.iter().all(|a: &f64| a.abs() < 1e-9) {
                IDENTITY
            } else {
                quaternion_from_axis_angle(axis, rng.random_range(0.0..std::f64::consts::TAU))
            };
        }
        let f = coarse_grain(&g, Some(3.0), [(&ps[..], None)]).unwrap();
        let mean = f.order.unwrap().mean().unwrap();
        assert!(mean < 0.25, "random rods: mean order {mean}");
    }

    #[test]
    fn frames_average_nodes_without_grains_stay_undetermined_and_bad_input_is_named() {
        let ps = vec![Particle::sphere([0.0; 3], 0.5, 1.0)];
        let g = Grid { lower: [-1.0, -1.0, -1.0], upper: [9.0, 1.0, 1.0], cells: [5, 1, 1] };
        let (v1, v2) = ([[1.0, 0.0, 0.0]], [[3.0, 0.0, 0.0]]);
        let f = coarse_grain(&g, Some(1.5), [(&ps[..], Some(&v1[..])), (&ps[..], Some(&v2[..]))]).unwrap();
        let v = f.velocity.unwrap();
        assert!((v[[0, 0, 0, 0]] - 2.0).abs() < 1e-12 && v[[4, 0, 0, 0]].is_nan());
        assert_eq!(f.frames, 2);
        let mut acc = CoarseAccumulator::new(&g, 1.5, true).unwrap();
        let e = acc.add(&ps, None).unwrap_err().to_string();
        assert!(e.contains("frame 0") && e.contains("0 velocities for 1 particles"), "{e}");
        let bad = vec![Particle::sphere([f64::NAN, 0.0, 0.0], 0.5, 1.0)];
        assert!(acc.add(&bad, Some(&v1[..])).unwrap_err().to_string().contains("non-finite position"));
        assert!(CoarseAccumulator::new(&g, 0.0, false).is_err());
    }
}
