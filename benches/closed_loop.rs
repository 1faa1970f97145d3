//! One simulated second of the paper's sine scenario, closed loop, at the default settings
//! (period 1e-5 s): throughput in simulated seconds. IDs: `closed_loop/<plant>_<coupling>/1s`
//! (`analytic_continuous` is the paper's coupling and the scenario default; `analytic_sampled`
//! and `rapier_sampled` run the sampled loop with the discrete-time controller).
//! `analytic_continuous_ode` times the continuous coupling's joint ODE alone (the law at every
//! RK4 stage, no metrics, recording or checks): the "bare step" a continuous tick contains.
//! `analytic_sampled/20s` is the paper's whole sine on the sampled loop (the onset window is its
//! first second only). `analytic_sampled_sensors` is `analytic_sampled` with every sensor and actuator model on
//! (its barrier escapes at once on the noisy velocities and the loop runs on with the clamped
//! law); `analytic_sampled_lqr` and `analytic_sampled_lqr_sensors` are the same pair with LQR,
//! which tracks on those measurements: the models' cost per tick is the ratio of each pair;
//! `analytic_sampled_lqr_sensors_noiseless` leaves the noise out (its cost is the Gaussian
//! draws), and `analytic_sampled_lqr_sensors_smd` estimates the velocities by the paper's SMD
//! instead of the filter (noiseless; its cost is two `atan` per stage and tick, computed a tick
//! ahead while the counts hold).
//! `stiff_as_printed/<sine|square>/20s` times a whole 20 s run of the paper's loop as printed
//! with the stiff integrator (`scenarios/paper_*_raw_stiff.toml`; budget: under a minute).

use criterion::{
    criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use flexarm::scenario::{PlantKind, Scenario};
use flexarm::sim::{continuous_period, ContinuousWork, Coupling};
use std::hint::black_box;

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
    // The paper's whole sine (20 s, 2e6 ticks) on the sampled loop: after the 1 s onset window
    // the reference is the plain sine, so this is the tick a sweep of paper-like cases runs.
    let s = Scenario::embedded()
        .remove(0)
        .modified(|sp| sp.timing.coupling = Coupling::Sampled)
        .unwrap();
    g.bench_with_input(BenchmarkId::new("analytic_sampled", "20s"), &s, |b, s| {
        b.iter(|| s.run(&mut |_| {}).unwrap())
    });
    // The sampled loop with the hardware models on (4096-count encoders, 0.01° noise, the
    // 50 Hz filtered-difference velocities, a 16-bit DAC, one period of delay): their cost
    // per tick, with the barrier ISMC and with LQR (which tracks on those measurements),
    // against the same law with the exact state.
    let hardware = |sp: &mut flexarm::scenario::ScenarioSpec| {
        sp.sensors.encoder_counts = 4096;
        sp.sensors.noise_deg = 0.01;
        sp.sensors.velocity = flexarm::sim::sensors::VelocityEstimate::Filtered;
        sp.actuator.dac_bits = 16;
        sp.actuator.dac_range = 10.0;
        sp.actuator.delay_periods = 1;
    };
    use flexarm::sim::sensors::VelocityEstimate::{Filtered, Smd};
    // The models' benchmarks below are compared with each other (the sensor budget), so each
    // takes 50 equal samples of about 0.1 s instead of 10 growing ones: the machine's slow
    // spells last seconds, and with short samples every benchmark has some outside them,
    // which the fastest-sample ratios of `perf_report` then compare (its doc says why).
    g.sample_size(50).sampling_mode(SamplingMode::Flat);
    for (name, lqr, sensors, noise, velocity) in [
        ("analytic_sampled_sensors", false, true, true, Filtered),
        ("analytic_sampled_lqr", true, false, false, Filtered),
        ("analytic_sampled_lqr_sensors", true, true, true, Filtered),
        (
            "analytic_sampled_lqr_sensors_noiseless",
            true,
            true,
            false,
            Filtered,
        ),
        ("analytic_sampled_lqr_sensors_smd", true, true, false, Smd),
    ] {
        let s = Scenario::embedded()
            .remove(0)
            .modified(|sp| {
                sp.timing.duration_s = 1.0;
                sp.timing.coupling = Coupling::Sampled;
                if lqr {
                    sp.controller = flexarm::scenario::ControllerSpec::Lqr(Default::default());
                }
                if sensors {
                    hardware(sp);
                    sp.sensors.velocity = velocity;
                }
                if !noise {
                    sp.sensors.noise_deg = 0.0;
                }
            })
            .unwrap();
        g.bench_with_input(BenchmarkId::new(name, "1s"), &s, |b, s| {
            b.iter(|| s.run(&mut |_| {}).unwrap())
        });
    }
    g.sample_size(10).sampling_mode(SamplingMode::Auto);
    // The continuous coupling's bare joint ODE (plant + law at every RK4 stage, no metrics,
    // recording or checks) over the same second: what the continuous tick contains.
    let s = Scenario::embedded()
        .remove(0)
        .modified(|sp| sp.timing.duration_s = 1.0)
        .unwrap();
    g.bench_with_input(
        BenchmarkId::new("analytic_continuous_ode", "1s"),
        &s,
        |b, s| {
            let (mut plant, ctrl) = (s.analytic_plant(), s.controller().unwrap());
            let mut work = ContinuousWork::new(ctrl.as_ref(), 1);
            b.iter(|| {
                let mut w = vec![0.0; work.joint_len()];
                w[..4].copy_from_slice(&s.sim.x0);
                ctrl.init(0.0, &s.sim.x0, &[s.reference().sample(0.0)], &mut w[4..]);
                for k in 0..s.sim.ticks {
                    let t = k as f64 * s.sim.period;
                    continuous_period(
                        &mut plant,
                        ctrl.as_ref(),
                        &s.references,
                        &s.sim,
                        t,
                        &mut w,
                        None,
                        &mut |_, _| {},
                        &mut work,
                    );
                }
                black_box(w)
            })
        },
    );
    // rapier runs the sampled loop (a continuous-coupled scenario is re-targeted to sampled).
    let s = Scenario::embedded()
        .remove(0)
        .modified(|sp| sp.timing.duration_s = 1.0)
        .unwrap()
        .with_plant(PlantKind::Rapier)
        .unwrap();
    g.bench_with_input(BenchmarkId::new("rapier_sampled", "1s"), &s, |b, s| {
        b.iter(|| s.run(&mut |_| {}).unwrap())
    });
    g.finish();
    let mut g = c.benchmark_group("stiff_as_printed");
    g.sample_size(10);
    for kind in ["sine", "square"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("scenarios/paper_{kind}_raw_stiff.toml"));
        let s = Scenario::from_file(&path).unwrap();
        g.bench_with_input(BenchmarkId::new(kind, "20s"), &s, |b, s| {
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
