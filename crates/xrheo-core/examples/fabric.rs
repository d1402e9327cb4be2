//! Orientation and order of an in-memory image: rendered slabs of aligned "jasmine rice"
//! whose long axes turn across the image, measured by the Fourier structure tensor
//! (thesis eqs. 5.1–5.4) and compared with the prescribed director field.
//!
//! `cargo run --release -p xrheo-core --example fabric`

use xrheo_core::fabric::{FabricSettings, fabric_image, fabric_stack};
use xrheo_core::particle::Shape;
use xrheo_core::stack::FrameSource;
use xrheo_core::synthetic::{angle_errors, director_field, slab_radiographs, slab_view, truth_angles};

fn main() -> xrheo_core::Result<()> {
    // Long axes at 10° from X, turning by 2° per mm along X, seen along Z.
    let orientation = director_field(10.0, 2.0);
    let view = slab_view(60.0, 200)?;
    let mut stack = slab_radiographs(Shape::rice(), 60.0, &orientation, &view, 64)?;
    let settings = FabricSettings::default();

    // One image: a plain ndarray in, a field of directors and orders out.
    let one = fabric_image(&stack.frame(0)?.view(), &settings)?;
    let e1 = angle_errors(&one, &truth_angles(&one, &view, &orientation));
    println!(
        "one frame, {} patches of {} px: mean order {:.3}, director error RMS {:.2}° (worst {:.2}°)",
        e1.patches, settings.patch, e1.mean_order, e1.rms, e1.worst
    );

    // Time-averaged T̄ over 64 configurations, as the thesis averages over a steady flow.
    let avg = fabric_stack(&mut stack, &settings, None, false, &|_, _| {})?;
    let e = angle_errors(&avg, &truth_angles(&avg, &view, &orientation));
    println!(
        "T̄ over 64 frames: mean order {:.3}, director error RMS {:.2}° (worst {:.2}°, bias {:+.2}°)",
        e.mean_order, e.rms, e.worst, e.bias
    );
    let s = avg.summary();
    println!("angle histogram (10° bins from 0°): {:?}", s.angle_histogram);
    if e.rms < 2.0 {
        Ok(())
    } else {
        Err(xrheo_core::Error::invalid("example check", format!("RMS {:.2}°, expected below 2°", e.rms)))
    }
}
