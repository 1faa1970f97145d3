//! From a sweep file to its cases: the axes (grid values, ranges, draws), the case numbering,
//! the case's scenario (the base TOML with the axis values set at their paths, parsed by the
//! scenario's own strict parser and resolved), and every check that runs before any case.

use std::path::{Path, PathBuf};

use serde::de::IntoDeserializer;
use serde::Deserialize;

use super::rng::{self, SplitMix64};
use super::spec::{AxisSpec, DrawSpec, RangeSpec, Scale, SweepSpec};
use crate::error::{Error, Result};
use crate::scenario::{toml_error, Scenario, ScenarioSpec, TimingSpec};

/// The most grid points × samples a sweep may have: 1e9 cases cost about 0.3 ms each before
/// any tick (the case built, resolved and written), 3.5 days of one core.
pub const MAX_CASES: u64 = 1_000_000_000;

/// One step of a field path: a table key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    Key(String),
    Index(usize),
}

/// What an axis varies over.
#[derive(Clone, Debug)]
pub enum AxisKind {
    /// Grid values, their labels, and the values as numbers when every value is one.
    Grid {
        values: Vec<toml::Value>,
        labels: Vec<String>,
        numbers: Option<Vec<f64>>,
        /// A `range` with `scale = "log"` (plots use a log axis).
        log: bool,
    },
    Draw(DrawSpec),
}

/// One axis of a sweep.
#[derive(Clone, Debug)]
pub struct Axis {
    pub field: String,
    pub path: Vec<Seg>,
    /// Its column in `results.csv`.
    pub column: String,
    pub kind: AxisKind,
}

impl Axis {
    pub fn is_grid(&self) -> bool {
        matches!(self.kind, AxisKind::Grid { .. })
    }

    /// The axis varies the controller (its field is `controller` or inside it).
    pub fn is_controller(&self) -> bool {
        matches!(self.path.first(), Some(Seg::Key(k)) if k == "controller")
    }

    /// `axis[i] (field)`, how errors name it.
    pub fn name(&self, i: usize) -> String {
        format!("axis[{i}] ({})", self.field)
    }
}

/// The axes of a sweep and its case numbering, without the base scenario (what `merge` and the
/// summary need).
#[derive(Clone, Debug)]
pub struct Layout {
    pub axes: Vec<Axis>,
    /// Grid points (the product of the grid axes' lengths; 1 without grid axes).
    pub grid_points: u64,
    /// Draws per grid point (1 without draw axes).
    pub samples: u64,
    pub seed: u64,
    pub paired: bool,
}

impl Layout {
    /// The axes of `spec`, checked (the file is `source` in errors).
    pub fn new(spec: &SweepSpec, source: &str) -> Result<Layout> {
        let mut axes = Vec::new();
        for (i, a) in spec.axes.iter().enumerate() {
            axes.push(axis(a, i, source)?);
        }
        for (i, a) in axes.iter().enumerate() {
            for (j, b) in axes.iter().enumerate().skip(i + 1) {
                if a.column == b.column || a.path == b.path {
                    return Err(Error::scenario(
                        source,
                        &b.name(j),
                        format!("same field or column name as axis[{i}]: give each axis its own field and name"),
                    ));
                }
                if prefix(&a.path, &b.path) || prefix(&b.path, &a.path) {
                    return Err(Error::scenario(
                        source,
                        &b.name(j),
                        format!("inside axis[{i}] ({}): one would overwrite the other; vary one of them", a.field),
                    ));
                }
            }
            if super::results::FIXED_COLUMNS.contains(&a.column.as_str()) {
                return Err(Error::scenario(
                    source,
                    &a.name(i),
                    format!(
                        "column name '{}' is one of results.csv's own ({}): set name = \"...\"",
                        a.column,
                        super::results::FIXED_COLUMNS.join(", ")
                    ),
                ));
            }
        }
        let has_draw = axes.iter().any(|a| !a.is_grid());
        let samples = match (spec.samples, has_draw) {
            (Some(0), _) => {
                return Err(Error::scenario(
                    source,
                    "samples",
                    "0: must be ≥ 1 (draws per grid point)",
                ))
            }
            (Some(n), true) => n,
            (None, true) => {
                return Err(Error::scenario(
                    source,
                    "samples",
                    "missing: an axis has `draw`, so give samples = N (draws per grid point)",
                ))
            }
            (Some(_), false) => {
                return Err(Error::scenario(
                    source,
                    "samples",
                    "given but no axis has `draw`: remove it, or make an axis random",
                ))
            }
            (None, false) => 1,
        };
        if spec.paired && !has_draw {
            return Err(Error::scenario(
                source,
                "paired",
                "applies only to random axes (`draw`): remove it",
            ));
        }
        let mut grid_points: u64 = 1;
        for a in &axes {
            if let AxisKind::Grid { values, .. } = &a.kind {
                grid_points = grid_points.saturating_mul(values.len() as u64);
            }
        }
        if grid_points.saturating_mul(samples) > MAX_CASES {
            return Err(Error::scenario(
                source,
                "axis",
                format!("{grid_points} grid points × {samples} samples: above the limit of {MAX_CASES} cases; split the sweep"),
            ));
        }
        Ok(Layout {
            axes,
            grid_points,
            samples,
            seed: spec.seed,
            paired: spec.paired,
        })
    }

    /// Number of cases: grid points × samples.
    pub fn cases(&self) -> u64 {
        self.grid_points * self.samples
    }

    /// The grid indices (one per grid axis, in axis order) of case `k`: k = g · samples + s,
    /// and g is row-major over the grid axes (the last one varies fastest).
    pub fn grid_indices(&self, k: u64) -> Vec<usize> {
        let mut g = k / self.samples;
        let mut idx: Vec<usize> = Vec::new();
        for a in self.axes.iter().rev() {
            if let AxisKind::Grid { values, .. } = &a.kind {
                let n = values.len() as u64;
                idx.push((g % n) as usize);
                g /= n;
            }
        }
        idx.reverse();
        idx
    }

    /// The value of every axis for case `k`, in axis order (draws from their counter-based
    /// streams, [`rng`]).
    pub fn values(&self, k: u64) -> Result<Vec<toml::Value>> {
        let grid = self.grid_indices(k);
        let stream_case = if self.paired { k % self.samples } else { k };
        let mut gi = grid.into_iter();
        self.axes
            .iter()
            .enumerate()
            .map(|(i, a)| match &a.kind {
                AxisKind::Grid { values, .. } => {
                    Ok(values[gi.next().expect("one index per grid axis")].clone())
                }
                AxisKind::Draw(d) => {
                    let mut r = SplitMix64::stream(self.seed, stream_case, i as u64);
                    rng::draw(d, &mut r).map(toml::Value::Float)
                }
            })
            .collect()
    }

    /// The label (CSV cell) of axis `i`'s value `v` in case `k`'s grid position.
    pub fn label(&self, i: usize, v: &toml::Value, grid_index: Option<usize>) -> String {
        match (&self.axes[i].kind, grid_index) {
            (AxisKind::Grid { labels, .. }, Some(j)) => labels[j].clone(),
            _ => default_label(v),
        }
    }

    /// The labels of every axis for case `k`.
    pub fn labels(&self, k: u64, values: &[toml::Value]) -> Vec<String> {
        let grid = self.grid_indices(k);
        let mut gi = grid.into_iter();
        self.axes
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let g = if a.is_grid() { gi.next() } else { None };
                self.label(i, &values[i], g)
            })
            .collect()
    }
}

/// `a` is a proper prefix of `b`.
fn prefix(a: &[Seg], b: &[Seg]) -> bool {
    a.len() < b.len() && b[..a.len()] == *a
}

/// One axis, checked.
fn axis(a: &AxisSpec, i: usize, source: &str) -> Result<Axis> {
    let name = format!("axis[{i}] ({})", a.field);
    let bad = |msg: String| Error::scenario(source, &name, msg);
    let path = parse_path(&a.field).map_err(bad)?;
    let column = a.name.clone().unwrap_or_else(|| a.field.clone());
    if column.is_empty() || column.contains([',', '"', '\n', '/']) {
        return Err(bad(format!(
            "column name '{column}': must be non-empty, without commas, quotes or '/'"
        )));
    }
    let given = [a.values.is_some(), a.range.is_some(), a.draw.is_some()];
    if given.iter().filter(|&&g| g).count() != 1 {
        return Err(bad(
            "give exactly one of values = [...], range = {from, to, steps} or draw = {dist, ...}"
                .into(),
        ));
    }
    if a.labels.is_some() && a.values.is_none() {
        return Err(bad(
            "labels apply only to values = [...]: remove them".into()
        ));
    }
    let kind = if let Some(values) = &a.values {
        grid_values(values.clone(), a.labels.as_deref(), false).map_err(bad)?
    } else if let Some(r) = &a.range {
        grid_values(range_values(r).map_err(bad)?, None, r.scale == Scale::Log).map_err(bad)?
    } else {
        let d = a.draw.as_ref().expect("one of the three is given");
        check_draw(d).map_err(bad)?;
        AxisKind::Draw(d.clone())
    };
    Ok(Axis {
        field: a.field.clone(),
        path,
        column,
        kind,
    })
}

/// A grid axis from its values (with labels, or the default ones).
fn grid_values(
    values: Vec<toml::Value>,
    labels: Option<&[String]>,
    log: bool,
) -> std::result::Result<AxisKind, String> {
    if values.is_empty() {
        return Err("values = []: an axis needs at least one value".into());
    }
    let labels: Vec<String> = match labels {
        Some(l) if l.len() != values.len() => {
            return Err(format!(
                "{} labels for {} values: give one label per value",
                l.len(),
                values.len()
            ))
        }
        Some(l) => l.to_vec(),
        None => values.iter().map(default_label).collect(),
    };
    for (j, l) in labels.iter().enumerate() {
        if l.is_empty() || l.contains(['\n', '/']) {
            return Err(format!(
                "label '{l}' of value {j}: must be non-empty, on one line, without '/'"
            ));
        }
        if labels[..j].contains(l) {
            return Err(format!(
                "values {} and {j} have the same label '{l}': give labels = [...] that tell them apart",
                labels[..j].iter().position(|x| x == l).unwrap_or(0)
            ));
        }
    }
    let numbers: Option<Vec<f64>> = values.iter().map(number).collect();
    Ok(AxisKind::Grid {
        values,
        labels,
        numbers,
        log,
    })
}

/// A TOML number as f64.
pub fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The label of a value: a number in the shortest round-trip form, a string as itself, a
/// boolean as `true`/`false`, a table as its scalar values joined by `-` in key order
/// (`{kind = "classical_ismc", switching = "boundary_layer"}` → `classical_ismc-boundary_layer`),
/// anything else as its TOML text.
pub fn default_label(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => {
            let mut s = String::new();
            crate::report::push_number(&mut s, *f);
            s
        }
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Table(t) => {
            let parts: Vec<String> = t
                .values()
                .filter(|v| !matches!(v, toml::Value::Table(_) | toml::Value::Array(_)))
                .map(default_label)
                .collect();
            if parts.is_empty() {
                v.to_string().replace('\n', " ")
            } else {
                parts.join("-")
            }
        }
        other => other.to_string().replace('\n', " "),
    }
}

/// The values of a `range`: linear from + (to − from)·i/(steps − 1), or log
/// 10^(lg from + (lg to − lg from)·i/(steps − 1)); each rounded to 15 significant digits, so
/// that decades come out exact (1e-4, not 1.0000000000000002e-4) and a period still divides a
/// duration; the ends are `from` and `to` exactly.
fn range_values(r: &RangeSpec) -> std::result::Result<Vec<toml::Value>, String> {
    if !(r.from.is_finite() && r.to.is_finite()) {
        return Err(format!(
            "range from = {}, to = {}: both must be finite numbers",
            r.from, r.to
        ));
    }
    if r.steps < 2 {
        return Err(format!(
            "range steps = {}: must be ≥ 2 (both ends are values); for one value use values = [{}]",
            r.steps, r.from
        ));
    }
    if r.from == r.to {
        return Err(format!(
            "range from = to = {}: give two different ends, or values = [{}]",
            r.from, r.from
        ));
    }
    if r.steps > 1_000_000 {
        return Err(format!(
            "range steps = {}: above 1e6 values on one axis; use a draw for dense sampling",
            r.steps
        ));
    }
    if r.scale == Scale::Log && !(r.from > 0.0 && r.to > 0.0) {
        return Err(format!(
            "range from = {}, to = {} with scale = \"log\": both ends must be > 0 (or use scale = \"linear\")",
            r.from, r.to
        ));
    }
    let n = r.steps - 1;
    Ok((0..=n)
        .map(|i| {
            let f = i as f64 / n as f64;
            let v = if i == 0 {
                r.from
            } else if i == n {
                r.to
            } else {
                let raw = match r.scale {
                    Scale::Linear => r.from + (r.to - r.from) * f,
                    Scale::Log => {
                        let (a, b) = (r.from.log10(), r.to.log10());
                        10f64.powf(a + (b - a) * f)
                    }
                };
                format!("{raw:.14e}")
                    .parse()
                    .expect("a formatted f64 parses")
            };
            toml::Value::Float(v)
        })
        .collect())
}

/// A draw's parameters are finite and ordered; a truncated normal keeps ≥ 1e-3 of its mass.
fn check_draw(d: &DrawSpec) -> std::result::Result<(), String> {
    match *d {
        DrawSpec::Uniform { low, high } => {
            if !(low.is_finite() && high.is_finite() && low < high) {
                return Err(format!(
                    "draw uniform low = {low}, high = {high}: must be finite with low < high"
                ));
            }
        }
        DrawSpec::LogUniform { low, high } => {
            if !(low.is_finite() && high.is_finite() && 0.0 < low && low < high) {
                return Err(format!(
                    "draw log_uniform low = {low}, high = {high}: must be finite with 0 < low < high"
                ));
            }
        }
        DrawSpec::Normal {
            mean,
            std,
            min,
            max,
        } => {
            if !(mean.is_finite() && std.is_finite() && std > 0.0) {
                return Err(format!(
                    "draw normal mean = {mean}, std = {std}: must be finite with std > 0"
                ));
            }
            let lo = min.unwrap_or(f64::NEG_INFINITY);
            let hi = max.unwrap_or(f64::INFINITY);
            if min.is_some_and(|v| !v.is_finite())
                || max.is_some_and(|v| !v.is_finite())
                || lo >= hi
            {
                return Err(format!(
                    "draw normal min = {lo}, max = {hi}: must be finite with min < max"
                ));
            }
            let mass = rng::normal_cdf((hi - mean) / std) - rng::normal_cdf((lo - mean) / std);
            if mass < 1e-3 {
                return Err(format!(
                    "draw normal window [{lo}, {hi}] holds {mass:.2e} of N({mean}, {std}²): below 1e-3, move the window towards the mean"
                ));
            }
        }
    }
    Ok(())
}

/// The two ends of an axis used by the checks: first and last grid value, or the draw's range
/// (uniform and log-uniform: low and high; normal: min and max, or mean ∓ 4 std without them).
fn ends(a: &Axis) -> [toml::Value; 2] {
    match &a.kind {
        AxisKind::Grid { values, .. } => [values[0].clone(), values[values.len() - 1].clone()],
        AxisKind::Draw(d) => {
            let (lo, hi) = match *d {
                DrawSpec::Uniform { low, high } | DrawSpec::LogUniform { low, high } => (low, high),
                DrawSpec::Normal {
                    mean,
                    std,
                    min,
                    max,
                } => (
                    min.unwrap_or(mean - 4.0 * std),
                    max.unwrap_or(mean + 4.0 * std),
                ),
            };
            [toml::Value::Float(lo), toml::Value::Float(hi)]
        }
    }
}

/// `a.b[2].c` → [a, b, 2, c].
pub fn parse_path(field: &str) -> std::result::Result<Vec<Seg>, String> {
    let bad = || {
        format!("field '{field}': not a dotted path (give e.g. \"plant.stiffness_scale\", \"controller\" or \"reference[0].amplitude_deg\")")
    };
    let mut out = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad());
        }
        out.push(Seg::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(bad)?;
            if !rest.starts_with('[') {
                return Err(bad());
            }
            let i: usize = rest[1..close].parse().map_err(|_| bad())?;
            out.push(Seg::Index(i));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

/// Sets `v` at `path` in `table`: missing tables on the way are created, arrays are indexed
/// (the index must exist), the last step is replaced.
pub fn set_path(
    table: &mut toml::Table,
    path: &[Seg],
    v: toml::Value,
) -> std::result::Result<(), String> {
    let Some((Seg::Key(first), rest)) = path.split_first() else {
        return Err("a field path starts with a key".into());
    };
    if rest.is_empty() {
        table.insert(first.clone(), v);
        return Ok(());
    }
    let next = table
        .entry(first.clone())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_in(next, first, rest, v)
}

fn set_in(
    node: &mut toml::Value,
    at: &str,
    path: &[Seg],
    v: toml::Value,
) -> std::result::Result<(), String> {
    let (seg, rest) = path
        .split_first()
        .expect("set_in is called with a non-empty path");
    let child = match (seg, node) {
        (Seg::Key(k), toml::Value::Table(t)) => {
            if rest.is_empty() {
                t.insert(k.clone(), v);
                return Ok(());
            }
            t.entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        }
        (Seg::Index(i), toml::Value::Array(a)) => {
            let n = a.len();
            let slot = a.get_mut(*i).ok_or_else(|| {
                format!("{at}[{i}]: the base scenario's {at} has {n} entries (indices 0..{n})")
            })?;
            if rest.is_empty() {
                *slot = v;
                return Ok(());
            }
            slot
        }
        (Seg::Key(k), other) => {
            return Err(format!(
                "{at}.{k}: the base scenario's {at} is a {}, not a table{}",
                other.type_str(),
                if other.is_array() {
                    &"; index it, e.g. [0]" as &str
                } else {
                    ""
                }
            ))
        }
        (Seg::Index(i), other) => {
            return Err(format!(
                "{at}[{i}]: the base scenario's {at} is a {}, not an array",
                other.type_str()
            ))
        }
    };
    let here = match seg {
        Seg::Key(k) => format!("{at}.{k}"),
        Seg::Index(i) => format!("{at}[{i}]"),
    };
    set_in(child, &here, rest, v)
}

/// Merges `over` into `base`: tables merge key by key, any other value replaces.
pub fn merge_table(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_table(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The base scenario of a sweep: its TOML with `[set]` merged in, where it came from.
#[derive(Clone, Debug)]
pub struct Base {
    pub table: toml::Table,
    /// The file as given in the sweep (`base = ...`) resolved against the sweep's folder.
    pub source: String,
    pub dir: PathBuf,
    /// The scenario's name (its `name`, else its file stem).
    pub name: String,
    /// The arm descriptions the cases share (each URDF parsed once per sweep).
    pub arms: std::sync::Arc<crate::scenario::ArmCache>,
}

impl Base {
    /// Reads `base` (relative to `sweep_dir`) and merges `set` into it. The file may also be
    /// one of the scenarios embedded in the binary.
    pub fn load(
        base: &str,
        set: &toml::Table,
        sweep_dir: &Path,
        sweep_source: &str,
    ) -> Result<Base> {
        let p = sweep_dir.join(base);
        let (text, source) = match std::fs::read_to_string(&p) {
            Ok(t) => (t, p.display().to_string()),
            Err(e) => match crate::embedded::text(&p) {
                Some(t) => (t.to_string(), p.display().to_string()),
                None => {
                    return Err(Error::scenario(
                        sweep_source,
                        "base",
                        format!("'{base}': cannot read {} ({e}); give a scenario file relative to the sweep file", p.display()),
                    ))
                }
            },
        };
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|e| toml_error(&text, &source, &e))?;
        merge_table(&mut table, set);
        let name = match table.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            _ => crate::text::file_stem(&p),
        };
        Ok(Base {
            table,
            source,
            dir: p.parent().map(Path::to_path_buf).unwrap_or_default(),
            name,
            arms: Default::default(),
        })
    }

    /// The base with `values` set at the axes' paths.
    pub fn with(
        &self,
        axes: &[Axis],
        values: &[toml::Value],
    ) -> std::result::Result<toml::Table, (usize, String)> {
        let mut t = self.table.clone();
        for (i, (a, v)) in axes.iter().zip(values).enumerate() {
            set_path(&mut t, &a.path, v.clone()).map_err(|e| (i, e))?;
        }
        Ok(t)
    }

    /// A case's scenario: `table` parsed by the scenario's strict schema, named as the base,
    /// resolved. `what` names the case in errors (`case 12`).
    pub fn scenario(&self, table: toml::Table, what: &str) -> Result<Scenario> {
        let source = format!("{} ({what})", self.source);
        let mut spec = ScenarioSpec::deserialize(toml::Value::Table(table).into_deserializer())
            .map_err(|e| Error::scenario(&source, "file", e.message().trim().to_string()))?;
        if spec.name.is_empty() {
            spec.name = self.name.clone();
        }
        Scenario::resolve_sharing(spec, &source, &self.dir, self.arms.clone())
    }
}

/// The ticks of a case from its TOML: timing.duration_s / timing.period_s (their defaults when
/// absent), rounded; 0 when they are not positive numbers (the case will fail to resolve).
pub fn ticks_of(table: &toml::Table) -> u64 {
    let d = TimingSpec::default();
    let timing = table.get("timing").and_then(|t| t.as_table());
    let get = |k: &str, default: f64| {
        timing
            .and_then(|t| t.get(k))
            .and_then(number)
            .unwrap_or(default)
    };
    let (dur, per) = (get("duration_s", d.duration_s), get("period_s", d.period_s));
    if dur > 0.0 && per > 0.0 && (dur / per).is_finite() {
        (dur / per).round() as u64
    } else {
        0
    }
}

/// What a checked scenario is, for its error message.
enum Check {
    Base,
    /// Axis i at the value labelled so.
    Value(usize, String),
    /// Every axis at one of its ends, described.
    Corner(String),
}

/// The scenarios resolved before any case runs: the base, each axis at each of its grid
/// values (or its draw's two ends) with the other axes at the base's values, and the corners
/// (every combination of the axes' two ends, up to 8 axes; beyond, all-first and all-last).
/// Resolved in parallel; the first refusal in that order is the error.
pub fn check_scenarios(base: &Base, layout: &Layout, source: &str) -> Result<Vec<Scenario>> {
    use rayon::prelude::*;
    let axes = &layout.axes;
    let mut jobs: Vec<(toml::Table, Check)> = vec![(base.table.clone(), Check::Base)];
    for (i, a) in axes.iter().enumerate() {
        let values: Vec<toml::Value> = match &a.kind {
            AxisKind::Grid { values, .. } => values.clone(),
            AxisKind::Draw(_) => ends(a).to_vec(),
        };
        for v in values {
            let mut t = base.table.clone();
            set_path(&mut t, &a.path, v.clone())
                .map_err(|e| Error::scenario(source, &a.name(i), e))?;
            jobs.push((t, Check::Value(i, default_label(&v))));
        }
    }
    if axes.len() > 1 {
        let combos: Vec<u64> = if axes.len() <= 8 {
            (0..1u64 << axes.len()).collect()
        } else {
            vec![0, (1u64 << axes.len()) - 1]
        };
        let e: Vec<[toml::Value; 2]> = axes.iter().map(ends).collect();
        for c in combos {
            let vals: Vec<toml::Value> = (0..axes.len())
                .map(|i| e[i][((c >> i) & 1) as usize].clone())
                .collect();
            let t = base
                .with(axes, &vals)
                .map_err(|(i, m)| Error::scenario(source, &axes[i].name(i), m))?;
            let desc: Vec<String> = axes
                .iter()
                .zip(&vals)
                .map(|(a, v)| format!("{} = {}", a.field, default_label(v)))
                .collect();
            jobs.push((t, Check::Corner(desc.join(", "))));
        }
    }
    jobs.into_par_iter()
        .map(|(t, what)| {
            let desc = match &what {
                Check::Base => "the base with [set]".to_string(),
                Check::Value(i, label) => format!("{} = {label}", axes[*i].field),
                Check::Corner(d) => d.clone(),
            };
            base.scenario(t, &desc).map_err(|e| match what {
                Check::Base => Error::scenario(source, "base", e.to_string()),
                Check::Value(i, label) => Error::scenario(
                    source,
                    &axes[i].name(i),
                    format!("value {label} refused by the scenario: {e}; fix the value (or the base)"),
                ),
                Check::Corner(d) => Error::scenario(
                    source,
                    "axis",
                    format!("the corner {d} is refused by the scenario: {e}; narrow the axes so that every combination is valid"),
                ),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(t: &str) -> toml::Table {
        toml::from_str(t).unwrap()
    }

    /// Paths set values in nested tables (creating missing ones) and array entries; a path
    /// through a scalar or past an array's end is refused with the path in the message.
    #[test]
    fn set_path_in_tables_and_arrays() {
        let mut t = table("[plant]\ninitial_state_deg = [1.0, 2.0]\n[[reference]]\nx = 1\n");
        let p = |f: &str| parse_path(f).unwrap();
        set_path(&mut t, &p("plant.disturbance.amplitude"), 0.5.into()).unwrap();
        set_path(&mut t, &p("plant.initial_state_deg[1]"), 3.0.into()).unwrap();
        set_path(&mut t, &p("reference[0].x"), 2.into()).unwrap();
        let want = table(
            "[plant]\ninitial_state_deg = [1.0, 3.0]\n[plant.disturbance]\namplitude = 0.5\n[[reference]]\nx = 2\n",
        );
        assert_eq!(t, want);
        let e = set_path(&mut t, &p("plant.initial_state_deg[2]"), 0.into()).unwrap_err();
        assert!(
            e.contains("plant.initial_state_deg[2]") && e.contains("2 entries"),
            "{e}"
        );
        let e = set_path(&mut t, &p("reference.x"), 0.into()).unwrap_err();
        assert!(e.contains("reference.x") && e.contains("array"), "{e}");
        assert!(parse_path("a..b").is_err() && parse_path("a[x]").is_err());
    }

    /// A linear range has equal steps with both ends exact; values of a table are labelled by
    /// their scalar fields.
    #[test]
    fn ranges_and_labels() {
        let r = RangeSpec {
            from: 0.8,
            to: 1.2,
            steps: 5,
            scale: Scale::Linear,
        };
        let v: Vec<f64> = range_values(&r)
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        assert_eq!(v, vec![0.8, 0.9, 1.0, 1.1, 1.2]);
        let t: toml::Value = toml::Value::Table(table(
            "kind = \"classical_ismc\"\nswitching = \"boundary_layer\"\n",
        ));
        assert_eq!(default_label(&t), "classical_ismc-boundary_layer");
        assert_eq!(default_label(&toml::Value::Float(1e-5)), "1e-5");
    }
}
