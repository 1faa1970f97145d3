//! The nominal chain as the model-based N-stage controllers use it (`docs/CONTROLLER.md` §8):
//! the full 2N-DoF model of [`ChainModel`] (built from the nominal URDF) evaluated by its own
//! O(N) algorithms, plus the per-joint constants of the motor side.
//!
//! The back-stepping of the paper splits each stage into a link loop (the link angle yj driven
//! by the spring's deflection αj, the virtual input) and a motor loop (αj driven by the motor).
//! On the chain (Spong's complete elastic-joint model: M. W. Spong, "Modeling and control of
//! elastic joint robots", *ASME J. Dyn. Syst. Meas. Control* 109(4), 1987) both loops are
//! coupled through the inertia; the controllers use two evaluations of the full model:
//! ```text
//! (i)  τflex(x, v) = [RNEA(q, q̇, q̈ = [θ̈ = v, α̈ = 0])]flex rows      (N m)
//!      the spring torques that give the links the accelerations ÿ = v with the springs held
//!      (α̈ = 0: every hub turns with its link): M(y)·v + h(y, ẏ) of the rigid arm at the actual
//!      configuration, hub spin and gravity included;
//! (ii) u(x, w): the inputs (V or A per stage) that give the deflections α̈ = w, with the
//!      springs' torques −K(α − α0) − Bf α̇ on the flex DoFs: the motor torques of one
//!      hybrid-dynamics pass ([`super::hybrid`]) through the motors' Q = kτ u − D θ̇
//! ```
//! with q = [θj, αj], q̇ from the stage-major state x = [yj, ẏj, θj, θ̇j] (αj = yj − θj) and no
//! disturbance. (i) treats the deflections' accelerations as zero: the hubs' spin inertia times
//! α̈ is what it leaves to the controller's robustness. (ii) is exact on the model, inputs'
//! inertial cross-coupling included (the diagonal α̈ ≈ α̈0 − (kτ/Jr) u of the decentralized laws
//! is 0.6 % to 10 % off on the shipped chains). For N = 1, (i) is Jarm·v and (ii) is
//! u = ((a1 − b1) α + F1 θ̇ − w)/F2: the paper's 4-state model (Eq. 9, `docs/MODEL.md` §3).

use std::sync::Arc;

use super::algorithms::{crba, rnea};
use super::data::ChainData;
use super::hybrid::{motor_torques_for_deflections, HybridStage};
use super::model::ChainModel;
use super::state_to_qv;
use crate::model::Coefficients;

/// One joint's motor side and spring, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlStage {
    /// Kj, N m/rad.
    pub stiffness: f64,
    /// α0,j, rad.
    pub rest_angle: f64,
    /// Bf,j, N m s/rad.
    pub flex_damping: f64,
    /// Jr,j: hub j's inertia about its axis + the armature Kg²·Jm, kg m².
    pub jr: f64,
    /// kτ,j: motor torque per unit input, N m/V (ηm ηg Kt Kg/Rm) or N m/A (ηm ηg Kt Kg).
    pub input_gain: f64,
    /// Dj = Beq,j + the back-EMF damping, N m s/rad.
    pub damping: f64,
    /// The back-EMF part of Dj (ηm ηg Kt Km Kg²/Rm; 0 for a current drive), N m s/rad: a torque
    /// τ on the motor DoF takes the input u = (τ + back_emf·θ̇j)/kτ,j.
    pub back_emf: f64,
}

/// The controllers' model of the arm (module doc): immutable, shared (`Arc`).
#[derive(Clone, Debug)]
pub struct ControlModel {
    full: ChainModel,
    stages: Vec<ControlStage>,
}

/// The workspace of [`ControlModel`]'s evaluations, allocated once ([`ControlModel::data`]).
#[derive(Clone, Debug)]
pub struct ControlData {
    pub(crate) chain: ChainData,
    /// q, q̇ and a q̈ or generalized force, 2N entries each.
    pub(crate) q: Vec<f64>,
    pub(crate) v: Vec<f64>,
    pub(crate) a: Vec<f64>,
    /// The hybrid pass's per-stage storage and its N-vectors: spring torques, deflection
    /// accelerations, motor torques, motor accelerations.
    hybrid: Vec<HybridStage>,
    tau_f: Vec<f64>,
    alpha_dd: Vec<f64>,
    tau_m: Vec<f64>,
    theta_dd: Vec<f64>,
    /// One result per joint, N: (i) or (ii) of the module doc, or the controller's own use.
    pub(crate) out: Vec<f64>,
}

impl ControlModel {
    /// The model of the nominal chain `full`.
    pub fn new(full: &ChainModel) -> Arc<ControlModel> {
        let stages = (0..full.n_stages())
            .map(|j| {
                let hub = &full.bodies[2 * j];
                let s = &full.stages[j];
                // Hub j's inertia about its own axis (z of its z-axis frame), parallel-axis
                // theorem for an off-axis COM, plus the rotor's armature.
                let c = hub.com;
                let jr =
                    hub.inertia[(2, 2)] + hub.mass * (c.x * c.x + c.y * c.y) + full.armature[2 * j];
                ControlStage {
                    stiffness: s.stiffness,
                    rest_angle: s.rest_angle,
                    flex_damping: s.flex_damping,
                    jr,
                    input_gain: s.motor.torque(1.0, 0.0),
                    damping: s.beq + s.motor.back_emf_damping(),
                    back_emf: s.motor.back_emf_damping(),
                }
            })
            .collect();
        Arc::new(ControlModel {
            full: full.clone(),
            stages,
        })
    }

    /// N.
    pub fn n_stages(&self) -> usize {
        self.stages.len()
    }

    /// Joint j's motor side and spring.
    pub fn stage(&self, j: usize) -> &ControlStage {
        &self.stages[j]
    }

    /// A workspace for this model (the only allocation its evaluations need).
    pub fn data(&self) -> ControlData {
        let n = self.n_stages();
        ControlData {
            chain: ChainData::new(&self.full),
            q: vec![0.0; 2 * n],
            v: vec![0.0; 2 * n],
            a: vec![0.0; 2 * n],
            hybrid: vec![HybridStage::default(); n],
            tau_f: vec![0.0; n],
            alpha_dd: vec![0.0; n],
            tau_m: vec![0.0; n],
            theta_dd: vec![0.0; n],
            out: vec![0.0; n],
        }
    }

    /// (i) of the module doc: the spring torques τflex (N m) that give the links ÿ = `d.out`
    /// (rad/s², N, replaced by the torques) at the state x (4N, stage-major). One RNEA over 2N
    /// bodies; its kinematics stay valid for [`ControlModel::inputs_for_deflection_accel`] at
    /// the same x.
    pub(crate) fn spring_torques_for(&self, d: &mut ControlData, x: &[f64]) {
        state_to_qv(x, &mut d.q, &mut d.v);
        for (j, &a) in d.out.iter().enumerate() {
            d.a[2 * j] = a;
            d.a[2 * j + 1] = 0.0;
        }
        let tau = rnea(&self.full, &mut d.chain, &d.q, &d.v, &d.a);
        for (j, o) in d.out.iter_mut().enumerate() {
            *o = tau[2 * j + 1];
        }
    }

    /// (ii) of the module doc: the inputs u (V or A per stage) that give the deflections the
    /// accelerations α̈ = `d.out` (rad/s², N, replaced by the inputs) on the nominal model, at
    /// the x of the last [`ControlModel::spring_torques_for`] (its kinematics are reused). One
    /// hybrid-dynamics pass over 2N bodies ([`super::hybrid`]).
    pub(crate) fn inputs_for_deflection_accel(&self, d: &mut ControlData) {
        for (j, s) in self.stages.iter().enumerate() {
            let (alpha, alpha_dot) = (d.q[2 * j + 1], d.v[2 * j + 1]);
            d.tau_f[j] = -s.stiffness * (alpha - s.rest_angle) - s.flex_damping * alpha_dot;
        }
        d.alpha_dd.copy_from_slice(&d.out);
        motor_torques_for_deflections(
            &self.full,
            &mut d.chain,
            &mut d.hybrid,
            &d.v,
            &d.tau_f,
            &d.alpha_dd,
            &mut d.tau_m,
            &mut d.theta_dd,
        );
        // Q(2j) = kτ u − D θ̇ (`generalized_forces`), so u = (τm + D θ̇)/kτ.
        for (j, s) in self.stages.iter().enumerate() {
            d.out[j] = (d.tau_m[j] + s.damping * d.v[2 * j]) / s.input_gain;
        }
    }

    /// (ii) of the module doc, allocating (for tests): the inputs that give the deflection
    /// accelerations `alpha_dd` at x.
    pub fn inputs_for_deflection_accelerations(&self, x: &[f64], alpha_dd: &[f64]) -> Vec<f64> {
        let mut d = self.data();
        self.spring_torques_for(&mut d, x);
        d.out.copy_from_slice(alpha_dd);
        self.inputs_for_deflection_accel(&mut d);
        d.out
    }

    /// The gravity torques on the flex joints with the arm rigid at the link angles y (rad, N)
    /// and at rest (N m), into `d.out`: (i) at x = [yj, 0, yj, 0] with ÿ = 0. One RNEA.
    pub(crate) fn gravity_torques_into(&self, d: &mut ControlData, y: impl Fn(usize) -> f64) {
        for j in 0..self.n_stages() {
            let yj = y(j);
            d.q[2 * j] = yj;
            d.q[2 * j + 1] = 0.0;
        }
        d.v.iter_mut().for_each(|v| *v = 0.0);
        d.a.iter_mut().for_each(|a| *a = 0.0);
        let tau = rnea(&self.full, &mut d.chain, &d.q, &d.v, &d.a);
        for (j, o) in d.out.iter_mut().enumerate() {
            *o = tau[2 * j + 1];
        }
    }

    /// (i) of the module doc, allocating (for tests, designs and reports).
    pub fn spring_torques(&self, x: &[f64], accel: &[f64]) -> Vec<f64> {
        let mut d = self.data();
        d.out.copy_from_slice(accel);
        self.spring_torques_for(&mut d, x);
        d.out
    }

    /// The gravity torques on the flex joints of the rigid arm at rest at y (N m), allocating.
    pub fn gravity_torques(&self, y: &[f64]) -> Vec<f64> {
        let mut d = self.data();
        self.gravity_torques_into(&mut d, |j| y[j]);
        d.out
    }

    /// Mjj(y): the inertia about flex axis j of everything the spring j carries (link j and
    /// the stages beyond it, rigid at the link angles y, rad), kg m²: the flex rows' diagonal
    /// of the full mass matrix at q = [y, 0] (one CRBA, allocating).
    pub fn link_inertias(&self, y: &[f64]) -> Vec<f64> {
        let mut d = self.data();
        for (j, &yj) in y.iter().enumerate() {
            d.q[2 * j] = yj;
            d.q[2 * j + 1] = 0.0;
        }
        let m = crba(&self.full, &mut d.chain, &d.q);
        (0..self.n_stages())
            .map(|j| m[(2 * j + 1, 2 * j + 1)])
            .collect()
    }

    /// Joint j's 4-state coefficients (paper Eq. 9, `docs/MODEL.md` §3) with the link inertia
    /// frozen at Mjj(y0) ([`ControlModel::link_inertias`]): a1 = −Kj/Mjj, b1 = Kj/Jr,j,
    /// F1 = Dj/Jr,j, F2 = kτ,j/Jr,j, dℓ = Bf,j/Mjj, dh = Bf,j/Jr,j, α0,j. For N = 1 these are the
    /// paper's a1, b1, F1, F2 (Mjj = Jarm) to round-off.
    pub fn stage_coefficients(&self, j: usize, y0: &[f64]) -> Coefficients {
        let mjj = self.link_inertias(y0)[j];
        let s = &self.stages[j];
        Coefficients {
            a1: -s.stiffness / mjj,
            b1: s.stiffness / s.jr,
            f1: s.damping / s.jr,
            f2: s.input_gain / s.jr,
            df_link: s.flex_damping / mjj,
            df_hub: s.flex_damping / s.jr,
            rest: s.rest_angle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::generate::Preset;
    use crate::model::ArmParams;

    /// N = 1: the model is the paper's 4-state model. The coefficients equal
    /// `ArmParams::coefficients` of the paper to 1e-12 relative (the two paths sum the same
    /// inertias in a different order); (i) is Jarm·v; (ii) is ((a1 − b1) α + F1 θ̇ − w)/F2.
    #[test]
    fn single_stage_control_model_is_the_four_state_model() {
        let m = ControlModel::new(&ChainModel::new(&Preset::Srv02.description().unwrap()).unwrap());
        let p = ArmParams::paper();
        let pc = p.coefficients();
        let c = m.stage_coefficients(0, &[0.3]);
        for (name, got, want) in [
            ("a1", c.a1, pc.a1),
            ("b1", c.b1, pc.b1),
            ("f1", c.f1, pc.f1),
            ("f2", c.f2, pc.f2),
        ] {
            assert!(
                ((got - want) / want).abs() < 1e-12,
                "{name}: {got} vs {want}"
            );
        }
        let x = [0.7, 2.0, 0.6, -1.5];
        let tau = m.spring_torques(&x, &[3.0]);
        assert!(
            (tau[0] - p.jarm * 3.0).abs() < 1e-12 * p.jarm * 3.0,
            "{tau:?}"
        );
        let w = 0.8;
        let u = m.inputs_for_deflection_accelerations(&x, &[w])[0];
        let want = ((pc.a1 - pc.b1) * (x[0] - x[2]) + pc.f1 * x[3] - w) / pc.f2;
        assert!((u - want).abs() < 1e-10 * want.abs(), "{u} vs {want}");
    }
}
