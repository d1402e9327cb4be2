//! Detector noise: Poisson counts at a given number of photons per pixel.

use ndarray::{Array2, Axis};
use rayon::prelude::*;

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
