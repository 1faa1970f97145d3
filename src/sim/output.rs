//! What a run produces: the recorded trajectory, the metrics, how and why it stopped.

use super::SolverLog;
use crate::error::Error;
use crate::metrics::Metrics;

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
    /// Tip position x, y, z (m, world frame), when a [`TaskSpace`](crate::plant::TaskSpace) was given.
    pub tip: Option<[Vec<f64>; 3]>,
}

impl Trajectory {
    pub(crate) fn with_capacity(n_stages: usize, n: usize, tip: bool) -> Self {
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
    /// [`TaskSpace`](crate::plant::TaskSpace) and a reference.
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
    /// The controller's name ([`Controller::name`](crate::control::Controller::name)).
    pub controller: String,
    /// The controller's law and tuning ([`Controller::describe`](crate::control::Controller::describe)), for reports.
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
            controller: String::new(),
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
