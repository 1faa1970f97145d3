//! The study of `docs/AS_PRINTED.md`: the paper's loop as printed (raw references, SMD started
//! at zero), solved by the stiff integrator, against the smoothed references of the shipped
//! paper scenarios.
//!
//! ```sh
//! cargo run --release --example as_printed            # tables on stdout, figures in docs/figures/
//! cargo run --release --example as_printed -- OUT_DIR # the figures elsewhere
//! ```
//!
//! Runs `scenarios/paper_{sine,square}_raw_stiff.toml` (no saturation), their `_dac` versions
//! (±10 V) and `scenarios/paper_{sine,square}.toml` (smoothed, RK4), 20 s each. Per event (t = 0
//! and each square-wave switch) it reports, from the solver's accepted steps (which resolve
//! the impulses) and the 1 ms recording grid (for the tracking error):
//! - the voltage impulse: peak |Vm| and its time after the event; its width, the time with
//!   |Vm| > 10 V (the DAC's limit) and with |Vm| > 1 % of the peak; ∫|Vm| dt over the first
//!   10 ms; |Vm| at 10 ms and the largest |Vm| from 10 ms to the next event;
//! - the tracking error e1 = y − xd: its peak after the event, the first time after that peak
//!   at which |e1| < 0.1°, and
//!   the time from which it stays below 0.1° until the next event ("settled");
//! - the largest |s1|/ε1 and |s2|/ε2 until the next event.

use std::path::{Path, PathBuf};

use flexarm::report::plot::{render_png, HLine, Panel, Series};
use flexarm::scenario::Scenario;
use flexarm::sim::RunOutput;

const EVENTS_SQUARE: [f64; 4] = [0.0, 5.0, 10.0, 15.0];
const END: f64 = 20.0;

fn scenario(root: &Path, name: &str) -> Scenario {
    Scenario::from_file(&root.join("scenarios").join(format!("{name}.toml")))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Samples (t, |Vm|, |e1| deg, |s1|/ε1, |s2|/ε2) of a run: the accepted steps' ends for a stiff
/// run, merged in time with the recording grid.
struct Samples {
    t: Vec<f64>,
    vm: Vec<f64>,
    e1: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
}

fn samples(out: &RunOutput) -> Samples {
    let d = 180.0 / std::f64::consts::PI;
    let tr = &out.trajectory;
    let st = &tr.stages[0];
    let eps = out.bands.as_ref().map_or([1.0, 1.0], |b| b[0]);
    let mut rows: Vec<(f64, f64, f64, f64, f64)> = (0..tr.t.len())
        .map(|k| {
            (
                tr.t[k],
                st.u[k].abs(),
                (st.y[k] - st.xd[k]).abs() * d,
                st.s1[k].abs() / eps[0],
                st.s2[k].abs() / eps[1],
            )
        })
        .collect();
    if let Some(log) = &out.solver {
        rows.extend(log.steps.iter().map(|s| {
            (
                s.t + s.h,
                s.u.abs(),
                s.e1.abs() * d,
                s.s_ratio[0].abs(),
                s.s_ratio[1].abs(),
            )
        }));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    Samples {
        t: rows.iter().map(|r| r.0).collect(),
        vm: rows.iter().map(|r| r.1).collect(),
        e1: rows.iter().map(|r| r.2).collect(),
        s1: rows.iter().map(|r| r.3).collect(),
        s2: rows.iter().map(|r| r.4).collect(),
    }
}

/// One event's figures (see the module doc), over [t0, t1).
struct EventStats {
    t0: f64,
    peak_vm: f64,
    t_peak: f64,
    above_10v: f64,
    above_1pct: f64,
    int_vm_10ms: f64,
    vm_at_10ms: f64,
    max_vm_after_10ms: f64,
    peak_e1: f64,
    first_below: Option<f64>,
    settled: Option<f64>,
    max_s1: f64,
    max_s2: f64,
}

fn event_stats(s: &Samples, t0: f64, t1: f64) -> EventStats {
    let idx: Vec<usize> = (0..s.t.len())
        .filter(|&i| s.t[i] >= t0 && s.t[i] < t1)
        .collect();
    let (mut peak_vm, mut t_peak) = (0.0, t0);
    for &i in &idx {
        if s.vm[i] > peak_vm {
            (peak_vm, t_peak) = (s.vm[i], s.t[i] - t0);
        }
    }
    // Time-weighted measures by the trapezoid (thresholds: the time between samples counts when
    // both ends are above).
    let (mut above_10v, mut above_1pct, mut int_vm) = (0.0, 0.0, 0.0);
    for w in idx.windows(2) {
        let (a, b) = (w[0], w[1]);
        if s.t[b] > t0 + 0.01 {
            break;
        }
        let dt = s.t[b] - s.t[a];
        int_vm += 0.5 * dt * (s.vm[a] + s.vm[b]);
        if s.vm[a] > 10.0 && s.vm[b] > 10.0 {
            above_10v += dt;
        }
        if s.vm[a] > 0.01 * peak_vm && s.vm[b] > 0.01 * peak_vm {
            above_1pct += dt;
        }
    }
    let at = |t: f64| {
        idx.iter()
            .min_by(|&&a, &&b| (s.t[a] - t).abs().total_cmp(&(s.t[b] - t).abs()))
            .map_or(f64::NAN, |&i| s.vm[i])
    };
    let max_after = idx
        .iter()
        .filter(|&&i| s.t[i] >= t0 + 0.01)
        .map(|&i| s.vm[i])
        .fold(0.0, f64::max);
    let peak_e1 = idx.iter().map(|&i| s.e1[i]).fold(0.0, f64::max);
    // After the error's peak (the raw sine starts at e1 = 0 and peaks at 0.25 s).
    let i_peak = idx.iter().position(|&i| s.e1[i] == peak_e1).unwrap_or(0);
    let first_below = idx[i_peak..]
        .iter()
        .find(|&&i| s.e1[i] < 0.1)
        .map(|&i| s.t[i] - t0);
    let first_below = if peak_e1 < 0.1 {
        Some(0.0)
    } else {
        first_below
    };
    // The first sample of the final run below 0.1° (none if the error is above it at the end).
    let last_above = idx.iter().rposition(|&i| s.e1[i] >= 0.1);
    let settled = match last_above {
        None => Some(0.0),
        Some(p) if p + 1 < idx.len() && s.t[idx[p]] < t1 - 0.05 => Some(s.t[idx[p + 1]] - t0),
        _ => None,
    };
    EventStats {
        t0,
        peak_vm,
        t_peak,
        above_10v,
        above_1pct,
        int_vm_10ms: int_vm,
        vm_at_10ms: at(t0 + 0.01),
        max_vm_after_10ms: max_after,
        peak_e1,
        first_below,
        settled,
        max_s1: idx.iter().map(|&i| s.s1[i]).fold(0.0, f64::max),
        max_s2: idx.iter().map(|&i| s.s2[i]).fold(0.0, f64::max),
    }
}

/// `paper_sine_raw_stiff` → "sine as printed", `paper_sine` → "sine smoothed".
fn pretty(name: &str) -> String {
    let kind = if name.contains("sine") {
        "sine"
    } else {
        "square"
    };
    if name.contains("raw") {
        format!("{kind} as printed (stiff)")
    } else {
        format!("{kind} smoothed (RK4)")
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("never".into(), |v| format!("{v:.3}"))
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out_dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("docs/figures"));
    std::fs::create_dir_all(&out_dir).expect("figure folder");
    let names = [
        "paper_sine_raw_stiff",
        "paper_square_raw_stiff",
        "paper_sine_raw_stiff_dac",
        "paper_square_raw_stiff_dac",
        "paper_sine",
        "paper_square",
    ];
    let runs: Vec<(String, RunOutput, f64)> = names
        .iter()
        .map(|n| {
            let sc = scenario(root, n);
            let t = std::time::Instant::now();
            let out = sc.run(&mut |_| {}).unwrap_or_else(|e| panic!("{n}: {e}"));
            (n.to_string(), out, t.elapsed().as_secs_f64())
        })
        .collect();

    println!("| run | event (s) | peak \\|Vm\\| (V) | at (s after) | \\|Vm\\| > 10 V (s) | \\|Vm\\| > 1 % of peak (s) | ∫\\|Vm\\|dt, 10 ms (V s) | \\|Vm\\| at 10 ms (V) | max \\|Vm\\| after 10 ms (V) | peak \\|e1\\| (°) | first \\|e1\\| < 0.1° (s) | settled < 0.1° (s) | max \\|s1\\|/ε1 | max \\|s2\\|/ε2 |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut all = Vec::new();
    for (name, out, _) in &runs {
        let s = samples(out);
        let events: &[f64] = if name.contains("square") {
            &EVENTS_SQUARE
        } else {
            &[0.0]
        };
        for (k, &t0) in events.iter().enumerate() {
            let t1 = events.get(k + 1).copied().unwrap_or(END);
            let e = event_stats(&s, t0, t1);
            println!(
                "| {name} | {} | {:.4e} | {:.3e} | {:.3e} | {:.3e} | {:.4} | {:.3e} | {:.3e} | {:.3} | {} | {} | {:.6} | {:.10} |",
                e.t0,
                e.peak_vm,
                e.t_peak,
                e.above_10v,
                e.above_1pct,
                e.int_vm_10ms,
                e.vm_at_10ms,
                e.max_vm_after_10ms,
                e.peak_e1,
                fmt_opt(e.first_below),
                fmt_opt(e.settled),
                e.max_s1,
                e.max_s2
            );
        }
        all.push((name.clone(), s, events.to_vec()));
    }
    println!();
    println!("| run | status | first escape (s) | rms e1 (°) | max \\|Vm\\| (V) | accepted steps | rejected | wall (s) |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for (name, out, wall) in &runs {
        let m = &out.metrics;
        let (acc, rej) = out.solver.as_ref().map_or((0, 0), |l| {
            (l.stats.accepted, l.stats.rejected + l.stats.newton_failures)
        });
        println!(
            "| {name} | {} | {} | {:.4} | {:.4e} | {acc} | {rej} | {wall:.2} |",
            out.status(),
            m.first_barrier_escape_s
                .map_or("–".into(), |t| format!("{t:.4e}")),
            m.rms_e1_deg,
            m.max_abs_vm
        );
    }

    // Figures: per event, the quantity against the time since the event, on log–log axes.
    let mut curves: Vec<(String, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)> = Vec::new();
    for (name, s, events) in &all {
        if name.ends_with("_dac") {
            continue;
        }
        for (k, &t0) in events.iter().enumerate() {
            if name.contains("square") && k > 1 {
                continue; // t = 10 and 15 s repeat the switch at 5 s
            }
            let t1 = events.get(k + 1).copied().unwrap_or(END);
            let idx: Vec<usize> = (0..s.t.len())
                .filter(|&i| s.t[i] > t0 && s.t[i] < t1)
                .collect();
            let label = format!("{}, t₀ = {t0} s", pretty(name));
            curves.push((
                label,
                idx.iter().map(|&i| s.t[i] - t0).collect(),
                idx.iter().map(|&i| s.vm[i]).collect(),
                idx.iter().map(|&i| s.e1[i]).collect(),
                idx.iter().map(|&i| (1.0 - s.s2[i]).max(1e-12)).collect(),
            ));
        }
    }
    let panel = |y: &str, which: usize, h: Vec<HLine>| Panel {
        y_label: y.into(),
        x_label: "time since the event (s)".into(),
        series: curves
            .iter()
            .map(|c| Series {
                label: c.0.clone(),
                x: &c.1,
                y: match which {
                    0 => &c.2,
                    1 => &c.3,
                    _ => &c.4,
                },
            })
            .collect(),
        hlines: h,
        x_range: None,
        log_log: true,
    };
    let figs = [
        (
            "as_printed_voltage.png",
            "The voltage the as-printed loop demands, |Vm| (V), after t = 0 and a switch",
            panel(
                "|Vm| (V)",
                0,
                vec![HLine {
                    y: 10.0,
                    label: "DAC limit 10 V".into(),
                }],
            ),
        ),
        (
            "as_printed_tracking.png",
            "Tracking error |e1| (°) after t = 0 and a switch",
            panel(
                "|e1| (°)",
                1,
                vec![HLine {
                    y: 0.1,
                    label: "0.1°".into(),
                }],
            ),
        ),
        (
            "as_printed_s2_gap.png",
            "How close s2 rides to its barrier: 1 − |s2|/ε2 after t = 0 and a switch",
            panel("1 − |s2|/ε2", 2, vec![]),
        ),
    ];
    for (file, title, p) in figs {
        let path = out_dir.join(file);
        render_png(&path, title, &[p], 1100, 480).expect("figure");
        eprintln!("wrote {}", path.display());
    }
    // s1/ε1 and s2/ε2 against time over the whole run (recording grid and steps).
    let mut lin = Vec::new();
    for (name, s, _) in &all {
        if name.ends_with("_dac") {
            continue;
        }
        lin.push((pretty(name), s));
    }
    let ratio_panel = |y: &str, which: usize| Panel {
        y_label: y.into(),
        x_label: "t (s)".into(),
        series: lin
            .iter()
            .map(|(n, s)| Series {
                label: n.clone(),
                x: &s.t,
                y: if which == 1 { &s.s1 } else { &s.s2 },
            })
            .collect(),
        hlines: vec![HLine {
            y: 1.0,
            label: "band".into(),
        }],
        x_range: None,
        log_log: false,
    };
    let path = out_dir.join("as_printed_surfaces.png");
    render_png(
        &path,
        "|s1|/ε1 and |s2|/ε2 over the run: raw references (stiff) and smoothed (RK4)",
        &[ratio_panel("|s1|/ε1", 1), ratio_panel("|s2|/ε2", 2)],
        1100,
        340,
    )
    .expect("figure");
    eprintln!("wrote {}", path.display());
}
