//! Helpers shared by the integration tests (each test file that needs one says `mod common;`).

/// A seeded generator for reproducible random cases: the crate's SplitMix64
/// (`flexarm::numerics::rng`), seeded with its state.
pub struct Rng(flexarm::numerics::rng::SplitMix64);

#[allow(dead_code)] // not every test file draws random cases
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(flexarm::numerics::rng::SplitMix64::from_state(seed))
    }
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0.uniform()
    }
    /// Uniform in [−a, a].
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
