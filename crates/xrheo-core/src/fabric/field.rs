//! A fabric field over a patch grid, its summary, and the white-noise floor of the order.

use super::plan::FabricPlan;
use super::window::{PatchGrid, director_angle, order};
use crate::warning::Warning;
use ndarray::{Array2, Array3, Array4};
use serde::{Deserialize, Serialize};

/// A fabric field over a patch grid: the time-averaged order tensor T̄ per patch.
#[derive(Debug, Clone, PartialEq)]
pub struct FabricField {
    /// The patches.
    pub grid: PatchGrid,
    /// T̄ = mean over frames of `(T_cc, T_cr)`, `[rows, columns, 2]`; NaN where no frame
    /// gave a value (flat patches).
    pub tensor: Array3<f64>,
    /// Frames that contributed to each patch.
    pub counts: Array2<usize>,
    /// The frames averaged.
    pub frames: std::ops::Range<usize>,
    /// Per-frame tensors `[frames, rows, columns, 2]`, when asked for.
    pub per_frame: Option<Array4<f32>>,
}

/// What a fabric field says in numbers (for summaries and reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FabricSummary {
    /// Patches in the grid.
    pub patches: usize,
    /// Patches with no value (flat in every frame).
    pub undetermined: usize,
    /// Mean ‖T̄‖ over determined patches.
    pub mean_order: f64,
    /// Patches whose ‖T̄‖ lies below the white-noise floor (no detectable orientation).
    pub below_noise_floor: usize,
    /// The floor: mean ‖T‖ of one frame of white noise at this patch size.
    pub noise_floor: f64,
    /// Counts of director angles in 18 bins of 10° from 0°, over patches above the floor.
    pub angle_histogram: Vec<usize>,
}

impl FabricSummary {
    /// What a user should know of the field: patches flat in every frame, and a field whose
    /// majority of determined patches shows less order than white noise of patch size
    /// `patch` (px).
    pub fn warnings(&self, patch: usize) -> Vec<Warning> {
        let mut out = Vec::new();
        if self.undetermined > 0 {
            out.push(Warning::FlatPatches { count: self.undetermined, patches: self.patches });
        }
        let determined = self.patches - self.undetermined;
        if 2 * self.below_noise_floor > determined {
            out.push(Warning::BelowNoiseFloor {
                count: self.below_noise_floor,
                determined,
                floor: self.noise_floor,
                patch,
            });
        }
        out
    }
}

impl FabricField {
    /// ‖T̄‖ per patch (NaN where undetermined).
    pub fn order(&self) -> Array2<f64> {
        self.map(order)
    }
    /// Director angle per patch, degrees in [0, 180) (NaN where undetermined).
    pub fn angle(&self) -> Array2<f64> {
        self.map(director_angle)
    }
    /// Unit long-axis director `(column, row)` per patch, `[rows, columns, 2]`.
    pub fn director(&self) -> Array3<f64> {
        let a = self.angle();
        Array3::from_shape_fn((self.grid.rows, self.grid.columns, 2), |(i, j, k)| {
            let t = a[[i, j]].to_radians();
            if k == 0 { t.cos() } else { t.sin() }
        })
    }
    fn map(&self, f: fn([f64; 2]) -> f64) -> Array2<f64> {
        Array2::from_shape_fn((self.grid.rows, self.grid.columns), |(i, j)| {
            let t = [self.tensor[[i, j, 0]], self.tensor[[i, j, 1]]];
            if t[0].is_finite() && t[1].is_finite() { f(t) } else { f64::NAN }
        })
    }
    /// Mean order, the noise floor and the angle histogram.
    pub fn summary(&self) -> FabricSummary {
        let floor = noise_floor(self.grid.patch);
        let (o, a) = (self.order(), self.angle());
        let det: Vec<(f64, f64)> =
            o.iter().zip(a.iter()).filter(|(o, _)| o.is_finite()).map(|(&o, &a)| (o, a)).collect();
        let mut hist = vec![0; 18];
        for &(_, a) in det.iter().filter(|(o, _)| *o >= floor) {
            hist[((a / 10.0) as usize).min(17)] += 1;
        }
        FabricSummary {
            patches: self.grid.len(),
            undetermined: self.grid.len() - det.len(),
            mean_order: det.iter().map(|d| d.0).sum::<f64>() / det.len().max(1) as f64,
            below_noise_floor: det.iter().filter(|d| d.0 < floor).count(),
            noise_floor: floor,
            angle_histogram: hist,
        }
    }
}

/// Mean ‖T‖ of one frame of white noise in `w` px patches: 64 patches of a fixed-seed
/// uniform noise (the level below which a patch shows no detectable orientation).
pub fn noise_floor(w: usize) -> f64 {
    let plan = FabricPlan::new(w);
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let img = Array2::from_shape_simple_fn((8 * w, 8 * w), || 1.0 + next());
    let grid = PatchGrid { rows: 8, columns: 8, patch: w, step: w };
    plan.frame_tensors(&img.view(), &grid)
        .map(|t| {
            let o: Vec<f64> =
                t.outer_iter().flat_map(|r| r.outer_iter().map(|v| order([v[0], v[1]])).collect::<Vec<_>>()).collect();
            o.iter().sum::<f64>() / o.len() as f64
        })
        .unwrap_or(f64::NAN)
}
