//! The sensor and actuator models in the sampled loop (`[sensors]`, `[actuator]`): the
//! controller sees the measurement, the plant gets the delayed, quantized input, the metrics
//! keep the truth, and a scenario refuses them outside the sampled coupling.

use std::path::Path;
use std::sync::Mutex;

use flexarm::control::{Controller, Description, Eval};
use flexarm::reference::RefSample;
use flexarm::scenario::Scenario;
use flexarm::sim::{run_sampled, Inputs};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario from TOML text: the SRV02 on the analytic plant at `period`, open loop at
/// `volts`, with `extra` tables.
fn scenario(extra: &str, volts: f64, t: f64, period: f64) -> Result<Scenario, String> {
    let text = format!(
        "name = \"hw\"\n[plant]\nkind = \"analytic\"\n\
         [controller]\nkind = \"open_loop\"\n[controller.profile]\nkind = \"constant\"\nvalue = {volts}\n\
         [timing]\ncoupling = \"sampled\"\nperiod_s = {period}\nduration_s = {t}\n\
         [output]\nrecord_every_s = {period}\n{extra}"
    );
    Scenario::from_str(&text, "hw.toml", root(), "hw").map_err(|e| e.to_string())
}

/// A law that records the state it is given and applies a fixed input.
struct Probe {
    seen: Mutex<Vec<[f64; 4]>>,
    u: f64,
}

impl Controller for Probe {
    fn name(&self) -> &'static str {
        "probe"
    }
    fn describe(&self) -> Description {
        Description {
            law: "records x".into(),
            tuning: String::new(),
        }
    }
    fn n_states(&self) -> usize {
        0
    }
    fn init(&self, _: f64, _: &[f64], _: &[RefSample], _: &mut [f64]) {}
    fn eval(&self, _: f64, x: &[f64], _: &[RefSample], _: &[f64], out: &mut Eval) {
        self.seen.lock().unwrap().push([x[0], x[1], x[2], x[3]]);
        out.stages[0].u = self.u;
    }
}

/// Runs the probe on `sc`'s plant and loop; returns what it saw and the true trajectory.
fn probe(sc: &Scenario, u: f64) -> (Vec<[f64; 4]>, flexarm::sim::RunOutput) {
    let p = Probe {
        seen: Mutex::new(Vec::new()),
        u,
    };
    let mut plant = sc.plant().unwrap();
    let out = run_sampled(
        &mut *plant,
        &p,
        Inputs::references(&sc.references),
        &sc.sim,
        &mut |_| {},
    );
    (p.seen.into_inner().unwrap(), out)
}

/// With 4096-count encoders the controller sees θ and α on the count grid (2π/4096 rad),
/// within half a count of the truth, and y = θm + αm; the recorded trajectory is the true one
/// (off the grid). With exact sensors the controller sees the true state bit for bit.
#[test]
fn encoders_quantize_what_the_controller_sees() {
    let d = std::f64::consts::TAU / 4096.0;
    let sc = scenario("[sensors]\nencoder_counts = 4096\n", 0.0, 0.5, 1e-3).unwrap();
    let (seen, out) = probe(&sc, 2.0);
    let tr = &out.trajectory.stages[0];
    assert_eq!(seen.len(), tr.theta.len());
    let mut off_grid = 0;
    for (k, m) in seen.iter().enumerate() {
        let (th, al) = (tr.theta[k], tr.alpha[k]);
        // αm is recovered as y − θm, so it carries the round-off of that subtraction (~1e-16 of
        // the angles, 1e-12 is a margin); θm is the stored count times Δ (round-off ~1e-16 of
        // the count, so 1e-6 of a count is a margin; a missing quantization is off by up to ½).
        let (thm, alm) = (m[2], m[0] - m[2]);
        assert!(
            (thm / d - (thm / d).round()).abs() < 1e-6,
            "θm off the grid"
        );
        assert!((thm - th).abs() <= 0.5 * d + 1e-15 && (alm - al).abs() <= 0.5 * d + 1e-12);
        assert_eq!(m[3], tr.theta_dot[k], "exact velocity by default");
        // The truth is off the grid by more than 1e-3 of a count almost everywhere.
        if (th / d - (th / d).round()).abs() > 1e-3 {
            off_grid += 1;
        }
    }
    assert!(
        off_grid > seen.len() / 2,
        "the truth is recorded, not the measurement"
    );
    let exact = scenario("", 0.0, 0.5, 1e-3).unwrap();
    let (seen, out) = probe(&exact, 2.0);
    let tr = &out.trajectory.stages[0];
    for (k, m) in seen.iter().enumerate() {
        assert_eq!(*m, [tr.y[k], tr.y_dot[k], tr.theta[k], tr.theta_dot[k]]);
    }
}

/// A delay of d periods shifts the whole response by d T: the plant (no disturbance, at rest)
/// is time-invariant, so θ(t) with the delay equals θ(t − dT) without it, to round-off (the
/// same RK4 arithmetic on the same held inputs: exactly), and the recorded input is the one
/// applied: 0 for the first d ticks.
#[test]
fn delay_shifts_the_response_by_whole_periods() {
    let d = 3usize;
    let late = scenario(
        &format!("[actuator]\ndelay_periods = {d}\n"),
        1.0,
        0.2,
        1e-3,
    )
    .unwrap();
    let now = scenario("", 1.0, 0.2, 1e-3).unwrap();
    let (a, b) = (
        late.run(&mut |_| {}).unwrap(),
        now.run(&mut |_| {}).unwrap(),
    );
    let (ta, tb) = (&a.trajectory.stages[0], &b.trajectory.stages[0]);
    assert!(
        ta.u[..d].iter().all(|&u| u == 0.0) && ta.u[d] == 1.0,
        "{:?}",
        &ta.u[..d + 1]
    );
    for k in d..ta.theta.len() {
        assert_eq!(ta.theta[k], tb.theta[k - d], "tick {k}");
    }
    assert!(tb.theta[tb.theta.len() - 1] > 1e-2, "the motor turned");
}

/// A 4-bit DAC over ±8 V has 1 V steps: a held 2.4 V is applied as 2 V, so the motor reaches
/// the speed of 2 V (the recorded input is the applied one).
#[test]
fn dac_quantizes_the_applied_input() {
    let q = scenario(
        "[actuator]\ndac_bits = 4\ndac_range = 8.0\n",
        2.4,
        0.1,
        1e-3,
    )
    .unwrap();
    let two = scenario("", 2.0, 0.1, 1e-3).unwrap();
    let (a, b) = (q.run(&mut |_| {}).unwrap(), two.run(&mut |_| {}).unwrap());
    assert!(a.trajectory.stages[0].u.iter().all(|&u| u == 2.0));
    assert_eq!(a.trajectory.stages[0].theta, b.trajectory.stages[0].theta);
}

/// The same seed gives the same noise (byte-identical runs); its sample standard deviation
/// over 2000 ticks on a motor at rest is σ within 10 % (the standard error of a sample σ is
/// σ/√(2n) = 1.6 %: 10 % is 6 standard errors), and another seed gives other numbers.
#[test]
fn noise_is_seeded_and_has_its_sigma() {
    let text = |seed: u64| format!("[sensors]\nnoise_deg = 0.1\nseed = {seed}\n");
    let sc = scenario(&text(5), 0.0, 2.0, 1e-3).unwrap();
    let (s1, _) = probe(&sc, 0.0);
    let (s2, _) = probe(&sc, 0.0);
    assert_eq!(s1, s2);
    let n = s1.len() as f64;
    let var = s1.iter().map(|m| m[2] * m[2]).sum::<f64>() / n;
    let sigma = 0.1f64.to_radians();
    assert!(
        (var.sqrt() / sigma - 1.0).abs() < 0.1,
        "σ {} rad",
        var.sqrt()
    );
    let (s3, _) = probe(&scenario(&text(6), 0.0, 2.0, 1e-3).unwrap(), 0.0);
    assert_ne!(s1, s3);
}

/// Sensor and actuator models need the sampled loop, and bad values name their field (a delay
/// queue beyond 1e6 periods, a DAC range without a DAC).
#[test]
fn io_models_are_refused_outside_the_sampled_loop() {
    let text = "name = \"x\"\n[controller]\nkind = \"barrier_ismc\"\n[reference]\nkind = \"sine\"\namplitude_deg = 35.0\nfrequency_hz = 0.1\n[timing]\ncoupling = \"continuous\"\nperiod_s = 1e-5\nduration_s = 0.1\n[sensors]\nencoder_counts = 4096\n";
    let e = Scenario::from_str(text, "x.toml", root(), "x")
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("sensors") && e.contains("sampled"), "{e}");
    let actuator_only = text.replace(
        "[sensors]\nencoder_counts = 4096\n",
        "[actuator]\ndelay_periods = 1\n",
    );
    let e = Scenario::from_str(&actuator_only, "x.toml", root(), "x")
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("actuator") && e.contains("sampled"), "{e}");
    for (extra, field) in [
        (
            "[actuator]\ndelay_periods = 2000000\n",
            "actuator.delay_periods",
        ),
        ("[actuator]\ndac_range = 5.0\n", "actuator.dac_range"),
        ("[sensors]\nnoise_deg = -1\n", "sensors.noise_deg"),
        (
            "[sensors]\nvelocity = \"filtered\"\nvelocity_cutoff_hz = 0\n",
            "sensors.velocity_cutoff_hz",
        ),
        ("[actuator]\ndac_bits = 40\n", "actuator.dac_bits"),
    ] {
        let e = scenario(extra, 0.0, 0.1, 1e-3).err().expect(field);
        assert!(e.contains(field), "{e}");
    }
}

/// A velocity filter at or above the Nyquist frequency (ωc T ≥ 2) runs but is noted in the
/// resolved scenario: 50 Hz at 1e-2 s is ωc T = π.
#[test]
fn filter_beyond_nyquist_is_noted() {
    let sc = scenario("[sensors]\nvelocity = \"filtered\"\n", 0.0, 0.1, 1e-2).unwrap();
    assert!(
        sc.notes
            .iter()
            .any(|n| n.contains("velocity_cutoff_hz") && n.contains("Nyquist")),
        "{:?}",
        sc.notes
    );
    let fine = scenario("[sensors]\nvelocity = \"filtered\"\n", 0.0, 0.1, 1e-3).unwrap();
    assert!(!fine.notes.iter().any(|n| n.contains("Nyquist")));
}

/// On a 2-stage arm (the 2DSFL, current drives) each stage's input goes through its own slot of
/// the delay queue and its own DAC range: with 3 periods of delay and an 8-bit DAC over ±0.5 A
/// (steps of 1/256 A), the constant 0.1 A and −0.2 A are applied as their nearest DAC codes,
/// each from the 4th tick on, and 0 before.
#[test]
fn delay_and_dac_act_per_stage_on_a_chain() {
    let text =
        "name = \"chain_io\"\n[plant]\nkind = \"analytic\"\nurdf = \"urdf/quanser_2dsfl.urdf\"\n\
        [controller]\nkind = \"open_loop\"\n\
        [[controller.profile]]\nkind = \"constant\"\nvalue = 0.1\n\
        [[controller.profile]]\nkind = \"constant\"\nvalue = -0.2\n\
        [timing]\ncoupling = \"sampled\"\nperiod_s = 1e-3\nduration_s = 0.02\n\
        [output]\nrecord_every_s = 1e-3\n\
        [actuator]\ndelay_periods = 3\ndac_bits = 8\ndac_range = 0.5\n";
    let sc = Scenario::from_str(text, "chain_io.toml", root(), "chain_io").unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let step = 1.0 / 256.0;
    for (st, want) in out.trajectory.stages.iter().zip([0.1f64, -0.2]) {
        let code = step * (want / step).round();
        assert!(st.u[..3].iter().all(|&u| u == 0.0), "{:?}", &st.u[..4]);
        assert!(
            st.u[3..].iter().all(|&u| u == code),
            "{:?} vs {code}",
            &st.u[..5]
        );
    }
}
