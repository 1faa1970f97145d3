//! The sampled loop driven from outside: the caller gives the input of each period, as a
//! learning agent or a Gymnasium environment does. The timing is the sampled loop's (the
//! module doc of [`super`]): at t_k the plant is sampled (through the sensors, if any), the
//! caller's input u_k is saturated, quantized and delayed by the actuator, and held while the
//! plant advances over [t_k, t_k + T]. Driven by a law's own u_k, the states are those of
//! [`super::run_sampled`] bit for bit (`stepper_driven_by_the_law_is_the_sampled_loop`).

use super::{diverged, non_finite, saturate, sensors, Coupling, SimConfig};
use crate::control::StageEval;
use crate::error::{Error, Result};
use crate::plant::Plant;
use crate::reference::{RefSample, Reference, TickSampler};

/// A plant, its references, sensors and actuator, stepped one control period at a time.
pub struct Stepper {
    plant: Box<dyn Plant>,
    samplers: Vec<TickSampler>,
    cfg: SimConfig,
    sensors: Option<sensors::Sensors>,
    actuator: Option<sensors::Actuator>,
    /// Ticks done in this episode: the plant is at t_k = k·T.
    k: u64,
    /// r(t_k) per stage.
    r: Vec<RefSample>,
    /// The measurement of x(t_k) (the exact state without sensors), 4N.
    xm: Vec<f64>,
    /// The input applied over the last period (after saturation and actuator), N.
    u: Vec<f64>,
    ev: Vec<StageEval>,
    /// Why the episode stopped early, if it did.
    stopped: Option<Error>,
}

impl Stepper {
    /// A stepper of `plant` in the loop `cfg` (sampled coupling; its `ticks` is the episode's
    /// length, its `x0` the initial state), one reference per stage. Call [`Stepper::reset`]
    /// before the first step.
    pub fn new(plant: Box<dyn Plant>, references: &[Reference], cfg: &SimConfig) -> Result<Self> {
        let n = plant.n_stages();
        if cfg.coupling != Coupling::Sampled {
            return Err(Error::Usage(
                "a stepper needs the sampled coupling (timing.coupling = \"sampled\")".into(),
            ));
        }
        if references.len() != n || cfg.x0.len() != 4 * n {
            return Err(Error::Usage(format!(
                "a stepper of {n} stage(s) got {} reference(s) and {} initial state(s)",
                references.len(),
                cfg.x0.len()
            )));
        }
        Ok(Stepper {
            plant,
            samplers: references
                .iter()
                .map(|r| TickSampler::new(r, cfg.period))
                .collect(),
            cfg: cfg.clone(),
            sensors: None,
            actuator: None,
            k: 0,
            r: vec![RefSample::default(); n],
            xm: vec![0.0; 4 * n],
            u: vec![0.0; n],
            ev: vec![StageEval::default(); n],
            stopped: None,
        })
    }

    /// Starts an episode: the plant at `x0`, the clock at 0, the sensors and actuator new (the
    /// sensors' noise drawn from `noise_seed`, else the scenario's `sensors.seed`), and the
    /// first measurement taken.
    pub fn reset(&mut self, noise_seed: Option<u64>) -> Result<()> {
        let n = self.n_stages();
        self.plant.reset(&self.cfg.x0)?;
        self.k = 0;
        self.stopped = None;
        self.u.iter_mut().for_each(|u| *u = 0.0);
        self.sensors = self.cfg.sensors.clone().map(|mut c| {
            if let Some(s) = noise_seed {
                c.seed = s;
            }
            sensors::Sensors::new(c, n, self.cfg.period)
        });
        self.actuator = self
            .cfg
            .actuator
            .as_ref()
            .map(|c| sensors::Actuator::new(c, n));
        self.sample();
        Ok(())
    }

    /// Samples the references and measures the plant at the current tick.
    fn sample(&mut self) {
        for (s, ts) in self.r.iter_mut().zip(&mut self.samplers) {
            *s = ts.sample(self.k);
        }
        let x = self.plant.state();
        match self.sensors.as_mut() {
            None => self.xm.copy_from_slice(x),
            Some(s) => s.measure(self.k, x, &mut self.xm),
        }
    }

    /// Applies `u` (one input per stage, V or A, before saturation) over [t_k, t_k + T] and
    /// takes the next measurement. An error stops the episode (a non-finite or diverged state,
    /// a plant failure) and is kept in [`Stepper::stopped`]; stepping a stopped or finished
    /// episode is a usage error.
    pub fn step(&mut self, u: &[f64]) -> Result<()> {
        let n = self.n_stages();
        if u.len() != n {
            return Err(Error::Usage(format!(
                "{} input(s) for a {n}-stage arm",
                u.len()
            )));
        }
        if self.stopped.is_some() || self.done() {
            return Err(Error::Usage(
                "the episode has ended: reset before stepping again".into(),
            ));
        }
        let t = self.time();
        for (e, v) in self.ev.iter_mut().zip(u) {
            e.u = *v;
        }
        saturate(&self.ev, self.cfg.saturation.as_deref(), &mut self.u);
        if let Some(a) = self.actuator.as_mut() {
            a.apply(&mut self.u);
        }
        if !self.u.iter().all(|v| v.is_finite()) {
            return Err(self.stop(non_finite(t, self.plant.state())));
        }
        if let Err(e) = self.plant.advance(t, self.cfg.period, &self.u) {
            return Err(self.stop(e));
        }
        self.k += 1;
        let t = self.time();
        let x = self.plant.state();
        if !x.iter().all(|v| v.is_finite()) {
            return Err(self.stop(non_finite(t, x)));
        }
        if let Some(e) = diverged(t, x) {
            return Err(self.stop(e));
        }
        self.sample();
        Ok(())
    }

    fn stop(&mut self, e: Error) -> Error {
        let copy = Error::Failed(e.to_string());
        self.stopped = Some(e);
        copy
    }

    /// The number of stages N.
    pub fn n_stages(&self) -> usize {
        self.r.len()
    }
    /// The tick k of the current sample.
    pub fn tick(&self) -> u64 {
        self.k
    }
    /// t_k = k·T, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.cfg.period
    }
    /// The control period T, s.
    pub fn period(&self) -> f64 {
        self.cfg.period
    }
    /// The episode's length in ticks.
    pub fn ticks(&self) -> u64 {
        self.cfg.ticks
    }
    /// Whether the episode has reached its last tick.
    pub fn done(&self) -> bool {
        self.k >= self.cfg.ticks
    }
    /// The measured state at t_k (4N; rad, rad/s): what a controller sees.
    pub fn measured(&self) -> &[f64] {
        &self.xm
    }
    /// The true state at t_k (4N; rad, rad/s).
    pub fn state(&self) -> &[f64] {
        self.plant.state()
    }
    /// r(t_k) per stage.
    pub fn references(&self) -> &[RefSample] {
        &self.r
    }
    /// The input applied over the last period (saturated, quantized, delayed), N (V or A).
    pub fn applied(&self) -> &[f64] {
        &self.u
    }
    /// The |u_j| limits per stage, when saturation is on.
    pub fn limits(&self) -> Option<&[f64]> {
        self.cfg.saturation.as_deref()
    }
    /// What stopped the episode early, if anything did.
    pub fn stopped(&self) -> Option<&Error> {
        self.stopped.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Eval;
    use crate::scenario::Scenario;

    /// The rig scenario (encoders, filtered velocities, noise, DAC, one period of delay) with
    /// the LQR, a static law: the stepper fed the law's u_k from its own measurements must give
    /// the sampled loop's recorded states, inputs and references exactly (same operations in
    /// the same order, so bit for bit).
    #[test]
    fn stepper_driven_by_the_law_is_the_sampled_loop() {
        let mut lqr = toml::Table::new();
        lqr.insert("kind".into(), "lqr".into());
        let sc = Scenario::builtin("hardware/rig_1khz_sine_delay")
            .unwrap()
            .set("controller", toml::Value::Table(lqr))
            .unwrap()
            .set("timing.duration_s", 0.5.into())
            .unwrap()
            .set("sensors.noise_deg", 0.02.into())
            .unwrap();
        assert_eq!(
            sc.sim.record_every, 1,
            "the check needs every tick recorded"
        );
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(out.stopped.is_none());
        let law = sc.controller().unwrap();
        let mut st = Stepper::new(sc.plant().unwrap(), &sc.references, &sc.sim).unwrap();
        st.reset(None).unwrap();
        let mut ev = Eval::new(1, 0).with_workspace_of(law.as_ref());
        let tr = &out.trajectory.stages[0];
        for k in 0..sc.sim.ticks as usize {
            let x = st.state();
            assert_eq!([x[0], x[2]], [tr.y[k], tr.theta[k]], "state at tick {k}");
            assert_eq!(st.references()[0].xd, tr.xd[k], "reference at tick {k}");
            law.eval(st.time(), st.measured(), st.references(), &[], &mut ev);
            let u = ev.stages[0].u;
            st.step(&[u]).unwrap();
            assert_eq!(st.applied()[0], tr.u[k], "applied input of tick {k}");
        }
        assert!(st.done());
        assert!(
            st.step(&[0.0]).is_err(),
            "a finished episode refuses a step"
        );
    }
}
