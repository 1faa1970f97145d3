//! Batch running for the command line and the tests: resolve scenarios, run them in parallel
//! (each run is independent and deterministic, so the outputs do not depend on the order or the
//! number of threads), write their outputs, and collect the summary.

use std::path::Path;

use indicatif::{MultiProgress, ProgressBar};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::progress;
use crate::report::{self, SummaryRow};
use crate::scenario::{PlantKind, Scenario};
use crate::sim::RunOutput;

/// Options of a batch run.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// Show progress bars (on stderr; indicatif hides them when stderr is not a terminal).
    pub progress: bool,
    /// Override every scenario's `output.plots`: `Some(false)` writes no plots.
    pub plots: Option<bool>,
    /// Which runs also write `arm.gif` ([`crate::report::animate`]).
    pub animate: Animate,
}

/// Which runs of a batch write the animation `arm.gif`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Animate {
    /// None.
    #[default]
    No,
    /// Every run.
    All,
    /// The runs on their file's own plant (`<out>/<name>/`, not `<out>/<name>-<plant>/`):
    /// the default command's choice, one animation per scenario.
    FilePlant,
}

impl Animate {
    /// Whether the run of `sc` writes `arm.gif`.
    pub fn applies(self, sc: &Scenario) -> bool {
        match self {
            Animate::No => false,
            Animate::All => true,
            Animate::FilePlant => sc.output_suffix().is_none(),
        }
    }
}

/// The result of one run in a batch.
pub struct BatchItem {
    pub row: SummaryRow,
    pub output: RunOutput,
    /// Human-readable notes (barrier escapes, early stops).
    pub notes: Vec<String>,
}

/// Runs `scenarios` in parallel and writes each into `<out>/<name>/`.
pub fn run_batch(
    scenarios: &[Scenario],
    out: &Path,
    opts: &BatchOptions,
) -> Result<Vec<BatchItem>> {
    let multi = MultiProgress::with_draw_target(progress::target(opts.progress));
    let style = progress::style(progress::BATCH);
    let width = scenarios
        .iter()
        .map(|s| s.spec.name.len())
        .max()
        .unwrap_or(0);
    scenarios
        .par_iter()
        .map(|sc| {
            let bar = multi.add(ProgressBar::new(sc.sim.ticks));
            bar.set_style(style.clone());
            bar.set_prefix(format!("{:width$}", sc.spec.name));
            let output = sc.run(&mut |k| bar.set_position(k))?;
            bar.finish();
            let plant = sc.plant_name();
            let dir = report::run_dir(out, sc);
            let plots = opts.plots.unwrap_or(sc.spec.output.plots);
            report::write_run_animated(&dir, sc, plant, &output, plots, opts.animate.applies(sc))?;
            Ok(item(sc, plant, output))
        })
        .collect()
}

/// Each scenario on each of `plants` (`None`: on the plant its file names), in order: all
/// plants of the first scenario, then the next. A run on the file's own plant writes
/// `<out>/<name>/`, one on another plant `<out>/<name>-<plant>/` (see
/// [`Scenario::output_suffix`]). Fails if two runs would write the same folder.
pub fn on_plants(scenarios: Vec<Scenario>, plants: Option<&[PlantKind]>) -> Result<Vec<Scenario>> {
    let mut out = Vec::new();
    for sc in scenarios {
        match plants {
            None => out.push(sc),
            Some(kinds) => {
                for &k in kinds {
                    out.push(sc.with_plant(k)?);
                }
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    for s in &out {
        let folder = s.output_name();
        if !seen.insert(folder.clone()) {
            return Err(Error::Usage(format!("two runs would write the same folder '{folder}' (scenario names must differ); rename one")));
        }
    }
    Ok(out)
}

fn item(sc: &Scenario, plant: &str, output: RunOutput) -> BatchItem {
    let mut notes: Vec<String> = sc
        .arm
        .warnings
        .iter()
        .map(|w| format!("{} ({plant}): warning: {w}", sc.spec.name))
        .collect();
    if let Some(e) = output.first_escape {
        notes.push(format!(
            "{} ({plant}): barrier escape: {} escape(s); the first at t = {:.6} s, where |{}| reached {:.3} of its band ε{} (policy: {:?}; see docs/CONTROLLER.md)",
            sc.spec.name,
            output.metrics.barrier_escapes,
            e.t,
            e.label(sc.n_stages()),
            e.ratio,
            e.which,
            sc.spec.barrier.on_escape
        ));
    }
    if let Some(err) = &output.stopped {
        notes.push(format!(
            "{} ({plant}): run stopped early: {err}; outputs cover the run up to then",
            sc.spec.name
        ));
    }
    let row = SummaryRow {
        scenario: sc.spec.name.clone(),
        plant: plant.to_string(),
        controller: output.controller.to_string(),
        metrics: output.metrics.clone(),
        status: output.status().to_string(),
    };
    BatchItem { row, output, notes }
}
