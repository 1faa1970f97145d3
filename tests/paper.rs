//! The paper's experiments: numerical convergence of the headline metrics, the sampled loop's
//! convergence to the continuous one, and the detection of numerical trouble.

use std::process::Command;

use flexarm::control::{Controller, Description, Eval};
use flexarm::metrics::Metrics;
use flexarm::plant::{Plant, State};
use flexarm::sim::{run_sampled, Coupling, Inputs, OnEscape};
use flexarm::Error;

mod common;
use common::scenario;

fn headline(m: &Metrics) -> Vec<(&'static str, f64)> {
    vec![
        ("max_abs_e1_deg", m.max_abs_e1_deg),
        ("rms_e1_deg", m.rms_e1_deg),
        ("iae_e1", m.iae_e1),
        ("max_abs_alpha_deg", m.max_abs_alpha_deg),
        (
            "max_abs_alpha_deg_after",
            m.max_abs_alpha_deg_after.unwrap(),
        ),
        ("max_abs_vm", m.max_abs_vm),
        ("vm_energy", m.vm_energy),
        ("max_abs_s1_ratio", m.max_abs_s1_ratio.unwrap()),
        ("max_abs_s2_ratio", m.max_abs_s2_ratio.unwrap()),
    ]
}

/// The paper's two scenarios as shipped (continuous coupling, RK4 at 1e-5 s, 20 s) are
/// converged: halving the step changes every headline metric by less than 1 % (the criterion
/// of `docs/PAPER.md`, "Converged"), and none escapes its barrier. One run at the shipped step
/// gives both the metrics and the escape count; the four runs (2e6 and 4e6 RK4 steps each, the
/// costliest work in this file) are independent, so each has its own thread.
#[test]
fn halving_the_step_changes_headline_metrics_by_under_one_percent() {
    let names = ["paper_sine", "paper_square"];
    let runs: Vec<[Metrics; 2]> = std::thread::scope(|sc| {
        let handles: Vec<_> = names
            .iter()
            .map(|&name| {
                [1.0, 0.5].map(|factor| {
                    sc.spawn(move || {
                        let s = scenario(name)
                            .modified(|sp| sp.timing.period_s *= factor)
                            .unwrap();
                        s.run(&mut |_| {}).unwrap().metrics
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|pair| pair.map(|h| h.join().unwrap()))
            .collect()
    });
    for (name, [m, mf]) in names.iter().zip(&runs) {
        for ((k, a), (_, b)) in headline(m).into_iter().zip(headline(mf)) {
            let rel = ((a - b) / b).abs();
            assert!(
                rel < 0.01,
                "{name}: {k} = {a} at 1e-5 s vs {b} at 5e-6 s ({:.2} %)",
                100.0 * rel
            );
        }
        assert_eq!(m.barrier_escapes, 0, "{name}");
    }
}

/// The sampled-data loop (controller every T, voltage held) tends to the continuous loop as
/// T → 0. With the default discrete-time controller (forward Euler on its states) the largest
/// tip-angle gap over the first 2 s is first order in T: each halving divides it by 2 (accepted
/// 1.8–2.2, the asymptotic regime), and it is below 1e-4° at the paper's 1e-5 s. Integrating the
/// controller by RK4 against the held sample also converges, but from a gap ~1000× larger (its
/// fast SMD states run a whole period against a stale measurement): shrinking by ≥ 2 per halving.
#[test]
fn sampled_loop_converges_to_continuous() {
    use flexarm::sim::CtrlIntegrator;
    let base = scenario("paper_sine")
        .modified(|sp| sp.timing.duration_s = 2.0)
        .unwrap();
    let cont = base.run(&mut |_| {}).unwrap().trajectory;
    for integ in [CtrlIntegrator::Euler, CtrlIntegrator::Rk4] {
        let mut gaps = vec![];
        for t in [1e-5, 5e-6, 2.5e-6] {
            let s = base
                .modified(|sp| {
                    sp.timing.coupling = Coupling::Sampled;
                    sp.timing.controller_integrator = integ;
                    sp.timing.period_s = t;
                })
                .unwrap();
            let tr = s.run(&mut |_| {}).unwrap().trajectory;
            assert_eq!(tr.len(), cont.len());
            let gap = tr.stages[0]
                .y
                .iter()
                .zip(&cont.stages[0].y)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            gaps.push(gap.to_degrees());
        }
        println!(
            "{integ:?}: max |y_sampled − y_continuous| (deg) at T = 1e-5, 5e-6, 2.5e-6 s: {gaps:?}"
        );
        for w in gaps.windows(2) {
            let ratio = w[0] / w[1];
            match integ {
                CtrlIntegrator::Euler => assert!(
                    (1.8..2.2).contains(&ratio) && gaps[0] < 1e-4,
                    "{integ:?}: {gaps:?}"
                ),
                CtrlIntegrator::Rk4 => assert!(ratio > 2.0, "{integ:?}: {gaps:?}"),
            }
        }
    }
}

/// The raw references of the paper make the barrier escape (`docs/CONTROLLER.md` §5). With the `stop`
/// policy the run stops at the first escape, reports its time, and the binary exits with 1
/// after writing finite outputs that say so.
#[test]
fn forced_barrier_escape_stops_with_its_time() {
    let s = scenario("paper_square_raw")
        .modified(|sp| sp.barrier.on_escape = OnEscape::Stop)
        .unwrap();
    let out = s.run(&mut |_| {}).unwrap();
    match out.stopped {
        Some(Error::BarrierEscape { t, ratio, .. }) => {
            assert!(
                t > 0.0 && t < 1e-3,
                "the raw square's jump escapes in the first steps: t = {t}"
            );
            assert!(ratio >= 1.0);
        }
        other => panic!("expected a barrier stop, got {other:?}"),
    }
    assert_eq!(out.metrics.barrier_escapes, 1);
    assert!(out.trajectory.stages[0]
        .u
        .iter()
        .chain(&out.trajectory.stages[0].s2)
        .all(|v| v.is_finite()));

    // Through the binary: exit 1, metrics.json says completed = false with the reason.
    let dir = std::env::temp_dir().join(format!("flexarm-escape-{}", std::process::id()));
    let file = dir.join("escape.toml");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_square_raw.toml"),
    )
    .unwrap();
    std::fs::write(&file, format!("{text}\n[barrier]\non_escape = \"stop\"\n")).unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["run", "-q", "--no-plots", "-o"])
        .arg(dir.join("out"))
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(
        r.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("out/paper_square_raw/metrics.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(m["completed"], false);
    assert!(
        m["stop_reason"]
            .as_str()
            .unwrap()
            .contains("barrier escape"),
        "{m}"
    );
    assert!(m["first_barrier_escape_s"].as_f64().unwrap() < 1e-3);
}

/// Under the default `continue` policy the escape is counted and timed, the control stays
/// finite, and the CLI prints a note naming the scenario and the time.
#[test]
fn raw_sine_escape_is_reported_not_crashed() {
    let s = scenario("paper_sine_raw")
        .modified(|sp| sp.timing.duration_s = 0.5)
        .unwrap();
    let out = s.run(&mut |_| {}).unwrap();
    assert!(out.metrics.barrier_escapes >= 1);
    let first = out.metrics.first_barrier_escape_s.unwrap();
    assert!(
        first < 1e-3,
        "ẋd(0) ≠ 0 breaks the SMD at once: first escape at {first}"
    );
    assert!(out.stopped.is_none());
    assert!(out.trajectory.stages[0].u.iter().all(|v| v.is_finite()));
}

/// A plant whose state turns non-finite at t ≥ 0.25 s.
struct Poisoned(State, f64);
impl Plant for Poisoned {
    fn name(&self) -> &'static str {
        "poisoned"
    }
    fn n_stages(&self) -> usize {
        1
    }
    fn reset(&mut self, x0: &[f64]) -> flexarm::Result<()> {
        self.0 = State::from_column_slice(x0);
        Ok(())
    }
    fn state(&self) -> &[f64] {
        self.0.as_slice()
    }
    fn advance(&mut self, t0: f64, dt: f64, _u: &[f64]) -> flexarm::Result<()> {
        if t0 + dt >= self.1 {
            self.0[1] = f64::NAN;
        }
        Ok(())
    }
}

struct Zero;
impl Controller for Zero {
    fn name(&self) -> String {
        "zero".into()
    }
    fn describe(&self) -> Description {
        Description::default()
    }
    fn n_states(&self) -> usize {
        0
    }
    fn init(&self, _: f64, _: &[f64], _: &[flexarm::reference::RefSample], _: &mut [f64]) {}
    fn eval(
        &self,
        _: f64,
        _: &[f64],
        _: &[flexarm::reference::RefSample],
        _: &[f64],
        out: &mut Eval,
    ) {
        out.stages[0].u = 0.0;
    }
}

/// A non-finite state stops the run with an error naming the first tick where it is seen, and
/// nothing non-finite enters the recorded trajectory or the metrics.
#[test]
fn non_finite_state_stops_the_run_with_its_time() {
    let s = scenario("paper_sine").modified(|sp| {
        sp.timing.duration_s = 1.0;
        sp.timing.coupling = Coupling::Sampled;
    });
    let s = s.unwrap();
    let mut plant = Poisoned(State::zeros(), 0.25);
    let out = run_sampled(
        &mut plant,
        &Zero,
        Inputs::references(&s.references),
        &s.sim,
        &mut |_| {},
    );
    match out.stopped {
        Some(Error::NonFinite { t, ref what }) => {
            // The plant turns NaN in the first period ending at or after 0.25 s and the loop sees
            // it at that period's end; k·T's round-off may move that end by one tick, so the
            // stop lies within two control periods (2e-5 s) of 0.25.
            assert!((t - 0.25).abs() < 2e-5, "stopped at {t}");
            assert_eq!(what, "plant state");
        }
        ref other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(out.trajectory.stages[0].y_dot.iter().all(|v| v.is_finite()));
    assert!(out.metrics.max_abs_e1_deg.is_finite());
    assert!(out.metrics.duration < 0.25);
}
