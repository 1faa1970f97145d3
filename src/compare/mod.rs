//! `flexarm compare`: every controller of a comparison set on every scenario of it, on one or
//! more plants, in parallel, and a results-section report ([`report`]).
//!
//! A comparison set (TOML, `deny_unknown_fields`) lists scenario files and controllers:
//! ```toml
//! description = "…"                      # optional
//! scenarios = ["../paper_sine.toml", …]  # relative to the set file
//! [[controllers]]                         # a [controller] table of a scenario file
//! kind = "lqr"
//! ```
//! Each scenario runs once per controller with only its `[controller]` replaced, so every
//! controller sees the same reference, plant, disturbance, stiffness, timing, saturation and
//! metric thresholds. The default set is `scenarios/compare/compare_paper.toml`, embedded with
//! the scenario files it names, so `flexarm compare` works from any folder.
//!
//! Timing: the comparison keeps each scenario's own period (the paper's 1e-5 s, continuous
//! coupling) for every controller — a fair comparison uses one timing for all, and the barrier
//! ISMC's SMD needs ≤ 2.78e-5 s. `--duration` shortens every run (for a quick look or a test);
//! the period is never changed. Cost: about 0.4–0.8 s per 20 s run on the analytic plant, 42
//! runs for the default set.
//!
//! Determinism: runs are independent and each is deterministic; rayon's ordered collect keeps
//! the plan's order, so the report does not depend on the number of threads. Wall-clock times
//! are printed, never written to the report.

pub mod report;
mod run;
mod set;

use std::path::{Path, PathBuf};

use crate::error::Result;

pub use report::animate_runs;
pub use run::{
    plan, residual_vibration, residual_vibration_deg, run_all, CompareOptions, PlannedRun,
    RunResult,
};
pub use set::{
    is_set_file, CompareSet, CompareSetSpec, ControllerEntry, ControllerTable, UserLaw,
    DEFAULT_SET, DEFAULT_SET_SOURCE,
};

/// Runs a whole comparison and writes its report under `<out>/compare/`; returns the report's
/// files.
pub fn compare(
    set: &CompareSet,
    out: &Path,
    opts: &CompareOptions,
) -> Result<(Vec<RunResult>, Vec<PathBuf>)> {
    let plan = plan(set, opts)?;
    let results = run_all(plan, opts.progress)?;
    let files = report::write(&out.join("compare"), set, opts, &results)?;
    Ok((results, files))
}
