//! The PDFs file (`pdfs.h5`) that `xrheo deconvolve` writes and `xrheo match` reads.
//!
//! Layout (self-describing; h5py/h5dump read it):
//! - root attribute `experiment` (JSON: time, grid, mask, views) and `format = "xrheo-pdfs/1"`;
//! - one group `/views/<name>` per view with
//!   - `pdfs`: `[windows, 2M+1, 2M+1]` f64, each window's PDF centred and zero-padded to the
//!     largest support of the view (rows, then columns, displacement in pixels per lag);
//!   - `displacement_rows`, `displacement_cols`: the displacement of each PDF bin in lab
//!     length per lag along the view's `rows` and `columns` directions;
//!   - `window_centers`: `[windows, 2]` pixel (row, column); `quality`, `pixel_noise` (the
//!     share of A(0) removed as pixel noise), `edge_mass`, `edge_peak` (the edge's highest
//!     density over the PDF's peak): `[windows]`; `sampling_error`: `[windows, 2]` the
//!     sampling error of each PDF's mean along (rows, columns) in pixels per lag, the larger
//!     of the residual's and the blocks' estimates (NaN where not estimated);
//!     `texture_centroid`: `[windows, 2]` pixel (row, column) where the texture each window
//!     correlates sits ([`crate::correlate::WindowCorrelation::centroid`], NaN where none);
//!   - attribute `meta` (JSON): the view, its windows (grid index, pixel ranges, exclusion),
//!     which windows are usable, solver statuses, pixel size, dt and lag;
//!   - attribute `choices` (JSON): what the settings left to the data came to:
//!     `normalisation` (asked, used, and under `auto` the share of a frame's high-passed
//!     power the temporal mean keeps, how it splits, and `tried_log`: whether `auto`
//!     tried `log`), `mean_windows`: per window whether it was divided by the mean where
//!     `log` was tried ([`crate::pipeline::velocimetry::ViewDeconvolution::mean_windows`]),
//!     `max_shift` with the peak offset it holds,
//!     `regrown`: null, or the larger shift range and per window whether it was
//!     correlated and solved again there
//!     ([`crate::pipeline::velocimetry::ViewDeconvolution::regrown`]), and
//!     `models`: per window the PDF model kept (`"rigid"`, `"band"`, `"gaussian"` or `"full"`, null if unsolved),
//!     `alphas`: per window the α its PDF was fitted with (null if unsolved),
//!     `blocking`: [`crate::pipeline::velocimetry::ViewDeconvolution::blocking`];
//!     `gaussian_excess`: per window under `model = "gaussian"` how much more of C the
//!     Gaussian leaves than the full PDF, in units of the blocks' noise (the full PDF kept
//!     above 1; null where not tested,
//!     [`crate::deconvolve::ModelTest::gaussian_excess`]);
//!   - `support`: `[windows, 2]` each PDF's support half-widths (rows, columns), −1 where
//!     not solved; `error_residual`: `[windows, 2]` and `error_blocks`: `[windows, levels,
//!     2]` the two estimates behind `sampling_error` ([`crate::deconvolve::MeanError`],
//!     NaN where absent), from which joining shards recomputes the view's blocking;
//!     `width_error`: `[windows, 2]` the sampling error of each PDF's standard deviation
//!     along (rows, columns), pixels per lag, combined as `sampling_error` is (NaN where not
//!     estimated, and for the one-point model, whose width is not fitted), with its two
//!     estimates `width_residual` and `width_blocks` alike; `error_model` and
//!     `width_model`: `[windows, 2]` the full PDF's distance to the Gaussian model, the
//!     least both errors are taken to be ([`crate::deconvolve::MeanError::model`]; NaN
//!     where not measured, absent where none was);
//! - root attribute `settings` (JSON: the correlation and deconvolution settings and the
//!   lag), which the shards of one run must share; a view's `meta` names `shard`, the
//!   windows `[start, end)` a shard holds (`null` when it holds them all).

use super::hdf5::h5err;
use crate::correlate::{CorrelationSettings, Window};
use crate::deconvolve::{DeconvolveSettings, MeanError, MomentError};
use crate::error::{Error, Result};
use crate::io::config::Experiment;
use crate::pdf::Pdf;
use crate::pipeline::table::ViewTable;
use crate::rheography::ViewPdfs;
use hdf5::types::VarLenUnicode;
use ndarray::{Array1, Array2, Array3, s};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Serialize, Deserialize)]
struct Meta {
    view: crate::geom::View,
    windows: Vec<Window>,
    usable: Vec<bool>,
    status: Vec<Option<String>>,
    flags: Vec<Option<String>>,
    pixel_size: f64,
    dt: f64,
    lag: usize,
    row_axis: [f64; 3],
    col_axis: [f64; 3],
    radius: usize,
    #[serde(default)]
    shard: Option<[usize; 2]>,
}

/// What the settings of a deconvolution run were: the shards of one run must agree on them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// Correlation settings as given (before the data chose what they leave open).
    pub correlation: CorrelationSettings,
    /// Deconvolution settings as given.
    pub deconvolution: DeconvolveSettings,
    /// Frames between the images of a pair.
    pub lag: usize,
}

fn put_str(loc: &hdf5::Location, name: &str, value: &str, path: &Path) -> Result<()> {
    let v: VarLenUnicode = value.parse().map_err(|_| Error::file(path, format!("attribute `{name}`: not storable")))?;
    loc.new_attr::<VarLenUnicode>().create(name).and_then(|a| a.write_scalar(&v)).map_err(|e| h5err(path, name, e))
}

fn get_str(loc: &hdf5::Location, name: &str, path: &Path) -> Result<String> {
    let a =
        loc.attr(name).map_err(|_| Error::file(path, format!("missing attribute `{name}`: not an xrheo PDFs file")))?;
    let v: VarLenUnicode = a.read_scalar().map_err(|e| h5err(path, name, e))?;
    Ok(v.as_str().to_string())
}

/// Writes the deconvolved views of an experiment (atomic).
///
/// # Errors
/// [`Error::File`] naming the output.
pub fn write_pdfs(path: &Path, exp: &Experiment, settings: &RunSettings, views: &[ViewTable]) -> Result<()> {
    super::atomic_write(path, |tmp| {
        let f = hdf5::File::create(tmp).map_err(|e| h5err(path, "create", e))?;
        let stripped =
            Experiment { correlation: None, deconvolution: None, matching: None, fabric: None, ..exp.clone() };
        put_str(&f, "experiment", &to_json(&stripped, path)?, path)?;
        put_str(&f, "settings", &to_json(settings, path)?, path)?;
        put_str(&f, "format", "xrheo-pdfs/1", path)?;
        let g = f.create_group("views").map_err(|e| h5err(path, "views", e))?;
        for t in views {
            let v = &t.pdfs;
            let radius = v.pdfs.iter().flatten().map(|p| p.radius()[0].max(p.radius()[1])).max().unwrap_or(0);
            let n = 2 * radius + 1;
            let nw = v.windows.len();
            let mut arr = Array3::<f64>::zeros((nw, n, n));
            for (i, p) in v.pdfs.iter().enumerate() {
                if let Some(p) = p {
                    let [mr, mc] = p.radius();
                    arr.slice_mut(s![i, radius - mr..=radius + mr, radius - mc..=radius + mc]).assign(&p.f);
                }
            }
            let gv = g.create_group(&v.view.name).map_err(|e| h5err(path, &v.view.name, e))?;
            let write = |name: &str, data: ndarray::ArrayViewD<f64>| -> Result<()> {
                gv.new_dataset_builder().with_data(&data).create(name).map(|_| ()).map_err(|e| h5err(path, name, e))
            };
            let pairs = |f: &dyn Fn(usize) -> Option<[f64; 2]>| {
                Array2::from_shape_fn((nw, 2), |(i, k)| f(i).map_or(f64::NAN, |e| e[k]))
            };
            write("pdfs", arr.view().into_dyn())?;
            let ax = Array1::from_shape_fn(n, |j| (j as f64 - radius as f64) * v.view.pixel_size);
            write("displacement_rows", ax.view().into_dyn())?;
            write("displacement_cols", ax.view().into_dyn())?;
            let centers = pairs(&|i| Some([v.windows[i].center.0, v.windows[i].center.1]));
            write("window_centers", centers.view().into_dyn())?;
            write("quality", Array1::from(t.quality.clone()).view().into_dyn())?;
            write("pixel_noise", Array1::from(t.pixel_noise.clone()).view().into_dyn())?;
            write("edge_mass", Array1::from(t.edge_mass.clone()).view().into_dyn())?;
            write("edge_peak", Array1::from(t.edge_peak.clone()).view().into_dyn())?;
            write("sampling_error", pairs(&|i| v.mean_errors.get(i).copied().flatten()).view().into_dyn())?;
            write("texture_centroid", pairs(&|i| v.centroids.get(i).copied().flatten()).view().into_dyn())?;
            let support = Array2::from_shape_fn((nw, 2), |(i, k)| t.support[i].map_or(-1i64, |m| m[k] as i64));
            gv.new_dataset_builder().with_data(&support).create("support").map_err(|e| h5err(path, "support", e))?;
            let widths = t.width_errors();
            write("width_error", pairs(&|i| widths[i]).view().into_dyn())?;
            for (prefix, moment) in
                [("error", &|e: &MeanError| Some(e.moment())), ("width", &|e: &MeanError| e.width.clone())]
                    as [(&str, &dyn Fn(&MeanError) -> Option<MomentError>); 2]
            {
                let m: Vec<Option<MomentError>> = t.errors.iter().map(|e| e.as_ref().and_then(moment)).collect();
                write(&format!("{prefix}_residual"), pairs(&|i| m[i].as_ref().map(|e| e.residual)).view().into_dyn())?;
                if m.iter().flatten().any(|e| e.model.is_some()) {
                    write(
                        &format!("{prefix}_model"),
                        pairs(&|i| m[i].as_ref().and_then(|e| e.model)).view().into_dyn(),
                    )?;
                }
                let levels = m.iter().flatten().map(|e| e.blocks.len()).max().unwrap_or(0);
                if levels > 0 {
                    let blocks = Array3::from_shape_fn((nw, levels, 2), |(i, l, k)| {
                        m[i].as_ref().and_then(|e| e.blocks.get(l)).map_or(f64::NAN, |b| b[k])
                    });
                    write(&format!("{prefix}_blocks"), blocks.view().into_dyn())?;
                }
            }
            let (dt, lag) = v.pdfs.iter().flatten().next().map_or((0.0, 0), |p| (p.dt, p.lag));
            let (cu, ru) = v.view.in_plane();
            let meta = Meta {
                view: v.view.clone(),
                windows: v.windows.clone(),
                usable: v.pdfs.iter().map(|p| p.is_some()).collect(),
                status: t.status.clone(),
                flags: t.flags.clone(),
                pixel_size: v.view.pixel_size,
                dt,
                lag,
                row_axis: ru.into(),
                col_axis: cu.into(),
                radius,
                shard: t.shard,
            };
            put_str(&gv, "meta", &to_json(&meta, path)?, path)?;
            let how = serde_json::json!({ "normalisation": t.normalisation, "max_shift": t.shift.0, "shift_reach": t.shift.1, "models": t.models, "alphas": t.alphas, "blocking": t.blocking, "regrown": t.regrown, "mean_windows": t.mean_windows, "gaussian_excess": t.gaussian_excess });
            put_str(&gv, "choices", &how.to_string(), path)?;
        }
        Ok(())
    })
}

fn to_json<T: Serialize>(value: &T, path: &Path) -> Result<String> {
    serde_json::to_string(value).map_err(|e| Error::file(path, e.to_string()))
}

/// Reads a PDFs file: the experiment it was made for and each view's windows and PDFs.
///
/// # Errors
/// [`Error::File`] naming the file and what is missing or malformed, and a file that
/// holds one shard of a run (its windows are not all there: [`merge_pdfs`] joins them).
pub fn read_pdfs(path: &Path) -> Result<(Experiment, Vec<ViewPdfs>)> {
    let (exp, _, tables) = read_tables(path)?;
    let mut out = Vec::with_capacity(tables.len());
    for t in tables {
        if let Some([a, b]) = t.shard {
            return Err(Error::file(
                path,
                format!(
                    "views/{}: holds windows {a}..{b} of {} only, one shard of a run: join its shards first",
                    t.pdfs.view.name,
                    t.pdfs.windows.len()
                ),
            ));
        }
        out.push(t.pdfs);
    }
    Ok((exp, out))
}

/// Reads a PDFs file whole: the experiment, the run's settings (`None` in a file that does
/// not record them) and each view's table.
///
/// # Errors
/// [`Error::File`] naming the file and what is missing or malformed.
pub fn read_tables(path: &Path) -> Result<(Experiment, Option<RunSettings>, Vec<ViewTable>)> {
    if !path.is_file() {
        return Err(Error::file(path, "no such PDFs file"));
    }
    let f = hdf5::File::open(path).map_err(|e| h5err(path, "cannot open as HDF5", e))?;
    let exp: Experiment = serde_json::from_str(&get_str(&f, "experiment", path)?)
        .map_err(|e| Error::file(path, format!("attribute `experiment`: {e}")))?;
    let settings = match f.attr("settings") {
        Err(_) => None,
        Ok(_) => Some(
            serde_json::from_str(&get_str(&f, "settings", path)?)
                .map_err(|e| Error::file(path, format!("attribute `settings`: {e}")))?,
        ),
    };
    let g = f.group("views").map_err(|_| Error::file(path, "no group `views`: not an xrheo PDFs file"))?;
    let mut out = Vec::new();
    let names = g.member_names().map_err(|e| h5err(path, "views", e))?;
    for name in names {
        let gv = g.group(&name).map_err(|e| h5err(path, &name, e))?;
        out.push(read_view(&gv, &name, path)?);
    }
    Ok((exp, settings, out))
}

/// One view's group.
fn read_view(gv: &hdf5::Group, name: &str, path: &Path) -> Result<ViewTable> {
    let meta: Meta = serde_json::from_str(&get_str(gv, "meta", path)?)
        .map_err(|e| Error::file(path, format!("views/{name}: meta: {e}")))?;
    let nw = meta.windows.len();
    let arr: Array3<f64> = gv
        .dataset("pdfs")
        .and_then(|d| d.read())
        .map_err(|_| Error::file(path, format!("views/{name}: no 3-D dataset `pdfs`")))?;
    if arr.dim().0 != nw || meta.usable.len() != nw || meta.status.len() != nw || meta.flags.len() != nw {
        return Err(Error::file(
            path,
            format!("views/{name}: {} PDFs and meta of other lengths for {nw} windows", arr.dim().0),
        ));
    }
    if let Some([a, b]) = meta.shard
        && (a >= b || b > nw)
    {
        return Err(Error::file(path, format!("views/{name}: shard windows {a}..{b} of {nw}")));
    }
    let bad = |what: &str, shape: &str| {
        Error::file(path, format!("views/{name}: `{what}` is not a {shape} array of numbers (one row a window)"))
    };
    // Datasets an older file may lack read as absent; one that is there but of another
    // shape is a damaged file.
    let pairs = |what: &str| -> Result<Vec<Option<[f64; 2]>>> {
        match gv.dataset(what) {
            Err(_) => Ok(vec![None; nw]),
            Ok(d) => {
                let e = d
                    .read_2d::<f64>()
                    .ok()
                    .filter(|e| e.dim() == (nw, 2))
                    .ok_or_else(|| bad(what, &format!("[{nw}, 2]")))?;
                Ok((0..nw)
                    .map(|i| {
                        let (r, c) = (e[[i, 0]], e[[i, 1]]);
                        (r.is_finite() && c.is_finite()).then_some([r, c])
                    })
                    .collect())
            }
        }
    };
    let column = |what: &str, absent: f64| -> Result<Vec<f64>> {
        match gv.dataset(what) {
            Err(_) => Ok(vec![absent; nw]),
            Ok(d) => d
                .read_1d::<f64>()
                .ok()
                .filter(|v| v.len() == nw)
                .map(|v| v.to_vec())
                .ok_or_else(|| bad(what, &format!("[{nw}]"))),
        }
    };
    let sampling = pairs("sampling_error")?;
    let centroids = pairs("texture_centroid")?;
    let support = match gv.dataset("support") {
        Err(_) => vec![None; nw],
        Ok(d) => {
            let m = d
                .read_2d::<i64>()
                .ok()
                .filter(|m| m.dim() == (nw, 2))
                .ok_or_else(|| bad("support", &format!("[{nw}, 2]")))?;
            (0..nw)
                .map(|i| (m[[i, 0]] >= 0 && m[[i, 1]] >= 0).then(|| [m[[i, 0]] as usize, m[[i, 1]] as usize]))
                .collect()
        }
    };
    let r = arr.dim().1 / 2;
    let pdfs = (0..nw)
        .map(|i| {
            meta.usable[i].then(|| Pdf {
                // Each PDF on its own support, as it was solved (older files: the padded one).
                f: match support[i] {
                    Some([mr, mc]) if mr <= r && mc <= r => {
                        arr.slice(s![i, r - mr..=r + mr, r - mc..=r + mc]).to_owned()
                    }
                    _ => arr.slice(s![i, .., ..]).to_owned(),
                },
                row_axis: meta.row_axis,
                col_axis: meta.col_axis,
                pixel_size: meta.pixel_size,
                dt: meta.dt,
                lag: meta.lag,
            })
        })
        .collect();

    let moments = |prefix: &str| -> Result<Vec<Option<MomentError>>> {
        let name = format!("{prefix}_blocks");
        let blocks: Option<Array3<f64>> = match gv.dataset(&name) {
            Err(_) => None,
            Ok(d) => Some(
                d.read()
                    .ok()
                    .filter(|b: &Array3<f64>| b.dim().0 == nw && b.dim().2 == 2)
                    .ok_or_else(|| bad(&name, &format!("[{nw}, levels, 2]")))?,
            ),
        };
        // Older files have no distances to the Gaussian model: none measured.
        let model = pairs(&format!("{prefix}_model"))?;
        Ok(pairs(&format!("{prefix}_residual"))?
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                r.map(|residual| MomentError {
                    residual,
                    model: model[i],
                    blocks: blocks.as_ref().map_or(Vec::new(), |b| {
                        b.slice(s![i, .., ..])
                            .outer_iter()
                            .map(|l| [l[0], l[1]])
                            .take_while(|l| l.iter().all(|v| v.is_finite()))
                            .collect()
                    }),
                })
            })
            .collect())
    };
    // Older files have no widths' estimates: none known.
    let errors = moments("error")?
        .into_iter()
        .zip(moments("width")?)
        .map(|(m, width)| m.map(|m| MeanError { residual: m.residual, blocks: m.blocks, width, model: m.model }))
        .collect();
    let choices: serde_json::Value = match gv.attr("choices") {
        Err(_) => serde_json::Value::Null,
        Ok(_) => serde_json::from_str(&get_str(gv, "choices", path)?)
            .map_err(|e| Error::file(path, format!("views/{name}: choices: {e}")))?,
    };
    // Older files lack some lists: `models` none known, `alphas` none recorded,
    // `mean_windows` every window under the view's normalisation, `gaussian_excess` no test.
    // One of another length is a damaged file.
    let models = per_window(&choices, "models", nw, None, "models", name, path)?;
    let alphas = per_window(&choices, "alphas", nw, None, "values", name, path)?;
    let blocking = serde_json::from_value(choices["blocking"].clone()).unwrap_or(None);
    let regrown = serde_json::from_value(choices["regrown"].clone()).unwrap_or(None);
    let mean_windows = per_window(&choices, "mean_windows", nw, false, "booleans", name, path)?;
    let gaussian_excess = per_window(&choices, "gaussian_excess", nw, None, "values", name, path)?;
    let shift =
        (choices["max_shift"].as_u64().unwrap_or(0) as usize, choices["shift_reach"].as_u64().map(|r| r as usize));
    Ok(ViewTable {
        pdfs: ViewPdfs { view: meta.view, windows: meta.windows, pdfs, mean_errors: sampling, centroids },
        status: meta.status,
        flags: meta.flags,
        quality: column("quality", f64::NAN)?,
        pixel_noise: column("pixel_noise", 0.0)?,
        edge_mass: column("edge_mass", 0.0)?,
        edge_peak: column("edge_peak", 0.0)?,
        support,
        models,
        alphas,
        errors,
        normalisation: choices["normalisation"].clone(),
        shift,
        regrown,
        blocking,
        mean_windows,
        gaussian_excess,
        shard: meta.shard,
    })
}

/// The list `key` of `choices`, one `what` a window of the `nw` windows of view `name`:
/// `default` for every window where the file has none (older files).
fn per_window<T: serde::de::DeserializeOwned + Clone>(
    choices: &serde_json::Value,
    key: &str,
    nw: usize,
    default: T,
    what: &str,
    name: &str,
    path: &Path,
) -> Result<Vec<T>> {
    match &choices[key] {
        serde_json::Value::Null => Ok(vec![default; nw]),
        m => serde_json::from_value(m.clone()).ok().filter(|m: &Vec<T>| m.len() == nw).ok_or_else(|| {
            Error::file(path, format!("views/{name}: choices: `{key}` is not a list of {nw} {what} (one a window)"))
        }),
    }
}

/// Joins the PDFs files of the shards of one run (each a view or a range of a view's
/// windows, [`crate::pipeline::velocimetry::deconvolve_shard`]) into the file one run
/// writes, at `out` (atomic), and returns the experiment, the settings and the joined
/// views ([`ViewTable::join`]).
///
/// # Errors
/// [`Error::File`] naming the shard that does not belong (another experiment or other
/// settings than the first, a file without recorded settings) or the windows held twice
/// or by none.
pub fn merge_pdfs(inputs: &[PathBuf], out: &Path) -> Result<(Experiment, RunSettings, Vec<ViewTable>)> {
    let mut first: Option<(PathBuf, Experiment, RunSettings)> = None;
    let mut views: Vec<(String, Vec<(PathBuf, ViewTable)>)> = Vec::new();
    for p in inputs {
        let (exp, settings, tables) = read_tables(p)?;
        let settings = settings.ok_or_else(|| {
            Error::file(p, "no attribute `settings`: its run is not recorded, so it cannot be joined")
        })?;
        match &first {
            None => first = Some((p.clone(), exp, settings)),
            Some((q, e, s)) => {
                let what = if serde_json::to_value(&exp).ok() != serde_json::to_value(e).ok() {
                    Some("another experiment (time, grid, mask or views)")
                } else if settings != *s {
                    Some("other correlation or deconvolution settings")
                } else {
                    None
                };
                if let Some(what) = what {
                    return Err(Error::file(p, format!("{what} than {}: not a shard of the same run", q.display())));
                }
            }
        }
        for t in tables {
            let name = t.pdfs.view.name.clone();
            match views.iter_mut().find(|(n, _)| *n == name) {
                Some((_, parts)) => parts.push((p.clone(), t)),
                None => views.push((name, vec![(p.clone(), t)])),
            }
        }
    }
    let (_, exp, settings) = first.ok_or_else(|| Error::invalid("shards", "no PDFs files to join"))?;
    let joined = views.into_iter().map(|(_, parts)| ViewTable::join(parts)).collect::<Result<Vec<_>>>()?;
    write_pdfs(out, &exp, &settings, &joined)?;
    Ok((exp, settings, joined))
}
