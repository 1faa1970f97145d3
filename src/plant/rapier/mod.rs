//! The N-stage flexible-joint arm as one rapier3d-f64 0.36 reduced-coordinate multibody, built by
//! our own description → rapier builder from the same [`ArmDescription`] as the analytic model.
//! Every rapier and glam type stays inside this file: the public API speaks slices, nalgebra and
//! the crate's own types.
//!
//! # The model
//! A fixed base → motor revolute θ1 → hub 1 → coaxial flex revolute α1 → link 1 → motor revolute
//! θ2 → hub 2 → … → link N: one multibody with 2N revolute DoFs, generalized coordinates
//! q = [θ1, α1, θ2, α2, …] (rad), and per stage the measured state [yj, ẏj, θj, θ̇j] with
//! yj = θj + αj the angle of link j relative to link j−1 (the 4N-vector x is stage-major, so
//! N = 1 is exactly the SRV02's x = [y, ẏ, θ, θ̇]). rapier builds the generalized mass matrix
//! M(q) = Σ_b J_bᵀ diag(m_b 1₃, I_b) J_b (kg m²) from every body's mass, centre of mass and inertia
//! tensor ([`BodyDesc`](crate::model::BodyDesc), from the URDF `<inertial>`s or built in code) and the joint frames
//! ([`JointDesc`](crate::model::JointDesc): `<origin>`, `<axis>`), plus the armature Kg,j²·Jm,j (reflected rotor inertia,
//! kg m², [`crate::model::MotorDesc::armature`]) on the diagonal entry of each motor DoF θj. rapier adds the
//! Coriolis, centripetal and gyroscopic terms and gravity (`ArmDescription::gravity`, m/s², world
//! frame) on every body. The generalized forces (N m) of stage j are
//! ```text
//! Q_θj = τj(uj, θ̇j) − Beq,j θ̇j   + Σ_{i ≥ j} Jarm,i TLi(t) (a_j · a_i)
//! Q_αj = −Kj (αj − αj0) − Bf,j α̇j + Σ_{i ≥ j} Jarm,i TLi(t) (a_j · a_i)
//! τj(V, θ̇) = ηm ηg Kt Kg (V − Kg Km θ̇) / Rm     (voltage drive uj = V, paper Eq. 3)
//! τj(I, θ̇) = ηm ηg Kt Kg I                      (current drive uj = I)
//! ```
//! ([`crate::model::MotorDesc::torque`]), applied as world-frame torques about the stage's motor axis a_j
//! (unit, the parent body's rotation times the joint's axis; the flex axis coincides with it):
//! the motor torque as an equal and opposite pair, +τj a_j on hub j and −τj a_j on link j−1
//! (the stator is fixed to link j−1; for j = 1 the reaction goes to the fixed base), so that it
//! is a generalized force on θj alone; the spring and the flex damping as a pair ∓ on link j and
//! hub j (a generalized force on αj alone), or as rapier's implicit joint spring / damping (see
//! [`SpringModel`], [`DampingModel`]); the disturbance Jarm,j·TLj(t) (Jarm,j: link j's inertia
//! about its axis, kg m²; TLj: rad/s², [`Disturbance`]) on link j alone. User torques are reset
//! before every physics step, sleeping is disabled, and rapier's default joint damping of
//! 0.1 N m s/rad is replaced by the model's own.
//!
//! For N = 1 with gravity along the axis (the SRV02: the arm turns in a horizontal plane) M is
//! constant,
//! ```text
//! M = [ Jeq + Jarm   Jarm ]      q = [θ, α],  y = θ + α
//!     [ Jarm         Jarm ]
//! ```
//! (Jeq, Jarm the hub's and link's inertias about the common axis, with the armature in Jeq;
//! parallel-axis theorem: an off-axis link COM with I_cm + m r² = Jarm moves exactly as an
//! on-axis link with Jarm; the Coriolis and centripetal terms of two coaxial revolute joints
//! vanish), and the model is, after eliminating α̈, exactly the 4-state model of
//! [`super::AnalyticPlant`] (paper Eq. 9).
//!
//! A URDF `revolute` joint's `<limit>` becomes a rapier joint limit (the analytic model has
//! none, so the plants then differ once a limit is reached; the shipped URDF uses
//! `continuous` joints).
//!
//! # Integration
//! rapier advances the multibody with first-order semi-implicit (symplectic) Euler:
//! v⁺ = v + h M⁻¹ Q, q⁺ = q + h v⁺, with the implicit terms (joint spring, joint damping, and
//! the velocity derivative of the Coriolis and gyroscopic terms) moved into M. One call to
//! [`RapierPlant::advance`] takes ⌈T/h⌉ physics steps of h = T/n
//! ([`RapierOptions::physics_step_s`]), each split by rapier into
//! [`RapierOptions::solver_substeps`] internal substeps with the torques held. The reported
//! state is rapier's joint coordinates and generalized velocities, exactly as simulated.
//!
//! A world that holds only this multibody, with no joint limit, has nothing for rapier's
//! collision detection, islands and constraint solver to do: each physics step then runs
//! rapier's multibody dynamics directly (`MultibodyJointSet::step_constraint_free`, added by
//! the vendored patch), the same calls in the same order as `PhysicsPipeline::step`, so the
//! same bits, at 0.48 of its instructions for N = 1 (0.87 for N = 8, where the O(N³) mass
//! matrix dominates). With a joint limit (a constraint) the whole pipeline runs.
//!
//! # Allocation
//! [`RapierPlant::advance`] allocates nothing (its workspaces are sized when the world is
//! built), and neither does rapier's step: stock rapier 0.36.1 allocated 8 blocks per step (the
//! mass matrix's LU among them), and the vendored copy (`vendor/README.md`) reuses that storage
//! (zero per tick, SRV02 and chains of N ≤ 32: `tests/alloc.rs`) with bit-identical results
//! (`tests/rapier_patch.rs`).

mod build;
mod contacts;
mod convert;
pub mod geometry;
mod options;
mod step;

pub use contacts::{ContactEvent, EndStop, MAX_CONTACT_EVENTS};
pub use options::{DampingModel, InputSampling, RapierOptions, SpringModel};

use nalgebra::Vector3;
use rapier3d_f64::math::Vector;
use rapier3d_f64::prelude::{
    ColliderHandle, Group, MultibodyJointHandle, PhysicsWorld, RigidBodyHandle,
};

use super::Plant;
use crate::error::{Error, Result};
use crate::model::{ArmDescription, Disturbance};
use convert::v3;

/// Collision groups: the arm's bodies meet the posts and never each other.
const ARM_GROUP: Group = Group::GROUP_1;
const STOP_GROUP: Group = Group::GROUP_2;

/// Index of the free angular coordinate of a revolute joint in rapier's 6-DoF layout (AngX:
/// rapier's revolute frames put the joint axis on their local x).
const ANG_X: usize = 3;

/// "Parallel" for the flex axis against the motor axis: both are unit vectors, so 1e-9 accepts
/// the round-off of hand-typed or rotated axes and rejects any real misalignment.
const AXIS_TOL: f64 = 1e-9;

/// What the plant keeps of one stage j between steps (indices into rapier's world).
#[derive(Clone, Debug)]
struct StageRt {
    hub: RigidBodyHandle,
    link: RigidBodyHandle,
    /// Multibody link ids of hub j and link j.
    hub_link: usize,
    arm_link: usize,
    /// Indices of θj and αj in rapier's generalized vectors.
    dof_theta: usize,
    dof_alpha: usize,
}

/// The constants of one stage, from the description.
#[derive(Clone, Debug)]
struct StageConst {
    /// Unit motor axis in the parent body's frame (link j−1, or the base = world frame for j = 1):
    /// origin rotation × joint axis.
    axis_parent: Vector,
    /// Jarm,j: link j's inertia about its flex axis, kg m² (scales the disturbance TLj).
    jarm: f64,
}

/// The rapier multibody plant of an N-stage arm (see the module doc).
///
/// State in and out is the stage-major 4N-vector x = [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s),
/// inputs the N motor inputs u = [u1, …, uN] (V or A, [`crate::model::Drive`]).
pub struct RapierPlant {
    desc: ArmDescription,
    disturbances: Vec<Disturbance>,
    opts: RapierOptions,
    consts: Vec<StageConst>,
    world: PhysicsWorld,
    stages: Vec<StageRt>,
    /// A joint handle of the multibody (identifies it in the joint set).
    joint: MultibodyJointHandle,
    /// Set if a reset failed (a wrong-length or non-finite x0); `advance` then reports it
    /// instead of running.
    broken: Option<String>,
    /// The state x (4N), refreshed after every physics step and reset.
    x: Vec<f64>,
    /// Generalized coordinates and velocities, q = [θ1, α1, θ2, …], v = q̇ (2N each).
    q: Vec<f64>,
    v: Vec<f64>,
    /// The (q, v) the explicit inputs are evaluated at ([`InputSampling`]).
    qe: Vec<f64>,
    ve: Vec<f64>,
    /// ẏj of every stage at the start of the current step (kept only with end stops).
    rate_prev: Vec<f64>,
    /// Generalized acceleration of the last physics step (the mid-step predictor), 2N.
    acc_prev: Vec<f64>,
    /// World motor axes a_j of the current step (N).
    axes: Vec<Vector>,
    /// Scalar torques of the current step: hub j about a_j, link j about a_j, and the motor
    /// torque of stage j (whose reaction goes to link j−1), N m.
    hub_torque: Vec<f64>,
    link_torque: Vec<f64>,
    motor_torque: Vec<f64>,
    /// World centres of mass of hub j and link j at q = 0 (the zero of the gravity potential).
    com0: Vec<[Vector; 2]>,
    /// The world holds only the multibody, with nothing to solve (no joint limits): each
    /// physics step runs rapier's multibody dynamics directly (see `RapierPlant::step`).
    constraint_free: bool,
    /// Step through rapier's whole pipeline even so (`set_full_pipeline`).
    full_pipeline: bool,
    /// Physics step of the current world configuration, s.
    h: f64,
    /// End stops, their colliders, the arm's colliders (built only when there are stops).
    stops: Vec<EndStop>,
    stop_colliders: Vec<ColliderHandle>,
    arm_colliders: Vec<ColliderHandle>,
    /// The contact log, the open episode per stop (index into `contacts`), and the episodes
    /// beyond [`MAX_CONTACT_EVENTS`].
    contacts: Vec<ContactEvent>,
    open: Vec<Option<usize>>,
    contacts_dropped: u64,
}

impl std::fmt::Debug for RapierPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierPlant")
            .field("robot", &self.desc.robot_name)
            .field("n_stages", &self.n_stages())
            .field("opts", &self.opts)
            .field("state", &self.x)
            .finish()
    }
}

impl RapierPlant {
    /// Builds the multibody of `desc` (the true arm: stiffness already scaled, e.g. by
    /// [`ArmDescription::with_stiffness_scale`]) with one disturbance per stage, at rest at
    /// x = 0. Errors: options out of range, a disturbance count other than N, a flex joint whose
    /// axis does not point along its motor axis, or a tree rapier refuses.
    pub fn new(
        desc: &ArmDescription,
        disturbances: &[Disturbance],
        opts: RapierOptions,
    ) -> Result<Self> {
        let h = opts.physics_step_s;
        if !(h.is_finite() && h >= 0.0 && (1..=1000).contains(&opts.solver_substeps)) {
            return Err(Error::Usage(format!(
                "rapier plant options: physics_step_s = {h} (must be ≥ 0) and solver_substeps = {} (must be in 1..=1000)",
                opts.solver_substeps
            )));
        }
        let n = desc.n_stages();
        if n == 0 {
            return Err(Error::urdf(
                &desc.source,
                "robot",
                "the arm has no stage: the rapier plant needs at least one motor joint and flex joint",
            ));
        }
        if disturbances.len() != n {
            return Err(Error::Usage(format!(
                "rapier plant of '{}': {} disturbance(s) given for {n} stage(s); give one per stage (Disturbance::NONE for none)",
                desc.robot_name,
                disturbances.len()
            )));
        }
        let mut consts = Vec::with_capacity(n);
        for s in &desc.stages {
            // The flex axis in the hub frame must be the motor axis (same direction): the
            // torque pairs act about one axis per stage and yj = θj + αj is the link's angle.
            let m = s.motor_joint.axis;
            let f = s.flex_joint.origin_rot * s.flex_joint.axis;
            if m.cross(&f).norm() > AXIS_TOL || m.dot(&f) <= 0.0 {
                return Err(Error::urdf(
                    &desc.source,
                    &format!("joint name=\"{}\"", s.flex_joint.name),
                    format!(
                        "the flex joint's axis (hub frame {:?}) does not point along the motor joint '{}' axis {:?}: align <axis> (and <origin rpy>) with the motor axis",
                        f.as_slice(),
                        s.motor_joint.name,
                        m.as_slice()
                    ),
                ));
            }
            consts.push(StageConst {
                axis_parent: v3(&(s.motor_joint.origin_rot * s.motor_joint.axis)),
                jarm: s.link.inertia_about_axis(&s.flex_joint.axis),
            });
        }
        let zeros = |k: usize| vec![0.0; k];
        let mut plant = RapierPlant {
            desc: desc.clone(),
            disturbances: disturbances.to_vec(),
            opts,
            consts,
            world: PhysicsWorld::new(),
            stages: Vec::with_capacity(n),
            joint: MultibodyJointHandle::invalid(),
            broken: None,
            x: zeros(4 * n),
            q: zeros(2 * n),
            v: zeros(2 * n),
            qe: zeros(2 * n),
            ve: zeros(2 * n),
            acc_prev: zeros(2 * n),
            rate_prev: zeros(n),
            axes: vec![Vector::ZERO; n],
            hub_torque: zeros(n),
            link_torque: zeros(n),
            motor_torque: zeros(n),
            com0: Vec::with_capacity(n),
            constraint_free: desc
                .stages
                .iter()
                .all(|s| s.motor_joint.limits.is_none() && s.flex_joint.limits.is_none()),
            full_pipeline: false,
            h: 0.0,
            stops: Vec::new(),
            stop_colliders: Vec::new(),
            arm_colliders: Vec::new(),
            contacts: Vec::new(),
            open: Vec::new(),
            contacts_dropped: 0,
        };
        plant.build(&zeros(4 * n))?;
        plant.com0 = plant
            .stages
            .iter()
            .map(|s| [s.hub, s.link].map(|b| plant.world.bodies[b].center_of_mass()))
            .collect();
        Ok(plant)
    }

    /// The number of stages N.
    pub fn n_stages(&self) -> usize {
        self.consts.len()
    }

    /// Adds end stops: every body's `<collision>` geometry becomes a collider (density 0: the
    /// mass properties stay those of the description) in a group that meets only the posts,
    /// and each post a static box collider whose restitution and friction win over the arm's
    /// (combine rule max, the arm's being 0). The world is rebuilt at the current state, and
    /// every physics step then runs rapier's whole pipeline (collision detection, contact
    /// constraints). Errors: a body's geometry parry cannot use, a stop on a stage the arm
    /// does not have. Without stops (and none before) it does nothing.
    pub fn set_end_stops(&mut self, stops: &[EndStop]) -> Result<()> {
        if stops.is_empty() && self.stops.is_empty() {
            return Ok(());
        }
        let n = self.n_stages();
        if let Some(e) = stops.iter().find(|e| e.stage >= n) {
            return Err(Error::urdf(
                &self.desc.source,
                "robot",
                format!(
                    "an end stop on 0-based stage {}: this arm has stages 0…{}",
                    e.stage,
                    n - 1
                ),
            ));
        }
        self.stops = stops.to_vec();
        if !stops.is_empty() {
            self.constraint_free = false;
            self.contacts.reserve(MAX_CONTACT_EVENTS);
        }
        let x = self.x.clone();
        self.build(&x)
    }

    /// The contact episodes so far (at most [`MAX_CONTACT_EVENTS`]) and how many more there
    /// were.
    pub fn contact_log(&self) -> (&[ContactEvent], u64) {
        (&self.contacts, self.contacts_dropped)
    }

    /// Steps through rapier's whole `PhysicsPipeline::step` (`true`) instead of its multibody
    /// dynamics alone (`false`, the default when no joint has a limit). Both give the same
    /// bits (`tests/rapier_chain.rs`); this switch exists to check that and to time the
    /// pipeline's bookkeeping (`benches/plant_step.rs`). An arm with joint limits always takes
    /// the pipeline (its limits are constraints that the solver enforces).
    pub fn set_full_pipeline(&mut self, on: bool) {
        self.full_pipeline = on;
    }

    /// The options this plant was built with.
    pub fn options(&self) -> &RapierOptions {
        &self.opts
    }

    /// The arm this plant simulates (the true one, stiffness scaled).
    pub fn description(&self) -> &ArmDescription {
        &self.desc
    }

    /// Puts the arm in state `x0` (the stage-major 4N-vector, SI) with no stored inputs. A
    /// wrong length or a non-finite entry is an `Error::Usage`; a world that cannot be rebuilt
    /// an `Error::Failed` (and the next [`RapierPlant::advance`] reports it again).
    pub fn reset(&mut self, x0: &[f64]) -> Result<()> {
        // Rebuilding is the only way to set rapier's joint coordinates exactly (they are reset
        // on insertion); it costs microseconds per stage and happens once per run. The
        // description was accepted by `new`, so it builds again.
        let n = self.n_stages();
        let bad = if x0.len() != 4 * n {
            Some(format!(
                "x0 has {} entries; the {n}-stage arm's state has 4N = {}",
                x0.len(),
                4 * n
            ))
        } else if !x0.iter().all(|v| v.is_finite()) {
            Some(format!("x0 = {x0:?} is not finite"))
        } else {
            None
        };
        if let Some(m) = bad {
            self.broken = Some(m.clone());
            return Err(Error::Usage(format!("rapier plant: {m}")));
        }
        self.broken = self.build(x0).err().map(|e| e.to_string());
        match &self.broken {
            Some(e) => Err(Error::Failed(format!(
                "rapier plant could not be reset: {e}"
            ))),
            None => Ok(()),
        }
    }

    /// The state x = [y1, ẏ1, θ1, θ̇1, y2, …] (4N; rad, rad/s), exactly as simulated.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Advances from `t0` to `t0 + dt` (s) with the motor inputs `u` (N entries, V or A) held.
    /// The disturbances are the plant's own, evaluated as [`InputSampling`] says.
    pub fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()> {
        if let Some(e) = &self.broken {
            return Err(Error::Failed(format!(
                "rapier plant could not be reset: {e}"
            )));
        }
        if u.len() != self.n_stages() {
            return Err(Error::Usage(format!(
                "rapier plant: {} input(s) for {} stage(s)",
                u.len(),
                self.n_stages()
            )));
        }
        let n = self.opts.steps_per_period(dt);
        let h = dt / n as f64;
        for i in 0..n {
            self.step(t0 + i as f64 * h, h, u)?;
        }
        Ok(())
    }

    /// The tip in the world frame, m: `ArmDescription::tip` (last link's frame) placed by
    /// rapier's pose of the last link, or that link's centre of mass if the description names
    /// no tip.
    pub fn tip_position(&self) -> Vector3<f64> {
        let last = self.stages.last().expect("an arm has at least one stage");
        let rb = &self.world.bodies[last.link];
        let p = match &self.desc.tip {
            Some(t) => rb.position().transform_point(v3(t)),
            None => rb.center_of_mass(),
        };
        Vector3::new(p.x, p.y, p.z)
    }

    /// Total mechanical energy, J:
    /// E = ½ vᵀ M(q) v − Σ_b m_b g·(c_b − c_b⁰) + ½ Σ_j Kj (αj − αj0)², the kinetic term from
    /// rapier's generalized velocities v and mass matrix
    /// M = Σ_b J_bᵀ diag(m_b 1₃, I_b) J_b + diag(armature) (J_b: rapier's body Jacobian at the
    /// COM, I_b the world inertia about the COM, kg m²), the gravity term from the bodies'
    /// world centres of mass c_b (m; zero at q = 0, where they are c_b⁰), the spring term from
    /// the joint coordinates.
    pub fn energy(&self) -> f64 {
        let (mb, _) = self
            .world
            .multibody_joints
            .get(self.joint)
            .expect("the arm's multibody exists");
        let g = self.world.gravity;
        let v = mb.generalized_velocity();
        let arm = mb.armature();
        let mut e = 0.0;
        for (k, s) in self.stages.iter().enumerate() {
            let st = &self.desc.stages[k];
            for (i, (handle, link)) in [(s.hub, s.hub_link), (s.link, s.arm_link)]
                .into_iter()
                .enumerate()
            {
                let rb = &self.world.bodies[handle];
                let mp = rb.mass_properties();
                let j = mb.body_jacobian(link);
                let (mut lin, mut ang) = (Vector::ZERO, Vector::ZERO);
                for c in 0..v.len() {
                    lin += Vector::new(j[(0, c)], j[(1, c)], j[(2, c)]) * v[c];
                    ang += Vector::new(j[(3, c)], j[(4, c)], j[(5, c)]) * v[c];
                }
                let m = rb.mass();
                e += 0.5 * m * lin.length_squared()
                    + 0.5 * ang.dot(mp.effective_angular_inertia() * ang)
                    - m * g.dot(rb.center_of_mass() - self.com0[k][i]);
            }
            e += 0.5 * arm[s.dof_theta] * v[s.dof_theta] * v[s.dof_theta]
                + 0.5 * arm[s.dof_alpha] * v[s.dof_alpha] * v[s.dof_alpha];
            let alpha = self.q[2 * k + 1] - st.rest_angle;
            e += 0.5 * st.stiffness * alpha * alpha;
        }
        e
    }
}

/// The single-stage adapter: x = [y, ẏ, θ, θ̇], one input (on an N > 1 arm `state` is stage 1's
/// and `advance` reports the input count).
impl Plant for RapierPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn n_stages(&self) -> usize {
        RapierPlant::n_stages(self)
    }

    fn reset(&mut self, x0: &[f64]) -> Result<()> {
        RapierPlant::reset(self, x0)
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()> {
        RapierPlant::advance(self, t0, dt, u)
    }
}
