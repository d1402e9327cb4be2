//! rheography from exact PDFs — the antisymmetric flow at 45° and 0°, and
//! rigid-body rotation seen by three views.

mod common;
use common::*;
use xrheo_core::matching::MatchSettings;
use xrheo_core::rheography::{ViewPdfs, reconstruct};
use xrheo_core::synthetic::exact_view_pdfs;
use xrheo_core::synthetic::{Container, Flow, truth_field};

/// The antisymmetric flow (U_max = 10) rotated by `phi0` on an `n`³ grid, its mask, and the
/// exact PDFs of its X and Y views (180 px windows).
fn antisymmetric_views(
    phi0: f64,
    n: usize,
) -> (xrheo_core::synthetic::SceneSpec, xrheo_core::geom::Grid, xrheo_core::geom::Mask, [ViewPdfs; 2]) {
    let scene = antisymmetric(phi0, 10.0);
    let grid = cylinder_grid(n);
    let mask = scene.container.mask();
    let c = [0.0, 0.0, 50.0];
    let vx = view("x", "+X", "+Y", "-Z", 0.0667, 1500, c);
    let vy = view("y", "+Y", "-X", "-Z", 0.0667, 1500, c);
    let views =
        [exact_view_pdfs(&scene, &vx, &grid, 180, 1).unwrap(), exact_view_pdfs(&scene, &vy, &grid, 180, 1).unwrap()];
    (scene, grid, mask, views)
}

fn antisymmetric_error(phi0: f64) -> (f64, usize, Vec<xrheo_core::Warning>) {
    let u_max = 10.0;
    let (scene, grid, mask, views) = antisymmetric_views(phi0, 21);
    let rec = reconstruct(&grid, Some(&mask), &views, &MatchSettings::default(), &|_, _| {}).unwrap();
    let truth = truth_field(&scene, &grid, Some(&mask));
    // Never filled outside the mask; u, v not matched with two views.
    for ((i, j, k, a), v) in rec.velocity.indexed_iter() {
        if !mask.contains(&grid.center([i, j, k])) || a < 2 {
            assert!(v.is_nan());
        }
    }
    let (e, n) = rms(rec
        .velocity
        .indexed_iter()
        .filter(|((_, _, _, a), _)| *a == 2)
        .map(|((i, j, k, _), v)| (*v, truth[[i, j, k, 2]])));
    let mut r: Vec<f64> = rec.slices.iter().map(|s| s.spread_ratio).collect();
    r.sort_by(f64::total_cmp);
    eprintln!("phi0 {phi0}: spread ratios min {:.3} median {:.3} max {:.3}", r[0], r[r.len() / 2], r[r.len() - 1]);
    (e / u_max, n, rec.non_unique_warnings())
}

#[test]
fn antisymmetric_flow_at_45_degrees_is_recovered_and_at_0_degrees_is_not() {
    let (e45, n45, w45) = antisymmetric_error(45.0);
    let (e0, _, w0) = antisymmetric_error(0.0);
    eprintln!(
        "antisymmetric: RMS(w)/U_max 45° = {e45:.4} over {n45} cells, 0° = {e0:.4}; warnings 45°: {w45:?}; 0°: {w0:?}"
    );
    assert!(n45 > 5000);
    assert!(e45 < 0.10, "45°: {e45}");
    assert!(e0 > 2.0 * e45, "0° should be clearly worse: {e0} vs {e45}");
    assert!(!w0.is_empty(), "the non-uniqueness warning must fire at 0°");
    assert!(w45.is_empty(), "no warning at 45°: {w45:?}");
}

/// Rigid rotation (ω = 0.2, a 50 mm cylinder) on a 15³ grid and the exact PDFs of its three
/// views (120 px windows): ω, the scene, grid, mask and views.
fn rotation_views()
-> (f64, xrheo_core::synthetic::SceneSpec, xrheo_core::geom::Grid, xrheo_core::geom::Mask, [ViewPdfs; 3]) {
    let omega = 0.2;
    let mut scene = antisymmetric(0.0, 0.0);
    scene.flows = vec![Flow::Rotation { omega, center: [0.0, 0.0] }];
    scene.container = Container::Cylinder { center: [0.0, 0.0], radius: 50.0, height: 100.0 };
    let grid = cylinder_grid(15);
    let mask = scene.container.mask();
    let c = [0.0, 0.0, 50.0];
    let views = [
        exact_view_pdfs(&scene, &view("x", "+X", "+Y", "-Z", 0.1, 1000, c), &grid, 120, 1).unwrap(),
        exact_view_pdfs(&scene, &view("y", "+Y", "-X", "-Z", 0.1, 1000, c), &grid, 120, 1).unwrap(),
        exact_view_pdfs(&scene, &view("z", "-Z", "+X", "+Y", 0.1, 1000, c), &grid, 120, 1).unwrap(),
    ];
    (omega, scene, grid, mask, views)
}

#[test]
fn rigid_rotation_seen_by_three_views() {
    let (omega, scene, grid, mask, views) = rotation_views();
    let rec = reconstruct(&grid, Some(&mask), &views, &MatchSettings::default(), &|_, _| {}).unwrap();
    assert_eq!(rec.matched, [true, true, true]);
    let truth = truth_field(&scene, &grid, Some(&mask));
    let vmax = omega * 50.0;
    let (eu, _) = rms(rec.velocity.indexed_iter().filter(|(i, _)| i.3 == 0).map(|(i, v)| (*v, truth[i])));
    let (ev, _) = rms(rec.velocity.indexed_iter().filter(|(i, _)| i.3 == 1).map(|(i, v)| (*v, truth[i])));
    let (ew, _) = rms(rec.velocity.indexed_iter().filter(|(i, _)| i.3 == 2).map(|(_, v)| (*v, 0.0)));
    eprintln!("rotation: RMS u/vmax {:.4}, v/vmax {:.4}, w/vmax {:.4}", eu / vmax, ev / vmax, ew / vmax);
    assert!(eu / vmax < 0.10 && ev / vmax < 0.10, "u {eu} v {ev}");
    assert!(ew / vmax < 0.05, "w {ew}");
}

/// The matched velocity's uncertainty from the PDFs': the antisymmetric flow at 45° from
/// exact PDFs, each window's mean given a sampling error of σ px per lag. Over draws of
/// those errors the cells' matched w moves more the larger σ; by at least σ's velocity at
/// 0.4 px (each cell holds one percentile of two windows, one a view); not at all at σ = 0;
/// and without errors no uncertainty is written and the field is the same. Measured: the
/// median is 0.11, 0.26, 0.55 (U_max = 10) at σ = 0.01, 0.1, 0.4 px — 16.4, 3.9 and 2.1
/// times σ's velocity: a perturbation of a hundredth of a pixel already re-ranks the best
/// paths, so the matching's own selection sets a floor of about 1 % of U_max.
#[test]
fn the_pdfs_sampling_errors_carry_through_the_matching() {
    let (_, grid, mask, exact) = antisymmetric_views(45.0, 11);
    let set = MatchSettings { draws: 10, ..Default::default() };
    // The median uncertainty of w, and σ as a velocity along w.
    let median_over = |sigma: f64| {
        let views: Vec<_> = exact
            .iter()
            .map(|v| ViewPdfs {
                mean_errors: v.pdfs.iter().map(|p| p.as_ref().map(|_| [sigma, sigma])).collect(),
                ..v.clone()
            })
            .collect();
        let rec = reconstruct(&grid, Some(&mask), &views, &set, &|_, _| {}).unwrap();
        let u = rec.uncertainty.expect("an uncertainty");
        let scale = views[0].pdfs.iter().flatten().next().unwrap().velocity_spread([sigma, sigma])[2];
        let mut w: Vec<f64> = u.index_axis(ndarray::Axis(3), 2).iter().copied().filter(|v| v.is_finite()).collect();
        w.sort_by(f64::total_cmp);
        (w[w.len() / 2], scale, rec.velocity)
    };
    let runs: Vec<_> = [0.0, 0.01, 0.1, 0.4].into_iter().map(|s| (s, median_over(s))).collect();
    for (sigma, (m, scale, _)) in &runs {
        eprintln!("σ = {sigma} px: median uncertainty of w {m:.4} ({:.2} σ)", m / scale);
    }
    assert_eq!(runs[0].1.0, 0.0, "no error, no uncertainty");
    assert!(runs.windows(2).all(|w| w[1].1.0 > w[0].1.0), "grows with σ");
    let (m, scale, _) = &runs[3].1;
    assert!(*m > *scale && *m < 3.0 * scale, "at 0.4 px: {m} against σ's {scale}");
    // Without errors: no uncertainty, and the field is the match without draws.
    let plain = reconstruct(&grid, Some(&mask), &exact, &set, &|_, _| {}).unwrap();
    assert!(plain.uncertainty.is_none());
    let v1 = &runs[1].1.2;
    assert!(v1.iter().zip(&plain.velocity).all(|(a, b)| a == b || (a.is_nan() && b.is_nan())));
}

/// Where the matching loses a rotation, from exact PDFs (three views, 15³ grid, 120 px
/// windows on 6.7 mm cells): the tangential profile's slope at every height from the z
/// view's window means alone (what the PDFs carry: 0.964, their windows cut by the wall
/// read a smaller radius), and from the matched field with the means moved to their cells'
/// centres and kept (the default: within 1 % of the rotation), kept where they are (the
/// windows' own 0.964) and neither (the matching's own loss; averaging the best paths is
/// not its cause, a single best path loses as much, docs/results.md).
#[test]
fn matching_keeps_the_rotation_its_window_means_carry() {
    let (omega, _, grid, mask, views) = rotation_views();
    let pset = xrheo_core::profile::ProfileSettings {
        omega: Some(omega),
        ..xrheo_core::profile::ProfileSettings::about_z([0.0, 0.0], 50.0)
    };
    let slopes = |f: &ndarray::Array4<f64>| -> Vec<f64> {
        let img = xrheo_core::field::field_image(&grid, vec![("velocity", f)]);
        xrheo_core::profile::profiles(&img, "velocity", &pset, None)
            .unwrap()
            .iter()
            .map(|p| p.slope_ratio.unwrap())
            .collect()
    };
    // The z view's window means, each down its own column of cells.
    let mut means = ndarray::Array4::<f64>::from_elem((15, 15, 15, 3), f64::NAN);
    for (w, p) in views[2].windows.iter().zip(&views[2].pdfs) {
        let Some(p) = p else { continue };
        for k in 0..15 {
            if mask.contains(&grid.center([w.index[0], w.index[1], k])) {
                for (a, m) in p.mean_velocity().into_iter().enumerate() {
                    means[[w.index[0], w.index[1], k, a]] = m;
                }
            }
        }
    }
    let carried = slopes(&means);
    let matched = |window_means: bool, footprint: bool| {
        let set = MatchSettings { window_means, footprint, draws: 0, ..Default::default() };
        slopes(&reconstruct(&grid, Some(&mask), &views, &set, &|_, _| {}).unwrap().velocity)
    };
    let (moved, kept, without) = (matched(true, true), matched(true, false), matched(false, false));
    let range = |v: &[f64]| (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(0.0, f64::max));
    eprintln!(
        "m/m_RBM over the heights: window means {:.3?}; matched {:.3?} with the means moved to their cells' \
         centres and kept, {:.3?} kept where they are, {:.3?} neither",
        range(&carried),
        range(&moved),
        range(&kept),
        range(&without)
    );
    for (((c, m), k), o) in carried.iter().zip(&moved).zip(&kept).zip(&without) {
        assert!((m - 1.0).abs() <= 0.01, "matched {m:.4}: expected 0.99-1.01 of the rigid rotation");
        assert!((k / c - 1.0).abs() < 0.01, "matched {k:.3} against the windows' {c:.3}");
        assert!(o / c < 0.95, "without the window means the matching should lose: {o:.3} against {c:.3}");
    }
}

/// A point source 700 mm from the 50 mm cylinder's axis (R/s = 0.071, the thesis' 70 mm
/// sample 1 m from its source: the near side magnified 1.077×, the far side 0.933×). Taking
/// out the lateral shift each cell's motion along the beam gives lowers the matched error
/// against reading the rays as parallel; what the magnification leaves (misplaced depths
/// read at the wrong scale) keeps it above the same flow seen with parallel rays. Measured:
/// |RMS(u, v, w)|/v_max 0.0448 (parallel rays), 0.0601 (the point source, shifts taken
/// out), 0.0688 (read as parallel).
#[test]
fn point_source_views_take_out_the_shift_of_motion_along_the_beam() {
    let (scene, grid, views) = xrheo_core::synthetic::point_source_case().unwrap();
    let set = MatchSettings { draws: 0, ..Default::default() };
    let errors = |s| xrheo_core::synthetic::point_source_errors(&scene, &grid, &views, 150, s, &set).unwrap();
    let (parallel, point) = (errors(None), errors(Some(700.0)));
    let (cone, assumed) = (point.modelled, point.as_parallel);
    assert_eq!(parallel.modelled, parallel.as_parallel, "parallel rays read the same either way");
    let parallel = parallel.modelled;
    eprintln!(
        "RMS(u, v, w)/v_max: parallel rays {parallel:.4?}; point source {cone:.4?}, read as parallel {assumed:.4?}"
    );
    let norm = |e: &[f64; 3]| e.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (p, c, a) = (norm(&parallel), norm(&cone), norm(&assumed));
    eprintln!("|RMS|/v_max: parallel rays {p:.4}, point source {c:.4}, read as parallel {a:.4}");
    assert!(c < 0.9 * a, "the point source's shifts taken out {c:.4} against read as parallel {a:.4}");
    assert!(cone[2] < 0.9 * assumed[2], "w: {:.4} against {:.4}", cone[2], assumed[2]);
    assert!(c < 1.4 * p, "point source {c:.4} against parallel rays {p:.4}");
}
