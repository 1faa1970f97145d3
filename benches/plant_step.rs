//! One plant step at the default physics step (1e-5 s, the paper scenarios' period), inputs
//! seeded, setup outside the timed part. IDs: `plant_step/<plant>/<dt>`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexarm::model::ArmParams;
use flexarm::plant::{AnalyticPlant, Plant, State};
use flexarm::scenario::Scenario;

const DT: f64 = 1e-5;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_step");
    let s = &Scenario::embedded()[0];
    let mut analytic: AnalyticPlant = s.analytic_plant();
    analytic.reset(&State::new(0.1, 0.2, 0.05, -0.3));
    let _ = ArmParams::paper();
    let mut k = 0u64;
    g.bench_with_input(BenchmarkId::new("analytic_rk4", DT), &DT, |b, &dt| {
        b.iter(|| {
            // A bounded, varying input keeps the state O(1) over billions of steps.
            let vm = 0.5 * ((k & 1023) as f64 / 512.0 - 1.0);
            analytic
                .advance(black_box(k as f64 * dt), dt, black_box(vm))
                .unwrap();
            k += 1;
            if k % 100_000 == 0 {
                analytic.reset(&State::new(0.1, 0.2, 0.05, -0.3));
            }
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench
}
criterion_main!(benches);
