//! The band loop that adds each particle's μ·chord to the pixels of its projected bounding box, in f64 or vectorised f32.

use super::ProjectionSettings;
use super::chord::{Chord, Footprint, chord, footprint};
use crate::error::{Error, Result};
use crate::geom::View;
use crate::particle::Particle;
use ndarray::{Array2, Axis};
use rayon::prelude::*;

/// `⌊x⌋` for pixel coordinates (|x| ≪ 2⁵²), by an inlined cast: `f64::floor` is a libm
/// call on the baseline x86-64 target, and this runs once per grain row.
#[inline]
pub(super) fn floor_i(x: f64) -> isize {
    let i = x as isize;
    if (i as f64) > x { i - 1 } else { i }
}

/// `⌈x⌉` for pixel coordinates, as [`floor_i`].
#[inline]
pub(super) fn ceil_i(x: f64) -> isize {
    -floor_i(-x)
}

/// The pixel type of the band loop: f64 for [`attenuation`] (chords exact to rounding), f32
/// for [`radiograph`], whose output is f32: half the memory traffic and twice the vector
/// width in the sphere rows. In f32, `r² − dv² − du²` loses ~1e-7·r² to rounding, a chord
/// error of ~1e-7·r²/chord: 1e-5 px for a 14 px grain, one pixel in from its edge.
pub(super) trait Pixel: Copy + Send + Sync + std::ops::AddAssign {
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
pub(super) const LANES: isize = 8;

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
pub(super) fn project<P: Pixel>(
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
    let cone = view.point_source().is_some();
    let mut img = Array2::<P>::from_elem((nr, nc), P::ZERO);
    img.axis_chunks_iter_mut(Axis(0), BAND).into_par_iter().zip(bins.par_iter()).enumerate().for_each(
        |(b, (mut band, bin))| {
            let row0 = (b * BAND) as isize;
            let nrow = band.nrows() as isize;
            for &i in bin {
                let f = &feet[i as usize];
                let (r0, r1) = (f.rows.0.max(row0), f.rows.1.min(row0 + nrow - 1));
                let (c0, c1) = (f.cols.0.max(0), f.cols.1.min(nc as isize - 1));
                if cone {
                    // Rays from the point source: each (sub-)pixel's own ray, its chord
                    // exact for every shape ([`chord`]).
                    let p = &particles[i as usize];
                    for r in r0..=r1 {
                        let mut line = band.row_mut((r - row0) as usize);
                        for c in c0..=c1 {
                            let mut sum = 0.0;
                            for &orow in &offsets {
                                for &ocol in &offsets {
                                    let (o, d) = view.ray(r as f64 + orow, c as f64 + ocol);
                                    sum += chord(p, o.into(), d.into());
                                }
                            }
                            line[c as usize] += P::of(f.mu * sum * weight);
                        }
                    }
                    continue;
                }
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

/// `e^(−v)` for `v ≥ 0` in f32, branch-free so that a band vectorises (libm's `expf` is a
/// call per pixel). `e^(−v) = 2^n·e^r` with `n = round(−v/ln 2)` (by the 1.5·2²³ trick, no
/// SSE4.1 rounding needed), `r` from a two-part ln 2 (Cody–Waite), and `e^r` by its degree-6
/// Taylor polynomial on |r| ≤ ln 2 / 2 (truncation ≤ 1.2e-7). From v = 87 (e^−87 = 1.6e-38,
/// the f32 normal range's end) it returns 0.
/// Tested against f64 `exp` to 3e-7 relative.
pub(super) fn exp_neg(v: f32) -> f32 {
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
