//! The sweep's plots (PNG, plotters' bitmap backend, the crate's shipped font): a heatmap for
//! a two-axis grid, lines with min–max bands over the other axes for each numeric grid axis,
//! and histograms of the draws. Every plot shows completed cases only (status `ok` or
//! `escaped`); a diverged case's metrics cover only the run up to its stop.

use std::path::Path;

use plotters::prelude::*;

use super::plan::{AxisKind, Layout};
use super::results::Results;
use super::spec::SweepSpec;
use super::summary::groups;
use crate::error::{Error, Result};
use crate::text::fmt_num;

use crate::report::plot::{COLORS, FONT};

/// Histograms bins.
const BINS: usize = 30;

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Every plot of a sweep into `dir`; returns the file names.
pub fn write_all(
    dir: &Path,
    spec: &SweepSpec,
    layout: &Layout,
    r: &Results,
) -> Result<Vec<String>> {
    crate::report::plot::register_font();
    let mut files = Vec::new();
    let grid: Vec<usize> = (0..layout.axes.len())
        .filter(|&i| layout.axes[i].is_grid())
        .collect();
    let has_draw = grid.len() < layout.axes.len();
    for metric in &spec.plot_metrics {
        let Some(m) = r.metric_names.iter().position(|n| n == metric) else {
            continue;
        };
        if grid.len() == 2 {
            let f = format!("heatmap_{metric}.png");
            render(dir, &f, |p| heatmap(p, spec, layout, r, m, &grid))?;
            files.push(f);
        }
        for &a in &grid {
            if let AxisKind::Grid {
                numbers: Some(_), ..
            } = &layout.axes[a].kind
            {
                let f = format!("lines_{}_{metric}.png", file_part(&layout.axes[a].column));
                render(dir, &f, |p| lines(p, spec, layout, r, m, a, &grid))?;
                files.push(f);
            }
        }
        if has_draw {
            let f = format!("histogram_{metric}.png");
            render(dir, &f, |p| histogram(p, spec, layout, r, m))?;
            files.push(f);
        }
    }
    Ok(files)
}

/// A column name as part of a file name.
fn file_part(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn render(dir: &Path, file: &str, draw: impl FnOnce(&Path) -> DrawResult) -> Result<()> {
    let p = dir.join(file);
    draw(&p).map_err(|e| Error::io(&p, format!("plotting failed: {e}")))
}

/// Viridis, piecewise linear through five of its colours.
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let m = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// (min, max) of `v`; (∞, −∞) when empty.
fn extent(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

/// Log scale when every value is > 0 and they span more than two decades.
fn wants_log(v: impl Iterator<Item = f64>) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for x in v {
        if x <= 0.0 {
            return false;
        }
        lo = lo.min(x);
        hi = hi.max(x);
    }
    hi.is_finite() && lo.is_finite() && hi / lo > 100.0
}

/// The grid labels of axis `a`.
fn labels(layout: &Layout, a: usize) -> &[String] {
    match &layout.axes[a].kind {
        AxisKind::Grid { labels, .. } => labels,
        AxisKind::Draw(_) => &[],
    }
}

/// The position of grid axis `a` among the grid axes.
fn grid_pos(grid: &[usize], a: usize) -> usize {
    grid.iter().position(|&g| g == a).expect("a grid axis")
}

/// Mean over the completed cases of each grid point (None where none completed).
fn per_grid_point(layout: &Layout, r: &Results, m: usize) -> Vec<Option<f64>> {
    let mut sum = vec![0.0; layout.grid_points as usize];
    let mut n = vec![0u64; layout.grid_points as usize];
    for i in 0..r.case.len() {
        let v = r.metrics[m][i];
        if r.completed(i) && v.is_finite() {
            let g = (r.case[i] / layout.samples) as usize;
            sum[g] += v;
            n[g] += 1;
        }
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &n)| (n > 0).then(|| s / n as f64))
        .collect()
}

/// A two-axis grid: the first grid axis down, the second across; the colour is the metric
/// (the mean over the draws when there are any), log-scaled over more than two decades; grey
/// where no case completed.
fn heatmap(
    path: &Path,
    spec: &SweepSpec,
    layout: &Layout,
    r: &Results,
    m: usize,
    grid: &[usize],
) -> DrawResult {
    let (ay, ax) = (grid[0], grid[1]);
    let (ly, lx) = (labels(layout, ay), labels(layout, ax));
    let (ny, nx) = (ly.len(), lx.len());
    let cells = per_grid_point(layout, r, m);
    let vals: Vec<f64> = cells.iter().flatten().copied().collect();
    let log = wants_log(vals.iter().copied());
    let f = |v: f64| if log { v.log10() } else { v };
    let lo = vals.iter().copied().map(f).fold(f64::INFINITY, f64::min);
    let hi = vals
        .iter()
        .copied()
        .map(f)
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, span) = match (lo.is_finite(), hi > lo) {
        (false, _) => (0.0, 1.0),
        (true, true) => (lo, hi - lo),
        (true, false) => (lo - 0.5, 1.0),
    };
    let metric = &r.metric_names[m];
    let w = (160 + 90 * nx as u32).clamp(700, 1600);
    let h = (140 + 50 * ny as u32).clamp(400, 1200);
    let root = BitMapBackend::new(path, (w + 120, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(w);
    let title = format!(
        "{}: {metric}{}",
        spec.name,
        if layout.samples > 1 {
            " (mean over the draws)"
        } else {
            ""
        }
    );
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(140)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)?;
    let cat = |labels: &[String], v: f64| {
        let i = v.round();
        if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
            labels[i as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx.max(2))
        .y_labels(ny.max(2))
        .x_label_formatter(&|v| cat(lx, *v))
        .y_label_formatter(&|v| cat(ly, *v))
        .x_desc(layout.axes[ax].column.as_str())
        .y_desc(layout.axes[ay].column.as_str())
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()?;
    let stride_y = layout.grid_points as usize / ny;
    let stride_x = stride_y / nx;
    for iy in 0..ny {
        for ix in 0..nx {
            // Grid points of the two axes (any other grid axis: none, there are exactly two).
            let g = iy * stride_y + ix * stride_x;
            let (x, y) = (ix as f64, iy as f64);
            let color = match cells[g] {
                Some(v) => viridis((f(v) - lo) / span),
                None => RGBColor(190, 190, 190),
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                color.filled(),
            )))?;
            if nx * ny <= 150 {
                let text = cells[g].map_or("×".to_string(), fmt_num);
                let tc = if cells[g].is_some_and(|v| (f(v) - lo) / span > 0.6) {
                    BLACK
                } else {
                    WHITE
                };
                chart.draw_series(std::iter::once(Text::new(
                    text,
                    (x - 0.3, y + 0.1),
                    (FONT, 13).into_font().color(&tc),
                )))?;
            }
        }
    }
    // The colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(50)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..lo + span)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| fmt_num(if log { 10f64.powf(*v) } else { *v }))
        .label_style((FONT, 12))
        .draw()?;
    let steps = 64;
    for i in 0..steps {
        let a = lo + span * i as f64 / steps as f64;
        let b = lo + span * (i + 1) as f64 / steps as f64;
        cb.draw_series(std::iter::once(Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis(i as f64 / (steps - 1) as f64).filled(),
        )))?;
    }
    root.present()?;
    Ok(())
}

/// One line per label of the first non-numeric other grid axis (e.g. the controller), or one
/// line: the median over every other axis and the draws at each value of axis `a`, with the
/// min–max band.
fn lines(
    path: &Path,
    spec: &SweepSpec,
    layout: &Layout,
    r: &Results,
    m: usize,
    a: usize,
    grid: &[usize],
) -> DrawResult {
    let AxisKind::Grid {
        numbers: Some(xs),
        log: log_range,
        ..
    } = &layout.axes[a].kind
    else {
        return Ok(());
    };
    let split = grid
        .iter()
        .copied()
        .find(|&g| g != a && matches!(&layout.axes[g].kind, AxisKind::Grid { numbers: None, .. }));
    let series_labels: Vec<String> = match split {
        Some(g) => labels(layout, g).to_vec(),
        None => vec![r.metric_names[m].clone()],
    };
    let pa = grid_pos(grid, a);
    let ps = split.map(|g| grid_pos(grid, g));
    // stats[series][x] = (median, min, max)
    let mut buckets = vec![vec![Vec::new(); xs.len()]; series_labels.len()];
    for i in 0..r.case.len() {
        let v = r.metrics[m][i];
        if !(r.completed(i) && v.is_finite()) {
            continue;
        }
        let idx = layout.grid_indices(r.case[i]);
        let s = ps.map_or(0, |p| idx[p]);
        buckets[s][idx[pa]].push(v);
    }
    let stats: Vec<Vec<Option<(f64, f64, f64)>>> = buckets
        .iter_mut()
        .map(|b| {
            b.iter_mut()
                .map(|v| {
                    (!v.is_empty()).then(|| {
                        let med = super::summary::percentile(v, 0.5);
                        (med, v[0], v[v.len() - 1])
                    })
                })
                .collect()
        })
        .collect();
    let all_y: Vec<f64> = stats
        .iter()
        .flatten()
        .flatten()
        .flat_map(|&(a, b, c)| [a, b, c])
        .collect();
    let log_x = *log_range || wants_log(xs.iter().copied());
    let log_y = wants_log(all_y.iter().copied());
    let (mut x0, mut x1) = extent(xs.iter().copied());
    let (mut y0, mut y1) = extent(all_y.iter().copied());
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
        x0 -= 1.0;
    }
    (y0, y1) = crate::report::plot::padded(y0, y1, log_y);
    let metric = &r.metric_names[m];
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "{}: {metric} over {} (median, band: min–max over the other axes)",
        spec.name, layout.axes[a].column
    );
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, (FONT, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(layout.axes[a].column.as_str())
                .y_desc(metric.as_str())
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 16))
                .x_label_formatter(&|v| fmt_num(*v))
                .y_label_formatter(&|v| fmt_num(*v))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for (si, label) in series_labels.iter().enumerate() {
                let color = COLORS[si % COLORS.len()];
                let pts: Vec<(f64, (f64, f64, f64))> = xs
                    .iter()
                    .zip(&stats[si])
                    .filter_map(|(&x, s)| s.map(|s| (x, s)))
                    .collect();
                if pts.len() > 1 {
                    let mut poly: Vec<(f64, f64)> = pts.iter().map(|(x, s)| (*x, s.2)).collect();
                    poly.extend(pts.iter().rev().map(|(x, s)| (*x, s.1)));
                    chart.draw_series(std::iter::once(Polygon::new(
                        poly,
                        color.mix(0.18).filled(),
                    )))?;
                } else {
                    chart.draw_series(pts.iter().map(|(x, s)| {
                        PathElement::new([(*x, s.1), (*x, s.2)], color.stroke_width(6))
                    }))?;
                }
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|(x, s)| (*x, s.0)),
                        color.stroke_width(2),
                    ))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                    });
                chart.draw_series(
                    pts.iter()
                        .map(|(x, s)| Circle::new((*x, s.0), 3, color.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .draw()?;
        }};
    }
    match (log_x, log_y) {
        (true, true) => {
            finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
        }
        (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?),
        (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?),
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)?),
    }
    root.present()?;
    Ok(())
}

/// Histograms of the metric over the completed draws, one panel per group (the summary's
/// groups, at most 8 panels; more are drawn as one), same bins in every panel.
fn histogram(path: &Path, spec: &SweepSpec, layout: &Layout, r: &Results, m: usize) -> DrawResult {
    let (group_of, mut names) = groups(layout);
    let merged = names.len() > 8;
    if merged {
        names = vec!["all cases".into()];
    }
    let mut data = vec![Vec::new(); names.len()];
    for i in 0..r.case.len() {
        let v = r.metrics[m][i];
        if r.completed(i) && v.is_finite() {
            let g = if merged {
                0
            } else {
                group_of[((r.case[i] / layout.samples) as usize).min(group_of.len() - 1)]
            };
            data[g].push(v);
        }
    }
    let (mut lo, mut hi) = extent(data.iter().flatten().copied());
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    // Positive data over more than two decades (a few runs that failed among many that did
    // not) is binned in log10: equal bins per decade, the axis labelled with the values.
    let log = lo > 0.0 && hi / lo > 100.0;
    if log {
        for d in &mut data {
            for v in d.iter_mut() {
                *v = v.log10();
            }
        }
        (lo, hi) = (lo.log10(), hi.log10());
    }
    if hi <= lo {
        hi = lo + lo.abs().max(1e-12) * 0.1;
        lo -= lo.abs().max(1e-12) * 0.1;
    }
    let width = (hi - lo) / BINS as f64;
    let counts: Vec<Vec<u64>> = data
        .iter()
        .map(|d| {
            let mut c = vec![0u64; BINS];
            for &v in d {
                c[(((v - lo) / width) as usize).min(BINS - 1)] += 1;
            }
            c
        })
        .collect();
    let metric = &r.metric_names[m];
    let panel_h = 260u32;
    let root =
        BitMapBackend::new(path, (1000, panel_h * names.len() as u32 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "{}: {metric} over the draws ({BINS} {}bins; completed cases)",
            spec.name,
            if log { "logarithmic " } else { "" }
        ),
        (FONT, 18),
    )?;
    let areas = root.split_evenly((names.len(), 1));
    for (g, area) in areas.iter().enumerate() {
        let top = counts[g].iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .caption(format!("{} (n = {})", names[g], data[g].len()), (FONT, 15))
            .build_cartesian_2d(lo..hi, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc(metric.as_str())
            .y_desc("cases")
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .x_label_formatter(&|v| fmt_num(if log { 10f64.powf(*v) } else { *v }))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let color = COLORS[g % COLORS.len()];
        chart.draw_series(counts[g].iter().enumerate().map(|(b, &c)| {
            let x = lo + width * b as f64;
            Rectangle::new([(x, 0.0), (x + width, c as f64)], color.mix(0.75).filled())
        }))?;
    }
    root.present()?;
    Ok(())
}
