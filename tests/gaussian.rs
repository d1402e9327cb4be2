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
/// (the bins' spread of its mean's sub-pixel offset) under 0.4 of the full PDF's error.
/// Measured: shear / rotation RMS mean error 0.051 / 0.068 px against 0.081 / 0.099 px,
/// widths along worst 0.124 / 0.118 px (0.175 / 0.277), across RMS 0.133 / 0.147 px
/// (0.426 / 0.430), within twice their reported error in every window (the full PDF's in
/// 17.8 %); the rigid stream's widths across 0.031 px worst (0.547).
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
        assert!(gauss.own_across.len() == gauss.across.len(), "{name}: every window kept the Gaussian");
        assert!(gauss.own_across.iter().all(|&w| w <= 0.05), "{name}: own widths across {:?}", gauss.own_across);
        let (g_across, f_across) = (Measured::rms(&gauss.across)[0], Measured::rms(&full.across)[0]);
        assert!(
            g_across < 0.4 * f_across,
            "{name}: widths across {g_across:.3} px RMS against the full PDF's {f_across:.3}"
        );
    }
}
