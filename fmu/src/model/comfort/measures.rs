//! The running measures of ISO 2631-1 §6 over one weighted acceleration a_w(t), sampled at the
//! filters' rate: the overall r.m.s. since the start (§6.1, eq. 1), the vibration dose value
//! (§6.3.2, eq. 5) and the maximum transient vibration value (§6.3.1, eq. 4) of the running
//! r.m.s. in its exponential form (eq. 3) with τ = 1 s.
//!
//! Why exponential rather than the linear integration of eq. 2 (the standard allows either): the
//! linear window needs the last τ of samples (400 per channel) inside the chassis state, which
//! every fmi2GetFMUstate and every step's rollback copy would carry; the exponential form needs
//! one number, its discretization is exact (below), and for a shock shorter than τ, or for steady
//! vibration, both forms have the same maximum (E/τ, resp. the mean square).

use serde::{Deserialize, Serialize};

use super::filter::SAMPLE_INTERVAL;

/// τ of the running r.m.s. (s): the standard's recommendation for the MTVV (§6.3.1).
pub const RUNNING_RMS_TIME_CONSTANT: f64 = 1.0;

/// aw, VDV and MTVV of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ChannelValues {
    /// Overall weighted r.m.s. acceleration since the start (m/s²).
    pub rms: f64,
    /// Vibration dose value (m/s^1.75).
    pub vdv: f64,
    /// Maximum of the running r.m.s. (m/s²).
    pub mtvv: f64,
}

/// The sums behind [`ChannelValues`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub(crate) struct Measures {
    /// ∫ a_w² dt (m²/s³), each sample standing for the interval that ends at it.
    square_integral: f64,
    /// ∫ a_w⁴ dt (m⁴/s⁷).
    fourth_power_integral: f64,
    /// (1/τ)·∫ a_w²(t)·e^{(t − t₀)/τ} dt up to the last sample (m²/s⁴).
    running_mean_square: f64,
    /// Its maximum so far.
    peak_running_mean_square: f64,
}

/// e^{−Δ/τ}: the decay of the running mean square over one sample interval.
pub(crate) fn running_decay() -> f64 {
    (-SAMPLE_INTERVAL / RUNNING_RMS_TIME_CONSTANT).exp()
}

impl Measures {
    /// Adds the sample `weighted` (m/s²), taken as constant over the interval it ends: then
    /// m ← e^{−Δ/τ}·m + (1 − e^{−Δ/τ})·a_w² is the exact exponential average.
    #[inline]
    pub(crate) fn add(&mut self, weighted: f64, decay: f64) {
        let square = weighted * weighted;
        self.square_integral += square * SAMPLE_INTERVAL;
        self.fourth_power_integral += square * square * SAMPLE_INTERVAL;
        self.running_mean_square = decay * self.running_mean_square + (1.0 - decay) * square;
        // f64::max without its NaN handling (a NaN mean square leaves the peak either way; the
        // mean square is never −0): the same value, fewer instructions per sample.
        if self.running_mean_square > self.peak_running_mean_square {
            self.peak_running_mean_square = self.running_mean_square;
        }
    }

    /// The values after `duration` (s) of samples; all 0 before the first sample.
    pub(crate) fn values(&self, duration: f64) -> ChannelValues {
        if duration <= 0.0 {
            return ChannelValues::default();
        }
        ChannelValues {
            rms: (self.square_integral / duration).sqrt(),
            vdv: self.fourth_power_integral.sqrt().sqrt(),
            mtvv: self.peak_running_mean_square.sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn run(signal: impl Fn(f64) -> f64, duration: f64) -> ChannelValues {
        let mut measures = Measures::default();
        let decay = running_decay();
        let samples = (duration / SAMPLE_INTERVAL).round() as u64;
        for k in 1..=samples {
            measures.add(signal(k as f64 * SAMPLE_INTERVAL), decay);
        }
        measures.values(samples as f64 * SAMPLE_INTERVAL)
    }

    #[test]
    fn a_sine_has_the_analytic_rms_vdv_and_mtvv() {
        // a_w = A·sin(2πft) over whole periods: r.m.s. A/√2; ∫ sin⁴ = 3T/8, so VDV =
        // A·(3T/8)^¼; the exponential running mean square of A²·sin² tends to A²/2 with a ripple
        // of (A²/2)/√(1 + (4πfτ)²) at 2f, so MTVV → A·√(½·(1 + 1/√(1 + (4πfτ)²))).
        let (amplitude, frequency, duration) = (0.8, 4.0, 30.0);
        let values = run(|t| amplitude * (2.0 * PI * frequency * t).sin(), duration);
        let rms = amplitude / 2f64.sqrt();
        let vdv = amplitude * (3.0 * duration / 8.0).powf(0.25);
        let ripple =
            1.0 / (1.0 + (4.0 * PI * frequency * RUNNING_RMS_TIME_CONSTANT).powi(2)).sqrt();
        let mtvv = amplitude * (0.5 * (1.0 + ripple)).sqrt();
        assert!((values.rms / rms - 1.0).abs() < 1e-9, "{values:?}");
        assert!((values.vdv / vdv - 1.0).abs() < 1e-9, "{values:?}");
        assert!(
            (values.mtvv / mtvv - 1.0).abs() < 1e-3,
            "{values:?} vs {mtvv}"
        );
    }

    #[test]
    fn a_short_shock_gives_the_mtvv_of_its_energy() {
        // a_w = A for d = 0.1 s, then 0: the exponential mean square peaks at the end of the
        // shock, A²·(1 − e^{−d/τ}); r.m.s. over T: A·√(d/T); VDV: A·d^¼.
        let (amplitude, shock, duration) = (2.0, 0.1, 10.0);
        let values = run(
            |t| if t <= shock + 1e-9 { amplitude } else { 0.0 },
            duration,
        );
        let mtvv = amplitude * (1.0 - (-shock / RUNNING_RMS_TIME_CONSTANT).exp()).sqrt();
        assert!(
            (values.mtvv / mtvv - 1.0).abs() < 1e-9,
            "{values:?} vs {mtvv}"
        );
        assert!((values.rms / (amplitude * (shock / duration).sqrt()) - 1.0).abs() < 1e-9);
        assert!((values.vdv / (amplitude * shock.powf(0.25)) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn no_samples_no_values() {
        assert_eq!(Measures::default().values(0.0), ChannelValues::default());
    }
}
