//! The immutable model of the N-stage chain: 2N rigid bodies in series, one revolute DoF each.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::error::{Error, Result};
use crate::model::{ArmDescription, BodyDesc, JointDesc, MotorDesc, StageDesc};

/// Tolerance for "parallel", "on the axis", "orthonormal" and "symmetric" in the checks of
/// [`ChainModel::new`]: axes are unit vectors, offsets are in metres and inertias are compared
/// relative to their own size, so 1e-9 accepts round-off of hand-typed or generated values and
/// rejects any real misalignment or asymmetry.
const GEOMETRY_TOL: f64 = 1e-9;

/// One body of the chain with its joint, in the body's *z-axis frame*: the joint frame rotated
/// (a fixed rotation Q with Q e_z = axis, chosen once) so that the joint axis is +z. The joint
/// rotation is then Rz(q), which the kinematics applies to two columns instead of building a
/// Rodrigues matrix. Everything the body carries (COM, inertia, the next joint's origin, the
/// tip) is re-expressed in that frame.
#[derive(Clone, Debug)]
pub(crate) struct Body {
    /// Parent z-axis frame ← this body's z-axis frame at q = 0: R0' = Q_pᵀ R0 Q.
    pub rot0: Matrix3<f64>,
    /// The joint's origin in the parent's z-axis frame, m.
    pub pos0: Vector3<f64>,
    /// kg.
    pub mass: f64,
    /// COM in this body's z-axis frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the COM in this body's z-axis frame, kg m².
    pub inertia: Matrix3<f64>,
}

/// What the generalized forces of one stage need (the symbols of
/// [`super::generalized_forces`]).
#[derive(Clone, Debug)]
pub(crate) struct StageForces {
    pub motor: MotorDesc,
    /// Beq, N m s/rad.
    pub beq: f64,
    /// Coulomb friction on the motor DoF, −Fc tanh(θ̇/ωs) (N m).
    pub coulomb: crate::model::CoulombFriction,
    /// Bf, N m s/rad.
    pub flex_damping: f64,
    /// Kj, N m/rad.
    pub stiffness: f64,
    /// αj0, rad.
    pub rest_angle: f64,
    /// Jarm,j: link j's inertia about its flex axis ([`StageDesc::lumped`]), kg m². The
    /// disturbance TLj (rad/s²) acts as the torque Jarm,j·TLj on the link.
    pub jarm: f64,
}

/// The chain as the rigid-body algorithms see it (Pinocchio's `Model`): immutable, shared by
/// every run (`Arc<ChainModel>`), built once from an [`ArmDescription`].
///
/// Topology: 2N bodies in series, 0-based stage j → body 2j = hub j on the motor joint θj
/// (parent: body 2j − 1, link j − 1, or the fixed base for j = 0) and body 2j + 1 = link j on
/// the flex joint αj (parent: hub j). Generalized coordinates q = [θ0, α0, θ1, α1, …] (rad),
/// velocities v = q̇ (rad/s), one revolute DoF per body.
///
/// Per body: the fixed parent → joint transform at zero angle (`JointDesc::origin_xyz`,
/// `origin_rot`), the unit axis, mass, COM and inertia about the COM (`BodyDesc`). Per DoF: the
/// armature (Kg²·Jm on motor DoFs, 0 on flex DoFs), added to the mass matrix's diagonal. Per
/// stage: the motor, Beq, Bf, Kj, αj0 and Jarm,j. The gravity vector g (m/s², world = base
/// frame). The tip point: `ArmDescription::tip` in the last link's frame if the description
/// names one, else the last link's COM.
#[derive(Clone, Debug)]
pub struct ChainModel {
    pub(crate) bodies: Vec<Body>,
    pub(crate) armature: Vec<f64>,
    pub(crate) stages: Vec<StageForces>,
    pub(crate) gravity: Vector3<f64>,
    /// In the last body's z-axis frame, m.
    pub(crate) tip: Vector3<f64>,
    tip_is_com: bool,
    body_names: Vec<String>,
    joint_names: Vec<String>,
    source: String,
}

impl ChainModel {
    /// Builds the model of `desc`, checking that the chain is one it can represent: N ≥ 1
    /// stages connected base → hub 1 → link 1 → hub 2 → …; every joint with a finite origin, an
    /// orthonormal rotation and a non-zero axis; each flex joint coaxial with its motor joint
    /// (same direction, origin on the motor axis: otherwise yj = θj + αj is not link j's angle);
    /// every body with a finite mass ≥ 0, a finite COM and a symmetric positive semi-definite
    /// inertia, and a positive inertia about its own joint axis (plus the armature on a motor
    /// DoF), which makes the mass matrix positive definite at every q; finite motor constants
    /// with Rm > 0 and Jm ≥ 0; Beq, Bf, Kj ≥ 0; a finite gravity, rest angle and tip. A
    /// violation is an `Error::Urdf` naming the element and the fix.
    pub fn new(desc: &ArmDescription) -> Result<ChainModel> {
        let src = desc.source.as_str();
        if desc.stages.is_empty() {
            return Err(Error::urdf(
                src,
                "robot",
                "the arm has no stage: give at least one motor joint → hub → flex joint → link",
            ));
        }
        if !desc.gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::urdf(
                src,
                "robot",
                format!("gravity {:?} m/s² is not finite", desc.gravity.as_slice()),
            ));
        }
        let n = desc.stages.len();
        let mut bodies = Vec::with_capacity(2 * n);
        let mut armature = Vec::with_capacity(2 * n);
        let mut stages = Vec::with_capacity(n);
        let mut body_names = Vec::with_capacity(2 * n);
        let mut joint_names = Vec::with_capacity(2 * n);
        // The parent's z-axis frame, as a rotation from the parent's joint frame (identity for
        // the base, whose frame is the world frame).
        let mut q_parent = Matrix3::identity();
        let mut parent_name = desc.base.as_str();
        for s in &desc.stages {
            check_stage(s, parent_name, src)?;
            let arm = s.motor.armature();
            for (joint, body, armature_dof) in
                [(&s.motor_joint, &s.hub, arm), (&s.flex_joint, &s.link, 0.0)]
            {
                let axis = joint.axis / joint.axis.norm();
                check_body(body, joint, &axis, armature_dof, src)?;
                let q = z_frame(&axis);
                bodies.push(Body {
                    rot0: q_parent.transpose() * joint.origin_rot.matrix() * q,
                    pos0: q_parent.transpose() * joint.origin_xyz,
                    mass: body.mass,
                    com: q.transpose() * body.com,
                    inertia: q.transpose() * body.inertia * q,
                });
                armature.push(armature_dof);
                body_names.push(body.name.clone());
                joint_names.push(joint.name.clone());
                q_parent = q;
            }
            stages.push(StageForces {
                motor: s.motor.clone(),
                beq: s.beq,
                coulomb: s.coulomb,
                flex_damping: s.flex_damping,
                stiffness: s.stiffness,
                rest_angle: s.rest_angle,
                jarm: s.lumped().jarm,
            });
            parent_name = s.link.name.as_str();
        }
        let last = &desc.stages[n - 1].link;
        let (tip, tip_is_com) = match desc.tip {
            Some(t) if t.iter().all(|v| v.is_finite()) => (t, false),
            Some(t) => {
                return Err(Error::urdf(
                    src,
                    "flexarm:tip",
                    format!("the tip point {:?} m is not finite", t.as_slice()),
                ))
            }
            None => (last.com, true),
        };
        Ok(ChainModel {
            bodies,
            armature,
            stages,
            gravity: desc.gravity,
            tip: q_parent.transpose() * tip,
            tip_is_com,
            body_names,
            joint_names,
            source: desc.source.clone(),
        })
    }

    /// N, the number of stages.
    pub fn n_stages(&self) -> usize {
        self.stages.len()
    }

    /// 2N, the number of bodies = DoFs.
    pub fn n_dof(&self) -> usize {
        self.bodies.len()
    }

    /// Per DoF the armature added to the mass matrix's diagonal, kg m² (Kg²·Jm on motor DoFs,
    /// 0 on flex DoFs).
    pub fn armature(&self) -> &[f64] {
        &self.armature
    }

    /// g, world frame, m/s².
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Whether the tip point is the last link's COM (the description named no tip).
    pub fn tip_is_com(&self) -> bool {
        self.tip_is_com
    }

    /// Body i's name (hub or link).
    pub fn body_name(&self, i: usize) -> &str {
        &self.body_names[i]
    }

    /// The name of the joint that carries body i.
    pub fn joint_name(&self, i: usize) -> &str {
        &self.joint_names[i]
    }

    /// Where the description came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The motor of stage j.
    pub fn motor(&self, j: usize) -> &MotorDesc {
        &self.stages[j].motor
    }
}

/// A rotation Q with Q e_z = `axis` (unit): the shortest arc, or a half turn about x when the
/// axis is −z.
fn z_frame(axis: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::rotation_between(&Vector3::z(), axis)
        .filter(|r| (r * Vector3::z() - axis).norm() < GEOMETRY_TOL)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), PI))
        .into_inner()
}

fn joint_el(j: &JointDesc) -> String {
    format!("joint name=\"{}\"", j.name)
}

/// Connectivity, finite joint frames, coaxiality and finite force parameters of one stage.
fn check_stage(s: &StageDesc, parent: &str, src: &str) -> Result<()> {
    let (m, f) = (&s.motor_joint, &s.flex_joint);
    let links = [
        (m, "parent", m.parent.as_str(), parent),
        (m, "child", m.child.as_str(), s.hub.name.as_str()),
        (f, "parent", f.parent.as_str(), s.hub.name.as_str()),
        (f, "child", f.child.as_str(), s.link.name.as_str()),
    ];
    for (j, end, have, want) in links {
        if have != want {
            return Err(Error::urdf(
                src,
                &format!("{}><{end}", joint_el(j)),
                format!("link=\"{have}\" but the chain needs \"{want}\" there (base → motor joint → hub → flex joint → link → next motor joint …); fix the joint's <{end} link=…>"),
            ));
        }
    }
    for j in [m, f] {
        let r = j.origin_rot.matrix();
        let orthonormal = (r.transpose() * r - Matrix3::identity()).amax() < GEOMETRY_TOL
            && r.determinant() > 0.0;
        if !j.origin_xyz.iter().all(|v| v.is_finite()) || !orthonormal {
            return Err(Error::urdf(
                src,
                &format!("{}><origin", joint_el(j)),
                format!(
                    "xyz {:?} m must be finite and the rotation a proper rotation (rpy finite)",
                    j.origin_xyz.as_slice()
                ),
            ));
        }
        let n = j.axis.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(Error::urdf(
                src,
                &format!("{}><axis", joint_el(j)),
                format!(
                    "axis {:?} is zero or not finite: give a direction such as xyz=\"0 0 1\"",
                    j.axis.as_slice()
                ),
            ));
        }
    }
    // Coaxiality in the hub frame (the motor joint's frame; the motor axis is fixed in it).
    let am = m.axis / m.axis.norm();
    let af = f.origin_rot * (f.axis / f.axis.norm());
    let off = f.origin_xyz - am * f.origin_xyz.dot(&am);
    if am.cross(&af).norm() > GEOMETRY_TOL || am.dot(&af) < 0.0 || off.norm() > GEOMETRY_TOL {
        return Err(Error::urdf(
            src,
            &joint_el(f),
            format!(
                "not coaxial with the motor joint '{}' (axes in the hub frame {:?} and {:?}, origin {:.3e} m off the motor axis): each stage's flex joint must turn about its motor axis, in the same direction, so that yj = θj + αj is the link's angle; align <axis> and put <origin xyz> on the motor axis",
                m.name,
                am.as_slice(),
                af.as_slice(),
                off.norm()
            ),
        ));
    }
    let mo = &s.motor;
    let consts = [
        mo.kt,
        mo.km,
        mo.rm,
        mo.eta_m,
        mo.eta_g,
        mo.kg,
        mo.input_limit,
    ];
    // A current drive has no armature circuit in its law (τ = ηm ηg Kt Kg I): Rm may be 0.
    let needs_rm = mo.drive == crate::model::Drive::Voltage;
    if !consts.iter().all(|v| v.is_finite()) || (needs_rm && mo.rm <= 0.0) {
        return Err(Error::urdf(
            src,
            "flexarm:motor",
            format!("motor of joint '{}': the constants must be finite and, for a voltage drive, the armature resistance > 0 (Kt {}, Km {}, Rm {}, ηm {}, ηg {}, Kg {}, limit {})", m.name, mo.kt, mo.km, mo.rm, mo.eta_m, mo.eta_g, mo.kg, mo.input_limit),
        ));
    }
    if !(mo.rotor_inertia.is_finite() && mo.rotor_inertia >= 0.0) {
        return Err(Error::urdf(
            src,
            "flexarm:motor",
            format!(
                "motor of joint '{}': rotor inertia {} kg m² must be finite and ≥ 0",
                m.name, mo.rotor_inertia
            ),
        ));
    }
    for (j, what, v, unit) in [
        (m, "damping (Beq)", s.beq, "N m s/rad"),
        (f, "damping (Bf)", s.flex_damping, "N m s/rad"),
        (f, "spring stiffness", s.stiffness, "N m/rad"),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::urdf(
                src,
                &joint_el(j),
                format!("{what} = {v} {unit}: must be finite and ≥ 0"),
            ));
        }
    }
    if !s.rest_angle.is_finite() {
        return Err(Error::urdf(
            src,
            "flexarm:spring",
            format!(
                "joint '{}': rest angle {} rad is not finite",
                f.name, s.rest_angle
            ),
        ));
    }
    Ok(())
}

/// Mass ≥ 0, finite COM, symmetric PSD inertia, positive inertia about the joint axis (with
/// the DoF's armature).
fn check_body(
    b: &BodyDesc,
    joint: &JointDesc,
    axis: &Vector3<f64>,
    armature: f64,
    src: &str,
) -> Result<()> {
    let el = format!("link name=\"{}\"><inertial", b.name);
    if !(b.mass.is_finite() && b.mass >= 0.0 && b.com.iter().all(|v| v.is_finite())) {
        return Err(Error::urdf(
            src,
            &el,
            format!(
                "mass {} kg must be finite and ≥ 0 and the COM {:?} m finite",
                b.mass,
                b.com.as_slice()
            ),
        ));
    }
    let i = &b.inertia;
    let scale = i.amax();
    let symmetric = (i - i.transpose()).amax() <= GEOMETRY_TOL * scale;
    let psd = i.iter().all(|v| v.is_finite())
        && symmetric
        && i.symmetric_eigenvalues().min() >= -GEOMETRY_TOL * scale;
    if !psd {
        return Err(Error::urdf(
            src,
            &format!("{el}><inertia"),
            format!("{i:?} kg m² must be finite, symmetric and positive semi-definite (principal moments ≥ 0)"),
        ));
    }
    // Finite: the mass, COM, inertia and armature were checked above.
    let about_axis = b.inertia_about_axis(axis) + armature;
    if about_axis <= 0.0 {
        return Err(Error::urdf(
            src,
            &el,
            format!(
                "the inertia about the axis of joint '{}' (plus the rotor's armature) is {about_axis} kg m²: it must be > 0, or the joint has no inertia and its acceleration is undefined",
                joint.name
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The z-axis frame maps +z onto the joint axis and is a proper rotation, including the
    /// antiparallel case (axis −z) where the shortest arc is undefined; round-off only.
    #[test]
    fn z_frame_maps_z_onto_the_axis() {
        let axes = [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            -Vector3::y(),
            Vector3::new(0.3, -0.5, 0.8).normalize(),
            Vector3::new(1e-13, 0.0, -1.0).normalize(),
        ];
        for a in axes {
            let q = z_frame(&a);
            assert!((q * Vector3::z() - a).norm() < 1e-12, "{a:?}");
            assert!((q.transpose() * q - Matrix3::identity()).amax() < 1e-12);
            assert!((q.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
