//! Lab axes, views (detectors), the reconstruction grid and the material mask.
//!
//! Conventions (docs/design.md): lab frame X, Y, Z right-handed, Z up. A view has a `beam`
//! direction and an image plane spanned by `columns` and `rows`, the lab directions along
//! which column and row indices grow. `origin` holds the lab coordinates (measured along
//! the unsigned axes, or along the vector itself for a non-axis direction) of the centre of
//! pixel (row 0, column 0); `pixel_size` is length per pixel at the object.

use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One of the three lab axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Axis {
    /// Lab X.
    X,
    /// Lab Y.
    Y,
    /// Lab Z (up).
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
    /// The axis with index 0, 1 or 2.
    pub fn from_index(i: usize) -> Axis {
        [Axis::X, Axis::Y, Axis::Z][i % 3]
    }
    /// The unit vector.
    pub fn unit(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.index()] = 1.0;
        v
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(["X", "Y", "Z"][self.index()])
    }
}

/// A lab direction: a signed axis written `"+X"`, `"-Z"`, or any vector `[x, y, z]`
/// (normalised on use). Only signed axes can be used for reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DirectionRepr", into = "DirectionRepr")]
pub enum Direction {
    /// A signed lab axis; `negative` flips it.
    Axis {
        /// The axis.
        axis: Axis,
        /// True for `-X`, `-Y`, `-Z`.
        negative: bool,
    },
    /// Any non-zero vector.
    Vector([f64; 3]),
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum DirectionRepr {
    Text(String),
    Vector([f64; 3]),
}

impl TryFrom<DirectionRepr> for Direction {
    type Error = String;
    fn try_from(r: DirectionRepr) -> std::result::Result<Self, String> {
        match r {
            DirectionRepr::Text(s) => s.parse(),
            DirectionRepr::Vector(v) => {
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                if !(n.is_finite() && n > 0.0) {
                    return Err(format!("direction {v:?} must be a finite non-zero vector"));
                }
                Ok(Direction::Vector(v))
            }
        }
    }
}

impl From<Direction> for DirectionRepr {
    fn from(d: Direction) -> Self {
        match d {
            Direction::Axis { .. } => DirectionRepr::Text(d.to_string()),
            Direction::Vector(v) => DirectionRepr::Vector(v),
        }
    }
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let t = s.trim();
        let (negative, rest) = match t.chars().next() {
            Some('+') => (false, &t[1..]),
            Some('-') => (true, &t[1..]),
            _ => (false, t),
        };
        let axis = match rest.to_ascii_uppercase().as_str() {
            "X" => Axis::X,
            "Y" => Axis::Y,
            "Z" => Axis::Z,
            _ => return Err(format!("direction `{s}`: expected +X, -X, +Y, -Y, +Z, -Z or [x, y, z]")),
        };
        Ok(Direction::Axis { axis, negative })
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Direction::Axis { axis, negative } => write!(f, "{}{}", if *negative { '-' } else { '+' }, axis),
            Direction::Vector(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
        }
    }
}

impl Direction {
    /// A positive axis.
    pub fn plus(axis: Axis) -> Self {
        Direction::Axis { axis, negative: false }
    }
    /// A negative axis.
    pub fn minus(axis: Axis) -> Self {
        Direction::Axis { axis, negative: true }
    }
    /// The unit vector of this direction.
    pub fn unit(&self) -> Vector3<f64> {
        match *self {
            Direction::Axis { axis, negative } => axis.unit() * if negative { -1.0 } else { 1.0 },
            Direction::Vector(v) => Vector3::from(v).normalize(),
        }
    }
    /// The unit vector along which `origin` coordinates are measured: the unsigned axis
    /// for a signed axis, the vector itself otherwise.
    pub fn reference(&self) -> Vector3<f64> {
        match *self {
            Direction::Axis { axis, .. } => axis.unit(),
            Direction::Vector(v) => Vector3::from(v).normalize(),
        }
    }
    /// +1 or -1: how indices grow along [`Direction::reference`].
    pub fn sign(&self) -> f64 {
        match *self {
            Direction::Axis { negative: true, .. } => -1.0,
            _ => 1.0,
        }
    }
    /// The lab axis, if this is a signed axis.
    pub fn axis(&self) -> Option<Axis> {
        match *self {
            Direction::Axis { axis, .. } => Some(axis),
            Direction::Vector(_) => None,
        }
    }
}

/// A detector: beam direction, image axes, pixel size, origin and size; parallel rays, or
/// rays from a point source (cone beam) where `source_distance` is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct View {
    /// Name used in file names and messages (`"x"`).
    pub name: String,
    /// The stack this view reads or writes (multi-page TIFF, folder, or `file.h5:/dataset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stack: Option<String>,
    /// Beam direction (from source to detector).
    pub beam: Direction,
    /// Lab direction along which column indices grow.
    pub columns: Direction,
    /// Lab direction along which row indices grow (`"-Z"`: row 0 at the top).
    pub rows: Direction,
    /// Length per pixel at the object.
    pub pixel_size: f64,
    /// Lab coordinates (columns reference, rows reference) of the centre of pixel (0, 0).
    pub origin: [f64; 2],
    /// `[rows, columns]` in pixels.
    pub size: [usize; 2],
    /// A point source (cone beam): its distance to the centre plane (the plane through
    /// [`View::centre`] perpendicular to the beam), measured along the beam. `pixel_size`
    /// and `origin` are then given in that plane (a detector pixel over the plane's
    /// magnification), so a parallel-beam file stays valid and is the limit of both
    /// distances going to infinity. `None`: parallel rays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_distance: Option<f64>,
    /// A point source: its distance to the detector (for checks and the detector's own
    /// pixel pitch, `pixel_size · detector_distance / source_distance`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector_distance: Option<f64>,
    /// A point source: the lab point its central ray passes through; scene and experiment
    /// files fill in the grid centre where it is left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f64; 3]>,
}

/// The point source of a cone-beam view, in lab coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSource {
    /// The source.
    pub source: Vector3<f64>,
    /// The point of the central ray in the centre plane ([`View::centre`]).
    pub centre: Vector3<f64>,
    /// Source to the centre plane along the beam.
    pub distance: f64,
}

impl View {
    /// An axis-aligned square detector of `n × n` pixels of `pixel_size`, its image centred
    /// on the lab point `centre`, directions written like `"+X"`.
    ///
    /// # Errors
    /// [`Error::Config`] for a direction that is not a signed axis, or non-orthogonal axes.
    pub fn centred(
        name: &str,
        beam: &str,
        columns: &str,
        rows: &str,
        pixel_size: f64,
        n: usize,
        centre: [f64; 3],
    ) -> Result<View> {
        let parse = |d: &str| -> Result<Direction> {
            d.parse().map_err(|e: String| Error::config(format!("view `{name}`"), e))
        };
        let (columns, rows, beam) = (parse(columns)?, parse(rows)?, parse(beam)?);
        let (ca, ra) = match (columns.axis(), rows.axis()) {
            (Some(c), Some(r)) => (c.index(), r.index()),
            _ => return Err(Error::config(format!("view `{name}`"), "expected signed axes")),
        };
        let half = (n as f64 - 1.0) / 2.0 * pixel_size;
        let v = View {
            name: name.into(),
            stack: None,
            beam,
            columns,
            rows,
            pixel_size,
            origin: [centre[ca] - half * columns.sign(), centre[ra] - half * rows.sign()],
            size: [n, n],
            source_distance: None,
            detector_distance: None,
            centre: None,
        };
        v.validate()?;
        Ok(v)
    }

    /// Checks that the axes are orthonormal, the pixel size positive and the size non-zero.
    ///
    /// # Errors
    /// [`Error::Config`] naming the view and what is wrong.
    pub fn validate(&self) -> Result<()> {
        let ctx = || format!("view `{}`", self.name);
        if !(self.pixel_size.is_finite() && self.pixel_size > 0.0) {
            return Err(Error::config(ctx(), format!("pixel_size must be positive, got {}", self.pixel_size)));
        }
        if self.size[0] == 0 || self.size[1] == 0 {
            return Err(Error::config(ctx(), format!("size must be non-zero [rows, columns], got {:?}", self.size)));
        }
        if !self.origin.iter().all(|v| v.is_finite()) {
            return Err(Error::config(ctx(), "origin must be finite"));
        }
        let (b, c, r) = (self.beam.unit(), self.columns.unit(), self.rows.unit());
        for (n1, v1, n2, v2) in [("beam", b, "columns", c), ("beam", b, "rows", r), ("columns", c, "rows", r)] {
            if v1.dot(&v2).abs() > 1e-9 {
                return Err(Error::config(
                    ctx(),
                    format!(
                        "{n1} {} is not orthogonal to {n2} {}: expected three orthogonal directions",
                        self.dir(n1),
                        self.dir(n2)
                    ),
                ));
            }
        }
        self.validate_source()
    }

    /// A point source needs both distances, finite, the detector beyond the centre plane,
    /// and the centre its central ray passes through.
    fn validate_source(&self) -> Result<()> {
        let ctx = || format!("view `{}`", self.name);
        match (self.source_distance, self.detector_distance) {
            (None, None) => Ok(()),
            (Some(s), Some(d)) => {
                if !(s.is_finite() && s > 0.0 && d.is_finite() && d > s) {
                    return Err(Error::config(
                        ctx(),
                        format!(
                            "source_distance {s} and detector_distance {d}: expected 0 < source_distance < \
                             detector_distance (the detector behind the sample, both from the source)"
                        ),
                    ));
                }
                match self.centre {
                    Some(c) if c.iter().all(|v| v.is_finite()) => Ok(()),
                    _ => Err(Error::config(
                        ctx(),
                        "a point-source view needs `centre`, the finite lab point its central ray passes \
                         through (scene and experiment files fill in the grid centre)",
                    )),
                }
            }
            _ => Err(Error::config(
                ctx(),
                "a point-source view gives both source_distance and detector_distance (or neither, for \
                 parallel rays)",
            )),
        }
    }

    /// The point source, for a cone-beam view.
    pub fn point_source(&self) -> Option<PointSource> {
        let (s, c) = (self.source_distance?, self.centre?);
        let centre = Vector3::from(c);
        Some(PointSource { source: centre - self.beam_unit() * s, centre, distance: s })
    }

    /// The magnification of the centre plane's scale at a lab point, `s / (s + d)` with `d`
    /// the point's depth beyond the centre plane along the beam (DESIGN.md, "A
    /// point-source (cone-beam) view"): above 1 nearer the source. 1 for parallel rays.
    pub fn magnification(&self, p: &Vector3<f64>) -> f64 {
        self.point_source().map_or(1.0, |ps| ps.distance / (p - ps.source).dot(&self.beam_unit()))
    }

    /// How a cell at lab point `p` reads a velocity component along lab axis `axis` (in
    /// the image plane) from this view: `(scale, coupling)` with
    /// `v_axis = scale · x + coupling · v_beam`, where `x` is the component the view's PDF
    /// gives at the centre plane's scale and `v_beam` the cell's velocity along the beam.
    /// The image of `p` lies at `c + M·l` (lateral offset `l` from the central ray,
    /// `M = s/D`, `D` the depth from the source); differentiating,
    /// `x = M·v_axis − M·l_axis·v_beam/D`, so `scale = 1/M = D/s` and
    /// `coupling = l_axis/D`. `(1, 0)` for parallel rays.
    pub fn lab_reading(&self, p: &Vector3<f64>, axis: Axis) -> (f64, f64) {
        match self.point_source() {
            None => (1.0, 0.0),
            Some(ps) => {
                let depth = (p - ps.source).dot(&self.beam_unit());
                (depth / ps.distance, (p - ps.centre).dot(&axis.unit()) / depth)
            }
        }
    }

    /// Continuous pixel coordinates `(row, column)` where the ray through a lab point meets
    /// the image: along the beam for parallel rays ([`View::to_pixel`]), from the source
    /// for a point source, whose image of a point at depth `d` lies `s / (s + d)` times
    /// its lateral offset from the central ray away from it.
    pub fn project_point(&self, p: &Vector3<f64>) -> (f64, f64) {
        match self.point_source() {
            None => self.to_pixel(p),
            Some(ps) => {
                let b = self.beam_unit();
                let off = p - ps.centre;
                let lateral = off - b * off.dot(&b);
                self.to_pixel(&(ps.centre + lateral * self.magnification(p)))
            }
        }
    }

    /// The ray through the centre of pixel `(row, column)` as a point on it and its
    /// direction: from the source through the pixel's point in the centre plane for a
    /// point source, along the beam through the pixel's point for parallel rays. The point
    /// is the one in the centre plane, near the sample, so that a far source loses no
    /// precision to cancellation.
    pub fn ray(&self, row: f64, col: f64) -> (Vector3<f64>, Vector3<f64>) {
        let b = self.beam_unit();
        let q = self.to_lab(row, col);
        match self.point_source() {
            None => (q, b),
            Some(ps) => {
                let q = q + b * (ps.centre - q).dot(&b);
                (q, q - ps.source)
            }
        }
    }

    fn dir(&self, which: &str) -> Direction {
        match which {
            "beam" => self.beam,
            "columns" => self.columns,
            _ => self.rows,
        }
    }

    /// Beam unit vector.
    pub fn beam_unit(&self) -> Vector3<f64> {
        self.beam.unit()
    }

    /// Continuous pixel coordinates `(row, column)` of a lab point's projection
    /// (pixel centres at integers).
    pub fn to_pixel(&self, p: &Vector3<f64>) -> (f64, f64) {
        let c = (p.dot(&self.columns.reference()) - self.origin[0]) * self.columns.sign() / self.pixel_size;
        let r = (p.dot(&self.rows.reference()) - self.origin[1]) * self.rows.sign() / self.pixel_size;
        (r, c)
    }

    /// The lab point in the image plane through the lab origin at continuous pixel
    /// coordinates `(row, column)`.
    pub fn to_lab(&self, row: f64, col: f64) -> Vector3<f64> {
        let cu = self.origin[0] + self.columns.sign() * col * self.pixel_size;
        let ru = self.origin[1] + self.rows.sign() * row * self.pixel_size;
        self.columns.reference() * cu + self.rows.reference() * ru
    }

    /// The lab axis of the beam, when the view is axis-aligned.
    pub fn beam_axis(&self) -> Option<Axis> {
        self.beam.axis()
    }

    /// Signed lab-axis unit vectors of columns and rows, as the in-plane displacement
    /// axes: a displacement of +1 pixel along columns moves `pixel_size` along this vector.
    pub fn in_plane(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.columns.unit(), self.rows.unit())
    }
}

/// The reconstruction grid: values live at cell centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Lower corner (lab).
    pub lower: [f64; 3],
    /// Upper corner (lab).
    pub upper: [f64; 3],
    /// Number of cells `[nx, ny, nz]`.
    pub cells: [usize; 3],
}

impl Grid {
    /// Checks `upper > lower` and non-zero cell counts.
    ///
    /// # Errors
    /// [`Error::Config`] naming the axis.
    pub fn validate(&self) -> Result<()> {
        for a in 0..3 {
            if !(self.lower[a].is_finite() && self.upper[a].is_finite() && self.upper[a] > self.lower[a]) {
                return Err(Error::config(
                    "grid",
                    format!("upper[{a}] must exceed lower[{a}], got {} and {}", self.upper[a], self.lower[a]),
                ));
            }
            if self.cells[a] == 0 {
                return Err(Error::config("grid", format!("cells[{a}] must be at least 1")));
            }
        }
        Ok(())
    }
    /// The eight corners of the grid's box (lab): what bounds any linear function over it.
    pub fn corners(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        (0..8).map(|k| {
            Vector3::from(std::array::from_fn(|a| if k >> a & 1 == 1 { self.upper[a] } else { self.lower[a] }))
        })
    }
    /// The grid's middle, `(lower + upper)/2`: where a point source's central ray passes
    /// unless a file says otherwise.
    pub fn middle(&self) -> [f64; 3] {
        std::array::from_fn(|a| 0.5 * (self.lower[a] + self.upper[a]))
    }
    /// Cell size along each axis.
    pub fn spacing(&self) -> [f64; 3] {
        std::array::from_fn(|a| (self.upper[a] - self.lower[a]) / self.cells[a] as f64)
    }
    /// Lab coordinate of cell centre `i` along axis `a`.
    pub fn center_1d(&self, a: usize, i: usize) -> f64 {
        self.lower[a] + (i as f64 + 0.5) * self.spacing()[a]
    }
    /// Lab position of the centre of cell `[i, j, k]`.
    pub fn center(&self, idx: [usize; 3]) -> Vector3<f64> {
        Vector3::new(self.center_1d(0, idx[0]), self.center_1d(1, idx[1]), self.center_1d(2, idx[2]))
    }
    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.cells.iter().product()
    }
    /// True when the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The material region: cells outside it get no value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Mask {
    /// A cylinder about Z (infinite along Z; the grid bounds it).
    Cylinder {
        /// Axis position `[x, y]` (default the Z axis, as for the scene's cylinder).
        #[serde(default)]
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Lower corner.
        lower: [f64; 3],
        /// Upper corner.
        upper: [f64; 3],
    },
}

impl Mask {
    /// True when `p` is inside the material region.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        match self {
            Mask::Cylinder { center, radius } => {
                let (dx, dy) = (p.x - center[0], p.y - center[1]);
                dx * dx + dy * dy <= radius * radius
            }
            Mask::Box { lower, upper } => (0..3).all(|a| p[a] >= lower[a] && p[a] <= upper[a]),
        }
    }
    /// Checks positive radius / non-empty box.
    ///
    /// # Errors
    /// [`Error::Config`] when the mask is empty.
    pub fn validate(&self) -> Result<()> {
        let ok = match self {
            Mask::Cylinder { radius, center } => {
                radius.is_finite() && *radius > 0.0 && center.iter().all(|c| c.is_finite())
            }
            Mask::Box { lower, upper } => (0..3).all(|a| upper[a] > lower[a]),
        };
        if ok {
            Ok(())
        } else {
            Err(Error::config("mask", "the mask is empty: expected a positive radius or upper > lower"))
        }
    }
}

/// Whether cell `idx` of `grid` holds material under an optional mask.
pub fn cell_in_mask(grid: &Grid, mask: Option<&Mask>, idx: [usize; 3]) -> bool {
    mask.is_none_or(|m| m.contains(&grid.center(idx)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xview() -> View {
        View {
            name: "x".into(),
            stack: None,
            beam: "+X".parse().unwrap(),
            columns: "+Y".parse().unwrap(),
            rows: "-Z".parse().unwrap(),
            pixel_size: 0.1,
            source_distance: None,
            detector_distance: None,
            centre: None,
            origin: [-50.0, 100.0],
            size: [1000, 1000],
        }
    }

    #[test]
    fn pixel_round_trip_and_row_zero_at_top() {
        let v = xview();
        v.validate().unwrap();
        let p = Vector3::new(3.0, -50.0, 100.0);
        let (r, c) = v.to_pixel(&p);
        assert!(r.abs() < 1e-12 && c.abs() < 1e-12);
        let (r, c) = v.to_pixel(&Vector3::new(0.0, 0.0, 0.0));
        assert!((r - 1000.0).abs() < 1e-9 && (c - 500.0).abs() < 1e-9);
        let q = v.to_lab(r, c);
        assert!((q - Vector3::new(0.0, 0.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn non_orthogonal_view_is_rejected() {
        let mut v = xview();
        v.columns = "+X".parse().unwrap();
        let e = v.validate().unwrap_err().to_string();
        assert!(e.contains("not orthogonal"), "{e}");
    }

    #[test]
    fn direction_parse_and_display() {
        let d: Direction = "-z".parse().unwrap();
        assert_eq!(d.to_string(), "-Z");
        assert_eq!(d.unit(), Vector3::new(0.0, 0.0, -1.0));
        assert!("W".parse::<Direction>().is_err());
    }

    #[test]
    fn grid_centres_and_mask() {
        let g = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [10, 10, 10] };
        assert_eq!(g.center([0, 0, 0]), Vector3::new(-45.0, -45.0, 5.0));
        let m = Mask::Cylinder { center: [0.0, 0.0], radius: 50.0 };
        assert!(!cell_in_mask(&g, Some(&m), [0, 0, 0]));
        assert!(cell_in_mask(&g, Some(&m), [5, 5, 0]));
    }
}
