//! One view's per-window results as plain data: what the PDFs file stores, what the
//! `<view>.vti` image shows, and what the shards of one run are joined by.

use super::errors::{Blocking, blocking, growth_of, sampling_errors, width_errors};
use super::velocimetry::ViewDeconvolution;
use crate::deconvolve::{MeanError, Model};
use crate::error::{Error, Result};
use crate::rheography::ViewPdfs;
use std::path::PathBuf;

/// A deconvolved view without its correlations and solver internals.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewTable {
    /// Windows and usable PDFs; `mean_errors` holds the sampling errors
    /// ([`ViewDeconvolution::sampling_error`]).
    pub pdfs: ViewPdfs,
    /// Per window the solver's status (its `Debug` text), `None` where not solved.
    pub status: Vec<Option<String>>,
    /// Per window why it has no usable PDF (the flag's `Debug` text), `None` when usable.
    pub flags: Vec<Option<String>>,
    /// Per window the correlation quality (peak of C).
    pub quality: Vec<f64>,
    /// Per window the share of A(0) removed as pixel noise.
    pub pixel_noise: Vec<f64>,
    /// Per window the probability on the support edge (0 where not solved).
    pub edge_mass: Vec<f64>,
    /// Per window the edge's highest density over the PDF's peak (0 where not solved).
    pub edge_peak: Vec<f64>,
    /// Per window the support half-widths (rows, columns), `None` where not solved.
    pub support: Vec<Option<[usize; 2]>>,
    /// Per window the PDF model kept, `None` where not solved.
    pub models: Vec<Option<Model>>,
    /// Per window the α its PDF was fitted with ([`crate::deconvolve::Deconvolution::alpha`]),
    /// `None` where not solved or not recorded.
    pub alphas: Vec<Option<f64>>,
    /// Per window the two estimates behind the sampling error ([`MeanError`]).
    pub errors: Vec<Option<MeanError>>,
    /// The normalisation the view's frames were given (as JSON, as it is stored).
    pub normalisation: serde_json::Value,
    /// The shift range and the first pair's peak offset it holds
    /// ([`ViewDeconvolution::shift`]).
    pub shift: (usize, Option<usize>),
    /// [`ViewDeconvolution::regrown`].
    pub regrown: Option<(usize, Vec<bool>)>,
    /// [`ViewDeconvolution::blocking`].
    pub blocking: Option<Blocking>,
    /// [`ViewDeconvolution::mean_windows`].
    pub mean_windows: Vec<bool>,
    /// Per window [`crate::deconvolve::ModelTest::gaussian_excess`] where the Gaussian was
    /// tested ([`ViewDeconvolution::model_tests`]).
    pub gaussian_excess: Vec<Option<f64>>,
    /// The windows `start..end` it holds when it is one shard of a run; `None` for all.
    pub shard: Option<[usize; 2]>,
}

impl From<&ViewDeconvolution> for ViewTable {
    fn from(vd: &ViewDeconvolution) -> Self {
        let solved = |f: &dyn Fn(&crate::deconvolve::Deconvolution) -> f64| {
            vd.results.iter().map(|r| r.as_ref().map_or(0.0, f)).collect()
        };
        ViewTable {
            pdfs: vd.pdfs.clone(),
            status: vd.results.iter().map(|r| r.as_ref().map(|d| format!("{:?}", d.status))).collect(),
            flags: vd.flags.iter().map(|f| f.as_ref().map(|f| format!("{f:?}"))).collect(),
            quality: vd.quality.clone(),
            pixel_noise: vd.pixel_noise.clone(),
            edge_mass: solved(&|d| d.edge_mass),
            edge_peak: solved(&|d| d.edge_peak),
            support: vd.results.iter().map(|r| r.as_ref().map(|d| d.support)).collect(),
            models: vd.results.iter().map(|r| r.as_ref().map(|d| d.model)).collect(),
            alphas: vd.results.iter().map(|r| r.as_ref().map(|d| d.alpha)).collect(),
            errors: vd.mean_errors.clone(),
            normalisation: serde_json::to_value(vd.normalisation).unwrap_or_default(),
            shift: vd.shift,
            regrown: vd.regrown.clone(),
            blocking: vd.blocking.clone(),
            mean_windows: vd.mean_windows.clone(),
            gaussian_excess: vd.model_tests.iter().map(|t| t.map(|t| t.gaussian_excess())).collect(),
            shard: vd.shard,
        }
    }
}

impl ViewTable {
    /// Per-window sampling error of the PDF's width ([`width_errors`]).
    pub fn width_errors(&self) -> Vec<Option<[f64; 2]>> {
        width_errors(&self.errors, growth_of(self.blocking.as_ref()))
    }

    /// The windows `start..end` the table holds.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.shard.map_or(0..self.pdfs.windows.len(), |[a, b]| a..b)
    }

    /// Joins the shards of one view (each with the file it came from, for messages) into
    /// the table one run over all its windows gives: every window taken from the shard
    /// that solved it, the blocking growth and the sampling errors it scales recomputed
    /// over all windows ([`blocking`], [`sampling_errors`]), in window order as one run
    /// sums them, so the joined table equals one run's bit for bit.
    ///
    /// # Errors
    /// [`Error::File`] naming a shard of another view, grid, normalisation or shift range
    /// than the first, windows two shards both hold, and windows no shard holds.
    pub fn join(parts: Vec<(PathBuf, ViewTable)>) -> Result<ViewTable> {
        let Some((first_path, first)) = parts.first() else {
            return Err(Error::invalid("shards", "nothing to join"));
        };
        let name = first.pdfs.view.name.clone();
        let n = first.pdfs.windows.len();
        let mut owner: Vec<Option<usize>> = vec![None; n];
        for (k, (path, t)) in parts.iter().enumerate() {
            let differs = if t.pdfs.view != first.pdfs.view {
                Some("its view's geometry")
            } else if t.pdfs.windows != first.pdfs.windows {
                Some("its windows (another grid or window size)")
            } else if t.normalisation != first.normalisation {
                Some("the normalisation chosen for the view")
            } else if t.shift != first.shift {
                Some("the shift range chosen for the view")
            } else {
                None
            };
            if let Some(what) = differs {
                return Err(Error::file(
                    path,
                    format!("view `{name}`: {what} differs from {}: not a shard of the same run", first_path.display()),
                ));
            }
            let r = t.range();
            if let Some(i) = r.clone().find(|&i| owner[i].is_some()) {
                let other = &parts[owner[i].unwrap_or(0)].0;
                let end = r.clone().skip_while(|&j| j < i).find(|&j| owner[j].is_none()).unwrap_or(r.end);
                return Err(Error::file(
                    path,
                    format!(
                        "view `{name}`: windows {i}..{end} are also in {}: each window must be in one shard",
                        other.display()
                    ),
                ));
            }
            r.for_each(|i| owner[i] = Some(k));
        }
        if let Some(i) = owner.iter().position(Option::is_none) {
            let end = (i..n).find(|&j| owner[j].is_some()).unwrap_or(n);
            return Err(Error::file(
                first_path,
                format!("view `{name}`: windows {i}..{end} of {n} are in none of the shards given"),
            ));
        }
        let pick = |i: usize| &parts[owner[i].unwrap_or(0)].1;
        let errors: Vec<Option<MeanError>> = (0..n).map(|i| pick(i).errors[i].clone()).collect();
        let support: Vec<Option<[usize; 2]>> = (0..n).map(|i| pick(i).support[i]).collect();
        let blocking = blocking(&errors, &support);
        let sampling = sampling_errors(&errors, growth_of(blocking.as_ref()));
        let again: Vec<bool> =
            (0..n).map(|i| pick(i).regrown.as_ref().is_some_and(|r| r.1.get(i).copied().unwrap_or(false))).collect();
        let regrown = parts.iter().find_map(|(_, t)| t.regrown.as_ref().map(|r| r.0)).map(|s| (s, again));
        Ok(ViewTable {
            pdfs: ViewPdfs {
                view: first.pdfs.view.clone(),
                windows: first.pdfs.windows.clone(),
                pdfs: (0..n).map(|i| pick(i).pdfs.pdfs[i].clone()).collect(),
                mean_errors: sampling,
                centroids: (0..n).map(|i| pick(i).pdfs.centroids.get(i).copied().flatten()).collect(),
            },
            status: (0..n).map(|i| pick(i).status[i].clone()).collect(),
            flags: (0..n).map(|i| pick(i).flags[i].clone()).collect(),
            quality: (0..n).map(|i| pick(i).quality[i]).collect(),
            pixel_noise: (0..n).map(|i| pick(i).pixel_noise[i]).collect(),
            edge_mass: (0..n).map(|i| pick(i).edge_mass[i]).collect(),
            edge_peak: (0..n).map(|i| pick(i).edge_peak[i]).collect(),
            support,
            models: (0..n).map(|i| pick(i).models[i]).collect(),
            alphas: (0..n).map(|i| pick(i).alphas[i]).collect(),
            errors,
            normalisation: first.normalisation.clone(),
            shift: first.shift,
            regrown,
            blocking,
            mean_windows: (0..n).map(|i| pick(i).mean_windows.get(i).copied().unwrap_or(false)).collect(),
            gaussian_excess: (0..n).map(|i| pick(i).gaussian_excess.get(i).copied().flatten()).collect(),
            shard: None,
        })
    }
}
