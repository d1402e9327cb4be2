//! Tests of the correlation: the FFT path against the direct sums, pairs, the pixel-noise spike.

use super::accumulate::mean_ss;
use super::*;
use ndarray::s;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};

#[test]
fn pixel_noise_removal_and_symmetric_pairs_are_settings_on_by_default() {
    let on: CorrelationSettings = toml::from_str("window = 64").unwrap();
    let off: CorrelationSettings = toml::from_str("window = 64\npixel_noise = false\nsymmetric = false").unwrap();
    assert!(on.pixel_noise && !off.pixel_noise);
    assert!(on.symmetric && !off.symmetric);
    assert!(toml::from_str::<CorrelationSettings>("pixel_noize = false").is_err());
}

#[test]
fn pixel_noise_spike_is_found_on_a_smooth_peak_and_nowhere_else() {
    // A Gaussian-correlated texture (widths differ per axis) plus a spike at zero shift:
    // the extrapolation is exact there, so the spike comes back to rounding.
    let gauss = |sr: f64, sc: f64| {
        Array2::from_shape_fn((21, 21), |(i, j)| {
            let (r, c) = (i as f64 - 10.0, j as f64 - 10.0);
            (-(r * r) / (2.0 * sr * sr) - (c * c) / (2.0 * sc * sc)).exp()
        })
    };
    for (sr, sc) in [(3.0, 3.0), (2.0, 5.0), (8.0, 1.5)] {
        let clean = gauss(sr, sc);
        assert!(pixel_noise_spike(clean.view()) < 1e-12, "{sr} {sc}");
        for eps in [1e-3, 0.1, 2.0] {
            let mut a = clean.clone();
            a[[10, 10]] += eps;
            let got = pixel_noise_spike(a.view());
            assert!((got - eps).abs() < 1e-9, "widths {sr}, {sc}: spike {eps} read as {got}");
        }
    }
    // No smooth peak: a lone spike (texture finer than a pixel, or pure noise), a flat
    // neighbourhood, a peak off zero shift, or too few shifts: nothing is removed.
    let mut lone = Array2::zeros((21, 21));
    lone[[10, 10]] = 1.0;
    let flat = Array2::from_elem((21, 21), 0.5);
    let off = gauss(3.0, 3.0).slice(s![1.., ..20]).to_owned();
    for (name, a) in
        [("lone", lone), ("flat", flat), ("off", off), ("small", gauss(1.0, 1.0).slice(s![8..12, 8..12]).to_owned())]
    {
        assert_eq!(pixel_noise_spike(a.view()), 0.0, "{name}");
    }
}

fn noise(h: usize, w: usize, seed: u64) -> Array2<f32> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    Array2::from_shape_fn((h, w), |_| rng.random_range(-1.0..1.0))
}

fn win(rows: (usize, usize), cols: (usize, usize)) -> Window {
    Window { index: [0, 0], center: (0.0, 0.0), rows, cols, excluded: None }
}

#[test]
fn fft_matches_direct_correlation_inside_and_at_the_border() {
    let a = noise(40, 36, 1);
    let b = noise(40, 36, 2);
    let flip = |x: &Array2<f64>| x.slice(s![..;-1, ..;-1]).to_owned();
    for w in [win((8, 31), (6, 25)), win((0, 17), (20, 36))] {
        // One way: the oracle itself. Symmetric: the mean of the one-way pair and the
        // reversed pair (window on b, region of a) flipped in the shift.
        // Each shift averaged over the window's pixels whose partner is in the image.
        let (da, dc, n) = correlate_direct(a.view(), b.view(), &w, 5);
        let (ra, rc, _) = correlate_direct(b.view(), a.view(), &w, 5);
        let nw = n[[5, 5]];
        let one = (&da * nw / &n, &dc * nw / &n);
        let both = (&n + &flip(&n)) / 2.0;
        let sym = ((&da + &flip(&ra)) / 2.0 * nw / &both, (&dc + &flip(&rc)) / 2.0 * nw / &both);
        for (symmetric, (ea, ec)) in [(false, one), (true, sym)] {
            let r = &correlate_pair(a.view(), b.view(), std::slice::from_ref(&w), 5, symmetric)[0];
            for (x, y) in r.auto.iter().zip(ea.iter()).chain(r.cross.iter().zip(ec.iter())) {
                assert!((x - y).abs() < 1e-5, "symmetric {symmetric}: {x} vs {y}");
            }
            assert!((r.auto[[5, 5]] - 1.0).abs() < 1e-6);
        }
        // The reversed pair is new information: it differs from the one-way pair.
        assert!((&dc - &flip(&rc)).iter().any(|v| v.abs() > 0.05));
    }
}

#[test]
fn translation_gives_c_equal_to_shifted_a_exactly() {
    // L2(p) = L1(p - d), d = (2 rows, -3 columns): C(m) = A(m - d) for every kept shift.
    let big = noise(90, 90, 3);
    let l1 = big.slice(s![10..80, 10..80]).to_owned();
    let l2 = big.slice(s![8..78, 13..83]).to_owned();
    let w = win((20, 50), (20, 50));
    for symmetric in [false, true] {
        let r = &correlate_pair(l1.view(), l2.view(), std::slice::from_ref(&w), 8, symmetric)[0];
        for i in 0..17usize {
            for j in 0..17usize {
                let (ii, jj) = (i as isize - 2, j as isize + 3);
                if (0..17).contains(&ii) && (0..17).contains(&jj) {
                    assert!((r.cross[[i, j]] - r.auto[[ii as usize, jj as usize]]).abs() < 1e-5);
                }
            }
        }
        assert!((r.cross[[8 + 2, 8 - 3]] - 1.0).abs() < 1e-5);
    }
}

#[test]
fn window_sums_match_a_plain_sum_on_contiguous_and_strided_views() {
    // Rows of 35: four chunks of 8 lanes and a remainder; an offset mean to stress the
    // second pass. The transposed view has no contiguous rows (the fallback path).
    let x = noise(29, 37, 5).mapv(|v| v + 3.0);
    for v in [x.slice(s![2..27, 1..36]), x.t().slice(s![1..36, 2..27])] {
        let n = v.len() as f64;
        let mean = v.iter().map(|&a| a as f64).sum::<f64>() / n;
        let ss: f64 = v.iter().map(|&a| (a as f64 - mean).powi(2)).sum();
        let (m, q) = mean_ss(v);
        assert!((m - mean).abs() < 1e-12 && (q - ss).abs() < 1e-9 * ss, "{m} {mean} {q} {ss}");
    }
    let flat = Array2::<f32>::from_elem((9, 11), 0.25);
    assert_eq!(mean_ss(flat.view()), (0.25, 0.0));
}

/// Texture in the left third of a window only: its centroid sits there, in image pixels;
/// texture over the whole window: at the window's middle within its scatter.
#[test]
fn the_centroid_is_where_the_texture_sits() {
    let mut a = noise(64, 64, 7);
    let w = win((10, 50), (12, 42));
    let whole = correlate_pair(a.view(), a.view(), std::slice::from_ref(&w), 3, false)[0].centroid.unwrap();
    assert!((whole.0 - 29.5).abs() < 1.5 && (whole.1 - 26.5).abs() < 1.5, "{whole:?}");
    a.slice_mut(s![.., 22..]).fill(0.0);
    let (r, c) = correlate_pair(a.view(), a.view(), std::slice::from_ref(&w), 3, false)[0].centroid.unwrap();
    // Columns 12..22 carry the texture (their mean about 16.5; the flat part's deviation
    // from the window's mean weighs a little).
    assert!((r - 29.5).abs() < 1.5 && c > 15.0 && c < 19.0, "{r} {c}");
}

#[test]
fn flat_window_is_excluded_not_nan() {
    let a = Array2::<f32>::from_elem((16, 16), 0.5);
    let r = &correlate_pair(a.view(), a.view(), &[win((0, 16), (0, 16))], 3, true)[0];
    assert_eq!(r.pairs, 0);
    assert_eq!(r.flat_pairs, 1);
    assert!(r.auto.iter().chain(r.cross.iter()).all(|v| v.is_finite()));
    assert_eq!(r.centroid, None);
}

#[test]
fn blocks_are_the_correlations_of_consecutive_pairs() {
    // 7 pairs at lag 2 on 9 frames start at 0…6, and 16 pairs on 18 frames at 0…15. With
    // `log` normalisation a frame does not depend on the others, so each block must equal
    // the same stack cut to its own frames (bit for bit: the same sums in the same order),
    // and the whole must equal the run without blocks (to f32 rounding). Fewer pairs than
    // blocks: one block a pair; more: blocks of ⌊b·P/8⌋… (16 pairs: two each).
    use crate::stack::{MemoryStack, Normalisation};
    let frames: Vec<Array2<f32>> = (0..18).map(|k| noise(40, 48, 10 + k).mapv(|v| (v + 2.0).exp())).collect();
    let windows = regular_windows([40, 48], 24, 12);
    let set = CorrelationSettings {
        window: 24,
        pairs: 7,
        max_shift: Some(5),
        normalisation: Normalisation::Log,
        ..Default::default()
    };
    let run = |fr: &[Array2<f32>], pairs: usize, sampling_error: bool| {
        let mut st = MemoryStack::new(fr.to_vec(), "t").unwrap();
        let mut norm = Normalised::with(&mut st, Normalisation::Log, &|_, _| {}).unwrap();
        correlate_stack(&mut norm, &windows, &CorrelationSettings { pairs, sampling_error, ..set }, 2, &|_, _| {})
            .unwrap()
    };
    for (n, pairs, per_block) in [(9usize, 7usize, 1usize), (18, 16, 2)] {
        let (whole, plain) = (run(&frames[..n], pairs, true), run(&frames[..n], pairs, false));
        assert!(plain.iter().all(|w| w.blocks.is_empty()));
        let alone: Vec<_> = (0..pairs / per_block)
            .map(|b| run(&frames[b * per_block..b * per_block + per_block + 2], per_block, false))
            .collect();
        for (i, w) in whole.iter().enumerate() {
            assert_eq!(w.blocks.len(), pairs.min(BLOCKS), "window {i}");
            for (block, alone) in w.blocks.iter().zip(&alone) {
                assert_eq!((&block.auto, &block.cross, block.pairs), (&alone[i].auto, &alone[i].cross, alone[i].pairs));
            }
            let close = |a: &Array2<f64>, b: &Array2<f64>| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
            assert!(close(&w.auto, &plain[i].auto) && close(&w.cross, &plain[i].cross), "window {i}");
            assert_eq!((w.pairs, w.static_fraction), (plain[i].pairs, plain[i].static_fraction));
        }
    }
    // One pair has no blocks.
    assert!(run(&frames[..3], 1, true).iter().all(|w| w.blocks.is_empty()));
}

#[test]
fn a_subset_of_windows_correlates_as_in_the_whole_list() {
    // The plan comes from the whole list, so each window of the subset, in the subset's
    // order, must be bit for bit the whole run's; an excluded window in the subset gets
    // zero correlations, and an index past the list is an error, not a panic.
    use crate::stack::{MemoryStack, Normalisation};
    let frames: Vec<Array2<f32>> = (0..8).map(|k| noise(40, 48, 30 + k).mapv(|v| (v + 2.0).exp())).collect();
    let mut windows = regular_windows([40, 48], 24, 12);
    windows[1].excluded = Some("test".into());
    let set = CorrelationSettings { window: 24, pairs: 5, max_shift: Some(5), ..Default::default() };
    let mut st = MemoryStack::new(frames, "t").unwrap();
    let mut norm = Normalised::with(&mut st, Normalisation::Log, &|_, _| {}).unwrap();
    let whole = correlate_stack(&mut norm, &windows, &set, 1, &|_, _| {}).unwrap();
    let only = [windows.len() - 1, 1, 0];
    let part = correlate_windows(&mut norm, &windows, &only, &set, 1, &|_, _| {}).unwrap();
    assert_eq!(part.len(), only.len());
    for (&i, c) in only.iter().zip(&part) {
        assert_eq!(c, &whole[i], "window {i}");
    }
    assert!(part[1].pairs == 0 && part[1].auto.iter().all(|&v| v == 0.0));
    assert!(whole[0].pairs == 5 && !whole[0].blocks.is_empty());
    let err = correlate_windows(&mut norm, &windows, &[windows.len()], &set, 1, &|_, _| {}).unwrap_err();
    assert!(err.to_string().contains("only"), "{err}");
}

#[test]
fn pair_starts_are_spread_and_checked() {
    assert_eq!(pair_starts(100, 1, 3).unwrap(), vec![0, 49, 98]);
    assert_eq!(window_frames(&[0, 1, 5], 1, false), vec![0, 1, 5]);
    assert_eq!(window_frames(&[0, 1, 5], 1, true), vec![0, 1, 5, 1, 2, 6]);
    assert!(pair_starts(10, 5, 6).is_err());
}

/// Direct O(N·S²) correlation of one window against its search region (the test oracle
/// of the FFT path), same definitions as [`CorrelationPlan`]: A and C summed over the
/// window's pixels whose partner is in the image, and how many those are per shift.
fn correlate_direct(
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    win: &Window,
    s: usize,
) -> (Array2<f64>, Array2<f64>, Array2<f64>) {
    let w = s![win.rows.0..win.rows.1, win.cols.0..win.cols.1];
    let ((m1, sa), (m2, _)) = (mean_ss(l1.slice(w)), mean_ss(l2.slice(w)));
    let (nr, nc) = (l1.nrows() as isize, l1.ncols() as isize);
    let k = 2 * s + 1;
    let mut aa = Array2::zeros((k, k));
    let mut cc = Array2::zeros((k, k));
    let mut nn = Array2::zeros((k, k));
    for (i, dr) in (-(s as isize)..=s as isize).enumerate() {
        for (j, dc) in (-(s as isize)..=s as isize).enumerate() {
            let (mut x, mut y, mut n) = (0.0, 0.0, 0.0);
            for r in win.rows.0 as isize..win.rows.1 as isize {
                for c in win.cols.0 as isize..win.cols.1 as isize {
                    let (r2, c2) = (r + dr, c + dc);
                    if r2 < 0 || c2 < 0 || r2 >= nr || c2 >= nc {
                        continue;
                    }
                    let p = l1[[r as usize, c as usize]] as f64 - m1;
                    x += p * (l1[[r2 as usize, c2 as usize]] as f64 - m1);
                    y += p * (l2[[r2 as usize, c2 as usize]] as f64 - m2);
                    n += 1.0;
                }
            }
            aa[[i, j]] = x / sa;
            cc[[i, j]] = y / sa;
            nn[[i, j]] = n;
        }
    }
    (aa, cc, nn)
}

/// `frames` frames of 96² px: 300 particle images at random places, each a Gaussian of
/// its own width (σ uniform in 0.5–1.5 px) and brightness (exponential), moved by `d` px per
/// frame; with independent Gaussian noise of standard deviation `noise`, and without.
fn particle_frames(d: [f64; 2], noise: f64, frames: usize, seed: u64) -> (Vec<Array2<f32>>, Vec<Array2<f32>>) {
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let particles: Vec<[f64; 4]> = (0..300)
        .map(|_| {
            let bright = -(1.0 - rng.random_range(0.0..1.0f64)).ln();
            [rng.random_range(-8.0..104.0), rng.random_range(-8.0..104.0), rng.random_range(0.5..1.5), bright]
        })
        .collect();
    let (mut clean, mut noisy) = (Vec::new(), Vec::new());
    for t in 0..frames {
        let mut img = Array2::<f32>::zeros((96, 96));
        for &[r, c, sigma, a] in &particles {
            let (cr, cc) = (r + t as f64 * d[0], c + t as f64 * d[1]);
            let reach = 4.0 * sigma;
            let (r0, r1) = ((cr - reach).floor().max(0.0) as usize, ((cr + reach).ceil().max(0.0) as usize).min(96));
            let (c0, c1) = ((cc - reach).floor().max(0.0) as usize, ((cc + reach).ceil().max(0.0) as usize).min(96));
            for i in r0..r1 {
                for j in c0..c1 {
                    let q = ((i as f64 - cr).powi(2) + (j as f64 - cc).powi(2)) / (2.0 * sigma * sigma);
                    img[[i, j]] += (a * (-q).exp()) as f32;
                }
            }
        }
        noisy.push(img.mapv(|v| {
            let e: f64 = StandardNormal.sample(&mut rng);
            v + (noise * e) as f32
        }));
        clean.push(img);
    }
    (clean, noisy)
}

#[test]
fn sharp_texture_is_not_taken_for_noise_the_frames_leave_no_room_for() {
    // Particle images of mixed widths stand above the Gaussian through A's neighbours;
    // what the two frames leave incoherent bounds the noise, and the spike removed is held
    // to it. Rigid motion, integer and sub-pixel, one pair and four: with no noise the
    // bound is ~0 where the Gaussian reads over 4 % of A(0); with noise the bound is the
    // noise's share; the spike removed is the noise's share either way.
    use crate::stack::{MemoryStack, Normalisation};
    let windows = vec![win((24, 72), (24, 72))];
    for (d, noise, pairs) in
        [([2.0, -3.0], 0.0, 1), ([1.4, 2.3], 0.0, 4), ([2.0, -3.0], 0.25, 1), ([-0.6, 1.7], 0.25, 4)]
    {
        let (clean, noisy) = particle_frames(d, noise, pairs + 1, 5);
        let part = clean[0].slice(s![24..72, 24..72]);
        let var = mean_ss(part).1 / part.len() as f64;
        let truth = noise * noise / (var + noise * noise);
        let gaussian = {
            let r = &correlate_pair(noisy[0].view(), noisy[1].view(), &windows, 8, true)[0];
            pixel_noise_spike(r.auto.view()) / r.auto[[8, 8]]
        };
        let set = CorrelationSettings {
            window: 48,
            pairs,
            max_shift: Some(8),
            normalisation: Normalisation::Log,
            ..Default::default()
        };
        let frames: Vec<Array2<f32>> = noisy.iter().map(|f| f.mapv(f32::exp)).collect();
        let mut st = MemoryStack::new(frames, "t").unwrap();
        let mut norm = Normalised::with(&mut st, Normalisation::Log, &|_, _| {}).unwrap();
        let w = &correlate_stack(&mut norm, &windows, &set, 1, &|_, _| {}).unwrap()[0];
        let bound = w.pixel_noise_bound.expect("a bound where a spike is removed");
        eprintln!(
            "d {d:?}, {pairs} pairs: noise share {truth:.3}, bound {bound:.3}, removed {:.3}, the raw Gaussian {gaussian:.3}",
            w.pixel_noise
        );
        assert!(gaussian > truth + 0.04, "the texture is not sharp enough to test: {gaussian} against {truth}");
        assert!(w.pixel_noise <= bound + 1e-12, "the spike removed {} above the bound {bound}", w.pixel_noise);
        assert!((bound - truth).abs() < 0.02, "d {d:?}, {pairs} pairs: bound {bound} where the noise is {truth}");
        assert!((w.pixel_noise - truth).abs() < 0.02, "d {d:?}: removed {} where the noise is {truth}", w.pixel_noise);
    }
}
