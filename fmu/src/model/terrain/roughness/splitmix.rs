//! SplitMix64, the seeded generator of the rough ground's random phases.
//!
//! Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014 (the
//! generator of Java's `SplittableRandom`; Vigna recommends it for seeding the xoshiro family).
//! It is a 64-bit counter passed through a fixed bijective mixer: integer arithmetic only, so the
//! same seed gives the same sequence on every platform, and it passes BigCrush. Written out here
//! (ten lines) rather than taken from a crate so that the sequence can never change under a
//! dependency update; the test pins it to the published reference outputs.

/// The generator's state.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [−1, 1) on the grid of 2⁻⁵² (exact arithmetic: the top 53 bits
    /// scaled by a power of two).
    pub fn next_signed_unit(&mut self) -> f64 {
        const SCALE: f64 = 1.0 / (1u64 << 52) as f64;
        (self.next_u64() >> 11) as f64 * SCALE - 1.0
    }

    /// A uniformly distributed unit phasor (cos φ, sin φ) without a transcendental function:
    /// a point uniform in the unit disk (by rejection from the square) scaled to unit length.
    /// Only +, −, ×, ÷ and √ are used, which IEEE 754 rounds correctly on every platform, so the
    /// phases are bit-identical everywhere (a libm `sin`/`cos` may differ by an ulp).
    pub fn next_unit_phasor(&mut self) -> (f64, f64) {
        loop {
            let a = self.next_signed_unit();
            let b = self.next_signed_unit();
            let radius_squared = a * a + b * b;
            // The lower bound keeps the direction well resolved; the rejection rate is
            // 1 − π/4 plus a negligible sliver.
            if radius_squared <= 1.0 && radius_squared > 1e-12 {
                let radius = radius_squared.sqrt();
                return (a / radius, b / radius);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_sequence() {
        // Reference outputs of SplitMix64 for the seed 1234567 (Vigna's splitmix64.c, also the
        // test vector of Java's SplittableRandom ports).
        let mut generator = SplitMix64::new(1_234_567);
        let outputs: Vec<u64> = (0..5).map(|_| generator.next_u64()).collect();
        assert_eq!(
            outputs,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423,
                4_593_380_528_125_082_431,
                16_408_922_859_458_223_821,
            ]
        );
    }

    #[test]
    fn phasors_are_unit_and_uniform_in_angle() {
        let mut generator = SplitMix64::new(42);
        let mut quadrants = [0usize; 4];
        let count = 40_000;
        for _ in 0..count {
            let (c, s) = generator.next_unit_phasor();
            assert!((c * c + s * s - 1.0).abs() < 1e-15);
            quadrants[usize::from(c < 0.0) * 2 + usize::from(s < 0.0)] += 1;
        }
        for q in quadrants {
            // Binomial standard deviation ≈ 87 at n = 40 000, p = 1/4.
            assert!(
                (q as f64 - count as f64 / 4.0).abs() < 500.0,
                "{quadrants:?}"
            );
        }
    }
}
