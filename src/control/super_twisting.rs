//! Super-twisting sliding mode control on the barrier ISMC's surfaces: the paper's
//! back-stepping structure ([`super::ismc_core`]) with each barrier term replaced by the
//! super-twisting algorithm (Levant, "Sliding order and sliding accuracy in sliding mode
//! control", Int. J. Control 58, 1993; Moreno & Osorio, CDC 2008; the paper's baseline
//! Rsetam et al. \[27\], super-twisting-based ISMC).
//!
//! # The law
//! ```text
//! us  = −a1 |s1|^½ sign(s1) + w1,   ẇ1 = −b1 sign(s1)      (link loop, rad/s²)
//! Vms = −a2 |s2|^½ sign(s2) + w2,   ẇ2 = −b2 sign(s2)      (motor loop, rad/s²)
//! ```
//! everything else as in [`super::ismc_core`]; w1(0) = w2(0) = 0 in slots 4, 5 of
//! `CtrlState`. Units: s in rad/s, a_i in rad^½ s^−3/2, b_i in rad/s³. The control is
//! continuous (the discontinuity is integrated), and with |δ̇_i| ≤ L_i the surface reaches
//! s_i = ṡ_i = 0 in finite time for b_i > L_i and a_i large enough.
//!
//! # Default tuning (tuned once, from a stated perturbation-rate bound)
//! Levant's standard choice a = 1.5 √L, b = 1.1 L, with L_i a bound on |δ̇_i|:
//! - link loop: the plant-side perturbation's rate under the paper's uncertainty,
//!   |ṪL| ≤ 0.35·0.63 = 0.2205 rad/s³ plus the ±20 % stiffness error on the deflection rate,
//!   over the design envelope |α̇| ≤ ᾱ̇ = 0.1042 rad/s (twice what the paper's references
//!   demand, [`super::ismc_core::design_envelope`]): L1 = 0.2205 + 0.2·|a1n|·ᾱ̇ = 8.432 →
//!   a1 = 4.356, b1 = 9.275;
//! - motor loop: its perturbation also holds the rate of the estimated u̇ (the cascade's own
//!   signal, with no a-priori bound), so it gets the usual cascade time-scale separation
//!   instead: ten times faster than the link loop (the super-twisting convergence time scales
//!   as 1/√L), L2 = 100·L1 = 843.2 → a2 = 43.56, b2 = 927.5.
//! (With the plant-side bound alone in the motor loop, L2 ≈ 2.7·L1, the cascade limit-cycles
//! and diverges on the −20 % stiffness square: the separation is needed, not a re-tune.)
//! A test recomputes the gains from the model and the references.

use serde::{Deserialize, Serialize};

use super::ismc_core::{self, sign, SurfaceGains};
use super::{stage0, Controller, Description, Eval};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// Gains of the super-twisting ISMC (module doc for the defaults' source).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuperTwistingGains {
    /// Surface and SMD gains: paper Table 2.
    /// The TOML keeps them in the same table as the law's own gains (`[controller.gains]`).
    #[serde(flatten)]
    pub surface: SurfaceGains,
    /// Link loop: a1 (rad^½ s^−3/2), b1 (rad/s³). Defaults 4.356, 9.275.
    pub a1: f64,
    pub b1: f64,
    /// Motor loop: a2, b2. Defaults 43.56, 927.5.
    pub a2: f64,
    pub b2: f64,
}

impl Default for SuperTwistingGains {
    fn default() -> Self {
        SuperTwistingGains {
            surface: SurfaceGains::default(),
            a1: 4.356,
            b1: 9.275,
            a2: 43.56,
            b2: 927.5,
        }
    }
}

impl SuperTwistingGains {
    /// The first gain that is not a finite number > 0, as (name, value).
    pub fn first_invalid(&self) -> Option<(&'static str, f64)> {
        self.surface.first_invalid_with(&[
            ("a1", self.a1),
            ("b1", self.b1),
            ("a2", self.a2),
            ("b2", self.b2),
        ])
    }
}

const W1: usize = 4;
const W2: usize = 5;

/// Super-twisting ISMC (module doc).
#[derive(Clone, Debug)]
pub struct SuperTwisting {
    pub gains: SuperTwistingGains,
    /// The controller's nominal model.
    pub nominal: Coefficients,
    surfaces: SurfaceGains,
}

impl SuperTwisting {
    pub fn new(gains: SuperTwistingGains, nominal: Coefficients) -> Self {
        SuperTwisting {
            gains,
            nominal,
            surfaces: gains.surface,
        }
    }
}

impl Controller for SuperTwisting {
    fn name(&self) -> String {
        "super_twisting".into()
    }

    fn describe(&self) -> Description {
        let g = &self.gains;
        Description {
            law: "super-twisting ISMC on the barrier ISMC's surfaces and SMD: −a|s|^½ sign(s) + w, ẇ = −b sign(s), in both loops".into(),
            tuning: format!(
                "a1 = {}, b1 = {}, a2 = {}, b2 = {} ({}): Levant's a = 1.5√L, b = 1.1 L; link loop L1 = bound of the perturbation's rate (|ṪL| ≤ 0.22 rad/s³, ±20 % Ks, |α̇| ≤ 0.104 rad/s = twice the rate the references demand), motor loop 10× faster (L2 = 100 L1); surfaces and SMD as paper Table 2",
                g.a1,
                g.b1,
                g.a2,
                g.b2,
                super::defaults_word(*g == SuperTwistingGains::default())
            ),
        }
    }

    fn n_states(&self) -> usize {
        6
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        ismc_core::init(&stage0(x), &r[0], z)
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        let g = &self.gains;
        let sta = |s: f64, a: f64, w: f64| -a * s.abs().sqrt() * sign(s) + w;
        ismc_core::eval(
            &self.surfaces,
            &self.nominal,
            &stage0(x),
            &r[0],
            z,
            |s1| sta(s1, g.a1, z[W1]),
            |s2| sta(s2, g.a2, z[W2]),
            out,
        );
        let [s1, s2] = out.stages[0].s;
        out.zdot[W1] = -g.b1 * sign(s1);
        out.zdot[W2] = -g.b2 * sign(s2);
    }

    fn max_stable_step(&self) -> Option<f64> {
        Some(self.surfaces.max_stable_step())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// Pins the defaults to Levant's a = 1.5√L, b = 1.1L with L1 from the envelope of the
    /// paper's references and L2 = 100·L1 (module doc); defaults rounded to 4 significant
    /// digits, hence 1e-3 relative.
    #[test]
    fn default_super_twisting_gains_follow_levants_rule() {
        let n = ArmParams::paper().coefficients();
        let (_, alpha_dot) = crate::control::ismc_core::paper_envelope(n.a1);
        let l1 = 0.35 * 0.63 + 0.2 * n.a1.abs() * alpha_dot;
        let l2 = 100.0 * l1;
        let g = SuperTwistingGains::default();
        let close = |got: f64, want: f64, what: &str| {
            assert!((got / want - 1.0).abs() < 1e-3, "{what}: {got} vs {want}")
        };
        close(g.a1, 1.5 * l1.sqrt(), "a1");
        close(g.b1, 1.1 * l1, "b1");
        close(g.a2, 1.5 * l2.sqrt(), "a2");
        close(g.b2, 1.1 * l2, "b2");
    }
}
