//! Scenarios: plain data (TOML) that is parsed strictly, resolved into runtime objects, saved
//! next to its results with every default filled in, and run.
//!
//! Units: SI everywhere except the fields whose names end in `_deg` (degrees, deg/s), which are
//! converted here, at the edge. Every field and its default is documented on its struct
//! ([`spec`]); a file may omit any field that has a default. Unknown fields are errors.
//!
//! The jobs are split by file: [`spec`] (the schema), [`resolve`] (checking a spec and building
//! the runtime objects), [`factory`] (plants and controllers from a resolved scenario),
//! [`files`] (embedded scenarios, file discovery, TOML error locations), and this module (the
//! resolved [`Scenario`], its re-targeting to another plant, and running it).

mod arms;
mod check;
pub mod factory;
pub mod files;
pub mod physics;
mod resolve;
pub mod spec;

use std::path::{Path, PathBuf};

pub use arms::ArmCache;
pub use files::{collect_files, toml_error, DEFAULT_SCENARIOS};

use crate::text::file_stem;
pub use spec::*;

use crate::error::{Error, Result};
use crate::model::{ArmDescription, Disturbance};
use crate::reference::Reference;
use crate::sim::{RunOutput, SimConfig};

/// The command line's `--max-steps`: when set, every scenario resolved afterwards takes it as
/// its `timing.max_steps` (recorded in its resolved scenario.toml).
static MAX_STEPS_OVERRIDE: std::sync::OnceLock<f64> = std::sync::OnceLock::new();

/// Sets, for the rest of the process, the `timing.max_steps` of every scenario resolved from
/// now on (`flexarm --max-steps`). `n` must be a finite number ≥ 1; a second call is refused.
pub fn override_max_steps(n: f64) -> Result<()> {
    if !(n.is_finite() && n >= 1.0) {
        return Err(Error::Usage(format!(
            "--max-steps {n}: must be a finite number ≥ 1 (integration steps per run)"
        )));
    }
    MAX_STEPS_OVERRIDE
        .set(n)
        .map_err(|_| Error::Usage("--max-steps: given twice".into()))
}

/// The command line's `--strict`: the options every scenario resolved afterwards loads its
/// `plant.urdf` with (default: a geometry mismatch warns).
static URDF_OPTIONS: std::sync::OnceLock<crate::model::urdf::UrdfOptions> =
    std::sync::OnceLock::new();

/// Sets, for the rest of the process, the [`UrdfOptions`](crate::model::urdf::UrdfOptions)
/// every scenario resolved from now on loads its URDF with (`flexarm --strict`). A second call
/// is ignored.
pub fn set_urdf_options(opts: crate::model::urdf::UrdfOptions) {
    let _ = URDF_OPTIONS.set(opts);
}

/// The options set by [`set_urdf_options`], or the defaults.
fn urdf_options() -> crate::model::urdf::UrdfOptions {
    URDF_OPTIONS.get().copied().unwrap_or_default()
}

/// A scenario ready to run: its spec (every default filled) and the objects built from it.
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
    pub arm: std::sync::Arc<ArmDescription>,
    /// The descriptions this scenario's group has loaded ([`Scenario::modified`] and
    /// [`Scenario::with_plant`] reuse them).
    arms: std::sync::Arc<ArmCache>,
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
    /// Reads and resolves a scenario file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str(&text, &path.display().to_string(), &dir, &file_stem(path))
    }

    /// The default scenarios ([`DEFAULT_SCENARIOS`]), from the copies embedded in the binary.
    pub fn embedded() -> Vec<Scenario> {
        DEFAULT_SCENARIOS
            .iter()
            .map(|path| {
                let text = crate::embedded::text(path).expect("the default scenarios are embedded");
                Self::from_embedded(path, text).expect("embedded scenarios are valid (tested)")
            })
            .collect()
    }

    /// Parses and resolves embedded scenario `text` (`crate::embedded`) as the file `source`
    /// (the name errors and the resolved copy carry): relative paths in it resolve against the
    /// folder of `source` (a `plant.urdf` that is not on disk there falls back to the embedded
    /// URDFs), and its default name is the stem of `source`.
    pub fn from_embedded(source: &str, text: &str) -> Result<Self> {
        let dir = Path::new(source).parent().unwrap_or(Path::new("scenarios"));
        Self::from_str(text, source, dir, &file_stem(source))
    }

    /// Parses and resolves scenario text. `source` names it in errors, `dir` resolves relative
    /// paths, `stem` is the default name.
    pub fn from_str(text: &str, source: &str, dir: &Path, stem: &str) -> Result<Self> {
        let mut spec: ScenarioSpec =
            toml::from_str(text).map_err(|e| toml_error(text, source, &e))?;
        if spec.name.is_empty() {
            spec.name = stem.to_string();
        }
        Self::resolve(spec, source, dir)
    }

    /// The same scenario re-resolved with `edit` applied to its spec (e.g. a shorter horizon or
    /// another step for a convergence study).
    /// The file's own plant and the resolution notes are kept.
    pub fn modified(&self, edit: impl FnOnce(&mut ScenarioSpec)) -> Result<Scenario> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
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
