//! Forward projection: parallel-beam Beer–Lambert radiographs of particles.
//!
//! `I = I0 · exp(−Σ_p μ_p · chord_p)` (thesis eq. 3.4–3.6 and 4.1) where `chord_p` is the
//! length of the ray inside particle p. The model grows only as a scene needs:
//! spheres get the exact chord `2√(r² − d²)`; ellipsoids (superquadrics with n1 = n2 = 2)
//! a closed-form quadratic; only general superquadrics pay for a 1-D root solve of the
//! inside–outside function (eq. 5.5) along each ray.
//!
//! Output order: row-major `[rows, columns]`, row 0 at the view's first row (the top for
//! `rows = "-Z"`). Each particle touches only the pixels of its projected bounding box; rows
//! are split into bands processed in parallel, each band adding its particles in input
//! order, so the result is deterministic for any thread count.

use crate::error::{Error, Result};
use crate::geom::View;
use crate::particle::{Particle, Shape, rotation_matrix};
use nalgebra::Vector3;
use ndarray::{Array2, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Projection parameters. Every key may be left out of a `[projection]` table: it then
/// takes its [`Default`] value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProjectionSettings {
    /// Source intensity I0 (eq. 3.4); 1 as in the thesis.
    pub i0: f64,
    /// k×k rays per pixel, averaged (anti-aliasing); 1 = one ray through the pixel centre.
    pub supersample: usize,
    /// Photons per pixel of the unattenuated beam, for shot noise on rendered stacks
    /// ([`shot_noise`]); `None` renders noise-free radiographs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photons: Option<f64>,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        ProjectionSettings { i0: 1.0, supersample: 1, photons: None }
    }
}

impl ProjectionSettings {
    /// Checks `i0 > 0`, `1 ≤ supersample ≤ 16` and `photons > 0`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.i0.is_finite() && self.i0 > 0.0) {
            return Err(Error::invalid("i0", format!("expected a positive source intensity, got {}", self.i0)));
        }
        if !(1..=16).contains(&self.supersample) {
            return Err(Error::invalid(
                "supersample",
                format!("expected 1 to 16 rays per pixel side, got {}", self.supersample),
            ));
        }
        if let Some(n) = self.photons
            && !(n.is_finite() && n > 0.0 && n <= MAX_PHOTONS)
        {
            return Err(Error::invalid(
                "photons",
                format!("expected a photon count per pixel in (0, {MAX_PHOTONS:e}], got {n}"),
            ));
        }
        Ok(())
    }
}

/// Largest `photons` accepted: the Poisson sampler's own limit is far above, and beyond this
/// shot noise is below the f32 radiograph's rounding anyway.
pub const MAX_PHOTONS: f64 = 1e12;

/// Photon shot noise on a radiograph, in place: each pixel of intensity `I` becomes
/// `I0 · max(k, 1) / N` with `k ~ Poisson(N · I / I0)` and `N = photons`.
///
/// Why: a detector counts photons, so a pixel that receives a fraction `T = I/I0` of the
/// beam reads `N T` on average with variance `N T` (relative noise `1/√(N T)`), independent
/// from pixel to pixel and from frame to frame. This is the noise the correlation's
/// pixel-noise spike removal targets ([`crate::correlate::pixel_noise_spike`]), and what a
/// noise sweep on rendered scenes needs. A count of 0 is read as 1, so that the log of
/// every pixel exists (the normaliser rejects zero intensities, as it should for measured
/// data). Deterministic: row `r` draws from its own generator seeded with `seed` and `r`,
/// so the result does not depend on the thread count.
pub fn shot_noise(image: &mut Array2<f32>, i0: f64, photons: f64, seed: u64) {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    image.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(r, mut row)| {
        let mut rng =
            rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        for v in row.iter_mut() {
            let lambda = photons * (*v as f64 / i0).max(0.0);
            let k = rand_distr::Poisson::new(lambda).map_or(0.0, |p| p.sample(&mut rng));
            *v = (i0 * k.max(1.0) / photons) as f32;
        }
    });
}

/// How a particle's chord is evaluated at an in-plane offset (du, dv) from its centre,
/// in length units along the view's (columns, rows) directions.
enum Chord {
    /// `2√(r² − du² − dv²)`.
    Sphere { r2: f64 },
    /// `2√(A − Q(du, dv)) / A`, Q a quadratic form: the ellipsoid's exact chord.
    Ellipsoid { a: f64, qcc: f64, qcr: f64, qrr: f64 },
    /// Root solve in the body frame.
    General { col_b: Vector3<f64>, row_b: Vector3<f64>, dir_b: Vector3<f64>, half: [f64; 3], n1: f64, n2: f64 },
}

impl Chord {
    #[inline]
    fn eval(&self, du: f64, dv: f64) -> f64 {
        match *self {
            Chord::Sphere { r2 } => {
                let s = r2 - du * du - dv * dv;
                if s > 0.0 { 2.0 * s.sqrt() } else { 0.0 }
            }
            Chord::Ellipsoid { a, qcc, qcr, qrr } => {
                let s = a - (qcc * du * du + 2.0 * qcr * du * dv + qrr * dv * dv);
                if s > 0.0 { 2.0 * s.sqrt() / a } else { 0.0 }
            }
            Chord::General { col_b, row_b, dir_b, half, n1, n2 } => {
                superquadric_chord(col_b * du + row_b * dv, dir_b, half, n1, n2)
            }
        }
    }

    /// The offsets `du` at which a ray at row offset `dv` crosses the grain, exactly, for
    /// the closed forms (so a row touches only the pixels the grain covers); `None` for
    /// the general superquadric (its bounding box is used) and `Some(None)` for a row that
    /// misses.
    fn row_span(&self, dv: f64) -> Option<Option<(f64, f64)>> {
        match *self {
            Chord::Sphere { r2 } => {
                let s = r2 - dv * dv;
                Some((s > 0.0).then(|| (-s.sqrt(), s.sqrt())))
            }
            Chord::Ellipsoid { a, qcc, qcr, qrr } => {
                // qcc du² + 2 qcr dv du + (qrr dv² − a) < 0 between the roots.
                let b = qcr * dv;
                let disc = b * b - qcc * (qrr * dv * dv - a);
                Some((disc > 0.0 && qcc > 0.0).then(|| ((-b - disc.sqrt()) / qcc, (-b + disc.sqrt()) / qcc)))
            }
            Chord::General { .. } => None,
        }
    }
}

/// One particle prepared for a view: its centre in pixel coordinates, its pixel box and
/// its chord evaluator.
struct Footprint {
    rc: f64,
    cc: f64,
    rows: (isize, isize),
    cols: (isize, isize),
    mu: f64,
    chord: Chord,
}

fn footprint(p: &Particle, view: &View) -> Footprint {
    let centre = Vector3::from(p.pos);
    let (rc, cc) = view.to_pixel(&centre);
    let (cu, ru) = view.in_plane();
    let beam = view.beam_unit();
    let (chord, ext_c, ext_r) = match p.shape {
        Shape::Sphere { r } => (Chord::Sphere { r2: r * r }, r, r),
        Shape::Superquadric { a, b, c, n1, n2 } => {
            let rt = rotation_matrix(&p.q).transpose();
            let s = Vector3::new(1.0 / a, 1.0 / b, 1.0 / c);
            if n1 == 2.0 && n2 == 2.0 {
                let (c2, r2, d2) =
                    ((rt * cu).component_mul(&s), (rt * ru).component_mul(&s), (rt * beam).component_mul(&s));
                let aa = d2.norm_squared();
                let (cd, rd) = (c2.dot(&d2), r2.dot(&d2));
                let qcc = aa * c2.norm_squared() - cd * cd;
                let qcr = aa * c2.dot(&r2) - cd * rd;
                let qrr = aa * r2.norm_squared() - rd * rd;
                let det = (qcc * qrr - qcr * qcr).max(1e-300);
                let (ec, er) = ((aa * qrr / det).sqrt(), (aa * qcc / det).sqrt());
                (Chord::Ellipsoid { a: aa, qcc, qcr, qrr }, ec, er)
            } else {
                // The body box's corners bound the projection.
                let r = rotation_matrix(&p.q);
                let (mut ec, mut er) = (0.0f64, 0.0f64);
                for k in 0..8 {
                    let corner = r * Vector3::new(
                        if k & 1 == 0 { a } else { -a },
                        if k & 2 == 0 { b } else { -b },
                        if k & 4 == 0 { c } else { -c },
                    );
                    ec = ec.max(corner.dot(&cu).abs());
                    er = er.max(corner.dot(&ru).abs());
                }
                (Chord::General { col_b: rt * cu, row_b: rt * ru, dir_b: rt * beam, half: [a, b, c], n1, n2 }, ec, er)
            }
        }
    };
    let ps = view.pixel_size;
    let span =
        |centre: f64, ext: f64| ((centre - ext / ps - 0.5).floor() as isize, (centre + ext / ps + 0.5).ceil() as isize);
    Footprint { rc, cc, rows: span(rc, ext_r), cols: span(cc, ext_c), mu: p.mu, chord }
}

/// Exact chord of the ray `x = origin + t·dir` through a particle (any shape), in length
/// units. `dir` need not be normalised. This is the reference the image path uses.
pub fn chord(p: &Particle, origin: [f64; 3], dir: [f64; 3]) -> f64 {
    let d = Vector3::from(dir).normalize();
    let o = Vector3::from(origin) - Vector3::from(p.pos);
    // Move the origin to the ray's closest point to the centre: the chord is unchanged.
    let o = o - d * o.dot(&d);
    match p.shape {
        Shape::Sphere { r } => {
            let s = r * r - o.norm_squared();
            if s > 0.0 { 2.0 * s.sqrt() } else { 0.0 }
        }
        Shape::Superquadric { a, b, c, n1, n2 } => {
            let rt = rotation_matrix(&p.q).transpose();
            let (ob, db) = (rt * o, rt * d);
            if n1 == 2.0 && n2 == 2.0 {
                let s = Vector3::new(1.0 / a, 1.0 / b, 1.0 / c);
                let (o2, d2) = (ob.component_mul(&s), db.component_mul(&s));
                let (aa, bb, cc) = (d2.norm_squared(), o2.dot(&d2), o2.norm_squared() - 1.0);
                let disc = bb * bb - aa * cc;
                if disc > 0.0 { 2.0 * disc.sqrt() / aa } else { 0.0 }
            } else {
                superquadric_chord(ob, db, [a, b, c], n1, n2)
            }
        }
    }
}

/// Inside–outside function of eq. 5.5 and its gradient, in the body frame.
#[inline]
fn sq_f(x: &Vector3<f64>, h: [f64; 3], n1: f64, n2: f64) -> (f64, Vector3<f64>) {
    let (ax, ay, az) = ((x.x / h[0]).abs(), (x.y / h[1]).abs(), (x.z / h[2]).abs());
    let (px, py) = (ax.powf(n2), ay.powf(n2));
    let s = px + py;
    let t = if s > 0.0 { s.powf(n1 / n2) } else { 0.0 };
    let pz = az.powf(n1);
    let f = t + pz - 1.0;
    let g_s = if s > 0.0 { n1 * s.powf(n1 / n2 - 1.0) } else { 0.0 };
    let gx = if ax > 0.0 { g_s * ax.powf(n2 - 1.0) * x.x.signum() / h[0] } else { 0.0 };
    let gy = if ay > 0.0 { g_s * ay.powf(n2 - 1.0) * x.y.signum() / h[1] } else { 0.0 };
    let gz = if az > 0.0 { n1 * az.powf(n1 - 1.0) * x.z.signum() / h[2] } else { 0.0 };
    (f, Vector3::new(gx, gy, gz))
}

/// Chord of the ray `o + t·d` (|d| = 1, body frame) through the superquadric.
///
/// The ray is clipped to the bounding box |x| ≤ a, |y| ≤ b, |z| ≤ c (slab test), the
/// inside–outside function sampled at 24 points (bracketing every crossing even for the
/// non-convex n < 1 shapes), its smallest sample refined by golden-section search for
/// grazing rays, and each bracketed crossing solved by Newton's method safeguarded by
/// bisection to 1e-13 of the box size. The chord is the total length where f < 0.
fn superquadric_chord(o: Vector3<f64>, d: Vector3<f64>, h: [f64; 3], n1: f64, n2: f64) -> f64 {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-300 {
            if o[k].abs() > h[k] {
                return 0.0;
            }
        } else {
            let (a, b) = ((-h[k] - o[k]) / d[k], (h[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    if t1 <= t0 {
        return 0.0;
    }
    let g = |t: f64| {
        let (f, grad) = sq_f(&(o + d * t), h, n1, n2);
        (f, grad.dot(&d))
    };
    const M: usize = 24;
    let dt = (t1 - t0) / M as f64;
    let mut ts = [0.0; M + 1];
    let mut fs = [0.0; M + 1];
    for i in 0..=M {
        ts[i] = t0 + dt * i as f64;
        fs[i] = g(ts[i]).0;
    }
    // A grazing ray may dip inside between two samples: refine around the lowest sample.
    if fs.iter().all(|&f| f >= 0.0) {
        let i = (0..=M).min_by(|&a, &b| fs[a].total_cmp(&fs[b])).unwrap_or(0);
        let (mut lo, mut hi) = (ts[i.saturating_sub(1)], ts[(i + 1).min(M)]);
        let phi = 0.618_033_988_749_895;
        for _ in 0..40 {
            let (m1, m2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
            if g(m1).0 < g(m2).0 { hi = m2 } else { lo = m1 }
        }
        let tm = 0.5 * (lo + hi);
        if g(tm).0 >= 0.0 {
            return 0.0;
        }
        return root(&g, ts[i.saturating_sub(1)].min(tm), tm)
            .map_or(0.0, |a| root(&g, tm, ts[(i + 1).min(M)].max(tm)).map_or(0.0, |b| b - a));
    }
    let mut total = 0.0;
    let mut entry = if fs[0] < 0.0 { Some(ts[0]) } else { None };
    for i in 0..M {
        if (fs[i] < 0.0) != (fs[i + 1] < 0.0) {
            let r = root(&g, ts[i], ts[i + 1]).unwrap_or(0.5 * (ts[i] + ts[i + 1]));
            match entry.take() {
                Some(e) => total += r - e,
                None => entry = Some(r),
            }
        }
    }
    if let Some(e) = entry {
        total += ts[M] - e;
    }
    total
}

/// The crossing of g in [lo, hi] (g(lo), g(hi) of opposite sign; `g` returns the value
/// and its derivative along the ray): Newton steps kept inside the shrinking bracket,
/// bisection when a step would leave it.
fn root(g: &impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64) -> Option<f64> {
    let lo_negative = g(lo).0 < 0.0;
    if lo_negative == (g(hi).0 < 0.0) {
        return None;
    }
    let tol = 1e-13 * (hi - lo).abs().max(1e-300);
    let mut t = 0.5 * (lo + hi);
    for _ in 0..100 {
        let (f, df) = g(t);
        if f == 0.0 {
            return Some(t);
        }
        if (f < 0.0) == lo_negative {
            lo = t
        } else {
            hi = t
        }
        if hi - lo < tol {
            break;
        }
        let newton = t - f / df;
        t = if newton.is_finite() && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
    }
    Some(0.5 * (lo + hi))
}

/// `⌊x⌋` for pixel coordinates (|x| ≪ 2⁵²), by an inlined cast: `f64::floor` is a libm
/// call on the baseline x86-64 target, and this runs once per grain row.
#[inline]
fn floor_i(x: f64) -> isize {
    let i = x as isize;
    if (i as f64) > x { i - 1 } else { i }
}

/// `⌈x⌉` for pixel coordinates, as [`floor_i`].
#[inline]
fn ceil_i(x: f64) -> isize {
    -floor_i(-x)
}

/// Σ μ·chord per pixel: the line integral of attenuation, `−ln(I/I0)` (eq. 3.6).
///
/// # Errors
/// [`Error::Config`] for an invalid view, [`Error::Invalid`] for a bad particle or setting.
pub fn attenuation(particles: &[Particle], view: &View, settings: &ProjectionSettings) -> Result<Array2<f64>> {
    project::<f64>(particles, view, settings, |_| {})
}

/// The pixel type of the band loop: f64 for [`attenuation`] (chords exact to rounding), f32
/// for [`radiograph`], whose output is f32: half the memory traffic and twice the vector
/// width in the sphere rows. In f32, `r² − dv² − du²` loses ~1e-7·r² to rounding, a chord
/// error of ~1e-7·r²/chord: 1e-5 px for a 14 px grain, one pixel in from its edge.
trait Pixel: Copy + Send + Sync + std::ops::AddAssign {
    const ZERO: Self;
    fn of(v: f64) -> Self;
    /// Adds `w·√max(0, base − du²)` with `du = du0 + j·ps` to `l[j]`: one row of a sphere,
    /// branch-free so that it vectorises.
    fn sphere_row(l: &mut [Self], base: f64, du0: f64, ps: f64, w: f64);
}

impl Pixel for f64 {
    const ZERO: f64 = 0.0;
    fn of(v: f64) -> f64 {
        v
    }
    fn sphere_row(l: &mut [f64], base: f64, du0: f64, ps: f64, w: f64) {
        for (j, px) in l.iter_mut().enumerate() {
            let du = du0 + j as f64 * ps;
            *px += w * (base - du * du).max(0.0).sqrt();
        }
    }
}

/// Pixels per chunk of a sphere row (two SSE registers of f32).
const LANES: isize = 8;

impl Pixel for f32 {
    const ZERO: f32 = 0.0;
    fn of(v: f64) -> f32 {
        v as f32
    }
    fn sphere_row(l: &mut [f32], base: f64, du0: f64, ps: f64, w: f64) {
        let (base, du0, ps, w) = (base as f32, du0 as f32, ps as f32, w as f32);
        let whole = l.len() / LANES as usize * LANES as usize;
        let mut chunks = l.chunks_exact_mut(LANES as usize);
        for (k, ch) in (&mut chunks).enumerate() {
            let d0 = du0 + (k * LANES as usize) as f32 * ps;
            for (t, px) in ch.iter_mut().enumerate() {
                let du = d0 + t as f32 * ps;
                *px += w * (base - du * du).max(0.0).sqrt();
            }
        }
        let d0 = du0 + whole as f32 * ps;
        for (t, px) in chunks.into_remainder().iter_mut().enumerate() {
            let du = d0 + t as f32 * ps;
            *px += w * (base - du * du).max(0.0).sqrt();
        }
    }
}

/// The band loop behind [`attenuation`] and [`radiograph`]: Σ μ·chord in bands of rows
/// (rayon), then `finish` on each band while it is still in cache.
fn project<P: Pixel>(
    particles: &[Particle],
    view: &View,
    settings: &ProjectionSettings,
    finish: impl Fn(&mut ndarray::ArrayViewMut2<P>) + Sync,
) -> Result<Array2<P>> {
    view.validate()?;
    settings.validate()?;
    for (i, p) in particles.iter().enumerate() {
        p.shape.validate().map_err(|e| Error::invalid(format!("particle {i}"), e.to_string()))?;
        if !p.mu.is_finite() || p.mu < 0.0 || !p.pos.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(format!("particle {i}"), "expected a finite position and attenuation μ ≥ 0"));
        }
    }
    let [nr, nc] = view.size;
    // Rows per parallel band; 32 ran faster than 16 and 64 in the `project` bench.
    const BAND: usize = 32;
    let nbands = nr.div_ceil(BAND);
    let feet: Vec<Footprint> = particles.par_iter().map(|p| footprint(p, view)).collect();
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nbands];
    for (i, f) in feet.iter().enumerate() {
        let (r0, r1) = (f.rows.0.max(0), f.rows.1.min(nr as isize - 1));
        if r1 < r0 || f.cols.1 < 0 || f.cols.0 >= nc as isize {
            continue;
        }
        for bin in bins.iter_mut().take(r1 as usize / BAND + 1).skip(r0 as usize / BAND) {
            bin.push(i as u32);
        }
    }
    let k = settings.supersample;
    let offsets: Vec<f64> = (0..k).map(|s| (s as f64 + 0.5) / k as f64 - 0.5).collect();
    let weight = 1.0 / (k * k) as f64;
    let ps = view.pixel_size;
    let inv_ps = 1.0 / ps;
    let mut img = Array2::<P>::from_elem((nr, nc), P::ZERO);
    img.axis_chunks_iter_mut(Axis(0), BAND).into_par_iter().zip(bins.par_iter()).enumerate().for_each(
        |(b, (mut band, bin))| {
            let row0 = (b * BAND) as isize;
            let nrow = band.nrows() as isize;
            for &i in bin {
                let f = &feet[i as usize];
                let (r0, r1) = (f.rows.0.max(row0), f.rows.1.min(row0 + nrow - 1));
                let (c0, c1) = (f.cols.0.max(0), f.cols.1.min(nc as isize - 1));
                if let (1, Chord::Sphere { r2 }, Some(px)) = (k, &f.chord, band.as_slice_mut()) {
                    // The common case in its own loop: per row only the half-width and two
                    // roundings (the band is one contiguous slice, no views, no dispatch).
                    let w = 2.0 * f.mu;
                    for r in r0..=r1 {
                        let dv = (r as f64 - f.rc) * ps;
                        let h2 = r2 - dv * dv;
                        if h2 <= 0.0 {
                            continue;
                        }
                        let half = h2.sqrt() * inv_ps;
                        let (a, b) = (ceil_i(f.cc - half).max(c0), floor_i(f.cc + half).min(c1));
                        if a <= b {
                            // Round the span up to whole chunks of `LANES` (within the image):
                            // the extra pixels add exactly 0, and the row has no scalar tail.
                            let b = (a + ((b - a + LANES) / LANES) * LANES - 1).min(c1);
                            let start = (r - row0) as usize * nc;
                            let row = &mut px[start + a as usize..=start + b as usize];
                            P::sphere_row(row, h2, (a as f64 - f.cc) * ps, ps, w);
                        }
                    }
                    continue;
                }
                for r in r0..=r1 {
                    let mut line = band.row_mut((r - row0) as usize);
                    if k == 1 {
                        // One ray per pixel centre: no sub-sample loops, and only the
                        // columns inside the grain's exact row span.
                        let dv = (r as f64 - f.rc) * ps;
                        let (a, b) = match f.chord.row_span(dv) {
                            Some(None) => continue,
                            Some(Some((lo, hi))) => (ceil_i(f.cc + lo / ps).max(c0), floor_i(f.cc + hi / ps).min(c1)),
                            None => (c0, c1),
                        };
                        if a > b {
                            continue;
                        }
                        for c in a..=b {
                            line[c as usize] += P::of(f.mu * f.chord.eval((c as f64 - f.cc) * ps, dv));
                        }
                        continue;
                    }
                    for c in c0..=c1 {
                        let mut sum = 0.0;
                        for &orow in &offsets {
                            let dv = (r as f64 + orow - f.rc) * ps;
                            for &ocol in &offsets {
                                sum += f.chord.eval((c as f64 + ocol - f.cc) * ps, dv);
                            }
                        }
                        line[c as usize] += P::of(f.mu * sum * weight);
                    }
                }
            }
            finish(&mut band);
        },
    );
    Ok(img)
}

/// The radiograph `I = I0·exp(−Σ μ·chord)` of `particles` on `view` (eq. 3.6), as f32.
///
/// # Errors
/// As [`attenuation`].
///
/// # Example
/// ```
/// use xrheo_core::{geom::View, particle::Particle, project::{radiograph, ProjectionSettings}};
/// let view: View = toml::from_str(r#"
///     name = "x"
///     beam = "+X"
///     columns = "+Y"
///     rows = "-Z"
///     pixel_size = 0.1
///     origin = [-1.0, 1.0]
///     size = [21, 21]
/// "#).unwrap();
/// let img = radiograph(&[Particle::sphere([0.0, 0.0, 0.0], 0.5, 1.0)], &view, &Default::default()).unwrap();
/// // The central ray crosses the full diameter: I = exp(-1.0).
/// approx::assert_abs_diff_eq!(img[[10, 10]] as f64, (-1.0f64).exp(), epsilon = 1e-6);
/// ```
pub fn radiograph(particles: &[Particle], view: &View, settings: &ProjectionSettings) -> Result<Array2<f32>> {
    // The output is f32, so the sums and the exponential are taken in f32 too (relative
    // error ~1e-7 of the attenuation), each band while it is in cache.
    let i0 = settings.i0 as f32;
    project::<f32>(particles, view, settings, |band| band.mapv_inplace(|v| i0 * exp_neg(v)))
}

/// `e^(−v)` for `v ≥ 0` in f32, branch-free so that a band vectorises (libm's `expf` is a
/// call per pixel). `e^(−v) = 2^n·e^r` with `n = round(−v/ln 2)` (by the 1.5·2²³ trick, no
/// SSE4.1 rounding needed), `r` from a two-part ln 2 (Cody–Waite), and `e^r` by its degree-6
/// Taylor polynomial on |r| ≤ ln 2 / 2 (truncation ≤ 1.2e-7). From v = 87 (e^−87 = 1.6e-38,
/// the f32 normal range's end) it returns 0.
/// Tested against f64 `exp` to 3e-7 relative.
fn exp_neg(v: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const ROUND: f32 = 12_582_912.0;
    let x = (-v).max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    // n as an integer from t's low mantissa bits (t = 1.5·2²³ + n): integer lanes, where
    // `n as i32` would be a saturating scalar conversion.
    let ni = (t.to_bits() as i32).wrapping_sub(0x4B40_0000);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let scale = f32::from_bits((ni.wrapping_add(127) as u32) << 23);
    if v < 87.0 { p * scale } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::{Particle, quaternion_from_axis_angle};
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
}
