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
        period::<1, P, C>(plant, controller, references, cfg, t, w, first, check, work)
    } else {
        period::<0, P, C>(plant, controller, references, cfg, t, w, first, check, work)
    }
}

/// [`continuous_period`] on slices of the run's sizes: for `S = 1` (a single stage, the
/// controller states padded to [`MAX_CTRL_STATES`]) the lengths are compile-time constants, so
/// the SRV02's continuous coupling, the paper's loop, runs without per-stage loops or length
/// checks ([`stages`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn period<const S: usize, P: OdePlant + ?Sized, C: Controller + ?Sized>(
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
    let nx = 4 * stages::<S>(*nx / 4);
    let wl = nx + state_len::<S>(*nz);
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
