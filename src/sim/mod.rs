//! The closed loop: a plant, a controller, one reference per stage, and the clock that ties
//! them. Everything is sized by the arm's number of stages N at the start of a run and nothing
//! is allocated inside the loop.
//!
//! # Timing (sampled coupling)
//! Time is t_k = k·T from an integer tick counter k (never a running float sum). At each tick:
//! 1. sample the plant: x_k = x(t_k) (the exact state, or with [`SimConfig::sensors`] its
//!    measurement: encoders, noise, estimated velocities, [`sensors`]);
//! 2. the controller computes u_k (one input per stage) from (x_k, r(t_k), z_k) (each stage's
//!    r(t_k) from a [`TickSampler`](crate::reference::TickSampler));
//! 3. saturate (if the scenario turns saturation on), then with [`SimConfig::actuator`]
//!    quantize by the DAC and delay by whole periods, to get the applied input;
//! 4. record (metrics at every tick, the trajectory every `record_every`-th tick);
//! 5. hold u_k while the plant advances over [t_k, t_k + T] (its own substeps), and integrate
//!    the controller's internal states over the same interval, the sample x_k held: by forward
//!    Euler z_{k+1} = z_k + T ż(t_k, x_k, z_k) (default: the discrete-time law a real-time
//!    target runs, one law evaluation per tick), or by RK4 with the reference at the stage
//!    times ([`CtrlIntegrator`]).
//!
//! The recorded u_k is therefore exactly the input held over [t_k, t_k + T].
//!
//! # Continuous coupling (plants with an explicit ODE: [`OdePlant`](crate::plant::OdePlant))
//! Plant and controller states form one ODE, integrated by RK4 with step T/substeps; the control
//! law (and saturation) is evaluated at every RK4 stage. This is the continuous-time system the
//! paper simulates; the sampled loop tends to it as T → 0.
//!
//! Both loops check every evaluation for barrier escapes and every tick for a non-finite state
//! or input, and stop with the time when one appears.

use serde::{Deserialize, Serialize};

mod books;
mod continuous;
mod output;
mod sampled;
pub mod sensors;
mod stepper;
pub mod stiff;

pub(crate) use books::Books;
pub use continuous::{continuous_period, run_continuous, ContinuousWork};
pub use output::{EscapeInfo, RunOutput, StageTrace, Trajectory};
pub use sampled::run_sampled;
pub use sensors::{ActuatorConfig, SensorConfig};
pub use stepper::Stepper;
pub use stiff::{run_stiff, SolverLog, StiffConfig};

use crate::control::{StageEval, MAX_CTRL_STATES};
use crate::error::Error;
use crate::metrics::MetricsConfig;
use crate::plant::TaskSpace;
use crate::reference::{RefSample, Reference};

/// How controller and plant are coupled in time (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    Sampled,
    Continuous,
}

/// How the sampled loop integrates the controller's internal states over a period.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CtrlIntegrator {
    /// Classical RK4, `substeps` steps per period, sample held (4 law evaluations per step).
    Rk4,
    /// Forward Euler, `substeps` steps per period (1 law evaluation per step, the first reused
    /// from the tick): stable for h ≤ 2/|λ|, i.e. 2e-5 s for the paper's SMD.
    Euler,
}

/// What a barrier escape does to the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnEscape {
    /// Count it, keep the clamped (finite) control and go on.
    Continue,
    /// Stop the run at the first escape and report it.
    Stop,
}

/// Everything the loop needs to know besides the pieces it couples.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Controller period T, s.
    pub period: f64,
    /// RK4 steps per period (plant in sampled coupling; the joint ODE in continuous).
    pub substeps: u32,
    /// Integrator of the controller's states in the sampled coupling.
    pub ctrl_integrator: CtrlIntegrator,
    /// Number of periods; the run covers [0, ticks·T].
    pub ticks: u64,
    /// Record the trajectory every this many ticks (and at the last tick).
    pub record_every: u64,
    pub coupling: Coupling,
    /// |u_j| limit per stage (V or A, by the stage's drive), if saturation is on.
    pub saturation: Option<Vec<f64>>,
    /// What the controller measures, if not the exact state (sampled coupling only).
    pub sensors: Option<SensorConfig>,
    /// How the input is applied, if not at once and unquantized (sampled coupling only).
    pub actuator: Option<ActuatorConfig>,
    pub on_escape: OnEscape,
    pub metrics: MetricsConfig,
    /// Initial plant state, stage-major [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s).
    pub x0: Vec<f64>,
}

/// The pieces of a run besides the plant and the controller.
pub struct Inputs<'a> {
    /// One reference per stage.
    pub references: &'a [Reference],
    /// Tip kinematics, for the tip trace and the tip-position error (N > 1 arms).
    pub task: Option<&'a mut dyn TaskSpace>,
    /// Whether the references define a tip-position error (a tracking run, not open loop).
    pub tip_error: bool,
}

impl<'a> Inputs<'a> {
    /// Just the references: no tip trace, no tip error (the SRV02's runs).
    pub fn references(references: &'a [Reference]) -> Self {
        Inputs {
            references,
            task: None,
            tip_error: false,
        }
    }
}

/// Progress is reported every this many ticks.
pub const PROGRESS_EVERY: u64 = 1 << 14;

/// The number of stages as the loop sees it: the compile-time constant `S` when `S > 0` (the
/// single-stage SRV02 runs with `S = 1`, so that its per-stage loops, slices and copies have
/// fixed sizes and compile to what a dedicated 4-state loop would), or the run's `n` (`S = 0`,
/// any N).
#[inline(always)]
fn stages<const S: usize>(n: usize) -> usize {
    if S > 0 {
        S
    } else {
        n
    }
}

/// The length of the controller-state buffer: for a single-stage run padded to the fixed
/// [`MAX_CTRL_STATES`] (the padding's rates stay zero), else the controller's own count.
#[inline(always)]
fn state_len<const S: usize>(nz: usize) -> usize {
    if S == 1 {
        MAX_CTRL_STATES
    } else {
        nz
    }
}

/// Whether a run of `n` stages with `nz` controller states takes the fixed-size single-stage
/// path (`S = 1`).
#[inline(always)]
fn single_stage(n: usize, nz: usize) -> bool {
    n == 1 && nz <= MAX_CTRL_STATES
}

/// The bound on every plant state (rad, rad/s) beyond which a run is stopped as diverged:
/// 1e6 rad is 1.6e5 turns, 1e6 rad/s 1e4 times the SRV02's no-load speed, so no arm that is
/// still being controlled gets there, while a finite but runaway loop (an unsaturated law
/// whose voltage grows without bound) would otherwise run on to 1e35 and report it as a
/// tracking error.
pub const STATE_LIMIT: f64 = 1e6;

/// The stop error of a state beyond [`STATE_LIMIT`], naming the first such entry.
#[inline(always)]
fn diverged(t: f64, x: &[f64]) -> Option<Error> {
    let i = x.iter().position(|v| v.abs() > STATE_LIMIT)?;
    Some(diverged_at(t, i))
}

#[cold]
fn diverged_at(t: f64, i: usize) -> Error {
    Error::Diverged {
        t,
        what: format!(
            "{} of stage {} (plant state)",
            ["y", "ẏ", "θ", "θ̇"][i % 4],
            i / 4 + 1
        ),
        limit: STATE_LIMIT,
    }
}

/// The stop error of a tick whose values are not all finite.
#[cold]
fn non_finite(t: f64, x: &[f64]) -> Error {
    let what = if x.iter().all(|v| v.is_finite()) {
        "control input or controller state"
    } else {
        "plant state"
    };
    Error::NonFinite {
        t,
        what: what.into(),
    }
}

/// The applied input: each stage's u clamped to ±limit when saturation is on.
#[inline(always)]
fn saturate(ev: &[StageEval], limit: Option<&[f64]>, out: &mut [f64]) {
    let n = out.len();
    let ev = &ev[..n];
    match limit {
        Some(l) => {
            let l = &l[..n];
            for j in 0..n {
                out[j] = ev[j].u.clamp(-l[j], l[j]);
            }
        }
        None => {
            for j in 0..n {
                out[j] = ev[j].u;
            }
        }
    }
}

/// One sample per stage of the references at time t, memoised over consecutive calls at the
/// same instant (the two middle RK4 stages).
struct RefMemo {
    t: f64,
    r: Vec<RefSample>,
}

impl RefMemo {
    fn new(n: usize) -> Self {
        RefMemo {
            t: f64::NAN,
            r: vec![RefSample::default(); n],
        }
    }

    #[inline(always)]
    fn get(&mut self, t: f64, refs: &[Reference]) -> &[RefSample] {
        if self.t != t {
            for (s, r) in self.r.iter_mut().zip(refs) {
                *s = r.sample(t);
            }
            self.t = t;
        }
        &self.r
    }
}
