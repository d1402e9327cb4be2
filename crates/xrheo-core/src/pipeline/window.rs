//! One window's correlations solved: the PDF model kept, the test behind the choice, and
//! the sampling error of its mean.

use crate::deconvolve::{
    AlphaRule, Deconvolution, DeconvolveSettings, MeanError, Model, ModelTest, band, deconvolve, disagreement,
    mean_error, simplest, with_cross_validated_alpha,
};

/// What [`solve_window`] gives of one window: its PDF, the sampling error of its mean, and
/// under [`Model::Gaussian`] the test of the Gaussian against the full PDF.
pub(super) type Solved = (Option<Deconvolution>, Option<MeanError>, Option<ModelTest>);

/// One window's PDF under `dec` (under [`Model::Band`] the band from the full PDF,
/// [`band`]; under [`Model::Gaussian`] the Gaussian where it explains C within the noise
/// of the window's blocks of pairs and the full PDF where not, [`simplest`]), with the
/// sampling error of its mean when `estimate`. The band's error is taken at least as large
/// as the full PDF's, axis by axis: on its own linearisation it covered 88.9 % of the
/// streamed rotation's errors within twice it (with the full PDF's as a bound, 92.2 %).
/// Under [`AlphaRule::CrossValidated`] the full PDF is solved again with the α its blocks
/// choose ([`with_cross_validated_alpha`]), and the rest follows with that α.
pub(super) fn solve_window(
    c: &crate::correlate::WindowCorrelation,
    dec: &DeconvolveSettings,
    estimate: bool,
) -> Solved {
    let blocks: Vec<_> = c.blocks.iter().map(|b| (b.auto.view(), b.cross.view(), b.pairs)).collect();
    // The Gaussian is tested against the full PDF where the blocks give a noise to test by.
    let tested = dec.model == Model::Gaussian && blocks.len() >= 2;
    let first =
        if dec.model == Model::Band || tested { &DeconvolveSettings { model: Model::Full, ..*dec } } else { dec };
    let Ok(full) = deconvolve(c.auto.view(), c.cross.view(), first) else { return (None, None, None) };
    let full = match dec.alpha_rule {
        AlphaRule::CrossValidated if full.model == Model::Full => {
            with_cross_validated_alpha(c.auto.view(), c.cross.view(), &blocks, &full, first).unwrap_or(full)
        }
        _ => full,
    };
    let dec = &DeconvolveSettings { alpha: full.alpha, ..*dec };
    let (kept, test) = match dec.model {
        Model::Band => (band(c.auto.view(), c.cross.view(), &full, dec).unwrap_or_else(|_| full.clone()), None),
        Model::Gaussian if tested => {
            simplest(c.auto.view(), c.cross.view(), &blocks, &full, dec).unwrap_or_else(|_| (full.clone(), None))
        }
        Model::Auto | Model::Full | Model::Rigid | Model::Gaussian => (full.clone(), None),
    };
    if !(estimate && kept.status.usable()) {
        return (Some(kept), None, test);
    }
    let error = |d: &Deconvolution| mean_error(c.auto.view(), c.cross.view(), &blocks, d, dec).ok().flatten();
    let mut e = error(&kept);
    if kept.model == Model::Band
        && let (Some(e), Some(f)) = (e.as_mut(), error(&full))
    {
        e.widen(&f);
    }
    // The two-line width bound again, from the mean's estimates as widened.
    if let Some(e) = e.as_mut() {
        kept.two_line_axes().into_iter().for_each(|axis| e.bound_two_line_width(axis));
    }
    // The full PDF's distance to the Gaussian, where positivity may have moved it.
    if let Some(e) = e.as_mut()
        && let Ok(Some((mean, width))) = disagreement(c.auto.view(), c.cross.view(), &kept, dec)
    {
        e.model = Some(mean);
        if let Some(w) = e.width.as_mut() {
            w.model = Some(width);
        }
    }
    (Some(kept), e, test)
}
