//! deep velocimetry on rendered radiographs against the exact PDF.

mod common;
use common::*;
use xrheo_core::Warning;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::correlate::pair_starts;
use xrheo_core::deconvolve::{AlphaRule, DeconvolveSettings, Model, Support};
use xrheo_core::pipeline::velocimetry::{ViewDeconvolution, deconvolve_view};
use xrheo_core::stack::Normalisation;
use xrheo_core::synthetic::{SceneSpec, exact_pdf};

type Scene = (SceneSpec, xrheo_core::geom::View, xrheo_core::geom::Grid);

/// The layered shear's correlation settings: 180 px windows, 20 pairs, σ = 2 px high-pass, flat-field
/// log; the rest (pixel-noise removal, symmetric pairs) at their defaults.
fn corr() -> CorrelationSettings {
    CorrelationSettings {
        window: 180,
        pairs: 20,
        max_shift: None,
        highpass: Some(2.0),
        normalisation: Normalisation::Log,
        ..Default::default()
    }
}

/// The PDF support of the cases here but the streamed scenes (which take the defaults):
/// M = 12 (25² displacements).
fn dec() -> DeconvolveSettings {
    DeconvolveSettings { support: Support::Fixed(12), ..Default::default() }
}

/// Renders `scene` (with shot noise of `photons` when given) and deconvolves its view.
fn run(
    scene: Scene,
    corr: &CorrelationSettings,
    photons: Option<f64>,
) -> (SceneSpec, xrheo_core::geom::View, ViewDeconvolution) {
    run_with(scene, corr, &dec(), photons)
}

/// [`run`] with the deconvolution settings `dec`.
fn run_with(
    scene: Scene,
    corr: &CorrelationSettings,
    dec: &DeconvolveSettings,
    photons: Option<f64>,
) -> (SceneSpec, xrheo_core::geom::View, ViewDeconvolution) {
    let (scene, v, grid) = scene;
    let mut st = render_noisy(&scene, &v, photons);
    let r = deconvolve_view(&mut st, &v, &grid, scene.dt, 1, corr, dec, &|_, _, _| {}).unwrap();
    (scene, v, r)
}

/// The rendered layered-shear case (fast solver, σ = 2 px high-pass, flat-field normalisation,
/// 20 pairs), against two truths: the continuum PDF of the prescribed flow (thesis Fig.
/// 3.8b) and the PDF of the grains each window actually holds in the frames the correlation
/// reads ([`grain_pdfs`]). Their difference is sampling — ~64 grains of 45 px per window
/// column do not fill the depth uniformly — and no deconvolution can remove it; the
/// deconvolution's own error is the distance to the grain truth. Measured (the default
/// model keeps the full PDF in every window), symmetric pairs (the default) against the
/// thesis' one-way pairs:
/// - grains: worst |mean error| 0.069 against 0.111 px, |std error| 0.094 against 0.400 px,
///   L1 0.376 against 0.521;
/// - continuum: 0.205 against 0.185 px, 0.200 against 0.307 px, L1 0.392 against 0.523.
///
/// The band model (`model = "band"`: no spread across the rows): grains 0.080 px, 0.104 px,
/// L1 0.205; continuum 0.205 px, 0.182 px, L1 0.233.
///
/// The std bar (0.1 px) is met against the grains; the mean bar (0.05 px) is not, against
/// either truth: at 20 pairs it is the sampling of the cross terms, and
/// [`layered_shear_meets_the_bar_from_200_decorrelated_pairs_and_not_from_20`] meets it from
/// 200 decorrelated pairs. The deconvolution says so itself: its sampling error is 0.074 px
/// (RMS) against a measured RMS mean error of 0.042 px (one way 0.085 against 0.050 px). The
/// assertions guard those figures and that the symmetric pairs are what lowers the spread
/// error.
#[test]
fn layered_shear_mean_and_spread_match_the_exact_pdf() {
    // Worst |mean error|, |std error| and L1 against [continuum, grains].
    let measure = |corr: &CorrelationSettings, dec: &DeconvolveSettings| {
        let (scene, v, r) = run_with(layered_shear(8.0, 201), corr, dec, None);
        let moments = |pdf: &xrheo_core::pdf::Pdf, f: &ndarray::Array2<f64>| {
            xrheo_core::pdf::Pdf { f: f.clone(), ..pdf.clone() }.moments_px()[1]
        };
        let grain_truth = grain_truth(&scene, &v, &r, corr);
        let mut worst = [[0.0f64; 3]; 2];
        for (i, w) in r.pdfs.windows.iter().enumerate() {
            let Some(pdf) = &r.pdfs.pdfs[i] else { panic!("window {:?} unusable: {:?}", w.index, r.flags[i]) };
            let [(mr, _), (mc, sc)] = pdf.moments_px();
            let cont = exact_pdf(&scene, &v, w.center, 180.0, 12, scene.dt);
            let mut line = format!("window {:?}: mean {mc:.3} px, std {sc:.3} px", w.index);
            for (k, (name, truth)) in [("continuum", &cont), ("grains", &grain_truth[i])].into_iter().enumerate() {
                let (tm, ts) = moments(pdf, truth);
                let l1: f64 = (&pdf.f - truth).iter().map(|x| x.abs()).sum();
                line += &format!("; {name} {tm:.3}/{ts:.3} (error {:+.3}/{:+.3}, L1 {l1:.3})", mc - tm, sc - ts);
                worst[k] = [worst[k][0].max((mc - tm).abs()), worst[k][1].max((sc - ts).abs()), worst[k][2].max(l1)];
            }
            eprintln!("{line}");
            assert!(mr.abs() < 0.1, "no motion along rows, got {mr}");
        }
        for (name, [m, s, l1]) in ["continuum", "grains"].into_iter().zip(worst) {
            eprintln!(
                "symmetric {}, model {:?}: against the {name}: worst |mean error| {m:.3} px, |std error| {s:.3} px, L1 {l1:.3}",
                corr.symmetric, dec.model
            );
        }
        let (rms, se) = (rms_mean_error(&r, &grain_truth), r.sampling_error_rms().unwrap().0);
        eprintln!("RMS mean error {rms:.3} px, sampling error estimated {se:.3} px; warnings {:?}", r.warnings);
        (worst, rms, se, r.warnings)
    };
    let ([[cm, cs, cl], [gm, gs, gl]], rms, se, warnings) = measure(&corr(), &dec());
    let ([_, [_, one_way_std, one_way_l1]], ..) = measure(&CorrelationSettings { symmetric: false, ..corr() }, &dec());
    // The band (no spread across the rows) halves the L1 distance; the widths along the
    // motion move by ±0.01 px.
    let band = DeconvolveSettings { model: Model::Band, ..dec() };
    let ([[acm, acs, acl], [agm, ags, agl]], arms, ase, _) = measure(&corr(), &band);
    // The sampling error tracks the measured RMS error, and stays below the
    // warning level (0.1 px) at 20 pairs.
    assert!(se > 0.5 * rms && se < 2.0 * rms, "sampling error {se} against a measured {rms}");
    assert!(warnings.iter().all(|w| !matches!(w, Warning::SamplingError { .. })), "{warnings:?}");
    // Regression guards at the accuracy measured (see above).
    assert!(cm < 0.25 && cs < 0.25 && cl < 0.45, "continuum: {cm} {cs} {cl}");
    assert!(gm < 0.09 && gs < 0.1 && gl < 0.45, "grains: {gm} {gs} {gl}");
    assert!(one_way_std > 2.0 * gs && one_way_l1 > gl + 0.05, "one way: std {one_way_std}, L1 {one_way_l1}");
    assert!(ase > 0.5 * arms && ase < 2.0 * arms, "band: sampling error {ase} against a measured {arms}");
    assert!(acm < 0.25 && acs < 0.25 && acl < 0.3, "band, continuum: {acm} {acs} {acl}");
    assert!(agm < 0.09 && ags < 0.11 && agl < 0.25 && agl < gl - 0.1, "band, grains: {agm} {ags} {agl} (full {gl})");
}

/// Worst |mean error| and |std error| along the columns over the windows against the grain
/// truth `truth` (one PDF per window), and the largest |mean| along the rows. Every window
/// must be usable.
fn worst_errors(r: &ViewDeconvolution, truth: &[ndarray::Array2<f64>]) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for (i, w) in r.pdfs.windows.iter().enumerate() {
        let Some(pdf) = &r.pdfs.pdfs[i] else { panic!("window {:?} unusable: {:?}", w.index, r.flags[i]) };
        let [(mr, _), (mc, sc)] = pdf.moments_px();
        let [_, (tm, ts)] = xrheo_core::pdf::Pdf { f: truth[i].clone(), ..pdf.clone() }.moments_px();
        eprintln!(
            "window {:?}: mean {mc:.3} px (grains {tm:.3}), std {sc:.3} px (grains {ts:.3}), rows {mr:+.3}",
            w.index
        );
        worst = [worst[0].max((mc - tm).abs()), worst[1].max((sc - ts).abs()), worst[2].max(mr.abs())];
    }
    worst
}

/// Too few pairs: 4 pairs over 21 frames of the layered shear leave the per-window means
/// uncertain by more than 0.1 px (measured: an RMS sampling error of 0.140 px), and the
/// deconvolution says so, with the pairs it would take; with the estimate off there is no
/// estimate and no warning. (At 20 pairs the same scene stays silent:
/// [`layered_shear_mean_and_spread_match_the_exact_pdf`].)
#[test]
fn too_few_pairs_raise_the_sampling_warning() {
    let (scene, v, grid) = layered_shear(8.0, 21);
    let st = render(&scene, &v);
    let run = |sampling_error: bool| {
        let corr = CorrelationSettings { pairs: 4, sampling_error, ..corr() };
        deconvolve_view(&mut st.clone(), &v, &grid, scene.dt, 1, &corr, &dec(), &|_, _, _| {}).unwrap()
    };
    let r = run(true);
    let (rms, k) = r.sampling_error_rms().expect("an estimate");
    let w =
        r.warnings.iter().find(|w| matches!(w, Warning::SamplingError { .. })).expect("a sampling warning").to_string();
    eprintln!("4 pairs: sampling error {rms:.3} px over {k} windows; {w}");
    assert!(rms > 0.1 && k == 9, "{rms} over {k} windows");
    assert!(w.contains("the 4 pairs") && w.contains("1/√pairs"), "{w}");
    let off = run(false);
    assert!(off.sampling_error.iter().all(Option::is_none) && off.sampling_error_rms().is_none());
    assert!(off.warnings.iter().all(|w| !matches!(w, Warning::SamplingError { .. })), "{:?}", off.warnings);
    // The blocks change nothing else: the same PDFs with and without them, up to the f32
    // rounding of summing the blocks' correlations instead of all pairs' spectra.
    for (a, b) in r.pdfs.pdfs.iter().zip(&off.pdfs.pdfs) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        let d = (&a.f - &b.f).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(d < 1e-4, "PDFs differ by {d} with the blocks on");
    }
}

/// The same grains, window and settings in a nearly rigid sub-pixel translation (4.3 px per
/// lag, ±1 % through the depth): with one displacement per window the per-window mean and
/// standard deviation meet the 0.05 px / 0.1 px bar with 20 pairs. Measured (2026-12-13):
/// worst |mean error| 0.003 px, worst |std error| 0.059 px against the grains. What the
/// layered shear adds is a spread of displacements through the depth; its shortfall comes
/// with that spread, not with the rendering, correlation or solver. (At a whole-pixel 4.0 px
/// the truth is one bin, std 0.14 px, and α = 0.01 spreads it: the regulariser's own
/// width, which
/// [`a_rigid_stream_is_widened_by_the_fixed_alpha_and_held_by_the_cross_validated_one`]
/// asserts on a 44-frame stream.)
#[test]
fn rigid_sub_pixel_translation_meets_the_mean_and_spread_bar() {
    let (scene, v, r) = run(translation(4.3, 201), &corr(), None);
    let [wm, ws, rows] = worst_errors(&r, &grain_truth(&scene, &v, &r, &corr()));
    assert!(rows < 0.05, "no motion along rows, got {rows}");
    eprintln!("rigid 4.3 px: worst |mean error| {wm:.3} px, |std error| {ws:.3} px");
    assert!(wm < 0.05 && ws < 0.1, "mean {wm}, std {ws}");
}

/// The same rigid translation under photon shot noise, 1000 photons per unattenuated pixel
/// (a relative noise of 3–6 % where the grains attenuate): the pixel-noise spike removal
/// keeps the accuracy bar; without it the noise widens every PDF. Measured (2026-12-13): worst
/// |mean error| 0.003 px and |std error| 0.050 px with the removal, 0.005 / 0.381 px without
/// (one-way pairs: 0.004 / 0.065 against 0.006 / 0.382; at 300 photons 0.129
/// against 0.726, at 10⁴ 0.044 against 0.090).
#[test]
fn rigid_translation_under_shot_noise_meets_the_bar_with_the_noise_spike_removed() {
    let worst = |pixel_noise: bool| {
        let corr = CorrelationSettings { pixel_noise, ..corr() };
        let (scene, v, r) = run(translation(4.3, 201), &corr, Some(1e3));
        (worst_errors(&r, &grain_truth(&scene, &v, &r, &corr)), r.median_pixel_noise().unwrap_or(0.0))
    };
    let (([wm, ws, _], share), ([km, ks, _], _)) = (worst(true), worst(false));
    eprintln!(
        "shot noise, 1000 photons: removed ({:.1} % of A(0)) mean {wm:.3} / std {ws:.3} px; kept {km:.3} / {ks:.3} px",
        100.0 * share
    );
    assert!(wm < 0.05 && ws < 0.1, "with the spike removed: mean {wm}, std {ws}");
    assert!(ks > 2.0 * ws && ks > 0.2, "without the removal the std error should grow: {ks} against {ws}");
    assert!(km < 0.05, "the noise biases no mean: {km}");
}

/// The layered shear in the fully mixed limit: each pair is rendered from its own
/// packing, so no two pairs share a grain configuration, and the truth is the grains' PDF
/// of each pair's packing, averaged. Why: in the streamed scene the grains never rearrange
/// (pure advection, no diffusion), so the pair structure of co-moving neighbours never
/// averages out; the errors of [`layered_shear_mean_and_spread_match_the_exact_pdf`] stall
/// near 0.055 px with more frames. Here they fall as the pairs grow (worst mean / std with
/// symmetric pairs: 0.109 / 0.073 px at 20 pairs, 0.072 / 0.049 at 50, 0.035 / 0.048 at 200,
/// 0.016 / 0.030 at 800; one way 0.153 / 0.560, 0.059 / 0.290, 0.036 / 0.164, 0.016 / 0.050).
/// The accuracy bar (0.05 px mean, 0.1 px std per window) is met from 200 decorrelated pairs:
/// this test asserts it there and that 20 such pairs, the thesis' count, miss it by the
/// sampling of the cross terms (the error at 20 pairs at least 1.5× that at 200; √10 ≈ 3.2
/// for pure 1/√pairs). Measured 2026-12-14: 0.035 / 0.048 px at 200 pairs (along the rows,
/// where nothing moves, the mean within 0.023 px), 50–90 s on 2 cores. The standard
/// deviation along the rows is not asserted: its truth is a single bin, which α = 0.01
/// widens to 0.49 px at 200 pairs (0.86 px at 20) — the regulariser's own width. The RMS mean errors (windows × both image axes) are 0.014 px at 200 pairs and
/// 0.053 px at 20, and the deconvolution's own estimate of them
/// ([`ViewDeconvolution::sampling_error_rms`]) 0.016 and 0.063 px.
#[test]
fn layered_shear_meets_the_bar_from_200_decorrelated_pairs_and_not_from_20() {
    let [wm, ws, rows, rms, se] = independent_layered_shear(200);
    assert!(wm < 0.05 && ws < 0.1 && rows < 0.05, "200 pairs: mean {wm}, std {ws}, rows {rows}");
    let [wm20, ws20, _, rms20, se20] = independent_layered_shear(20);
    assert!(wm20 > 1.5 * wm && wm20 > 0.05, "20 pairs: mean {wm20} against {wm} at 200 (std {ws20})");
    // The estimate tells the user so: it tracks the measured RMS error within
    // a factor of 2 at both counts, and falls with the pairs.
    for (pairs, rms, se) in [(200, rms, se), (20, rms20, se20)] {
        assert!(se > 0.5 * rms && se < 2.0 * rms, "{pairs} pairs: sampling error {se} against a measured {rms}");
    }
    assert!(se20 > 1.5 * se, "estimated sampling error {se20} at 20 pairs, {se} at 200");
}

/// [`layered_shear_meets_the_bar_from_200_decorrelated_pairs_and_not_from_20`] at 800 pairs.
#[test]
#[ignore = "about 5 minutes; run by hand: cargo test --release --test velocimetry -- --ignored"]
fn layered_shear_over_800_independent_configurations_meets_the_bar() {
    let [wm, ws, rows, _, _] = independent_layered_shear(800);
    assert!(wm < 0.05 && ws < 0.1 && rows < 0.05, "mean {wm}, std {ws}, rows {rows}");
}

/// Worst |mean error| and |std error| along the motion, worst |mean| along the rows (no
/// motion), RMS mean error ([`rms_mean_error`]) and the estimated sampling error (RMS), all px, of the layered shear over `pairs` pairs,
/// each from its own packing (seeds 1000, 1001, …), against the averaged grain truth.
fn independent_layered_shear(pairs: usize) -> [f64; 5] {
    use xrheo_core::synthetic::Ensemble;
    let (base, v, grid) = layered_shear(8.0, 2);
    let base = SceneSpec { seed: 1000, ..base };
    let settings = xrheo_core::project::ProjectionSettings { i0: 1.0, supersample: 1, photons: None };
    let ens = Ensemble::new(&base, pairs).unwrap();
    // With 2·pairs frames at lag 1, `pair_starts` picks frames 0, 2, 4, …: each pair is one
    // packing's two frames, rendered on demand (one pair in memory).
    assert_eq!(pair_starts(2 * pairs, 1, pairs).unwrap(), (0..pairs).map(|k| 2 * k).collect::<Vec<_>>());
    let mut st = ens.stack(&v, settings);
    let corr = CorrelationSettings { pairs, ..corr() };
    let r = deconvolve_view(&mut st, &v, &grid, base.dt, 1, &corr, &dec(), &|_, _, _| {}).unwrap();
    let centers: Vec<_> = r.pdfs.windows.iter().map(|w| w.center).collect();
    let truth = ens.truth(&v, &centers, 180.0, 12, corr.symmetric);
    let [wm, ws, rows] = worst_errors(&r, &truth);
    let (rms, se) = (rms_mean_error(&r, &truth), r.sampling_error_rms().unwrap().0);
    eprintln!(
        "{pairs} independent pairs: worst |mean error| {wm:.3} px, |std error| {ws:.3} px; RMS mean error {rms:.3} px, sampling error estimated {se:.3} px"
    );
    [wm, ws, rows, rms, se]
}

/// What [`streamed_errors`] measures of one streamed scene.
struct Streamed {
    /// Per window and image axis: the mean's error against the grain truth, and the
    /// reported error, px per lag.
    errors: Vec<(f64, f64)>,
    /// Per window, along the columns then the rows: the width's (standard deviation's)
    /// error against the grain truth, and its reported error, px per lag.
    widths: [Vec<(f64, f64)>; 2],
    /// The worst |std error| along the columns (the motion) against the grains, px per lag.
    worst_std: f64,
    /// The worst |std error| along the rows, across the motion, where the grains have none.
    worst_across: f64,
    /// Windows that kept the band model (no spread across the rows).
    bands: usize,
    /// The blocks' growth per axis ([`ViewDeconvolution::blocking`]).
    growth: Option<[f64; 2]>,
    /// Warnings raised.
    warnings: usize,
}

/// Renders `scene` with `seed`, deconvolves it under each of `decs` and measures each
/// against its grains.
fn streamed_errors(scene: Scene, seed: u64, decs: &[DeconvolveSettings]) -> Vec<Streamed> {
    let (scene, v, grid) = scene;
    let scene = SceneSpec { seed, ..scene };
    let corr = CorrelationSettings { normalisation: Normalisation::Auto, ..corr() };
    let st = render_noisy(&scene, &v, None);
    decs.iter()
        .map(|dec| {
            let r = deconvolve_view(&mut st.clone(), &v, &grid, scene.dt, 1, &corr, dec, &|_, _, _| {}).unwrap();
            // The defaults: `auto` tries `log` on a stream this short and keeps it, no
            // window's texture staying still under it.
            let n = r.normalisation;
            assert_eq!(n.used, Normalisation::Log, "seed {seed}: {n:?}");
            assert!(n.tried_log && !r.mean_windows.contains(&true), "seed {seed}: {n:?}, {:?}", r.static_fraction);
            measure_streamed(&scene, &v, &r, &corr)
        })
        .collect()
}

/// [`Streamed`] of the deconvolution `r` of `scene`.
fn measure_streamed(
    scene: &SceneSpec,
    v: &xrheo_core::geom::View,
    r: &ViewDeconvolution,
    corr: &CorrelationSettings,
) -> Streamed {
    let truth = grain_truth(scene, v, r, corr);
    let (mut errors, mut worst_std, mut worst_across) = (Vec::new(), 0.0f64, 0.0f64);
    let mut widths = [Vec::new(), Vec::new()];
    let width_error = r.width_error();
    for (i, pdf) in r.pdfs.pdfs.iter().enumerate() {
        let Some(pdf) = pdf else { panic!("window {i} unusable: {:?}", r.flags[i]) };
        let t = xrheo_core::pdf::Pdf { f: truth[i].clone(), ..pdf.clone() }.moments_px();
        let m = pdf.moments_px();
        let e = r.sampling_error[i].expect("an error estimate");
        for k in 0..2 {
            errors.push((m[k].0 - t[k].0, e[k]));
        }
        let w = width_error[i].expect("a width error estimate");
        widths[0].push((m[1].1 - t[1].1, w[1]));
        widths[1].push((m[0].1 - t[0].1, w[0]));
        worst_std = worst_std.max((m[1].1 - t[1].1).abs());
        worst_across = worst_across.max((m[0].1 - t[0].1).abs());
    }
    let bands =
        r.results.iter().flatten().filter(|d| d.model == Model::Band && d.band.is_some_and(|b| b[0] == 0)).count();
    Streamed {
        errors,
        widths,
        worst_std,
        worst_across,
        bands,
        growth: r.blocking.as_ref().map(|b| b.growth),
        warnings: r.warnings.len(),
    }
}

/// Seeds of each streamed scene in [`streamed_scenes_get_error_bars_that_cover_the_error`]:
/// five seeds' shares of errors within twice their error bars range 87.8–98.9 % (four
/// runs of five), so ten are pooled for a figure the seeds do not decide.
const SEEDS: u64 = 10;

/// Streamed scenes, one packing advected as in a real stack (44 frames, 20 pairs, 180 px
/// windows, the defaults: `auto` normalisation, which tries flat-field `log` here and keeps
/// it (the temporal mean biases a stream this short: docs/results.md), automatic support,
/// full PDF), [`SEEDS`] seeds each
/// of the layered shear and of a rotation: the reported sampling error covers the error of
/// the mean against the grains. Pooled over the seeds (180 windows × axes a flow), at
/// least 90 % of the errors lie within twice the reported error, and the reported RMS is
/// within 0.5–2× of the RMS error. The band model (`model = "band"`: their motion lies
/// along the columns) keeps the width across the motion within ½ px of the grains' zero,
/// where the full PDF's is over twice the 0.2 px bar off. The widths' reported errors
/// cover at least 90 % of the widths' errors within twice them along the motion and across
/// it, for both models: the full PDF's width across is too large in every window, a bias
/// its error bar sees through its distance to the Gaussian model
/// ([`xrheo_core::deconvolve::MeanError::model`]). `SEED0=k` runs seeds k…k+9 instead of
/// 1…10.
#[test]
fn streamed_scenes_get_error_bars_that_cover_the_error() {
    for (name, scene) in [("layered shear", layered_shear(8.0, 44)), ("rotation", rotation(44))] {
        let (mut all, mut worst_std, mut worst_across) = (Vec::new(), 0.0f64, 0.0f64);
        let (mut band_all, mut band_along, mut band_across) = (Vec::new(), 0.0f64, 0.0f64);
        let band = DeconvolveSettings { model: Model::Band, ..Default::default() };
        let (mut widths, mut band_widths) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
        let first: u64 = std::env::var("SEED0").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
        for seed in first..first + SEEDS {
            let [default, banded]: [Streamed; 2] =
                streamed_errors(scene.clone(), seed, &[DeconvolveSettings::default(), band]).try_into().ok().unwrap();
            // The motion lies along the columns: every band lies across the rows.
            assert_eq!(banded.bands, 9, "{name}, seed {seed}: {} of 9 bands across the rows", banded.bands);
            band_along = band_along.max(banded.worst_std);
            band_across = band_across.max(banded.worst_across);
            band_all.extend(banded.errors);
            for k in 0..2 {
                widths[k].extend(default.widths[k].iter().copied());
                band_widths[k].extend(banded.widths[k].iter().copied());
            }
            let Streamed { errors: pairs, worst_std: ws, worst_across: wa, growth, warnings, .. } = default;
            let (e2, r2) = pairs.iter().fold((0.0, 0.0), |(a, b), (e, r)| (a + e * e, b + r * r));
            let n = pairs.len() as f64;
            let within = pairs.iter().filter(|(e, r)| e.abs() <= 2.0 * r).count();
            worst_std = worst_std.max(ws);
            worst_across = worst_across.max(wa);
            eprintln!(
                "{name}, seed {seed}: RMS error {:.3} px, reported {:.3} px, {within}/{} within 2×; blocks' growth {growth:?}; worst |std error| {ws:.3} px along, {wa:.3} px across; {} warnings",
                (e2 / n).sqrt(),
                (r2 / n).sqrt(),
                pairs.len(),
                warnings
            );
            all.extend(pairs);
        }
        let n = all.len() as f64;
        let (e2, r2) = all.iter().fold((0.0, 0.0), |(a, b), (e, r)| (a + e * e, b + r * r));
        let (rms, rep) = ((e2 / n).sqrt(), (r2 / n).sqrt());
        let within = all.iter().filter(|(e, r)| e.abs() <= 2.0 * r).count() as f64 / n;
        eprintln!(
            "{name}: RMS error {rms:.3} px, reported {rep:.3} px, {:.1} % within 2×; worst |std error| {worst_std:.3} px along, {worst_across:.3} px across",
            100.0 * within
        );
        let band_within = band_all.iter().filter(|(e, r)| e.abs() <= 2.0 * r).count() as f64 / band_all.len() as f64;
        eprintln!(
            "{name}, band model: {:.1} % within 2×; worst |std error| {band_along:.3} px along, {band_across:.3} px across",
            100.0 * band_within
        );
        // The widths' errors: along the motion the reported error covers the error; across
        // it, where the grains have no spread, the full PDF's width is too large in every
        // window, and its error bar covers that through the distance to the Gaussian.
        let cover = |w: &[(f64, f64)]| {
            let n = w.len() as f64;
            let (e2, r2) = w.iter().fold((0.0, 0.0), |(a, b), (e, r)| (a + e * e, b + r * r));
            (w.iter().filter(|(e, r)| e.abs() <= 2.0 * r).count() as f64 / n, (e2 / n).sqrt(), (r2 / n).sqrt())
        };
        let mut covered = [[0.0; 3]; 4];
        for (i, (what, w)) in
            [("full", &widths[0]), ("band", &band_widths[0]), ("full", &widths[1]), ("band", &band_widths[1])]
                .into_iter()
                .enumerate()
        {
            let (within, rms, rep) = cover(w);
            covered[i] = [within, rms, rep];
            eprintln!(
                "{name}, {what} PDF: width {}: RMS error {rms:.3} px, reported {rep:.3} px, {:.1} % within 2×; mean error {:+.3} px",
                if i < 2 { "along the motion" } else { "across it" },
                100.0 * within,
                w.iter().map(|x| x.0).sum::<f64>() / w.len() as f64
            );
        }
        for (i, what) in [(0, "full"), (1, "band"), (2, "full"), (3, "band")] {
            let [within, rms, rep] = covered[i];
            assert!(within >= 0.9, "{name}: {what}: {:.1} % of the widths within twice their error", 100.0 * within);
            assert!(rep > 0.5 * rms, "{name}: {what}: widths' error reported {rep} against an RMS error {rms}");
        }
        assert!(widths[1].iter().all(|w| w.0 > 0.0), "{name}: the full PDF's width across the motion is biased high");
        // The full PDF spreads up to 0.6–0.8 px across the motion here, over twice the
        // 0.2 px bar; the band holds it within ½ px (a sub-pixel offset's own two lines),
        // covered by its error bars.
        assert!(worst_across > 0.4, "{name}: the full PDF's worst |std error| across the motion {worst_across}");
        assert!(band_across < 0.5, "{name}: the band's worst |std error| across the motion {band_across}");
        assert!(band_within >= 0.9, "{name}: band: {:.1} % within twice the reported error", 100.0 * band_within);
        assert!(within >= 0.9, "{name}: {:.1} % within twice the reported error", 100.0 * within);
        assert!(rep > 0.5 * rms && rep < 2.0 * rms, "{name}: reported {rep} against an RMS error {rms}");
    }
}

/// A stream translated rigidly, 4 px a frame down the columns (44 frames, 20 pairs, two
/// seeds; [`translation`]): the grains' PDF is one point (0.14 px wide along the motion
/// from the ±1 % of velocity through the depth). The fixed α = 0.01 spreads every window's PDF
/// onto its neighbours, its width too large by over 0.3 px along and across the motion (a
/// failure regime of the default, docs/results.md; measured 0.35–0.43 and 0.45–0.55 px over
/// seeds 1–3); α cross-validated per window over 10⁻⁵…10 holds every width within 0.2 px
/// (−0.11…0.15 and 0.03…0.16 px over seeds 1–5). The means are within 0.02 px of the step
/// under both (worst 0.014 px).
#[test]
fn a_rigid_stream_is_widened_by_the_fixed_alpha_and_held_by_the_cross_validated_one() {
    let cv = DeconvolveSettings { alpha_rule: AlphaRule::CrossValidated, ..Default::default() };
    for seed in [1, 2] {
        let [fixed, chosen]: [Streamed; 2] =
            streamed_errors(translation(4.0, 44), seed, &[DeconvolveSettings::default(), cv]).try_into().ok().unwrap();
        for (what, s) in [("fixed α", &fixed), ("cross-validated α", &chosen)] {
            let worst = s.errors.iter().fold(0.0f64, |w, (e, _)| w.max(e.abs()));
            assert!(worst <= 0.02, "seed {seed}, {what}: worst |mean error| {worst:.3} px");
        }
        let spread = |w: &[(f64, f64)]| w.iter().map(|(e, _)| *e).fold(f64::INFINITY, f64::min);
        let worst = |w: &[(f64, f64)]| w.iter().fold(0.0f64, |m, (e, _)| m.max(e.abs()));
        for (k, axis) in ["along", "across"].iter().enumerate() {
            let (least, held) = (spread(&fixed.widths[k]), worst(&chosen.widths[k]));
            eprintln!(
                "rigid stream, seed {seed}, width {axis} the motion: fixed α least error {least:+.3} px; cross-validated worst |error| {held:.3} px"
            );
            assert!(
                least > 0.3,
                "seed {seed}: the fixed α's widths {axis} the motion are no longer spread ({least:+.3} px)"
            );
            assert!(held <= 0.2, "seed {seed}: cross-validated widths {axis} the motion off by {held:.3} px");
        }
    }
}
