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

    /// Two independent standard normals from two uniforms, Box–Muller with both partners:
    /// r (cos φ, sin φ), r = √(−2 ln u1), φ = 2π u2.
    pub fn normal_pair(&mut self) -> [f64; 2] {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        [r * c, r * s]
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
}
