//! Everything a run leaves behind: the resolved scenario, the trajectory (CSV), the metrics
//! (JSON), the plots (PNG), the animation (GIF, on request), and the summary table printed on
//! the terminal. Every file is
//! written atomically (a temporary file in the same folder, then a rename), so an interrupted
//! run never leaves a half-written result.

pub mod animate;
pub mod plot;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::{RunOutput, Trajectory};
use crate::text::deg;
use plot::{HLine, Panel, Series};

/// Writes `bytes` to `path` atomically: a temporary sibling file, flushed, then renamed over
/// `path`. Creates the parent folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    with_atomic(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::io(tmp, e))
    })
}

/// Runs `write` on a temporary sibling path, then renames it over `path`; removes the
/// temporary file if `write` fails.
pub fn with_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .ok_or_else(|| Error::Usage(format!("{}: not a file path", path.display())))?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Keep the extension last: plotters picks the image format from it.
    let tmp = dir.join(format!(
        ".{}.tmp{}.{ext}",
        name.to_string_lossy(),
        std::process::id()
    ));
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e)),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// `trajectory.csv`: the columns of [`crate::signals::columns`] (for the SRV02:
/// `t,xd,y,alpha,theta,y_dot,theta_dot,vm,s1,s2`), SI units (s, rad, rad/s, V or A; s1 and s2
/// in rad/s, empty for controllers without sliding variables). Numbers use Rust's shortest
/// round-trip formatting (see [`push_number`]), so the file is exact and byte-identical between
/// identical runs.
pub fn trajectory_csv(t: &Trajectory, with_surfaces: bool) -> String {
    let cols = crate::signals::columns(t);
    let mut out = String::with_capacity(t.len() * (16 * cols.len() + 4) + 64);
    out.push_str(&cols.join(","));
    out.push('\n');
    for i in 0..t.len() {
        push_number(&mut out, t.t[i]);
        for st in &t.stages {
            for sig in &crate::signals::STAGE_SIGNALS {
                out.push(',');
                if with_surfaces || !sig.surfaces {
                    push_number(&mut out, (sig.get)(st)[i]);
                }
            }
        }
        if let Some(tip) = &t.tip {
            for c in tip {
                out.push(',');
                push_number(&mut out, c[i]);
            }
        }
        out.push('\n');
    }
    out
}

/// The columns of [`trajectory_csv`] as (name, values), in its order; the sliding variables
/// only `with_surfaces` (a law without them leaves those columns empty in the file).
pub fn trajectory_columns(t: &Trajectory, with_surfaces: bool) -> Vec<(String, Vec<f64>)> {
    let mut names = crate::signals::columns(t).into_iter();
    let mut cols = Vec::new();
    let mut push = |values: &[f64], keep: bool| {
        let name = names.next().expect("one name per column");
        if keep {
            cols.push((name, values.to_vec()));
        }
    };
    push(&t.t, true);
    for st in &t.stages {
        for sig in &crate::signals::STAGE_SIGNALS {
            push((sig.get)(st), with_surfaces || !sig.surfaces);
        }
    }
    if let Some(tip) = &t.tip {
        for c in tip {
            push(c, true);
        }
    }
    cols
}

/// Shortest round-trip decimal: plain (`0.61`) for 1e-4 ≤ |v| < 1e15 and 0, scientific
/// (`4.8e-17`) otherwise, where the plain form would spell out many zeros. Both forms parse back
/// to the same f64.
pub fn push_number(out: &mut String, v: f64) {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// `metrics.json`: the metrics plus the run's identity and how it ended.
pub fn metrics_json(scenario: &Scenario, plant: &str, out: &RunOutput) -> String {
    let map: serde_json::Map<String, serde_json::Value> =
        metrics_entries(scenario, plant, out).into_iter().collect();
    serde_json::to_string_pretty(&serde_json::Value::Object(map)).expect("JSON map serialises")
        + "\n"
}

/// The key/value pairs of `metrics.json`, in its order (the sweep's `results.csv` takes its
/// metric columns from them).
pub fn metrics_entries(
    scenario: &Scenario,
    plant: &str,
    out: &RunOutput,
) -> Vec<(String, serde_json::Value)> {
    let mut map: Vec<(String, serde_json::Value)> = Vec::new();
    insert(&mut map, "scenario", scenario.spec.name.clone().into());
    insert(&mut map, "plant", plant.into());
    insert(&mut map, "controller", out.controller.clone().into());
    insert(&mut map, "completed", out.stopped.is_none().into());
    insert(
        &mut map,
        "stop_reason",
        out.stopped.as_ref().map(|e| e.to_string()).into(),
    );
    for (k, v) in Metrics::run_entries(&out.metrics, &out.stage_metrics, out.max_tip_error) {
        insert(&mut map, &k, v);
    }
    if let Some(log) = &out.solver {
        let (hmin, hmax) = log.step_range();
        let st = &log.stats;
        insert(&mut map, "stiff_steps_accepted", st.accepted.into());
        insert(
            &mut map,
            "stiff_steps_rejected",
            (st.rejected + st.newton_failures).into(),
        );
        insert(&mut map, "stiff_min_step_s", hmin.into());
        insert(&mut map, "stiff_max_step_s", hmax.into());
        insert(&mut map, "stiff_f_evals", st.f_evals.into());
        insert(&mut map, "stiff_handover_s", log.handover.into());
    }
    if let Some((log, dropped)) = &out.contacts {
        let max = |f: fn(&crate::plant::ContactEvent) -> f64| log.iter().map(f).fold(0.0, f64::max);
        insert(&mut map, "contacts", (log.len() as u64 + dropped).into());
        insert(
            &mut map,
            "contact_first_s",
            log.first().map(|e| e.t_start).into(),
        );
        insert(
            &mut map,
            "contact_max_penetration_m",
            max(|e| e.max_penetration).into(),
        );
        insert(
            &mut map,
            "contact_max_impulse_ns",
            max(|e| e.impulse).into(),
        );
        insert(
            &mut map,
            "contact_peak_force_n",
            max(|e| e.peak_force).into(),
        );
    }
    map
}

fn insert(map: &mut Vec<(String, serde_json::Value)>, k: &str, v: serde_json::Value) {
    map.push((k.to_string(), v));
}

/// `contacts.csv`: one row per contact episode with an end stop (`docs/OUTPUTS.md`): SI units,
/// rates in rad/s, the stop's index in `[[plant.end_stops]]`.
pub fn contacts_csv(log: &[crate::plant::ContactEvent]) -> String {
    let mut s = String::from(
        "stop,t_start_s,t_end_s,impulse_ns,peak_force_n,max_penetration_m,rate_in_rad_s,rate_out_rad_s,ongoing\n",
    );
    for e in log {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            e.stop,
            e.t_start,
            e.t_end,
            e.impulse,
            e.peak_force,
            e.max_penetration,
            e.rate_in,
            e.rate_out,
            e.ongoing
        ));
    }
    s
}

/// The run's folder `<out>/<scenario name>[-<plant>]` ([`Scenario::output_name`]).
pub fn run_dir(out: &Path, scenario: &Scenario) -> PathBuf {
    out.join(scenario.output_name())
}

/// Writes every output of one run into `dir`; returns the files written. The folder is
/// written whole: into a temporary sibling folder first, which then replaces `dir`, so `dir`
/// never mixes files of two runs (e.g. new CSV next to old plots) and an interrupted run leaves
/// the previous results intact.
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    plant: &str,
    out: &RunOutput,
    plots: bool,
) -> Result<Vec<PathBuf>> {
    write_run_animated(dir, scenario, plant, out, plots, false)
}

/// [`write_run`], and with `animate` also the animation `arm.gif` ([`animate::write_gif`]).
pub fn write_run_animated(
    dir: &Path,
    scenario: &Scenario,
    plant: &str,
    out: &RunOutput,
    plots: bool,
    animate: bool,
) -> Result<Vec<PathBuf>> {
    let names = in_temp_dir(dir, |tmp| {
        let mut names = Vec::new();
        let mut put = |file: &str, text: String| -> Result<()> {
            write_atomic(&tmp.join(file), text.as_bytes())?;
            names.push(file.to_string());
            Ok(())
        };
        put("scenario.toml", scenario.resolved_toml())?;
        put(
            "trajectory.csv",
            trajectory_csv(&out.trajectory, out.bands.is_some()),
        )?;
        put("metrics.json", metrics_json(scenario, plant, out))?;
        if let Some(log) = &out.solver {
            put("steps.csv", crate::sim::stiff::steps_csv(log))?;
        }
        if let Some((log, _)) = &out.contacts {
            put("contacts.csv", contacts_csv(log))?;
        }
        if plots && !out.trajectory.is_empty() {
            let title = format!("{} ({plant})", scenario.spec.name);
            let files = if out.trajectory.stages.len() == 1 {
                write_run_plots(tmp, &title, out)?
            } else {
                write_chain_plots(tmp, &title, out)?
            };
            for f in files {
                names.push(
                    f.file_name()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into_owned(),
                );
            }
        }
        if animate && !out.trajectory.is_empty() {
            let cols = trajectory_columns(&out.trajectory, out.bands.is_some());
            animate::write_gif(
                &tmp.join(animate::GIF_NAME),
                scenario,
                &cols,
                &animate::AnimateOptions::default(),
            )?;
            names.push(animate::GIF_NAME.to_string());
        }
        Ok(names)
    })?;
    Ok(names.into_iter().map(|n| dir.join(n)).collect())
}

/// Runs `write` on a fresh temporary sibling folder of `dir`, then replaces `dir` by it (so
/// `dir` never mixes the files of two writes, and an interrupted one leaves the previous
/// folder intact); removes the temporary folder if `write` fails.
pub fn in_temp_dir<T>(dir: &Path, write: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
    let name = dir
        .file_name()
        .ok_or_else(|| Error::Usage(format!("{}: not a folder path", dir.display())))?;
    let parent = dir
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = parent.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    let value = match write(&tmp) {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    replace_dir(&tmp, dir)?;
    Ok(value)
}

/// Replaces the folder `dir` (if any) by the finished folder `from`, a sibling of it.
pub fn replace_dir(from: &Path, dir: &Path) -> Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    std::fs::rename(from, dir).map_err(|e| Error::io(dir, e))
}

fn ser<'a>(label: &str, x: &'a [f64], y: &'a [f64]) -> Series<'a> {
    Series {
        label: label.into(),
        x,
        y,
    }
}

/// ±ε band lines for a sliding-variable panel.
fn band(e: f64) -> Vec<HLine> {
    vec![
        HLine {
            y: e,
            label: "±ε".into(),
        },
        HLine {
            y: -e,
            label: String::new(),
        },
    ]
}

/// One panel per stage.
fn per_stage<'a>(n: usize, f: impl Fn(usize) -> Panel<'a>) -> Vec<Panel<'a>> {
    (0..n).map(f).collect()
}

/// Renders each (file name, title, panels) figure into `dir`; returns the files.
fn render_figures(dir: &Path, figs: &[(&str, String, Vec<Panel>)]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for (name, title, panels) in figs {
        let p = dir.join(name);
        with_atomic(&p, |tmp| plot::render_png(tmp, title, panels, 1100, 340))?;
        files.push(p);
    }
    Ok(files)
}

/// The paper's Figs. 3–10 for one run: tracking (xd, y), deflection α, error e1, voltage Vm,
/// and the sliding variables with their ±ε bands.
pub fn write_run_plots(dir: &Path, title: &str, out: &RunOutput) -> Result<Vec<PathBuf>> {
    let tr = &out.trajectory;
    let st = &tr.stages[0];
    let t = &tr.t;
    let (xd, y, alpha) = (deg(&st.xd), deg(&st.y), deg(&st.alpha));
    let e1: Vec<f64> = y.iter().zip(&xd).map(|(a, b)| a - b).collect();
    let s = |label: &str, y| ser(label, t, y);
    let mut figs: Vec<(&str, String, Vec<Panel>)> = vec![
        (
            "tracking.png",
            format!("{title}: tip tracking and deflection"),
            vec![
                Panel::time(
                    "angle (deg)",
                    vec![s("xd (reference)", &xd), s("y = θ + α (tip)", &y)],
                ),
                Panel::time("α (deg)", vec![s("α", &alpha)]),
            ],
        ),
        (
            "error.png",
            format!("{title}: tracking error e1 = y − xd"),
            vec![Panel::time("e1 (deg)", vec![s("e1", &e1)])],
        ),
        (
            "voltage.png",
            format!("{title}: motor voltage"),
            vec![Panel::time("Vm (V)", vec![s("Vm", &st.u)])],
        ),
    ];
    // Zoomed views of the start, as in the paper's insets.
    let zoom_end = (t.last().copied().unwrap_or(0.0)).min(0.5);
    if zoom_end > 0.0 {
        let mut p = Panel::time("α (deg), first 0.5 s", vec![s("α", &alpha)]);
        p.x_range = Some((0.0, zoom_end));
        let mut q = Panel::time("Vm (V), first 0.5 s", vec![s("Vm", &st.u)]);
        q.x_range = Some((0.0, zoom_end));
        figs.push((
            "start_zoom.png",
            format!("{title}: the first {zoom_end} s"),
            vec![p, q],
        ));
    }
    if let Some(b) = &out.bands {
        let [e1b, e2b] = b[0];
        let mut p1 = Panel::time("s1 (rad/s)", vec![s("s1", &st.s1)]);
        p1.hlines = band(e1b);
        let mut p2 = Panel::time("s2 (rad/s)", vec![s("s2", &st.s2)]);
        p2.hlines = band(e2b);
        figs.push((
            "sliding.png",
            format!("{title}: sliding variables and their barrier bands"),
            vec![p1, p2],
        ));
    }
    render_figures(dir, &figs)
}

/// The figures of an N-stage run, one per quantity with a panel per stage: link angles with
/// their references (`tracking.png`), deflections (`deflection.png`), inputs (`input.png`),
/// the sliding variables when the controller has them (`sliding.png`), and the tip's path in
/// the plane it moves in (`tip_path.png`).
pub fn write_chain_plots(dir: &Path, title: &str, out: &RunOutput) -> Result<Vec<PathBuf>> {
    let tr = &out.trajectory;
    let t = &tr.t;
    let degs: Vec<[Vec<f64>; 3]> = tr
        .stages
        .iter()
        .map(|st| [deg(&st.xd), deg(&st.y), deg(&st.alpha)])
        .collect();
    let n = tr.stages.len();
    let mut figs: Vec<(&str, String, Vec<Panel>)> = vec![
        (
            "tracking.png",
            format!("{title}: link angles y_j and references xd_j"),
            per_stage(n, |j| {
                Panel::time(
                    &format!("stage {}: angle (deg)", j + 1),
                    vec![ser("xd", t, &degs[j][0]), ser("y = θ + α", t, &degs[j][1])],
                )
            }),
        ),
        (
            "deflection.png",
            format!("{title}: deflections α_j"),
            per_stage(n, |j| {
                Panel::time(
                    &format!("stage {}: α (deg)", j + 1),
                    vec![ser("α", t, &degs[j][2])],
                )
            }),
        ),
        (
            "input.png",
            format!("{title}: inputs u_j (V, or A for a current drive)"),
            per_stage(n, |j| {
                Panel::time(
                    &format!("stage {}: u", j + 1),
                    vec![ser("u", t, &tr.stages[j].u)],
                )
            }),
        ),
    ];
    if let Some(b) = &out.bands {
        figs.push((
            "sliding.png",
            format!("{title}: sliding variables and their barrier bands"),
            per_stage(n, |j| {
                let st = &tr.stages[j];
                let mut p = Panel::time(
                    &format!("stage {}: s (rad/s)", j + 1),
                    vec![ser("s1", t, &st.s1), ser("s2", t, &st.s2)],
                );
                p.hlines = band(b[j][0].max(b[j][1]));
                p
            }),
        ));
    }
    if let Some(tip) = &tr.tip {
        // The plane of the motion: the two world axes along which the tip moves most.
        let spread = |v: &[f64]| {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            hi - lo
        };
        let mut axes = [0usize, 1, 2];
        axes.sort_by(|&a, &b| spread(&tip[b]).total_cmp(&spread(&tip[a])));
        let (a, b) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
        let names = ["x", "y", "z"];
        let mut p = Panel::time(
            &format!("tip {} (m)", names[b]),
            vec![ser("tip path", &tip[a], &tip[b])],
        );
        p.x_label = format!("tip {} (m)", names[a]);
        figs.push(("tip_path.png", format!("{title}: the tip's path"), vec![p]));
    }
    render_figures(dir, &figs)
}

/// One row of the summary table.
#[derive(Clone, Debug)]
pub struct SummaryRow {
    pub scenario: String,
    pub plant: String,
    pub controller: String,
    pub metrics: Metrics,
    pub status: String,
}

/// The summary table, Markdown-compatible, one row per run.
pub fn summary_table(rows: &[SummaryRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| scenario | plant | controller | max abs e1 (deg) | max abs e1, t ≥ {} s | rms e1 (deg) | max abs α (deg) | max abs α, t ≥ {} s | max abs Vm (V) | max abs s1/ε1 | max abs s2/ε2 | escapes (first, s) | status |",
        rows.first().map_or(0.5, |r| r.metrics.config.e1_after),
        rows.first().map_or(1.0, |r| r.metrics.config.alpha_after)
    );
    s.push_str("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|\n");
    // A ratio of a run that escaped can reach 1e300: scientific notation from 1e6 on, where
    // three decimals would print hundreds of digits.
    let opt = |v: Option<f64>| {
        v.map_or("–".to_string(), |v| {
            if v.abs() < 1e6 {
                format!("{v:.3}")
            } else {
                format!("{v:.3e}")
            }
        })
    };
    let opt4 = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
    for r in rows {
        let m = &r.metrics;
        let esc = match m.first_barrier_escape_s {
            Some(t) => format!("{} ({t:.6})", m.barrier_escapes),
            None => "0".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {} | {:.4} | {:.4} | {} | {:.3} | {} | {} | {} | {} |",
            r.scenario,
            r.plant,
            r.controller,
            m.max_abs_e1_deg,
            opt4(m.max_abs_e1_deg_after),
            m.rms_e1_deg,
            m.max_abs_alpha_deg,
            opt4(m.max_abs_alpha_deg_after),
            m.max_abs_vm,
            opt(m.max_abs_s1_ratio),
            opt(m.max_abs_s2_ratio),
            esc,
            r.status
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary writes an exploded s ratio (an escaped run's 6.75e306) in scientific
    /// notation, an ordinary one with three decimals, and a missing one as a dash.
    #[test]
    fn summary_ratios_stay_short() {
        let m = |r: Option<f64>| {
            let mut m = crate::metrics::MetricsAcc::new(Default::default(), true).finish();
            m.max_abs_s1_ratio = r;
            m.max_abs_s2_ratio = Some(0.25);
            m
        };
        for (r, want) in [
            (Some(6.75e306), "6.750e306"),
            (Some(0.5), "0.500"),
            (None, "–"),
        ] {
            let t = summary_table(&[SummaryRow {
                scenario: "x".into(),
                plant: "analytic".into(),
                controller: "lqr".into(),
                metrics: m(r),
                status: "ok".into(),
            }]);
            let row = t.lines().nth(2).unwrap();
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            assert_eq!(cells[10], want, "{row}");
            assert_eq!(cells[11], "0.250", "{row}");
        }
    }

    /// Every number written parses back to the same f64, in either notation.
    #[test]
    fn csv_numbers_round_trip() {
        for v in [
            0.0,
            -0.0,
            0.61,
            -1e-5,
            4.8e-17,
            1e-4,
            123456.789,
            1e15,
            -3.3e200,
            f64::MIN_POSITIVE,
        ] {
            let mut s = String::new();
            push_number(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
            assert!(s.len() <= 24, "{s} is long");
        }
    }
}
