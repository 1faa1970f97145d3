//! `summary.md` and the plots, both from `results.csv` (so that a merge of shards writes
//! exactly what one unsharded run writes). Nothing here depends on the wall clock or the
//! thread count.
//!
//! Statistics, over the *completed* cases (status `ok` or `escaped`) of a group:
//! mean = Σv/n; p95 = the nearest-rank 95th percentile, the ⌈0.95·n⌉-th smallest value;
//! worst = the largest value (every metric of `metrics.json` is an error, an effort or a count,
//! larger is worse; `first_barrier_escape_s` is a time, read it as such). The failure rate of
//! a group is (cases not `ok`) / (cases): escapes, divergences, barrier stops and errors.

use std::fmt::Write as _;
use std::path::Path;

use super::plan::{AxisKind, Layout};
use super::results::{Results, MAX_FAILURES_LISTED, STATUSES};
use super::spec::{DrawSpec, SweepSpec};
use crate::error::{Error, Result};
use crate::text::fmt_num;

/// Groups beyond this many are summarised as one ("all cases").
const MAX_GROUPS: u64 = 32;

/// The nearest-rank p-quantile (0 < p ≤ 1) of `v` (sorted in place); NaN for an empty `v`.
pub fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let rank = (p * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// How the summary groups the rows of a sweep with draws: by grid point when there are at
/// most `MAX_GROUPS`, else all together. Returns the group of each grid point and the labels.
pub fn groups(layout: &Layout) -> (Vec<usize>, Vec<String>) {
    let g = layout.grid_points;
    if g == 1 || g > MAX_GROUPS {
        return (
            vec![0; g.min(MAX_GROUPS) as usize],
            vec!["all cases".into()],
        );
    }
    let labels = (0..g)
        .map(|gp| grid_label(layout, gp * layout.samples))
        .collect();
    ((0..g as usize).collect(), labels)
}

/// "field = label, …" of case `k`'s grid axes.
pub fn grid_label(layout: &Layout, k: u64) -> String {
    let idx = layout.grid_indices(k);
    layout
        .axes
        .iter()
        .filter_map(|a| match &a.kind {
            AxisKind::Grid { labels, .. } => Some((a, labels)),
            AxisKind::Draw(_) => None,
        })
        .zip(idx)
        .map(|((a, labels), i)| format!("{} = {}", a.column, labels[i]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The metrics worth a row: not constant over the completed cases.
fn varying(r: &Results) -> Vec<usize> {
    (0..r.metric_names.len())
        .filter(|&m| {
            let mut it = (0..r.case.len())
                .filter(|&i| r.completed(i))
                .map(|i| r.metrics[m][i])
                .filter(|v| !v.is_nan());
            match it.next() {
                Some(first) => r.case.len() < 2 || it.any(|v| v != first),
                None => false,
            }
        })
        .collect()
}

/// Writes `summary.md` into `dir` from the rows `r`; returns the file name.
pub fn write(dir: &Path, spec: &SweepSpec, layout: &Layout, r: &Results) -> Result<String> {
    let text = summary_md(spec, layout, r);
    let p = dir.join("summary.md");
    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    Ok("summary.md".to_string())
}

fn describe_axis(kind: &AxisKind) -> (String, String) {
    match kind {
        AxisKind::Grid { labels, log, .. } => {
            let shown: Vec<&str> = labels.iter().map(String::as_str).collect();
            let list = if shown.len() > 12 {
                format!(
                    "{}, … , {} ({} values)",
                    shown[..3].join(", "),
                    shown[shown.len() - 1],
                    shown.len()
                )
            } else {
                shown.join(", ")
            };
            (if *log { "grid (log)" } else { "grid" }.into(), list)
        }
        AxisKind::Draw(d) => (
            "draw".into(),
            match *d {
                DrawSpec::Uniform { low, high } => format!("uniform on [{low}, {high})"),
                DrawSpec::LogUniform { low, high } => format!("log-uniform on [{low}, {high})"),
                DrawSpec::Normal {
                    mean,
                    std,
                    min,
                    max,
                } => {
                    let w = match (min, max) {
                        (None, None) => String::new(),
                        (a, b) => format!(
                            ", truncated to [{}, {}]",
                            a.map_or("−∞".into(), |v| v.to_string()),
                            b.map_or("∞".into(), |v| v.to_string())
                        ),
                    };
                    format!("normal, mean {mean}, std {std}{w}")
                }
            },
        ),
    }
}

/// The text of `summary.md`.
pub fn summary_md(spec: &SweepSpec, layout: &Layout, r: &Results) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Sweep `{}`\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(s, "{}\n", spec.description);
    }
    let _ = writeln!(s, "Base scenario: `{}`.", spec.base);
    if !spec.set.is_empty() {
        let set = toml::to_string(&spec.set).unwrap_or_default();
        let _ = writeln!(s, "Every case also sets:\n\n```toml\n{}```", set);
    }
    let has_draw = layout.axes.iter().any(|a| !a.is_grid());
    let _ = write!(
        s,
        "\n{} cases: {} grid point(s)",
        layout.cases(),
        layout.grid_points
    );
    if has_draw {
        let _ = write!(
            s,
            " × {} draw(s), seed {}{}",
            layout.samples,
            layout.seed,
            if layout.paired {
                ", paired (every grid point sees the same draws)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(s, "; {} row(s) in results.csv.\n", r.case.len());
    s.push_str("| axis | field | column | kind | values |\n|---:|---|---|---|---|\n");
    for (i, a) in layout.axes.iter().enumerate() {
        let (kind, values) = describe_axis(&a.kind);
        let _ = writeln!(
            s,
            "| {i} | `{}` | `{}` | {kind} | {values} |",
            a.field, a.column
        );
    }
    s.push_str("\n## Status\n\n| status | cases |\n|---|---:|\n");
    for (i, st) in STATUSES.iter().enumerate() {
        let n = r.status.iter().filter(|&&x| x as usize == i).count();
        if n > 0 {
            let _ = writeln!(s, "| {st} | {n} |");
        }
    }
    if !r.failures.is_empty() {
        let _ = writeln!(
            s,
            "\n## Cases not `ok` (the first {})\n",
            r.failures.len().min(MAX_FAILURES_LISTED)
        );
        s.push_str("| case | values | status | message |\n|---:|---|---|---|\n");
        for (k, labels, st, msg) in &r.failures {
            let vals: Vec<String> = layout
                .axes
                .iter()
                .zip(labels)
                .map(|(a, l)| format!("{} = {l}", a.column))
                .collect();
            let _ = writeln!(
                s,
                "| {k} | {} | {st} | {} |",
                vals.join(", "),
                msg.replace('|', "\\|")
            );
        }
    }
    let metrics = varying(r);
    if !(0..r.case.len()).any(|i| r.completed(i)) {
        s.push_str("\nNo case completed: no metric statistics.\n");
    } else if has_draw {
        draws_section(&mut s, layout, r, &metrics);
    } else {
        grid_section(&mut s, layout, r, &metrics);
    }
    s
}

/// For a grid: each metric's best (lowest) and worst (highest) completed case.
fn grid_section(s: &mut String, layout: &Layout, r: &Results, metrics: &[usize]) {
    s.push_str("\n## Best and worst cases (completed runs; lower is better)\n\n");
    s.push_str(
        "| metric | best | case | at | worst | case | at |\n|---|---:|---:|---|---:|---:|---|\n",
    );
    for &m in metrics {
        let rows = (0..r.case.len()).filter(|&i| r.completed(i) && !r.metrics[m][i].is_nan());
        let (mut lo, mut hi): (Option<usize>, Option<usize>) = (None, None);
        for i in rows {
            let v = r.metrics[m][i];
            if lo.is_none_or(|j| v < r.metrics[m][j]) {
                lo = Some(i);
            }
            if hi.is_none_or(|j| v > r.metrics[m][j]) {
                hi = Some(i);
            }
        }
        if let (Some(lo), Some(hi)) = (lo, hi) {
            let _ = writeln!(
                s,
                "| `{}` | {} | {} | {} | {} | {} | {} |",
                r.metric_names[m],
                fmt_num(r.metrics[m][lo]),
                r.case[lo],
                grid_label(layout, r.case[lo]),
                fmt_num(r.metrics[m][hi]),
                r.case[hi],
                grid_label(layout, r.case[hi])
            );
        }
    }
}

/// For draws: per group (grid point) the failure rate, then each metric's mean, p95 and worst.
fn draws_section(s: &mut String, layout: &Layout, r: &Results, metrics: &[usize]) {
    let (group_of, labels) = groups(layout);
    let group =
        |row: usize| group_of[((r.case[row] / layout.samples) as usize).min(group_of.len() - 1)];
    s.push_str("\n## Failure rate per group (escapes, divergences, barrier stops, errors)\n\n");
    s.push_str("| group | cases |");
    for st in &STATUSES {
        let _ = write!(s, " {st} |");
    }
    s.push_str(" failure rate |\n|---|---:|");
    for _ in 0..=STATUSES.len() {
        s.push_str("---:|");
    }
    s.push('\n');
    for (g, label) in labels.iter().enumerate() {
        let rows: Vec<usize> = (0..r.case.len()).filter(|&i| group(i) == g).collect();
        if rows.is_empty() {
            continue;
        }
        let _ = write!(s, "| {label} | {} |", rows.len());
        for st in 0..STATUSES.len() {
            let _ = write!(
                s,
                " {} |",
                rows.iter().filter(|&&i| r.status[i] as usize == st).count()
            );
        }
        let fail = rows.iter().filter(|&&i| r.status[i] != 0).count();
        let _ = writeln!(s, " {:.1} % |", 100.0 * fail as f64 / rows.len() as f64);
    }
    s.push_str(
        "\n## Metrics per group (completed runs: mean, nearest-rank 95th percentile, worst)\n\n",
    );
    s.push_str("| group | metric | n | mean | p95 | worst |\n|---|---|---:|---:|---:|---:|\n");
    for (g, label) in labels.iter().enumerate() {
        for &m in metrics {
            let mut v: Vec<f64> = (0..r.case.len())
                .filter(|&i| group(i) == g && r.completed(i))
                .map(|i| r.metrics[m][i])
                .filter(|v| !v.is_nan())
                .collect();
            if v.is_empty() {
                continue;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let p95 = percentile(&mut v, 0.95);
            let worst = v[v.len() - 1];
            let _ = writeln!(
                s,
                "| {label} | `{}` | {} | {} | {} | {} |",
                r.metric_names[m],
                v.len(),
                fmt_num(mean),
                fmt_num(p95),
                fmt_num(worst)
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nearest-rank percentile by hand: of 1..=20 the 95th is the 19th value (⌈0.95·20⌉ =
    /// 19), the median the 10th; of one value, that value.
    #[test]
    fn nearest_rank_percentile() {
        let mut v: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        assert_eq!(percentile(&mut v, 0.95), 19.0);
        assert_eq!(percentile(&mut v, 0.5), 10.0);
        assert_eq!(percentile(&mut [7.0], 0.95), 7.0);
        assert!(percentile(&mut [], 0.95).is_nan());
    }
}
