//! The small public surface an embedder needs: one entry point per stage and its
//! settings, each `Default` giving the thesis' values. `use xrheo_core::prelude::*;`
//!
//! | stage | entry point | settings (defaults) |
//! |---|---|---|
//! | scene | [`pack`], [`advance`], [`truth_field`] | [`SceneSpec`] |
//! | projection | [`radiograph`] (eq. 3.4) | [`ProjectionSettings`] (I0 = 1, one ray per pixel) |
//! | frames | [`FrameSource`] (your own), [`FnSource`], [`MemoryStack`] | — |
//! | normalisation | [`Normalised`] (eq. 3.7) | [`Normalisation`] (mean intensity) |
//! | correlation | [`correlate_stack`] over [`grid_windows`] / [`regular_windows`] | [`CorrelationSettings`] (180 px, 20 pairs) |
//! | deconvolution | [`deconvolve`] (eq. 3.12) | [`DeconvolveSettings`] (α = 0.01) |
//! | one view, stacks → PDFs | [`deconvolve_view`] | the two above |
//! | matching | [`reconstruct`] (eq. 3.14 percentiles, random paths) | [`MatchSettings`] (5000 paths, best 50) |
//! | fabric | [`fabric_image`], [`fabric_stack`] (eqs. 5.1–5.4) | [`FabricSettings`] (48 px, 50 %) |

pub use crate::correlate::{CorrelationSettings, WindowCorrelation, correlate_stack, grid_windows, regular_windows};
pub use crate::deconvolve::{Deconvolution, DeconvolveSettings, Solver, Support, deconvolve};
pub use crate::error::{Error, Result};
pub use crate::fabric::{FabricField, FabricSettings, fabric_image, fabric_stack};
pub use crate::field::rms_difference;
pub use crate::geom::{Axis, Direction, Grid, Mask, View};
pub use crate::matching::MatchSettings;
pub use crate::particle::{Particle, Shape};
pub use crate::pdf::Pdf;
pub use crate::pipeline::velocimetry::deconvolve_view;
pub use crate::project::{ProjectionSettings, radiograph};
pub use crate::rheography::{Reconstruction, ViewPdfs, reconstruct};
pub use crate::stack::{FnSource, FrameSource, MemoryStack, Normalisation, Normalised};
pub use crate::synthetic::{Container, Flow, Grains, Orientation, SceneSpec, advance, pack, truth_field};
