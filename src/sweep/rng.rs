//! Counter-based random draws: every (seed, case, axis) has its own stream, so a case's values
//! do not depend on which thread or shard runs it, nor on the cases before it.
//!
//! Generator: SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number
//! generators", OOPSLA 2014; the finaliser as in Vigna's `splitmix64.c`):
//! state_{i+1} = state_i + γ (γ = 0x9E3779B97F4A7C15), output = mix(state_{i+1}) with
//! mix(z) = z' ^ (z' >> 31), z' from z by two xor-shift-multiply rounds. A stream starts at
//! state_0 = mix(mix(seed) ^ mix(case ^ mix(axis + 1))): distinct keys give unrelated streams.

use super::spec::DrawSpec;
use crate::error::{Error, Result};

const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (a bijection of u64).
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One SplitMix64 stream.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The stream of `axis` (its index among the sweep's axes) for `case` under `seed`.
    pub fn stream(seed: u64, case: u64, axis: u64) -> Self {
        SplitMix64 {
            state: mix(mix(seed) ^ mix(case ^ mix(axis.wrapping_add(1)))),
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// Uniform on [0, 1): the top 53 bits over 2⁵³ (every value a multiple of 2⁻⁵³).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal by Box–Muller (Box & Muller, Ann. Math. Statist. 29, 1958):
    /// z = √(−2 ln u1) cos(2π u2), u1 ∈ (0, 1], u2 ∈ [0, 1). One z per two uniforms (the sine
    /// partner is dropped, so each draw costs the same and streams stay aligned).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Redraws a truncated normal at most this many times; the sweep's validation refuses a
/// window holding less than 1e-3 of the probability, so reaching it has probability < 0.999^1e5.
const MAX_REDRAWS: u32 = 100_000;

/// One draw of `d` from `rng`.
pub fn draw(d: &DrawSpec, rng: &mut SplitMix64) -> Result<f64> {
    Ok(match *d {
        DrawSpec::Uniform { low, high } => low + (high - low) * rng.uniform(),
        DrawSpec::LogUniform { low, high } => (low.ln() + (high / low).ln() * rng.uniform()).exp(),
        DrawSpec::Normal {
            mean,
            std,
            min,
            max,
        } => {
            let lo = min.unwrap_or(f64::NEG_INFINITY);
            let hi = max.unwrap_or(f64::INFINITY);
            for _ in 0..MAX_REDRAWS {
                let v = mean + std * rng.normal();
                if (lo..=hi).contains(&v) {
                    return Ok(v);
                }
            }
            return Err(Error::Failed(format!(
                "normal draw: no value in [{lo}, {hi}] after {MAX_REDRAWS} draws"
            )));
        }
    })
}

/// The standard normal CDF Φ(z) = ½ erfc(−z/√2), with erfc by the Chebyshev fit `erfcc` of
/// Press et al., Numerical Recipes in C (2nd ed., §6.2; fractional error < 1.2e-7 everywhere):
/// enough to check a truncation window's probability.
pub fn normal_cdf(z: f64) -> f64 {
    let x = -z / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * x.abs());
    let y = t
        * (-x * x - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    let erfc = if x >= 0.0 { y } else { 2.0 - y };
    0.5 * erfc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 from state 1234567 gives the sequence of Vigna's `splitmix64.c` (the values
    /// below were computed with an independent transcription of that C code in Python, 64-bit
    /// wrapping arithmetic by masking).
    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        let mut r = SplitMix64 { state: 1234567 };
        let want = [
            6457827717110365317u64,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for w in want {
            assert_eq!(r.next_u64(), w);
        }
    }

    /// Φ at known points (tables: Φ(0) = 0.5, Φ(1) = 0.841344746, Φ(−1.96) = 0.024997895);
    /// the fit's error is below 1.2e-7 relative, so 1e-6 absolute is a margin.
    #[test]
    fn normal_cdf_at_table_points() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-6);
        assert!((normal_cdf(1.0) - 0.841_344_746).abs() < 1e-6);
        assert!((normal_cdf(-1.96) - 0.024_997_895).abs() < 1e-6);
    }
}
