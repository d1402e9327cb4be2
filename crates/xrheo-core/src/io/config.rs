//! Experiment and scene files (TOML, unknown keys are errors).
//!
//! The experiment file describes real or virtual acquisitions (DESIGN.md "File contracts"):
//! `[time]`, `[grid]`, optional `[mask]`, `[[views]]`, and optional tables of settings for
//! each stage, which command-line flags override. A scene file describes a synthetic scene
//! for `xrheo project --scene`: `[scene]` plus the same grid and views.

use crate::error::{Error, Result};
use crate::geom::{Grid, Mask, View};
use crate::project::ProjectionSettings;
use crate::scene::SceneSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Frame timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Seconds between frames.
    pub dt: f64,
    /// Frames between the two images of a pair.
    #[serde(default = "one")]
    pub lag: usize,
}

fn one() -> usize {
    1
}

/// An experiment: what `deconvolve` and `match` read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Timing.
    pub time: TimeSpec,
    /// Reconstruction grid.
    pub grid: Grid,
    /// Material region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<Mask>,
    /// The detectors.
    pub views: Vec<View>,
    /// Correlation settings (flags override).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation: Option<crate::correlate::CorrelationSettings>,
    /// Deconvolution settings (flags override).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deconvolution: Option<crate::deconvolve::DeconvolveSettings>,
    /// Matching settings (flags override).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matching: Option<crate::matching::MatchSettings>,
    /// Fabric settings (flags override).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fabric: Option<crate::fabric::FabricSettings>,
}

impl Experiment {
    /// An experiment with no stage settings tables.
    pub fn new(time: TimeSpec, grid: Grid, mask: Option<Mask>, views: Vec<View>) -> Self {
        Experiment { time, grid, mask, views, correlation: None, deconvolution: None, matching: None, fabric: None }
    }

    /// Checks timing, grid, mask and views (names unique, axes orthogonal).
    ///
    /// # Errors
    /// [`Error::Config`] naming the key.
    pub fn validate(&self) -> Result<()> {
        if !(self.time.dt.is_finite() && self.time.dt > 0.0) {
            return Err(Error::config(
                "time.dt",
                format!("expected a positive time step in seconds, got {}", self.time.dt),
            ));
        }
        if self.time.lag == 0 {
            return Err(Error::config("time.lag", "expected a lag of at least 1 frame"));
        }
        self.grid.validate()?;
        if let Some(m) = &self.mask {
            m.validate()?;
            let any = (0..self.grid.cells[0]).any(|i| {
                (0..self.grid.cells[1])
                    .any(|j| (0..self.grid.cells[2]).any(|k| m.contains(&self.grid.center([i, j, k]))))
            });
            if !any {
                return Err(Error::config(
                    "mask",
                    "no grid cell centre lies inside the mask: expected a mask that overlaps the grid",
                ));
            }
        }
        if self.views.is_empty() {
            return Err(Error::config("views", "expected at least one [[views]] table"));
        }
        for (i, v) in self.views.iter().enumerate() {
            v.validate()?;
            if self.views[..i].iter().any(|w| w.name == v.name) {
                return Err(Error::config(format!("views[{i}].name"), format!("duplicate view name `{}`", v.name)));
            }
            self.check_grid_in_view(i, v)?;
        }
        Ok(())
    }

    /// Every grid cell centre must project inside the view's image: a cell outside it has no
    /// interrogation window there, so no PDF and no candidates to match. Projection is affine
    /// and the image a rectangle, so the eight corner cells decide it.
    fn check_grid_in_view(&self, i: usize, v: &View) -> Result<()> {
        let n = self.grid.cells;
        let [nr, nc] = v.size;
        for corner in 0..8 {
            let idx = [0, 1, 2].map(|a| if corner >> a & 1 == 1 { n[a].saturating_sub(1) } else { 0 });
            let p = self.grid.center(idx);
            let (r, c) = v.to_pixel(&p);
            let inside = |x: f64, len: usize| (-0.5..=len as f64 - 0.5).contains(&x);
            if !(inside(r, nr) && inside(c, nc)) {
                return Err(Error::config(
                    format!("views[{i}] `{}`", v.name),
                    format!(
                        "grid cell {idx:?} (centre ({:.2}, {:.2}, {:.2})) projects to pixel (row {r:.1}, column \
                         {c:.1}), outside the {nr}×{nc} image: expected the grid inside every view (check [grid], \
                         origin and size)",
                        p.x, p.y, p.z
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The view called `name`.
    ///
    /// # Errors
    /// [`Error::Config`] listing the known names.
    pub fn view(&self, name: &str) -> Result<&View> {
        self.views.iter().find(|v| v.name == name).ok_or_else(|| {
            Error::config(
                "views",
                format!(
                    "no view named `{name}`; the experiment has {:?}",
                    self.views.iter().map(|v| &v.name).collect::<Vec<_>>()
                ),
            )
        })
    }
}

/// A synthetic scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// The scene: container, grains, flows, frames, dt.
    pub scene: SceneSpec,
    /// Frame lag for the experiment written beside the stacks.
    #[serde(default = "one")]
    pub lag: usize,
    /// Reconstruction grid (also where `truth.vti` is sampled).
    pub grid: Grid,
    /// Material mask; defaults to the container.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<Mask>,
    /// Projection settings.
    #[serde(default)]
    pub projection: ProjectionSettings,
    /// Detectors; each `stack` names its output.
    pub views: Vec<View>,
}

impl SceneFile {
    /// The experiment that describes this scene's rendered stacks.
    pub fn experiment(&self) -> Experiment {
        Experiment::new(
            TimeSpec { dt: self.scene.dt, lag: self.lag },
            self.grid.clone(),
            Some(self.mask.clone().unwrap_or_else(|| self.scene.container.mask())),
            self.views.clone(),
        )
    }
    /// Checks every part.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key.
    pub fn validate(&self) -> Result<()> {
        self.scene.validate()?;
        self.projection.validate().map_err(|e| Error::config("projection", e.to_string()))?;
        self.experiment().validate()
    }
}

/// Parses TOML text into `T`, naming the file in errors (TOML errors name line and key).
///
/// # Errors
/// [`Error::File`] with the parser's message, which names the unknown or bad key.
pub fn parse_toml<T: for<'de> Deserialize<'de>>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::file(path, e.to_string().trim_end().replace('\n', " | ")))
}

/// Reads and validates an experiment file.
///
/// # Errors
/// [`Error::Io`], [`Error::File`] or [`Error::Config`].
pub fn read_experiment(path: &Path) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let e: Experiment = parse_toml(&text, path)?;
    e.validate().map_err(|err| Error::file(path, err.to_string()))?;
    Ok(e)
}

/// Reads and validates a scene file.
///
/// # Errors
/// [`Error::Io`], [`Error::File`] or [`Error::Config`].
pub fn read_scene(path: &Path) -> Result<SceneFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let s: SceneFile = parse_toml(&text, path)?;
    s.validate().map_err(|err| Error::file(path, err.to_string()))?;
    Ok(s)
}

/// Writes a value as TOML (atomic).
///
/// # Errors
/// [`Error::Io`] naming the file.
pub fn write_toml<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = toml::to_string_pretty(value).map_err(|e| Error::file(path, format!("cannot serialise: {e}")))?;
    super::atomic_write(path, |tmp| std::fs::write(tmp, text).map_err(|e| Error::io(path, e)))
}
