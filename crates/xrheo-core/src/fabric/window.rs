//! The patch grid, the radial Hann window (eq. 5.1) and the per-bin structure tensors Q(k) in closed form (eq. 5.3).

use super::FabricSettings;
use crate::error::{Error, Result};
use ndarray::{Array2, Array3};
use serde::{Deserialize, Serialize};

/// The patches of an image: `rows × columns` patches of `patch` px every `step` px, the
/// first at pixel (0, 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PatchGrid {
    /// Patches down the image.
    pub rows: usize,
    /// Patches across the image.
    pub columns: usize,
    /// Patch width in pixels.
    pub patch: usize,
    /// Pixels between patch origins.
    pub step: usize,
}

impl PatchGrid {
    /// The patches that fit an image of `shape = [rows, columns]`.
    ///
    /// # Errors
    /// [`Error::Invalid`] for bad settings or an image smaller than one patch.
    pub fn new(shape: [usize; 2], settings: &FabricSettings) -> Result<Self> {
        settings.validate()?;
        let (w, step) = (settings.patch, settings.step());
        if shape[0] < w || shape[1] < w {
            return Err(Error::invalid(
                "patch",
                format!("{w} px patches do not fit a {}×{} image", shape[0], shape[1]),
            ));
        }
        Ok(PatchGrid { rows: (shape[0] - w) / step + 1, columns: (shape[1] - w) / step + 1, patch: w, step })
    }
    /// Number of patches.
    pub fn len(&self) -> usize {
        self.rows * self.columns
    }
    /// True when there are no patches (never, for a grid made by [`PatchGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `(row, column)` of patch `(i, j)`'s centre in pixels (pixel centres at integers).
    pub fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        let h = (self.patch as f64 - 1.0) / 2.0;
        ((i * self.step) as f64 + h, (j * self.step) as f64 + h)
    }
}

/// The radial Hann window of eq. 5.1, `W(r) = ½(1 + cos(2πr/w))` for `r ≤ w/2`, else 0,
/// with `r` measured from the patch's true centre `((w−1)/2, (w−1)/2)`.
///
/// The thesis prints `W = cos(2πr/w)/2`, which is negative beyond `r = w/4` and jumps to
/// −½ at the patch's inscribed circle; the published method (Guillard et al. 2017) and
/// its implementations use the Hann form, which falls smoothly to 0 there. A test shows
/// the printed form losing order on clean stripes.
pub fn hann_window(w: usize) -> Array2<f64> {
    let c = (w as f64 - 1.0) / 2.0;
    Array2::from_shape_fn((w, w), |(r, col)| {
        let d = (r as f64 - c).hypot(col as f64 - c);
        if d <= w as f64 / 2.0 { 0.5 * (1.0 + (std::f64::consts::TAU * d / w as f64).cos()) } else { 0.0 }
    })
}

/// Antiderivative `∬ x²/(x²+y²) dx dy = x²/2·atan(y/x) + xy/2 − y²/2·atan(x/y)`, continuous
/// with its first derivatives across the axes (so corner differences integrate any cell).
fn antiderivative_xx(x: f64, y: f64) -> f64 {
    let a = if x == 0.0 { 0.0 } else { 0.5 * x * x * (y / x).atan() };
    let b = if y == 0.0 { 0.0 } else { 0.5 * y * y * (x / y).atan() };
    a + 0.5 * x * y - b
}

/// Antiderivative `∬ xy/(x²+y²) dx dy = ¼ (x²+y²) ln(x²+y²)` (0 at the origin).
fn antiderivative_xy(x: f64, y: f64) -> f64 {
    let r2 = x * x + y * y;
    if r2 == 0.0 { 0.0 } else { 0.25 * r2 * r2.ln() }
}

/// Eq. 5.3 for the unit cell centred on `(kx, ky)` (bin units): `(Q_xx, Q_xy)`, exactly.
pub fn cell_tensor(kx: f64, ky: f64) -> (f64, f64) {
    let corners = |f: fn(f64, f64) -> f64| {
        f(kx + 0.5, ky + 0.5) - f(kx - 0.5, ky + 0.5) - f(kx + 0.5, ky - 0.5) + f(kx - 0.5, ky - 0.5)
    };
    (corners(antiderivative_xx), corners(antiderivative_xy))
}

/// The signed frequencies (bin units) an FFT index stands for: one, or both ±w/2 at the
/// Nyquist index of an even size (whose cell straddles the alias; averaging both keeps Q
/// symmetric under 90° rotations and mirrors).
fn frequencies(k: usize, w: usize) -> Vec<f64> {
    if 2 * k == w {
        vec![k as f64, -(k as f64)]
    } else if 2 * k < w {
        vec![k as f64]
    } else {
        vec![k as f64 - w as f64]
    }
}

/// Eq. 5.3 for every bin of a `w × w` FFT: `[kc][kr] → (Q_cc − ½, Q_cr)` (column, row
/// frequencies), the DC entry `(0, 0)` (its Q is exactly I/2).
pub fn structure_tensors(w: usize) -> Array3<f64> {
    let mut q = Array3::zeros((w, w, 2));
    for kc in 0..w {
        for kr in 0..w {
            let (fc, fr) = (frequencies(kc, w), frequencies(kr, w));
            let n = (fc.len() * fr.len()) as f64;
            let (mut xx, mut xy) = (0.0, 0.0);
            for &c in &fc {
                for &r in &fr {
                    let (a, b) = cell_tensor(c, r);
                    xx += a;
                    xy += b;
                }
            }
            q[[kc, kr, 0]] = xx / n - 0.5;
            q[[kc, kr, 1]] = xy / n;
        }
    }
    q[[0, 0, 0]] = 0.0;
    q[[0, 0, 1]] = 0.0;
    q
}

/// `‖T‖ = √(T_ij T_ij) = √(2(T_cc² + T_cr²))` of a traceless 2×2 tensor `(T_cc, T_cr)`.
pub fn order(t: [f64; 2]) -> f64 {
    (2.0 * (t[0] * t[0] + t[1] * t[1])).sqrt()
}

/// The long-axis director's angle in degrees, in [0, 180): the principal eigenvector of
/// `[[a, b], [b, −a]]` is at `½ atan2(b, a)` (the dominant wavevector); the director is
/// perpendicular to it.
pub fn director_angle(t: [f64; 2]) -> f64 {
    let wave = 0.5 * t[1].atan2(t[0]).to_degrees();
    (wave + 90.0).rem_euclid(180.0)
}
