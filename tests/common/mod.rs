//! Shared scenes and helpers of the end-to-end tests.
#![allow(dead_code)]

use xrheo_core::geom::{Grid, View};
use xrheo_core::scene::SceneSpec;

/// An axis-aligned `n × n` view centred on `centre`.
pub fn view(name: &str, beam: &str, cols: &str, rows: &str, ps: f64, n: usize, centre: [f64; 3]) -> View {
    View::centred(name, beam, cols, rows, ps, n, centre).unwrap()
}

/// The thesis' chapter-3 scene: cylinder R = 50, H = 100, 5000 grains of 4 mm, eq. 3.1.
pub fn antisymmetric(phi0: f64, u_max: f64) -> SceneSpec {
    SceneSpec::chapter3(phi0, u_max)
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
