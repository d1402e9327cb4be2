//! `xrheo project`: virtual radiographs of a synthetic scene (`--scene`) or DEM dumps (`--dump`).

use crate::progress::Progress;
use anyhow::Context;
use clap::ValueEnum;
use std::path::{Path, PathBuf};
use xrheo_core::io::config::{self, Experiment, TimeSpec};
use xrheo_core::pipeline::project as pp;

/// Output stack format.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum Format {
    /// Multi-page 32-bit float TIFF per view.
    Tiff,
    /// One HDF5 file per view, dataset `/frames`.
    Hdf5,
}

/// Arguments of `xrheo project`.
#[derive(clap::Args)]
pub struct Args {
    /// A scene file (TOML) describing container, grains, flows, grid and views.
    #[arg(long, conflicts_with = "dump")]
    scene: Option<PathBuf>,
    /// DEM dump files (a glob such as 'dumps/*.liggghts'); one frame per timestep.
    #[arg(long, requires = "views")]
    dump: Option<String>,
    /// Views file for --dump: `[[views]]` tables, optional `[projection]` and `[time]`.
    #[arg(long)]
    views: Option<PathBuf>,
    /// Attenuation per length of solid for --dump grains.
    #[arg(long, default_value_t = 0.05)]
    mu: f64,
    /// Source intensity (overrides the file).
    #[arg(long)]
    i0: Option<f64>,
    /// Rays per pixel side (overrides the file).
    #[arg(long)]
    supersample: Option<usize>,
    /// Photons per unattenuated pixel: renders photon shot noise (overrides the file).
    #[arg(long)]
    photons: Option<f64>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Stack format.
    #[arg(long, value_enum, default_value_t = Format::Tiff)]
    format: Format,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    super::ensure_dir(&a.out)?;
    let t0 = std::time::Instant::now();
    let summary = if let Some(scene) = &a.scene {
        let mut sf = config::read_scene(scene)?;
        if let Some(i0) = a.i0 {
            sf.projection.i0 = i0;
        }
        if let Some(k) = a.supersample {
            sf.projection.supersample = k;
        }
        if a.photons.is_some() {
            sf.projection.photons = a.photons;
        }
        sf.validate().with_context(|| format!("{}", scene.display()))?;
        render_scene(&sf, &a.out, a.format, p)?
    } else if let Some(pattern) = &a.dump {
        let views = a.views.as_deref().ok_or_else(|| super::UsageError("--dump needs --views".into()))?;
        render_dumps(pattern, views, a, p)?
    } else {
        return super::usage("give --scene FILE or --dump GLOB --views FILE");
    };
    let secs = t0.elapsed().as_secs_f64();
    p.say(&format!("wrote {} frames × {} views to {} in {secs:.1} s", summary.frames, summary.views, a.out.display()));
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "command": "project", "out": a.out, "frames": summary.frames, "views": summary.views, "seconds": secs })
        );
    }
    Ok(())
}

/// What was rendered.
pub struct Summary {
    frames: usize,
    views: usize,
}

fn stack_name(view: &xrheo_core::geom::View, format: Format) -> String {
    match format {
        Format::Tiff => view.stack.clone().filter(|s| !s.contains(':')).unwrap_or_else(|| format!("{}.tif", view.name)),
        Format::Hdf5 => format!("{}.h5:/frames", view.name),
    }
}

fn write_view(
    out: &Path,
    view: &xrheo_core::geom::View,
    format: Format,
    n: usize,
    frames: impl Iterator<Item = xrheo_core::Result<ndarray::Array2<f32>>>,
) -> anyhow::Result<String> {
    let name = stack_name(view, format);
    match format {
        Format::Tiff => {
            xrheo_core::io::tiff::write_stack(&out.join(&name), xrheo_core::io::tiff::TiffFormat::F32, frames)?;
        }
        Format::Hdf5 => {
            xrheo_core::io::hdf5::write_stack(&out.join(format!("{}.h5", view.name)), "frames", view.size, n, frames)?;
        }
    }
    Ok(name)
}

pub fn render_scene(sf: &config::SceneFile, out: &Path, format: Format, p: &Progress) -> anyhow::Result<Summary> {
    let particles = xrheo_core::synthetic::pack(&sf.scene)?;
    let mut exp = sf.experiment();
    for view in exp.views.iter_mut() {
        let bar = p.bar(sf.scene.frames as u64, &format!("view {}", view.name));
        let frames = pp::scene_frames(&sf.scene, &sf.projection, &particles, view).inspect(|_| bar.inc(1));
        let name = write_view(out, view, format, sf.scene.frames, frames)?;
        bar.finish_and_clear();
        view.stack = Some(name);
    }
    let truth = xrheo_core::io::images::truth_image(sf);
    xrheo_core::io::vtk::write_vti(&out.join("truth.vti"), &truth)?;
    config::write_toml(&out.join("experiment.toml"), &exp)?;
    Ok(Summary { frames: sf.scene.frames, views: exp.views.len() })
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ViewsFile {
    #[serde(default)]
    projection: Option<xrheo_core::project::ProjectionSettings>,
    #[serde(default)]
    time: Option<TimeSpec>,
    #[serde(default)]
    grid: Option<xrheo_core::geom::Grid>,
    #[serde(default)]
    mask: Option<xrheo_core::geom::Mask>,
    views: Vec<xrheo_core::geom::View>,
}

fn render_dumps(pattern: &str, views_path: &Path, a: &Args, p: &Progress) -> anyhow::Result<Summary> {
    let text = std::fs::read_to_string(views_path).map_err(|e| xrheo_core::Error::io(views_path, e))?;
    let vf: ViewsFile = config::parse_toml(&text, views_path)?;
    let mut settings = vf.projection.unwrap_or_default();
    if let Some(i0) = a.i0 {
        settings.i0 = i0;
    }
    if let Some(k) = a.supersample {
        settings.supersample = k;
    }
    if a.photons.is_some() {
        settings.photons = a.photons;
    }
    settings.validate()?;
    for v in &vf.views {
        v.validate().map_err(|e| xrheo_core::Error::file(views_path, e.to_string()))?;
    }
    let files = xrheo_core::io::dump::dump_files(pattern)?;
    let frames = xrheo_core::io::dump::read_dump_frames(&files, a.mu)?;
    let mut views = vf.views.clone();
    for view in views.iter_mut() {
        let bar = p.bar(frames.len() as u64, &format!("view {}", view.name));
        let it = frames
            .iter()
            .enumerate()
            .map(|(t, ps)| pp::render_frame(ps, view, &settings, 0, t))
            .inspect(|_| bar.inc(1));
        let name = write_view(&a.out, view, a.format, frames.len(), it)?;
        bar.finish_and_clear();
        view.stack = Some(name);
    }
    if let (Some(time), Some(grid)) = (vf.time, vf.grid) {
        let exp = Experiment::new(time, grid, vf.mask, views.clone());
        config::write_toml(&a.out.join("experiment.toml"), &exp)?;
    }
    Ok(Summary { frames: frames.len(), views: views.len() })
}
