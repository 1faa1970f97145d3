//! Plants: what the simulator drives. A plant owns its true parameters, its disturbance and its
//! integrator; it is advanced over one sample period with the voltage held (zero-order hold)
//! and measured at the period's ends. The simulator and the controllers never know which plant
//! they drive.

pub mod analytic;
pub mod chain;
pub mod rapier;

pub use analytic::AnalyticPlant;
pub use chain::AnalyticChainPlant;
pub use rapier::{ContactEvent, EndStop, RapierOptions, RapierPlant};

use crate::error::Result;
pub use crate::model::State;

/// An arm the simulator drives: it owns its true parameters, its disturbance and its
/// integrator; it is advanced over one sample period with the input held (zero-order hold)
/// and measured at the period's ends.
pub trait Plant: Send {
    /// Short name used in reports (`analytic`, `rapier`).
    fn name(&self) -> &'static str;
    /// The number of stages N (the state has 4N entries, the input N).
    fn n_stages(&self) -> usize;
    /// Puts the plant in the stage-major state `x0` (SI, 4N entries), at rest otherwise (no
    /// stored inputs). An error if the state does not fit the plant or cannot be set.
    fn reset(&mut self, x0: &[f64]) -> Result<()>;
    /// The current stage-major state, exactly as simulated (4N entries).
    fn state(&self) -> &[f64];
    /// Advances from `t0` to `t0 + dt` with the input `u` (one per stage: V for a voltage
    /// drive, A for a current drive) held constant over the interval. The disturbance is the
    /// plant's own and is evaluated inside the interval as the plant's integrator requires.
    /// `t0` comes from the simulator's integer tick clock.
    fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()>;
}

/// A plant whose dynamics are an explicit ODE ẋ = f(t, x, u), so that the continuous coupling
/// can integrate it together with the controller's states as one ODE.
pub trait OdePlant: Plant {
    /// ẋ = f(t, x, u) into `dx` (4N entries). `&mut self` lets the plant keep a workspace
    /// and memoise time-only terms (the disturbance) between calls at the same t.
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);
}

/// Forward kinematics of the arm's tip, for the tip trace and the tip-position error.
pub trait TaskSpace {
    /// The tip position (m, world frame) at the stage-major state x.
    fn tip(&mut self, x: &[f64]) -> [f64; 3];
}
