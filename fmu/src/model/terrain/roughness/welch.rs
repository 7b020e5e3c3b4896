//! Welch's averaged modified periodogram (test support): the estimator issue 13 prescribes for
//! checking the rough ground's PSD (16 m Hann segments, 50 % overlap, mean removed per segment).
//!
//! P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
//! IEEE Trans. Audio Electroacoust. 15(2), 1967. One-sided densities: for a segment x_j with
//! window w_j and sample spacing Δs, P(f_k) = 2·Δs·|Σ w_j x_j e^{−2πijk/N}|² / Σ w_j².

use super::fft::{Complex, Direction, Fft};

/// Sums of segment spectra for one or two signals; densities on demand.
pub struct Welch {
    fft: Fft,
    window: Vec<f64>,
    spacing: f64,
    /// Σ over segments of |X_a|², |X_b|² and Re(conj(X_a)·X_b), per bin up to Nyquist.
    power_a: Vec<f64>,
    power_b: Vec<f64>,
    cross: Vec<f64>,
    segments: usize,
}

impl Welch {
    /// Segments of `segment_samples` (a power of two) samples `spacing` apart.
    pub fn new(segment_samples: usize, spacing: f64) -> Welch {
        let n = segment_samples;
        // The periodic Hann window (as in scipy.signal.welch), w_j = sin²(πj/N).
        let window = (0..n)
            .map(|j| (std::f64::consts::PI * j as f64 / n as f64).sin().powi(2))
            .collect();
        Welch {
            fft: Fft::new(n).unwrap(),
            window,
            spacing,
            power_a: vec![0.0; n / 2 + 1],
            power_b: vec![0.0; n / 2 + 1],
            cross: vec![0.0; n / 2 + 1],
            segments: 0,
        }
    }

    fn windowed(&self, segment: &[f64]) -> Vec<Complex> {
        let mean = segment.iter().sum::<f64>() / segment.len() as f64;
        let mut data: Vec<Complex> = segment
            .iter()
            .zip(&self.window)
            .map(|(x, w)| Complex::new((x - mean) * w, 0.0))
            .collect();
        self.fft.transform(&mut data, Direction::Forward);
        data
    }

    /// Adds every half-overlapping segment of two simultaneous records (`b` may equal `a`).
    pub fn add_records(&mut self, a: &[f64], b: &[f64]) {
        let n = self.fft.len();
        let mut start = 0;
        while start + n <= a.len().min(b.len()) {
            let xa = self.windowed(&a[start..start + n]);
            let xb = self.windowed(&b[start..start + n]);
            for k in 0..=n / 2 {
                self.power_a[k] += xa[k].re * xa[k].re + xa[k].im * xa[k].im;
                self.power_b[k] += xb[k].re * xb[k].re + xb[k].im * xb[k].im;
                self.cross[k] += xa[k].re * xb[k].re + xa[k].im * xb[k].im;
            }
            self.segments += 1;
            start += n / 2;
        }
    }

    pub fn segments(&self) -> usize {
        self.segments
    }

    /// The bin frequencies (cycle per unit of `spacing`).
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 / (self.fft.len() as f64 * self.spacing)
    }

    fn density_scale(&self) -> f64 {
        let window_power: f64 = self.window.iter().map(|w| w * w).sum();
        2.0 * self.spacing / (window_power * self.segments as f64)
    }

    /// The one-sided PSD estimate of record a at bin k.
    pub fn psd_a(&self, k: usize) -> f64 {
        self.power_a[k] * self.density_scale()
    }

    pub fn psd_b(&self, k: usize) -> f64 {
        self.power_b[k] * self.density_scale()
    }

    /// The real part of the one-sided cross-spectral density estimate at bin k.
    pub fn cross_real(&self, k: usize) -> f64 {
        self.cross[k] * self.density_scale()
    }

    /// The bins whose frequency lies in [low, high).
    pub fn bins_in(&self, low: f64, high: f64) -> impl Iterator<Item = usize> + '_ {
        (1..=self.fft.len() / 2).filter(move |&k| {
            let f = self.frequency(k);
            f >= low && f < high
        })
    }
}

#[test]
fn recovers_a_white_noise_density_and_a_sinusoids_power() {
    let spacing = 0.5;
    let mut welch = Welch::new(64, spacing);
    let mut generator = super::splitmix::SplitMix64::new(7);
    // Uniform noise on [−1, 1): variance 1/3, one-sided density 2·(1/3)·Δs.
    let noise: Vec<f64> = (0..64 * 400)
        .map(|_| generator.next_signed_unit())
        .collect();
    welch.add_records(&noise, &noise);
    let mean: f64 = (1..32).map(|k| welch.psd_a(k)).sum::<f64>() / 31.0;
    assert!((mean / (2.0 / 3.0 * spacing) - 1.0).abs() < 0.03, "{mean}");
    // A unit sinusoid exactly on bin 8: its power 1/2 integrates back from the density.
    let mut welch = Welch::new(64, spacing);
    let frequency = welch.frequency(8);
    let sine: Vec<f64> = (0..64 * 4)
        .map(|j| (2.0 * std::f64::consts::PI * frequency * j as f64 * spacing).sin())
        .collect();
    welch.add_records(&sine, &sine);
    let bin_width = welch.frequency(1);
    let power: f64 = (6..=10).map(|k| welch.psd_a(k)).sum::<f64>() * bin_width;
    // A Hann window's equivalent noise bandwidth is 1.5 bins: the density integrates to the
    // power over the main lobe.
    assert!((power - 0.5).abs() < 1e-9, "{power}");
}
