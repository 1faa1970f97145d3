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

/// A law that records the state it is given (every stage's) and applies a fixed input per
/// stage.
struct Probe {
    seen: Mutex<Vec<Vec<f64>>>,
    u: Vec<f64>,
}

impl Controller for Probe {
    fn name(&self) -> String {
        "probe".into()
    }
    fn describe(&self) -> Description {
        Description {
            law: "records x".into(),
            tuning: String::new(),
        }
    }
    fn n_stages(&self) -> usize {
        self.u.len()
    }
    fn n_states(&self) -> usize {
        0
    }
    fn init(&self, _: f64, _: &[f64], _: &[RefSample], _: &mut [f64]) {}
    fn eval(&self, _: f64, x: &[f64], _: &[RefSample], _: &[f64], out: &mut Eval) {
        self.seen.lock().unwrap().push(x.to_vec());
        for (st, u) in out.stages.iter_mut().zip(&self.u) {
            st.u = *u;
        }
    }
}

/// Runs the probe on `sc`'s plant and loop with the input `u` on every stage; returns what it
/// saw and the true trajectory.
fn probe(sc: &Scenario, u: f64) -> (Vec<Vec<f64>>, flexarm::sim::RunOutput) {
    probe_stages(sc, &[u])
}

/// [`probe`] with one input per stage.
fn probe_stages(sc: &Scenario, u: &[f64]) -> (Vec<Vec<f64>>, flexarm::sim::RunOutput) {
    let p = Probe {
        seen: Mutex::new(Vec::new()),
        u: u.to_vec(),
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
        assert_eq!(m[..], [tr.y[k], tr.y_dot[k], tr.theta[k], tr.theta_dot[k]]);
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

/// `velocity = "smd"`: forward Euler at the period is stable iff ko γo T < 2 and T/τo < 2
/// (`sim::sensors::smd_euler_poles`); just inside each bound resolves, just outside is refused
/// with the field to change and the bound it must meet; non-positive gains are refused by
/// name. As for the filter's cut-off, gains that `velocity` does not use are only checked for
/// being positive.
#[test]
fn smd_gains_outside_eulers_stability_are_refused() {
    let t = 1e-3;
    let smd = |extra: &str| {
        scenario(
            &format!("[sensors]\nencoder_counts = 4096\nvelocity = \"smd\"\n{extra}"),
            0.0,
            0.1,
            t,
        )
    };
    // ko = 50 rad/s: ko γo T = 2 at γo = 40 rad⁻¹ (the default 10 is 0.5).
    assert!(smd("").is_ok(), "the defaults are stable at 1 kHz");
    assert!(smd("smd_gamma = 39.6\n").is_ok(), "ko γo T = 1.98");
    let e = smd("smd_gamma = 40.4\n").err().expect("ko γo T = 2.02");
    assert!(
        e.contains("sensors.smd_gamma") && e.contains("2.020") && e.contains("< 40.00"),
        "{e}"
    );
    assert!(smd("smd_tau_s = 5.05e-4\n").is_ok(), "T/τo = 1.98");
    let e = smd("smd_tau_s = 4.95e-4\n").err().expect("T/τo = 2.02");
    assert!(
        e.contains("sensors.smd_tau_s") && e.contains("> 5.000e-4") && e.contains("unstable"),
        "{e}"
    );
    // The paper's own gains (for its 1e-5 s loop) are refused at 1 kHz: ko γo T = 100.
    let e = smd("smd_ko = 1000.0\nsmd_gamma = 100.0\nsmd_tau_s = 1e-4\n")
        .err()
        .expect("paper gains at 1 kHz");
    assert!(e.contains("sensors.smd_gamma"), "{e}");
    for (extra, field) in [
        ("smd_ko = 0.0\n", "sensors.smd_ko"),
        ("smd_gamma = -1.0\n", "sensors.smd_gamma"),
        ("smd_tau_s = 0.0\n", "sensors.smd_tau_s"),
        ("smd_ko = nan\n", "sensors.smd_ko"),
    ] {
        let e = smd(extra).err().expect(field);
        assert!(e.contains(field), "{e}");
    }
    let filtered = "[sensors]\nvelocity = \"filtered\"\nsmd_gamma = 400.0\n";
    assert!(scenario(filtered, 0.0, 0.1, t).is_ok(), "unused gains");
}

/// The CLI refuses an unstable differentiator like any bad field: exit code 2, no panic, the
/// file and the field named, nothing written.
#[test]
fn unstable_smd_exits_2_naming_the_field() {
    let dir = std::env::temp_dir().join(format!("flexarm_smd_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("smd_unstable.toml");
    std::fs::write(
        &file,
        "name = \"smd_unstable\"\n[controller]\nkind = \"lqr\"\n[reference]\nkind = \"sine\"\n\
         amplitude_deg = 35.0\nfrequency_hz = 0.1\n[timing]\ncoupling = \"sampled\"\n\
         period_s = 1e-3\nduration_s = 0.1\n[output]\nrecord_every_s = 1e-3\n\
         [sensors]\nvelocity = \"smd\"\nsmd_tau_s = 1e-4\n",
    )
    .unwrap();
    let out = dir.join("out");
    let args = [
        file.as_os_str(),
        "-q".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    let cli = std::process::Command::new(env!("CARGO_BIN_EXE_flexarm"));
    let r = { cli }.arg("run").args(args).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("smd_unstable.toml") && err.contains("sensors.smd_tau_s"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The differentiator works per stage on the 2-stage 2DSFL (current drives, constant 0.1 A and
/// −0.2 A, 4096-count encoders): what each stage's controller input holds is, bit for bit,
/// what a single-stage differentiator makes of that stage's own true trajectory (so the stages
/// do not share state), each stage's estimate follows its own hub rate, which turn opposite
/// ways (0.22 and −0.12 rad/s on average over 0.5–1 s): their means over that window agree
/// within 0.01 rad/s (a difference estimator's mean is the angle's change over the window, off
/// by at most the quantization of its two ends, 2Δ/0.5 s = 6e-3 rad/s, and delayed by its lag of
/// a few ms, < 1e-3 rad/s on these slowly accelerating hubs; a single tick is off by up to a
/// count's step through the low-pass, ~0.1 rad/s, so ticks are not compared), and two runs
/// with noise on are identical.
#[test]
fn smd_acts_per_stage_on_a_chain_and_is_deterministic() {
    let text = |noise: f64| {
        format!(
            "name = \"chain_smd\"\n[plant]\nkind = \"analytic\"\nurdf = \"urdf/quanser_2dsfl.urdf\"\n\
            [controller]\nkind = \"open_loop\"\n\
            [[controller.profile]]\nkind = \"constant\"\nvalue = 0.0\n\
            [[controller.profile]]\nkind = \"constant\"\nvalue = 0.0\n\
            [timing]\ncoupling = \"sampled\"\nperiod_s = 1e-3\nduration_s = 1.0\n\
            [output]\nrecord_every_s = 1e-3\n\
            [sensors]\nencoder_counts = 4096\nvelocity = \"smd\"\nnoise_deg = {noise}\n"
        )
    };
    let sc = Scenario::from_str(&text(0.0), "chain_smd.toml", root(), "chain_smd").unwrap();
    let (seen, out) = probe_stages(&sc, &[0.1, -0.2]);
    let cfg = sc.sim.sensors.clone().unwrap();
    let mut mean = [[0.0; 2]; 2];
    for (j, tr) in out.trajectory.stages.iter().enumerate() {
        let mut one = flexarm::sim::sensors::Sensors::new(cfg.clone(), 1, sc.sim.period);
        let mut xm = [0.0; 4];
        for (k, m) in seen.iter().enumerate() {
            let x = [tr.y[k], tr.y_dot[k], tr.theta[k], tr.theta_dot[k]];
            one.measure(k as u64, &x, &mut xm);
            assert_eq!(m[4 * j..4 * j + 4], xm, "stage {j}, tick {k}");
            if k >= 500 {
                mean[j][0] += xm[3] / 500.0;
                mean[j][1] += tr.theta_dot[k] / 500.0;
            }
        }
    }
    for (j, [est, truth]) in mean.iter().enumerate() {
        assert!((est - truth).abs() < 0.01, "stage {j}: {est} vs {truth}");
    }
    assert!(mean[0][1] > 0.1 && mean[1][1] < -0.05, "{mean:?}");
    let noisy = Scenario::from_str(&text(0.05), "chain_smd.toml", root(), "chain_smd").unwrap();
    let (a, _) = probe_stages(&noisy, &[0.1, -0.2]);
    let (b, _) = probe_stages(&noisy, &[0.1, -0.2]);
    assert_eq!(a, b);
    assert_ne!(a, seen);
}

/// `scenarios/hardware/rig_1khz_sine_smd.toml` (4096-count encoders, the differentiator's
/// velocities, 16-bit DAC, ±10 V, 1 kHz) against `rig_1khz_sine.toml` (the same with the 50 Hz
/// filtered difference), under LQR and under the barrier ISMC with its own SMD retuned for 1 kHz
/// (γo = 1, τo = 2 ms). LQR completes on both with its rms error within 5 % of each other (its
/// 0.06° is set by its gains and the reference, not by the estimator: 0.0598° and 0.0600°) and
/// a smoother voltage from the differentiator (total variation 71 against 129 V/s: its η loop
/// is a second low-pass; a differentiator that passed the counts' steps through would raise
/// it). The barrier ISMC runs to the end on both without a panic and with finite outputs
/// (escaping, its clamped law tracks poorly: docs/HARDWARE.md).
#[test]
fn closed_loop_with_encoders_and_the_smd_estimator() {
    let file = |name: &str, ctrl: &str| {
        let path = root().join(format!("scenarios/hardware/{name}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let start = text.find("[controller]").unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        let text = format!("{}[controller]\n{ctrl}{}", &text[..start], &text[end..]);
        let sc = Scenario::from_str(&text, &format!("{name}.toml"), root(), name).unwrap();
        sc.run(&mut |_| {}).unwrap()
    };
    let metrics = |out: &flexarm::sim::RunOutput| {
        let m = out.metrics.clone();
        (m.rms_e1_deg, m.vm_total_variation_per_s)
    };
    let lqr = "kind = \"lqr\"";
    let (smd, filt) = (file("rig_1khz_sine_smd", lqr), file("rig_1khz_sine", lqr));
    assert!(smd.stopped.is_none() && filt.stopped.is_none());
    let ((rms_s, tv_s), (rms_f, tv_f)) = (metrics(&smd), metrics(&filt));
    assert!(
        rms_s.is_finite() && (rms_s / rms_f - 1.0).abs() < 0.05,
        "{rms_s} vs {rms_f}"
    );
    assert!(tv_s < 0.8 * tv_f, "total variation {tv_s} vs {tv_f}");
    let barrier =
        "kind = \"barrier_ismc\"\nsmd_start = \"zero\"\ngains = { gamma_o = 1.0, tau_o = 2e-3 }";
    for name in ["rig_1khz_sine_smd", "rig_1khz_sine"] {
        let out = file(name, barrier);
        assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
        let tr = &out.trajectory.stages[0];
        assert!(
            tr.theta
                .iter()
                .chain(&tr.alpha)
                .chain(&tr.u)
                .all(|v| v.is_finite()),
            "{name}"
        );
        assert!(out.metrics.rms_e1_deg.is_finite(), "{name}");
    }
}
