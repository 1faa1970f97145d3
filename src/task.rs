//! Benchmark tasks: a scenario stepped by an agent (the core of the Gymnasium environments of
//! the Python package, `flexarm.gym`; docs/TASKS.md).
//!
//! A task is a scenario file of `scenarios/tasks/`, named in `scenarios/tasks/tasks.toml`, at
//! a control period T (default the file's 1 ms) over which the agent's input is held, while the
//! plant integrates underneath at the file's own step h = `period_s / substeps` (rapier:
//! `physics_step_s`). An [`Episode`] runs it: observation, action, reward, termination.
//!
//! # Reward
//! Per tick the cost is
//!
//! c_k = min(c_cap, Σ_j [(e1_j / 1°)² + (α_j / 1°)² + ρ (u_j / ū_j)²]),  ρ = 0.01,
//!
//! with e1_j = y_j − xd_j (rad) and α_j (rad) the *true* tracking error and deflection of stage
//! j at t_{k+1}, u_j the input applied over [t_k, t_{k+1}] and ū_j its saturation limit, and
//! c_cap = N·180² (a 180° error on every stage). The reward of the step k → k+1 is
//!
//! r_k = −(T / D) · c_k / c_ref,
//!
//! with D the episode's duration and c_ref the task's reference law's mean cost (`cost_ref` in
//! `tasks.toml`), so that this law's episode return Σ r_k is −1 on every task and a return
//! reads as "times the baseline's cost". A step that ends the episode early (diverged or
//! non-finite state, plant failure) pays c_cap for itself and every remaining tick.

use std::sync::Arc;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::scenario::{PlantKind, Scenario};
use crate::sim::{RunOutput, Stepper, STATE_LIMIT};
use crate::sweep::rng::{draw, SplitMix64};
use crate::sweep::spec::DrawSpec;

/// The weight ρ of the input in the per-tick cost (module doc).
pub const INPUT_WEIGHT: f64 = 0.01;
/// The scale of the tracking error and the deflection in the cost: 1°, in rad.
pub const ANGLE_SCALE: f64 = std::f64::consts::PI / 180.0;
/// The cap of the per-tick cost per stage: a 180° tracking error.
pub const COST_CAP_PER_STAGE: f64 = 180.0 * 180.0;

/// One `[[task]]` of `scenarios/tasks/tasks.toml`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskEntry {
    /// The task's versioned id (`SRV02Sine-v0`); Gymnasium registers it as `flexarm/<id>`.
    pub id: String,
    /// Its scenario file, relative to `scenarios/tasks/`.
    pub scenario: String,
    /// The constraint on every |α_j|, degrees (reported, not enforced).
    pub alpha_limit_deg: f64,
    /// The reference law's mean per-tick cost (the module doc's c_ref).
    pub cost_ref: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Registry {
    task: Vec<TaskEntry>,
}

const REGISTRY: &str = "scenarios/tasks/tasks.toml";

/// Every task of the registry, in its order.
pub fn registry() -> Vec<TaskEntry> {
    let text = crate::embedded::TASK_FILES
        .iter()
        .find(|(p, _)| *p == REGISTRY)
        .map(|(_, t)| *t)
        .expect("the task registry is embedded");
    let r: Registry = toml::from_str(text).expect("the embedded task registry parses");
    r.task
}

/// The ids of every task.
pub fn ids() -> Vec<String> {
    registry().into_iter().map(|t| t.id).collect()
}

/// How a task is run: the plant, the control period and the episode's length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TaskOptions {
    /// The plant (default: the file's, analytic).
    pub plant: Option<PlantKind>,
    /// The control period T, s: a whole multiple of the plant's step (default: the file's).
    pub control_period: Option<f64>,
    /// The episode's duration D, s (default: the file's).
    pub duration: Option<f64>,
}

/// A task, resolved: its entry and its scenario at the chosen plant, period and duration.
#[derive(Clone)]
pub struct Task {
    pub entry: TaskEntry,
    /// The scenario an episode steps (its `[controller]` is the reference law), every tick
    /// recorded.
    pub scenario: Scenario,
}

impl Task {
    /// The task `id` (with or without the `flexarm/` prefix) run as `opts` say.
    pub fn new(id: &str, opts: &TaskOptions) -> Result<Task> {
        let id = id.strip_prefix("flexarm/").unwrap_or(id);
        let Some(entry) = registry().into_iter().find(|t| t.id == id) else {
            return Err(Error::Usage(format!(
                "no task '{id}'; the tasks are: {}",
                ids().join(", ")
            )));
        };
        let name = format!("tasks/{}", entry.scenario.trim_end_matches(".toml"));
        let mut sc = Scenario::builtin(&name)?;
        if let Some(p) = opts.plant {
            sc = sc.with_plant(p)?;
        }
        if let Some(t) = opts.control_period {
            sc = at_period(&sc, t)?;
        }
        if let Some(d) = opts.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::Usage(format!(
                    "duration_s = {d}: give a duration > 0 s"
                )));
            }
            sc = sc.set("timing.duration_s", d.into())?;
        }
        let period = sc.sim.period;
        sc = sc.set("output.record_every_s", period.into())?;
        if sc.sim.saturation.is_none() {
            return Err(Error::scenario(
                &sc.source,
                "saturation.enabled",
                "a task scales its actions to the saturation limit: set enabled = true",
            ));
        }
        Ok(Task {
            entry,
            scenario: sc,
        })
    }

    /// The number of stages N.
    pub fn n_stages(&self) -> usize {
        self.scenario.n_stages()
    }

    /// The saturation limit ū_j per stage (V or A).
    pub fn limits(&self) -> &[f64] {
        self.scenario
            .sim
            .saturation
            .as_deref()
            .expect("checked in Task::new")
    }

    /// The control period T, s.
    pub fn period(&self) -> f64 {
        self.scenario.sim.period
    }

    /// The episode's length in ticks.
    pub fn ticks(&self) -> u64 {
        self.scenario.sim.ticks
    }

    /// The cost c_k (module doc) of true stage-major state `x` (4N), references' xd per stage
    /// `xd` and applied input `u` (N).
    pub fn cost(&self, x: &[f64], xd: impl Iterator<Item = f64>, u: &[f64]) -> f64 {
        let n = self.n_stages();
        let mut c = 0.0;
        for ((j, xd), lim) in (0..n).zip(xd).zip(self.limits()) {
            let (y, th) = (x[4 * j], x[4 * j + 2]);
            let e = (y - xd) / ANGLE_SCALE;
            let a = (y - th) / ANGLE_SCALE;
            let v = u[j] / lim;
            c += e * e + a * a + INPUT_WEIGHT * v * v;
        }
        c.min(self.cost_cap())
    }

    /// c_cap = N·180².
    pub fn cost_cap(&self) -> f64 {
        COST_CAP_PER_STAGE * self.n_stages() as f64
    }

    /// The reward of a step of cost `c` (module doc).
    pub fn reward(&self, c: f64) -> f64 {
        -c / (self.ticks() as f64 * self.entry.cost_ref)
    }

    /// The return of an episode that ends early at the step from tick `k`: that step and every
    /// remaining one pay c_cap.
    pub fn early_end_reward(&self, k: u64) -> f64 {
        self.reward(self.cost_cap()) * (self.ticks() - k) as f64
    }

    /// The episode return of a plain run of this task's scenario (`flexarm run`, or
    /// `Scenario::run_with` a law): Σ r_k over its recorded ticks (every tick is recorded), plus
    /// the early-end penalty if it stopped. The same number as stepping an [`Episode`] with the
    /// same inputs.
    pub fn episode_return(&self, out: &RunOutput) -> f64 {
        let tr = &out.trajectory;
        let n = self.n_stages();
        let len = tr.len();
        let mut x = vec![0.0; 4 * n];
        let mut u = vec![0.0; n];
        let mut ret = 0.0;
        for k in 1..len {
            for (j, s) in tr.stages.iter().enumerate() {
                x[4 * j] = s.y[k];
                x[4 * j + 2] = s.theta[k];
                u[j] = s.u[k - 1];
            }
            ret += self.reward(self.cost(&x, tr.stages.iter().map(|s| s.xd[k]), &u));
        }
        let steps = len.saturating_sub(1) as u64;
        if out.stopped.is_some() || steps < self.ticks() {
            ret += self.early_end_reward(steps);
        }
        ret
    }
}

/// `sc` at control period `t`: the plant's step h = period/substeps kept, substeps = t/h.
fn at_period(sc: &Scenario, t: f64) -> Result<Scenario> {
    let h = sc.sim.period / sc.sim.substeps.max(1) as f64;
    let m = (t / h).round();
    if !(t.is_finite() && t > 0.0) || m < 1.0 || ((m * h - t) / t).abs() > 1e-9 {
        return Err(Error::Usage(format!(
            "control_period_s = {t}: give a whole multiple of the plant's step {h:e} s"
        )));
    }
    sc.set("timing.period_s", t.into())?
        .set("timing.substeps", toml::Value::Integer(m as i64))
}

/// `base` with the fields `draws` drawn for episode `episode` of the series `seed`: draw i
/// from the stream (seed, episode, 1 + i). Returns the scenario and the drawn values.
pub fn randomized(
    base: &Scenario,
    draws: &[(String, DrawSpec)],
    seed: u64,
    episode: u64,
) -> Result<(Scenario, Vec<f64>)> {
    let mut sc = base.clone();
    let mut drawn = Vec::with_capacity(draws.len());
    for (i, (field, d)) in draws.iter().enumerate() {
        let mut rng = SplitMix64::stream(seed, episode, 1 + i as u64);
        let v = draw(d, &mut rng)?;
        sc = sc.set(field, v.into()).map_err(|e| match e {
            Error::Scenario { field, message, .. } => {
                Error::Usage(format!("randomize['{field}']: {message}"))
            }
            other => other,
        })?;
        drawn.push(v);
    }
    Ok((sc, drawn))
}

/// The sensors' noise seed of episode `episode` of the series `seed`: the first number of the
/// stream (seed, episode, 0), shifted to 63 bits so that it is a valid `sensors.seed`.
pub fn noise_seed(seed: u64, episode: u64) -> u64 {
    SplitMix64::stream(seed, episode, 0).next_u64() >> 1
}

/// The plain scenario whose run is the first episode of `seed` of an [`Episode`] of `task`
/// with `draws`: the draws applied (sorted by field, as [`Episode::new`] sorts them) and the
/// sensors' seed set. `flexarm evaluate` runs it; its [`Task::episode_return`] is the
/// episode's return under the same inputs.
pub fn episode_scenario(task: &Task, draws: &[(String, DrawSpec)], seed: u64) -> Result<Scenario> {
    let mut sorted = draws.to_vec();
    sorted.sort_by(|a, b| a.0.cmp(&b.0));
    let (mut sc, _) = randomized(&task.scenario, &sorted, seed, 0)?;
    if sc.sim.sensors.is_some() {
        sc = sc.set(
            "sensors.seed",
            toml::Value::Integer(noise_seed(seed, 0) as i64),
        )?;
    }
    Ok(sc)
}

/// What a step gives back besides the observation.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub reward: f64,
    /// The episode ended early (the state diverged or stopped being finite, or the plant
    /// failed): [`Episode::stop_reason`] says why.
    pub terminated: bool,
    /// The episode reached its duration.
    pub truncated: bool,
}

/// One environment: a task, its randomization and the episode being run.
pub struct Episode {
    task: Arc<Task>,
    /// (field, distribution) drawn at every reset, sorted by field.
    draws: Vec<(String, DrawSpec)>,
    /// The values of this episode's draws, in the order of `draws`.
    drawn: Vec<f64>,
    stepper: Stepper,
    /// The seed of the current series of episodes, and the episode's index in it.
    seed: u64,
    episode: u64,
    ended: bool,
    stop_reason: Option<String>,
    /// The input of the step being taken (V or A per stage), kept to avoid allocating per step.
    u: Vec<f64>,
}

impl Episode {
    /// An environment of `task` that draws the scenario fields `draws` (sweep files' `draw`
    /// tables: `plant.stiffness_scale` → uniform 0.8…1.2) at every reset. Call
    /// [`Episode::reset`] before stepping.
    pub fn new(task: Arc<Task>, mut draws: Vec<(String, DrawSpec)>) -> Result<Episode> {
        draws.sort_by(|a, b| a.0.cmp(&b.0));
        for w in draws.windows(2) {
            if w[0].0 == w[1].0 {
                return Err(Error::Usage(format!("randomize: '{}' twice", w[0].0)));
            }
        }
        let stepper = Stepper::new(
            task.scenario.plant()?,
            &task.scenario.references,
            &task.scenario.sim,
        )?;
        let n = task.n_stages();
        let mut ep = Episode {
            task,
            draws,
            drawn: Vec::new(),
            stepper,
            seed: 0,
            episode: 0,
            ended: true,
            stop_reason: None,
            u: vec![0.0; n],
        };
        // Check the draws' fields once, with a draw of seed 0, so that a misspelt field fails
        // here and not at some later reset.
        ep.randomized(0, 0)?;
        Ok(ep)
    }

    /// The task's scenario with this episode's draws applied ([`randomized`]), if it has any.
    fn randomized(&mut self, seed: u64, episode: u64) -> Result<Option<Scenario>> {
        if self.draws.is_empty() {
            self.drawn.clear();
            return Ok(None);
        }
        let (sc, drawn) = randomized(&self.task.scenario, &self.draws, seed, episode)?;
        self.drawn = drawn;
        Ok(Some(sc))
    }

    /// Starts an episode. `Some(seed)` starts a new series (episode 0 of `seed`); `None` the
    /// series' next episode. The sensors' noise seed of episode e is the first number of the
    /// stream (seed, e, 0) ([`Episode::noise_seed`]); the draws come from (seed, e, 1 + i).
    pub fn reset(&mut self, seed: Option<u64>) -> Result<()> {
        match seed {
            Some(s) => {
                self.seed = s;
                self.episode = 0;
            }
            None => self.episode += 1,
        }
        let (seed, e) = (self.seed, self.episode);
        if let Some(sc) = self.randomized(seed, e)? {
            self.stepper = Stepper::new(sc.plant()?, &sc.references, &sc.sim)?;
        }
        self.stepper.reset(Some(self.noise_seed()))?;
        self.ended = false;
        self.stop_reason = None;
        Ok(())
    }

    /// The observation at t_k: the measured state (4N; rad, rad/s) then xd_j, ẋd_j per stage
    /// (rad, rad/s), 6N values, each clamped to ±[`STATE_LIMIT`].
    pub fn observe(&self, out: &mut [f64]) {
        let n = self.task.n_stages();
        let m = self.stepper.measured();
        out[..4 * n].copy_from_slice(m);
        for (j, r) in self.stepper.references().iter().enumerate() {
            out[4 * n + 2 * j] = r.xd;
            out[4 * n + 2 * j + 1] = r.xd_dot;
        }
        for v in &mut out[..6 * n] {
            *v = v.clamp(-STATE_LIMIT, STATE_LIMIT);
        }
    }

    /// Applies `action` (one value per stage, the input as a fraction of its saturation limit;
    /// clipped to [−1, 1]) over one control period. Non-finite actions and a wrong length are
    /// usage errors; stepping an ended episode too.
    pub fn step(&mut self, action: &[f64]) -> Result<Transition> {
        let n = self.task.n_stages();
        if action.len() != n {
            return Err(Error::Usage(format!(
                "action: {} value(s) for a {n}-stage arm: give one per stage",
                action.len()
            )));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(Error::Usage(format!(
                "action[{i}] = {}: actions must be finite",
                action[i]
            )));
        }
        if self.ended {
            return Err(Error::Usage(
                "the episode has ended: call reset() before stepping again".into(),
            ));
        }
        for ((u, a), lim) in self.u.iter_mut().zip(action).zip(self.task.limits()) {
            *u = a.clamp(-1.0, 1.0) * lim;
        }
        let k = self.stepper.tick();
        if let Err(e) = self.stepper.step(&self.u) {
            self.ended = true;
            self.stop_reason = Some(e.to_string());
            return Ok(Transition {
                reward: self.task.early_end_reward(k),
                terminated: true,
                truncated: false,
            });
        }
        let c = self.task.cost(
            self.stepper.state(),
            self.stepper.references().iter().map(|r| r.xd),
            self.stepper.applied(),
        );
        let truncated = self.stepper.done();
        self.ended = truncated;
        Ok(Transition {
            reward: self.task.reward(c),
            terminated: false,
            truncated,
        })
    }

    /// The sensors' noise seed of this episode: the first number of the stream (seed,
    /// episode, 0), shifted to 63 bits so that it is a valid `sensors.seed` of a scenario file.
    pub fn noise_seed(&self) -> u64 {
        noise_seed(self.seed, self.episode)
    }

    /// The task.
    pub fn task(&self) -> &Arc<Task> {
        &self.task
    }
    /// The loop underneath (state, references, applied input, time).
    pub fn stepper(&self) -> &Stepper {
        &self.stepper
    }
    /// The episode's drawn values, with their fields.
    pub fn drawn(&self) -> impl Iterator<Item = (&str, f64)> {
        self.draws
            .iter()
            .map(|(f, _)| f.as_str())
            .zip(self.drawn.iter().copied())
    }
    /// Why the episode ended early, if it did.
    pub fn stop_reason(&self) -> Option<&str> {
        self.stop_reason.as_deref()
    }
    /// Whether the episode has ended (terminated or truncated).
    pub fn ended(&self) -> bool {
        self.ended
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Eval;

    /// Every task's reference law, stepped through an [`Episode`] on the analytic plant (every
    /// tick the law's u_k from the episode's measurement, as a fraction of the limit), returns
    /// −1 to within 1e-5: `cost_ref` in tasks.toml is its mean cost. The tolerance is the
    /// registry's rounding of cost_ref to 6 significant digits (5e-6), with margin. The return also
    /// equals [`Task::episode_return`] of the plain run of the same scenario to 1e-9
    /// (relative): the episode is the sampled loop (the law's inputs are within its limit
    /// except where it saturates, and saturating twice is saturating once).
    #[test]
    fn reference_law_returns_minus_one_on_every_task() {
        for entry in registry() {
            let task = Arc::new(Task::new(&entry.id, &TaskOptions::default()).unwrap());
            let law = task.scenario.controller().unwrap();
            assert_eq!(
                law.n_states(),
                0,
                "{}: the reference law is static",
                entry.id
            );
            let n = task.n_stages();
            let mut ep = Episode::new(task.clone(), vec![]).unwrap();
            ep.reset(Some(0)).unwrap();
            let mut ev = Eval::new(n, 0).with_workspace_of(law.as_ref());
            let mut ret = 0.0;
            let mut costs = 0.0;
            loop {
                let st = ep.stepper();
                law.eval(st.time(), st.measured(), st.references(), &[], &mut ev);
                let a: Vec<f64> = (0..n).map(|j| ev.stages[j].u / task.limits()[j]).collect();
                let tr = ep.step(&a).unwrap();
                assert!(!tr.terminated, "{}: {:?}", entry.id, ep.stop_reason());
                ret += tr.reward;
                costs += -tr.reward * entry.cost_ref;
                if tr.truncated {
                    break;
                }
            }
            let plain = episode_scenario(&task, &[], 0).unwrap();
            let plain = plain.run(&mut |_| {}).unwrap();
            let ret_plain = task.episode_return(&plain);
            println!("{}: return {ret:.6}, mean cost {costs:.6e}", entry.id);
            assert!(
                (ret - ret_plain).abs() <= 1e-9 * ret.abs(),
                "{}: episode {ret} vs plain run {ret_plain}",
                entry.id
            );
            assert!((ret + 1.0).abs() < 1e-5, "{}: return {ret}", entry.id);
        }
    }

    /// An SRV02 task started beyond the state limit (y = 2e8°): the first step terminates, and
    /// pays c_cap for every tick of the episode, i.e. a return of −c_cap/c_ref; the plain run
    /// of the same scenario, which stops at its first tick, is given the same return by
    /// [`Task::episode_return`].
    #[test]
    fn a_diverged_episode_pays_the_cap_for_every_tick() {
        let mut task = Task::new("SRV02Sine-v0", &TaskOptions::default()).unwrap();
        let x0 = toml::Value::Array(vec![2e8.into(), 0.0.into(), 2e8.into(), 0.0.into()]);
        task.scenario = task.scenario.set("plant.initial_state_deg", x0).unwrap();
        let task = Arc::new(task);
        let mut ep = Episode::new(task.clone(), vec![]).unwrap();
        ep.reset(Some(0)).unwrap();
        let tr = ep.step(&[0.0]).unwrap();
        assert!(tr.terminated && !tr.truncated);
        assert!(ep.stop_reason().unwrap().contains("diverged"));
        let all = -task.cost_cap() / task.entry.cost_ref;
        assert!(
            (tr.reward - all).abs() <= 1e-12 * all.abs(),
            "{}",
            tr.reward
        );
        assert!(ep.step(&[0.0]).is_err(), "an ended episode refuses a step");
        let plain = task.scenario.run(&mut |_| {}).unwrap();
        assert!(plain.stopped.is_some());
        let r = task.episode_return(&plain);
        assert!((r - all).abs() <= 1e-12 * all.abs(), "{r}");
    }

    /// A randomized episode (stiffness and disturbance drawn, rig noise) is the plain run of
    /// [`episode_scenario`] of the same seed: the LQR fed through the episode returns what
    /// [`Task::episode_return`] gives the plain run, to 1e-12 relative (the same loop; the
    /// sum is taken in the same order).
    #[test]
    fn a_randomized_episode_is_its_episode_scenario() {
        let task = Arc::new(
            Task::new(
                "SRV02RigSine-v0",
                &TaskOptions {
                    duration: Some(1.0),
                    ..Default::default()
                },
            )
            .unwrap(),
        );
        let draws = vec![
            (
                "plant.stiffness_scale".to_string(),
                DrawSpec::Uniform {
                    low: 0.8,
                    high: 1.2,
                },
            ),
            (
                "plant.disturbance.amplitude".to_string(),
                DrawSpec::Uniform {
                    low: 0.0,
                    high: 1.0,
                },
            ),
        ];
        let law = task.scenario.controller().unwrap();
        let mut ep = Episode::new(task.clone(), draws.clone()).unwrap();
        ep.reset(Some(3)).unwrap();
        let mut ev = Eval::new(1, 0).with_workspace_of(law.as_ref());
        let mut ret = 0.0;
        loop {
            let st = ep.stepper();
            law.eval(st.time(), st.measured(), st.references(), &[], &mut ev);
            let tr = ep.step(&[ev.stages[0].u / task.limits()[0]]).unwrap();
            ret += tr.reward;
            if tr.truncated {
                break;
            }
        }
        let sc = episode_scenario(&task, &draws, 3).unwrap();
        assert_ne!(sc.spec.plant.stiffness_scale, 1.0);
        let plain = task.episode_return(&sc.run(&mut |_| {}).unwrap());
        assert!((ret - plain).abs() <= 1e-12 * ret.abs(), "{ret} vs {plain}");
    }
}
