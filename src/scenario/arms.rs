//! Arm descriptions loaded once and shared: a URDF is parsed by the first scenario that names
//! it, and every later scenario of the same group (the cases of a sweep, the runs of a
//! comparison, a scenario re-targeted to another plant) shares the immutable description
//! instead of parsing the file again. A case then pays only for what it changes. The cache
//! also carries the options the group is resolved with ([`ResolveOptions`]: the command
//! line's `--strict` and `--max-steps`), so no option is process-global.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::check::Check;
use super::spec::BUILTIN_URDF;
use crate::error::{Error, Result};
use crate::model::urdf::UrdfOptions;
use crate::model::ArmDescription;

/// How a group of scenarios is resolved. The defaults resolve a file as it is written.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolveOptions {
    /// How each URDF is loaded (`flexarm --strict`: a geometry mismatch is an error instead
    /// of a warning).
    pub urdf: UrdfOptions,
    /// `flexarm --max-steps`: replaces every scenario's `timing.max_steps` (the resolved
    /// scenario.toml records it). `None`: each file's own.
    pub max_steps: Option<f64>,
}

/// The descriptions a group of scenarios has loaded, keyed by the file as `plant.urdf` names
/// it from the scenario's folder (or the built-in SRV02). Shared between threads; the lock is
/// held while a file is parsed, so each file is parsed once even when parallel cases ask for
/// it at the same time. Only successful loads are kept: a missing or bad file is reported by
/// every scenario that names it.
#[derive(Debug, Default)]
pub struct ArmCache {
    loaded: Mutex<Vec<(PathBuf, Loaded)>>,
    options: ResolveOptions,
    /// The user laws a `kind = "user"` controller table may name.
    laws: Vec<(String, UserLaw)>,
}

/// A user's law, built for each run from the run's resolved scenario (its nominal model, stage
/// count, period), so that runs in parallel never share a law's state. A scenario names it
/// with `[controller] kind = "user"`, `name = "…"` once it is registered with the scenario's
/// group ([`ArmCache::with_law`]).
#[derive(Clone)]
pub struct UserLaw(
    pub Arc<dyn Fn(&super::Scenario) -> Result<Box<dyn crate::control::Controller>> + Send + Sync>,
);

impl UserLaw {
    /// The law `make` builds.
    pub fn new(
        make: impl Fn(&super::Scenario) -> Result<Box<dyn crate::control::Controller>>
            + Send
            + Sync
            + 'static,
    ) -> Self {
        UserLaw(Arc::new(make))
    }

    /// A digital law ([`crate::control::DigitalController`]) built per run by `make`.
    pub fn digital<D: crate::control::DigitalController + 'static>(
        make: impl Fn(&super::Scenario) -> Result<D> + Send + Sync + 'static,
    ) -> Self {
        Self::new(move |sc| Ok(Box::new(crate::control::Digital::new(make(sc)?))))
    }
}

impl std::fmt::Debug for UserLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("UserLaw(..)")
    }
}

impl PartialEq for UserLaw {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// One loaded description and the value `plant.urdf` resolves to (made absolute, so that the
/// saved scenario.toml runs from anywhere).
#[derive(Clone, Debug)]
struct Loaded {
    arm: Arc<ArmDescription>,
    urdf: String,
}

impl ArmCache {
    /// An empty cache whose scenarios are resolved with `options`; `max_steps` must be a
    /// finite number ≥ 1.
    pub fn new(options: ResolveOptions) -> Result<Self> {
        if let Some(n) = options.max_steps {
            if !(n.is_finite() && n >= 1.0) {
                return Err(Error::Usage(format!(
                    "--max-steps {n}: must be a finite number ≥ 1 (integration steps per run)"
                )));
            }
        }
        Ok(ArmCache {
            loaded: Mutex::default(),
            options,
            laws: Vec::new(),
        })
    }

    /// The cache with the user law `law` registered under `name` (a later registration of
    /// the same name replaces it).
    pub fn with_law(mut self, name: &str, law: UserLaw) -> Self {
        self.laws.retain(|(n, _)| n != name);
        self.laws.push((name.to_string(), law));
        self
    }

    /// The user law registered as `name`.
    pub(crate) fn law(&self, name: &str) -> std::result::Result<&UserLaw, String> {
        self.laws
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, l)| l)
            .ok_or_else(|| {
                let known: Vec<&str> = self.laws.iter().map(|(n, _)| n.as_str()).collect();
                if known.is_empty() {
                    format!("no user law '{name}' is registered: a kind = \"user\" controller runs only from a program that registers it (Rust: ArmCache::with_law; Python: flexarm.sweep(..., laws={{'{name}': controller}}))")
                } else {
                    format!("no user law '{name}' is registered; the registered ones are: {}", known.join(", "))
                }
            })
    }

    /// The options this group is resolved with.
    pub fn options(&self) -> ResolveOptions {
        self.options
    }

    /// The description files loaded so far (the files on disk, not the built-in or embedded
    /// ones), in the order they were first loaded.
    pub fn files(&self) -> Vec<PathBuf> {
        let loaded = self.loaded.lock().unwrap_or_else(|e| e.into_inner());
        loaded
            .iter()
            .map(|(k, _)| k.clone())
            .filter(|k| k.is_file())
            .collect()
    }

    /// The description `urdf` (the `plant.urdf` field: `"builtin"` or a path relative to `dir`)
    /// names, and the value the field resolves to. An embedded scenario run away from the
    /// project finds its arm in the binary (`crate::embedded::URDFS`).
    pub(crate) fn load(
        &self,
        urdf: &str,
        dir: &Path,
        c: &Check,
    ) -> Result<(Arc<ArmDescription>, String)> {
        let key = if urdf == BUILTIN_URDF {
            PathBuf::from(BUILTIN_URDF)
        } else {
            dir.join(urdf)
        };
        let mut loaded = self.loaded.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, l)) = loaded.iter().find(|(k, _)| *k == key) {
            return Ok((l.arm.clone(), l.urdf.clone()));
        }
        let l = Self::parse(urdf, &key, &loaded, &self.options.urdf, c)?;
        loaded.push((key, l.clone()));
        Ok((l.arm, l.urdf))
    }

    /// Loads the description at `p` (`urdf` as the field gives it), or finds it among
    /// `loaded` under another name of the same file (relative in one spec, absolute in a
    /// resolved one).
    fn parse(
        urdf: &str,
        p: &Path,
        loaded: &[(PathBuf, Loaded)],
        opts: &UrdfOptions,
        c: &Check,
    ) -> Result<Loaded> {
        let new = |arm: ArmDescription, urdf: String| Loaded {
            arm: Arc::new(arm),
            urdf,
        };
        if urdf == BUILTIN_URDF {
            return Ok(new(ArmDescription::srv02(), urdf.to_string()));
        }
        if !p.exists() {
            if let Some((name, text)) = crate::embedded::urdf(p) {
                return Ok(new(
                    ArmDescription::from_urdf_str_with(text, &name, opts)?,
                    urdf.to_string(),
                ));
            }
            return Err(c.bad(
                "plant.urdf",
                format!("'{urdf}' not found (looked at {}); give a path relative to the scenario file, or \"builtin\"", p.display()),
            ));
        }
        let Ok(abs) = p.canonicalize() else {
            return Ok(new(
                ArmDescription::from_file_with(p, opts)?,
                urdf.to_string(),
            ));
        };
        let abs = abs.display().to_string();
        if let Some((_, l)) = loaded.iter().find(|(_, l)| l.urdf == abs) {
            return Ok(l.clone());
        }
        Ok(new(ArmDescription::from_file_with(p, opts)?, abs))
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use crate::scenario::{PlantKind, Scenario};

    /// A scenario re-resolved (its resolved spec names the URDF by its absolute path) and the
    /// same scenario on another plant (its file spec names it relative to the file) share the
    /// description the first resolution parsed, instead of parsing the file again; a scenario
    /// resolved on its own parses its own.
    #[test]
    fn scenarios_of_a_group_share_one_description() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios/nlink/track_sine_2dsfl.toml");
        let sc = Scenario::from_file(&p).unwrap();
        let again = sc.modified(|s| s.timing.duration_s = 0.5).unwrap();
        let moved = sc.with_plant(PlantKind::Rapier).unwrap();
        assert!(Arc::ptr_eq(&sc.arm, &again.arm));
        assert!(Arc::ptr_eq(&sc.arm, &moved.arm));
        let apart = Scenario::from_file(&p).unwrap();
        assert!(!Arc::ptr_eq(&sc.arm, &apart.arm));
        assert_eq!(*sc.arm, *apart.arm);
    }

    /// The scenarios of a comparison set form one group: the six 2DSFL scenarios of
    /// `compare_nlink.toml` share one parsed description, the three chain-4 ones another.
    #[test]
    fn a_compare_set_parses_each_urdf_once() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios/compare/compare_nlink.toml");
        let set = crate::compare::CompareSet::from_file(&p).unwrap();
        let mut distinct: Vec<&Arc<crate::model::ArmDescription>> = Vec::new();
        for sc in &set.scenarios {
            if !distinct.iter().any(|a| Arc::ptr_eq(a, &sc.arm)) {
                distinct.push(&sc.arm);
            }
        }
        assert_eq!(set.scenarios.len(), 9);
        assert_eq!(distinct.len(), 2);
    }

    /// The group's options reach every scenario resolved in it: `max_steps` replaces the
    /// file's limit (and a re-resolved scenario keeps it), and a bad value is refused.
    #[test]
    fn the_groups_options_reach_its_scenarios() {
        use super::{ArmCache, ResolveOptions};
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_sine.toml");
        let arms = Arc::new(
            ArmCache::new(ResolveOptions {
                max_steps: Some(3e8),
                ..Default::default()
            })
            .unwrap(),
        );
        let sc = Scenario::from_file_in(&p, &arms).unwrap();
        assert_eq!(sc.spec.timing.max_steps, 3e8);
        let again = sc.modified(|s| s.timing.max_steps = 5.0).unwrap();
        assert_eq!(again.spec.timing.max_steps, 3e8);
        let plain = Scenario::from_file(&p).unwrap();
        assert_ne!(plain.spec.timing.max_steps, 3e8);
        for bad in [0.0, f64::NAN, f64::INFINITY] {
            let o = ResolveOptions {
                max_steps: Some(bad),
                ..Default::default()
            };
            assert!(ArmCache::new(o).is_err(), "{bad}");
        }
    }
}
