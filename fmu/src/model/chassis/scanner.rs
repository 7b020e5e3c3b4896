//! The terrain scanner on the front frame (issue 18): the ground ahead of the front wheels, as a
//! forward-looking LiDAR or stereo camera on a forestry machine measures it.
//!
//! Geometry (docs/chassis-model.md, "Terrain scanner"): two lines of [`SCANNER_POINTS`] points,
//! one per front wheel track. Line `left` starts directly below the front-left wheel's centre
//! (front-frame y = +halfTrack at the front axle), line `right` below the front-right wheel's;
//! both run along the front frame's heading projected on the horizontal plane,
//! ĥ = (cos ψ_F, sin ψ_F, 0) with ψ_F the front frame's yaw. Point k = 1 … 16 lies
//! d_k = `scanner.range`·(k − 1)/15 ahead of its line's start, so point 1 is under the wheel
//! (it equals `wheel[i].groundHeight`) and point 16 is `scanner.range` ahead. Each output is the
//! world-z height of the whole surface (base plane, every data layer and the obstacle) at that
//! point's (x, y): an ideal range sensor's ground return, free of occlusion and of the sensor's
//! own motion, plus the measurement noise below.
//!
//! Noise: `scanner.noise` is its r.m.s. (m). Each sample is counter-based: a SplitMix64 stream
//! keyed by (`scanner.noiseSeed`, the bits of the simulation time, line, point), summed over 12
//! uniform draws (Irwin–Hall: mean 0, variance 1, within ±6σ, Gaussian to a few per cent in the
//! tails). It holds no state, so the outputs at a time are the same after any FMU-state round
//! trip, with any step sizes that reach that time, and on every platform (integer arithmetic,
//! correctly rounded +, ×; no libm).

use serde::{Deserialize, Serialize};

use super::model::Chassis;
use super::outputs::ChassisOutputs;
use super::parameters::ParameterError;
use crate::model::terrain::SplitMix64;

/// Points per scanned line.
pub const SCANNER_POINTS: usize = 16;

/// Default `scanner.range` (m). 3 m is about the chassis' own length (the front axle leads the
/// rear legs' wheels by 2.90 m), the near field a cab-mounted forestry LiDAR covers densely; it
/// exceeds the ground the leveling controller's preview needs ahead of the front axle
/// (speed·`preview.horizon` + a tyre radius: 0.38 m at 2 m/s with the default 0.1 s) for any
/// planning window up to 1.4 s at 2 m/s, and its 0.2 m point spacing is finer than a tyre's
/// diameter (0.357 m) in every single scan.
pub const DEFAULT_SCANNER_RANGE: f64 = 3.0;

/// Longest accepted `scanner.range` (m): beyond it a ground-level scanner no longer sees the
/// ground at grazing incidence, and the points would be too sparse to mean anything.
pub const MAX_SCANNER_RANGE: f64 = 50.0;

/// Largest accepted `scanner.noise` (m r.m.s.).
pub const MAX_SCANNER_NOISE: f64 = 1.0;

/// `scanner.range`, `scanner.noise`, `scanner.noiseSeed`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScannerParameters {
    /// Distance from the front axle to the farthest point (m).
    pub range: f64,
    /// R.m.s. of the measurement noise (m); 0 = exact heights.
    pub noise: f64,
    /// Seed of the noise.
    pub noise_seed: i32,
}

impl Default for ScannerParameters {
    fn default() -> Self {
        Self {
            range: DEFAULT_SCANNER_RANGE,
            noise: 0.0,
            noise_seed: 0,
        }
    }
}

impl ScannerParameters {
    /// Checks the range and the noise, naming the FMU variable of a bad value.
    pub fn validate(&self) -> Result<(), ParameterError> {
        if !(self.range.is_finite() && self.range > 0.0 && self.range <= MAX_SCANNER_RANGE) {
            return Err(ParameterError {
                name: "scanner.range",
                value: self.range,
                range: "in (0, 50] m",
            });
        }
        if !(self.noise.is_finite() && self.noise >= 0.0 && self.noise <= MAX_SCANNER_NOISE) {
            return Err(ParameterError {
                name: "scanner.noise",
                value: self.noise,
                range: "in [0, 1] m",
            });
        }
        Ok(())
    }
}

/// Distance of point k (0-based) ahead of its line's start (m): range·k/15.
pub fn scanner_offset(range: f64, point: usize) -> f64 {
    range * point as f64 / (SCANNER_POINTS - 1) as f64
}

/// One scan: the heights of the left and the right line, point 1 first (m).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Scan {
    pub left: [f64; SCANNER_POINTS],
    pub right: [f64; SCANNER_POINTS],
}

/// A standard-normal-like sample for (seed, time, line, point): 12 uniforms of one SplitMix64
/// stream keyed by the four, summed (Irwin–Hall). Each key word passes the mixer before the next
/// is folded in, so neighbouring times or points give unrelated streams.
fn unit_noise(seed: i32, time: f64, line: usize, point: usize) -> f64 {
    let mut key = SplitMix64::new(u64::from(seed as u32)).next_u64();
    for word in [time.to_bits(), line as u64, point as u64] {
        key = SplitMix64::new(key ^ word).next_u64();
    }
    let mut stream = SplitMix64::new(key);
    // next_signed_unit is uniform on [−1, 1) (variance 1/3): half of it has variance 1/12, and
    // twelve of those sum to variance 1.
    (0..12).map(|_| 0.5 * stream.next_signed_unit()).sum()
}

impl Chassis {
    /// The scan at the pose of `outputs` (the wheel centres and the front frame's yaw) at
    /// simulation time `time` (which keys the noise).
    pub fn scan(&self, outputs: &ChassisOutputs, time: f64, scanner: &ScannerParameters) -> Scan {
        let (sin_yaw, cos_yaw) = outputs.front_frame.yaw.sin_cos();
        // The same distances on both lines: computed once (a division each).
        let offsets: [f64; SCANNER_POINTS] =
            std::array::from_fn(|point| scanner_offset(scanner.range, point));
        let line = |wheel: usize, line_index: usize| -> [f64; SCANNER_POINTS] {
            let (start, below) = outputs
                .wheels
                .get(wheel)
                .map_or((nalgebra::Vector3::zeros(), None), |w| {
                    (w.centre, Some(w.ground_height))
                });
            let mut heights = offsets;
            for (point, slot) in heights.iter_mut().enumerate() {
                let ahead = *slot;
                let height = match below {
                    // Point 1 is the surface below the wheel centre, which the outputs sampled
                    // at the same (x, y): x + 0·cos ψ is x (also for x = ±0, whose height is
                    // the same).
                    Some(height) if point == 0 => height,
                    _ => self.terrain().height_on(
                        self.ground(),
                        start.x + ahead * cos_yaw,
                        start.y + ahead * sin_yaw,
                    ),
                };
                *slot = if scanner.noise > 0.0 {
                    height + scanner.noise * unit_noise(scanner.noise_seed, time, line_index, point)
                } else {
                    height
                };
            }
            heights
        };
        Scan {
            left: line(0, 0),
            right: line(1, 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_has_zero_mean_unit_variance_and_no_correlation_between_neighbours() {
        let n = 40_000;
        let samples: Vec<f64> = (0..n)
            .map(|k| unit_noise(7, 0.0075 * k as f64, k % 2, k % 16))
            .collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let variance = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard errors: 1/√n = 0.005 for the mean, √(2/n) ≈ 0.007 for the variance.
        assert!(mean.abs() < 0.025, "{mean}");
        assert!((variance - 1.0).abs() < 0.035, "{variance}");
        let lag1 = samples.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
        assert!(lag1.abs() < 0.025, "{lag1}");
        // Within the Irwin–Hall bound, and the tails near the normal's: P(|z| > 2) = 4.55 %.
        assert!(samples.iter().all(|s| s.abs() <= 6.0));
        let beyond_two = samples.iter().filter(|s| s.abs() > 2.0).count() as f64 / n as f64;
        assert!((beyond_two - 0.0455).abs() < 0.006, "{beyond_two}");
    }

    #[test]
    fn the_noise_is_a_function_of_seed_time_line_and_point() {
        let a = unit_noise(3, 1.2345, 0, 5);
        assert_eq!(a.to_bits(), unit_noise(3, 1.2345, 0, 5).to_bits());
        assert_ne!(a, unit_noise(4, 1.2345, 0, 5));
        assert_ne!(a, unit_noise(3, 1.2345 + 1e-15, 0, 5));
        assert_ne!(a, unit_noise(3, 1.2345, 1, 5));
        assert_ne!(a, unit_noise(3, 1.2345, 0, 6));
    }

    #[test]
    fn bad_ranges_and_noise_are_refused_by_name() {
        for (range, noise, name) in [
            (0.0, 0.0, "scanner.range"),
            (f64::NAN, 0.0, "scanner.range"),
            (51.0, 0.0, "scanner.range"),
            (3.0, -1e-3, "scanner.noise"),
            (3.0, f64::INFINITY, "scanner.noise"),
        ] {
            let p = ScannerParameters {
                range,
                noise,
                noise_seed: 0,
            };
            assert_eq!(p.validate().map_err(|e| e.name), Err(name));
        }
        assert_eq!(ScannerParameters::default().validate(), Ok(()));
    }

    #[test]
    fn the_offsets_run_from_the_axle_to_the_range() {
        assert_eq!(scanner_offset(3.0, 0), 0.0);
        assert_eq!(scanner_offset(3.0, SCANNER_POINTS - 1), 3.0);
        assert!((scanner_offset(3.0, 1) - 0.2).abs() < 1e-15);
    }
}
