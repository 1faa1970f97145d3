//! Decoupled per-stage LQR, the controller of Quanser's 2-DOF serial flexible link courseware:
//! one 4-state LQR per joint on that joint's own model, the couplings ignored.

use nalgebra::{Matrix4, RowVector4};
use serde::{Deserialize, Serialize};

use super::linear::{self, reference_state, Feedforward};
use super::lqr::{care, CareSolution};
use super::vector_ismc::describe_per_stage;
use super::{stage0, Controller, Description, Eval};
use crate::dynamics::ControlModel;
use crate::error::{Error, Result};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// The weights of one joint's LQR, on Quanser's state order [θj, αj, θ̇j, α̇j] (rad, rad/s)
/// and its input (V or A).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuanserWeights {
    /// Diagonal of Q on [θ, α, θ̇, α̇], each ≥ 0 (θ's > 0).
    pub q: [f64; 4],
    /// R > 0.
    pub r: f64,
}

impl QuanserWeights {
    /// Quanser's weights for stage j of N (0-based): Q = diag(2500, 1, 1, 100) for the first
    /// stage and diag(2500, 1, 1, 50) for every later one (the courseware's link 1 and link 2),
    /// R = 10.
    pub fn quanser(j: usize) -> Self {
        QuanserWeights {
            q: [2500.0, 1.0, 1.0, if j == 0 { 100.0 } else { 50.0 }],
            r: 10.0,
        }
    }
}

/// Quanser's coordinates of one joint: x_q = T x, [θ, α, θ̇, α̇] = [x3, x1 − x3, x4, x2 − x4].
fn quanser_transform() -> Matrix4<f64> {
    #[rustfmt::skip]
    let t = Matrix4::new(
        0.0, 0.0, 1.0, 0.0,
        1.0, 0.0, -1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        0.0, 1.0, 0.0, -1.0,
    );
    t
}

/// Joint j's design: its 4-state model ([`ControlModel::stage_coefficients`] at y0), the CARE
/// solved in Quanser's coordinates, and the gain on [y, ẏ, θ, θ̇].
#[derive(Clone, Debug)]
pub struct StageLqr {
    pub weights: QuanserWeights,
    pub nominal: Coefficients,
    pub design: CareSolution,
    /// K = K_q T, on [y, ẏ, θ, θ̇].
    pub k: RowVector4<f64>,
}

/// Per joint j an LQR on its own 4-state model with the link inertia frozen at Mjj(y0)
/// (a1,j = −Kj/Mjj(y0), b1,j, F1,j, F2,j of [`ControlModel::stage_coefficients`]), designed
/// with Quanser's weights on [θ, α, θ̇, α̇] ([`QuanserWeights`]; with x_q = T x the CARE is
/// solved for (T A T⁻¹, T B) and K = K_q T), and followed along the reference as
/// [`super::Lqr`] does:
/// ```text
/// uj = u_ff,j − Kj (xj − x_ref,j)      (x_ref, u_ff per Feedforward on joint j's model)
/// ```
/// Source: Quanser, *2 DOF Serial Flexible Link* courseware (state-feedback design by LQR,
/// one controller per link); Anderson & Moore for the LQR itself. Gravity, the inertial
/// coupling and the Coriolis torques are not modelled: on a vertical chain it holds the
/// reference with the error its gains allow.
#[derive(Clone, Debug)]
pub struct DecoupledLqr {
    stages: Vec<StageLqr>,
    feedforward: Feedforward,
    quanser: bool,
}

impl DecoupledLqr {
    /// The design for `weights` (one per joint) at `y0` (rad). Errors as [`care`]'s.
    pub fn new(
        model: &ControlModel,
        weights: &[QuanserWeights],
        feedforward: Feedforward,
        y0: &[f64],
    ) -> Result<Self> {
        let t = quanser_transform();
        let t_inv = t.try_inverse().expect("T is invertible");
        let stages = (0..model.n_stages())
            .map(|j| {
                let nominal = model.stage_coefficients(j, y0);
                let (a, b) = linear::nominal_ab(&nominal);
                let w = weights[j];
                let design = care(&(t * a * t_inv), &(t * b), &w.q, w.r).map_err(|e| match e {
                    Error::Usage(m) => Error::Usage(format!("stage {}: {m}", j + 1)),
                    e => e,
                })?;
                let k = design.k * t;
                Ok(StageLqr {
                    weights: w,
                    nominal,
                    design,
                    k,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let quanser = weights
            .iter()
            .enumerate()
            .all(|(j, w)| *w == QuanserWeights::quanser(j));
        Ok(DecoupledLqr {
            stages,
            feedforward,
            quanser,
        })
    }

    /// Each joint's design.
    pub fn stages(&self) -> &[StageLqr] {
        &self.stages
    }
}

impl Controller for DecoupledLqr {
    fn name(&self) -> String {
        "decoupled_lqr".into()
    }

    fn describe(&self) -> Description {
        let weights: Vec<QuanserWeights> = self.stages.iter().map(|s| s.weights).collect();
        let gains: Vec<String> = self
            .stages
            .iter()
            .map(|s| linear::describe_gain(&s.k))
            .collect();
        Description {
            law: format!(
                "decoupled per-stage LQR (Quanser's 2-DOF serial flexible link courseware), each on its joint's 4-state model, {}",
                linear::describe_feedforward(self.feedforward)
            ),
            tuning: format!(
                "{} on [θ, α, θ̇, α̇]: {}; K on [y, ẏ, θ, θ̇] = {}",
                if self.quanser { "Quanser's weights" } else { "weights from the scenario" },
                describe_per_stage(&weights, |w| format!(
                    "Q = diag({}), R = {}",
                    w.q.map(|v| v.to_string()).join(", "),
                    w.r
                )),
                gains.join("; ")
            ),
        }
    }

    fn n_stages(&self) -> usize {
        self.stages.len()
    }

    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], _z: &[f64], out: &mut Eval) {
        for (j, s) in self.stages.iter().enumerate() {
            let (xr, uff) = reference_state(self.feedforward, &s.nominal, &r[j]);
            let xs = stage0(&x[4 * j..4 * j + 4]);
            out.stages[j].u = uff - (s.k * (xs - xr))[0];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr::care_residual;
    use crate::dynamics::{ChainModel, ControlModel};
    use crate::model::generate::Preset;

    /// Each joint's design on the 2DSFL keeps the single-stage LQR's algebraic checks: the CARE
    /// residual in Quanser's coordinates is at round-off (relative 1e-12, as for `Lqr`), and
    /// the closed loop A − B K of the joint's model in the plant's coordinates [y, ẏ, θ, θ̇] is
    /// Hurwitz (every real part below −0.1 s⁻¹). K = K_q T is checked against the transformed
    /// design: T (A − B K) T⁻¹ = A_q − B_q K_q to 1e-9 relative.
    #[test]
    fn each_stage_design_solves_its_riccati_equation_and_stabilises_its_model() {
        let desc = Preset::Quanser2dsfl.description().unwrap();
        let model = ControlModel::new(&ChainModel::new(&desc).unwrap());
        let w: Vec<QuanserWeights> = (0..2).map(QuanserWeights::quanser).collect();
        let law = DecoupledLqr::new(&model, &w, Feedforward::ModelInverse, &[0.0, 0.0]).unwrap();
        let t = quanser_transform();
        let t_inv = t.try_inverse().unwrap();
        for (j, s) in law.stages().iter().enumerate() {
            let (a, b) = linear::nominal_ab(&s.nominal);
            let (aq, bq) = (t * a * t_inv, t * b);
            let q = Matrix4::from_diagonal(&nalgebra::Vector4::from_column_slice(&s.weights.q));
            let (_, rel) = care_residual(&aq, &bq, &q, s.weights.r, &s.design.p);
            assert!(rel < 1e-12, "stage {}: relative residual {rel:e}", j + 1);
            let acl = a - b * s.k;
            let eig = linear::eigenvalues(&acl);
            assert!(eig.iter().all(|l| l.re < -0.1), "stage {}: {eig:?}", j + 1);
            let diff = t * acl * t_inv - (aq - bq * s.design.k);
            assert!(
                diff.norm() < 1e-9 * aq.norm(),
                "stage {}: coordinates",
                j + 1
            );
        }
    }
}
