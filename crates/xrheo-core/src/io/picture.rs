//! PNG pictures of fields: rows of heat-map panels with a shared diverging colour scale.
//! Pure Rust (plotters' bitmap backend with an embedded DejaVu font).

use crate::error::{Error, Result};
use ndarray::Array2;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;

fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Blue–white–red for `t` in [-1, 1] (NaN = grey).
fn diverging(t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(200, 200, 200);
    }
    let t = t.clamp(-1.0, 1.0);
    let (r, g, b) = if t < 0.0 { (1.0 + t, 1.0 + t, 1.0) } else { (1.0, 1.0 - t, 1.0 - t) };
    RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

/// One panel: a title and a 2-D field `[rows, columns]` drawn row 0 at the top.
pub struct Panel<'a> {
    /// Title above the panel.
    pub title: &'a str,
    /// Values; NaN drawn grey.
    pub values: &'a Array2<f64>,
}

/// Draws panels side by side, all on the symmetric scale `[-scale, scale]`, with a caption
/// (atomic write).
///
/// # Errors
/// [`Error::File`] when drawing or writing fails.
pub fn panels_png(path: &Path, caption: &str, panels: &[Panel], scale: f64) -> Result<()> {
    font();
    let cell = 300u32;
    let (w, h) = (cell * panels.len().max(1) as u32 + 20, cell + 90);
    let scale = if scale > 0.0 && scale.is_finite() { scale } else { 1.0 };
    crate::io::atomic_write(path, |tmp| {
        let tmp_png = tmp.with_extension("png");
        {
            let root = BitMapBackend::new(&tmp_png, (w, h)).into_drawing_area();
            let err = |e: String| Error::file(path, format!("drawing failed: {e}"));
            root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
            root.draw(&Text::new(caption.to_string(), (10, 8), ("sans-serif", 18).into_font()))
                .map_err(|e| err(e.to_string()))?;
            for (k, p) in panels.iter().enumerate() {
                let x0 = 10 + k as i32 * cell as i32;
                let y0 = 60;
                root.draw(&Text::new(p.title.to_string(), (x0, 36), ("sans-serif", 15).into_font()))
                    .map_err(|e| err(e.to_string()))?;
                let (nr, nc) = p.values.dim();
                let px = ((cell - 20) as f64 / nr.max(nc).max(1) as f64).max(1.0);
                for ((r, c), &v) in p.values.indexed_iter() {
                    let (a, b) = ((x0 as f64 + c as f64 * px) as i32, (y0 as f64 + r as f64 * px) as i32);
                    let rect = Rectangle::new(
                        [(a, b), (a + px.ceil() as i32, b + px.ceil() as i32)],
                        diverging(v / scale).filled(),
                    );
                    root.draw(&rect).map_err(|e| err(e.to_string()))?;
                }
            }
            let legend = format!("colour: -{scale:.3} (blue) … 0 (white) … +{scale:.3} (red); grey = no value");
            root.draw(&Text::new(legend, (10, h as i32 - 24), ("sans-serif", 13).into_font()))
                .map_err(|e| err(e.to_string()))?;
            root.present().map_err(|e| err(e.to_string()))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|e| Error::io(path, e))
    })
}

/// One labelled point of a speed-versus-accuracy chart.
#[derive(Debug, Clone)]
pub struct TradePoint {
    /// Seconds (median of repeats).
    pub seconds: f64,
    /// Error against the truth (in the chart's unit).
    pub error: f64,
    /// Label drawn beside the point (the knob's value).
    pub label: String,
}

/// Writes an SVG chart of error (y) against time (x, logarithmic), points labelled, the
/// Pareto-optimal ones (no other point both faster and more accurate) drawn filled.
///
/// # Errors
/// [`Error::File`] when drawing fails.
pub fn tradeoff_svg(path: &Path, title: &str, error_label: &str, points: &[TradePoint]) -> Result<()> {
    font();
    let err = |e: String| Error::file(path, format!("drawing failed: {e}"));
    let (tmin, tmax) = points.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.seconds), b.max(p.seconds)));
    let emax = points.iter().map(|p| p.error).fold(0.0f64, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((tmin * 0.7..tmax * 1.4).log_scale(), 0.0..emax * 1.15 + 1e-12)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("seconds (median)")
            .y_desc(error_label)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for p in points {
            let pareto = !points.iter().any(|q| q.seconds < p.seconds && q.error < p.error);
            let style = if pareto { BLUE.filled() } else { BLUE.stroke_width(1) };
            chart
                .draw_series(std::iter::once(Circle::new((p.seconds, p.error), 5, style)))
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    p.label.clone(),
                    (p.seconds, p.error),
                    ("sans-serif", 12).into_font(),
                )))
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::io::atomic_write(path, |tmp| std::fs::write(tmp, &svg).map_err(|e| Error::io(path, e)))
}
