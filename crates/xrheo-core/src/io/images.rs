//! The image data a stage's result is written as (`<view>.vti`, `velocity.vti`,
//! `truth.vti`, `fabric.vti`): lab-coordinate planes and volumes on the grid's cell centres, with
//! Origin = grid lower + half a cell and Spacing = cell size (docs/formats.md). Format
//! independent: [`super::vtk`] and [`super::hdf5`] write what these build.

use crate::deconvolve::Model;
use crate::error::Result;
use crate::fabric::FabricField;
use crate::field::{DataArray, ImageData, field_image};
use crate::geom::{Grid, View};
use crate::io::config::SceneFile;
use crate::pipeline::table::ViewTable;
use crate::rheography::Reconstruction;
use crate::synthetic::truth_field;
use std::collections::HashMap;

/// The per-view `.vti`: the window grid as a plane in lab coordinates.
pub fn view_image(g: &Grid, vd: &ViewTable) -> ImageData {
    let v = &vd.pdfs.view;
    let sp = g.spacing();
    let (ca, ra) = (v.columns.axis().map_or(0, |a| a.index()), v.rows.axis().map_or(1, |a| a.index()));
    let ba = 3 - ca - ra;
    let mut dims = g.cells;
    dims[ba] = 1;
    let mut origin = std::array::from_fn(|a| g.lower[a] + 0.5 * sp[a]);
    origin[ba] = 0.5 * (g.lower[ba] + g.upper[ba]);
    let lookup: HashMap<[usize; 2], usize> = vd.pdfs.windows.iter().enumerate().map(|(i, w)| (w.index, i)).collect();
    let (mut mean, mut std, mut quality, mut noise) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut sampling, mut width) = (Vec::new(), Vec::new());
    let widths = vd.width_errors();
    let (mut rigid, mut band, mut gaussian, mut excess) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let idx = [i, j, k];
                let w = lookup.get(&[idx[ca], idx[ra]]).copied();
                let pdf = w.and_then(|w| vd.pdfs.pdfs[w].as_ref());
                let (m, s) = pdf.map_or(([f64::NAN; 3], [f64::NAN; 3]), |p| (p.mean_velocity(), p.std_velocity()));
                mean.extend(m);
                std.extend(s);
                quality.push(w.map_or(f64::NAN, |w| vd.quality[w]));
                let se = w
                    .zip(pdf)
                    .and_then(|(w, p)| vd.pdfs.mean_errors.get(w).copied().flatten().map(|e| p.velocity_spread(e)));
                sampling.extend(se.unwrap_or([f64::NAN; 3]));
                let we = w.zip(pdf).and_then(|(w, p)| widths[w].map(|e| p.velocity_spread(e)));
                width.extend(we.unwrap_or([f64::NAN; 3]));
                noise.push(w.map_or(f64::NAN, |w| vd.pixel_noise[w]));
                let model = w.zip(pdf).and_then(|(w, _)| vd.models[w]);
                rigid.push(model.map_or(f64::NAN, |m| if m == Model::Rigid { 1.0 } else { 0.0 }));
                band.push(model.map_or(f64::NAN, |m| if m == Model::Band { 1.0 } else { 0.0 }));
                gaussian.push(model.map_or(f64::NAN, |m| if m == Model::Gaussian { 1.0 } else { 0.0 }));
                excess.push(w.zip(pdf).and_then(|(w, _)| vd.gaussian_excess[w]).unwrap_or(f64::NAN));
            }
        }
    }
    ImageData {
        origin,
        spacing: sp,
        dims,
        arrays: vec![
            DataArray { name: "mean_velocity".into(), components: 3, values: mean },
            DataArray { name: "std_velocity".into(), components: 3, values: std },
            DataArray { name: "quality".into(), components: 1, values: quality },
            DataArray { name: "pixel_noise".into(), components: 1, values: noise },
            DataArray { name: "sampling_error".into(), components: 3, values: sampling },
            DataArray { name: "width_error".into(), components: 3, values: width },
            DataArray { name: "rigid".into(), components: 1, values: rigid },
            DataArray { name: "band".into(), components: 1, values: band },
            DataArray { name: "gaussian".into(), components: 1, values: gaussian },
            DataArray { name: "gaussian_excess".into(), components: 1, values: excess },
        ],
    }
}

/// The `velocity.vti` image of a reconstruction.
pub fn velocity_image(grid: &Grid, r: &Reconstruction) -> ImageData {
    let mut arrays =
        vec![("velocity", &r.velocity), ("matching_error", &r.matching_error), ("path_spread", &r.path_spread)];
    if let Some(u) = &r.uncertainty {
        arrays.push(("uncertainty", u));
    }
    field_image(grid, arrays)
}

/// The scene's truth velocity on its grid as image data (`velocity`, NaN outside the mask),
/// with Origin = grid lower + half a cell and Spacing = cell size (docs/formats.md).
pub fn truth_image(sf: &SceneFile) -> ImageData {
    let mask = sf.mask.clone().unwrap_or_else(|| sf.scene.container.mask());
    let t = truth_field(&sf.scene, &sf.grid, Some(&mask));
    field_image(&sf.grid, vec![("velocity", &t)])
}

/// The fabric field as image data (the `xrheo fabric` `.vti` contract): `director` (unit
/// long axis), `angle` (degrees in [0, 180), `atan2(row, column)` in the image), `order`
/// (‖T̄‖, eq. 5.4), `order_debiased` (signed, see [`crate::fabric`]'s field notes),
/// `order_error` (standard error of the order), `angle_error` (the director's standard
/// uncertainty, degrees), `order_p_value` (the chance that noise alone shows this much
/// order) and `frames` (frames that contributed), NaN where undetermined.
///
/// Without a view the points are the patch centres in pixel coordinates (x = column,
/// y = row, z = 0) and the director is `(column, row, 0)`. With an axis-aligned view they
/// are placed in lab coordinates on the image plane through the lab origin (patches
/// reordered so that spacings are positive) and the director is a lab vector.
///
/// # Errors
/// [`crate::Error::Config`] for a view that is not axis-aligned or whose size differs
/// from the field's image.
pub fn fabric_image_data(field: &FabricField, view: Option<&View>, image: [usize; 2]) -> Result<ImageData> {
    let g = &field.grid;
    let (angle, dir) = (field.angle(), field.director());
    let scalars =
        [field.order(), field.order_debiased(), field.order_error(), field.angle_error(), field.order_p_value()];
    let at = |i: usize, j: usize| scalars.each_ref().map(|a| a[[i, j]]);
    let (c0, r0) = (g.centre(0, 0).1, g.centre(0, 0).0);
    let Some(v) = view else {
        let mut arrays = arrays_with_capacity(g.len());
        for i in 0..g.rows {
            for j in 0..g.columns {
                push_point(
                    &mut arrays,
                    [dir[[i, j, 0]], dir[[i, j, 1]], 0.0],
                    angle[[i, j]],
                    at(i, j),
                    field.counts[[i, j]],
                );
            }
        }
        return Ok(ImageData {
            origin: [c0, r0, 0.0],
            spacing: [g.step as f64, g.step as f64, 1.0],
            dims: [g.columns, g.rows, 1],
            arrays,
        });
    };
    if v.size != image {
        return Err(crate::Error::config(
            format!("view `{}`", v.name),
            format!("size {:?} differs from the stack's {image:?} ([rows, columns])", v.size),
        ));
    }
    let (ca, ra) = match (v.columns.axis(), v.rows.axis()) {
        (Some(c), Some(r)) => (c.index(), r.index()),
        _ => {
            return Err(crate::Error::config(
                format!("view `{}`", v.name),
                "lab coordinates need an axis-aligned view",
            ));
        }
    };
    let ba = 3 - ca - ra;
    let (cu, ru) = v.in_plane();
    let mut dims = [1; 3];
    dims[ca] = g.columns;
    dims[ra] = g.rows;
    let corner = v.to_lab(r0, c0);
    let far = v.to_lab(g.centre(g.rows - 1, 0).0, g.centre(0, g.columns - 1).1);
    let mut origin = [0.0; 3];
    origin[ca] = corner[ca].min(far[ca]);
    origin[ra] = corner[ra].min(far[ra]);
    origin[ba] = corner[ba];
    let mut spacing = [1.0; 3];
    spacing[ca] = g.step as f64 * v.pixel_size;
    spacing[ra] = g.step as f64 * v.pixel_size;
    let mut arrays = arrays_with_capacity(g.len());
    for k in 0..dims[2] {
        for jy in 0..dims[1] {
            for ix in 0..dims[0] {
                let idx = [ix, jy, k];
                let (a, b) = (idx[ca], idx[ra]);
                let j = if v.columns.sign() > 0.0 { a } else { g.columns - 1 - a };
                let i = if v.rows.sign() > 0.0 { b } else { g.rows - 1 - b };
                let d = cu * dir[[i, j, 0]] + ru * dir[[i, j, 1]];
                push_point(&mut arrays, [d.x, d.y, d.z], angle[[i, j]], at(i, j), field.counts[[i, j]]);
            }
        }
    }
    Ok(ImageData { origin, spacing, dims, arrays })
}

/// The per-patch scalars after `angle`, in [`fabric_image_data`]'s order.
const FABRIC_SCALARS: [&str; 5] = ["order", "order_debiased", "order_error", "angle_error", "order_p_value"];

fn arrays_with_capacity(n: usize) -> Vec<DataArray> {
    [("director", 3), ("angle", 1)]
        .into_iter()
        .chain(FABRIC_SCALARS.map(|s| (s, 1)))
        .chain([("frames", 1)])
        .map(|(name, components)| DataArray {
            name: name.into(),
            components,
            values: Vec::with_capacity(n * components),
        })
        .collect()
}

fn push_point(arrays: &mut [DataArray], director: [f64; 3], angle: f64, scalars: [f64; 5], frames: usize) {
    arrays[0].values.extend(director);
    arrays[1].values.push(angle);
    for (a, v) in arrays[2..7].iter_mut().zip(scalars) {
        a.values.push(v);
    }
    arrays[7].values.push(frames as f64);
}
