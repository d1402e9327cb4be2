//! Fabric from rendered radiographs of aligned grains with a known director field
//!: time-averaged T̄ over independent packings of a 60 mm slab, 48 px patches.
//! One frame's patches hold ~30 grains, so a single frame's director scatters by ~4°;
//! T̄ over 256 configurations brings every patch within 2°.

use xrheo_core::fabric::{FabricSettings, fabric_stack};
use xrheo_core::particle::Shape;
use xrheo_core::synthetic::{
    AngleErrors, angle_errors, director_field, slab_packings, slab_radiographs, slab_view, truth_angles,
};

fn measure(shape: Shape, angle: f64, gradient: f64, frames: usize) -> AngleErrors {
    let o = director_field(angle, gradient);
    let view = slab_view(60.0, 168).unwrap();
    let mut src = slab_radiographs(shape, 60.0, &o, &view, frames).unwrap();
    let f = fabric_stack(&mut src, &FabricSettings::default(), None, false, &|_, _| {}).unwrap();
    angle_errors(&f, &truth_angles(&f, &view, &o))
}

#[test]
fn rice_director_uniform_and_rotating() {
    for (angle, gradient) in [(30.0, 0.0), (10.0, 2.0)] {
        let e = measure(Shape::rice(), angle, gradient, 256);
        eprintln!("rice {angle}° + {gradient}°/mm: {e:?}");
        assert!(e.patches == 36 && e.worst < 2.0 && e.rms < 1.0, "{e:?}");
        assert!(e.bias.abs() < 0.5, "systematic rotation: {e:?}");
    }
}

#[test]
fn order_ranks_rice_over_barley_over_beads() {
    let o: Vec<f64> = [Shape::rice(), Shape::barley(), Shape::glass_bead()]
        .iter()
        .map(|&s| measure(s, 60.0, 0.0, 24).mean_order)
        .collect();
    eprintln!("mean order (24 frames) rice {:.3}, barley {:.3}, beads {:.3}", o[0], o[1], o[2]);
    assert!(o[0] > o[1] && o[1] > o[2], "{o:?}");
    assert!(o[2] < 0.06, "beads {:.3}", o[2]);
}

/// Disjoint groups of `k` consecutive frames of `src` (as many as `groups`).
fn groups(src: &mut xrheo_core::stack::MemoryStack, k: usize, groups: usize) -> Vec<xrheo_core::fabric::FabricField> {
    (0..groups)
        .map(|g| fabric_stack(src, &FabricSettings::default(), Some(g * k..(g + 1) * k), false, &|_, _| {}).unwrap())
        .collect()
}

#[test]
fn debiased_order_of_spheres_is_zero_at_one_four_and_sixteen_frames() {
    // Glass beads have no long axis: the true order is zero, and what eq. 5.4 reads is
    // the spectrum's sampling noise. Four seeds (disjoint groups of packings) per count.
    let view = slab_view(60.0, 168).unwrap();
    let mut src = slab_packings(Shape::glass_bead(), 60.0, &director_field(60.0, 0.0), &view, 1000..1064).unwrap();
    for k in [1, 4, 16] {
        let s: Vec<_> = groups(&mut src, k, 4).iter().map(|f| f.summary()).collect();
        let raw = s.iter().map(|s| s.mean_order).sum::<f64>() / 4.0;
        let deb = s.iter().map(|s| s.mean_order_debiased).sum::<f64>() / 4.0;
        let each: Vec<String> = s.iter().map(|s| format!("{:+.3}", s.mean_order_debiased)).collect();
        eprintln!("beads, {k} frames: raw mean order {raw:.3}, debiased {deb:+.3} (seeds {})", each.join(" "));
        // One frame has no frames' scatter: its patches' twist contrast scales the model.
        assert!(deb.abs() < 0.03, "{k} frames: debiased mean order {deb:+.3}");
        assert!(k > 1 || s.iter().all(|s| s.time.spatial_ratio.is_some()), "{k} frames: no twist ratio");
        assert!(raw > 0.03 && raw > deb + 0.02, "{k} frames: the raw floor {raw:.3} is reported as eq. 5.4 gives it");
        let within: usize = s.iter().map(|s| s.within_noise.len()).sum();
        eprintln!("  {within} of 144 patches within noise");
        assert!(within as f64 >= 0.95 * 4.0 * 36.0, "{k} frames: {within} of 144 patches within noise");
    }
}

#[test]
fn rice_order_and_director_errors_cover_the_256_frame_field() {
    let o = director_field(10.0, 2.0);
    let view = slab_view(60.0, 168).unwrap();
    let mut src = slab_radiographs(Shape::rice(), 60.0, &o, &view, 256).unwrap();
    let all = fabric_stack(&mut src, &FabricSettings::default(), None, false, &|_, _| {}).unwrap();
    let (d0, a0) = (all.order_debiased(), all.angle());
    for k in [1, 4, 16] {
        let (mut order_in, mut angle_in, mut n) = (0, 0, 0);
        let mut ratio = Vec::new();
        for f in groups(&mut src, k, 16) {
            let (d, e, a, ae) = (f.order_debiased(), f.order_error(), f.angle(), f.angle_error());
            for ((i, j), &dv) in d.indexed_iter() {
                n += 1;
                order_in += usize::from((dv - d0[[i, j]]).abs() <= 2.0 * e[[i, j]]);
                let da = (a[[i, j]] - a0[[i, j]] + 90.0).rem_euclid(180.0) - 90.0;
                angle_in += usize::from(da.abs() <= 2.0 * ae[[i, j]]);
                ratio.push(da.abs() / ae[[i, j]]);
            }
        }
        ratio.sort_by(f64::total_cmp);
        let (fo, fa) = (order_in as f64 / n as f64, angle_in as f64 / n as f64);
        eprintln!(
            "rice, {k} frames: order within 2× its error of the 256-frame value in {:.1} %, director in {:.1} % \
             (median |error|/uncertainty {:.2})",
            100.0 * fo,
            100.0 * fa,
            ratio[n / 2]
        );
        assert!(fo >= 0.9 && fa >= 0.9, "{k} frames: order {fo:.3}, director {fa:.3}");
    }
}

#[test]
fn a_streamed_packing_gets_error_bars_that_see_its_shared_frames() {
    // One packing carried 4 px a frame across 20 frames of a 100 mm slab (its 25 mm
    // margins keep the view full; grains cross a patch in about 12 frames): frames share
    // their grains, so T̄ is worth far fewer than 20 frames. Four streams; the order
    // compared with 64 independent packings' field, the director with the prescribed 30°.
    let o = director_field(30.0, 0.0);
    let view = slab_view(100.0, 168).unwrap();
    let mut ind = slab_packings(Shape::rice(), 100.0, &o, &view, 500..564).unwrap();
    let reference = fabric_stack(&mut ind, &FabricSettings::default(), None, false, &|_, _| {}).unwrap();
    let d0 = reference.order_debiased();
    let (mut order_in, mut angle_in, mut unscaled_in, mut n) = (0, 0, 0, 0);
    let mut taus = Vec::new();
    for seed in 600..604 {
        let mut src = xrheo_core::synthetic::slab_stream(Shape::rice(), 100.0, &o, &view, seed, 20, 1.2).unwrap();
        let f = fabric_stack(&mut src, &FabricSettings::default(), None, false, &|_, _| {}).unwrap();
        taus.push(f.time.correlation.unwrap());
        let (d, e, a, ae) = (f.order_debiased(), f.order_error(), f.angle(), f.angle_error());
        let off: Vec<f64> = d.iter().zip(d0.iter()).map(|(a, b)| a - b).collect();
        eprintln!(
            "stream {seed}: {:?}; order minus the independent field's: mean {:+.3}, RMS {:.3}; median error {:.3}",
            f.time,
            off.iter().sum::<f64>() / off.len() as f64,
            (off.iter().map(|x| x * x).sum::<f64>() / off.len() as f64).sqrt(),
            f.summary().median_order_error
        );
        let scale = f.time.scales()[0].sqrt();
        for ((i, j), &dv) in d.indexed_iter() {
            n += 1;
            let off = (dv - d0[[i, j]]).abs();
            order_in += usize::from(off <= 2.0 * e[[i, j]]);
            unscaled_in += usize::from(off <= 2.0 * e[[i, j]] / scale);
            let da = (a[[i, j]] - 30.0 + 90.0).rem_euclid(180.0) - 90.0;
            angle_in += usize::from(da.abs() <= 2.0 * ae[[i, j]]);
        }
    }
    let pct = |k: usize| 100.0 * k as f64 / n as f64;
    eprintln!(
        "streamed rice, 20 frames at 4 px a frame: frames' correlation {taus:.2?}; order within 2× its error of the \
         independent field in {:.1} % ({:.1} % without the frames' correction), director within 2× its uncertainty \
         of 30° in {:.1} %",
        pct(order_in),
        pct(unscaled_in),
        pct(angle_in)
    );
    assert!(taus.iter().all(|&t| t > 2.0), "{taus:?}");
    // The director's error bars cover; the order's are short of 90 % on a stack this
    // short against its correlation (docs/results.md, Fabric) — the frames' correction
    // must still be what brings them most of the way.
    assert!(pct(angle_in) >= 90.0, "director {:.1} %", pct(angle_in));
    assert!(
        order_in as f64 >= 1.5 * unscaled_in as f64,
        "order {:.1} % against {:.1} %",
        pct(order_in),
        pct(unscaled_in)
    );
}
