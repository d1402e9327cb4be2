//! `xrheo compare`: two fields on one grid → their difference (`diff.vti`) and statistics.

use crate::progress::Progress;
use std::path::PathBuf;
use xrheo_core::compare::compare;
use xrheo_core::io::vtk;

/// Arguments of `xrheo compare`.
#[derive(clap::Args)]
pub struct Args {
    /// The first field (VTK ImageData); the difference is first − second.
    pub a: PathBuf,
    /// The second field, on the same grid.
    pub b: PathBuf,
    /// The array compared.
    #[arg(long, default_value = "velocity")]
    pub array: String,
    /// Output difference field.
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let (fa, fb) = (vtk::read_vti(&a.a)?, vtk::read_vti(&a.b)?);
    let (s, diff) = compare(&fa, &fb, &a.array)
        .map_err(|e| anyhow::Error::new(e).context(format!("comparing {} with {}", a.a.display(), a.b.display())))?;
    vtk::write_vti(&a.out, &diff)?;
    let any = s.per_component.iter().any(|q| q.cells > 0);
    if !any {
        eprintln!("warning: no point has finite values in both fields: nothing was compared");
    } else if s.cells == 0 {
        eprintln!(
            "warning: no point has all {} components finite in both fields (a two-view match determines one): compared per component only",
            s.components
        );
    }
    if s.cells > 0 {
        p.say(&format!(
            "{}: {} of {} points compared; RMS |a − b| {:.4}, mean |a − b| {:.4}, mean a − b {:?}, correlation {:.4}",
            a.array,
            s.cells,
            s.points,
            s.rms,
            s.mean_abs,
            s.mean.iter().map(|m| (m * 1e4).round() / 1e4).collect::<Vec<_>>(),
            s.correlation,
        ));
    }
    if s.components > 1 {
        for (q, c) in s.per_component.iter().enumerate().filter(|(_, c)| c.cells > 0) {
            p.say(&format!(
                "  component {q}: {} points; RMS a − b {:.4}, mean a − b {:.4}, correlation {:.4}",
                c.cells, c.rms, c.mean, c.correlation
            ));
        }
    }
    p.say(&format!("wrote {}", a.out.display()));
    if a.json {
        println!("{}", serde_json::json!({ "command": "compare", "a": a.a, "b": a.b, "comparison": s }));
    }
    Ok(())
}
