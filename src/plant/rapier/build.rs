//! Building the rapier world from the description: bodies, joints, colliders, end stops.

use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::{
    CoefficientCombineRule, ColliderBuilder, GenericJointBuilder, InteractionGroups,
    InteractionTestMode, JointAxesMask, JointAxis, MassProperties, MultibodyJointHandle,
    PhysicsWorld, RigidBodyBuilder, SharedShape,
};

use super::convert::{mat, rot, v3};
use super::step::dof;
use super::{DampingModel, RapierPlant, SpringModel, StageRt, ANG_X, ARM_GROUP, STOP_GROUP};
use crate::error::{Error, Result};
use crate::model::{BodyDesc, JointDesc};

impl RapierPlant {
    /// (Re)builds the rapier world with the arm in state `x0` (4N).
    pub(super) fn build(&mut self, x0: &[f64]) -> Result<()> {
        let d = &self.desc;
        let n = d.n_stages();
        let mut world = PhysicsWorld::new();
        world.gravity = v3(&d.gravity);
        world.integration_parameters.num_solver_iterations =
            self.opts.solver_substeps.max(1) as usize;
        let body = |b: &BodyDesc| {
            RigidBodyBuilder::dynamic()
                .additional_mass_properties(MassProperties::with_inertia_matrix(
                    v3(&b.com),
                    b.mass,
                    mat(&b.inertia),
                ))
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .build()
        };
        let joint = |j: &JointDesc| {
            // URDF: child = parent · origin · Rot(axis, q). rapier: child = parent · frame1 ·
            // Rx(q) · frame2⁻¹. With A the rotation taking x to the axis (joint frame),
            // frame1 = origin · A and frame2 = A give child = parent · origin · A Rx(q) A⁻¹.
            let align = Rotation::from_rotation_arc(Vector::X, v3(&j.axis));
            let frame1 = Pose::from_parts(v3(&j.origin_xyz), rot(&j.origin_rot) * align);
            let frame2 = Pose::from_parts(Vector::ZERO, align);
            let mut b = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(frame1)
                .local_frame2(frame2);
            if let Some((lo, hi)) = j.limits {
                b = b.limits(JointAxis::AngX, [lo, hi]);
            }
            b.build()
        };
        let refused = |j: &JointDesc| {
            Error::urdf(
                &d.source,
                &format!("joint name=\"{}\"", j.name),
                "rapier refused the joint (the kinematic tree must be a chain base → hub 1 → link 1 → hub 2 → …)",
            )
        };
        let mut parent = world.bodies.insert(RigidBodyBuilder::fixed().build());
        let mut stages = Vec::with_capacity(n);
        let mut jh = MultibodyJointHandle::invalid();
        for s in &d.stages {
            let hub = world.bodies.insert(body(&s.hub));
            let link = world.bodies.insert(body(&s.link));
            // rapier derives the mass properties at the first step; derive them now, so that
            // the energy, the tip (no tip point: the COM) and the COMs at q = 0 are right
            // before it. The first step derives the same numbers again.
            for b in [hub, link] {
                world.bodies[b].recompute_mass_properties_from_colliders(&world.colliders);
            }
            world
                .multibody_joints
                .insert(parent, hub, joint(&s.motor_joint), true)
                .ok_or_else(|| refused(&s.motor_joint))?;
            jh = world
                .multibody_joints
                .insert(hub, link, joint(&s.flex_joint), true)
                .ok_or_else(|| refused(&s.flex_joint))?;
            let id = |b, j| {
                world
                    .multibody_joints
                    .rigid_body_link(b)
                    .map(|l| l.id)
                    .ok_or_else(|| refused(j))
            };
            stages.push(StageRt {
                hub,
                link,
                hub_link: id(hub, &s.motor_joint)?,
                arm_link: id(link, &s.flex_joint)?,
                dof_theta: 0,
                dof_alpha: 0,
            });
            parent = link;
        }

        let (mut arm_colliders, mut stop_colliders) = (Vec::new(), Vec::new());
        if !self.stops.is_empty() {
            let arm = InteractionGroups::new(ARM_GROUP, STOP_GROUP, InteractionTestMode::And);
            let post = InteractionGroups::new(STOP_GROUP, ARM_GROUP, InteractionTestMode::And);
            for (rt, s) in stages.iter().zip(&d.stages) {
                for (handle, b) in [(rt.hub, &s.hub), (rt.link, &s.link)] {
                    for sh in &b.collision {
                        let (pose, shape) = super::geometry::parry_shape(sh).ok_or_else(|| {
                            Error::urdf(
                                &d.source,
                                &format!("link name=\"{}\"><collision", sh.link),
                                "parry3d refused this mesh (degenerate or empty): fix or remove it",
                            )
                        })?;
                        let c = ColliderBuilder::new(shape)
                            .position(pose)
                            .density(0.0)
                            .friction(0.0)
                            .restitution(0.0)
                            .collision_groups(arm)
                            .build();
                        arm_colliders.push(world.colliders.insert_with_parent(
                            c,
                            handle,
                            &mut world.bodies,
                        ));
                    }
                }
            }
            for e in &self.stops {
                let pose = Pose::from_parts(v3(&e.centre), rot(&e.rot));
                // Stage 1's post on a fixed body of its own (as before chains had stops);
                // stage j's on link j−1, in its frame.
                let (body, at) = match e.stage.checked_sub(1).and_then(|p| stages.get(p)) {
                    None => (
                        world
                            .bodies
                            .insert(RigidBodyBuilder::fixed().pose(pose).build()),
                        Pose::IDENTITY,
                    ),
                    Some(parent) => (parent.link, pose),
                };
                let mut c = ColliderBuilder::new(SharedShape::cuboid(e.half.x, e.half.y, e.half.z))
                    .position(at);
                if e.stage > 0 {
                    // On link j−1 the post must add no mass (a fixed body's does not matter).
                    c = c.density(0.0);
                }
                let c = c
                    .restitution(e.restitution)
                    .restitution_combine_rule(CoefficientCombineRule::Max)
                    .friction(e.friction)
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .collision_groups(post)
                    .build();
                stop_colliders.push(
                    world
                        .colliders
                        .insert_with_parent(c, body, &mut world.bodies),
                );
            }
        }

        // The fixed root is a 6-DoF free root until the first forward kinematics: collapse it
        // now, so that the 2N joint DoFs exist, then set damping, armature, springs and the state.
        {
            let PhysicsWorld {
                bodies,
                multibody_joints,
                ..
            } = &mut world;
            let (mb, _) = multibody_joints
                .get_mut(jh)
                .ok_or_else(|| refused(&d.stages[n - 1].flex_joint))?;
            mb.forward_kinematics(bodies, true);
            if mb.ndofs() != 2 * n {
                return Err(Error::urdf(
                    &d.source,
                    "robot",
                    format!(
                        "the rapier multibody has {} DoFs, expected 2N = {} (a motor and a flex joint per stage)",
                        mb.ndofs(),
                        2 * n
                    ),
                ));
            }
            let mut disp = vec![0.0; 2 * n];
            for (k, (rt, s)) in stages.iter_mut().zip(&d.stages).enumerate() {
                rt.dof_theta = dof(mb, rt.hub_link);
                rt.dof_alpha = dof(mb, rt.arm_link);
                let (damp_theta, damp_alpha) = match self.opts.damping {
                    DampingModel::Implicit => (s.beq + s.motor.back_emf_damping(), s.flex_damping),
                    DampingModel::Explicit => (0.0, 0.0),
                };
                mb.damping_mut()[rt.dof_theta] = damp_theta;
                mb.damping_mut()[rt.dof_alpha] = damp_alpha;
                mb.armature_mut()[rt.dof_theta] = s.motor.armature();
                let link = mb
                    .link_mut(rt.arm_link)
                    .ok_or_else(|| refused(&s.flex_joint))?;
                match self.opts.spring {
                    SpringModel::Implicit => {
                        link.joint.set_spring(ANG_X, s.stiffness, s.rest_angle)
                    }
                    SpringModel::Explicit => link.joint.set_spring(ANG_X, 0.0, 0.0),
                }
                let x = &x0[4 * k..4 * k + 4];
                disp[rt.dof_theta] = x[2];
                disp[rt.dof_alpha] = x[0] - x[2];
            }
            mb.apply_displacements(&disp);
            let mut v = mb.generalized_velocity_mut();
            for (k, rt) in stages.iter().enumerate() {
                let x = &x0[4 * k..4 * k + 4];
                v[rt.dof_theta] = x[3];
                v[rt.dof_alpha] = x[1] - x[3];
            }
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(bodies, true);
        }
        self.world = world;
        self.stages = stages;
        self.joint = jh;
        self.arm_colliders = arm_colliders;
        self.stop_colliders = stop_colliders;
        self.contacts.clear();
        self.open = vec![None; self.stops.len()];
        self.contacts_dropped = 0;
        self.acc_prev.fill(0.0);
        self.h = 0.0;
        self.read_coords();
        self.write_state();
        Ok(())
    }
}
