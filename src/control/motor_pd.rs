//! Motor PD with gravity compensation, the standard regulator of flexible-joint arms (P. Tomei,
//! "A simple PD controller for robots with elastic joints", *IEEE Trans. Autom. Control* 36(10),
//! 1991; A. De Luca's course on flexible robots lists it first), on the nominal arm's model
//! ([`crate::dynamics::ControlModel`]).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::vector_ismc::describe_per_stage;
use super::{Controller, Description, Eval, Workspace};
use crate::dynamics::ControlModel;
use crate::reference::RefSample;

/// The PD gains of one joint, on the motor angle θj.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorPdGains {
    /// Kp, N m/rad (> 0).
    pub kp: f64,
    /// Kd, N m s/rad (≥ 0).
    pub kd: f64,
}

impl MotorPdGains {
    /// The first gain out of range, as (name, message).
    pub fn validate(&self) -> std::result::Result<(), (&'static str, String)> {
        if !(self.kp.is_finite() && self.kp > 0.0) {
            return Err((
                "kp",
                format!("{}: must be a finite number > 0 (N m/rad)", self.kp),
            ));
        }
        if !(self.kd.is_finite() && self.kd >= 0.0) {
            return Err((
                "kd",
                format!("{}: must be a finite number ≥ 0 (N m s/rad)", self.kd),
            ));
        }
        Ok(())
    }
}

/// Motor PD with gravity compensation. Per joint j, with yd,j the reference, g(y) the gravity
/// torques on the flex joints of the arm held rigid at rest at y (N m, one RNEA:
/// [`ControlModel::gravity_torques`]) and Kj, α0,j, kτ,j, Dj and the back-EMF damping kb,j of
/// [`crate::dynamics::ControlStage`]:
/// ```text
/// θd = yd − α0 + K⁻¹ g(yd)                       (the motor angle that holds yd statically)
/// τj = Kp,j (θd,j − θj) + Kd,j (ẏd,j − θ̇j) + gj(yd) + Dj ẏd,j
/// uj = (τj + kb,j θ̇j) / kτ,j                     (V or A, as stage j's drive is)
/// ```
/// For a constant yd this is Tomei's regulator, globally asymptotically stable for Kp larger
/// than the gravity torques' gradient. For a moving yd it gets the velocity reference ẏd and
/// the motor's own viscous torque along it, Dj ẏd,j (Dj = Beq,j + kb,j, known to the model):
/// without it the PD lags by Dj ẏd/Kp, 18° on the 2DSFL's first stage (Beq = 4 N m s/rad) at
/// 0.2 Hz. No internal states, no model of the links' inertia beyond gravity.
///
/// Default tuning ([`MotorPd::tuned`]), per joint: the joint's rigid inertia J = Jr,j + Mjj(y0)
/// (motor side plus everything it carries, kg m²) gets a critically damped pole pair at a third
/// of the joint's flexible frequency with the motor held, ωn = √(Kj/Mjj(y0))/3 (so the PD does
/// not excite the spring): Kp = J ωn², Kd = max(2 J ωn − Dj, 0) (the motor's own damping Dj
/// already acts).
#[derive(Clone, Debug)]
pub struct MotorPd {
    model: Arc<ControlModel>,
    gains: Vec<MotorPdGains>,
    /// Whether the gains are [`MotorPd::tuned`]'s.
    tuned: bool,
}

impl MotorPd {
    /// The law with the given gains per joint.
    ///
    /// # Panics
    /// If `gains.len()` ≠ N.
    pub fn new(model: Arc<ControlModel>, gains: Vec<MotorPdGains>) -> Self {
        assert_eq!(gains.len(), model.n_stages(), "one set of gains per joint");
        MotorPd {
            model,
            gains,
            tuned: false,
        }
    }

    /// The gains of the default rule (type doc) at the initial link angles `y0` (rad).
    pub fn tuned_gains(model: &ControlModel, y0: &[f64]) -> Vec<MotorPdGains> {
        let m = model.link_inertias(y0);
        (0..model.n_stages())
            .map(|j| {
                let s = model.stage(j);
                let mjj = m[j];
                let j_rigid = s.jr + mjj;
                let wn = (s.stiffness / mjj).sqrt() / 3.0;
                MotorPdGains {
                    kp: j_rigid * wn * wn,
                    kd: (2.0 * j_rigid * wn - s.damping).max(0.0),
                }
            })
            .collect()
    }

    /// The law with the default rule's gains at `y0`.
    pub fn tuned(model: Arc<ControlModel>, y0: &[f64]) -> Self {
        let gains = Self::tuned_gains(&model, y0);
        MotorPd {
            model,
            gains,
            tuned: true,
        }
    }

    /// The gains per joint.
    pub fn gains(&self) -> &[MotorPdGains] {
        &self.gains
    }
}

impl Controller for MotorPd {
    fn name(&self) -> String {
        "motor_pd".into()
    }

    fn describe(&self) -> Description {
        let f = crate::text::fmt_num;
        Description {
            law: "motor PD with gravity compensation (Tomei 1991): τ = Kp(θd − θ) + Kd(ẏd − θ̇) + g(yd) + D ẏd, θd = yd − α0 + K⁻¹g(yd)".into(),
            tuning: format!(
                "{}: {}",
                if self.tuned {
                    "per joint a critically damped pole pair at ωn = √(Kj/Mjj(y0))/3 on J = Jr,j + Mjj(y0)"
                } else {
                    "gains from the scenario"
                },
                describe_per_stage(&self.gains, |g| format!("Kp = {} N m/rad, Kd = {} N m s/rad", f(g.kp), f(g.kd)))
            ),
        }
    }

    fn n_stages(&self) -> usize {
        self.model.n_stages()
    }

    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], _z: &[f64], out: &mut Eval) {
        let n = self.model.n_stages();
        let d = out
            .work
            .control
            .as_mut()
            .expect("MotorPd::eval needs the workspace of Controller::workspace");
        self.model.gravity_torques_into(d, |j| r[j].xd);
        for j in 0..n {
            let s = self.model.stage(j);
            let g = &self.gains[j];
            let xs = &x[4 * j..4 * j + 4];
            let grav = d.out[j];
            let theta_d = r[j].xd - s.rest_angle + grav / s.stiffness;
            let tau = g.kp * (theta_d - xs[2])
                + g.kd * (r[j].xd_dot - xs[3])
                + grav
                + s.damping * r[j].xd_dot;
            out.stages[j].u = (tau + s.back_emf * xs[3]) / s.input_gain;
        }
    }

    fn workspace(&self) -> Workspace {
        Workspace {
            control: Some(self.model.data()),
        }
    }
}
