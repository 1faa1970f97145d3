//! The checks of a spec: every value in its range, defaults filled in and `repeat` expanded
//! into one [`Stage`] per stage.

use super::spec::{ArmSpec, Stage, MAX_STAGES};
use crate::error::{Error, Result};
use crate::model::arm::Drive;

impl ArmSpec {
    /// The stages with defaults filled in and `repeat` expanded, every value checked.
    pub(super) fn stages_checked(&self, source: &str) -> Result<Vec<Stage>> {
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
}
