//! `xrheo deconvolve`: stacks → displacement PDFs per window (`pdfs.h5` + `<view>.vti`).

use super::choice::{AlphaRuleArg, ModelArg, NormalisationArg, PixelNoiseArg, SolverArg, Switch};
use crate::progress::Progress;
use std::path::{Path, PathBuf};
use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::{DeconvolveSettings, Support};
use xrheo_core::io::{self, StackLocation, config};
use xrheo_core::pipeline::table::ViewTable;
use xrheo_core::pipeline::velocimetry::{Stage, ViewDeconvolution, deconvolve_shard};
use xrheo_core::stack::{AUTO_MEAN_KEEPS, Normalisation, NormalisationChoice};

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
    /// How α is set per window: fixed (default: `--alpha` for all) or cross-validated (each
    /// window's own, from 10⁻⁵ to 10, by two-fold cross-validation over blocks of its pairs;
    /// about fifteen solves a window).
    #[arg(long, value_enum)]
    pub alpha_rule: Option<AlphaRuleArg>,
    /// Solver: auto (default: Clarabel where its working set certifies, the fast solver
    /// where it does not), clarabel or fast.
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
    /// Sampling error of each window's mean, from the fit's residual and from blocks of the
    /// pairs: on (default; no second solve, a few conjugate-gradient solves a window) or off.
    #[arg(long, value_enum)]
    pub sampling_error: Option<Switch>,
    /// Normalisation: auto (default: chosen per view from the data), mean-intensity
    /// (thesis), mean-log, or log (flat-fielded stacks).
    #[arg(long, value_enum)]
    pub normalisation: Option<NormalisationArg>,
    /// PDF model: auto (default: the rigid one-point model for a single pair, the full PDF
    /// otherwise), full, or rigid.
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Only these views (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    pub views: Option<Vec<String>>,
    /// One shard of the run, `K/N` (K from 1 to N): the K-th of N equal runs of each view's
    /// windows, for a cluster's job array. The output holds those windows only (no
    /// `<view>.vti`); `xrheo merge` joins the shards into the file `xrheo match` reads.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `K/N` with 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}`: expected K/N with 1 <= K <= N, e.g. 2/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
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
    if let Some(r) = a.alpha_rule {
        d.alpha_rule = r.into();
    }
    if let Some(s) = a.solver {
        d.solver = s.into();
    }
    if let Some(s) = a.support {
        d.support = s;
    }
    if let Some(m) = a.model {
        d.model = m.into();
    }
    c.validate()?;
    d.validate()?;
    Ok((c, d, a.lag.unwrap_or(exp.time.lag)))
}

/// The normalisation a view was given, in words.
fn describe(n: &NormalisationChoice, mean_windows: usize) -> String {
    let word =
        |n: Normalisation| serde_json::to_value(n).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
    let Some(total) = n.mean_keeps else { return format!("normalisation {}", word(n.used)) };
    let mut why = format!(
        "over {} frames the temporal mean keeps {:.1} % of a frame's high-passed power; it is used at most {:.0} %",
        n.frames,
        100.0 * total,
        100.0 * AUTO_MEAN_KEEPS
    );
    if let (Some(moving), Some(still)) = (n.moving_kept, n.still) {
        why += &format!(
            "; of the moving texture it keeps {:.1} %, and {:.2} % of a frame stays still",
            100.0 * moving,
            100.0 * still
        );
    }
    if n.tried_log {
        why += &format!(
            "; so log was tried, and {mean_windows} of the windows, whose texture stays still under it, are divided by the mean"
        );
    }
    format!("normalisation {} (auto: {why})", word(n.used))
}

/// One deconvolution run with its settings decided: what [`execute`] takes, so that the
/// demo and other callers set numbers, not flags.
pub struct Job<'a> {
    /// The experiment file (for messages and the folder its stacks are relative to).
    pub path: &'a Path,
    /// The experiment it holds.
    pub experiment: &'a config::Experiment,
    /// The PDFs file to write; `<view>.vti` go beside it.
    pub out: &'a Path,
    /// Only these views (all when `None`).
    pub views: Option<&'a [String]>,
    /// Correlation settings.
    pub correlation: CorrelationSettings,
    /// Deconvolution settings.
    pub deconvolution: DeconvolveSettings,
    /// Frames between the images of a pair.
    pub lag: usize,
    /// One shard `(K, N)` of each view's windows, or all of them.
    pub shard: Option<(usize, usize)>,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let exp = config::read_experiment(&a.experiment)?;
    let (correlation, deconvolution, lag) = settings(a, &exp)?;
    let job = Job {
        path: &a.experiment,
        experiment: &exp,
        out: &a.out,
        views: a.views.as_deref(),
        correlation,
        deconvolution,
        lag,
        shard: a.shard,
    };
    let (_, summary) = execute(&job, p)?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "command": "deconvolve", "correlation": correlation, "deconvolution": deconvolution, "lag": lag, "views": summary })
        );
    }
    Ok(())
}

/// How many of a view's solved windows were fitted with each α, smallest first, as
/// `[[α, windows], …]`.
fn alpha_counts(vd: &ViewDeconvolution) -> Vec<(f64, usize)> {
    let mut counts: Vec<(f64, usize)> = Vec::new();
    for d in vd.results.iter().flatten() {
        match counts.iter_mut().find(|c| c.0 == d.alpha) {
            Some(c) => c.1 += 1,
            None => counts.push((d.alpha, 1)),
        }
    }
    counts.sort_by(|x, y| x.0.total_cmp(&y.0));
    counts
}

/// Deconvolves every view of the job, writes the PDFs file and the `<view>.vti` images,
/// and returns the views with one JSON summary per view.
pub fn execute(job: &Job, p: &Progress) -> anyhow::Result<(Vec<ViewDeconvolution>, Vec<serde_json::Value>)> {
    let (exp, corr, dec, lag) = (job.experiment, &job.correlation, &job.deconvolution, job.lag);
    let base = job.path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let names: Vec<String> =
        job.views.map(<[String]>::to_vec).unwrap_or_else(|| exp.views.iter().map(|v| v.name.clone()).collect());
    let mut done = Vec::new();
    let mut summary = Vec::new();
    for name in &names {
        let view = exp.view(name)?;
        let spec = view
            .stack
            .as_deref()
            .ok_or_else(|| xrheo_core::Error::file(job.path, format!("view `{name}` has no `stack`")))?;
        let mut src = io::open_stack(&StackLocation::parse(spec, &base))?;
        let bars = [
            p.bar(src.len() as u64, &format!("{name}: mean")),
            p.bar(corr.pairs as u64, &format!("{name}: pairs")),
            p.bar(1, &format!("{name}: windows")),
            p.bar(corr.pairs as u64, &format!("{name}: pairs again, piled-up windows")),
        ];
        let cb = |stage: Stage, d: usize, t: usize| {
            let b = &bars[stage as usize];
            b.set_length(t as u64);
            b.set_position(d as u64);
        };
        let part = match job.shard {
            None => None,
            Some((k, of)) => {
                let n = xrheo_core::correlate::grid_windows(view, &exp.grid, corr.window)?.len();
                if of > n {
                    return Err(super::UsageError(format!(
                        "--shard {k}/{of}: view `{name}` has {n} windows, fewer than {of} shards"
                    ))
                    .into());
                }
                Some((k - 1) * n / of..k * n / of)
            }
        };
        let vd = deconvolve_shard(src.as_mut(), view, &exp.grid, exp.time.dt, lag, corr, dec, part, &cb)?;
        bars.iter().for_each(|b| b.finish_and_clear());
        crate::advice::print(&vd.warnings);
        let usable = vd.pdfs.pdfs.iter().filter(|p| p.is_some()).count();
        let noise =
            vd.median_pixel_noise().map_or(String::new(), |n| format!(", pixel noise {:.1} % of A(0)", 100.0 * n));
        let noise = match vd.median_pixel_noise_bound() {
            Some(b) if !noise.is_empty() => {
                format!("{noise} (held to what the frames leave room for, {:.1} %)", 100.0 * b)
            }
            _ => noise,
        };
        let sampling = vd
            .sampling_error_rms()
            .map_or(String::new(), |(e, _)| format!(", means ±{e:.3} px per lag (sampling, RMS)"));
        let sampling = match vd.width_error_rms() {
            Some((e, _)) if !sampling.is_empty() => format!("{sampling}, widths ±{e:.3}"),
            _ => sampling,
        };
        let sampling = match &vd.blocking {
            Some(b) if !sampling.is_empty() => {
                format!(
                    "{sampling}, blocks' growth {:.2}× along the rows, {:.2}× along the columns",
                    b.growth[0], b.growth[1]
                )
            }
            _ => sampling,
        };
        if let (Some((k, of)), Some([a, b])) = (job.shard, vd.shard) {
            p.say(&format!("view {name}: shard {k}/{of}, windows {a}..{b} of {}", vd.pdfs.windows.len()));
        }
        p.say(&format!("view {name}: {}", describe(&vd.normalisation, vd.mean_windows.iter().filter(|&&m| m).count())));
        if let (s, Some(d)) = vd.shift {
            p.say(&format!("view {name}: shift range ±{s} px (auto: the first pair's correlation peaks reach {d} px)"));
        }
        if vd.grown_windows() > 0 {
            p.say(&format!(
                "view {name}: {} windows piled up on the automatic support's edge, solved again on a larger support",
                vd.grown_windows()
            ));
        }
        if let Some((s, _)) = &vd.regrown {
            p.say(&format!(
                "view {name}: {} windows piled up on the support's edge at ±{} px, correlated and solved again at ±{s} px",
                vd.regrown_windows(),
                vd.shift.0
            ));
        }
        if dec.alpha_rule == xrheo_core::deconvolve::AlphaRule::CrossValidated {
            let counts: Vec<String> = alpha_counts(&vd).iter().map(|(a, n)| format!("{a} in {n}")).collect();
            p.say(&format!("view {name}: α cross-validated per window: {}", counts.join(", ")));
        }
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
            "pixel_noise_bound_median": vd.median_pixel_noise_bound(),
            "sampling_error_px_rms": vd.sampling_error_rms().map(|e| e.0),
            "width_error_px_rms": vd.width_error_rms().map(|e| e.0),
            "sampling_error_blocks_px_rms": vd.blocking.as_ref().map(|b| &b.rms),
            "sampling_error_blocks_growth": vd.blocking.as_ref().map(|b| b.growth),
            "seconds": { "mean": vd.seconds[0], "correlate": vd.seconds[1], "deconvolve": vd.seconds[2] },
            "rigid_windows": vd.results.iter().flatten().filter(|r| r.model == xrheo_core::deconvolve::Model::Rigid).count(),
            "band_windows": vd.results.iter().flatten().filter(|r| r.model == xrheo_core::deconvolve::Model::Band).count(),
            "gaussian_windows": vd.results.iter().flatten().filter(|r| r.model == xrheo_core::deconvolve::Model::Gaussian).count(),
            "gaussian_rejected": vd.gaussian_rejected(),
            "alpha_rule": dec.alpha_rule,
            "alpha_windows": alpha_counts(&vd),
            "normalisation": vd.normalisation,
            "mean_windows": vd.mean_windows.iter().filter(|&&m| m).count(),
            "max_shift": vd.shift.0,
            "shift_reach": vd.shift.1,
            "grown_windows": vd.grown_windows(),
            "regrown_windows": vd.regrown_windows(),
            "regrown_shift": vd.regrown.as_ref().map(|r| r.0),
            "warnings": crate::advice::json(&vd.warnings),
            "shard": vd.shard,
        }));
        done.push(vd);
    }
    let tables: Vec<ViewTable> = done.iter().map(ViewTable::from).collect();
    let settings = io::pdfs::RunSettings { correlation: job.correlation, deconvolution: job.deconvolution, lag };
    io::pdfs::write_pdfs(job.out, exp, &settings, &tables)?;
    if job.shard.is_some() {
        p.say(&format!("wrote {} (one shard: `xrheo merge` joins the shards)", job.out.display()));
    } else {
        write_view_images(job.out, exp, &tables)?;
        p.say(&format!("wrote {} and {} view field(s)", job.out.display(), done.len()));
    }
    Ok((done, summary))
}

/// Writes `<view>.vti` beside the PDFs file `out` for each view.
pub fn write_view_images(out: &Path, exp: &config::Experiment, tables: &[ViewTable]) -> anyhow::Result<()> {
    let dir = out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    for t in tables {
        io::vtk::write_vti(
            &dir.join(format!("{}.vti", t.pdfs.view.name)),
            &xrheo_core::io::images::view_image(&exp.grid, t),
        )?;
    }
    Ok(())
}
