//! Which frames form the pairs of a stack, and which frames a correlation reads.

use crate::error::{Error, Result};

/// The frame indices t of `pairs` pairs (t, t + lag) spread evenly over `n` frames.
///
/// # Errors
/// [`Error::Invalid`] when the stack is too short for distinct pairs.
pub fn pair_starts(n: usize, lag: usize, pairs: usize) -> Result<Vec<usize>> {
    if n < lag + pairs {
        return Err(Error::invalid(
            "pairs",
            format!(
                "the stack has {n} frames but {pairs} distinct pairs at lag {lag} need at least {}: fewer pairs (`correlation.pairs`) or a shorter lag (`time.lag`)",
                lag + pairs
            ),
        ));
    }
    let last = n - lag - 1;
    Ok((0..pairs).map(|i| if pairs == 1 { 0 } else { (i * last + (pairs - 1) / 2) / (pairs - 1) }).collect())
}

/// The frames whose windows a correlation over the pairs `starts` (t, t + lag) reads: each
/// t, and with [`super::CorrelationSettings::symmetric`] also each t + lag, a frame listed as often
/// as it is read. What [`crate::synthetic::grain_pdfs`] weights the grains by.
pub fn window_frames(starts: &[usize], lag: usize, symmetric: bool) -> Vec<usize> {
    let second = starts.iter().filter(|_| symmetric).map(|t| t + lag);
    starts.iter().copied().chain(second).collect()
}
