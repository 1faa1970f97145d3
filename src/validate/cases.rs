//! The validation's runs: the embedded scenarios, the open-loop step sweep and the closed-loop
//! cases on both plants, and the differences between their trajectories.

use std::path::Path;
use std::time::Instant;

use indicatif::ProgressBar;

use super::orders::observed_order;
use super::{CaseRow, ValidateOptions, ANALYTIC_MAX_STEP, OPEN_LOOP_SAMPLE};
use crate::embedded;
use crate::error::{Error, Result};
use crate::numerics::whole_multiple;
use crate::plant::rapier::RapierOptions;
use crate::scenario::{PlantKind, Scenario, ScenarioSpec};
use crate::sim::{Coupling, RunOutput, Trajectory};

/// The open-loop validation scenarios: paths into [`crate::embedded::SCENARIOS`].
pub const OPEN_LOOP: &[&str] = &[
    "scenarios/openloop_sine.toml",
    "scenarios/openloop_sine_tl.toml",
];

/// The chain validation scenarios (open loop, N = 2 and N = 4): paths into
/// [`crate::embedded::SCENARIOS`].
pub const CHAINS: &[&str] = &[
    "scenarios/nlink/openloop_2dsfl.toml",
    "scenarios/nlink/openloop_chain4_vertical.toml",
];

/// The open-loop scenarios, parsed from their embedded text.
pub(super) fn open_loop_scenarios() -> Result<Vec<Scenario>> {
    embedded_scenarios(OPEN_LOOP)
}

/// The chain scenarios ([`CHAINS`]) over a horizon of `duration` s.
pub(super) fn chain_scenarios(duration: f64) -> Result<Vec<Scenario>> {
    embedded_scenarios(CHAINS)?
        .into_iter()
        .map(|s| s.modified(|sp| sp.timing.duration_s = duration))
        .collect()
}

/// Scenarios parsed from their embedded text.
fn embedded_scenarios(paths: &[&str]) -> Result<Vec<Scenario>> {
    paths
        .iter()
        .map(|p| {
            let text = embedded::text(p).ok_or_else(|| {
                Error::Failed(format!(
                    "{p} is not embedded (add it to embedded::SCENARIOS)"
                ))
            })?;
            crate::scenario::Scenario::from_embedded(p, text)
        })
        .collect()
}

/// Maximum absolute differences between two trajectories over their common samples:
/// (Δy, Δα, Δθ in rad, ΔVm in V, samples). The sample instants must coincide.
pub fn compare(a: &Trajectory, b: &Trajectory) -> Result<(f64, f64, f64, f64, usize)> {
    let n = a.len().min(b.len());
    let mut m = [0.0f64; 4];
    for i in 0..n {
        if (a.t[i] - b.t[i]).abs() > 1e-9 * a.t[i].abs().max(1.0) {
            return Err(Error::Failed(format!(
                "trajectories sampled at different instants ({} s vs {} s)",
                a.t[i], b.t[i]
            )));
        }
        for (sa, sb) in a.stages.iter().zip(&b.stages) {
            m[0] = m[0].max((sa.y[i] - sb.y[i]).abs());
            m[1] = m[1].max((sa.alpha[i] - sb.alpha[i]).abs());
            m[2] = m[2].max((sa.theta[i] - sb.theta[i]).abs());
            m[3] = m[3].max((sa.u[i] - sb.u[i]).abs());
        }
    }
    Ok((m[0], m[1], m[2], m[3], n))
}

/// Runs `sc`, advancing `bar` from `base`; returns the output and the wall-clock s per
/// simulated s.
pub(super) fn timed_run(sc: &Scenario, bar: &ProgressBar, base: u64) -> Result<(RunOutput, f64)> {
    bar.set_prefix(format!("{} ({})", sc.spec.name, sc.plant_name()));
    let t0 = Instant::now();
    let out = sc.run(&mut |k| bar.set_position(base + k))?;
    let wall = t0.elapsed().as_secs_f64();
    if let Some(e) = &out.stopped {
        return Err(Error::Failed(format!(
            "validate: {} on {} stopped early: {e}",
            sc.spec.name,
            sc.plant_name()
        )));
    }
    Ok((out, wall / (sc.sim.ticks as f64 * sc.sim.period)))
}

/// An open-loop case at hold interval / physics step `h`, on `kind`.
pub(super) fn open_loop_case(
    base: &ScenarioSpec,
    source: &str,
    kind: PlantKind,
    h: f64,
    rapier: Option<&RapierOptions>,
) -> Result<Scenario> {
    let mut spec = base.clone();
    spec.plant.kind = kind;
    spec.timing.coupling = Coupling::Sampled;
    spec.timing.period_s = h;
    spec.timing.substeps = ((h / ANALYTIC_MAX_STEP).ceil() as u32).max(1);
    spec.output.record_every_s = OPEN_LOOP_SAMPLE;
    if let Some(r) = rapier {
        spec.plant.rapier = r.clone();
    }
    spec.plant.rapier.physics_step_s = 0.0;
    Scenario::resolve(spec, source, Path::new("scenarios"))
}

/// A closed-loop case: sampled coupling, horizon `duration`, on `kind` with rapier physics
/// step `h` (ignored by the analytic plant).
fn closed_loop_case(
    base: &ScenarioSpec,
    source: &str,
    kind: PlantKind,
    h: f64,
    duration: f64,
) -> Result<Scenario> {
    let mut spec = base.clone();
    spec.plant.kind = kind;
    spec.timing.coupling = Coupling::Sampled;
    spec.timing.duration_s = duration;
    spec.output.record_every_s = spec.timing.period_s;
    spec.plant.rapier.physics_step_s = h;
    Scenario::resolve(spec, source, Path::new("scenarios"))
}

pub(super) fn check_options(o: &ValidateOptions) -> Result<()> {
    for &h in &o.open_loop_steps {
        if whole_multiple(OPEN_LOOP_SAMPLE, h).is_none() {
            return Err(Error::Usage(format!("--steps {h}: each open-loop step must be > 0 and divide the 1 ms comparison interval (e.g. 1e-3, 5e-4, 2e-4, 1e-4, …)")));
        }
    }
    for &h in &o.chain_steps {
        if whole_multiple(OPEN_LOOP_SAMPLE, h).is_none() {
            return Err(Error::Usage(format!("--chain-steps {h}: each chain step must be > 0 and divide the 1 ms comparison interval (e.g. 1e-3, 1e-4, 1e-5)")));
        }
    }
    if whole_multiple(o.chain_duration, OPEN_LOOP_SAMPLE).is_none() {
        return Err(Error::Usage(format!(
            "--chain-duration {}: must be > 0 (s) and a whole multiple of 1 ms",
            o.chain_duration
        )));
    }
    for &h in &o.closed_loop_steps {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::Usage(format!(
                "--closed-steps {h}: must be > 0 (s) and divide the control period 1e-5 s"
            )));
        }
    }
    let d = o.closed_loop_duration;
    if whole_multiple(d, 1e-5).is_none() {
        return Err(Error::Usage(format!(
            "--closed-duration {d}: must be > 0 (s) and a whole multiple of the 1e-5 s control period"
        )));
    }
    Ok(())
}

/// The row of one compared pair: case `name` of `loop_kind` (`open` or `closed`) at
/// `(period, physics step, horizon)`, the analytic run `a` against rapier's `r` (each with its
/// cost, s/s). `prev` is the (step, max|Δy|) of the case's previous row, for the observed
/// order; it is updated. ΔVm is reported in closed loop only (in open loop both plants get the
/// same input).
fn case_row(
    name: &str,
    loop_kind: &'static str,
    (period, h, duration): (f64, f64, f64),
    (oa, ca): &(RunOutput, f64),
    (or, cr): &(RunOutput, f64),
    prev: &mut Option<(f64, f64)>,
) -> Result<CaseRow> {
    let (dy, dal, dth, dvm, n) = compare(&oa.trajectory, &or.trajectory)?;
    let order = prev.and_then(|(h0, e0)| observed_order(h0, e0, h, dy));
    *prev = Some((h, dy));
    Ok(CaseRow {
        case: name.to_string(),
        loop_kind,
        period,
        physics_step: h,
        duration,
        samples: n,
        max_dy_deg: dy.to_degrees(),
        max_dalpha_deg: dal.to_degrees(),
        max_dtheta_deg: dth.to_degrees(),
        max_dvm: (loop_kind == "closed").then_some(dvm),
        order,
        cost_analytic: *ca,
        cost_rapier: *cr,
        escapes_analytic: oa.metrics.barrier_escapes,
        escapes_rapier: or.metrics.barrier_escapes,
    })
}

/// The scenarios and steps of one validation (from its options).
pub(super) struct Cases {
    open: Vec<Scenario>,
    chains: Vec<Scenario>,
    closed: Vec<Scenario>,
    /// Physics steps of each sweep, coarsest first, without repeats.
    open_steps: Vec<f64>,
    chain_steps: Vec<f64>,
    closed_steps: Vec<f64>,
    /// The rapier options of the cases (from the scenario files).
    pub(super) rapier: RapierOptions,
}

/// `steps` sorted coarsest first, without repeats.
fn sweep(steps: &[f64]) -> Vec<f64> {
    let mut s = steps.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    s.dedup();
    s
}

impl Cases {
    pub(super) fn new(opts: &ValidateOptions) -> Result<Self> {
        let open = open_loop_scenarios()?;
        let chains = if opts.chains {
            chain_scenarios(opts.chain_duration)?
        } else {
            Vec::new()
        };
        let closed: Vec<Scenario> = if opts.closed_loop {
            Scenario::embedded()
        } else {
            Vec::new()
        };
        let rapier = open
            .first()
            .map(|s| s.spec.plant.rapier.clone())
            .unwrap_or_default();
        Ok(Cases {
            open,
            chains,
            closed,
            open_steps: sweep(&opts.open_loop_steps),
            chain_steps: sweep(&opts.chain_steps),
            closed_steps: sweep(&opts.closed_loop_steps),
            rapier,
        })
    }

    /// Ticks of every run, for one progress bar over the whole validation.
    fn total_ticks(&self, opts: &ValidateOptions) -> u64 {
        let mut total = 0u64;
        for (scs, steps) in [
            (&self.open, &self.open_steps),
            (&self.chains, &self.chain_steps),
        ] {
            for sc in scs {
                for &h in steps {
                    total += 2 * (sc.spec.timing.duration_s / h).round() as u64;
                }
            }
        }
        for sc in &self.closed {
            let t = (opts.closed_loop_duration / sc.spec.timing.period_s).round() as u64;
            total += t * (1 + self.closed_steps.len() as u64);
        }
        total
    }

    /// Runs every case, one after the other (open loop, then closed loop), and returns one
    /// row per compared pair.
    pub(super) fn run(&self, opts: &ValidateOptions) -> Result<Vec<CaseRow>> {
        let pb = crate::progress::bar(
            self.total_ticks(opts),
            opts.progress,
            crate::progress::VALIDATE,
        );
        let mut done = 0u64;
        let mut rows = Vec::new();
        self.open_loop(
            &self.open,
            &self.open_steps,
            "open",
            &pb,
            &mut done,
            &mut rows,
        )?;
        self.open_loop(
            &self.chains,
            &self.chain_steps,
            "chain",
            &pb,
            &mut done,
            &mut rows,
        )?;
        self.closed_loop(opts, &pb, &mut done, &mut rows)?;
        pb.finish_and_clear();
        Ok(rows)
    }

    /// An open-loop sweep (`loop_kind` `open` for the SRV02, `chain` for the chains): each case
    /// on both plants at every step, compared every 1 ms.
    fn open_loop(
        &self,
        scenarios: &[Scenario],
        steps: &[f64],
        loop_kind: &'static str,
        pb: &ProgressBar,
        done: &mut u64,
        rows: &mut Vec<CaseRow>,
    ) -> Result<()> {
        for sc in scenarios {
            let mut prev: Option<(f64, f64)> = None;
            for &h in steps {
                let a = open_loop_case(&sc.spec, &sc.source, PlantKind::Analytic, h, None)?;
                let r = open_loop_case(&sc.spec, &sc.source, PlantKind::Rapier, h, None)?;
                let ra = timed_run(&a, pb, *done)?;
                *done += a.sim.ticks;
                let rr = timed_run(&r, pb, *done)?;
                *done += r.sim.ticks;
                let at = (h, h, a.spec.timing.duration_s);
                rows.push(case_row(&sc.spec.name, loop_kind, at, &ra, &rr, &mut prev)?);
            }
        }
        Ok(())
    }

    /// The closed-loop cases: the analytic plant at the control period against rapier at each
    /// physics step, compared at every tick.
    fn closed_loop(
        &self,
        opts: &ValidateOptions,
        pb: &ProgressBar,
        done: &mut u64,
        rows: &mut Vec<CaseRow>,
    ) -> Result<()> {
        for sc in &self.closed {
            let period = sc.spec.timing.period_s;
            for &h in &self.closed_steps {
                if whole_multiple(period, h).is_none() {
                    return Err(Error::Usage(format!(
                        "--closed-steps {h}: must divide the control period {period} s of {}",
                        sc.spec.name
                    )));
                }
            }
            let a = closed_loop_case(
                &sc.spec,
                &sc.source,
                PlantKind::Analytic,
                period,
                opts.closed_loop_duration,
            )?;
            let ra = timed_run(&a, pb, *done)?;
            *done += a.sim.ticks;
            let mut prev: Option<(f64, f64)> = None;
            for &h in &self.closed_steps {
                let r = closed_loop_case(
                    &sc.spec,
                    &sc.source,
                    PlantKind::Rapier,
                    h,
                    opts.closed_loop_duration,
                )?;
                let rr = timed_run(&r, pb, *done)?;
                *done += r.sim.ticks;
                let at = (period, h, a.spec.timing.duration_s);
                rows.push(case_row(&sc.spec.name, "closed", at, &ra, &rr, &mut prev)?);
            }
        }
        Ok(())
    }
}
