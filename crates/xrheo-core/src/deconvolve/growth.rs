//! Growing the automatic support where a PDF piles up on its edge.

use super::problem::support_cap;
use super::{Deconvolution, DeconvolveSettings, PILE_UP, Status, fit_with, outer_peak};
use crate::error::Result;
use ndarray::ArrayView2;

/// Pixels by which [`super::deconvolve`] grows an automatic support at a time, on each
/// axis whose PDF piles up on its edge.
pub const GROWTH: usize = 2;

/// [`super::Support::Auto`]'s support grown where the PDF `d` piles up on its edge: each axis
/// whose outer lines hold the pile-up ([`piled_axes`]) widened by [`GROWTH`] and the window
/// solved again, until nothing piles up or the shifts give no room (half the correlation's
/// range, where the pipeline may correlate the window again at a larger one). In steps,
/// not by doubling: a support well beyond the PDF lets the noise back in (doubling read
/// the 44-frame streamed shear's worst width along the motion 0.414 px off, steps of 2 px
/// 0.263 px, seeds 1–10).
///
/// Why: the automatic support is sized tight, with a 1 px margin beyond the spread that
/// C shows ([`super::auto_support`]), because every support point beyond the PDF is room for
/// noise that the constraint `f ≥ 0` can only turn into spread; a PDF that runs beyond it
/// says so by piling up on its edge, and then gets the room it needs.
pub(super) fn grown(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    set: &DeconvolveSettings,
    mut d: Deconvolution,
) -> Result<Deconvolution> {
    let (from, cap, mut seconds) = (d.support, support_cap(a, set).map(|m| m.max(1)), 0.0);
    // Each step widens at least one axis, by GROWTH or up to its cap: this many steps
    // reach both caps.
    for _ in 0..=cap[0] + cap[1] {
        let axes = piled_axes(&d, set.edge_mass);
        let want: [usize; 2] = std::array::from_fn(|k| {
            if axes[k] { (d.support[k] + GROWTH).min(cap[k]).max(d.support[k]) } else { d.support[k] }
        });
        if want == d.support {
            break;
        }
        seconds += d.seconds;
        d = fit_with(a, c, set, Some(want), None)?;
    }
    // The seconds of every support tried.
    Ok(Deconvolution { grown_from: (d.support != from).then_some(from), seconds: seconds + d.seconds, ..d })
}

/// Per axis (rows, columns), whether `d` piles its probability up on that axis' outer
/// lines: more than `edge_mass` on the support's outer ring, and a density on those lines
/// of at least [`PILE_UP`] of the PDF's peak ([`super::edge_peak`]).
fn piled_axes(d: &Deconvolution, edge_mass: f64) -> [bool; 2] {
    if d.edge_mass <= edge_mass || d.status == Status::NoData {
        return [false; 2];
    }
    let peak = d.f.iter().fold(0.0f64, |m, &v| m.max(v));
    std::array::from_fn(|k| peak > 0.0 && outer_peak(&d.f, k) >= PILE_UP * peak)
}

#[cfg(test)]
mod tests {
    use super::super::tests::synth;
    use super::super::{Model, Support, deconvolve};
    use super::*;
    use ndarray::Array2;

    fn moments(f: &Array2<f64>) -> (f64, f64) {
        let m = (f.ncols() / 2) as f64;
        let col: Vec<f64> = f.columns().into_iter().map(|c| c.sum()).collect();
        let mean: f64 = col.iter().enumerate().map(|(j, p)| (j as f64 - m) * p).sum();
        (mean, col.iter().enumerate().map(|(j, p)| (j as f64 - m - mean).powi(2) * p).sum::<f64>().sqrt())
    }

    /// A spread 0…8 px along the columns seen through a wide A (σ = 4 px): C is barely
    /// wider than A, so the automatic support stops short of the spread, the PDF piles up
    /// on its edge, and the columns alone are grown until it holds the spread (mean 4 px,
    /// width √(80/12) = 2.582 px), as the first support does not (grown: 3.997, 2.577 px).
    #[test]
    fn a_spread_beyond_the_automatic_support_grows_it_along_its_axis_only() {
        let mut f_true = Array2::zeros((21, 21));
        for j in 10..=18 {
            f_true[[10, j]] = 1.0 / 9.0;
        }
        let (a, c) = synth(&f_true, 20, 12, 4.0);
        let set = DeconvolveSettings::default();
        assert_eq!(set.support, Support::Auto);
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        let from = d.grown_from.expect("the support grown");
        assert_eq!(d.support[0], from[0], "rows grown: {:?} from {from:?}", d.support);
        assert!(d.support[1] >= 8 && d.support[1] > from[1], "columns {:?} from {from:?}", d.support);
        let (mean, width) = moments(&d.f);
        let truth = (80.0f64 / 12.0).sqrt();
        assert!((mean - 4.0).abs() < 0.01 && (width - truth).abs() < 0.01, "grown: mean {mean}, width {width}");
        let first = fit_with(a.view(), c.view(), &set, Some(from), None).unwrap();
        let (m0, w0) = moments(&first.f);
        // On the first support (measured: ±2 × ±7 px) the spread is cut: mean 3.984, width 2.537 px.
        assert!(m0 < 4.0 - 0.01 && truth - w0 > 0.03, "on the first support: mean {m0}, width {w0}");
        assert!(piled_axes(&first, set.edge_mass) == [false, true], "{:?}", piled_axes(&first, set.edge_mass));
        // The band is fitted once, on the support the full PDF grew to.
        let band = deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Band, ..set }).unwrap();
        assert_eq!((band.model, band.support, band.grown_from), (Model::Band, d.support, d.grown_from));
        // Inside its support a PDF is left as it is.
        let mut point = Array2::zeros((21, 21));
        point[[10, 12]] = 1.0;
        let (a, c) = synth(&point, 20, 12, 4.0);
        assert_eq!(deconvolve(a.view(), c.view(), &set).unwrap().grown_from, None);
    }

    /// A failure regime, reported: a Gaussian PDF (σ = 2.5 px, centred 3 px along the
    /// columns) seen through a σ = 3 px A. C's half-maximum width sizes the automatic
    /// support short of its tails (±3 × ±6 px), growth on pile-ups stops at ±5 × ±8 px
    /// with 18.6 % of the probability pushed onto the edge below the pile-up's height (L1
    /// to the truth 0.354): the edge-tail warning's case (`edge_mass` above the setting,
    /// `edge_peak` below [`PILE_UP`]). A fixed support that holds the tails recovers it
    /// (±10 px: L1 0.023). Growing on such tails too was measured and not kept
    /// (docs/results.md): noise fitted at the largest shifts looks the same.
    #[test]
    fn a_tail_cut_short_by_the_automatic_support_is_warned_and_a_larger_support_holds_it() {
        let m = 15usize;
        let f_true = Array2::from_shape_fn((2 * m + 1, 2 * m + 1), |(i, j)| {
            let (r, c) = (i as f64 - m as f64, j as f64 - m as f64 - 3.0);
            (-(r * r + c * c) / (2.0 * 2.5 * 2.5)).exp()
        });
        let f_true = &f_true / f_true.sum();
        let (a, c) = synth(&f_true, 30, 12, 3.0);
        let set = DeconvolveSettings::default();
        let l1 = |d: &Deconvolution| {
            let s = d.support;
            f_true
                .indexed_iter()
                .map(|((i, j), &v)| {
                    let (r, c) = (i as isize - m as isize + s[0] as isize, j as isize - m as isize + s[1] as isize);
                    let inside = r >= 0 && c >= 0 && (r as usize) <= 2 * s[0] && (c as usize) <= 2 * s[1];
                    (v - if inside { d.f[[r as usize, c as usize]] } else { 0.0 }).abs()
                })
                .sum::<f64>()
        };
        let auto = deconvolve(a.view(), c.view(), &set).unwrap();
        assert!(auto.grown_from.is_some() && piled_axes(&auto, set.edge_mass) == [false; 2], "{:?}", auto.support);
        assert!(
            auto.edge_mass > 0.1 && auto.edge_peak < PILE_UP,
            "{} on the edge, {} of the peak",
            auto.edge_mass,
            auto.edge_peak
        );
        let fixed = deconvolve(a.view(), c.view(), &DeconvolveSettings { support: Support::Fixed(10), ..set }).unwrap();
        assert!(l1(&auto) > 0.3 && l1(&fixed) < 0.05, "L1 {} on {:?}, {} on ±10", l1(&auto), auto.support, l1(&fixed));
    }
}
