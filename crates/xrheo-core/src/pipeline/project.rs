//! Stage 1: particles → radiographs, for synthetic scenes and DEM dumps.

use crate::error::{Error, Result};
use crate::field::{DataArray, ImageData};
use crate::geom::View;
use crate::io::config::SceneFile;
use crate::particle::Particle;
use crate::project::{ProjectionSettings, radiograph, shot_noise};
use crate::scene::{advance, truth_field};
use ndarray::Array2;
use std::path::{Path, PathBuf};

/// The radiographs of `view` for every frame of a scene, rendered lazily frame by frame
/// from the packing `initial` (so a stack is never held in memory), with shot noise when
/// `projection.photons` is set ([`noise_seed`] per view and frame).
pub fn scene_frames<'a>(
    sf: &'a SceneFile,
    initial: &[Particle],
    view: &'a View,
) -> impl Iterator<Item = Result<Array2<f32>>> + 'a {
    let mut ps = initial.to_vec();
    (0..sf.scene.frames).map(move |t| {
        if t > 0 {
            advance(&sf.scene, &mut ps, sf.scene.dt);
        }
        render_frame(&ps, view, &sf.projection, sf.scene.seed, t)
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

/// Relative error of the solid a radiograph shows, `Σ_pixels −ln(I/I0)·a²` (eq. 3.6 summed
/// over the detector, a the pixel size), against the grains' `Σ μ_i V_i`: the projection's
/// own accuracy figure (goal: within 0.1 % at 4×4 supersampling), for grains wholly
/// inside the view. Signed; without grains, the solid shown (0 for a blank image).
pub fn projected_volume_error(
    image: ndarray::ArrayView2<f32>,
    i0: f64,
    pixel_size: f64,
    particles: &[Particle],
) -> f64 {
    let ln = |i: f32| ((i as f64).max(f64::MIN_POSITIVE) / i0).ln();
    let shown: f64 = image.iter().map(|&i| -ln(i)).sum::<f64>() * pixel_size * pixel_size;
    let solid: f64 = particles.iter().map(|p| p.mu * p.shape.volume()).sum();
    if solid > 0.0 { (shown - solid) / solid } else { shown }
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

/// The scene's truth velocity on its grid as image data (`velocity`, NaN outside the mask),
/// with Origin = grid lower + half a cell and Spacing = cell size (docs/formats.md).
pub fn truth_image(sf: &SceneFile) -> ImageData {
    let mask = sf.mask.clone().unwrap_or_else(|| sf.scene.container.mask());
    let t = truth_field(&sf.scene, &sf.grid, Some(&mask));
    field_image(&sf.grid, vec![("velocity", &t)])
}

/// Grid-shaped arrays `[nx, ny, nz, c]` as point data on the grid's cell centres.
pub fn field_image(grid: &crate::geom::Grid, arrays: Vec<(&str, &ndarray::Array4<f64>)>) -> ImageData {
    let sp = grid.spacing();
    let [nx, ny, nz] = grid.cells;
    let arrays = arrays
        .into_iter()
        .map(|(name, a)| {
            let c = a.dim().3;
            let mut values = Vec::with_capacity(nx * ny * nz * c);
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        for q in 0..c {
                            values.push(a[[i, j, k, q]]);
                        }
                    }
                }
            }
            DataArray { name: name.to_string(), components: c, values }
        })
        .collect();
    ImageData { origin: std::array::from_fn(|a| grid.lower[a] + 0.5 * sp[a]), spacing: sp, dims: grid.cells, arrays }
}

/// The dump files matching a glob, in natural order.
///
/// # Errors
/// [`Error::Invalid`] for a bad pattern or no match.
pub fn dump_files(pattern: &str) -> Result<Vec<PathBuf>> {
    let paths = glob::glob(pattern).map_err(|e| Error::invalid("--dump", format!("`{pattern}`: {e}")))?;
    let mut files: Vec<PathBuf> = paths.filter_map(|p| p.ok()).filter(|p| p.is_file()).collect();
    files.sort_by(|a, b| crate::io::natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(Error::invalid("--dump", format!("no file matches `{pattern}`")));
    }
    Ok(files)
}

/// Every timestep of the dump files, in order, as particle lists with attenuation `mu`.
///
/// # Errors
/// The first malformed line, naming its file and line.
pub fn read_dump_frames(files: &[PathBuf], mu: f64) -> Result<Vec<Vec<Particle>>> {
    let mut out = Vec::new();
    for f in files {
        for fr in crate::io::dump::read_dump(Path::new(f), mu)? {
            out.push(fr.particles);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_shows_its_volume() {
        // r = 5 px at 0.1 mm/px, μ = 0.2 /mm: within 0.1 % with 4×4 rays per pixel, and
        // the sign shows a missing grain.
        let view = View::centred("x", "+X", "+Y", "-Z", 0.1, 40, [0.0; 3]).unwrap();
        let p = [Particle::sphere([0.0, 0.013, -0.021], 0.5, 0.2)];
        let set = ProjectionSettings { i0: 2.0, supersample: 4, photons: None };
        let img = radiograph(&p, &view, &set).unwrap();
        let e = projected_volume_error(img.view(), 2.0, 0.1, &p);
        assert!(e.abs() < 1e-3, "{e}");
        let two = [p[0], Particle::sphere([0.0, 0.0, 1.0], 0.5, 0.2)];
        assert!((projected_volume_error(img.view(), 2.0, 0.1, &two) + 0.5).abs() < 1e-3);
        let blank = Array2::<f32>::from_elem((8, 8), 2.0);
        assert_eq!(projected_volume_error(blank.view(), 2.0, 0.1, &[]), 0.0);
    }
}
