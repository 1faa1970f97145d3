//! Planning and running a comparison: one run per (scenario, plant, controller), in parallel,
//! with the comparison's own metric (the residual vibration) computed from each run.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::CompareSet;
use crate::error::{Error, Result};
use crate::metrics::key_seconds;
use crate::scenario::{PlantKind, Scenario};
use crate::sim::RunOutput;

/// How to run a comparison.
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Plants to run every scenario on, in this order.
    pub plants: Vec<PlantKind>,
    /// Override of every scenario's `timing.duration_s` (s); the period is kept.
    pub duration: Option<f64>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Write the overlay plots.
    pub plots: bool,
}

/// One run of the plan: a scenario on a plant with a controller.
pub struct PlannedRun {
    /// The scenario's own name (the group's key with the plant).
    pub scenario: String,
    pub plant: &'static str,
    /// Index into the set's controllers.
    pub controller: usize,
    /// The resolved variant that runs.
    pub run: Scenario,
    /// The user's law that runs in place of the scenario's `[controller]`, if any.
    pub user: Option<super::UserLaw>,
}

/// The plan: for each scenario, for each plant, for each controller (the report's order).
pub fn plan(set: &CompareSet, opts: &CompareOptions) -> Result<Vec<PlannedRun>> {
    if opts.plants.is_empty() {
        return Err(Error::Usage("no plant selected".into()));
    }
    if let Some(d) = opts.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::Usage(format!(
                "--duration {d}: must be a number of seconds > 0"
            )));
        }
    }
    let mut out = Vec::new();
    for sc in &set.scenarios {
        for &plant in &opts.plants {
            for (ci, c) in set.controllers.iter().enumerate() {
                let mut run = sc
                    .with_plant_and(plant, |s| {
                        if let Some(spec) = &c.spec {
                            s.controller = spec.clone();
                        }
                        s.name = format!("{}-{}", sc.spec.name, c.label);
                        if let Some(d) = opts.duration {
                            s.timing.duration_s = d;
                        }
                    })
                    .map_err(|e| match (opts.duration, &e) {
                        // A bad --duration shows up as the scenario's timing.duration_s: name the flag.
                        (Some(d), Error::Scenario { field, message, .. })
                            if field == "timing.duration_s" =>
                        {
                            Error::Usage(format!("--duration {d}: {message}"))
                        }
                        _ => e,
                    })?;
                if c.user.is_some() {
                    run.notes.push(format!(
                        "controller: the user's law '{}' ran in place of this [controller] table",
                        c.label
                    ));
                }
                out.push(PlannedRun {
                    scenario: sc.spec.name.clone(),
                    plant: run.plant_name(),
                    controller: ci,
                    user: c.user.clone(),
                    run,
                });
            }
        }
    }
    Ok(out)
}

/// A finished run.
pub struct RunResult {
    pub planned: PlannedRun,
    pub output: RunOutput,
    /// [`residual_vibration_deg`] of the run.
    pub alpha_residual_deg: f64,
}

impl RunResult {
    /// The run's metrics as in its `metrics.json`, with the comparison's residual vibration
    /// (`max_abs_alpha_residual_deg_after_<b>s`) inserted after `max_abs_alpha_deg_after_<b>s`.
    pub fn entries(&self) -> Vec<(String, serde_json::Value)> {
        let mut e = self.output.metrics.entries();
        let b = key_seconds(self.output.metrics.config.alpha_after);
        let at = e
            .iter()
            .position(|(k, _)| k.starts_with("max_abs_alpha_deg_after"))
            .map_or(e.len(), |i| i + 1);
        let v = serde_json::Number::from_f64(self.alpha_residual_deg)
            .map_or(serde_json::Value::Null, serde_json::Value::Number);
        e.insert(at, (format!("max_abs_alpha_residual_deg_after_{b}s"), v));
        e
    }
}

/// The link's vibration beyond what the trajectory demands, deg: max over the recorded samples
/// with t ≥ `metrics.alpha_after` of |α − α_dem|, where α_dem = α0 + (ẍd − TL)/a1 is the
/// deflection a tip that follows xd exactly needs on the *true* plant (ÿ = a1 (α − α0) + TL;
/// the flex damping, zero in the paper, is not included). Every controller that tracks has
/// nearly the same α, set by ẍd and TL; this residual is the oscillation the controller adds.
/// Computed from the recorded trajectory (every `output.record_every_s`, 1 ms by default,
/// well above the 5.3 Hz flexible mode), so it is a comparison metric, not in `metrics.json`.
pub fn residual_vibration_deg(sc: &Scenario, out: &RunOutput) -> f64 {
    let after = sc.sim.metrics.alpha_after;
    residual_vibration(sc, out)
        .filter(|(t, _)| *t >= after)
        .map(|(_, r)| r.abs())
        .fold(0.0, f64::max)
        .to_degrees()
}

/// (t, α − α_dem) in rad at every recorded sample (see [`residual_vibration_deg`]).
pub fn residual_vibration<'a>(
    sc: &'a Scenario,
    out: &'a RunOutput,
) -> impl Iterator<Item = (f64, f64)> + 'a {
    let c = sc.true_params().coefficients();
    let d = sc.disturbance();
    let tr = &out.trajectory;
    tr.t.iter().zip(&tr.stages[0].alpha).map(move |(&t, &a)| {
        (
            t,
            a - (c.rest + (sc.reference().sample(t).xd_ddot - d.accel(t)) / c.a1),
        )
    })
}

/// Runs the plan in parallel (one rayon task per run), with one progress bar over all ticks.
pub fn run_all(plan: Vec<PlannedRun>, progress: bool) -> Result<Vec<RunResult>> {
    let total: u64 = plan.iter().map(|p| p.run.sim.ticks).sum();
    let n = plan.len();
    let bar = crate::progress::bar(total, progress, crate::progress::COMPARE);
    bar.set_message(format!("0/{n} runs"));
    let done = AtomicU64::new(0);
    let results = plan
        .into_par_iter()
        .map(|p| {
            let mut last = 0u64;
            let mut progress = |k: u64| {
                bar.inc(k.saturating_sub(last));
                last = last.max(k);
            };
            let output = match &p.user {
                None => p.run.run(&mut progress)?,
                Some(law) => p.run.run_with((law.0)(&p.run)?.as_ref(), &mut progress)?,
            };
            // A run that stopped early did not report its remaining ticks.
            bar.inc(p.run.sim.ticks.saturating_sub(last));
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_message(format!("{d}/{n} runs"));
            let alpha_residual_deg = residual_vibration_deg(&p.run, &output);
            Ok(RunResult {
                planned: p,
                output,
                alpha_residual_deg,
            })
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    results
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The residual vibration on a signal with a known answer. On paper_sine (35° sin(2π·0.1 t)
    /// after its 1 s onset, TL = 0.35 sin(0.63 t), Ks = 1.3, Jarm = 0.0033) a link that follows
    /// xd exactly deflects by α_dem = (ẍd − TL)/a1, a1 = −Ks/Jarm, written out here from the
    /// scenario's numbers (not from the reference code). A trajectory α = α_dem + A sin(2π·5 t)
    /// sampled every 1 ms hits the peak A = 1e-3 rad at t = 1.05 s, so the residual after 1 s is
    /// A; the two evaluations of α_dem differ by round-off (~1e-17 rad), so 1e-9 relative is a
    /// wide margin. A 1 rad bump at t = 0.5 s, before the window, must be ignored; a wrong sign
    /// of TL would add 2·0.35/|a1| ≈ 1.8e-3 rad.
    #[test]
    fn residual_vibration_is_the_deflection_beyond_what_the_trajectory_demands() {
        let path = "scenarios/paper_sine.toml";
        let sc =
            crate::scenario::Scenario::from_embedded(path, crate::embedded::text(path).unwrap())
                .unwrap();
        let a1 = -1.3 / 0.0033;
        let w = 2.0 * std::f64::consts::PI * 0.1;
        let amp = 35f64.to_radians();
        let bump = 1e-3;
        let mut tr = crate::sim::Trajectory::default();
        tr.stages.push(Default::default());
        for k in 0..=2000 {
            let t = k as f64 * 1e-3;
            let demanded = (-amp * w * w * (w * t).sin() - 0.35 * (0.63 * t).sin()) / a1;
            let extra = if k == 500 { 1.0 } else { 0.0 };
            tr.t.push(t);
            tr.stages[0]
                .alpha
                .push(demanded + bump * (2.0 * std::f64::consts::PI * 5.0 * t).sin() + extra);
        }
        let out = RunOutput::from_parts(
            tr,
            crate::metrics::MetricsAcc::new(Default::default(), false).finish(),
            None,
        );
        let got = residual_vibration_deg(&sc, &out);
        let want = bump.to_degrees();
        assert!(((got - want) / want).abs() < 1e-9, "{got} vs {want}");
    }
}
