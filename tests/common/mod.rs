//! Helpers shared by the integration tests (each test file that needs one says `mod common;`).

/// SplitMix64: a tiny seeded generator (deterministic, no dependency).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [−a, a].
    #[allow(dead_code)]
    pub fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }
}

/// A shipped scenario, `scenarios/<name>.toml`.
#[allow(dead_code)]
pub fn scenario(name: &str) -> flexarm::scenario::Scenario {
    flexarm::scenario::Scenario::from_file(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(format!("{name}.toml")),
    )
    .unwrap()
}
