//! `xrheo deconvolve`: stacks → displacement PDFs per window (`pdfs.h5` + `<view>.vti`).

use super::choice::{NormalisationArg, PixelNoiseArg, SolverArg, Switch};
use crate::progress::Progress;
use std::path::{Path, PathBuf};
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::{DeconvolveSettings, Support};
use xrheo_core::field::{DataArray, ImageData};
use xrheo_core::io::{self, StackLocation, config};
use xrheo_core::pipeline::velocimetry::{Stage, ViewDeconvolution, deconvolve_view};

/// Arguments of `xrheo deconvolve`.
#[derive(clap::Args)]
pub struct Args {
    /// Experiment file (TOML).
    #[arg(long)]
    pub experiment: PathBuf,
    /// Output PDFs file (HDF5); `<view>.vti` files are written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Window side in pixels.
    #[arg(long)]
    pub window: Option<usize>,
    /// Frame pairs averaged.
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Frames between the images of a pair.
    #[arg(long)]
    pub lag: Option<usize>,
    /// Largest shift S of the correlations (pixels).
    #[arg(long)]
    pub max_shift: Option<usize>,
    /// Regularisation α of eq. 3.12.
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Solver.
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// PDF support half-width in pixels, or `auto`.
    #[arg(long)]
    pub support: Option<Support>,
    /// High-pass σ in pixels applied to A and C, or `off`.
    #[arg(long)]
    pub highpass: Option<String>,
    /// Pixel-noise spike at zero shift of A: remove (default) or keep.
    #[arg(long, value_enum)]
    pub pixel_noise: Option<PixelNoiseArg>,
    /// Each pair also time-reversed (window on the second frame), flipped and added: on
    /// (default) or off (the thesis' one-way eqs. 4.6/4.7).
    #[arg(long, value_enum)]
    pub symmetric: Option<Switch>,
    /// Sampling error of each window's mean from the two halves of the pairs: on (default;
    /// the deconvolution solves each window twice more) or off.
    #[arg(long, value_enum)]
    pub sampling_error: Option<Switch>,
    /// Normalisation: mean-intensity (thesis), mean-log, or log (flat-fielded stacks).
    #[arg(long, value_enum)]
    pub normalisation: Option<NormalisationArg>,
    /// Only these views (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    pub views: Option<Vec<String>>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Working settings from the file and the flags (flags win).
pub fn settings(
    a: &Args,
    exp: &config::Experiment,
) -> anyhow::Result<(CorrelationSettings, DeconvolveSettings, usize)> {
    let mut c = exp.correlation.unwrap_or_default();
    let mut d = exp.deconvolution.unwrap_or_default();
    if let Some(w) = a.window {
        c.window = w;
    }
    if let Some(p) = a.pairs {
        c.pairs = p;
    }
    if a.max_shift.is_some() {
        c.max_shift = a.max_shift;
    }
    if let Some(h) = &a.highpass {
        c.highpass = if h == "off" {
            None
        } else {
            Some(h.parse().map_err(|_| super::UsageError(format!("--highpass `{h}`: expected σ in pixels or `off`")))?)
        };
    }
    if let Some(n) = a.pixel_noise {
        c.pixel_noise = n.into();
    }
    if let Some(n) = a.symmetric {
        c.symmetric = n.into();
    }
    if let Some(n) = a.sampling_error {
        c.sampling_error = n.into();
    }
    if let Some(n) = a.normalisation {
        c.normalisation = n.into();
    }
    if let Some(al) = a.alpha {
        d.alpha = al;
    }
    if let Some(s) = a.solver {
        d.solver = s.into();
    }
    if let Some(s) = a.support {
        d.support = s;
    }
    c.validate()?;
    d.validate()?;
    Ok((c, d, a.lag.unwrap_or(exp.time.lag)))
}

/// The per-view `.vti`: the window grid as a plane in lab coordinates.
pub fn view_image(exp: &config::Experiment, vd: &ViewDeconvolution) -> ImageData {
    let v = &vd.pdfs.view;
    let g = &exp.grid;
    let sp = g.spacing();
    let (ca, ra) = (v.columns.axis().map_or(0, |a| a.index()), v.rows.axis().map_or(1, |a| a.index()));
    let ba = 3 - ca - ra;
    let mut dims = g.cells;
    dims[ba] = 1;
    let mut origin = std::array::from_fn(|a| g.lower[a] + 0.5 * sp[a]);
    origin[ba] = 0.5 * (g.lower[ba] + g.upper[ba]);
    let lookup: std::collections::HashMap<[usize; 2], usize> =
        vd.pdfs.windows.iter().enumerate().map(|(i, w)| (w.index, i)).collect();
    let (mut mean, mut std, mut quality, mut noise) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut sampling = Vec::new();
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
                let se = w.zip(pdf).and_then(|(w, p)| vd.sampling_error[w].map(|e| p.velocity_spread(e)));
                sampling.extend(se.unwrap_or([f64::NAN; 3]));
                noise.push(w.map_or(f64::NAN, |w| vd.pixel_noise[w]));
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
        ],
    }
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    execute(a, p).map(|_| ())
}

/// Runs the command and returns the experiment and the deconvolved views.
pub fn execute(a: &Args, p: &Progress) -> anyhow::Result<(config::Experiment, Vec<ViewDeconvolution>)> {
    let exp = config::read_experiment(&a.experiment)?;
    let (corr, dec, lag) = settings(a, &exp)?;
    let base = a.experiment.parent().unwrap_or(Path::new(".")).to_path_buf();
    let names: Vec<String> = a.views.clone().unwrap_or_else(|| exp.views.iter().map(|v| v.name.clone()).collect());
    let mut done = Vec::new();
    let mut summary = Vec::new();
    for name in &names {
        let view = exp.view(name)?;
        let spec = view
            .stack
            .as_deref()
            .ok_or_else(|| xrheo_core::Error::file(&a.experiment, format!("view `{name}` has no `stack`")))?;
        let mut src = io::open_stack(&StackLocation::parse(spec, &base))?;
        let bars = [
            p.bar(src.len() as u64, &format!("{name}: mean")),
            p.bar(corr.pairs as u64, &format!("{name}: pairs")),
            p.bar(1, &format!("{name}: windows")),
        ];
        let cb = |stage: Stage, d: usize, t: usize| {
            let b = &bars[stage as usize];
            b.set_length(t as u64);
            b.set_position(d as u64);
        };
        let vd = deconvolve_view(src.as_mut(), view, &exp.grid, exp.time.dt, lag, &corr, &dec, &cb)?;
        bars.iter().for_each(|b| b.finish_and_clear());
        for w in &vd.warnings {
            eprintln!("warning: {w}");
        }
        let usable = vd.pdfs.pdfs.iter().filter(|p| p.is_some()).count();
        let noise =
            vd.median_pixel_noise().map_or(String::new(), |n| format!(", pixel noise {:.1} % of A(0)", 100.0 * n));
        let sampling = vd
            .sampling_error_rms()
            .map_or(String::new(), |(e, _)| format!(", means ±{e:.3} px per lag (sampling, RMS)"));
        p.say(&format!(
            "view {name}: {usable}/{} windows usable{noise}{sampling} ({:.1} s mean, {:.1} s correlate, {:.1} s deconvolve)",
            vd.pdfs.windows.len(),
            vd.seconds[0],
            vd.seconds[1],
            vd.seconds[2]
        ));
        summary.push(serde_json::json!({
            "view": name, "windows": vd.pdfs.windows.len(), "usable": usable,
            "excluded": vd.flags.iter().filter(|f| f.is_some()).count(),
            "edge_warnings": vd.edge.iter().filter(|e| **e).count(),
            "edge_tail_warnings": vd.edge_tail.iter().filter(|e| **e).count(),
            "pixel_noise_median": vd.median_pixel_noise(),
            "sampling_error_px_rms": vd.sampling_error_rms().map(|e| e.0),
            "seconds": { "mean": vd.seconds[0], "correlate": vd.seconds[1], "deconvolve": vd.seconds[2] },
            "warnings": vd.warnings,
        }));
        done.push(vd);
    }
    io::pdfs::write_pdfs(&a.out, &exp, &done)?;
    let dir = a.out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    for vd in &done {
        io::vtk::write_vti(&dir.join(format!("{}.vti", vd.pdfs.view.name)), &view_image(&exp, vd))?;
    }
    p.say(&format!("wrote {} and {} view field(s)", a.out.display(), done.len()));
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "command": "deconvolve", "correlation": corr, "deconvolution": dec, "lag": lag, "views": summary })
        );
    }
    Ok((exp, done))
}
