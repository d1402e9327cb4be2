//! α per window from its own pairs: two-fold cross-validation over the blocks of the pairs.
//!
//! [`AlphaRule::CrossValidated`] fits the full PDF of eq. 3.12 to the first half of a
//! window's pairs (the mean of its first ⌊B/2⌋ blocks, each weighted by its pairs) and
//! scores it by `‖C₂ − A₂ * f₁‖²` over the fitted shifts of the second half, then the other
//! way round, for each α of [`ALPHAS`]; the α of the least summed score is kept and the
//! window solved again with it on all its pairs. The two halves share the texture's
//! displacements and not their sampling noise (as far as the pairs renew their
//! configuration), so an α that fits noise on one half predicts the other worse, and one
//! that smooths real structure away does too: the prediction error of Stone (1974), with
//! the halves as folds so that the folds' noise is independent where the blocks' is.
//!
//! Why it is not the default: it costs `2 × ALPHAS.len() + 1` solves a window, and on the
//! streamed shear and rotation (44 frames, 20 pairs, seeds 1–5) the RMS mean errors
//! stayed within 0.01 px of α = 0.01's: pairs of one short stream share their cross terms
//! between grains, which both halves then predict alike. Where the PDF is sharp it holds
//! the widths the fixed α spreads ([`ALPHAS`]: a rigidly translated stream). What it
//! gives is α from the data where the pairs do renew, and a measure of how much the
//! choice of α matters for a window (its scores, per α).

use super::operator::Conv;
use super::problem::problem_on;
use super::select::squared_residual;
use super::uncertainty::Block;
use super::{Deconvolution, DeconvolveSettings, Model, deconvolve_near};
use crate::error::Result;
use ndarray::{Array2, ArrayView2};

/// How the regularisation weight α of eq. 3.12 is set per window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum AlphaRule {
    /// `alpha` as given, every window alike (the thesis' 0.01 by default).
    #[default]
    Fixed,
    /// Per window by two-fold cross-validation over the blocks of its pairs ([`ALPHAS`],
    /// [`cross_validated`]); `alpha` where a window has fewer than two blocks. Costs about
    /// `2 × ALPHAS.len() + 1` solves a window.
    CrossValidated,
}

/// The α that [`AlphaRule::CrossValidated`] tries: 10⁻⁵ to 10 by decades, around the
/// thesis' 0.01.
///
/// Why down to 10⁻⁵: any α > 0 spreads a sharp PDF onto its neighbours by about `α/Q` of
/// its mass (Q the data term's curvature for a one-pixel move), and smooth grain
/// textures make Q small. A stream translated rigidly by 4 px a frame (44 frames, 20
/// pairs) read widths 0.40 / 0.51 px along / across at α = 0.01 where the grains have
/// none; with 10⁻³ the grid's floor, cross-validation chose it in every window and left
/// 0.13 / 0.29 px on average; from 10⁻⁵ it chose 10⁻⁵ in 42 of 45 windows and 10⁻⁴ in 3,
/// and left 0.07 / 0.08 px RMS. At 10⁻⁶ the 13² noisy case of the unit tests no longer
/// solves in every fold.
pub const ALPHAS: [f64; 7] = [1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0];

/// A window's cross-validation: the α kept and each α's summed score over both folds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AlphaChoice {
    /// The α of the least score.
    pub alpha: f64,
    /// `(α, ‖C₂ − A₂ * f₁‖² + ‖C₁ − A₁ * f₂‖²)` per α of [`ALPHAS`] that both folds solved.
    pub scores: Vec<(f64, f64)>,
}

/// The pair-weighted mean of A and C over `blocks`.
fn pooled(blocks: &[Block]) -> (Array2<f64>, Array2<f64>) {
    let pairs: usize = blocks.iter().map(|b| b.2).sum();
    let (mut a, mut c) = (Array2::zeros(blocks[0].0.dim()), Array2::zeros(blocks[0].1.dim()));
    for (ab, cb, n) in blocks {
        let w = *n as f64 / pairs.max(1) as f64;
        a.scaled_add(w, ab);
        c.scaled_add(w, cb);
    }
    (a, c)
}

/// The cross-validated α of a window whose full PDF on all its pairs is `full` (giving the
/// support every fold is solved on), from its `blocks`; `None` with fewer than two blocks,
/// a `full` that is not usable, or no α that both folds solved.
///
/// # Errors
/// As [`super::deconvolve`].
pub fn cross_validated(
    blocks: &[Block],
    full: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<Option<AlphaChoice>> {
    if blocks.len() < 2 || !full.status.usable() {
        return Ok(None);
    }
    let k = blocks.len() / 2;
    let folds = [pooled(&blocks[..k]), pooled(&blocks[k..])];
    // Each fold's residual on `full`'s support, whatever α fitted the other: built once.
    let mut scorers = Vec::with_capacity(2);
    for (a, c) in &folds {
        let p = problem_on(a.view(), c.view(), set, Some(full.support))?;
        let op = Conv::new(&p);
        scorers.push((p, op));
    }
    let mut scores = Vec::with_capacity(ALPHAS.len());
    for alpha in ALPHAS {
        let at = DeconvolveSettings { alpha, model: Model::Full, ..*set };
        let mut score = 0.0;
        for (fit, test) in [(0, 1), (1, 0)] {
            let d = deconvolve_near(folds[fit].0.view(), folds[fit].1.view(), &at, full)?;
            if !d.status.usable() {
                score = f64::NAN;
                break;
            }
            let (p, op) = &mut scorers[test];
            score += squared_residual(p, op, &d.f);
        }
        if score.is_finite() {
            scores.push((alpha, score));
        }
    }
    let best = scores.iter().copied().min_by(|x, y| x.1.total_cmp(&y.1));
    Ok(best.map(|(alpha, _)| AlphaChoice { alpha, scores }))
}

/// `full` (the full PDF of `a`, `c` under `set`) solved again on all the pairs with the α
/// its `blocks` choose ([`cross_validated`]), its `seconds` those of every solve; `full`
/// itself where no other α is chosen or the new solve is not usable.
///
/// # Errors
/// As [`super::deconvolve`].
pub fn with_cross_validated_alpha(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    blocks: &[Block],
    full: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<Deconvolution> {
    let t0 = std::time::Instant::now();
    let Some(alpha) = cross_validated(blocks, full, set)?.map(|ch| ch.alpha).filter(|&al| al != full.alpha) else {
        return Ok(full.clone());
    };
    let d = deconvolve_near(a, c, &DeconvolveSettings { alpha, model: Model::Full, ..*set }, full)?;
    if !d.status.usable() {
        return Ok(full.clone());
    }
    // On `full`'s support, so grown where `full`'s was.
    Ok(Deconvolution { seconds: full.seconds + t0.elapsed().as_secs_f64(), grown_from: full.grown_from, ..d })
}

#[cfg(test)]
mod tests {
    use super::super::tests::{noisy, synth};
    use super::super::{Support, deconvolve};
    use super::*;

    /// Eight blocks of a smooth PDF's C, each with its own noise at `noise` × A(0).
    fn blocks_of(f: &Array2<f64>, noise: f64, seed: u64) -> (Array2<f64>, Vec<Array2<f64>>) {
        let (a, c0) = synth(f, 12, 12, 1.6);
        (a, (0..8).map(|b| noisy(&c0, noise, seed + b)).collect())
    }

    #[test]
    fn noisier_blocks_get_a_heavier_regulariser() {
        // A smooth spread over the support, eight blocks with independent noise: at 0.1 % of
        // A(0) the data carry its detail and the thesis' 0.01 predicts the other half best
        // (chosen in each seed, L1 to the truth 0.032–0.034 as fixed); at 5 % a light α
        // fits the folds' noise, which the other half does not share, and α = 1 won in each
        // seed (L1 0.19–0.21 against 0.60–0.64 at 0.01). The choice must rise with the
        // noise, never cost accuracy, and at 5 % at least halve the L1 distance.
        let f = Array2::from_shape_fn((13, 13), |(i, j)| {
            (-((i as f64 - 6.0).powi(2) + (j as f64 - 5.5).powi(2)) / (2.0 * 1.8 * 1.8)).exp()
        });
        let f = &f / f.sum();
        let set = DeconvolveSettings { support: Support::Fixed(6), ..Default::default() };
        for seed in [1u64, 20, 40] {
            let chosen: Vec<f64> = [0.001, 0.05]
                .iter()
                .map(|&noise| {
                    let (a, cs) = blocks_of(&f, noise, seed);
                    let c = cs.iter().fold(Array2::zeros(cs[0].dim()), |s, b| s + b) / 8.0;
                    let full = deconvolve(a.view(), c.view(), &set).unwrap();
                    let blocks: Vec<Block> = cs.iter().map(|b| (a.view(), b.view(), 1)).collect();
                    let choice = cross_validated(&blocks, &full, &set).unwrap().unwrap();
                    assert_eq!(choice.scores.len(), ALPHAS.len(), "seed {seed}, noise {noise}: {:?}", choice.scores);
                    assert!(choice.scores.iter().all(|s| s.1.is_finite() && s.1 >= 0.0));
                    let at =
                        deconvolve(a.view(), c.view(), &DeconvolveSettings { alpha: choice.alpha, ..set }).unwrap();
                    let l1 = |g: &Array2<f64>| (g - &f).mapv(f64::abs).sum();
                    // Never worse than the fixed α, and at 5 % far better.
                    let (cv, fixed) = (l1(&at.f), l1(&full.f));
                    assert!(cv <= fixed + 0.01, "seed {seed}, noise {noise}: L1 {cv:.3} against {fixed:.3}");
                    if noise > 0.01 {
                        assert!(cv < 0.5 * fixed, "seed {seed}: L1 {cv:.3} against α = 0.01's {fixed:.3}");
                    }
                    choice.alpha
                })
                .collect();
            assert!(chosen[1] > chosen[0], "seed {seed}: α {chosen:?} at noise 0.1 % and 5 %");
        }
    }

    #[test]
    fn one_block_has_no_cross_validation() {
        let f = Array2::from_shape_fn((5, 5), |(i, j)| if (i, j) == (2, 3) { 1.0 } else { 0.0 });
        let (a, cs) = blocks_of(&f, 0.01, 3);
        let set = DeconvolveSettings { support: Support::Fixed(2), ..Default::default() };
        let full = deconvolve(a.view(), cs[0].view(), &set).unwrap();
        assert_eq!(cross_validated(&[(a.view(), cs[0].view(), 1)], &full, &set).unwrap(), None);
    }
}
