//! The frequency weightings Wk (vertical) and Wd (horizontal) of ISO 2631-1:1997 with their band
//! limiting, as continuous transfer functions (Annex A) and as a sum of first-order modes.
//!
//! ISO 2631-1 Annex A writes every weighting as the product of
//! * a high-pass (band limit) H_h(s) = 1 / (1 + √2·ω1/s + (ω1/s)²), f1 = 0.4 Hz,
//! * a low-pass (band limit) H_l(s) = 1 / (1 + √2·s/ω2 + (s/ω2)²), f2 = 100 Hz,
//! * the acceleration–velocity transition H_t(s) = (1 + s/ω3) / (1 + s/(Q4·ω4) + (s/ω4)²),
//! * the upward step H_s(s) = (1 + s/(Q5·ω5) + (s/ω5)²) / (1 + s/(Q6·ω6) + (s/ω6)²)·(ω5/ω6)²,
//!
//! with ωi = 2π·fi and the parameters of Annex A, Table A.1: Wk f3 = f4 = 12.5 Hz, Q4 = 0.63,
//! f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91; Wd f3 = f4 = 2.0 Hz, Q4 = 0.63 and no
//! upward step (f5 = f6 = ∞).
//!
//! Every factor is a ratio of quadratics (or lower) whose poles are simple and pairwise
//! distinct, so the weighting is strictly proper and splits into partial fractions
//! H(s) = Σ rᵢ/(s − pᵢ) over conjugate pole pairs: [`Weighting::modes`] gives one pole of each
//! pair and its residue, which the discretization in `filter` runs on.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

/// The two principal weightings of ISO 2631-1 §6.4 that whole-body vibration of a seated
/// person is weighted with (Table 1): Wk for z, Wd for x and y.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Weighting {
    /// Vertical (z), seat surface: band limiting, transition at 12.5 Hz and the upward step.
    Wk,
    /// Horizontal (x, y): band limiting and the transition at 2 Hz.
    Wd,
}

/// Band-limiting corner frequencies of ISO 2631-1 Annex A (Hz), both weightings.
pub const HIGH_PASS_HZ: f64 = 0.4;
pub const LOW_PASS_HZ: f64 = 100.0;

/// The most conjugate pole pairs a weighting has (Wk: high-pass, low-pass, transition, step).
pub const MAX_MODES: usize = 4;

/// A second-order factor s² + (ω/Q)·s + ω² (monic), by its natural frequency and quality factor.
#[derive(Debug, Clone, Copy)]
struct Quadratic {
    omega: f64,
    quality: f64,
}

impl Quadratic {
    fn hz(frequency: f64, quality: f64) -> Self {
        Self {
            omega: 2.0 * PI * frequency,
            quality,
        }
    }

    fn at(&self, s: Complex<f64>) -> Complex<f64> {
        s * s + s * (self.omega / self.quality) + self.omega * self.omega
    }

    /// The root in the upper half-plane (every quality factor here is above ½, so the roots are
    /// a complex pair).
    fn upper_root(&self) -> Complex<f64> {
        let damping = 1.0 / (2.0 * self.quality);
        Complex::new(
            -self.omega * damping,
            self.omega * (1.0 - damping * damping).sqrt(),
        )
    }
}

/// One first-order mode of a weighting: ẋ = p·x + u, contributing 2·Re(r·x) to the output (its
/// conjugate partner contributes the conjugate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    pub pole: Complex<f64>,
    pub residue: Complex<f64>,
}

/// The weighting's transfer function as N(s)/D(s): numerator gain and factors, denominator
/// factors (all monic).
struct Rational {
    gain: f64,
    /// s^power in the numerator (the high-pass's s²).
    power: i32,
    /// (s + ω3) of the transition.
    linear_zero: f64,
    /// The upward step's numerator, if any.
    numerator: Option<Quadratic>,
    denominator: [Option<Quadratic>; MAX_MODES],
}

impl Weighting {
    fn rational(self) -> Rational {
        let high_pass = Quadratic {
            omega: 2.0 * PI * HIGH_PASS_HZ,
            quality: 1.0 / SQRT_2,
        };
        let low_pass = Quadratic {
            omega: 2.0 * PI * LOW_PASS_HZ,
            quality: 1.0 / SQRT_2,
        };
        // Annex A, Table A.1: (f3, f4, Q4) of the transition.
        let (f3, f4, q4) = match self {
            Self::Wk => (12.5, 12.5, 0.63),
            Self::Wd => (2.0, 2.0, 0.63),
        };
        let transition = Quadratic::hz(f4, q4);
        let omega3 = 2.0 * PI * f3;
        // H_t = (ω4²/ω3)·(s + ω3)/(s² + ω4/Q4·s + ω4²); H_l = ω2²/(…); H_h = s²/(…).
        let gain = low_pass.omega * low_pass.omega * transition.omega * transition.omega / omega3;
        let (numerator, step) = match self {
            // H_s = (s² + ω5/Q5·s + ω5²)/(s² + ω6/Q6·s + ω6²): the factor (ω5/ω6)² of Annex A
            // cancels against the monic forms.
            Self::Wk => (
                Some(Quadratic::hz(2.37, 0.91)),
                Some(Quadratic::hz(3.35, 0.91)),
            ),
            Self::Wd => (None, None),
        };
        Rational {
            gain,
            power: 2,
            linear_zero: omega3,
            numerator,
            denominator: [Some(high_pass), Some(low_pass), Some(transition), step],
        }
    }

    /// H(s), from the product of Annex A's factors.
    pub fn response(self, s: Complex<f64>) -> Complex<f64> {
        let rational = self.rational();
        rational.numerator_at(s) / rational.denominator_at(s, None)
    }

    /// |H(j·2π·f)|.
    pub fn magnitude(self, frequency: f64) -> f64 {
        self.response(Complex::new(0.0, 2.0 * PI * frequency))
            .norm()
    }

    /// One pole of every conjugate pair and its residue N(p)/∏_{q≠p}(p − q), so that
    /// H(s) = Σ 2·Re-paired rᵢ/(s − pᵢ); the unused slots (Wd has three pairs) are `None`.
    pub fn modes(self) -> [Option<Mode>; MAX_MODES] {
        let rational = self.rational();
        rational.denominator.map(|factor| {
            factor.map(|factor| {
                let pole = factor.upper_root();
                // D(s) = (s − p)(s − p̄)·rest: D'(p) = (p − p̄)·rest(p).
                let derivative = (pole - pole.conj()) * rational.denominator_at(pole, Some(factor));
                Mode {
                    pole,
                    residue: rational.numerator_at(pole) / derivative,
                }
            })
        })
    }
}

impl Rational {
    fn numerator_at(&self, s: Complex<f64>) -> Complex<f64> {
        let step = self.numerator.map_or(Complex::new(1.0, 0.0), |q| q.at(s));
        s.powi(self.power) * (s + self.linear_zero) * step * self.gain
    }

    /// The denominator at `s`, without the factor `skip` (compared by its parameters).
    fn denominator_at(&self, s: Complex<f64>, skip: Option<Quadratic>) -> Complex<f64> {
        self.denominator
            .iter()
            .flatten()
            .filter(|factor| {
                skip.is_none_or(|skip| {
                    skip.omega.to_bits() != factor.omega.to_bits()
                        || skip.quality.to_bits() != factor.quality.to_bits()
                })
            })
            .fold(Complex::new(1.0, 0.0), |product, factor| {
                product * factor.at(s)
            })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3 (principal weightings, band limiting included): weighting factors
    /// ×1000 at the one-third-octave band centres 0.5–50 Hz. The table's factors are those of
    /// the nominal centre frequencies (Wd at 8 Hz is 253 = |Wd(8.000 Hz)|; at the exact centre
    /// 10^0.9 = 7.943 Hz it would be 255), so the comparison uses the nominal ones.
    const TABLE_3: [(f64, f64, f64); 21] = [
        // (frequency Hz, Wk, Wd)
        (0.5, 418.0, 853.0),
        (0.63, 459.0, 944.0),
        (0.8, 477.0, 992.0),
        (1.0, 482.0, 1011.0),
        (1.25, 484.0, 1008.0),
        (1.6, 494.0, 968.0),
        (2.0, 531.0, 890.0),
        (2.5, 631.0, 776.0),
        (3.15, 804.0, 642.0),
        (4.0, 967.0, 512.0),
        (5.0, 1039.0, 409.0),
        (6.3, 1054.0, 323.0),
        (8.0, 1036.0, 253.0),
        (10.0, 988.0, 202.0),
        (12.5, 902.0, 161.0),
        (16.0, 768.0, 125.0),
        (20.0, 636.0, 100.0),
        (25.0, 513.0, 80.0),
        (31.5, 405.0, 63.2),
        (40.0, 314.0, 49.4),
        (50.0, 246.0, 38.8),
    ];

    pub(crate) fn table() -> impl Iterator<Item = (f64, f64, f64)> {
        TABLE_3
            .iter()
            .map(|&(frequency, wk, wd)| (frequency, wk / 1000.0, wd / 1000.0))
    }

    fn decibels(ratio: f64) -> f64 {
        20.0 * ratio.log10()
    }

    #[test]
    fn annex_a_transfer_functions_match_table_3_within_0_05_db() {
        // The table rounds to three digits (≤ 0.01 dB at 0.5–50 Hz but for Wd at 40–50 Hz,
        // 0.02 dB); 0.05 dB catches a wrong parameter, the 0.5 dB of the issue is for the
        // discretized filters (see `filter`).
        let mut worst = (0.0_f64, 0.0_f64);
        for (frequency, wk, wd) in table() {
            let dk = decibels(Weighting::Wk.magnitude(frequency) / wk);
            let dd = decibels(Weighting::Wd.magnitude(frequency) / wd);
            assert!(dk.abs() < 0.05, "Wk at {frequency:.3} Hz: {dk:+.3} dB");
            assert!(dd.abs() < 0.05, "Wd at {frequency:.3} Hz: {dd:+.3} dB");
            worst = (worst.0.max(dk.abs()), worst.1.max(dd.abs()));
        }
        println!(
            "continuous Wk, Wd against Table 3: worst {:.4} / {:.4} dB",
            worst.0, worst.1
        );
    }

    #[test]
    fn the_band_limits_and_the_step_have_the_standards_asymptotes() {
        // DC blocked (high-pass), 100 Hz band limit −3 dB relative to the unlimited weighting,
        // Wk's step halves the low-frequency gain ((2.37/3.35)² ≈ 0.5).
        assert!(Weighting::Wk.magnitude(1e-4) < 1e-6);
        assert!(Weighting::Wd.magnitude(1e-4) < 1e-6);
        assert!(Weighting::Wk.magnitude(1e5) < 1e-6);
        let wd_at_2 = Weighting::Wd.magnitude(2.0);
        // H_t(j·ω4) with ω3 = ω4: |1 + j| / |j/Q4| = √2·Q4, times the band limits ≈ 1.
        assert!((wd_at_2 - SQRT_2 * 0.63).abs() < 0.01, "{wd_at_2}");
    }

    #[test]
    fn the_partial_fractions_reproduce_the_product_form() {
        for weighting in [Weighting::Wk, Weighting::Wd] {
            let modes = weighting.modes();
            for decade in -20..=30 {
                let frequency = 10f64.powf(f64::from(decade) / 10.0);
                let s = Complex::new(0.0, 2.0 * PI * frequency);
                let sum: Complex<f64> = modes
                    .iter()
                    .flatten()
                    .map(|m| m.residue / (s - m.pole) + m.residue.conj() / (s - m.pole.conj()))
                    .sum();
                let exact = weighting.response(s);
                let relative = (sum - exact).norm() / exact.norm();
                assert!(
                    relative < 1e-9,
                    "{weighting:?} at {frequency} Hz: {relative:e}"
                );
            }
        }
    }
}
