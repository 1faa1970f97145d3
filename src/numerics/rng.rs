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

    /// Standard normal by Box–Muller (Box & Muller, Ann. Math. Statist. 29, 1958):
    /// z = √(−2 ln u1) cos(2π u2), u1 ∈ (0, 1], u2 ∈ [0, 1). One z per two uniforms (the sine
    /// partner is dropped, so each draw costs the same and streams stay aligned).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Two independent standard normals by the ziggurat method (Marsaglia & Tsang, "The
    /// ziggurat method for generating random variables", J. Statistical Software 5(8), 2000;
    /// 128 layers, their `RNOR`): each from one 32-bit half of one 64-bit output, accepted
    /// inside its layer's rectangle (nearly every draw: one multiply and one compare) and
    /// otherwise resolved by the wedge or tail test on further draws of the stream. The fast
    /// path leaves the values on a grid of r/2³¹ ≈ 1.6e-9 (r = 3.44): far below any noise σ.
    /// Inlined: it is the sensor noise's per-tick draw, and a call costs a fifth of it.
    #[inline]
    pub fn normal_pair(&mut self) -> [f64; 2] {
        let z = ziggurat();
        let bits = self.next_u64();
        let mut out = [0.0; 2];
        for (k, o) in out.iter_mut().enumerate() {
            let hz = (bits >> (32 * k)) as u32 as i32;
            let iz = (hz & 127) as usize;
            *o = if hz.unsigned_abs() < z.k[iz] {
                hz as f64 * z.w[iz]
            } else {
                self.ziggurat_fix(z, hz, iz)
            };
        }
        out
    }

    /// The ziggurat's slow path (Marsaglia & Tsang's `nfix`): the base layer's tail beyond r,
    /// or the wedge between a layer's rectangle and the density.
    #[cold]
    fn ziggurat_fix(&mut self, z: &Ziggurat, mut hz: i32, mut iz: usize) -> f64 {
        loop {
            let x = hz as f64 * z.w[iz];
            if iz == 0 {
                // The tail x > r (Marsaglia 1964): x = −ln(u1)/r until −2 ln(u2) ≥ x².
                loop {
                    let x = -(1.0 - self.uniform()).ln() / ZIG_R;
                    let y = -(1.0 - self.uniform()).ln();
                    if y + y >= x * x {
                        return if hz > 0 { ZIG_R + x } else { -ZIG_R - x };
                    }
                }
            }
            if z.f[iz] + self.uniform() * (z.f[iz - 1] - z.f[iz]) < (-0.5 * x * x).exp() {
                return x;
            }
            hz = self.next_u64() as u32 as i32;
            iz = (hz & 127) as usize;
            if hz.unsigned_abs() < z.k[iz] {
                return hz as f64 * z.w[iz];
            }
        }
    }
}

/// r: where the ziggurat's base layer (with the tail) meets the others, and v: every layer's
/// area (Marsaglia & Tsang 2000, 128 layers).
const ZIG_R: f64 = 3.442_619_855_899;
const ZIG_V: f64 = 9.912_563_035_262_17e-3;

/// The ziggurat's tables (Marsaglia & Tsang's `zigset`): k, the acceptance bounds of the
/// layers' rectangles on |hz| (32-bit); w, the scale from hz to x; f, the density e^{−x²/2} at
/// the layers' edges.
struct Ziggurat {
    k: [u32; 128],
    w: [f64; 128],
    f: [f64; 128],
}

/// The tables, computed once.
fn ziggurat() -> &'static Ziggurat {
    static Z: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    Z.get_or_init(|| {
        let m1 = 2147483648.0; // 2³¹
        let (mut dn, mut tn) = (ZIG_R, ZIG_R);
        let q = ZIG_V / (-0.5 * dn * dn).exp();
        let mut z = Ziggurat {
            k: [0; 128],
            w: [0.0; 128],
            f: [0.0; 128],
        };
        z.k[0] = ((dn / q) * m1) as u32;
        z.k[1] = 0;
        z.w[0] = q / m1;
        z.w[127] = dn / m1;
        z.f[0] = 1.0;
        z.f[127] = (-0.5 * dn * dn).exp();
        for i in (1..=126).rev() {
            dn = (-2.0 * (ZIG_V / dn + (-0.5 * dn * dn).exp()).ln()).sqrt();
            z.k[i + 1] = ((dn / tn) * m1) as u32;
            tn = dn;
            z.f[i] = (-0.5 * dn * dn).exp();
            z.w[i] = dn / m1;
        }
        z
    })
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

    /// The ziggurat's normals have the standard normal's CDF: over 4e5 draws the empirical
    /// CDF at −3, −2, −1, −0.5, 0, 0.5, 1, 2, 3 is within 4.5 standard errors
    /// (√(p(1−p)/n) ≤ 7.9e-4) of Φ (the table values below), and the tails beyond ±3.44 (the
    /// slow path) are drawn: their rate 5.8e-4 within 30 %.
    #[test]
    fn ziggurat_normals_have_the_normal_cdf() {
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
        let mut tail = 0u64;
        for k in 0..n {
            for v in SplitMix64::stream(11, k, 0).normal_pair() {
                for (c, (x, _)) in below.iter_mut().zip(&phi) {
                    *c += (v < *x) as u64;
                }
                tail += (v.abs() > ZIG_R) as u64;
            }
        }
        let m = (2 * n) as f64;
        for ((x, p), c) in phi.iter().zip(&below) {
            let got = *c as f64 / m;
            let se = (p * (1.0 - p) / m).sqrt();
            assert!((got - p).abs() < 4.5 * se, "CDF at {x}: {got} vs {p}");
        }
        let rate = tail as f64 / m;
        assert!((rate / 5.76e-4 - 1.0).abs() < 0.3, "tail rate {rate}");
    }
}
