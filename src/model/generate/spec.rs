//! The arm spec: the TOML schema `flexarm arm SPEC.toml` reads (every field, unit and default
//! in `urdf/README.md`), parsed with the field and line of any error, and the checked stage the
//! writers work from.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::arm::{Drive, STANDARD_GRAVITY};

/// The plane the arm moves in, which fixes the joint axes and the links' direction (see the
/// module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// Axes +z, links along +x, gravity along the axes (no gravity torque).
    #[default]
    Horizontal,
    /// Axes +y, links along −z: the chain hangs straight down at q = 0 (gravity restoring).
    Vertical,
}

impl Plane {
    pub(super) fn name(self) -> &'static str {
        match self {
            Plane::Horizontal => "horizontal",
            Plane::Vertical => "vertical",
        }
    }

    /// Unit joint axis a.
    pub(super) fn axis(self) -> [f64; 3] {
        match self {
            Plane::Horizontal => [0.0, 0.0, 1.0],
            Plane::Vertical => [0.0, 1.0, 0.0],
        }
    }

    /// Unit direction d along which each link extends from its joint axis.
    pub(super) fn along(self) -> [f64; 3] {
        match self {
            Plane::Horizontal => [1.0, 0.0, 0.0],
            Plane::Vertical => [0.0, 0.0, -1.0],
        }
    }

    /// The URDF (ixx, iyy, izz) of a body whose principal moments are `about_axis` (around the
    /// joint axis), `along` (around the link direction d) and `normal` (around a × d).
    pub(super) fn principal(self, about_axis: f64, along: f64, normal: f64) -> [f64; 3] {
        match self {
            Plane::Horizontal => [along, normal, about_axis],
            Plane::Vertical => [normal, about_axis, along],
        }
    }
}

/// An arm spec: what `flexarm arm SPEC.toml` reads. All units SI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// `<robot name>`: letters, digits, `_`, `-`, `.`.
    pub name: String,
    /// Free text written at the top of the URDF (default "").
    #[serde(default)]
    pub description: String,
    /// The plane of motion (default horizontal).
    #[serde(default)]
    pub plane: Plane,
    /// Gravity in the world (= base) frame, m/s² (default [0, 0, −9.81]).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Offset of motor joint 1 from the base frame along the axis, m (default 0).
    #[serde(default)]
    pub base_height: f64,
    /// Write a massless `tip` link at the end of the last link and name it in `<flexarm:tip>`
    /// (default true).
    #[serde(default = "yes")]
    pub tip: bool,
    /// Stage 1 (at the base) … stage N.
    #[serde(rename = "stage")]
    pub stages: Vec<StageSpec>,
}

/// One `[[stage]]` table (or `repeat` identical consecutive stages).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// How many identical consecutive stages this table stands for (default 1).
    #[serde(default = "one")]
    pub repeat: usize,
    /// Distance from this stage's motor axis to the next stage's motor axis (or to the tip for
    /// the last stage) along the link, m, > 0.
    pub length: f64,
    /// Offset of the flex joint from the motor joint along the axis, m (default 0).
    #[serde(default)]
    pub hub_height: f64,
    /// Hub (the motor's output side, COM on the axis): mass, kg, > 0.
    pub hub_mass: f64,
    /// Hub inertia about the motor axis, kg m², > 0 (the rotor is `motor.rotor_inertia`).
    pub hub_inertia: f64,
    /// Hub inertia about the two axes across the motor axis, kg m² (default hub_inertia/2, a
    /// disk; enters no equation of planar motion).
    pub hub_inertia_transverse: Option<f64>,
    /// Link (everything rigid turned by the flex joint, merged): mass, kg, > 0.
    pub link_mass: f64,
    /// Distance of the link's COM from the flex axis along the link, m (default length/2).
    pub link_com: Option<f64>,
    /// Link inertia about its COM around the joint-axis direction, kg m², > 0.
    pub link_inertia: f64,
    /// Link inertia about its COM around the link direction, kg m² (default
    /// link_inertia/1000, a slender link; enters no equation of planar motion).
    pub link_inertia_along: Option<f64>,
    /// Link inertia about its COM around the third axis, kg m² (default link_inertia; enters no
    /// equation of planar motion).
    pub link_inertia_normal: Option<f64>,
    /// Spring stiffness Ks across the flex joint, N m/rad, > 0.
    pub stiffness: f64,
    /// Spring rest angle α0, rad (default 0).
    #[serde(default)]
    pub rest_angle: f64,
    /// Viscous damping of the flex joint, N m s/rad, ≥ 0 (default 0).
    #[serde(default)]
    pub flex_damping: f64,
    /// Viscous friction Beq on the motor joint, N m s/rad, ≥ 0 (default 0).
    #[serde(default)]
    pub motor_damping: f64,
    pub motor: MotorSpec,
    /// A rigid payload fixed to the link (optional).
    pub payload: Option<PayloadSpec>,
    /// This stage's motor stator, fixed to the previous link (or the base) at the motor joint
    /// (optional).
    pub stator: Option<StatorSpec>,
}

/// `[stage.motor]`: the DC motor and gearbox (the `<flexarm:motor>` attributes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// Kt, N m/A, > 0.
    pub torque_constant: f64,
    /// Km, V s/rad, > 0; required for a voltage drive, optional for a current drive.
    pub back_emf_constant: Option<f64>,
    /// Rm, Ω, > 0; required for a voltage drive, optional for a current drive.
    pub armature_resistance: Option<f64>,
    /// ηm, in (0, 1].
    pub motor_efficiency: f64,
    /// ηg, in (0, 1].
    pub gearbox_efficiency: f64,
    /// Kg (the `<transmission>`'s mechanicalReduction), > 0.
    pub gear_ratio: f64,
    /// Jm, kg m², ≥ 0 (default 0): the armature Kg²·Jm on the motor DoF.
    #[serde(default)]
    pub rotor_inertia: f64,
    /// voltage (default) or current.
    #[serde(default = "default_drive")]
    pub drive: Drive,
    /// |Vm| limit, V, > 0 (voltage drive only; default 10).
    pub voltage_limit: Option<f64>,
    /// |I| limit, A, > 0 (current drive only, required there).
    pub current_limit: Option<f64>,
}

/// `[stage.payload]`: a rigid part fixed to the link on its centre line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// kg, > 0.
    pub mass: f64,
    /// Distance from the flex axis along the link, m (default: the stage's length).
    pub position: Option<f64>,
    /// Inertia about its own COM (all three axes, a sphere-like part), kg m², > 0.
    pub inertia: f64,
}

/// `[stage.stator]`: the motor's stator (housing), fixed to the previous link (or the base) on
/// the motor axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatorSpec {
    /// kg, > 0.
    pub mass: f64,
    /// Inertia about the motor axis, kg m², > 0.
    pub inertia: f64,
    /// Inertia about the two axes across the motor axis, kg m² (default inertia/2).
    pub inertia_transverse: Option<f64>,
}

pub(super) fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -STANDARD_GRAVITY]
}
fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}
fn default_drive() -> Drive {
    Drive::Voltage
}

/// Default |u| limit of a voltage drive, V (as the loader).
pub(super) const DEFAULT_VOLTAGE_LIMIT: f64 = 10.0;

/// Upper bound on N: far above any benchmark arm, and it keeps a typo (`repeat = 1000000`) from
/// writing a gigabyte.
pub const MAX_STAGES: usize = 256;

/// A stage with every default filled in, in SI units, checked.
#[derive(Clone)]
pub(super) struct Stage {
    pub(super) length: f64,
    pub(super) hub_height: f64,
    pub(super) hub_mass: f64,
    pub(super) hub_inertia: [f64; 2],
    pub(super) link_mass: f64,
    pub(super) link_com: f64,
    /// About the axis, along, normal.
    pub(super) link_inertia: [f64; 3],
    pub(super) stiffness: f64,
    pub(super) rest_angle: f64,
    pub(super) flex_damping: f64,
    pub(super) motor_damping: f64,
    pub(super) motor: MotorSpec,
    pub(super) payload: Option<(f64, f64, f64)>,
    pub(super) stator: Option<(f64, [f64; 2])>,
}

impl ArmSpec {
    /// Reads a spec file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses spec TOML; `source` names it in errors (which give the field as
    /// `stage[j].field (line n)` and what is allowed).
    pub fn from_toml(text: &str, source: &str) -> Result<Self> {
        let spec: ArmSpec = toml::from_str(text).map_err(|e| {
            let field = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    crate::error::toml_key_at(text, line, &["stage"])
                        .map_or(format!("line {line}"), |k| format!("{k} (line {line})"))
                })
                .unwrap_or_else(|| "file".into());
            Error::scenario(
                source,
                &field,
                format!("{} (every field: urdf/README.md, `flexarm arm --preset srv02 --print-spec` prints an example)", e.message().trim()),
            )
        })?;
        spec.stages_checked(source)?;
        Ok(spec)
    }
}
