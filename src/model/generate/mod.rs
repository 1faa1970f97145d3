//! Arm specs → URDF: an N-stage serial flexible-joint arm described as plain data (TOML, one
//! `[[stage]]` table per stage, SI units; every field, unit and default in `urdf/README.md`) is
//! written as a URDF file that [`ArmDescription::from_urdf_str`] loads and that other URDF tools
//! read too (standard elements for everything URDF can say, the rest in the `flexarm:`
//! namespace). Three presets are built in ([`Preset`]): the SRV02 of the paper, Quanser's 2-DOF
//! serial flexible link, and a chain of identical SRV02 stages.
//!
//! Geometry (the same for every stage; `plane` picks the axes):
//! - `horizontal`: every joint axis is +z, each link extends along its frame's +x; gravity (the
//!   default (0, 0, −9.81)) is along the axes and exerts no torque.
//! - `vertical`: every joint axis is +y, each link extends along its frame's −z, so at q = 0 the
//!   chain hangs straight down and gravity is restoring.
//!
//! Motor joint 1 sits `base_height` along the axis from the base frame; motor joint j + 1 sits
//! `length` along link j; each flex joint sits `hub_height` along the axis from its motor joint;
//! the tip (a massless link named `tip` with `<flexarm:tip>`) sits `length` along the last link.

mod presets;

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::arm::{ArmDescription, Drive, STANDARD_GRAVITY};
use super::urdf::FLEXARM_NS;
use crate::error::{Error, Result};

pub use presets::Preset;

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
    fn name(self) -> &'static str {
        match self {
            Plane::Horizontal => "horizontal",
            Plane::Vertical => "vertical",
        }
    }

    /// Unit joint axis a.
    fn axis(self) -> [f64; 3] {
        match self {
            Plane::Horizontal => [0.0, 0.0, 1.0],
            Plane::Vertical => [0.0, 1.0, 0.0],
        }
    }

    /// Unit direction d along which each link extends from its joint axis.
    fn along(self) -> [f64; 3] {
        match self {
            Plane::Horizontal => [1.0, 0.0, 0.0],
            Plane::Vertical => [0.0, 0.0, -1.0],
        }
    }

    /// The URDF (ixx, iyy, izz) of a body whose principal moments are `about_axis` (around the
    /// joint axis), `along` (around the link direction d) and `normal` (around a × d).
    fn principal(self, about_axis: f64, along: f64, normal: f64) -> [f64; 3] {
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

fn default_gravity() -> [f64; 3] {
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
const DEFAULT_VOLTAGE_LIMIT: f64 = 10.0;

/// Upper bound on N: far above any benchmark arm, and it keeps a typo (`repeat = 1000000`) from
/// writing a gigabyte.
pub const MAX_STAGES: usize = 256;

/// A stage with every default filled in, in SI units, checked.
#[derive(Clone)]
struct Stage {
    length: f64,
    hub_height: f64,
    hub_mass: f64,
    hub_inertia: [f64; 2],
    link_mass: f64,
    link_com: f64,
    /// About the axis, along, normal.
    link_inertia: [f64; 3],
    stiffness: f64,
    rest_angle: f64,
    flex_damping: f64,
    motor_damping: f64,
    motor: MotorSpec,
    payload: Option<(f64, f64, f64)>,
    stator: Option<(f64, [f64; 2])>,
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
                    spec_key_at(text, line)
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

    /// The stages with defaults filled in and `repeat` expanded, every value checked.
    fn stages_checked(&self, source: &str) -> Result<Vec<Stage>> {
        let bad = |field: &str, msg: String| Error::scenario(source, field, msg);
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
        {
            return Err(bad(
                "name",
                format!(
                    "'{}': use letters, digits, '_', '-' and '.' only (it becomes <robot name>)",
                    self.name
                ),
            ));
        }
        if self.description.contains("--") {
            return Err(bad(
                "description",
                "must not contain '--' (it is written inside an XML comment); use a single dash"
                    .into(),
            ));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(bad(
                "gravity",
                format!("{:?}: give three finite numbers, m/s²", self.gravity),
            ));
        }
        if !self.base_height.is_finite() {
            return Err(bad(
                "base_height",
                format!("{}: must be finite, m", self.base_height),
            ));
        }
        let n: usize = self.stages.iter().map(|s| s.repeat).sum();
        if self.stages.is_empty() || n == 0 {
            return Err(bad(
                "stage",
                "no stage: add at least one [[stage]] table".into(),
            ));
        }
        if n > MAX_STAGES {
            return Err(bad(
                "stage",
                format!("{n} stages in all: at most {MAX_STAGES}"),
            ));
        }
        let mut out = Vec::with_capacity(n);
        for (i, s) in self.stages.iter().enumerate() {
            let f = |name: &str| format!("stage[{}].{name}", i + 1);
            let num = |name: &str, v: f64, unit: &str, ok: fn(f64) -> bool, rule: &str| {
                if v.is_finite() && ok(v) {
                    Ok(v)
                } else {
                    Err(bad(&f(name), format!("{v} {unit}: must be {rule}")))
                }
            };
            let pos = |v: f64| v > 0.0;
            let nonneg = |v: f64| v >= 0.0;
            let fin = |_: f64| true;
            let eff = |v: f64| v > 0.0 && v <= 1.0;
            if s.repeat == 0 {
                return Err(bad(
                    &f("repeat"),
                    "0: must be ≥ 1 (remove the table for no stage)".into(),
                ));
            }
            let length = num("length", s.length, "m", pos, "> 0")?;
            let hub_inertia = num("hub_inertia", s.hub_inertia, "kg m²", pos, "> 0")?;
            let link_inertia = num("link_inertia", s.link_inertia, "kg m²", pos, "> 0")?;
            let link = [
                link_inertia,
                num(
                    "link_inertia_along",
                    s.link_inertia_along.unwrap_or(link_inertia / 1000.0),
                    "kg m²",
                    pos,
                    "> 0",
                )?,
                num(
                    "link_inertia_normal",
                    s.link_inertia_normal.unwrap_or(link_inertia),
                    "kg m²",
                    pos,
                    "> 0",
                )?,
            ];
            // A rigid body's principal moments obey the triangle inequality (each ≤ the sum of
            // the other two; equality for a flat body).
            let tri = |m: [f64; 3]| {
                (0..3).all(|k| m[k] <= (m[(k + 1) % 3] + m[(k + 2) % 3]) * (1.0 + 1e-12))
            };
            if !tri(link) {
                return Err(bad(
                    &f("link_inertia"),
                    format!("principal moments about axis/along/normal {link:?} kg m²: no rigid body has one moment larger than the sum of the other two; check link_inertia_along and link_inertia_normal"),
                ));
            }
            let hub_t = num(
                "hub_inertia_transverse",
                s.hub_inertia_transverse.unwrap_or(hub_inertia / 2.0),
                "kg m²",
                pos,
                "> 0",
            )?;
            if !tri([hub_inertia, hub_t, hub_t]) {
                return Err(bad(
                    &f("hub_inertia_transverse"),
                    format!("{hub_t} kg m²: must be ≥ hub_inertia/2 = {} (no rigid body has one moment larger than the sum of the other two)", hub_inertia / 2.0),
                ));
            }
            let m = &s.motor;
            let mf = |name: &str| format!("motor.{name}");
            let voltage = m.drive == Drive::Voltage;
            let opt =
                |name: &str, v: Option<f64>, unit: &str, need: bool, why: &str| -> Result<()> {
                    match v {
                        Some(v) => num(&mf(name), v, unit, pos, "> 0").map(|_| ()),
                        None if need => Err(bad(&f(&mf(name)), format!("missing: {why}"))),
                        None => Ok(()),
                    }
                };
            num(
                &mf("torque_constant"),
                m.torque_constant,
                "N m/A",
                pos,
                "> 0",
            )?;
            opt(
                "back_emf_constant",
                m.back_emf_constant,
                "V s/rad",
                voltage,
                "a voltage drive needs Km (V s/rad) for its back-EMF",
            )?;
            opt(
                "armature_resistance",
                m.armature_resistance,
                "Ω",
                voltage,
                "a voltage drive needs Rm (Ω)",
            )?;
            num(
                &mf("motor_efficiency"),
                m.motor_efficiency,
                "(fraction)",
                eff,
                "in (0, 1]",
            )?;
            num(
                &mf("gearbox_efficiency"),
                m.gearbox_efficiency,
                "(fraction)",
                eff,
                "in (0, 1]",
            )?;
            num(&mf("gear_ratio"), m.gear_ratio, "(ratio)", pos, "> 0")?;
            num(
                &mf("rotor_inertia"),
                m.rotor_inertia,
                "kg m²",
                nonneg,
                "≥ 0",
            )?;
            match (voltage, m.voltage_limit, m.current_limit) {
                (true, _, Some(_)) => return Err(bad(&f(&mf("current_limit")), "a voltage drive is limited in volts: give voltage_limit (V), or set drive = \"current\"".into())),
                (false, Some(_), _) => return Err(bad(&f(&mf("voltage_limit")), "a current drive is limited in amperes: give current_limit (A) instead, or set drive = \"voltage\"".into())),
                (true, v, None) => opt("voltage_limit", v, "V", false, "")?,
                (false, None, c) => opt("current_limit", c, "A", true, "a current drive needs its amplifier's current limit (A)")?,
            }
            let payload = match &s.payload {
                None => None,
                Some(p) => Some((
                    num("payload.mass", p.mass, "kg", pos, "> 0")?,
                    num(
                        "payload.position",
                        p.position.unwrap_or(length),
                        "m",
                        fin,
                        "finite",
                    )?,
                    num(
                        "payload.inertia",
                        p.inertia,
                        "kg m²",
                        pos,
                        "> 0 (give a small value for a point-like part)",
                    )?,
                )),
            };
            let stator = match &s.stator {
                None => None,
                Some(st) => {
                    let i = num("stator.inertia", st.inertia, "kg m²", pos, "> 0")?;
                    let t = num(
                        "stator.inertia_transverse",
                        st.inertia_transverse.unwrap_or(i / 2.0),
                        "kg m²",
                        pos,
                        "> 0",
                    )?;
                    if !tri([i, t, t]) {
                        return Err(bad(
                            &f("stator.inertia_transverse"),
                            format!("{t} kg m²: must be ≥ stator.inertia/2 = {}", i / 2.0),
                        ));
                    }
                    Some((num("stator.mass", st.mass, "kg", pos, "> 0")?, [i, t]))
                }
            };
            let stage = Stage {
                length,
                hub_height: num("hub_height", s.hub_height, "m", fin, "finite")?,
                hub_mass: num("hub_mass", s.hub_mass, "kg", pos, "> 0")?,
                hub_inertia: [hub_inertia, hub_t],
                link_mass: num("link_mass", s.link_mass, "kg", pos, "> 0")?,
                link_com: num(
                    "link_com",
                    s.link_com.unwrap_or(length / 2.0),
                    "m",
                    fin,
                    "finite",
                )?,
                link_inertia: link,
                stiffness: num("stiffness", s.stiffness, "N m/rad", pos, "> 0")?,
                rest_angle: num("rest_angle", s.rest_angle, "rad", fin, "finite")?,
                flex_damping: num("flex_damping", s.flex_damping, "N m s/rad", nonneg, "≥ 0")?,
                motor_damping: num("motor_damping", s.motor_damping, "N m s/rad", nonneg, "≥ 0")?,
                motor: m.clone(),
                payload,
                stator,
            };
            for _ in 1..s.repeat {
                out.push(stage.clone());
            }
            out.push(stage);
        }
        Ok(out)
    }

    /// The URDF text. `origin` says where the spec came from (written in the header comment, so
    /// that a reader knows how to regenerate the file); `source` names the spec in errors.
    pub fn to_urdf(&self, origin: &str, source: &str) -> Result<String> {
        let stages = self.stages_checked(source)?;
        // Written inside an XML comment, which cannot hold "--".
        let origin = origin.replace("--", "- -");
        let p = self.plane;
        let (a, d) = (p.axis(), p.along());
        let scaled = |v: [f64; 3], s: f64| [v[0] * s, v[1] * s, v[2] * s];
        let mut u = String::new();
        let w = &mut u;
        let _ = writeln!(w, "<?xml version=\"1.0\"?>\n<!--");
        for line in self.description.lines() {
            let _ = writeln!(w, "  {}", line.trim_end());
        }
        if !self.description.is_empty() {
            let _ = writeln!(w);
        }
        let _ = writeln!(
            w,
            "  Generated by flexarm arm from {origin}: {} stage{}, {} plane (joint axes {}, links along {}).\n  Regenerate it rather than edit it. Every element, unit and rule: urdf/README.md.\n-->",
            stages.len(),
            if stages.len() == 1 { "" } else { "s" },
            p.name(),
            if p == Plane::Horizontal { "+z" } else { "+y" },
            if p == Plane::Horizontal { "+x" } else { "-z" },
        );
        let _ = writeln!(
            w,
            "<robot name=\"{}\" xmlns:flexarm=\"{FLEXARM_NS}\">",
            self.name
        );
        let _ = writeln!(w, "  <link name=\"base\"/>");
        let mut parent = "base".to_string();
        let mut motor_at = scaled(a, self.base_height);
        for (k, s) in stages.iter().enumerate() {
            let j = k + 1;
            let _ = writeln!(
                w,
                "\n  <!-- Stage {j}: motor{j} turns hub{j}; flex{j} (coaxial) turns link{j} against the spring. -->"
            );
            if let Some((mass, [i, t])) = s.stator {
                let name = format!("stator{j}");
                fixed_joint(w, &format!("{name}_mount"), &parent, &name, motor_at);
                inertial_link(w, &name, mass, [0.0; 3], p.principal(i, t, t));
                parent = name;
                motor_at = [0.0; 3];
            }
            inertial_link(
                w,
                &format!("hub{j}"),
                s.hub_mass,
                [0.0; 3],
                p.principal(s.hub_inertia[0], s.hub_inertia[1], s.hub_inertia[1]),
            );
            inertial_link(
                w,
                &format!("link{j}"),
                s.link_mass,
                scaled(d, s.link_com),
                p.principal(s.link_inertia[0], s.link_inertia[1], s.link_inertia[2]),
            );
            if let Some((mass, pos, i)) = s.payload {
                let name = format!("payload{j}");
                fixed_joint(
                    w,
                    &format!("{name}_mount"),
                    &format!("link{j}"),
                    &name,
                    scaled(d, pos),
                );
                inertial_link(w, &name, mass, [0.0; 3], [i, i, i]);
            }
            moving_joint(
                w,
                &format!("motor{j}"),
                &parent,
                &format!("hub{j}"),
                motor_at,
                a,
                s.motor_damping,
            );
            moving_joint(
                w,
                &format!("flex{j}"),
                &format!("hub{j}"),
                &format!("link{j}"),
                scaled(a, s.hub_height),
                a,
                s.flex_damping,
            );
            let m = &s.motor;
            let _ = writeln!(
                w,
                "  <transmission name=\"gear{j}\">\n    <type>transmission_interface/SimpleTransmission</type>\n    <joint name=\"motor{j}\">\n      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>\n    </joint>\n    <actuator name=\"actuator{j}\">\n      <mechanicalReduction>{}</mechanicalReduction>\n    </actuator>\n  </transmission>",
                num(m.gear_ratio)
            );
            let _ = write!(
                w,
                "  <flexarm:motor joint=\"motor{j}\" actuator=\"actuator{j}\" drive=\"{}\"\n                 torque_constant=\"{}\"",
                match m.drive {
                    Drive::Voltage => "voltage",
                    Drive::Current => "current",
                },
                num(m.torque_constant)
            );
            if let Some(km) = m.back_emf_constant {
                let _ = write!(w, " back_emf_constant=\"{}\"", num(km));
            }
            if let Some(rm) = m.armature_resistance {
                let _ = write!(w, " armature_resistance=\"{}\"", num(rm));
            }
            let _ = write!(
                w,
                "\n                 motor_efficiency=\"{}\" gearbox_efficiency=\"{}\" rotor_inertia=\"{}\"",
                num(m.motor_efficiency),
                num(m.gearbox_efficiency),
                num(m.rotor_inertia)
            );
            let _ = match m.drive {
                Drive::Voltage => writeln!(
                    w,
                    " voltage_limit=\"{}\"/>",
                    num(m.voltage_limit.unwrap_or(DEFAULT_VOLTAGE_LIMIT))
                ),
                Drive::Current => writeln!(
                    w,
                    " current_limit=\"{}\"/>",
                    num(m
                        .current_limit
                        .expect("checked: a current drive has a limit"))
                ),
            };
            let _ = writeln!(
                w,
                "  <flexarm:spring joint=\"flex{j}\" stiffness=\"{}\" rest_angle=\"{}\"/>",
                num(s.stiffness),
                num(s.rest_angle)
            );
            parent = format!("link{j}");
            motor_at = scaled(d, s.length);
        }
        let _ = writeln!(w);
        if self.tip {
            let _ = writeln!(w, "  <!-- The tip point: the origin of the massless link \"tip\", fixed to the last link. -->");
            fixed_joint(w, "tip_mount", &parent, "tip", motor_at);
            let _ = writeln!(w, "  <link name=\"tip\"/>\n  <flexarm:tip link=\"tip\"/>");
        }
        let g = self.gravity;
        let _ = writeln!(
            w,
            "  <flexarm:gravity xyz=\"{} {} {}\"/>\n</robot>",
            num(g[0]),
            num(g[1]),
            num(g[2])
        );
        // The written file must load: a failure here is a bug of this writer, reported as such.
        ArmDescription::from_urdf_str(&u, &origin).map_err(|e| {
            Error::Usage(format!("internal error: the URDF written for {origin} does not load ({e}); please report it"))
        })?;
        Ok(u)
    }

    /// The spec as commented TOML (every field with its unit; optional fields left at their
    /// default are shown commented out): `flexarm arm --print-spec`.
    pub fn to_toml(&self) -> String {
        let mut t = String::from("# flexarm arm spec: `flexarm arm THIS.toml --out ARM.urdf` writes the URDF.\n# SI units throughout; every field, default and rule: urdf/README.md.\n\n");
        let w = &mut t;
        let g = self.gravity;
        kv(w, "name", Some(toml_str(&self.name)), "<robot name>");
        kv(
            w,
            "description",
            Some(toml_str(&self.description)),
            "written at the top of the URDF",
        );
        kv(
            w,
            "plane",
            Some(format!("\"{}\"", self.plane.name())),
            "horizontal (axes +z, links along +x) | vertical (axes +y, links hang along -z)",
        );
        kv(
            w,
            "gravity",
            Some(format!("[{}, {}, {}]", tf(g[0]), tf(g[1]), tf(g[2]))),
            "m/s², world frame",
        );
        kv(
            w,
            "base_height",
            Some(tf(self.base_height)),
            "m: motor joint 1 from the base frame, along the axis",
        );
        kv(
            w,
            "tip",
            Some(self.tip.to_string()),
            "write a massless `tip` link at the end of the last link",
        );
        let f = |v: f64| Some(tf(v));
        let o = |v: Option<f64>| v.map(tf);
        for s in &self.stages {
            let _ = writeln!(w, "\n[[stage]]");
            kv(
                w,
                "repeat",
                Some(s.repeat.to_string()),
                "identical consecutive stages",
            );
            kv(
                w,
                "length",
                f(s.length),
                "m: motor axis to the next motor axis (last stage: to the tip)",
            );
            kv(
                w,
                "hub_height",
                f(s.hub_height),
                "m: flex joint from the motor joint, along the axis",
            );
            kv(w, "hub_mass", f(s.hub_mass), "kg");
            kv(
                w,
                "hub_inertia",
                f(s.hub_inertia),
                "kg m² about the motor axis (COM on it)",
            );
            kv(
                w,
                "hub_inertia_transverse",
                o(s.hub_inertia_transverse),
                "kg m² across the axis (default hub_inertia/2)",
            );
            kv(w, "link_mass", f(s.link_mass), "kg");
            kv(
                w,
                "link_com",
                o(s.link_com),
                "m from the flex axis along the link (default length/2)",
            );
            kv(
                w,
                "link_inertia",
                f(s.link_inertia),
                "kg m² about the COM, around the joint-axis direction",
            );
            kv(
                w,
                "link_inertia_along",
                o(s.link_inertia_along),
                "kg m² around the link direction (default link_inertia/1000)",
            );
            kv(
                w,
                "link_inertia_normal",
                o(s.link_inertia_normal),
                "kg m² around the third axis (default link_inertia)",
            );
            kv(
                w,
                "stiffness",
                f(s.stiffness),
                "N m/rad: spring torque -Ks (alpha - rest_angle)",
            );
            kv(w, "rest_angle", f(s.rest_angle), "rad");
            kv(
                w,
                "flex_damping",
                f(s.flex_damping),
                "N m s/rad on the flex joint",
            );
            kv(
                w,
                "motor_damping",
                f(s.motor_damping),
                "N m s/rad on the motor joint (Beq)",
            );
            let m = &s.motor;
            let _ = writeln!(w, "[stage.motor]");
            let drive = match m.drive {
                Drive::Voltage => "\"voltage\"",
                Drive::Current => "\"current\"",
            };
            kv(
                w,
                "drive",
                Some(drive.into()),
                "voltage (u = Vm, V) | current (u = I, A)",
            );
            kv(w, "torque_constant", f(m.torque_constant), "Kt, N m/A");
            kv(
                w,
                "back_emf_constant",
                o(m.back_emf_constant),
                "Km, V s/rad (required for a voltage drive)",
            );
            kv(
                w,
                "armature_resistance",
                o(m.armature_resistance),
                "Rm, ohm (required for a voltage drive)",
            );
            kv(
                w,
                "motor_efficiency",
                f(m.motor_efficiency),
                "eta_m, in (0, 1]",
            );
            kv(
                w,
                "gearbox_efficiency",
                f(m.gearbox_efficiency),
                "eta_g, in (0, 1]",
            );
            kv(w, "gear_ratio", f(m.gear_ratio), "Kg");
            kv(
                w,
                "rotor_inertia",
                f(m.rotor_inertia),
                "Jm, kg m² (armature Kg² Jm on the motor DoF)",
            );
            kv(
                w,
                "voltage_limit",
                o(m.voltage_limit),
                "V (voltage drive; default 10)",
            );
            kv(
                w,
                "current_limit",
                o(m.current_limit),
                "A (current drive; required there)",
            );
            match &s.payload {
                Some(p) => {
                    let _ = writeln!(w, "[stage.payload]");
                    kv(w, "mass", f(p.mass), "kg");
                    kv(
                        w,
                        "position",
                        o(p.position),
                        "m from the flex axis along the link (default length)",
                    );
                    kv(w, "inertia", f(p.inertia), "kg m² about its COM");
                }
                None => {
                    let _ = writeln!(w, "# [stage.payload]  a part fixed to the link: mass (kg), position (m, default length), inertia (kg m²)");
                }
            }
            match &s.stator {
                Some(st) => {
                    let _ = writeln!(w, "[stage.stator]");
                    kv(w, "mass", f(st.mass), "kg");
                    kv(w, "inertia", f(st.inertia), "kg m² about the motor axis");
                    kv(
                        w,
                        "inertia_transverse",
                        o(st.inertia_transverse),
                        "kg m² (default inertia/2)",
                    );
                }
                None => {
                    let _ = writeln!(w, "# [stage.stator]   the motor housing on the previous link: mass (kg), inertia (kg m²)");
                }
            }
        }
        t
    }
}

/// The dotted key on 1-based line `line` of a spec, with the `[[stage]]` table counted:
/// `stage[2].motor.kt`.
fn spec_key_at(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?.trim();
    let key = here
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#') && !k.starts_with('['));
    let above = &lines[..line - 1];
    let stage_n = above
        .iter()
        .filter(|l| l.trim().starts_with("[[stage]]"))
        .count()
        + usize::from(here.starts_with("[[stage]]"));
    let header = above
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let table = match header.as_deref() {
        Some(h) if h == "stage" || h.starts_with("stage.") => {
            Some(h.replacen("stage", &format!("stage[{stage_n}]"), 1))
        }
        other => other.map(str::to_string),
    };
    match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(t), None) => Some(t),
        (None, None) => None,
    }
}

/// A number in shortest round-trip form for URDF attributes (`0.00767`, `70`), −0 as 0.
fn num(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v };
    format!("{v}")
}

/// A number as a TOML float in shortest round-trip form (`70.0`, `6.28e-6`).
fn tf(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v };
    format!("{v:?}")
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// One `key = value  # comment` line of the printed spec (a field left at its default is
/// written commented out).
fn kv(w: &mut String, key: &str, value: Option<String>, what: &str) {
    let line = match value {
        // A multi-line value (the description) keeps its comment on the line above.
        Some(v) if v.contains('\n') => format!("# {what}\n{key} = {v}"),
        Some(v) => format!("{:<31} # {what}", format!("{key} = {v}")),
        None => format!("{:<31} # {what}", format!("# {key} =")),
    };
    let _ = writeln!(w, "{line}");
}

fn xyz(v: [f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}

fn inertial_link(w: &mut String, name: &str, mass: f64, com: [f64; 3], i: [f64; 3]) {
    let geometry = inertia_geometry(mass, i)
        .map(|g| {
            let shape = format!(
                "<origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry>{g}</geometry>",
                xyz(com)
            );
            format!("\n    <visual>\n      {shape}\n    </visual>\n    <collision>\n      {shape}\n    </collision>")
        })
        .unwrap_or_default();
    let _ = writeln!(
        w,
        "  <link name=\"{name}\">\n    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>\n    </inertial>{geometry}\n  </link>",
        xyz(com),
        num(mass),
        num(i[0]),
        num(i[1]),
        num(i[2])
    );
}

/// The solid of uniform density with mass `mass` (kg) and principal moments `i` (kg m², about
/// its centre, along x, y, z) that the generator writes as a link's `<collision>` and
/// `<visual>` geometry, so that geometry and inertial agree exactly: a sphere of radius
/// √(5I/2m) when the three moments are equal, else the box whose edges are
/// a_x = √(6(Iyy + Izz − Ixx)/m) (and cyclic), the inverse of I_xx = m(a_y² + a_z²)/12 (the
/// "equivalent inertia box"). `None` when the moments break the triangle inequality
/// (I_xx < I_yy + I_zz, …), which no solid can have.
fn inertia_geometry(mass: f64, i: [f64; 3]) -> Option<String> {
    if i[0] == i[1] && i[1] == i[2] {
        return Some(format!(
            "<sphere radius=\"{}\"/>",
            num((2.5 * i[0] / mass).sqrt())
        ));
    }
    let side = |a: f64, b: f64, c: f64| {
        let s2 = 6.0 * (b + c - a) / mass;
        (s2 > 0.0).then(|| s2.sqrt())
    };
    let x = side(i[0], i[1], i[2])?;
    let y = side(i[1], i[2], i[0])?;
    let z = side(i[2], i[0], i[1])?;
    Some(format!("<box size=\"{}\"/>", xyz([x, y, z])))
}

fn fixed_joint(w: &mut String, name: &str, parent: &str, child: &str, at: [f64; 3]) {
    let _ = writeln!(
        w,
        "  <joint name=\"{name}\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n  </joint>",
        xyz(at)
    );
}

fn moving_joint(
    w: &mut String,
    name: &str,
    parent: &str,
    child: &str,
    at: [f64; 3],
    axis: [f64; 3],
    damping: f64,
) {
    let _ = writeln!(
        w,
        "  <joint name=\"{name}\" type=\"continuous\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n    <axis xyz=\"{}\"/>\n    <dynamics damping=\"{}\" friction=\"0\"/>\n  </joint>",
        xyz(at),
        xyz(axis),
        num(damping)
    );
}

/// Where `flexarm arm` takes its spec from.
#[derive(Clone, Debug)]
pub enum ArmInput<'a> {
    Preset(Preset),
    File(&'a Path),
}

/// What `flexarm arm` writes: the URDF of `input`, or with `print_spec` its spec as commented
/// TOML.
pub fn render(input: &ArmInput, print_spec: bool) -> Result<String> {
    let (spec, origin, source) = match input {
        ArmInput::Preset(p) => (
            p.spec()?,
            p.describe(),
            format!("preset {}", p.command_line()),
        ),
        ArmInput::File(path) => {
            let name = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            (
                ArmSpec::from_file(path)?,
                format!("the arm spec {name}"),
                path.display().to_string(),
            )
        }
    };
    if print_spec {
        Ok(spec.to_toml())
    } else {
        spec.to_urdf(&origin, &source)
    }
}
