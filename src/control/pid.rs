//! PID on the tip angle, with a first-order derivative filter and back-calculation
//! anti-windup.
//!
//! # The law (parallel ISA form, Åström & Hägglund, *Advanced PID Control*, 2006, §3.3–3.5)
//! ```text
//! e  = xd − y                                   (rad; y = x1 the tip angle)
//! P  = Kp e
//! D  = Kp Td (e − w)/Tf,   ẇ = (e − w)/Tf,   Tf = Td/N     (= Kp Td s/(Tf s + 1) · e)
//! v  = P + I + D                                (V, before saturation)
//! İ  = (Kp/Ti) e + (sat(v) − v)/Tt              (back-calculation; the second term only
//!                                               when the simulator saturates)
//! Vm = v
//! ```
//! Internal states z = [I (V), w (rad)]; I(0) = 0, w(0) = e(0) (so D(0) = 0: no derivative
//! kick at the start). The derivative acts on the filtered error of the measured tip angle only
//! (the PID does not use ẏ, θ or θ̇). The PID is given the scenario's saturation limit at
//! construction, so its integrator stops winding up exactly when the simulator clamps Vm.
//! There is no reference feedforward: it is the classical tip-angle PID the paper's
//! literature uses as the simplest baseline (Akyuz & Bingul \[1\]).
//!
//! # Default tuning (the source): Tyreus–Luyben on the nominal model
//! Under proportional control Vm = Kp (xd − y) the nominal loop's characteristic polynomial is
//! s⁴ + F1n s³ + (b1n − a1n) s² − a1n F1n s − a1n F2n Kp; it crosses the imaginary axis at
//! ωu = √(−a1n) = √(Ks/Jarm) = 19.85 rad/s with the ultimate gain Ku = b1n/F2n = 10.14 V/rad,
//! so Tu = 2π/ωu = 0.3166 s. The Tyreus–Luyben rule (Luyben, *Process Modeling, Simulation
//! and Control*, 1990; a less oscillatory Ziegler–Nichols variant) gives Kp = Ku/2.2 =
//! 4.608 V/rad, Ti = 2.2 Tu = 0.6964 s, Td = Tu/6.3 = 0.05025 s; N = 10 and Tt = √(Ti Td) =
//! 0.1871 s are Åström–Hägglund's standard choices. A test recomputes Ku, Tu and the gains.

use serde::{Deserialize, Serialize};

use super::{Controller, Description, Eval};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// PID gains, SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    /// Kp, V/rad. Default 4.608 (Tyreus–Luyben, module doc).
    pub kp: f64,
    /// Ti, s (integral time, > 0). Default 0.6964.
    pub ti_s: f64,
    /// Td, s (derivative time, ≥ 0; 0 = PI). Default 0.05025.
    pub td_s: f64,
    /// N: derivative filter Tf = Td/N (> 0). Default 10.
    pub n: f64,
    /// Tt, s: back-calculation tracking time (> 0). Default 0.1871 = √(Ti Td).
    pub tt_s: f64,
    /// Back-calculation anti-windup on (default true). Off, the integrator winds up freely
    /// under saturation (for demonstrating windup).
    pub anti_windup: bool,
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains {
            kp: 4.608,
            ti_s: 0.6964,
            td_s: 0.05025,
            n: 10.0,
            tt_s: 0.1871,
            anti_windup: true,
        }
    }
}

impl PidGains {
    /// Checks the ranges (messages name the field).
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let pos = |name: &str, v: f64| {
            (v.is_finite() && v > 0.0).then_some(()).ok_or_else(|| {
                (
                    name.to_string(),
                    format!("{v}: must be a finite number > 0"),
                )
            })
        };
        pos("kp", self.kp)?;
        pos("ti_s", self.ti_s)?;
        pos("n", self.n)?;
        pos("tt_s", self.tt_s)?;
        if !(self.td_s.is_finite() && self.td_s >= 0.0) {
            return Err((
                "td_s".into(),
                format!("{}: must be a finite number ≥ 0 (0 = PI)", self.td_s),
            ));
        }
        Ok(())
    }
}

const I: usize = 0;
const W: usize = 1;

/// PID on the tip angle (module doc).
#[derive(Clone, Debug)]
pub struct Pid {
    pub gains: PidGains,
    /// The simulator's |Vm| limit (V), if it saturates.
    pub saturation: Option<f64>,
    /// The nominal model the default tuning was derived from (reported by `describe`).
    pub nominal: Coefficients,
}

impl Pid {
    pub fn new(gains: PidGains, saturation: Option<f64>, nominal: Coefficients) -> Self {
        Pid {
            gains,
            saturation,
            nominal,
        }
    }
}

impl Controller for Pid {
    fn name(&self) -> String {
        "pid".into()
    }

    fn describe(&self) -> Description {
        let g = &self.gains;
        Description {
            law: "PID on the tip angle (filtered derivative, back-calculation anti-windup), no feedforward".into(),
            tuning: format!(
                "Kp = {} V/rad, Ti = {} s, Td = {} s, N = {}, Tt = {} s, anti-windup {} ({}): Tyreus–Luyben on the nominal model's ultimate gain Ku = b1n/F2n = {} V/rad and period Tu = 2π/√(−a1n) = {} s",
                g.kp,
                g.ti_s,
                g.td_s,
                g.n,
                g.tt_s,
                if g.anti_windup { "on" } else { "off" },
                super::defaults_word(*g == PidGains::default()),
                crate::text::fmt_num(self.nominal.b1 / self.nominal.f2),
                crate::text::fmt_num(2.0 * std::f64::consts::PI / (-self.nominal.a1).sqrt()),
            ),
        }
    }

    fn n_states(&self) -> usize {
        2
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        z[W] = r[0].xd - x[0];
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        let g = &self.gains;
        let e = r[0].xd - x[0];
        let (d, w_dot) = if g.td_s > 0.0 {
            let tf = g.td_s / g.n;
            let w_dot = (e - z[W]) / tf;
            (g.kp * g.td_s * w_dot, w_dot)
        } else {
            (0.0, 0.0)
        };
        let v = g.kp * e + z[I] + d;
        let mut i_dot = g.kp / g.ti_s * e;
        if let (Some(l), true) = (self.saturation, g.anti_windup) {
            i_dot += (v.clamp(-l, l) - v) / g.tt_s;
        }
        out.zdot[I] = i_dot;
        out.zdot[W] = w_dot;
        out.stages[0].u = v;
    }

    fn max_stable_step(&self) -> Option<f64> {
        // The derivative filter's eigenvalue −1/Tf (and the back-calculation's −1/Tt while
        // saturated); RK4's real-axis limit is 2.785.
        let mut rate = 1.0 / self.gains.tt_s;
        if self.gains.td_s > 0.0 {
            rate = rate.max(self.gains.n / self.gains.td_s);
        }
        Some(crate::numerics::RK4_REAL_STABILITY / rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;
    use crate::model::State;

    /// Pins the default gains to the Tyreus–Luyben rule on the nominal model: Ku = b1n/F2n,
    /// ωu = √(−a1n) (the closed form of the module doc, checked here against the
    /// characteristic polynomial: at s = jωu with Kp = Ku both its real and imaginary parts
    /// vanish to 1e-9 relative), then Kp = Ku/2.2, Ti = 2.2 Tu, Td = Tu/6.3, Tt = √(Ti Td). The
    /// defaults are rounded to 4 significant digits, hence the 1e-3 relative tolerance.
    #[test]
    fn default_pid_gains_follow_tyreus_luyben_on_the_nominal_model() {
        let n = ArmParams::paper().coefficients();
        let ku = n.b1 / n.f2;
        let wu = (-n.a1).sqrt();
        let s = nalgebra::Complex::new(0.0, wu);
        let poly = s.powi(4) + s.powi(3) * n.f1 + s * s * (n.b1 - n.a1)
            - s * (n.a1 * n.f1)
            - n.a1 * n.f2 * ku;
        assert!(
            poly.norm() < 1e-9 * wu.powi(4),
            "characteristic polynomial at jωu: {poly}"
        );
        let tu = 2.0 * std::f64::consts::PI / wu;
        let g = PidGains::default();
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                ((got - want) / want).abs() < 1e-3,
                "{what}: {got} vs {want}"
            )
        };
        close(g.kp, ku / 2.2, "Kp");
        close(g.ti_s, 2.2 * tu, "Ti");
        close(g.td_s, tu / 6.3, "Td");
        close(g.tt_s, (g.ti_s * g.td_s).sqrt(), "Tt");
    }

    /// Back-calculation: while the output is saturated, İ is pulled towards the value that
    /// makes v = ±limit (İ < Kp/Ti·e), and without saturation İ = Kp/Ti·e exactly.
    #[test]
    fn back_calculation_acts_only_when_saturated() {
        let x = State::new(0.0, 0.0, 0.0, 0.0);
        let r = RefSample {
            xd: 1.0,
            ..Default::default()
        };
        let g = PidGains::default();
        let n = ArmParams::paper().coefficients();
        let z = crate::control::init_single(&Pid::new(g, None, n), 0.0, &x, &r);
        let free = crate::control::eval_single(&Pid::new(g, None, n), 0.0, &x, &r, &z);
        assert_eq!(free.zdot[I], g.kp / g.ti_s * 1.0);
        let sat = crate::control::eval_single(&Pid::new(g, Some(2.0), n), 0.0, &x, &r, &z);
        assert!(
            sat.stages[0].u > 2.0,
            "v = {} exceeds the limit",
            sat.stages[0].u
        );
        let want = g.kp / g.ti_s + (2.0 - sat.stages[0].u) / g.tt_s;
        assert!((sat.zdot[I] - want).abs() < 1e-12 && sat.zdot[I] < free.zdot[I]);
    }
}
