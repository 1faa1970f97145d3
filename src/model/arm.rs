//! The arm's immutable description: a serial chain of N stages, each the SRV02 pattern (a
//! motor joint θj that turns hub j, a coaxial flexible joint αj that turns link j against a
//! torsional spring), as loaded from URDF (`super::urdf`) or built in code. Both plants and every
//! controller's nominal model are built from this one description (MuJoCo's `mjModel` /
//! Pinocchio's `Model`: nothing here changes during a run).
//!
//! Equations and symbols: `docs/MODEL.md`. For N = 1 and a fixed base this is exactly the paper's
//! 4-state model (paper Eq. 9), whose lumped view is [`StageDesc::lumped`].

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::params::ArmParams;
pub use super::shape::{Shape, ShapeDesc};

/// Standard gravity, m/s², along −z of the world frame unless the description says otherwise.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// A rigid body of the arm: mass, centre of mass and inertia tensor about the centre of mass,
/// both expressed in the body's frame (the frame of the joint that carries it). Fixed-joint
/// children (a payload, the next motor's stator) are already merged in.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyDesc {
    pub name: String,
    /// kg.
    pub mass: f64,
    /// m, body frame.
    pub com: Vector3<f64>,
    /// kg m², about the COM, body-frame axes (URDF's `<inertial><origin rpy>` already applied).
    pub inertia: Matrix3<f64>,
    /// The body's collision geometry (URDF `<collision>`, of this link and the links fixed to
    /// it), body frame. Only contact scenarios give it to the physics engine; the mass
    /// properties always come from `mass`, `com` and `inertia`.
    pub collision: Vec<ShapeDesc>,
}

impl BodyDesc {
    /// A body with no collision geometry.
    pub fn new(name: &str, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        BodyDesc {
            name: name.into(),
            mass,
            com,
            inertia,
            collision: Vec::new(),
        }
    }

    /// Combines rigid parts (each in the body frame) into one body named `name`: m = Σ mᵢ,
    /// c = Σ mᵢ cᵢ / m, I = Σ [Iᵢ + mᵢ (|dᵢ|² E − dᵢ dᵢᵀ)] with dᵢ = cᵢ − c (parallel-axis
    /// theorem, tensor form); the collision shapes are the union of the parts'.
    pub fn merge(name: &str, parts: &[BodyDesc]) -> BodyDesc {
        let mass: f64 = parts.iter().map(|b| b.mass).sum();
        let com = parts
            .iter()
            .fold(Vector3::zeros(), |acc, b| acc + b.com * b.mass)
            / mass;
        let inertia = parts.iter().fold(Matrix3::zeros(), |acc, b| {
            let d = b.com - com;
            acc + b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        });
        BodyDesc {
            name: name.to_string(),
            mass,
            com,
            inertia,
            collision: parts.iter().flat_map(|b| b.collision.clone()).collect(),
        }
    }

    /// Moment of inertia about the axis through the body-frame origin along the unit vector
    /// `axis` (body frame): I_a = aᵀ I_c a + m (|c|² − (c·a)²) (parallel-axis theorem), kg m².
    pub fn inertia_about_axis(&self, axis: &Vector3<f64>) -> f64 {
        let c = self.com;
        let along = c.dot(axis);
        axis.dot(&(self.inertia * axis)) + self.mass * (c.norm_squared() - along * along)
    }
}

/// A revolute joint: the child's frame relative to the parent's at zero angle, and the unit axis
/// in the joint (= child) frame.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDesc {
    pub name: String,
    pub parent: String,
    pub child: String,
    /// m, parent frame.
    pub origin_xyz: Vector3<f64>,
    /// Parent → joint frame rotation (URDF rpy: Rz(yaw) Ry(pitch) Rx(roll)).
    pub origin_rot: Rotation3<f64>,
    /// Unit axis, joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad) of a `revolute` joint, `None` for `continuous`.
    pub limits: Option<(f64, f64)>,
}

/// What the motor's input u is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// u is the armature voltage Vm (V): τ = ηm ηg Kt Kg (Vm − Kg Km θ̇) / Rm (paper Eq. 3).
    Voltage,
    /// u is the armature current I (A) of a current-mode amplifier: τ = ηm ηg Kt Kg I (no
    /// back-EMF term: the amplifier regulates the current).
    Current,
}

impl Drive {
    /// The unit of u.
    pub fn unit(self) -> &'static str {
        match self {
            Drive::Voltage => "V",
            Drive::Current => "A",
        }
    }
}

/// The DC motor and gearbox of one stage, SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorDesc {
    /// Kt: torque constant, N m/A.
    pub kt: f64,
    /// Km: back-EMF constant, V s/rad. A current drive does not use it; 0 when its
    /// description does not give it.
    pub km: f64,
    /// Rm: armature resistance, Ω. A current drive does not use it; 0 when its description
    /// does not give it.
    pub rm: f64,
    /// ηm: motor efficiency.
    pub eta_m: f64,
    /// ηg: gearbox efficiency.
    pub eta_g: f64,
    /// Kg: gear ratio (motor turns per output turn).
    pub kg: f64,
    /// Jm: the rotor's inertia about its own axis, kg m². It enters as the armature Kg²·Jm on
    /// the motor DoF's diagonal of the mass matrix, not as a body (the rotor spins at Kg θ̇
    /// relative to its stator; `docs/MODEL.md`). 0 when the hub inertia already includes it
    /// (the SRV02's Jeq).
    pub rotor_inertia: f64,
    pub drive: Drive,
    /// |u| limit in the drive's unit (V or A), used when a scenario turns saturation on
    /// without a limit of its own.
    pub input_limit: f64,
}

impl MotorDesc {
    /// Torque on the motor DoF, N m, for input `u` (V or A, see [`Drive`]) at output rate
    /// `theta_dot` (rad/s). The voltage form is written exactly as paper Eq. 3.
    #[inline]
    pub fn torque(&self, u: f64, theta_dot: f64) -> f64 {
        match self.drive {
            Drive::Voltage => {
                self.eta_m * self.eta_g * self.kt * self.kg * (u - self.kg * self.km * theta_dot)
                    / self.rm
            }
            Drive::Current => self.eta_m * self.eta_g * self.kt * self.kg * u,
        }
    }

    /// The viscous part of [`MotorDesc::torque`], N m s/rad: τ = (input part) − b θ̇ with
    /// b = ηm ηg Kt Km Kg²/Rm for a voltage drive (the back-EMF), 0 for a current drive.
    pub fn back_emf_damping(&self) -> f64 {
        match self.drive {
            Drive::Voltage => {
                self.eta_m * self.eta_g * self.kt * self.km * self.kg * self.kg / self.rm
            }
            Drive::Current => 0.0,
        }
    }

    /// The armature Kg²·Jm on the motor DoF, kg m².
    pub fn armature(&self) -> f64 {
        self.kg * self.kg * self.rotor_inertia
    }
}

/// Coulomb friction on a motor joint, regularized so that an explicit integrator can take it:
/// ```text
/// τc(θ̇) = −Fc tanh(θ̇ / ωs)
/// ```
/// τc: torque on the motor DoF (between the stator's body and the hub), N m; Fc ≥ 0: the
/// Coulomb (kinetic) friction torque at the output shaft, N m; θ̇: the motor joint's rate,
/// rad/s; ωs > 0: the regularization's velocity scale, rad/s. For |θ̇| ≫ ωs this is the
/// classical −Fc sign(θ̇) (Olsson, Åström, Canudas de Wit, Gäfvert, Lischinsky, "Friction
/// models and friction compensation", European Journal of Control 4(3), 1998, §2); near rest
/// it is a viscous slope Fc/ωs, so a held torque below Fc creeps at
/// θ̇ = ωs atanh(τ/Fc) instead of sticking. The stiffest rate it adds is Fc/(ωs J) for an
/// inertia J on the joint: explicit steps need h < 2 ωs J / Fc, which the scenario resolver
/// checks. `docs/PHYSICS.md` derives the test cases.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoulombFriction {
    /// Fc, N m (≥ 0; 0: none).
    pub torque: f64,
    /// ωs, rad/s (> 0).
    pub velocity_scale: f64,
}

impl CoulombFriction {
    /// No Coulomb friction (every plant then skips the term: its arithmetic is unchanged).
    pub const NONE: CoulombFriction = CoulombFriction {
        torque: 0.0,
        velocity_scale: DEFAULT_COULOMB_VELOCITY,
    };

    /// Whether there is any (Fc ≠ 0).
    #[inline]
    pub fn is_active(&self) -> bool {
        self.torque != 0.0
    }

    /// τc(θ̇) = −Fc tanh(θ̇/ωs), N m, for the joint rate `theta_dot` (rad/s).
    #[inline]
    pub fn torque_at(&self, theta_dot: f64) -> f64 {
        -self.torque * (theta_dot / self.velocity_scale).tanh()
    }
}

/// The default ωs of [`CoulombFriction`], rad/s: 0.01 rad/s is 2.6 % of the link's peak rate
/// on the paper's 35°, 0.1 Hz sine (0.38 rad/s), so the friction is at 96 % of Fc from
/// 0.02 rad/s on, and with the SRV02's Jeq = 0.0018 kg m² and Fc = 0.05 N m the stiffest rate
/// Fc/(ωs Jeq) is about 2.8e3 s⁻¹: the resolver's limit h λ < 2 allows h < 7.2e-4 s.
pub const DEFAULT_COULOMB_VELOCITY: f64 = 0.01;

/// One stage j: motor joint θj (parent: link j−1, or the base for j = 1) → hub j → coaxial flex
/// joint αj → link j, with the spring across the flex joint and the motor on the motor joint.
#[derive(Clone, Debug, PartialEq)]
pub struct StageDesc {
    /// θj: link j−1 (or base) → hub j.
    pub motor_joint: JointDesc,
    /// αj: hub j → link j, coaxial with the motor joint.
    pub flex_joint: JointDesc,
    pub hub: BodyDesc,
    pub link: BodyDesc,
    pub motor: MotorDesc,
    /// Beq: viscous friction on the motor DoF (URDF `<dynamics damping>`), N m s/rad.
    pub beq: f64,
    /// Coulomb friction on the motor DoF (URDF `<dynamics friction>`, or a scenario's
    /// `[plant.friction]`): no controller's nominal model includes it.
    pub coulomb: CoulombFriction,
    /// Bf: viscous damping of the flex joint, N m s/rad.
    pub flex_damping: f64,
    /// Kj: spring stiffness, torque −Kj (αj − αj0), N m/rad.
    pub stiffness: f64,
    /// αj0: the spring's rest angle, rad.
    pub rest_angle: f64,
}

impl StageDesc {
    /// The lumped parameters of this stage as the paper's 4-state model sees them: Jeq = the
    /// hub's inertia about the motor axis plus the armature Kg²·Jm, Jarm = the link's own inertia
    /// about the flex axis (parallel-axis theorem). For N = 1 on a fixed base with gravity along
    /// the axis this is the whole arm (paper Eq. 9); in a chain it is the stage alone.
    pub fn lumped(&self) -> ArmParams {
        let m = &self.motor;
        ArmParams {
            jeq: self.hub.inertia_about_axis(&self.motor_joint.axis) + m.armature(),
            jarm: self.link.inertia_about_axis(&self.flex_joint.axis),
            beq: self.beq,
            flex_damping: self.flex_damping,
            ks: self.stiffness,
            spring_rest: self.rest_angle,
            km: m.km,
            kg: m.kg,
            kt: m.kt,
            rm: m.rm,
            eta_m: m.eta_m,
            eta_g: m.eta_g,
            voltage_limit: m.input_limit,
        }
    }
}

/// The arm: N ≥ 1 stages in series from a fixed base.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmDescription {
    /// Where the description came from (file path or embedded name), for error messages.
    pub source: String,
    pub robot_name: String,
    /// The fixed root link.
    pub base: String,
    /// Gravity, world (= base) frame, m/s². Default (0, 0, −9.81).
    pub gravity: Vector3<f64>,
    /// Stage 1 (at the base) … stage N (at the tip).
    pub stages: Vec<StageDesc>,
    /// The tip point in the last link's frame, m (`<flexarm:tip>`), if the description names one.
    pub tip: Option<Vector3<f64>>,
    /// What the loader found questionable but usable (a link whose `<collision>` geometry
    /// disagrees with its `<inertial>`), one message each naming the link and both values.
    pub warnings: Vec<String>,
}

impl ArmDescription {
    /// The number of stages N.
    pub fn n_stages(&self) -> usize {
        self.stages.len()
    }

    /// The same arm with every stage's spring stiffness multiplied by `scale` (the paper's ±20 %
    /// uncertainty: 0.8, 1.2). Only the true plant is scaled; controllers keep the nominal arm.
    pub fn with_stiffness_scale(&self, scale: f64) -> Self {
        let mut d = self.clone();
        for s in &mut d.stages {
            s.stiffness *= scale;
        }
        d
    }

    /// The lumped 4-state parameters of a single-stage arm (`None` for N > 1).
    pub fn lumped(&self) -> Option<ArmParams> {
        match self.stages.as_slice() {
            [s] => Some(s.lumped()),
            _ => None,
        }
    }

    /// A single-stage description built in code from lumped parameters: both bodies with their
    /// COM on the axis, inertia `jeq` / `jarm` about it, coaxial joints along +z, voltage drive.
    /// Used to check that the URDF path and the in-code path agree.
    pub fn from_params(params: ArmParams) -> Self {
        let body = |name: &str, izz: f64| {
            BodyDesc::new(
                name,
                0.1,
                Vector3::zeros(),
                Matrix3::from_diagonal(&Vector3::new(izz, izz, izz)),
            )
        };
        let joint = |name: &str, parent: &str, child: &str, z: f64| JointDesc {
            name: name.into(),
            parent: parent.into(),
            child: child.into(),
            origin_xyz: Vector3::new(0.0, 0.0, z),
            origin_rot: Rotation3::identity(),
            axis: Vector3::z(),
            limits: None,
        };
        let p = &params;
        ArmDescription {
            source: "<in code>".into(),
            robot_name: "srv02_rotflex".into(),
            base: "base".into(),
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            stages: vec![StageDesc {
                motor_joint: joint("motor", "base", "hub", 0.1),
                flex_joint: joint("flex", "hub", "arm", 0.02),
                hub: body("hub", p.jeq),
                link: body("arm", p.jarm),
                motor: MotorDesc {
                    kt: p.kt,
                    km: p.km,
                    rm: p.rm,
                    eta_m: p.eta_m,
                    eta_g: p.eta_g,
                    kg: p.kg,
                    rotor_inertia: 0.0,
                    drive: Drive::Voltage,
                    input_limit: p.voltage_limit,
                },
                beq: p.beq,
                coulomb: CoulombFriction::NONE,
                flex_damping: p.flex_damping,
                stiffness: p.ks,
                rest_angle: p.spring_rest,
            }],
            tip: None,
            warnings: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parallel-axis theorem against a case with a known answer: a point-like mass 2 kg at
    /// (3, 4, 0) m turning about z has I = 2·25 = 50 kg m²; about x it has 2·16 = 32.
    #[test]
    fn inertia_about_axis_is_parallel_axis_theorem() {
        let b = BodyDesc::new("p", 2.0, Vector3::new(3.0, 4.0, 0.0), Matrix3::zeros());
        assert!((b.inertia_about_axis(&Vector3::z()) - 50.0).abs() < 1e-12);
        assert!((b.inertia_about_axis(&Vector3::x()) - 32.0).abs() < 1e-12);
    }

    /// The lumped view of a code-built stage gives back the numbers it was built from, and the
    /// voltage-drive torque is paper Eq. 3 term by term.
    #[test]
    fn lumped_view_round_trips_and_torque_is_eq3() {
        let p = ArmParams::paper();
        let d = ArmDescription::from_params(p.clone());
        let l = d.lumped().unwrap();
        assert_eq!(l, p);
        let m = &d.stages[0].motor;
        let (vm, w) = (2.5, -3.0);
        assert_eq!(m.torque(vm, w), p.motor_torque(vm, w));
        let want_b = 0.69 * 0.9 * 0.00767 * 0.0077 * 70.0 * 70.0 / 2.6;
        assert!((m.back_emf_damping() - want_b).abs() < 1e-15);
    }
}
