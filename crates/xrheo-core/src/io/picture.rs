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

/// The drawing area of a PNG being drawn.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a PNG of `size` pixels: a white canvas, `caption` at the top, then `draw`; written
/// under a temporary name and renamed (atomic). `err` turns a drawing error into the crate's.
fn png(
    path: &Path,
    size: (u32, u32),
    caption: &str,
    draw: impl FnOnce(&Area, &dyn Fn(String) -> Error) -> Result<()>,
) -> Result<()> {
    font();
    crate::io::atomic_write(path, |tmp| {
        let tmp_png = tmp.with_extension("png");
        {
            let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
            let err = |e: String| Error::file(path, format!("drawing failed: {e}"));
            root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
            root.draw(&Text::new(caption.to_string(), (10, 8), ("sans-serif", 18).into_font()))
                .map_err(|e| err(e.to_string()))?;
            draw(&root, &err)?;
            root.present().map_err(|e| err(e.to_string()))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|e| Error::io(path, e))
    })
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
    let cell = 300u32;
    let (w, h) = (cell * panels.len().max(1) as u32 + 20, cell + 90);
    let scale = if scale > 0.0 && scale.is_finite() { scale } else { 1.0 };
    png(path, (w, h), caption, |root, err| {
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
        Ok(())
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

/// A colour on the hue circle for a director angle (degrees, period 180°: hue = 2·angle),
/// at brightness `value` in [0, 1]; NaN angle = grey.
fn cyclic(angle: f64, value: f64) -> RGBColor {
    if !(angle.is_finite() && value.is_finite()) {
        return RGBColor(128, 128, 128);
    }
    let h = (2.0 * angle).rem_euclid(360.0) / 60.0;
    let v = value.clamp(0.0, 1.0);
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    RGBColor((r * v * 255.0) as u8, (g * v * 255.0) as u8, (b * v * 255.0) as u8)
}

/// A fabric map: each patch coloured by its director angle on a cyclic colour map, with
/// brightness = order (full brightness at `order_scale`), a director stick per patch, and
/// a colour-wheel legend (direction = angle, radius = order). Patches flagged in `noise`
/// (order within their own sampling noise) are drawn at a quarter of their brightness and
/// without a stick: their director means nothing. `angle`, `order` and `noise` are
/// `[rows, columns]` over the patch grid, row 0 at the top as in the radiograph.
///
/// # Errors
/// [`Error::File`] when drawing or writing fails.
pub fn fabric_png(
    path: &Path,
    caption: &str,
    angle: &Array2<f64>,
    order: &Array2<f64>,
    noise: &Array2<bool>,
    order_scale: f64,
) -> Result<()> {
    let (nr, nc) = angle.dim();
    let map = 640.0;
    let px = (map / nr.max(nc).max(1) as f64).max(2.0);
    let (mw, mh) = ((px * nc as f64).ceil() as u32, (px * nr as f64).ceil() as u32);
    let (w, h) = (mw + 330, mh.max(300) + 90);
    let scale = if order_scale > 0.0 && order_scale.is_finite() { order_scale } else { 1.0 };
    png(path, (w, h), caption, |root, err| {
        let (x0, y0) = (10.0, 50.0);
        for ((r, c), &a) in angle.indexed_iter() {
            let (o, dim) = (order[[r, c]], noise.get((r, c)).copied().unwrap_or(false));
            let shade = if dim { 0.25 } else { 1.0 };
            let (x, y) = (x0 + c as f64 * px, y0 + r as f64 * px);
            let rect = Rectangle::new(
                [(x as i32, y as i32), ((x + px).ceil() as i32, (y + px).ceil() as i32)],
                cyclic(a, shade * o / scale).filled(),
            );
            root.draw(&rect).map_err(|e| err(e.to_string()))?;
            if a.is_finite() && o.is_finite() && !dim && px >= 6.0 {
                let len = 0.45 * px * (o / scale).clamp(0.0, 1.0);
                let (dx, dy) = (len * a.to_radians().cos(), len * a.to_radians().sin());
                let (cx, cy) = (x + px / 2.0, y + px / 2.0);
                let stick = PathElement::new(
                    vec![((cx - dx) as i32, (cy - dy) as i32), ((cx + dx) as i32, (cy + dy) as i32)],
                    WHITE.stroke_width(1),
                );
                root.draw(&stick).map_err(|e| err(e.to_string()))?;
            }
        }
        // Legend: direction on screen = director angle (rows down), radius = order.
        let (lx, ly, rad) = (mw as f64 + 170.0, 150.0, 90.0);
        for dy in -(rad as i32)..=(rad as i32) {
            for dx in -(rad as i32)..=(rad as i32) {
                let d = (dx as f64).hypot(dy as f64);
                if d <= rad {
                    let a = (dy as f64).atan2(dx as f64).to_degrees();
                    root.draw_pixel(((lx as i32) + dx, (ly as i32) + dy), &cyclic(a, d / rad))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
        }
        let style = ("sans-serif", 13).into_font();
        let labels = [
            ("0°", (lx + rad + 4.0, ly - 7.0)),
            ("90°", (lx - 12.0, ly + rad + 2.0)),
            ("director angle atan2(row, column)", (lx - 135.0, ly + rad + 22.0)),
            ("radius / brightness = order", (lx - 135.0, ly + rad + 40.0)),
        ];
        for (t, (x, y)) in labels {
            root.draw(&Text::new(t.to_string(), (x as i32, y as i32), style.clone()))
                .map_err(|e| err(e.to_string()))?;
        }
        let legend = format!("full brightness at order {scale:.2}; grey = undetermined patch; sticks = long axis");
        root.draw(&Text::new(legend, (10, h as i32 - 24), ("sans-serif", 13).into_font()))
            .map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// One labelled line of a [`lines_png`] chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// `(x, y)` points, drawn in order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// Line charts side by side, one per `(x label, y label, series)`, under a caption
/// (atomic write). Series share a colour cycle; each panel has its own legend.
///
/// # Errors
/// [`Error::File`] when drawing or writing fails.
pub fn lines_png(path: &Path, caption: &str, panels: &[(&str, &str, &[Series])]) -> Result<()> {
    let (pw, ph) = (560u32, 440u32);
    let w = pw * panels.len().max(1) as u32;
    png(path, (w, ph + 40), caption, |root, err| {
        let body = root.margin(40, 0, 0, 0);
        let areas = body.split_evenly((1, panels.len().max(1)));
        for ((xl, yl, series), area) in panels.iter().zip(areas.iter()) {
            let pts = series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for &(x, y) in pts {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
            if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
                (x0, x1) = (x0.min(0.0) - 0.5, x1.max(0.0) + 0.5);
            }
            if y0.partial_cmp(&y1) != Some(std::cmp::Ordering::Less) {
                (y0, y1) = (y0.min(0.0) - 0.5, y1.max(0.0) + 0.5);
            }
            let pad = 0.05 * (y1 - y0);
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0 - pad..y1 + pad)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(*xl)
                .y_desc(*yl)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            for (k, s) in series.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                let line: Vec<(f64, f64)> =
                    s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
                chart
                    .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                chart
                    .draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(|e| err(e.to_string()))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }
        Ok(())
    })
}
