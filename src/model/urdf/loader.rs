//! The loader: the tree indexed and checked (unique names, one root, no loop, every link
//! hanging from the root), each link placed in the rigid body it belongs to (fixed joints
//! merged), then the chain's stages assembled into the [`ArmDescription`]. The chain and its
//! joints are read in `super::chain`, the bodies in `super::bodies`, the geometry check in
//! `super::geometry`.

use std::collections::HashMap;

use nalgebra::{Rotation3, Vector3};

use super::extensions::Extensions;
use super::xml::Xml;
use super::UrdfOptions;
use crate::error::{Error, Result};
use crate::model::arm::{
    ArmDescription, CoulombFriction, StageDesc, DEFAULT_COULOMB_VELOCITY, STANDARD_GRAVITY,
};

/// A rigid transform: frame B in frame A, x_A = p + R x_B.
#[derive(Clone, Copy)]
pub(super) struct Pose {
    pub(super) p: Vector3<f64>,
    pub(super) r: Rotation3<f64>,
}

impl Pose {
    pub(super) fn of(o: &urdf_rs::Pose) -> Self {
        Pose {
            p: Vector3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
            r: rotation(&o.rpy),
        }
    }

    /// self ∘ inner: the frame of `inner` (given in self's child frame) in self's parent frame.
    pub(super) fn then(&self, inner: &Pose) -> Pose {
        Pose {
            p: self.p + self.r * inner.p,
            r: self.r * inner.r,
        }
    }
}

/// Where a link sits: the rigid body it belongs to (the link that a moving joint carries, or the
/// root) and its frame in that body's frame (`None`: it is that link, no arithmetic).
pub(super) struct Placement<'r> {
    pub(super) body: &'r str,
    pub(super) pose: Option<Pose>,
}

/// The role a moving joint plays in the chain.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Role {
    Motor,
    Flex,
}

pub(super) struct Loader<'a, 'r> {
    pub(super) xml: &'a Xml<'a, 'a>,
    pub(super) ext: &'a Extensions,
    pub(super) source: &'a str,
    pub(super) links: HashMap<&'r str, &'r urdf_rs::Link>,
    /// Document order of the links (sums over merged parts run in this order).
    pub(super) link_order: Vec<&'r str>,
    pub(super) joints: Vec<&'r urdf_rs::Joint>,
    pub(super) root: &'r str,
    pub(super) placement: HashMap<&'r str, Placement<'r>>,
    pub(super) roles: HashMap<&'a str, (Role, usize)>,
}

pub(super) fn is_moving(j: &urdf_rs::Joint) -> bool {
    matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
    )
}

pub(super) fn type_name(t: &urdf_rs::JointType) -> &'static str {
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
    pub(super) fn new(
        xml: &'a Xml<'a, 'a>,
        ext: &'a Extensions,
        robot: &'r urdf_rs::Robot,
    ) -> Result<Self> {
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

    pub(super) fn build(self, opts: &UrdfOptions) -> Result<ArmDescription> {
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
            let (motor, flex) = self.stage_joints(mj, fj)?;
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

pub(super) fn rotation(rpy: &urdf_rs::Vec3) -> Rotation3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
}
