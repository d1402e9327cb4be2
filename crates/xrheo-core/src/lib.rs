//! # xrheo-core: X-ray rheography of granular flows
//!
//! Internal 3-D velocity and fabric fields of flowing granular materials from high-speed
//! radiographs taken along two or three orthogonal beams, after D. B. Nepal, *Mixing
//! kinematics in granular materials using x-ray rheography* (equation numbers below refer
//! to it), building on Baker et al. 2018 (rheography), Baker & Einav 2021 (deep velocimetry)
//! and Guillard, Marks & Einav 2017 (fabric).
//!
//! Data flow one way, each stage a function of plain data:
//!
//! ```text
//! particles ──project──▶ radiographs ──stack──▶ L = ln(I/⟨I⟩_t) ──correlate──▶ A, C
//!     │                                                                      │
//!  scene (truth)                                                   deconvolve (C = A*f)
//!                                                                            ▼
//!            velocity field ◀──rheography── matching ("sudoku") ◀── PDFs f per window
//!            fabric field   ◀──fabric────── radiographs
//! ```
//!
//! File formats live in [`io`] behind the cargo features `tiff`, `hdf5`, `vtk` and `plot`;
//! with `default-features = false` the crate needs no C library.
#![deny(missing_docs)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod correlate;
pub mod deconvolve;
pub mod error;
pub mod fabric;
pub mod field;
pub mod geom;
pub mod io;
pub mod matching;
pub mod particle;
pub mod pdf;
pub mod pipeline;
pub mod project;
pub mod rheography;
pub mod scene;
pub mod stack;

pub use error::{Error, Result};
