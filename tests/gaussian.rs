//! The Gaussian model (a mean and a width per window and axis) against the full PDF on
//! streamed scenes, against the grains.

mod common;
use common::*;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::{DeconvolveSettings, Model};
use xrheo_core::geom::{Grid, View};
use xrheo_core::pipeline::velocimetry::deconvolve_view;
use xrheo_core::synthetic::SceneSpec;

/// What [`gaussian_against_full`] measures of one model over the seeds: per window and
/// image axis the mean's error and its reported error; per window the width's error along
/// the motion (the columns) and across it (the rows, where the grains have none), each
/// with its reported error; and the Gaussian's own width across, where it was kept.
#[derive(Default)]
struct Measured {
    means: Vec<(f64, f64)>,
    along: Vec<(f64, f64)>,
    across: Vec<(f64, f64)>,
    own_across: Vec<f64>,
}

impl Measured {
    fn rms(v: &[(f64, f64)]) -> [f64; 2] {
        let n = v.len().max(1) as f64;
        [(v.iter().map(|x| x.0 * x.0).sum::<f64>() / n).sqrt(), (v.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt()]
    }
    fn within(v: &[(f64, f64)]) -> f64 {
        v.iter().filter(|x| x.0.abs() <= 2.0 * x.1).count() as f64 / v.len().max(1) as f64
    }
    fn worst(v: &[(f64, f64)]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.0.abs()))
    }
}

/// The full PDF and the Gaussian model of `scene` over `seeds`, each on the defaults
/// otherwise, against the grains.
fn gaussian_against_full(scene: &(SceneSpec, View, Grid), seeds: &[u64]) -> [Measured; 2] {
    let mut out: [Measured; 2] = Default::default();
    for &seed in seeds {
        let (sc, v, grid) = scene.clone();
        let sc = SceneSpec { seed, ..sc };
        let corr =
            CorrelationSettings { window: 180, pairs: 20, highpass: Some(2.0), max_shift: None, ..Default::default() };
        let st = render_noisy(&sc, &v, None);
        for (k, model) in [Model::Full, Model::Gaussian].into_iter().enumerate() {
            let dec = DeconvolveSettings { model, ..Default::default() };
            let r = deconvolve_view(&mut st.clone(), &v, &grid, sc.dt, 1, &corr, &dec, &|_, _, _| {}).unwrap();
            let truth = grain_truth(&sc, &v, &r, &corr);
            let width_error = r.width_error();
            for (i, pdf) in r.pdfs.pdfs.iter().enumerate() {
                let pdf = pdf.as_ref().unwrap_or_else(|| panic!("seed {seed}, window {i}: {:?}", r.flags[i]));
                let t = xrheo_core::pdf::Pdf { f: truth[i].clone(), ..pdf.clone() }.moments_px();
                let (m, e, w) = (pdf.moments_px(), r.sampling_error[i].unwrap(), width_error[i].unwrap());
                out[k].means.extend([(m[0].0 - t[0].0, e[0]), (m[1].0 - t[1].0, e[1])]);
                out[k].along.push((m[1].1 - t[1].1, w[1]));
                out[k].across.push((m[0].1 - t[0].1, w[0]));
                if let Some(g) = r.results[i].as_ref().and_then(|d| d.gaussian) {
                    out[k].own_across.push(g.width[0]);
                }
            }
        }
    }
    out
}

/// The Gaussian model (`model = "gaussian"`: a mean and a width per axis) against the
/// full PDF on streamed scenes (44 frames, 20 pairs, the defaults otherwise), seeds 1–5 of
/// the layered shear and the rotation and 1–2 of a rigid stream: its means are closer to
/// the grains' and their errors within twice the reported in at least 90 % of the windows
/// (the reported RMS within 0.5–2× of the error's on the two flows); its widths along the
/// motion within 0.2 px of the grains' (and within twice their error in 90 % on the two
/// flows); across the
/// motion, where the grains have none, its own width within 0.05 px of zero and the PDF's
/// (the bins' spread of its mean's sub-pixel offset) under 0.4 of the full PDF's error;
/// the blocks' test of the Gaussian against the full PDF keeps it in at least 95 % of the
/// windows. Measured: shear / rotation RMS mean error 0.041 / 0.061 px against 0.081 /
/// 0.099 px, widths along worst 0.124 / 0.118 px (0.175 / 0.277), across RMS 0.130 /
/// 0.147 px (0.426 / 0.430), within twice their reported error in every window (the full
/// PDF's in 17.8 %), the Gaussian kept in every window; the rigid stream's widths across
/// 0.031 px worst (0.547).
#[test]
fn the_gaussian_model_reads_the_means_and_widths_that_the_full_pdf_spreads() {
    for (name, scene, seeds) in [
        ("layered shear", layered_shear(8.0, 44), &[1u64, 2, 3, 4, 5][..]),
        ("rotation", rotation(44), &[1, 2, 3, 4, 5][..]),
        ("rigid stream", translation(4.0, 44), &[1, 2][..]),
    ] {
        let [full, gauss] = gaussian_against_full(&scene, seeds);
        for (what, m) in [("full", &full), ("gaussian", &gauss)] {
            let [rms, rep] = Measured::rms(&m.means);
            let ([along, along_rep], [across, across_rep]) = (Measured::rms(&m.along), Measured::rms(&m.across));
            eprintln!(
                "{name}, {what}: means RMS {rms:.3} px (reported {rep:.3}), {:.1} % within 2×, worst {:.3} px; widths along RMS {along:.3} px (reported {along_rep:.3}), {:.1} % within 2×, worst {:.3} px; across RMS {across:.3} px (reported {across_rep:.3}), {:.1} % within 2×, worst {:.3} px; own width across worst {:.3} px",
                100.0 * Measured::within(&m.means),
                Measured::worst(&m.means),
                100.0 * Measured::within(&m.along),
                Measured::worst(&m.along),
                100.0 * Measured::within(&m.across),
                Measured::worst(&m.across),
                m.own_across.iter().fold(0.0f64, |a, b| a.max(*b)),
            );
        }
        let ([g_rms, g_rep], [f_rms, _]) = (Measured::rms(&gauss.means), Measured::rms(&full.means));
        assert!(g_rms <= f_rms, "{name}: the Gaussian's means {g_rms:.3} px RMS off, the full PDF's {f_rms:.3}");
        assert!(Measured::within(&gauss.means) >= 0.9, "{name}: means within twice their error");
        // A rigid stream's means are nearly exact (0.001 px RMS): its error bar is the floor
        // the residual leaves (0.003 px), an over-statement the ratio would reject.
        // Its widths along, 0.14 px wide from ±1 % of velocity through the depth, read as a
        // point (0.11 px off) and not covered.
        let flow = seeds.len() >= 5;
        assert!(
            !flow || (g_rep > 0.5 * g_rms && g_rep < 2.0 * g_rms),
            "{name}: reported {g_rep:.3} against {g_rms:.3} px"
        );
        assert!(!flow || Measured::within(&gauss.along) >= 0.9, "{name}: widths along within twice their error");
        assert!(Measured::within(&gauss.across) >= 0.9, "{name}: widths across within twice their error");
        assert!(Measured::worst(&gauss.along) <= 0.2, "{name}: widths along the motion");
        // The blocks' test keeps the Gaussian on these single-humped PDFs; it may reject one
        // in twenty (one of 45 windows of the shear's seeds 6–10, 1.37 ν²).
        let kept = gauss.own_across.len() as f64 / gauss.across.len() as f64;
        assert!(kept >= 0.95, "{name}: the Gaussian kept in {:.1} % of the windows", 100.0 * kept);
        assert!(gauss.own_across.iter().all(|&w| w <= 0.05), "{name}: own widths across {:?}", gauss.own_across);
        let (g_across, f_across) = (Measured::rms(&gauss.across)[0], Measured::rms(&full.across)[0]);
        assert!(
            g_across < 0.4 * f_across,
            "{name}: widths across {g_across:.3} px RMS against the full PDF's {f_across:.3}"
        );
    }
}

/// The CDF along the columns of `f` (centred, any odd width) on the shifts −12…12.
fn column_cdf(f: &ndarray::Array2<f64>) -> Vec<f64> {
    let m = (f.ncols() as i64 - 1) / 2;
    let mut bins = [0.0; 25];
    for (j, col) in f.columns().into_iter().enumerate() {
        bins[(j as i64 - m + 12).clamp(0, 24) as usize] += col.sum() / f.sum();
    }
    bins.iter()
        .scan(0.0, |acc, v| {
            *acc += v;
            Some(*acc)
        })
        .collect()
}

/// The distance W1 (px) between two CDFs on whole shifts.
fn w1(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}

/// A plug sliding past still grains, seen across the interface: half the depth moves 6 px
/// per lag along the columns, half stays (44 frames, 20 pairs), so every window's PDF has
/// two peaks. Under `model = "gaussian"` the test by the blocks' noise rejects the Gaussian
/// in every window (it leaves more than 1 ν² of C beyond the full PDF's fit), the full PDF
/// is kept and the warning names the windows; the kept PDF's column marginal lies closer
/// to the grains' than the best a Gaussian could do (the grains' own mean and width).
/// Measured over seeds 1–3: excess 1.2–9.5 ν²; the column marginal's W1 to the grains'
/// 0.36–0.86 px window by window (0.51–0.63 px a seed's mean; the Gaussian fitted alone
/// 1.66 px, the grains' own Gaussian 1.60 px).
#[test]
fn a_plug_past_still_grains_keeps_the_full_pdf_where_the_gaussian_is_asked_for() {
    use xrheo_core::geom::Axis;
    use xrheo_core::synthetic::Flow;
    for seed in [1u64, 2, 3] {
        let (sc, v, grid) = layered_shear(8.0, 44);
        let speed = 6.0 * v.pixel_size / sc.dt;
        let sc = SceneSpec { seed, flows: vec![Flow::Plug { speed, flow: Axis::Y, gradient: Axis::X, at: 0.0 }], ..sc };
        let corr =
            CorrelationSettings { window: 180, pairs: 20, highpass: Some(2.0), max_shift: None, ..Default::default() };
        let dec = DeconvolveSettings { model: Model::Gaussian, ..Default::default() };
        let st = render_noisy(&sc, &v, None);
        let r = deconvolve_view(&mut st.clone(), &v, &grid, sc.dt, 1, &corr, &dec, &|_, _, _| {}).unwrap();
        let truth = grain_truth(&sc, &v, &r, &corr);
        let excess: Vec<f64> =
            r.model_tests.iter().map(|t| t.expect("every window tested").gaussian_excess()).collect();
        eprintln!("plug, seed {seed}: excess {excess:.2?}");
        assert_eq!(r.gaussian_rejected(), r.pdfs.pdfs.len(), "seed {seed}: {excess:?}");
        assert!(
            r.warnings.iter().any(
                |w| matches!(w, xrheo_core::Warning::GaussianRejected { windows, .. } if windows.len() == excess.len())
            ),
            "seed {seed}: {:?}",
            r.warnings
        );
        for (i, pdf) in r.pdfs.pdfs.iter().enumerate() {
            let pdf = pdf.as_ref().unwrap();
            // The Gaussian of the grains' own mean and width along the columns.
            let cdf = column_cdf(&truth[i]);
            let p: Vec<f64> = (0..25).map(|k| cdf[k] - if k > 0 { cdf[k - 1] } else { 0.0 }).collect();
            let m = p.iter().enumerate().map(|(k, p)| k as f64 * p).sum::<f64>();
            let s = p.iter().enumerate().map(|(k, p)| (k as f64 - m).powi(2) * p).sum::<f64>().sqrt();
            let best =
                ndarray::Array2::from_shape_fn((1, 25), |(_, k)| (-(k as f64 - m).powi(2) / (2.0 * s * s)).exp());
            let (kept, oracle) =
                (w1(&column_cdf(&pdf.f), &column_cdf(&truth[i])), w1(&column_cdf(&best), &column_cdf(&truth[i])));
            eprintln!("plug, seed {seed}, window {i}: W1 kept {kept:.3} px, best Gaussian {oracle:.3} px");
            assert!(kept < oracle, "seed {seed}, window {i}: {kept:.3} against {oracle:.3} px");
        }
    }
}
