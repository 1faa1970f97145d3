//! locus.png: the eigenvalues at each point, coloured from the first point to the last
//! (viridis), beside the stability boundary, in three panels: the continuous loop's λ and the
//! sampled map's ln(μ)/T in the s-plane (the imaginary axis drawn; the modes with |·| < 1000/s,
//! at most 8 per point: the SMD's 1e4 and 1e5 are in eigenvalues.csv), and the map's μ in the
//! z-plane (the unit circle drawn).

use std::path::Path;

use plotters::prelude::*;

use super::{Analysis, Axis, Form};
use crate::error::{Error, Result};
use crate::report::plot::{register_font, FONT};
use crate::sweep::plot::viridis;
use crate::text::fmt_num;

/// The s-plane panels show at most this many least stable eigenvalues of each point…
const SLOW_MODES: usize = 8;
/// …of modulus below this (1/s): the SMD's 1e4 and 1e5 would hide the loop's modes.
const SLOW: f64 = 1000.0;

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Draws the locus of `a` into `path` (atomically).
pub(super) fn locus(a: &Analysis, path: &Path) -> Result<()> {
    register_font();
    crate::report::with_atomic(path, |tmp| {
        draw(a, tmp).map_err(|e| Error::io(path, format!("plotting failed: {e}")))
    })
}

fn draw(a: &Analysis, path: &Path) -> DrawResult {
    let root = BitMapBackend::new(path, (1800, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title_area, body) = root.split_vertically(40);
    let what = match &a.axis {
        Axis::Rest => "at rest".to_string(),
        Axis::Field(f) => format!(
            "{f} from {} (dark) to {} (yellow)",
            fmt_num(a.points[0].at),
            fmt_num(a.points[a.points.len() - 1].at)
        ),
        Axis::Time => format!(
            "frozen along the reference, t from {} s (dark) to {} s (yellow)",
            fmt_num(a.points[0].at),
            fmt_num(a.points[a.points.len() - 1].at)
        ),
    };
    title_area.draw(&Text::new(
        format!("{} ({}): eigenvalues, {what}", a.scenario, a.controller),
        (20, 10),
        (FONT, 20),
    ))?;
    let panels = body.split_evenly((1, 3));
    let n = a.points.len();
    let color = |i: usize| {
        viridis(if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.0
        })
    };
    let deciding = |f: Form| if a.form == f { " (deciding)" } else { "" };
    let slow = |f: Form| -> Vec<(usize, f64, f64)> {
        a.points
            .iter()
            .enumerate()
            .flat_map(|(i, p)| {
                p.modes(f)
                    .iter()
                    .filter_map(|m| m.rate)
                    .filter(|s| s.norm() < SLOW)
                    .take(SLOW_MODES)
                    .map(move |s| (i, s.re, s.im))
            })
            .collect()
    };
    s_plane(
        &panels[0],
        &format!("continuous loop{}: λ (1/s)", deciding(Form::Continuous)),
        "λ",
        &slow(Form::Continuous),
        &color,
    )?;
    s_plane(
        &panels[1],
        &format!(
            "sampled map{}: ln(μ)/T (1/s), T = {} s",
            deciding(Form::Sampled),
            fmt_num(a.points[0].period)
        ),
        "ln(μ)/T",
        &slow(Form::Sampled),
        &color,
    )?;
    let right = &panels[2];
    // z-plane with the unit circle.
    let mut r = 1.15f64;
    for p in &a.points {
        for m in &p.sampled {
            r = r.max(1.05 * m.value.norm());
        }
    }
    let mut c = ChartBuilder::on(right)
        .caption(
            format!("sampled map{}: μ, every mode", deciding(Form::Sampled)),
            (FONT, 16),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-r..r, -r..r)?;
    c.configure_mesh()
        .x_desc("Re μ")
        .y_desc("Im μ")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()?;
    c.draw_series(std::iter::once(PathElement::new(
        (0..=360)
            .map(|k| {
                let t = (k as f64).to_radians();
                (t.cos(), t.sin())
            })
            .collect::<Vec<_>>(),
        RED.stroke_width(2),
    )))?;
    c.draw_series(a.points.iter().enumerate().flat_map(|(i, p)| {
        p.sampled
            .iter()
            .map(move |m| Circle::new((m.value.re, m.value.im), 4, color(i).filled()))
    }))?;
    root.present()?;
    Ok(())
}

/// An s-plane panel: the points (axis index, Re, Im), the imaginary axis drawn.
fn s_plane(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    caption: &str,
    sym: &str,
    pts: &[(usize, f64, f64)],
    color: &dyn Fn(usize) -> RGBColor,
) -> DrawResult {
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(_, re, im) in pts {
        x0 = x0.min(re);
        x1 = x1.max(re);
        y1 = y1.max(im.abs());
    }
    if pts.is_empty() {
        (x0, x1) = (-1.0, 1.0);
    }
    let span = (x1.max(0.0) - x0.min(0.0)).max(1.0);
    let (x0, x1) = (x0.min(0.0) - 0.1 * span, x1.max(0.0) + 0.1 * span);
    let y1 = (1.1 * y1).max(1.0);
    let mut c = ChartBuilder::on(area)
        .caption(caption, (FONT, 16))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, -y1..y1)?;
    c.configure_mesh()
        .x_desc(format!("Re {sym} (1/s); |{sym}| < {} shown", fmt_num(SLOW)))
        .y_desc(format!("Im {sym} (1/s)"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()?;
    c.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, -y1), (0.0, y1)],
        RED.stroke_width(2),
    )))?;
    c.draw_series(
        pts.iter()
            .map(|&(i, re, im)| Circle::new((re, im), 4, color(i).filled())),
    )?;
    Ok(())
}
