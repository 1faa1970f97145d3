//! Reference trajectories xd(t) for the tip angle, with analytic derivatives (DESIGN §3).
//! All in SI (rad, s); the scenario layer converts degrees at the edge.

use std::f64::consts::PI;

/// xd and its first four time derivatives at one instant: rad, rad/s, rad/s², rad/s³, rad/s⁴.
/// The fourth derivative is used only by the linear designs' model-inverse feedforward (the
/// tip angle is the flat output of the 4-state model, so the feedforward voltage needs x⁗d).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSample {
    pub xd: f64,
    pub xd_dot: f64,
    pub xd_ddot: f64,
    pub xd_dddot: f64,
    pub xd_ddddot: f64,
}

/// A reference signal. Every kind is a pure function of time (no state), so the simulator may
/// evaluate it at any instant, in any order, from any thread.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// xd(t) = S(t/Tr) · A sin(2π f t + φ), S the C4 onset window (DESIGN §3), or S ≡ 1 when
    /// `onset` = 0 (the paper's raw sine).
    Sine {
        amplitude: f64,
        freq_hz: f64,
        phase: f64,
        onset: f64,
    },
    /// Square wave of amplitude A and period P: +A on [0, P/2), −A on [P/2, P), …;
    /// ẋd = ẍd = 0 between switches (the paper's raw square; its jumps are not differentiated).
    Square { amplitude: f64, period: f64 },
    /// The square wave above through the critically damped prefilter ωf⁴/(s + ωf)⁴, starting
    /// at rest at t = 0 (so the first switch is the step 0 → +A at t = 0) (DESIGN §3).
    PrefilteredSquare {
        amplitude: f64,
        period: f64,
        omega_f: f64,
    },
}

/// C4 onset window S(x) = 126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹ on [0, 1), 1 after, 0 before:
/// S(0) = 0, S(1) = 1 and its first four derivatives vanish at both ends (DESIGN §3).
/// Returns S and its first four derivatives with respect to x.
pub fn onset_window(x: f64) -> [f64; 5] {
    if x <= 0.0 {
        return [0.0; 5];
    }
    if x >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0, 0.0];
    }
    let c = [126.0, -420.0, 540.0, -315.0, 70.0]; // coefficients of x⁵..x⁹
    let mut s = [0.0; 5];
    for (i, ci) in c.iter().enumerate() {
        let n = (i + 5) as i32;
        let nf = n as f64;
        s[0] += ci * x.powi(n);
        s[1] += ci * nf * x.powi(n - 1);
        s[2] += ci * nf * (nf - 1.0) * x.powi(n - 2);
        s[3] += ci * nf * (nf - 1.0) * (nf - 2.0) * x.powi(n - 3);
        s[4] += ci * nf * (nf - 1.0) * (nf - 2.0) * (nf - 3.0) * x.powi(n - 4);
    }
    s
}

/// Step response of ωf⁴/(s + ωf)⁴ and its first four derivatives at τ ≥ 0 after the step:
/// with q = ωf τ, h = 1 − e^{−q}(1 + q + q²/2 + q³/6), h' = ωf e^{−q} q³/6,
/// h'' = ωf² e^{−q}(q²/2 − q³/6), h''' = ωf³ e^{−q}(q − q² + q³/6),
/// h'''' = ωf⁴ e^{−q}(1 − 3q + 3q²/2 − q³/6) (which jumps by ωf⁴ at the step: the filtered
/// square is C³, not C⁴).
fn prefilter_step(omega: f64, tau: f64) -> [f64; 5] {
    if tau < 0.0 {
        return [0.0; 5];
    }
    let q = omega * tau;
    let e = (-q).exp();
    [
        1.0 - e * (1.0 + q + q * q / 2.0 + q * q * q / 6.0),
        omega * e * q * q * q / 6.0,
        omega * omega * e * (q * q / 2.0 - q * q * q / 6.0),
        omega.powi(3) * e * (q - q * q + q * q * q / 6.0),
        omega.powi(4) * e * (1.0 - 3.0 * q + 1.5 * q * q - q * q * q / 6.0),
    ]
}

/// Past this many filter time constants a step's response is 1 to double precision
/// (e^{−60}·60³/6 ≈ 4e-22), so older switches are summed as plain levels.
const PREFILTER_SETTLED: f64 = 60.0;

impl Reference {
    /// xd and its derivatives at time `t` (s).
    pub fn sample(&self, t: f64) -> RefSample {
        match *self {
            Reference::Sine {
                amplitude,
                freq_hz,
                phase,
                onset,
            } => {
                let w = 2.0 * PI * freq_hz;
                let (sn, cs) = (w * t + phase).sin_cos();
                let w2 = w * w;
                let g = [
                    amplitude * sn,
                    amplitude * w * cs,
                    -amplitude * w2 * sn,
                    -amplitude * w2 * w * cs,
                    amplitude * w2 * w2 * sn,
                ];
                if onset <= 0.0 || t >= onset {
                    return RefSample {
                        xd: g[0],
                        xd_dot: g[1],
                        xd_ddot: g[2],
                        xd_dddot: g[3],
                        xd_ddddot: g[4],
                    };
                }
                let s = onset_window(t / onset);
                let s = [
                    s[0],
                    s[1] / onset,
                    s[2] / (onset * onset),
                    s[3] / onset.powi(3),
                    s[4] / onset.powi(4),
                ];
                // Leibniz rule for (S g)^(n).
                RefSample {
                    xd: s[0] * g[0],
                    xd_dot: s[1] * g[0] + s[0] * g[1],
                    xd_ddot: s[2] * g[0] + 2.0 * s[1] * g[1] + s[0] * g[2],
                    xd_dddot: s[3] * g[0] + 3.0 * s[2] * g[1] + 3.0 * s[1] * g[2] + s[0] * g[3],
                    xd_ddddot: s[4] * g[0]
                        + 4.0 * s[3] * g[1]
                        + 6.0 * s[2] * g[2]
                        + 4.0 * s[1] * g[3]
                        + s[0] * g[4],
                }
            }
            Reference::Square { amplitude, period } => {
                let phase = (t / period).rem_euclid(1.0);
                let xd = if t < 0.0 {
                    0.0
                } else if phase < 0.5 {
                    amplitude
                } else {
                    -amplitude
                };
                RefSample {
                    xd,
                    ..Default::default()
                }
            }
            Reference::PrefilteredSquare {
                amplitude,
                period,
                omega_f,
            } => {
                if t < 0.0 {
                    return RefSample::default();
                }
                // Switch k happens at t_k = k P/2 with jump Δ_0 = +A, Δ_k = ±2A after.
                let half = period / 2.0;
                let last = (t / half).floor() as i64;
                let settled_span = (PREFILTER_SETTLED / (omega_f * half)).ceil() as i64;
                let first_recent = (last - settled_span).max(0);
                let level = |k: i64| if k % 2 == 0 { amplitude } else { -amplitude };
                // Switches before `first_recent` have settled: their sum is the level held just
                // before it.
                let mut r = [
                    if first_recent == 0 {
                        0.0
                    } else {
                        level(first_recent - 1)
                    },
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ];
                for k in first_recent..=last {
                    let jump = if k == 0 {
                        amplitude
                    } else {
                        level(k) - level(k - 1)
                    };
                    let h = prefilter_step(omega_f, t - k as f64 * half);
                    for i in 0..5 {
                        r[i] += jump * h[i];
                    }
                }
                RefSample {
                    xd: r[0],
                    xd_dot: r[1],
                    xd_ddot: r[2],
                    xd_dddot: r[3],
                    xd_ddddot: r[4],
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of the analytic derivatives agree with the next derivative:
    /// with step 1e-5 s the O(h²) truncation is ~1e-10·|x⁽ⁿ⁺²⁾|, far below the 1e-5 relative
    /// tolerance, and cancellation ~1e-16/1e-5 = 1e-11 relative.
    fn check_derivatives(r: &Reference, times: &[f64]) {
        let h = 1e-5;
        for &t in times {
            let (a, b, m) = (r.sample(t - h), r.sample(t + h), r.sample(t));
            let pairs = [
                (a.xd, b.xd, m.xd_dot),
                (a.xd_dot, b.xd_dot, m.xd_ddot),
                (a.xd_ddot, b.xd_ddot, m.xd_dddot),
                (a.xd_dddot, b.xd_dddot, m.xd_ddddot),
            ];
            for (i, (lo, hi, want)) in pairs.iter().enumerate() {
                let fd = (hi - lo) / (2.0 * h);
                let scale = want.abs().max(1.0);
                assert!(
                    (fd - want).abs() < 1e-5 * scale,
                    "{r:?} t={t} derivative {}: fd {fd} analytic {want}",
                    i + 1
                );
            }
        }
    }

    #[test]
    fn sine_with_onset_has_consistent_derivatives() {
        let r = Reference::Sine {
            amplitude: 0.61,
            freq_hz: 0.1,
            phase: 0.0,
            onset: 1.0,
        };
        check_derivatives(&r, &[0.1, 0.37, 0.5, 0.83, 0.99, 1.5, 7.3]);
        // The window makes xd and its derivatives vanish at t = 0.
        assert_eq!(r.sample(0.0), RefSample::default());
    }

    #[test]
    fn prefiltered_square_has_consistent_derivatives() {
        let r = Reference::PrefilteredSquare {
            amplitude: 0.61,
            period: 10.0,
            omega_f: 4.0,
        };
        check_derivatives(&r, &[0.05, 0.5, 1.3, 4.9, 5.2, 6.0, 10.4, 19.0, 123.4]);
    }

    /// The onset window: S(0) = 0, S(1) = 1, S(½) = ½ (odd symmetry about ½), monotone.
    #[test]
    fn onset_window_known_values() {
        assert_eq!(onset_window(0.0)[0], 0.0);
        assert!((onset_window(1.0 - 1e-12)[0] - 1.0).abs() < 1e-9);
        assert!((onset_window(0.5)[0] - 0.5).abs() < 1e-14);
        let mut prev = 0.0;
        for i in 1..100 {
            let s = onset_window(i as f64 / 100.0);
            assert!(s[0] > prev && s[1] > 0.0);
            prev = s[0];
        }
    }

    /// The prefilter's step response settles to the square's levels: a steady filter fed a
    /// constant reproduces it, so just before each switch (5 s = 20 time constants after the
    /// last) xd equals the level to within e^{−20}·20³/6·2A ≈ 3e-6·A.
    #[test]
    fn prefiltered_square_settles_to_levels() {
        let a = 0.61;
        let r = Reference::PrefilteredSquare {
            amplitude: a,
            period: 10.0,
            omega_f: 4.0,
        };
        for (t, want) in [
            (4.999, a),
            (9.999, -a),
            (14.999, a),
            (1004.999, a),
            (1009.999, -a),
        ] {
            let got = r.sample(t).xd;
            assert!((got - want).abs() < 1e-5 * a, "t={t}: {got} vs {want}");
        }
        // And it starts at rest: the 4th-order filter's output is O(t⁴) at t = 0.
        assert_eq!(r.sample(0.0).xd, 0.0);
        assert!(r.sample(1e-3).xd.abs() < a * 1e-9);
    }

    #[test]
    fn square_levels_and_zero_derivatives() {
        let r = Reference::Square {
            amplitude: 0.61,
            period: 10.0,
        };
        assert_eq!(r.sample(0.0).xd, 0.61);
        assert_eq!(r.sample(4.99).xd, 0.61);
        assert_eq!(r.sample(5.0).xd, -0.61);
        assert_eq!(r.sample(10.0).xd, 0.61);
        assert_eq!(r.sample(7.0).xd_dot, 0.0);
    }
}
