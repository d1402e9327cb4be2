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
//!  synthetic (truth)                                               deconvolve (C = A*f)
//!                                                                            ▼
//!            velocity field ◀──rheography── matching ("sudoku") ◀── PDFs f per window
//!            fabric field   ◀──fabric────── radiographs
//! ```
//!
//! Every stage takes and returns plain data (`ndarray` arrays and small serde structs
//! whose `Default` holds the thesis' values); [`prelude`] gathers one entry point per stage.
//! Frames stream through the [`stack::FrameSource`] trait, so an embedder can feed its own
//! camera SDK or format (see `examples/custom_source.rs`).
//!
//! ```
//! use xrheo_core::prelude::*;
//!
//! // Stripes varying down the rows: the wavevector is along the rows, so the grains'
//! // long axis — what fabric reports — lies along the columns (0°).
//! let img = ndarray::Array2::from_shape_fn((96, 96), |(r, _)| 1.0 + 0.5 * (r as f32 * 0.8).sin());
//! let field = fabric_image(&img.view(), &FabricSettings::default())?;
//! assert!(field.angle().iter().all(|&a| a.min(180.0 - a) < 0.5));
//! assert!(field.order().iter().all(|&o| o > 0.9));
//! # Ok::<(), xrheo_core::Error>(())
//! ```
//!
//! Conventions: lab axes X, Y, Z; a [`geom::View`] names its beam and the lab directions
//! along which its columns and rows grow; pixel centres sit at integer (row, column);
//! displacements and velocities are in lab units (length per lag, length/s).
//!
//! File formats live in [`io`] behind the cargo features `tiff`, `hdf5`, `vtk` and `plot`;
//! with `default-features = false` the crate needs no C library.
#![deny(missing_docs)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod coarse;
pub mod compare;
pub mod correlate;
pub mod deconvolve;
mod dft;
pub mod error;
pub mod fabric;
pub mod field;
pub mod geom;
pub mod io;
pub mod matching;
pub mod particle;
pub mod pdf;
pub mod pipeline;
pub mod prelude;
pub mod profile;
pub mod project;
pub mod rheography;
pub mod stack;
pub mod synthetic;
pub mod warning;

pub use error::{Error, Result};
pub use warning::Warning;
