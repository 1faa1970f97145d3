//! One simulated second of the paper's sine scenario, closed loop, at the default settings
//! (period 1e-5 s): throughput in simulated seconds. IDs: `closed_loop/<plant>_<coupling>/1s`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flexarm::scenario::Scenario;
use flexarm::sim::Coupling;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1));
    for coupling in [Coupling::Continuous, Coupling::Sampled] {
        let s = Scenario::embedded()
            .remove(0)
            .modified(|sp| {
                sp.timing.duration_s = 1.0;
                sp.timing.coupling = coupling;
            })
            .unwrap();
        let name = format!(
            "analytic_{}",
            if coupling == Coupling::Continuous {
                "continuous"
            } else {
                "sampled"
            }
        );
        g.bench_with_input(BenchmarkId::new(name, "1s"), &s, |b, s| {
            b.iter(|| s.run(&mut |_| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench
}
criterion_main!(benches);
