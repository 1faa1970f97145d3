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
//! generator ([`normal_pair`]), so a run's noise does not depend on threads or on what else
//! runs. The velocities the controller gets are
//! - `exact`: the true θ̇, α̇ (the paper's assumption);
//! - `filtered`: the filtered difference of Quanser's courseware, H(s) = ωc s/(s + ωc)
//!   (ωc = 2π·50 rad/s by default), discretized by the bilinear (Tustin) transform at the
//!   period T:
//!   ```text
//!   v_k = a v_{k−1} + b (θm,k − θm,k−1),   a = (2 − ωc T)/(2 + ωc T),   b = 2 ωc/(2 + ωc T)
//!   ```
//!   started at v_0 = 0 from the first measurement (a rig starts at rest). Its DC gain on a ramp
//!   is exactly 1, its gain at ω is |H(e^{jωT})| (tested);
//! - `smd`: the paper's sliding mode differentiator (its Eq. 46, the controller's SMD of
//!   `docs/CONTROLLER.md` §3) on each measured angle y (θm and αm of every stage), discretized
//!   by forward Euler at the period, the rule the sampled loop integrates the controller's own
//!   states by:
//!   ```text
//!   so,k = y_k − η_{k−1},   φ_k = ko atan(γo so,k)                      (rad/s)
//!   η_k = η_{k−1} + T φ_k,   v_k = v_{k−1} + (T/τo)(φ_k − v_{k−1}),   ŷ̇_k = v_k
//!   ```
//!   (η, rad: the differentiator's tracking of y; v, rad/s: the estimate; ko, rad/s; γo,
//!   rad⁻¹; τo, s; [`SmdGains`]). The step from t_{k−1} takes the sample y_k as soon as it
//!   arrives, so the estimate has no extra period of lag. Started at η_0 = y_0, v_0 = 0 (a rig
//!   starts at rest). Linearised (atan(γo so) ≈ γo so) the recursion is triangular with the poles
//!   1 − ko γo T and 1 − T/τo, so it is stable iff ko γo T < 2 and τo > T/2
//!   ([`smd_euler_poles`]; the resolver refuses gains outside). On a ramp y = w t with
//!   |w| < ko π/2 its steady state is exact: φ = w, so v = w, with η lagging by
//!   so = tan(w/ko)/γo (tested); faster ramps leave v at most ko π/2.
//!
//! The controller gets x_m = [θm + αm, v_θ + v_α, θm, v_θ] per stage; the metrics and the
//! trajectory keep the true state.
//!
//! # Actuation at tick k ([`Actuator::apply`])
//! The law's input, saturated if the scenario says so, is quantized by a DAC of `bits` over
//! ±range, u_q = clamp(Δu round(u/Δu), ±range) with Δu = 2 range / 2^bits, and applied `delay`
//! periods later: the input held over [t_k, t_k+1] is the one computed at tick k − delay (0
//! before the first). The recorded input is the one applied.
//!
//! The kernel delays first and quantizes what leaves the queue: Q is a pure function and
//! Q(0) = 0, so the applied input is the same, bit for bit, as quantizing before the queue. The
//! order matters for time only: the value that leaves the queue was computed `delay` periods
//! ago, so with a delay its quantization waits for nothing, while the input computed now goes
//! into the queue without the DAC's chain of dependent operations (a multiply, the rounding,
//! two conversions, a multiply and the clamp, each waiting for the one before) between the law
//! and the next tick.
//!
//! # Cost
//! Each combination of the models that are on (encoders, noise, estimator; DAC, delay of 0, 1
//! or more periods) and of one stage or many has its own kernel, chosen once when the model is
//! made and called through a function pointer: a tick runs no test of a model that is off and,
//! on the SRV02, no per-stage loop or indexing of a variable length.
//!
//! The differentiator on encoder counts without noise computes, at the end of each tick, the
//! atan the next tick needs if its count holds (its argument is then known: the same count and
//! the η just updated), and on that tick takes it instead of computing it: the same value, so
//! the same estimates bit for bit, with the two library calls off the path from the
//! measurement to the law's input. At 1e-5 s the counts hold on nearly every tick (on the
//! paper's sine under LQR, 251 new counts in 200 000 measurements); with noise the measurement
//! never repeats and the differentiator computes its atan when the sample arrives.

use serde::{Deserialize, Serialize};

/// How the controller's velocities are obtained from the measurements.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimate {
    /// The true rates (no estimation).
    Exact,
    /// The filtered difference ωc s/(s + ωc), Tustin at the period (module doc).
    Filtered,
    /// The paper's sliding mode differentiator on each measured angle, forward Euler at the
    /// period (module doc, [`SmdGains`]).
    Smd,
}

/// Gains of the sliding mode differentiator used as a velocity estimator (the paper's Eq. 46,
/// as the controller's own SMD in `docs/CONTROLLER.md` §3, here on a measured angle y):
/// ```text
/// so = y − η,   η̇ = ko atan(γo so),   v̇ = (−v + ko atan(γo so)) / τo,   ŷ̇ = v
/// ```
/// The paper's ko = 1000 rad/s, γo = 100 rad⁻¹, τo = 1e-4 s are for its 1e-5 s loop; forward
/// Euler at a period T is stable only for ko γo T < 2 and T/τo < 2 ([`smd_euler_poles`]), so the
/// estimator has its own gains (`[sensors] smd_*`; defaults [`SmdGains::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmdGains {
    /// ko, rad/s: the largest rate η can follow is ko π/2 (atan's limit).
    pub ko: f64,
    /// γo, rad⁻¹: the slope of the atan; |γo so| ≪ 1 is its linear region.
    pub gamma: f64,
    /// τo, s: the output low-pass's time constant.
    pub tau: f64,
}

impl Default for SmdGains {
    /// Gains for a 1 kHz rig and the SRV02's motion. ko = 50 rad/s: η follows rates up to
    /// ko π/2 = 79 rad/s, 4.6× the 17 rad/s the SRV02's load shaft reaches at 10 V (a faster
    /// rate leaves the estimate at ko π/2). γo = 10 rad⁻¹: ko γo = 500 s⁻¹, so the η loop's
    /// linearised Euler pole 1 − ko γo T is 0.5 at 1 kHz (0 at 500 Hz; stable for T < 4 ms),
    /// and its linear region |so| ≲ 1/γo = 0.1 rad holds 65 counts of a 4096-count encoder, so
    /// a count's step is differentiated linearly and smoothed by that pole. τo = 1/(2π·50) s =
    /// 3.18 ms: the output low-pass at the courseware filter's 50 Hz (pole 1 − T/τo = 0.69 at
    /// 1 kHz; stable for T < 6.4 ms). Of the gains tried on the 1 kHz rig with 4096-count
    /// encoders these gave LQR its smoothest voltage (docs/HARDWARE.md); the price is lag,
    /// 1/(ko γo) = 2 ms in the η loop on top of τo.
    fn default() -> Self {
        SmdGains {
            ko: 50.0,
            gamma: 10.0,
            tau: 1.0 / (std::f64::consts::TAU * 50.0),
        }
    }
}

/// The poles of the estimator's forward-Euler recursion at period T, linearised about so = 0
/// (atan(γo so) ≈ γo so): [1 − ko γo T, 1 − T/τo] (dimensionless). The recursion is
/// triangular (η does not depend on v), so these are its eigenvalues, and it is stable iff
/// both lie in (−1, 1): 0 < ko γo T < 2 and τo > T/2. For ko γo T < 2 the η loop also
/// converges from any so on a held y, not only near 0: |so − ko T atan(γo so)| < |so| for
/// every so ≠ 0, as 0 < atan(x) < x for x > 0.
pub fn smd_euler_poles(g: &SmdGains, period: f64) -> [f64; 2] {
    [1.0 - g.ko * g.gamma * period, 1.0 - period / g.tau]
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

/// Ticks per noise block: the noise pair of (seed, tick k, stage j) is pair number k mod
/// `NOISE_BLOCK` of the stream keyed by (seed, ⌊k / NOISE_BLOCK⌋, j).
pub const NOISE_BLOCK: u64 = 1024;

/// Two independent standard normal numbers for (seed, tick, channel), the ziggurat method's
/// ([`crate::numerics::rng::SplitMix64::normal_pair`]): pair number tick mod [`NOISE_BLOCK`]
/// of the counter-based stream keyed by (seed, ⌊tick / NOISE_BLOCK⌋, channel). The same triple
/// always gives the same pair; a run draws the pairs of a block one after the other
/// ([`Sensors::measure`], one hash per tick), this function recomputes the block's start
/// (for tests and random access).
pub fn normal_pair(seed: u64, tick: u64, channel: u64) -> [f64; 2] {
    let mut g = NoiseStream::default();
    g.pair(seed, tick, channel)
}

/// One stage's noise stream: the block's generator and the tick it serves next.
#[derive(Clone, Debug)]
struct NoiseStream {
    gen: crate::numerics::rng::SplitMix64,
    next: u64,
}

impl Default for NoiseStream {
    fn default() -> Self {
        NoiseStream {
            gen: crate::numerics::rng::SplitMix64::stream(0, 0, 0),
            next: u64::MAX,
        }
    }
}

impl NoiseStream {
    /// The pair of (seed, k, j): the next one of the block when k follows the last tick
    /// served within a block, else from the block's start.
    #[inline(always)]
    fn pair(&mut self, seed: u64, k: u64, j: u64) -> [f64; 2] {
        if k != self.next || k % NOISE_BLOCK == 0 {
            self.seek(seed, k, j);
        }
        self.next = k.wrapping_add(1);
        self.gen.normal_pair()
    }

    /// Rekeys to k's block and draws the pairs before k in it.
    #[cold]
    #[inline(never)]
    fn seek(&mut self, seed: u64, k: u64, j: u64) {
        self.gen = crate::numerics::rng::SplitMix64::stream(seed, k / NOISE_BLOCK, j);
        for _ in 0..k % NOISE_BLOCK {
            self.gen.normal_pair();
        }
    }
}

/// Q(v) = Δ round(v/Δ): the nearest multiple of the step Δ (> 0), ties away from zero.
#[inline]
pub fn quantize(v: f64, step: f64) -> f64 {
    quantize_by(v, step, 1.0 / step)
}

/// [`quantize`] with 1/Δ given (`inv`). Rounds exactly as `f64::round` (ties away from zero),
/// as n = trunc(r + copysign(p, r)) with r = v/Δ and p = 0.5 − 2⁻⁵⁴ (the largest double below
/// ½), the truncation by the processor's conversion to an integer: not by calling `f64::round`,
/// which the baseline x86-64 target computes in software (about 19 instructions per call under
/// callgrind). Why it is exact for |r| < 2⁵²: with r = n + f (0 ≤ f < 1, r ≥ 0; negative r is
/// the mirror image), f < ½ leaves r + p below n + 1 after rounding (f ≤ ½ − ulp(r) and
/// ulp(n + 1) ≤ 2 ulp(r)), and f ≥ ½ takes it to n + 1 or above (n + 1 − 2⁻⁵⁴ rounds up, to
/// even at n = 0), never to n + 2 (tested against `f64::round`, ties included). Beyond 4.5e15
/// steps, where every value is an integer number of steps already, v is returned (as is a NaN).
#[inline(always)]
fn quantize_by(v: f64, step: f64, inv: f64) -> f64 {
    let r = v * inv;
    if r.abs() < 4.5e15 {
        let s = r + HALF_BELOW.copysign(r);
        // SAFETY: |s| < 4.5e15 + 1 < 2⁶³, so s is finite and its integer part fits an i64: the
        // conversion is the bare truncating instruction, without the saturating `as`'s range
        // and NaN fix-ups.
        step * unsafe { s.to_int_unchecked::<i64>() } as f64
    } else {
        v
    }
}

/// 0.5 − 2⁻⁵⁴, the largest double below ½.
const HALF_BELOW: f64 = 0.499_999_999_999_999_94;

/// The velocity estimators as the kernels' compile-time parameter `E`.
const EXACT: u8 = 0;
const FILTERED: u8 = 1;
const SMD: u8 = 2;
/// The differentiator on encoder counts without noise, with the held count's atan computed a
/// tick ahead ([`smd_step_held`]).
const SMD_HELD: u8 = 3;

/// A measurement kernel: [`Sensors::measure`] for one combination of the models.
type MeasureKernel = fn(&mut Sensors, u64, &[f64], &mut [f64]);

/// The measurement side's state for one run (allocated once).
#[derive(Clone, Debug)]
pub struct Sensors {
    /// The kernel of this run's models and stage count, chosen when made (and once more after
    /// the first tick).
    kernel: MeasureKernel,
    /// Δ, rad, and 1/Δ.
    step: f64,
    inv_step: f64,
    /// σ, rad, the seed and each stage's noise stream.
    sigma: f64,
    seed: u64,
    noise: Vec<NoiseStream>,
    /// The filter's a, b.
    a: f64,
    b: f64,
    /// The differentiator's [ko, γo, ko T, T/τo].
    smd: [f64; 4],
    /// Per stage, the estimator's state [p, v] on θm and on αm (p: the last measurement for
    /// the filter, η for the differentiator; v: the estimate).
    state: Vec<[[f64; 2]; 2]>,
    /// Per stage, on θm and on αm, the differentiator's last measurement y (rad) and
    /// atan(γo (y − η)) (rad) with the η it left ([`smd_step_held`]; empty unless its kernel runs).
    held: Vec<[[f64; 2]; 2]>,
}

impl Sensors {
    /// The model for an N-stage arm sampled every `period` s.
    pub fn new(cfg: SensorConfig, n: usize, period: f64) -> Self {
        let step = if cfg.encoder_counts == 0 {
            0.0
        } else {
            std::f64::consts::TAU / cfg.encoder_counts as f64
        };
        let noisy = cfg.noise > 0.0;
        let wt = cfg.cutoff * period;
        Sensors {
            kernel: if n == 1 {
                Self::pick::<1>(step > 0.0, noisy, cfg.velocity)
            } else {
                Self::pick::<0>(step > 0.0, noisy, cfg.velocity)
            },
            step,
            inv_step: if step > 0.0 { 1.0 / step } else { 0.0 },
            sigma: cfg.noise,
            seed: cfg.seed,
            noise: vec![NoiseStream::default(); if noisy { n } else { 0 }],
            a: (2.0 - wt) / (2.0 + wt),
            b: 2.0 * cfg.cutoff / (2.0 + wt),
            smd: [
                cfg.smd.ko,
                cfg.smd.gamma,
                cfg.smd.ko * period,
                period / cfg.smd.tau,
            ],
            state: vec![[[0.0; 2]; 2]; n],
            held: vec![
                [[0.0; 2]; 2];
                if held_counts(step > 0.0, noisy, cfg.velocity) {
                    n
                } else {
                    0
                }
            ],
        }
    }

    /// The kernel for `S` stages (`S = 0`: any number) with encoders, noise and the estimator
    /// as given: each combination is compiled without the tests and the work of the models
    /// that are off.
    fn pick<const S: usize>(q: bool, noisy: bool, v: VelocityEstimate) -> MeasureKernel {
        fn by_e<const S: usize, const Q: bool, const N: bool>(
            v: VelocityEstimate,
        ) -> MeasureKernel {
            // An estimator starts on the first tick's kernel (which starts its state and then
            // hands over); the exact rates need no start.
            match v {
                VelocityEstimate::Exact => Sensors::kernel::<S, Q, N, EXACT, false>,
                VelocityEstimate::Filtered => Sensors::kernel::<S, Q, N, FILTERED, true>,
                VelocityEstimate::Smd if held_counts(Q, N, v) => {
                    Sensors::kernel::<S, Q, N, SMD_HELD, true>
                }
                VelocityEstimate::Smd => Sensors::kernel::<S, Q, N, SMD, true>,
            }
        }
        match (q, noisy) {
            (false, false) => by_e::<S, false, false>(v),
            (true, false) => by_e::<S, true, false>(v),
            (false, true) => by_e::<S, false, true>(v),
            (true, true) => by_e::<S, true, true>(v),
        }
    }

    /// The measured state x_m at tick k from the true state x (stage-major, 4 per stage).
    #[inline]
    pub fn measure(&mut self, k: u64, x: &[f64], xm: &mut [f64]) {
        (self.kernel)(self, k, x, xm)
    }

    /// [`Sensors::measure`] for `S` stages (`S = 0`: the model's N) with encoders (`Q`), noise
    /// (`N`) and the estimator `E` fixed; `FIRST`: the tick that starts the estimator.
    fn kernel<const S: usize, const Q: bool, const N: bool, const E: u8, const FIRST: bool>(
        &mut self,
        k: u64,
        x: &[f64],
        xm: &mut [f64],
    ) {
        let n = if S > 0 { S } else { self.state.len() };
        let (x, xm, state) = (&x[..4 * n], &mut xm[..4 * n], &mut self.state[..n]);
        let noise = &mut self.noise[..if N { n } else { 0 }];
        let held = &mut self.held[..if E == SMD_HELD { n } else { 0 }];
        for j in 0..n {
            let (th, al) = (x[4 * j + 2], x[4 * j] - x[4 * j + 2]);
            let (mut mt, mut ma) = if Q {
                (
                    quantize_by(th, self.step, self.inv_step),
                    quantize_by(al, self.step, self.inv_step),
                )
            } else {
                (th, al)
            };
            if N {
                // One normal pair per stage and tick: θ's noise and α's.
                let e = noise[j].pair(self.seed, k, j as u64);
                mt += self.sigma * e[0];
                ma += self.sigma * e[1];
            }
            let st = &mut state[j];
            let (wt, wa) = if E == EXACT {
                (x[4 * j + 3], x[4 * j + 1] - x[4 * j + 3])
            } else if FIRST {
                // A rig starts at rest: v_0 = 0, the filter's last value and η at y_0.
                *st = [[mt, 0.0], [ma, 0.0]];
                if E == SMD_HELD {
                    held[j] = [[mt, 0.0], [ma, 0.0]];
                }
                (0.0, 0.0)
            } else if E == FILTERED {
                (
                    filter_step(&mut st[0], mt, self.a, self.b),
                    filter_step(&mut st[1], ma, self.a, self.b),
                )
            } else if E == SMD_HELD {
                (
                    smd_step_held(&mut st[0], &mut held[j][0], mt, self.smd),
                    smd_step_held(&mut st[1], &mut held[j][1], ma, self.smd),
                )
            } else {
                (
                    smd_step(&mut st[0], mt, self.smd),
                    smd_step(&mut st[1], ma, self.smd),
                )
            };
            let out = &mut xm[4 * j..4 * j + 4];
            out[0] = mt + ma;
            out[1] = wt + wa;
            out[2] = mt;
            out[3] = wt;
        }
        if E == SMD_HELD {
            // The next tick's atan if its counts are these: computed once the estimates are
            // out, so that it overlaps the law and the plant instead of waiting for them.
            let gamma = self.smd[1];
            for (h, st) in held.iter_mut().zip(state.iter()) {
                for (h, st) in h.iter_mut().zip(st) {
                    h[1] = smd_atan(gamma * (h[0] - st[0]));
                }
            }
        }
        if FIRST {
            // The first tick started the estimator; from now on the kernel without that test.
            self.kernel = Self::kernel::<S, Q, N, E, false>;
        }
    }
}

/// One tick of the filtered difference on y with state [y_{k−1}, v_{k−1}] (module doc):
/// v_k = a v_{k−1} + b (y − y_{k−1}), kept out of the subnormal range ([`normal_or_zero`]);
/// returns v_k.
#[inline(always)]
fn filter_step(st: &mut [f64; 2], y: f64, a: f64, b: f64) -> f64 {
    st[1] = normal_or_zero(a * st[1] + b * (y - st[0]));
    st[0] = y;
    st[1]
}

/// v, or 0 if v is subnormal (|v| < 2.2e-308, `f64::MIN_POSITIVE`). On a reading that does
/// not change, the filter's v decays geometrically to 0, by a per tick (0.997 at 1e-5 s: it
/// turns subnormal after about 225 000 ticks of one count), and so do the differentiator's η
/// and v on a reading of 0. Without the flush they would pass through the subnormal range,
/// where x86 processors handle each operation on such an operand by a slow microcode assist:
/// 20 s of the 1 kHz rig's models at 1e-5 s took 12 % longer (docs/PERFORMANCE.md). The flush
/// changes the law's velocity inputs only from a subnormal value to 0. The law adds them to
/// values of ordinary size, which absorb them, so no applied or recorded value moves: every
/// shipped run is bit-identical with and without the flush (checked, docs/PERFORMANCE.md).
#[inline(always)]
fn normal_or_zero(v: f64) -> f64 {
    if v.abs() < f64::MIN_POSITIVE {
        0.0
    } else {
        v
    }
}

/// One forward-Euler step of the paper's differentiator (Eq. 46; module doc) on the measured
/// angle y (rad) with state [η (rad), v (rad/s)] and `g` = [ko (rad/s), γo (rad⁻¹), ko T (rad),
/// T/τo (1)]: so = y − η, η += ko T atan(γo so), v += (T/τo)(ko atan(γo so) − v), each kept
/// out of the subnormal range ([`normal_or_zero`]); returns v.
#[inline(always)]
fn smd_step(st: &mut [f64; 2], y: f64, g: [f64; 4]) -> f64 {
    let at = smd_atan(g[1] * (y - st[0]));
    smd_update(st, at, g)
}

/// The differentiator's state update (the paper's Eq. 46, forward Euler at the period T; module
/// doc) given φ/ko = atan(γo so) (`at`, rad) and `g` as in [`smd_step`]: η (rad) += ko T at,
/// v (rad/s) += (T/τo)(ko at − v), each kept out of the subnormal range; returns v.
#[inline(always)]
fn smd_update(st: &mut [f64; 2], at: f64, g: [f64; 4]) -> f64 {
    let [ko, _, ko_t, t_tau] = g;
    st[0] = normal_or_zero(st[0] + ko_t * at);
    st[1] = normal_or_zero(st[1] + t_tau * (ko * at - st[1]));
    st[1]
}

/// Whether the differentiator runs with [`smd_step_held`]: on encoder counts without noise,
/// where a measurement repeats exactly while its count holds. With noise it never repeats, and
/// exact angles repeat only at rest: computing the held count's atan would add one per tick.
fn held_counts(q: bool, noisy: bool, v: VelocityEstimate) -> bool {
    q && !noisy && v == VelocityEstimate::Smd
}

/// The differentiator's atan(x) (x = γo so, dimensionless; rad) on a new count: out of line
/// and marked cold, so that the registers its call clobbers are saved on this rare path only,
/// not on every tick that takes the held value.
#[cold]
#[inline(never)]
fn atan_new_count(x: f64) -> f64 {
    smd_atan(x)
}

/// 2⁻²⁷: below it atan(x) = x, correctly rounded ([`smd_atan`]).
const ATAN_IS_X_BELOW: f64 = 7.450_580_596_923_828e-9;

/// atan(x), rad, of the differentiator's γo so (dimensionless): `f64::atan`, the C library's,
/// bit for bit, with |x| < 2⁻²⁷ answered here as x. That answer is atan(x) correctly rounded:
/// atan(x) = x − x³/3 + …, and x³/3 is below a quarter of an ulp of x there (x²/3 < 2⁻⁵⁴/3 <
/// 2⁻⁵⁵, a quarter ulp being at least 2⁻⁵⁵ |x|), so x is the nearest double, also for x a power
/// of two, whose spacing below is half an ulp. The library returns x too (tested, subnormals
/// and ±0 included). On the flex angle α the measurement mostly holds at 0 counts while η decays
/// to it, so 38 % of the calls on the paper's sine under LQR are such arguments (or exactly
/// 0), and each would otherwise be a call into the library.
#[inline(always)]
fn smd_atan(x: f64) -> f64 {
    if x.abs() < ATAN_IS_X_BELOW {
        x
    } else {
        x.atan()
    }
}

/// [`smd_step`] (the paper's Eq. 46, forward Euler) on the measured angle y (rad), bit for bit,
/// with atan(γo (y − η)) taken from `held` = [y_{k−1} (rad), atan(γo (y_{k−1} − η_{k−1}))
/// (rad)] when y has the bits of y_{k−1}: the same expression on the same operands (η_{k−1}
/// is the state this step starts from), computed by the kernel at the end of the previous
/// tick ([`Sensors::measure`]). While an encoder's count holds (at 1e-5 s,
/// most ticks: a count of a 4096-count encoder is 1.5 mrad, 9 ticks at the SRV02's fastest
/// 17 rad/s) the atan is then off the path from the measurement to the law's input; on a new
/// count it is computed here. Updates `held[0]` to y; the kernel then refreshes `held[1]`.
#[inline(always)]
fn smd_step_held(st: &mut [f64; 2], held: &mut [f64; 2], y: f64, g: [f64; 4]) -> f64 {
    let at = if y.to_bits() == held[0].to_bits() {
        held[1]
    } else {
        atan_new_count(g[1] * (y - st[0]))
    };
    held[0] = y;
    smd_update(st, at, g)
}

/// The delay as the actuator kernels' compile-time parameter `D`.
const NO_DELAY: u8 = 0;
const ONE_PERIOD: u8 = 1;
const PERIODS: u8 = 2;

/// An actuation kernel: [`Actuator::apply`] for one combination of the models.
type ApplyKernel = fn(&mut Actuator, &mut [f64]);

/// The actuation side's state for one run (allocated once).
#[derive(Clone, Debug)]
pub struct Actuator {
    /// The kernel of this run's models and stage count, chosen once.
    kernel: ApplyKernel,
    /// Per stage [Δu, 1/Δu, range] (empty: no DAC).
    dac: Vec<[f64; 3]>,
    delay: usize,
    /// The last `delay` inputs, oldest first at `head` (delay · N values).
    queue: Vec<f64>,
    head: usize,
}

impl Actuator {
    /// The model for an N-stage arm. The DAC's ranges must be > 0 (the resolver's are: a
    /// range of 0 in a scenario is the URDF's limit, which is > 0).
    pub fn new(cfg: &ActuatorConfig, n: usize) -> Self {
        let dac: Vec<[f64; 3]> = if cfg.dac_bits == 0 {
            Vec::new()
        } else {
            (0..n)
                .map(|j| {
                    let r = cfg.dac_range[j];
                    let s = 2.0 * r / 2f64.powi(cfg.dac_bits as i32);
                    [s, 1.0 / s, r]
                })
                .collect()
        };
        let q = !dac.is_empty();
        Actuator {
            kernel: if n == 1 {
                Self::pick::<1>(q, cfg.delay)
            } else {
                Self::pick::<0>(q, cfg.delay)
            },
            dac,
            delay: cfg.delay as usize,
            queue: vec![0.0; cfg.delay as usize * n],
            head: 0,
        }
    }

    /// The kernel for `S` stages (`S = 0`: any number), with or without the DAC and the delay.
    fn pick<const S: usize>(q: bool, delay: u32) -> ApplyKernel {
        match (q, delay) {
            (false, 0) => Self::kernel::<S, false, NO_DELAY>,
            (true, 0) => Self::kernel::<S, true, NO_DELAY>,
            (false, 1) => Self::kernel::<S, false, ONE_PERIOD>,
            (true, 1) => Self::kernel::<S, true, ONE_PERIOD>,
            (false, _) => Self::kernel::<S, false, PERIODS>,
            (true, _) => Self::kernel::<S, true, PERIODS>,
        }
    }

    /// Turns the law's input `u` (one per stage, saturated) into the input applied now.
    #[inline]
    pub fn apply(&mut self, u: &mut [f64]) {
        (self.kernel)(self, u)
    }

    /// [`Actuator::apply`] for `S` stages (`S = 0`: `u.len()`) with the DAC (`Q`) and the
    /// delay's kind (`D`) fixed. Delays, then quantizes the input that leaves the queue (the
    /// module doc says why that order gives the same input, sooner).
    fn kernel<const S: usize, const Q: bool, const D: u8>(&mut self, u: &mut [f64]) {
        let n = if S > 0 { S } else { u.len() };
        let u = &mut u[..n];
        if D == ONE_PERIOD {
            let slot = &mut self.queue[..n];
            for j in 0..n {
                std::mem::swap(&mut slot[j], &mut u[j]);
            }
        } else if D == PERIODS {
            let slot = &mut self.queue[self.head * n..(self.head + 1) * n];
            for j in 0..n {
                std::mem::swap(&mut slot[j], &mut u[j]);
            }
            self.head += 1;
            if self.head == self.delay {
                self.head = 0;
            }
        }
        if Q {
            let dac = &self.dac[..n];
            for j in 0..n {
                let [s, inv, r] = dac[j];
                // As f64::clamp, without its check of the bounds (−r < r here).
                let v = quantize_by(u[j], s, inv);
                u[j] = if v < -r {
                    -r
                } else if v > r {
                    r
                } else {
                    v
                };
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
        // Every tie n + ½ and its two neighbours, over every binade up to the fast path's end
        // (where the spacing of doubles reaches ½), and 1e5 random values at random scales:
        // the same integer as f64::round (compared with ==, so −0 and +0 are one value; a small
        // negative r gives +0, as the truncating conversion always has).
        let mut ties = vec![];
        let mut n = 1.0f64;
        while n < 4.4e15 {
            for m in [n - 1.0, n, n + 1.0, 3.0 * n] {
                ties.push(m + 0.5);
            }
            n *= 2.0;
        }
        for t in ties {
            for r in [
                t,
                t.next_down(),
                t.next_up(),
                -t,
                -t.next_down(),
                -t.next_up(),
            ] {
                if r.abs() < 4.5e15 {
                    assert_eq!(quantize(r, 1.0), r.round(), "{r:e}");
                }
            }
        }
        let mut g = crate::numerics::rng::SplitMix64::stream(3, 0, 0);
        for _ in 0..100_000 {
            let r = (g.uniform() - 0.5) * 10f64.powf(16.0 * g.uniform());
            assert_eq!(quantize(r, 1.0), r.round(), "{r:e}");
        }
        assert_eq!(quantize(-0.3, 1.0).to_bits(), 0.0f64.to_bits());
    }

    /// The noise is standard normal and independent, as a run draws it (one block stream per
    /// stage, pair after pair): over 2e5 ticks each sample mean is within 4.5/√n of 0, each
    /// variance within 4.5·√(2/n) of 1, the correlation of the pair and the lag-1 correlation
    /// from tick to tick (which crosses 195 block boundaries) within 4.5/√n of 0 (4.5 standard
    /// errors: a false alarm once in 1e5 seeds); the fourth moment is near 3 (normal, not
    /// uniform: 1.8; its standard error is √(96/n) = 0.022, so 0.1 is 4.5 of them); the
    /// empirical CDF at −3…3 is within 4.5 standard errors √(p(1−p)/m) of Φ. A pair depends
    /// only on (seed, tick, channel): recomputed from the block's start it is the one the run
    /// drew, also across block boundaries and out of order.
    #[test]
    fn noise_is_standard_normal_and_counter_based() {
        let phi = [
            (-3.0, 0.001_349_898),
            (-2.0, 0.022_750_132),
            (-1.0, 0.158_655_254),
            (0.0, 0.5),
            (1.0, 0.841_344_746),
            (2.0, 0.977_249_868),
            (3.0, 0.998_650_102),
        ];
        let n = 200_000u64;
        let (mut s1, mut s2, mut s4, mut cross, mut lag) = ([0.0; 2], [0.0; 2], 0.0, 0.0, 0.0);
        let mut below = [0u64; 7];
        let mut g = NoiseStream::default();
        let mut last = [0.0; 2];
        for k in 0..n {
            let v = g.pair(7, k, 3);
            if k % 997 == 0 || k % NOISE_BLOCK <= 1 || k % NOISE_BLOCK == NOISE_BLOCK - 1 {
                assert_eq!(v, normal_pair(7, k, 3), "tick {k}");
            }
            for c in 0..2 {
                s1[c] += v[c];
                s2[c] += v[c] * v[c];
                for (b, (x, _)) in below.iter_mut().zip(&phi) {
                    *b += (v[c] < *x) as u64;
                }
            }
            s4 += v[0].powi(4);
            cross += v[0] * v[1];
            lag += v[0] * last[0];
            last = v;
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
        for (name, c) in [("pair", cross), ("lag-1", lag)] {
            assert!(
                (c / nf).abs() < 4.5 / nf.sqrt(),
                "{name} correlation {}",
                c / nf
            );
        }
        assert!((s4 / nf - 3.0).abs() < 0.1, "fourth moment {}", s4 / nf);
        let m = 2.0 * nf;
        for ((x, p), b) in phi.iter().zip(&below) {
            let got = *b as f64 / m;
            assert!(
                (got - p).abs() < 4.5 * (p * (1.0 - p) / m).sqrt(),
                "CDF at {x}: {got} vs {p}"
            );
        }
        // Out of order (a jump back, a jump ahead within a block) and keyed by every part.
        let mut h = NoiseStream::default();
        for k in [5000u64, 17, 18, 2047, 2048, 3000, 2999] {
            assert_eq!(h.pair(7, k, 3), normal_pair(7, k, 3), "tick {k}");
        }
        assert_ne!(normal_pair(7, 123, 3), normal_pair(7, 123, 2));
        assert_ne!(normal_pair(7, 123, 3), normal_pair(8, 123, 3));
        assert_ne!(normal_pair(7, 123, 3), normal_pair(7, 124, 3));
    }

    fn filtered(cutoff: f64) -> SensorConfig {
        SensorConfig {
            encoder_counts: 0,
            noise: 0.0,
            seed: 0,
            velocity: VelocityEstimate::Filtered,
            cutoff,
            smd: SmdGains::default(),
        }
    }

    fn smd(smd: SmdGains) -> SensorConfig {
        SensorConfig {
            velocity: VelocityEstimate::Smd,
            smd,
            ..filtered(1.0)
        }
    }

    /// The differentiator on θ = w t (exact angles, α ≡ 0) for `ticks` ticks of T: the last
    /// measurement, and so = y − η entering the last tick.
    fn smd_on_ramp(g: SmdGains, w: f64, t: f64, ticks: u64) -> ([f64; 4], f64) {
        let mut s = Sensors::new(smd(g), 1, t);
        let (mut xm, mut so) = ([0.0; 4], 0.0);
        for k in 0..=ticks {
            let th = w * k as f64 * t;
            so = th - s.state[0][0][0];
            s.measure(k, &[th, w, th, w], &mut xm);
        }
        (xm, so)
    }

    /// On a ramp θ = w t with |w| < ko π/2 the discretized differentiator's steady state is
    /// exact: η advances by w T a tick, so ko atan(γo so) = w, so = tan(w/ko)/γo, and v (fed
    /// φ = w) settles at w. Checked with the default gains at 1 kHz in the linear region
    /// (w = 2 rad/s: γo so = 0.04) and deep in the nonlinear one (w = 60 rad/s, 76 % of the
    /// rate limit: γo so = 2.57), after 20 000 ticks (the slowest mode, so's, contracts by
    /// 1 − ko γo T/(1 + (γo so)²) = 0.93 a tick there, to e^-1300). v is within 1e-9 of w and
    /// so within 1e-9 of its value, relative (the recursion's round-off, ~1e-16 relative a
    /// tick, is damped, not accumulated); the linear law's so = w/(ko γo) = 0.12 rad would miss
    /// the nonlinear case's 0.257 rad by half. Past the limit (w = 100 > ko π/2 = 78.5) so
    /// grows without bound and v stays below ko π/2, within 0.1 %: the rate the estimator
    /// cannot follow.
    #[test]
    fn smd_steady_state_on_a_ramp_is_exact() {
        let (g, t) = (SmdGains::default(), 1e-3);
        for w in [2.0, -2.0, 60.0] {
            let (xm, so) = smd_on_ramp(g, w, t, 20_000);
            let want = (w / g.ko).tan() / g.gamma;
            assert!((xm[3] - w).abs() < 1e-9 * w.abs(), "w {w}: v = {}", xm[3]);
            assert!(
                (so - want).abs() < 1e-9 * want.abs(),
                "w {w}: so {so} vs {want}"
            );
            assert_eq!(xm[1], xm[3], "vα = 0 exactly on α ≡ 0");
        }
        let limit = g.ko * std::f64::consts::FRAC_PI_2;
        let (xm, so) = smd_on_ramp(g, 100.0, t, 20_000);
        assert!(xm[3] < limit && xm[3] > 0.999 * limit, "v {}", xm[3]);
        assert!(so > 100.0, "so {so}");
    }

    /// The linearised forward-Euler recursion's stability boundary, on each side: the poles are
    /// 1 − ko γo T and 1 − T/τo. Just inside (ko γo T = 1.98, T/τo = 1.98: poles −0.98) a
    /// 1e-6 rad step (γo so ≤ 1e-5: linear) dies out, so to below 1e-6 of the step after 1000
    /// ticks (0.98¹⁰⁰⁰ = 2e-9) and v to 1e-6 of its first swing; just outside (2.02, poles
    /// −1.02) both grow, by more than 1.02¹⁰⁰ / 2 = 3.6 over 100 ticks (the linear region still
    /// holds: 1e-6 · 7.2 rad).
    #[test]
    fn smd_euler_stability_boundary() {
        let t = 1e-3;
        for (a, stable) in [(1.98, true), (2.02, false)] {
            // ko γo T = a with the rate limit far away (ko = 1e3 rad/s), and T/τo = a for the
            // output; each loop on its own (the other at its deadbeat 1).
            for (g, which) in [
                (
                    SmdGains {
                        ko: 1e3,
                        gamma: a / (1e3 * t),
                        tau: t,
                    },
                    "η",
                ),
                (
                    SmdGains {
                        ko: 1e3,
                        gamma: 1.0 / (1e3 * t),
                        tau: t / a,
                    },
                    "v",
                ),
            ] {
                let p = smd_euler_poles(&g, t);
                assert_eq!(p.iter().all(|p| p.abs() < 1.0), stable, "{which} {p:?}");
                let mut s = Sensors::new(smd(g), 1, t);
                let mut xm = [0.0; 4];
                let mut hist = vec![];
                for k in 0..=1000u64 {
                    let th = if k == 0 { 0.0 } else { 1e-6 };
                    s.measure(k, &[th, 0.0, th, 0.0], &mut xm);
                    let so = th - s.state[0][0][0];
                    hist.push(if which == "η" { so } else { xm[3] });
                }
                let first = hist[1].abs().max(hist[2].abs());
                if stable {
                    assert!(
                        hist[1000].abs() < 1e-6 * first,
                        "{which} a {a}: {}",
                        hist[1000]
                    );
                } else {
                    assert!(
                        hist[101].abs().max(hist[102].abs()) > 3.6 * first,
                        "{which} a {a}"
                    );
                }
            }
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

    /// Every actuator kernel (delay 0, 1 and 3; one stage and three, with per-stage ranges)
    /// applies at tick k exactly clamp(Q(u_{k−delay}), ±range), 0 before: quantizing what
    /// leaves the queue gives, bit for bit, the input quantized before it (the order the
    /// module doc gives a reason for). The reference is `quantize` and `f64::clamp` on the
    /// stored inputs; 2 000 seeded inputs over ±1.5 ranges, so the clamp is hit too.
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

    /// The estimators' states on a reading that stops changing decay to exactly 0 without
    /// ever holding a subnormal value, and until the flush they are the plain recursions'
    /// values bit for bit (the reference loops below, written without the flush). Filter: one
    /// count's step, then that count held, at 1e-5 s (a = 0.997: the decay takes about 2.3 s
    /// of ticks). Differentiator: η and v after a reading of one count that returns to 0, at
    /// 1 kHz with its default gains (both poles 0.5 and 0.69).
    #[test]
    fn estimator_states_decay_to_zero_without_subnormals() {
        let is_normal_or_zero = |v: f64| v == 0.0 || v.abs() >= f64::MIN_POSITIVE;
        let d = std::f64::consts::TAU / 4096.0;
        let (t, wc) = (1e-5, std::f64::consts::TAU * 50.0);
        let (a, b) = ((2.0 - wc * t) / (2.0 + wc * t), 2.0 * wc / (2.0 + wc * t));
        let mut st = [0.0, 0.0];
        let (mut ry, mut rv) = (0.0f64, 0.0f64);
        let mut flushed_at = None;
        for k in 0..400_000 {
            let y = if k == 0 { 0.0 } else { d };
            let v = filter_step(&mut st, y, a, b);
            rv = a * rv + b * (y - ry);
            ry = y;
            assert!(is_normal_or_zero(v), "tick {k}: v = {v:e}");
            if rv != 0.0 && rv.abs() < f64::MIN_POSITIVE {
                flushed_at.get_or_insert(k);
            } else if flushed_at.is_none() {
                assert_eq!(v.to_bits(), rv.to_bits(), "tick {k}");
            }
        }
        assert_eq!(st[1], 0.0);
        assert!(flushed_at.is_some_and(|k| k > 200_000), "{flushed_at:?}");

        let g = SmdGains::default();
        let t = 1e-3;
        let p = [g.ko, g.gamma, g.ko * t, t / g.tau];
        let mut st = [0.0, 0.0];
        let (mut re, mut rv) = (0.0f64, 0.0f64);
        for k in 0..5_000 {
            let y = if k < 50 { d } else { 0.0 };
            let v = smd_step(&mut st, y, p);
            let at = (p[1] * (y - re)).atan();
            re += p[2] * at;
            rv += p[3] * (p[0] * at - rv);
            assert!(
                is_normal_or_zero(st[0]) && is_normal_or_zero(v),
                "tick {k}: {st:?}"
            );
            if re.abs() >= f64::MIN_POSITIVE && rv.abs() >= f64::MIN_POSITIVE {
                assert_eq!([st[0].to_bits(), v.to_bits()], [re.to_bits(), rv.to_bits()]);
            }
        }
        assert_eq!(st, [0.0, 0.0]);
    }

    /// The held-count kernel (encoder counts, no noise) gives the direct differentiator's
    /// estimates bit for bit: the reference quantizes each angle with [`quantize`] and runs
    /// [`smd_step`] on it, computing every atan afresh. The angles mix what the memo must get
    /// right: held counts (the atan from the tick before, with the η that tick left), steps of
    /// one count and jumps of many in both directions, and α held at 0 counts while η decays
    /// through the arguments below 2⁻²⁷ (at 1 kHz, pole 0.5, on to exactly 0 through the
    /// flush). One stage and three (the fixed-size and the general kernel), at 1e-5 s and at
    /// 1 kHz. A stale atan (computed before η's update, or kept over a new count) moves v in
    /// these runs; both kinds of tick are checked to occur, and the kernel's own record of the
    /// last measurement to be each tick's y (so the held kernel is the one that ran).
    #[test]
    fn held_count_differentiator_is_the_direct_one_bit_for_bit() {
        let d = std::f64::consts::TAU / 4096.0;
        for (n, t) in [(1usize, 1e-5), (3, 1e-5), (1, 1e-3)] {
            let cfg = SensorConfig {
                encoder_counts: 4096,
                ..smd(SmdGains::default())
            };
            let g = cfg.smd;
            let p = [g.ko, g.gamma, g.ko * t, t / g.tau];
            let mut s = Sensors::new(cfg, n, t);
            assert_eq!(s.held.len(), n, "the held-count kernel runs");
            let mut re = vec![[[0.0f64; 2]; 2]; n];
            let (mut x, mut xm) = (vec![0.0; 4 * n], vec![0.0; 4 * n]);
            let mut last = vec![[f64::NAN; 2]; n];
            let (mut holds, mut news) = (0, 0);
            for k in 0..60_000u64 {
                let tk = k as f64 * 1e-4;
                for j in 0..n {
                    // θ: a slow sine with a fast 7-count jump every 0.5 s of tk; α: a small
                    // oscillation, 0 counts for most of it, leaving 0 only in its peaks.
                    let jump = if (k / 5_000) % 2 == 1 { 7.0 * d } else { 0.0 };
                    let th = 0.3 * (1.3 * tk + j as f64).sin() + jump;
                    let al = 1.2 * d * (0.7 * tk).sin().powi(9);
                    x[4 * j..4 * j + 4].copy_from_slice(&[th + al, 0.0, th, 0.0]);
                }
                s.measure(k, &x, &mut xm);
                for j in 0..n {
                    let (th, al) = (x[4 * j + 2], x[4 * j] - x[4 * j + 2]);
                    let y = [quantize(th, d), quantize(al, d)];
                    let mut v = [0.0; 2];
                    for c in 0..2 {
                        if k == 0 {
                            re[j][c] = [y[c], 0.0];
                        } else {
                            v[c] = smd_step(&mut re[j][c], y[c], p);
                            if y[c] == last[j][c] {
                                holds += 1;
                            } else {
                                news += 1;
                            }
                        }
                        last[j][c] = y[c];
                    }
                    for c in 0..2 {
                        assert_eq!(s.held[j][c][0].to_bits(), y[c].to_bits(), "tick {k}");
                    }
                    let want = [y[0] + y[1], v[0] + v[1], y[0], v[0]];
                    let got = &xm[4 * j..4 * j + 4];
                    assert!(
                        got.iter()
                            .zip(&want)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "n = {n}, T = {t}, tick {k}, stage {j}: {got:?} ≠ {want:?}"
                    );
                }
            }
            assert!(holds > 10 * news && news > 100, "{holds} held, {news} new");
        }
    }

    /// [`smd_atan`] is the C library's atan bit for bit: 10⁶ arguments log-uniform from the
    /// smallest subnormal to 2⁻²⁴ (past the bound, where the library is called) with both
    /// signs, the powers of two 2⁻³⁰ … 2⁻²⁴, ±0, and the bound's neighbours. atan(x) is a
    /// different double than x from about 2⁻²⁶·¹ up, so a bound raised to there fails this.
    #[test]
    fn smd_atan_is_the_c_librarys_atan() {
        let mut g = crate::numerics::rng::SplitMix64::stream(27, 0, 0);
        let b = ATAN_IS_X_BELOW;
        assert_eq!(b, 2f64.powi(-27));
        let mut xs = vec![
            0.0,
            -0.0,
            b,
            b.next_down(),
            b.next_up(),
            5e-324,
            f64::MIN_POSITIVE,
        ];
        xs.extend((24..=30).map(|e| 2f64.powi(-e)));
        xs.extend((0..1_000_000).map(|_| 2f64.powf(-1074.0 + 1050.0 * g.uniform())));
        for x in xs.iter().flat_map(|&x| [x, -x]) {
            assert_eq!(smd_atan(x).to_bits(), x.atan().to_bits(), "atan({x:e})");
        }
    }
}
