//! What the controller can apply: the DAC's quantization and range, and a computation delay
//! of whole periods.

use super::quantize::quantize;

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

/// The actuation side's state for one run (allocated once). At tick k the law's input u_k
/// (saturated if the scenario says so; V or A per stage) is quantized by a DAC of `bits` over
/// ±range,
/// ```text
/// u_q,k = clamp(Δu round(u_k/Δu), −range, range),   Δu = 2 range / 2^bits
/// ```
/// ([`quantize`]), and applied `delay` periods later: the input held over [t_k, t_k+1] is
/// u_q,k−delay (0 before the first). The recorded input is the one applied. Source: the DAC
/// and delay models of `docs/HARDWARE.md` ("The models and their timing").
#[derive(Clone, Debug)]
pub struct Actuator {
    /// Per stage [Δu, range] (empty: no DAC).
    dac: Vec<[f64; 2]>,
    delay: usize,
    /// The last `delay` quantized inputs, stage-major per tick, the oldest at `head`.
    queue: Vec<f64>,
    head: usize,
}

impl Actuator {
    /// The model for an N-stage arm. The DAC's ranges must be > 0 (the resolver's are: a
    /// range of 0 in a scenario is the URDF's limit, which is > 0).
    pub fn new(cfg: &ActuatorConfig, n: usize) -> Self {
        let dac = if cfg.dac_bits == 0 {
            Vec::new()
        } else {
            cfg.dac_range[..n]
                .iter()
                .map(|&r| [2.0 * r / 2f64.powi(cfg.dac_bits as i32), r])
                .collect()
        };
        Actuator {
            dac,
            delay: cfg.delay as usize,
            queue: vec![0.0; cfg.delay as usize * n],
            head: 0,
        }
    }

    /// Turns the law's input `u` (one per stage, saturated) into the input applied now: the
    /// DAC's value of u, then `delay` periods of the queue (the type's doc).
    pub fn apply(&mut self, u: &mut [f64]) {
        for (u, &[step, range]) in u.iter_mut().zip(&self.dac) {
            *u = quantize(*u, step).clamp(-range, range);
        }
        if self.delay > 0 {
            let n = u.len();
            let slot = &mut self.queue[self.head * n..(self.head + 1) * n];
            slot.swap_with_slice(u);
            self.head = (self.head + 1) % self.delay;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// With delay 0, 1 and 3, one stage and three (per-stage ranges), the input applied at
    /// tick k is exactly clamp(Q(u_{k−delay}), ±range), 0 before: the reference is `quantize`
    /// and `f64::clamp` on the stored inputs, with the step derived from `dac_bits`; 2 000
    /// seeded inputs over ±1.5 ranges, so the clamp is hit too.
    #[test]
    fn delayed_dac_input_is_the_quantized_input_of_delay_ticks_before() {
        let mut g = crate::numerics::rng::SplitMix64::stream(11, 0, 0);
        for delay in [0u32, 1, 3] {
            for ranges in [vec![10.0], vec![10.0, 5.0, 24.0]] {
                let n = ranges.len();
                let cfg = ActuatorConfig {
                    delay,
                    dac_bits: 12,
                    dac_range: ranges.clone(),
                };
                let levels = 2f64.powi(cfg.dac_bits as i32);
                let mut a = Actuator::new(&cfg, n);
                let mut sent: Vec<Vec<f64>> = Vec::new();
                for k in 0..2_000usize {
                    let u: Vec<f64> = ranges
                        .iter()
                        .map(|r| 3.0 * r * (g.uniform() - 0.5))
                        .collect();
                    let mut applied = u.clone();
                    a.apply(&mut applied);
                    sent.push(u);
                    for j in 0..n {
                        let want = match k.checked_sub(delay as usize) {
                            None => 0.0,
                            Some(i) => {
                                let step = 2.0 * ranges[j] / levels;
                                quantize(sent[i][j], step).clamp(-ranges[j], ranges[j])
                            }
                        };
                        assert_eq!(
                            applied[j].to_bits(),
                            want.to_bits(),
                            "delay {delay}, stage {j} of {n}, tick {k}"
                        );
                    }
                }
            }
        }
    }

    /// Without a DAC and a delay the input passes unchanged.
    #[test]
    fn no_models_pass_the_input() {
        let cfg = ActuatorConfig {
            delay: 0,
            dac_bits: 0,
            dac_range: vec![],
        };
        let mut a = Actuator::new(&cfg, 2);
        let mut u = [1.234_567, -9.87];
        a.apply(&mut u);
        assert_eq!(u, [1.234_567, -9.87]);
    }
}
