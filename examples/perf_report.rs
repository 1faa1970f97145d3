//! Reads criterion's results (`target/criterion/**/new/{benchmark,estimates,sample}.json`)
//! from the last `cargo bench` and prints the performance table and the budget ratios of
//! docs/PERFORMANCE.md, all from that one run, plus the chains' cost exponents and the
//! equal-accuracy comparison of the two chain plants (whose step-size study it runs itself:
//! deterministic simulations, not timings). Usage:
//!
//! ```sh
//! cargo bench && cargo run --release --example perf_report
//! ```
//! Exit code 1 if a budget is missed, 2 if results are missing.
//!
//! Every figure and ratio is computed from each benchmark's **fastest sample** (criterion's
//! sample i times a batch of iterations; its time per iteration is the batch's mean), with the
//! mean over all samples and its standard error printed beside it. On a shared machine the
//! disturbances only ever add time. On the project's machine the core runs slower for seconds
//! at a time (user CPU time grows with the wall clock, so it is not stolen time): one
//! benchmark's ten samples read 5.25 to 8.98 ms per iteration in one run, so a mean taken in a
//! slow spell compares badly with its neighbour's taken in a fast one.
//! The minimum is the robust estimate of the undisturbed time (J. Chen and J. Revels, "Robust
//! benchmarking in noisy environments", arXiv:1608.04295, 2016), and a ratio of two minima
//! compares the two codes, not the two spells.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use flexarm::scenario::{PlantKind, Scenario};

/// The head of each budget table.
const RATIO_HEADER: &str =
    "\n| ratio (one run, fastest samples) | measured | budget | |\n|---|---:|---:|---|";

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
    // full id → (fastest sample's ns per iteration, mean ns, standard error ns)
    let mut res: BTreeMap<String, (f64, f64, f64)> = BTreeMap::new();
    for f in files {
        let read = |p: &Path| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
        };
        let b = read(&f);
        let e = read(&f.with_file_name("estimates.json"));
        let id = b["full_id"].as_str().unwrap_or_default().to_string();
        let mean = e["mean"]["point_estimate"].as_f64().unwrap();
        // Sample i: `iters[i]` iterations in `times[i]` ns.
        // (Missing or unreadable: the mean stands in.)
        let smp: serde_json::Value = std::fs::read_to_string(f.with_file_name("sample.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let col = |k: &str| -> Vec<f64> {
            smp[k]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                .unwrap_or_default()
        };
        let fastest = col("times")
            .iter()
            .zip(col("iters"))
            .filter(|(_, n)| *n > 0.0)
            .map(|(t, n)| t / n)
            .fold(f64::INFINITY, f64::min);
        if !fastest.is_finite() {
            eprintln!("note: no samples for `{id}` (sample.json): its mean stands in");
        }
        res.insert(
            id,
            (
                if fastest.is_finite() { fastest } else { mean },
                mean,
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
    println!("| benchmark | fastest sample | mean | ± s.e. |\n|---|---:|---:|---:|");
    for (id, (f, m, se)) in &res {
        println!("| `{id}` | {} | {} | {} |", fmt(*f), fmt(*m), fmt(*se));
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
    println!("{RATIO_HEADER}");
    let plant_a = get("plant_step/analytic_rk4/0.00001");
    let tick = |c: &str| get(&format!("closed_loop/analytic_{c}/1s")).map(|v| v / TICKS_PER_S);
    line(
        "analytic closed-loop tick (sampled) / bare RK4 step",
        tick("sampled").zip(plant_a).map(|(a, b)| a / b),
        2.0,
        false,
    );
    // The sampled tick is one plant step plus one controller update (reference, law, state
    // step) plus the loop's bookkeeping: since the frictionless RK4 step became an affine map
    // the plant is the smallest of the three, so the tick is also shown against both parts.
    let ctrl = res
        .iter()
        .find(|(k, _)| k.starts_with("controller_step/barrier_ismc/"))
        .map(|(_, v)| v.0);
    if let Some(r) = tick("sampled")
        .zip(plant_a.zip(ctrl))
        .map(|(a, (p, c))| a / (p + c))
    {
        println!(
            "| analytic closed-loop tick (sampled) / (bare RK4 step + bare controller update) | {r:.3} | – | information: the loop's bookkeeping (metrics, checks, recording) |"
        );
    }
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
    // The sensor and actuator models' cost, reported without a budget: LQR's sampled tick with
    // the 1 kHz rig's models (4096-count encoders, 50 Hz filtered-difference velocities, 16-bit
    // DAC, one period of delay), with 0.01° noise added, and with SMD velocities instead of the
    // filter, each against LQR's tick on the exact state (LQR tracks on those measurements; the
    // barrier ISMC escapes, which changes what its tick computes).
    let lqr = tick("sampled_lqr");
    for (what, id) in [
        ("rig's models", "sampled_lqr_sensors_noiseless"),
        ("rig's models and noise", "sampled_lqr_sensors"),
        ("rig's models, SMD velocities", "sampled_lqr_sensors_smd"),
    ] {
        if let Some(r) = tick(id).zip(lqr).map(|(a, b)| a / b) {
            println!(
                "| analytic LQR tick (sampled) with the {what} / without | {r:.3} | – | information: what the plain models cost |"
            );
        }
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
    // The chains: cost against N, and the analytic chain against rapier's at N = 32.
    let chain = |plant: &str| -> Vec<(f64, f64)> {
        [1usize, 2, 4, 8, 16, 32]
            .iter()
            .filter_map(|&n| get(&format!("plant_step/{plant}_chain/{n}")).map(|v| (n as f64, v)))
            .collect()
    };
    let (ac, rc) = (chain("analytic"), chain("rapier"));
    if !ac.is_empty() {
        println!("\n| N | analytic chain RK4 step | rapier chain step | rapier / analytic |\n|---:|---:|---:|---:|");
        for ((n, a), (_, r)) in ac.iter().zip(&rc) {
            println!("| {n} | {} | {} | {:.1} |", fmt(*a), fmt(*r), r / a);
        }
        let fit = |pts: &[(f64, f64)]| {
            let p: Vec<(f64, f64)> = pts
                .iter()
                .filter(|(n, _)| *n >= 2.0)
                .map(|(n, v)| (n.ln(), v.ln()))
                .collect();
            let k = p.len() as f64;
            let (mx, my) = (
                p.iter().map(|q| q.0).sum::<f64>() / k,
                p.iter().map(|q| q.1).sum::<f64>() / k,
            );
            let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
            let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
            (p.len() >= 2).then(|| sxy / sxx)
        };
        println!("{RATIO_HEADER}");
        line(
            "analytic chain: fitted cost exponent over N = 2…32",
            fit(&ac),
            1.2,
            false,
        );
        if let Some(e) = fit(&rc) {
            println!("| rapier chain: fitted cost exponent over N = 2…32 | {e:.3} | – | information: its dense mass matrix |");
        }
        let at32 = ac
            .iter()
            .zip(&rc)
            .find(|((n, _), _)| *n == 32.0)
            .map(|((_, a), (_, r))| r / a);
        line(
            "N = 32: rapier chain step / analytic chain RK4 step (same h)",
            at32,
            25.0,
            true,
        );
        if let (Some((_, a1)), Some(four)) = (ac.first(), plant_a) {
            println!(
                "| N = 1: analytic chain RK4 step / 4-state RK4 step | {:.2} | – | information: N = 1 runs the 4-state model wherever it is exact |",
                a1 / four
            );
        }
        equal_accuracy(&get, &fmt);
        // The N-stage controllers: one update (evaluation + Euler step of its states) against
        // N, and the vector law against the analytic chain's RK4 step.
        let laws = [
            "vector_ismc",
            "decentralized_ismc",
            "motor_pd",
            "decoupled_lqr",
        ];
        let ctl = |law: &str| -> Vec<(f64, f64)> {
            [1usize, 2, 4, 8, 16, 32]
                .iter()
                .filter_map(|&n| {
                    get(&format!("controller_step/chain_{law}/{n}")).map(|v| (n as f64, v))
                })
                .collect()
        };
        let cols: Vec<Vec<(f64, f64)>> = laws.iter().map(|l| ctl(l)).collect();
        if !cols[0].is_empty() {
            println!("\n| N | vector ISMC | decentralized ISMC | motor PD | decoupled LQR | vector ISMC / analytic chain RK4 step |\n|---:|---:|---:|---:|---:|---:|");
            for (i, (n, v)) in cols[0].iter().enumerate() {
                let other: Vec<String> = cols[1..]
                    .iter()
                    .map(|c| c.get(i).map_or("–".into(), |p| fmt(p.1)))
                    .collect();
                let ratio = ac
                    .iter()
                    .find(|p| p.0 == *n)
                    .map_or("–".into(), |p| format!("{:.2}", v / p.1));
                println!("| {n} | {} | {} | {ratio} |", fmt(*v), other.join(" | "));
            }
            println!("{RATIO_HEADER}");
            line(
                "vector ISMC update: fitted cost exponent over N = 2…32",
                fit(&cols[0]),
                1.2,
                false,
            );
            let v32 = cols[0]
                .iter()
                .find(|p| p.0 == 32.0)
                .zip(ac.iter().find(|p| p.0 == 32.0))
                .map(|(v, a)| v.1 / a.1);
            line(
                "N = 32: vector ISMC update / analytic chain RK4 step",
                v32,
                3.0,
                false,
            );
        }
    }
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

/// The tip-angle error (rad) each chain plant makes on `scenarios/nlink/openloop_chain4_vertical.toml`
/// (the 4-stage chain under gravity, its voltage inputs held every 50 ms — slow sines of
/// 0.3–1.1 Hz, so the hold does not limit the step — over the scenario's 5 s) against the
/// analytic chain at h = 5e-5 s (RK4: converged far below these errors), for physics steps
/// h = 50 ms / n. The tip angle is the last link's absolute angle Σ y_j.
fn tip_errors(kind: PlantKind, steps_per_hold: &[u32]) -> Vec<(f64, f64)> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/nlink/openloop_chain4_vertical.toml");
    let base = Scenario::from_file(&path).expect("the shipped chain scenario");
    const HOLD: f64 = 5e-2;
    let run = |kind: PlantKind, n: u32| {
        let sc = base
            .with_plant_and(kind, |s| {
                s.timing.period_s = HOLD;
                s.output.record_every_s = HOLD;
                s.timing.substeps = n;
                s.plant.rapier.physics_step_s = HOLD / n as f64;
            })
            .expect("re-timed scenario");
        let tr = sc.run(&mut |_| {}).expect("run").trajectory;
        (0..tr.len())
            .map(|i| tr.stages.iter().map(|s| s.y[i]).sum::<f64>())
            .collect::<Vec<f64>>()
    };
    let reference = run(PlantKind::Analytic, 1000);
    steps_per_hold
        .iter()
        .map(|&n| {
            let tip = run(kind, n);
            let e = tip
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            (HOLD / n as f64, e)
        })
        .collect()
}

/// The step at which a plant's error crosses `target`, by log-log interpolation between the
/// two bracketing points of `pts` (h, error), largest h first.
fn step_for(pts: &[(f64, f64)], target: f64) -> Option<f64> {
    pts.windows(2).find_map(|w| {
        let ((h0, e0), (h1, e1)) = (w[0], w[1]);
        (e0 >= target && e1 <= target && e0 > 0.0 && e1 > 0.0).then(|| {
            let s = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            (h0.ln() + s * (h1.ln() - h0.ln())).exp()
        })
    })
}

/// The cost per simulated second of each chain plant at the step it needs for a 1e-4 rad tip
/// error on the 4-stage chain: the step from [`tip_errors`], the cost per step from this run's
/// `plant_step/*_chain/4` (a step's cost hardly depends on h).
fn equal_accuracy(get: &dyn Fn(&str) -> Option<f64>, fmt: &dyn Fn(f64) -> String) {
    const TARGET: f64 = 1e-4;
    let ra = tip_errors(PlantKind::Analytic, &[1, 2, 4, 5, 10, 20]);
    let rr = tip_errors(PlantKind::Rapier, &[10, 20, 25, 40, 50, 100]);
    println!("\nTip-angle error on the 4-stage vertical chain (5 s, inputs held every 50 ms) against the analytic chain at 5e-5 s:\n");
    println!("| h (s) | analytic chain, RK4 (rad) | | h (s) | rapier chain (rad) |\n|---:|---:|---|---:|---:|");
    for (a, r) in ra.iter().zip(&rr) {
        println!(
            "| {:.3e} | {:.3e} | | {:.3e} | {:.3e} |",
            a.0, a.1, r.0, r.1
        );
    }
    let (Some(ha), Some(hr)) = (step_for(&ra, TARGET), step_for(&rr, TARGET)) else {
        println!("\n(the errors do not bracket {TARGET:e} rad: no equal-accuracy ratio)");
        return;
    };
    let (Some(ca), Some(cr)) = (
        get("plant_step/analytic_chain/4"),
        get("plant_step/rapier_chain/4"),
    ) else {
        return;
    };
    let (sa, sr) = (ca / ha, cr / hr);
    println!(
        "\nAt a {TARGET:e} rad tip error: the analytic chain needs h = {ha:.2e} s ({} per simulated s), rapier h = {hr:.2e} s ({} per simulated s): rapier costs {:.0}× more at equal accuracy.",
        fmt(sa),
        fmt(sr),
        sr / sa
    );
}
