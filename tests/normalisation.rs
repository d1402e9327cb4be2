//! `auto` normalisation on short streams: flat-field `log` where nothing stays still, the
//! temporal mean where texture that does not move sits in some windows.

mod common;
use common::*;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::DeconvolveSettings;
use xrheo_core::pipeline::velocimetry::{ViewDeconvolution, deconvolve_view, static_level};
use xrheo_core::stack::{FrameSource, MemoryStack, Normalisation};
use xrheo_core::synthetic::SceneSpec;

/// `st` seen through a still wall: every frame dimmed by `exp(−0.8 s(j))`, s a logistic step
/// 5 px wide at column 75 (inside the left column of windows), as a container's edge
/// blurred by the source.
fn behind_a_wall(st: &mut MemoryStack) -> MemoryStack {
    let frames = (0..st.len())
        .map(|k| {
            let mut f = st.frame(k).unwrap();
            for ((_, j), x) in f.indexed_iter_mut() {
                let s = 1.0 / (1.0 + (-(j as f64 - 75.0) / 5.0).exp());
                *x *= (-0.8 * s).exp() as f32;
            }
            f
        })
        .collect();
    MemoryStack::new(frames, "behind a wall").unwrap()
}

/// The 44-frame streamed layered shear (20 pairs, 180 px windows, the default
/// deconvolution), seeds 1–2. Plain, `auto` tries `log` and keeps it in every window (their
/// static fractions under it 0.08–0.16), and its RMS mean error against the grains is
/// under 0.8 of the mean's (measured 0.079 / 0.093 against 0.152 / 0.136 px). Behind a
/// still, blurred wall edge (0.06–0.08 % of a frame still, too little for the mean's pass
/// to refuse `log`), the wall's column of windows reads static fractions of 0.55–0.57
/// under `log`, which biases their means (RMS 0.322 / 0.361 px over the view under `log`);
/// `auto` divides those three by the mean, which removes the wall exactly, and keeps `log`
/// in the other six: RMS 0.084 / 0.074 px, under 0.6 of `log`'s and below the mean's
/// (0.152 / 0.136 px) for the whole view.
#[test]
fn auto_normalisation_takes_log_on_a_short_stream_and_the_mean_where_a_wall_stays_still() {
    let run = |st: &MemoryStack, scene: &SceneSpec, norm: Normalisation| -> (ViewDeconvolution, f64) {
        let (_, v, grid) = layered_shear(8.0, 44);
        let corr = CorrelationSettings { window: 180, pairs: 20, normalisation: norm, ..Default::default() };
        let dec = DeconvolveSettings::default();
        let r = deconvolve_view(&mut st.clone(), &v, &grid, scene.dt, 1, &corr, &dec, &|_, _, _| {}).unwrap();
        let e = rms_mean_error(&r, &grain_truth(scene, &v, &r, &corr));
        (r, e)
    };
    let level = static_level(20);
    for seed in [1u64, 2] {
        let (scene, v, _) = layered_shear(8.0, 44);
        let scene = SceneSpec { seed, ..scene };
        let mut plain = render(&scene, &v);
        let (auto, e_auto) = run(&plain, &scene, Normalisation::Auto);
        let (_, e_mean) = run(&plain, &scene, Normalisation::MeanIntensity);
        let n = auto.normalisation;
        eprintln!("seed {seed}, plain: {n:?}; RMS mean error {e_auto:.3} px, under the mean {e_mean:.3} px");
        assert!(n.used == Normalisation::Log && n.tried_log, "seed {seed}: {n:?}");
        assert!(!auto.mean_windows.contains(&true), "seed {seed}: {:?}", auto.static_fraction);
        assert!(e_auto < 0.8 * e_mean, "seed {seed}: {e_auto:.3} px under auto against {e_mean:.3} px under the mean");

        let walled = behind_a_wall(&mut plain);
        let (auto, e_auto) = run(&walled, &scene, Normalisation::Auto);
        let (log, e_log) = run(&walled, &scene, Normalisation::Log);
        let (_, e_mean) = run(&walled, &scene, Normalisation::MeanIntensity);
        let n = auto.normalisation;
        let still: Vec<bool> = log.static_fraction.iter().map(|s| s.is_some_and(|s| s > level)).collect();
        eprintln!(
            "seed {seed}, behind a wall: {n:?}, by the mean {:?}; RMS mean error {e_auto:.3} px, under log {e_log:.3} px, under the mean {e_mean:.3} px",
            auto.mean_windows
        );
        assert!(n.used == Normalisation::Log && n.tried_log, "seed {seed}: {n:?}");
        assert_eq!(auto.mean_windows, still, "seed {seed}: the windows static under log");
        let wall: Vec<usize> = (0..9).filter(|&i| still[i]).collect();
        assert_eq!(wall, [0, 3, 6], "seed {seed}: the wall's column of windows: {:?}", log.static_fraction);
        assert!(e_auto < 0.6 * e_log, "seed {seed}: {e_auto:.3} px under auto against {e_log:.3} px under log");
        assert!(e_auto < e_mean, "seed {seed}: {e_auto:.3} px under auto against {e_mean:.3} px under the mean");
    }
}
