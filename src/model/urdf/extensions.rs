//! The `flexarm:` extension elements (`<flexarm:motor>`, `<flexarm:spring>`,
//! `<flexarm:gravity>`, `<flexarm:tip>`, `<flexarm:density>`; `urdf/README.md`) and each motor's
//! gear ratio from its `<transmission>`: what urdf-rs drops, read from the XML.

use std::collections::HashMap;

use nalgebra::Vector3;

use super::xml::{Attrs, Xml};
use super::FLEXARM_NS;
use crate::error::Result;
use crate::model::arm::{Drive, MotorDesc};

/// Default |u| limit of a voltage drive, V (Quanser's ±10 V DAC).
pub(super) const DEFAULT_VOLTAGE_LIMIT: f64 = 10.0;

/// One `<flexarm:motor>`.
pub(super) struct MotorExt {
    pub(super) joint: String,
    pub(super) line: u32,
    pub(super) desc: MotorDesc,
}

/// One `<flexarm:spring>`.
pub(super) struct SpringExt {
    pub(super) joint: String,
    pub(super) line: u32,
    pub(super) stiffness: f64,
    pub(super) rest_angle: f64,
}

/// What the XML pass reads: the `flexarm:*` elements and the gear ratio of each motor from its
/// `<transmission>`.
pub(super) struct Extensions {
    pub(super) motors: Vec<MotorExt>,
    pub(super) springs: Vec<SpringExt>,
    pub(super) gravity: Option<Vector3<f64>>,
    /// `<flexarm:tip link=…>` and its line.
    pub(super) tip: Option<(String, u32)>,
    /// `<flexarm:density link=… value=…>`: a link's material density, kg/m³, and its line.
    pub(super) densities: HashMap<String, (f64, u32)>,
}

/// The attributes each extension element may carry (anything else is a typo and an error).
pub(super) const MOTOR_ATTRS: &[&str] = &[
    "joint",
    "actuator",
    "torque_constant",
    "back_emf_constant",
    "armature_resistance",
    "motor_efficiency",
    "gearbox_efficiency",
    "rotor_inertia",
    "drive",
    "voltage_limit",
    "current_limit",
];
pub(super) const SPRING_ATTRS: &[&str] = &["joint", "stiffness", "rest_angle"];
pub(super) const GRAVITY_ATTRS: &[&str] = &["xyz"];
pub(super) const TIP_ATTRS: &[&str] = &["link"];
pub(super) const DENSITY_ATTRS: &[&str] = &["link", "value"];

fn positive(v: f64) -> bool {
    v > 0.0
}
fn non_negative(v: f64) -> bool {
    v >= 0.0
}
fn any(_: f64) -> bool {
    true
}
fn efficiency(v: f64) -> bool {
    v > 0.0 && v <= 1.0
}

impl Extensions {
    pub(super) fn read(xml: &Xml) -> Result<Self> {
        let robot = xml.doc.root_element();
        // Every flexarm:* element must be a direct child of <robot> and one of the four known.
        for n in robot
            .descendants()
            .filter(|n| n.is_element() && n.tag_name().namespace() == Some(FLEXARM_NS))
        {
            let name = n.tag_name().name();
            let el = format!("flexarm:{name} (line {})", xml.line(n));
            if !["motor", "spring", "gravity", "tip", "density"].contains(&name) {
                return Err(xml.err(
                    &el,
                    "unknown extension element: flexarm knows <flexarm:motor>, <flexarm:spring>, <flexarm:gravity>, <flexarm:tip> and <flexarm:density> (see urdf/README.md)",
                ));
            }
            if n.parent_element() != Some(robot) {
                return Err(xml.err(
                    &el,
                    "must be a direct child of <robot> (flexarm reads its extension elements only there); move it out of its parent element",
                ));
            }
        }
        let ext = |name: &str| -> Vec<roxmltree::Node> {
            robot
                .children()
                .filter(|n| {
                    n.is_element()
                        && n.tag_name().name() == name
                        && n.tag_name().namespace() == Some(FLEXARM_NS)
                })
                .collect()
        };
        let at_most_one = |name: &str| -> Result<Option<roxmltree::Node>> {
            let v = ext(name);
            if let [a, b, ..] = v.as_slice() {
                return Err(xml.err(
                    &format!("flexarm:{name}"),
                    format!(
                        "given twice (lines {} and {}); keep one",
                        xml.line(*a),
                        xml.line(*b)
                    ),
                ));
            }
            Ok(v.first().copied())
        };
        let missing = |name: &str, what: &str| {
            xml.err(
                &format!("flexarm:{name}"),
                format!(
                    "missing: add <flexarm:{name} joint=\"…\" …/> under <robot> (with xmlns:flexarm=\"{FLEXARM_NS}\") for every {what}; see urdf/README.md"
                ),
            )
        };

        let spring_nodes = ext("spring");
        let motor_nodes = ext("motor");
        if spring_nodes.is_empty() {
            return Err(missing("spring", "flexible joint"));
        }
        if motor_nodes.is_empty() {
            return Err(missing("motor", "motor joint"));
        }
        let mut springs = Vec::new();
        for node in spring_nodes {
            let a = Attrs { xml, node };
            a.check_known(SPRING_ATTRS)?;
            springs.push(SpringExt {
                joint: a.string("joint", "name the flexible <joint> the spring acts across")?,
                line: xml.line(node),
                stiffness: a.num("stiffness", "N m/rad", positive, "> 0")?,
                rest_angle: a
                    .opt_num("rest_angle", "rad", any, "finite")?
                    .unwrap_or(0.0),
            });
        }
        let mut motors = Vec::new();
        for node in motor_nodes {
            motors.push(read_motor(xml, node)?);
        }
        let gravity = match at_most_one("gravity")? {
            None => None,
            Some(node) => {
                let a = Attrs { xml, node };
                a.check_known(GRAVITY_ATTRS)?;
                let raw = a.string(
                    "xyz",
                    "give the gravity vector in m/s², world frame, e.g. xyz=\"0 0 -9.81\"",
                )?;
                let v: Vec<f64> = raw
                    .split_whitespace()
                    .map(|s| s.parse::<f64>())
                    .collect::<std::result::Result<_, _>>()
                    .ok()
                    .filter(|v: &Vec<f64>| v.len() == 3 && v.iter().all(|x| x.is_finite()))
                    .ok_or_else(|| {
                        xml.err(
                            &a.el("xyz"),
                            format!("'{raw}': give three finite numbers (m/s², world frame), e.g. xyz=\"0 0 -9.81\""),
                        )
                    })?;
                Some(Vector3::new(v[0], v[1], v[2]))
            }
        };
        let tip = match at_most_one("tip")? {
            None => None,
            Some(node) => {
                let a = Attrs { xml, node };
                a.check_known(TIP_ATTRS)?;
                Some((
                    a.string(
                        "link",
                        "name the <link> whose frame origin is the tip point",
                    )?,
                    xml.line(node),
                ))
            }
        };
        let mut densities = HashMap::new();
        for node in ext("density") {
            let a = Attrs { xml, node };
            a.check_known(DENSITY_ATTRS)?;
            let link = a.string("link", "name the <link> whose geometry has this density")?;
            let rho = a.num("value", "kg/m³", positive, "> 0")?;
            if let Some((_, first)) = densities.insert(link.clone(), (rho, xml.line(node))) {
                return Err(xml.err(
                    &a.el("link"),
                    format!("link '{link}' has a density already (line {first}); keep one"),
                ));
            }
        }
        Ok(Extensions {
            motors,
            springs,
            gravity,
            tip,
            densities,
        })
    }
}

/// One `<flexarm:motor>` and the gear ratio of its `<transmission>`.
fn read_motor(xml: &Xml, node: roxmltree::Node) -> Result<MotorExt> {
    let a = Attrs { xml, node };
    a.check_known(MOTOR_ATTRS)?;
    let joint = a.string(
        "joint",
        "name the <joint> the motor drives through its transmission",
    )?;
    let drive = match node.attribute("drive") {
        None | Some("voltage") => Drive::Voltage,
        Some("current") => Drive::Current,
        Some(other) => {
            return Err(xml.err(
                &a.el("drive"),
                format!("unknown drive '{other}': use drive=\"voltage\" (u = armature voltage, V; the default) or drive=\"current\" (u = armature current of a current-mode amplifier, A)"),
            ))
        }
    };
    // Km and Rm enter only the voltage law; a current drive may omit them (stored as 0).
    let (km, rm) = match drive {
        Drive::Voltage => (
            a.num("back_emf_constant", "V s/rad", positive, "> 0")?,
            a.num("armature_resistance", "Ω", positive, "> 0")?,
        ),
        Drive::Current => (
            a.opt_num("back_emf_constant", "V s/rad", positive, "> 0")?
                .unwrap_or(0.0),
            a.opt_num("armature_resistance", "Ω", positive, "> 0")?
                .unwrap_or(0.0),
        ),
    };
    let input_limit = match drive {
        Drive::Voltage => {
            if node.attribute("current_limit").is_some() {
                return Err(xml.err(
                    &a.el("current_limit"),
                    "a voltage drive is limited in volts: give voltage_limit=\"…\" (V), or set drive=\"current\"",
                ));
            }
            a.opt_num("voltage_limit", "V", positive, "> 0")?
                .unwrap_or(DEFAULT_VOLTAGE_LIMIT)
        }
        Drive::Current => {
            if node.attribute("voltage_limit").is_some() {
                return Err(xml.err(
                    &a.el("voltage_limit"),
                    "a current drive is limited in amperes: give current_limit=\"…\" (A) instead, or set drive=\"voltage\"",
                ));
            }
            a.num(
                "current_limit",
                "A",
                positive,
                "> 0 (the amplifier's current limit)",
            )?
        }
    };
    let kt = a.num("torque_constant", "N m/A", positive, "> 0")?;
    let eta_m = a.num("motor_efficiency", "(fraction)", efficiency, "in (0, 1]")?;
    let eta_g = a.num("gearbox_efficiency", "(fraction)", efficiency, "in (0, 1]")?;
    let rotor_inertia = a
        .opt_num("rotor_inertia", "kg m²", non_negative, "≥ 0")?
        .unwrap_or(0.0);
    let kg = gear_ratio(xml, &joint, node.attribute("actuator"))?;
    Ok(MotorExt {
        joint,
        line: xml.line(node),
        desc: MotorDesc {
            kt,
            km,
            rm,
            eta_m,
            eta_g,
            kg,
            rotor_inertia,
            drive,
            input_limit,
        },
    })
}

/// Kg: the `<mechanicalReduction>` of the `<transmission>` whose `<joint>` is `joint` (of its
/// actuator named `actuator`, or its first).
fn gear_ratio(xml: &Xml, joint: &str, actuator: Option<&str>) -> Result<f64> {
    let names_joint = |t: &roxmltree::Node| {
        t.children().any(|c| {
            c.is_element() && c.tag_name().name() == "joint" && c.attribute("name") == Some(joint)
        })
    };
    let found: Vec<roxmltree::Node> = xml
        .doc
        .root_element()
        .children()
        .filter(|n| {
            n.is_element()
                && n.tag_name().name() == "transmission"
                && n.tag_name().namespace().is_none()
        })
        .filter(names_joint)
        .collect();
    let trans = match found.as_slice() {
        [] => {
            return Err(xml.err(
                "transmission",
                format!(
                    "no <transmission> names <joint name=\"{joint}\">: add one with <actuator><mechanicalReduction>gear ratio</mechanicalReduction></actuator>"
                ),
            ))
        }
        [t] => *t,
        [a, b, ..] => {
            return Err(xml.err(
                "transmission",
                format!(
                    "two <transmission>s name <joint name=\"{joint}\"> (lines {} and {}): keep one",
                    xml.line(*a),
                    xml.line(*b)
                ),
            ))
        }
    };
    let tname = trans.attribute("name").unwrap_or("");
    let act = trans
        .children()
        .find(|c| {
            c.is_element()
                && c.tag_name().name() == "actuator"
                && actuator.is_none_or(|a| c.attribute("name") == Some(a))
        })
        .ok_or_else(|| {
            xml.err(
                &format!("transmission name=\"{tname}\" (line {})", xml.line(trans)),
                format!(
                    "no <actuator{}> in it; add one with <mechanicalReduction>",
                    actuator
                        .map(|a| format!(" name=\"{a}\""))
                        .unwrap_or_default()
                ),
            )
        })?;
    let red_el = format!(
        "transmission name=\"{tname}\"><mechanicalReduction (line {})",
        xml.line(act)
    );
    let red_text = act
        .children()
        .find(|c| c.is_element() && c.tag_name().name() == "mechanicalReduction")
        .and_then(|c| c.text())
        .ok_or_else(|| {
            xml.err(
                &red_el,
                "missing: give the gear ratio Kg, e.g. <mechanicalReduction>70</mechanicalReduction>",
            )
        })?;
    red_text
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .ok_or_else(|| {
            xml.err(
                &red_el,
                format!(
                    "'{}' : the gear ratio must be a number > 0",
                    red_text.trim()
                ),
            )
        })
}
