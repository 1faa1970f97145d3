//! Parameter sweeps and Monte Carlo studies (`flexarm sweep`): one base scenario, axes that
//! vary fields of its TOML (grid values, ranges, seeded random draws), every case run in
//! parallel, one row per case in `results.csv`, a `summary.md` and plots; sharded runs for
//! clusters, merged back into the same files. The file format and the outputs are in
//! `docs/SWEEPS.md`.
//!
//! Case k of a sweep with grid points G and samples S: k = g·S + s, g row-major over the grid
//! axes in file order (the last varies fastest), s the draw. Its scenario is the base TOML with
//! `[set]` merged in and each axis's value set at its path, parsed by the scenario's strict
//! schema and resolved by it, so the scenario's rules live in one place. Draws come from a
//! counter-based stream per (seed, case, axis) ([`rng`]): the same whatever the thread count
//! or the shard.
//!
//! Files: [`spec`] (the schema), [`plan`] (axes, cases, checks), [`rng`] (the draws),
//! [`run`] (running, `results.csv`, shards and merge), [`partial`] (the folder of an
//! unfinished run, and resuming it), [`summary`] (`summary.md` from
//! `results.csv`), [`plot`] (heatmap, lines with bands, histograms).

pub mod base;
pub mod partial;
pub use crate::scenario::paths;
pub mod plan;
pub mod plot;
pub mod results;
pub mod rng;
pub mod run;
pub mod spec;
pub mod summary;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use plan::{Axis, AxisKind, Layout};
pub use run::{merge, SweepOptions, SweepOutcome};
pub use spec::SweepSpec;

use crate::error::{Error, Result};
use crate::scenario::{toml_error, ArmCache};

/// Default of `--max-total-ticks`: 1e11 controller ticks over all cases (5e4 runs of the
/// paper's 20 s at 1e-5 s; about 4 hours of the analytic SRV02 loop on 2 cores).
pub const DEFAULT_MAX_TOTAL_TICKS: f64 = 1e11;

/// A sweep file, parsed and checked: every axis value resolved on the base, the corners too.
pub struct Sweep {
    pub spec: SweepSpec,
    /// The sweep file, for messages.
    pub source: String,
    pub layout: Layout,
    pub base: base::Base,
    /// The metric columns of `results.csv`: the keys of `metrics.json` of every checked
    /// scenario (base, axis values, corners), in order of first appearance.
    pub metric_columns: Vec<String>,
    /// How the ticks of a case are known.
    ticks: Ticks,
}

impl Sweep {
    /// Reads, parses and checks a sweep file (its cases resolved as written: default
    /// [`ResolveOptions`](crate::scenario::ResolveOptions)).
    pub fn from_file(path: &Path) -> Result<Sweep> {
        Self::from_file_in(path, &Arc::default())
    }

    /// [`Sweep::from_file`], its cases resolved as the group `arms` (its options; every case
    /// shares the descriptions it loads).
    pub fn from_file_in(path: &Path, arms: &Arc<ArmCache>) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str_in(
            &text,
            &path.display().to_string(),
            &dir,
            &crate::text::file_stem(path),
            arms,
        )
    }

    /// Parses and checks sweep text: `source` names it in errors, `dir` resolves `base`, `stem`
    /// is the default name.
    pub fn from_str(text: &str, source: &str, dir: &Path, stem: &str) -> Result<Sweep> {
        Self::from_str_in(text, source, dir, stem, &Arc::default())
    }

    /// [`Sweep::from_str`], its cases resolved as the group `arms`.
    pub fn from_str_in(
        text: &str,
        source: &str,
        dir: &Path,
        stem: &str,
        arms: &Arc<ArmCache>,
    ) -> Result<Sweep> {
        let mut spec: SweepSpec = toml::from_str(text).map_err(|e| toml_error(text, source, &e))?;
        if spec.name.is_empty() {
            spec.name = stem.to_string();
        }
        if spec.name.is_empty() || spec.name.contains(['/', '\\']) || spec.name.starts_with('.') {
            return Err(Error::scenario(
                source,
                "name",
                format!(
                    "'{}': must be a non-empty file name without '/' (it names the output folder)",
                    spec.name
                ),
            ));
        }
        if spec.axes.is_empty() {
            return Err(Error::scenario(
                source,
                "axis",
                "no [[axis]] table: give at least one axis (field and values, range or draw)",
            ));
        }
        let layout = Layout::new(&spec, source)?;
        let base = base::Base::load(&spec.base, &spec.set, dir, source, arms.clone())?;
        let checked = base::check_scenarios(&base, &layout, source)?;
        let metric_columns = run::metric_columns(&checked)?;
        for m in &spec.plot_metrics {
            if !metric_columns.contains(m) {
                return Err(Error::scenario(
                    source,
                    "plot_metrics",
                    format!(
                        "'{m}' is not a metric of these runs; choose among {}",
                        metric_columns.join(", ")
                    ),
                ));
            }
        }
        // Axes that can change a case's tick count: timing.*, and the plant's kind (a stiff
        // scenario on rapier runs at another period).
        let timing = |a: &Axis| {
            let key = |i: usize| match a.path.get(i) {
                Some(paths::Seg::Key(k)) => Some(k.as_str()),
                _ => None,
            };
            key(0) == Some("timing")
                || (key(0) == Some("plant") && matches!(key(1), None | Some("kind")))
        };
        let ticks = if !layout.axes.iter().any(timing) {
            Ticks::Uniform(checked[0].sim.ticks)
        } else if layout.axes.iter().all(|a| a.is_grid() || !timing(a)) {
            Ticks::PerGridPoint
        } else {
            Ticks::PerCase
        };
        Ok(Sweep {
            spec,
            source: source.to_string(),
            layout,
            base,
            metric_columns,
            ticks,
        })
    }

    /// Number of cases.
    pub fn cases(&self) -> u64 {
        self.layout.cases()
    }

    /// The ticks of case `k` (as its scenario will count them, or the estimate from its TOML,
    /// [`base::ticks_of`]).
    pub fn ticks(&self, k: u64) -> u64 {
        if let Ticks::Uniform(t) = self.ticks {
            return t;
        }
        match self.layout.values(k) {
            Ok(v) => self
                .base
                .with(&self.layout.axes, &v)
                .map_or(0, |t| base::ticks_of(&t)),
            Err(_) => 0,
        }
    }

    /// The ticks of the cases k with k mod n = r, summed: one estimate per grid point when no
    /// random axis changes the timing (so a sweep of many draws is bounded at once).
    pub fn total_ticks(&self, r: u64, n: u64) -> u64 {
        let s = self.layout.samples;
        // How many of the cases g·s … g·s + s − 1 are ≡ r (mod n).
        let count = |g: u64| {
            let below = |x: u64| (x + n - 1 - r % n) / n; // #{0 ≤ i < x : i ≡ r}
            below((g + 1) * s) - below(g * s)
        };
        match self.ticks {
            Ticks::Uniform(t) => t * (0..self.layout.grid_points).map(count).sum::<u64>(),
            Ticks::PerGridPoint => (0..self.layout.grid_points)
                .map(|g| self.ticks(g * s) * count(g))
                .sum(),
            Ticks::PerCase => (r..self.cases())
                .step_by(n as usize)
                .map(|k| self.ticks(k))
                .sum(),
        }
    }

    /// The resolved sweep file: every default written out, `base` made absolute (so a shard
    /// runs from anywhere), then the base scenario's TOML with `[set]` merged in, as comments
    /// are not kept: both are what the case scenarios are built from.
    pub fn resolved_toml(&self) -> String {
        let body = toml::to_string(&self.resolved_spec()).expect("a sweep spec serialises");
        format!(
            "# Resolved from {} by flexarm {}: every default filled in; {} cases.\n{body}",
            self.source,
            env!("CARGO_PKG_VERSION"),
            self.cases()
        )
    }

    /// The spec as `sweep.toml` writes it (what a merge of shards reads back, so the summary
    /// of a run and of a merge start from the same text).
    pub fn resolved_spec(&self) -> SweepSpec {
        let mut spec = self.spec.clone();
        let base = Path::new(&self.base.source);
        spec.base = base
            .canonicalize()
            .unwrap_or_else(|_| PathBuf::from(base))
            .display()
            .to_string();
        spec.samples = self
            .layout
            .axes
            .iter()
            .any(|a| !a.is_grid())
            .then_some(self.layout.samples);
        spec
    }

    /// The base scenario's TOML as the cases start from it (`[set]` merged in).
    pub fn base_toml(&self) -> String {
        toml::to_string(&self.base.table).expect("a TOML table serialises")
    }

    /// Builds case `k`'s scenario (the values, their labels, and the scenario or why it was
    /// refused).
    pub fn case(&self, k: u64) -> (Vec<String>, Result<crate::scenario::Scenario>, toml::Table) {
        let values = match self.layout.values(k) {
            Ok(v) => v,
            Err(e) => {
                let labels = vec![String::new(); self.layout.axes.len()];
                return (labels, Err(e), self.base.table.clone());
            }
        };
        let labels = self.layout.labels(k, &values);
        match self.base.with(&self.layout.axes, &values) {
            Ok(t) => {
                let sc = self.base.scenario(t.clone(), &format!("case {k}"));
                (labels, sc, t)
            }
            Err((i, m)) => (
                labels,
                Err(Error::scenario(
                    &self.source,
                    &self.layout.axes[i].name(i),
                    m,
                )),
                self.base.table.clone(),
            ),
        }
    }
}

/// How a sweep knows its cases' ticks.
#[derive(Clone, Copy, Debug)]
enum Ticks {
    /// No axis changes the timing: every case has these.
    Uniform(u64),
    /// Only grid axes do: the same for every draw of a grid point.
    PerGridPoint,
    /// A random axis does.
    PerCase,
}

/// The identity of a sweep: FNV-1a, 64 bit (Fowler, Noll, Vo), over its `sweep.toml` without
/// comment lines (the header names the file as the command line spelled it) and its
/// `base.toml`, as 16 hex digits. Stored in each shard's folder and compared by `merge`. Not a
/// cryptographic hash: it catches shards of different sweeps, not forgeries.
pub fn identity(sweep_toml: &str, base_toml: &str) -> String {
    let body = sweep_toml.lines().filter(|l| !l.starts_with('#'));
    let h = body
        .chain(["\u{0}"])
        .chain(base_toml.lines())
        .fold(partial::fnv1a(b""), |h, line| {
            partial::fnv1a_from(partial::fnv1a_from(h, line.as_bytes()), b"\n")
        });
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The total ticks of a shard, counted per grid point, equal the sum over its cases one by
    /// one: a grid of two durations (timing axis) × 5 draws, split into 3 shards.
    #[test]
    fn shard_ticks_per_grid_point_equal_the_sum_over_cases() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = format!(
            "base = \"{}\"\nsamples = 5\n[[axis]]\nfield = \"timing.duration_s\"\nvalues = [0.01, 0.02]\n[[axis]]\nfield = \"plant.disturbance.amplitude\"\ndraw = {{ dist = \"uniform\", low = 0.0, high = 1.0 }}\n",
            root.join("scenarios/paper_sine.toml").display()
        );
        let sw = Sweep::from_str(&text, "t.toml", root, "t").unwrap();
        assert!(matches!(sw.ticks, Ticks::PerGridPoint));
        for n in 1..=3 {
            for r in 0..n {
                let direct: u64 = (r..10).step_by(n as usize).map(|k| sw.ticks(k)).sum();
                assert_eq!(sw.total_ticks(r, n), direct, "shard {r}/{n}");
            }
        }
        // 5 cases of 1000 ticks and 5 of 2000 (0.01 s and 0.02 s at 1e-5 s).
        assert_eq!(sw.total_ticks(0, 1), 15_000);
    }
}
