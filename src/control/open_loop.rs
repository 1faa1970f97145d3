//! Open-loop input profiles: u_j(t) per stage with no feedback and no internal states. Used to
//! drive both plants with the same input for cross-validation and for identification runs. The
//! input's unit is the stage's drive: V (voltage drive) or A (current drive).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{Controller, Description, Eval};
use crate::reference::RefSample;

/// An input profile u(t), in the stage's input unit (V or A), t in s. The `_v` spellings of
/// the fields (`value`, `amplitude`, …) are accepted as aliases.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InputProfile {
    /// u(t) = value.
    Constant {
        #[serde(alias = "value_v")]
        value: f64,
    },
    /// u(t) = before for t < at_s, after for t ≥ at_s.
    Step {
        #[serde(default, alias = "before_v")]
        before: f64,
        #[serde(alias = "after_v")]
        after: f64,
        #[serde(default)]
        at_s: f64,
    },
    /// u(t) = offset + amplitude · sin(2π frequency_hz t + phase_deg·π/180).
    Sine {
        #[serde(default, alias = "offset_v")]
        offset: f64,
        #[serde(alias = "amplitude_v")]
        amplitude: f64,
        frequency_hz: f64,
        #[serde(default)]
        phase_deg: f64,
    },
    /// Linear chirp from f0_hz to f1_hz over [0, sweep_s], then a sine at f1_hz:
    /// u(t) = offset + amplitude · sin φ(t), with
    /// φ(t) = 2π (f0 t + (f1 − f0) t² / (2 sweep_s)) for t ≤ sweep_s and
    /// φ(t) = φ(sweep_s) + 2π f1 (t − sweep_s) after (instantaneous frequency φ'/2π goes
    /// linearly from f0 to f1, then stays at f1; φ is continuous).
    Chirp {
        #[serde(default, alias = "offset_v")]
        offset: f64,
        #[serde(alias = "amplitude_v")]
        amplitude: f64,
        f0_hz: f64,
        f1_hz: f64,
        sweep_s: f64,
    },
}

impl InputProfile {
    /// u(t), in the stage's input unit.
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            InputProfile::Constant { value } => value,
            InputProfile::Step {
                before,
                after,
                at_s,
            } => {
                if t < at_s {
                    before
                } else {
                    after
                }
            }
            InputProfile::Sine {
                offset,
                amplitude,
                frequency_hz,
                phase_deg,
            } => offset + amplitude * (2.0 * PI * frequency_hz * t + phase_deg.to_radians()).sin(),
            InputProfile::Chirp {
                offset,
                amplitude,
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
                offset + amplitude * phase.sin()
            }
        }
    }

    /// Every number of the profile with its field name, for validation.
    pub fn fields(&self) -> Vec<(&'static str, f64)> {
        match *self {
            InputProfile::Constant { value } => vec![("value", value)],
            InputProfile::Step {
                before,
                after,
                at_s,
            } => vec![("before", before), ("after", after), ("at_s", at_s)],
            InputProfile::Sine {
                offset,
                amplitude,
                frequency_hz,
                phase_deg,
            } => {
                vec![
                    ("offset", offset),
                    ("amplitude", amplitude),
                    ("frequency_hz", frequency_hz),
                    ("phase_deg", phase_deg),
                ]
            }
            InputProfile::Chirp {
                offset,
                amplitude,
                f0_hz,
                f1_hz,
                sweep_s,
            } => {
                vec![
                    ("offset", offset),
                    ("amplitude", amplitude),
                    ("f0_hz", f0_hz),
                    ("f1_hz", f1_hz),
                    ("sweep_s", sweep_s),
                ]
            }
        }
    }
}

/// The open-loop controller: u_j = profile_j(t) for each stage j, regardless of the state and
/// the reference. No internal states, no sliding variables.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenLoop {
    /// One profile per stage.
    pub profiles: Vec<InputProfile>,
}

impl Controller for OpenLoop {
    fn name(&self) -> String {
        "open_loop".into()
    }

    fn describe(&self) -> Description {
        Description {
            law: "open loop: an input profile per stage, no feedback".into(),
            tuning: "the profile in its scenario".into(),
        }
    }

    fn n_stages(&self) -> usize {
        self.profiles.len()
    }

    #[inline]
    fn eval(&self, t: f64, _x: &[f64], _r: &[RefSample], _z: &[f64], out: &mut Eval) {
        for (e, p) in out.stages.iter_mut().zip(&self.profiles) {
            e.u = p.value(t);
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
        assert_eq!(InputProfile::Constant { value: 2.5 }.value(7.0), 2.5);
        let step = InputProfile::Step {
            before: -1.0,
            after: 3.0,
            at_s: 0.5,
        };
        assert_eq!((step.value(0.499), step.value(0.5)), (-1.0, 3.0));
        let sine = InputProfile::Sine {
            offset: 1.0,
            amplitude: 3.0,
            frequency_hz: 0.5,
            phase_deg: 0.0,
        };
        assert!(
            close(sine.value(0.0), 1.0)
                && close(sine.value(0.5), 4.0)
                && close(sine.value(1.5), -2.0)
        );
        // Chirp 1 → 3 Hz over 2 s: φ(2) = 2π(2 + 2·4/4) = 2π·4, so sin φ(2) = 0; after the sweep
        // the frequency is 3 Hz: φ(2 + 1/12) = 2π·4 + π/2.
        let chirp = InputProfile::Chirp {
            offset: 0.5,
            amplitude: 2.0,
            f0_hz: 1.0,
            f1_hz: 3.0,
            sweep_s: 2.0,
        };
        assert!(close(chirp.value(0.0), 0.5));
        assert!(close(chirp.value(2.0), 0.5), "{}", chirp.value(2.0));
        assert!(
            close(chirp.value(2.0 + 1.0 / 12.0), 2.5),
            "{}",
            chirp.value(2.0 + 1.0 / 12.0)
        );
        // Continuity of the phase at the end of the sweep.
        assert!((chirp.value(2.0 - 1e-9) - chirp.value(2.0 + 1e-9)).abs() < 1e-6);
    }
}
