//! Stage 1: particles → radiographs, for synthetic scenes and DEM dumps.

use crate::error::Result;
use crate::geom::View;
use crate::particle::Particle;
use crate::project::{ProjectionSettings, radiograph, shot_noise};
use crate::synthetic::{SceneSpec, advance};
use ndarray::Array2;

/// The radiographs of `view` for every frame of a scene, rendered lazily frame by frame
/// from the packing `initial` (so a stack is never held in memory), with shot noise when
/// `projection.photons` is set ([`noise_seed`] per view and frame).
pub fn scene_frames<'a>(
    scene: &'a SceneSpec,
    projection: &'a ProjectionSettings,
    initial: &[Particle],
    view: &'a View,
) -> impl Iterator<Item = Result<Array2<f32>>> + 'a {
    let mut ps = initial.to_vec();
    (0..scene.frames).map(move |t| {
        if t > 0 {
            advance(scene, &mut ps, scene.dt);
        }
        render_frame(&ps, view, projection, scene.seed, t)
    })
}

/// One radiograph of `particles`, frame `t`: [`radiograph`], then [`shot_noise`] when
/// `settings.photons` is set, seeded by [`noise_seed`] from `seed`, the view and `t`.
///
/// # Errors
/// As [`radiograph`].
pub fn render_frame(
    particles: &[Particle],
    view: &View,
    settings: &ProjectionSettings,
    seed: u64,
    t: usize,
) -> Result<Array2<f32>> {
    let mut img = radiograph(particles, view, settings)?;
    if let Some(n) = settings.photons {
        shot_noise(&mut img, settings.i0, n, noise_seed(seed, &view.name, t));
    }
    Ok(img)
}

/// The shot-noise seed of frame `t` of the view named `view` in a scene seeded `seed`:
/// every view and frame draws its own noise, the same on every run (FNV-1a over the three).
pub fn noise_seed(seed: u64, view: &str, t: usize) -> u64 {
    let mut h = 0xCBF2_9CE4_8422_2325u64;
    for b in seed.to_le_bytes().into_iter().chain(view.bytes()).chain((t as u64).to_le_bytes()) {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}
