//! Synthetic scenes: a random packing of grains in a container, moved frame by frame by
//! prescribed flows, with the truth a reconstruction is judged against.
//!
//! Flows (velocities add):
//! - `antisymmetric`: the thesis' vertical flow `U_z = U_max (r/R) sin(2(θ − φ0))`
//!   (eq. 3.1/3.2, with a rotation φ0 so the 0° and 45° alignments are one parameter);
//! - `rotation`: rigid-body rotation about Z, `(u, v) = ω (−(y − y0), x − x0)`;
//! - `shear`: simple shear `v_flow = rate · (x_gradient − offset)`.
//!
//! Particles leave and re-enter periodically (along Z for the cylinder's height; along
//! their chord for a cylinder wall; modulo the box for a box).
//!
//! Everything here exists to give a method a known truth: scenes rendered by
//! [`crate::project`], the exact PDFs and velocity fields they imply, ensembles of
//! independent packings, and checks of a stage against the grains. Tests, benches and the
//! demo use it; the real pipelines do not need it (except `xrheo project --scene`).

mod checks;
mod cone;
mod ensemble;
mod pack;
mod scene;
mod slab;
mod truth;

pub use checks::{WindowErrors, projected_volume_error, window_errors};
pub use cone::{PointSourceErrors, point_source_case, point_source_errors};
pub use ensemble::Ensemble;
pub use pack::{advance, pack};
pub use scene::{Container, Flow, Grains, Orientation, SceneSpec};
pub use slab::{
    AngleErrors, angle_errors, director_field, slab_packings, slab_radiographs, slab_stream, slab_view, truth_angles,
};
pub use truth::{exact_pdf, exact_view_pdfs, grain_pdfs, grain_pdfs_from, truth_field};

#[cfg(test)]
mod tests;
