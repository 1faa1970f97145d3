//! The continuous coupling: plant and controller states as one ODE, integrated by RK4 (the
//! module doc of [`super`]).

use super::{
    saturate, single_stage, stages, state_len, Books, Inputs, RefMemo, RunOutput, SimConfig,
    PROGRESS_EVERY,
};
use crate::control::{Controller, Eval, MAX_CTRL_STATES};
use crate::numerics::Rk4;
use crate::plant::OdePlant;
use crate::reference::{RefSample, Reference};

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
/// `numerics::rk4_step`: the same arithmetic as [`period`] (equal bits, pinned by
/// `single_stage_period_is_the_general_one_bit_for_bit`), kept because it pays on the paper's
/// loop, the main job: a 1 s continuous run of `scenarios/paper_sine.toml` takes 2 461
/// instructions per tick on this path and 2 796 on [`period`] (callgrind,
/// `docs/PERFORMANCE.md`), the joint state living in registers instead of in the RK4
/// workspace's slices.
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
    let mut books = match Books::<S>::open(cfg, n_run, controller, inputs) {
        Ok(b) => b,
        Err(stopped) => return stopped,
    };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{BarrierIsmc, BarrierIsmcGains, SmdStart};
    use crate::model::{ArmParams, Disturbance};
    use crate::plant::AnalyticPlant;
    use crate::sim::{OnEscape, SimConfig};

    /// The single-stage period on its fixed-size vector gives the general slice period's bits
    /// (the same RK4 arithmetic, `numerics::rk4`), with and without the tick's evaluation as
    /// the first stage, over 200 periods of the paper's loop from a perturbed start.
    #[test]
    fn single_stage_period_is_the_general_one_bit_for_bit() {
        let c = ArmParams::paper().coefficients();
        let d = Disturbance {
            amplitude: 0.35,
            omega: 0.63,
            phase: 0.0,
        };
        let law = BarrierIsmc::new(BarrierIsmcGains::default(), c, SmdStart::Consistent);
        let refs = [Reference::Sine {
            amplitude: 0.6,
            freq_hz: 0.1,
            phase: 0.0,
            onset: 0.0,
        }];
        let cfg = SimConfig {
            period: 1e-5,
            substeps: 2,
            ctrl_integrator: crate::sim::CtrlIntegrator::Euler,
            ticks: 200,
            record_every: 1,
            coupling: crate::sim::Coupling::Continuous,
            saturation: Some(vec![10.0]),
            sensors: None,
            actuator: None,
            on_escape: OnEscape::Continue,
            metrics: Default::default(),
            x0: vec![0.01, 0.0, 0.0, 0.0],
        };
        let mut work = ContinuousWork::new(&law, 1);
        let mut w = vec![0.0; work.joint_len()];
        w[..4].copy_from_slice(&cfg.x0);
        let r0 = [refs[0].sample(0.0)];
        let (x, z) = w.split_at_mut(4);
        law.init(0.0, x, &r0, z);
        let (mut a, mut b) = (w.clone(), w);
        let (mut pa, mut pb) = (
            AnalyticPlant::new(c, d, cfg.substeps),
            AnalyticPlant::new(c, d, cfg.substeps),
        );
        let mut first = Eval::new(1, work.joint_len() - 4).with_workspace_of(&law);
        for k in 0..cfg.ticks {
            let t = k as f64 * cfg.period;
            let given = (k % 2 == 0).then(|| {
                let r = [refs[0].sample(t)];
                law.eval(t, &a[..4], &r, &a[4..], &mut first);
                &first
            });
            period_single(
                &mut pa,
                &law,
                &refs[0],
                &cfg,
                t,
                &mut a,
                given,
                &mut |_, _| {},
                &mut work,
            );
            period(
                &mut pb,
                &law,
                &refs,
                &cfg,
                t,
                &mut b,
                given,
                &mut |_, _| {},
                &mut work,
            );
            assert_eq!(a, b, "period {k}");
        }
        assert!(a[0] != 0.01, "the state moved");
    }
}
