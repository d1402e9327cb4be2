//! A synthetic scene in the fully mixed limit: every frame pair from its own packing.
//!
//! Why: `C = A * f` holds for the expectation over grain configurations, and a finite set
//! of pairs samples the cross terms between grains. A streamed scene whose grains only
//! advect (no diffusion) never rearranges, so its pairs share that sample however long the
//! stack; real flows rearrange as they shear. Pairs from independent packings are the
//! other limit, where the error falls as 1/√pairs (the layered shear: worst mean
//! error 0.109 px at 20 pairs, 0.035 px at 200, `tests/velocimetry.rs`), so they show
//! what a number of decorrelated pairs buys.

use crate::error::Result;
use crate::geom::View;
use crate::particle::Particle;
use crate::project::{ProjectionSettings, radiograph};
use crate::stack::FnSource;
use crate::synthetic::{SceneSpec, advance, grain_pdfs_from, pack};
use ndarray::Array2;
use rayon::prelude::*;

/// `pairs` packings of one scene (seeds `spec.seed + k`), packed once: packing near the
/// jamming density is what costs (0.16 s for the layered shear's 700 grains), rendering and the
/// truth then reuse them. About 100 bytes per grain.
pub struct Ensemble {
    spec: SceneSpec,
    packings: Vec<Vec<Particle>>,
}

impl Ensemble {
    /// Packs `pairs` members of `spec` in parallel.
    ///
    /// # Errors
    /// As [`pack`].
    pub fn new(spec: &SceneSpec, pairs: usize) -> Result<Self> {
        let packings = (0..pairs).into_par_iter().map(|k| pack(&member(spec, k))).collect::<Result<_>>()?;
        Ok(Ensemble { spec: spec.clone(), packings })
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.packings.len()
    }

    /// True without pairs.
    pub fn is_empty(&self) -> bool {
        self.packings.is_empty()
    }

    /// The two frames of pair `k`: packing `k`, and the same advanced by one `dt`.
    ///
    /// # Errors
    /// [`crate::Error::Invalid`] for `k ≥ len`; as [`radiograph`].
    pub fn pair_frames(&self, view: &View, k: usize, settings: &ProjectionSettings) -> Result<[Array2<f32>; 2]> {
        let mut ps = self
            .packings
            .get(k)
            .ok_or_else(|| crate::Error::invalid("pair", format!("pair {k} of an ensemble of {}", self.len())))?
            .clone();
        let first = radiograph(&ps, view, settings)?;
        advance(&self.spec, &mut ps, self.spec.dt);
        Ok([first, radiograph(&ps, view, settings)?])
    }

    /// The pairs as a stack of `2·len` frames rendered on demand: frames 2k and 2k + 1 are
    /// [`Ensemble::pair_frames`]`(k)`, so a correlation at lag 1 over `len` pairs reads
    /// exactly one packing per pair ([`crate::correlate::pair_starts`] gives 0, 2, 4, …).
    /// Memory stays at one pair of frames.
    pub fn stack<'a>(
        &'a self,
        view: &'a View,
        settings: ProjectionSettings,
    ) -> FnSource<impl FnMut(usize) -> Result<Array2<f32>> + Send + 'a> {
        let mut last: Option<(usize, [Array2<f32>; 2])> = None;
        FnSource::new(2 * self.len(), view.size, format!("{} independent pairs", self.len()), move |i| {
            let k = i / 2;
            if !matches!(&last, Some((j, _)) if *j == k) {
                last = Some((k, self.pair_frames(view, k, &settings)?));
            }
            // Always set above; an empty frame would fail the source's shape check.
            Ok(last.as_ref().map(|(_, f)| f[i % 2].clone()).unwrap_or_default())
        })
    }

    /// The grains' PDFs ([`crate::synthetic::grain_pdfs`]) of windows `window` pixels square
    /// around `centers`, averaged over the pairs: the truth the deconvolution of
    /// [`Ensemble::stack`] can reach. `symmetric` as in
    /// [`crate::correlate::CorrelationSettings::symmetric`].
    pub fn truth(
        &self,
        view: &View,
        centers: &[(f64, f64)],
        window: f64,
        m: usize,
        symmetric: bool,
    ) -> Vec<Array2<f64>> {
        let frames = crate::correlate::window_frames(&[0], 1, symmetric);
        let zero = || vec![Array2::<f64>::zeros((2 * m + 1, 2 * m + 1)); centers.len()];
        let sum = self
            .packings
            .par_iter()
            .map(|ps| grain_pdfs_from(&self.spec, ps.clone(), view, centers, window, m, self.spec.dt, &frames))
            .reduce(zero, |mut acc, pdfs| {
                acc.iter_mut().zip(&pdfs).for_each(|(a, f)| *a += f);
                acc
            });
        sum.into_iter().map(|f| f / self.len().max(1) as f64).collect()
    }
}

/// Packing `k` of the ensemble: `spec` with seed `spec.seed + k`.
fn member(spec: &SceneSpec, k: usize) -> SceneSpec {
    SceneSpec { seed: spec.seed.wrapping_add(k as u64), ..spec.clone() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;
    use crate::particle::Shape;
    use crate::stack::FrameSource;
    use crate::synthetic::{Container, Flow, Grains, Orientation, grain_pdfs};

    #[test]
    fn the_stack_reads_one_packing_per_pair_and_the_truth_averages_them() {
        // 40 grains of 1 mm in a 10 mm box moving 0.5 mm (5 px) along Y per frame.
        let spec = SceneSpec {
            seed: 7,
            frames: 2,
            dt: 0.1,
            container: Container::Box { lower: [-5.0; 3], upper: [5.0; 3] },
            grains: Grains { count: 40, shape: Shape::Sphere { r: 0.5 }, mu: 0.5, orientation: Orientation::Random },
            flows: vec![Flow::Shear { rate: 5.0 / 1e3, flow: Axis::Y, gradient: Axis::X, offset: -1000.0 }],
        };
        let view = View::centred("x", "+X", "+Y", "-Z", 0.1, 100, [0.0; 3]).unwrap();
        let ens = Ensemble::new(&spec, 3).unwrap();
        let settings = ProjectionSettings { i0: 1.0, supersample: 1, photons: None };
        let mut st = ens.stack(&view, settings);
        assert_eq!(st.len(), 6);
        for k in 0..3 {
            let [a, b] = ens.pair_frames(&view, k, &settings).unwrap();
            assert_eq!(st.frame(2 * k).unwrap(), a);
            assert_eq!(st.frame(2 * k + 1).unwrap(), b);
            assert_ne!(a, b, "pair {k}: the grains moved");
        }
        // Out of order and again: the same frames; a pair beyond the ensemble is an error.
        assert_eq!(st.frame(1).unwrap(), ens.pair_frames(&view, 0, &settings).unwrap()[1]);
        assert!(ens.pair_frames(&view, 3, &settings).is_err() && st.frame(6).is_err());
        // The truth is the mean of the members' grain PDFs (seeds 7, 8, 9).
        let centers = [(50.0, 50.0)];
        let truth = ens.truth(&view, &centers, 60.0, 8, true);
        let frames = crate::correlate::window_frames(&[0], 1, true);
        let mut mean = Array2::<f64>::zeros((17, 17));
        for k in 0..3 {
            let s = SceneSpec { seed: 7 + k, ..spec.clone() };
            mean += &(&grain_pdfs(&s, &view, &centers, 60.0, 8, 0.1, &frames).unwrap()[0] / 3.0);
        }
        assert!((&truth[0] - &mean).iter().all(|d| d.abs() < 1e-12) && (truth[0].sum() - 1.0).abs() < 1e-9);
    }
}
