//! `xrheo profile`: cylindrical profiles of a velocity field (`profile.csv`, optional PNG).

use super::choice::AxisArg;
use crate::progress::Progress;
use std::fmt::Write as _;
use std::path::PathBuf;
use xrheo_core::geom::Axis;
use xrheo_core::io::picture::{Series, lines_png};
use xrheo_core::io::vtk;
use xrheo_core::profile::{ProfileSettings, profiles};

/// Arguments of `xrheo profile`.
#[derive(clap::Args)]
pub struct Args {
    /// The field (VTK ImageData), e.g. `velocity.vti` or `cg.vti`.
    pub field: PathBuf,
    /// Output table (CSV): one row per height and radial bin.
    #[arg(long)]
    pub out: PathBuf,
    /// The 3-component array profiled.
    #[arg(long, default_value = "velocity")]
    pub array: String,
    /// The cylinder's axis.
    #[arg(long, value_enum, default_value = "Z")]
    pub axis: AxisArg,
    /// The axis' position `a,b` in the plane normal to it.
    #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [0.0, 0.0])]
    pub center: Vec<f64>,
    /// The radius R.
    #[arg(long)]
    pub radius: f64,
    /// Heights along the axis (nearest grid planes; default every plane).
    #[arg(long, value_delimiter = ',')]
    pub heights: Option<Vec<f64>>,
    /// Radial bins over [0, R].
    #[arg(long, default_value_t = 10)]
    pub bins: usize,
    /// Rigid-body angular speed ω (rad/s): normalises v_θ by ωR and gives m/m_RBM.
    #[arg(long)]
    pub omega: Option<f64>,
    /// Also draw the profiles and the axial-velocity histograms as a PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: &Args, p: &Progress) -> anyhow::Result<()> {
    let field = vtk::read_vti(&a.field)?;
    let axis: Axis = a.axis.into();
    let set = ProfileSettings {
        axis,
        center: [a.center[0], a.center[1]],
        radius: a.radius,
        bins: a.bins,
        omega: a.omega,
        histogram_bins: 20,
    };
    let ps = profiles(&field, &a.array, &set, a.heights.as_deref())
        .map_err(|e| anyhow::Error::new(e).context(a.field.display().to_string()))?;
    let mut csv = String::from("height,r_over_R,r_mean_over_R,cells,v_r,v_theta,v_z\n");
    for h in &ps {
        for b in &h.bins {
            let _ =
                writeln!(csv, "{},{},{},{},{},{},{}", h.height, b.r_over_r, b.r_mean, b.cells, b.v_r, b.v_theta, b.v_z);
        }
    }
    super::write_text(&a.out, &csv)?;
    for h in &ps {
        let ratio = h.slope_ratio.map_or(String::new(), |r| format!(", m/m_RBM {r:.4}"));
        p.say(&format!(
            "height {:.3}: {} cells, v_θ slope {:.4} 1/s{ratio}; v_z mean {:.4}, std {:.4}",
            h.height, h.cells, h.slope, h.v_z_mean, h.v_z_std
        ));
        if h.cells == 0 {
            eprintln!("warning: height {}: no cell with a finite velocity inside R", h.height);
        }
    }
    if let Some(png) = &a.png {
        let scale = a.omega.map_or(1.0, |w| w * a.radius);
        let mut left: Vec<Series> = ps
            .iter()
            .map(|h| Series {
                label: format!("z = {:.3}", h.height),
                points: h.bins.iter().filter(|b| b.cells > 0).map(|b| (b.r_mean, b.v_theta / scale)).collect(),
            })
            .collect();
        if a.omega.is_some() {
            left.push(Series { label: "rigid body".into(), points: vec![(0.0, 0.0), (1.0, 1.0)] });
        }
        let right: Vec<Series> = ps
            .iter()
            .map(|h| Series {
                label: format!("z = {:.3} (std {:.3})", h.height, h.v_z_std),
                points: h
                    .v_z_counts
                    .iter()
                    .enumerate()
                    .map(|(i, &c)| (0.5 * (h.v_z_edges[i] + h.v_z_edges[i + 1]), c as f64 / h.cells.max(1) as f64))
                    .collect(),
            })
            .collect();
        let ylabel = if a.omega.is_some() { "v_θ / (ω R)" } else { "v_θ" };
        lines_png(
            png,
            &format!("Cylindrical profiles of `{}` in {}", a.array, a.field.display()),
            &[("r / R", ylabel, &left), ("v_z", "fraction of cells", &right)],
        )?;
    }
    if a.json {
        println!("{}", serde_json::json!({ "command": "profile", "field": a.field, "settings": set, "heights": ps }));
    }
    Ok(())
}
