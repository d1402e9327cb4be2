//! Tests of the fabric stage: oracles for stripes and ellipses, the DC bin, the noise floor, stacks.

use super::plan::FabricPlan;
use super::*;

/// Stripes `1 + 0.5 sin(2π k·x)` whose wavevector is at `wave` degrees (so their long
/// axis is at `wave + 90°`), wavelength `lambda` px.
fn stripes(n: usize, wave: f64, lambda: f64) -> Array2<f32> {
    let (c, s) = (wave.to_radians().cos(), wave.to_radians().sin());
    Array2::from_shape_fn((n, n), |(r, col)| {
        (1.0 + 0.5 * (std::f64::consts::TAU * (col as f64 * c + r as f64 * s) / lambda).sin()) as f32
    })
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

fn noise(n: usize, seed: u64) -> Array2<f32> {
    let mut s = seed | 1;
    Array2::from_shape_simple_fn((n, n), || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        1.0 + (s >> 40) as f32 / (1u64 << 24) as f32
    })
}

#[test]
fn cell_integral_matches_converged_quadrature() {
    let m = 800;
    for &(kx, ky) in &[(0.0, 1.0), (1.0, 1.0), (3.0, -2.0), (-5.0, 0.0), (0.0, 0.0), (12.0, 7.0)] {
        let (mut xx, mut xy) = (0.0, 0.0);
        for i in 0..m {
            for j in 0..m {
                let x = kx - 0.5 + (i as f64 + 0.5) / m as f64;
                let y = ky - 0.5 + (j as f64 + 0.5) / m as f64;
                let r2 = x * x + y * y;
                xx += x * x / r2;
                xy += x * y / r2;
            }
        }
        let n = (m * m) as f64;
        let (a, b) = cell_tensor(kx, ky);
        assert!(
            (a - xx / n).abs() < 2e-5 && (b - xy / n).abs() < 2e-5,
            "({kx},{ky}): {a} {b} vs {} {}",
            xx / n,
            xy / n
        );
    }
    // The DC cell is isotropic; far cells tend to k⊗k/|k|².
    let (a, b) = cell_tensor(0.0, 0.0);
    assert!((a - 0.5).abs() < 1e-12 && b.abs() < 1e-12);
    let (a, b) = cell_tensor(30.0, 40.0);
    assert!((a - 0.36).abs() < 1e-3 && (b - 0.48).abs() < 1e-3);
}

#[test]
fn hann_window_is_radial_centred_and_vanishes_at_the_edge() {
    for w in [48, 49] {
        let win = hann_window(w);
        assert_eq!(win, win.t().to_owned());
        let rot = Array2::from_shape_fn((w, w), |(r, c)| win[[c, w - 1 - r]]);
        assert!(win.iter().zip(rot.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
        assert_eq!(win[[0, 0]], 0.0);
        assert!(win[[0, w / 2]] < 0.01, "edge value {}", win[[0, w / 2]]);
        let max = win.iter().cloned().fold(0.0, f64::max);
        assert!(max > 0.99 && max <= 1.0);
    }
    // Odd sizes have a centre pixel with W = 1.
    assert_eq!(hann_window(49)[[24, 24]], 1.0);
}

#[test]
fn stripes_at_every_angle_give_the_long_axis_to_half_a_degree() {
    let settings = FabricSettings::default();
    let mut worst = (0.0f64, 1.0f64);
    for step in 0..24 {
        let wave = step as f64 * 7.5;
        let f = fabric_image(&stripes(96, wave, 6.0).view(), &settings).unwrap();
        for (&a, &o) in f.angle().iter().zip(f.order().iter()) {
            worst.0 = worst.0.max(angle_diff(a, wave + 90.0));
            worst.1 = worst.1.min(o);
        }
    }
    eprintln!("stripes: worst angle error {:.4}°, lowest order {:.4}", worst.0, worst.1);
    assert!(worst.0 < 0.5, "worst angle error {:.3}°", worst.0);
    assert!(worst.1 > 0.9, "lowest order {:.3}", worst.1);
}

#[test]
fn white_noise_has_no_order() {
    let floor = noise_floor(48);
    eprintln!("white-noise floor (48 px): {floor:.4}");
    assert!(floor < 0.06, "white-noise floor {floor:.4}");
    let f = fabric_image(&noise(480, 7).view(), &FabricSettings::default()).unwrap();
    let s = f.summary();
    assert!(s.mean_order < 0.06, "mean order {:.4}", s.mean_order);
    assert_eq!(s.undetermined, 0);
}

#[test]
fn a_constant_offset_leaves_the_tensor_unchanged() {
    let img = stripes(48, 30.0, 9.0) + &(noise(48, 3) * 0.3);
    let t0 = fabric_image(&img.view(), &FabricSettings::default()).unwrap().tensor;
    for off in [5.0f32, 200.0] {
        let t = fabric_image(&(&img + off).view(), &FabricSettings::default()).unwrap().tensor;
        assert!((&t - &t0).iter().all(|d| d.abs() < 2e-4), "offset {off}: {t} vs {t0}");
    }
}

#[test]
fn the_printed_window_loses_order_the_hann_window_keeps() {
    let w = 48;
    let c = (w as f64 - 1.0) / 2.0;
    let printed = Array2::from_shape_fn((w, w), |(r, col)| {
        let d = (r as f64 - c).hypot(col as f64 - c);
        (std::f64::consts::TAU * d / w as f64).cos() / 2.0
    });
    let img = stripes(w, 20.0, 7.0);
    let grid = PatchGrid { rows: 1, columns: 1, patch: w, step: w };
    let ord = |plan: &FabricPlan| {
        let t = plan.frame_tensors(&img.view(), &grid).unwrap();
        order([t[[0, 0, 0]], t[[0, 0, 1]]])
    };
    let (hann, thesis) = (ord(&FabricPlan::new(w)), ord(&FabricPlan::with_window(printed)));
    eprintln!("order of stripes: Hann {hann:.4}, printed eq. 5.1 {thesis:.4}");
    assert!(hann > 0.9 && thesis < hann - 0.1, "Hann {hann:.3}, printed eq. 5.1 {thesis:.3}");
}

#[test]
fn two_patches_in_one_fft_equal_one_at_a_time() {
    let img = stripes(96, 50.0, 8.0) + &noise(96, 11);
    let plan = FabricPlan::new(48);
    let mut sc = plan.scratch();
    let [a, b] = plan.tensors(&img.view(), (0, 0), Some((40, 17)), &mut sc);
    let [a1, _] = plan.tensors(&img.view(), (0, 0), None, &mut sc);
    let [b1, _] = plan.tensors(&img.view(), (40, 17), None, &mut sc);
    for (x, y) in [(a.unwrap(), a1.unwrap()), (b.unwrap(), b1.unwrap())] {
        assert!((x.t[0] - y.t[0]).abs() < 1e-4 && (x.t[1] - y.t[1]).abs() < 1e-4, "{x:?} vs {y:?}");
        for k in 0..3 {
            assert!((x.cov[k] - y.cov[k]).abs() < 1e-3 * x.cov[0].abs(), "{x:?} vs {y:?}");
        }
    }
}

#[test]
fn rotating_or_transposing_the_image_rotates_or_mirrors_every_director() {
    let img = stripes(144, 20.0, 7.0) + &(noise(144, 5) * 0.8);
    let s = FabricSettings::default();
    let a = fabric_image(&img.view(), &s).unwrap().angle();
    // Rotating the image 90° (new (r, c) = old (n−1−c, r)) turns directions by +90°.
    let n = img.nrows();
    let rot = Array2::from_shape_fn((n, n), |(r, c)| img[[n - 1 - c, r]]);
    let ar = fabric_image(&rot.view(), &s).unwrap().angle();
    let at = fabric_image(&img.t().to_owned().view(), &s).unwrap().angle();
    let g = a.nrows();
    for i in 0..g {
        for j in 0..g {
            // Patch (i, j) of the original is patch (j, g−1−i) after rotation, (j, i) after transposing.
            let d = angle_diff(ar[[j, g - 1 - i]], a[[i, j]] + 90.0);
            assert!(d < 1e-3, "rotated patch ({i},{j}) off by {d}°");
            let d = angle_diff(at[[j, i]], 90.0 - a[[i, j]]);
            assert!(d < 1e-3, "transposed patch ({i},{j}) off by {d}°");
        }
    }
}

#[test]
fn flat_patches_are_undetermined_and_bad_frames_are_errors() {
    let mut img = stripes(96, 0.0, 6.0);
    img.slice_mut(ndarray::s![..48, ..48]).fill(3.0);
    let f = fabric_image(&img.view(), &FabricSettings::default()).unwrap();
    assert!(f.order()[[0, 0]].is_nan() && f.order()[[2, 2]] > 0.9);
    assert_eq!(f.summary().undetermined, 1);
    img[[60, 61]] = f32::NAN;
    let e = fabric_image(&img.view(), &FabricSettings::default()).unwrap_err().to_string();
    assert!(e.contains("row 60, column 61"), "{e}");
    let e = fabric_image(&stripes(40, 0.0, 6.0).view(), &FabricSettings::default()).unwrap_err().to_string();
    assert!(e.contains("do not fit"), "{e}");
    let mut src = crate::stack::MemoryStack::new(vec![img.clone()], "m").unwrap();
    let e = fabric_stack(&mut src, &FabricSettings::default(), Some(0..3), false, &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("beyond the 1 frames"), "{e}");
}

#[test]
fn time_averaging_averages_tensors_and_keeps_frames_on_request() {
    let frames = vec![stripes(96, 0.0, 6.0), stripes(96, 90.0, 6.0), stripes(96, 0.0, 6.0)];
    let mut src = crate::stack::MemoryStack::new(frames, "m").unwrap();
    let f = fabric_stack(&mut src, &FabricSettings::default(), Some(0..2), true, &|_, _| {}).unwrap();
    // Crossed stripes average to an isotropic tensor.
    assert!(f.order().iter().all(|&o| o < 0.05), "{}", f.order());
    assert_eq!(f.per_frame.as_ref().unwrap().dim(), (2, 3, 3, 2));
    assert!(f.counts.iter().all(|&c| c == 2));
}

/// `n` frames of independent white noise (`independent`) or one noise frame repeated.
fn noise_stack(n: usize, independent: bool) -> crate::stack::MemoryStack {
    let frames = (0..n).map(|k| noise(240, if independent { 101 + 2 * k as u64 } else { 101 })).collect();
    crate::stack::MemoryStack::new(frames, "noise").unwrap()
}

#[test]
fn the_tensor_covariance_matches_the_scatter_of_white_noise() {
    // Over 20 × 100 independent patches of white noise (T = 0), the mean of T² per
    // component against the mean variance the per-frame model predicts.
    let settings = FabricSettings { patch: 48, overlap: 0.0 };
    let (mut seen, mut model) = (0.0, 0.0);
    let (grid, plan) = (PatchGrid::new([480, 480], &settings).unwrap(), FabricPlan::new(48));
    for seed in 0..20 {
        let t = plan.frame_tensors(&noise(480, 2 * seed + 7).view(), &grid).unwrap();
        for v in t.outer_iter().flat_map(|r| r.outer_iter().map(|v| v.to_owned()).collect::<Vec<_>>()) {
            seen += v[0] * v[0] + v[1] * v[1];
            model += v[2] + v[3];
        }
    }
    let ratio = seen / model;
    eprintln!("white noise: scatter of T over the predicted variance {ratio:.3}");
    assert!((0.9..1.1).contains(&ratio), "{ratio}");
}

#[test]
fn the_frames_scatter_and_correlation_are_read_from_the_frames() {
    let settings = FabricSettings { patch: 48, overlap: 0.0 };
    let f = fabric_stack(&mut noise_stack(16, true), &settings, None, false, &|_, _| {}).unwrap();
    let (r, tau) = (f.time.scatter_ratio.unwrap(), f.time.correlation.unwrap());
    eprintln!("independent frames: scatter ratio {r:.3?}, correlation {tau:.3}");
    assert!(r.iter().all(|r| (0.85..1.15).contains(r)) && tau < 1.3, "{:?}", f.time);
    // One frame sixteen times over: no scatter, and the frames fully correlated — the
    // error of T̄ is one frame's (up to the estimator's first 8 lags), not a sixteenth.
    let g = fabric_stack(&mut noise_stack(16, false), &settings, None, false, &|_, _| {}).unwrap();
    assert!(g.time.scatter_ratio.unwrap().iter().all(|&r| r < 1e-6), "{:?}", g.time);
    let img = noise(240, 101);
    let grid = PatchGrid::new([240, 240], &settings).unwrap();
    let one = FabricPlan::new(48).frame_tensors(&img.view(), &grid).unwrap();
    let ratio = g.covariance[[1, 1, 0]] / one[[1, 1, 2]];
    assert!(ratio > 0.5, "repeated frames: covariance of T̄ {ratio:.3} of one frame's ({:?})", g.time);
    // One frame estimates neither; its patches that do not overlap check the model instead.
    let h = fabric_stack(&mut noise_stack(1, true), &settings, None, false, &|_, _| {}).unwrap();
    assert!(h.time.scatter_ratio.is_none() && h.time.correlation.is_none(), "{:?}", h.time);
    assert!(h.time.spatial_ratio.is_some(), "{:?}", h.time);
    // On a large frame of white noise, where the model holds, the twist contrast reads ≈ 1,
    // at 50 % overlap (patches two steps apart) as without.
    for overlap in [0.0, 0.5] {
        let f = fabric_image(&noise(1920, 31).view(), &FabricSettings { patch: 48, overlap }).unwrap();
        let r = f.time.spatial_ratio.unwrap();
        eprintln!("white noise, one frame, overlap {overlap}: twist ratio {r:.3}");
        assert!((0.85..1.15).contains(&r), "{r}");
    }
}

#[test]
fn debiased_order_errors_and_p_value_follow_the_covariance() {
    let grid = PatchGrid { rows: 1, columns: 2, patch: 48, step: 48 };
    // Patch 0: T = (0.3, 0.4) (‖T‖ = 0.707), Var = 0.01 each; patch 1: T = 0, Var 0.01.
    let tensor = Array3::from_shape_vec((1, 2, 2), vec![0.3, 0.4, 0.0, 0.0]).unwrap();
    let covariance = Array3::from_shape_vec((1, 2, 3), vec![0.01, 0.01, 0.0, 0.01, 0.01, 0.0]).unwrap();
    let f = FabricField {
        grid,
        tensor,
        covariance,
        counts: Array2::from_elem((1, 2), 1),
        frames: 0..1,
        per_frame: None,
        time: TimeStatistics::default(),
    };
    let (d, e, a, p) = (f.order_debiased(), f.order_error(), f.angle_error(), f.order_p_value());
    // Well measured: only the across-noise σ⊥² = 0.02 comes off ‖T‖² (p = e^−12.5).
    let p0 = (-12.5f64).exp();
    assert!((d[[0, 0]] - (0.5f64 - 0.02 - NULL_WEIGHT * 0.02 * p0).sqrt()).abs() < 1e-12, "{d}");
    // Isotropic: both, the along-noise weighted by a·p = a.
    assert!((d[[0, 1]] + (0.02f64 + NULL_WEIGHT * 0.02).sqrt()).abs() < 1e-12, "{d}");
    // The bootstrap error: σ∥ = √0.02 where the order is well measured (256 draws: ±4.4 %),
    // about 1.3 σ where it is within noise (the estimator's spread there).
    let sigma = 0.02f64.sqrt();
    assert!((e[[0, 0]] / sigma - 1.0).abs() < 0.1, "{e}");
    assert!((1.15..1.5).contains(&(e[[0, 1]] / sigma)), "{e}");
    // δθ = ½ |v|σ/|t|² = ½·0.5·0.1/0.25 rad.
    assert!((a[[0, 0]] - (0.1f64).to_degrees()).abs() < 1e-9, "{a}");
    assert_eq!(a[[0, 1]], UNIFORM_ANGLE_SD);
    assert!((p[[0, 0]] - (-0.5f64 * 25.0).exp()).abs() < 1e-15 && p[[0, 1]] == 1.0, "{p}");
    let s = f.summary();
    assert_eq!(s.within_noise, vec![[0, 1]]);
    // One frame: the error model is unchecked, and the isotropic patch is named.
    assert!(
        matches!(
            s.warnings(48).as_slice(),
            [crate::Warning::UncheckedFabricErrors { frames: 1 }, crate::Warning::OrderWithinNoise { count: 1, .. }]
        ),
        "{:?}",
        s.warnings(48)
    );
}

#[test]
fn each_patch_takes_its_neighbours_mean_covariance() {
    // 3×4 patches of variance 1, one of 10 at (1, 1), one flat (NaN) at (0, 3).
    let mut c = Array3::from_shape_fn((3, 4, 3), |(_, _, k)| if k < 2 { 1.0 } else { 0.0 });
    for k in 0..2 {
        c[[1, 1, k]] = 10.0;
    }
    for k in 0..3 {
        c[[0, 3, k]] = f64::NAN;
    }
    let n = super::neighbourhood_covariance(&c);
    // The centre's nine: (8·1 + 10)/9; a corner's four: (3 + 10)/4; the flat patch stays
    // undetermined and is left out of its neighbours' means: (0, 2) has five others.
    assert!((n[[1, 1, 0]] - 2.0).abs() < 1e-12, "{}", n[[1, 1, 0]]);
    assert!((n[[0, 0, 1]] - 13.0 / 4.0).abs() < 1e-12, "{}", n[[0, 0, 1]]);
    assert!(n[[0, 3, 0]].is_nan());
    assert!((n[[0, 2, 0]] - 14.0 / 5.0).abs() < 1e-12, "{}", n[[0, 2, 0]]);
    assert!((n[[2, 3, 0]] - 1.0).abs() < 1e-12 && n[[2, 3, 2]] == 0.0);
}
