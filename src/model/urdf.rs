//! Loading the arm's description from URDF: any serial chain of N motor + flex stages hanging
//! from a fixed root (urdf-rs for the standard elements, a small roxmltree pass for
//! `<transmission>`, for the line numbers of error messages and for the `flexarm:*` extension
//! elements, which urdf-rs drops). `urdf/README.md` documents every element, unit and rule.
//!
//! The tree is read as follows. Fixed joints are merged: every link joined to its parent by
//! `type="fixed"` is part of its parent's rigid body (mass, COM and inertia combined with the
//! parallel-axis theorem and the joint's rotation), so a payload or the next motor's stator is a
//! fixed-joint child. The moving (`revolute`/`continuous`) joints then form one chain from the
//! root: motor 1, flex 1, motor 2, flex 2, … ; a motor joint is the one a `<flexarm:motor
//! joint=…>` names, a flex joint the one a `<flexarm:spring joint=…>` names, and each flex joint
//! must be coaxial with its stage's motor joint.
//!
//! The loaded [`ArmDescription`] is the single source of both plants: the analytic model takes
//! its lumped parameters ([`StageDesc::lumped`]: Jeq and Jarm derived from the inertials about
//! the joint axes), the rapier plant builds its bodies and joints from the same [`BodyDesc`] /
//! [`JointDesc`].

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::arm::{
    ArmDescription, BodyDesc, CoulombFriction, Drive, JointDesc, MotorDesc, Shape, ShapeDesc,
    StageDesc, DEFAULT_COULOMB_VELOCITY, STANDARD_GRAVITY,
};
use crate::error::{Error, Result};

/// Namespace URI of the extension elements (`xmlns:flexarm="urn:flexarm:urdf:1"`).
pub const FLEXARM_NS: &str = "urn:flexarm:urdf:1";

/// Tolerance for "parallel" and "on the axis" in the coaxiality check: axes are unit vectors and
/// offsets are in metres, so 1e-9 accepts round-off of hand-typed values and rejects any real
/// misalignment.
const COAXIAL_TOL: f64 = 1e-9;

/// How the loader treats what it can check but the dynamics do not need.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UrdfOptions {
    /// A link whose `<collision>` geometry disagrees with its `<inertial>` by more than
    /// [`GEOMETRY_TOL`] is an error (`flexarm --strict`) instead of a warning in
    /// [`ArmDescription::warnings`]. Default `false`: warn.
    pub strict_geometry: bool,
}

/// Default |u| limit of a voltage drive, V (Quanser's ±10 V DAC).
const DEFAULT_VOLTAGE_LIMIT: f64 = 10.0;

impl ArmDescription {
    /// The embedded `urdf/srv02_rotflex.urdf` (paper Table 1).
    pub fn srv02() -> Self {
        Self::from_urdf_str(super::SRV02_URDF, super::SRV02_URDF_NAME)
            .expect("the embedded URDF is valid (checked by tests)")
    }

    /// Loads a URDF file with the default [`UrdfOptions`] (a geometry mismatch warns).
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_file_with(path, &UrdfOptions::default())
    }

    /// Loads a URDF file with `opts`.
    pub fn from_file_with(path: &Path, opts: &UrdfOptions) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_urdf_str_with(&text, &path.display().to_string(), opts)
    }

    /// Parses URDF text with the default [`UrdfOptions`]; `source` names it in errors.
    pub fn from_urdf_str(text: &str, source: &str) -> Result<Self> {
        Self::from_urdf_str_with(text, source, &UrdfOptions::default())
    }

    /// Parses URDF text with `opts`; `source` names it in errors.
    pub fn from_urdf_str_with(text: &str, source: &str, opts: &UrdfOptions) -> Result<Self> {
        let doc = roxmltree::Document::parse(text).map_err(|e| {
            let pos = e.pos();
            // roxmltree reports a truncated file at 1:1; its end is where the fix goes.
            let at = match e {
                roxmltree::Error::UnexpectedEndOfStream => format!(
                    "line {} (the end of the file; an element or comment is not closed)",
                    text.lines().count()
                ),
                _ => format!("line {}, column {}", pos.row, pos.col),
            };
            Error::urdf(
                source,
                "robot",
                format!(
                    "malformed XML at {at}: {e}; fix the XML syntax there (every element closed, attributes quoted; `xmllint --noout` shows the same error)"
                ),
            )
        })?;
        let robot_el = doc.root_element();
        if robot_el.tag_name().name() != "robot" {
            return Err(Error::urdf(
                source,
                robot_el.tag_name().name(),
                "the root element must be <robot>",
            ));
        }
        let xml = Xml { doc: &doc, source };
        let ext = Extensions::read(&xml)?;
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| Error::urdf(source, "robot", format!("not valid URDF: {e}")))?;
        Loader::new(&xml, &ext, &robot)?.build(opts)
    }
}

/// The roxmltree view of the file: line numbers for error messages and what urdf-rs does not
/// keep (whether an element is present at all).
struct Xml<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    source: &'a str,
}

impl Xml<'_, '_> {
    fn line(&self, n: roxmltree::Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// The top-level `<kind name="name">` element (`kind` = "link" or "joint"), if any.
    fn named(&self, kind: &str, name: &str) -> Option<roxmltree::Node<'_, '_>> {
        self.doc.root_element().children().find(|n| {
            n.is_element()
                && n.tag_name().name() == kind
                && n.tag_name().namespace().is_none()
                && n.attribute("name") == Some(name)
        })
    }

    /// The element path `kind name="name">sub>…` for error messages, with the line of the
    /// deepest element that exists: `joint name="flex"><axis (line 50)`.
    fn el(&self, kind: &str, name: &str, path: &[&str]) -> String {
        let mut s = format!("{kind} name=\"{name}\"");
        for p in path {
            s.push_str("><");
            s.push_str(p);
        }
        let mut node = self.named(kind, name);
        for p in path {
            node = node.and_then(|n| {
                n.children()
                    .find(|c| c.is_element() && c.tag_name().name() == *p)
                    .or(Some(n))
            });
        }
        match node {
            Some(n) => format!("{s} (line {})", self.line(n)),
            None => s,
        }
    }

    fn has_child(&self, kind: &str, name: &str, child: &str) -> bool {
        self.named(kind, name).is_some_and(|n| {
            n.children()
                .any(|c| c.is_element() && c.tag_name().name() == child)
        })
    }

    fn err(&self, element: &str, message: impl Into<String>) -> Error {
        Error::urdf(self.source, element, message)
    }
}

/// One `<flexarm:motor>`.
struct MotorExt {
    joint: String,
    line: u32,
    desc: MotorDesc,
}

/// One `<flexarm:spring>`.
struct SpringExt {
    joint: String,
    line: u32,
    stiffness: f64,
    rest_angle: f64,
}

/// What the XML pass reads: the `flexarm:*` elements and the gear ratio of each motor from its
/// `<transmission>`.
struct Extensions {
    motors: Vec<MotorExt>,
    springs: Vec<SpringExt>,
    gravity: Option<Vector3<f64>>,
    /// `<flexarm:tip link=…>` and its line.
    tip: Option<(String, u32)>,
    /// `<flexarm:density link=… value=…>`: a link's material density, kg/m³, and its line.
    densities: HashMap<String, (f64, u32)>,
}

/// The attributes each extension element may carry (anything else is a typo and an error).
const MOTOR_ATTRS: &[&str] = &[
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
const SPRING_ATTRS: &[&str] = &["joint", "stiffness", "rest_angle"];
const GRAVITY_ATTRS: &[&str] = &["xyz"];
const TIP_ATTRS: &[&str] = &["link"];
const DENSITY_ATTRS: &[&str] = &["link", "value"];

/// Reads the attributes of one extension element, with its name and line in every error.
struct Attrs<'a, 'b, 'input> {
    xml: &'a Xml<'a, 'input>,
    node: roxmltree::Node<'b, 'input>,
}

impl Attrs<'_, '_, '_> {
    fn tag(&self) -> String {
        format!("flexarm:{}", self.node.tag_name().name())
    }

    fn el(&self, attr: &str) -> String {
        format!("{} {attr}= (line {})", self.tag(), self.xml.line(self.node))
    }

    fn check_known(&self, known: &[&str]) -> Result<()> {
        for a in self.node.attributes() {
            if a.namespace().is_none() && !known.contains(&a.name()) {
                return Err(self.xml.err(
                    &self.el(a.name()),
                    format!(
                        "unknown attribute '{}': <{}> takes {} (see urdf/README.md)",
                        a.name(),
                        self.tag(),
                        known.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    fn string(&self, attr: &str, what: &str) -> Result<String> {
        self.node
            .attribute(attr)
            .map(str::to_string)
            .ok_or_else(|| {
                self.xml.err(
                    &format!("{} (line {})", self.tag(), self.xml.line(self.node)),
                    format!("missing attribute {attr}: {what}"),
                )
            })
    }

    /// A number attribute that must be present, finite and satisfy `ok` (described by `rule`).
    fn num(&self, attr: &str, unit: &str, ok: fn(f64) -> bool, rule: &str) -> Result<f64> {
        let raw = self.node.attribute(attr).ok_or_else(|| {
            self.xml.err(
                &self.el(attr),
                format!("missing attribute: add {attr}=\"…\" in {unit}, {rule}"),
            )
        })?;
        let v: f64 = raw.trim().parse().map_err(|_| {
            self.xml.err(
                &self.el(attr),
                format!("'{raw}' is not a number ({unit}, {rule})"),
            )
        })?;
        if !(v.is_finite() && ok(v)) {
            return Err(self
                .xml
                .err(&self.el(attr), format!("{v} {unit}: must be {rule}")));
        }
        Ok(v)
    }

    /// [`Attrs::num`] for an optional attribute.
    fn opt_num(
        &self,
        attr: &str,
        unit: &str,
        ok: fn(f64) -> bool,
        rule: &str,
    ) -> Result<Option<f64>> {
        match self.node.attribute(attr) {
            None => Ok(None),
            Some(_) => self.num(attr, unit, ok, rule).map(Some),
        }
    }
}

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
    fn read(xml: &Xml) -> Result<Self> {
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

/// A rigid transform: frame B in frame A, x_A = p + R x_B.
#[derive(Clone, Copy)]
struct Pose {
    p: Vector3<f64>,
    r: Rotation3<f64>,
}

impl Pose {
    fn of(o: &urdf_rs::Pose) -> Self {
        Pose {
            p: Vector3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
            r: rotation(&o.rpy),
        }
    }

    /// self ∘ inner: the frame of `inner` (given in self's child frame) in self's parent frame.
    fn then(&self, inner: &Pose) -> Pose {
        Pose {
            p: self.p + self.r * inner.p,
            r: self.r * inner.r,
        }
    }
}

/// Where a link sits: the rigid body it belongs to (the link that a moving joint carries, or the
/// root) and its frame in that body's frame (`None`: it is that link, no arithmetic).
struct Placement<'r> {
    body: &'r str,
    pose: Option<Pose>,
}

/// The role a moving joint plays in the chain.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Motor,
    Flex,
}

struct Loader<'a, 'r> {
    xml: &'a Xml<'a, 'a>,
    ext: &'a Extensions,
    source: &'a str,
    links: HashMap<&'r str, &'r urdf_rs::Link>,
    /// Document order of the links (sums over merged parts run in this order).
    link_order: Vec<&'r str>,
    joints: Vec<&'r urdf_rs::Joint>,
    root: &'r str,
    placement: HashMap<&'r str, Placement<'r>>,
    roles: HashMap<&'a str, (Role, usize)>,
}

fn is_moving(j: &urdf_rs::Joint) -> bool {
    matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
    )
}

fn type_name(t: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType::*;
    match t {
        Revolute => "revolute",
        Continuous => "continuous",
        Prismatic => "prismatic",
        Fixed => "fixed",
        Floating => "floating",
        Planar => "planar",
        Spherical => "spherical",
    }
}

impl<'a, 'r> Loader<'a, 'r>
where
    'a: 'r,
{
    /// Indexes the tree and checks its shape: names unique, every joint's links present, one
    /// root, no loop, every flexarm element naming a moving joint.
    fn new(xml: &'a Xml<'a, 'a>, ext: &'a Extensions, robot: &'r urdf_rs::Robot) -> Result<Self> {
        let source = xml.source;
        let mut links = HashMap::new();
        for l in &robot.links {
            if links.insert(l.name.as_str(), l).is_some() {
                return Err(xml.err(
                    &xml.el("link", &l.name, &[]),
                    "two <link>s have this name: link names must be unique; rename one",
                ));
            }
        }
        let mut by_name: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        for j in &robot.joints {
            if by_name.insert(j.name.as_str(), j).is_some() {
                return Err(xml.err(
                    &xml.el("joint", &j.name, &[]),
                    "two <joint>s have this name: joint names must be unique; rename one",
                ));
            }
        }

        // The joints the extension elements name: present, moving, one role each.
        let mut roles: HashMap<&str, (Role, usize)> = HashMap::new();
        let named = ext
            .motors
            .iter()
            .map(|m| (m.joint.as_str(), m.line, Role::Motor, "flexarm:motor"))
            .chain(
                ext.springs
                    .iter()
                    .map(|s| (s.joint.as_str(), s.line, Role::Flex, "flexarm:spring")),
            );
        for (i, (name, line, role, tag)) in named.enumerate() {
            let index = if role == Role::Motor {
                i
            } else {
                i - ext.motors.len()
            };
            let what = if role == Role::Motor {
                "motor"
            } else {
                "spring"
            };
            let j = by_name.get(name).ok_or_else(|| {
                xml.err(
                    "joint",
                    format!("no <joint name=\"{name}\"> (named as the {what} joint in <{tag} joint=...> on line {line}); add it or fix the name"),
                )
            })?;
            if !is_moving(j) {
                return Err(xml.err(
                    &xml.el("joint", name, &[]),
                    format!("<{tag}> (line {line}) names this joint, but it is type=\"{}\": a motor or flex joint must be \"continuous\" or \"revolute\"", type_name(&j.joint_type)),
                ));
            }
            if let Some((prev, _)) = roles.insert(name, (role, index)) {
                let both = if prev == role {
                    format!("two <{tag}> elements name it; keep one")
                } else {
                    "both a <flexarm:motor> and a <flexarm:spring> name it: a joint is either a stage's motor joint or its flex joint".to_string()
                };
                return Err(xml.err(&xml.el("joint", name, &[]), both));
            }
        }

        // Joint types and the links each joint names.
        let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        for j in &robot.joints {
            use urdf_rs::JointType::*;
            if !matches!(j.joint_type, Revolute | Continuous | Fixed) {
                return Err(xml.err(
                    &xml.el("joint", &j.name, &[]),
                    format!("type=\"{}\" is not supported: flexarm's arms have \"continuous\"/\"revolute\" joints (motor and flex joints) and \"fixed\" joints (merged into their parent body)", type_name(&j.joint_type)),
                ));
            }
            if !links.contains_key(j.child.link.as_str()) {
                return Err(xml.err(
                    "link",
                    format!("no <link name=\"{}\"> although <joint name=\"{}\"> names it as its child; add the link with its <inertial>, or fix the joint's <child link=...>", j.child.link, j.name),
                ));
            }
            if !links.contains_key(j.parent.link.as_str()) {
                return Err(xml.err(
                    "link",
                    format!("no <link name=\"{}\"> although <joint name=\"{}\"> names it as its parent; add the link, or fix the joint's <parent link=...>", j.parent.link, j.name),
                ));
            }
            if let Some(other) = parent_joint.insert(j.child.link.as_str(), j) {
                return Err(xml.err(
                    &xml.el("link", &j.child.link, &[]),
                    format!("is the child of two joints, '{}' and '{}': a URDF is a tree (each link has one parent joint); give one of them another child", other.name, j.name),
                ));
            }
        }

        // The root: walk up from the first motor joint (a loop shows as a revisit).
        let first_motor = by_name[ext.motors[0].joint.as_str()];
        let walk_up = |start: &'r str| -> std::result::Result<&'r str, Vec<&'r str>> {
            let mut seen: Vec<&str> = Vec::new();
            let mut at = start;
            while let Some(j) = parent_joint.get(at) {
                if seen.contains(&j.name.as_str()) {
                    let from = seen.iter().position(|n| *n == j.name).unwrap();
                    return Err(seen[from..].to_vec());
                }
                seen.push(j.name.as_str());
                at = j.parent.link.as_str();
            }
            Ok(at)
        };
        let loop_err = |cycle: Vec<&str>| {
            xml.err(
                &xml.el("joint", cycle[0], &[]),
                format!(
                    "the joints {} → {} form a loop (each joint's parent link is the next one's child): a URDF is a tree hanging from one root link; break the loop",
                    cycle.join(" → "),
                    cycle[0]
                ),
            )
        };
        let root = walk_up(first_motor.parent.link.as_str()).map_err(loop_err)?;
        // Every link must hang from that root.
        let link_order: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for l in &link_order {
            match walk_up(l) {
                Err(cycle) => return Err(loop_err(cycle)),
                Ok(r) if r != root => {
                    return Err(xml.err(
                        &xml.el("link", r, &[]),
                        format!(
                            "is not connected to the arm, whose root link is '{root}' (no joint has '{r}' as its child, so the file has two roots): connect it by a <joint> (type=\"fixed\" for a rigidly attached part) or remove it"
                        ),
                    ))
                }
                Ok(_) => {}
            }
        }

        // Rigid bodies: each link's placement in the body it belongs to, from the root down.
        let joints: Vec<&urdf_rs::Joint> = robot.joints.iter().collect();
        let mut placement: HashMap<&str, Placement> = HashMap::new();
        placement.insert(
            root,
            Placement {
                body: root,
                pose: None,
            },
        );
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            for j in joints.iter().filter(|j| j.parent.link == l) {
                let child = j.child.link.as_str();
                let p = if is_moving(j) {
                    Placement {
                        body: child,
                        pose: None,
                    }
                } else {
                    let here = &placement[l];
                    let origin = Pose::of(&j.origin);
                    Placement {
                        body: here.body,
                        pose: Some(here.pose.map_or(origin, |p| p.then(&origin))),
                    }
                };
                placement.insert(child, p);
                stack.push(child);
            }
        }

        Ok(Loader {
            xml,
            ext,
            source,
            links,
            link_order,
            joints,
            root,
            placement,
            roles,
        })
    }

    fn build(self, opts: &UrdfOptions) -> Result<ArmDescription> {
        let xml = self.xml;
        let chain = self.chain()?;
        // Each link's shapes, read once (a mesh is a file read).
        let mut shapes = HashMap::new();
        for l in &self.link_order {
            shapes.insert(*l, self.shapes(self.links[l])?);
        }
        let mut stages = Vec::with_capacity(chain.len() / 2);
        for pair in chain.chunks(2) {
            let (mj, fj) = (pair[0], pair[1]);
            let motor = self.joint_desc(mj)?;
            let flex = self.joint_desc(fj)?;
            check_coaxial(&motor, &flex, xml)?;
            let hub = self.body(&motor.child, &shapes)?;
            let link = self.body(&flex.child, &shapes)?;
            let (beq, coulomb) = self.damping(mj, true)?;
            let (flex_damping, _) = self.damping(fj, false)?;
            for (b, axis, j) in [(&hub, &motor.axis, mj), (&link, &flex.axis, fj)] {
                let i = b.inertia_about_axis(axis);
                if !(i > 0.0) {
                    return Err(xml.err(
                        &xml.el("link", &b.name, &["inertial"]),
                        format!("the body's inertia about the axis of joint '{}' is {i} kg m²: it must be > 0", j.name),
                    ));
                }
            }
            let m = &self.ext.motors[self.roles[mj.name.as_str()].1];
            let s = &self.ext.springs[self.roles[fj.name.as_str()].1];
            debug_assert_eq!(
                (m.joint.as_str(), s.joint.as_str()),
                (mj.name.as_str(), fj.name.as_str())
            );
            stages.push(StageDesc {
                motor_joint: motor,
                flex_joint: flex,
                hub,
                link,
                motor: m.desc.clone(),
                beq,
                coulomb: CoulombFriction {
                    torque: coulomb,
                    velocity_scale: DEFAULT_COULOMB_VELOCITY,
                },
                flex_damping,
                stiffness: s.stiffness,
                rest_angle: s.rest_angle,
            });
        }
        let tip = self.tip(stages.last().expect("the chain has ≥ 1 stage"))?;
        for (l, (_, line)) in &self.ext.densities {
            if !self.links.contains_key(l.as_str()) {
                return Err(xml.err(
                    &format!("flexarm:density link= (line {line})"),
                    format!("no <link name=\"{l}\">: name a link of this file"),
                ));
            }
        }
        let warnings = self.geometry_warnings(&shapes)?;
        if opts.strict_geometry {
            if let Some(w) = warnings.first() {
                return Err(Error::urdf(
                    self.source,
                    "collision",
                    format!("{w} (an error under --strict)"),
                ));
            }
        }
        Ok(ArmDescription {
            source: self.source.to_string(),
            robot_name: xml
                .doc
                .root_element()
                .attribute("name")
                .unwrap_or_default()
                .to_string(),
            base: self.root.to_string(),
            gravity: self
                .ext
                .gravity
                .unwrap_or(Vector3::new(0.0, 0.0, -STANDARD_GRAVITY)),
            stages,
            tip,
            warnings,
        })
    }

    /// The moving joints from the root outwards, checked to be one unbranched chain that
    /// alternates motor, flex, motor, flex, … (an even number of joints).
    fn chain(&self) -> Result<Vec<&'r urdf_rs::Joint>> {
        let xml = self.xml;
        let mut chain: Vec<&urdf_rs::Joint> = Vec::new();
        let mut body = self.root;
        loop {
            let out: Vec<&urdf_rs::Joint> = self
                .joints
                .iter()
                .copied()
                .filter(|j| is_moving(j) && self.placement[j.parent.link.as_str()].body == body)
                .collect();
            let j = match out.as_slice() {
                [] => break,
                [j] => *j,
                [a, b, ..] => {
                    return Err(xml.err(
                        &xml.el("joint", &b.name, &[]),
                        format!(
                            "the body '{body}' has two moving child joints, '{}' and '{}': flexarm's arm is one serial chain (motor 1, flex 1, motor 2, flex 2, …), not a branching tree; remove the branch or make it type=\"fixed\"",
                            a.name, b.name
                        ),
                    ))
                }
            };
            let k = chain.len();
            let stage = k / 2 + 1;
            let want = if k % 2 == 0 { Role::Motor } else { Role::Flex };
            let role = self.roles.get(j.name.as_str()).map(|r| r.0);
            let el = xml.el("joint", &j.name, &[]);
            let before = match chain.last() {
                Some(p) => format!("follows joint '{}'", p.name),
                None => format!("is the first moving joint from the root '{}'", self.root),
            };
            match (want, role) {
                (Role::Motor, Some(Role::Motor)) | (Role::Flex, Some(Role::Flex)) => {}
                (Role::Motor, Some(Role::Flex)) => {
                    return Err(xml.err(
                        &el,
                        format!("a flex joint before its motor: this joint {before}, so it must be stage {stage}'s motor joint, but <flexarm:spring> names it; the chain alternates motor, flex, motor, flex, … from the root (each stage: motor joint → hub → coaxial flex joint → link)"),
                    ))
                }
                (Role::Flex, Some(Role::Motor)) => {
                    return Err(xml.err(
                        &el,
                        format!("two motor joints in a row: this motor joint {before}, stage {stage}'s motor joint; put stage {stage}'s flex joint (named by a <flexarm:spring>) between them"),
                    ))
                }
                (Role::Motor, None) => {
                    return Err(xml.err(
                        &el,
                        format!("this joint {before}, so it is stage {stage}'s motor joint, but no <flexarm:motor joint=\"{}\"> names it: add one (or make the joint type=\"fixed\")", j.name),
                    ))
                }
                (Role::Flex, None) => {
                    return Err(xml.err(
                        &el,
                        format!("this joint {before} (stage {stage}'s motor joint), so it is stage {stage}'s flex joint, but no <flexarm:spring joint=\"{}\"> names it: add one with its stiffness (N m/rad)", j.name),
                    ))
                }
            }
            chain.push(j);
            body = j.child.link.as_str();
        }
        match chain.last() {
            None => Err(xml.err(
                "joint",
                format!("no moving joint hangs from the root link '{}': add stage 1's motor joint (named by <flexarm:motor>) with the root as its parent", self.root),
            )),
            Some(last) if chain.len() % 2 == 1 => Err(xml.err(
                &xml.el("joint", &last.name, &[]),
                format!("stage {}'s motor joint has no flex joint after it: add a coaxial flex joint (named by a <flexarm:spring>) from '{}' to the stage's link", chain.len() / 2 + 1, last.child.link),
            )),
            Some(_) => {
                // Every extension element names a joint of the chain (the chain holds every moving
                // joint reachable from the root, and every link is reachable).
                Ok(chain)
            }
        }
    }

    /// The joint with its origin expressed in the frame of the rigid body its parent link belongs
    /// to (fixed joints above it composed in).
    fn joint_desc(&self, j: &urdf_rs::Joint) -> Result<JointDesc> {
        let xml = self.xml;
        let limits = match j.joint_type {
            urdf_rs::JointType::Continuous => None,
            _ => {
                if !xml.has_child("joint", &j.name, "limit") {
                    return Err(xml.err(
                        &xml.el("joint", &j.name, &[]),
                        "type=\"revolute\" with no <limit>: URDF then means limits [0, 0] and the joint is locked; use type=\"continuous\" for an unlimited joint, or give <limit lower=\"…\" upper=\"…\" effort=\"…\" velocity=\"…\"/>",
                    ));
                }
                if !(j.limit.lower < j.limit.upper) {
                    return Err(xml.err(
                        &xml.el("joint", &j.name, &["limit"]),
                        format!(
                            "lower = {} is not below upper = {}: the joint could not move",
                            j.limit.lower, j.limit.upper
                        ),
                    ));
                }
                Some((j.limit.lower, j.limit.upper))
            }
        };
        let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        let n = a.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(xml.err(
                &xml.el("joint", &j.name, &["axis"]),
                "the axis is zero: give a direction such as xyz=\"0 0 1\"",
            ));
        }
        let here = &self.placement[j.parent.link.as_str()];
        let origin = Pose::of(&j.origin);
        let origin = here.pose.map_or(origin, |p| p.then(&origin));
        Ok(JointDesc {
            name: j.name.clone(),
            parent: here.body.to_string(),
            child: j.child.link.clone(),
            origin_xyz: origin.p,
            origin_rot: origin.r,
            axis: a / n,
            limits,
        })
    }

    /// `<dynamics damping>` (viscous, N m s/rad) and `friction` (Coulomb, N m; URDF's
    /// "physical static friction"), 0 when absent. Friction is taken on a motor joint
    /// (`motor`) and refused on a flexible one.
    fn damping(&self, j: &urdf_rs::Joint, motor: bool) -> Result<(f64, f64)> {
        let Some(d) = j.dynamics.as_ref() else {
            return Ok((0.0, 0.0));
        };
        let el = self.xml.el("joint", &j.name, &["dynamics"]);
        if !(d.damping.is_finite() && d.damping >= 0.0) {
            return Err(self.xml.err(
                &el,
                format!(
                    "damping = {}: must be a finite number ≥ 0 (N m s/rad)",
                    d.damping
                ),
            ));
        }
        if !(d.friction.is_finite() && d.friction >= 0.0) {
            return Err(self.xml.err(
                &el,
                format!(
                    "friction = {}: must be a finite number ≥ 0 (the Coulomb friction torque, N m)",
                    d.friction
                ),
            ));
        }
        if d.friction != 0.0 && !motor {
            return Err(self.xml.err(
                &el,
                format!("friction = {}: flexarm models Coulomb friction on motor joints only (a flexible joint has viscous damping); set friction=\"0\" or leave it out", d.friction),
            ));
        }
        Ok((d.damping, d.friction))
    }

    /// The rigid body whose frame is link `name`: that link and every link fixed to it, merged.
    /// `shapes`: every link's collision shapes in its own frame ([`Loader::shapes`]).
    fn body(&self, name: &str, shapes: &HashMap<&str, Vec<ShapeDesc>>) -> Result<BodyDesc> {
        let mut parts = Vec::new();
        let mut collision = Vec::new();
        for l in &self.link_order {
            let p = &self.placement[l];
            if p.body != name {
                continue;
            }
            for mut s in shapes[l].iter().cloned() {
                if let Some(pose) = p.pose {
                    s.xyz = pose.p + pose.r * s.xyz;
                    s.rot = pose.r * s.rot;
                }
                collision.push(s);
            }
            if !self.xml.has_child("link", l, "inertial") {
                continue;
            }
            let b = body_desc(self.links[l], self.xml)?;
            parts.push(match p.pose {
                None => b,
                Some(pose) => BodyDesc::new(
                    &b.name,
                    b.mass,
                    pose.p + pose.r * b.com,
                    pose.r.matrix() * b.inertia * pose.r.matrix().transpose(),
                ),
            });
        }
        let merged = match parts.len() {
            0 => return Err(self.xml.err(
                &self.xml.el("link", name, &[]),
                "a moving link has no mass: give it an <inertial> (or fix a part with one to it)",
            )),
            // A single part is used as read (the shipped SRV02 file loads bit for bit as before).
            1 if parts[0].name == name => parts.pop().unwrap(),
            _ => BodyDesc::merge(name, &parts),
        };
        Ok(BodyDesc {
            collision,
            ..merged
        })
    }

    /// A link's `<collision>` elements as shapes in the link's frame (meshes read from their
    /// files, relative to the URDF's folder).
    fn shapes(&self, link: &urdf_rs::Link) -> Result<Vec<ShapeDesc>> {
        let mut out = Vec::new();
        for (k, c) in link.collision.iter().enumerate() {
            let el = format!(
                "{}, <collision> #{}",
                self.xml.el("link", &link.name, &[]),
                k + 1
            );
            let bad = |what: &str, v: f64| {
                self.xml.err(
                    &el,
                    format!("geometry {what} = {v} m: must be a finite number > 0"),
                )
            };
            let pos = |what: &str, v: f64| {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(bad(what, v))
                }
            };
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => {
                    for (i, v) in size.0.iter().enumerate() {
                        pos(&format!("box size[{i}]"), *v)?;
                    }
                    Shape::Box {
                        size: Vector3::from(size.0),
                    }
                }
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: pos("cylinder radius", *radius)?,
                    length: pos("cylinder length", *length)?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                    radius: pos("capsule radius", *radius)?,
                    length: pos("capsule length", *length)?,
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere {
                    radius: pos("sphere radius", *radius)?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = scale.map_or([1.0; 3], |s| s.0);
                    let (vertices, triangles) = super::mesh::read(filename, self.source, scale)
                        .map_err(|m| self.xml.err(&el, m))?;
                    Shape::Mesh {
                        file: filename.clone(),
                        vertices,
                        triangles,
                    }
                }
            };
            let pose = Pose::of(&c.origin);
            out.push(ShapeDesc {
                shape,
                xyz: pose.p,
                rot: pose.r,
                link: link.name.clone(),
            });
        }
        Ok(out)
    }

    /// For every link with both `<inertial>` and `<collision>`: the mass properties of the
    /// geometry ([`super::shape::mass_properties`]) at the link's density (`<flexarm:density>`, or mass / volume) against the
    /// inertial. A mass, COM or inertia that differs by more than [`GEOMETRY_TOL`] is a warning
    /// naming the link and both values.
    fn geometry_warnings(&self, shapes: &HashMap<&str, Vec<ShapeDesc>>) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for l in &self.link_order {
            let link = self.links[l];
            if link.collision.is_empty() || !self.xml.has_child("link", l, "inertial") {
                continue;
            }
            let b = body_desc(link, self.xml)?;
            let shapes = &shapes[l];
            let volume: f64 = shapes.iter().map(|s| s.shape.volume()).sum();
            let (rho, how) = match self.ext.densities.get(*l) {
                Some((rho, _)) => (*rho, format!("<flexarm:density> {rho} kg/m³")),
                None => (
                    b.mass / volume,
                    format!(
                        "{:.6e} kg/m³ implied by <mass> {} kg over the geometry's {volume:.6e} m³",
                        b.mass / volume,
                        b.mass
                    ),
                ),
            };
            let Some(super::shape::MassProperties {
                mass: m,
                com: c,
                inertia: i,
            }) = super::shape::mass_properties(shapes, rho)
            else {
                out.push(format!("{}: link '{l}': its <collision> geometry encloses no volume (a mesh that is not closed?), so there are no mass properties to check; its <inertial> is used as written", self.source));
                continue;
            };
            if let Some(diff) = geometry_mismatch(&b, m, &c, &i) {
                let d = |m: &Matrix3<f64>| {
                    format!(
                        "[{:.6e} {:.6e} {:.6e} | {:.6e} {:.6e} {:.6e}]",
                        m[(0, 0)],
                        m[(1, 1)],
                        m[(2, 2)],
                        m[(0, 1)],
                        m[(0, 2)],
                        m[(1, 2)]
                    )
                };
                out.push(format!(
                    "{}: link '{l}': its <collision> geometry disagrees with its <inertial> by {diff} (tolerance {:.0} %): the geometry at density {how} gives mass {m:.6} kg, COM [{:.6} {:.6} {:.6}] m, inertia [ixx iyy izz | ixy ixz iyz] {} kg m²; the <inertial> says mass {:.6} kg, COM [{:.6} {:.6} {:.6}] m, inertia {} kg m². Fix the <inertial> or the geometry (the dynamics use the <inertial>)",
                    self.source,
                    GEOMETRY_TOL * 100.0,
                    c.x, c.y, c.z, d(&i), b.mass, b.com.x, b.com.y, b.com.z, d(&b.inertia)
                ));
            }
        }
        Ok(out)
    }

    /// `<flexarm:tip link=…>`: the tip link's frame origin in the last link's frame.
    fn tip(&self, last: &StageDesc) -> Result<Option<Vector3<f64>>> {
        let Some((link, line)) = &self.ext.tip else {
            return Ok(None);
        };
        let el = format!("flexarm:tip link= (line {line})");
        let Some(p) = self.placement.get(link.as_str()) else {
            return Err(self.xml.err(
                &el,
                format!("no <link name=\"{link}\">: name a link fixed to the last link '{}' (its frame origin is the tip point)", last.link.name),
            ));
        };
        if p.body != last.link.name {
            return Err(self.xml.err(
                &el,
                format!(
                    "link '{link}' is not fixed to the last link '{}' (it moves with '{}'): the tip must be the last link or a link joined to it by fixed joints; attach '{link}' to '{}' with a type=\"fixed\" joint",
                    last.link.name, p.body, last.link.name
                ),
            ));
        }
        Ok(Some(p.pose.map_or(Vector3::zeros(), |pose| pose.p)))
    }
}

/// How far a link's geometry may be from its `<inertial>` before the loader warns: 5 %
/// relative in mass, in the inertia tensor (Frobenius norm) and in the COM (against the radius
/// of gyration √(tr I / 2m)). Hand-made geometry approximates a real part to a few per cent; a
/// factor 2 is a unit or formula slip.
pub const GEOMETRY_TOL: f64 = 0.05;

/// The largest relative difference between `b` and geometry mass properties (m, c, i), as text,
/// if it exceeds [`GEOMETRY_TOL`].
fn geometry_mismatch(b: &BodyDesc, m: f64, c: &Vector3<f64>, i: &Matrix3<f64>) -> Option<String> {
    let gyration = (b.inertia.trace() / (2.0 * b.mass)).sqrt();
    let worst = [
        ("mass", (m - b.mass).abs() / b.mass),
        ("COM", (c - b.com).norm() / gyration),
        ("inertia", (i - b.inertia).norm() / b.inertia.norm()),
    ]
    .into_iter()
    .fold(("", 0.0), |a, x| if x.1 > a.1 { x } else { a });
    (worst.1 > GEOMETRY_TOL).then(|| format!("{:.1} % in {}", worst.1 * 100.0, worst.0))
}

fn rotation(rpy: &urdf_rs::Vec3) -> Rotation3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// The flex joint must turn about the motor axis: parallel axes, and the flex joint's origin on
/// the motor axis. Anything else is a different (non-planar or eccentric) arm that the per-stage
/// 4-state model does not describe.
fn check_coaxial(motor: &JointDesc, flex: &JointDesc, xml: &Xml) -> Result<()> {
    // Everything in the hub frame (= motor joint frame).
    let motor_axis = motor.axis;
    let flex_axis = flex.origin_rot * flex.axis;
    let off = flex.origin_xyz;
    let radial = off - motor_axis * off.dot(&motor_axis);
    if motor_axis.cross(&flex_axis).norm() > COAXIAL_TOL || radial.norm() > COAXIAL_TOL {
        return Err(xml.err(
            &xml.el("joint", &flex.name, &[]),
            format!(
                "not coaxial with the motor joint '{}' (axes in the hub frame {:?} and {:?}, origin {:.3e} m off the axis): flexarm supports only the coaxial rotary flexible joint; align <axis> and put <origin xyz> on the motor axis",
                motor.name,
                motor_axis.as_slice(),
                flex_axis.as_slice(),
                radial.norm()
            ),
        ));
    }
    Ok(())
}

/// One link's own `<inertial>` in its link frame: mass > 0 and a positive definite tensor.
fn body_desc(link: &urdf_rs::Link, xml: &Xml) -> Result<BodyDesc> {
    let m = link.inertial.mass.value;
    if !(m.is_finite() && m > 0.0) {
        return Err(xml.err(
            &xml.el("link", &link.name, &["inertial", "mass"]),
            format!("mass = {m} kg: an <inertial> needs a mass > 0 (a massless frame, such as a tip marker, has no <inertial> at all)"),
        ));
    }
    let i = &link.inertial.inertia;
    let local = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    // Positive definite ⇔ a Cholesky factor exists; this rejects zero or negative moments.
    if local.iter().any(|v| !v.is_finite()) || local.cholesky().is_none() {
        return Err(xml.err(
            &xml.el("link", &link.name, &["inertial", "inertia"]),
            format!(
                "ixx={} iyy={} izz={} (ixy={} ixz={} iyz={}) kg m² is not positive definite: every principal moment must be > 0 (a zero or negative moment is not a physical body; check signs and units)",
                i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz
            ),
        ));
    }
    let r = rotation(&link.inertial.origin.rpy);
    let o = &link.inertial.origin.xyz;
    Ok(BodyDesc::new(
        &link.name,
        m,
        Vector3::new(o[0], o[1], o[2]),
        r.matrix() * local * r.matrix().transpose(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The embedded URDF gives exactly the paper's Table 1 and the 4-state coefficients
    /// computed by hand from it. Tolerance 1e-9 relative: the inputs are exact decimals, so only
    /// round-off of a few operations separates the two.
    #[test]
    fn embedded_urdf_gives_paper_coefficients() {
        let d = ArmDescription::srv02();
        let p = &d.lumped().expect("one stage");
        let paper = crate::model::ArmParams::paper();
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(p.jeq, paper.jeq) < 1e-9, "Jeq {}", p.jeq);
        assert!(
            rel(p.jarm, paper.jarm) < 1e-9,
            "Jarm {} (off-axis COM + parallel axis)",
            p.jarm
        );
        assert_eq!(
            (p.beq, p.ks, p.km, p.kg, p.kt, p.rm, p.eta_m, p.eta_g),
            (0.015, 1.3, 0.0077, 70.0, 0.00767, 2.6, 0.69, 0.90)
        );
        let c = p.coefficients();
        // By hand: a1 = −1.3/0.0033, b1 = 1.3/0.0018,
        // F1 = (0.015·2.6 + 0.69·0.9·0.00767·0.0077·4900)/(0.0018·2.6), F2 = 0.69·0.9·0.00767·70/(0.0018·2.6).
        let f1 = (0.015 * 2.6 + 0.69 * 0.9 * 0.00767 * 0.0077 * 4900.0) / (0.0018 * 2.6);
        let f2 = 0.69 * 0.9 * 0.00767 * 70.0 / (0.0018 * 2.6);
        assert!(rel(c.a1, -393.939_393_939_393_9) < 1e-9, "a1 {}", c.a1);
        assert!(rel(c.b1, 722.222_222_222_222_2) < 1e-9, "b1 {}", c.b1);
        assert!(
            rel(c.f1, f1) < 1e-9 && rel(c.f1, 46.7330) < 1e-5,
            "F1 {}",
            c.f1
        );
        assert!(
            rel(c.f2, f2) < 1e-9 && rel(c.f2, 71.2425) < 1e-5,
            "F2 {}",
            c.f2
        );
    }

    /// Merging two point-like parts: 1 kg at x = 0 and 3 kg at x = 1 m have their COM at
    /// x = 0.75 m and, about the z axis through it, I = 1·0.75² + 3·0.25² = 0.75 kg m²
    /// (tolerance: a few round-offs of O(1) numbers).
    #[test]
    fn merge_is_the_parallel_axis_theorem() {
        let p = |m: f64, x: f64| BodyDesc::new("p", m, Vector3::new(x, 0.0, 0.0), Matrix3::zeros());
        let b = BodyDesc::merge("b", &[p(1.0, 0.0), p(3.0, 1.0)]);
        assert_eq!(b.mass, 4.0);
        assert!((b.com.x - 0.75).abs() < 1e-15);
        assert!((b.inertia[(2, 2)] - 0.75).abs() < 1e-14);
        assert!((b.inertia[(1, 1)] - 0.75).abs() < 1e-14);
        assert!(b.inertia[(0, 0)].abs() < 1e-15);
    }
}
