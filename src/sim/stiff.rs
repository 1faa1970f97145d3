//! The continuous coupling integrated by an implicit, adaptive, stiffly accurate method
//! ([`crate::numerics::radau`], Radau IIA of order 5): `timing.integrator = "stiff"`
//! (`docs/CONTROLLER.md` §9).
//!
//! The joint state w = (x, z) (plant 4N, controller states) obeys the same ODE as with RK4,
//! ẇ = (f(t, x, sat(u(t, x, r(t), z))), ż(t, x, r(t), z)), the law evaluated at every stage of
//! every Newton iteration. What the integrator sees:
//! - **coordinates**: w with each banded sliding variable's integral state z_k replaced by s
//!   itself, when the law offers them ([`Controller::surface_coordinates`]; ṡ = ż_k + φ̇);
//! - **domain**: an evaluation with some |s| ≥ ε is outside f's domain; Newton stays inside and a
//!   step leaving it is rejected, as is a step that closes a band's gap by more than half
//!   (`Coords::gap_step_ok`);
//! - **segments**: it stops at every jump of a reference ([`Reference::next_jump`]: the raw
//!   square's switches) and restarts there in local time τ = t − t_start, its last stage
//!   before the jump seeing the reference's left limit ([`Reference::sample_left`]);
//! - **escapes**: when it cannot stay inside (its step falls to 10 ulp of τ), the escape is
//!   recorded at that time and the rest of the run is integrated by fixed-step RK4 with the
//!   clamped law, as the RK4 coupling does: past an escape the clamped law is discontinuous at
//!   the band's edge.
//!
//! What is sampled where:
//! - **the recorded samples**: the dense output (the step's collocation polynomial) at every
//!   tick t_k = k·`period_s` that `record_every_s` records: checked, fed to the metrics and
//!   written to `trajectory.csv`;
//! - **every accepted step's end** (when it is not a recorded sample) is fed to the metrics too,
//!   so a voltage impulse shorter than the grid still sets `max_abs_vm` and enters the
//!   integrals;
//! - **escapes** are checked at every accepted step's collocation points and end, and at every
//!   recorded sample; an episode is a run of consecutive accepted steps (or RK4 steps) with an
//!   escaped evaluation. Newton's intermediate iterates are not solutions and are not checked.
//!
//! Every accepted step is logged ([`SolverLog`], `steps.csv`).

use super::{non_finite, saturate, stages, Books, Inputs, RunOutput, SimConfig};
use crate::control::{Controller, Eval, SurfaceCoordinate};
use crate::error::Error;
use crate::numerics::radau::{Radau5, RadauConfig, RadauError, RadauStats, NODES};
use crate::plant::OdePlant;
use crate::reference::{RefSample, Reference};

/// The step below which `Coords::gap_step_ok` accepts any gap change: 1e-18 s, a thousandth
/// of the fastest slam seen on the paper's loop (about 1e-15 s for the gap to fall to its
/// quasi-steady 1e-11), so the rule never stalls the integrator.
pub const GAP_STEP_FLOOR: f64 = 1e-18;

/// One accepted step of the stiff integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Start of the step, s.
    pub t: f64,
    /// Its size, s.
    pub h: f64,
    pub newton_iters: u32,
    /// Attempts rejected (error test or Newton failure) before it.
    pub rejected: u32,
    /// At the step's end: the applied input (V or A; the largest |u_j| over the stages, with
    /// its sign, for N > 1), the tip error e1 = y − xd (rad, the largest over the stages) and
    /// the sliding variables' ratios s1/ε1, s2/ε2 (the largest |·| over the stages; 0 without
    /// bands).
    pub u: f64,
    pub e1: f64,
    pub s_ratio: [f64; 2],
}

/// What the stiff integrator did over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolverLog {
    pub steps: Vec<StepRecord>,
    pub stats: RadauStats,
    /// When the solution left a band and the run went on with fixed-step RK4 (s).
    pub handover: Option<f64>,
}

impl SolverLog {
    /// The smallest and largest accepted step, s (0 when none).
    pub fn step_range(&self) -> (f64, f64) {
        let mut it = self.steps.iter().map(|s| s.h);
        let first = it.next().unwrap_or(0.0);
        it.fold((first, first), |(a, b), h| (a.min(h), b.max(h)))
    }
}

/// `steps.csv`: one row per accepted step.
pub fn steps_csv(log: &SolverLog) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(48 * log.steps.len() + 64);
    s.push_str("t_s,h_s,newton_iters,rejected,u_end,e1_end_rad,s1_ratio_end,s2_ratio_end\n");
    for r in &log.steps {
        let _ = writeln!(
            s,
            "{:e},{:e},{},{},{:e},{:e},{:e},{:e}",
            r.t, r.h, r.newton_iters, r.rejected, r.u, r.e1, r.s_ratio[0], r.s_ratio[1]
        );
    }
    s
}

/// The stiff integrator's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StiffConfig {
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
}

/// Samples every stage's reference at t, its left limit when `left`.
fn sample_refs(refs: &[Reference], t: f64, left: bool, out: &mut [RefSample]) {
    for (o, r) in out.iter_mut().zip(refs) {
        *o = if left { r.sample_left(t) } else { r.sample(t) };
    }
}

/// The integrator's coordinates: the joint state w = (x, z), or (when the law offers
/// [`SurfaceCoordinate`]s) the same with each surface's z_k replaced by s.
struct Coords {
    surf: Vec<SurfaceCoordinate>,
    /// Whether the s coordinates are in use.
    active: bool,
    nx: usize,
}

impl Coords {
    /// w from the integrator's state v (at the reference samples r).
    #[inline]
    fn to_joint<C: Controller + ?Sized>(&self, c: &C, v: &[f64], r: &[RefSample], w: &mut [f64]) {
        w.copy_from_slice(v);
        if !self.active {
            return;
        }
        let (x, z) = v.split_at(self.nx);
        for (i, sc) in self.surf.iter().enumerate() {
            w[self.nx + sc.state] = z[sc.state] - c.surface_offset(i, x, r, z);
        }
    }

    /// The integrator's state v from w (at r); `None` if a surface is outside its band.
    fn from_joint<C: Controller + ?Sized>(
        &self,
        c: &C,
        w: &[f64],
        r: &[RefSample],
        v: &mut [f64],
    ) -> bool {
        v.copy_from_slice(w);
        if !self.active {
            return true;
        }
        let (x, z) = w.split_at(self.nx);
        for (i, sc) in self.surf.iter().enumerate() {
            let s = z[sc.state] + c.surface_offset(i, x, r, z);
            if s.abs() >= sc.eps {
                return false;
            }
            v[self.nx + sc.state] = s;
        }
        true
    }

    /// Whether a step of size h from v0 to v1 (integrator coordinates) closes no band's gap
    /// ε − |s| by more than half: the gap falls from 1e-3 to 1e-11 within femtoseconds when a
    /// sliding variable slams into its barrier, and a step across that kink lands off the slow
    /// manifold (a spurious voltage spike several times the true peak). Steps below
    /// [`GAP_STEP_FLOOR`] pass.
    fn gap_step_ok(&self, h: f64, v0: &[f64], v1: &[f64]) -> bool {
        if !self.active || h < GAP_STEP_FLOOR {
            return true;
        }
        self.surf.iter().all(|sc| {
            let k = self.nx + sc.state;
            let (g0, g1) = (sc.eps - v0[k].abs(), sc.eps - v1[k].abs());
            g1 >= 0.5 * g0
        })
    }

    /// The integrator's rates from the joint rates dw (in place): ṡ = ż_k + φ̇.
    #[inline]
    fn rates<C: Controller + ?Sized>(&self, c: &C, r: &[RefSample], dw: &mut [f64]) {
        if !self.active {
            return;
        }
        let (dx, dz) = dw.split_at_mut(self.nx);
        for (i, sc) in self.surf.iter().enumerate() {
            dz[sc.state] += c.surface_offset_rate(i, dx, r, dz);
        }
    }
}

/// Runs the continuous coupling with the stiff integrator (see the module doc).
pub fn run_stiff<P: OdePlant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &C,
    inputs: Inputs,
    cfg: &SimConfig,
    stiff: &StiffConfig,
    max_attempts: u64,
    progress: &mut dyn FnMut(u64),
) -> RunOutput {
    let n = plant.n_stages();
    let refs = inputs.references;
    let mut books = match Books::<0>::open(cfg, n, controller, inputs) {
        Ok(b) => b,
        Err(stopped) => return stopped,
    };
    let n = stages::<0>(n);
    let nx = 4 * n;
    let nz = controller.n_states();
    let wl = nx + nz;
    let mut w = vec![0.0; wl];
    let mut r = vec![RefSample::default(); n];
    sample_refs(refs, 0.0, false, &mut r);
    w[..nx].copy_from_slice(&cfg.x0);
    {
        let (x, z) = w.split_at_mut(nx);
        controller.init(0.0, x, &r, z);
    }
    let mut ev = Eval::new(n, nz).with_workspace_of(controller);
    let mut fev = Eval::new(n, nz).with_workspace_of(controller);
    let mut u = vec![0.0; n];
    let mut fu = vec![0.0; n];
    let mut fr = vec![RefSample::default(); n];
    let mut fw = vec![0.0; wl];
    let mut wq = vec![0.0; wl];
    let mut vq = vec![0.0; wl];
    let mut v = vec![0.0; wl];
    let limit = cfg.saturation.as_deref();
    let mut radau = Radau5::new(
        wl,
        RadauConfig {
            rtol: stiff.rtol,
            atol: stiff.atol,
            max_step: stiff.max_step,
        },
    );
    let mut log = SolverLog::default();
    let t_end = cfg.ticks as f64 * cfg.period;
    let surf = controller.surface_coordinates();
    let bands = controller.bands();
    let mut coords = Coords {
        active: !surf.is_empty(),
        surf,
        nx,
    };
    // An evaluation outside the bands is outside f's domain (the barrier is singular at the
    // band's edge).

    // The law at (t, w): ev, u and r hold that evaluation afterwards.
    let eval = |t: f64, w: &[f64], r: &[RefSample], ev: &mut Eval, u: &mut [f64]| {
        let (x, z) = w.split_at(nx);
        controller.eval(t, x, r, z, ev);
        saturate(&ev.stages, limit, u);
    };
    let finite = |w: &[f64], u: &[f64]| (w.iter().sum::<f64>() + u.iter().sum::<f64>()).is_finite();

    // The first sample.
    eval(0.0, &w, &r, &mut ev, &mut u);
    if !finite(&w, &u) {
        return finish(books, Some(non_finite(0.0, &w[..nx])), log, &radau);
    }
    books.record_sample(0.0, &r, &w[..nx], &u, &ev);
    let mut k_next = next_sample(0, cfg);
    let mut seg_start = 0.0;
    let mut attempts: u64 = 0;
    let mut handover: Option<f64> = None;
    'segments: while seg_start < t_end && k_next <= cfg.ticks {
        let jump = refs
            .iter()
            .filter_map(|rf| rf.next_jump(seg_start))
            .fold(f64::INFINITY, f64::min);
        let seg_end = jump.min(t_end);
        let left_at = |t: f64| jump <= seg_end && t >= seg_end;
        // The integrator runs in local time τ = t − t_off from each segment's start: the
        // transient after a jump needs steps far below the resolution of t itself (1.8e-15 s
        // at t = 10 s).
        let t_off = seg_start;
        {
            sample_refs(refs, t_off, false, &mut r);
            if !(coords.active && coords.from_joint(controller, &w, &r, &mut v)) {
                coords.active = false;
                v.copy_from_slice(&w);
            }
            let tau_end = seg_end - t_off;
            let global = |tau: f64| if tau == tau_end { seg_end } else { t_off + tau };
            let co = &coords;
            // The integrator's rate at (τ, v); the last stage before a jump sees the
            // reference's left limit. Returns whether the point lies in f's domain.
            let mut f = |tau: f64, v: &[f64], dv: &mut [f64]| -> bool {
                let t = global(tau);
                sample_refs(refs, t, left_at(t), &mut fr);
                co.to_joint(controller, v, &fr, &mut fw);
                eval(t, &fw, &fr, &mut fev, &mut fu);
                let (dx, dz) = dv.split_at_mut(nx);
                plant.derivative(t, &fw[..nx], &fu, dx);
                dz.copy_from_slice(&fev.zdot[..nz]);
                co.rates(controller, &fr, dv);
                !fev.any_escaped()
            };
            if let Err(e) = radau.restart(0.0, &v, tau_end, &mut f) {
                return finish(books, Some(solver_error(e, t_off, &w, nx)), log, &radau);
            }
            while radau.t() < tau_end {
                let before =
                    radau.stats.accepted + radau.stats.rejected + radau.stats.newton_failures;
                let step =
                    radau.step_checked(tau_end, &mut f, &mut |h, v0, v1| co.gap_step_ok(h, v0, v1));
                attempts +=
                    radau.stats.accepted + radau.stats.rejected + radau.stats.newton_failures
                        - before;
                let info = match step {
                    Ok(i) => i,
                    Err(RadauError::StepTooSmall { .. }) => {
                        // The solution cannot be followed inside the bands: it leaves them (an
                        // escape of the continuous system, found here). Past it the clamped law
                        // is discontinuous at the band's edge, which an error-controlled method
                        // cannot step across: hand over to fixed-step RK4.
                        let t = global(radau.t());
                        sample_refs(refs, t, left_at(t), &mut r);
                        coords.to_joint(controller, radau.y(), &r, &mut w);
                        handover = Some(t);
                        break 'segments;
                    }
                    Err(e) => {
                        let e = solver_error(e, t_off, radau.y(), nx);
                        return finish(books, Some(e), log, &radau);
                    }
                };
                let (t0, t1) = (global(info.t0), global(radau.t()));
                if attempts > max_attempts {
                    return finish(
                        books,
                        Some(Error::Failed(format!(
                            "the stiff integrator took {attempts} step attempts by t = {t1:.6e} s, above timing.max_steps = {max_attempts}: loosen timing.rtol / timing.atol or raise timing.max_steps (or pass --max-steps)"
                        ))),
                        log,
                        &radau,
                    );
                }
                // Escapes at the accepted step's interior collocation points.
                for c in NODES[..2].iter() {
                    let tau = info.t0 + c * info.h;
                    radau.dense(tau, &mut vq);
                    let tc = global(tau);
                    sample_refs(refs, tc, false, &mut r);
                    coords.to_joint(controller, &vq, &r, &mut wq);
                    eval(tc, &wq, &r, &mut ev, &mut u);
                    books.check(tc, &ev);
                }
                // The recorded samples inside (t0, t1]: dense output, checked, fed to the
                // metrics, recorded.
                let mut t1_is_tick = false;
                while k_next <= cfg.ticks {
                    let tk = k_next as f64 * cfg.period;
                    if tk > t1 {
                        break;
                    }
                    if tk == t1 {
                        vq.copy_from_slice(radau.y());
                        t1_is_tick = true;
                    } else {
                        radau.dense(tk - t_off, &mut vq);
                    }
                    sample_refs(refs, tk, false, &mut r);
                    coords.to_joint(controller, &vq, &r, &mut wq);
                    eval(tk, &wq, &r, &mut ev, &mut u);
                    if !finite(&wq, &u) {
                        return finish(books, Some(non_finite(tk, &wq[..nx])), log, &radau);
                    }
                    books.record_sample(tk, &r, &wq[..nx], &u, &ev);
                    progress(k_next);
                    k_next = next_sample(k_next, cfg);
                }
                // The step's end (fed to the metrics when it is not a recorded sample).
                sample_refs(refs, t1, left_at(t1) && !t1_is_tick, &mut r);
                coords.to_joint(controller, radau.y(), &r, &mut wq);
                eval(t1, &wq, &r, &mut ev, &mut u);
                if !finite(&wq, &u) {
                    return finish(books, Some(non_finite(t1, &wq[..nx])), log, &radau);
                }
                if !t1_is_tick {
                    books.check(t1, &ev);
                    books.push_metrics(t1, &r, &wq[..nx], &u, &ev);
                }
                log.steps.push(step_record(
                    t0,
                    &info,
                    &r,
                    &wq[..nx],
                    &u,
                    &ev,
                    bands.as_deref(),
                ));
                if let Some(stop) = books.end_period(cfg.on_escape) {
                    return finish(books, Some(stop), log, &radau);
                }
            }
            sample_refs(refs, seg_end, left_at(seg_end), &mut r);
            coords.to_joint(controller, radau.y(), &r, &mut w);
        }
        seg_start = seg_end;
    }
    log.handover = handover;
    if let Some(t) = handover {
        // Fixed-step RK4 from the escape on (the continuous coupling's own integrator, the
        // law at every stage): steps of at most a quarter of the law's RK4 stability limit
        // (and 1e-5 s), a whole number of them per recorded interval.
        let hmax = controller
            .max_stable_step()
            .map_or(1e-5, |h| 0.25 * h)
            .min(1e-5);
        // When a sliding variable is at its band's edge (|s|/ε > 0.99), the escape happens
        // here: flag it (RK4's first stages would only see it once past the edge). Otherwise
        // the integrator stopped on some other non-smoothness of the law, and the hand-over is
        // only logged (`stiff_handover_s`).
        sample_refs(refs, t, false, &mut r);
        eval(t, &w, &r, &mut ev, &mut u);
        if let Some(b) = &bands {
            let mut best = (0, 0, -1.0);
            for (j, st) in ev.stages.iter().enumerate() {
                for i in 0..2 {
                    let q = st.s[i].abs() / b[j][i];
                    if q > best.2 {
                        best = (j, i, q);
                    }
                }
            }
            if best.2 > 0.99 {
                ev.stages[best.0].escaped[best.1] = true;
                books.check(t, &ev);
            }
        }
        let mut rk = crate::numerics::Rk4::new(wl);
        let mut t = t;
        while k_next <= cfg.ticks {
            let tk = k_next as f64 * cfg.period;
            let steps = ((tk - t) / hmax).ceil().max(1.0);
            let h = (tk - t) / steps;
            for i in 0..steps as u64 {
                let ts = t + i as f64 * h;
                rk.step(ts, &mut w, h, |tt, ww, dw| {
                    sample_refs(refs, tt, false, &mut fr);
                    eval(tt, ww, &fr, &mut fev, &mut fu);
                    books.check(tt, &fev);
                    let (dx, dz) = dw.split_at_mut(nx);
                    plant.derivative(tt, &ww[..nx], &fu, dx);
                    dz.copy_from_slice(&fev.zdot[..nz]);
                });
                if let Some(stop) = books.end_period(cfg.on_escape) {
                    return finish(books, Some(stop), log, &radau);
                }
            }
            t = tk;
            sample_refs(refs, tk, false, &mut r);
            eval(tk, &w, &r, &mut ev, &mut u);
            if !finite(&w, &u) {
                return finish(books, Some(non_finite(tk, &w[..nx])), log, &radau);
            }
            books.record_sample(tk, &r, &w[..nx], &u, &ev);
            progress(k_next);
            k_next = next_sample(k_next, cfg);
        }
    }
    progress(cfg.ticks);
    finish(books, None, log, &radau)
}

fn finish(books: Books<0>, stopped: Option<Error>, mut log: SolverLog, r: &Radau5) -> RunOutput {
    log.stats = r.stats;
    let mut out = books.finish(stopped);
    out.solver = Some(log);
    out
}

/// The step log's row for an accepted step from `t0` (global time) whose end evaluation is
/// (r, x, u, ev).
fn step_record(
    t0: f64,
    info: &crate::numerics::radau::StepInfo,
    r: &[RefSample],
    x: &[f64],
    u: &[f64],
    ev: &Eval,
    bands: Option<&[[f64; 2]]>,
) -> StepRecord {
    let bigger = |a: f64, b: f64| if b.abs() > a.abs() { b } else { a };
    let mut rec = StepRecord {
        t: t0,
        h: info.h,
        newton_iters: info.newton_iters,
        rejected: info.rejected,
        u: 0.0,
        e1: 0.0,
        s_ratio: [0.0; 2],
    };
    for (j, rj) in r.iter().enumerate() {
        rec.u = bigger(rec.u, u[j]);
        rec.e1 = bigger(rec.e1, x[4 * j] - rj.xd);
        if let Some(b) = bands {
            for i in 0..2 {
                rec.s_ratio[i] = bigger(rec.s_ratio[i], ev.stages[j].s[i] / b[j][i]);
            }
        }
    }
    rec
}

/// The tick of the recorded sample after tick k: every `record_every`-th, and the last.
fn next_sample(k: u64, cfg: &SimConfig) -> u64 {
    (k + cfg.record_every.max(1)).min(cfg.ticks.max(k + 1))
}

/// The stop error of an integrator failure at local time τ = t − `t_off`.
fn solver_error(e: RadauError, t_off: f64, w: &[f64], nx: usize) -> Error {
    match e {
        RadauError::StepTooSmall { t, h } => Error::Failed(format!(
            "the stiff integrator could not meet its tolerances at t = {:.9e} s (step {h:.3e} s): the solution is not smooth there; loosen timing.rtol / timing.atol",
            t_off + t
        )),
        RadauError::NonFinite { t } => non_finite(t_off + t, &w[..nx]),
        RadauError::OutsideDomain { t } => Error::Failed(format!(
            "the stiff integrator cannot start at t = {:.9e} s: a sliding variable is outside its band",
            t_off + t
        )),
    }
}
