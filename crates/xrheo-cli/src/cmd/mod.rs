//! One module per subcommand: `Args` (clap) turned into core settings, then core calls.

pub mod deconvolve;
pub mod demo;
pub mod fabric;
pub mod matching;
pub mod project;

/// A usage error detected by the CLI itself (exit code 2).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Returns a usage error.
pub fn usage<T>(msg: impl Into<String>) -> anyhow::Result<T> {
    Err(UsageError(msg.into()).into())
}

/// Creates the output folder (and parents) if needed.
pub fn ensure_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| xrheo_core::Error::io(dir, e))?;
    Ok(())
}
