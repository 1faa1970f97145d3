//! Controllers. A controller is a pure control law with internal states z: given the sampled
//! state, the reference and z it returns the voltage and ż. The simulator owns z and integrates
//! it (sampled coupling: over each period with the sample held; continuous coupling: together
//! with the plant), so one law serves both couplings and never allocates.

pub mod barrier_ismc;
pub mod open_loop;

pub use barrier_ismc::{BarrierIsmc, BarrierIsmcGains, SmdStart};
pub use open_loop::{OpenLoop, VoltageProfile};

use nalgebra::SVector;

use crate::plant::State;
use crate::reference::RefSample;

/// Room for the internal states of any controller (the barrier ISMC uses 4: z1, z2, η, vo).
pub const MAX_CTRL_STATES: usize = 6;

/// A controller's internal states; unused entries stay zero.
pub type CtrlState = SVector<f64, MAX_CTRL_STATES>;

/// One evaluation of a control law.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Eval {
    /// Armature voltage before the simulator's saturation, V.
    pub vm: f64,
    /// Rates of the internal states.
    pub zdot: CtrlState,
    /// The sliding variables (s1, s2) in their own units (rad/s), zero for a controller
    /// without them.
    pub s: [f64; 2],
    /// Whether |s_i| ≥ ε_i at this evaluation (a barrier escape).
    pub escaped: [bool; 2],
}

/// A control law for the SRV02 rotary flexible joint.
pub trait Controller: Send + Sync {
    /// Short name used in reports.
    fn name(&self) -> &'static str;
    /// Internal states at the first sample (t0, x0, r0).
    fn init(&self, t0: f64, x: &State, r: &RefSample) -> CtrlState;
    /// The control law at (t, x, r, z).
    fn eval(&self, t: f64, x: &State, r: &RefSample, z: &CtrlState) -> Eval;
    /// Band widths (ε1, ε2) of the sliding variables, when the controller has barrier
    /// surfaces whose ratios |s|/ε are meaningful; `None` otherwise.
    fn bands(&self) -> Option<[f64; 2]> {
        None
    }
    /// The largest integration step (s) at which this law's internal states are stable with
    /// explicit RK4, if it has fast internal dynamics.
    fn max_stable_step(&self) -> Option<f64> {
        None
    }
}
