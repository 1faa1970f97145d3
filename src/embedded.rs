//! Every file compiled into the binary, in one table, so that `flexarm`, `flexarm compare` and
//! `flexarm validate` run from any folder: the default and validation scenarios, the default
//! comparison set, and the URDFs they name. Each entry is keyed by its path under the project
//! root; the `embed!` macro takes each path once, so an entry's text is that file's by
//! construction. This module holds data only: parsing is the scenario layer's
//! (`Scenario::from_embedded`).

use std::path::{Component, Path, PathBuf};

/// `(path, include_str!(path))` for each path under the project root, written once.
macro_rules! embed {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/", $path)))),*]
    };
}

/// (path under the project root, text) of every embedded scenario file.
pub const SCENARIOS: &[(&str, &str)] = embed![
    "scenarios/paper_sine.toml",
    "scenarios/paper_sine_ks0.8.toml",
    "scenarios/paper_sine_ks1.2.toml",
    "scenarios/paper_square.toml",
    "scenarios/paper_square_ks0.8.toml",
    "scenarios/paper_square_ks1.2.toml",
    "scenarios/openloop_sine.toml",
    "scenarios/openloop_sine_tl.toml",
    "scenarios/nlink/openloop_2dsfl.toml",
    "scenarios/nlink/openloop_chain4_vertical.toml",
    // The baselines', the as-printed, the hardware and the N-stage scenarios, for
    // `Scenario::builtin` (and Python's `flexarm.Scenario.builtin`), which run away from the
    // project folder.
    "scenarios/paper_sine_raw.toml",
    "scenarios/paper_square_raw.toml",
    "scenarios/paper_sine_raw_stiff.toml",
    "scenarios/paper_square_raw_stiff.toml",
    "scenarios/lqr_sine.toml",
    "scenarios/lqr_square.toml",
    "scenarios/pole_placement_sine.toml",
    "scenarios/pole_placement_square.toml",
    "scenarios/pid_sine.toml",
    "scenarios/pid_square.toml",
    "scenarios/ismc_sign_sine.toml",
    "scenarios/ismc_sign_square.toml",
    "scenarios/ismc_boundary_layer_sine.toml",
    "scenarios/ismc_boundary_layer_square.toml",
    "scenarios/super_twisting_sine.toml",
    "scenarios/super_twisting_square.toml",
    "scenarios/hardware/ideal_1khz_sine.toml",
    "scenarios/hardware/rig_1khz_sine.toml",
    "scenarios/hardware/rig_1khz_sine_delay.toml",
    "scenarios/hardware/rig_1khz_sine_smd.toml",
    "scenarios/nlink/pluck_2dsfl.toml",
    "scenarios/nlink/track_sine_2dsfl.toml",
    "scenarios/nlink/track_square_2dsfl.toml",
    "scenarios/nlink/track_sine_chain4_vertical.toml",
    // The Gymnasium tasks' scenarios (`flexarm::task`, docs/TASKS.md).
    "scenarios/tasks/srv02_sine.toml",
    "scenarios/tasks/srv02_square.toml",
    "scenarios/tasks/srv02_rig_sine.toml",
    "scenarios/tasks/2dsfl_sine.toml",
    "scenarios/tasks/chain4_vertical_sine.toml",
];

/// The task registry (`flexarm::task`) and the published benchmark suites
/// (`flexarm::leaderboard`), by path.
pub const TASK_FILES: &[(&str, &str)] = embed![
    "scenarios/tasks/tasks.toml",
    "scenarios/suites/paper-v1.toml",
    "scenarios/suites/paper-v1.reference.csv",
    "scenarios/suites/rig-v1.toml",
    "scenarios/suites/rig-v1.reference.csv",
    "scenarios/suites/nlink-v1.toml",
    "scenarios/suites/nlink-v1.reference.csv",
    "scenarios/suites/robustness-v1.toml",
    "scenarios/suites/robustness-v1.reference.csv",
];

/// The SRV02 + rotary flexible joint URDF (the built-in arm, `plant.urdf = "builtin"`) and the
/// name it is reported under in errors and resolved scenarios.
pub const SRV02_URDF_NAME: &str = "urdf/srv02_rotflex.urdf";
/// The text of [`SRV02_URDF_NAME`].
pub const SRV02_URDF: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/urdf/srv02_rotflex.urdf"
));

/// (path under the project root, text) of every embedded URDF besides the built-in SRV02
/// ([`SRV02_URDF`]): the arms the embedded scenarios name.
pub const URDFS: &[(&str, &str)] = embed!["urdf/quanser_2dsfl.urdf", "urdf/chain4_vertical.urdf"];

/// The default comparison set (`flexarm compare` with no set file) and its path.
pub const DEFAULT_SET_SOURCE: &str = "scenarios/compare/compare_paper.toml";
/// The text of [`DEFAULT_SET_SOURCE`].
pub const DEFAULT_SET: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/compare/compare_paper.toml"
));

/// `path` with its `.` and `..` components folded lexically
/// (`scenarios/compare/../paper_sine.toml` → `scenarios/paper_sine.toml`).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

/// The entry of `table` at `path` (relative to the project root; `..` allowed).
fn lookup(table: &[(&str, &'static str)], path: &Path) -> Option<&'static str> {
    let want = normalize(path);
    table
        .iter()
        .find(|(p, _)| Path::new(p) == want)
        .map(|(_, t)| *t)
}

/// The embedded text of the scenario file at `path` (relative to the project root; `..`
/// allowed), if it is embedded.
pub fn text(path: impl AsRef<Path>) -> Option<&'static str> {
    lookup(SCENARIOS, path.as_ref())
}

/// The embedded text of the URDF at `path` (relative to the project root; `..` allowed), if it
/// is embedded, with the path it is known under.
pub fn urdf(path: impl AsRef<Path>) -> Option<(String, &'static str)> {
    let p = normalize(path.as_ref());
    lookup(URDFS, &p).map(|t| (p.display().to_string(), t))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Paths with `..` find the same file; unknown paths find nothing.
    #[test]
    fn lookup_folds_parent_components() {
        assert_eq!(
            text("scenarios/compare/../paper_sine.toml"),
            text("scenarios/paper_sine.toml")
        );
        assert!(text("scenarios/paper_sine.toml").is_some());
        assert!(text("scenarios/nope.toml").is_none());
        assert!(text("../scenarios/paper_sine.toml").is_none());
        assert_eq!(
            urdf("scenarios/../urdf/quanser_2dsfl.urdf").map(|(p, _)| p),
            Some("urdf/quanser_2dsfl.urdf".to_string())
        );
    }
}
