//! One update of each controller: the output evaluation at the tick plus the RK4 integration of
//! its internal states over one period (what the sampled loop does per tick). IDs:
//! `controller_step/<controller>/<period>`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexarm::plant::State;
use flexarm::scenario::Scenario;

const T: f64 = 1e-5;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    let s = &Scenario::embedded()[0];
    let ctrl = s.controller().unwrap();
    // Seeded states along the paper's sine: a deterministic LCG picks small offsets.
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let samples: Vec<(f64, State)> = (0..1024)
        .map(|i| {
            let t = 1.0 + i as f64 * 1e-3;
            let r = s.reference.sample(t);
            (
                t,
                State::new(
                    r.xd + 1e-4 * rnd(),
                    r.xd_dot + 1e-3 * rnd(),
                    r.xd + 1e-3 * rnd(),
                    r.xd_dot + 1e-2 * rnd(),
                ),
            )
        })
        .collect();
    let mut z = ctrl.init(1.0, &samples[0].1, &s.reference.sample(1.0));
    let mut i = 0usize;
    g.bench_with_input(BenchmarkId::new(ctrl.name(), T), &T, |b, &h| {
        b.iter(|| {
            let (t, x) = samples[i & 1023];
            i += 1;
            let ev = ctrl.eval(t, &x, &s.reference.sample(t), &z);
            black_box(ev.vm);
            // RK4 over the period with the sample held.
            let f = |tt: f64, zz: &flexarm::control::CtrlState| {
                ctrl.eval(tt, &x, &s.reference.sample(tt), zz).zdot
            };
            let k1 = f(t, &z);
            let k2 = f(t + h / 2.0, &(z + k1 * (h / 2.0)));
            let k3 = f(t + h / 2.0, &(z + k2 * (h / 2.0)));
            let k4 = f(t + h, &(z + k3 * h));
            let zn = z + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            // Keep z bounded: restart from the first sample's state every 1024 steps.
            z = if i & 1023 == 0 {
                ctrl.init(t, &x, &s.reference.sample(t))
            } else {
                zn
            };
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
