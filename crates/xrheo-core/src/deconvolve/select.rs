//! The Gaussian model against the noise its window's pairs show; and the band model.
//!
//! [`simplest`] keeps the Gaussian model ([`super::gaussian`], a mean and a width per
//! axis) where it explains C as well as the full PDF within the noise of C's mean,
//! `‖C − A*g‖² − ‖C − A*f‖² ≤ ν²` (the discrepancy principle, Morozov 1966, applied to the
//! choice of model instead of α), with `ν²` the batch-means variance of the blocks of the
//! pairs: `ν² = B/(B−1) Σ_b w_b² ‖e_b − ē‖²`, `e_b = (C_b − C) − (A_b − A)*f` over the
//! fitted shifts, `w_b` a block's share of the pairs; the full PDF where it does not.
//! Why: a PDF of two peaks (a plug sliding past still grains, two velocities through the
//! depth) has more shape than a mean and a width, and the Gaussian reads it as one broad
//! hump (the column marginal's distance to the grains', W1, 1.66 px at 6 px apart against
//! the full PDF's 0.51–0.63 px); there the excess read 1.2–9.5 ν² in every window, on the
//! streamed shear and rotation at most 1.37 ν² (median 0.12, one window of 198 above 1).
//! [`Model::Gaussian`] takes it in the pipeline wherever the pairs give two blocks or more.
//! [`Model::Auto`] does not: the shape the test cannot see still reaches the matching.
//! The same test of the one-point model (`‖C − A*δ‖²`, kept in [`ModelTest::rigid`]) kept
//! the point in 23 of 27 windows of a real radiograph moved rigidly, but also in 36 of 117
//! windows of the demo's rotation, whose PDFs spread through the depth, and the demo's
//! matched tangential slope fell from 0.998 to 0.950; the Gaussian's test, on the quick
//! demo's three views, kept the Gaussian in all 108 windows, the matched field's RMS
//! error improved (u, v, w 0.059, 0.055, 0.058 → 0.038, 0.048, 0.051 of v_max) but the
//! widths' RMS error grew from 0.078 to 0.124 px and the slope moved from 1.025 to 0.903
//! (docs/results.md).
//!
//! [`Model::Band`] (asked for, never chosen): `f` confined to the two neighbouring rows (or
//! columns) of the support that hold the full PDF's mean, so that it keeps a sub-pixel
//! offset across them but no spread beyond them; the axis whose band leaves the smaller
//! residual. For motion with no spread across one image axis (a shear or a rotation whose
//! velocity lies along the other seen across its depth, the flow down a silo or a chute).
//! Why: the full PDF has (2M+1)² free points, and on a short stream the cross terms between
//! grains that the pairs share give it mass where the grains have none: on streamed scenes
//! moving along the columns it spread 1.0–1.4 px across the rows (a larger α spreads it
//! further, 1.7–2.0 px at α = 1), the band at most 0.40 px. Why not chosen by the same
//! test: on those scenes the band read −0.01–0.19 ν², but on the demo's rotation seen
//! along its axis, whose PDFs spread across both image axes, 0.02–0.70 ν²: kept there, it
//! doubled the demo's RMS width error (0.098 → 0.195 px).

use super::interior::solve_clarabel_set;
use super::operator::Conv;
use super::problem::{Problem, problem_on};
use super::uncertainty::{Block, block_residuals};
use super::{Deconvolution, DeconvolveSettings, Model, Status, gaussian_from, gaussian_only, rigid_only};
use crate::error::Result;
use ndarray::{Array2, ArrayView2};

/// What the choice between the models measured of one window ([`simplest`]): `‖C − A*f‖²`
/// of each model over the fitted shifts, and the noise `ν²` of C's mean they are compared
/// against.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelTest {
    /// The blocks' noise `ν²` of C's mean over the fitted shifts.
    pub noise: f64,
    /// The full PDF's squared residual.
    pub full: f64,
    /// The one-point model's.
    pub rigid: f64,
    /// The Gaussian model's ([`Model::Gaussian`]), on the full PDF's support.
    #[serde(default)]
    pub gaussian: f64,
}

impl ModelTest {
    /// `(‖C − A*g‖² − ‖C − A*f‖²) / ν²`: how much more of C the Gaussian `g` leaves than the
    /// full PDF `f`, in units of the noise of C's mean; the Gaussian holds at 1 or less.
    pub fn gaussian_excess(&self) -> f64 {
        (self.gaussian - self.full) / self.noise.max(1e-300)
    }
}

/// `‖C − A*f‖²` over `p`'s fitted shifts.
pub(super) fn squared_residual(p: &Problem, op: &mut Conv, f: &Array2<f64>) -> f64 {
    let mut r = Array2::zeros(p.c.dim());
    op.apply(f, &mut r);
    r -= &p.c;
    r.iter().map(|v| v * v).sum::<f64>()
}

/// The model kept for `full` (the full PDF of `a`, `c` as [`super::deconvolve`] gave it
/// with `set`) by the noise of `blocks`: the Gaussian, fitted on `full`'s support, where
/// it holds within the noise, else `full`; with what was measured. `full` itself where the
/// blocks are fewer than two or the full PDF is not usable.
///
/// # Errors
/// As [`super::deconvolve`].
pub fn simplest(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    blocks: &[Block],
    full: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<(Deconvolution, Option<ModelTest>)> {
    if blocks.len() < 2 || !full.status.usable() || full.model != Model::Full {
        return Ok((full.clone(), None));
    }
    let t0 = std::time::Instant::now();
    let p = problem_on(a, c, set, Some(full.support))?;
    let mut op = Conv::new(&p);
    let Some(noise) = block_noise(a, c, blocks, &full.f, set, full.support)? else { return Ok((full.clone(), None)) };
    let rr_full = squared_residual(&p, &mut op, &full.f);
    // The one-point fit is the Gaussian's start, and its residual is kept for the record.
    let point = rigid_only(&p, t0);
    let rr_rigid = squared_residual(&p, &mut op, &point.f);
    let g = gaussian_from(&p, &mut op, point.rigid.map_or([0.0; 2], |r| r.displacement), t0);
    let rr_gaussian = squared_residual(&p, &mut op, &g.f);
    let test = ModelTest { noise, full: rr_full, rigid: rr_rigid, gaussian: rr_gaussian };
    if g.status.usable() && test.gaussian_excess() <= 1.0 {
        return Ok((Deconvolution { grown_from: full.grown_from, seconds: full.seconds + g.seconds, ..g }, Some(test)));
    }
    Ok((full.clone(), Some(test)))
}

/// How far the full PDF `full` of `a`, `c` (as [`super::deconvolve`] gave it with `set`)
/// lies from the Gaussian model fitted to the same C on its support: per axis (rows,
/// columns) `|mean_f − mean_g|` and `|σ_f − σ_g|`, pixels per lag, the PDFs' binned
/// moments. `None` where `full` is not the usable full PDF or the Gaussian fit is not
/// usable. What [`MeanError::model`](super::MeanError::model) holds.
///
/// Why the Gaussian: its mean and width are free parameters that the noise moves both
/// ways, where the full PDF's constraint `f ≥ 0` makes spread of it; on the 44-frame
/// streamed shear and rotation (seeds 1–10, 20 pairs) twice the full PDF's reported mean
/// errors covered 93.9 / 90.6 % of the errors and its widths' across the motion 11–18 %;
/// with each error at least this distance, 100 / 99.4 % and 98.9 %, the means' reported
/// RMS 1.28 / 1.10× the error's (docs/results.md).
///
/// # Errors
/// As [`super::deconvolve`].
pub fn disagreement(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    full: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<Option<([f64; 2], [f64; 2])>> {
    if !full.status.usable() || full.model != Model::Full {
        return Ok(None);
    }
    let g = gaussian_only(&problem_on(a, c, set, Some(full.support))?, std::time::Instant::now());
    if !g.status.usable() {
        return Ok(None);
    }
    let (mf, mg) = (mean_and_width(&full.f), mean_and_width(&g.f));
    Ok(Some((std::array::from_fn(|k| (mf[k].0 - mg[k].0).abs()), std::array::from_fn(|k| (mf[k].1 - mg[k].1).abs()))))
}

/// The mean and standard deviation of `f` per axis (rows, columns), in support indices.
fn mean_and_width(f: &Array2<f64>) -> [(f64, f64); 2] {
    let mass = f.sum().max(1e-300);
    std::array::from_fn(|k| {
        let at = |ij: (usize, usize)| [ij.0, ij.1][k] as f64;
        let mean = f.indexed_iter().map(|(ij, v)| at(ij) * v).sum::<f64>() / mass;
        let var = f.indexed_iter().map(|(ij, v)| (at(ij) - mean).powi(2) * v).sum::<f64>() / mass;
        (mean, var.max(0.0).sqrt())
    })
}

/// The band model ([`Model::Band`]) from `full`, the full PDF of `a`, `c` under `set`:
/// the two lines across either axis that hold `full`'s mean, the axis whose band leaves the
/// smaller residual. `full` itself where it is not usable or both axes have one point.
///
/// # Errors
/// As [`super::deconvolve`].
pub fn band(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    full: &Deconvolution,
    set: &DeconvolveSettings,
) -> Result<Deconvolution> {
    if !full.status.usable() {
        return Ok(full.clone());
    }
    let t0 = std::time::Instant::now();
    let p = problem_on(a, c, set, Some(full.support))?;
    let mut op = Conv::new(&p);
    let mean = moments(&full.f, p.m);
    let mut best: Option<(f64, Array2<f64>, Status, [usize; 2])> = None;
    for (axis, &centre) in mean.iter().enumerate() {
        if let Some((f, status, first)) = band_fit(&p, &mut op, axis, centre)
            && status.usable()
        {
            let rr = squared_residual(&p, &mut op, &f);
            if best.as_ref().is_none_or(|b| rr < b.0) {
                best = Some((rr, f, status, [axis, first]));
            }
        }
    }
    let Some((_, f, status, lines)) = best else { return Ok(full.clone()) };
    let fit = p.objective_by(&mut op, &f);
    let seconds = full.seconds + t0.elapsed().as_secs_f64();
    Ok(Deconvolution {
        band: Some(lines),
        grown_from: full.grown_from,
        ..Deconvolution::of(&p, f, status, fit, seconds, Model::Band)
    })
}

/// The mean of `f` per axis, in support indices, held to the support of half-widths `m`.
fn moments(f: &Array2<f64>, m: [usize; 2]) -> [f64; 2] {
    let mw = mean_and_width(f);
    std::array::from_fn(|k| mw[k].0.clamp(0.0, 2.0 * m[k] as f64))
}

/// The PDF of eq. 3.12 confined to the two lines across `axis` (rows for 0) that hold
/// `centre` (a support index), with the first of the two; `None` on an axis of one point.
fn band_fit(p: &Problem, op: &mut Conv, axis: usize, centre: f64) -> Option<(Array2<f64>, Status, usize)> {
    let n = p.n();
    if n[axis] < 2 {
        return None;
    }
    let first = (centre.floor().max(0.0) as usize).min(n[axis] - 2);
    let set: Vec<usize> = (0..n[0] * n[1])
        .filter(|&i| {
            let line = [i / n[1], i % n[1]][axis];
            line == first || line == first + 1
        })
        .collect();
    let mut f0 = Array2::zeros((n[0], n[1]));
    for &i in &set {
        f0[(i / n[1], i % n[1])] = 1.0 / set.len() as f64;
    }
    solve_clarabel_set(p, op, &set, &f0).map(|(f, s, _)| (f, s, first))
}

/// `ν²`: the batch-means variance of C's mean over the fitted shifts, from how each block's
/// correlations depart from `f`'s model of the whole (see the module's text); `None`
/// with fewer than two blocks.
fn block_noise(
    a: ArrayView2<f64>,
    c: ArrayView2<f64>,
    blocks: &[Block],
    f: &Array2<f64>,
    set: &DeconvolveSettings,
    support: [usize; 2],
) -> Result<Option<f64>> {
    if blocks.len() < 2 {
        return Ok(None);
    }
    let parts = block_residuals(a, c, blocks, f, set, support)?;
    let b = parts.len() as f64;
    let mean = parts.iter().fold(Array2::<f64>::zeros(parts[0].1.dim()), |acc, (w, r)| acc + &(r * *w));
    let ss: f64 = parts.iter().map(|(w, r)| w * w * (r - &mean).iter().map(|v| v * v).sum::<f64>()).sum();
    Ok(Some(ss * b / (b - 1.0)))
}

#[cfg(test)]
mod tests {
    use super::super::tests::{noisy, pdf_mean, synth};
    use super::super::{Support, deconvolve, rigid};
    use super::*;
    /// Eight blocks of C with their own noise (`noise` × A(0)) around C = A * f, and their mean:
    /// the whole a window's pairs give.
    fn noisy_blocks(f: &Array2<f64>, noise: f64, seed: u64) -> (Array2<f64>, Array2<f64>, Vec<Array2<f64>>) {
        let (a, c0) = synth(f, 12, 12, 1.6);
        let blocks: Vec<Array2<f64>> = (0..8).map(|b| noisy(&c0, noise, seed + b)).collect();
        let c = blocks.iter().fold(Array2::zeros(c0.dim()), |s, b| s + b) / 8.0;
        (a, c, blocks)
    }

    /// The windows the tests take: a point; a spread along the columns on one row (a shear
    /// seen across its depth); a spread across both axes; a mixed window, half still, half
    /// moved by (2, 3) px.
    fn cases() -> Vec<(&'static str, Array2<f64>)> {
        let along = Array2::from_shape_fn((13, 13), |(i, j)| {
            if i == 7 { (-((j as f64 - 7.5).powi(2)) / (2.0 * 1.5 * 1.5)).exp() } else { 0.0 }
        });
        let wide = Array2::from_shape_fn((13, 13), |(i, j)| {
            (-((i as f64 - 5.0).powi(2) + (j as f64 - 6.5).powi(2)) / (2.0 * 1.4 * 1.4)).exp()
        });
        let mut mixed = Array2::zeros((13, 13));
        mixed[[6, 6]] = 0.5;
        mixed[[8, 9]] = 0.5;
        vec![
            ("point", rigid::point_pdf([6, 6], [1.3, -2.6])),
            ("along the columns", &along / along.sum()),
            ("spread", &wide / wide.sum()),
            ("mixed", mixed),
        ]
    }

    /// The settings every case takes: the defaults on a ±6 px support.
    fn settings() -> DeconvolveSettings {
        DeconvolveSettings { support: Support::Fixed(6), ..Default::default() }
    }

    #[test]
    fn the_gaussian_is_kept_where_the_noise_allows_and_the_full_pdf_elsewhere() {
        // A point, a spread along one axis and one across both are Gaussians (the point of
        // width zero); the mixed window's two points are not.
        for ((name, f), model) in
            cases().into_iter().zip([Model::Gaussian, Model::Gaussian, Model::Gaussian, Model::Full])
        {
            for seed in [1u64, 50, 99] {
                let (a, c, blocks) = noisy_blocks(&f, 0.01, seed);
                let views: Vec<Block> = blocks.iter().map(|b| (a.view(), b.view(), 1)).collect();
                let full =
                    deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Full, ..settings() }).unwrap();
                let (kept, test) = simplest(a.view(), c.view(), &views, &full, &settings()).unwrap();
                let t = test.expect("eight blocks give a test");
                eprintln!("{name}, seed {seed}: {:?} kept; {t:?}", kept.model);
                assert_eq!(kept.model, model, "{name}, seed {seed}: {t:?}");
                assert!(kept.status.usable() && (kept.f.sum() - 1.0).abs() < 1e-9);
                let (m, truth) = (pdf_mean(&kept.f), pdf_mean(&f));
                assert!((m[0] - truth[0]).hypot(m[1] - truth[1]) < 0.05, "{name}: mean {m:?} against {truth:?}");
            }
        }
        // Fewer than two blocks give no test, and the full PDF stays.
        let (a, c, _) = noisy_blocks(&rigid::point_pdf([6, 6], [0.5, 0.5]), 0.01, 3);
        let full = deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Full, ..settings() }).unwrap();
        let (kept, test) = simplest(a.view(), c.view(), &[], &full, &settings()).unwrap();
        assert!(test.is_none() && kept == full);
    }

    /// The full PDF's distance to the Gaussian, noiseless: its means within 0.01 px of the
    /// Gaussian's where the PDF is one (a point, a spread along one axis, one across both),
    /// over 0.05 px where it is two points (whose Gaussian reads one hump); none for the
    /// one-point model.
    #[test]
    fn the_distance_to_the_gaussian_is_small_where_the_pdf_is_one() {
        for (name, f) in cases() {
            let (a, c, _) = noisy_blocks(&f, 0.0, 1);
            let full =
                deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Full, ..settings() }).unwrap();
            let (mean, width) = disagreement(a.view(), c.view(), &full, &settings()).unwrap().expect("a distance");
            eprintln!("{name}: distance of the means {mean:?}, of the widths {width:?}");
            if name == "mixed" {
                assert!(mean.iter().any(|&d| d > 0.05), "{name}: {mean:?}");
            } else {
                assert!(mean.iter().all(|&d| d < 0.01), "{name}: {mean:?}");
            }
            let point =
                deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Rigid, ..settings() }).unwrap();
            assert!(disagreement(a.view(), c.view(), &point, &settings()).unwrap().is_none());
        }
    }

    #[test]
    fn the_band_lies_on_two_lines_across_the_axis_without_spread() {
        // Noiseless: the band over the rows holds the spread along the columns exactly; a
        // PDF spread across both axes forced onto a band shows it in the residual.
        for (name, f) in cases() {
            let (a, c, _) = noisy_blocks(&f, 0.0, 1);
            let set = DeconvolveSettings { model: Model::Band, ..settings() };
            let b = deconvolve(a.view(), c.view(), &set).unwrap();
            let full =
                deconvolve(a.view(), c.view(), &DeconvolveSettings { model: Model::Full, ..settings() }).unwrap();
            assert_eq!(b.model, Model::Band, "{name}");
            let [axis, first] = b.band.expect("the band's lines");
            let lines: Vec<usize> =
                (0..13).filter(|&i| if axis == 0 { b.f.row(i).sum() } else { b.f.column(i).sum() } > 0.0).collect();
            assert!(lines.iter().all(|&l| l == first || l == first + 1), "{name}: lines {lines:?} from {first}");
            let (m, truth) = (pdf_mean(&b.f), pdf_mean(&f));
            eprintln!("{name}: band across axis {axis}, residual {:.2e} (full {:.2e})", b.residual, full.residual);
            match name {
                "point" | "along the columns" => {
                    assert!((m[0] - truth[0]).hypot(m[1] - truth[1]) < 0.02, "{name}: mean {m:?} against {truth:?}");
                    assert!(
                        b.residual < 2.0 * full.residual + 1e-3,
                        "{name}: {} against {}",
                        b.residual,
                        full.residual
                    );
                    if name == "along the columns" {
                        assert_eq!(axis, 0, "no spread across the rows");
                    }
                }
                _ => assert!(b.residual > 5.0 * full.residual, "{name}: {} against {}", b.residual, full.residual),
            }
        }
    }
}
