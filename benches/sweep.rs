//! Parallel speed-up of batches of short analytic runs on this machine.
//!
//! - `sweep/<mode>/16`: 16 runs of the paper's sine (0.2 s each, 16 stiffness scales), serial
//!   and parallel (rayon) over resolved scenarios.
//! - `sweep_runner/<mode>/1000`: 1,000 cases of the paper's sine (0.15 s each, 1.5e4 ticks;
//!   stiffness scale 0.8…1.2) through the sweep runner (`flexarm::sweep::run::run`: case
//!   scenarios built from the TOML and resolved, run, rows streamed into results.csv, the
//!   summary written; no plots), on a one-thread rayon pool and on the default pool.
//!   Budget: parallel/serial speed-up ≥ 1.8 on 2 cores. The ratio is printed after the group
//!   (`sweep_runner: parallel speed-up …`), measured once more outside criterion, except under
//!   `cargo bench -- --test`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flexarm::scenario::Scenario;
use flexarm::sweep::{run::run, Sweep, SweepOptions};
use rayon::prelude::*;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let base = Scenario::embedded().remove(0);
    let batch: Vec<Scenario> = (0..16)
        .map(|i| {
            base.modified(|sp| {
                sp.timing.duration_s = 0.2;
                sp.plant.stiffness_scale = 0.8 + 0.4 * i as f64 / 15.0;
            })
            .unwrap()
        })
        .collect();
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.throughput(Throughput::Elements(batch.len() as u64));
    g.bench_with_input(
        BenchmarkId::new("serial", batch.len()),
        &batch,
        |b, batch| {
            b.iter(|| {
                batch
                    .iter()
                    .map(|s| s.run(&mut |_| {}).unwrap().metrics.rms_e1_deg)
                    .sum::<f64>()
            })
        },
    );
    g.bench_with_input(
        BenchmarkId::new("parallel", batch.len()),
        &batch,
        |b, batch| {
            b.iter(|| {
                batch
                    .par_iter()
                    .map(|s| s.run(&mut |_| {}).unwrap().metrics.rms_e1_deg)
                    .sum::<f64>()
            })
        },
    );
    g.finish();
    runner(c);
}

/// The 1,000-case sweep of the module doc.
const CASES: u64 = 1000;

fn runner(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = format!(
        "name = \"bench\"\nbase = \"{}\"\n[set.timing]\nduration_s = 0.15\n[[axis]]\nfield = \"plant.stiffness_scale\"\nrange = {{ from = 0.8, to = 1.2, steps = {CASES} }}\n",
        root.join("scenarios/paper_sine.toml").display()
    );
    let sweep = Sweep::from_str(&text, "bench.toml", root, "bench").unwrap();
    let out = std::env::temp_dir().join(format!("flexarm-bench-sweep-{}", std::process::id()));
    let opts = SweepOptions {
        plots: false,
        ..SweepOptions::default()
    };
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let once = |pool: Option<&rayon::ThreadPool>| {
        let go = || run(&sweep, &out, &opts).unwrap().rows;
        match pool {
            Some(p) => p.install(go),
            None => go(),
        }
    };
    let mut g = c.benchmark_group("sweep_runner");
    g.sample_size(10);
    g.throughput(Throughput::Elements(CASES));
    g.bench_function(BenchmarkId::new("serial", CASES), |b| {
        b.iter(|| once(Some(&serial)))
    });
    g.bench_function(BenchmarkId::new("parallel", CASES), |b| {
        b.iter(|| once(None))
    });
    g.finish();
    if !std::env::args().any(|a| a == "--test") {
        let time = |pool| {
            let t = std::time::Instant::now();
            once(pool);
            t.elapsed().as_secs_f64()
        };
        let (ts, tp) = (time(Some(&serial)), time(None));
        println!(
            "sweep_runner: {CASES} cases, serial {ts:.2} s, parallel {tp:.2} s on {} threads: parallel speed-up {:.2}× (budget ≥ 1.8× on 2 cores)",
            rayon::current_num_threads(),
            ts / tp
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench
}
criterion_main!(benches);
