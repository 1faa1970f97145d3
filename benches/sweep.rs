//! A fixed batch of short analytic runs (the paper's sine, 0.2 s each, 16 stiffness scales),
//! serial and parallel (rayon): the parallel speed-up on this machine. IDs: `sweep/<mode>/16`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flexarm::scenario::Scenario;
use rayon::prelude::*;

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
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench
}
criterion_main!(benches);
