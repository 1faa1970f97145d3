//! The base scenario of a sweep and the scenarios of its cases: the base file's TOML with
//! `[set]` merged in, a case's table resolved by the scenario's own parser, and the checks
//! that resolve every axis value and corner before any case runs.

use std::path::{Path, PathBuf};

use serde::de::IntoDeserializer;
use serde::Deserialize;

use super::plan::{default_label, ends, number, Axis, AxisKind, Layout};
use crate::error::{Error, Result};
use crate::scenario::paths::{merge_table, set_path};
use crate::scenario::{toml_error, Scenario, ScenarioSpec, TimingSpec};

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
        arms: std::sync::Arc<crate::scenario::ArmCache>,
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
            arms,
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
                // An unknown field is the axis's `field`, not its value: say which to fix.
                Check::Value(i, _) if e.to_string().contains("unknown field") => Error::scenario(
                    source,
                    &axes[i].name(i),
                    format!(
                        "field '{}' is not a scenario field: {e}; fix the axis's field (scenarios/README.md lists them)",
                        axes[i].field
                    ),
                ),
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
