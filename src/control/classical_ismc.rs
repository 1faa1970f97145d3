//! Classical integral sliding mode control on the barrier ISMC's surfaces: the paper's
//! back-stepping structure ([`super::ismc_core`]) with the barrier terms replaced by the
//! discontinuous switching law, and its boundary-layer (saturation) version — the chattering
//! baseline the paper argues against (Utkin & Shi, "Integral sliding mode in systems operating
//! under uncertainty conditions", CDC 1996; boundary layer: Slotine & Li, *Applied Nonlinear
//! Control*, 1991, §7.3; the paper's SMC baselines Panchal et al. \[17\], Rsetam et al. \[22\]).
//!
//! # The law
//! ```text
//! us  = −k1 σ(s1/φ1)      (rad/s², link loop)
//! Vms = −k2 σ(s2/φ2)      (rad/s², motor loop; in volts k2/F2n)
//! σ = sign (switching = "sign") or sat(v) = clamp(v, −1, 1) (switching = "boundary_layer")
//! ```
//! everything else (s1, s2, uo, Vmn, SMD, initial states) as in [`super::ismc_core`]; units:
//! s1, s2, φ1, φ2 in rad/s, k1, k2 in rad/s². With the sign function, sliding needs
//! k_i > sup|δ_i| (the matched perturbations of [`super::ismc_core`]); the boundary layer
//! trades that for |s_i| ≲ φ_i.
//!
//! # Default tuning (tuned once, from a stated perturbation bound)
//! k_i = 1.25 · δ̄_i with δ̄ the bound of the plant-side perturbation under the paper's
//! uncertainty (|TL| ≤ 0.35 rad/s², |ΔKs| ≤ 20 % of nominal) over the design envelope
//! |α| ≤ ᾱ = 0.01496 rad (0.857°: twice the deflection the paper's references demand, see
//! [`super::ismc_core::design_envelope`]):
//! δ̄1 = 0.35 + 0.2·|a1n|·ᾱ = 1.529 rad/s² → k1 = 1.911;
//! δ̄2 = 0.35 + 0.2·(|a1n| + b1n)·ᾱ = 3.691 rad/s² → k2 = 4.613.
//! φ1 = ε1 = φ2 = ε2 = 0.01 rad/s: the same band as the barrier (same accuracy target).
//! The terms a1n e3 and d(u̇̂)/dt are not bounded a priori (they are the cascade's own
//! errors) — which is exactly why the paper's barrier, whose gain grows without bound at the
//! band edge, needs no bound. A test recomputes k1, k2 from the model and the references.

use serde::{Deserialize, Serialize};

use super::ismc_core::{self, SurfaceGains};
use super::{stage0, Controller, Description, Eval};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// The switching function σ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Switching {
    /// σ = sign: the classical discontinuous law (chatters).
    Sign,
    /// σ = sat(s/φ): continuous inside the boundary layer |s| ≤ φ.
    BoundaryLayer,
}

/// Gains of the classical ISMC (module doc for the defaults' source).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassicalIsmcGains {
    /// Surface and SMD gains: paper Table 2 (c1 s⁻², c2 s⁻¹, c3 s⁻², c4 s⁻¹, ko rad/s, γo
    /// rad⁻¹, τo s).
    /// The TOML keeps them in the same table as the law's own gains (`[controller.gains]`).
    #[serde(flatten)]
    pub surface: SurfaceGains,
    /// k1: link-loop switching gain, rad/s². Default 1.911.
    pub k1: f64,
    /// k2: motor-loop switching gain, rad/s² (k2/F2n volts). Default 4.613.
    pub k2: f64,
    /// φ1, φ2: boundary-layer widths, rad/s (used by `boundary_layer` only). Default 0.01
    /// (the barrier's ε1, ε2).
    pub phi1: f64,
    pub phi2: f64,
}

impl Default for ClassicalIsmcGains {
    fn default() -> Self {
        ClassicalIsmcGains {
            surface: SurfaceGains::default(),
            k1: 1.911,
            k2: 4.613,
            phi1: 0.01,
            phi2: 0.01,
        }
    }
}

impl ClassicalIsmcGains {
    /// The first gain that is not a finite number > 0, as (name, value).
    pub fn first_invalid(&self) -> Option<(&'static str, f64)> {
        self.surface.first_invalid_with(&[
            ("k1", self.k1),
            ("k2", self.k2),
            ("phi1", self.phi1),
            ("phi2", self.phi2),
        ])
    }
}

/// Classical ISMC, sign or boundary layer (module doc).
#[derive(Clone, Debug)]
pub struct ClassicalIsmc {
    pub gains: ClassicalIsmcGains,
    pub switching: Switching,
    /// The controller's nominal model.
    pub nominal: Coefficients,
    surfaces: SurfaceGains,
}

impl ClassicalIsmc {
    pub fn new(gains: ClassicalIsmcGains, switching: Switching, nominal: Coefficients) -> Self {
        ClassicalIsmc {
            gains,
            switching,
            nominal,
            surfaces: gains.surface,
        }
    }

    #[inline]
    fn sigma(&self, s: f64, phi: f64) -> f64 {
        match self.switching {
            Switching::Sign => ismc_core::sign(s),
            Switching::BoundaryLayer => (s / phi).clamp(-1.0, 1.0),
        }
    }
}

impl Controller for ClassicalIsmc {
    fn name(&self) -> String {
        match self.switching {
            Switching::Sign => "ismc_sign",
            Switching::BoundaryLayer => "ismc_boundary_layer",
        }
        .into()
    }

    fn describe(&self) -> Description {
        let g = &self.gains;
        let (law, layer) = match self.switching {
            Switching::Sign => ("sign(s)", String::new()),
            Switching::BoundaryLayer => (
                "sat(s/φ)",
                format!(
                    ", φ1 = {}, φ2 = {} rad/s (= the barrier's ε)",
                    g.phi1, g.phi2
                ),
            ),
        };
        Description {
            law: format!("classical ISMC on the barrier ISMC's surfaces and SMD, switching −k {law} in both loops"),
            tuning: format!(
                "k1 = {}, k2 = {} rad/s²{layer} ({}): k = 1.25 × the bound of the plant-side perturbation for |TL| ≤ 0.35 rad/s², ±20 % Ks, |α| ≤ 0.857° (twice the deflection the references demand); surfaces and SMD as paper Table 2",
                g.k1,
                g.k2,
                super::defaults_word(*g == ClassicalIsmcGains::default())
            ),
        }
    }

    fn n_states(&self) -> usize {
        4
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        ismc_core::init(&stage0(x), &r[0], z)
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        let g = &self.gains;
        ismc_core::eval(
            &self.surfaces,
            &self.nominal,
            &stage0(x),
            &r[0],
            z,
            |s1| -g.k1 * self.sigma(s1, g.phi1),
            |s2| -g.k2 * self.sigma(s2, g.phi2),
            out,
        )
    }

    fn max_stable_step(&self) -> Option<f64> {
        Some(self.surfaces.max_stable_step())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// Pins the default switching gains to the stated rule k_i = 1.25·δ̄_i with
    /// δ̄1 = 0.35 + 0.2|a1n|ᾱ, δ̄2 = 0.35 + 0.2(|a1n| + b1n)ᾱ and ᾱ the envelope of the paper's
    /// references (module doc); the defaults are rounded to 4 significant digits, hence 1e-3
    /// relative.
    #[test]
    fn default_switching_gains_follow_the_perturbation_bound() {
        let n = ArmParams::paper().coefficients();
        let (alpha, _) = crate::control::ismc_core::paper_envelope(n.a1);
        let d1 = 0.35 + 0.2 * n.a1.abs() * alpha;
        let d2 = 0.35 + 0.2 * (n.a1.abs() + n.b1) * alpha;
        let g = ClassicalIsmcGains::default();
        assert!(
            (g.k1 / (1.25 * d1) - 1.0).abs() < 1e-3,
            "k1 {} vs {}",
            g.k1,
            1.25 * d1
        );
        assert!(
            (g.k2 / (1.25 * d2) - 1.0).abs() < 1e-3,
            "k2 {} vs {}",
            g.k2,
            1.25 * d2
        );
    }

    /// The boundary layer is continuous and linear inside the layer; sign switches by 2k.
    #[test]
    fn switching_functions() {
        let n = ArmParams::paper().coefficients();
        let bl = ClassicalIsmc::new(ClassicalIsmcGains::default(), Switching::BoundaryLayer, n);
        assert_eq!(bl.sigma(0.005, 0.01), 0.5);
        assert_eq!(bl.sigma(0.5, 0.01), 1.0);
        let sg = ClassicalIsmc::new(ClassicalIsmcGains::default(), Switching::Sign, n);
        assert_eq!(
            (
                sg.sigma(1e-12, 0.01),
                sg.sigma(-1e-12, 0.01),
                sg.sigma(0.0, 0.01)
            ),
            (1.0, -1.0, 0.0)
        );
    }
}
