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
//!   - attribute `meta` (JSON): the view, its windows (grid index, pixel ranges, exclusion),
//!     which windows are usable, solver statuses, pixel size, dt and lag;
//!   - attribute `choices` (JSON): what the settings left to the data came to:
//!     `normalisation` (asked, used, and under `auto` the share of a frame's high-passed
//!     power the temporal mean keeps), `max_shift` with the peak offset it holds, and
//!     `models`: per window the PDF model kept (`"rigid"` or `"full"`, null if unsolved),
//!     `blocking`: [`crate::pipeline::velocimetry::ViewDeconvolution::blocking`].

use super::hdf5::h5err;
use crate::correlate::Window;
use crate::error::{Error, Result};
use crate::io::config::Experiment;
use crate::pdf::Pdf;
use crate::pipeline::velocimetry::ViewDeconvolution;
use crate::rheography::ViewPdfs;
use hdf5::types::VarLenUnicode;
use ndarray::{Array1, Array2, Array3, s};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
pub fn write_pdfs(path: &Path, exp: &Experiment, views: &[ViewDeconvolution]) -> Result<()> {
    super::atomic_write(path, |tmp| {
        let f = hdf5::File::create(tmp).map_err(|e| h5err(path, "create", e))?;
        let ej = serde_json::to_string(&Experiment {
            correlation: None,
            deconvolution: None,
            matching: None,
            fabric: None,
            ..exp.clone()
        })
        .map_err(|e| Error::file(path, e.to_string()))?;
        put_str(&f, "experiment", &ej, path)?;
        put_str(&f, "format", "xrheo-pdfs/1", path)?;
        let g = f.create_group("views").map_err(|e| h5err(path, "views", e))?;
        for vd in views {
            let v = &vd.pdfs;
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
            write("pdfs", arr.view().into_dyn())?;
            let (cu, ru) = v.view.in_plane();
            let ax = |k: f64| Array1::from_shape_fn(n, |j| (j as f64 - radius as f64) * k * v.view.pixel_size);
            write("displacement_rows", ax(1.0).view().into_dyn())?;
            write("displacement_cols", ax(1.0).view().into_dyn())?;
            let centers =
                Array2::from_shape_fn(
                    (nw, 2),
                    |(i, k)| if k == 0 { v.windows[i].center.0 } else { v.windows[i].center.1 },
                );
            write("window_centers", centers.view().into_dyn())?;
            write("quality", Array1::from(vd.quality.clone()).view().into_dyn())?;
            write("pixel_noise", Array1::from(vd.pixel_noise.clone()).view().into_dyn())?;
            let edge = Array1::from_iter(vd.results.iter().map(|r| r.as_ref().map_or(0.0, |d| d.edge_mass)));
            write("edge_mass", edge.view().into_dyn())?;
            let peak = Array1::from_iter(vd.results.iter().map(|r| r.as_ref().map_or(0.0, |d| d.edge_peak)));
            write("edge_peak", peak.view().into_dyn())?;
            let se = Array2::from_shape_fn((nw, 2), |(i, k)| vd.sampling_error[i].map_or(f64::NAN, |e| e[k]));
            write("sampling_error", se.view().into_dyn())?;
            let (dt, lag) = v.pdfs.iter().flatten().next().map_or((0.0, 0), |p| (p.dt, p.lag));
            let meta = Meta {
                view: v.view.clone(),
                windows: v.windows.clone(),
                usable: v.pdfs.iter().map(|p| p.is_some()).collect(),
                status: vd.results.iter().map(|r| r.as_ref().map(|d| format!("{:?}", d.status))).collect(),
                flags: vd.flags.iter().map(|f| f.as_ref().map(|f| format!("{f:?}"))).collect(),
                pixel_size: v.view.pixel_size,
                dt,
                lag,
                row_axis: ru.into(),
                col_axis: cu.into(),
                radius,
            };
            put_str(&gv, "meta", &serde_json::to_string(&meta).map_err(|e| Error::file(path, e.to_string()))?, path)?;
            let models: Vec<Option<crate::deconvolve::Model>> =
                vd.results.iter().map(|r| r.as_ref().map(|r| r.model)).collect();
            let how = serde_json::json!({ "normalisation": vd.normalisation, "max_shift": vd.shift.0, "shift_reach": vd.shift.1, "models": models, "blocking": vd.blocking });
            put_str(&gv, "choices", &how.to_string(), path)?;
        }
        Ok(())
    })
}

/// Reads a PDFs file: the experiment it was made for and each view's windows and PDFs.
///
/// # Errors
/// [`Error::File`] naming the file and what is missing or malformed.
pub fn read_pdfs(path: &Path) -> Result<(Experiment, Vec<ViewPdfs>)> {
    if !path.is_file() {
        return Err(Error::file(path, "no such PDFs file"));
    }
    let f = hdf5::File::open(path).map_err(|e| h5err(path, "cannot open as HDF5", e))?;
    let exp: Experiment = serde_json::from_str(&get_str(&f, "experiment", path)?)
        .map_err(|e| Error::file(path, format!("attribute `experiment`: {e}")))?;
    let g = f.group("views").map_err(|_| Error::file(path, "no group `views`: not an xrheo PDFs file"))?;
    let mut out = Vec::new();
    let names = g.member_names().map_err(|e| h5err(path, "views", e))?;
    for name in names {
        let gv = g.group(&name).map_err(|e| h5err(path, &name, e))?;
        let meta: Meta = serde_json::from_str(&get_str(&gv, "meta", path)?)
            .map_err(|e| Error::file(path, format!("views/{name}: meta: {e}")))?;
        let arr: Array3<f64> = gv
            .dataset("pdfs")
            .and_then(|d| d.read())
            .map_err(|_| Error::file(path, format!("views/{name}: no 3-D dataset `pdfs`")))?;
        if arr.dim().0 != meta.windows.len() {
            return Err(Error::file(
                path,
                format!("views/{name}: {} PDFs for {} windows", arr.dim().0, meta.windows.len()),
            ));
        }
        let pdfs = (0..meta.windows.len())
            .map(|i| {
                meta.usable[i].then(|| Pdf {
                    f: arr.slice(s![i, .., ..]).to_owned(),
                    row_axis: meta.row_axis,
                    col_axis: meta.col_axis,
                    pixel_size: meta.pixel_size,
                    dt: meta.dt,
                    lag: meta.lag,
                })
            })
            .collect();
        // Older files have no `sampling_error`: no errors, not an error. One that is there
        // but of another shape is a damaged file.
        let mean_errors = match gv.dataset("sampling_error") {
            Err(_) => Vec::new(),
            Ok(d) => {
                let e = d.read_2d::<f64>().ok().filter(|e| e.dim() == (meta.windows.len(), 2)).ok_or_else(|| {
                    Error::file(
                        path,
                        format!(
                            "views/{name}: `sampling_error` is not a [{}, 2] array of numbers (one row a window)",
                            meta.windows.len()
                        ),
                    )
                })?;
                (0..meta.windows.len())
                    .map(|i| {
                        let (r, c) = (e[[i, 0]], e[[i, 1]]);
                        (r.is_finite() && c.is_finite()).then_some([r, c])
                    })
                    .collect()
            }
        };
        out.push(ViewPdfs { view: meta.view, windows: meta.windows, pdfs, mean_errors });
    }
    Ok((exp, out))
}
