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
//! For N-stage arms (any N, N = 1 included), on the nominal arm's model
//! ([`crate::dynamics::ControlModel`]):
//! - [`VectorIsmc`]: the paper's law carried joint by joint (virtual control by RNEA);
//! - [`DecentralizedIsmc`]: the SRV02 law per joint, couplings left to the sliding mode;
//! - [`MotorPd`]: motor PD with gravity compensation;
//! - [`DecoupledLqr`]: one LQR per joint with Quanser's weights.
//!
//! Each is tuned once by the rule written in its module doc, never per scenario. A user's law
//! implements [`Controller`] (a pure law whose states the simulator integrates, for either
//! coupling) or [`DigitalController`] (a stateful `reset` / `step`, for the sampled coupling).

pub mod barrier_ismc;
pub mod classical_ismc;
pub mod decentralized_ismc;
pub mod decoupled_lqr;
pub mod digital;
pub mod ismc_core;
pub mod linear;
pub mod lqr;
pub mod motor_pd;
pub mod open_loop;
pub mod pid;
pub mod pole_placement;
pub mod super_twisting;
pub mod vector_ismc;

pub use barrier_ismc::{BarrierIsmc, BarrierIsmcGains, SmdStart};
pub use classical_ismc::{ClassicalIsmc, ClassicalIsmcGains, Switching};
pub use decentralized_ismc::DecentralizedIsmc;
pub use decoupled_lqr::{DecoupledLqr, QuanserWeights};
pub use digital::{Digital, DigitalController};
pub use ismc_core::SurfaceGains;
pub use linear::Feedforward;
pub use lqr::{Lqr, LqrWeights};
pub use motor_pd::{MotorPd, MotorPdGains};
pub use open_loop::{InputProfile, OpenLoop};
pub use pid::{Pid, PidGains};
pub use pole_placement::{PolePlacement, PoleSpec};
pub use super_twisting::{SuperTwisting, SuperTwistingGains};
pub use vector_ismc::VectorIsmc;

use crate::model::State;
use crate::reference::RefSample;

/// Room for the internal states of any single-stage (SRV02) controller (the barrier ISMC uses
/// 4: z1, z2, η, vo; the super-twisting ISMC 6: those and w1, w2).
pub const MAX_CTRL_STATES: usize = 6;

/// One stage's part of an evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageEval {
    /// Input before the simulator's saturation: V for a voltage drive, A for a current drive.
    pub u: f64,
    /// The sliding variables (s1, s2) in their own units (rad/s), zero for a controller without
    /// them.
    pub s: [f64; 2],
    /// Whether |s_i| ≥ ε_i at this evaluation (a barrier escape).
    pub escaped: [bool; 2],
}

/// Scratch space a law needs beyond its outputs, allocated once per run with its [`Eval`]
/// ([`Controller::workspace`]): the rigid-body workspace of a law that evaluates the arm's
/// model ([`crate::dynamics::ControlData`]). Its contents are not part of an
/// evaluation's value: two workspaces always compare equal.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    pub(crate) control: Option<crate::dynamics::ControlData>,
}

impl PartialEq for Workspace {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// One evaluation of a control law, written into buffers allocated once per run
/// ([`Eval::for_controller`]) so that the loop never allocates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Eval {
    /// Rates of the internal states (at least [`Controller::n_states`] entries; the loop may
    /// pad them, and padded rates stay zero).
    pub zdot: Vec<f64>,
    /// Per stage j = 0…N−1: the input, the sliding variables and their escape flags.
    pub stages: Vec<StageEval>,
    /// The law's scratch space (empty for the laws that need none).
    pub work: Workspace,
}

impl Eval {
    /// Zeroed buffers for `n_stages` stages and `n_states` internal states.
    pub fn new(n_stages: usize, n_states: usize) -> Self {
        Eval {
            zdot: vec![0.0; n_states],
            stages: vec![StageEval::default(); n_stages],
            work: Workspace::default(),
        }
    }

    /// The same buffers with `c`'s scratch space ([`Controller::workspace`]).
    pub fn with_workspace_of(mut self, c: &(impl Controller + ?Sized)) -> Self {
        self.work = c.workspace();
        self
    }

    /// Buffers sized for `c`, with its scratch space.
    pub fn for_controller(c: &(impl Controller + ?Sized)) -> Self {
        Self::new(c.n_stages(), c.n_states()).with_workspace_of(c)
    }

    /// Whether any stage escaped its band at this evaluation.
    #[inline]
    pub fn any_escaped(&self) -> bool {
        self.stages.iter().any(|e| e.escaped[0] | e.escaped[1])
    }

    /// Writes a single-stage evaluation (stage 0).
    #[inline(always)]
    pub(crate) fn set_stage0(&mut self, u: f64, s: [f64; 2], escaped: [bool; 2]) {
        self.stages[0] = StageEval { u, s, escaped };
    }
}

/// The SRV02 state x = [y, ẏ, θ, θ̇] of a single-stage arm from the stage-major state slice.
#[inline(always)]
pub(crate) fn stage0(x: &[f64]) -> State {
    let x: &[f64; 4] = x[..4].try_into().expect("a stage has 4 states");
    State::from(*x)
}

/// What a report says about a controller: its law in one line and its tuning (with the
/// values in use) in another.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Description {
    pub law: String,
    pub tuning: String,
}

/// A control law for an N-stage arm (N = 1: the SRV02 rotary flexible joint). It reads the
/// measured stage-major state x = [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s) and one reference sample
/// per stage, and returns the input per stage and the rates of its internal states z.
pub trait Controller: Send + Sync {
    /// Short name used in reports (`lqr`, `barrier_ismc`, or a user's own).
    fn name(&self) -> String;
    /// The law and its tuning, for reports.
    fn describe(&self) -> Description;
    /// The number of stages N the law is built for. Default 1.
    fn n_stages(&self) -> usize {
        1
    }
    /// Whether the law keeps its own state between samples and must be evaluated exactly once
    /// per sample ([`Digital`]): it runs in the sampled coupling only. Default false.
    fn sampled_only(&self) -> bool {
        false
    }
    /// The first failure the law reported during the run that just ended, as (t, message),
    /// taken (a second call returns `None`): a digital law's `reset` or `step` error. The run
    /// stops at it, and its message becomes the run's `stop_reason`. Default: none.
    fn failure(&self) -> Option<(f64, String)> {
        None
    }
    /// The number of internal states. Default 0 (a static law).
    fn n_states(&self) -> usize {
        0
    }
    /// Internal states at the first sample (t0, x0, r0), written into `z` (zeroed by the
    /// caller, length [`Controller::n_states`]). Default: nothing to set (a static law).
    fn init(&self, _t0: f64, _x: &[f64], _r: &[RefSample], _z: &mut [f64]) {}
    /// The control law at (t, x, r, z), written into `out` (sized by
    /// [`Eval::for_controller`]; every field the law produces is overwritten).
    fn eval(&self, t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval);
    /// Band widths (ε1, ε2) of each stage's sliding variables, when the controller has barrier
    /// surfaces whose ratios |s|/ε are meaningful; `None` otherwise.
    fn bands(&self) -> Option<Vec<[f64; 2]>> {
        None
    }
    /// The largest integration step (s) at which this law's internal states are stable with
    /// explicit RK4, if it has fast internal dynamics.
    fn max_stable_step(&self) -> Option<f64> {
        None
    }
    /// The scratch space [`Controller::eval`] expects in [`Eval::work`] (allocated once per
    /// run). Default: none.
    fn workspace(&self) -> Workspace {
        Workspace::default()
    }
    /// The banded sliding variables an implicit integrator may take as coordinates in place of
    /// the internal states that integrate them ([`SurfaceCoordinate`]). Default: none.
    fn surface_coordinates(&self) -> Vec<SurfaceCoordinate> {
        Vec::new()
    }
    /// φ_i of surface `i` of [`Controller::surface_coordinates`] at (x, r, z), computed with
    /// the same operations as [`Controller::eval`] computes it (so that z_k = s − φ_i gives
    /// back s to the last bits).
    fn surface_offset(&self, _i: usize, _x: &[f64], _r: &[RefSample], _z: &[f64]) -> f64 {
        0.0
    }
    /// dφ_i/dt along the motion, from the rates ẋ (the plant's) and ż (the law's).
    fn surface_offset_rate(
        &self,
        _i: usize,
        _xdot: &[f64],
        _r: &[RefSample],
        _zdot: &[f64],
    ) -> f64 {
        0.0
    }
}

/// A sliding variable written as s = z_k + φ(x, r, z), with z_k one of the law's internal
/// states and φ not depending on any such z_k (e.g. the barrier ISMC's s1 = z1 + e2,
/// s2 = z2 + e4). The stiff integrator takes s itself as its coordinate in place of z_k: the law
/// then reads s without the cancellation in z_k + φ (whose terms reach ±200 rad/s in the
/// paper's voltage impulses while the gap ε − |s| is 1e-11), and the band |s| < ε, the domain of
/// the barrier, is a bound on one coordinate (`docs/CONTROLLER.md` §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceCoordinate {
    /// Index of z_k in the law's internal states.
    pub state: usize,
    /// The band ε (the variable's own unit).
    pub eps: f64,
}

/// "defaults" or "changed from the defaults", for [`Description::tuning`].
pub(crate) fn defaults_word(is_default: bool) -> &'static str {
    if is_default {
        "defaults"
    } else {
        "changed from the defaults"
    }
}

/// A single-stage law's internal states at (t0, x, r), as a new vector (allocates: for tests
/// and one-off evaluations, not for the loop).
pub fn init_single(c: &(impl Controller + ?Sized), t0: f64, x: &State, r: &RefSample) -> Vec<f64> {
    let mut z = vec![0.0; c.n_states()];
    c.init(t0, x.as_slice(), std::slice::from_ref(r), &mut z);
    z
}

/// One evaluation of a single-stage law at (t, x, r, z), into new buffers (allocates: for
/// tests and one-off evaluations, not for the loop).
pub fn eval_single(
    c: &(impl Controller + ?Sized),
    t: f64,
    x: &State,
    r: &RefSample,
    z: &[f64],
) -> Eval {
    let mut e = Eval::for_controller(c);
    c.eval(t, x.as_slice(), std::slice::from_ref(r), z, &mut e);
    e
}
