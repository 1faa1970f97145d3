//! The bookkeeping the three loops (sampled, continuous, stiff) share: escape episodes, metrics, the recorded trajectory and the
//! tip error, fed once per tick.

use super::{
    diverged, non_finite, stages, EscapeInfo, Inputs, OnEscape, RunOutput, SimConfig, Trajectory,
};
use crate::control::{Controller, Eval};
use crate::error::Error;
use crate::metrics::{Metrics, MetricsAcc};
use crate::plant::TaskSpace;
use crate::reference::RefSample;

/// Per-stage escape bookkeeping (an escape episode is an escaped period that follows one
/// without).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct EscapeState {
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
pub(crate) struct Books<'t, const S: usize> {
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
    controller: String,
    description: crate::control::Description,
}

impl<'t, const S: usize> Books<'t, S> {
    /// The books of a run of `n` plant stages, after checking that the controller, the
    /// references, the initial state and the saturation limits have the plant's size (the
    /// three loops' common start); the finished, stopped output when they do not.
    pub(crate) fn open(
        cfg: &SimConfig,
        n: usize,
        controller: &(impl Controller + ?Sized),
        inputs: Inputs<'t>,
    ) -> Result<Self, RunOutput> {
        let refs = inputs.references.len();
        let books = Self::new(cfg, n, controller, inputs.task, inputs.tip_error);
        match check_sizes(n, controller.n_stages(), refs, cfg) {
            Ok(()) => Ok(books),
            Err(e) => Err(books.finish(Some(e))),
        }
    }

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
    pub(crate) fn n(&self) -> usize {
        stages::<S>(self.n)
    }

    /// Notes an evaluation's escape flags (every evaluation, RK4 stages included).
    #[inline(always)]
    pub(crate) fn check(&mut self, t: f64, ev: &Eval) {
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
    pub(crate) fn end_period(&mut self, on_escape: OnEscape) -> Option<Error> {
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
    pub(crate) fn begin_tick(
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
        if let Some(e) = diverged(t, x) {
            return Some(e);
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
    pub(crate) fn record_sample(
        &mut self,
        t: f64,
        r: &[RefSample],
        x: &[f64],
        u: &[f64],
        ev: &Eval,
    ) {
        self.check(t, ev);
        self.push_metrics(t, r, x, u, ev);
        self.record(t, r, x, u, ev);
    }

    /// Feeds one sample to the metrics (and the tip error), without recording it.
    #[inline(always)]
    pub(crate) fn push_metrics(
        &mut self,
        t: f64,
        r: &[RefSample],
        x: &[f64],
        u: &[f64],
        ev: &Eval,
    ) {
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

    pub(crate) fn finish(self, stopped: Option<Error>) -> RunOutput {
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
