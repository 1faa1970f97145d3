//! The TOML writer: a spec as commented TOML (`flexarm arm --print-spec`), every field with
//! its unit, optional fields left at their default shown commented out.

use std::fmt::Write as _;

use super::spec::ArmSpec;
use crate::model::arm::Drive;

impl ArmSpec {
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
