//! Any text as an experiment or a scene file: parse, then validate; errors, never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use xrheo_core::io::config::{Experiment, SceneFile, parse_toml};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(e) = parse_toml::<Experiment>(text, Path::new("fuzz.toml")) {
        let _ = e.validate();
    }
    if let Ok(s) = parse_toml::<SceneFile>(text, Path::new("fuzz.toml")) {
        let _ = s.validate();
    }
});
