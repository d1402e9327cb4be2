//! Where a window's mean belongs: its material's centroid, not its cells' centre.
//!
//! A window's PDF is the distribution of the displacements of the material it sees,
//! weighted by how much of it each of its rays crosses (eq. 3.8: every grain enters C with
//! its own term). Its mean is therefore the velocity averaged over the window's footprint
//! with the weight `w(x) = ∫ 1_mask dl`, the chord through the material: for a linear field
//! `v(x) = v₀ + ∇v·x` that is `v(x̄)` at the chord-weighted centroid `x̄`, while the
//! matching gives the window's mean to the cells of its column, centred at `x_c`. The two
//! differ where the window is cut by the container's wall or the image's edge, or where the
//! chord varies across it (a cylinder seen from its side), and always towards the material:
//! a rotation's windows near the wall read the velocity of a smaller radius (exact PDFs of
//! a rigid rotation, 120 px windows on 6.7 mm cells: m/m_RBM 0.964 from the windows' means).
//!
//! [`footprint_shifts`] moves each window's mean to its cells' centre to first order,
//! `m(x_c) ≈ m(x̄) + ∇m·(x_c − x̄)`, with `∇m` the least-squares plane through the
//! means of the window and its eight neighbours at their own centroids. Only the two
//! in-plane components of `x_c − x̄` enter: this view cannot see a gradient along its beam.

use crate::correlate::Window;
use crate::geom::{Grid, Mask, View, cell_in_mask};
use crate::rheography::ViewPdfs;
use nalgebra::{Matrix3, Vector3};

/// Rays sampled across a window's width and height, and points along each ray, for its
/// centroid: enough for the centroid to 1e-3 of the window (a 16² × 64 sampling of a
/// window cut by a circle moves its centroid by less than that against 64² × 256).
const LATERAL: usize = 16;
const ALONG: usize = 64;

/// The chord-weighted centroid of the material a window's rays cross (lab), `None` where
/// no ray meets it. The rays are cut to the grid's extent along the beam (a mask unbounded
/// along a beam is bounded by what is reconstructed) and weighted by their length inside
/// `mask`; without a mask every ray weighs the same, and only the image's edge moves the
/// centroid.
pub fn material_centroid(view: &View, window: &Window, grid: &Grid, mask: Option<&Mask>) -> Option<Vector3<f64>> {
    let (mut sum, mut weight) = (Vector3::zeros(), 0.0);
    let (r0, r1) = (window.rows.0 as f64 - 0.5, window.rows.1 as f64 - 0.5);
    let (c0, c1) = (window.cols.0 as f64 - 0.5, window.cols.1 as f64 - 0.5);
    for a in 0..LATERAL {
        for b in 0..LATERAL {
            let r = r0 + (r1 - r0) * (a as f64 + 0.5) / LATERAL as f64;
            let c = c0 + (c1 - c0) * (b as f64 + 0.5) / LATERAL as f64;
            let (q, d) = view.ray(r, c);
            let d = d.normalize();
            let Some((t0, t1)) = beam_span(view, grid, &q, &d) else { continue };
            let dt = (t1 - t0) / ALONG as f64;
            for s in 0..ALONG {
                let p = q + d * (t0 + (s as f64 + 0.5) * dt);
                if mask.is_none_or(|m| m.contains(&p)) {
                    sum += p * dt;
                    weight += dt;
                }
            }
        }
    }
    (weight > 0.0).then(|| sum / weight)
}

/// The parameters `t0 < t1` where the line `q + t·d` crosses the grid's extent along the
/// view's beam axis: what bounds a ray through a mask unbounded along it. Only that axis:
/// the material beside the grid is seen by the window as much as the material in it.
fn beam_span(view: &View, grid: &Grid, q: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, f64)> {
    let a = view.beam_axis()?.index();
    if d[a].abs() < 1e-12 {
        return None;
    }
    let (ta, tb) = ((grid.lower[a] - q[a]) / d[a], (grid.upper[a] - q[a]) / d[a]);
    Some((ta.min(tb), ta.max(tb)))
}

/// The centre of a grid-indexed window's cells: the mean of the centres of the masked
/// cells its ray column holds (`index` = [along the view's columns axis, along its rows
/// axis], [`crate::correlate::grid_windows`]); `None` for a window with no such cells or a
/// view that is not axis-aligned.
pub fn cells_centre(view: &View, window: &Window, grid: &Grid, mask: Option<&Mask>) -> Option<Vector3<f64>> {
    let (ca, ra, ba) = (view.columns.axis()?.index(), view.rows.axis()?.index(), view.beam.axis()?.index());
    let [ic, ir] = window.index;
    if ic >= grid.cells[ca] || ir >= grid.cells[ra] {
        return None;
    }
    let (mut sum, mut n) = (Vector3::zeros(), 0usize);
    for k in 0..grid.cells[ba] {
        let mut idx = [0; 3];
        (idx[ca], idx[ra], idx[ba]) = (ic, ir, k);
        if cell_in_mask(grid, mask, idx) {
            sum += grid.center(idx);
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// A window placed in the image plane (the view's column and row axes, lab length).
struct Placed {
    /// Where its texture sits.
    at: [f64; 2],
    /// From there to its cells' centre.
    to_cells: [f64; 2],
    /// Its PDF's mean velocity (lab axes).
    mean: [f64; 3],
}

/// Per window of a view, what to add to each lab velocity component of its PDF so that
/// its mean is the one at its cells' centre rather than where its texture sits (the
/// module's first-order move): the measured texture centroid where the view has one
/// ([`ViewPdfs::centroids`]), else the mask's chord-weighted centroid
/// ([`material_centroid`]). Zero for the beam's component, for windows without a usable PDF
/// and where the window and its neighbours do not span a plane. The windows are
/// grid-indexed.
pub fn footprint_shifts(v: &ViewPdfs, grid: &Grid, mask: Option<&Mask>) -> Vec<[f64; 3]> {
    let (view, windows, pdfs) = (&v.view, &v.windows, &v.pdfs);
    let (e1, e2) = view.in_plane();
    let at: Vec<Option<Placed>> = windows
        .iter()
        .zip(pdfs)
        .enumerate()
        .map(|(i, (w, p))| {
            let m = p.as_ref()?.mean_velocity();
            if w.excluded.is_some() || m.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let x = match v.centroids.get(i).copied().flatten() {
                Some([r, c]) => view.to_lab(r, c),
                None => material_centroid(view, w, grid, mask)?,
            };
            let d = cells_centre(view, w, grid, mask)? - x;
            Some(Placed { at: [x.dot(&e1), x.dot(&e2)], to_cells: [d.dot(&e1), d.dot(&e2)], mean: m })
        })
        .collect();
    let by_index: std::collections::HashMap<[usize; 2], usize> =
        windows.iter().enumerate().map(|(i, w)| (w.index, i)).collect();
    let seen: Vec<usize> = (0..3).filter(|&c| e1[c].abs() > 0.5 || e2[c].abs() > 0.5).collect();
    windows
        .iter()
        .zip(&at)
        .map(|(w, here)| {
            let mut shift = [0.0; 3];
            let Some(Placed { at: x0, to_cells: d, .. }) = here else { return shift };
            let near: Vec<&Placed> = (-1i64..=1)
                .flat_map(|di| (-1i64..=1).map(move |dj| (di, dj)))
                .filter_map(|(di, dj)| {
                    let (i, j) = (w.index[0] as i64 + di, w.index[1] as i64 + dj);
                    (i >= 0 && j >= 0).then(|| by_index.get(&[i as usize, j as usize]))?
                })
                .filter_map(|&k| at[k].as_ref())
                .collect();
            for &c in &seen {
                if let Some(g) = plane_gradient(near.iter().map(|n| ([n.at[0] - x0[0], n.at[1] - x0[1]], n.mean[c]))) {
                    shift[c] = g[0] * d[0] + g[1] * d[1];
                }
            }
            shift
        })
        .collect()
}

/// The gradient `(g₁, g₂)` of the least-squares plane `m = a + g·x` through the points,
/// `None` when fewer than three of them do not span a plane (the normal equations'
/// determinant below 1e-9 of their scale).
fn plane_gradient(points: impl Iterator<Item = ([f64; 2], f64)>) -> Option<[f64; 2]> {
    let (mut n, mut b) = (Matrix3::<f64>::zeros(), Vector3::<f64>::zeros());
    for (x, m) in points {
        let row = Vector3::new(1.0, x[0], x[1]);
        n += row * row.transpose();
        b += row * m;
    }
    let scale = n.diagonal().iter().product::<f64>();
    if n[(0, 0)] < 3.0 || n.determinant().abs() <= 1e-9 * scale {
        return None;
    }
    let s = n.lu().solve(&b)?;
    Some([s[1], s[2]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pdf::Pdf;

    #[test]
    fn a_plane_is_fitted_exactly_and_a_line_of_points_is_refused() {
        let pts = [([0.0, 0.0], 1.0), ([1.0, 0.0], 3.0), ([0.0, 1.0], 0.5), ([1.0, 1.0], 2.5)];
        let g = plane_gradient(pts.into_iter()).unwrap();
        assert!((g[0] - 2.0).abs() < 1e-12 && (g[1] + 0.5).abs() < 1e-12, "{g:?}");
        let line = [([0.0, 0.0], 1.0), ([1.0, 0.0], 3.0), ([2.0, 0.0], 5.0)];
        assert!(plane_gradient(line.into_iter()).is_none());
    }

    /// A field linear across the image, `v = (0.1 x + 0.05 y, −0.02 x, 0)` px per lag, its
    /// windows' PDFs two-point mixtures with the mean it has at each window's measured
    /// texture centroid, put 1.5 / −0.8 mm off the cells' centre: each shift is the field's
    /// change from there to the cells' centre, to rounding, for the x and y components only.
    #[test]
    fn measured_centroids_move_each_mean_to_its_cells_centre() {
        let view = View::centred("z", "-Z", "+X", "+Y", 1.0, 100, [0.0, 0.0, 50.0]).unwrap();
        let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [5, 5, 5] };
        let windows = crate::correlate::grid_windows(&view, &grid, 20).unwrap();
        let (e1, e2) = view.in_plane();
        let field = |x: &Vector3<f64>| [0.1 * x.x + 0.05 * x.y, -0.02 * x.x];
        let (mut pdfs, mut centroids) = (Vec::new(), Vec::new());
        for w in &windows {
            let at = view.to_lab(w.center.0 + 1.5, w.center.1 - 0.8);
            centroids.push(Some([w.center.0 + 1.5, w.center.1 - 0.8]));
            // Means along the view's rows and columns (px), from the lab field.
            let v = field(&at);
            let lab = Vector3::new(v[0], v[1], 0.0);
            let (mr, mc) = (lab.dot(&e2) / 10.0, lab.dot(&e1) / 10.0);
            let mut f = ndarray::Array2::zeros((3, 3));
            f[[1, 1]] = (1.0 - mr.abs()) * (1.0 - mc.abs());
            f[[(1.0 + mr.signum()) as usize, 1]] = mr.abs() * (1.0 - mc.abs());
            f[[1, (1.0 + mc.signum()) as usize]] = (1.0 - mr.abs()) * mc.abs();
            f[[(1.0 + mr.signum()) as usize, (1.0 + mc.signum()) as usize]] = mr.abs() * mc.abs();
            pdfs.push(Some(Pdf { f, row_axis: e2.into(), col_axis: e1.into(), pixel_size: 1.0, dt: 0.1, lag: 1 }));
        }
        let vp = ViewPdfs { view: view.clone(), windows: windows.clone(), pdfs, mean_errors: Vec::new(), centroids };
        let shifts = footprint_shifts(&vp, &grid, None);
        for (w, s) in windows.iter().zip(&shifts) {
            let (x, c) =
                (view.to_lab(w.center.0 + 1.5, w.center.1 - 0.8), cells_centre(&view, w, &grid, None).unwrap());
            let (a, b) = (field(&x), field(&c));
            assert!((s[0] - (b[0] - a[0])).abs() < 1e-9 && (s[1] - (b[1] - a[1])).abs() < 1e-9, "{s:?}");
            assert!(
                s[2] == 0.0 && (s[0] - (0.1 * 0.8 - 0.05 * 1.5)).abs() < 1e-9 && (s[1] + 0.02 * 0.8).abs() < 1e-9,
                "{s:?}"
            );
        }
    }

    /// A view along −Z of a 50 mm cylinder: a window inside it has its centroid at its
    /// centre; one cut by the wall has it moved towards the axis, by what the area of the
    /// window's part inside the circle gives.
    #[test]
    fn a_window_cut_by_the_wall_has_its_centroid_inside() {
        let view = View::centred("z", "-Z", "+X", "+Y", 0.1, 1000, [0.0, 0.0, 50.0]).unwrap();
        let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [15, 15, 15] };
        let mask = Mask::Cylinder { center: [0.0, 0.0], radius: 50.0 };
        let windows = crate::correlate::grid_windows(&view, &grid, 120).unwrap();
        let middle = windows.iter().find(|w| w.index == [7, 7]).unwrap();
        let x = material_centroid(&view, middle, &grid, Some(&mask)).unwrap();
        assert!(x.x.abs() < 1e-6 && x.y.abs() < 1e-6, "{x:?}");
        // Index 14 along X: the cell centre at x = 46.67, the window reaching 52.67.
        let edge = windows.iter().find(|w| w.index == [14, 7]).unwrap();
        let (x, c) = (
            material_centroid(&view, edge, &grid, Some(&mask)).unwrap(),
            cells_centre(&view, edge, &grid, Some(&mask)),
        );
        let c = c.unwrap();
        assert!((c.x - 46.667).abs() < 1e-3, "{c:?}");
        // The part of the 12 mm square inside the circle, by fine quadrature.
        let (mut s, mut n) = (0.0, 0.0);
        for i in 0..2000 {
            for j in 0..200 {
                let (px, py) = (40.667 + 12.0 * (i as f64 + 0.5) / 2000.0, -6.0 + 12.0 * (j as f64 + 0.5) / 200.0);
                if px * px + py * py <= 2500.0 && px <= 50.0 {
                    s += px;
                    n += 1.0;
                }
            }
        }
        assert!((x.x - s / n).abs() < 0.02, "centroid {:.3} against {:.3}", x.x, s / n);
        assert!(x.x < c.x - 0.5 && x.y.abs() < 1e-6, "{x:?}");
    }
}
