//! Chord lengths of a ray through a particle: spheres and ellipsoids in closed form, superquadrics by a bracketed root solve of eq. 5.5.

use crate::geom::View;
use crate::particle::{Particle, Shape, rotation_matrix};
use nalgebra::Vector3;

/// How a particle's chord is evaluated at an in-plane offset (du, dv) from its centre,
/// in length units along the view's (columns, rows) directions.
pub(super) enum Chord {
    /// `2√(r² − du² − dv²)`.
    Sphere { r2: f64 },
    /// `2√(A − Q(du, dv)) / A`, Q a quadratic form: the ellipsoid's exact chord.
    Ellipsoid { a: f64, qcc: f64, qcr: f64, qrr: f64 },
    /// Root solve in the body frame.
    General { col_b: Vector3<f64>, row_b: Vector3<f64>, dir_b: Vector3<f64>, half: [f64; 3], n1: f64, n2: f64 },
}

impl Chord {
    #[inline]
    pub(super) fn eval(&self, du: f64, dv: f64) -> f64 {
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
    pub(super) fn row_span(&self, dv: f64) -> Option<Option<(f64, f64)>> {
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
pub(super) struct Footprint {
    pub(super) rc: f64,
    pub(super) cc: f64,
    pub(super) rows: (isize, isize),
    pub(super) cols: (isize, isize),
    pub(super) mu: f64,
    pub(super) chord: Chord,
}

pub(super) fn footprint(p: &Particle, view: &View) -> Footprint {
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
    match view.point_source() {
        None => Footprint { rc, cc, rows: span(rc, ext_r), cols: span(cc, ext_c), mu: p.mu, chord },
        Some(src) => {
            // The grain's bounding sphere (radius R) seen from the source at distance L
            // fills a cone of half-angle α = asin(R/L); at θ off the central ray its image
            // in the centre plane reaches at most s·(tan(θ + α) − tan θ) from the image of
            // its centre, which bounds the box both ways.
            let radius = p.shape.bounding_radius();
            let rel = centre - src.source;
            let (depth, l) = (rel.dot(&beam), rel.norm());
            let theta = ((l * l - depth * depth).max(0.0).sqrt()).atan2(depth);
            let alpha = if radius < l { (radius / l).asin() } else { std::f64::consts::FRAC_PI_2 };
            let ext = if theta + alpha < 0.49 * std::f64::consts::PI {
                src.distance * ((theta + alpha).tan() - theta.tan())
            } else {
                // Reaches the horizon of the centre plane: the whole image.
                f64::INFINITY
            };
            let (rc, cc) = view.project_point(&centre);
            let span = |centre: f64| {
                let half = (ext / ps + 1.0).min(1e9);
                ((centre - half).floor() as isize, (centre + half).ceil() as isize)
            };
            Footprint { rc, cc, rows: span(rc), cols: span(cc), mu: p.mu, chord }
        }
    }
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
pub(super) fn sq_f(x: &Vector3<f64>, h: [f64; 3], n1: f64, n2: f64) -> (f64, Vector3<f64>) {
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
pub(super) fn superquadric_chord(o: Vector3<f64>, d: Vector3<f64>, h: [f64; 3], n1: f64, n2: f64) -> f64 {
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
pub(super) fn root(g: &impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64) -> Option<f64> {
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
