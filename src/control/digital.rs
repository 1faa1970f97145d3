//! The form a digital controller is written in: a law with its own state, stepped once per
//! sample, u_k = step(t_k, x_k, r_k). [`Digital`] runs such a law through the same sampled loop
//! as the built-in laws (same sensors, saturation, DAC, delay, metrics and outputs): to the
//! simulator it is a [`Controller`] without internal states that it must evaluate exactly once
//! per sample, so it refuses the continuous coupling ([`Controller::sampled_only`]).
//!
//! Timing (the sampled loop, `src/sim/mod.rs`): at t_k = k T the law receives the measured state
//! x_k (after the scenario's sensor models) and one reference sample per stage; its u_k is
//! saturated, quantized and delayed as the scenario says and held over [t_k, t_k + T).

use std::sync::Mutex;

use super::{Controller, Description, Eval};
use crate::reference::RefSample;

/// A digital control law: `reset` once at the first sample, then `step` at every sample.
/// x is the measured stage-major state [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s), `r` one reference
/// sample per stage (rad and its derivatives), `u` one input per stage (V for a voltage
/// drive, A for a current drive), before the simulator's saturation.
pub trait DigitalController: Send {
    /// Short name used in reports.
    fn name(&self) -> String;
    /// The number of stages N the law is built for. Default 1.
    fn n_stages(&self) -> usize {
        1
    }
    /// The law and its tuning, for reports. Default: the name only.
    fn describe(&self) -> Description {
        Description {
            law: format!("{}: a user's digital controller", self.name()),
            tuning: String::new(),
        }
    }
    /// Called once at the first sample (t0, x0, r0), before the first `step`. An error stops
    /// the run (its message becomes the run's `stop_reason`). Default: nothing to reset.
    fn reset(&mut self, _t0: f64, _x: &[f64], _r: &[RefSample]) -> Result<(), String> {
        Ok(())
    }
    /// The input at sample t, written into `u` (length N, zeroed). An error stops the run.
    fn step(&mut self, t: f64, x: &[f64], r: &[RefSample], u: &mut [f64]) -> Result<(), String>;
}

/// A [`DigitalController`] as a [`Controller`]: the sampled loop evaluates it once per sample
/// (a law without internal states is never evaluated between samples). A failed `reset` or
/// `step` is kept and answered with a NaN input, which stops the run at that sample; the run
/// then reports the law's own message ([`Controller::failure`]).
pub struct Digital<D> {
    law: Mutex<Slot<D>>,
    name: String,
    n_stages: usize,
}

struct Slot<D> {
    law: D,
    u: Vec<f64>,
    error: Option<(f64, String)>,
}

impl<D: DigitalController> Digital<D> {
    pub fn new(law: D) -> Self {
        let n = law.n_stages();
        Digital {
            name: law.name(),
            n_stages: n,
            law: Mutex::new(Slot {
                law,
                u: vec![0.0; n],
                error: None,
            }),
        }
    }

    /// The law itself, e.g. to read what it logged.
    pub fn into_inner(self) -> D {
        self.law.into_inner().unwrap_or_else(|e| e.into_inner()).law
    }

    fn slot(&self) -> std::sync::MutexGuard<'_, Slot<D>> {
        self.law.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl<D: DigitalController> Controller for Digital<D> {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn describe(&self) -> Description {
        self.slot().law.describe()
    }
    fn n_stages(&self) -> usize {
        self.n_stages
    }
    fn sampled_only(&self) -> bool {
        true
    }
    fn failure(&self) -> Option<(f64, String)> {
        self.slot().error.take()
    }
    fn init(&self, t0: f64, x: &[f64], r: &[RefSample], _z: &mut [f64]) {
        let mut s = self.slot();
        s.error = s.law.reset(t0, x, r).err().map(|e| (t0, e));
    }
    fn eval(&self, t: f64, x: &[f64], r: &[RefSample], _z: &[f64], out: &mut Eval) {
        let mut guard = self.slot();
        let s = &mut *guard;
        if s.error.is_none() {
            s.u.fill(0.0);
            if let Err(e) = s.law.step(t, x, r, &mut s.u) {
                s.error = Some((t, e));
            }
        }
        let failed = s.error.is_some();
        for (st, &u) in out.stages.iter_mut().zip(&s.u) {
            st.u = if failed { f64::NAN } else { u };
        }
    }
}
