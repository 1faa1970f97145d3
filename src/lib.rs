//! flexarm: a physics-engine-backed benchmark suite for flexible-joint robot control.
//!
//! The Quanser SRV02 rotary flexible joint (described once, in `urdf/srv02_rotflex.urdf`;
//! equations in `docs/MODEL.md`) and N-stage flexible-joint arms, the barrier-function integral
//! sliding mode controller with its sliding mode differentiator (`docs/PAPER.md` gives the
//! paper, `docs/CONTROLLER.md` its equations) and baseline laws, the paper's scenarios, and
//! the metrics and reports to judge them, on the paper's analytic model and in rapier.
//!
//! # Your own law, in 30 lines
//! An [`Experiment`] is a scenario (a file, a built-in name or a value), its plant and a law;
//! a user's law implements [`control::DigitalController`] (`reset` / `step`, stepped once per
//! sample) or [`control::Controller`] (a law whose states the simulator integrates).
//!
//! ```no_run
//! use flexarm::control::DigitalController;
//! use flexarm::reference::RefSample;
//! use flexarm::scenario::PlantKind;
//! use flexarm::Experiment;
//!
//! /// Tip-angle PD with motor damping and velocity feedforward (V), y = θ + α:
//! /// u = kp (yd − y) + kd (ẏd − ẏ) − kθ (θ̇ − ẏd) + kv ẏd.
//! struct TipPd { kp: f64, kd: f64, k_theta: f64, kv: f64 }
//!
//! impl DigitalController for TipPd {
//!     fn name(&self) -> String { "tip_pd".into() }
//!     fn step(&mut self, _t: f64, x: &[f64], r: &[RefSample], u: &mut [f64]) -> Result<(), String> {
//!         let (r, v) = (&r[0], r[0].xd_dot);
//!         u[0] = self.kp * (r.xd - x[0]) + self.kd * (v - x[1]) - self.k_theta * (x[3] - v)
//!             + self.kv * v;
//!         Ok(())
//!     }
//! }
//!
//! for plant in [PlantKind::Analytic, PlantKind::Rapier] {
//!     let base = Experiment::builtin("paper_sine")?.set("timing.coupling", "sampled")?;
//!     let mut mine = base.on_plant(plant)?.with_digital(TipPd { kp: 12.0, kd: 0.5, k_theta: 0.6, kv: 0.656 });
//!     let out = mine.run()?;
//!     let rms = out.metric("rms_e1_deg").unwrap_or(f64::NAN);
//!     println!("{plant:?}: tip_pd rms e1 = {rms:.4} deg, completed: {}", out.completed());
//!     out.write(format!("results/tip_pd_{plant:?}").as_ref(), true)?;
//! }
//! let paper = Experiment::builtin("paper_sine")?.run()?; // the built-in barrier ISMC
//! println!("barrier_ismc rms e1 = {:.4} deg", paper.metric("rms_e1_deg").unwrap());
//! # Ok::<(), flexarm::Error>(())
//! ```
//! `examples/custom_controller.rs` does the same on both paper scenarios beside the barrier
//! ISMC and LQR, through [`compare`].
//!
//! # Layout
//! Layers import one way (Drake-style separation of plant, controller and simulator):
//! - [`model`]: immutable descriptions (parameters, URDF loading, derived coefficients);
//! - [`dynamics`]: rigid-body algorithms of the N-stage chain (ABA, RNEA, CRBA, energies);
//! - [`plant`]: the [`plant::Plant`] trait and its implementations;
//! - [`control`]: the [`control::Controller`] trait and the control laws;
//! - [`reference`](mod@reference): reference trajectories with analytic derivatives;
//! - [`sim`]: the closed loop (sampled or continuous coupling), with its timing documented;
//! - [`metrics`]: every metric defined once, accumulated every tick;
//! - [`scenario`]: TOML scenarios → runtime objects;
//! - [`report`]: CSV, JSON, plots, summary tables, atomic file writes;
//! - [`experiment`]: one scenario, plant and law run from code;
//! - [`compare`]: every controller on every scenario, and the comparison's report;
//! - [`validate`]: the rapier plant against the analytic model;
//! - [`sweep`]: parameter sweeps, Monte Carlo studies and their shards;
//! - [`analysis`]: the linear analysis of a scenario's closed loop (eigenvalues, locus);
//! - [`embedded`], [`text`], [`progress`]: the embedded scenario files, presentation helpers
//!   and progress bars shared by the commands.

pub mod analysis;
pub mod app;
pub mod compare;
pub mod control;
pub mod dynamics;
pub mod embedded;
pub mod error;
pub mod experiment;
pub mod leaderboard;
pub mod metrics;
pub mod model;
pub mod numerics;
pub mod plant;
pub mod progress;
pub mod reference;
pub mod report;
pub mod scenario;
pub mod signals;
pub mod sim;
pub mod sweep;
pub mod task;
pub mod text;
pub mod validate;

pub use error::{Error, Result};
pub use experiment::{Experiment, Outcome};
