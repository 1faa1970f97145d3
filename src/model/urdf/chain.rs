//! The moving joints: the chain from the root (motor, flex, motor, flex, …), each joint's
//! origin in its parent body's frame, limits, damping and friction, and the coaxiality of each
//! stage's flex joint with its motor joint.

use nalgebra::Vector3;

use super::loader::{is_moving, Loader, Pose, Role};
use super::xml::Xml;
use crate::error::Result;
use crate::model::arm::JointDesc;

/// Tolerance for "parallel" and "on the axis" in the coaxiality check: axes are unit vectors and
/// offsets are in metres, so 1e-9 accepts round-off of hand-typed values and rejects any real
/// misalignment.
const COAXIAL_TOL: f64 = 1e-9;

impl<'a, 'r> Loader<'a, 'r>
where
    'a: 'r,
{
    /// The moving joints from the root outwards, checked to be one unbranched chain that
    /// alternates motor, flex, motor, flex, … (an even number of joints).
    pub(super) fn chain(&self) -> Result<Vec<&'r urdf_rs::Joint>> {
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
    pub(super) fn joint_desc(&self, j: &urdf_rs::Joint) -> Result<JointDesc> {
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
    pub(super) fn damping(&self, j: &urdf_rs::Joint, motor: bool) -> Result<(f64, f64)> {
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
}

/// The flex joint must turn about the motor axis: parallel axes, and the flex joint's origin on
/// the motor axis. Anything else is a different (non-planar or eccentric) arm that the per-stage
impl<'r> Loader<'_, 'r> {
    /// Stage j's motor and flex joints (`mj`, `fj`), checked to be coaxial.
    pub(super) fn stage_joints(
        &self,
        mj: &'r urdf_rs::Joint,
        fj: &'r urdf_rs::Joint,
    ) -> Result<(JointDesc, JointDesc)> {
        let (motor, flex) = (self.joint_desc(mj)?, self.joint_desc(fj)?);
        check_coaxial(&motor, &flex, self.xml)?;
        Ok((motor, flex))
    }
}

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
