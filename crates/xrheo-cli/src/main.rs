//! `xrheo`: X-ray rheography of granular flows on the command line.
//!
//! A thin shell over `xrheo-core`: parses arguments, draws progress bars and prints
//! summaries. Exit codes: 0 success, 2 bad input or usage, 1 internal failure.

mod advice;
mod cmd;
mod progress;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// X-ray rheography of granular flows: radiographs in, 3-D velocity and fabric fields out.
#[derive(Parser)]
#[command(name = "xrheo", version, about, long_about = None)]
struct Cli {
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render virtual radiographs of a synthetic scene or of DEM dumps.
    Project(cmd::project::Args),
    /// Displacement PDFs per interrogation window from radiograph stacks.
    Deconvolve(cmd::deconvolve::Args),
    /// Join the PDFs files of a sharded deconvolution into the one `match` reads.
    Merge(cmd::merge::Args),
    /// Match the PDFs of orthogonal views into a 3-D velocity field.
    Match(cmd::matching::Args),
    /// Orientation and order fields of the grains from a radiograph stack.
    Fabric(cmd::fabric::Args),
    /// Lucy-kernel coarse graining of DEM dumps onto the experiment's grid.
    CoarseGrain(cmd::coarse::Args),
    /// Cylindrical profiles (v_r, v_θ, v_z against r/R) of a velocity field.
    Profile(cmd::profile::Args),
    /// Difference and statistics of two fields on one grid.
    Compare(cmd::compare::Args),
    /// Run the whole method on embedded synthetic scenes and report errors against truth.
    Demo(cmd::demo::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::SUCCESS;
            }
            let text = format!("{e:#}");
            match advice::flags_named_in(&text).as_slice() {
                [] => eprintln!("error: {text}"),
                flags => eprintln!("error: {text} [flags: {}]", flags.join(", ")),
            }
            let input = e.chain().any(|c| {
                c.downcast_ref::<xrheo_core::Error>().is_some_and(|x| x.is_input_error())
                    || c.downcast_ref::<cmd::UsageError>().is_some()
            });
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let p = progress::Progress::new(cli.quiet);
    match cli.command {
        Command::Project(a) => cmd::project::run(&a, &p),
        Command::Deconvolve(a) => cmd::deconvolve::run(&a, &p),
        Command::Merge(a) => cmd::merge::run(&a, &p),
        Command::Match(a) => cmd::matching::run(&a, &p),
        Command::Fabric(a) => cmd::fabric::run(&a, &p),
        Command::CoarseGrain(a) => cmd::coarse::run(&a, &p),
        Command::Profile(a) => cmd::profile::run(&a, &p),
        Command::Compare(a) => cmd::compare::run(&a, &p),
        Command::Demo(a) => cmd::demo::run(&a, &p),
    }
}
