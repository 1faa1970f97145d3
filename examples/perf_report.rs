//! Reads criterion's results (`target/criterion/**/new/{benchmark,estimates}.json`) from the
//! last `cargo bench` and prints the performance table and the budget ratios of
//! docs/PERFORMANCE.md, all from that one run. Usage:
//!
//! ```sh
//! cargo bench && cargo run --release --example perf_report
//! ```
//! Exit code 1 if a budget is missed, 2 if results are missing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Ticks in one simulated second at the paper's period (1e-5 s).
const TICKS_PER_S: f64 = 1e5;

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.file_name().is_some_and(|n| n == "benchmark.json")
                && p.parent().is_some_and(|d| d.ends_with("new"))
            {
                out.push(p);
            }
        }
    }
}

fn main() {
    let root = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/criterion"));
    let mut files = vec![];
    walk(&root, &mut files);
    if files.is_empty() {
        eprintln!(
            "error: no criterion results under {}: run `cargo bench` first",
            root.display()
        );
        std::process::exit(2);
    }
    // full id → (mean ns, standard error ns)
    let mut res: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for f in files {
        let read = |p: &Path| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
        };
        let b = read(&f);
        let e = read(&f.with_file_name("estimates.json"));
        let id = b["full_id"].as_str().unwrap_or_default().to_string();
        res.insert(
            id,
            (
                e["mean"]["point_estimate"].as_f64().unwrap(),
                e["mean"]["standard_error"].as_f64().unwrap(),
            ),
        );
    }
    let fmt = |ns: f64| {
        if ns < 1e3 {
            format!("{ns:.1} ns")
        } else if ns < 1e6 {
            format!("{:.2} µs", ns / 1e3)
        } else {
            format!("{:.2} ms", ns / 1e6)
        }
    };
    println!("| benchmark | mean | ± s.e. |\n|---|---:|---:|");
    for (id, (m, se)) in &res {
        println!("| `{id}` | {} | {} |", fmt(*m), fmt(*se));
    }
    let get = |id: &str| res.get(id).map(|v| v.0);
    let mut missed = false;
    let mut line = |what: &str, v: Option<f64>, limit: f64, higher_is_better: bool| match v {
        Some(v) => {
            let ok = if higher_is_better {
                v >= limit
            } else {
                v <= limit
            };
            missed |= !ok;
            println!(
                "| {what} | {v:.3} | {} {limit} | {} |",
                if higher_is_better { "≥" } else { "≤" },
                if ok { "met" } else { "**missed**" }
            );
        }
        None => println!("| {what} | – | | not measured |"),
    };
    println!("\n| ratio (one run) | measured | budget | |\n|---|---:|---:|---|");
    let plant_a = get("plant_step/analytic_rk4/0.00001");
    let tick = |c: &str| get(&format!("closed_loop/analytic_{c}/1s")).map(|v| v / TICKS_PER_S);
    line(
        "analytic closed-loop tick (sampled) / bare RK4 step",
        tick("sampled").zip(plant_a).map(|(a, b)| a / b),
        2.0,
        false,
    );
    // The continuous tick contains no bare plant step: it is one period of the joint ODE with
    // the law at every RK4 stage. Its loop overhead is budgeted like rapier's (the tick against
    // the bare joint-ODE period it contains); the joint ODE against the plant alone is shown
    // for information (4 law evaluations per period by construction).
    let ode = tick("continuous_ode");
    line(
        "analytic closed-loop tick (continuous) / bare joint-ODE period",
        tick("continuous").zip(ode).map(|(a, b)| a / b),
        1.1,
        false,
    );
    if let Some(r) = tick("continuous").zip(plant_a).map(|(a, b)| a / b) {
        println!(
            "| analytic closed-loop tick (continuous) / bare RK4 step | {r:.3} | – | information: the law runs at all 4 RK4 stages |"
        );
    }
    let rapier_step = res
        .iter()
        .find(|(k, _)| k.starts_with("plant_step/rapier_default"))
        .map(|(_, v)| v.0);
    let rapier_tick = get("closed_loop/rapier_sampled/1s").map(|v| v / TICKS_PER_S);
    line(
        "rapier closed-loop tick / bare rapier step",
        rapier_tick.zip(rapier_step).map(|(a, b)| a / b),
        1.1,
        false,
    );
    let serial = res
        .iter()
        .find(|(k, _)| k.starts_with("sweep/serial/"))
        .map(|(_, v)| v.0);
    let parallel = res
        .iter()
        .find(|(k, _)| k.starts_with("sweep/parallel/"))
        .map(|(_, v)| v.0);
    line(
        "sweep: parallel speed-up over serial",
        serial.zip(parallel).map(|(s, p)| s / p),
        1.8,
        true,
    );
    for (c, id) in [
        ("analytic continuous", "closed_loop/analytic_continuous/1s"),
        ("analytic sampled", "closed_loop/analytic_sampled/1s"),
        ("rapier sampled", "closed_loop/rapier_sampled/1s"),
    ] {
        if let Some(v) = get(id) {
            println!(
                "\nreal-time factor, {c}: {:.1}× (1 simulated s in {})",
                1e9 / v,
                fmt(v)
            );
        }
    }
    if missed {
        std::process::exit(1);
    }
}
