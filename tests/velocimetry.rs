//! Issue 3: deep velocimetry on rendered radiographs against the exact PDF.

mod common;
use common::*;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::correlate::{pair_starts, window_frames};
use xrheo_core::deconvolve::{DeconvolveSettings, Support};
use xrheo_core::pipeline::velocimetry::{ViewDeconvolution, deconvolve_view};
use xrheo_core::scene::{SceneSpec, exact_pdf, grain_pdfs};

type Scene = (SceneSpec, xrheo_core::geom::View, xrheo_core::geom::Grid);

/// Issue 3's correlation settings: 180 px windows, 20 pairs, σ = 2 px high-pass, flat-field
/// log; the rest (pixel-noise removal, symmetric pairs) at their defaults.
fn corr() -> CorrelationSettings {
    CorrelationSettings {
        window: 180,
        pairs: 20,
        max_shift: None,
        highpass: Some(2.0),
        normalisation: xrheo_core::stack::Normalisation::Log,
        ..Default::default()
    }
}

/// The PDF support every case here uses: M = 12 (25² displacements).
fn dec() -> DeconvolveSettings {
    DeconvolveSettings { support: Support::Fixed(12), ..Default::default() }
}

/// Renders `scene` (with shot noise of `photons` when given) and deconvolves its view.
fn run(
    scene: Scene,
    corr: &CorrelationSettings,
    photons: Option<f64>,
) -> (SceneSpec, xrheo_core::geom::View, ViewDeconvolution) {
    let (scene, v, grid) = scene;
    let mut st = render_noisy(&scene, &v, photons);
    let r = deconvolve_view(&mut st, &v, &grid, scene.dt, 1, corr, &dec(), &|_, _, _| {}).unwrap();
    (scene, v, r)
}

/// The grains' PDFs of `r`'s windows, over the frames whose windows `corr` read.
fn grain_truth(
    scene: &SceneSpec,
    v: &xrheo_core::geom::View,
    r: &ViewDeconvolution,
    corr: &CorrelationSettings,
) -> Vec<ndarray::Array2<f64>> {
    let starts = pair_starts(scene.frames, 1, corr.pairs).unwrap();
    let frames = window_frames(&starts, 1, corr.symmetric);
    let centers: Vec<_> = r.pdfs.windows.iter().map(|w| w.center).collect();
    grain_pdfs(scene, v, &centers, 180.0, 12, scene.dt, &frames).unwrap()
}

/// Issue 3's rendered case (fast solver, σ = 2 px high-pass, flat-field normalisation,
/// 20 pairs), against two truths: the continuum PDF of the prescribed flow (thesis Fig.
/// 3.8b) and the PDF of the grains each window actually holds in the frames the correlation
/// reads ([`grain_pdfs`]). Their difference is sampling — ~64 grains of 45 px per window
/// column do not fill the depth uniformly — and no deconvolution can remove it; the
/// deconvolution's own error is the distance to the grain truth. Measured (2026-12-13,
/// session 9), symmetric pairs (the default) against the thesis' one-way pairs:
/// - grains: worst |mean error| 0.069 against 0.111 px, |std error| 0.094 against 0.400 px,
///   L1 0.376 against 0.521;
/// - continuum: 0.205 against 0.185 px, 0.200 against 0.307 px, L1 0.392 against 0.523.
///
/// The std bar (0.1 px) is met against the grains; the mean bar (0.05 px) is not, against
/// either truth. The assertions guard those figures and that the symmetric pairs are what
/// lowers the spread error.
#[test]
fn layered_shear_mean_and_spread_match_the_exact_pdf() {
    // Worst |mean error|, |std error| and L1 against [continuum, grains].
    let measure = |corr: &CorrelationSettings| {
        let (scene, v, r) = run(layered_shear(8.0, 201), corr, None);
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
                "symmetric {}: against the {name}: worst |mean error| {m:.3} px, |std error| {s:.3} px, L1 {l1:.3}",
                corr.symmetric
            );
        }
        worst
    };
    let [[cm, cs, cl], [gm, gs, gl]] = measure(&corr());
    let [_, [_, one_way_std, one_way_l1]] = measure(&CorrelationSettings { symmetric: false, ..corr() });
    // Regression guards at the accuracy measured (see above).
    assert!(cm < 0.25 && cs < 0.25 && cl < 0.45, "continuum: {cm} {cs} {cl}");
    assert!(gm < 0.09 && gs < 0.1 && gl < 0.45, "grains: {gm} {gs} {gl}");
    assert!(one_way_std > 2.0 * gs && one_way_l1 > gl + 0.05, "one way: std {one_way_std}, L1 {one_way_l1}");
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

/// The same grains, window and settings in a nearly rigid sub-pixel translation (4.3 px per
/// lag, ±1 % through the depth): with one displacement per window the per-window mean and
/// standard deviation meet issue 3's 0.05 px / 0.1 px with 20 pairs. Measured (2026-12-13):
/// worst |mean error| 0.003 px, worst |std error| 0.059 px against the grains. What the
/// layered shear adds is a spread of displacements through the depth; its shortfall comes
/// with that spread, not with the rendering, correlation or solver. (At a whole-pixel 4.0 px
/// the truth is one bin, std 0.14 px, and α = 0.01 spreads it to 0.54 px — the
/// regulariser's own width; measured once with this scene, not asserted.)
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
/// keeps issue 3's bar; without it the noise widens every PDF. Measured (2026-12-13): worst
/// |mean error| 0.003 px and |std error| 0.050 px with the removal, 0.005 / 0.381 px without
/// (session 8, one-way pairs: 0.004 / 0.065 against 0.006 / 0.382; at 300 photons 0.129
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

/// Issue 3's layered shear in the fully mixed limit: each of 800 pairs is rendered from its
/// own packing, so no two pairs share a grain configuration, and the truth is the grains' PDF
/// of each pair's packing, averaged. Why: in the streamed scene the grains never rearrange
/// (pure advection, no diffusion), so the pair structure of co-moving neighbours never
/// averages out; the errors of [`layered_shear_mean_and_spread_match_the_exact_pdf`] stall
/// near 0.055 px with more frames. Here they fall as the pairs grow (worst mean / std with
/// symmetric pairs: 0.109 / 0.073 px at 20 pairs, 0.072 / 0.049 at 50, 0.035 / 0.048 at 200;
/// one way 0.153 / 0.560, 0.059 / 0.290, 0.036 / 0.164) and meet the 0.05 / 0.1 px bar at
/// 800. Measured (2026-12-13, about 5 minutes on 2 cores, so not in CI): worst |mean error|
/// 0.016 px, |std error| 0.030 px (one way, session 8: 0.016 / 0.050 px).
#[test]
#[ignore = "about 5 minutes; run by hand: cargo test --release --test velocimetry -- --ignored"]
fn layered_shear_over_independent_configurations_meets_the_bar() {
    use xrheo_core::project::{ProjectionSettings, radiograph};
    use xrheo_core::scene::{advance, pack};
    let pairs = 800;
    let (base, v, grid) = layered_shear(8.0, 2);
    let settings = ProjectionSettings { i0: 1.0, supersample: 1, photons: None };
    let mut frames = Vec::with_capacity(2 * pairs);
    let specs: Vec<SceneSpec> = (0..pairs).map(|k| SceneSpec { seed: 1000 + k as u64, ..base.clone() }).collect();
    for s in &specs {
        let mut ps = pack(s).unwrap();
        frames.push(radiograph(&ps, &v, &settings).unwrap());
        advance(s, &mut ps, s.dt);
        frames.push(radiograph(&ps, &v, &settings).unwrap());
    }
    // With 2·pairs frames at lag 1, `pair_starts` picks frames 0, 2, 4, …: each pair is one
    // packing's two frames.
    assert_eq!(pair_starts(2 * pairs, 1, pairs).unwrap(), (0..pairs).map(|k| 2 * k).collect::<Vec<_>>());
    let mut st = xrheo_core::stack::MemoryStack::new(frames, "independent").unwrap();
    let corr = CorrelationSettings { pairs, ..corr() };
    let r = deconvolve_view(&mut st, &v, &grid, base.dt, 1, &corr, &dec(), &|_, _, _| {}).unwrap();
    let centers: Vec<_> = r.pdfs.windows.iter().map(|w| w.center).collect();
    let mut truth = vec![ndarray::Array2::<f64>::zeros((25, 25)); centers.len()];
    for s in &specs {
        let frames = window_frames(&[0], 1, corr.symmetric);
        for (t, g) in truth.iter_mut().zip(grain_pdfs(s, &v, &centers, 180.0, 12, s.dt, &frames).unwrap()) {
            t.scaled_add(1.0 / pairs as f64, &g);
        }
    }
    let [wm, ws, _] = worst_errors(&r, &truth);
    eprintln!("{pairs} independent pairs: worst |mean error| {wm:.3} px, |std error| {ws:.3} px");
    assert!(wm < 0.05 && ws < 0.1, "mean {wm}, std {ws}");
}
