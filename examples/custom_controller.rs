//! A law written outside the crate, benchmarked beside the built-in ones: a tip-angle PD with
//! reference feedforward, run on the paper's two scenarios (sine and square, sampled at their
//! 1e-5 s period) and compared with the paper's barrier ISMC and the LQR baseline in one
//! report.
//!
//! ```sh
//! cargo run --release --example custom_controller            # writes results/custom/compare/
//! ```
//!
//! The law, on the measured state x = [y, ẏ, θ, θ̇] (tip angle y = θ + α, motor angle θ; rad,
//! rad/s) and the reference (yd, ẏd):
//! ```text
//! Vm = kp (yd − y) + kd (ẏd − ẏ) − kθ (θ̇ − ẏd) + kv ẏd      (V)
//! ```
//! kp (V/rad), kd (V s/rad): the tip's PD; kθ (V s/rad): motor damping on the velocity error
//! (the collocated term that keeps the flexible mode damped); kv = F1/F2 = 0.656 V s/rad: the
//! feedforward voltage that turns the motor at ẏd against its back-EMF and viscous friction
//! (F1, F2 of the paper's Eq. 9, `docs/MODEL.md`).

use flexarm::compare::{self, CompareOptions, CompareSet, UserLaw};
use flexarm::control::DigitalController;
use flexarm::reference::RefSample;
use flexarm::scenario::{ControllerSpec, PlantKind, Scenario};

/// The tip-angle PD with feedforward (module doc).
struct TipPd {
    kp: f64,
    kd: f64,
    k_theta: f64,
    kv: f64,
}

impl DigitalController for TipPd {
    fn name(&self) -> String {
        "tip_pd".into()
    }

    fn step(&mut self, _t: f64, x: &[f64], r: &[RefSample], u: &mut [f64]) -> Result<(), String> {
        let r = &r[0];
        u[0] = self.kp * (r.xd - x[0]) + self.kd * (r.xd_dot - x[1])
            - self.k_theta * (x[3] - r.xd_dot)
            + self.kv * r.xd_dot;
        Ok(())
    }
}

fn main() -> flexarm::Result<()> {
    // The paper's scenarios in the sampled coupling (a digital law is stepped once per sample).
    let scenarios = ["paper_sine", "paper_square"]
        .into_iter()
        .map(|name| Scenario::builtin(name)?.set("timing.coupling", "sampled".into()))
        .collect::<flexarm::Result<Vec<_>>>()?;
    // A built-in law as its [controller] table would name it.
    let builtin = |kind: &str| -> (Option<String>, ControllerSpec) {
        let spec = toml::from_str(&format!("kind = \"{kind}\"")).expect("a built-in kind");
        (None, spec)
    };
    let set = CompareSet::new(
        "examples/custom_controller.rs",
        vec![builtin("barrier_ismc"), builtin("lqr")],
        scenarios,
    )?
    .with_user_law(
        "tip_pd",
        UserLaw::digital(|_scenario| {
            Ok(TipPd {
                kp: 12.0,
                kd: 0.5,
                k_theta: 0.6,
                kv: 46.7330 / 71.2425,
            })
        }),
    )?;
    let opts = CompareOptions {
        plants: vec![PlantKind::Analytic],
        duration: None,
        progress: true,
        plots: true,
    };
    let (results, files) = compare::compare(&set, "results/custom".as_ref(), &opts)?;
    println!(
        "{:<16} {:<14} {:>14} {:>14}",
        "scenario", "controller", "rms e1 (deg)", "max |Vm| (V)"
    );
    for r in &results {
        let m = &r.output.metrics;
        println!(
            "{:<16} {:<14} {:>14.5} {:>14.3}",
            r.planned.scenario,
            set.controllers[r.planned.controller].label,
            m.rms_e1_deg,
            m.max_abs_vm
        );
    }
    if let Some(report) = files.iter().find(|f| f.ends_with("report.md")) {
        println!("report: {}", report.display());
    }
    Ok(())
}
