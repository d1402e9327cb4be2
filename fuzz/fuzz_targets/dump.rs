//! Any text as a LIGGGHTS/LAMMPS dump: a line-numbered error or frames, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = xrheo_core::io::dump::parse_dump(text, Path::new("fuzz.dump"), 1.0);
    }
});
