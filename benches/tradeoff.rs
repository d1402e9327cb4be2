//! `cargo bench --bench tradeoff`: speed against accuracy for each stage's cost knob, on
//! synthetic scenes with known truth, time and error measured in the same run. Writes
//! `docs/tradeoff.csv` and one SVG chart per knob (`docs/tradeoff_<knob>.svg`); names of
//! charts after `--` run those alone and replace their rows of the CSV.
//!
//! Knobs: projection supersampling; correlation frame pairs and window size;
//! deconvolution solver × α, α fixed or cross-validated on noisy blocks, support, and the one-point model against the full PDF; matching paths, best-k and the estimator (statistic, window means, their move to the cells' centres; on the ch. 3 flow and a rigid rotation); fabric patch size; and the matched error against a point source's distance (`docs/tradeoff_source.png`). Times are medians of repeats on this machine (2 cores); compare ratios within
//! one run.

mod common;
#[path = "../tests/common/mod.rs"]
mod scenes;

use common::{qp_case, rigid_case};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use std::time::Instant;
use xrheo_core::deconvolve::{
    Block, DeconvolveSettings, Model, Solver, Support, deconvolve, with_cross_validated_alpha,
};
use xrheo_core::geom::{Grid, View};
use xrheo_core::io::picture::{Series, TradePoint, lines_png, tradeoff_svg};
use xrheo_core::matching::MatchSettings;
use xrheo_core::particle::Particle;
use xrheo_core::project::{ProjectionSettings, attenuation};
use xrheo_core::rheography::reconstruct;
use xrheo_core::synthetic::exact_view_pdfs;
use xrheo_core::synthetic::{SceneSpec, point_source_errors, truth_field};

fn median_time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut ts = Vec::new();
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        last = Some(f());
        ts.push(t0.elapsed().as_secs_f64());
    }
    ts.sort_by(f64::total_cmp);
    (ts[ts.len() / 2], last.unwrap())
}

fn view(beam: &str, cols: &str, rows: &str, ps: f64, n: usize, origin: [f64; 2]) -> View {
    View {
        name: "v".into(),
        stack: None,
        beam: beam.parse().unwrap(),
        columns: cols.parse().unwrap(),
        rows: rows.parse().unwrap(),
        pixel_size: ps,
        source_distance: None,
        detector_distance: None,
        centre: None,
        origin,
        size: [n, n],
    }
}

/// Relative volume error of 300 spheres (r 3–8 px) at random sub-pixel positions.
fn projection(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let v = view("+X", "+Y", "-Z", 1.0, 400, [0.0, 399.0]);
    let ps: Vec<Particle> = (0..300)
        .map(|_| {
            Particle::sphere(
                [0.0, rng.random_range(20.0..380.0), rng.random_range(20.0..380.0)],
                rng.random_range(3.0..8.0),
                1.0,
            )
        })
        .collect();
    let exact: f64 = ps.iter().map(|p| p.shape.volume()).sum();
    [1usize, 2, 4, 8]
        .into_iter()
        .map(|k| {
            let set = ProjectionSettings { i0: 1.0, supersample: k, photons: None };
            let (t, a) = median_time(5, || attenuation(&ps, &v, &set).unwrap());
            let e = ((a.sum() - exact) / exact).abs();
            rows.push(format!("projection,supersample,{k},{t:.6},{e:.3e}"));
            TradePoint { seconds: t, error: e, label: format!("k={k}") }
        })
        .collect()
}

/// L1 error of the recovered PDF on an exact C = A * f (41² support, 17² kernel).
fn deconvolution(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let (k, m) = (8usize, 20usize);
    let (a, c, f) = qp_case();
    let mut out = Vec::new();
    for solver in [Solver::Fast, Solver::Clarabel] {
        for alpha in [1e-4, 1e-3, 1e-2, 1e-1] {
            let set =
                DeconvolveSettings { solver, alpha, support: Support::Fixed(m), kernel: Some(k), ..Default::default() };
            let (t, d) = median_time(3, || deconvolve(a.view(), c.view(), &set).unwrap());
            let l1: f64 = (&d.f - &f).iter().map(|x| x.abs()).sum();
            rows.push(format!("deconvolution,{solver:?} alpha,{alpha},{t:.6},{l1:.4}"));
            out.push(TradePoint {
                seconds: t,
                error: l1,
                label: format!("{} α={alpha}", if solver == Solver::Fast { "fast" } else { "QP" }),
            });
        }
    }
    out
}

/// The same case with eight blocks of C, each with its own white noise (0.3, 1 and 3 % of
/// A(0)), C their mean: the PDF at fixed α (the default solver) and at the α that two-fold
/// cross-validation over the blocks picks ([`with_cross_validated_alpha`]), its
/// time all of its solves'. L1 error of f.
fn alpha(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let (a, c0, f) = qp_case();
    let base = DeconvolveSettings { support: Support::Fixed(20), kernel: Some(8), ..Default::default() };
    let mut out = Vec::new();
    for noise in [0.003, 0.01, 0.03] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let blocks: Vec<ndarray::Array2<f64>> =
            (0..8).map(|_| c0.mapv(|v| v + noise * (rng.random::<f64>() - 0.5) * 12f64.sqrt())).collect();
        let c = blocks.iter().fold(ndarray::Array2::zeros(c0.dim()), |s, b| s + b) / 8.0;
        let l1 = |g: &ndarray::Array2<f64>| (g - &f).iter().map(|x| x.abs()).sum::<f64>();
        let pct = noise * 100.0;
        for alpha in [1e-3, 1e-2, 1e-1, 1.0] {
            let set = DeconvolveSettings { alpha, ..base };
            let (t, d) = median_time(3, || deconvolve(a.view(), c.view(), &set).unwrap());
            rows.push(format!("deconvolution,alpha fixed noise {pct}%,{alpha},{t:.6},{:.4}", l1(&d.f)));
            out.push(TradePoint { seconds: t, error: l1(&d.f), label: format!("α={alpha} {pct}%") });
        }
        let views: Vec<Block> = blocks.iter().map(|b| (a.view(), b.view(), 1)).collect();
        let (t, d) = median_time(3, || {
            let full = deconvolve(a.view(), c.view(), &base).unwrap();
            with_cross_validated_alpha(a.view(), c.view(), &views, &full, &base).unwrap()
        });
        let chosen = d.alpha;
        rows.push(format!("deconvolution,alpha cross-validated noise {pct}%,{chosen},{t:.6},{:.4}", l1(&d.f)));
        out.push(TradePoint { seconds: t, error: l1(&d.f), label: format!("CV (α={chosen}) {pct}%") });
    }
    out
}

/// A rigid window (`C = A * δ(d)` plus white noise of 0, 1 and 3 % of A(0), three seeds and
/// displacements each) by the one-point model, the Gaussian and the full PDF with either solver: the
/// RMS error of the mean displacement against d, pixels.
fn model(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let cases: Vec<[f64; 2]> = vec![[3.3, -2.6], [-1.45, 0.8], [0.2, 4.7]];
    let mut out = Vec::new();
    for noise in [0.0, 0.01, 0.03] {
        for (name, model, solver) in [
            ("rigid", Model::Rigid, Solver::Fast),
            ("Gaussian", Model::Gaussian, Solver::Fast),
            ("fast", Model::Full, Solver::Fast),
            ("QP", Model::Full, Solver::Clarabel),
        ] {
            let set =
                DeconvolveSettings { solver, model, support: Support::Fixed(8), kernel: Some(8), ..Default::default() };
            let (mut t, mut e2) = (0.0, 0.0);
            for (seed, d) in cases.iter().enumerate() {
                let (a, c) = rigid_case(*d, noise, seed as u64 + 1);
                let (ti, r) = median_time(3, || deconvolve(a.view(), c.view(), &set).unwrap());
                let mean: [f64; 2] = std::array::from_fn(|k| {
                    r.f.indexed_iter().map(|(ij, v)| ([ij.0, ij.1][k] as f64 - r.support[k] as f64) * v).sum::<f64>()
                });
                t += ti / cases.len() as f64;
                e2 += ((mean[0] - d[0]).powi(2) + (mean[1] - d[1]).powi(2)) / cases.len() as f64;
            }
            let e = e2.sqrt();
            rows.push(format!("deconvolution,model {name} noise,{noise},{t:.6},{e:.4}"));
            out.push(TradePoint { seconds: t, error: e, label: format!("{name} {}%", noise * 100.0) });
        }
    }
    out
}

/// The same case against the PDF support half-width M (fast solver, α = 0.01): the truth
/// reaches ~12 px from the centre, so small supports cut it off (L1 over the 41² truth,
/// the estimate embedded at its centre).
fn support(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let (a, c, f) = qp_case();
    let m0 = f.nrows() / 2;
    [6usize, 10, 14, 20]
        .into_iter()
        .map(|m| {
            let set = DeconvolveSettings {
                solver: Solver::Fast,
                support: Support::Fixed(m),
                kernel: Some(8),
                ..Default::default()
            };
            let (t, d) = median_time(3, || deconvolve(a.view(), c.view(), &set).unwrap());
            let mut full = ndarray::Array2::<f64>::zeros(f.dim());
            full.slice_mut(ndarray::s![m0 - m..=m0 + m, m0 - m..=m0 + m]).assign(&d.f);
            let l1: f64 = (&full - &f).iter().map(|x| x.abs()).sum();
            rows.push(format!("deconvolution,support,{m},{t:.6},{l1:.4}"));
            TradePoint { seconds: t, error: l1, label: format!("M = {m}") }
        })
        .collect()
}

/// RMS(w)/U_max of the chapter-3 flow at 45° (exact PDFs, 15³ grid) for each matching
/// setting, labelled `label(setting)` and recorded as knob `knob`.
fn matching_sweep(
    rows: &mut Vec<String>,
    knob: &str,
    sets: &[MatchSettings],
    value: impl Fn(&MatchSettings) -> String,
) -> Vec<TradePoint> {
    let scene = SceneSpec::chapter3(45.0, 10.0);
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [15, 15, 15] };
    let mask = scene.container.mask();
    let (vx, vy) =
        (view("+X", "+Y", "-Z", 0.0667, 1500, [-50.0, 100.0]), view("+Y", "-X", "-Z", 0.0667, 1500, [50.0, 100.0]));
    let views =
        [exact_view_pdfs(&scene, &vx, &grid, 180, 1).unwrap(), exact_view_pdfs(&scene, &vy, &grid, 180, 1).unwrap()];
    let truth = truth_field(&scene, &grid, Some(&mask));
    sets.iter()
        .map(|set| {
            let (t, rec) = median_time(3, || reconstruct(&grid, Some(&mask), &views, set, &|_, _| {}).unwrap());
            let (e, _) = xrheo_core::field::rms_difference(&rec.velocity, &truth, 2);
            let v = value(set);
            rows.push(format!("matching,{knob},{v},{t:.6},{:.4}", e / 10.0));
            TradePoint { seconds: t, error: e / 10.0, label: format!("{knob} {v}") }
        })
        .collect()
}

/// Against the number of random paths (best 50).
fn matching(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let sets: Vec<MatchSettings> = [100usize, 300, 1000, 3000, 10000, 20000]
        .iter()
        .map(|&paths| MatchSettings { paths, best: 50.min(paths), ..Default::default() })
        .collect();
    matching_sweep(rows, "paths", &sets, |s| s.paths.to_string())
}

/// Against the number of best paths averaged (3000 paths).
fn best_k(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let sets: Vec<MatchSettings> = [1usize, 10, 50, 200, 1000]
        .iter()
        .map(|&best| MatchSettings { paths: 3000, best, ..Default::default() })
        .collect();
    matching_sweep(rows, "best", &sets, |s| s.best.to_string())
}

/// The estimators compared: what a cell takes over the best paths, with the window means
/// not kept, kept where they are, and kept after their move to the cells' centres
/// (3000 paths, best 50).
fn estimators() -> Vec<MatchSettings> {
    use xrheo_core::matching::PathStatistic;
    [PathStatistic::Mean, PathStatistic::Median, PathStatistic::Best]
        .into_iter()
        .flat_map(|statistic| {
            [(false, false), (true, false), (true, true)].map(|(window_means, footprint)| MatchSettings {
                paths: 3000,
                statistic,
                window_means,
                footprint,
                ..Default::default()
            })
        })
        .collect()
}

fn estimator_label(s: &MatchSettings) -> String {
    let means = match (s.window_means, s.footprint) {
        (false, _) => "",
        (true, false) => " + window means",
        (true, true) => " + means at cells",
    };
    format!("{:?}{means}", s.statistic).to_lowercase()
}

/// The ch. 3 flow at 45° against the estimator.
fn estimator(rows: &mut Vec<String>) -> Vec<TradePoint> {
    matching_sweep(rows, "estimator", &estimators(), estimator_label)
}

/// A rigid rotation (ω = 0.2, 50 mm cylinder, three views of 120 px windows on 15³, exact
/// PDFs) against the estimator: RMS(u, v) over v_max = ωR.
fn estimator_rotation(rows: &mut Vec<String>) -> Vec<TradePoint> {
    let omega = 0.2;
    let mut scene = SceneSpec::chapter3(0.0, 0.0);
    scene.flows = vec![xrheo_core::synthetic::Flow::Rotation { omega, center: [0.0, 0.0] }];
    let grid = Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [15, 15, 15] };
    let mask = scene.container.mask();
    let views: Vec<_> = [("x", "+X", "+Y", "-Z"), ("y", "+Y", "-X", "-Z"), ("z", "-Z", "+X", "+Y")]
        .into_iter()
        .map(|(n, b, c, r)| {
            let v = View::centred(n, b, c, r, 0.1, 1000, [0.0, 0.0, 50.0]).unwrap();
            exact_view_pdfs(&scene, &v, &grid, 120, 1).unwrap()
        })
        .collect();
    let truth = truth_field(&scene, &grid, Some(&mask));
    let vmax = omega * 50.0;
    estimators()
        .iter()
        .map(|set| {
            let (t, rec) = median_time(3, || reconstruct(&grid, Some(&mask), &views, set, &|_, _| {}).unwrap());
            let ((eu, _), (ev, _)) = (
                xrheo_core::field::rms_difference(&rec.velocity, &truth, 0),
                xrheo_core::field::rms_difference(&rec.velocity, &truth, 1),
            );
            let e = ((eu * eu + ev * ev) / 2.0).sqrt() / vmax;
            let v = estimator_label(set);
            rows.push(format!("matching,estimator rotation,{v},{t:.6},{e:.4}"));
            TradePoint { seconds: t, error: e, label: v }
        })
        .collect()
}

/// RMS director-angle error (degrees) of rice turning 2°/mm against the patch size, T̄ over
/// 16 independent packings of a 60 mm slab (200² px); time per frame.
fn fabric(rows: &mut Vec<String>) -> Vec<TradePoint> {
    use xrheo_core::fabric::{FabricSettings, fabric_stack};
    use xrheo_core::synthetic::{angle_errors, director_field, slab_radiographs, slab_view, truth_angles};
    let o = director_field(10.0, 2.0);
    let view = slab_view(60.0, 200).unwrap();
    let mut src = slab_radiographs(xrheo_core::particle::Shape::rice(), 60.0, &o, &view, 16).unwrap();
    [16usize, 24, 32, 48, 64, 96]
        .into_iter()
        .map(|patch| {
            let set = FabricSettings { patch, overlap: 0.5 };
            let (t, f) = median_time(5, || fabric_stack(&mut src, &set, None, false, &|_, _| {}).unwrap());
            let e = angle_errors(&f, &truth_angles(&f, &view, &o));
            let t = t / 16.0;
            rows.push(format!("fabric,patch,{patch},{t:.6},{:.4}", e.rms));
            TradePoint { seconds: t, error: e.rms, label: format!("{patch} px") }
        })
        .collect()
}

/// RMS error (px) of the per-window mean displacement of the rendered layered shear (the layered shear,
/// 8 px per lag at the back) against the exact PDF, against the frame pairs averaged; time
/// of the correlation stage alone (the knob's cost) for the view's 9 windows, one run each.
fn correlation(rows: &mut Vec<String>, knob: &str) -> Vec<TradePoint> {
    use xrheo_core::correlate::CorrelationSettings;
    use xrheo_core::pipeline::velocimetry::deconvolve_view;
    let (scene, v, grid) = scenes::layered_shear(8.0, 81);
    let mut st = scenes::render(&scene, &v);
    let dec = DeconvolveSettings { support: Support::Fixed(12), ..Default::default() };
    let values: &[usize] = if knob == "pairs" { &[1, 2, 5, 10, 20, 40] } else { &[120, 150, 180, 240] };
    values
        .iter()
        .map(|&value| {
            let (pairs, window) = if knob == "pairs" { (value, 180) } else { (20, value) };
            let corr = CorrelationSettings {
                pairs,
                window,
                highpass: Some(2.0),
                normalisation: xrheo_core::stack::Normalisation::Log,
                ..Default::default()
            };
            let r = deconvolve_view(&mut st, &v, &grid, scene.dt, 1, &corr, &dec, &|_, _, _| {}).unwrap();
            let t = r.seconds[1];
            let (mut sq, mut n) = (0.0, 0);
            for (w, pdf) in r.pdfs.windows.iter().zip(&r.pdfs.pdfs) {
                let Some(pdf) = pdf else { continue };
                let exact = xrheo_core::synthetic::exact_pdf(&scene, &v, w.center, window as f64, 12, scene.dt);
                let ep = xrheo_core::pdf::Pdf { f: exact, ..pdf.clone() };
                let (m, e) = (pdf.moments_px(), ep.moments_px());
                sq += (m[0].0 - e[0].0).powi(2) + (m[1].0 - e[1].0).powi(2);
                n += 1;
            }
            let err = (sq / n.max(1) as f64).sqrt();
            rows.push(format!("correlation,{knob},{value},{t:.6},{err:.4}"));
            TradePoint { seconds: t, error: err, label: format!("{value} {knob} ({n}/9)") }
        })
        .collect()
}

/// The matched error against a point source's distance, as a point source and read as
/// parallel rays: rotation plus the antisymmetric flow in the 50 mm cylinder from exact
/// PDFs (11³, three views), the source at R/s of the thesis' 70 mm sample 0.5, 1, 2 and 5 m
/// from it, and parallel rays. Returns the chart's two series.
fn point_source(rows: &mut Vec<String>) -> Vec<Series> {
    let (scene, grid, views) = xrheo_core::synthetic::point_source_case().unwrap();
    let set = MatchSettings { draws: 0, ..Default::default() };
    let (mut modelled, mut parallel) = (Vec::new(), Vec::new());
    for metres in [0.5, 1.0, 2.0, 5.0, f64::INFINITY] {
        let ratio = 0.07 / metres;
        let source = (ratio > 0.0).then(|| 50.0 / ratio);
        let e = point_source_errors(&scene, &grid, &views, 150, source, &set).unwrap();
        let [m, p] = e.norms();
        rows.push(format!("matching,source {metres} m (point source),{ratio:.4},{:.6},{m:.4}", e.seconds[0]));
        rows.push(format!("matching,source {metres} m (read as parallel),{ratio:.4},{:.6},{p:.4}", e.seconds[1]));
        println!(
            "point source R/s {ratio:.4} ({metres} m): |RMS|/v_max {m:.4} as a point source, {p:.4} read as parallel"
        );
        modelled.push((ratio, m));
        parallel.push((ratio, p));
    }
    vec![
        Series { label: "point source (motion along the beam taken out)".into(), points: modelled },
        Series { label: "read as parallel rays".into(), points: parallel },
    ]
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs it too: keep that quick.
    if std::env::args().any(|a| a == "--test") {
        return;
    }
    // Names after the flags run those charts only, and their CSV rows replace the file's
    // rows of the same stage and knob (`cargo bench --bench tradeoff -- alpha model`).
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    std::fs::create_dir_all(&docs).unwrap();
    type Knob = fn(&mut Vec<String>) -> Vec<TradePoint>;
    let charts: [(&str, &str, &str, Knob); 12] = [
        ("projection", "Projection: supersampling k×k", "relative sphere-volume error", projection),
        ("deconvolution", "Deconvolution: solver and α (41² support)", "L1 error of f", deconvolution),
        (
            "alpha",
            "Deconvolution: α fixed or cross-validated per window (41² support, 8 blocks of noisy C)",
            "L1 error of f",
            alpha,
        ),
        ("matching", "Matching: random paths (ch. 3 flow at 45°, 15³)", "RMS(w) / U_max", matching),
        (
            "correlation",
            "Correlation: frame pairs averaged (layered shear, 9 windows)",
            "RMS mean-displacement error (px)",
            |rows| correlation(rows, "pairs"),
        ),
        (
            "window",
            "Correlation: window size in px (layered shear, 20 pairs)",
            "RMS mean-displacement error (px)",
            |rows| correlation(rows, "px"),
        ),
        ("support", "Deconvolution: PDF support half-width (fast, α = 0.01)", "L1 error of f", support),
        (
            "model",
            "Deconvolution: one-point and Gaussian models against the full PDF (rigid window, noise on C)",
            "RMS mean-displacement error (px)",
            model,
        ),
        ("best", "Matching: best paths averaged (3000 paths, ch. 3 at 45°)", "RMS(w) / U_max", best_k),
        (
            "estimator",
            "Matching: a cell's statistic over the best paths, window means kept or not, at their cells (3000 paths, ch. 3 at 45°)",
            "RMS(w) / U_max",
            estimator,
        ),
        (
            "estimator_rotation",
            "Matching: the estimator on a rigid rotation (three views, exact PDFs, 15³)",
            "RMS(u, v) / v_max",
            estimator_rotation,
        ),
        ("fabric", "Fabric: patch size (rice, director turning 2°/mm, 16 frames)", "RMS angle error (°)", fabric),
    ];
    if let Some(bad) = only.iter().find(|n| *n != "source" && !charts.iter().any(|c| c.0 == n.as_str())) {
        eprintln!("no chart `{bad}`: expected source or one of {:?}", charts.map(|c| c.0));
        std::process::exit(2);
    }
    let wanted = |name: &str| only.is_empty() || only.iter().any(|n| n == name);
    let mut rows = Vec::new();
    if wanted("source") {
        lines_png(
            &docs.join("tradeoff_source.png"),
            "Matched error against the point source's R/s (exact PDFs, 11³)",
            &[(
                "R/s (70 mm sample: 5, 2, 1, 0.5 m from the source)",
                "|RMS(u, v, w)| / v_max",
                &point_source(&mut rows),
            )],
        )
        .unwrap();
    }
    for (name, title, ylabel, knob) in charts.iter().filter(|c| wanted(c.0)) {
        let pts = knob(&mut rows);
        tradeoff_svg(&docs.join(format!("tradeoff_{name}.svg")), title, ylabel, &pts).unwrap();
        for p in &pts {
            println!("{name:>13} {:>14}: {:>10.4} s  error {:.4e}", p.label, p.seconds, p.error);
        }
    }
    let csv = docs.join("tradeoff.csv");
    let header = "stage,knob,value,seconds,error".to_string();
    let key = |r: &str| r.splitn(3, ',').take(2).collect::<Vec<_>>().join(",");
    let kept: Vec<String> = if only.is_empty() {
        Vec::new()
    } else {
        let new: Vec<String> = rows.iter().map(|r| key(r)).collect();
        std::fs::read_to_string(&csv)
            .unwrap_or_default()
            .lines()
            .skip(1)
            .filter(|r| !new.contains(&key(r)))
            .map(str::to_string)
            .collect()
    };
    let all: Vec<String> = std::iter::once(header).chain(kept).chain(rows).collect();
    std::fs::write(&csv, all.join("\n") + "\n").unwrap();
    println!("wrote docs/tradeoff.csv and the charts' docs/tradeoff_*.svg");
}
