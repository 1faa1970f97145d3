//! The sampled-data loop (the module doc of [`super`] gives its timing).

use super::{
    saturate, sensors, single_stage, stages, state_len, Books, CtrlIntegrator, Inputs, RefMemo,
    RunOutput, SimConfig, PROGRESS_EVERY,
};
use crate::control::{Controller, Eval};
use crate::numerics::Rk4;
use crate::plant::Plant;
use crate::reference::{RefSample, TickSampler};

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
    let mut books = match Books::<S>::open(cfg, n_run, controller, inputs) {
        Ok(b) => b,
        Err(stopped) => return stopped,
    };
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
        // first stage of the first substep. A law without states has nothing to integrate and
        // is evaluated once per tick (a digital law must be).
        let substeps = if nz > 0 { subs } else { 0 };
        for i in 0..substeps {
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
