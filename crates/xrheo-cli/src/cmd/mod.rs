//! One module per subcommand: `Args` (clap) turned into core settings, then core calls.

pub mod choice;
pub mod coarse;
pub mod compare;
pub mod deconvolve;
pub mod demo;
pub mod fabric;
pub mod matching;
pub mod merge;
pub mod profile;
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

/// `a..b` → the frame range (end exclusive); `a..` runs to `n`, `..b` starts at 0.
pub fn parse_range(flag: &str, s: &str, n: usize) -> anyhow::Result<std::ops::Range<usize>> {
    let bad = || UsageError(format!("{flag} `{s}`: expected `first..end` frame numbers, e.g. 0..100"));
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let a = if a.is_empty() { 0 } else { a.trim().parse().map_err(|_| bad())? };
    let b = if b.is_empty() { n } else { b.trim().parse().map_err(|_| bad())? };
    Ok(a..b)
}

/// Writes text atomically.
pub fn write_text(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    xrheo_core::io::atomic_write(path, |tmp| std::fs::write(tmp, text).map_err(|e| xrheo_core::Error::io(path, e)))?;
    Ok(())
}
