//! The weightings discretized exactly at a fixed sample rate.
//!
//! Each mode ẋ = p·x + u of [`Weighting::modes`] is advanced over one sample interval Δ with the
//! input varying linearly between its samples (first-order hold): with z = p·Δ,
//! φ₁(z) = (eᶻ − 1)/z and φ₂(z) = (eᶻ − 1 − z)/z²,
//!
//! x(t + Δ) = eᶻ·x(t) + Δ·(φ₁ − φ₂)·u(t) + Δ·φ₂·u(t + Δ),
//!
//! which is the exact solution for a linear input (integrate e^{p(Δ−τ)}·u(τ) over the interval);
//! it is the matrix exponential of the augmented system [[A, B, 0], [0, 0, 1/Δ], [0, 0, 0]] in
//! the modal basis, where A is diagonal. The coefficients are computed once per process.
//! Nothing here is integrated by the chassis's Runge–Kutta stages: the poles at 100 Hz
//! (|p| = 628 s⁻¹) would need sub-steps below 4.4 ms for RK4 to be stable at all.

use std::sync::OnceLock;

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::weighting::{Weighting, MAX_MODES};

/// The filters' fixed sample rate (Hz): 4× the 100 Hz band limit (ISO 2631-1 Annex A), Nyquist
/// 200 Hz, where the band-limiting low-pass and the weighting have cut a weighted signal by more
/// than 30 dB, so the sampled weighted signal's r.m.s., VDV and MTVV are the continuous ones;
/// 3 samples per default 7.5 ms sub-step, whose ends lie on the grid, so the exact first-order-
/// hold discretization is exact for the chassis' piecewise-linear acceleration at any rate. A
/// sine sampled at this rate loses sinc²(f/400 Hz) to the hold, −0.45 dB at 50 Hz (the test of
/// Table 3's magnitudes, within 0.5 dB). docs/chassis-model.md, "Sample rate", gives the
/// decision.
pub const SAMPLE_RATE: f64 = 400.0;
/// 1 / [`SAMPLE_RATE`] (s).
pub const SAMPLE_INTERVAL: f64 = 1.0 / SAMPLE_RATE;

/// One mode's discrete coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DiscreteMode {
    /// e^{p·Δ}.
    transition: Complex<f64>,
    /// Δ·(φ₁ − φ₂) and Δ·φ₂: the weights of the input at the start and at the end of the interval.
    from_start: Complex<f64>,
    from_end: Complex<f64>,
    /// 2·r: the mode's output is Re(2·r·x).
    output: Complex<f64>,
    /// −1/p: the state per unit of a constant input held forever.
    rest: Complex<f64>,
}

/// Two f64 lanes aligned to 16 bytes, so that SSE2's packed arithmetic takes them straight from
/// memory.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(16))]
struct Lanes([f64; 2]);

/// One mode's coefficients laid out for [`FilterState::advance`], which computes (re, im) as one
/// pair of lanes: next = [t.re, t.re]·[re, im] + [−t.im, t.im]·[im, re] + from_start·u₀ +
/// from_end·u₁, output = Σ [o.re, −o.im]·next. Each lane is the same operations on the same
/// values as the complex form (a negated factor is exact), so the results are bit-identical; what
/// it saves is the shuffling of the coefficients in every sample (≈ 15 % of the meter's
/// instructions, callgrind).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ModeLanes {
    transition_re: Lanes,
    transition_im: Lanes,
    from_start: Lanes,
    from_end: Lanes,
    output: Lanes,
}

impl ModeLanes {
    fn new(mode: &DiscreteMode) -> Self {
        let pair = |c: Complex<f64>| Lanes([c.re, c.im]);
        Self {
            transition_re: Lanes([mode.transition.re; 2]),
            transition_im: Lanes([-mode.transition.im, mode.transition.im]),
            from_start: pair(mode.from_start),
            from_end: pair(mode.from_end),
            output: Lanes([mode.output.re, -mode.output.im]),
        }
    }
}

/// A weighting's modes discretized at [`SAMPLE_INTERVAL`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Discretized {
    modes: [DiscreteMode; MAX_MODES],
    lanes: [ModeLanes; MAX_MODES],
    count: usize,
}

/// (φ₁(z), φ₂(z)); their power series below |z| = ½, where the closed forms lose digits to
/// cancellation (|z| = 0.003 for the 0.4 Hz high-pass).
fn phi(z: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    if z.norm() < 0.5 {
        // φ₁ = Σ zᵏ/(k+1)!, φ₂ = Σ zᵏ/(k+2)!; 16 terms leave < 0.5¹⁶/17! ≈ 4·10⁻²¹.
        let (mut phi1, mut phi2) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        let mut power = Complex::new(1.0, 0.0);
        let mut factorial = 1.0_f64;
        for k in 0..16 {
            let k = f64::from(k);
            factorial *= k + 1.0;
            phi1 += power / factorial;
            phi2 += power / (factorial * (k + 2.0));
            power *= z;
        }
        (phi1, phi2)
    } else {
        let exponential = z.exp();
        let phi1 = (exponential - 1.0) / z;
        (phi1, (exponential - 1.0 - z) / (z * z))
    }
}

impl Discretized {
    fn new(weighting: Weighting, interval: f64) -> Self {
        let zero = Complex::new(0.0, 0.0);
        let mut modes = [DiscreteMode {
            transition: zero,
            from_start: zero,
            from_end: zero,
            output: zero,
            rest: zero,
        }; MAX_MODES];
        let mut count = 0;
        for (slot, mode) in modes.iter_mut().zip(weighting.modes().iter().flatten()) {
            let z = mode.pole * interval;
            let (phi1, phi2) = phi(z);
            *slot = DiscreteMode {
                transition: z.exp(),
                from_start: (phi1 - phi2) * interval,
                from_end: phi2 * interval,
                output: mode.residue * 2.0,
                rest: -1.0 / mode.pole,
            };
            count += 1;
        }
        Self {
            modes,
            lanes: modes.map(|mode| ModeLanes::new(&mode)),
            count,
        }
    }

    /// The coefficients of `weighting` at [`SAMPLE_INTERVAL`], computed on first use.
    pub(crate) fn at_sample_rate(weighting: Weighting) -> &'static Self {
        static WK: OnceLock<Discretized> = OnceLock::new();
        static WD: OnceLock<Discretized> = OnceLock::new();
        let cell = match weighting {
            Weighting::Wk => &WK,
            Weighting::Wd => &WD,
        };
        cell.get_or_init(|| Self::new(weighting, SAMPLE_INTERVAL))
    }

    /// The discrete frequency response at `frequency` (Hz) from input samples to output samples:
    /// Σ over both modes of each pair of 2·Re-paired (g₀ + g₁·ζ)/(ζ − e^{pΔ})·r, ζ = e^{jωΔ}.
    #[cfg(test)]
    pub(crate) fn response(&self, frequency: f64, interval: f64) -> Complex<f64> {
        let zeta = Complex::new(0.0, 2.0 * std::f64::consts::PI * frequency * interval).exp();
        self.modes
            .iter()
            .take(self.count)
            .map(|m| {
                let half = m.output * 0.5;
                let upper = (m.from_start + m.from_end * zeta) / (zeta - m.transition) * half;
                let lower = (m.from_start.conj() + m.from_end.conj() * zeta)
                    / (zeta - m.transition.conj())
                    * half.conj();
                upper + lower
            })
            .sum()
    }
}

/// The state of one weighting filter: one complex number per mode, as (re, im).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FilterState {
    modes: [[f64; 2]; MAX_MODES],
}

impl FilterState {
    /// The state after the constant input `input` has been applied forever (the weighted output
    /// is then 0: every weighting blocks DC).
    pub(crate) fn at_rest(constants: &Discretized, input: f64) -> Self {
        let mut state = Self::default();
        for (x, mode) in state
            .modes
            .iter_mut()
            .zip(constants.modes.iter().take(constants.count))
        {
            *x = [mode.rest.re * input, mode.rest.im * input];
        }
        state
    }

    /// Advances one sample interval with the input going linearly from `start` to `end`; returns
    /// the weighted output at the end.
    #[inline]
    pub(crate) fn advance(&mut self, constants: &Discretized, start: f64, end: f64) -> f64 {
        // −0 + x is x for every x, so the sum starts at the first mode's term without an
        // addition (+0 would turn a −0 output into +0: the same square, which is all that is used).
        let mut output = -0.0;
        // Every slot, also Wd's unused fourth (all its coefficients are 0, so it stays 0 and adds
        // 0): a fixed trip count the compiler unrolls, cheaper than skipping it.
        for (x, m) in self.modes.iter_mut().zip(&constants.lanes) {
            let [re, im] = *x;
            let (t, u, s, e) = (
                &m.transition_re.0,
                &m.transition_im.0,
                &m.from_start.0,
                &m.from_end.0,
            );
            // Lane by lane the complex form's t.re·re − t.im·im + s.re·u₀ + e.re·u₁ and
            // t.re·im + t.im·re + s.im·u₀ + e.im·u₁, in its order of operations.
            let next = [
                t[0] * re + u[0] * im + s[0] * start + e[0] * end,
                t[1] * im + u[1] * re + s[1] * start + e[1] * end,
            ];
            *x = next;
            let weighted = [m.output.0[0] * next[0], m.output.0[1] * next[1]];
            output += weighted[0] + weighted[1];
        }
        output
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::comfort::weighting::tests::table;
    use std::f64::consts::PI;

    fn decibels(ratio: f64) -> f64 {
        20.0 * ratio.log10()
    }

    /// sinc²(f/fs): what the linear interpolation between samples does to a sampled sine.
    fn hold(frequency: f64) -> f64 {
        let x = PI * frequency * SAMPLE_INTERVAL;
        (x.sin() / x).powi(2)
    }

    #[test]
    fn phi_series_and_closed_form_agree_where_they_meet() {
        for angle in [0.0, 1.0, 2.0, 3.0] {
            // Just inside the series' range, and the closed form at the same point.
            let z = Complex::from_polar(0.5 * (1.0 - 1e-12), angle);
            let (s1, s2) = phi(z);
            let exponential = z.exp();
            let c1 = (exponential - 1.0) / z;
            let c2 = (exponential - 1.0 - z) / (z * z);
            assert!((s1 - c1).norm() < 1e-14 && (s2 - c2).norm() < 1e-14);
        }
    }

    #[test]
    fn the_discrete_response_is_the_continuous_one_times_the_hold() {
        // For a sampled sine, the exact first-order-hold filter gives H(jω)·sinc²(f/fs) plus the
        // images of the hold, filtered by H: below 1e-3 of the response up to 50 Hz.
        for weighting in [Weighting::Wk, Weighting::Wd] {
            let constants = Discretized::at_sample_rate(weighting);
            for (frequency, _, _) in table() {
                let discrete = constants.response(frequency, SAMPLE_INTERVAL);
                let expected =
                    weighting.response(Complex::new(0.0, 2.0 * PI * frequency)) * hold(frequency);
                let relative = (discrete - expected).norm() / expected.norm();
                assert!(
                    relative < 1e-3,
                    "{weighting:?} {frequency} Hz: {relative:e}"
                );
            }
        }
    }

    /// Runs a unit sine of `frequency` through the filter sample by sample, and returns the
    /// output's r.m.s. over whole periods after the transient, times √2 (the gain).
    fn measured_gain(weighting: Weighting, frequency: f64) -> f64 {
        let constants = Discretized::at_sample_rate(weighting);
        let mut state = FilterState::at_rest(constants, 0.0);
        let settle = 12.0; // the 0.4 Hz high-pass decays as e^{−1.78 t}
        let periods = (20.0 * frequency).ceil().max(10.0);
        let samples = ((settle + periods / frequency) * SAMPLE_RATE).round() as usize;
        let window = (periods / frequency * SAMPLE_RATE).round() as usize;
        let input = |k: usize| (2.0 * PI * frequency * k as f64 * SAMPLE_INTERVAL).sin();
        let mut squares = 0.0;
        for k in 1..=samples {
            let y = state.advance(constants, input(k - 1), input(k));
            if k > samples - window {
                squares += y * y;
            }
        }
        (2.0 * squares / window as f64).sqrt()
    }

    #[test]
    fn the_discretized_filters_match_table_3_within_0_5_db_from_0_5_to_50_hz() {
        let mut report = String::new();
        let mut worst = (0.0_f64, 0.0_f64);
        for (frequency, wk, wd) in table() {
            let dk = decibels(measured_gain(Weighting::Wk, frequency) / wk);
            let dd = decibels(measured_gain(Weighting::Wd, frequency) / wd);
            assert!(dk.abs() < 0.5, "Wk at {frequency:.3} Hz: {dk:+.3} dB");
            assert!(dd.abs() < 0.5, "Wd at {frequency:.3} Hz: {dd:+.3} dB");
            worst = (worst.0.max(dk.abs()), worst.1.max(dd.abs()));
            report += &format!("{frequency:7.3} Hz  Wk {dk:+.3} dB  Wd {dd:+.3} dB\n");
        }
        println!("{report}worst: Wk {:.3} dB, Wd {:.3} dB", worst.0, worst.1);
    }

    #[test]
    fn a_constant_input_held_from_rest_gives_no_output() {
        for weighting in [Weighting::Wk, Weighting::Wd] {
            let constants = Discretized::at_sample_rate(weighting);
            let mut state = FilterState::at_rest(constants, 3.0);
            for _ in 0..1000 {
                let y = state.advance(constants, 3.0, 3.0);
                assert!(y.abs() < 1e-12, "{weighting:?}: {y}");
            }
        }
    }
}
