//! Line plots rendered to PNG with plotters' bitmap backend. Text goes through ab_glyph with a
//! font shipped inside a crate (Ubuntu Light from `epaint_default_fonts`), so a fresh machine
//! needs no system fonts.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use crate::error::{Error, Result};

/// One curve: legend label, x and y samples (same length).
pub struct Series<'a> {
    pub label: String,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// A horizontal reference line (e.g. a ±ε band edge).
pub struct HLine {
    pub y: f64,
    pub label: String,
}

/// One panel of a figure: its curves, axis labels and scales.
pub struct Panel<'a> {
    pub y_label: String,
    pub x_label: String,
    pub series: Vec<Series<'a>>,
    pub hlines: Vec<HLine>,
    /// Restrict the x axis to this window (a zoomed view); `None` = all data.
    pub x_range: Option<(f64, f64)>,
    /// Log-log axes (both positive); points ≤ 0 are skipped.
    pub log_log: bool,
}

impl<'a> Panel<'a> {
    /// A linear panel with the x axis labelled "t (s)".
    pub fn time(y_label: &str, series: Vec<Series<'a>>) -> Self {
        Panel {
            y_label: y_label.into(),
            x_label: "t (s)".into(),
            series,
            hlines: vec![],
            x_range: None,
            log_log: false,
        }
    }
}

/// The font family every plot draws with (registered by [`register_font`]).
pub const FONT: &str = "sans-serif";
static FONT_INIT: Once = Once::new();

/// Registers the shipped font as plotters' "sans-serif" (idempotent). Called before drawing;
/// also call it before anything else that draws text with plotters in this process (criterion's
/// reports do: with the `ab_glyph` feature, plotters has no system font to fall back on).
pub fn register_font() {
    FONT_INIT.call_once(|| {
        // The font bytes are a valid TTF shipped by the crate; failure would be a packaging bug.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// Colours of successive series (colour-blind-safe Okabe–Ito order).
pub const COLORS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// Draws `panels` stacked vertically under `title` into a PNG of `width` × (`panel_height` ·
/// panels) pixels, written to `path` (the caller makes the write atomic).
pub fn render_png(
    path: &Path,
    title: &str,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| Error::io(path, format!("plotting failed: {e}"));
    let height = panel_height * panels.len().max(1) as u32 + 40;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root.titled(title, (FONT, 22)).map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        draw_panel(area, panel).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn data_range(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &panel.series {
        for (&x, &y) in s.x.iter().zip(s.y) {
            if let Some((a, b)) = panel.x_range {
                if x < a || x > b {
                    continue;
                }
            }
            if !x.is_finite() || !y.is_finite() || (panel.log_log && (x <= 0.0 || y <= 0.0)) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    for h in &panel.hlines {
        y0 = y0.min(h.y);
        y1 = y1.max(h.y);
    }
    if let Some(r) = panel.x_range {
        (x0, x1) = r;
    }
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    }
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (0.0, 1.0);
    }
    (y0, y1) = padded(y0, y1, panel.log_log);
    if x1 <= x0 {
        x1 = if panel.log_log { x0 * 10.0 } else { x0 + 1.0 };
    }
    ((x0, x1), (y0, y1))
}

/// A y range with a margin: ×/÷ 1.5 on a log axis, else 5 % of the span on each side (10 % of
/// the value for a flat range).
pub fn padded(y0: f64, y1: f64, log: bool) -> (f64, f64) {
    if log {
        return (y0 / 1.5, y1 * 1.5);
    }
    let pad = if y1 > y0 {
        0.05 * (y1 - y0)
    } else {
        y0.abs().max(1e-12) * 0.1
    };
    (y0 - pad, y1 + pad)
}

/// A log axis' tick label: a power of ten as `1e-5` (plain from 0.01 to 1000), anything else
/// with three significant digits.
fn log_tick(v: &f64) -> String {
    let e = v.log10().round();
    if (v / 10f64.powf(e) - 1.0).abs() < 1e-6 {
        if (-2.0..=3.0).contains(&e) {
            format!("{}", 10f64.powf(e))
        } else {
            format!("1e{e}")
        }
    } else {
        format!("{v:.2e}")
    }
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    panel: &Panel,
) -> DrawResult {
    let ((x0, x1), (y0, y1)) = data_range(panel);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80);
    let label_style = (FONT, 16);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style(label_style)
                .axis_desc_style((FONT, 17))
                .light_line_style(RGBColor(235, 235, 235));
            if panel.log_log {
                mesh.x_label_formatter(&log_tick)
                    .y_label_formatter(&log_tick);
            }
            mesh.draw()?;
            for h in &panel.hlines {
                let style = ShapeStyle {
                    color: RGBColor(120, 120, 120).to_rgba(),
                    filled: false,
                    stroke_width: 1,
                };
                let line = chart.draw_series(DashedLineSeries::new(
                    [(x0, h.y), (x1, h.y)],
                    6,
                    4,
                    style,
                ))?;
                if !h.label.is_empty() {
                    line.label(h.label.as_str())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], style));
                }
            }
            for (i, s) in panel.series.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let pts =
                    s.x.iter()
                        .zip(s.y)
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .filter(|(x, y)| !panel.log_log || (**x > 0.0 && **y > 0.0))
                        .filter(|(x, _)| panel.x_range.is_none_or(|(a, b)| **x >= a && **x <= b))
                        .map(|(x, y)| (*x, *y));
                let series = chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
                if !s.label.is_empty() {
                    series.label(s.label.as_str()).legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                    });
                }
            }
            if panel.series.iter().any(|s| !s.label.is_empty()) || !panel.hlines.is_empty() {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .label_font((FONT, 15))
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(180, 180, 180))
                    .draw()?;
            }
        }};
    }
    if panel.log_log {
        finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?);
    } else {
        finish!(builder.build_cartesian_2d(x0..x1, y0..y1)?);
    }
    Ok(())
}
