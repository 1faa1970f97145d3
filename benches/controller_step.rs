//! One update of each controller as the default sampled loop runs it: the law's evaluation at
//! the tick plus the forward-Euler step of its internal states (the discrete-time law, reusing
//! that evaluation), on seeded states along the paper's sine. IDs:
//! `controller_step/<controller label>/<period>` for every controller of the comparison set.
//! The N-stage laws on the horizontal chain of SRV02 stages (N = 1, 2, 4, 8, 16, 32), the
//! same update on seeded states near a sine per stage: `controller_step/chain_<kind>/<N>`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexarm::compare::CompareSet;
use flexarm::control::{
    init_single, BarrierIsmcGains, Controller, DecentralizedIsmc, DecoupledLqr, Eval, MotorPd,
    QuanserWeights, SmdStart, VectorIsmc,
};
use flexarm::dynamics::{ChainModel, ControlModel};
use flexarm::model::generate::{Plane, Preset};
use flexarm::plant::State;
use flexarm::reference::{RefSample, Reference};
use flexarm::scenario::Scenario;

const T: f64 = 1e-5;

/// Seeded offsets in [−0.5, 0.5) from a deterministic LCG, for states near the reference.
fn offsets(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    let base = Scenario::embedded().remove(0);
    // Seeded states near the reference: a deterministic LCG picks small offsets.
    let mut rnd = offsets(0x2545F4914F6CDD1Du64);
    let samples: Vec<(f64, State)> = (0..1024)
        .map(|i| {
            let t = 1.0 + i as f64 * 1e-3;
            let r = base.reference().sample(t);
            let (y, yd) = (r.xd + 1e-4 * rnd(), r.xd_dot + 1e-3 * rnd());
            (t, State::new(y, yd, y + 1e-3 * rnd(), yd + 1e-2 * rnd()))
        })
        .collect();
    for entry in CompareSet::embedded().unwrap().controllers {
        // The embedded set holds built-in laws only (their [controller] tables).
        let spec = entry.spec.clone().expect("a built-in law");
        let s = base.modified(|sp| sp.controller = spec).unwrap();
        let ctrl = s.controller().unwrap();
        let reference = s.reference().clone();
        let z0 = init_single(ctrl.as_ref(), 1.0, &samples[0].1, &reference.sample(1.0));
        let mut z = z0.clone();
        let mut ev = Eval::for_controller(ctrl.as_ref());
        let mut i = 0usize;
        g.bench_with_input(BenchmarkId::new(&entry.label, T), &T, |b, &h| {
            b.iter(|| {
                let (t, x) = samples[i & 1023];
                i += 1;
                ctrl.eval(t, x.as_slice(), &[reference.sample(t)], &z, &mut ev);
                black_box(ev.stages[0].u);
                // Restart every 1024 steps so the states stay bounded over any run length.
                if i & 1023 == 0 {
                    z.copy_from_slice(&z0);
                } else {
                    for (zi, di) in z.iter_mut().zip(&ev.zdot) {
                        *zi += di * h;
                    }
                }
            })
        });
    }
    g.finish();
}

/// The N-stage laws on an N-stage chain: one update (evaluation + forward-Euler step of the
/// internal states) per iteration, on 256 seeded states near a sine reference per stage.
fn bench_chain(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    for n in [1usize, 2, 4, 8, 16, 32] {
        let desc = Preset::Chain {
            stages: n,
            plane: Plane::Horizontal,
        }
        .description()
        .unwrap();
        let model = ControlModel::new(&ChainModel::new(&desc).unwrap());
        let y0 = vec![0.0; n];
        let laws: Vec<(&str, Box<dyn Controller>)> = vec![
            (
                "chain_vector_ismc",
                Box::new(VectorIsmc::new(
                    model.clone(),
                    vec![BarrierIsmcGains::default(); n],
                )),
            ),
            (
                "chain_decentralized_ismc",
                Box::new(DecentralizedIsmc::new(
                    &model,
                    &vec![BarrierIsmcGains::default(); n],
                    SmdStart::Zero,
                    0.999,
                    &y0,
                )),
            ),
            (
                "chain_motor_pd",
                Box::new(MotorPd::tuned(model.clone(), &y0)),
            ),
            (
                "chain_decoupled_lqr",
                Box::new(
                    DecoupledLqr::new(
                        &model,
                        &(0..n).map(QuanserWeights::quanser).collect::<Vec<_>>(),
                        Default::default(),
                        &y0,
                    )
                    .unwrap(),
                ),
            ),
        ];
        let refs: Vec<Reference> = (0..n)
            .map(|j| Reference::Sine {
                amplitude: 0.3,
                freq_hz: 0.2,
                phase: j as f64,
                onset: 1.0,
            })
            .collect();
        let mut rnd = offsets(0x2545F4914F6CDD1Du64 ^ n as u64);
        let samples: Vec<(f64, Vec<f64>, Vec<RefSample>)> = (0..256)
            .map(|i| {
                let t = 1.0 + i as f64 * 1e-3;
                let r: Vec<RefSample> = refs.iter().map(|rf| rf.sample(t)).collect();
                let x = r
                    .iter()
                    .flat_map(|s| {
                        let (y, yd) = (s.xd + 1e-4 * rnd(), s.xd_dot + 1e-3 * rnd());
                        [y, yd, y + 1e-3 * rnd(), yd + 1e-2 * rnd()]
                    })
                    .collect();
                (t, x, r)
            })
            .collect();
        for (label, ctrl) in &laws {
            let mut z0 = vec![0.0; ctrl.n_states()];
            ctrl.init(samples[0].0, &samples[0].1, &samples[0].2, &mut z0);
            let mut z = z0.clone();
            let mut ev = Eval::for_controller(ctrl.as_ref());
            let mut i = 0usize;
            g.bench_with_input(BenchmarkId::new(*label, n), &n, |b, _| {
                b.iter(|| {
                    let (t, x, r) = &samples[i & 255];
                    i += 1;
                    ctrl.eval(*t, x, r, &z, &mut ev);
                    black_box(ev.stages[0].u);
                    if i & 255 == 0 {
                        z.copy_from_slice(&z0);
                    } else {
                        for (zi, di) in z.iter_mut().zip(&ev.zdot) {
                            *zi += di * T;
                        }
                    }
                })
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench, bench_chain
}
criterion_main!(benches);
