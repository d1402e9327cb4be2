//! `xrheo fabric`: a radiograph stack → orientation and order field (`fabric.vti`).

use crate::progress::Progress;
use std::path::{Path, PathBuf};
use std::time::Instant;
use xrheo_core::fabric::{FabricField, FabricSettings, fabric_stack};
use xrheo_core::geom::View;
use xrheo_core::io::images::fabric_image_data;
use xrheo_core::io::{self, StackLocation, config};

/// Arguments of `xrheo fabric` (`Default`: every flag left out, so a caller such as the
/// demo names only what it sets).
#[derive(clap::Args, Default)]
pub struct Args {
    /// The stack: a multi-page TIFF, a folder of TIFFs, or `file.h5:/dataset`.
    pub stack: String,
    /// Output field (VTK ImageData).
    #[arg(long)]
    pub out: PathBuf,
    /// Patch width in pixels (default 48, or the experiment's `[fabric]`).
    #[arg(long)]
    pub patch: Option<usize>,
    /// Overlap of neighbouring patches, a fraction in [0, 1) (default 0.5).
    #[arg(long)]
    pub overlap: Option<f64>,
    /// Frames averaged, `a..b` (end exclusive; default all).
    #[arg(long)]
    pub frames: Option<String>,
    /// Also draw the field as a PNG (angle as colour, order as brightness).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// `experiment.toml:name`: place the field in lab coordinates of that view.
    #[arg(long)]
    pub view: Option<String>,
    /// Also write every frame's order tensor to this HDF5 file.
    #[arg(long)]
    pub per_frame: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The view named by `file.toml:name`, and the experiment's `[fabric]` table.
fn read_view(spec: &str) -> anyhow::Result<(View, Option<FabricSettings>)> {
    let (file, name) = spec
        .rsplit_once(':')
        .ok_or_else(|| super::UsageError(format!("--view `{spec}`: expected `experiment.toml:view-name`")))?;
    let exp = config::read_experiment(Path::new(file))?;
    Ok((exp.view(name)?.clone(), exp.fabric))
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    execute(a, p).map(|_| ())
}

/// Runs the command and returns the field.
pub fn execute(a: &Args, p: &Progress) -> anyhow::Result<FabricField> {
    let (view, file_settings) = match &a.view {
        Some(v) => {
            let (v, s) = read_view(v)?;
            (Some(v), s)
        }
        None => (None, None),
    };
    let mut set = file_settings.unwrap_or_default();
    if let Some(w) = a.patch {
        set.patch = w;
    }
    if let Some(o) = a.overlap {
        set.overlap = o;
    }
    set.validate()?;
    let mut src = io::open_stack(&StackLocation::parse(&a.stack, Path::new("")))?;
    let frames = a.frames.as_deref().map(|f| super::parse_range("--frames", f, src.len())).transpose()?;
    let n = frames.as_ref().map_or(src.len(), |r| r.len());
    let bar = p.bar(n as u64, "fabric");
    let t0 = Instant::now();
    let field = fabric_stack(src.as_mut(), &set, frames, a.per_frame.is_some(), &|d, _| bar.set_position(d as u64))?;
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    let img = fabric_image_data(&field, view.as_ref(), src.shape())?;
    io::vtk::write_vti(&a.out, &img)?;
    if let (Some(path), Some(t)) = (&a.per_frame, &field.per_frame) {
        io::hdf5::write_fabric_frames(path, t, field.frames.start, field.grid.patch, field.grid.step)?;
    }
    let s = field.summary();
    let warnings = s.warnings(set.patch);
    crate::advice::print(&warnings);
    if let Some(png) = &a.png {
        let order = field.order();
        let top = order.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
        let caption = format!(
            "fabric of {} (frames {}..{}), {} px patches, mean order {:.3} (dim: within noise)",
            src.name(),
            field.frames.start,
            field.frames.end,
            set.patch,
            s.mean_order
        );
        let mut noise = ndarray::Array2::from_elem(order.dim(), false);
        s.within_noise.iter().for_each(|&[r, c]| noise[[r, c]] = true);
        io::picture::fabric_png(png, &caption, &field.angle(), &order, &noise, top.max(0.1))?;
    }
    p.say(&format!(
        "{}×{} patches over {} frames in {seconds:.2} s: mean order {:.3} ({:+.3} debiased, median error {:.3}), \
         median director uncertainty {}, {} patches within noise; wrote {}",
        field.grid.rows,
        field.grid.columns,
        field.frames.len(),
        s.mean_order,
        s.mean_order_debiased,
        s.median_order_error,
        if s.median_angle_error.is_finite() {
            format!("{:.1}°", s.median_angle_error)
        } else {
            "— (no patch above noise)".into()
        },
        s.within_noise.len(),
        a.out.display()
    ));
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "command": "fabric", "stack": src.name(), "fabric": set,
                "frames": [field.frames.start, field.frames.end],
                "grid": field.grid, "summary": s, "seconds": seconds, "warnings": crate::advice::json(&warnings),
            })
        );
    }
    Ok(field)
}
