//! The closed loop: a plant, a controller, one reference per stage, and the clock that ties
//! them. Everything is sized by the arm's number of stages N at the start of a run and nothing
//! is allocated inside the loop.
//!
//! # Timing (sampled coupling)
//! Time is t_k = k·T from an integer tick counter k (never a running float sum). At each tick:
//! 1. sample the plant: x_k = x(t_k) (the exact state, or with [`SimConfig::sensors`] its
//!    measurement: encoders, noise, estimated velocities, [`sensors`]);
//! 2. the controller computes u_k (one input per stage) from (x_k, r(t_k), z_k) (each stage's
//!    r(t_k) from a [`TickSampler`]);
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
//! # Continuous coupling (plants with an explicit ODE: [`OdePlant`])
//! Plant and controller states form one ODE, integrated by RK4 with step T/substeps; the control
//! law (and saturation) is evaluated at every RK4 stage. This is the continuous-time system the
//! paper simulates; the sampled loop tends to it as T → 0.
//!
//! Both loops check every evaluation for barrier escapes and every tick for a non-finite state
//! or input, and stop with the time when one appears.

use serde::{Deserialize, Serialize};

pub mod sensors;
pub mod stiff;
pub use sensors::{ActuatorConfig, SensorConfig};
pub use stiff::{run_stiff, SolverLog, StiffConfig};

use crate::control::{Controller, Eval, StageEval, MAX_CTRL_STATES};
use crate::error::Error;
use crate::metrics::{Metrics, MetricsAcc, MetricsConfig};
use crate::numerics::Rk4;
use crate::plant::{OdePlant, Plant, TaskSpace};
use crate::reference::{RefSample, Reference, TickSampler};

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

/// The recorded samples of one stage, SI units, one entry per recorded tick.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTrace {
    /// Reference xd_j (rad).
    pub xd: Vec<f64>,
    /// Link angle y_j = θ_j + α_j (rad), relative to link j−1.
    pub y: Vec<f64>,
    /// Deflection α_j = y_j − θ_j (rad).
    pub alpha: Vec<f64>,
    /// Motor angle θ_j (rad).
    pub theta: Vec<f64>,
    pub y_dot: Vec<f64>,
    pub theta_dot: Vec<f64>,
    /// Applied (saturated) input u_j (V or A).
    pub u: Vec<f64>,
    pub s1: Vec<f64>,
    pub s2: Vec<f64>,
}

impl StageTrace {
    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        StageTrace {
            xd: v(),
            y: v(),
            alpha: v(),
            theta: v(),
            y_dot: v(),
            theta_dot: v(),
            u: v(),
            s1: v(),
            s2: v(),
        }
    }
}

/// The recorded samples of a run: time, each stage's signals, and the tip's path when the
/// arm has N > 1 stages (the SRV02's outputs stay as they were).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub stages: Vec<StageTrace>,
    /// Tip position x, y, z (m, world frame), when a [`TaskSpace`] was given.
    pub tip: Option<[Vec<f64>; 3]>,
}

impl Trajectory {
    fn with_capacity(n_stages: usize, n: usize, tip: bool) -> Self {
        Trajectory {
            t: Vec::with_capacity(n),
            stages: (0..n_stages)
                .map(|_| StageTrace::with_capacity(n))
                .collect(),
            tip: tip.then(|| std::array::from_fn(|_| Vec::with_capacity(n))),
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// What a run produced. `stopped` holds the error that ended it early (non-finite state, or a
/// barrier escape under `OnEscape::Stop`); the trajectory and metrics then cover [0, t_stop),
/// every value in them finite.
#[derive(Debug)]
pub struct RunOutput {
    pub trajectory: Trajectory,
    /// The run's metrics: for N = 1 the stage's own; for N > 1 each metric's maximum over the
    /// stages (escapes: episodes in which any stage escaped; see `crate::metrics`).
    pub metrics: Metrics,
    /// Each stage's metrics.
    pub stage_metrics: Vec<Metrics>,
    /// max over the ticks of |tip − tip of the reference configuration| (m), when the run has a
    /// [`TaskSpace`] and a reference.
    pub max_tip_error: Option<f64>,
    pub stopped: Option<Error>,
    /// Band widths (ε1, ε2) of each stage's sliding variables, if the controller has them.
    pub bands: Option<Vec<[f64; 2]>>,
    /// The first barrier escape, if any.
    pub first_escape: Option<EscapeInfo>,
    /// The stiff integrator's step log, for runs with `timing.integrator = "stiff"`.
    pub solver: Option<SolverLog>,
    /// The contact episodes with end stops (rapier plant with `[[plant.end_stops]]`; `None`
    /// otherwise), and how many more episodes were not kept.
    pub contacts: Option<(Vec<crate::plant::ContactEvent>, u64)>,
    /// The controller's name ([`Controller::name`]).
    pub controller: &'static str,
    /// The controller's law and tuning ([`Controller::describe`]), for reports.
    pub description: crate::control::Description,
}

impl RunOutput {
    /// An output made of its parts, every other field empty (for reports built from known
    /// numbers, e.g. tests of the comparison's verdict).
    pub fn from_parts(trajectory: Trajectory, metrics: Metrics, stopped: Option<Error>) -> Self {
        RunOutput {
            stage_metrics: vec![metrics.clone()],
            trajectory,
            metrics,
            max_tip_error: None,
            stopped,
            bands: None,
            first_escape: None,
            solver: None,
            contacts: None,
            controller: "",
            description: Default::default(),
        }
    }

    /// `stopped` (ended early), `escaped` (completed with barrier escapes) or `ok`.
    pub fn status(&self) -> &'static str {
        match (&self.stopped, self.metrics.barrier_escapes) {
            (Some(_), _) => "stopped",
            (None, 0) => "ok",
            (None, _) => "escaped",
        }
    }
}

/// Where and how a sliding variable first left its band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscapeInfo {
    /// Time of the evaluation, s.
    pub t: f64,
    /// 1 for s1, 2 for s2.
    pub which: usize,
    /// The stage, 0-based.
    pub stage: usize,
    /// |s|/ε at that evaluation.
    pub ratio: f64,
}

impl EscapeInfo {
    /// The variable's name: `s2` on a single-stage arm, `s2_3` for stage 3 of a chain.
    pub fn label(&self, n_stages: usize) -> String {
        if n_stages == 1 {
            format!("s{}", self.which)
        } else {
            format!("s{}_{}", self.which, self.stage + 1)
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

/// Per-stage escape bookkeeping (an escape episode is an escaped period that follows one
/// without).
#[derive(Clone, Copy, Debug, Default)]
struct EscapeState {
    was: bool,
    now: bool,
}

impl EscapeState {
    /// Notes an escaped evaluation; true if it starts a new episode.
    #[inline(always)]
    fn hit(&mut self) -> bool {
        let new = !self.now && !self.was;
        self.now = true;
        new
    }

    #[inline(always)]
    fn end_period(&mut self) {
        self.was = self.now;
        self.now = false;
    }
}

/// Per-run bookkeeping shared by both loops, for `S` stages (see [`stages`]).
struct Books<'t, const S: usize> {
    n: usize,
    acc: Vec<MetricsAcc>,
    traj: Trajectory,
    bands: Option<Vec<[f64; 2]>>,
    /// Band reciprocals 1/ε1, 1/ε2 per stage (zero without bands).
    inv_bands: Vec<[f64; 2]>,
    /// Escape episodes per stage, and over all stages (the run's `barrier_escapes`).
    esc_stage: Vec<EscapeState>,
    esc_any: EscapeState,
    escapes_any: u64,
    first_escape_any: Option<f64>,
    first_escape: Option<EscapeInfo>,
    /// Ticks until the next recorded sample (a countdown instead of a division per tick).
    until_record: u64,
    task: Option<&'t mut dyn TaskSpace>,
    /// Whether the tip error is measured (a reference exists and a task space is given), its
    /// running maximum, and the reference configuration's state buffer [xd, 0, xd, 0] per stage.
    tip_error: bool,
    max_tip_error: f64,
    xref: Vec<f64>,
    controller: &'static str,
    description: crate::control::Description,
}

impl<'t, const S: usize> Books<'t, S> {
    fn new(
        cfg: &SimConfig,
        n: usize,
        controller: &(impl Controller + ?Sized),
        task: Option<&'t mut dyn TaskSpace>,
        tip_error: bool,
    ) -> Self {
        let bands = controller.bands();
        let rows = (cfg.ticks / cfg.record_every.max(1)) as usize + 2;
        let with_surfaces = bands.is_some();
        let inv_bands = match &bands {
            Some(b) => b.iter().map(|b| [1.0 / b[0], 1.0 / b[1]]).collect(),
            None => vec![[0.0; 2]; n],
        };
        Books {
            n,
            acc: (0..n)
                .map(|_| MetricsAcc::new(cfg.metrics, with_surfaces))
                .collect(),
            traj: Trajectory::with_capacity(n, rows, task.is_some()),
            bands,
            inv_bands,
            esc_stage: vec![EscapeState::default(); n],
            esc_any: EscapeState::default(),
            escapes_any: 0,
            first_escape_any: None,
            first_escape: None,
            until_record: 0,
            tip_error: tip_error && task.is_some(),
            task,
            max_tip_error: 0.0,
            xref: vec![0.0; 4 * n],
            controller: controller.name(),
            description: controller.describe(),
        }
    }

    #[inline(always)]
    fn n(&self) -> usize {
        stages::<S>(self.n)
    }

    /// Notes an evaluation's escape flags (every evaluation, RK4 stages included).
    #[inline(always)]
    fn check(&mut self, t: f64, ev: &Eval) {
        let n = self.n();
        let st = &ev.stages[..n];
        if st.iter().any(|e| e.escaped[0] | e.escaped[1]) {
            self.note_escape(t, ev);
        }
    }

    /// The rare part of [`Books::check`].
    #[cold]
    #[inline(never)]
    fn note_escape(&mut self, t: f64, ev: &Eval) {
        if self.esc_any.hit() {
            self.escapes_any += 1;
            if self.first_escape_any.is_none() {
                self.first_escape_any = Some(t);
            }
        }
        for j in 0..self.n {
            let e = ev.stages[j].escaped;
            if !(e[0] || e[1]) {
                continue;
            }
            if self.esc_stage[j].hit() {
                self.acc[j].escape(t);
            }
            if self.first_escape.is_none() {
                let i = if e[0] { 0 } else { 1 };
                let eps = self.bands.as_ref().map_or(1.0, |b| b[j][i]);
                self.first_escape = Some(EscapeInfo {
                    t,
                    which: i + 1,
                    stage: j,
                    ratio: ev.stages[j].s[i].abs() / eps,
                });
            }
        }
    }

    /// Closes a period: returns the stop error if the policy is `Stop` and it escaped.
    #[inline(always)]
    fn end_period(&mut self, on_escape: OnEscape) -> Option<Error> {
        if !self.esc_any.now && !self.esc_any.was {
            return None;
        }
        self.end_escaped_period(on_escape)
    }

    #[cold]
    #[inline(never)]
    fn end_escaped_period(&mut self, on_escape: OnEscape) -> Option<Error> {
        let stop = if self.esc_any.now && on_escape == OnEscape::Stop {
            self.first_escape.map(|e| Error::BarrierEscape {
                t: e.t,
                which: e.label(self.n),
                ratio: e.ratio,
            })
        } else {
            None
        };
        self.esc_any.end_period();
        for e in &mut self.esc_stage {
            e.end_period();
        }
        stop
    }

    /// The tick's bookkeeping shared by both loops: the stop error if the tick's values are not
    /// all finite (`finite`), else the escape check and the recording.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn begin_tick(
        &mut self,
        k: u64,
        cfg: &SimConfig,
        t: f64,
        r: &[RefSample],
        x: &[f64],
        u: &[f64],
        ev: &Eval,
        finite: bool,
    ) -> Option<Error> {
        if !finite {
            return Some(non_finite(t, x));
        }
        if let Some(i) = x.iter().position(|v| v.abs() > STATE_LIMIT) {
            return Some(Error::Diverged {
                t,
                what: format!(
                    "{} of stage {} (plant state)",
                    ["y", "ẏ", "θ", "θ̇"][i % 4],
                    i / 4 + 1
                ),
                limit: STATE_LIMIT,
            });
        }
        self.check(t, ev);
        self.tick(k, cfg, t, r, x, u, ev);
        None
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn tick(
        &mut self,
        k: u64,
        cfg: &SimConfig,
        t: f64,
        r: &[RefSample],
        x: &[f64],
        u: &[f64],
        ev: &Eval,
    ) {
        self.push_metrics(t, r, x, u, ev);
        // Recorded at k = 0, record_every, 2·record_every, … and at the last tick.
        if self.until_record == 0 || k == cfg.ticks {
            self.record(t, r, x, u, ev);
            self.until_record = cfg.record_every.max(1);
        }
        self.until_record -= 1;
    }

    /// A recorded sample of the stiff integrator's loop: checked for escapes, fed to the
    /// metrics and recorded.
    fn record_sample(&mut self, t: f64, r: &[RefSample], x: &[f64], u: &[f64], ev: &Eval) {
        self.check(t, ev);
        self.push_metrics(t, r, x, u, ev);
        self.record(t, r, x, u, ev);
    }

    /// Feeds one sample to the metrics (and the tip error), without recording it.
    #[inline(always)]
    fn push_metrics(&mut self, t: f64, r: &[RefSample], x: &[f64], u: &[f64], ev: &Eval) {
        let n = self.n();
        let (acc, ib, es) = (&mut self.acc[..n], &self.inv_bands[..n], &ev.stages[..n]);
        let (r, x, u) = (&r[..n], &x[..4 * n], &u[..n]);
        for j in 0..n {
            let xs = &x[4 * j..4 * j + 4];
            let ratio = [es[j].s[0] * ib[j][0], es[j].s[1] * ib[j][1]];
            acc[j].push(t, xs[0] - r[j].xd, xs[0] - xs[2], u[j], ratio);
        }
        if self.tip_error {
            self.tip_tick(r, x);
        }
    }

    /// The tip-position error at this tick: |tip(x) − tip(x_ref)|, x_ref = [xd, 0, xd, 0] per
    /// stage (the reference configuration, no deflection).
    #[inline(never)]
    fn tip_tick(&mut self, r: &[RefSample], x: &[f64]) {
        for j in 0..self.n {
            self.xref[4 * j] = r[j].xd;
            self.xref[4 * j + 2] = r[j].xd;
        }
        let task = self.task.as_mut().expect("tip_error needs a task space");
        let a = task.tip(x);
        let b = task.tip(&self.xref);
        let e = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        if e > self.max_tip_error {
            self.max_tip_error = e;
        }
    }

    #[inline(never)]
    fn record(&mut self, t: f64, r: &[RefSample], x: &[f64], u: &[f64], ev: &Eval) {
        self.traj.t.push(t);
        for (j, st) in self.traj.stages.iter_mut().enumerate() {
            let xs = &x[4 * j..4 * j + 4];
            st.xd.push(r[j].xd);
            st.y.push(xs[0]);
            st.alpha.push(xs[0] - xs[2]);
            st.theta.push(xs[2]);
            st.y_dot.push(xs[1]);
            st.theta_dot.push(xs[3]);
            st.u.push(u[j]);
            st.s1.push(ev.stages[j].s[0]);
            st.s2.push(ev.stages[j].s[1]);
        }
        if let (Some(task), Some(tip)) = (self.task.as_mut(), self.traj.tip.as_mut()) {
            let p = task.tip(x);
            for (v, c) in tip.iter_mut().zip(p) {
                v.push(c);
            }
        }
    }

    fn finish(self, stopped: Option<Error>) -> RunOutput {
        let stage_metrics: Vec<Metrics> = self.acc.iter().map(|a| a.finish()).collect();
        let metrics = Metrics::over_stages(&stage_metrics, self.escapes_any, self.first_escape_any);
        RunOutput {
            metrics,
            stage_metrics,
            max_tip_error: self.tip_error.then_some(self.max_tip_error),
            trajectory: self.traj,
            stopped,
            bands: self.bands,
            first_escape: self.first_escape,
            solver: None,
            contacts: None,
            controller: self.controller,
            description: self.description,
        }
    }
}

/// The bound on every plant state (rad, rad/s) beyond which a run is stopped as diverged:
/// 1e6 rad is 1.6e5 turns, 1e6 rad/s 1e4 times the SRV02's no-load speed, so no arm that is
/// still being controlled gets there, while a finite but runaway loop (an unsaturated law
/// whose voltage grows without bound) would otherwise run on to 1e35 and report it as a
/// tracking error.
pub const STATE_LIMIT: f64 = 1e6;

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

fn check_sizes(plant: usize, controller: usize, refs: usize, cfg: &SimConfig) -> Result<(), Error> {
    let sat = cfg.saturation.as_ref().map_or(plant, |s| s.len());
    if controller != plant || refs != plant || cfg.x0.len() != 4 * plant || sat != plant {
        return Err(Error::Failed(format!(
            "sizes do not match: the plant has {plant} stage(s), the controller {controller}, {refs} reference(s), an initial state of {} values (4 per stage) and {sat} saturation limit(s)",
            cfg.x0.len()
        )));
    }
    Ok(())
}

/// Runs the sampled-data loop (see the module doc) on any plant. Generic so that a concrete
/// plant's step is called without a vtable (`&mut dyn Plant` works too).
pub fn run_sampled<P: Plant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    inputs: Inputs,
    cfg: &SimConfig,
    progress: &mut dyn FnMut(u64),
) -> RunOutput {
    if single_stage(plant.n_stages(), controller.n_states()) {
        sampled::<1, P, C>(plant, controller, inputs, cfg, progress)
    } else {
        sampled::<0, P, C>(plant, controller, inputs, cfg, progress)
    }
}

fn sampled<const S: usize, P: Plant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    inputs: Inputs,
    cfg: &SimConfig,
    progress: &mut dyn FnMut(u64),
) -> RunOutput {
    let n_run = plant.n_stages();
    let refs = inputs.references;
    let mut books = Books::<S>::new(cfg, n_run, controller, inputs.task, inputs.tip_error);
    if let Err(e) = check_sizes(n_run, controller.n_stages(), refs.len(), cfg) {
        return books.finish(Some(e));
    }
    let n = stages::<S>(n_run);
    if let Err(e) = plant.reset(&cfg.x0) {
        return books.finish(Some(e));
    }
    let nz = state_len::<S>(controller.n_states());
    let subs = cfg.substeps.max(1);
    let h = cfg.period / subs as f64;
    let mut samplers: Vec<TickSampler> = refs
        .iter()
        .map(|r| TickSampler::new(r, cfg.period))
        .collect();
    let mut r = vec![RefSample::default(); n];
    for (s, ts) in r.iter_mut().zip(&mut samplers) {
        *s = ts.sample(0);
    }
    let mut z = vec![0.0; nz];
    controller.init(0.0, &cfg.x0, &r, &mut z);
    let mut ev = Eval::new(n, nz).with_workspace_of(controller);
    let mut ev_stage = Eval::new(n, nz).with_workspace_of(controller);
    let mut xbuf = vec![0.0; 4 * n];
    let mut ubuf = vec![0.0; n];
    let mut rk = Rk4::new(nz);
    let mut memo = RefMemo::new(n);
    let limit = cfg.saturation.as_deref();
    let mut sensors = cfg
        .sensors
        .clone()
        .map(|c| sensors::Sensors::new(c, n, cfg.period));
    let mut actuator = cfg.actuator.as_ref().map(|c| sensors::Actuator::new(c, n));
    let mut xmbuf = vec![0.0; if sensors.is_some() { 4 * n } else { 0 }];
    let (x, u, z) = (&mut xbuf[..4 * n], &mut ubuf[..n], &mut z[..nz]);
    let samplers = &mut samplers[..n];
    let r = &mut r[..n];
    for k in 0..=cfg.ticks {
        let t = k as f64 * cfg.period;
        x.copy_from_slice(&plant.state()[..4 * n]);
        for (s, ts) in r.iter_mut().zip(samplers.iter_mut()) {
            *s = ts.sample(k);
        }
        // What the controller sees: the exact sample, or the sensors' measurement of it.
        let xc: &[f64] = match sensors.as_mut() {
            None => x,
            Some(s) => {
                s.measure(k, x, &mut xmbuf[..4 * n]);
                &xmbuf[..4 * n]
            }
        };
        controller.eval(t, xc, r, z, &mut ev);
        saturate(&ev.stages, limit, u);
        if let Some(a) = actuator.as_mut() {
            a.apply(u);
        }
        // One sum carries any NaN or ∞ (a sum of finite values overflows only past 1e308,
        // where the run is garbage anyway): one test per tick instead of one per value.
        let sum: f64 = x.iter().sum::<f64>() + u.iter().sum::<f64>() + z.iter().sum::<f64>();
        if let Some(e) = books.begin_tick(k, cfg, t, r, x, u, &ev, sum.is_finite()) {
            return books.finish(Some(e));
        }
        if k == cfg.ticks {
            break;
        }
        // Controller states over [t_k, t_k + T], sample held. The tick's evaluation is the
        // first stage of the first substep.
        for i in 0..subs {
            let ts = t + i as f64 * h;
            match cfg.ctrl_integrator {
                CtrlIntegrator::Euler => {
                    if i > 0 {
                        controller.eval(ts, xc, memo.get(ts, refs), z, &mut ev_stage);
                        books.check(ts, &ev_stage);
                    }
                    let zdot = if i == 0 { &ev.zdot } else { &ev_stage.zdot };
                    let zdot = &zdot[..nz];
                    for j in 0..nz {
                        z[j] += zdot[j] * h;
                    }
                }
                CtrlIntegrator::Rk4 => {
                    let mut f = |tt: f64, zz: &[f64], dz: &mut [f64]| {
                        controller.eval(tt, xc, memo.get(tt, refs), zz, &mut ev_stage);
                        books.check(tt, &ev_stage);
                        dz.copy_from_slice(&ev_stage.zdot[..dz.len()]);
                    };
                    if i == 0 {
                        rk.k1_mut().copy_from_slice(&ev.zdot[..nz]);
                        rk.step_with_k1(ts, z, h, &mut f);
                    } else {
                        rk.step(ts, z, h, &mut f);
                    }
                }
            }
        }
        if let Err(e) = plant.advance(t, cfg.period, u) {
            return books.finish(Some(e));
        }
        if let Some(stop) = books.end_period(cfg.on_escape) {
            return books.finish(Some(stop));
        }
        if k % PROGRESS_EVERY == 0 {
            progress(k);
        }
    }
    progress(cfg.ticks);
    books.finish(None)
}

/// The continuous coupling's workspace: the joint state's RK4 stages, a stage evaluation, the
/// saturated inputs and the reference memo. Allocated once per run ([`ContinuousWork::new`]).
pub struct ContinuousWork {
    rk: Rk4,
    ev: Eval,
    u: Vec<f64>,
    u0: Vec<f64>,
    memo: RefMemo,
    /// Plant states 4N and controller states (padded for N = 1, see [`state_len`]).
    nx: usize,
    nz: usize,
}

impl ContinuousWork {
    /// For a plant of `n` stages and `controller`.
    pub fn new(controller: &(impl Controller + ?Sized), n: usize) -> Self {
        let nz = if single_stage(n, controller.n_states()) {
            state_len::<1>(controller.n_states())
        } else {
            controller.n_states()
        };
        ContinuousWork {
            rk: Rk4::new(4 * n + nz),
            ev: Eval::new(n, nz).with_workspace_of(controller),
            u: vec![0.0; n],
            u0: vec![0.0; n],
            memo: RefMemo::new(n),
            nx: 4 * n,
            nz,
        }
    }

    /// The joint state's length 4N + (controller states, padded for N = 1).
    pub fn joint_len(&self) -> usize {
        self.nx + self.nz
    }
}

/// One period [t, t + T] of the continuous coupling without the loop's bookkeeping:
/// `cfg.substeps` classical RK4 steps of the joint ODE
/// ẇ = (f(t, x, sat(u(t, x, r(t), z))), ż(t, x, r(t), z)), w = (x, z) of length
/// [`ContinuousWork::joint_len`], the control law evaluated at every stage (4 per RK4 step; the
/// references once per distinct stage time, the plant's time-only terms memoised by the plant).
/// `first`, the law's evaluation at (t, w) when the caller already has it, is reused as the
/// first stage; `check` sees every other stage's evaluation (escape detection).
#[allow(clippy::too_many_arguments)]
pub fn continuous_period<P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    references: &[Reference],
    cfg: &SimConfig,
    t: f64,
    w: &mut [f64],
    first: Option<&Eval>,
    check: &mut impl FnMut(f64, &Eval),
    work: &mut ContinuousWork,
) {
    if work.nx == 4 && work.nz == MAX_CTRL_STATES {
        period_single(
            plant,
            controller,
            &references[0],
            cfg,
            t,
            w,
            first,
            check,
            work,
        )
    } else {
        period(plant, controller, references, cfg, t, w, first, check, work)
    }
}

/// The joint state of a single-stage run: 4 plant states and the padded controller states.
type Joint1 = nalgebra::SVector<f64, { 4 + MAX_CTRL_STATES }>;

/// [`continuous_period`] for a single stage, on the fixed-size joint vector [`Joint1`] and
/// `numerics::rk4_step` (the same arithmetic as the slice RK4 of the general case: equal
/// results, checked by `numerics`' tests): the SRV02's continuous coupling is the paper's loop
/// and its hottest path, and fixed sizes keep it free of per-stage loops and length checks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn period_single<P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    reference: &Reference,
    cfg: &SimConfig,
    t: f64,
    w: &mut [f64],
    first: Option<&Eval>,
    check: &mut impl FnMut(f64, &Eval),
    work: &mut ContinuousWork,
) {
    let h = cfg.period / cfg.substeps.max(1) as f64;
    let limit = cfg.saturation.as_deref().map(|l| l[0]);
    let sat = |u: f64| match limit {
        Some(l) => u.clamp(-l, l),
        None => u,
    };
    let ev = &mut work.ev;
    let mut memo = crate::numerics::TimeMemo::new();
    let mut wv = Joint1::from_column_slice(&w[..4 + MAX_CTRL_STATES]);
    for i in 0..cfg.substeps.max(1) {
        let ts = t + i as f64 * h;
        let k1 = match (i, first) {
            (0, Some(e0)) => {
                let mut k1 = Joint1::zeros();
                let u = [sat(e0.stages[0].u)];
                plant.derivative(t, &wv.as_slice()[..4], &u, &mut k1.as_mut_slice()[..4]);
                k1.as_mut_slice()[4..].copy_from_slice(&e0.zdot[..MAX_CTRL_STATES]);
                Some(k1)
            }
            _ => None,
        };
        let mut f = |tt: f64, ww: &Joint1| -> Joint1 {
            let r = [memo.get(tt, |tt| reference.sample(tt))];
            controller.eval(tt, &ww.as_slice()[..4], &r, &ww.as_slice()[4..], ev);
            check(tt, ev);
            let mut d = Joint1::zeros();
            let u = [sat(ev.stages[0].u)];
            plant.derivative(tt, &ww.as_slice()[..4], &u, &mut d.as_mut_slice()[..4]);
            d.as_mut_slice()[4..].copy_from_slice(&ev.zdot[..MAX_CTRL_STATES]);
            d
        };
        wv = match k1 {
            Some(k1) => crate::numerics::rk4_step_from(ts, &wv, h, k1, &mut f),
            None => crate::numerics::rk4_step(ts, &wv, h, &mut f),
        };
    }
    w[..4 + MAX_CTRL_STATES].copy_from_slice(wv.as_slice());
}

/// [`continuous_period`] for any number of stages, on slices of the run's sizes.
#[allow(clippy::too_many_arguments)]
fn period<P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    references: &[Reference],
    cfg: &SimConfig,
    t: f64,
    w: &mut [f64],
    first: Option<&Eval>,
    check: &mut impl FnMut(f64, &Eval),
    work: &mut ContinuousWork,
) {
    let h = cfg.period / cfg.substeps.max(1) as f64;
    let limit = cfg.saturation.as_deref();
    let ContinuousWork {
        rk,
        ev,
        u,
        u0,
        memo,
        nx,
        nz,
    } = work;
    let nx = *nx;
    let wl = nx + *nz;
    let w = &mut w[..wl];
    let (u, u0) = (&mut u[..nx / 4], &mut u0[..nx / 4]);
    for i in 0..cfg.substeps.max(1) {
        let ts = t + i as f64 * h;
        let have_k1 = match (i, first) {
            (0, Some(e0)) => {
                saturate(&e0.stages, limit, u0);
                let (dx, dz) = rk.k1_mut()[..wl].split_at_mut(nx);
                plant.derivative(t, &w[..nx], u0, dx);
                dz.copy_from_slice(&e0.zdot[..wl - nx]);
                true
            }
            _ => false,
        };
        let mut f = |tt: f64, ww: &[f64], dw: &mut [f64]| {
            let (ww, dw) = (&ww[..wl], &mut dw[..wl]);
            let (x, z) = ww.split_at(nx);
            controller.eval(tt, x, memo.get(tt, references), z, ev);
            check(tt, ev);
            saturate(&ev.stages, limit, u);
            let (dx, dz) = dw.split_at_mut(nx);
            plant.derivative(tt, x, u, dx);
            dz.copy_from_slice(&ev.zdot[..wl - nx]);
        };
        if have_k1 {
            rk.step_with_k1(ts, w, h, &mut f);
        } else {
            rk.step(ts, w, h, &mut f);
        }
    }
}

/// Runs the continuous coupling (see the module doc) on a plant with an explicit ODE: at each
/// tick the law's evaluation is recorded and checked, then reused as the first RK4 stage of
/// [`continuous_period`].
pub fn run_continuous<P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    inputs: Inputs,
    cfg: &SimConfig,
    progress: &mut dyn FnMut(u64),
) -> RunOutput {
    if single_stage(plant.n_stages(), controller.n_states()) {
        continuous::<1, P, C>(plant, controller, inputs, cfg, progress)
    } else {
        continuous::<0, P, C>(plant, controller, inputs, cfg, progress)
    }
}

fn continuous<const S: usize, P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    inputs: Inputs,
    cfg: &SimConfig,
    progress: &mut dyn FnMut(u64),
) -> RunOutput {
    let n_run = plant.n_stages();
    let refs = inputs.references;
    let mut books = Books::<S>::new(cfg, n_run, controller, inputs.task, inputs.tip_error);
    if let Err(e) = check_sizes(n_run, controller.n_stages(), refs.len(), cfg) {
        return books.finish(Some(e));
    }
    let n = stages::<S>(n_run);
    let nx = 4 * n;
    let mut work = ContinuousWork::new(controller, n);
    // For S = 1 a compile-time constant (4 + MAX_CTRL_STATES), so the joint state's slices
    // have fixed lengths.
    let wl = nx + state_len::<S>(controller.n_states());
    debug_assert_eq!(wl, work.joint_len());
    let mut rbuf: Vec<RefSample> = refs.iter().map(|rf| rf.sample(0.0)).collect();
    let mut wbuf = vec![0.0; wl];
    wbuf[..nx].copy_from_slice(&cfg.x0);
    {
        let (x, z) = wbuf.split_at_mut(nx);
        controller.init(0.0, x, &rbuf, z);
    }
    let mut ev = Eval::new(n, wl - nx).with_workspace_of(controller);
    let mut ubuf = vec![0.0; n];
    let limit = cfg.saturation.as_deref();
    let (w, u, r) = (&mut wbuf[..wl], &mut ubuf[..n], &mut rbuf[..n]);
    for k in 0..=cfg.ticks {
        let t = k as f64 * cfg.period;
        for (s, rf) in r.iter_mut().zip(refs) {
            *s = rf.sample(t);
        }
        let (x, z) = w.split_at(nx);
        controller.eval(t, x, r, z, &mut ev);
        saturate(&ev.stages, limit, u);
        // One sum carries any NaN or ∞: one test per tick instead of one per value.
        let sum: f64 = w.iter().sum::<f64>() + u.iter().sum::<f64>();
        if let Some(e) = books.begin_tick(k, cfg, t, r, &w[..nx], u, &ev, sum.is_finite()) {
            return books.finish(Some(e));
        }
        if k == cfg.ticks {
            break;
        }
        continuous_period(
            plant,
            controller,
            refs,
            cfg,
            t,
            w,
            Some(&ev),
            &mut |tt, ev| books.check(tt, ev),
            &mut work,
        );
        if let Some(stop) = books.end_period(cfg.on_escape) {
            return books.finish(Some(stop));
        }
        if k % PROGRESS_EVERY == 0 {
            progress(k);
        }
    }
    progress(cfg.ticks);
    books.finish(None)
}
