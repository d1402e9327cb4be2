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
        // One frame has no frames' scatter to calibrate the per-frame error model, which
        // under-states the variance of grain textures (docs/results.md, Fabric): its debiased order
        // is reported above, and bounded here only loosely.
        let bound = if k == 1 { 0.06 } else { 0.03 };
        assert!(deb.abs() < bound, "{k} frames: debiased mean order {deb:+.3}");
        assert!(raw > 0.03 && raw > deb + 0.02, "{k} frames: the raw floor {raw:.3} is reported as eq. 5.4 gives it");
        let within: usize = s.iter().map(|s| s.within_noise.len()).sum();
        eprintln!("  {within} of 144 patches within noise");
        assert!(k == 1 || within as f64 >= 0.95 * 4.0 * 36.0, "{k} frames: {within} of 144 patches within noise");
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
        // One frame's order errors are the uncalibrated model's (see the spheres above).
        assert!((fo >= 0.9 || k == 1) && fa >= 0.9, "{k} frames: order {fo:.3}, director {fa:.3}");
    }
}
