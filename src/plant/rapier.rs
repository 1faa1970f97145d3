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
//! tensor ([`BodyDesc`], from the URDF `<inertial>`s or built in code) and the joint frames
//! ([`JointDesc`]: `<origin>`, `<axis>`), plus the armature Kg,j²·Jm,j (reflected rotor inertia,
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

use nalgebra::{Matrix3, Rotation3, Vector3};
use rapier3d_f64::math::{Matrix, Pose, Rotation, Vector};
use rapier3d_f64::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, GenericJointBuilder, Group,
    InteractionGroups, InteractionTestMode, JointAxesMask, JointAxis, MassProperties,
    MultibodyJointHandle, PairContacts, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
    SharedShape,
};
use serde::{Deserialize, Serialize};

use super::Plant;
use crate::error::{Error, Result};
use crate::model::{ArmDescription, BodyDesc, Disturbance, JointDesc};

/// How the torsional spring of the flex joint enters rapier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpringModel {
    /// rapier's multibody joint spring (`MultibodyJoint::set_spring`): −Ks(α − α0) integrated
    /// implicitly (backward Euler: `h²Ks` added to the mass matrix). Unconditionally stable and
    /// dissipative: the energy of a free vibration decays at the numerical rate ω²h (amplitude
    /// e^{−ω²h t/2}, ω ≈ 33.4 rad/s for the paper's arm).
    Implicit,
    /// An explicit torque pair ∓Ks(α − α0) on link and hub, computed from the state at the
    /// sampling instant of [`InputSampling`]. Symplectic with one substep (the energy of a free
    /// vibration is conserved up to an O(ωh) oscillation); held over rapier's internal substeps
    /// it gains energy.
    Explicit,
}

/// How the viscous terms (servo friction Beq, back-EMF Kg²Km ηm ηg Kt/Rm, flex damping Bf)
/// enter rapier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingModel {
    /// rapier's multibody joint damping, integrated implicitly (`h·d` added to the mass
    /// matrix): d_θ = Beq + ηm ηg Kt Km Kg²/Rm on the motor joint (the back-EMF is a viscous
    /// term of the voltage equation), d_α = Bf on the flex joint; the hub then receives only the
    /// voltage part of the motor torque, ηm ηg Kt Kg Vm / Rm.
    Implicit,
    /// Explicit torques: τ(Vm, θ̇) − Beq θ̇ on the hub, ∓Bf α̇ on link and hub, from the state
    /// at the sampling instant; rapier's joint damping is set to zero.
    Explicit,
}

/// When, inside a physics step of length h from t, the explicit inputs are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputSampling {
    /// At the step start: TL(t) and the explicit torques from (q, v) at t.
    StepStart,
    /// At the step midpoint: TL(t + h/2), and the explicit torques from the predicted state
    /// q + (h/2) v, v + (h/2) a₋, where a₋ = (v − v₋)/h is the generalized acceleration of the
    /// previous physics step (zero after a reset).
    MidStep,
}

/// Options of the rapier plant (`[plant.rapier]` in a scenario; every field has a default).
///
/// # The default, and the measurement that chose it
/// Default: `spring = "explicit"`, `damping = "implicit"`, `physics_step_s = 0` (one physics
/// step per control period), `solver_substeps = 1`, `inputs = "step_start"`.
///
/// Measured with `flexarm validate --variants` on `scenarios/openloop_sine.toml`
/// (Vm = 1 + 3 sin(π t) V, 5 s, no disturbance): rapier against the analytic plant driven by
/// the same input held every h (RK4 at ≤ 1e-4 s, a converged reference), max over the 1 ms
/// samples, wall-clock cost per simulated second on a 2-core machine. Every variant is exactly
/// first order (error ratio 10.0 per decade of h), so max|Δy| × cost is the error at equal
/// cost (smaller is better):
///
/// | spring | damping | inputs | substeps | max abs Δy (deg) at h = 1e-3 / 1e-4 / 1e-5 | max abs Δα (deg) at 1e-5 | cost at 1e-5 (s/s) | Δy × cost |
/// |---|---|---|---:|---|---:|---:|---:|
/// | implicit | implicit | start | 1 | 7.57e-2 / 7.69e-3 / 7.70e-4 | 7.35e-4 | 0.136 | 1.0e-4 |
/// | **explicit** | **implicit** | **start** | **1** | **4.12e-2 / 4.13e-3 / 4.13e-4** | **1.67e-4** | **0.107** | **4.4e-5** |
/// | implicit | explicit | start | 1 | 3.44e-1 / 3.44e-2 / 3.45e-3 | 7.76e-4 | 0.120 | 4.1e-4 |
/// | explicit | explicit | start | 1 | 3.48e-1 / 3.48e-2 / 3.48e-3 | 5.50e-4 | 0.109 | 3.8e-4 |
/// | implicit | implicit | mid | 1 | 7.57e-2 / 7.69e-3 / 7.70e-4 | 7.35e-4 | 0.110 | 8.4e-5 |
/// | explicit | implicit | mid | 1 | 5.21e-2 / 5.24e-3 / 5.24e-4 | 3.67e-4 | 0.107 | 5.6e-5 |
/// | explicit | explicit | mid | 1 | 1.72e-1 / 1.72e-2 / 1.72e-3 | 3.85e-4 | 0.126 | 2.2e-4 |
/// | implicit | implicit | start | 4 | 1.91e-2 / 1.93e-3 / 1.93e-4 | 1.84e-4 | 0.460 | 8.9e-5 |
/// | explicit | implicit | start | 4 | 2.74e-2 / 2.73e-3 / 2.72e-4 | 3.23e-4 | 0.429 | 1.2e-4 |
///
/// (`openloop_sine_tl.toml`, with TL = 0.35 sin(0.63 t), gives the same numbers to three
/// digits. The costs are those of the direct multibody step; the errors did not change with
/// it. On the chains of `scenarios/nlink/` the same study ranks the variants the same way: the
/// default has the smallest max|Δy| × cost of the one-step variants, 1.2e-5 deg·s/s on the 2DSFL
/// and 4.3e-5 on the 4-stage vertical chain, against 1.5e-5 and 5.3e-5 for mid-step sampling and
/// 1.1e-4 and 1.3e-4 for explicit damping.) Why the default:
/// - the damping must be implicit: explicit damping (at v⁻) makes the velocity lead and doubles
///   the O(h) position offset of symplectic Euler (h/2 · Δv → h · Δv: 0.35° vs 0.04° at 1 ms);
///   implicit damping lags the velocity by about h/2, which cancels most of that offset;
/// - the explicit spring keeps the flexible mode's energy (symplectic) where the implicit
///   spring damps it numerically (amplitude e^{−ω²h t/2}), so Δα is 4.4 times smaller at the same
///   cost;
/// - 4 internal substeps cost about four times as much for a 2.1 times smaller Δy, so at equal
///   cost they lose (8.9e-5 vs 4.4e-5 deg·s/s), have more Δα per cost, and add a second
///   accuracy knob where the physics step is enough;
/// - sampling at mid-step only helps where an explicit term lags (explicit damping: 0.35° →
///   0.17° at 1 ms); with implicit damping it evaluates the explicit spring at q + (h/2)v and
///   loses accuracy (0.052° vs 0.041° at 1 ms).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RapierOptions {
    /// `implicit` or `explicit` (see [`SpringModel`]). Default: `explicit`.
    pub spring: SpringModel,
    /// `implicit` or `explicit` (see [`DampingModel`]). Default: `implicit`.
    pub damping: DampingModel,
    /// Physics step h, s: each control period T is split into n = T/h physics steps (h must
    /// divide T). 0 (the default) means one physics step per control period.
    pub physics_step_s: f64,
    /// rapier's internal substeps per physics step (`IntegrationParameters::
    /// num_solver_iterations`), with the torques held over the physics step. Default 1.
    pub solver_substeps: u32,
    /// `step_start` or `mid_step` (see [`InputSampling`]). Default: `step_start`.
    pub inputs: InputSampling,
}

impl Default for RapierOptions {
    fn default() -> Self {
        RapierOptions {
            spring: SpringModel::Explicit,
            damping: DampingModel::Implicit,
            physics_step_s: 0.0,
            solver_substeps: 1,
            inputs: InputSampling::StepStart,
        }
    }
}

impl RapierOptions {
    /// Checks the options against the control period `period` (s); `field` prefixes the names
    /// in error messages (e.g. `plant.rapier`).
    pub fn validate(&self, period: f64, source: &str, field: &str) -> Result<()> {
        let h = self.physics_step_s;
        if !(h.is_finite() && h >= 0.0) {
            return Err(Error::scenario(
                source,
                &format!("{field}.physics_step_s"),
                format!("{h}: must be ≥ 0 (s; 0 = one step per control period)"),
            ));
        }
        if h > 0.0 {
            if crate::sim::whole_multiple(period, h).is_none() {
                return Err(Error::scenario(
                    source,
                    &format!("{field}.physics_step_s"),
                    format!("{h} s must divide the control period timing.period_s = {period} s (e.g. {:e})", period / (period / h).ceil().max(1.0)),
                ));
            }
        }
        if !(1..=1000).contains(&self.solver_substeps) {
            return Err(Error::scenario(
                source,
                &format!("{field}.solver_substeps"),
                format!("{}: must be in 1..=1000", self.solver_substeps),
            ));
        }
        Ok(())
    }

    /// Physics steps per control period `period`.
    pub fn steps_per_period(&self, period: f64) -> u32 {
        if self.physics_step_s > 0.0 {
            ((period / self.physics_step_s).round() as u32).max(1)
        } else {
            1
        }
    }
}

/// A fixed post the arm can hit: a static box collider in the base (world) frame, built by
/// `scenario::physics` from `[[plant.end_stops]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct EndStop {
    /// The 0-based stage j whose link hits the post: the post is fixed to the base for j = 0,
    /// to link j−1 otherwise.
    pub stage: usize,
    /// The link's angle yj (relative to link j−1) at contact, rad (for reports and the
    /// penetration; the geometry decides the contact).
    pub angle: f64,
    /// Coefficient of restitution e ∈ [0, 1] of the contact (rapier applies it to a new
    /// contact's approach velocity at the end of the step: box2d-style restitution).
    pub restitution: f64,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: f64,
    /// The outermost radius from the motor axis at which the link meets the post, m (turns
    /// the link's overshoot past `angle` into a penetration depth).
    pub contact_radius: f64,
    /// The post's centre (m), rotation and half extents (m), in the frame of the body it is
    /// fixed to (the base, or link j−1).
    pub centre: Vector3<f64>,
    pub rot: Rotation3<f64>,
    pub half: Vector3<f64>,
}

/// One contact episode between the arm and an end stop: from the first physics step whose
/// contact carries a normal impulse (or penetrates) to the first step that has neither.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactEvent {
    /// Index of the end stop in the scenario's list.
    pub stop: usize,
    /// End of the first physics step in contact, s.
    pub t_start: f64,
    /// End of the last physics step in contact, s.
    pub t_end: f64,
    /// Σ of the normal impulses over the episode, N s.
    pub impulse: f64,
    /// Largest normal impulse of one step over its length, N.
    pub peak_force: f64,
    /// Deepest penetration, m: the link's largest overshoot past the stop's angle times
    /// [`EndStop::contact_radius`] (0 when it never passed it).
    pub max_penetration: f64,
    /// ẏj of the stop's stage at the start of the first contact step, rad/s.
    pub rate_in: f64,
    /// ẏj at the end of the last contact step, rad/s.
    pub rate_out: f64,
    /// Still in contact when the run ended.
    pub ongoing: bool,
}

/// Episodes kept in full per run; later ones are counted only, so that logging never
/// allocates inside the step loop.
pub const MAX_CONTACT_EVENTS: usize = 4096;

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

pub(super) fn v3(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

pub(super) fn rot(r: &Rotation3<f64>) -> Rotation {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(r);
    Rotation::from_xyzw(q.i, q.j, q.k, q.w).normalize()
}

fn mat(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        v3(&m.column(0).into_owned()),
        v3(&m.column(1).into_owned()),
        v3(&m.column(2).into_owned()),
    )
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

    /// (Re)builds the rapier world with the arm in state `x0` (4N).
    fn build(&mut self, x0: &[f64]) -> Result<()> {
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

    /// Reads q = [θ1, α1, …] and v = q̇ from rapier's joint coordinates and generalized
    /// velocities.
    #[inline]
    fn read_coords(&mut self) {
        let (mb, _) = self
            .world
            .multibody_joints
            .get(self.joint)
            .expect("the arm's multibody exists");
        let v = mb.generalized_velocity();
        for (k, s) in self.stages.iter().enumerate() {
            self.q[2 * k] = mb
                .link(s.hub_link)
                .map_or(f64::NAN, |l| l.joint.coords()[ANG_X]);
            self.q[2 * k + 1] = mb
                .link(s.arm_link)
                .map_or(f64::NAN, |l| l.joint.coords()[ANG_X]);
            self.v[2 * k] = v[s.dof_theta];
            self.v[2 * k + 1] = v[s.dof_alpha];
        }
    }

    /// x from (q, v): yj = θj + αj, ẏj = θ̇j + α̇j.
    #[inline]
    fn write_state(&mut self) {
        for k in 0..self.n_stages() {
            let (th, al) = (self.q[2 * k], self.q[2 * k + 1]);
            let (w, wa) = (self.v[2 * k], self.v[2 * k + 1]);
            self.x[4 * k..4 * k + 4].copy_from_slice(&[th + al, w + wa, th, w]);
        }
    }

    /// One physics step of length h from time t, with the inputs u held.
    #[inline]
    fn step(&mut self, t: f64, h: f64, u: &[f64]) -> Result<()> {
        if !self.stops.is_empty() {
            for (r, x) in self.rate_prev.iter_mut().zip(self.x.chunks_exact(4)) {
                *r = x[1];
            }
        }
        if self.h != h {
            self.world.integration_parameters.dt = h;
            self.h = h;
        }
        // (q, v) are those of the last step (or reset): read after every world step.
        let te = match self.opts.inputs {
            InputSampling::StepStart => {
                self.qe.copy_from_slice(&self.q);
                self.ve.copy_from_slice(&self.v);
                t
            }
            InputSampling::MidStep => {
                let half = 0.5 * h;
                for i in 0..self.q.len() {
                    self.qe[i] = self.q[i] + half * self.v[i];
                    self.ve[i] = self.v[i] + half * self.acc_prev[i];
                }
                t + half
            }
        };
        // World motor axes: a_1 is fixed (the base is the world frame), a_j turns with link j−1.
        self.axes[0] = self.consts[0].axis_parent;
        for k in 1..self.n_stages() {
            let parent = self.world.bodies[self.stages[k - 1].link].rotation();
            self.axes[k] = *parent * self.consts[k].axis_parent;
        }
        for (k, s) in self.desc.stages.iter().enumerate() {
            let (w, wa, al) = (self.ve[2 * k], self.ve[2 * k + 1], self.qe[2 * k + 1]);
            let mut hub = 0.0;
            let mut link = self.consts[k].jarm * self.disturbances[k].accel(te);
            let mut motor = match self.opts.damping {
                DampingModel::Implicit => s.motor.torque(u[k], 0.0),
                DampingModel::Explicit => s.motor.torque(u[k], w) - s.beq * w,
            };
            // Coulomb friction is always an explicit torque at the step's rate (rapier's
            // joint damping is linear); it acts between the stator's body and the hub.
            if s.coulomb.is_active() {
                motor += s.coulomb.torque_at(w);
            }
            hub += motor;
            if self.opts.damping == DampingModel::Explicit {
                link -= s.flex_damping * wa;
                hub += s.flex_damping * wa;
            }
            if self.opts.spring == SpringModel::Explicit {
                let spring = s.stiffness * (al - s.rest_angle);
                link -= spring;
                hub += spring;
            }
            self.hub_torque[k] = hub;
            self.link_torque[k] = link;
            self.motor_torque[k] = motor;
        }
        let n = self.n_stages();
        for k in 0..n {
            let a = self.axes[k];
            let mut link = a * self.link_torque[k];
            if k + 1 < n {
                // The stator of motor k+1 sits on link k.
                link -= self.axes[k + 1] * self.motor_torque[k + 1];
            }
            let s = &self.stages[k];
            for (handle, torque) in [(s.hub, a * self.hub_torque[k]), (s.link, link)] {
                let rb = &mut self.world.bodies[handle];
                rb.reset_torques(false);
                rb.add_torque(torque, false);
            }
        }
        if self.constraint_free && !self.full_pipeline {
            // Between steps only the torques change (the joint coordinates are set by
            // `build` alone, which ends with forward kinematics), so the poses are current.
            let w = &mut self.world;
            w.multibody_joints.step_constraint_free(
                &mut w.bodies,
                w.gravity,
                &w.integration_parameters,
                true,
            );
        } else {
            self.world.step();
        }
        // acc_prev holds v⁻ until the new coordinates are read.
        self.acc_prev.copy_from_slice(&self.v);
        self.read_coords();
        if !(self.q.iter().chain(&self.v).all(|x| x.is_finite()))
            || !self.world.quarantine().is_empty()
        {
            return Err(Error::NonFinite {
                t: t + h,
                what: "rapier plant state".into(),
            });
        }
        for (a, v) in self.acc_prev.iter_mut().zip(&self.v) {
            *a = (v - *a) / h;
        }
        self.write_state();
        if !self.stops.is_empty() {
            self.log_contacts(t + h, h);
        }
        Ok(())
    }

    /// Updates the contact log after a physics step ending at `t` of length `h` (`rate_prev`
    /// holds every stage's ẏj at the step's start). Allocates nothing while fewer than [`MAX_CONTACT_EVENTS`]
    /// episodes exist (their storage is reserved by `set_end_stops`).
    fn log_contacts(&mut self, t: f64, h: f64) {
        for k in 0..self.stops.len() {
            let (mut impulse, mut depth, mut touching) = (0.0f64, 0.0f64, false);
            for &a in &self.arm_colliders {
                let Some(pair) = self.world.contact_pair(a, self.stop_colliders[k]) else {
                    continue;
                };
                let PairContacts::Rigid(rigid) = &pair.contacts else {
                    continue;
                };
                for m in rigid.solver_manifolds() {
                    for pt in &m.points {
                        impulse += pt.data.impulse;
                        touching |= pt.data.impulse > 0.0;
                    }
                }
            }
            // The narrow phase's separations lag (rapier recycles contacts between full
            // updates), so the depth is geometric: link j's overshoot past the stop's angle at
            // the outermost radius where it meets the post.
            let e = &self.stops[k];
            let j = e.stage;
            let rate_in = self.rate_prev[j];
            let over = e.angle.signum() * (self.x[4 * j] - e.angle);
            if over > 0.0 {
                depth = over * e.contact_radius;
                touching = true;
            }
            let rate_out = self.x[4 * j + 1];
            match (self.open[k], touching) {
                (None, true) => {
                    if self.contacts.len() < MAX_CONTACT_EVENTS {
                        self.open[k] = Some(self.contacts.len());
                        self.contacts.push(ContactEvent {
                            stop: k,
                            t_start: t,
                            t_end: t,
                            impulse,
                            peak_force: impulse / h,
                            max_penetration: depth,
                            rate_in,
                            rate_out,
                            ongoing: true,
                        });
                    } else {
                        self.contacts_dropped += 1;
                        self.open[k] = Some(usize::MAX);
                    }
                }
                (Some(i), true) => {
                    if let Some(e) = self.contacts.get_mut(i) {
                        e.t_end = t;
                        e.impulse += impulse;
                        e.peak_force = e.peak_force.max(impulse / h);
                        e.max_penetration = e.max_penetration.max(depth);
                        e.rate_out = rate_out;
                    }
                }
                (Some(i), false) => {
                    if let Some(e) = self.contacts.get_mut(i) {
                        e.ongoing = false;
                    }
                    self.open[k] = None;
                }
                (None, false) => {}
            }
        }
    }
}

/// Index of a link's (single) DoF in the multibody's generalized vectors.
#[inline]
fn dof(mb: &rapier3d_f64::prelude::Multibody, link: usize) -> usize {
    mb.link(link).map_or(0, |l| l.assembly_id())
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
