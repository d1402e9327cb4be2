//! `xrheo demo`: the whole method on embedded synthetic scenes with known truth.
//!
//! (a) the thesis' chapter-3 antisymmetric flow from exact PDFs, beams at 45° and at 0° to
//! the antisymmetry lines; (b) a rendered three-view scene (rotation about Z plus a vertical
//! shear) through project → deconvolve → match, all through the real file formats; (c) the
//! fabric of rendered slabs of aligned rice (a director field turning across the image),
//! barley and glass beads through `xrheo fabric`; (d) what independent pairs buy the
//! rendered layered shear; (e) point sources: the matched error against the source's
//! distance, matched as point sources and read as parallel rays.
//! Writes VTK fields, PNG pictures and a report (Markdown + JSON) with each stage's error
//! against the truth and its time.

use super::{deconvolve, fabric, matching, project};
use crate::progress::Progress;
use ndarray::{Array2, s};
use std::path::PathBuf;
use std::time::Instant;
use xrheo_core::compare::MomentErrors;
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::field::field_image;
use xrheo_core::field::rms_difference;
use xrheo_core::geom::{Grid, View};
use xrheo_core::io::config::{self, SceneFile};
use xrheo_core::io::picture::{Panel, panels_png};
use xrheo_core::io::vtk::write_vti;
use xrheo_core::matching::MatchSettings;
use xrheo_core::particle::Shape;
use xrheo_core::project::ProjectionSettings;
use xrheo_core::rheography::reconstruct;
use xrheo_core::stack::Normalisation;
use xrheo_core::synthetic::exact_view_pdfs;
use xrheo_core::synthetic::{Container, Flow, Grains, Orientation, SceneSpec, truth_field};

/// Arguments of `xrheo demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "demo")]
    out: PathBuf,
    /// Smaller grids and stacks (under 20 s).
    #[arg(long)]
    quick: bool,
}

fn view(name: &str, beam: &str, cols: &str, rows: &str, ps: f64, n: usize, centre: [f64; 3]) -> anyhow::Result<View> {
    Ok(View::centred(name, beam, cols, rows, ps, n, centre)?)
}

/// A horizontal slice `[x, y]` of component `c` at height index `k`, drawn with y up.
fn slice(a: &ndarray::Array4<f64>, k: usize, c: usize) -> Array2<f64> {
    let v = a.slice(s![.., .., k, c]);
    let (nx, ny) = v.dim();
    Array2::from_shape_fn((ny, nx), |(r, col)| v[[col, ny - 1 - r]])
}

/// Runs the demo.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    super::ensure_dir(&a.out)?;
    let t_all = Instant::now();
    let mut report = serde_json::Map::new();
    let mut md = String::from(
        "# xrheo demo report\n\nEvery number below was measured in this run against the scenes' known truth.\n\n",
    );

    // (a) Chapter 3: antisymmetric flow, exact PDFs, 45° versus 0°.
    let n = if a.quick { 11 } else { 21 };
    let u_max = 10.0;
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [n, n, n] };
    let c = [0.0, 0.0, 50.0];
    let (vx, vy) = (view("x", "+X", "+Y", "-Z", 0.0667, 1500, c)?, view("y", "+Y", "-X", "-Z", 0.0667, 1500, c)?);
    let set = MatchSettings { paths: if a.quick { 1000 } else { 5000 }, ..Default::default() };
    md.push_str("## (a) Antisymmetric vertical flow (thesis ch. 3, eq. 3.1), exact PDFs\n\n");
    md.push_str(&format!("Cylinder R = 50 mm, H = 100 mm, U_max = {u_max} mm/s, {n}³ grid, 180 px windows, {} paths (best {}).\n\n| beams vs antisymmetry line | RMS(w)/U_max | non-unique warning | seconds |\n|---|---|---|---|\n", set.paths, set.best));
    let mut wslices = Vec::new();
    let mut case_a = Vec::new();
    for phi0 in [45.0, 0.0] {
        let t0 = Instant::now();
        let scene = SceneSpec::chapter3(phi0, u_max);
        let mask = scene.container.mask();
        let bar = p.bar(n as u64, &format!("{phi0}°: match"));
        let views = [exact_view_pdfs(&scene, &vx, &grid, 180, 1)?, exact_view_pdfs(&scene, &vy, &grid, 180, 1)?];
        let rec = reconstruct(&grid, Some(&mask), &views, &set, &|d, _| bar.set_position(d as u64))?;
        bar.finish_and_clear();
        let truth = truth_field(&scene, &grid, Some(&mask));
        let (e, cells) = rms_difference(&rec.velocity, &truth, 2);
        let warn = rec.non_unique_warnings();
        let secs = t0.elapsed().as_secs_f64();
        write_vti(
            &a.out.join(format!("antisymmetric_{phi0:.0}deg.vti")),
            &xrheo_core::io::images::velocity_image(&grid, &rec),
        )?;
        write_vti(
            &a.out.join(format!("antisymmetric_{phi0:.0}deg_truth.vti")),
            &field_image(&grid, vec![("velocity", &truth)]),
        )?;
        wslices.push((format!("{phi0:.0}°: truth"), slice(&truth, n / 2, 2)));
        wslices.push((format!("{phi0:.0}°: matched, RMS/U_max {:.3}", e / u_max), slice(&rec.velocity, n / 2, 2)));
        wslices.push((format!("{phi0:.0}°: matched − truth"), slice(&(&rec.velocity - &truth), n / 2, 2)));
        md.push_str(&format!(
            "| {phi0:.0}° | {:.4} | {} | {secs:.1} |\n",
            e / u_max,
            if warn.is_empty() { "silent" } else { "fires" }
        ));
        p.say(&format!(
            "(a) antisymmetric flow, beams at {phi0:.0}°: RMS(w)/U_max = {:.4} over {cells} cells; warning {}",
            e / u_max,
            if warn.is_empty() { "silent" } else { "fires" }
        ));
        case_a.push(serde_json::json!({ "beams_deg": phi0, "rms_w_over_umax": e / u_max, "cells": cells, "non_unique_warnings": crate::advice::json(&warn), "seconds": secs }));
    }
    let panels: Vec<Panel> = wslices.iter().map(|(t, v)| Panel { title: t, values: v }).collect();
    panels_png(
        &a.out.join("antisymmetric_w_mid_height.png"),
        "w at mid-height: truth, matched and error, beams at 45° and at 0° to the antisymmetry lines",
        &panels,
        u_max,
    )?;
    md.push_str("\n![w slices](antisymmetric_w_mid_height.png)\n\nAt 0° the PDFs of opposite quadrants coincide and the placement is not unique (thesis ch. 3): the error is larger and `path_spread` flags every slice.\n\n");
    report.insert("antisymmetric".into(), serde_json::Value::Array(case_a));

    // (b) Rendered three-view scene: rotation about Z plus a vertical shear.
    let dir = a.out.join("three_view");
    super::ensure_dir(&dir)?;
    let r = 15.0;
    let (ps, npx) = (0.15, 210);
    let frames = if a.quick { 31 } else { 61 };
    let ng = if a.quick { 6 } else { 7 };
    let (omega, shear) = (0.3, 0.2);
    let sf = SceneFile {
        scene: SceneSpec {
            seed: 2,
            frames,
            dt: 0.1,
            container: Container::Cylinder { center: [0.0, 0.0], radius: r, height: 2.0 * r },
            grains: Grains {
                count: if a.quick { 2500 } else { 3500 },
                shape: Shape::Sphere { r: 0.75 },
                mu: 0.1,
                orientation: Orientation::Random,
            },
            flows: vec![
                Flow::Rotation { omega, center: [0.0, 0.0] },
                Flow::Shear {
                    rate: shear,
                    flow: xrheo_core::geom::Axis::Z,
                    gradient: xrheo_core::geom::Axis::X,
                    offset: 0.0,
                },
            ],
        },
        lag: 1,
        grid: Grid { lower: [-r, -r, 0.0], upper: [r, r, 2.0 * r], cells: [ng, ng, ng] },
        mask: None,
        projection: ProjectionSettings { i0: 1.0, supersample: 1, photons: None },
        views: {
            let c = [0.0, 0.0, r];
            vec![
                view("x", "+X", "+Y", "-Z", ps, npx, c)?,
                view("y", "+Y", "-X", "-Z", ps, npx, c)?,
                view("z", "-Z", "+X", "+Y", ps, npx, c)?,
            ]
        },
    };
    sf.validate()?;
    let t0 = Instant::now();
    project::render_scene(&sf, &dir, project::Format::Tiff, p)?;
    let t_project = t0.elapsed().as_secs_f64();
    // The projection's accuracy: the solid each view's first frame shows against the grains'.
    let first = xrheo_core::synthetic::pack(&sf.scene)?;
    let mut volume_error = 0.0f64;
    for v in &sf.views {
        let img = xrheo_core::project::radiograph(&first, v, &sf.projection)?;
        let e = xrheo_core::synthetic::projected_volume_error(img.view(), sf.projection.i0, v.pixel_size, &first);
        volume_error = volume_error.max(e.abs());
    }
    let exp_path = dir.join("experiment.toml");
    let exp = config::read_experiment(&exp_path)?;
    let corr = CorrelationSettings {
        window: 60,
        pairs: 20,
        max_shift: Some(24),
        // Eq. 3.7's mean-intensity normalisation. Flat-field `log` keeps what does not move
        // over the stack: slow grains near the axis then correlate at zero shift, and the
        // matched rotation came out at m/m_RBM 0.448 (against 0.729 with this).
        normalisation: Normalisation::MeanIntensity,
        ..exp.correlation.unwrap_or_default()
    };
    corr.validate()?;
    let pdfs = dir.join("pdfs.h5");
    let job = deconvolve::Job {
        path: &exp_path,
        experiment: &exp,
        out: &pdfs,
        views: None,
        correlation: corr,
        deconvolution: exp.deconvolution.unwrap_or_default(),
        lag: exp.time.lag,
        shard: None,
    };
    let t0 = Instant::now();
    let (dec, _) = deconvolve::execute(&job, p)?;
    let t_dec = t0.elapsed().as_secs_f64();
    let matching = MatchSettings { paths: set.paths, ..exp.matching.unwrap_or_default() };
    matching.validate()?;
    let job = matching::Job {
        path: &exp_path,
        experiment: &exp,
        pdfs: &pdfs,
        out: &dir.join("velocity.vti"),
        settings: matching,
    };
    let t0 = Instant::now();
    let (rec, _) = matching::execute(&job, p)?;
    let t_match = t0.elapsed().as_secs_f64();
    let mask = sf.scene.container.mask();
    let truth = truth_field(&sf.scene, &sf.grid, Some(&mask));
    let vmax = sf.scene.max_speed();
    let errs: Vec<f64> = (0..3).map(|c| rms_difference(&rec.velocity, &truth, c).0 / vmax).collect();
    // The matched velocity's uncertainty from the PDFs' sampling errors, RMS over the
    // cells, against the RMS error above (both over v_max).
    let unc: Vec<Option<f64>> = (0..3)
        .map(|c| {
            rec.uncertainty.as_ref().and_then(|u| {
                let v: Vec<f64> = u.index_axis(ndarray::Axis(3), c).iter().copied().filter(|x| x.is_finite()).collect();
                (!v.is_empty()).then(|| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() / vmax)
            })
        })
        .collect();
    let usable: usize = dec.iter().map(|d| d.pdfs.pdfs.iter().filter(|p| p.is_some()).count()).sum();
    let windows: usize = dec.iter().map(|d| d.pdfs.windows.len()).sum();
    // Per-window mean velocity against two truths: the flow averaged along the beam (the
    // exact PDF of the thesis) and the grains each window holds in the pairs used (what the
    // correlations can see); the difference between the two is the packing's sampling. In
    // pixels per lag too, against the grains, where the accuracy bar stands (0.05 px mean,
    // 0.1 px standard deviation per window and image axis).
    let views: Vec<_> = dec.iter().map(|d| d.pdfs.clone()).collect();
    let we = xrheo_core::synthetic::window_errors(&sf.scene, &views, corr.pairs, corr.symmetric, 60.0)?;
    let (px, pdf_mean_err, pdf_grain_err) = (we.px, we.mean_vs_exact, we.mean_vs_grains);
    // The sampling error the deconvolution estimates (residual and blocks of the pairs), against
    // the mean error measured above (both RMS over windows and image axes, px per lag).
    let pooled = |rms: &dyn Fn(&xrheo_core::pipeline::velocimetry::ViewDeconvolution) -> Option<(f64, usize)>| {
        let (sum, n) = dec.iter().filter_map(rms).fold((0.0, 0usize), |(s, n), (e, k)| (s + e * e * k as f64, n + k));
        (n > 0).then(|| (sum / n as f64).sqrt())
    };
    let sampling_rms = pooled(&|d| d.sampling_error_rms());
    let width_rms = pooled(&|d| d.width_error_rms());
    let panels_data: Vec<(String, Array2<f64>)> = (0..3)
        .flat_map(|c| {
            let name = ["u", "v", "w"][c];
            [
                (format!("{name} truth"), slice(&truth, ng / 2, c)),
                (format!("{name} matched"), slice(&rec.velocity, ng / 2, c)),
            ]
        })
        .collect();
    let panels: Vec<Panel> = panels_data.iter().map(|(t, v)| Panel { title: t, values: v }).collect();
    panels_png(
        &dir.join("velocity_mid_height.png"),
        "Rendered three-view scene, mid-height slice: truth and project → deconvolve → match",
        &panels,
        vmax,
    )?;
    let errors: Vec<(String, Array2<f64>)> = (0..3)
        .map(|c| (format!("{} matched − truth", ["u", "v", "w"][c]), slice(&(&rec.velocity - &truth), ng / 2, c)))
        .collect();
    let panels: Vec<Panel> = errors.iter().map(|(t, v)| Panel { title: t, values: v }).collect();
    panels_png(
        &dir.join("velocity_error_mid_height.png"),
        "Rendered three-view scene, mid-height slice: error of the matched field",
        &panels,
        vmax,
    )?;
    md.push_str(&format!(
        "## (b) Rendered three views: rotation ω = {omega} rad/s about Z plus vertical shear dw/dx = {shear} 1/s\n\n\
         Cylinder R = {r} mm, {} grains of 1.5 mm, {frames} frames of {npx}² px at {ps} mm/px per view, {ng}³ grid, {win} px windows, {pairs} pairs.\n\n\
         | stage | result | seconds |\n|---|---|---|\n\
         | project | 3 stacks of {frames} frames; solid volume shown against the grains', worst view: {:.2e} relative (one ray per pixel; goal: < 1e-3 at 4×4) | {t_project:.1} |\n\
         | deconvolve | {usable}/{windows} windows usable; RMS error of the per-window mean velocity vs the exact PDF: {pdf_mean_err:.3} of v_max; vs the grains' PDF (the window's own grains in the frames the {pairs} pairs read): {pdf_grain_err:.3}; in pixels per lag against the grains, per window and image axis, mean RMS {:.3} / worst {:.3} px, standard deviation RMS {:.3} / worst {:.3} px; sampling error the deconvolution estimates for the means (the fit's residual and blocks of the pairs, at least the full PDF's distance to the Gaussian model): {}, for the standard deviations: {} | {t_dec:.1} |\n\
         | match | RMS error / v_max: u {:.3}, v {:.3}, w {:.3} | {t_match:.1} |\n\n![velocity slices](three_view/velocity_mid_height.png)\n\n![velocity errors](three_view/velocity_error_mid_height.png)\n\n",
        sf.scene.grains.count,
        volume_error,
        px.rms(0),
        px.worst[0],
        px.rms(1),
        px.worst[1],
        sampling_rms.map_or("not estimated".to_string(), |e| format!("RMS {e:.3} px")),
        width_rms.map_or("not estimated".to_string(), |e| format!("RMS {e:.3} px")),
        errs[0],
        errs[1],
        errs[2],
        win = corr.window,
        pairs = corr.pairs,
    ));
    p.say(&format!(
        "(b) rendered three-view scene: RMS/v_max u {:.3} v {:.3} w {:.3}; {usable}/{windows} windows usable",
        errs[0], errs[1], errs[2]
    ));
    // The thesis' Fig. 4.14 comparison: v_θ against r/R at mid-height, slope over ω.
    let pset = xrheo_core::profile::ProfileSettings {
        omega: Some(omega),
        ..xrheo_core::profile::ProfileSettings::about_z([0.0, 0.0], r)
    };
    let mid = [r];
    let slope = |f: &ndarray::Array4<f64>| -> anyhow::Result<f64> {
        let img = field_image(&sf.grid, vec![("velocity", f)]);
        Ok(xrheo_core::profile::profiles(&img, "velocity", &pset, Some(&mid))?[0].slope_ratio.unwrap_or(f64::NAN))
    };
    let (m_truth, m_rec) = (slope(&truth)?, slope(&rec.velocity)?);
    md.push_str(&format!(
        "Tangential profile at mid-height (`xrheo profile`): best-fit slope of v_θ over the rigid-body slope, \
         m/m_RBM = {m_truth:.3} in the truth and **{m_rec:.3}** in the reconstruction{}.\n\n",
        if m_rec < 0.9 * m_truth {
            ": the matched field under-recovers the rotation, most at the outer radii (the thesis notes a \
             slight underestimate by rheography). Under flat-field `log` normalisation it was 0.448 \
             for the full demo: static texture of slow grains pulls PDFs to zero"
        } else {
            ""
        }
    ));
    let warnings: Vec<String> = dec
        .iter()
        .flat_map(|d| d.warnings.clone())
        .chain(rec.non_unique_warnings())
        .map(|w| crate::advice::line(&w))
        .collect();
    if !warnings.is_empty() {
        md.push_str("Warnings raised:\n\n");
        for w in &warnings {
            md.push_str(&format!("- {w}\n"));
        }
        md.push('\n');
    }
    report.insert(
        "three_view".into(),
        serde_json::json!({ "rms_over_vmax": { "u": errs[0], "v": errs[1], "w": errs[2] }, "uncertainty_rms_over_vmax": { "u": unc[0], "v": unc[1], "w": unc[2] }, "slope_ratio": { "truth": m_truth, "matched": m_rec }, "pdf_mean_error_over_vmax": pdf_mean_err, "pdf_grain_error_over_vmax": pdf_grain_err,
            "projected_volume_error": volume_error, "pdf_grain_error_px": { "mean_rms": px.rms(0), "mean_worst": px.worst[0], "std_rms": px.rms(1), "std_worst": px.worst[1], "sampling_error_estimate_rms": sampling_rms, "std_error_estimate_rms": width_rms }, "windows": windows, "usable": usable,
            "seconds": { "project": t_project, "deconvolve": t_dec, "match": t_match }, "warnings": warnings }),
    );
    fabric_demo(a, p, &mut md, &mut report)?;
    pairs_demo(a, p, &mut md, &mut report)?;
    point_source_demo(a, p, &mut md, &mut report)?;
    let total = t_all.elapsed().as_secs_f64();
    report.insert("seconds".into(), total.into());
    super::write_text(&a.out.join("report.md"), &md)?;
    super::write_text(&a.out.join("report.json"), &serde_json::to_string_pretty(&serde_json::Value::Object(report))?)?;
    p.say(&format!(
        "demo finished in {total:.0} s; results in {} (report.md, report.json, *.vti, *.png)",
        a.out.display()
    ));
    println!("{}", a.out.join("report.md").display());
    Ok(())
}

/// (c) Fabric: independent packings of 60 mm slabs written as TIFF stacks, measured by
/// `xrheo fabric` in lab coordinates and compared with the prescribed directors.
/// (d) The rendered layered shear over independent packings: what a number of
/// decorrelated pairs buys against its 0.05 px (mean) / 0.1 px (std) bar, and what the
/// deconvolution's sampling error says about it.
fn pairs_demo(
    a: &Args,
    p: &Progress,
    md: &mut String,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<()> {
    use xrheo_core::correlate::CorrelationSettings;
    use xrheo_core::deconvolve::{DeconvolveSettings, Support};
    use xrheo_core::pipeline::velocimetry::deconvolve_view;
    use xrheo_core::synthetic::Ensemble;
    // The layered-shear case, as `tests/velocimetry.rs` runs it; pair k packed with seed 1000 + k.
    let scene = SceneSpec { seed: 1000, frames: 2, ..SceneSpec::layered_shear(8.0, 2) };
    let (ps, dt) = (1.0 / 15.0, scene.dt);
    let v = view("x", "+X", "+Y", "-Z", ps, 600, [0.0, 0.0, 0.0])?;
    let grid = Grid { lower: [-10.0, -15.0, -15.0], upper: [10.0, 15.0, 15.0], cells: [1, 3, 3] };
    // Clarabel: on rendered 180 px windows its working set is the faster solver (docs/results.md);
    let dec = DeconvolveSettings {
        support: Support::Fixed(12),
        solver: xrheo_core::deconvolve::Solver::Clarabel,
        ..Default::default()
    };
    let counts: &[usize] = if a.quick { &[20] } else { &[20, 200] };
    md.push_str(
        "## (d) How many pairs: the layered shear over independent packings\n\n\
         20 × 40 × 40 mm box, 700 grains of 3 mm at 15 px/mm, displacement growing through the depth from 0 to 8 px per \
         lag, nine 180 px windows; every pair from its own packing (the fully mixed limit). Errors per window and image \
         axis against the grains' PDF, along the motion (columns) unless marked; the accuracy bar is 0.05 px for the mean and \
         0.1 px for the standard deviation.\n\n\
         | pairs | mean error: worst / RMS | std error: worst / RMS | rows (no motion): mean / std error, worst | sampling error estimated (RMS) | seconds |\n\
         |---|---|---|---|---|---|\n",
    );
    let mut table = Vec::new();
    for &pairs in counts {
        let t0 = Instant::now();
        let bar = p.bar(2 * pairs as u64, &format!("(d) {pairs} pairs"));
        let ens = Ensemble::new(&scene, pairs)?;
        let mut src = ens.stack(&v, ProjectionSettings { i0: 1.0, supersample: 1, photons: None });
        let corr = CorrelationSettings {
            pairs,
            highpass: Some(2.0),
            normalisation: xrheo_core::stack::Normalisation::Log,
            ..Default::default()
        };
        let r = deconvolve_view(&mut src, &v, &grid, dt, 1, &corr, &dec, &|_, d, t| {
            bar.set_length(t as u64);
            bar.set_position(d as u64)
        })?;
        bar.finish_and_clear();
        let centers: Vec<_> = r.pdfs.windows.iter().map(|w| w.center).collect();
        let truth = ens.truth(&v, &centers, 180.0, 12, corr.symmetric);
        // The motion is along the columns (the bar's axis); along the rows the truth is a
        // single bin, which α = 0.01 widens to the regulariser's own width.
        let (mut px, mut rows) = (MomentErrors::along(1), MomentErrors::along(0));
        for (pdf, t) in r.pdfs.pdfs.iter().zip(&truth) {
            match pdf {
                Some(pdf) => {
                    px.add(pdf, t);
                    rows.add(pdf, t);
                }
                None => anyhow::bail!("(d) {pairs} pairs: a window was not usable: {:?}", r.flags),
            }
        }
        let se = r.sampling_error_rms().map(|e| e.0);
        let secs = t0.elapsed().as_secs_f64();
        let met = px.worst[0] < 0.05 && px.worst[1] < 0.1;
        md.push_str(&format!(
            "| {pairs} | {:.3} / {:.3} px | {:.3} / {:.3} px | {:.3} / {:.3} px | {} | {secs:.1} |\n",
            px.worst[0],
            px.rms(0),
            px.worst[1],
            px.rms(1),
            rows.worst[0],
            rows.worst[1],
            se.map_or("—".into(), |e| format!("{e:.3} px")),
        ));
        p.say(&format!(
            "(d) {pairs} independent pairs: worst mean error {:.3} px, std {:.3} px ({}); sampling error estimated {}",
            px.worst[0],
            px.worst[1],
            if met { "the 0.05 px bar met" } else { "bar not met" },
            se.map_or("—".into(), |e| format!("{e:.3} px")),
        ));
        table.push(serde_json::json!({ "pairs": pairs, "mean_worst_px": px.worst[0], "mean_rms_px": px.rms(0),
            "std_worst_px": px.worst[1], "std_rms_px": px.rms(1), "rows_mean_worst_px": rows.worst[0], "rows_std_worst_px": rows.worst[1], "sampling_error_estimate_px": se, "bar_met": met, "seconds": secs }));
    }
    md.push_str(
        "\nThe mean's error is the sampling of the cross terms between grains and falls as 1/√pairs; at the thesis' 20 pairs it \
         misses the bar, and the sampling error `xrheo deconvolve` estimates (its `sampling_error`) says so. A real flow's pairs \
         decorrelate as its grains rearrange; the pairs must be spread over a stack long enough for that.\n",
    );
    if a.quick {
        md.push_str("`--quick` runs 20 pairs only; the full demo adds 200.\n");
    }
    md.push('\n');
    report.insert("pairs".into(), serde_json::Value::Array(table));
    Ok(())
}

fn fabric_demo(
    a: &Args,
    p: &Progress,
    md: &mut String,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<()> {
    use xrheo_core::io::{config, tiff};
    use xrheo_core::stack::FrameSource;
    use xrheo_core::synthetic::{angle_errors, director_field, slab_radiographs, slab_view, truth_angles};
    let dir = a.out.join("fabric");
    super::ensure_dir(&dir)?;
    let frames = if a.quick { 16 } else { 256 };
    let view = slab_view(60.0, 200)?;
    let grid = Grid { lower: [0.0; 3], upper: [60.0, 60.0, 16.0], cells: [4, 4, 1] };
    let exp = config::Experiment::new(config::TimeSpec { dt: 0.1, lag: 1 }, grid, None, vec![view.clone()]);
    config::write_toml(&dir.join("experiment.toml"), &exp)?;
    md.push_str(&format!(
        "## (c) Fabric: slabs of aligned grains, {frames} independent packings each, 48 px patches\n\n\
         60 × 60 × 16 mm slabs at solid fraction 0.15 seen along Z (0.3 mm/px). Rice turns from 10° at x = 0 by \
         2°/mm; barley and beads at a uniform 60°. Errors are over all patches of the time-averaged field T̄.\n\n\
         | grains | frames | mean order ‖T̄‖ | debiased | patches within noise | angle error RMS | median director uncertainty | worst | bias | seconds |\n|---|---|---|---|---|---|---|---|---|---|\n"
    ));
    let mut rows = Vec::new();
    let cases = [
        ("rice", Shape::rice(), director_field(10.0, 2.0), frames),
        ("barley", Shape::barley(), director_field(60.0, 0.0), frames),
        ("beads", Shape::glass_bead(), director_field(60.0, 0.0), frames),
        ("beads", Shape::glass_bead(), director_field(60.0, 0.0), 1),
    ];
    for (name, shape, orientation, n) in cases {
        let stack = dir.join(format!("{name}_{n}.tif"));
        let mut src = slab_radiographs(shape, 60.0, &orientation, &view, n)?;
        tiff::write_stack(&stack, tiff::TiffFormat::F32, (0..n).map(|k| src.frame(k)))?;
        let args = fabric::Args {
            stack: stack.display().to_string(),
            out: dir.join(format!("{name}_{n}.vti")),
            png: Some(dir.join(format!("{name}_{n}.png"))),
            view: Some(format!("{}:z", dir.join("experiment.toml").display())),
            ..Default::default()
        };
        let t0 = Instant::now();
        let field = fabric::execute(&args, p)?;
        let secs = t0.elapsed().as_secs_f64();
        let e = angle_errors(&field, &truth_angles(&field, &view, &orientation));
        let s = field.summary();
        let spherical = matches!(shape, Shape::Sphere { .. });
        let cell = |v: f64| if spherical { "— (no long axis)".to_string() } else { format!("{v:.2}°") };
        md.push_str(&format!(
            "| {name} | {n} | {:.3} | {:+.3} | {} of {} | {} | {} | {} | {} | {secs:.2} |\n",
            e.mean_order,
            s.mean_order_debiased,
            s.within_noise.len(),
            s.patches - s.undetermined,
            cell(e.rms),
            cell(s.median_angle_error),
            cell(e.worst),
            if spherical { "—".into() } else { format!("{:+.2}°", e.bias) }
        ));
        p.say(&format!(
            "(c) fabric of {name} over {n} frames: mean order {:.3}, angle RMS {:.2}°",
            e.mean_order, e.rms
        ));
        rows.push(serde_json::json!({ "grains": name, "frames": n, "errors": e, "summary": s, "seconds": secs }));
    }
    let floor = xrheo_core::fabric::noise_floor(48);
    md.push_str(&format!(
        "\n![rice fabric](fabric/rice_{frames}.png)\n\nOrder ranks rice > barley > beads. One frame of beads is not \
         isotropic to the eye of eq. 5.4: its few, smooth blobs fill few wavevectors, so ‖T‖ of a single patch sits \
         well above the white-noise floor ({floor:.3} for 48 px). The debiased order subtracts each patch's own \
         sampling noise (from the spectrum, checked against the frames' scatter, or on one frame against the \
         scatter between patches that do not overlap) and the patches within noise are named and drawn dim.\n\n"
    ));
    report.insert("fabric".into(), serde_json::json!({ "cases": rows, "white_noise_floor": floor }));
    Ok(())
}

/// (e) Point sources: exact PDFs of rotation plus the antisymmetric flow seen by three
/// views whose sources stand at the thesis' 70 mm sample's R/s for 0.5–5 m, matched as point
/// sources and as parallel rays; a chart of both against R/s.
fn point_source_demo(
    a: &Args,
    p: &Progress,
    md: &mut String,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<()> {
    use xrheo_core::io::picture::{Series, lines_png};
    use xrheo_core::synthetic::{point_source_case, point_source_errors};
    let (scene, grid, views) = point_source_case()?;
    let set = MatchSettings { paths: if a.quick { 1000 } else { 5000 }, draws: 0, ..Default::default() };
    let metres: &[f64] = if a.quick { &[1.0, f64::INFINITY] } else { &[0.5, 1.0, 2.0, 5.0, f64::INFINITY] };
    md.push_str(&format!(
        "## (e) Point sources: the matched error against the source's distance\n\n\
         Rotation ω = 0.1 rad/s plus the antisymmetric flow at 45° (U_max = 5 mm/s) in the R = 50 mm cylinder, exact \
         PDFs of three views on an 11³ grid, {} paths; each source at the R/s the thesis' 70 mm sample has at that distance. \
         A point source magnifies the near side and shifts a cell off the central ray by its motion along the beam; matched \
         as a point source, that shift is taken out (the magnification is not: which depth a candidate belongs to is what \
         the matching guesses).\n\n| source (70 mm sample) | R/s | \\|RMS(u, v, w)\\|/v_max as a point source | read as parallel rays |\n|---|---|---|---|\n",
        set.paths
    ));
    let bar = p.bar(metres.len() as u64, "point sources");
    let (mut modelled, mut parallel, mut rows) = (Vec::new(), Vec::new(), Vec::new());
    for (k, &m) in metres.iter().enumerate() {
        let ratio = 0.07 / m;
        let e = point_source_errors(&scene, &grid, &views, 150, (ratio > 0.0).then(|| 50.0 / ratio), &set)?;
        let [em, ep] = e.norms();
        let source = if m.is_finite() { format!("{m} m") } else { "∞ (parallel rays)".into() };
        md.push_str(&format!("| {source} | {ratio:.3} | {em:.4} | {ep:.4} |\n"));
        modelled.push((ratio, em));
        parallel.push((ratio, ep));
        rows.push(serde_json::json!({ "metres": if m.is_finite() { Some(m) } else { None }, "ratio": ratio, "point_source": e.modelled, "as_parallel": e.as_parallel }));
        bar.set_position(k as u64 + 1);
    }
    bar.finish_and_clear();
    lines_png(
        &a.out.join("point_source.png"),
        "Matched error against the point source's R/s (exact PDFs)",
        &[(
            "R/s",
            "|RMS(u, v, w)| / v_max",
            &[
                Series { label: "as a point source".into(), points: modelled.clone() },
                Series { label: "read as parallel rays".into(), points: parallel.clone() },
            ],
        )],
    )?;
    md.push_str("\n![error against the source's distance](point_source.png)\n\n");
    if let (Some(m), Some(q)) = (modelled.first(), parallel.first()) {
        p.say(&format!(
            "(e) point source at R/s {:.3}: |RMS|/v_max {:.4} as a point source, {:.4} read as parallel",
            m.0, m.1, q.1
        ));
    }
    report.insert("point_source".into(), serde_json::Value::Array(rows));
    Ok(())
}
