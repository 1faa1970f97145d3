//! Counter-based random numbers: SplitMix64 (Steele, Lea & Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014; the finaliser as in Vigna's `splitmix64.c`):
//! state_{i+1} = state_i + γ (γ = 0x9E3779B97F4A7C15), output = mix(state_{i+1}) with
//! mix(z) = z' ^ (z' >> 31), z' from z by two xor-shift-multiply rounds. A stream is keyed by
//! three integers, state_0 = mix(mix(seed) ^ mix(a ^ mix(b + 1))): distinct keys give unrelated
//! streams, so a value depends only on its key (not on threads, shards or what ran before).
//! Used by the sweeps' random draws (key: seed, case, axis) and the sensors' noise (key: seed,
//! tick, stage).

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
    /// The stream keyed by (seed, a, b): a sweep's (seed, case, axis), the sensors' (seed,
    /// tick, stage).
    pub fn stream(seed: u64, a: u64, b: u64) -> Self {
        SplitMix64 {
            state: mix(mix(seed) ^ mix(a ^ mix(b.wrapping_add(1)))),
        }
    }

    /// The stream whose state is `state` itself (Vigna's `splitmix64.c` seeding): one
    /// generator from one integer, e.g. a test's reproducible random cases.
    pub fn from_state(state: u64) -> Self {
        SplitMix64 { state }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// Uniform on [0, 1): the top 53 bits over 2⁵³ (every value a multiple of 2⁻⁵³).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two independent standard normals by Box–Muller (G. E. P. Box and M. E. Muller, "A note
    /// on the generation of random normal deviates", Ann. Math. Statist. 29(2), 1958):
    /// r = √(−2 ln u1), [r cos 2πu2, r sin 2πu2], from two uniforms u1 = 1 − u ∈ (0, 1] and
    /// u2 ∈ [0, 1). The sensors' noise uses both.
    pub fn normal_pair(&mut self) -> [f64; 2] {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        [r * c, r * s]
    }

    /// One standard normal: the first of [`normal_pair`](Self::normal_pair) (the sine partner
    /// is dropped, so every draw takes two uniforms and a sweep's streams stay aligned).
    pub fn normal(&mut self) -> f64 {
        self.normal_pair()[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 from state 1234567 gives the sequence of Vigna's `splitmix64.c` (the values
    /// below were computed with an independent transcription of that C code in Python, 64-bit
    /// wrapping arithmetic by masking).
    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        let mut r = SplitMix64::from_state(1234567);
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

    /// The normals have the standard normal's CDF: over 4e5 draws (2e5 pairs, both members)
    /// the empirical CDF at −3, −2, −1, −0.5, 0, 0.5, 1, 2, 3 is within 4.5 standard errors
    /// (√(p(1−p)/n) ≤ 7.9e-4) of Φ (the table values below, Abramowitz & Stegun table 26.1),
    /// and `normal` is the pair's first member.
    #[test]
    fn normals_have_the_normal_cdf() {
        let phi = [
            (-3.0, 0.001_349_898),
            (-2.0, 0.022_750_132),
            (-1.0, 0.158_655_254),
            (-0.5, 0.308_537_539),
            (0.0, 0.5),
            (0.5, 0.691_462_461),
            (1.0, 0.841_344_746),
            (2.0, 0.977_249_868),
            (3.0, 0.998_650_102),
        ];
        let n = 200_000u64;
        let mut below = [0u64; 9];
        for k in 0..n {
            let pair = SplitMix64::stream(11, k, 0).normal_pair();
            assert_eq!(SplitMix64::stream(11, k, 0).normal(), pair[0]);
            for v in pair {
                for (c, (x, _)) in below.iter_mut().zip(&phi) {
                    *c += (v < *x) as u64;
                }
            }
        }
        let m = (2 * n) as f64;
        for ((x, p), c) in phi.iter().zip(&below) {
            let got = *c as f64 / m;
            let se = (p * (1.0 - p) / m).sqrt();
            assert!((got - p).abs() < 4.5 * se, "CDF at {x}: {got} vs {p}");
        }
    }
}
