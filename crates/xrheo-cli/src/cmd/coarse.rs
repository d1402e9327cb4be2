//! `xrheo coarse-grain`: DEM dumps → continuum fields on the experiment's grid (`cg.vti`).

use crate::progress::Progress;
use std::path::PathBuf;
use std::time::Instant;
use xrheo_core::coarse::{CoarseAccumulator, default_width};
use xrheo_core::field::field_image;
use xrheo_core::io::dump::dump_files;
use xrheo_core::io::{config, dump, vtk};

/// Arguments of `xrheo coarse-grain`.
#[derive(clap::Args)]
pub struct Args {
    /// DEM dump files: a glob such as 'dumps/*.liggghts' (quote it), natural order.
    #[arg(long)]
    pub dump: String,
    /// Experiment file: its `[grid]` is where the fields are computed (`[time]`, `[grid]` and
    /// an optional `[mask]` suffice; `[[views]]` may be left out).
    #[arg(long)]
    pub experiment: PathBuf,
    /// Output field (VTK ImageData).
    #[arg(long)]
    pub out: PathBuf,
    /// Lucy kernel width l (length units; default 2d, d the mean volume-equivalent diameter).
    #[arg(long)]
    pub width: Option<f64>,
    /// Timesteps averaged, `a..b` counted over all files in order (default all).
    #[arg(long)]
    pub frames: Option<String>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let exp = config::read_grid_experiment(&a.experiment)?;
    let files = dump_files(&a.dump)?;
    let range = a.frames.as_deref().map(|f| super::parse_range("--frames", f, usize::MAX)).transpose()?;
    let bar = p.bar(files.len() as u64, "coarse-grain");
    let t0 = Instant::now();
    let (mut acc, mut seen, mut particles) = (None::<CoarseAccumulator>, 0usize, 0usize);
    let mut width = a.width;
    for f in &files {
        // One file at a time: only its timesteps are held.
        for fr in dump::read_dump(f, 1.0)? {
            let k = seen;
            seen += 1;
            if range.as_ref().is_some_and(|r| !r.contains(&k)) {
                continue;
            }
            let acc = match &mut acc {
                Some(acc) => acc,
                None => {
                    let l = *width.get_or_insert_with(|| default_width(&fr.particles));
                    if fr.velocities.is_none() {
                        eprintln!(
                            "warning: {}: no vx vy vz columns: writing solid fraction and fabric only",
                            f.display()
                        );
                    }
                    acc.insert(CoarseAccumulator::new(&exp.grid, l, fr.velocities.is_some())?)
                }
            };
            particles = particles.max(fr.particles.len());
            acc.add(&fr.particles, fr.velocities.as_deref())
                .map_err(|e| anyhow::Error::new(e).context(format!("{}: timestep {}", f.display(), fr.timestep)))?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let Some(acc) = acc else {
        return super::usage(format!(
            "--frames selects none of the {seen} timesteps in {} file(s) matching `{}`",
            files.len(),
            a.dump
        ));
    };
    let cg = acc.finish()?;
    let mut arrays = vec![("solid_fraction", &cg.solid_fraction)];
    for (name, v) in
        [("velocity", &cg.velocity), ("orientation", &cg.orientation), ("order", &cg.order), ("director", &cg.director)]
    {
        if let Some(v) = v {
            arrays.push((name, v));
        }
    }
    vtk::write_vti(&a.out, &field_image(&exp.grid, arrays))?;
    let seconds = t0.elapsed().as_secs_f64();
    let phi_max = cg.solid_fraction.iter().copied().fold(0.0, f64::max);
    p.say(&format!(
        "{} timesteps of up to {particles} grains onto {} nodes (l = {:.3}) in {seconds:.2} s; max solid fraction {phi_max:.3}; wrote {}",
        cg.frames,
        exp.grid.len(),
        cg.width,
        a.out.display()
    ));
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "command": "coarse-grain", "files": files.len(), "timesteps": cg.frames, "width": cg.width,
                "nodes": exp.grid.len(), "velocity": cg.velocity.is_some(), "fabric": cg.orientation.is_some(),
                "max_solid_fraction": phi_max, "seconds": seconds,
            })
        );
    }
    Ok(())
}
