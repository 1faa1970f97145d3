//! Controllers. A controller is a pure control law with internal states z: given the sampled
//! state, the reference and z it returns the voltage and ż. The simulator owns z and integrates
//! it (sampled coupling: over each period with the sample held; continuous coupling: together
//! with the plant), so one law serves both couplings and never allocates.
//!
//! The paper's controller ([`BarrierIsmc`]) and the baselines it is compared with, all reading
//! the same measured state x = [y, ẏ, θ, θ̇] and all subject to the simulator's saturation:
//! - [`Lqr`]: full-state LQR (CARE solved by Newton–Kleinman) with reference feedforward;
//! - [`PolePlacement`]: state feedback by Ackermann's formula (Quanser courseware poles);
//! - [`Pid`]: PID on the tip angle, derivative filter, back-calculation anti-windup;
//! - [`ClassicalIsmc`]: the barrier ISMC's surfaces with sign or boundary-layer switching;
//! - [`SuperTwisting`]: the same surfaces with super-twisting switching;
//! - [`OpenLoop`]: a voltage profile, no feedback (for validating the plants).
//!
//! Each is tuned once by the rule written in its module doc, never per scenario.

pub mod barrier_ismc;
pub mod classical_ismc;
pub mod ismc_core;
pub mod linear;
pub mod lqr;
pub mod open_loop;
pub mod pid;
pub mod pole_placement;
pub mod super_twisting;

pub use barrier_ismc::{BarrierIsmc, BarrierIsmcGains, SmdStart};
pub use classical_ismc::{ClassicalIsmc, ClassicalIsmcGains, Switching};
pub use ismc_core::SurfaceGains;
pub use linear::Feedforward;
pub use lqr::{Lqr, LqrWeights};
pub use open_loop::{OpenLoop, VoltageProfile};
pub use pid::{Pid, PidGains};
pub use pole_placement::{PolePlacement, PoleSpec};
pub use super_twisting::{SuperTwisting, SuperTwistingGains};

use nalgebra::SVector;

use crate::plant::State;
use crate::reference::RefSample;

/// Room for the internal states of any controller (the barrier ISMC uses 4: z1, z2, η, vo;
/// the super-twisting ISMC 6: those and w1, w2).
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
