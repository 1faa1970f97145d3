//! One plant step at the default physics step (1e-5 s, the paper scenarios' period), inputs
//! seeded, setup outside the timed part. IDs: `plant_step/<plant>/<dt>`: `analytic_rk4`, and
//! `rapier_default` (the scenario default) plus every variant of the rapier plant as
//! `rapier_<spring>_<damping>_<inputs>_<substeps>`; and for the `chain` preset (N identical
//! SRV02 stages, N = 1, 2, 4, 8, 16, 32, h = 1e-4 s): `plant_step/analytic_chain/<N>` (one RK4
//! step of the articulated-body model), `plant_step/rapier_chain/<N>` (one rapier physics step,
//! default options) and `plant_step/rapier_chain_pipeline/<N>` (N = 1, 8: the same step through
//! rapier's whole `PhysicsPipeline::step`, `RapierPlant::set_full_pipeline`; same bits), for
//! the cost of its bookkeeping.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexarm::dynamics::ChainModel;
use flexarm::model::generate::{Plane, Preset};
use flexarm::model::{ArmDescription, Disturbance};
use flexarm::plant::rapier::{RapierOptions, RapierPlant};
use flexarm::plant::{AnalyticChainPlant, AnalyticPlant, Plant, State};
use flexarm::scenario::Scenario;

/// Steps `plant` once per iteration with a bounded, varying input that keeps the state O(1).
fn step_loop(b: &mut criterion::Bencher, plant: &mut dyn Plant, dt: f64) {
    let x0 = State::new(0.1, 0.2, 0.05, -0.3);
    plant.reset(x0.as_slice()).unwrap();
    let mut k = 0u64;
    b.iter(|| {
        let vm = 0.5 * ((k & 1023) as f64 / 512.0 - 1.0);
        plant
            .advance(black_box(k as f64 * dt), dt, &[black_box(vm)])
            .unwrap();
        k += 1;
        if k % 100_000 == 0 {
            plant.reset(x0.as_slice()).unwrap();
        }
    })
}

fn variant_name(o: &RapierOptions) -> String {
    let [sp, da, inp] = flexarm::text::rapier_choices(o);
    let inp = if inp == "step start" { "start" } else { "mid" };
    format!("rapier_{sp}_{da}_{inp}_{}", o.solver_substeps)
}

const DT: f64 = 1e-5;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_step");
    let s = &Scenario::embedded()[0];
    let mut analytic: AnalyticPlant = s.analytic_plant();
    g.bench_with_input(BenchmarkId::new("analytic_rk4", DT), &DT, |b, &dt| {
        step_loop(b, &mut analytic, dt)
    });
    let arm = s.arm.with_stiffness_scale(s.spec.plant.stiffness_scale);
    let rapier = |o: RapierOptions| RapierPlant::new(&arm, &[s.disturbance()], o).unwrap();
    let mut default = rapier(RapierOptions::default());
    g.bench_with_input(BenchmarkId::new("rapier_default", DT), &DT, |b, &dt| {
        step_loop(b, &mut default, dt)
    });
    for (_, o) in flexarm::validate::variants() {
        let name = variant_name(&o);
        let mut p = rapier(o);
        g.bench_with_input(BenchmarkId::new(name, DT), &DT, |b, &dt| {
            step_loop(b, &mut p, dt)
        });
    }
    g.finish();
}

/// The `chain` preset: `n` SRV02 stages in series in the horizontal plane (what
/// `flexarm arm --preset chain --stages n` writes).
fn chain(n: usize) -> ArmDescription {
    Preset::Chain {
        stages: n,
        plane: Plane::Horizontal,
    }
    .description()
    .unwrap()
}

/// Chain step h, s: one RK4 step of the analytic chain, one physics step of rapier's.
const CHAIN_H: f64 = 1e-4;

/// One step of an N-stage chain plant per iteration, a bounded input per stage (±0.1 V,
/// alternating sign); reset to a fixed state every 2 000 steps (0.2 s), so that the joints stay
/// at a few rad/s (h·max|v| < 1e-3 for N ≤ 16: rapier's Coriolis guard, a few extra products
/// per step, is off; at N = 32 it reaches 10 rad/s, measured).
fn chain_step_loop(b: &mut criterion::Bencher, plant: &mut dyn Plant) {
    let n = plant.n_stages();
    let x0: Vec<f64> = (0..n).flat_map(|_| [0.1, 0.4, 0.05, 0.2]).collect();
    plant.reset(&x0).unwrap();
    let mut u = vec![0.0; n];
    let mut k = 0u64;
    b.iter(|| {
        let s = 0.1 * ((k & 1023) as f64 / 512.0 - 1.0);
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = if j % 2 == 0 { s } else { -s };
        }
        plant
            .advance(black_box(k as f64 * CHAIN_H), CHAIN_H, black_box(&u))
            .unwrap();
        k += 1;
        if k % 2_000 == 0 {
            plant.reset(&x0).unwrap();
        }
    })
}

/// The chains: `plant_step/analytic_chain/N` (the articulated-body model, one RK4 step of
/// h = 1e-4 s) and `plant_step/rapier_chain/N` (one rapier physics step of the same h, the
/// default options, the direct multibody step) for N = 1 … 32, and
/// `plant_step/rapier_chain_pipeline/N` (through rapier's whole pipeline) for N = 1, 8.
fn bench_chain(c: &mut Criterion) {
    let sizes = [1usize, 2, 4, 8, 16, 32];
    let mut g = c.benchmark_group("plant_step/analytic_chain");
    for &n in &sizes {
        let model = Arc::new(ChainModel::new(&chain(n)).unwrap());
        let mut p = AnalyticChainPlant::new(model, vec![Disturbance::NONE; n], 1).unwrap();
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            chain_step_loop(b, &mut p)
        });
    }
    g.finish();
    for (group, full, sizes) in [
        ("plant_step/rapier_chain", false, &sizes[..]),
        ("plant_step/rapier_chain_pipeline", true, &[1, 8][..]),
    ] {
        let mut g = c.benchmark_group(group);
        for &n in sizes {
            let mut p = RapierPlant::new(
                &chain(n),
                &vec![Disturbance::NONE; n],
                RapierOptions::default(),
            )
            .unwrap();
            p.set_full_pipeline(full);
            g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                chain_step_loop(b, &mut p)
            });
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    // criterion's own plots draw text through plotters, which here renders with the shipped font.
    config = { flexarm::report::plot::register_font(); Criterion::default() };
    targets = bench, bench_chain
}
criterion_main!(benches);
