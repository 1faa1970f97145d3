//! Running an experiment from code: a scenario (a file, a built-in name or a [`Scenario`]
//! value), the plant it runs on, the law (the scenario's own `[controller]` or a user's), and
//! its [`Outcome`]: the `metrics.json` entries, the trajectory as named columns, how the run
//! ended, and the same output folder `flexarm run` writes.
//!
//! A user's law is either a [`Controller`] (a pure law whose internal states the simulator
//! integrates; either coupling) or a [`DigitalController`] (`reset` / `step`, the form a
//! digital controller is written in; the sampled coupling). Both run through the same loop,
//! sensors, saturation, DAC, delay, metrics and reports as the built-in laws.
//!
//! ```no_run
//! use flexarm::control::DigitalController;
//! use flexarm::reference::RefSample;
//! use flexarm::Experiment;
//!
//! /// A tip-angle PD with motor damping (V; y = θ + α): u = kp (yd − y) − kd ẏ − kθ θ̇.
//! struct TipPd;
//! impl DigitalController for TipPd {
//!     fn name(&self) -> String {
//!         "tip_pd".into()
//!     }
//!     fn step(&mut self, _t: f64, x: &[f64], r: &[RefSample], u: &mut [f64]) -> Result<(), String> {
//!         u[0] = 12.0 * (r[0].xd - x[0]) - 0.5 * x[1] - 0.6 * x[3];
//!         Ok(())
//!     }
//! }
//!
//! let mut e = Experiment::builtin("paper_sine")?
//!     .set("timing.coupling", "sampled")?
//!     .with_digital(TipPd);
//! let out = e.run()?;
//! println!("rms e1 = {} deg", out.metric("rms_e1_deg").unwrap());
//! out.write("results/tip_pd".as_ref(), false)?;
//! # Ok::<(), flexarm::Error>(())
//! ```

use std::path::{Path, PathBuf};

use crate::control::{Controller, Digital, DigitalController};
use crate::error::Result;
use crate::report;
use crate::scenario::{PlantKind, Scenario};
use crate::sim::RunOutput;

/// A scenario and the law to run it with.
pub struct Experiment {
    scenario: Scenario,
    /// `None`: the scenario's own `[controller]`.
    law: Option<Box<dyn Controller>>,
}

impl Experiment {
    /// The experiment of `scenario`, with its own controller.
    pub fn new(scenario: Scenario) -> Self {
        Experiment {
            scenario,
            law: None,
        }
    }

    /// The experiment of a scenario file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        Ok(Self::new(Scenario::from_file(path.as_ref())?))
    }

    /// The experiment of a built-in scenario ([`Scenario::builtin_names`]: `paper_sine`,
    /// `lqr_sine`, `nlink/track_sine_2dsfl`, …).
    pub fn builtin(name: &str) -> Result<Self> {
        Ok(Self::new(Scenario::builtin(name)?))
    }

    /// The same experiment on plant `kind` (the scenario's file spec re-resolved, as
    /// `flexarm run --plant`).
    pub fn on_plant(self, kind: PlantKind) -> Result<Self> {
        Ok(Experiment {
            scenario: self.scenario.with_plant(kind)?,
            law: self.law,
        })
    }

    /// The same experiment with `value` set at a scenario field path (`timing.period_s`,
    /// `plant.initial_state_deg[0]`; see [`Scenario::set`]).
    pub fn set(self, path: &str, value: impl Into<toml::Value>) -> Result<Self> {
        Ok(Experiment {
            scenario: self.scenario.set(path, value.into())?,
            law: self.law,
        })
    }

    /// Runs `law` in place of the scenario's `[controller]`.
    pub fn with_controller(mut self, law: impl Controller + 'static) -> Self {
        self.law = Some(Box::new(law));
        self
    }

    /// Runs the digital law `law` (sampled coupling) in place of the scenario's `[controller]`.
    pub fn with_digital(self, law: impl DigitalController + 'static) -> Self {
        self.with_controller(Digital::new(law))
    }

    /// The resolved scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Runs the experiment (a digital law is reset first, so runs repeat).
    pub fn run(&mut self) -> Result<Outcome> {
        let output = match &self.law {
            None => self.scenario.run(&mut |_| {})?,
            Some(c) => self.scenario.run_with(c.as_ref(), &mut |_| {})?,
        };
        Ok(Outcome {
            scenario: self.scenario.clone(),
            output,
        })
    }
}

/// One run's outcome: its scenario and everything it produced.
pub struct Outcome {
    pub scenario: Scenario,
    pub output: RunOutput,
}

impl Outcome {
    /// Whether the run reached `timing.duration_s`.
    pub fn completed(&self) -> bool {
        self.output.stopped.is_none()
    }

    /// Why the run stopped early, as `metrics.json`'s `stop_reason` says it.
    pub fn stop_reason(&self) -> Option<String> {
        self.output.stopped.as_ref().map(|e| e.to_string())
    }

    /// The `metrics.json` entries, in its order (`scenario`, `plant`, `controller`,
    /// `completed`, `stop_reason`, then the metrics; `docs/OUTPUTS.md` lists them).
    pub fn metrics(&self) -> Vec<(String, serde_json::Value)> {
        report::metrics_entries(&self.scenario, self.scenario.plant_name(), &self.output)
    }

    /// One numeric metric by its `metrics.json` key (`rms_e1_deg`, `max_abs_vm_v`, …).
    pub fn metric(&self, key: &str) -> Option<f64> {
        self.metrics()
            .into_iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.as_f64())
    }

    /// The trajectory as (column name, values): the columns of `trajectory.csv`
    /// (`docs/OUTPUTS.md`; SI units), without the sliding variables of a law that has none.
    pub fn trajectory(&self) -> Vec<(String, Vec<f64>)> {
        report::trajectory_columns(&self.output.trajectory, self.output.bands.is_some())
    }

    /// Draws the run's arm moving into the GIF `path` (what `flexarm run --animate` writes as
    /// `arm.gif`, [`report::animate`]); returns what it drew.
    pub fn animate(&self, path: &Path) -> Result<report::animate::Animation> {
        let cols = self.trajectory();
        report::animate::write_gif(path, &self.scenario, &cols, &Default::default())
    }

    /// Writes the folder `flexarm run` writes (scenario.toml, trajectory.csv, metrics.json,
    /// the plots when `plots`) into `dir`, replacing it whole; returns the files.
    pub fn write(&self, dir: &Path, plots: bool) -> Result<Vec<PathBuf>> {
        report::write_run(
            dir,
            &self.scenario,
            self.scenario.plant_name(),
            &self.output,
            plots,
        )
    }
}
