//! where velocimetry fails, xrheo says so instead of returning plausible numbers.
//!
//! A synthetic camera films a texture of Beer–Lambert "grains" sliding along the columns by
//! a known number of pixels per frame, with optional multiplicative noise. Nine 64 px
//! windows; every regime checks the same promise: a window is either flagged (and warned
//! about) or its mean displacement is right.

mod common;

use ndarray::{Array2, s};
use xrheo_core::Warning;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::{DeconvolveSettings, Support};
use xrheo_core::geom::Grid;
use xrheo_core::pipeline::velocimetry::{Flag, ViewDeconvolution, deconvolve_view};
use xrheo_core::stack::{FnSource, Normalisation};

struct Film {
    /// Grain radius (px) and peak attenuation of each grain.
    radius: f64,
    contrast: f64,
    /// Columns moved per frame.
    shift: usize,
    /// Relative intensity noise (standard deviation).
    noise: f64,
    /// Columns `< flat_left` show an empty field (no grains, no noise).
    flat_left: usize,
}

const N: usize = 256;
const FRAMES: usize = 40;

fn xorshift(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn run(film: &Film, support: usize) -> ViewDeconvolution {
    run_with(film, support, Normalisation::Log)
}

fn run_with(film: &Film, support: usize, normalisation: Normalisation) -> ViewDeconvolution {
    run_settings(film, normalisation, DeconvolveSettings { support: Support::Fixed(support), ..Default::default() })
}

fn run_settings(film: &Film, normalisation: Normalisation, dec: DeconvolveSettings) -> ViewDeconvolution {
    run_full(film, normalisation, dec, Correlation::default())
}

/// The correlation settings the tests vary: the two the noise sweep does (defaults: both
/// on) and the shift range (default ±16 px; `None`: from the data).
#[derive(Clone, Copy)]
struct Correlation {
    pixel_noise: bool,
    symmetric: bool,
    max_shift: Option<usize>,
}

impl Default for Correlation {
    fn default() -> Self {
        let d = CorrelationSettings::default();
        Correlation { pixel_noise: d.pixel_noise, symmetric: d.symmetric, max_shift: Some(16) }
    }
}

fn run_full(film: &Film, normalisation: Normalisation, dec: DeconvolveSettings, c: Correlation) -> ViewDeconvolution {
    let grid = Grid { lower: [-1.0, -96.0, -96.0], upper: [1.0, 96.0, 96.0], cells: [1, 3, 3] };
    run_on(film, normalisation, dec, c, &grid)
}

fn run_on(
    film: &Film,
    normalisation: Normalisation,
    dec: DeconvolveSettings,
    c: Correlation,
    grid: &Grid,
) -> ViewDeconvolution {
    let w = N + FRAMES * film.shift;
    let mut rnd = xorshift(0x9E37_79B9_7F4A_7C15);
    let mut att = Array2::<f64>::zeros((N, w));
    let reach = (4.0 * film.radius).ceil() as isize;
    for _ in 0..(N * w) / ((2.0 * film.radius).powi(2).max(1.0) as usize * 3).max(1) {
        let (r0, c0) = (rnd() * N as f64, rnd() * w as f64);
        for r in (r0 as isize - reach).max(0)..(r0 as isize + reach + 1).min(N as isize) {
            for c in (c0 as isize - reach).max(0)..(c0 as isize + reach + 1).min(w as isize) {
                let d2 = (r as f64 - r0).powi(2) + (c as f64 - c0).powi(2);
                att[[r as usize, c as usize]] += film.contrast * (-d2 / (film.radius * film.radius)).exp();
            }
        }
    }
    let texture = att.mapv(|a| (-a).exp());
    let (shift, noise, flat) = (film.shift, film.noise, film.flat_left);
    let mut src = FnSource::new(FRAMES, [N, N], "film", move |k| {
        let c0 = (FRAMES - k) * shift;
        let mut rnd = xorshift(1 + k as u64 * 7919);
        let mut normal = move || {
            let (u, v) = (rnd().max(1e-300), rnd());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let mut f = texture.slice(s![.., c0..c0 + N]).mapv(|v| v as f32);
        for ((_, c), v) in f.indexed_iter_mut() {
            *v = if c < flat { 0.5 } else { (*v as f64 * (1.0 + noise * normal())).max(1e-3) as f32 };
        }
        Ok(f)
    });
    // View "x": columns along +Y, rows along −Z, 1 length unit per pixel, centred on 0.
    let view = common::view("x", "+X", "+Y", "-Z", 1.0, N, [0.0, 0.0, 0.0]);
    let corr = CorrelationSettings {
        window: 64,
        pairs: 20,
        max_shift: c.max_shift,
        normalisation,
        pixel_noise: c.pixel_noise,
        symmetric: c.symmetric,
        ..Default::default()
    };
    deconvolve_view(&mut src, &view, grid, 1.0, 1, &corr, &dec, &|_, _, _| {}).unwrap()
}

/// Mean displacement (columns) of each usable window; None for flagged ones.
fn means(r: &ViewDeconvolution) -> Vec<Option<f64>> {
    r.pdfs.pdfs.iter().map(|p| p.as_ref().map(|p| p.moments_px()[1].0)).collect()
}

fn grains(shift: usize, noise: f64) -> Film {
    Film { radius: 3.0, contrast: 0.4, shift, noise, flat_left: 0 }
}

#[test]
fn clean_texture_is_measured_everywhere() {
    let r = run(&grains(2, 0.0), 6);
    let m = means(&r);
    assert!(m.iter().all(|m| m.is_some_and(|m| (m - 2.0).abs() < 0.15)), "{m:?}");
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn noise_sweep_never_returns_a_silent_wrong_displacement() {
    // Noise relative to the intensity; the grains' own contrast is ~1 − e^−0.4 ≈ 0.33.
    let (mut report, mut estimates, mut worsts) = (Vec::new(), Vec::new(), Vec::new());
    for noise in [0.0, 0.05, 0.1, 0.2, 0.4, 0.8] {
        let r = run(&grains(2, noise), 6);
        let m = means(&r);
        let usable: Vec<f64> = m.iter().flatten().copied().collect();
        let worst = usable.iter().map(|m| (m - 2.0).abs()).fold(0.0, f64::max);
        let q = r.quality.iter().sum::<f64>() / r.quality.len() as f64;
        let sampling = r.sampling_error_rms().map(|e| e.0);
        report.push(format!(
            "noise {noise}: quality {q:.3}, {}/9 usable, worst |mean − 2| {worst:.3} px, sampling error {sampling:.4?} px",
            usable.len(),
        ));
        // The promise: flagged (with a warning naming it) or right.
        assert!(worst < 0.5, "noise {noise}: a usable window is off by {worst:.3} px ({m:?})");
        if usable.len() < 9 {
            assert!(
                r.warnings.iter().any(|w| matches!(w, Warning::TexturePoor { .. })),
                "noise {noise}: {:?}",
                r.warnings
            );
        } else {
            estimates.push(sampling.expect("an estimate where all windows are usable"));
            worsts.push(worst);
        }
    }
    // Where every window is usable (0, 5 and 10 % noise) the sampling error grows with the
    // noise, covers the worst mean error within a factor of 2 and stays below its warning
    // level. Measured: 0.0135, 0.0140, 0.0165 px against worst mean errors of 0.000, 0.010,
    // 0.020 px. Without noise it is the residual the regulariser leaves on the whole-pixel
    // shift, read as noise: an over-statement, never an under-statement.
    assert!(estimates.len() == 3 && estimates.windows(2).all(|w| w[1] > w[0]), "{estimates:?}");
    assert!(estimates.iter().zip(&worsts).all(|(e, w)| *w <= 2.0 * e), "{estimates:?} against {worsts:?}");
    assert!(estimates.iter().all(|&e| e < xrheo_core::pipeline::velocimetry::SAMPLING_WARNING), "{estimates:?}");
    eprintln!("{}", report.join("\n"));
    // Quality falls with noise, and the noisiest film is rejected, not measured.
    let last = run(&grains(2, 0.8), 6);
    assert!(last.flags.iter().filter(|f| **f == Some(Flag::LowQuality)).count() >= 5, "{:?}", last.flags);
}

#[test]
fn noise_changes_the_pdfs_smoothly() {
    // the same noise pattern at doubling strengths (up to 10 % of the intensity,
    // where all nine windows stay usable) must move each PDF smoothly away from the
    // noiseless one. Measured, mean L1 change at 0.625 %, 1.25 %, 2.5 %, 5 %,
    // 10 %:
    // - defaults (spike removed, symmetric pairs): 0.002, 0.003, 0.005, 0.011, 0.056;
    // - one-way pairs: 0.005, 0.011, 0.022, 0.046, 0.148;
    // - spike kept: 0.008, 0.035, 0.171, 0.665, 1.126 (one-way: 0.010, 0.038, 0.177, 0.670,
    //   1.128): noise broadens every PDF.
    //
    // With the defaults the change is linear in the noise up to 5 % and then steepens
    // towards the level where windows fail the quality bar (at 20 % eight of nine are
    // flagged): 0.024 at 7.5 %, 0.057 at 10 %, 0.185 at 14 % (one-way 0.082, 0.149, 0.353).
    // From 5 to 10 % it grows 4.96×, more than the noise power (4×), from a base four times
    // lower than the one-way form's; that step was asserted ≤ 4× for the one-way form
    // (3.2×) and is asserted so for it still. For the defaults the bound is the noise power
    // over the whole sweep, and every level must be at or below the one-way form's.
    let dec = || DeconvolveSettings { support: Support::Fixed(6), ..Default::default() };
    let l1 = |a: &ViewDeconvolution, b: &ViewDeconvolution| {
        let d: Vec<f64> = a
            .results
            .iter()
            .zip(&b.results)
            .map(|(x, y)| {
                let (x, y) = (x.as_ref().expect("a solved window"), y.as_ref().expect("a solved window"));
                (&x.f - &y.f).iter().map(|v| v.abs()).sum()
            })
            .collect();
        d.iter().sum::<f64>() / d.len() as f64
    };
    let levels = [0.00625, 0.0125, 0.025, 0.05, 0.1];
    let sweep = |c: Correlation| -> Vec<f64> {
        let clean = run_full(&grains(2, 0.0), Normalisation::Log, dec(), c);
        levels
            .iter()
            .map(|&noise| {
                let r = run_full(&grains(2, noise), Normalisation::Log, dec(), c);
                assert!(r.flags.iter().all(|f| f.is_none()), "noise {noise}: {:?}", r.flags);
                l1(&r, &clean)
            })
            .collect()
    };
    let on = sweep(Correlation::default());
    let one_way = sweep(Correlation { symmetric: false, ..Correlation::default() });
    let off = sweep(Correlation { pixel_noise: false, ..Correlation::default() });
    // The share removed is reported: measured 1e-5 without noise, 0.12 at 5 %.
    let share = |noise: f64| {
        run_full(&grains(2, noise), Normalisation::Log, dec(), Correlation::default())
            .median_pixel_noise()
            .expect("solved windows")
    };
    let (quiet, loud) = (share(0.0), share(0.05));
    assert!(quiet < 0.01 && loud > 0.05, "pixel-noise share {quiet} without noise, {loud} at 5 %");
    eprintln!("mean L1 change from the noiseless PDFs: defaults {on:.3?}, one way {one_way:.3?}, spike kept {off:.3?}");
    // Smooth: from a small start, linear in the noise up to 5 % (≤ 2.5× per doubling), no
    // faster than the noise power over the sweep, and never above the one-way form's.
    assert!(on[0] < 0.01, "{on:?}");
    for k in 1..on.len() {
        if levels[k] <= 0.05 {
            assert!(on[k] <= 2.5 * on[k - 1], "noise step {k}: {on:?}");
        }
        assert!(on[k] <= on[0] * (levels[k] / levels[0]).powi(2), "noise level {k}: {on:?}");
        assert!(on[k] <= one_way[k], "level {k}: defaults {on:?}, one way {one_way:?}");
        assert!(one_way[k] <= 4.0 * one_way[k - 1], "one way, noise step {k}: {one_way:?}");
    }
    assert!(on[3] < 0.03 && on[4] < 0.1, "5 % and 10 % noise moved the PDFs by L1 {} and {}", on[3], on[4]);
    // The spike removal is what keeps them: without it 5 % noise moves them ten times more.
    assert!(off[3] > 10.0 * on[3], "kept {off:?} against removed {on:?}");
}

#[test]
fn texture_poor_fine_grains_are_excluded_with_a_warning() {
    let r = run(&Film { radius: 0.4, contrast: 0.02, shift: 2, noise: 0.02, flat_left: 0 }, 6);
    let low = r.flags.iter().filter(|f| **f == Some(Flag::LowQuality)).count();
    let m = means(&r);
    assert!(low >= 5, "flags {:?}, quality {:?}", r.flags, r.quality);
    assert!(m.iter().flatten().all(|m| (m - 2.0).abs() < 0.5), "{m:?}");
    assert!(r.warnings.iter().any(|w| matches!(w, Warning::TexturePoor { .. })), "{:?}", r.warnings);
}

#[test]
fn motion_beyond_the_support_is_warned_about() {
    // 9 px per frame against a ±4 px support: mass piles on the edge.
    let r = run(&grains(9, 0.0), 4);
    assert!(r.edge.iter().filter(|e| **e).count() >= 7, "{:?}", r.edge);
    let w = r.warnings.iter().find(|w| matches!(w, Warning::EdgePileUp { .. })).expect("an edge warning");
    assert!(
        w.to_string().contains("motion beyond the support") && w.to_string().contains("`deconvolution.support`"),
        "{w}"
    );
    assert!(r.edge_tail.iter().all(|e| !e), "a pile-up read as noise: {:?}", r.edge_tail);
    // The same grains moving 2 px, well inside the support: no pile-up anywhere.
    let r = run(&grains(2, 0.0), 4);
    assert!(r.edge.iter().all(|e| !e), "{:?}", r.edge);
    assert!(!r.warnings.iter().any(|w| matches!(w, Warning::EdgePileUp { .. })), "{:?}", r.warnings);
}

/// Motion beyond what half a window's shift range holds (20 px a frame on 64 px windows:
/// at S = 32 px the support is held to 16 px), with the shift range left to the data: the
/// first pair's peaks ask for more than window/2, the shift range grows past it and every
/// window reads the motion without piling up on the support's edge.
#[test]
fn fast_motion_grows_the_shift_range_past_half_a_window() {
    let c = Correlation { max_shift: None, ..Correlation::default() };
    let r = run_full(&grains(20, 0.0), Normalisation::Log, DeconvolveSettings::default(), c);
    let m = means(&r);
    assert!(r.shift.0 > 32 && r.shift.0 < 64, "shift range {:?}", r.shift);
    assert!(m.iter().all(|m| m.is_some_and(|m| (m - 20.0).abs() < 0.15)), "{m:?}");
    assert!(r.edge.iter().all(|e| !e), "{:?}", r.edge);
    assert!(r.regrown.is_none(), "no window needed a larger shift range: {:?}", r.regrown);
}

#[test]
fn a_solve_stopped_short_is_excluded_with_advice() {
    // Three iterations of the fast solver cannot certify an optimum: every window is
    // flagged, none is a PDF. (The iteration limit is the fast solver's; under the default
    // `auto` these windows' working sets certify in Clarabel and the limit is never met.)
    let dec = DeconvolveSettings {
        solver: xrheo_core::deconvolve::Solver::Fast,
        support: Support::Fixed(6),
        max_iter: 3,
        ..Default::default()
    };
    let r = run_settings(&grains(2, 0.0), Normalisation::Log, dec);
    assert!(r.flags.iter().all(|f| *f == Some(Flag::NotConverged)), "{:?}", r.flags);
    assert!(r.pdfs.pdfs.iter().all(|p| p.is_none()));
    let w = r.warnings.iter().find(|w| matches!(w, Warning::NotConverged { .. })).expect("a convergence warning");
    let text = w.to_string();
    assert!(text.contains("9 windows") && text.contains("deconvolution.alpha") && text.contains("max_iter"), "{w}");
}

#[test]
fn an_empty_field_of_view_gives_flagged_windows_and_no_nan() {
    let r = run(&Film { flat_left: N, ..grains(2, 0.0) }, 6);
    assert!(r.flags.iter().all(|f| *f == Some(Flag::Flat)), "{:?}", r.flags);
    assert!(r.pdfs.pdfs.iter().all(|p| p.is_none()));
    assert!(r.quality.iter().all(|q| q.is_finite()));
    assert!(r.warnings.iter().any(|w| matches!(w, Warning::Flat { .. })), "{:?}", r.warnings);
    // Half and mostly empty (the sample fills the right 60 % or 25 % of the image): only
    // the empty windows are flagged; the others are measured or flagged, never wrong.
    for flat_left in [100, 192] {
        let r = run_with(&Film { flat_left, ..grains(2, 0.0) }, 6, Normalisation::MeanIntensity);
        let m = means(&r);
        for (i, w) in r.pdfs.windows.iter().enumerate() {
            let empty = w.center.1 + 32.0 < flat_left as f64;
            assert_eq!(r.flags[i] == Some(Flag::Flat), empty, "window {i} at {:?}: {:?}", w.center, r.flags[i]);
            if !empty && r.flags[i].is_none() {
                assert!((m[i].unwrap() - 2.0).abs() < 0.3, "flat left {flat_left}, window {i}: {:?}", m[i]);
            }
        }
        assert!(r.pdfs.pdfs.iter().flatten().all(|p| p.f.iter().all(|v| v.is_finite())));
    }
}

#[test]
fn a_static_edge_under_flat_field_normalisation_is_reported() {
    // The empty strip's edge at column 100 does not move. With `log` (flat-field)
    // normalisation it stays in L and pulls the straddling windows towards 0 (measured
    // here: 0.57–1.15 px for 2 px); `mean-intensity` removes it (above). Those windows
    // must be named in a warning.
    let film = Film { flat_left: 100, ..grains(2, 0.0) };
    let r = run(&film, 6);
    let m = means(&r);
    eprintln!("static edge, log: means {m:?}, static fractions {:?}", r.static_fraction);
    let Some(Warning::StaticTexture { windows: named, .. }) =
        r.warnings.iter().find(|w| matches!(w, Warning::StaticTexture { .. }))
    else {
        panic!("a static-structure warning: {:?}", r.warnings)
    };
    for (i, win) in r.pdfs.windows.iter().enumerate() {
        if let Some(mean) = m[i]
            && (mean - 2.0).abs() > 0.3
        {
            assert!(named.0.contains(&win.index), "window {:?} off by {mean} but not named: {named:?}", win.index);
        }
    }
    // Renewing texture alone does not trip it.
    let clean = run(&grains(2, 0.0), 6);
    assert!(clean.static_fraction.iter().all(|f| f.is_some_and(|f| f < 0.25)), "{:?}", clean.static_fraction);
    assert!(!clean.warnings.iter().any(|w| matches!(w, Warning::StaticTexture { .. })), "{:?}", clean.warnings);
}

#[test]
fn windows_whose_search_region_leaves_the_image_are_named() {
    // A grid over the whole 256 px image: 4 × 4 windows of 64 px searched ±16 px. The
    // texture moves 2 px per frame along the columns and leaves the image at one side.
    // The twelve edge windows search past the image and must be named; the four inner
    // ones must not. Each shift of a correlation is averaged over the pixels whose partner
    // is in the image, so the edge windows too are within 0.05 px (measured 1.957–2.000
    // px; 1.934–2.000 px when each shift summed over whatever pixels it had).
    let grid = Grid { lower: [-1.0, -128.0, -128.0], upper: [1.0, 128.0, 128.0], cells: [1, 4, 4] };
    let dec = DeconvolveSettings { support: Support::Fixed(6), ..Default::default() };
    let r = run_on(&grains(2, 0.0), Normalisation::Log, dec, Correlation::default(), &grid);
    let Some(Warning::SearchOutside { windows: named, shift, .. }) =
        r.warnings.iter().find(|w| matches!(w, Warning::SearchOutside { .. }))
    else {
        panic!("a search-region warning: {:?}", r.warnings)
    };
    assert_eq!(*shift, 16);
    let m = means(&r);
    for (i, w) in r.pdfs.windows.iter().enumerate() {
        let edge = w.index.iter().any(|&k| k == 0 || k == 3);
        assert_eq!(named.0.contains(&w.index), edge, "window {:?}", w.index);
        if let Some(mean) = m[i] {
            eprintln!(
                "window {:?} ({}): mean {mean:.3} px for 2 px",
                w.index,
                if edge { "edge, named" } else { "inner" }
            );
            let bar = if edge { 0.05 } else { 0.005 };
            assert!((mean - 2.0).abs() < bar, "window {:?}: {mean}", w.index);
        }
    }
}
