//! Reading one frame of a long stack reads that frame, not the stack. Measured
//! by the bytes this process reads from files (`rchar` in /proc/self/io, Linux), in a test
//! binary of its own so that no other test reads meanwhile. A multi-page TIFF has one
//! directory per page, chained, so opening it walks n small directories (≤ 1 KiB read
//! each); the pixel data read is the frame's alone.

use ndarray::Array2;
use xrheo_core::io::tiff::{TiffFormat, TiffStack, write_stack};
use xrheo_core::stack::FrameSource;

fn bytes_read() -> Option<u64> {
    let io = std::fs::read_to_string("/proc/self/io").ok()?;
    io.lines().find_map(|l| l.strip_prefix("rchar: ")).and_then(|v| v.trim().parse().ok())
}

#[test]
fn one_frame_of_a_1000_frame_stack_reads_about_one_frame() {
    let Some(_) = bytes_read() else {
        // CI runs on Linux, where /proc/self/io exists: there a missing one fails.
        let ci = std::env::var("CI").is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false"));
        assert!(!ci, "under CI the read counter /proc/self/io must exist");
        eprintln!("no /proc/self/io on this system: skipped");
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let (n, shape) = (1000usize, (128usize, 128usize));
    let frame_bytes = (shape.0 * shape.1 * 4) as u64;
    let frames = (0..n).map(|k| Ok(Array2::from_elem(shape, k as f32 + 1.0)));
    let tif = d.path().join("long.tif");
    write_stack(&tif, TiffFormat::F32, frames.clone()).unwrap();
    let report = |what: &str, read: u64| {
        eprintln!("{what}: {read} bytes read ({:.2} frames of {frame_bytes} bytes)", read as f64 / frame_bytes as f64);
        read
    };
    let before = bytes_read().unwrap();
    let mut s = TiffStack::open_file(&tif).unwrap();
    let f = s.frame(700).unwrap();
    let tiff_read = report("TIFF open + frame 700", bytes_read().unwrap() - before);
    assert_eq!(f[[0, 0]], 701.0);
    let directories = 1024 * n as u64;
    assert!(tiff_read < 2 * frame_bytes + directories, "reading one frame read {tiff_read} bytes");

    let h5 = d.path().join("long.h5");
    xrheo_core::io::hdf5::write_stack(&h5, "frames", [shape.0, shape.1], n, frames).unwrap();
    let before = bytes_read().unwrap();
    let mut s = xrheo_core::io::hdf5::Hdf5Stack::open(&h5, "frames").unwrap();
    let f = s.frame(700).unwrap();
    let h5_read = report("HDF5 open + frame 700", bytes_read().unwrap() - before);
    assert_eq!(f[[0, 0]], 701.0);
    assert!(h5_read < 5 * frame_bytes, "reading one frame read {h5_read} bytes");
}
