//! The control-period study of `docs/NLINK.md`: the longest sampling period at which each
//! barrier ISMC law keeps |s| < ε on N = 1, 2 and 4 stages.
//!
//! ```sh
//! cargo run --release --example nlink_study            # table on stdout, figure in docs/figures/
//! cargo run --release --example nlink_study -- OUT_DIR # the figure elsewhere
//! ```
//!
//! Arms: N = 1 `scenarios/paper_sine.toml` (the SRV02), N = 2 `scenarios/nlink/track_sine_2dsfl.toml`
//! (the 2DSFL), N = 4 `scenarios/nlink/track_sine_chain4_vertical.toml` (4 SRV02 stages under
//! gravity), each with its own reference and disturbance, sampled (zero-order hold, forward-Euler controller states) for 3 s at the
//! periods below, with the vector law at the shipped λ2 = 1 and at the paper's λ2 = 0.01, and
//! the decentralized law at λ2 = 1. Periods above the SMD's forward-Euler limit 2/(ko γo) =
//! 2e-5 s run with `timing.allow_unstable_step = true`, to show what the limit means.

use std::path::{Path, PathBuf};

use flexarm::control::BarrierIsmcGains;
use flexarm::report::plot::{render_png, HLine, Panel, Series};
use flexarm::scenario::{ControllerSpec, PerStage, Scenario};
use flexarm::sim::Coupling;
use rayon::prelude::*;

const PERIODS: [f64; 7] = [2.5e-6, 5e-6, 1e-5, 1.5e-5, 2e-5, 2.5e-5, 3e-5];
/// Recording interval, s: a whole multiple of every period.
const RECORD: f64 = 3e-3;
const DURATION: f64 = 3.0;

fn law(kind: &str, lambda2: f64) -> ControllerSpec {
    let gains = PerStage::One(BarrierIsmcGains {
        lambda2,
        ..Default::default()
    });
    match kind {
        "vector_ismc" => ControllerSpec::VectorIsmc(flexarm::scenario::VectorIsmcSpec {
            gains,
            ..Default::default()
        }),
        _ => ControllerSpec::DecentralizedIsmc(flexarm::scenario::DecentralizedIsmcSpec {
            gains,
            ..Default::default()
        }),
    }
}

struct Case {
    n: usize,
    label: &'static str,
    period: f64,
    s1: f64,
    s2: f64,
    escapes: u64,
    e1: f64,
    stopped: bool,
}

fn main() -> flexarm::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out: PathBuf = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("docs/figures"));
    let arms = [
        (1usize, "scenarios/paper_sine.toml"),
        (2, "scenarios/nlink/track_sine_2dsfl.toml"),
        (4, "scenarios/nlink/track_sine_chain4_vertical.toml"),
    ];
    let laws: [(&'static str, &str, f64); 3] = [
        ("vector λ2 = 1", "vector_ismc", 1.0),
        ("vector λ2 = 0.01 (Table 2)", "vector_ismc", 0.01),
        ("decentralized λ2 = 1", "decentralized_ismc", 1.0),
    ];
    let mut jobs = vec![];
    for (n, file) in arms {
        let base = Scenario::from_file(&root.join(file))?;
        for (label, kind, l2) in laws {
            for period in PERIODS {
                let sc = base.modified(|s| {
                    s.controller = law(kind, l2);
                    s.timing.coupling = Coupling::Sampled;
                    s.timing.period_s = period;
                    s.timing.substeps = 1;
                    s.timing.duration_s = DURATION;
                    s.timing.allow_unstable_step = true;
                    s.output.record_every_s = RECORD;
                })?;
                jobs.push((n, label, period, sc));
            }
        }
    }
    eprintln!("{} runs of {DURATION} s…", jobs.len());
    let cases: Vec<Case> = jobs
        .par_iter()
        .map(|(n, label, period, sc)| {
            let o = sc.run(&mut |_| {}).expect("the study's scenarios resolve");
            let m = &o.metrics;
            Case {
                n: *n,
                label,
                period: *period,
                s1: m.max_abs_s1_ratio.unwrap_or(f64::NAN),
                s2: m.max_abs_s2_ratio.unwrap_or(f64::NAN),
                escapes: m.barrier_escapes,
                e1: m.max_abs_e1_deg_after.unwrap_or(m.max_abs_e1_deg),
                stopped: o.stopped.is_some(),
            }
        })
        .collect();
    println!("| N | law | period (s) | max abs s1/ε1 | max abs s2/ε2 | escapes | max abs e1 after 0.5 s (°) | |");
    println!("|---:|---|---:|---:|---:|---:|---:|---|");
    for c in &cases {
        let f = flexarm::text::fmt_num;
        println!(
            "| {} | {} | {:.1e} | {} | {} | {} | {} | {} |",
            c.n,
            c.label,
            c.period,
            f(c.s1),
            f(c.s2),
            c.escapes,
            f(c.e1),
            if c.stopped { "diverged" } else { "" }
        );
    }
    println!("\nLongest period with |s| < ε throughout (no escape, finite):\n");
    println!("| law | N = 1 | N = 2 | N = 4 |\n|---|---:|---:|---:|");
    for (label, _, _) in laws {
        let cells: Vec<String> = arms
            .iter()
            .map(|(n, _)| {
                cases
                    .iter()
                    .filter(|c| c.n == *n && c.label == label && c.escapes == 0 && !c.stopped)
                    .map(|c| c.period)
                    .fold(None, |a: Option<f64>, p| Some(a.map_or(p, |a| a.max(p))))
                    .map_or("none".to_string(), |p| format!("{p:.1e} s"))
            })
            .collect();
        println!("| {label} | {} |", cells.join(" | "));
    }
    // Figure: max |s2|/ε2 against the period, one panel per N.
    let data: Vec<Vec<(Vec<f64>, Vec<f64>)>> = arms
        .iter()
        .map(|(n, _)| {
            laws.iter()
                .map(|(label, _, _)| {
                    let pts: Vec<&Case> = cases
                        .iter()
                        .filter(|c| c.n == *n && c.label == *label)
                        .collect();
                    (
                        pts.iter().map(|c| c.period).collect(),
                        pts.iter()
                            .map(|c| if c.stopped { 1e6 } else { c.s2.min(1e6) })
                            .collect(),
                    )
                })
                .collect()
        })
        .collect();
    let panels: Vec<Panel> = arms
        .iter()
        .zip(&data)
        .map(|((n, file), series)| Panel {
            y_label: format!("N = {n}: max |s2|/ε2"),
            x_label: format!("control period (s); {file}"),
            series: laws
                .iter()
                .zip(series)
                .map(|((label, _, _), (x, y))| Series {
                    label: label.to_string(),
                    x,
                    y,
                })
                .collect(),
            hlines: vec![HLine {
                y: 1.0,
                label: "|s2| = ε2".into(),
            }],
            x_range: None,
            log_log: true,
        })
        .collect();
    std::fs::create_dir_all(&out).map_err(|e| flexarm::Error::Io {
        path: out.clone(),
        message: e.to_string(),
    })?;
    let fig = out.join("nlink_periods.png");
    render_png(
        &fig,
        "Barrier ISMC laws: the motor loop's surface against the control period (diverged runs drawn at 1e6)",
        &panels,
        1100,
        360,
    )?;
    eprintln!("figure: {}", fig.display());
    Ok(())
}
