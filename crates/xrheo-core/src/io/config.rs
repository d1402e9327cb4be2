//! Experiment and scene files (TOML, unknown keys are errors).
//!
//! The experiment file describes real or virtual acquisitions (docs/config.md):
//! `[time]`, `[grid]`, optional `[mask]`, `[[views]]`, and optional tables of settings for
//! each stage, which command-line flags override. Velocimetry needs at least one view
//! ([`read_experiment`]); coarse graining DEM data needs only the time, grid and mask
//! ([`read_grid_experiment`]). A scene file describes a synthetic scene for
//! `xrheo project --scene`: `[scene]` plus the same grid and views.
//!
//! Every key documented with a default may be left out; the tests parse each table with
//! one key at a time.

use crate::error::{Error, Result};
use crate::geom::{Grid, Mask, View};
use crate::project::ProjectionSettings;
use crate::synthetic::SceneSpec;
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
    /// The detectors (none for an experiment that only coarse-grains DEM data).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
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

    /// Checks timing, grid, mask and views (at least one; names unique, axes orthogonal).
    ///
    /// # Errors
    /// [`Error::Config`] naming the key.
    pub fn validate(&self) -> Result<()> {
        if self.views.is_empty() {
            return Err(Error::config("views", "expected at least one [[views]] table"));
        }
        self.validate_grid()
    }

    /// Checks timing, grid, mask and whatever views there are: what coarse graining DEM
    /// data on the grid needs, where the experiment may have no views.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key.
    pub fn validate_grid(&self) -> Result<()> {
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
        for (i, v) in self.views.iter().enumerate() {
            v.validate()?;
            if self.views[..i].iter().any(|w| w.name == v.name) {
                return Err(Error::config(format!("views[{i}].name"), format!("duplicate view name `{}`", v.name)));
            }
            self.check_source(i, v)?;
            self.check_grid_in_view(i, v)?;
        }
        Ok(())
    }

    /// A point source outside the grid on the near side and the detector beyond it: every
    /// grid corner lies between the two along the beam.
    fn check_source(&self, i: usize, v: &View) -> Result<()> {
        let (Some(ps), Some(det)) = (v.point_source(), v.detector_distance) else {
            return Ok(());
        };
        let b = v.beam_unit();
        let depths: Vec<f64> = self.grid.corners().map(|c| (c - ps.source).dot(&b)).collect();
        let (near, far) = depths.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(n, f), &d| (n.min(d), f.max(d)));
        let ctx = || format!("views[{i}] `{}`", v.name);
        if near <= 0.0 {
            return Err(Error::config(
                ctx(),
                format!(
                    "the source, source_distance {} before the centre, lies inside or beyond the grid (its nearest \
                     corner {near:.2} from the source along the beam): expected the source outside the grid",
                    ps.distance
                ),
            ));
        }
        if far >= det {
            return Err(Error::config(
                ctx(),
                format!(
                    "detector_distance {det} is within the grid (its farthest corner {far:.2} from the source along \
                     the beam): expected the detector behind the sample"
                ),
            ));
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
            let (r, c) = v.project_point(&p);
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

/// Reads and validates an experiment file for velocimetry: it must have views.
///
/// # Errors
/// [`Error::Io`], [`Error::File`] or [`Error::Config`].
pub fn read_experiment(path: &Path) -> Result<Experiment> {
    read_experiment_with(path, Experiment::validate)
}

/// Reads and validates an experiment file whose grid is all that is used (coarse graining
/// DEM dumps): `[[views]]` may be left out.
///
/// # Errors
/// [`Error::Io`], [`Error::File`] or [`Error::Config`].
pub fn read_grid_experiment(path: &Path) -> Result<Experiment> {
    read_experiment_with(path, Experiment::validate_grid)
}

fn read_experiment_with(path: &Path, validate: fn(&Experiment) -> Result<()>) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut e: Experiment = parse_toml(&text, path)?;
    fill_centres(&mut e.views, &e.grid);
    validate(&e).map_err(|err| Error::file(path, err.to_string()))?;
    Ok(e)
}

/// Reads and validates a scene file.
///
/// # Errors
/// [`Error::Io`], [`Error::File`] or [`Error::Config`].
pub fn read_scene(path: &Path) -> Result<SceneFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut s: SceneFile = parse_toml(&text, path)?;
    fill_centres(&mut s.views, &s.grid);
    s.validate().map_err(|err| Error::file(path, err.to_string()))?;
    Ok(s)
}

/// A point-source view's central ray passes through the grid centre unless the file says
/// otherwise ([`View::centre`]).
pub fn fill_centres(views: &mut [View], grid: &Grid) {
    let c = grid.middle();
    for v in views.iter_mut().filter(|v| v.source_distance.is_some() && v.centre.is_none()) {
        v.centre = Some(c);
    }
}

/// Writes a value as TOML (atomic).
///
/// # Errors
/// [`Error::Io`] naming the file.
pub fn write_toml<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = toml::to_string_pretty(value).map_err(|e| Error::file(path, format!("cannot serialise: {e}")))?;
    super::atomic_write(path, |tmp| std::fs::write(tmp, text).map_err(|e| Error::io(path, e)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::CorrelationSettings;
    use crate::deconvolve::DeconvolveSettings;
    use crate::fabric::FabricSettings;
    use crate::matching::MatchSettings;
    use serde::de::DeserializeOwned;
    use std::fmt::Debug;

    const GRID: &str = "[grid]\nlower = [-20.0, -20.0, 0.0]\nupper = [20.0, 20.0, 40.0]\ncells = [3, 3, 3]\n";
    const VIEW: &str = "[[views]]\nname = \"x\"\nbeam = \"+X\"\ncolumns = \"+Y\"\nrows = \"-Z\"\npixel_size = 0.2\n\
                        origin = [-20.0, 40.0]\nsize = [201, 201]\n";
    const SCENE: &str = "[scene]\nframes = 4\ndt = 0.1\n[scene.container]\nkind = \"cylinder\"\nradius = 20.0\n\
                         height = 40.0\n[scene.grains]\ncount = 10\nmu = 0.08\nshape = { kind = \"sphere\", r = 1.0 }\n";

    fn experiment(extra: &str) -> Experiment {
        let text = format!("[time]\ndt = 0.1\n{GRID}{VIEW}{extra}");
        let e: Experiment = parse_toml(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{extra}: {e}"));
        e.validate().unwrap();
        e
    }

    fn scene(extra: &str) -> SceneFile {
        let text = format!("{SCENE}{GRID}{VIEW}{extra}");
        let s: SceneFile = parse_toml(&text, Path::new("s.toml")).unwrap_or_else(|e| panic!("{extra}: {e}"));
        s.validate().unwrap();
        s
    }

    /// Every key of `T`'s default, set alone in `[name]`, gives back `T::default()`: so every
    /// other key took its default when left out. Returns how many keys were tried.
    fn one_key_at_a_time<T>(name: &str, read: impl Fn(&str) -> Option<T>) -> usize
    where
        T: Default + Serialize + DeserializeOwned + PartialEq + Debug,
    {
        assert_eq!(read(&format!("[{name}]\n")), Some(T::default()), "empty [{name}]");
        let toml::Value::Table(keys) = toml::Value::try_from(T::default()).unwrap() else { panic!("{name}") };
        for (k, v) in &keys {
            let text = format!("[{name}]\n{k} = {v}\n");
            assert_eq!(read(&text), Some(T::default()), "{text}");
        }
        keys.len()
    }

    #[test]
    fn every_stage_table_of_an_experiment_takes_its_defaults_key_by_key() {
        let n = one_key_at_a_time::<CorrelationSettings>("correlation", |t| experiment(t).correlation);
        assert!(n >= 8, "{n} correlation keys (max_shift defaults to none: window/4)");
        let c = experiment("[correlation]\nmax_shift = 30\n").correlation.unwrap();
        assert_eq!(c, CorrelationSettings { max_shift: Some(30), ..Default::default() });
        let n = one_key_at_a_time::<DeconvolveSettings>("deconvolution", |t| experiment(t).deconvolution);
        assert!(n >= 6, "{n} deconvolution keys");
        one_key_at_a_time::<MatchSettings>("matching", |t| experiment(t).matching);
        one_key_at_a_time::<FabricSettings>("fabric", |t| experiment(t).fabric);
        // A key whose default is "none" set alone leaves the others at their defaults.
        let d = experiment("[deconvolution]\nkernel = 5\n").deconvolution.unwrap();
        assert_eq!(d, DeconvolveSettings { kernel: Some(5), ..Default::default() });
    }

    #[test]
    fn time_lag_mask_centre_and_stage_tables_default_when_left_out() {
        let e = experiment("");
        assert_eq!(e.time.lag, 1);
        assert_eq!((e.mask, e.correlation, e.deconvolution, e.matching, e.fabric), (None, None, None, None, None));
        let e = experiment("[mask]\nkind = \"cylinder\"\nradius = 18.0\n");
        assert_eq!(e.mask, Some(Mask::Cylinder { center: [0.0, 0.0], radius: 18.0 }));
    }

    #[test]
    fn every_projection_key_and_the_scene_defaults_hold_when_left_out() {
        let n = one_key_at_a_time::<ProjectionSettings>("projection", |t| Some(scene(t).projection));
        assert_eq!(n, 2, "i0 and supersample (photons defaults to none)");
        let p = scene("[projection]\nphotons = 1000.0\n").projection;
        assert_eq!(p, ProjectionSettings { photons: Some(1000.0), ..Default::default() });
        let s = scene("");
        assert_eq!((s.lag, s.scene.seed, s.projection), (1, 1, ProjectionSettings::default()));
        assert_eq!(s.scene.grains.orientation, crate::synthetic::Orientation::Random);
        assert!(s.scene.flows.is_empty());
        assert!(s.mask.is_none());
        assert_eq!(s.experiment().mask, Some(s.scene.container.mask()), "the mask defaults to the container");
        let crate::synthetic::Container::Cylinder { center, .. } = s.scene.container else { panic!("cylinder") };
        assert_eq!(center, [0.0, 0.0]);
    }

    #[test]
    fn optional_flow_and_orientation_keys_default_to_zero() {
        use crate::synthetic::{Flow, Orientation};
        let s = scene(
            "[[scene.flows]]\nkind = \"antisymmetric\"\nu_max = 1.0\nradius = 20.0\n\
             [[scene.flows]]\nkind = \"rotation\"\nomega = 0.1\n\
             [[scene.flows]]\nkind = \"shear\"\nrate = 0.1\nflow = \"Y\"\ngradient = \"X\"\n\
             [[scene.flows]]\nkind = \"plug\"\nspeed = 0.5\nflow = \"Y\"\ngradient = \"X\"\n",
        );
        assert_eq!(
            s.scene.flows,
            vec![
                Flow::Antisymmetric { u_max: 1.0, radius: 20.0, phi0: 0.0, center: [0.0, 0.0] },
                Flow::Rotation { omega: 0.1, center: [0.0, 0.0] },
                Flow::Shear { rate: 0.1, flow: crate::geom::Axis::Y, gradient: crate::geom::Axis::X, offset: 0.0 },
                Flow::Plug { speed: 0.5, flow: crate::geom::Axis::Y, gradient: crate::geom::Axis::X, at: 0.0 },
            ]
        );
        let text =
            format!("{SCENE}orientation = {{ kind = \"director\", normal = \"Z\", angle = 30.0 }}\n{GRID}{VIEW}");
        let s: SceneFile = parse_toml(&text, Path::new("s.toml")).unwrap();
        assert_eq!(
            s.scene.grains.orientation,
            Orientation::Director { normal: crate::geom::Axis::Z, angle: 30.0, gradient: 0.0, spread: 0.0 }
        );
    }

    #[test]
    fn a_dem_only_experiment_needs_time_grid_and_mask_but_no_views() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dem.toml");
        let text = format!("[time]\ndt = 0.1\n{GRID}[mask]\nkind = \"cylinder\"\nradius = 18.0\n");
        std::fs::write(&path, text).unwrap();
        let e = read_grid_experiment(&path).unwrap();
        assert!(e.views.is_empty());
        assert_eq!(e.grid.cells, [3, 3, 3]);
        // Velocimetry still needs views, and says so with the file's name.
        let msg = read_experiment(&path).unwrap_err().to_string();
        assert!(msg.contains("dem.toml") && msg.contains("[[views]]"), "{msg}");
        // A DEM-only experiment with a bad grid is still refused.
        std::fs::write(&path, "[time]\ndt = 0.1\n[grid]\nlower = [0, 0, 0]\nupper = [1, 1, 1]\ncells = [0, 1, 1]\n")
            .unwrap();
        let msg = read_grid_experiment(&path).unwrap_err().to_string();
        assert!(msg.contains("cells[0]"), "{msg}");
    }
}
