//! Compiles and runs against `xrheo-core` with `default-features = false`, as a Rust tool
//! embedding the crate would: no HDF5, TIFF, VTK or plotting, plain data in and out.
//! CI builds and tests this package on its own, so its features are not unified with
//! the CLI's.

#[cfg(test)]
mod tests {
    use ndarray::Array2;
    use xrheo_core::fabric::{FabricSettings, fabric_image};
    use xrheo_core::pdf::percentiles_1d;
    use xrheo_core::stack::{FnSource, FrameSource};

    #[test]
    fn a_stage_runs_on_plain_arrays() {
        // Stripes whose wavevector is along the columns: long axes along the rows (90°).
        let img = Array2::from_shape_fn((96, 96), |(_, c)| 1.0 + 0.5 * (c as f32 * 0.9).sin());
        let f = fabric_image(&img.view(), &FabricSettings::default()).unwrap();
        assert!(f.angle().iter().all(|a| (a - 90.0).abs() < 0.5));
        assert!(f.order().iter().all(|&o| o > 0.9));
    }

    #[test]
    fn frames_stream_from_a_closure_and_percentiles_are_plain_vectors() {
        let mut src = FnSource::new(3, [4, 5], "closure", |k| Ok(Array2::from_elem((4, 5), k as f32 + 1.0)));
        assert_eq!(src.frame(2).unwrap()[[0, 0]], 3.0);
        let p = percentiles_1d(&[0.25, 0.5, 0.25], 1.0, 3);
        assert_eq!(p.len(), 3);
    }
}
