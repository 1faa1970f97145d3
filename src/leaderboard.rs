//! The versioned leaderboard: a suite (`scenarios/suites/<name>.toml`: tasks, plants, seeds,
//! Monte Carlo draws, baselines) run with a contender's law, scored per task and ranked beside
//! the baselines' committed rows (`scenarios/suites/<name>.reference.csv`). docs/TASKS.md
//! describes the suites and how to submit a row.
//!
//! Every run is the plain run of a task episode ([`crate::task::episode_scenario`]): the same
//! loop, sensors, saturation and metrics as `flexarm run`, and the same return as the
//! Gymnasium environment stepped with the same law.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::report::write_atomic;
use crate::scenario::{toml_error, PlantKind, UserLaw};
use crate::sim::RunOutput;
use crate::sweep::spec::DrawSpec;
use crate::task::{episode_scenario, Task, TaskOptions};

/// A suite file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteSpec {
    /// The suite's versioned name (`paper-v1`); a published suite never changes.
    pub name: String,
    /// One line on what it measures.
    pub description: String,
    /// Task ids (`tasks.toml`).
    pub tasks: Vec<String>,
    /// The plants every task runs on.
    pub plants: Vec<PlantKind>,
    /// Episodes per (task, plant): seeds 0, 1, …, seeds − 1 (the sensors' noise and the draws).
    pub seeds: u64,
    /// Scenario fields drawn per episode (`[[randomize]]`: field, draw). Default: none.
    #[serde(default)]
    pub randomize: Vec<RandomizeSpec>,
    /// The built-in laws ranked beside a contender (`[[baseline]]`: label, controller).
    pub baseline: Vec<BaselineSpec>,
}

/// One `[[randomize]]` entry.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomizeSpec {
    pub field: String,
    pub draw: DrawSpec,
}

/// One `[[baseline]]` entry.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSpec {
    pub label: String,
    /// A `[controller]` table.
    pub controller: toml::Value,
}

/// A suite: its spec, where it came from and its baselines' committed rows (CSV).
#[derive(Clone, Debug)]
pub struct Suite {
    pub spec: SuiteSpec,
    pub source: String,
    pub reference: Option<String>,
}

impl Suite {
    /// The published suites' names.
    pub fn builtin_names() -> Vec<String> {
        crate::embedded::TASK_FILES
            .iter()
            .filter_map(|(p, _)| p.strip_prefix("scenarios/suites/")?.strip_suffix(".toml"))
            .map(str::to_string)
            .collect()
    }

    /// The published suite `name` (`paper-v1`).
    pub fn builtin(name: &str) -> Result<Suite> {
        let path = format!("scenarios/suites/{name}.toml");
        let Some(text) = embedded(&path) else {
            return Err(Error::Usage(format!(
                "no suite '{name}'; the suites are: {}",
                Self::builtin_names().join(", ")
            )));
        };
        let reference = embedded(&format!("scenarios/suites/{name}.reference.csv"));
        Self::parse(text, &path, reference.map(str::to_string))
    }

    /// A suite file (its reference rows, if any, from `<stem>.reference.csv` beside it).
    pub fn from_file(path: &Path) -> Result<Suite> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let reference = std::fs::read_to_string(path.with_extension("reference.csv")).ok();
        Self::parse(&text, &path.display().to_string(), reference)
    }

    fn parse(text: &str, source: &str, reference: Option<String>) -> Result<Suite> {
        let spec: SuiteSpec = toml::from_str(text).map_err(|e| toml_error(text, source, &e))?;
        let bad = |f: &str, m: String| Err(Error::scenario(source, f, m));
        let ids = crate::task::ids();
        for t in &spec.tasks {
            if !ids.contains(t) {
                return bad(
                    "tasks",
                    format!("no task '{t}'; the tasks are {}", ids.join(", ")),
                );
            }
        }
        if spec.tasks.is_empty() || spec.plants.is_empty() || spec.seeds == 0 {
            return bad(
                "tasks",
                "a suite needs at least one task, one plant and seeds ≥ 1".into(),
            );
        }
        Ok(Suite {
            spec,
            source: source.to_string(),
            reference,
        })
    }

    fn draws(&self) -> Vec<(String, DrawSpec)> {
        self.spec
            .randomize
            .iter()
            .map(|r| (r.field.clone(), r.draw.clone()))
            .collect()
    }
}

fn embedded(path: &str) -> Option<&'static str> {
    crate::embedded::TASK_FILES
        .iter()
        .find(|(p, _)| *p == path)
        .map(|(_, t)| *t)
}

/// A law to rank: a built-in law's `[controller]` table, or a user's law built per run.
#[derive(Clone)]
pub enum Law {
    Table(toml::Value),
    User(UserLaw),
}

/// A contender: its label in the table and its law.
#[derive(Clone)]
pub struct Contender {
    pub label: String,
    pub law: Law,
}

/// The headline scores of a controller on one (task, plant), over the suite's seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub task: String,
    pub plant: PlantKind,
    /// Mean episode return (the task's baseline scores −1 on its nominal episode).
    pub reward: f64,
    /// Mean rms of e1 over the stages' worst, degrees.
    pub rms_e1_deg: f64,
    /// Mean max |e1| after 0.5 s, degrees.
    pub max_e1_after_deg: f64,
    /// Mean max |α| after 1 s (the residual deflection), degrees.
    pub alpha_residual_deg: f64,
    /// Mean total variation of the input per second (V/s or A/s).
    pub tv_u_per_s: f64,
    /// Runs that stopped early.
    pub failures: u64,
    /// Barrier escapes, summed.
    pub escapes: u64,
    /// Mean time with some |α_j| above the task's limit, s.
    pub violation_s: f64,
}

/// The metrics a cell keeps, by CSV column suffix.
const METRICS: [&str; 8] = [
    "reward",
    "rms_e1_deg",
    "max_e1_after_deg",
    "alpha_residual_deg",
    "tv_u_per_s",
    "failures",
    "escapes",
    "violation_s",
];

impl Cell {
    fn values(&self) -> [f64; 8] {
        [
            self.reward,
            self.rms_e1_deg,
            self.max_e1_after_deg,
            self.alpha_residual_deg,
            self.tv_u_per_s,
            self.failures as f64,
            self.escapes as f64,
            self.violation_s,
        ]
    }
}

/// One row: a controller's cells and its score.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub label: String,
    /// A baseline of the suite (from its reference file or recomputed).
    pub baseline: bool,
    pub cells: Vec<Cell>,
}

impl Row {
    /// The mean of the cells' returns: the rank's key (higher is better).
    pub fn score(&self) -> f64 {
        self.cells.iter().map(|c| c.reward).sum::<f64>() / self.cells.len().max(1) as f64
    }
    /// Runs that stopped early, over all cells.
    pub fn failures(&self) -> u64 {
        self.cells.iter().map(|c| c.failures).sum()
    }
}

/// One run's scores.
struct RunScores {
    reward: f64,
    metrics: [f64; 4],
    failed: bool,
    escapes: u64,
    violation_s: f64,
}

fn scores(task: &Task, out: &RunOutput) -> RunScores {
    let m = &out.metrics;
    let tr = &out.trajectory;
    let limit = task.entry.alpha_limit_deg.to_radians();
    let over = (0..tr.len())
        .filter(|&k| tr.stages.iter().any(|s| s.alpha[k].abs() > limit))
        .count();
    // The metrics are the stages' worst (metrics.json's top-level keys); a run that stopped
    // covers [0, t_stop), and one that stopped at once has none (0 here, and a failure).
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    RunScores {
        reward: task.episode_return(out),
        metrics: [
            fin(m.rms_e1_deg),
            fin(m.max_abs_e1_deg_after.unwrap_or(m.max_abs_e1_deg)),
            fin(m.max_abs_alpha_deg_after.unwrap_or(m.max_abs_alpha_deg)),
            fin(m.vm_total_variation_per_s),
        ],
        failed: out.stopped.is_some(),
        escapes: m.barrier_escapes,
        violation_s: over as f64 * task.period(),
    }
}

/// Runs `contenders` on every task, plant and seed of `suite` (in parallel, on the current
/// rayon pool) and returns one row per contender, in their order. `progress` receives the
/// number of runs done and their total.
pub fn evaluate_rows(
    suite: &Suite,
    contenders: &[Contender],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>> {
    let draws = suite.draws();
    let mut tasks = Vec::new();
    for id in &suite.spec.tasks {
        for &p in &suite.spec.plants {
            let opts = TaskOptions {
                plant: Some(p),
                ..Default::default()
            };
            tasks.push(Task::new(id, &opts)?);
        }
    }
    let seeds = suite.spec.seeds;
    let plan: Vec<(usize, usize, u64)> = (0..contenders.len())
        .flat_map(|c| (0..tasks.len()).flat_map(move |t| (0..seeds).map(move |s| (c, t, s))))
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = plan.len();
    let runs: Vec<RunScores> = plan
        .par_iter()
        .map(|&(c, t, s)| {
            let task = &tasks[t];
            let mut sc = episode_scenario(task, &draws, s)?;
            let out = match &contenders[c].law {
                Law::Table(table) => {
                    sc = sc.set("controller", table.clone())?;
                    sc.run(&mut |_| {})?
                }
                Law::User(u) => {
                    let law = (u.0)(&sc)?;
                    sc.run_with(law.as_ref(), &mut |_| {})?
                }
            };
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            Ok(scores(task, &out))
        })
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    let mut it = runs.chunks(seeds as usize);
    for c in contenders {
        let mut cells = Vec::new();
        for task in &tasks {
            let rs = it.next().expect("one chunk per (contender, task)");
            let mean = |f: &dyn Fn(&RunScores) -> f64| rs.iter().map(f).sum::<f64>() / seeds as f64;
            cells.push(Cell {
                task: task.entry.id.clone(),
                plant: task.scenario.spec.plant.kind,
                reward: mean(&|r| r.reward),
                rms_e1_deg: mean(&|r| r.metrics[0]),
                max_e1_after_deg: mean(&|r| r.metrics[1]),
                alpha_residual_deg: mean(&|r| r.metrics[2]),
                tv_u_per_s: mean(&|r| r.metrics[3]),
                failures: rs.iter().filter(|r| r.failed).count() as u64,
                escapes: rs.iter().map(|r| r.escapes).sum(),
                violation_s: mean(&|r| r.violation_s),
            });
        }
        rows.push(Row {
            label: c.label.clone(),
            baseline: false,
            cells,
        });
    }
    Ok(rows)
}

/// The suite's baselines as contenders.
pub fn baselines(suite: &Suite) -> Vec<Contender> {
    suite
        .spec
        .baseline
        .iter()
        .map(|b| Contender {
            label: b.label.clone(),
            law: Law::Table(b.controller.clone()),
        })
        .collect()
}

/// The baselines' rows from the suite's reference file.
pub fn reference_rows(suite: &Suite) -> Result<Vec<Row>> {
    let Some(text) = &suite.reference else {
        return Err(Error::Usage(format!(
            "suite {}: no reference file ({}.reference.csv beside it); write one with `flexarm evaluate --suite FILE --baselines-only`",
            suite.spec.name, suite.spec.name
        )));
    };
    let mut rows = parse_csv(text, &format!("{}.reference.csv", suite.spec.name))?;
    rows.iter_mut().for_each(|r| r.baseline = true);
    Ok(rows)
}

/// Rows with their ranks (from 1), best first.
pub type Ranked = Vec<(usize, Row)>;

/// The rows sorted by score (best first; ties by label), with their ranks from 1.
pub fn ranked(mut rows: Vec<Row>) -> Ranked {
    rows.sort_by(|a, b| {
        b.score()
            .partial_cmp(&a.score())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.label.cmp(&b.label))
    });
    rows.into_iter()
        .enumerate()
        .map(|(i, r)| (i + 1, r))
        .collect()
}

/// `leaderboard.csv`: one row per controller (rank, controller, baseline, score, failures, then
/// `<task>/<plant>/<metric>` for every cell), numbers in full precision.
pub fn csv(rows: &[(usize, Row)]) -> String {
    let mut s = String::from("rank,controller,baseline,score,failures");
    if let Some((_, r)) = rows.first() {
        for c in &r.cells {
            for m in METRICS {
                s.push_str(&format!(",{}/{}/{m}", c.task, c.plant.name()));
            }
        }
    }
    s.push('\n');
    for (rank, r) in rows {
        s.push_str(&format!(
            "{rank},{},{},{},{}",
            r.label,
            if r.baseline { "yes" } else { "no" },
            r.score(),
            r.failures()
        ));
        for c in &r.cells {
            for v in c.values() {
                s.push_str(&format!(",{v}"));
            }
        }
        s.push('\n');
    }
    s
}

/// Rows back from [`csv`]'s text (`source` names it in errors).
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<Row>> {
    let bad = |m: String| Error::scenario(source, "csv", m);
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .ok_or_else(|| bad("empty".into()))?
        .split(',')
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != head.len() {
            return Err(bad(format!(
                "line {}: {} fields, {} in the header",
                i + 2,
                f.len(),
                head.len()
            )));
        }
        let mut cells: Vec<Cell> = Vec::new();
        for (col, val) in head.iter().zip(&f).skip(5) {
            let parts: Vec<&str> = col.split('/').collect();
            let [task, plant, metric] = parts[..] else {
                return Err(bad(format!(
                    "column '{col}': expected <task>/<plant>/<metric>"
                )));
            };
            let v: f64 = val.parse().map_err(|_| {
                bad(format!(
                    "line {}, column '{col}': '{val}' is not a number",
                    i + 2
                ))
            })?;
            let plant = match plant {
                "analytic" => PlantKind::Analytic,
                "rapier" => PlantKind::Rapier,
                p => return Err(bad(format!("column '{col}': plant '{p}'"))),
            };
            if cells.last().map(|c| (c.task.as_str(), c.plant)) != Some((task, plant)) {
                cells.push(Cell {
                    task: task.to_string(),
                    plant,
                    reward: 0.0,
                    rms_e1_deg: 0.0,
                    max_e1_after_deg: 0.0,
                    alpha_residual_deg: 0.0,
                    tv_u_per_s: 0.0,
                    failures: 0,
                    escapes: 0,
                    violation_s: 0.0,
                });
            }
            let c = cells.last_mut().expect("pushed");
            match metric {
                "reward" => c.reward = v,
                "rms_e1_deg" => c.rms_e1_deg = v,
                "max_e1_after_deg" => c.max_e1_after_deg = v,
                "alpha_residual_deg" => c.alpha_residual_deg = v,
                "tv_u_per_s" => c.tv_u_per_s = v,
                "failures" => c.failures = v as u64,
                "escapes" => c.escapes = v as u64,
                "violation_s" => c.violation_s = v,
                m => return Err(bad(format!("column '{col}': unknown metric '{m}'"))),
            }
        }
        rows.push(Row {
            label: f[1].to_string(),
            baseline: f[2] == "yes",
            cells,
        });
    }
    Ok(rows)
}

fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// `leaderboard.md`: the ranking, then one table per (task, plant).
pub fn markdown(suite: &Suite, rows: &[(usize, Row)]) -> String {
    let s = &suite.spec;
    let mut md = format!(
        "# Leaderboard: {}\n\n{}\n\nTasks: {}; plants: {}; {} seed(s) per task and plant{}. \
Score: the mean episode return over the suite's runs (each task's baseline law scores −1 on \
its nominal episode; higher is better, 0 is perfect). Rows marked * are the suite's baselines \
(docs/TASKS.md). Written by flexarm {} from {}.\n\n",
        s.name,
        s.description,
        s.tasks.join(", "),
        s.plants
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", "),
        s.seeds,
        if s.randomize.is_empty() {
            String::new()
        } else {
            format!(
                ", drawn: {}",
                s.randomize
                    .iter()
                    .map(|r| r.field.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        },
        env!("CARGO_PKG_VERSION"),
        suite.source
    );
    let Some((_, first)) = rows.first() else {
        return md;
    };
    md.push_str("| rank | controller | score | failures |");
    for c in &first.cells {
        md.push_str(&format!(" {} {} |", c.task, c.plant.name()));
    }
    md.push_str("\n|---:|---|---:|---:|");
    md.push_str(&"---:|".repeat(first.cells.len()));
    md.push('\n');
    for (rank, r) in rows {
        md.push_str(&format!(
            "| {rank} | {}{} | {} | {} |",
            r.label,
            if r.baseline { " *" } else { "" },
            num(r.score()),
            r.failures()
        ));
        for c in &r.cells {
            md.push_str(&format!(" {} |", num(c.reward)));
        }
        md.push('\n');
    }
    for (i, c0) in first.cells.iter().enumerate() {
        md.push_str(&format!(
            "\n## {} on the {} plant\n\n| controller | return | rms e1 (°) | max \\|e1\\| after 0.5 s (°) | residual α (°) | TV of u (per s) | failures | escapes | \\|α\\| > limit (s) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
            c0.task,
            c0.plant.name()
        ));
        for (_, r) in rows {
            let c = &r.cells[i];
            md.push_str(&format!(
                "| {}{} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.label,
                if r.baseline { " *" } else { "" },
                num(c.reward),
                num(c.rms_e1_deg),
                num(c.max_e1_after_deg),
                num(c.alpha_residual_deg),
                num(c.tv_u_per_s),
                c.failures,
                c.escapes,
                num(c.violation_s)
            ));
        }
    }
    md
}

/// Evaluates `contenders` on `suite`, puts the baselines' rows beside them (recomputed with
/// `recompute`, else from the reference file), ranks them and writes `leaderboard.md` and
/// `leaderboard.csv` into `dir`. Returns the ranked rows and the files.
pub fn evaluate(
    suite: &Suite,
    contenders: &[Contender],
    recompute: bool,
    dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Ranked, Vec<PathBuf>)> {
    let mut labels: Vec<&str> = contenders.iter().map(|c| c.label.as_str()).collect();
    labels.sort();
    if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::Usage(format!(
            "two contenders are labelled '{}'",
            w[0]
        )));
    }
    let mut rows = if recompute {
        let mut r = evaluate_rows(suite, &baselines(suite), progress)?;
        r.iter_mut().for_each(|r| r.baseline = true);
        r
    } else {
        reference_rows(suite)?
    };
    if let Some(b) = rows
        .iter()
        .find(|b| contenders.iter().any(|c| c.label == b.label))
    {
        return Err(Error::Usage(format!(
            "'{}' is a baseline's label in suite {}: label your controller otherwise",
            b.label, suite.spec.name
        )));
    }
    rows.extend(evaluate_rows(suite, contenders, progress)?);
    let ranked = ranked(rows);
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let md = dir.join("leaderboard.md");
    let cs = dir.join("leaderboard.csv");
    write_atomic(&cs, csv(&ranked).as_bytes())?;
    write_atomic(&md, markdown(suite, &ranked).as_bytes())?;
    Ok((ranked, vec![md, cs]))
}
