//! `xrheo merge`: the PDFs files of a sharded `xrheo deconvolve` (views, or ranges of a
//! view's windows, run as separate jobs) → the one `pdfs.h5` and `<view>.vti` a single run
//! writes.

use crate::progress::Progress;
use std::path::PathBuf;
use xrheo_core::io;

/// Arguments of `xrheo merge`.
#[derive(clap::Args)]
pub struct Args {
    /// The shards' PDFs files (`xrheo deconvolve --shard K/N` or `--views`), in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output PDFs file (HDF5); `<view>.vti` files are written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let (exp, _, views) = io::pdfs::merge_pdfs(&a.shards, &a.out)?;
    super::deconvolve::write_view_images(&a.out, &exp, &views)?;
    let mut summary = Vec::new();
    for t in &views {
        let usable = t.pdfs.pdfs.iter().filter(|p| p.is_some()).count();
        let growth = t.blocking.as_ref().map(|b| b.growth);
        p.say(&format!(
            "view {}: {usable}/{} windows usable{}",
            t.pdfs.view.name,
            t.pdfs.windows.len(),
            growth.map_or(String::new(), |g| format!(
                ", blocks' growth over all windows {:.2}× along the rows, {:.2}× along the columns",
                g[0], g[1]
            ))
        ));
        summary.push(serde_json::json!({
            "view": t.pdfs.view.name, "windows": t.pdfs.windows.len(), "usable": usable,
            "sampling_error_blocks_growth": growth,
        }));
    }
    p.say(&format!(
        "wrote {} from {} shard file(s) and {} view field(s)",
        a.out.display(),
        a.shards.len(),
        views.len()
    ));
    if a.json {
        println!("{}", serde_json::json!({ "command": "merge", "shards": a.shards, "views": summary }));
    }
    Ok(())
}
