//! Comparison sets: the TOML file that lists scenarios and controllers, resolved into scenarios
//! and labelled controllers (the embedded default, a file from disk, or other scenarios with
//! the same controllers).

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::embedded;
use crate::error::{Error, Result};
pub use crate::scenario::UserLaw;
use crate::scenario::{ArmCache, ControllerSpec, Scenario};

pub use crate::embedded::{DEFAULT_SET, DEFAULT_SET_SOURCE};

/// A comparison set file (module doc of [`super`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSetSpec {
    /// Free text shown at the top of the report. Default: empty.
    #[serde(default)]
    pub description: String,
    /// Scenario files, relative to the set file's folder.
    pub scenarios: Vec<String>,
    /// Controllers, each as a scenario's `[controller]` table (`kind` + its fields), with an
    /// optional `label` for its rows and curves (default: the controller's name).
    pub controllers: Vec<ControllerTable>,
}

/// One `[[controllers]]` table: an optional `label` and the `[controller]` fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerTable {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    #[serde(flatten)]
    pub fields: toml::Table,
}

impl ControllerTable {
    /// The label and the controller spec of entry `i` of `source`.
    fn parse(self, i: usize, source: &str) -> Result<(Option<String>, ControllerSpec)> {
        use serde::de::IntoDeserializer;
        let spec = ControllerSpec::deserialize(toml::Value::Table(self.fields).into_deserializer())
            .map_err(|e| {
                Error::scenario(
                    source,
                    &format!("controllers[{i}]"),
                    e.message().trim().to_string(),
                )
            })?;
        if let Some(l) = &self.label {
            if l.is_empty() || l.contains(['/', '\\']) {
                return Err(Error::scenario(
                    source,
                    &format!("controllers[{i}].label"),
                    format!(
                        "'{l}': a label names output folders: give a non-empty name without '/'"
                    ),
                ));
            }
        }
        Ok((self.label, spec))
    }
}

/// One controller of a set, with the label its rows and curves carry (the controller's name,
/// suffixed `-2`, `-3`, … when a set holds the same kind twice).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerEntry {
    pub label: String,
    /// A built-in law's `[controller]` table, or `None` for a user's law (`user`).
    pub spec: Option<ControllerSpec>,
    /// A user's law ([`CompareSet::with_user_law`]).
    pub user: Option<UserLaw>,
}

/// A resolved comparison set.
pub struct CompareSet {
    /// Where it came from, for messages and the report.
    pub source: String,
    pub description: String,
    pub scenarios: Vec<Scenario>,
    pub controllers: Vec<ControllerEntry>,
}

/// A set file's TOML error as `<source>: line <n>: <message>`.
fn toml_error(text: &str, source: &str, e: toml::de::Error) -> Error {
    let field =
        crate::text::toml_error_line(text, &e).map_or("file".to_string(), |l| format!("line {l}"));
    Error::scenario(source, &field, e.message().trim().to_string())
}

/// Whether `path` is a comparison set file rather than a scenario: a TOML file with a top-level
/// `controllers` array (a scenario has a `[controller]` table instead). Unreadable or
/// unparsable files are not sets (the scenario reader then reports them).
pub fn is_set_file(path: &Path) -> bool {
    path.is_file()
        && std::fs::read_to_string(path)
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .is_some_and(|t| t.get("controllers").is_some_and(|c| c.is_array()))
}

fn parse_controllers(
    tables: Vec<ControllerTable>,
    source: &str,
) -> Result<Vec<(Option<String>, ControllerSpec)>> {
    tables
        .into_iter()
        .enumerate()
        .map(|(i, t)| t.parse(i, source))
        .collect()
}

impl CompareSet {
    /// The embedded default set (`scenarios/compare/compare_paper.toml`).
    pub fn embedded() -> Result<Self> {
        Self::embedded_in(&Arc::default())
    }

    /// [`CompareSet::embedded`], its scenarios resolved as the group `arms`.
    pub fn embedded_in(arms: &Arc<ArmCache>) -> Result<Self> {
        let spec: CompareSetSpec = toml::from_str(DEFAULT_SET)
            .map_err(|e| toml_error(DEFAULT_SET, DEFAULT_SET_SOURCE, e))?;
        let mut scenarios = Vec::new();
        for (i, path) in spec.scenarios.iter().enumerate() {
            let name = Path::new("scenarios/compare").join(path);
            let text = embedded::text(&name).ok_or_else(|| {
                Error::scenario(
                    DEFAULT_SET_SOURCE,
                    &format!("scenarios[{i}]"),
                    format!(
                        "'{path}' is not embedded in the binary (add it to embedded::SCENARIOS)"
                    ),
                )
            })?;
            scenarios.push(Scenario::from_embedded_in(
                &name.display().to_string(),
                text,
                arms,
            )?);
        }
        let controllers = parse_controllers(spec.controllers, DEFAULT_SET_SOURCE)?;
        Self::build(
            DEFAULT_SET_SOURCE.to_string(),
            spec.description,
            controllers,
            scenarios,
        )
    }

    /// A set file from disk; its scenario paths are relative to its folder. Its scenarios
    /// form one group: a URDF that several of them name is parsed once.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_file_in(path, &Arc::default())
    }

    /// [`CompareSet::from_file`], its scenarios resolved as the group `arms`.
    pub fn from_file_in(path: &Path, arms: &Arc<ArmCache>) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let source = path.display().to_string();
        let spec: CompareSetSpec =
            toml::from_str(&text).map_err(|e| toml_error(&text, &source, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut scenarios = Vec::new();
        for (i, p) in spec.scenarios.iter().enumerate() {
            let f = dir.join(p);
            if !f.is_file() {
                return Err(Error::scenario(
                    &source,
                    &format!("scenarios[{i}]"),
                    format!(
                        "'{p}' not found (looked at {}); paths are relative to the set file",
                        f.display()
                    ),
                ));
            }
            scenarios.push(Scenario::from_file_in(&f, arms)?);
        }
        let controllers = parse_controllers(spec.controllers, &source)?;
        Self::build(source, spec.description, controllers, scenarios)
    }

    /// The same controllers on other scenarios (`flexarm compare FILES…`).
    pub fn with_scenarios(self, scenarios: Vec<Scenario>) -> Result<Self> {
        let (specs, users): (Vec<_>, Vec<_>) =
            self.controllers.into_iter().partition(|c| c.spec.is_some());
        let specs = specs
            .into_iter()
            .map(|c| (Some(c.label), c.spec.expect("partitioned")))
            .collect();
        let mut set = Self::build(self.source, self.description, specs, scenarios)?;
        set.controllers.extend(users);
        Ok(set)
    }

    /// A set of the built-in laws `specs` (labelled by their names unless given) on
    /// `scenarios`, named `source` in messages; user laws join with
    /// [`CompareSet::with_user_law`].
    pub fn new(
        source: &str,
        specs: Vec<(Option<String>, ControllerSpec)>,
        scenarios: Vec<Scenario>,
    ) -> Result<Self> {
        Self::build(source.to_string(), String::new(), specs, scenarios)
    }

    /// The set with the user's law `law` added under `label` (built once on the first
    /// scenario to check it: stage count, coupling). Its runs carry the label in the report
    /// beside the built-in laws.
    pub fn with_user_law(mut self, label: &str, law: UserLaw) -> Result<Self> {
        if label.is_empty() || label.contains(['/', '\\']) || label.starts_with('.') {
            return Err(Error::Usage(format!(
                "controller label '{label}': must be a non-empty name without '/' (it names the runs' folders)"
            )));
        }
        if self.controllers.iter().any(|c| c.label == label) {
            return Err(Error::Usage(format!(
                "controller label '{label}' is taken in {}; give another",
                self.source
            )));
        }
        let sc = &self.scenarios[0];
        let c = (law.0)(sc)?;
        if c.n_stages() != sc.n_stages() {
            return Err(Error::Usage(format!(
                "controller '{label}' is built for {} stage(s), scenario '{}' has {}",
                c.n_stages(),
                sc.spec.name,
                sc.n_stages()
            )));
        }
        self.controllers.push(ControllerEntry {
            label: label.to_string(),
            spec: None,
            user: Some(law),
        });
        Ok(self)
    }

    fn build(
        source: String,
        description: String,
        specs: Vec<(Option<String>, ControllerSpec)>,
        scenarios: Vec<Scenario>,
    ) -> Result<Self> {
        if scenarios.is_empty() {
            return Err(Error::scenario(
                &source,
                "scenarios",
                "empty: list at least one scenario file",
            ));
        }
        if specs.is_empty() {
            return Err(Error::scenario(
                &source,
                "controllers",
                "empty: add at least one [[controllers]] table",
            ));
        }
        let mut names = std::collections::HashSet::new();
        for s in &scenarios {
            if !names.insert(s.spec.name.clone()) {
                return Err(Error::Usage(format!(
                    "two scenarios share the name '{}' and would write the same folder; rename one",
                    s.spec.name
                )));
            }
        }
        let mut controllers: Vec<ControllerEntry> = Vec::new();
        for (i, (given, c)) in specs.into_iter().enumerate() {
            // Build once on the first scenario, to validate it and learn its name.
            let field = format!("controllers[{i}]");
            let sc = scenarios[0]
                .modified(|s| s.controller = c.clone())
                .map_err(|e| Error::scenario(&source, &field, e.to_string()))?;
            let name = sc
                .controller()
                .map_err(|e| Error::scenario(&source, &field, e.to_string()))?
                .name()
                .to_string();
            let base = given.unwrap_or(name);
            let mut label = base.clone();
            let mut k = 2;
            while controllers.iter().any(|e| e.label == label) {
                label = format!("{base}-{k}");
                k += 1;
            }
            controllers.push(ControllerEntry {
                label,
                spec: Some(c),
                user: None,
            });
        }
        Ok(CompareSet {
            source,
            description,
            scenarios,
            controllers,
        })
    }
}
