//! Scenarios: plain data (TOML) that is parsed strictly, resolved into runtime objects, saved
//! next to its results with every default filled in, and run.
//!
//! Units: SI everywhere except the fields whose names end in `_deg` (degrees, deg/s), which are
//! converted here, at the edge. Every field and its default is documented on its struct
//! ([`spec`]); a file may omit any field that has a default. Unknown fields are errors.
//!
//! The jobs are split by file: [`spec`] (the schema), `resolve` (checking a spec and building
//! the runtime objects), [`factory`] (plants and controllers from a resolved scenario),
//! [`files`] (embedded scenarios, file discovery, TOML error locations), and this module (the
//! resolved [`Scenario`], its re-targeting to another plant, and running it).

mod arms;
mod check;
pub mod factory;
pub mod files;
pub mod paths;
pub mod physics;
mod resolve;
pub mod spec;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use arms::{ArmCache, ResolveOptions, UserLaw};
pub use files::{collect_files, toml_error, DEFAULT_SCENARIOS};

use crate::text::file_stem;
pub use spec::*;

use crate::error::{Error, Result};
use crate::model::{ArmDescription, Disturbance};
use crate::reference::Reference;
use crate::sim::{RunOutput, SimConfig};

/// A scenario ready to run: its spec (every default filled) and the objects built from it.
#[derive(Clone)]
pub struct Scenario {
    pub spec: ScenarioSpec,
    /// Where it came from (path or embedded name), for messages.
    pub source: String,
    /// The folder relative paths in the file are resolved against.
    pub dir: PathBuf,
    /// The plant the file itself names (`--plant` may run it on another).
    pub file_plant: PlantKind,
    /// The spec as parsed, before resolution adjusted it (re-targeting starts from it).
    file_spec: ScenarioSpec,
    /// What resolution changed (written as comments into the resolved scenario.toml).
    pub notes: Vec<String>,
    /// The arm as its URDF describes it (the controllers' nominal model), shared with every
    /// scenario of the group that names the same file.
    pub arm: Arc<ArmDescription>,
    /// The descriptions this scenario's group has loaded ([`Scenario::modified`] and
    /// [`Scenario::with_plant`] reuse them).
    arms: Arc<ArmCache>,
    /// The simulated arm: `arm` with the scenario's stiffness scale, payload, tilt and flex
    /// range (`physics::true_arm`).
    pub true_arm: ArmDescription,
    /// Contacts the rapier plant adds (end stops).
    pub physics: physics::Physics,
    /// One reference per stage (xd ≡ 0 where the file gives none).
    pub references: Vec<Reference>,
    /// Whether the file gives a reference (tracking), so that a tip-position error exists.
    pub has_reference: bool,
    /// One disturbance per stage.
    pub disturbances: Vec<Disturbance>,
    pub sim: SimConfig,
    /// The articulated-body model of the true arm (stiffness scaled), shared by the runs of
    /// this scenario: the analytic chain plant's and the tip kinematics' (`None` when neither
    /// is needed: a single-stage arm on the 4-state model).
    pub chain: Option<std::sync::Arc<crate::dynamics::ChainModel>>,
}

impl Scenario {
    /// Reads and resolves a scenario file, as it is written (default [`ResolveOptions`]).
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_file_in(path, &Arc::default())
    }

    /// Reads and resolves a scenario file as one of the group `arms`: with its options, and
    /// sharing the descriptions the group has loaded.
    pub fn from_file_in(path: &Path, arms: &Arc<ArmCache>) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str_in(
            &text,
            &path.display().to_string(),
            &dir,
            &file_stem(path),
            arms,
        )
    }

    /// The default scenarios ([`DEFAULT_SCENARIOS`]), from the copies embedded in the binary.
    pub fn embedded() -> Vec<Scenario> {
        Self::embedded_in(&Arc::default()).expect("embedded scenarios are valid (tested)")
    }

    /// [`Scenario::embedded`] as scenarios of the group `arms` (whose options may refuse them,
    /// e.g. a `--max-steps` too small).
    pub fn embedded_in(arms: &Arc<ArmCache>) -> Result<Vec<Scenario>> {
        DEFAULT_SCENARIOS
            .iter()
            .map(|path| {
                let text = crate::embedded::text(path).expect("the default scenarios are embedded");
                Self::from_embedded_in(path, text, arms)
            })
            .collect()
    }

    /// The built-in scenarios' names: the embedded files' paths under `scenarios/` without
    /// `.toml` (`paper_sine`, `lqr_sine`, `hardware/rig_1khz_sine`, `nlink/track_sine_2dsfl`).
    pub fn builtin_names() -> Vec<String> {
        crate::embedded::SCENARIOS
            .iter()
            .filter_map(|(p, _)| p.strip_prefix("scenarios/")?.strip_suffix(".toml"))
            .map(str::to_string)
            .collect()
    }

    /// The built-in scenario `name` (one of [`Scenario::builtin_names`], or its last part
    /// alone when no other name ends in it), from the copy embedded in the binary, so that it
    /// runs from any folder.
    pub fn builtin(name: &str) -> Result<Self> {
        let names = Self::builtin_names();
        let stem = |n: &String| n.rsplit('/').next() == Some(name);
        let hits: Vec<&String> = match names.iter().find(|n| *n == name) {
            Some(n) => vec![n],
            None => names.iter().filter(|n| stem(n)).collect(),
        };
        let [n] = hits.as_slice() else {
            return Err(Error::Usage(format!(
                "no built-in scenario '{name}'{}; the built-in ones are: {}",
                if hits.is_empty() { "" } else { " (ambiguous)" },
                names.join(", ")
            )));
        };
        let path = format!("scenarios/{n}.toml");
        let text = crate::embedded::text(&path).expect("a listed name is embedded");
        Self::from_embedded(&path, text)
    }

    /// Parses and resolves embedded scenario `text` (`crate::embedded`) as the file `source`
    /// (the name errors and the resolved copy carry): relative paths in it resolve against the
    /// folder of `source` (a `plant.urdf` that is not on disk there falls back to the embedded
    /// URDFs), and its default name is the stem of `source`.
    pub fn from_embedded(source: &str, text: &str) -> Result<Self> {
        Self::from_embedded_in(source, text, &Arc::default())
    }

    /// [`Scenario::from_embedded`] as one of the group `arms`.
    pub fn from_embedded_in(source: &str, text: &str, arms: &Arc<ArmCache>) -> Result<Self> {
        let dir = Path::new(source).parent().unwrap_or(Path::new("scenarios"));
        Self::from_str_in(text, source, dir, &file_stem(source), arms)
    }

    /// Parses and resolves scenario text. `source` names it in errors, `dir` resolves relative
    /// paths, `stem` is the default name.
    pub fn from_str(text: &str, source: &str, dir: &Path, stem: &str) -> Result<Self> {
        Self::from_str_in(text, source, dir, stem, &Arc::default())
    }

    /// [`Scenario::from_str`] as one of the group `arms`.
    pub fn from_str_in(
        text: &str,
        source: &str,
        dir: &Path,
        stem: &str,
        arms: &Arc<ArmCache>,
    ) -> Result<Self> {
        let mut spec: ScenarioSpec =
            toml::from_str(text).map_err(|e| toml_error(text, source, &e))?;
        if spec.name.is_empty() {
            spec.name = stem.to_string();
        }
        Self::resolve_sharing(spec, source, dir, arms.clone())
    }

    /// The same scenario re-resolved with `edit` applied to its spec (e.g. a shorter horizon or
    /// another step for a convergence study).
    /// The file's own plant and the resolution notes are kept.
    pub fn modified(&self, edit: impl FnOnce(&mut ScenarioSpec)) -> Result<Scenario> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
        self.re_resolved(spec)
    }

    /// The same scenario with `value` set at the field path `path`, written as in sweep files
    /// (`timing.period_s`, `plant.initial_state_deg[0]`, `controller.gains.c1`; degrees where
    /// the field's name ends in `_deg`), checked by the same schema and resolver as a file.
    pub fn set(&self, path: &str, value: toml::Value) -> Result<Scenario> {
        use serde::de::IntoDeserializer;
        use serde::Deserialize;
        let segs = paths::parse_path(path)
            .map_err(|e| Error::Usage(format!("field path '{path}': {e}")))?;
        let mut table = toml::Table::try_from(&self.spec).expect("a resolved spec serialises");
        paths::set_path(&mut table, &segs, value)
            .map_err(|e| Error::scenario(&self.source, path, e))?;
        let spec = ScenarioSpec::deserialize(toml::Value::Table(table).into_deserializer())
            .map_err(|e| Error::scenario(&self.source, path, e.message().trim().to_string()))?;
        self.re_resolved(spec)
    }

    /// `spec` resolved as this scenario's successor: same source, folder, group and file plant;
    /// this scenario's resolution notes kept.
    fn re_resolved(&self, spec: ScenarioSpec) -> Result<Scenario> {
        let mut sc = Self::resolve_sharing(spec, &self.source, &self.dir, self.arms.clone())?;
        sc.file_plant = self.file_plant;
        for n in &self.notes {
            if !sc.notes.contains(n) {
                sc.notes.push(n.clone());
            }
        }
        Ok(sc)
    }

    /// The same scenario on plant `kind` (`--plant` of `run` and `compare`): the *file's* spec
    /// with `plant.kind` replaced, resolved again, so that the plant switch means the same
    /// everywhere: a file that leaves `timing.coupling` at its default runs continuous on the
    /// analytic plant and sampled (same period) on rapier, whichever plant the file names.
    pub fn with_plant(&self, kind: PlantKind) -> Result<Scenario> {
        self.with_plant_and(kind, |_| {})
    }

    /// [`Scenario::with_plant`] with `edit` applied to the file's spec first (e.g. the
    /// comparison's `--duration`).
    pub fn with_plant_and(
        &self,
        kind: PlantKind,
        edit: impl FnOnce(&mut ScenarioSpec),
    ) -> Result<Scenario> {
        let mut spec = self.file_spec.clone();
        spec.name = self.spec.name.clone();
        edit(&mut spec);
        spec.plant.kind = kind;
        let mut sc = Self::resolve_sharing(spec, &self.source, &self.dir, self.arms.clone())?;
        sc.file_plant = self.file_plant;
        if kind != self.file_plant {
            sc.notes.push(format!(
                "plant.kind: the file names \"{}\"; run on \"{}\" by the command line",
                self.file_plant.name(),
                kind.name()
            ));
        }
        Ok(sc)
    }

    /// The number of stages N of the arm.
    pub fn n_stages(&self) -> usize {
        self.arm.n_stages()
    }

    /// The reference of a single-stage scenario (stage 1's for a chain).
    pub fn reference(&self) -> &Reference {
        &self.references[0]
    }

    /// The disturbance of a single-stage scenario (stage 1's for a chain).
    pub fn disturbance(&self) -> Disturbance {
        self.disturbances[0]
    }

    /// Name of the plant this scenario runs on.
    pub fn plant_name(&self) -> &'static str {
        self.spec.plant.kind.name()
    }

    /// The suffix of the output folder: `None` on the file's own plant (`<out>/<name>/`), the
    /// plant's name on another one (`<out>/<name>-<plant>/`).
    pub fn output_suffix(&self) -> Option<&'static str> {
        (self.spec.plant.kind != self.file_plant).then(|| self.spec.plant.kind.name())
    }

    /// The output folder's name: `<name>` on the file's own plant, `<name>-<plant>` on another.
    pub fn output_name(&self) -> String {
        match self.output_suffix() {
            Some(p) => format!("{}-{p}", self.spec.name),
            None => self.spec.name.clone(),
        }
    }

    /// The stiff integrator's settings, when `timing.integrator = "stiff"` (resolution has
    /// filled its tolerances).
    pub fn stiff(&self) -> Option<crate::sim::StiffConfig> {
        let t = &self.spec.timing;
        (t.integrator == Integrator::Stiff).then(|| crate::sim::StiffConfig {
            rtol: t.rtol.unwrap_or(STIFF_RTOL),
            atol: t.atol.unwrap_or(STIFF_ATOL),
            max_step: t.max_step_s.unwrap_or(STIFF_MAX_STEP),
        })
    }

    /// The resolved scenario as TOML, every default written out.
    pub fn resolved_toml(&self) -> String {
        let body = toml::to_string(&self.spec).expect("a scenario spec serialises");
        let notes: String = self
            .notes
            .iter()
            .map(|n| format!("# Note: {n}\n"))
            .collect();
        format!(
            "# Resolved from {} by flexarm {}: every default filled in.\n{notes}{body}",
            self.source,
            env!("CARGO_PKG_VERSION")
        )
    }

    /// Runs the scenario; `progress` receives the number of ticks done.
    pub fn run(&self, progress: &mut dyn FnMut(u64)) -> Result<RunOutput> {
        factory::run(self, progress)
    }

    /// Runs the scenario with the law `controller` in place of its `[controller]` table: the
    /// same plant, loop, sensors, saturation and metrics. A law built for another stage count,
    /// or a digital law ([`crate::control::Digital`]) on a continuous-coupled scenario, is
    /// refused.
    pub fn run_with(
        &self,
        controller: &dyn crate::control::Controller,
        progress: &mut dyn FnMut(u64),
    ) -> Result<RunOutput> {
        factory::run_with(self, controller, progress)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every embedded scenario file parses and resolves as itself.
    #[test]
    fn every_embedded_scenario_resolves() {
        for (p, t) in crate::embedded::SCENARIOS {
            Scenario::from_embedded(p, t).unwrap_or_else(|e| panic!("{p}: {e}"));
        }
    }
}
