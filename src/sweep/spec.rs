//! The sweep file's schema: serde structs that mirror the TOML (unknown fields are errors),
//! every field documented where it is declared (and in `docs/SWEEPS.md`).

use serde::{Deserialize, Serialize};

/// A sweep file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Name of the sweep and of its output folder `<out>/<name>/`. Default: the file's stem.
    #[serde(default)]
    pub name: String,
    /// Free text shown at the top of `summary.md`. Default: empty.
    #[serde(default)]
    pub description: String,
    /// The scenario every case starts from, relative to the sweep file's folder.
    pub base: String,
    /// Overrides applied to every case before its axis values, merged into the base scenario's
    /// TOML table by table (`[set.timing]` with `duration_s = 2.0`, or `timing.duration_s = 2.0`
    /// under `[set]`): a table merges into the base's table, any other value replaces the
    /// base's. Default: none.
    #[serde(default)]
    pub set: toml::Table,
    /// Seed of the random draws (any integer ≥ 0). Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Draws per grid point when an axis has `draw`; must be absent without one. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// `false` (default): each case draws from its own stream (seed, case index). `true`: the
    /// stream is (seed, sample index), so every grid point sees the same draws (common random
    /// numbers: controllers compared on identical disturbances).
    #[serde(default)]
    pub paired: bool,
    /// Metrics (keys of `metrics.json`) drawn in the plots. Default `["rms_e1_deg"]`.
    #[serde(default = "default_plot_metrics")]
    pub plot_metrics: Vec<String>,
    /// The axes, in the order of the grid (the last grid axis varies fastest).
    #[serde(default, rename = "axis")]
    pub axes: Vec<AxisSpec>,
}

fn default_plot_metrics() -> Vec<String> {
    vec!["rms_e1_deg".into()]
}

/// One `[[axis]]` table: a field and exactly one of `values`, `range`, `draw`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Dotted path into the scenario's TOML (`plant.stiffness_scale`, `controller`,
    /// `plant.initial_state_deg[0]`, `reference[1].amplitude_deg`).
    pub field: String,
    /// Column name in `results.csv` and label in the plots. Default: `field`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Grid values, any TOML value; an (inline) table replaces the whole table at `field`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<toml::Value>>,
    /// One label per value (the CSV cell and the plot label). Default: a number or string as
    /// itself, a table as its scalar values joined by `-` (`classical_ismc-boundary_layer`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<Vec<String>>,
    /// Grid values spaced evenly between two numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<RangeSpec>,
    /// A random draw, `samples` times per grid point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draw: Option<DrawSpec>,
}

/// `range = {from, to, steps, scale}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub from: f64,
    pub to: f64,
    /// Number of values, ≥ 2 (both ends included).
    pub steps: u64,
    /// `linear` (default: equal differences) or `log` (equal ratios; both ends > 0).
    #[serde(default)]
    pub scale: Scale,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    #[default]
    Linear,
    Log,
}

/// `draw = {dist = ..., ...}`: the distribution of a random axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum DrawSpec {
    /// Uniform on [low, high).
    Uniform { low: f64, high: f64 },
    /// Normal N(mean, std²), truncated to [min, max] when given (by redrawing).
    Normal {
        mean: f64,
        std: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
    },
    /// ln X uniform on [ln low, ln high) (both > 0): equal probability per decade.
    LogUniform { low: f64, high: f64 },
}
