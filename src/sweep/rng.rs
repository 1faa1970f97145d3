//! Counter-based random draws: every (seed, case, axis) has its own stream
//! ([`crate::numerics::rng::SplitMix64::stream`]), so a case's values do not depend on which
//! thread or shard runs it, nor on the cases before it.

pub use crate::numerics::rng::SplitMix64;

use super::spec::DrawSpec;
use crate::error::{Error, Result};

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

    /// Φ at known points (tables: Φ(0) = 0.5, Φ(1) = 0.841344746, Φ(−1.96) = 0.024997895);
    /// the fit's error is below 1.2e-7 relative, so 1e-6 absolute is a margin.
    #[test]
    fn normal_cdf_at_table_points() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-6);
        assert!((normal_cdf(1.0) - 0.841_344_746).abs() < 1e-6);
        assert!((normal_cdf(-1.96) - 0.024_997_895).abs() < 1e-6);
    }
}
