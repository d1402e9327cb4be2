//! One entry point per stage, taking and returning plain data: what an embedder calls.
//!
//! Each submodule wires the numerics of one stage to its inputs (scenes, stacks,
//! experiments) without any file format or terminal concern.

pub mod errors;
pub mod project;
pub mod table;
pub mod velocimetry;
mod window;
