//! flexarm: a physics-engine-backed benchmark suite for flexible-joint robot control.
//!
//! The Quanser SRV02 rotary flexible joint (described once, in `urdf/srv02_rotflex.urdf`;
//! equations in `docs/MODEL.md`), the barrier-function integral sliding mode controller with its
//! sliding mode differentiator from the paper cited there (`docs/CONTROLLER.md`), the paper's
//! scenarios, and the metrics and reports to judge them. Layout (Drake-style separation of plant, controller and simulator):
//! - [`model`]: immutable descriptions (parameters, URDF loading, derived coefficients);
//! - [`dynamics`]: rigid-body algorithms of the N-stage chain (ABA, RNEA, CRBA, energies);
//! - [`plant`]: the [`plant::Plant`] trait and its implementations;
//! - [`control`]: the [`control::Controller`] trait and the control laws;
//! - [`reference`]: reference trajectories with analytic derivatives;
//! - [`sim`]: the closed loop (sampled or continuous coupling), with its timing documented;
//! - [`metrics`]: every metric defined once, accumulated every tick;
//! - [`scenario`]: TOML scenarios → runtime objects;
//! - [`report`]: CSV, JSON, plots, summary tables, atomic file writes;
//! - [`compare`]: every controller on every scenario, and the comparison's report;
//! - [`validate`]: the rapier plant against the analytic model;
//! - [`sweep`]: parameter sweeps, Monte Carlo studies and their shards;
//! - [`embedded`], [`text`], [`progress`]: the embedded scenario files, presentation helpers
//!   and progress bars shared by the commands.

pub mod app;
pub mod compare;
pub mod control;
pub mod dynamics;
pub mod embedded;
pub mod error;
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
pub mod text;
pub mod validate;

pub use error::{Error, Result};
