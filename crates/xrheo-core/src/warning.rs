//! Typed warnings: what a stage found worth a user's attention, with its numbers.
//!
//! Why typed: a warning is data an embedder may act on (drop a view, re-run a window with
//! other settings), and the words a person reads depend on how they run xrheo. The
//! [`Display`](std::fmt::Display) text names the *settings* to change, as written in an
//! experiment file (`deconvolution.alpha`, `correlation.pairs`, docs/config.md); a front end
//! adds its own advice (the CLI names its flags). A warning is never an error: the stage
//! still returns its result. docs/warnings.md explains each.

use serde::{Deserialize, Serialize};
use std::fmt;

/// How many window or patch indices a message lists before it shortens the list with "…".
const SHOWN: usize = 8;

/// Grid indices of the windows a warning is about (`[along columns, along rows]`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Windows(pub Vec<[usize; 2]>);

impl Windows {
    /// How many windows.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl fmt::Display for Windows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let shown: Vec<String> = self.0.iter().take(SHOWN).map(|w| format!("{w:?}")).collect();
        write!(f, "{}", shown.join(" "))?;
        if self.0.len() > SHOWN {
            write!(f, " …")?;
        }
        Ok(())
    }
}

/// One warning of a stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warning {
    /// Windows excluded because their averaged correlation peak is below
    /// `correlation.min_quality`.
    TexturePoor {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// Windows of the view.
        total: usize,
        /// The threshold they missed.
        min_quality: f64,
    },
    /// Windows excluded as flat in every pair (σ = 0).
    Flat {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// Windows of the view.
        total: usize,
    },
    /// Windows excluded because less than half of them lies inside the image.
    OutsideImage {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// Windows of the view.
        total: usize,
    },
    /// Windows whose search region (the window grown by the shift range) passes the image
    /// edge: each shift of their correlations is an average over fewer pixels there (the
    /// pixels whose partner lies in the image), and texture entering or leaving the image
    /// between frames still biases their PDFs a little towards the motion that stays inside.
    SearchOutside {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// The shift range S, pixels.
        shift: usize,
    },
    /// Windows whose deconvolution did not converge; excluded.
    NotConverged {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
    },
    /// Windows where `model = "gaussian"` was asked for but C departs from the Gaussian's
    /// model by more than the noise of its blocks of pairs: the full PDF kept there.
    GaussianRejected {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// Windows in the view.
        total: usize,
    },
    /// Windows whose texture does not move over the stack (static fraction above
    /// `threshold`).
    StaticTexture {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// max(0.25, 3/pairs).
        threshold: f64,
    },
    /// Windows that pile probability on the PDF support's edge: motion beyond the support.
    EdgePileUp {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// The largest support radius used, pixels.
        support: usize,
    },
    /// Windows with probability on the support's edge well below the PDF's peak: a tail
    /// or noise fitted at the largest shifts.
    EdgeTail {
        /// The view.
        view: String,
        /// The windows.
        windows: Windows,
        /// `deconvolution.edge_mass`.
        edge_mass: f64,
        /// The share of the peak that would make it a pile-up.
        pile_up: f64,
    },
    /// The blocks' sampling error grows with the block length: pairs close in time share
    /// their grains' configuration over more than the shortest block.
    SharedConfiguration {
        /// The view.
        view: String,
        /// The largest ratio of the blocks' RMS error at a longer block to the shortest's, on
        /// the image axis whose errors are the larger ([`crate::pipeline::errors::Blocking::dominant`]).
        growth: f64,
        /// Pairs in the shortest block (about).
        block: usize,
        /// Pairs averaged.
        pairs: usize,
    },
    /// The per-window means carry a sampling error above the warning level.
    SamplingError {
        /// The view.
        view: String,
        /// RMS over the windows, pixels per lag.
        rms: f64,
        /// Windows with an estimate.
        windows: usize,
        /// Pairs averaged.
        pairs: usize,
        /// The level warned at, pixels per lag.
        level: f64,
        /// Pairs that 1/√pairs asks for to reach `level`.
        needed: f64,
    },
    /// A point-source view analysed with parallel rays where its magnification varies
    /// across the sample by more than `level`.
    ParallelAnalysis {
        /// The view.
        view: String,
        /// Magnification at the grid's far side (from the source).
        low: f64,
        /// Magnification at the grid's near side.
        high: f64,
        /// The spread `high − low` warned above.
        level: f64,
    },
    /// Slices of a matched component whose placement is not unique (high path spread).
    NonUnique {
        /// Component 0, 1, 2 = u, v, w.
        component: usize,
        /// The slices.
        slices: Vec<usize>,
    },
    /// Fabric patches that are flat in every frame, left undetermined.
    FlatPatches {
        /// How many.
        count: usize,
        /// Patches of the field.
        patches: usize,
    },
    /// The fabric's error bars rest on the per-frame model alone: too few frames for their
    /// scatter to check it, and too few patches apart for their twist contrast to.
    UncheckedFabricErrors {
        /// Frames averaged.
        frames: usize,
    },
    /// Fabric patches whose order is within their own sampling noise.
    OrderWithinNoise {
        /// How many.
        count: usize,
        /// Determined patches.
        determined: usize,
        /// The first of them, `[row, column]` in the patch grid.
        first: Vec<[usize; 2]>,
        /// Patch size, pixels.
        patch: usize,
        /// The chance of showing that order from noise alone above which a patch is
        /// within noise.
        level: f64,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::TexturePoor { view, windows, total, min_quality } => write!(
                f,
                "view {view}: {} of {total} windows excluded as texture-poor (correlation peak < {min_quality:.2}): {windows}; use larger windows (`correlation.window`), more pairs (`correlation.pairs`), or finer pixels",
                windows.len()
            ),
            Warning::Flat { view, windows, total } => write!(
                f,
                "view {view}: {} of {total} windows excluded as flat (no texture, e.g. outside the sample): {windows}",
                windows.len()
            ),
            Warning::OutsideImage { view, windows, total } => write!(
                f,
                "view {view}: {} of {total} windows excluded: less than half inside the image: {windows}",
                windows.len()
            ),
            Warning::SearchOutside { view, windows, shift } => write!(
                f,
                "view {view}: {} windows search a region (the window ± {shift} px) that passes the image edge: {windows}; each shift of their correlations is averaged over the pixels whose partner lies in the image, but texture entering or leaving the image between frames still biases their PDFs a little towards the motion that stays inside (a flow leaving a 256 px image at 2 px a frame: 0.03–0.04 px) — read them with care, or keep the grid's windows a shift range (`correlation.max_shift`) inside the image",
                windows.len()
            ),
            Warning::NotConverged { view, windows } => write!(
                f,
                "view {view}: {} windows whose deconvolution did not converge: {windows}; they are excluded — use a larger `deconvolution.alpha` (convergence slows as α falls), raise `deconvolution.max_iter`, or `deconvolution.solver = \"clarabel\"`",
                windows.len()
            ),
            Warning::GaussianRejected { view, windows, total } => write!(
                f,
                "view {view}: {} of {total} windows hold more shape than a mean and a width (C departs from the Gaussian's model by more than the noise of their blocks of pairs, as two velocities through the depth make it): {windows}; they keep the full PDF of `deconvolution.model = \"full\"`, with its widths",
                windows.len()
            ),
            Warning::StaticTexture { view, windows, threshold } => write!(
                f,
                "view {view}: {} windows hold texture that does not move over the stack (static fraction > {threshold:.2}): {windows}; static structure (walls, the sample's edge, detector defects) correlates at zero shift and biases their PDFs towards 0 — use `mean-intensity` normalisation (`correlation.normalisation`), which removes it, or keep windows off edges (grains slower than the stack is long also trip this)",
                windows.len()
            ),
            Warning::EdgePileUp { view, windows, support } => write!(
                f,
                "view {view}: {} windows pile probability on the PDF support edge (motion beyond the support, M ≤ {support} px): {windows}; use a smaller lag (`time.lag`) or a larger support (`deconvolution.support`, e.g. {})",
                windows.len(),
                2 * (*support).max(1)
            ),
            Warning::EdgeTail { view, windows, edge_mass, pile_up } => write!(
                f,
                "view {view}: {} windows hold more than {:.0} % of their probability on the PDF support edge, but below {:.0} % of the PDF's peak: {windows}; a tail or noise fitted at the largest shifts, not motion beyond the support (that piles up to the peak's height) — read their tails with care: noise there is not sharpened by a larger support, but a PDF broader than the support (its tail cut short and pushed onto the edge line, with less probability on the line inside it) is held by a larger fixed `deconvolution.support`",
                windows.len(),
                100.0 * edge_mass,
                100.0 * pile_up
            ),
            Warning::SharedConfiguration { view, growth, block, pairs } => write!(
                f,
                "view {view}: the sampling error of the means grows {growth:.2}× from blocks of about {block} of the {pairs} pairs to longer blocks: pairs close in time share their grains' configuration, and each image axis' reported errors were raised by that axis' growth (this is the growth of the axis with the larger errors); what the whole stack shares no block can show, so they may still be low — a longer stack, or pairs spread over it, renews the configuration; the shared cross terms also spread the full PDFs, never narrow them: `deconvolution.model = \"gaussian\"` fits each window a mean and a width per axis, which they move both ways (docs/results.md, the simplest model a window needs)"
            ),
            Warning::SamplingError { view, rms, windows, pairs, level, needed } => write!(
                f,
                "view {view}: the per-window mean displacements carry a sampling error of about {rms:.2} px per lag (RMS over {windows} windows, from the fit's residual and from blocks of the {pairs} pairs): the sampled cross terms between grains, which averaging over decorrelated pairs lowers as 1/√pairs — about {needed} pairs (`correlation.pairs`) for {level} px, spread over a stack long enough for the grains to rearrange between them (pairs that share a configuration do not count); larger windows or finer pixels help too"
            ),
            Warning::ParallelAnalysis { view, low, high, level } => write!(
                f,
                "view {view}: its point source magnifies the sample by {low:.3} on the far side to {high:.3} on the near side (a spread above {level}), but the PDFs are read at the centre plane's scale (`pixel_size`): displacements read up to {:.1} % off with depth, and cells off the central ray are placed where the centre plane sees them; the velocities carry that error (matching takes out only the shift a cell's motion along the beam gives, with three views; a source farther away, `source_distance`, lowers the rest)",
                100.0 * (high - 1.0).max(1.0 - low)
            ),
            Warning::NonUnique { component, slices } => {
                let s: Vec<String> = slices.iter().map(|s| s.to_string()).collect();
                write!(
                    f,
                    "{}: the placement is not unique in slices {} (high path_spread: beams along an antisymmetry line of the flow? turn the beams, e.g. by 45°)",
                    ["u", "v", "w"][(*component).min(2)],
                    s.join(", ")
                )
            }
            Warning::FlatPatches { count, patches } => {
                write!(f, "{count} of {patches} patches are flat in every frame (no texture): left undetermined (NaN)")
            }
            Warning::UncheckedFabricErrors { frames } => write!(
                f,
                "{frames} frame and too few patches that do not overlap: the order's and director's error bars come from the spectrum's own statistics, which only the scatter between frames or between far-apart patches can check; on grain textures they under-state the error (docs/results.md, Fabric), so the debiased order reads high and the significance too strong; average at least two frames or give a larger image"
            ),
            Warning::OrderWithinNoise { count, determined, first, patch, level } => {
                let named: Vec<String> = first.iter().map(|[r, c]| format!("({r}, {c})")).collect();
                let more =
                    if *count > first.len() { format!(" and {} more", count - first.len()) } else { String::new() };
                write!(
                    f,
                    "{count} of {determined} patches show no order beyond their own sampling noise (p > {level}), at [row, column] {}{more}: the grains there are not aligned, or too few frames or too small {patch} px patches to tell; average more frames or enlarge the patch (`fabric.patch`)",
                    named.join(", ")
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_settings_and_shorten_long_window_lists() {
        let w = Warning::NotConverged { view: "x".into(), windows: Windows((0..10).map(|i| [i, 0]).collect()) };
        let s = w.to_string();
        assert!(
            s.contains("10 windows")
                && s.contains("deconvolution.alpha")
                && s.ends_with("`deconvolution.solver = \"clarabel\"`"),
            "{s}"
        );
        assert!(s.contains("[7, 0] …") && !s.contains("[8, 0]"), "{s}");
        assert!(!s.contains("--"), "a core message names no flag: {s}");
    }

    #[test]
    fn a_warning_round_trips_through_json_with_its_kind() {
        let w = Warning::EdgePileUp { view: "z".into(), windows: Windows(vec![[1, 2]]), support: 4 };
        let j = serde_json::to_value(&w).unwrap();
        assert_eq!(j["kind"], "edge_pile_up");
        assert_eq!(j["windows"], serde_json::json!([[1, 2]]));
        assert_eq!(serde_json::from_value::<Warning>(j).unwrap(), w);
    }
}
