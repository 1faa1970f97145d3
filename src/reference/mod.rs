//! Reference trajectories xd(t) for the tip angle, with analytic derivatives (`docs/CONTROLLER.md` §5).
//! All in SI (rad, s); the scenario layer converts degrees at the edge.

use crate::numerics::sine::SineGrid;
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
    /// xd(t) = S(t/Tr) · A sin(2π f t + φ), S the C4 onset window (`docs/CONTROLLER.md` §5), or S ≡ 1 when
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
    /// at rest at t = 0 (so the first switch is the step 0 → +A at t = 0) (`docs/CONTROLLER.md` §5).
    PrefilteredSquare {
        amplitude: f64,
        period: f64,
        omega_f: f64,
    },
}

/// C4 onset window S(x) = 126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹ on [0, 1), 1 after, 0 before:
/// S(0) = 0, S(1) = 1 and its first four derivatives vanish at both ends (`docs/CONTROLLER.md` §5).
/// Returns S and its first four derivatives with respect to x (dimensionless).
///
/// The derivatives are evaluated in factored form, with q = x(1 − x) and d = 1 − 2x = q′:
/// S′ = 630 q⁴, S″ = 2520 q³ d, S‴ = 2520 q² (3 − 14q) (using d² = 1 − 4q),
/// S⁗ = 15120 q d (1 − 7q). This is a handful of independent products (it runs at every
/// reference sample during the onset) and is more accurate near x = 1 than the expanded
/// polynomials, whose terms cancel there (1 − x is exact for x ≥ ½).
pub fn onset_window(x: f64) -> [f64; 5] {
    if x <= 0.0 {
        return [0.0; 5];
    }
    if x >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0, 0.0];
    }
    let q = x * (1.0 - x);
    let d = 1.0 - 2.0 * x;
    let q2 = q * q;
    let x2 = x * x;
    let x5 = x2 * x2 * x;
    // S = x⁵ (126 − 420x + 540x² − 315x³ + 70x⁴), the quartic split in two for parallelism.
    let p = (126.0 - 420.0 * x) + x2 * ((540.0 - 315.0 * x) + 70.0 * x2);
    [
        x5 * p,
        630.0 * q2 * q2,
        2520.0 * q2 * q * d,
        2520.0 * q2 * (3.0 - 14.0 * q),
        15120.0 * q * d * (1.0 - 7.0 * q),
    ]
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

/// The windowed sine S(t/Tr)·A sin θ and its first four time derivatives at time `t` (s),
/// given sn = sin θ, cs = cos θ with θ = ω t + φ (ω in rad/s, A in rad, onset Tr in s; no
/// window if Tr ≤ 0 or t ≥ Tr). g⁽ⁿ⁾ = A ωⁿ sin(θ + nπ/2), and (S g)⁽ⁿ⁾ by the Leibniz rule.
#[inline]
fn sine_sample(amplitude: f64, w: f64, onset: f64, t: f64, sn: f64, cs: f64) -> RefSample {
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
    // d^n/dt^n S(t/onset) = S^(n)(x) / onsetⁿ: one division, then products.
    let iv = 1.0 / onset;
    let iv2 = iv * iv;
    let s = onset_window(t * iv);
    let s = [
        s[0],
        s[1] * iv,
        s[2] * iv2,
        s[3] * iv2 * iv,
        s[4] * iv2 * iv2,
    ];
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

/// Samples a reference at the ticks t_k = k·T of one run: the controller's samples in the
/// sampled loop. It gives [`Reference::sample`]`(k·T)` to round-off, cheaper for a sine.
///
/// For a sine, sin θ_k and cos θ_k (θ_k = ω k T + φ) come from exact angle addition on the tick
/// grid ([`SineGrid`], Δ = T: a libm call once per 256 ticks, no recurrence, within a few ulp
/// of the direct call at every tick); the direct call's own argument ω t + φ is rounded to
/// |θ| ε. Other reference kinds are sampled directly.
pub struct TickSampler {
    reference: Reference,
    period: f64,
    sine: Option<SineTicks>,
}

/// The sine's grid and constants (see [`TickSampler`]).
struct SineTicks {
    amplitude: f64,
    w: f64,
    onset: f64,
    grid: SineGrid,
}

impl TickSampler {
    /// A sampler of (a copy of) `reference` at the multiples of `period` (s).
    pub fn new(reference: &Reference, period: f64) -> Self {
        let sine = match *reference {
            Reference::Sine {
                amplitude,
                freq_hz,
                phase,
                onset,
            } => {
                let w = 2.0 * PI * freq_hz;
                Some(SineTicks {
                    amplitude,
                    w,
                    onset,
                    grid: SineGrid::new(w, period, phase),
                })
            }
            _ => None,
        };
        TickSampler {
            reference: reference.clone(),
            period,
            sine,
        }
    }

    /// xd and its derivatives at t_k = k·T.
    #[inline]
    pub fn sample(&mut self, k: u64) -> RefSample {
        let t = k as f64 * self.period;
        let Some(s) = &mut self.sine else {
            return self.reference.sample(t);
        };
        let [sn, cs] = s.grid.sin_cos(k);
        sine_sample(s.amplitude, s.w, s.onset, t, sn, cs)
    }
}

impl Reference {
    /// xd ≡ 0 (an open-loop run's placeholder: e1 is then the angle itself).
    pub fn zero() -> Self {
        Reference::Sine {
            amplitude: 0.0,
            freq_hz: 0.0,
            phase: 0.0,
            onset: 0.0,
        }
    }

    /// The first time after `t` at which xd, ẋd or ẍd jumps (the derivatives the control laws
    /// use), if any: the raw square's switches k·P/2. An integrator with error control stops
    /// there and restarts, instead of stepping across a jump. The prefiltered square is C³ and
    /// the sines are smooth: none.
    pub fn next_jump(&self, t: f64) -> Option<f64> {
        match *self {
            Reference::Square { period, .. } => {
                let half = period / 2.0;
                let k = (t.max(0.0) / half).floor() + 1.0;
                Some(k * half)
            }
            _ => None,
        }
    }

    /// The limit of xd and its derivatives as time approaches `t` from below: equal to
    /// [`Reference::sample`] except at a jump ([`Reference::next_jump`]), where `sample` gives
    /// the value after it. An integrator stepping up to a jump evaluates its last stage here.
    pub fn sample_left(&self, t: f64) -> RefSample {
        match *self {
            Reference::Square { amplitude, period } if t > 0.0 => {
                // The half period (t−, t] lies in: ⌈t/(P/2)⌉ − 1, even → +A.
                let k = (t / (period / 2.0)).ceil() as i64 - 1;
                RefSample {
                    xd: if k.rem_euclid(2) == 0 {
                        amplitude
                    } else {
                        -amplitude
                    },
                    ..Default::default()
                }
            }
            _ => self.sample(t),
        }
    }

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
                sine_sample(amplitude, w, onset, t, sn, cs)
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

    /// The factored derivatives agree with the term-by-term derivatives of the expanded
    /// polynomial (an independent implementation). Tolerance: the expanded sums cancel, so their
    /// round-off is about ε·Σ|terms|; 16 ε·Σ|terms| bounds both sides' errors.
    #[test]
    fn onset_window_factored_form_matches_expanded_polynomial() {
        let c = [126.0, -420.0, 540.0, -315.0, 70.0]; // coefficients of x⁵..x⁹
        for i in 1..1000 {
            let x = i as f64 / 1000.0;
            let got = onset_window(x);
            for (k, g) in got.iter().enumerate() {
                let (mut sum, mut mag) = (0.0, 0.0);
                for (j, cj) in c.iter().enumerate() {
                    let n = (j + 5) as i32;
                    let falling: f64 = (0..k as i32).map(|m| (n - m) as f64).product();
                    let term = cj * falling * x.powi(n - k as i32);
                    sum += term;
                    mag += term.abs();
                }
                assert!(
                    (g - sum).abs() <= 16.0 * f64::EPSILON * mag,
                    "S^({k})({x}) = {g}, expanded {sum}"
                );
            }
        }
    }

    /// The tick sampler's angle addition gives `Reference::sample(k·T)` to round-off at every
    /// tick, in and after the onset window, across many table blocks. Bound: the direct call
    /// rounds its argument θ = ω t + φ to |θ| ε and both sides round a few more times, so each
    /// of sin θ, cos θ may differ by (|θ| + 8) ε; derivative n is a Leibniz sum, so its error is
    /// at most that times Mₙ = Σⱼ C(n, j) |S⁽ⁿ⁻ʲ⁾| A ωʲ (S ≡ 1 after the onset), doubled for the
    /// products' own rounding. A table off by one tick would be wrong by ω T ≈ 6e-6 relative.
    #[test]
    fn tick_sampler_matches_direct_sampling() {
        let period = 1e-5;
        for (onset, phase) in [(1.0, 0.0), (0.0, 0.4), (2.5, -1.1)] {
            let r = Reference::Sine {
                amplitude: 0.61,
                freq_hz: 0.1,
                phase,
                onset,
            };
            let mut ticks = TickSampler::new(&r, period);
            let w = 2.0 * PI * 0.1;
            for k in (0..3_000_000u64).step_by(7).chain(2_999_990..3_000_000) {
                let t = k as f64 * period;
                let (a, b) = (ticks.sample(k), r.sample(t));
                let win = if onset > 0.0 && t < onset {
                    let s = onset_window(t / onset);
                    [0, 1, 2, 3, 4].map(|n| s[n] / onset.powi(n as i32))
                } else {
                    [1.0, 0.0, 0.0, 0.0, 0.0]
                };
                let delta = ((w * t + phase).abs() + 8.0) * f64::EPSILON;
                let binom = [
                    [1.0, 0.0, 0.0, 0.0, 0.0],
                    [1.0, 1.0, 0.0, 0.0, 0.0],
                    [1.0, 2.0, 1.0, 0.0, 0.0],
                    [1.0, 3.0, 3.0, 1.0, 0.0],
                    [1.0, 4.0, 6.0, 4.0, 1.0],
                ];
                let got = [a.xd, a.xd_dot, a.xd_ddot, a.xd_dddot, a.xd_ddddot];
                let want = [b.xd, b.xd_dot, b.xd_ddot, b.xd_dddot, b.xd_ddddot];
                for n in 0..5 {
                    let m: f64 = (0..=n)
                        .map(|j| binom[n][j] * win[n - j].abs() * 0.61 * w.powi(j as i32))
                        .sum();
                    assert!(
                        (got[n] - want[n]).abs() <= 2.0 * delta * m,
                        "onset {onset}, phase {phase}, k = {k}: derivative {n}: {} vs {}",
                        got[n],
                        want[n]
                    );
                }
            }
        }
        // Other kinds are sampled directly: identical values.
        for r in [
            Reference::Square {
                amplitude: 0.61,
                period: 10.0,
            },
            Reference::PrefilteredSquare {
                amplitude: 0.61,
                period: 10.0,
                omega_f: 4.0,
            },
        ] {
            let mut ticks = TickSampler::new(&r, period);
            for k in (0..2_000_000u64).step_by(997) {
                assert_eq!(ticks.sample(k), r.sample(k as f64 * period));
            }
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

    /// The raw square's jumps are where its level changes: `next_jump` gives the next multiple
    /// of P/2 strictly after t (also from a jump itself), and `sample_left` gives the level held
    /// just before it, while `sample` gives the level after it; elsewhere the two agree, and the
    /// smooth references have no jumps.
    #[test]
    fn square_jumps_and_left_limits() {
        let sq = Reference::Square {
            amplitude: 1.0,
            period: 10.0,
        };
        assert_eq!(sq.next_jump(0.0), Some(5.0));
        assert_eq!(sq.next_jump(4.9), Some(5.0));
        assert_eq!(sq.next_jump(5.0), Some(10.0));
        assert_eq!(sq.next_jump(12.0), Some(15.0));
        for (t, left, right) in [(5.0, 1.0, -1.0), (10.0, -1.0, 1.0), (15.0, 1.0, -1.0)] {
            assert_eq!(sq.sample_left(t).xd, left, "left limit at {t}");
            assert_eq!(sq.sample(t).xd, right, "value at {t}");
        }
        for t in [0.1, 2.5, 7.3, 12.0] {
            assert_eq!(sq.sample_left(t), sq.sample(t), "t = {t}");
        }
        let sine = Reference::Sine {
            amplitude: 1.0,
            freq_hz: 0.1,
            phase: 0.0,
            onset: 0.0,
        };
        assert_eq!(sine.next_jump(1.0), None);
        assert_eq!(sine.sample_left(1.0), sine.sample(1.0));
    }
}
