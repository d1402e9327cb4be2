//! `xrheo match`: PDFs of two or three views → the 3-D velocity field (`velocity.vti`).

use crate::progress::Progress;
use std::path::{Path, PathBuf};
use xrheo_core::io::{self, config};
use xrheo_core::matching::MatchSettings;
use xrheo_core::rheography::{Reconstruction, reconstruct};

/// Arguments of `xrheo match`.
#[derive(clap::Args)]
pub struct Args {
    /// Experiment file (TOML).
    #[arg(long)]
    pub experiment: PathBuf,
    /// PDFs file written by `xrheo deconvolve`.
    #[arg(long)]
    pub pdfs: PathBuf,
    /// Output field (VTK ImageData).
    #[arg(long)]
    pub out: PathBuf,
    /// Random paths per slice.
    #[arg(long)]
    pub paths: Option<usize>,
    /// Lowest-error paths averaged.
    #[arg(long)]
    pub best: Option<usize>,
    /// Seed of the paths.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Matches with the PDFs moved by draws of their means' sampling errors, for each
    /// cell's velocity uncertainty (default 10; below 2: none).
    #[arg(long)]
    pub draws: Option<usize>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Working settings from the file and the flags.
pub fn settings(a: &Args, exp: &config::Experiment) -> anyhow::Result<MatchSettings> {
    let mut m = exp.matching.unwrap_or_default();
    if let Some(v) = a.paths {
        m.paths = v;
    }
    if let Some(v) = a.best {
        m.best = v;
    }
    if let Some(v) = a.seed {
        m.seed = v;
    }
    if let Some(v) = a.draws {
        m.draws = v;
    }
    m.validate()?;
    Ok(m)
}

/// One matching run with its settings decided: what [`execute`] takes.
pub struct Job<'a> {
    /// The experiment file (for messages).
    pub path: &'a Path,
    /// The experiment it holds.
    pub experiment: &'a config::Experiment,
    /// The PDFs file written by `xrheo deconvolve`.
    pub pdfs: &'a Path,
    /// The velocity field to write.
    pub out: &'a Path,
    /// Matching settings.
    pub settings: MatchSettings,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let exp = config::read_experiment(&a.experiment)?;
    let set = settings(a, &exp)?;
    let job = Job { path: &a.experiment, experiment: &exp, pdfs: &a.pdfs, out: &a.out, settings: set };
    let (rec, secs) = execute(&job, p)?;
    if a.json {
        let per: Vec<_> = (0..3)
            .filter(|&c| rec.matched[c])
            .map(|c| {
                let s: Vec<_> = rec.slices.iter().filter(|s| s.component == c).collect();
                let name = ["u", "v", "w"][c];
                let u = rec.uncertainty.as_ref().and_then(|u| median_finite(u.index_axis(ndarray::Axis(3), c).iter()));
                serde_json::json!({ "component": name, "total_error": s.iter().map(|x| x.total_error).sum::<f64>(), "uncertainty_median": u, "slices": s })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({ "command": "match", "settings": set, "seconds": secs, "components": per, "notes": rec.notes, "warnings": crate::advice::json(&rec.non_unique_warnings()) })
        );
    }
    Ok(())
}

/// The median of the finite values, if any.
fn median_finite<'a>(x: impl Iterator<Item = &'a f64>) -> Option<f64> {
    let mut v: Vec<f64> = x.copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    (!v.is_empty()).then(|| v[v.len() / 2])
}

/// Matches the job's PDFs, writes the velocity field and returns the reconstruction and
/// the seconds the matching took.
pub fn execute(job: &Job, p: &Progress) -> anyhow::Result<(Reconstruction, f64)> {
    let (exp, set) = (job.experiment, &job.settings);
    let (pexp, views) = io::pdfs::read_pdfs(job.pdfs)?;
    if pexp.grid != exp.grid || pexp.mask != exp.mask {
        return Err(xrheo_core::Error::file(
            job.pdfs,
            format!(
                "made for another experiment: its grid {:?} / mask {:?} differ from {}'s",
                pexp.grid,
                pexp.mask,
                job.path.display()
            ),
        )
        .into());
    }
    let t0 = std::time::Instant::now();
    let total: usize = exp.grid.cells.iter().sum();
    let bar = p.bar(total as u64, "slices");
    let rec = reconstruct(&exp.grid, exp.mask.as_ref(), &views, set, &|d, t| {
        bar.set_length(t as u64);
        bar.set_position(d as u64);
    })?;
    bar.finish_and_clear();
    for n in &rec.notes {
        p.say(&format!("note: {n}"));
    }
    crate::advice::print(&rec.non_unique_warnings());
    if let Some(u) = &rec.uncertainty {
        let per: Vec<String> = (0..3)
            .filter(|&c| rec.matched[c])
            .filter_map(|c| {
                median_finite(u.index_axis(ndarray::Axis(3), c).iter())
                    .map(|m| format!("{} {m:.3}", ["u", "v", "w"][c]))
            })
            .collect();
        p.say(&format!(
            "velocity uncertainty from the PDFs' sampling errors ({} draws), median: {}",
            set.draws,
            per.join(", ")
        ));
    }
    io::vtk::write_vti(job.out, &xrheo_core::io::images::velocity_image(&exp.grid, &rec))?;
    let secs = t0.elapsed().as_secs_f64();
    p.say(&format!("wrote {} in {secs:.1} s", job.out.display()));
    Ok((rec, secs))
}
