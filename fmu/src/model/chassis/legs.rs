//! Leg actuation (MODEL.md §7.2–7.4): locked, external cylinder velocities, the paper schedule in
//! its two readings on the time or distance clock, and terrain following; hard stroke stops (A19).

use super::dynamics::ChassisScalar;
use super::model::{Chassis, LEG_COUNT};
use super::parameters::{LegClock, LegMode};
use super::state::{ChassisInputs, Configuration, Cylinders, StopFlags};
use crate::model::leg::{LegJacobian, LegPose};
use crate::model::scalar::{constant, Real};

/// Schedule time at which the front wheel first touches the obstacle (MODEL.md §7.4).
pub const FIRST_CONTACT_TIME: f64 = 3.8;

/// How far (m) a Runge–Kutta stage may run past a stroke stop before the cylinder is held; it
/// absorbs rounding when a stroke ends exactly on the stop.
const STOP_TOLERANCE: f64 = 1e-9;

/// The three schedule channels of MODEL.md §7.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// v_d: all four dropping cylinders (L2).
    Drop,
    /// v_fl: the lifting cylinders (L1) of the front pair (legs 1, 2).
    FrontLift,
    /// v_rl: the lifting cylinders (L1) of the rear pair (legs 3, 4).
    RearLift,
}

/// Segments (t0, t1] and the sign of the velocity, MODEL.md §7.2 with signs restored.
fn segments(channel: Channel) -> [(f64, f64, f64); 2] {
    match channel {
        Channel::Drop => [(3.8, 4.3, 1.0), (4.8, 5.3, -1.0)],
        Channel::FrontLift => [(6.6, 7.2, -1.0), (7.7, 8.3, 1.0)],
        Channel::RearLift => [(10.7, 11.3, -1.0), (11.8, 12.4, 1.0)],
    }
}

/// The schedule velocity of `channel` at schedule time `tau` for the magnitude `speed` (m/s).
pub fn schedule_velocity(channel: Channel, tau: f64, speed: f64) -> f64 {
    segments(channel)
        .iter()
        .find(|(start, end, _)| tau > *start && tau <= *end)
        .map_or(0.0, |(_, _, sign)| sign * speed)
}

/// Every schedule time at which a segment begins or ends (the commanded rates jump there), for
/// the Model Exchange form's schedule events (`ode`).
pub(crate) fn schedule_boundaries() -> impl Iterator<Item = f64> {
    [Channel::Drop, Channel::FrontLift, Channel::RearLift]
        .into_iter()
        .flat_map(segments)
        .flat_map(|(start, end, _)| [start, end])
}

/// The earliest fraction beyond `after` of the way from schedule time `from` to `to` at which a
/// schedule segment begins or ends (the commanded rates jump there), if one lies in (`from`, `to`].
pub(crate) fn first_schedule_boundary(from: f64, to: f64, after: f64) -> Option<f64> {
    // Also rejects NaN.
    if to.partial_cmp(&from) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    [Channel::Drop, Channel::FrontLift, Channel::RearLift]
        .iter()
        .flat_map(|&channel| segments(channel))
        .flat_map(|(start, end, _)| [start, end])
        .filter(|boundary| *boundary > from && *boundary <= to)
        .map(|boundary| (boundary - from) / (to - from))
        .filter(|fraction| *fraction > after)
        .reduce(f64::min)
}

/// One leg's cylinders, their rates and the resulting pose at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegMotion<T: Real = f64> {
    pub lengths: Cylinders<T>,
    pub rates: Cylinders<T>,
    pub pose: LegPose<T>,
    pub jacobian: LegJacobian<T>,
    /// The commanded rates push into a stroke stop (for stop events); with force-driven legs:
    /// the cylinder is on its end-stop spring.
    pub pushing_stop: (bool, bool),
}

impl Chassis {
    /// Schedule time τ for time `time` and distance `distance`, and dτ/dt for speed `speed`.
    pub fn schedule_clock<T: Real>(&self, time: f64, distance: T, speed: T) -> (T, T) {
        let p = &self.parameters;
        match p.leg_clock {
            LegClock::Time => (constant(time), T::one()),
            LegClock::Distance => (
                (distance - self.first_contact_distance) / p.leg_reference_speed
                    + FIRST_CONTACT_TIME,
                speed / p.leg_reference_speed,
            ),
        }
    }

    /// The legs at one instant: lengths from the state (or from the distance for terrain
    /// following), rates from the actuation mode, with the hard stroke stops applied.
    ///
    /// `legs` holds the previous instant's motions: a leg whose lengths did not change keeps its
    /// pose and Jacobian (locked legs, legs at rest between schedule segments, every stage of a
    /// step in which they rest), when `poses_valid` says they belong to those lengths.
    pub(crate) fn update_leg_motions<T: ChassisScalar>(
        &self,
        state: &Configuration<T>,
        speed: T,
        inputs: &ChassisInputs<T>,
        legs: &mut [LegMotion<T>; LEG_COUNT],
        poses_valid: &mut bool,
    ) {
        if self.parameters.leg_mode == LegMode::Force {
            self.force_leg_motions(state, legs);
            *poses_valid = true;
            return;
        }
        let (time, distance, lengths) = (state.time, state.distance, &state.cylinders);
        let p = &self.parameters;
        let geometry = &p.leg_geometry;
        let (tau, clock_rate) = self.schedule_clock(time, distance, speed);
        let v = p.leg_schedule_speed;
        // The schedule's velocities are piecewise constant in τ: only the clock rate moves.
        let tau = tau.value();
        let drop_command = clock_rate * schedule_velocity(Channel::Drop, tau, v);
        let lift_commands = [
            clock_rate * schedule_velocity(Channel::FrontLift, tau, v),
            clock_rate * schedule_velocity(Channel::RearLift, tau, v),
        ];
        let reuse = *poses_valid;
        let zero = T::zero();
        let at_rest = Cylinders {
            lift: zero,
            drop: zero,
        };
        for (leg, (motion, state_lengths)) in legs.iter_mut().zip(lengths).enumerate() {
            if p.leg_mode == LegMode::TerrainFollowing {
                T::terrain_following(self, leg, distance, speed, motion, reuse);
                continue;
            }
            let current = match p.leg_mode {
                LegMode::Locked => Cylinders {
                    lift: constant(p.neutral_lift_length),
                    drop: constant(p.neutral_drop_length),
                },
                _ => *state_lengths,
            };
            if !(reuse && motion.lengths == current) {
                (motion.pose, motion.jacobian) = T::leg_pose(self, current);
            }
            let jacobian = &motion.jacobian;
            let lift_command = lift_commands.get(leg / 2).copied().unwrap_or(zero);
            let command = match p.leg_mode {
                // (Force mode does not come here: `force_leg_motions`.)
                LegMode::Locked | LegMode::TerrainFollowing | LegMode::Force => at_rest,
                LegMode::External => inputs
                    .cylinder_velocities
                    .get(leg)
                    .copied()
                    .unwrap_or(at_rest),
                LegMode::ScheduleCylinder => Cylinders {
                    lift: lift_command,
                    drop: drop_command,
                },
                // 200 mm/s is the wheel centre's vertical speed: L̇ = v/(∂Y/∂L) (§7.4 b); no
                // division while the schedule rests.
                LegMode::ScheduleWheel => Cylinders {
                    lift: if lift_command.is_exact_zero() {
                        zero
                    } else {
                        lift_command / jacobian.wheel_per_lift.y
                    },
                    drop: if drop_command.is_exact_zero() {
                        zero
                    } else {
                        drop_command / jacobian.wheel_per_drop.y
                    },
                },
            };
            // A cylinder on its stop and pushing into it is flagged; it is held (L̇ = 0) only
            // beyond the stop, so that a stage landing exactly on the stop keeps its rate (the
            // step's result is clamped to the stroke afterwards).
            let pushing = |length: T, rate: T, stroke: &crate::model::leg::Stroke| {
                (length >= stroke.max && rate > 0.0) || (length <= stroke.min && rate < 0.0)
            };
            let beyond = |length: T, rate: T, stroke: &crate::model::leg::Stroke| {
                (length > stroke.max + STOP_TOLERANCE && rate > 0.0)
                    || (length < stroke.min - STOP_TOLERANCE && rate < 0.0)
            };
            let (lift_stroke, drop_stroke) = (&geometry.lift_stroke, &geometry.drop_stroke);
            motion.lengths = current;
            motion.rates = Cylinders {
                lift: if beyond(current.lift, command.lift, lift_stroke) {
                    zero
                } else {
                    command.lift
                },
                drop: if beyond(current.drop, command.drop, drop_stroke) {
                    zero
                } else {
                    command.drop
                },
            };
            motion.pushing_stop = (
                pushing(current.lift, command.lift, lift_stroke),
                pushing(current.drop, command.drop, drop_stroke),
            );
        }
        *poses_valid = true;
    }

    /// The legs at one instant, from scratch (see [`Chassis::update_leg_motions`]).
    #[cfg(test)]
    pub(crate) fn leg_motions(
        &self,
        time: f64,
        distance: f64,
        speed: f64,
        lengths: &[Cylinders; LEG_COUNT],
        inputs: &ChassisInputs,
    ) -> [LegMotion; LEG_COUNT] {
        let state = Configuration {
            time,
            joint_position: nalgebra::Vector3::zeros(),
            rear_orientation: nalgebra::UnitQuaternion::identity(),
            joint_yaw: 0.0,
            joint_pitch: 0.0,
            joint_roll: 0.0,
            rear_angular_velocity: nalgebra::Vector3::zeros(),
            joint_velocity: nalgebra::Vector3::zeros(),
            joint_pitch_rate: 0.0,
            joint_roll_rate: 0.0,
            cylinders: *lengths,
            distance,
            wheel_spins: Default::default(),
            leg_coordinates: Default::default(),
        };
        let mut legs = [self.neutral_leg_motion(); LEG_COUNT];
        let mut valid = false;
        self.update_leg_motions(&state, speed, inputs, &mut legs, &mut valid);
        legs
    }

    /// A leg at rest in the neutral pose.
    pub(crate) fn neutral_leg_motion(&self) -> LegMotion {
        LegMotion {
            lengths: Cylinders {
                lift: self.parameters.neutral_lift_length,
                drop: self.parameters.neutral_drop_length,
            },
            rates: Cylinders::default(),
            pose: self.neutral_pose,
            jacobian: self.neutral_jacobian,
            pushing_stop: (false, false),
        }
    }

    /// Pose and Jacobian for cylinder lengths (cached at the neutral lengths).
    pub(crate) fn leg_pose(&self, lengths: Cylinders) -> (LegPose, LegJacobian) {
        let p = &self.parameters;
        if lengths.lift == p.neutral_lift_length && lengths.drop == p.neutral_drop_length {
            return (self.neutral_pose, self.neutral_jacobian);
        }
        self.leg_kinematics
            .pose_and_jacobian(lengths.lift, lengths.drop)
    }

    /// The side (world y of its track) of terrain-following leg `leg`, the design x of the same
    /// side's front wheel and of the leg's own wheel (§7.4 c's preview).
    #[inline(always)]
    pub(crate) fn terrain_following_wheels(&self, leg: usize) -> (f64, f64, f64) {
        let half_track = self.parameters.half_track;
        let side = if leg.is_multiple_of(2) {
            half_track
        } else {
            -half_track
        };
        let design = |wheel: usize| self.design_wheel_x.get(wheel).copied().unwrap_or(0.0);
        (side, design(leg % 2), design(leg + 2))
    }

    /// MODEL.md §7.4 c: the leg's wheel follows the rigid-disk envelope of the obstacle relative
    /// to the same side's front wheel, previewed on the design pose translated by s.
    // Not inlined: its geometry constants would otherwise be hoisted into every mode's loop.
    #[inline(never)]
    pub(crate) fn terrain_following(
        &self,
        leg: usize,
        distance: f64,
        speed: f64,
        motion: &mut LegMotion,
        reuse: bool,
    ) {
        let p = &self.parameters;
        let geometry = &p.leg_geometry;
        let radius = p.tyre.radius;
        let (side, front_design_x, leg_design_x) = self.terrain_following_wheels(leg);
        let front_x = front_design_x + distance;
        let leg_x = leg_design_x + distance;
        let (front_z, front_slope) = self.terrain.wheel_centre_envelope(front_x, side, radius);
        let (leg_z, leg_slope) = self.terrain.wheel_centre_envelope(leg_x, side, radius);
        let neutral_lift = p.neutral_lift_length;
        let neutral_drop = p.neutral_drop_length;
        let neutral = &self.neutral_pose;
        // +Y is down in the leg frame: a higher front wheel puts this wheel further down.
        let target_y = neutral.wheel.y + (front_z - leg_z);
        let target_y_rate = (front_slope - leg_slope) * speed;
        let phi = geometry.phi_for_wheel_y(target_y);
        let phi_rate = target_y_rate / (geometry.leg_cf * phi.cos());
        let mut computed = false;
        let (lengths, beyond) = if phi >= neutral.phi {
            let drop = geometry.drop_length_for_phi(neutral_lift, phi);
            let clamped = geometry.drop_stroke.clamp(drop);
            (
                Cylinders {
                    lift: neutral_lift,
                    drop: clamped,
                },
                (false, clamped != drop),
            )
        } else {
            let lift = geometry.lift_length_for_phi(neutral_drop, phi);
            let lengths = Cylinders {
                lift,
                drop: neutral_drop,
            };
            if !(reuse && motion.lengths == lengths) {
                (motion.pose, motion.jacobian) = self.leg_pose(lengths);
                motion.lengths = lengths;
                computed = true;
            }
            let reached = motion.pose.phi;
            (lengths, ((reached - phi).abs() > 1e-9, false))
        };
        if !((reuse || computed) && motion.lengths == lengths) {
            (motion.pose, motion.jacobian) = self.leg_pose(lengths);
        }
        let jacobian = &motion.jacobian;
        let rates = if phi >= neutral.phi {
            Cylinders {
                lift: 0.0,
                drop: if beyond.1 {
                    0.0
                } else {
                    phi_rate / jacobian.dphi_ddrop
                },
            }
        } else {
            Cylinders {
                lift: if beyond.0 {
                    0.0
                } else {
                    phi_rate / jacobian.dphi_dlift
                },
                drop: 0.0,
            }
        };
        motion.lengths = lengths;
        motion.rates = rates;
        motion.pushing_stop = beyond;
    }

    /// Clamps integrated cylinder lengths to their strokes and flags the ones on a stop (force
    /// mode: takes the lengths of the leg coordinates and flags the engaged end stops).
    pub(crate) fn settle_cylinders(
        &self,
        lengths: &mut [Cylinders; LEG_COUNT],
        motions: &[LegMotion; LEG_COUNT],
    ) -> StopFlags {
        let geometry = &self.parameters.leg_geometry;
        let mut flags = StopFlags::default();
        for (leg, (cylinders, motion)) in lengths.iter_mut().zip(motions).enumerate() {
            if self.parameters.leg_mode == LegMode::Force {
                // The lengths follow the leg coordinates; past a stroke end an end-stop spring
                // acts (no clamp), and the flag says it is engaged.
                *cylinders = motion.lengths;
            } else {
                if self.parameters.leg_mode == LegMode::TerrainFollowing
                    || self.parameters.leg_mode == LegMode::Locked
                {
                    *cylinders = motion.lengths;
                }
                cylinders.lift = geometry.lift_stroke.clamp(cylinders.lift);
                cylinders.drop = geometry.drop_stroke.clamp(cylinders.drop);
            }
            if let Some(flag) = flags.lift.get_mut(leg) {
                *flag = motion.pushing_stop.0;
            }
            if let Some(flag) = flags.drop.get_mut(leg) {
                *flag = motion.pushing_stop.1;
            }
        }
        flags
    }
}

#[cfg(test)]
mod tests {
    use super::super::parameters::ChassisParameters;
    use super::*;

    fn chassis(mode: LegMode, clock: LegClock) -> Chassis {
        let parameters = ChassisParameters {
            leg_mode: mode,
            leg_clock: clock,
            ..ChassisParameters::default()
        };
        Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Integrates the leg cylinders alone with RK4 on the time clock (steps aligned with the
    /// schedule's segment boundaries) and samples them at `times`.
    fn integrate(chassis: &Chassis, times: &[f64]) -> Vec<[Cylinders; LEG_COUNT]> {
        let inputs = ChassisInputs::default();
        let neutral = Cylinders {
            lift: 0.25,
            drop: 0.38,
        };
        let mut lengths = [neutral; LEG_COUNT];
        let step = 1e-3;
        let mut count: u32 = 0;
        let mut samples = Vec::new();
        for &target in times {
            while f64::from(count) * step < target - 1e-9 {
                let time = f64::from(count) * step;
                let rate = |t: f64, l: &[Cylinders; LEG_COUNT]| {
                    chassis
                        .leg_motions(t, 0.0, 0.0, l, &inputs)
                        .map(|m| m.rates)
                };
                let add = |l: &[Cylinders; LEG_COUNT], k: &[Cylinders; LEG_COUNT], h: f64| {
                    std::array::from_fn(|i| Cylinders {
                        lift: l[i].lift + h * k[i].lift,
                        drop: l[i].drop + h * k[i].drop,
                    })
                };
                let k1 = rate(time + 0.5 * step * 1e-6, &lengths);
                let k2 = rate(time + 0.5 * step, &add(&lengths, &k1, 0.5 * step));
                let k3 = rate(time + 0.5 * step, &add(&lengths, &k2, 0.5 * step));
                let k4 = rate(time + step * (1.0 - 1e-6), &add(&lengths, &k3, step));
                let next: [Cylinders; LEG_COUNT] = std::array::from_fn(|i| Cylinders {
                    lift: lengths[i].lift
                        + step / 6.0
                            * (k1[i].lift + 2.0 * k2[i].lift + 2.0 * k3[i].lift + k4[i].lift),
                    drop: lengths[i].drop
                        + step / 6.0
                            * (k1[i].drop + 2.0 * k2[i].drop + 2.0 * k3[i].drop + k4[i].drop),
                });
                let motions = chassis.leg_motions(time + step, 0.0, 0.0, &next, &inputs);
                lengths = next;
                chassis.settle_cylinders(&mut lengths, &motions);
                count += 1;
            }
            samples.push(lengths);
        }
        samples
    }

    #[test]
    fn cylinder_reading_matches_model_md_10_5() {
        let chassis = chassis(LegMode::ScheduleCylinder, LegClock::Time);
        // (t, L2 all legs, L1 front pair, L1 rear pair) in mm.
        let table = [
            (3.80, 380.0, 250.0, 250.0),
            (4.05, 430.0, 250.0, 250.0),
            (4.30, 480.0, 250.0, 250.0),
            (4.80, 480.0, 250.0, 250.0),
            (5.05, 430.0, 250.0, 250.0),
            (5.30, 380.0, 250.0, 250.0),
            (6.90, 380.0, 190.0, 250.0),
            (7.10, 380.0, 150.0, 250.0),
            (7.70, 380.0, 150.0, 250.0),
            (8.00, 380.0, 210.0, 250.0),
            (8.20, 380.0, 250.0, 250.0),
            (10.90, 380.0, 250.0, 210.0),
            (11.20, 380.0, 250.0, 150.0),
            (12.40, 380.0, 250.0, 250.0),
        ];
        let times: Vec<f64> = table.iter().map(|row| row.0).collect();
        let samples = integrate(&chassis, &times);
        for (row, lengths) in table.iter().zip(&samples) {
            for (leg, cylinders) in lengths.iter().enumerate() {
                let lift = if leg < 2 { row.2 } else { row.3 };
                assert!(
                    (cylinders.drop * 1000.0 - row.1).abs() < 1e-6,
                    "t {}: {cylinders:?}",
                    row.0
                );
                assert!(
                    (cylinders.lift * 1000.0 - lift).abs() < 1e-6,
                    "t {}: {cylinders:?}",
                    row.0
                );
            }
        }
    }

    #[test]
    fn wheel_reading_matches_model_md_10_5() {
        let chassis = chassis(LegMode::ScheduleWheel, LegClock::Time);
        let samples = integrate(&chassis, &[4.5, 5.3, 7.5, 8.3, 11.5, 12.4]);
        let geometry = crate::model::leg::LegGeometry::default();
        let mm = |v: f64| v * 1000.0;
        let [held_drop, back_drop, held_front, back_front, held_rear, back_rear] = &samples[..]
        else {
            panic!("six samples");
        };
        for leg in 0..LEG_COUNT {
            assert!(
                (mm(held_drop[leg].drop) - 434.122).abs() < 1.5e-3,
                "{:?}",
                held_drop[leg]
            );
            assert!((mm(back_drop[leg].drop) - 380.0).abs() < 1e-3);
        }
        let wheel = geometry.pose(held_drop[0].lift, held_drop[0].drop).wheel;
        assert!((mm(wheel.x) - 667.38).abs() < 5e-3 && (mm(wheel.y) - 457.68).abs() < 5e-3);
        for leg in 0..2 {
            assert!(
                (mm(held_front[leg].lift) - 193.853).abs() < 1.5e-3,
                "{:?}",
                held_front[leg]
            );
            assert!(
                (mm(back_front[leg].lift) - 250.0).abs() < 1e-3,
                "{:?}",
                back_front[leg]
            );
            assert!((mm(held_front[leg + 2].lift) - 250.0).abs() < 1e-9);
        }
        for leg in 2..4 {
            assert!((mm(held_rear[leg].lift) - 193.853).abs() < 1.5e-3);
            assert!((mm(back_rear[leg].lift) - 250.0).abs() < 1e-3);
        }
        // The wheel moved up exactly 120 mm.
        let lifted = geometry.pose(held_front[0].lift, held_front[0].drop).wheel;
        assert!((mm(lifted.y) - 237.68).abs() < 5e-3);
    }

    #[test]
    fn distance_clock_reads_3_8_s_at_first_contact() {
        let chassis = chassis(LegMode::ScheduleWheel, LegClock::Distance);
        // P placement: obstacle.x = 0.42·3.8 + 0.0478 → τ = s/0.42.
        let (tau, rate) = chassis.schedule_clock(0.0, 1.0, 0.84);
        assert!((tau - 1.0 / 0.42).abs() < 1e-4, "{tau}");
        assert!((rate - 2.0).abs() < 1e-12);
        let s_c = chassis.first_contact_distance();
        assert!((chassis.schedule_clock(99.0, s_c, 0.0).0 - 3.8).abs() < 1e-12);
    }

    #[test]
    fn schedule_boundaries_are_found_in_order() {
        // Drop starts at 3.8, ends at 4.3: from 3.7 to 4.7 the first is at 10 %.
        let first = first_schedule_boundary(3.7, 4.7, 0.0).unwrap_or(f64::NAN);
        assert!((first - 0.1).abs() < 1e-12, "{first}");
        let second = first_schedule_boundary(3.7, 4.7, 0.2).unwrap_or(f64::NAN);
        assert!((second - 0.6).abs() < 1e-12, "{second}");
        assert_eq!(first_schedule_boundary(5.4, 6.5, 0.0), None);
        // A segment's end counts at the end of the interval (segments are (t0, t1]).
        assert_eq!(first_schedule_boundary(8.0, 8.3, 0.0), Some(1.0));
        assert_eq!(first_schedule_boundary(4.0, 4.0, 0.0), None);
    }

    #[test]
    fn schedule_velocity_segments() {
        assert_eq!(schedule_velocity(Channel::Drop, 3.8, 0.2), 0.0);
        assert_eq!(schedule_velocity(Channel::Drop, 3.81, 0.2), 0.2);
        assert_eq!(schedule_velocity(Channel::Drop, 5.0, 0.2), -0.2);
        assert_eq!(schedule_velocity(Channel::FrontLift, 7.0, 0.2), -0.2);
        assert_eq!(schedule_velocity(Channel::RearLift, 12.0, 0.2), 0.2);
        assert_eq!(schedule_velocity(Channel::RearLift, 12.41, 0.2), 0.0);
    }
}
