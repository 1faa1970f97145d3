//! The rapier plant's options (`[plant.rapier]` of a scenario): how the spring, the damping and
//! the inputs enter rapier, the physics step and the solver substeps. Each default is explained
//! on its field.

use serde::{Deserialize, Serialize};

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
    /// Physics steps per control period `period`.
    pub fn steps_per_period(&self, period: f64) -> u32 {
        if self.physics_step_s > 0.0 {
            ((period / self.physics_step_s).round() as u32).max(1)
        } else {
            1
        }
    }
}
