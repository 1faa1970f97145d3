//! What a real controller sees and what it can apply: encoder quantization and seeded noise on
//! the measured angles, velocity estimation from them, DAC quantization of the input and a
//! computation delay of whole periods. Sampled coupling only (a real controller is sampled).
//!
//! # Measurement at tick k (every stage j, [`Sensors::measure`])
//! ```text
//! θm = Q(θ) + nθ,   αm = Q(α) + nα,          Q(v) = Δ round(v/Δ),  Δ = 2π / counts (rad)
//! ```
//! θ, α: the true motor and flex angles (rad); counts: the encoder's counts per revolution
//! (Quanser's SRV02 and flexible-joint encoders: 4096 in quadrature, 8192 with the
//! high-resolution option); n: independent zero-mean Gaussian noise of standard deviation σ
//! (rad), drawn as a pair (ziggurat normals) from (seed, k, stage) by a counter-based
//! generator, so a run's noise does not depend on threads or on what else runs. The velocities the controller gets are
//! - `exact`: the true θ̇, α̇ (the paper's assumption);
//! - `filtered`: the filtered difference of Quanser's courseware, H(s) = ωc s/(s + ωc)
//!   (ωc = 2π·50 rad/s by default), discretized by the bilinear (Tustin) transform at the
//!   period T:
//!   ```text
//!   v_k = a v_{k−1} + b (θm,k − θm,k−1),   a = (2 − ωc T)/(2 + ωc T),   b = 2 ωc/(2 + ωc T)
//!   ```
//!   started at v_0 = 0 from the first measurement (a rig starts at rest). Its DC gain on a ramp
//!   is exactly 1, its gain at ω is |H(e^{jωT})| (tested).
//!
//! The controller gets x_m = [θm + αm, v_θ + v_α, θm, v_θ] per stage; the metrics and the
//! trajectory keep the true state.
//!
//! # Actuation at tick k ([`Actuator::apply`])
//! The law's input, saturated if the scenario says so, is quantized by a DAC of `bits` over
//! ±range, u_q = clamp(Δu round(u/Δu), ±range) with Δu = 2 range / 2^bits, and applied `delay`
//! periods later: the input held over [t_k, t_k+1] is the one computed at tick k − delay (0
//! before the first). The recorded input is the one applied.

use serde::{Deserialize, Serialize};

/// How the controller's velocities are obtained from the measurements.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimate {
    /// The true rates (no estimation).
    Exact,
    /// The filtered difference ωc s/(s + ωc), Tustin at the period (module doc).
    Filtered,
}

/// The measurement model (immutable; the run's state is in [`Sensors`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorConfig {
    /// Encoder counts per revolution on θ and α of every stage; 0: exact angles.
    pub encoder_counts: u32,
    /// σ of the additive noise on each measured angle, rad (0: none).
    pub noise: f64,
    /// The noise generator's seed.
    pub seed: u64,
    pub velocity: VelocityEstimate,
    /// ωc of the velocity filter, rad/s.
    pub cutoff: f64,
}

/// The actuation model.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorConfig {
    /// Whole periods between a sample and the application of its input.
    pub delay: u32,
    /// DAC resolution, bits (0: no quantization).
    pub dac_bits: u32,
    /// DAC range ±range per stage, in the input's unit (V or A).
    pub dac_range: Vec<f64>,
}

/// Two independent standard normal numbers for (seed, tick, channel): the ziggurat method on
/// the counter-based stream keyed by them
/// ([`crate::numerics::rng::SplitMix64`]): the same triple always gives the same pair.
#[inline]
pub fn normal_pair(seed: u64, tick: u64, channel: u64) -> [f64; 2] {
    crate::numerics::rng::SplitMix64::stream(seed, tick, channel).normal_pair()
}

/// Q(v) = Δ round(v/Δ): the nearest multiple of the step Δ (> 0), ties away from zero.
#[inline]
pub fn quantize(v: f64, step: f64) -> f64 {
    quantize_by(v, step, 1.0 / step)
}

/// [`quantize`] with 1/Δ given (`inv`). Rounds exactly as `f64::round` (ties away from zero)
/// from the integer part t (the processor's truncating conversion) and the exact fraction
/// r − t, not by calling `f64::round`, which the baseline x86-64 target computes in software
/// (about 19 instructions per call under callgrind). Beyond 4.5e15 steps, where every value is an integer number of
/// steps already, v is returned.
#[inline]
fn quantize_by(v: f64, step: f64, inv: f64) -> f64 {
    let r = v * inv;
    if r.abs() < 4.5e15 {
        let t = r as i64 as f64;
        let f = r - t;
        let n = if f >= 0.5 {
            t + 1.0
        } else if f <= -0.5 {
            t - 1.0
        } else {
            t
        };
        step * n
    } else {
        v
    }
}

/// The measurement side's state for one run (allocated once).
#[derive(Clone, Debug)]
pub struct Sensors {
    cfg: SensorConfig,
    /// Δ, rad (0: exact), and 1/Δ.
    step: f64,
    inv_step: f64,
    /// Filter coefficients a, b.
    a: f64,
    b: f64,
    /// Last measured [θm, αm] and velocity estimates [vθ, vα] per stage.
    prev: Vec<[f64; 2]>,
    vel: Vec<[f64; 2]>,
    started: bool,
}

impl Sensors {
    /// The model for an N-stage arm sampled every `period` s.
    pub fn new(cfg: SensorConfig, n: usize, period: f64) -> Self {
        let step = if cfg.encoder_counts == 0 {
            0.0
        } else {
            std::f64::consts::TAU / cfg.encoder_counts as f64
        };
        let wt = cfg.cutoff * period;
        Sensors {
            step,
            inv_step: if step > 0.0 { 1.0 / step } else { 0.0 },
            a: (2.0 - wt) / (2.0 + wt),
            b: 2.0 * cfg.cutoff / (2.0 + wt),
            cfg,
            prev: vec![[0.0; 2]; n],
            vel: vec![[0.0; 2]; n],
            started: false,
        }
    }

    /// The measured state x_m at tick k from the true state x (stage-major, 4 per stage).
    pub fn measure(&mut self, k: u64, x: &[f64], xm: &mut [f64]) {
        let first = !self.started;
        self.started = true;
        let (step, inv, sigma) = (self.step, self.inv_step, self.cfg.noise);
        let filtered = self.cfg.velocity == VelocityEstimate::Filtered;
        let stages = x
            .chunks_exact(4)
            .zip(xm.chunks_exact_mut(4))
            .zip(self.prev.iter_mut().zip(self.vel.iter_mut()));
        for (j, ((xs, out), (prev, vel))) in stages.enumerate() {
            let (th, al) = (xs[2], xs[0] - xs[2]);
            let (mut mt, mut ma) = if step > 0.0 {
                (quantize_by(th, step, inv), quantize_by(al, step, inv))
            } else {
                (th, al)
            };
            if sigma > 0.0 {
                // One normal pair per stage and tick: θ's noise and α's.
                let n = normal_pair(self.cfg.seed, k, j as u64);
                mt += sigma * n[0];
                ma += sigma * n[1];
            }
            let (wt, wa) = if filtered {
                if first {
                    *vel = [0.0; 2];
                } else {
                    vel[0] = self.a * vel[0] + self.b * (mt - prev[0]);
                    vel[1] = self.a * vel[1] + self.b * (ma - prev[1]);
                }
                (vel[0], vel[1])
            } else {
                (xs[3], xs[1] - xs[3])
            };
            *prev = [mt, ma];
            out[0] = mt + ma;
            out[1] = wt + wa;
            out[2] = mt;
            out[3] = wt;
        }
    }
}

/// The actuation side's state for one run (allocated once).
#[derive(Clone, Debug)]
pub struct Actuator {
    delay: usize,
    /// Δu per stage (0: no DAC), 1/Δu, and the ranges.
    steps: Vec<f64>,
    inv_steps: Vec<f64>,
    ranges: Vec<f64>,
    /// The last `delay` inputs, oldest first at `head` (delay · N values).
    queue: Vec<f64>,
    head: usize,
}

impl Actuator {
    /// The model for an N-stage arm.
    pub fn new(cfg: &ActuatorConfig, n: usize) -> Self {
        let steps: Vec<f64> = (0..n)
            .map(|j| {
                if cfg.dac_bits == 0 {
                    0.0
                } else {
                    2.0 * cfg.dac_range[j] / 2f64.powi(cfg.dac_bits as i32)
                }
            })
            .collect();
        Actuator {
            delay: cfg.delay as usize,
            inv_steps: steps
                .iter()
                .map(|&s: &f64| if s > 0.0 { 1.0 / s } else { 0.0 })
                .collect(),
            steps,
            ranges: cfg.dac_range.clone(),
            queue: vec![0.0; cfg.delay as usize * n],
            head: 0,
        }
    }

    /// Turns the law's input `u` (one per stage, saturated) into the input applied now.
    pub fn apply(&mut self, u: &mut [f64]) {
        for (j, v) in u.iter_mut().enumerate() {
            let s = self.steps[j];
            if s > 0.0 {
                let r = self.ranges[j];
                *v = quantize_by(*v, s, self.inv_steps[j]).clamp(-r, r);
            }
        }
        if self.delay > 0 {
            let n = u.len();
            let slot = &mut self.queue[self.head * n..(self.head + 1) * n];
            for (q, v) in slot.iter_mut().zip(u.iter_mut()) {
                std::mem::swap(q, v);
            }
            self.head += 1;
            if self.head == self.delay {
                self.head = 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantization: the nearest multiple, ties away from zero (as `f64::round`, also just
    /// below a tie), far from 0 and past the integer range of the fast path.
    #[test]
    fn quantize_rounds_to_the_nearest_count() {
        let d = std::f64::consts::TAU / 4096.0;
        assert_eq!(quantize(0.0, d), 0.0);
        assert_eq!(quantize(0.49 * d, d), 0.0);
        assert_eq!(quantize(0.51 * d, d), d);
        assert_eq!(quantize(-3.7 * d, d), -4.0 * d);
        assert_eq!(quantize(2.5, 1.0), 3.0);
        assert_eq!(quantize(-2.5, 1.0), -3.0);
        for v in [12345.678, -9876.54321, 1e6] {
            assert_eq!(quantize(v, d), d * (v / d).round(), "{v}");
        }
        assert_eq!(quantize(1e30, 1e-12), 1e30);
        // Just below a tie rounds down, as f64::round does.
        let below = 0.5f64.next_down();
        assert_eq!(quantize(below, 1.0), below.round());
    }

    /// The noise is standard normal and the pair independent: over 2e5 pairs each sample mean
    /// is within 4.5/√n of 0, each variance within 4.5·√(2/n) of 1 and the correlation within
    /// 4.5/√n of 0 (4.5 standard errors: a false alarm once in 1e5 seeds); the fourth moment is
    /// near 3 (normal, not uniform: 1.8); a pair depends only on (seed, tick, channel).
    #[test]
    fn noise_is_standard_normal_and_counter_based() {
        let n = 200_000u64;
        let (mut s1, mut s2, mut s4, mut cross) = ([0.0; 2], [0.0; 2], 0.0, 0.0);
        for k in 0..n {
            let v = normal_pair(7, k, 3);
            for c in 0..2 {
                s1[c] += v[c];
                s2[c] += v[c] * v[c];
            }
            s4 += v[0].powi(4);
            cross += v[0] * v[1];
        }
        let nf = n as f64;
        for c in 0..2 {
            let (mean, var) = (s1[c] / nf, s2[c] / nf);
            assert!(mean.abs() < 4.5 / nf.sqrt(), "mean {mean}");
            assert!(
                (var - 1.0).abs() < 4.5 * (2.0 / nf).sqrt(),
                "variance {var}"
            );
        }
        assert!(
            (cross / nf).abs() < 4.5 / nf.sqrt(),
            "correlation {}",
            cross / nf
        );
        assert!((s4 / nf - 3.0).abs() < 0.1, "fourth moment {}", s4 / nf);
        assert_eq!(normal_pair(7, 123, 3), normal_pair(7, 123, 3));
        assert_ne!(normal_pair(7, 123, 3), normal_pair(7, 123, 2));
        assert_ne!(normal_pair(7, 123, 3), normal_pair(8, 123, 3));
    }

    fn filtered(cutoff: f64) -> SensorConfig {
        SensorConfig {
            encoder_counts: 0,
            noise: 0.0,
            seed: 0,
            velocity: VelocityEstimate::Filtered,
            cutoff,
        }
    }

    /// On a ramp θ = c t the filtered difference converges to c exactly (DC gain 1:
    /// b T/(1 − a) = 1), with the filter's time constant 1/ωc (after 20/ωc, e^-20 is left).
    #[test]
    fn velocity_filter_passes_a_ramp_exactly() {
        let (wc, t) = (2.0 * std::f64::consts::PI * 50.0, 1e-3);
        let mut s = Sensors::new(filtered(wc), 1, t);
        let (c, mut xm) = (0.7, [0.0; 4]);
        let n = (20.0 / wc / t).ceil() as u64 + 1;
        for k in 0..=n {
            let th = c * k as f64 * t;
            s.measure(k, &[th, c, th, c], &mut xm);
        }
        assert!((xm[3] - c).abs() < 1e-8 * c, "vθ = {}", xm[3]);
        // ẏ = vθ + vα with vα = 0 exactly on α ≡ 0.
        assert_eq!(xm[1], xm[3]);
    }

    /// On θ = sin(ωt) the filter's steady amplitude is the Tustin filter's gain
    /// |H(e^{jωT})| = ωc |2(z − 1)/((2 + ωcT) z − (2 − ωcT))| (z = e^{jωT}) within 1e-4 (the
    /// sampled peak misses the true one by at most 1 − cos(ωT/2) ≈ 5e-5 at ωT = 0.02), and
    /// close to the continuous ωc ω/√(ω² + ωc²) (the bilinear warping at ωT = 0.02: 1e-4).
    #[test]
    fn velocity_filter_gain_is_the_tustin_filters() {
        let (wc, t, w) = (2.0 * std::f64::consts::PI * 50.0, 1e-3, 20.0);
        let mut s = Sensors::new(filtered(wc), 1, t);
        let mut xm = [0.0; 4];
        let mut peak: f64 = 0.0;
        let n = 40_000u64;
        for k in 0..n {
            let th = (w * k as f64 * t).sin();
            s.measure(k, &[th, 0.0, th, 0.0], &mut xm);
            if k > n / 2 {
                peak = peak.max(xm[3].abs());
            }
        }
        let (c, sn) = ((w * t).cos(), (w * t).sin());
        let num = 2.0 * ((c - 1.0).powi(2) + sn * sn).sqrt();
        let (p, q) = (2.0 + wc * t, 2.0 - wc * t);
        let den = ((p * c - q).powi(2) + (p * sn).powi(2)).sqrt();
        let want = wc * num / den;
        assert!((peak / want - 1.0).abs() < 1e-4, "{peak} vs {want}");
        let cont = wc * w / (w * w + wc * wc).sqrt();
        assert!((want / cont - 1.0).abs() < 1e-4, "{want} vs {cont}");
    }

    /// The actuator applies the input `delay` ticks late (0 before), quantized to the DAC's
    /// step and clamped to its range.
    #[test]
    fn actuator_delays_and_quantizes() {
        let cfg = ActuatorConfig {
            delay: 2,
            dac_bits: 4,
            dac_range: vec![8.0],
        };
        let mut a = Actuator::new(&cfg, 1);
        // Δu = 16/16 = 1 V.
        let inputs = [0.4, 0.6, 2.49, -9.0, 3.0];
        let mut out = Vec::new();
        for v in inputs {
            let mut u = [v];
            a.apply(&mut u);
            out.push(u[0]);
        }
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0]);
        let mut u = [0.0];
        a.apply(&mut u);
        assert_eq!(u[0], -8.0, "clamped to the range");
    }
}
