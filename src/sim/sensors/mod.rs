//! What a real controller sees and what it can apply: encoder quantization and seeded noise on
//! the measured angles, velocity estimation from them, DAC quantization of the input and a
//! computation delay of whole periods. Sampled coupling only (a real controller is sampled).
//! The models and their timing are described in `docs/HARDWARE.md`.
//!
//! # Measurement at tick k (every stage j, [`Sensors::measure`])
//! ```text
//! θm = Q(θ) + nθ,   αm = Q(α) + nα,          Q(v) = Δ round(v/Δ),  Δ = 2π / counts (rad)
//! ```
//! θ, α: the true motor and flex angles (rad); counts: the encoder's counts per revolution
//! (Quanser's SRV02 and flexible-joint encoders: 4096 in quadrature, 8192 with the
//! high-resolution option; [`quantize`](mod@quantize)); n: independent zero-mean Gaussian noise of standard
//! deviation σ (rad), one pair per (seed, k, stage) from a counter-based generator
//! ([`normal_pair`]), so a run's noise does not depend on threads or on what else runs. The
//! velocities the controller gets are
//! - `exact`: the true θ̇, α̇ (the paper's assumption);
//! - `filtered`: the filtered difference of Quanser's courseware, Tustin at the period
//!   (`estimators::filter_step`);
//! - `smd`: the paper's sliding mode differentiator (Eq. 46; `docs/CONTROLLER.md` §3, C6) on
//!   each measured angle, forward Euler at the period (`estimators::smd_step`, [`SmdGains`]).
//!
//! Both estimators start at rest on the first measurement y_0 (v_0 = 0; the filter's last
//! value and the differentiator's η at y_0). The controller gets
//! x_m = [θm + αm, v_θ + v_α, θm, v_θ] per stage; the metrics and the trajectory keep the
//! true state.
//!
//! # Actuation at tick k ([`Actuator::apply`])
//! The law's input, saturated if the scenario says so, is quantized by a DAC of `bits` over
//! ±range and applied `delay` periods later ([`actuator`]).

pub mod actuator;
pub mod estimators;
pub mod noise;
pub mod quantize;

pub use actuator::{Actuator, ActuatorConfig};
pub use estimators::{smd_euler_poles, SmdGains};
pub use noise::{normal_pair, NOISE_BLOCK};
pub use quantize::quantize;

use serde::{Deserialize, Serialize};

/// How the controller's velocities are obtained from the measurements.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimate {
    /// The true rates (no estimation).
    Exact,
    /// The filtered difference ωc s/(s + ωc), Tustin at the period
    /// (`estimators::filter_step`).
    Filtered,
    /// The paper's sliding mode differentiator on each measured angle, forward Euler at the
    /// period (`estimators::smd_step`, [`SmdGains`]).
    Smd,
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
    /// The differentiator's gains (used with [`VelocityEstimate::Smd`]).
    pub smd: SmdGains,
}

/// The measurement side's state for one run (allocated once).
#[derive(Clone, Debug)]
pub struct Sensors {
    /// Δ, rad (0: exact angles).
    step: f64,
    /// σ, rad (0: no noise), and the seed.
    sigma: f64,
    seed: u64,
    /// Each stage's noise stream.
    noise: Vec<noise::NoiseStream>,
    velocity: VelocityEstimate,
    filter: estimators::FilterCoeffs,
    smd: estimators::SmdStep,
    /// Per stage, the estimator's state [p, v] on θm and on αm (p: the last measurement for
    /// the filter, η for the differentiator, rad; v: the estimate, rad/s).
    state: Vec<[[f64; 2]; 2]>,
    /// Whether the first measurement, which starts the estimators, has been taken.
    started: bool,
}

impl Sensors {
    /// The model for an N-stage arm sampled every `period` s.
    pub fn new(cfg: SensorConfig, n: usize, period: f64) -> Self {
        Sensors {
            step: if cfg.encoder_counts == 0 {
                0.0
            } else {
                std::f64::consts::TAU / cfg.encoder_counts as f64
            },
            sigma: cfg.noise,
            seed: cfg.seed,
            noise: vec![noise::NoiseStream::default(); n],
            velocity: cfg.velocity,
            filter: estimators::FilterCoeffs::new(cfg.cutoff, period),
            smd: estimators::SmdStep::new(&cfg.smd, period),
            state: vec![[[0.0; 2]; 2]; n],
            started: false,
        }
    }

    /// The measured state x_m at tick k from the true state x (stage-major, 4 per stage:
    /// [y, ẏ, θ, θ̇], y = θ + α; the module doc gives the model).
    pub fn measure(&mut self, k: u64, x: &[f64], xm: &mut [f64]) {
        let first = !self.started;
        self.started = true;
        for (j, st) in self.state.iter_mut().enumerate() {
            let (th, al) = (x[4 * j + 2], x[4 * j] - x[4 * j + 2]);
            let (mut mt, mut ma) = if self.step > 0.0 {
                (quantize(th, self.step), quantize(al, self.step))
            } else {
                (th, al)
            };
            if self.sigma > 0.0 {
                // One normal pair per stage and tick: θ's noise and α's.
                let e = self.noise[j].pair(self.seed, k, j as u64);
                mt += self.sigma * e[0];
                ma += self.sigma * e[1];
            }
            let (wt, wa) = match self.velocity {
                VelocityEstimate::Exact => (x[4 * j + 3], x[4 * j + 1] - x[4 * j + 3]),
                _ if first => {
                    // A rig starts at rest: v_0 = 0, the filter's last value and η at y_0.
                    *st = [[mt, 0.0], [ma, 0.0]];
                    (0.0, 0.0)
                }
                VelocityEstimate::Filtered => (
                    estimators::filter_step(&mut st[0], mt, &self.filter),
                    estimators::filter_step(&mut st[1], ma, &self.filter),
                ),
                VelocityEstimate::Smd => (
                    estimators::smd_step(&mut st[0], mt, &self.smd),
                    estimators::smd_step(&mut st[1], ma, &self.smd),
                ),
            };
            xm[4 * j..4 * j + 4].copy_from_slice(&[mt + ma, wt + wa, mt, wt]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Encoders, noise and each estimator on three stages against a reference written out
    /// here from the module doc's equations (its own quantization Δ·round(v·(1/Δ)), the pair
    /// of `normal_pair`, the Tustin and Euler recursions, the start at rest), bit for bit over
    /// 3 000 ticks of angles that cross many counts: the stages' indexing, α = y − θ, the
    /// output order [θm + αm, vθ + vα, θm, vθ] and the first tick must all be right.
    #[test]
    fn measure_is_the_documented_recursion_on_every_stage() {
        let (t, n) = (1e-3, 3usize);
        let d = std::f64::consts::TAU / 4096.0;
        for velocity in [VelocityEstimate::Filtered, VelocityEstimate::Smd] {
            let cfg = SensorConfig {
                encoder_counts: 4096,
                noise: 2e-4,
                seed: 5,
                velocity,
                cutoff: std::f64::consts::TAU * 50.0,
                smd: SmdGains::default(),
            };
            let g = cfg.smd;
            let wt = cfg.cutoff * t;
            let (a, b) = ((2.0 - wt) / (2.0 + wt), 2.0 * cfg.cutoff / (2.0 + wt));
            let mut s = Sensors::new(cfg.clone(), n, t);
            let mut re = vec![[[0.0f64; 2]; 2]; n];
            let (mut x, mut xm) = (vec![0.0; 4 * n], vec![0.0; 4 * n]);
            for k in 0..3_000u64 {
                let tk = k as f64 * t;
                for j in 0..n {
                    let th = 0.8 * (2.0 * tk + j as f64).sin();
                    let al = 0.05 * (9.0 * tk).sin() * (j as f64 + 1.0);
                    x[4 * j..4 * j + 4].copy_from_slice(&[th + al, 7.0, th, 3.0]);
                }
                s.measure(k, &x, &mut xm);
                for j in 0..n {
                    let e = normal_pair(cfg.seed, k, j as u64);
                    let (th, al) = (x[4 * j + 2], x[4 * j] - x[4 * j + 2]);
                    let y = [
                        d * (th * (1.0 / d)).round() + cfg.noise * e[0],
                        d * (al * (1.0 / d)).round() + cfg.noise * e[1],
                    ];
                    let mut v = [0.0; 2];
                    for c in 0..2 {
                        let r = &mut re[j][c];
                        if k == 0 {
                            *r = [y[c], 0.0];
                        } else if velocity == VelocityEstimate::Filtered {
                            r[1] = a * r[1] + b * (y[c] - r[0]);
                            r[0] = y[c];
                        } else {
                            let at = (g.gamma * (y[c] - r[0])).atan();
                            r[0] += g.ko * t * at;
                            r[1] += t / g.tau * (g.ko * at - r[1]);
                        }
                        v[c] = r[1];
                    }
                    let want = [y[0] + y[1], v[0] + v[1], y[0], v[0]];
                    let got = &xm[4 * j..4 * j + 4];
                    assert!(
                        got.iter()
                            .zip(&want)
                            .all(|(p, q)| p.to_bits() == q.to_bits()),
                        "{velocity:?}, tick {k}, stage {j}: {got:?} ≠ {want:?}"
                    );
                }
            }
        }
    }

    /// Exact velocities pass the true rates through: vθ = θ̇, and ẏ's estimate vθ + vα and the
    /// angle θm + αm are ẏ and y up to the rounding of α = y − θ and of the sum (1 ulp each).
    #[test]
    fn exact_velocities_are_the_true_rates() {
        let cfg = SensorConfig {
            encoder_counts: 0,
            noise: 0.0,
            seed: 0,
            velocity: VelocityEstimate::Exact,
            cutoff: 1.0,
            smd: SmdGains::default(),
        };
        let mut s = Sensors::new(cfg, 1, 1e-3);
        let mut xm = [0.0; 4];
        s.measure(0, &[0.3, 2.5, 0.1, 1.5], &mut xm);
        assert_eq!([xm[2], xm[3]], [0.1, 1.5]);
        assert!((xm[0] - 0.3).abs() <= 2.0 * f64::EPSILON * 0.3, "{}", xm[0]);
        assert!((xm[1] - 2.5).abs() <= 2.0 * f64::EPSILON * 2.5, "{}", xm[1]);
    }
}
