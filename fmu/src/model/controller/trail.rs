//! Wheelbase preview without any terrain knowledge: the front axle is the sensor.
//!
//! Driving straight, every leg wheel rolls over the ground the front wheel on its side crossed
//! (L_f − x_i) metres earlier (1.18 m and 2.90 m). The controller reconstructs the height of the
//! front wheel centres from its own measurements — J's height by integrating the rear frame's
//! vertical velocity, then the rear pitch, roll, joint pitch and joint roll down to the front
//! axle — and records it against the distance travelled. Each leg then gets that recorded
//! profile, delayed by its distance behind the front axle, as the ground it is about to meet.
//!
//! The height includes the front tyres' deflection changes (a few mm) and, when a front wheel
//! leaves the ground, its flight; both are small at crawling speed, which is where this matters.

use serde::{Deserialize, Serialize};

/// Spacing of the recorded profile (m).
pub const SPACING: f64 = 0.005;
/// Length of the recorded profile (m): the rear legs' wheels trail the front axle by 2.9 m.
pub const LENGTH: f64 = 4.0;

/// Where the front axle and the rear frame's centre of mass are relative to J (frame axes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrailGeometry {
    /// Front wheel centres relative to J in the front frame: x, z (m), lateral ±half_track.
    pub front_axle_x: f64,
    pub front_axle_z: f64,
    pub half_track: f64,
    /// Rear frame's centre of mass relative to J in the rear frame: x, z (m).
    pub rear_cg_x: f64,
    pub rear_cg_z: f64,
}

/// What the trail reads at each sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrailSample {
    pub distance: f64,
    pub rear_vz: f64,
    pub rear_pitch: f64,
    pub rear_roll: f64,
    pub joint_pitch: f64,
    pub joint_roll: f64,
}

/// The recorded ground heights under the left and right front wheels (relative to the start),
/// on a grid of [`SPACING`] in distance, as a ring buffer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trail {
    geometry: TrailGeometry,
    /// Height of the rear centre of mass relative to its start (m), integrated from `rearFrame.vz`.
    rear_cg_height: f64,
    previous: Option<TrailSample>,
    /// Front wheel heights at the start (m, relative to the start of J): the zero of the profile.
    start: (f64, f64),
    /// Last recorded point: distance and the two heights.
    last: Option<(f64, f64, f64)>,
    /// Index of the next grid point to fill: grid point k lies at distance k·SPACING.
    next_index: u64,
    left: Vec<f64>,
    right: Vec<f64>,
}

/// Height of a body-fixed point (x, y, z) above J for a z-y-x attitude with these pitch and roll
/// (the third row of R = Rz·Ry·Rx; yaw does not change heights).
fn height(pitch: f64, roll: f64, x: f64, y: f64, z: f64) -> f64 {
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    -sp * x + cp * sr * y + cp * cr * z
}

impl Trail {
    pub fn new(geometry: TrailGeometry) -> Self {
        let count = (LENGTH / SPACING).ceil() as usize;
        Self {
            geometry,
            rear_cg_height: 0.0,
            previous: None,
            start: (0.0, 0.0),
            last: None,
            next_index: 0,
            left: vec![0.0; count],
            right: vec![0.0; count],
        }
    }

    /// Heights of the left and right front wheel centres above J's start height (m).
    fn front_wheels(&self, sample: &TrailSample) -> (f64, f64) {
        let g = &self.geometry;
        let joint_height = self.rear_cg_height
            - height(
                sample.rear_pitch,
                sample.rear_roll,
                g.rear_cg_x,
                0.0,
                g.rear_cg_z,
            );
        // The front frame's attitude: the joint angles added to the rear frame's (small roll).
        let pitch = sample.rear_pitch + sample.joint_pitch;
        let roll = sample.rear_roll + sample.joint_roll;
        let wheel = |side: f64| {
            joint_height
                + height(
                    pitch,
                    roll,
                    g.front_axle_x,
                    side * g.half_track,
                    g.front_axle_z,
                )
        };
        (wheel(1.0), wheel(-1.0))
    }

    /// Records one sample taken `step` seconds after the previous one; returns how many grid
    /// points it filled. That is at most the ring's capacity + 1, whatever the distance: only the
    /// last `capacity` grid points passed since the previous sample can survive in the ring, so
    /// the older ones are skipped rather than written and overwritten (issue 12: the cost of a
    /// step must not grow with an input value such as a distance of 1e6 m). The grid index is a
    /// `u64`: beyond 2⁶⁴·`SPACING` ≈ 3.7·10¹⁷ m it saturates, so the profile stays finite but no
    /// longer follows the ground (a distance no vehicle drives; the cost stays bounded).
    pub fn record(&mut self, sample: &TrailSample, step: f64) -> usize {
        if let Some(previous) = &self.previous {
            self.rear_cg_height += 0.5 * (previous.rear_vz + sample.rear_vz) * step;
        }
        let (left, right) = self.front_wheels(sample);
        if self.previous.is_none() {
            self.start = (left, right);
        }
        self.previous = Some(*sample);
        let point = (sample.distance, left - self.start.0, right - self.start.1);
        let (from_distance, from_left, from_right) = self.last.unwrap_or(point);
        self.last = Some(point);
        let capacity = self.left.len() as u64;
        if capacity == 0 {
            return 0;
        }
        // The grid index the sample reaches (saturating: `as` clamps to 0..=u64::MAX).
        let reach = (point.0 / SPACING).floor() as u64;
        let skipped = reach.saturating_sub(capacity);
        if skipped > self.next_index {
            self.next_index = skipped;
        }
        // Fill every grid point passed since the last sample by linear interpolation.
        let mut filled = 0;
        for _ in 0..=capacity {
            let grid = self.next_index as f64 * SPACING;
            if grid > point.0 || self.next_index == u64::MAX {
                break;
            }
            let span = point.0 - from_distance;
            let w = if span > 0.0 {
                ((grid - from_distance) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let slot = (self.next_index % capacity) as usize;
            if let Some(value) = self.left.get_mut(slot) {
                *value = from_left + w * (point.1 - from_left);
            }
            if let Some(value) = self.right.get_mut(slot) {
                *value = from_right + w * (point.2 - from_right);
            }
            self.next_index += 1;
            filled += 1;
        }
        filled
    }

    /// The ground height (m, relative to the start) the front wheel on `side` (+1 left, −1 right)
    /// rolled over at front-axle distance `distance`: 0 before the record begins, the newest
    /// value beyond its end.
    pub fn ground(&self, distance: f64, side: f64) -> f64 {
        let profile = if side > 0.0 { &self.left } else { &self.right };
        let capacity = profile.len() as u64;
        if self.next_index == 0 || capacity == 0 || distance < 0.0 {
            return 0.0;
        }
        let newest = self.next_index - 1;
        let oldest = self.next_index.saturating_sub(capacity);
        let position = distance / SPACING;
        let at = |index: u64| {
            profile
                .get((index % capacity) as usize)
                .copied()
                .unwrap_or(0.0)
        };
        if position >= newest as f64 {
            return at(newest);
        }
        if position < oldest as f64 {
            return at(oldest);
        }
        let below = position.floor() as u64;
        let fraction = position - below as f64;
        at(below) + fraction * (at(below + 1) - at(below))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> TrailGeometry {
        TrailGeometry {
            front_axle_x: 0.80,
            front_axle_z: -0.3715,
            half_track: 0.735,
            rear_cg_x: -1.45,
            rear_cg_z: 0.05,
        }
    }

    #[test]
    fn a_level_vehicle_rising_bodily_records_its_rise_against_distance() {
        let mut trail = Trail::new(geometry());
        let (h, speed, rise) = (0.0075, 0.42, 0.1);
        let mut sample = TrailSample::default();
        trail.record(&sample, h);
        // 1 m flat, then rising at `rise` m/s for 1 s (no attitude change), then flat.
        for k in 1..=1000 {
            let t = k as f64 * h;
            sample.distance = speed * t;
            sample.rear_vz = if (2.38..3.38).contains(&t) { rise } else { 0.0 };
            trail.record(&sample, h);
        }
        assert!(trail.ground(0.5, 1.0).abs() < 1e-12);
        let top = trail.ground(2.0, 1.0);
        assert!((top - 0.1).abs() < 2e-3, "{top}");
        assert!((trail.ground(2.0, -1.0) - top).abs() < 1e-12);
        // Half-way up the ramp, at about 1.21 m: about half the rise.
        let middle = trail.ground(speed * 2.88, 1.0);
        assert!((middle - 0.05).abs() < 3e-3, "{middle}");
    }

    #[test]
    fn the_front_axle_height_comes_from_the_joint_angles_and_the_rear_attitude() {
        // J fixed, front frame pitched nose up by ψ: the front axle rises by about L_f·ψ.
        let mut trail = Trail::new(geometry());
        trail.record(&TrailSample::default(), 0.01);
        let psi = -0.05;
        let sample = TrailSample {
            distance: 0.5,
            joint_pitch: psi,
            ..TrailSample::default()
        };
        trail.record(&sample, 0.01);
        let expected = -(psi.sin()) * 0.80 + (psi.cos() - 1.0) * -0.3715;
        assert!((trail.ground(0.5, 1.0) - expected).abs() < 1e-12);
        // A roll of the front frame (left up) raises the left wheel and lowers the right one.
        let rolled = TrailSample {
            distance: 0.6,
            joint_roll: 0.02,
            ..TrailSample::default()
        };
        trail.record(&rolled, 0.01);
        assert!(trail.ground(0.6, 1.0) > 0.01 && trail.ground(0.6, -1.0) < -0.01);
    }

    #[test]
    fn a_jump_in_distance_fills_at_most_the_ring_and_keeps_its_last_four_metres() {
        let capacity = (LENGTH / SPACING).ceil() as usize;
        for far in [1e6, -1e6, 1e300, -1e300, f64::MAX, 5e-324, -0.0] {
            let mut trail = Trail::new(geometry());
            let mut sample = TrailSample::default();
            trail.record(&sample, 0.01);
            sample.distance = 1.0;
            assert!((199..=200).contains(&trail.record(&sample, 0.01)));
            // A jump to `far` with the front axle raised by ψ: at most capacity + 1 points.
            sample.distance = far;
            sample.joint_pitch = -0.1;
            let filled = trail.record(&sample, 0.01);
            assert!(filled <= capacity + 1, "{far}: {filled}");
            sample.distance = far + 1.0;
            assert!(trail.record(&sample, 0.01) <= capacity + 1);
            let ahead = trail.ground(far + 1.0, 1.0);
            assert!(ahead.is_finite(), "{far}: {ahead}");
        }
        // 1 km at once: the last four metres hold the linear interpolation between the two
        // samples, as if every grid point had been written.
        let mut trail = Trail::new(geometry());
        let mut sample = TrailSample::default();
        trail.record(&sample, 0.01);
        sample.distance = 1000.0;
        sample.joint_pitch = -0.1;
        assert_eq!(trail.record(&sample, 0.01), capacity + 1);
        let top = trail.ground(1000.0, 1.0);
        assert!(top > 0.05, "{top}");
        for distance in [996.5, 998.0, 999.995] {
            let expected = top * distance / 1000.0;
            let got = trail.ground(distance, 1.0);
            assert!(
                (got - expected).abs() < 1e-12,
                "{distance}: {got} {expected}"
            );
        }
    }

    #[test]
    fn the_ring_buffer_keeps_the_last_four_metres() {
        let mut trail = Trail::new(geometry());
        let mut sample = TrailSample::default();
        trail.record(&sample, 0.01);
        for k in 1..=1000 {
            sample.distance = 0.01 * k as f64;
            // Markers: a joint pitch shows up as a front-axle height.
            sample.joint_pitch = if k == 300 || k == 800 { -0.1 } else { 0.0 };
            trail.record(&sample, 0.01);
        }
        // 10 m − 4 m = 6 m is the oldest point kept: the marker at 8 m is there, the one at
        // 3 m is gone (older distances answer the oldest value kept).
        assert!(trail.ground(8.0, 1.0) > 0.05);
        assert!(trail.ground(3.0, 1.0).abs() < 1e-12);
        assert!(trail.ground(9.0, 1.0).abs() < 1e-12);
        assert!(trail.ground(20.0, 1.0).abs() < 1e-12);
    }
}
