//! The comparison's report: `report.md` (a results section), the per-scenario tables as CSV,
//! one overlay figure per scenario and plant, and each run's resolved scenario and metrics.
//!
//! Files under `<out>/compare/`:
//! - `report.md`: what was compared, on what, how tuned; per scenario and plant the metrics
//!   table, the ranking and the claim check; what won overall; the claim's verdict;
//! - `metrics.csv`: every run, one row each (scenario, plant, controller, completed, then the
//!   keys of `metrics.json` in order);
//! - `<scenario>-<plant>.csv`: the same rows for one scenario and plant;
//! - `<scenario>-<plant>.png`: e1, α and Vm of all controllers, each over the whole run and
//!   zoomed after the transient;
//! - `runs/<scenario>-<plant>/<controller>/{scenario.toml, metrics.json}`: each run's resolved
//!   scenario (rerun it with `flexarm run`) and its metrics; with `flexarm compare --animate`
//!   also `arm.gif` ([`animate_runs`]).
//!
//! # The claim check (stated rules)
//! The paper claims the barrier ISMC "tracks better and vibrates less" than the baselines and
//! is chattering-free. On each scenario and plant, against each baseline (a baseline whose run
//! stopped early loses by default); "lower" means lower by more than [`TIE`] (1 %), closer is a
//! tie and does not count as better:
//! - *tracks better*: its `rms_e1_deg` and its `max_abs_e1_deg_after_*` are both lower;
//! - *vibrates less*: its residual vibration `max_abs_alpha_residual_deg_after_*` (α minus the
//!   deflection the trajectory demands, [`super::residual_vibration_deg`]) is lower. The raw
//!   `max_abs_alpha_deg_after_*` is shown too, but it is set by ẍd and TL (a tip that follows xd
//!   must deflect by (ẍd − TL)/a1), so every controller that tracks has it to within 1 %;
//! - *smoother voltage*: its `vm_total_variation_per_s` is lower;
//! - *chattering-free* (absolute, per scenario): its `vm_total_variation_per_s` is at most
//!   [`CHATTER_FACTOR`] times that of the smoothest linear state feedback (LQR or pole
//!   placement: a static map of the smooth state and reference, so its voltage cannot chatter),
//!   or of the smoothest baseline if the set has no linear design. A chattering law's total
//!   variation is orders of magnitude above (switching at the integration step); a smooth
//!   one's is its mean |V̇m|.
//!
//! The claim holds on a scenario when the barrier ISMC tracks better than and vibrates less
//! than every baseline and is chattering-free.
//!
//! Everything written is a function of the runs' outputs only (no wall-clock times), so the
//! report is byte-identical between identical runs.
//!
//! Layout, by job: `verdict` (the claim check above), `ranking` (ranks per metric and
//! overall), `tables` (cell formats and the CSV files), `describe` (what each controller
//! and reference is, in words), `figures` (the overlay PNGs), `markdown` (the sections of
//! `report.md`); this module groups the runs and writes the files.

mod describe;
mod figures;
mod markdown;
mod ranking;
mod tables;
#[cfg(test)]
mod test_support;
mod verdict;

use std::path::{Path, PathBuf};

use super::{CompareOptions, CompareSet, RunResult};
use crate::error::Result;
use crate::report::{metrics_json, write_atomic};
use crate::scenario::Scenario;

pub use verdict::{CHATTER_FACTOR, TIE};

/// One scenario on one plant: its runs in the set's controller order.
pub(super) struct Group<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) plant: &'a str,
    pub(super) runs: Vec<&'a RunResult>,
}

impl Group<'_> {
    /// `<scenario>-<plant>`: the stem of the group's CSV and PNG files.
    pub(super) fn key(&self) -> String {
        format!("{}-{}", self.scenario.spec.name, self.plant)
    }
}

pub(super) fn groups<'a>(set: &'a CompareSet, results: &'a [RunResult]) -> Vec<Group<'a>> {
    let mut out: Vec<Group> = Vec::new();
    for r in results {
        let same = out.last().is_some_and(|g| {
            g.scenario.spec.name == r.planned.scenario && g.plant == r.planned.plant
        });
        if !same {
            let scenario = set
                .scenarios
                .iter()
                .find(|s| s.spec.name == r.planned.scenario)
                .expect("planned from the set");
            out.push(Group {
                scenario,
                plant: r.planned.plant,
                runs: vec![],
            });
        }
        out.last_mut().expect("pushed").runs.push(r);
    }
    out
}

pub(super) fn label<'a>(set: &'a CompareSet, r: &RunResult) -> &'a str {
    &set.controllers[r.planned.controller].label
}

pub(super) fn completed(r: &RunResult) -> bool {
    r.output.stopped.is_none()
}

/// The value of metric `key` in a run.
pub(super) fn metric(r: &RunResult, key: &str) -> Option<f64> {
    r.entries()
        .into_iter()
        .find(|(k, _)| k == key)
        .and_then(|(_, v)| v.as_f64())
}

pub(super) fn status(r: &RunResult) -> String {
    match (&r.output.stopped, r.output.metrics.barrier_escapes) {
        (Some(e), _) => format!("stopped: {e}"),
        (None, 0) => "ok".into(),
        (None, n) => format!("{n} barrier escape(s)"),
    }
}

fn metric_keys(results: &[RunResult]) -> Vec<String> {
    results
        .first()
        .map(|r| r.entries().into_iter().map(|(k, _)| k).collect())
        .unwrap_or_default()
}

/// The folder of run `r` under `dir` (`<out>/compare`):
/// `runs/<scenario>-<plant>/<controller>/`.
pub fn run_folder(dir: &Path, set: &CompareSet, r: &RunResult) -> PathBuf {
    dir.join("runs")
        .join(format!("{}-{}", r.planned.scenario, r.planned.plant))
        .join(label(set, r))
}

/// Writes each run's animation `arm.gif` ([`crate::report::animate`]) into its folder under
/// `dir` (`<out>/compare`), in parallel; returns the files.
pub fn animate_runs(dir: &Path, set: &CompareSet, results: &[RunResult]) -> Result<Vec<PathBuf>> {
    use rayon::prelude::*;
    results
        .par_iter()
        .map(|r| {
            let cols =
                crate::report::trajectory_columns(&r.output.trajectory, r.output.bands.is_some());
            let p = run_folder(dir, set, r).join(crate::report::animate::GIF_NAME);
            crate::report::animate::write_gif(&p, &r.planned.run, &cols, &Default::default())
                .map(|a| a.path)
        })
        .collect()
}

/// Writes every file of the module doc into `dir` (`<out>/compare`); returns them.
pub fn write(
    dir: &Path,
    set: &CompareSet,
    opts: &CompareOptions,
    results: &[RunResult],
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let keys = metric_keys(results);
    let gs = groups(set, results);

    // Per-run outputs.
    for r in results {
        let d = run_folder(dir, set, r);
        for (name, text) in [
            ("scenario.toml", r.planned.run.resolved_toml()),
            (
                "metrics.json",
                metrics_json(&r.planned.run, r.planned.plant, &r.output),
            ),
        ] {
            let p = d.join(name);
            write_atomic(&p, text.as_bytes())?;
            files.push(p);
        }
    }
    // CSV.
    let all: Vec<&RunResult> = results.iter().collect();
    let p = dir.join("metrics.csv");
    write_atomic(&p, tables::csv_rows(set, &all, &keys).as_bytes())?;
    files.push(p);
    for g in &gs {
        let p = dir.join(format!("{}.csv", g.key()));
        write_atomic(&p, tables::csv_rows(set, &g.runs, &keys).as_bytes())?;
        files.push(p);
        if opts.plots {
            let p = dir.join(format!("{}.png", g.key()));
            figures::overlay(&p, set, g)?;
            files.push(p);
        }
    }
    let p = dir.join("report.md");
    write_atomic(
        &p,
        markdown::markdown(set, opts, results, &gs, &keys).as_bytes(),
    )?;
    files.push(p);
    Ok(files)
}
