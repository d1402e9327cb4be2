//! Displacement PDFs of one window: marginals, moments and the equal-probability
//! percentiles that feed the matching (thesis eq. 3.14), in lab units.
//!
//! A PDF is stored on integer pixel displacements `−Mr…Mr` (rows) × `−Mc…Mc` (columns).
//! Each value is the probability of a unit-wide bin centred on its displacement, so the
//! cumulative distribution is piecewise linear and starts at `U_min = −M − ½` (the lower
//! edge of the support; the thesis' `−window/2` gives the same percentiles because f is
//! zero below the support). Velocities are `displacement · pixel_size / (lag · dt)`.

use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// A window's displacement PDF with what is needed to turn pixels into lab velocities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pdf {
    /// Probabilities `[2Mr+1, 2Mc+1]`, summing to 1.
    pub f: Array2<f64>,
    /// Lab unit vector of a +1 row displacement (the view's `rows` direction).
    pub row_axis: [f64; 3],
    /// Lab unit vector of a +1 column displacement.
    pub col_axis: [f64; 3],
    /// Length per pixel.
    pub pixel_size: f64,
    /// Seconds between frames.
    pub dt: f64,
    /// Frames between the images of a pair.
    pub lag: usize,
}

/// Equal-probability percentiles `U_1 … U_n` of a 1-D bin distribution (eq. 3.14):
/// `∫_{U_min}^{U_i} f = i/(n+1)`, with bin j centred at `x0 + j` and unit width.
/// Returns an empty vector for an all-zero distribution.
pub fn percentiles_1d(p: &[f64], x0: f64, n: usize) -> Vec<f64> {
    let total: f64 = p.iter().sum();
    if total.is_nan() || total <= 0.0 || n == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(n);
    let (mut j, mut below) = (0usize, 0.0f64);
    for i in 1..=n {
        let q = total * i as f64 / (n + 1) as f64;
        while j < p.len() && below + p[j] < q {
            below += p[j];
            j += 1;
        }
        let j1 = j.min(p.len() - 1);
        let frac = if p[j1] > 0.0 { ((q - below) / p[j1]).clamp(0.0, 1.0) } else { 0.5 };
        out.push(x0 + j1 as f64 - 0.5 + frac);
    }
    out
}

fn moments(p: &[f64], x0: f64) -> (f64, f64) {
    let t: f64 = p.iter().sum();
    if t.is_nan() || t <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    let m = p.iter().enumerate().map(|(j, v)| (x0 + j as f64) * v).sum::<f64>() / t;
    let v = p.iter().enumerate().map(|(j, v)| (x0 + j as f64 - m).powi(2) * v).sum::<f64>() / t;
    (m, v.sqrt())
}

impl Pdf {
    /// Velocity of one pixel of displacement (length/s).
    pub fn scale(&self) -> f64 {
        self.pixel_size / (self.lag as f64 * self.dt)
    }
    /// Half-widths `[Mr, Mc]`.
    pub fn radius(&self) -> [usize; 2] {
        [self.f.nrows() / 2, self.f.ncols() / 2]
    }
    /// Marginal over columns: the distribution of row displacements.
    pub fn marginal_rows(&self) -> Vec<f64> {
        self.f.rows().into_iter().map(|r| r.sum()).collect()
    }
    /// Marginal over rows: the distribution of column displacements.
    pub fn marginal_cols(&self) -> Vec<f64> {
        self.f.columns().into_iter().map(|c| c.sum()).collect()
    }
    /// Mean and standard deviation in pixels, `[(rows), (columns)]`.
    pub fn moments_px(&self) -> [(f64, f64); 2] {
        let m = self.radius();
        [moments(&self.marginal_rows(), -(m[0] as f64)), moments(&self.marginal_cols(), -(m[1] as f64))]
    }
    /// Mean velocity in lab axes (length/s); the beam component is 0.
    pub fn mean_velocity(&self) -> [f64; 3] {
        let [(mr, _), (mc, _)] = self.moments_px();
        std::array::from_fn(|a| (mr * self.row_axis[a] + mc * self.col_axis[a]) * self.scale())
    }
    /// Standard deviation of the velocity along each lab axis (length/s).
    pub fn std_velocity(&self) -> [f64; 3] {
        let [(_, sr), (_, sc)] = self.moments_px();
        self.velocity_spread([sr, sc])
    }
    /// A spread or error of `[rows, columns]` pixels per lag (a standard deviation, a
    /// sampling error) along each lab axis in length/s; the beam component is 0.
    pub fn velocity_spread(&self, [sr, sc]: [f64; 2]) -> [f64; 3] {
        std::array::from_fn(|a| (sr * self.row_axis[a].abs() + sc * self.col_axis[a].abs()) * self.scale())
    }
    /// The marginal along lab axis `c` and the sign that turns its pixels into `+c`, if the
    /// view sees that axis in its image plane.
    pub fn along(&self, c: usize) -> Option<(Vec<f64>, f64, f64)> {
        let m = self.radius();
        if self.row_axis[c].abs() > 0.5 {
            Some((self.marginal_rows(), self.row_axis[c].signum(), -(m[0] as f64)))
        } else if self.col_axis[c].abs() > 0.5 {
            Some((self.marginal_cols(), self.col_axis[c].signum(), -(m[1] as f64)))
        } else {
            None
        }
    }
    /// The `n` equal-probability velocities of lab component `c` (eq. 3.14), ascending, in
    /// length/s; `None` when the view does not see `c`.
    pub fn percentiles(&self, c: usize, n: usize) -> Option<Vec<f64>> {
        let (p, sign, x0) = self.along(c)?;
        let mut v: Vec<f64> = percentiles_1d(&p, x0, n).into_iter().map(|x| x * sign * self.scale()).collect();
        v.sort_by(f64::total_cmp);
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_uniform_strip_are_evenly_spaced() {
        // Uniform over bins -2..2 (5 bins): support [-2.5, 2.5]; 4 percentiles at i/5.
        let p = vec![0.2; 5];
        let q = percentiles_1d(&p, -2.0, 4);
        for (i, v) in q.iter().enumerate() {
            assert!((v - (-2.5 + (i + 1) as f64)).abs() < 1e-12, "{q:?}");
        }
    }

    #[test]
    fn delta_percentiles_sit_inside_its_bin_and_velocity_scales() {
        let mut f = Array2::zeros((5, 5));
        f[[3, 2]] = 1.0; // +1 row, 0 columns
        let pdf = Pdf { f, row_axis: [0.0, 0.0, -1.0], col_axis: [0.0, 1.0, 0.0], pixel_size: 0.1, dt: 0.5, lag: 2 };
        let q = pdf.percentiles(2, 3).unwrap();
        // rows grow along -Z: +1 row = -0.1 mm per 1 s.
        assert!(q.iter().all(|v| (*v + 0.1).abs() <= 0.05 + 1e-12), "{q:?}");
        let m = pdf.mean_velocity();
        assert!((m[2] + 0.1).abs() < 1e-12 && m[1] == 0.0);
        assert!(pdf.percentiles(0, 3).is_none());
    }
}
