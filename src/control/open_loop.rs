//! Open-loop voltage profiles: Vm(t) with no feedback and no internal states. Used to drive both
//! plants with the same input for cross-validation (issue 3) and for plant identification runs.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{Controller, CtrlState, Eval};
use crate::plant::State;
use crate::reference::RefSample;

/// An armature-voltage profile Vm(t), V, t in s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum VoltageProfile {
    /// Vm(t) = value_v.
    Constant { value_v: f64 },
    /// Vm(t) = before_v for t < at_s, after_v for t ≥ at_s.
    Step {
        #[serde(default)]
        before_v: f64,
        after_v: f64,
        #[serde(default)]
        at_s: f64,
    },
    /// Vm(t) = offset_v + amplitude_v · sin(2π frequency_hz t + phase_deg·π/180).
    Sine {
        #[serde(default)]
        offset_v: f64,
        amplitude_v: f64,
        frequency_hz: f64,
        #[serde(default)]
        phase_deg: f64,
    },
    /// Linear chirp from f0_hz to f1_hz over [0, sweep_s], then a sine at f1_hz:
    /// Vm(t) = offset_v + amplitude_v · sin φ(t), with
    /// φ(t) = 2π (f0 t + (f1 − f0) t² / (2 sweep_s)) for t ≤ sweep_s and
    /// φ(t) = φ(sweep_s) + 2π f1 (t − sweep_s) after (instantaneous frequency φ'/2π goes
    /// linearly from f0 to f1, then stays at f1; φ is continuous).
    Chirp {
        #[serde(default)]
        offset_v: f64,
        amplitude_v: f64,
        f0_hz: f64,
        f1_hz: f64,
        sweep_s: f64,
    },
}

impl VoltageProfile {
    /// Vm(t), V.
    #[inline]
    pub fn voltage(&self, t: f64) -> f64 {
        match *self {
            VoltageProfile::Constant { value_v } => value_v,
            VoltageProfile::Step {
                before_v,
                after_v,
                at_s,
            } => {
                if t < at_s {
                    before_v
                } else {
                    after_v
                }
            }
            VoltageProfile::Sine {
                offset_v,
                amplitude_v,
                frequency_hz,
                phase_deg,
            } => {
                offset_v
                    + amplitude_v * (2.0 * PI * frequency_hz * t + phase_deg.to_radians()).sin()
            }
            VoltageProfile::Chirp {
                offset_v,
                amplitude_v,
                f0_hz,
                f1_hz,
                sweep_s,
            } => {
                let phase = if t <= sweep_s {
                    2.0 * PI * (f0_hz * t + (f1_hz - f0_hz) * t * t / (2.0 * sweep_s))
                } else {
                    2.0 * PI
                        * (f0_hz * sweep_s
                            + (f1_hz - f0_hz) * sweep_s / 2.0
                            + f1_hz * (t - sweep_s))
                };
                offset_v + amplitude_v * phase.sin()
            }
        }
    }

    /// Every number of the profile with its field name, for validation.
    pub fn fields(&self) -> Vec<(&'static str, f64)> {
        match *self {
            VoltageProfile::Constant { value_v } => vec![("value_v", value_v)],
            VoltageProfile::Step {
                before_v,
                after_v,
                at_s,
            } => vec![("before_v", before_v), ("after_v", after_v), ("at_s", at_s)],
            VoltageProfile::Sine {
                offset_v,
                amplitude_v,
                frequency_hz,
                phase_deg,
            } => {
                vec![
                    ("offset_v", offset_v),
                    ("amplitude_v", amplitude_v),
                    ("frequency_hz", frequency_hz),
                    ("phase_deg", phase_deg),
                ]
            }
            VoltageProfile::Chirp {
                offset_v,
                amplitude_v,
                f0_hz,
                f1_hz,
                sweep_s,
            } => {
                vec![
                    ("offset_v", offset_v),
                    ("amplitude_v", amplitude_v),
                    ("f0_hz", f0_hz),
                    ("f1_hz", f1_hz),
                    ("sweep_s", sweep_s),
                ]
            }
        }
    }
}

/// The open-loop controller: Vm = profile(t), regardless of the state and the reference. No
/// internal states (ż = 0), no sliding variables.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenLoop {
    pub profile: VoltageProfile,
}

impl Controller for OpenLoop {
    fn name(&self) -> &'static str {
        "open_loop"
    }

    fn init(&self, _t0: f64, _x: &State, _r: &RefSample) -> CtrlState {
        CtrlState::zeros()
    }

    fn eval(&self, t: f64, _x: &State, _r: &RefSample, _z: &CtrlState) -> Eval {
        Eval {
            vm: self.profile.voltage(t),
            ..Eval::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each profile at instants where its value is known by hand (exact to 1e-12 V: a few
    /// floating-point operations on O(1) numbers).
    #[test]
    fn profiles_match_their_formulas() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert_eq!(VoltageProfile::Constant { value_v: 2.5 }.voltage(7.0), 2.5);
        let step = VoltageProfile::Step {
            before_v: -1.0,
            after_v: 3.0,
            at_s: 0.5,
        };
        assert_eq!((step.voltage(0.499), step.voltage(0.5)), (-1.0, 3.0));
        let sine = VoltageProfile::Sine {
            offset_v: 1.0,
            amplitude_v: 3.0,
            frequency_hz: 0.5,
            phase_deg: 0.0,
        };
        assert!(
            close(sine.voltage(0.0), 1.0)
                && close(sine.voltage(0.5), 4.0)
                && close(sine.voltage(1.5), -2.0)
        );
        // Chirp 1 → 3 Hz over 2 s: φ(2) = 2π(2 + 2·4/4) = 2π·4, so sin φ(2) = 0; after the sweep
        // the frequency is 3 Hz: φ(2 + 1/12) = 2π·4 + π/2.
        let chirp = VoltageProfile::Chirp {
            offset_v: 0.5,
            amplitude_v: 2.0,
            f0_hz: 1.0,
            f1_hz: 3.0,
            sweep_s: 2.0,
        };
        assert!(close(chirp.voltage(0.0), 0.5));
        assert!(close(chirp.voltage(2.0), 0.5), "{}", chirp.voltage(2.0));
        assert!(
            close(chirp.voltage(2.0 + 1.0 / 12.0), 2.5),
            "{}",
            chirp.voltage(2.0 + 1.0 / 12.0)
        );
        // Continuity of the phase at the end of the sweep.
        assert!((chirp.voltage(2.0 - 1e-9) - chirp.voltage(2.0 + 1e-9)).abs() < 1e-6);
    }
}
