//! The encoders' additive noise: counter-based standard normal pairs keyed by (seed, tick,
//! channel), the same pair whatever the thread or the order of the draws.

use crate::numerics::rng::SplitMix64;

/// Ticks per noise block: the pair of (seed, tick k, channel j) is pair number k mod
/// `NOISE_BLOCK` of the stream keyed by (seed, ⌊k / NOISE_BLOCK⌋, j). The layout fixes which
/// numbers a run draws, so it is part of the model's definition.
pub const NOISE_BLOCK: u64 = 1024;

/// Two independent standard normal numbers (dimensionless; the sensors scale them by σ, rad)
/// for (seed, tick, channel): pair number tick mod [`NOISE_BLOCK`] of the SplitMix64 stream
/// keyed by (seed, ⌊tick / NOISE_BLOCK⌋, channel), each pair by Box–Muller
/// ([`SplitMix64::normal_pair`], whose doc gives the source). The same triple always gives
/// the same pair. This function replays the block from its start; a run draws the block's
/// pairs one after the other (`NoiseStream`).
pub fn normal_pair(seed: u64, tick: u64, channel: u64) -> [f64; 2] {
    NoiseStream::default().pair(seed, tick, channel)
}

/// One channel's position in its noise stream: the block's generator and the tick whose pair
/// it draws next (`u64::MAX`: none yet).
#[derive(Clone, Debug)]
pub(super) struct NoiseStream {
    gen: SplitMix64,
    next: u64,
}

impl Default for NoiseStream {
    fn default() -> Self {
        NoiseStream {
            gen: SplitMix64::stream(0, 0, 0),
            next: u64::MAX,
        }
    }
}

impl NoiseStream {
    /// The pair of (seed, k, j) ([`normal_pair`]): the generator's next pair when k is the
    /// tick it serves next within the block, else from k's block start, replayed to k.
    pub(super) fn pair(&mut self, seed: u64, k: u64, j: u64) -> [f64; 2] {
        if k != self.next || k % NOISE_BLOCK == 0 {
            self.gen = SplitMix64::stream(seed, k / NOISE_BLOCK, j);
            for _ in 0..k % NOISE_BLOCK {
                self.gen.normal_pair();
            }
        }
        self.next = k.wrapping_add(1);
        self.gen.normal_pair()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // The layout: tick k is pair k mod NOISE_BLOCK of the stream of its block.
        let mut s = SplitMix64::stream(7, 2, 3);
        let pairs: Vec<[f64; 2]> = (0..5).map(|_| s.normal_pair()).collect();
        assert_eq!(normal_pair(7, 2 * NOISE_BLOCK + 4, 3), pairs[4]);
    }
}
