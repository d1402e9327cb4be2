//! Shared scenes and helpers of the end-to-end tests.
#![allow(dead_code)]

use xrheo_core::geom::{Direction, Grid, View};
use xrheo_core::particle::Shape;
use xrheo_core::scene::{Container, Flow, Grains, Orientation, SceneSpec};

/// An axis-aligned view covering `[-half, half]` on both in-plane axes around the grid
/// centre `(cx, cy, cz)`; `beam`, `cols`, `rows` as "+X" etc.
pub fn view(name: &str, beam: &str, cols: &str, rows: &str, ps: f64, n: usize, centre: [f64; 3]) -> View {
    let columns: Direction = cols.parse().unwrap();
    let rowsd: Direction = rows.parse().unwrap();
    let half = (n as f64 - 1.0) / 2.0 * ps;
    let ca = columns.axis().unwrap().index();
    let ra = rowsd.axis().unwrap().index();
    View {
        name: name.into(),
        stack: None,
        beam: beam.parse().unwrap(),
        columns,
        rows: rowsd,
        pixel_size: ps,
        origin: [centre[ca] - half * columns.sign(), centre[ra] - half * rowsd.sign()],
        size: [n, n],
    }
}

/// The thesis' chapter-3 scene: cylinder R = 50, H = 100, 5000 grains of 4 mm, eq. 3.1.
pub fn antisymmetric(phi0: f64, u_max: f64) -> SceneSpec {
    SceneSpec {
        seed: 1,
        frames: 40,
        dt: 0.1,
        container: Container::Cylinder { center: [0.0, 0.0], radius: 50.0, height: 100.0 },
        grains: Grains { count: 5000, shape: Shape::Sphere { r: 2.0 }, mu: 0.05, orientation: Orientation::Random },
        flows: vec![Flow::Antisymmetric { u_max, radius: 50.0, phi0, center: [0.0, 0.0] }],
    }
}

/// The grid of the chapter-3 scene.
pub fn cylinder_grid(n: usize) -> Grid {
    Grid { lower: [-50.0, -50.0, 0.0], upper: [50.0, 50.0, 100.0], cells: [n, n, n] }
}

/// RMS of `a - b` over finite pairs, and the count.
pub fn rms(a: impl Iterator<Item = (f64, f64)>) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0);
    for (x, y) in a {
        if x.is_finite() && y.is_finite() {
            s += (x - y).powi(2);
            n += 1;
        }
    }
    ((s / n.max(1) as f64).sqrt(), n)
}
