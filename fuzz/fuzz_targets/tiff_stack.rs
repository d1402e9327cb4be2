//! Any bytes as a TIFF stack: opening and reading frames may fail, never panic or run away.
#![no_main]

use libfuzzer_sys::fuzz_target;
use xrheo_core::io::tiff::TiffStack;
use xrheo_core::stack::FrameSource;

fuzz_target!(|data: &[u8]| {
    // The reader streams from a file, so the input goes to one (in memory on Linux).
    let dir = std::env::temp_dir();
    let path = dir.join(format!("xrheo-fuzz-{}.tif", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    if let Ok(mut s) = TiffStack::open_file(&path) {
        for k in 0..s.len().min(4) {
            let _ = s.frame(k);
        }
    }
});
