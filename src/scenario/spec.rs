//! The scenario file's schema: serde structs that mirror the TOML (unknown fields are errors),
//! every field and its default documented where it is declared.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::control::{
    BarrierIsmcGains, ClassicalIsmcGains, Feedforward, InputProfile, LqrWeights, MotorPdGains,
    PidGains, PoleSpec, QuanserWeights, SmdStart, SuperTwistingGains, Switching,
};
use crate::metrics::MetricsConfig;
use crate::plant::RapierOptions;
use crate::sim::{Coupling, CtrlIntegrator, OnEscape};

pub use super::physics::{EndStopSpec, FrictionSpec, PayloadSpec, TiltSpec};

/// Value of `plant.urdf` that means the URDF embedded in the binary (identical to
/// `urdf/srv02_rotflex.urdf`).
pub const BUILTIN_URDF: &str = "builtin";

/// One value for every stage (a TOML table) or one per stage (an array of tables). Parsed by
/// looking at the TOML value's type, so the inner type's own error messages (unknown fields,
/// bad values) reach the user unchanged.
#[derive(Clone, Debug, PartialEq)]
pub enum PerStage<T> {
    One(T),
    Each(Vec<T>),
}

impl<T: Clone> PerStage<T> {
    /// The value of each of `n` stages, or `None` if an array's length is not `n`.
    pub fn for_stages(&self, n: usize) -> Option<Vec<T>> {
        match self {
            PerStage::One(v) => Some(vec![v.clone(); n]),
            PerStage::Each(v) => (v.len() == n).then(|| v.clone()),
        }
    }

    /// Every value given, with its index in the file (`None` for a single table).
    pub fn items(&self) -> Vec<(Option<usize>, &T)> {
        match self {
            PerStage::One(v) => vec![(None, v)],
            PerStage::Each(v) => v.iter().enumerate().map(|(i, v)| (Some(i), v)).collect(),
        }
    }
}

impl<T: Default> Default for PerStage<T> {
    /// One default value for every stage.
    fn default() -> Self {
        PerStage::One(T::default())
    }
}

impl<T: Serialize> Serialize for PerStage<T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            PerStage::One(v) => v.serialize(s),
            PerStage::Each(v) => v.serialize(s),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for PerStage<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for V<T> {
            type Value = PerStage<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table (one for every stage) or an array of tables (one per stage)")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                T::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(PerStage::One)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                Vec::<T>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))
                    .map(PerStage::Each)
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Name of the run and of its output folder. Default: the file's stem.
    #[serde(default)]
    pub name: String,
    /// Free text shown in reports. Default: empty.
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub plant: PlantSpec,
    pub controller: ControllerSpec,
    /// The reference of each stage's link angle: one table (`[reference]`: N = 1, or the same
    /// for every stage) or one per stage (`[[reference]]`). Required by every controller but
    /// `open_loop`; absent, xd ≡ 0 is recorded and no tip-position error is measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<PerStage<ReferenceSpec>>,
    #[serde(default)]
    pub timing: TimingSpec,
    #[serde(default)]
    pub saturation: SaturationSpec,
    /// What the controller measures (`[sensors]`, see [`SensorSpec`]). Default: the exact
    /// state, as the paper assumes.
    #[serde(default, skip_serializing_if = "SensorSpec::is_exact")]
    pub sensors: SensorSpec,
    /// How its input reaches the plant (`[actuator]`, see [`ActuatorSpec`]). Default: at once
    /// and unquantized.
    #[serde(default, skip_serializing_if = "ActuatorSpec::is_ideal")]
    pub actuator: ActuatorSpec,
    #[serde(default)]
    pub barrier: BarrierSpec,
    #[serde(default)]
    pub metrics: MetricsConfig,
    #[serde(default)]
    pub output: OutputSpec,
}

/// Which plant, with which true parameters and disturbance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// `analytic` (default): the paper's 4-state model (RK4) for a single-stage arm on which
    /// gravity does no work, else the articulated-body model of the N-stage chain (RK4).
    /// `rapier`: the multibody built from the URDF in rapier3d-f64 (see `plant::rapier`); it
    /// runs only in sampled coupling: a scenario with `timing.coupling = "continuous"` runs on
    /// it sampled at the same period (noted in the resolved scenario.toml).
    pub kind: PlantKind,
    /// The arm's URDF: `builtin` (default: the embedded `urdf/srv02_rotflex.urdf`) or a path
    /// relative to the scenario file's folder.
    pub urdf: String,
    /// Multiplies the true plant's spring stiffness (the paper's ±20 %: 0.8, 1.2); the
    /// controller keeps the URDF's nominal value. Default 1.
    pub stiffness_scale: f64,
    /// Initial state, stage-major: [y (deg), ẏ (deg/s), θ (deg), θ̇ (deg/s)] per stage, 4N
    /// numbers (y_j = θ_j + α_j is link j's angle relative to link j−1). Default: at rest at 0.
    pub initial_state_deg: Vec<f64>,
    /// TL(t) = amplitude sin(omega t + phase) on the (first) link, rad/s²: the link's torque is
    /// Jarm·TL. Default: none.
    pub disturbance: DisturbanceSpec,
    /// One disturbance per stage (on link j, torque Jarm,j·TLj), instead of `disturbance`.
    /// Default: empty (then `disturbance` acts on link 1 and the other links have none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub disturbances: Vec<DisturbanceSpec>,
    /// Options of the rapier plant (`[plant.rapier]`; ignored by the analytic plant). Every
    /// field and its default is documented on `plant::RapierOptions`.
    pub rapier: RapierOptions,
    /// A payload fixed to a link, unknown to the controller (`[plant.payload]`, see
    /// [`PayloadSpec`]). Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadSpec>,
    /// The base tilted (`[plant.tilt]`, see [`TiltSpec`]): gravity acts on the links'
    /// off-axis centres of mass. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt: Option<TiltSpec>,
    /// Coulomb and extra viscous friction on the motor joints, unknown to the controller
    /// (`[plant.friction]`, see [`FrictionSpec`]). Default: none (the URDF's own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionSpec>,
    /// End stops a link hits (`[[plant.end_stops]]`, see [`EndStopSpec`]; rapier plant
    /// only). Default: none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub end_stops: Vec<EndStopSpec>,
    /// The flexible joints' mechanical range, degrees: stops at ±range from the spring's rest
    /// angle (rapier joint limits; rapier plant only). Default: none (unlimited).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flex_range_deg: Option<f64>,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec {
            kind: PlantKind::Analytic,
            urdf: BUILTIN_URDF.into(),
            stiffness_scale: 1.0,
            initial_state_deg: Vec::new(),
            disturbance: DisturbanceSpec::default(),
            disturbances: Vec::new(),
            rapier: RapierOptions::default(),
            payload: None,
            tilt: None,
            friction: None,
            end_stops: Vec::new(),
            flex_range_deg: None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    Analytic,
    Rapier,
}

impl PlantKind {
    /// The plant's name in reports and output folders.
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Analytic => "analytic",
            PlantKind::Rapier => "rapier",
        }
    }
}

/// TL(t) = amplitude · sin(omega · t + phase).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceSpec {
    /// rad/s² (the paper: 0.35). Default 0.
    pub amplitude: f64,
    /// rad/s (the paper: 0.63). Default 0.
    pub omega: f64,
    /// rad. Default 0.
    pub phase: f64,
}

/// The controller, by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerSpec {
    /// The paper's barrier ISMC + SMD.
    BarrierIsmc(BarrierIsmcSpec),
    /// Open loop: Vm = profile(t), no feedback, no internal states.
    OpenLoop(OpenLoopSpec),
    /// Full-state LQR with reference feedforward ([`crate::control::Lqr`]).
    Lqr(LqrSpec),
    /// Pole-placement state feedback by Ackermann's formula ([`crate::control::PolePlacement`]).
    PolePlacement(PolePlacementSpec),
    /// PID on the tip angle ([`crate::control::Pid`]).
    Pid(PidSpec),
    /// Classical ISMC on the barrier ISMC's surfaces, sign or boundary layer
    /// ([`crate::control::ClassicalIsmc`]).
    ClassicalIsmc(ClassicalIsmcSpec),
    /// Super-twisting ISMC on the same surfaces ([`crate::control::SuperTwisting`]).
    SuperTwisting(SuperTwistingSpec),
    /// The paper's law carried joint by joint onto an N-stage arm
    /// ([`crate::control::VectorIsmc`]; any N, N = 1 included).
    VectorIsmc(VectorIsmcSpec),
    /// The SRV02 law per joint, couplings left to the sliding mode
    /// ([`crate::control::DecentralizedIsmc`]).
    DecentralizedIsmc(DecentralizedIsmcSpec),
    /// Motor PD with gravity compensation ([`crate::control::MotorPd`]).
    MotorPd(MotorPdSpec),
    /// One LQR per joint with Quanser's weights ([`crate::control::DecoupledLqr`]).
    DecoupledLqr(DecoupledLqrSpec),
    /// A law the running program registered under `name` (a Rust [`super::UserLaw`] or a
    /// Python controller), built for each run from its resolved scenario.
    User(UserSpec),
}

/// `kind = "user"`: a law registered with the group the scenario is resolved in
/// ([`super::ArmCache::with_law`]; Python: the `laws=` of `flexarm.sweep`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserSpec {
    /// The name the law is registered under.
    pub name: String,
}

/// `kind = "vector_ismc"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VectorIsmcSpec {
    /// κ: past the band, s is clamped to κ·ε (default 0.999).
    pub barrier_clamp: f64,
    /// `[controller.gains]` (every joint) or `[[controller.gains]]` (one per joint): the
    /// barrier ISMC's gains, defaults the paper's Table 2 for every joint. The SMD starts at
    /// zero, as the paper writes it.
    pub gains: PerStage<BarrierIsmcGains>,
}

impl Default for VectorIsmcSpec {
    fn default() -> Self {
        VectorIsmcSpec {
            barrier_clamp: 0.999,
            gains: PerStage::default(),
        }
    }
}

/// `kind = "decentralized_ismc"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DecentralizedIsmcSpec {
    /// As for `barrier_ismc` (default `zero`).
    pub smd_start: SmdStart,
    /// κ (default 0.999).
    pub barrier_clamp: f64,
    /// As for `vector_ismc`.
    pub gains: PerStage<BarrierIsmcGains>,
}

impl Default for DecentralizedIsmcSpec {
    fn default() -> Self {
        DecentralizedIsmcSpec {
            smd_start: SmdStart::Zero,
            barrier_clamp: 0.999,
            gains: PerStage::default(),
        }
    }
}

/// `kind = "motor_pd"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorPdSpec {
    /// `[controller.gains]` or `[[controller.gains]]`: kp (N m/rad), kd (N m s/rad). Absent:
    /// per joint the rule of `control::MotorPd` (critically damped at a third of the joint's
    /// flexible frequency).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<PerStage<MotorPdGains>>,
}

/// `kind = "decoupled_lqr"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DecoupledLqrSpec {
    /// As for `lqr` (default `model_inverse`, on each joint's own model).
    pub feedforward: Feedforward,
    /// `[controller.weights]` or `[[controller.weights]]`: q on Quanser's [θ, α, θ̇, α̇], r.
    /// Absent: Quanser's diag(2500, 1, 1, 100) for the first joint, diag(2500, 1, 1, 50) for
    /// every later one, R = 10.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<PerStage<QuanserWeights>>,
}

/// `kind = "lqr"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrSpec {
    /// `model_inverse` (default: track the nominal model's state along xd plus its
    /// feedforward voltage) or `static` (regulate to [xd, 0, xd, 0], N̄ scaling).
    pub feedforward: Feedforward,
    /// `[controller.weights]`: q = diagonal of Q on [y, ẏ, θ, θ̇] (default [232, 0, 0, 0]), r
    /// (default 1): slowest closed-loop pole at 20 rad/s.
    pub weights: LqrWeights,
}

/// `kind = "pole_placement"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolePlacementSpec {
    /// As for `lqr` (default `model_inverse`).
    pub feedforward: Feedforward,
    /// `[controller.poles]`: zeta (default 0.6), omega_n (rad/s, default 20), extra_poles
    /// (s⁻¹, default [−30, −40]) — the Quanser courseware's specification.
    pub poles: PoleSpec,
}

/// `kind = "pid"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidSpec {
    /// `[controller.gains]`: kp (V/rad), ti_s, td_s, n, tt_s, anti_windup; defaults by the
    /// Tyreus–Luyben rule on the nominal model.
    pub gains: PidGains,
}

/// `kind = "classical_ismc"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassicalIsmcSpec {
    /// `sign` (default: the classical discontinuous law) or `boundary_layer` (sat(s/φ)).
    pub switching: Switching,
    /// `[controller.gains]`: the surfaces' c1..c4 and SMD ko, gamma_o, tau_o (paper Table 2),
    /// k1, k2 (rad/s², default 1.911, 4.613 from the perturbation bound), phi1, phi2 (rad/s,
    /// default 0.01).
    pub gains: ClassicalIsmcGains,
}

impl Default for ClassicalIsmcSpec {
    fn default() -> Self {
        ClassicalIsmcSpec {
            switching: Switching::Sign,
            gains: ClassicalIsmcGains::default(),
        }
    }
}

/// `kind = "super_twisting"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuperTwistingSpec {
    /// `[controller.gains]`: c1..c4, ko, gamma_o, tau_o (paper Table 2) and a1, b1, a2, b2
    /// (default 4.356, 9.275, 43.56, 927.5 by Levant's rule).
    pub gains: SuperTwistingGains,
}

/// `kind = "open_loop"`: the input profile in `[controller.profile]` (one for every stage) or
/// `[[controller.profile]]` (one per stage), by its own `kind`: `constant` (value), `step`
/// (before = 0, after, at_s = 0), `sine` (offset = 0, amplitude, frequency_hz, phase_deg = 0),
/// `chirp` (offset = 0, amplitude, f0_hz, f1_hz, sweep_s); values in the stage's input unit (V
/// for a voltage drive, A for a current drive); formulas on `control::InputProfile`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSpec {
    pub profile: PerStage<InputProfile>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BarrierIsmcSpec {
    /// `zero` (default, as the paper writes it) or `consistent` (the SMD at its equilibrium:
    /// vo(0) = u̇(0), η(0) = u(0) − tan(u̇(0)/ko)/γo, so η̇(0) = vo(0)).
    pub smd_start: SmdStart,
    /// κ: past the band, s is clamped to κ·ε (default 0.999; see `BarrierIsmc`).
    pub barrier_clamp: f64,
    /// Gains; defaults are the paper's Table 2.
    pub gains: BarrierIsmcGains,
}

impl Default for BarrierIsmcSpec {
    fn default() -> Self {
        BarrierIsmcSpec {
            smd_start: SmdStart::Zero,
            barrier_clamp: 0.999,
            gains: BarrierIsmcGains::default(),
        }
    }
}

/// The tip-angle reference, by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// xd = S(t/onset_s) · amplitude_deg · sin(2π frequency_hz t + phase_deg); onset_s = 0 is
    /// the raw sine.
    Sine {
        amplitude_deg: f64,
        frequency_hz: f64,
        #[serde(default)]
        phase_deg: f64,
        #[serde(default)]
        onset_s: f64,
    },
    /// ±amplitude_deg square wave, +amplitude on the first half period.
    Square { amplitude_deg: f64, period_s: f64 },
    /// The square wave through ωf⁴/(s + ωf)⁴, starting at rest.
    PrefilteredSquare {
        amplitude_deg: f64,
        period_s: f64,
        omega_f: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSpec {
    /// `continuous` (default for the analytic plant: the paper's continuous-time loop) or
    /// `sampled` (controller every period_s, voltage held). Continuous coupling exists only for
    /// the analytic plant: on `plant.kind = "rapier"` a continuous scenario runs sampled at the
    /// same period_s, and its resolved scenario.toml records that.
    pub coupling: Coupling,
    /// Controller period / recording tick T, s. Default 1e-5 (RK4 with the paper's SMD gains
    /// needs ≤ 2.78e-5 s; 1e-5 s is converged, `docs/CONTROLLER.md` §5).
    pub period_s: f64,
    /// RK4 steps per period. Default 1.
    pub substeps: u32,
    /// Sampled coupling only: how the controller's states are integrated over a period:
    /// `euler` (default: z_{k+1} = z_k + T ż_k, the discrete-time law a real-time target runs;
    /// at 1e-5 s it stays within 3e-5° of the continuous loop on the paper's sine) or `rk4`
    /// (RK4 against the held sample; its fast SMD states then run a whole period against a
    /// stale measurement, 0.024° off and s2 touching ε2 at 1e-5 s).
    pub controller_integrator: CtrlIntegrator,
    /// Simulated time, s. Default 20 (the paper's figures).
    pub duration_s: f64,
    /// Accept an integration step above the controller's RK4 stability limit. Default false:
    /// such a step is refused, because the SMD would diverge.
    pub allow_unstable_step: bool,
    /// The most integration steps (ticks × substeps) a run may take; a longer run is refused
    /// before it starts, with its count in the message. Default 2e8: 100 times the paper's 20 s
    /// at 1e-5 s, about 20 s of the SRV02's sampled analytic loop or 12 minutes of a 2-stage
    /// rapier chain on the project's machine.
    pub max_steps: f64,
    /// Continuous coupling only: `rk4` (default: classical RK4 at period_s / substeps, the
    /// step the paper's SMD needs) or `stiff` (Radau IIA of order 5 with error control,
    /// `docs/CONTROLLER.md` §9: its own steps, small only where the solution is fast; period_s
    /// is then the recording and metric grid, not a step). Written only when `stiff`.
    #[serde(skip_serializing_if = "Integrator::is_rk4")]
    pub integrator: Integrator,
    /// `stiff` only: relative tolerance of the local error. Default 1e-8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// `stiff` only: absolute tolerance, in each state's SI unit (rad, rad/s, and the
    /// controller states' own). Default 1e-10.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// `stiff` only: the largest step, s. Default 1e-2 (a tenth of the SRV02's closed-loop
    /// time constants, so no step hides a transient between its stages).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step_s: Option<f64>,
}

/// The continuous coupling's integrator ([`TimingSpec::integrator`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    #[default]
    Rk4,
    Stiff,
}

impl Integrator {
    fn is_rk4(&self) -> bool {
        *self == Integrator::Rk4
    }
}

/// Defaults of the stiff integrator's tolerances ([`TimingSpec`]).
pub const STIFF_RTOL: f64 = 1e-8;
pub const STIFF_ATOL: f64 = 1e-10;
pub const STIFF_MAX_STEP: f64 = 1e-2;

impl Default for TimingSpec {
    fn default() -> Self {
        TimingSpec {
            coupling: Coupling::Continuous,
            period_s: 1e-5,
            substeps: 1,
            controller_integrator: CtrlIntegrator::Euler,
            duration_s: 20.0,
            allow_unstable_step: false,
            max_steps: 2e8,
            integrator: Integrator::Rk4,
            rtol: None,
            atol: None,
            max_step_s: None,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SaturationSpec {
    /// Clamp each |u_j| to `limit_v`. Default false (the paper's scenarios are unsaturated).
    pub enabled: bool,
    /// The limit for every stage, in the stage's input unit (V, or A for a current drive).
    /// Default 0 = each stage's URDF limit (`voltage_limit` / `current_limit`; Quanser's DAC:
    /// 10 V).
    pub limit_v: f64,
}

/// The measurement model of the sampled loop (`crate::sim::sensors`; sampled coupling only):
/// encoders on θ and α, seeded noise, velocity estimation. Every stage gets the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Encoder counts per revolution on θ and α (Quanser's SRV02: 4096 in quadrature, 8192
    /// with the high-resolution option). Default 0: exact angles.
    pub encoder_counts: u32,
    /// σ of the additive Gaussian noise on each measured angle, degrees, ≥ 0. Default 0.
    pub noise_deg: f64,
    /// The noise generator's seed. Default 1.
    pub seed: u64,
    /// `exact` (default: the true rates), `filtered` (the filtered difference
    /// ωc s/(s + ωc) of the measured angles, Tustin at the period) or `smd` (the paper's sliding
    /// mode differentiator on each measured angle, forward Euler at the period; gains
    /// `smd_ko`, `smd_gamma`, `smd_tau_s`).
    pub velocity: crate::sim::sensors::VelocityEstimate,
    /// The velocity filter's cut-off ωc/2π, Hz, > 0. Default 50 (Quanser's courseware).
    pub velocity_cutoff_hz: f64,
    /// The differentiator's ko, rad/s, > 0 (it follows rates up to ko π/2). Default 50
    /// (`crate::sim::sensors::SmdGains::default` says why).
    #[serde(skip_serializing_if = "is_default_smd_ko")]
    pub smd_ko: f64,
    /// Its γo, rad⁻¹, > 0, with ko γo T < 2 at the period T (forward Euler's stability).
    /// Default 10 (ko γo T = 0.5 at 1 kHz).
    #[serde(skip_serializing_if = "is_default_smd_gamma")]
    pub smd_gamma: f64,
    /// Its output low-pass's τo, s, > T/2 (forward Euler's stability). Default 1/(2π·50) s
    /// (the courseware filter's 50 Hz).
    #[serde(skip_serializing_if = "is_default_smd_tau")]
    pub smd_tau_s: f64,
}

// The differentiator's gains appear in a resolved scenario only where they differ from the
// defaults, so that the files of scenarios without them stay as they were.
fn is_default_smd_ko(v: &f64) -> bool {
    *v == crate::sim::sensors::SmdGains::default().ko
}
fn is_default_smd_gamma(v: &f64) -> bool {
    *v == crate::sim::sensors::SmdGains::default().gamma
}
fn is_default_smd_tau(v: &f64) -> bool {
    *v == crate::sim::sensors::SmdGains::default().tau
}

impl Default for SensorSpec {
    fn default() -> Self {
        let smd = crate::sim::sensors::SmdGains::default();
        SensorSpec {
            encoder_counts: 0,
            noise_deg: 0.0,
            seed: 1,
            velocity: crate::sim::sensors::VelocityEstimate::Exact,
            velocity_cutoff_hz: 50.0,
            smd_ko: smd.ko,
            smd_gamma: smd.gamma,
            smd_tau_s: smd.tau,
        }
    }
}

impl SensorSpec {
    /// Whether the controller gets the exact state: no quantization, no noise, exact
    /// velocities (the seed, the cut-off and the differentiator's gains alone change nothing;
    /// the table can be left out).
    pub fn is_exact(&self) -> bool {
        self.encoder_counts == 0
            && self.noise_deg == 0.0
            && self.velocity == crate::sim::sensors::VelocityEstimate::Exact
    }
}

/// The actuation model of the sampled loop (`crate::sim::sensors`; sampled coupling only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSpec {
    /// Whole control periods between a sample and the application of its input (the
    /// computation delay), at most 1e6. Default 0.
    pub delay_periods: u32,
    /// DAC resolution in bits over ±`dac_range` (Quanser's Q8: 16 bits over ±10 V), 1…32.
    /// Default 0: no quantization.
    pub dac_bits: u32,
    /// The DAC's range ±range, in the input's unit (V, or A for a current drive). Default 0:
    /// each stage's URDF limit (`voltage_limit` / `current_limit`). The DAC clamps to it, so it
    /// saturates the input even with `[saturation]` off. Only with `dac_bits`.
    pub dac_range: f64,
}

impl Default for ActuatorSpec {
    fn default() -> Self {
        ActuatorSpec {
            delay_periods: 0,
            dac_bits: 0,
            dac_range: 0.0,
        }
    }
}

impl ActuatorSpec {
    /// Whether the input is applied at once and unquantized (the table can be left out).
    pub fn is_ideal(&self) -> bool {
        *self == ActuatorSpec::default()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BarrierSpec {
    /// `continue` (default: count escapes, keep the clamped control) or `stop`.
    pub on_escape: OnEscape,
}

impl Default for BarrierSpec {
    fn default() -> Self {
        BarrierSpec {
            on_escape: OnEscape::Continue,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Trajectory sampling interval, s; a whole multiple of `timing.period_s`. Default 1e-3.
    pub record_every_s: f64,
    /// Write PNG plots. Default true.
    pub plots: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            record_every_s: 1e-3,
            plots: true,
        }
    }
}
