//! The whole method in memory, no files: a synthetic scene rendered on demand
//! (`FnSource`), normalised, correlated, deconvolved and matched; prints the error of
//! the recovered vertical velocity against the truth.
//!
//! `cargo run --release -p xrheo-core --example pipeline`

use xrheo_core::correlate::CorrelationSettings;
use xrheo_core::deconvolve::DeconvolveSettings;
use xrheo_core::field::rms_difference;
use xrheo_core::geom::{Grid, View};
use xrheo_core::matching::MatchSettings;
use xrheo_core::particle::Shape;
use xrheo_core::pipeline::velocimetry::deconvolve_view;
use xrheo_core::project::{ProjectionSettings, radiograph};
use xrheo_core::rheography::reconstruct;
use xrheo_core::stack::{FnSource, Normalisation};
use xrheo_core::synthetic::{Container, Flow, Grains, Orientation, SceneSpec, advance, pack, truth_field};

fn main() -> xrheo_core::Result<()> {
    // Antisymmetric vertical flow (eq. 3.1) at 45° to the beams, in a small cylinder.
    let scene = SceneSpec {
        seed: 1,
        frames: 40,
        dt: 0.1,
        container: Container::Cylinder { center: [0.0, 0.0], radius: 20.0, height: 40.0 },
        grains: Grains { count: 1500, shape: Shape::Sphere { r: 1.0 }, mu: 0.08, orientation: Orientation::Random },
        flows: vec![Flow::Antisymmetric { u_max: 10.0, radius: 20.0, phi0: 45.0, center: [0.0, 0.0] }],
    };
    let grid = Grid { lower: [-20.0, -20.0, 0.0], upper: [20.0, 20.0, 40.0], cells: [9, 9, 9] };
    let mask = scene.container.mask();
    let c = [0.0, 0.0, 20.0];
    let views =
        [View::centred("x", "+X", "+Y", "-Z", 0.2, 201, c)?, View::centred("y", "+Y", "-X", "-Z", 0.2, 201, c)?];
    let corr = CorrelationSettings {
        window: 60,
        pairs: 20,
        max_shift: Some(24),
        normalisation: Normalisation::Log,
        ..Default::default()
    };
    let dec = DeconvolveSettings::default();
    let initial = pack(&scene)?;
    let mut pdfs = Vec::new();
    for v in &views {
        // Frames rendered on demand: frame k re-advances a copy of the packing k steps.
        let (sc, init, view) = (scene.clone(), initial.clone(), v.clone());
        let mut src = FnSource::new(scene.frames, v.size, v.name.clone(), move |k| {
            let mut ps = init.clone();
            for _ in 0..k {
                advance(&sc, &mut ps, sc.dt);
            }
            radiograph(&ps, &view, &ProjectionSettings::default())
        });
        let vd = deconvolve_view(&mut src, v, &grid, scene.dt, 1, &corr, &dec, &|_, _, _| {})?;
        println!(
            "view {}: {}/{} windows usable",
            v.name,
            vd.pdfs.pdfs.iter().filter(|p| p.is_some()).count(),
            vd.pdfs.windows.len()
        );
        pdfs.push(vd.pdfs);
    }
    let rec = reconstruct(&grid, Some(&mask), &pdfs, &MatchSettings::default(), &|_, _| {})?;
    let truth = truth_field(&scene, &grid, Some(&mask));
    let (e, n) = rms_difference(&rec.velocity, &truth, 2);
    println!("RMS(w) / U_max = {:.3} over {n} cells (beams at 45° to the antisymmetry lines)", e / 10.0);
    if e / 10.0 < 0.25 {
        Ok(())
    } else {
        Err(xrheo_core::Error::invalid("example check", format!("RMS(w)/U_max {:.3}, expected below 0.25", e / 10.0)))
    }
}
