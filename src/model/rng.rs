//! The model's one random generator, for the seeds of Voronoi specimens and the planes of random
//! subdivision: a scenario's `rng_seed` gives the same blocks on every platform and crate version.

/// Deterministic SplitMix64 generator for seed points (no external RNG so that a scenario's `rng_seed`
/// gives the same blocks on every platform and crate version).
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
