//! Progress bars (indicatif) that vanish under `--quiet`.

use indicatif::{ProgressBar, ProgressStyle};

/// Makes progress bars, or hidden ones when quiet.
pub struct Progress {
    quiet: bool,
}

impl Progress {
    /// `quiet` hides every bar.
    pub fn new(quiet: bool) -> Self {
        Progress { quiet }
    }
    /// A bar of `len` steps with a message.
    pub fn bar(&self, len: u64, msg: &str) -> ProgressBar {
        if self.quiet {
            return ProgressBar::hidden();
        }
        let pb = ProgressBar::new(len);
        let style = ProgressStyle::with_template("{msg:>14} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        pb.set_style(style);
        pb.set_message(msg.to_string());
        pb
    }
    /// Prints a line unless quiet.
    pub fn say(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }
}
