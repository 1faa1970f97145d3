//! From a sweep file to its cases: the axes (grid values, ranges, draws), the case numbering,
//! the case's scenario (the base TOML with the axis values set at their paths, parsed by the
//! scenario's own strict parser and resolved), and every check that runs before any case.

use super::rng::{self, SplitMix64};
use super::spec::{AxisSpec, DrawSpec, RangeSpec, Scale, SweepSpec};
use crate::error::{Error, Result};
use crate::scenario::paths::{parse_path, Seg};

/// The most grid points × samples a sweep may have: 1e9 cases cost about 0.3 ms each before
/// any tick (the case built, resolved and written), 3.5 days of one core.
pub const MAX_CASES: u64 = 1_000_000_000;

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
pub(super) fn ends(a: &Axis) -> [toml::Value; 2] {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn table(t: &str) -> toml::Table {
        toml::from_str(t).unwrap()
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
