//! Fabric from rendered radiographs of aligned grains with a known director field
//!: time-averaged T̄ over independent packings of a 60 mm slab, 48 px patches.
//! One frame's patches hold ~30 grains, so a single frame's director scatters by ~4°;
//! T̄ over 256 configurations brings every patch within 2°.

use xrheo_core::fabric::{FabricSettings, fabric_stack};
use xrheo_core::particle::Shape;
use xrheo_core::synthetic::{AngleErrors, angle_errors, director_field, slab_radiographs, slab_view, truth_angles};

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
