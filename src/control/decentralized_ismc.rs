//! The decentralized barrier ISMC for an N-stage arm: every joint runs the SRV02 law of
//! [`super::BarrierIsmc`] on its own 4-state model, the couplings between stages left to the
//! integral sliding mode (`docs/CONTROLLER.md` §8).

use super::barrier_ismc::{BarrierIsmc, BarrierIsmcGains, SmdStart};
use super::vector_ismc::{describe_gains, describe_per_stage};
use super::{stage0, Controller, Description, Eval};
use crate::dynamics::ControlModel;
use crate::reference::RefSample;

/// Joint j runs paper Eqs. 14–46 ([`BarrierIsmc`]) on the state [yj, ẏj, θj, θ̇j] with the
/// constant coefficients of [`ControlModel::stage_coefficients`] frozen at the initial link
/// angles y0:
/// ```text
/// a1,j = −Kj/Mjj(y0),  b1,j = Kj/Jr,j,  F1,j = Dj/Jr,j,  F2,j = kτ,j/Jr,j
/// ```
/// (Mjj the link side's mass-matrix diagonal: link j and everything it carries). What the
/// vector law ([`super::VectorIsmc`]) computes from M(y) and h(y, ẏ) — the inertial coupling
/// between stages, the centrifugal and Coriolis torques and gravity — is left to the integral
/// sliding mode to reject. Internal states stage-major [z1, z2, η, vo] per joint. For N = 1
/// this is the paper's law with the nominal model recomputed from the URDF.
#[derive(Clone, Debug)]
pub struct DecentralizedIsmc {
    stages: Vec<BarrierIsmc>,
}

impl DecentralizedIsmc {
    /// Joint j with `gains[j]`, its coefficients at `y0` (rad, N entries).
    ///
    /// # Panics
    /// If `gains.len()` or `y0.len()` ≠ N (the scenario layer checks it first).
    pub fn new(
        model: &ControlModel,
        gains: &[BarrierIsmcGains],
        smd_start: SmdStart,
        barrier_clamp: f64,
        y0: &[f64],
    ) -> Self {
        let n = model.n_stages();
        assert!(
            gains.len() == n && y0.len() == n,
            "one set of gains and one y0 per joint"
        );
        let stages = (0..n)
            .map(|j| {
                let mut b = BarrierIsmc::new(gains[j], model.stage_coefficients(j, y0), smd_start);
                b.barrier_clamp = barrier_clamp;
                b
            })
            .collect();
        DecentralizedIsmc { stages }
    }

    /// Each joint's law.
    pub fn stages(&self) -> &[BarrierIsmc] {
        &self.stages
    }
}

impl Controller for DecentralizedIsmc {
    fn name(&self) -> String {
        "decentralized_ismc".into()
    }

    fn describe(&self) -> Description {
        let gains: Vec<BarrierIsmcGains> = self.stages.iter().map(|s| *s.gains()).collect();
        let a1: Vec<String> = self
            .stages
            .iter()
            .map(|s| crate::text::fmt_num(s.nominal().a1))
            .collect();
        Description {
            law: "the paper's barrier ISMC + SMD run per joint on its own 4-state model (a1,j = −Kj/Mjj(y0)), the couplings left to the integral sliding mode".into(),
            tuning: format!(
                "paper Table 2 per joint: {}; a1 = [{}] s⁻²",
                describe_per_stage(&gains, describe_gains),
                a1.join(", ")
            ),
        }
    }

    fn n_stages(&self) -> usize {
        self.stages.len()
    }

    fn n_states(&self) -> usize {
        4 * self.stages.len()
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        for (j, (c, (xs, zs))) in self
            .stages
            .iter()
            .zip(x.chunks_exact(4).zip(z.chunks_exact_mut(4)))
            .enumerate()
        {
            zs.copy_from_slice(&c.init_states(&stage0(xs), &r[j]));
        }
    }

    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        for (j, c) in self.stages.iter().enumerate() {
            let k = 4 * j;
            out.stages[j] = c.eval_stage(
                &stage0(&x[k..k + 4]),
                &r[j],
                &z[k..k + 4],
                &mut out.zdot[k..k + 4],
            );
        }
    }

    fn bands(&self) -> Option<Vec<[f64; 2]>> {
        Some(
            self.stages
                .iter()
                .map(|s| [s.gains().eps1, s.gains().eps2])
                .collect(),
        )
    }

    fn max_stable_step(&self) -> Option<f64> {
        self.stages
            .iter()
            .filter_map(|s| s.max_stable_step())
            .reduce(f64::min)
    }
}
