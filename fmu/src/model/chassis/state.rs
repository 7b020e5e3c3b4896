//! The chassis state (generalized coordinates and velocities, leg cylinders, clocks) and inputs.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::continuation::Straddle;
use super::dynamics::Evaluation;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use crate::model::comfort::VibrationMeter;
use crate::model::scalar::Real;

/// Lengths (m) or rates (m/s) of one leg's two cylinders.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Cylinders<T: Real = f64> {
    /// Lifting cylinder 3, O–E (L1).
    pub lift: T,
    /// Dropping cylinder 6, B–A (L2).
    pub drop: T,
}

/// The degrees of freedom of one force-driven leg (`legs.mode` = force, MODEL.md §4.4): the
/// rotary structure BDE's angle θ1 = ∠ODE about D and the leg's polar angle φ of C→F about C
/// (leg frame, rad), and their rates relative to the rear frame (rad/s). Constant (and unused)
/// in the other leg modes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LegCoordinates<T: Real = f64> {
    pub theta1: T,
    pub phi: T,
    pub theta1_rate: T,
    pub phi_rate: T,
}

/// Which cylinders sit on a stroke stop, per leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StopFlags {
    pub lift: [bool; LEG_COUNT],
    pub drop: [bool; LEG_COUNT],
}

impl StopFlags {
    /// Whether any flag is set.
    pub fn any(&self) -> bool {
        self.lift.iter().chain(&self.drop).any(|&flag| flag)
    }
}

/// The chassis state: the configuration the model is evaluated at, and the integrator's
/// bookkeeping (stops, proposed sub-step, the cached derivative).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChassisState {
    /// Generalized coordinates and velocities, the prescribed yaw, the cylinders, the clocks.
    pub configuration: Configuration,
    /// Cylinders on a stroke stop at the end of the last step.
    pub stops: StopFlags,
    /// The sub-step the step-size control proposes next (s; 0 before the first step).
    #[serde(default)]
    pub(crate) suggested_step: f64,
    /// The whole-body vibration meter (ISO 2631-1), fed at every accepted sub-step: filter
    /// states and running measures. It reads the dynamics and never acts on them.
    pub(crate) comfort: VibrationMeter,
    /// The derivative at this state, computed at the end of the last step and reused as the next
    /// step's first stage when nothing changed (never serialized; checked before use).
    #[serde(skip)]
    pub(crate) cache: Option<DerivativeCache>,
    /// The sub-step that straddles this state's time when the last step was served from its
    /// dense output (`continuation`): the integrator is at its end. Serialized, so that a state
    /// round trip goes on exactly as the run it came from.
    #[serde(default)]
    pub(crate) straddle: Option<Straddle>,
    /// What the last step was integrated with: the next step goes on along the integrator's own
    /// sub-steps only when it is the same.
    #[serde(default)]
    pub(crate) last_drive: Option<StepDrive>,
}

/// The inputs and the yaw rate a step was integrated with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct StepDrive {
    pub yaw_rate: f64,
    pub inputs: ChassisInputs,
}

/// A state derivative, the evaluation it came from, and everything they depend on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DerivativeCache {
    /// The configuration (time and yaw included) this cache belongs to.
    pub configuration: Configuration,
    pub yaw_rate: f64,
    pub inputs: ChassisInputs,
    pub derivative: Packed,
    /// The model evaluated at this state: reused for the outputs, and its leg poses for the
    /// next step.
    pub evaluation: Evaluation,
}

impl DerivativeCache {
    /// A cache that matches nothing yet (its yaw rate is NaN), around a blank evaluation; the
    /// configuration and inputs are placeholders until the first step that succeeds.
    pub fn unset(chassis: &Chassis, configuration: &Configuration, inputs: &ChassisInputs) -> Self {
        Self {
            configuration: *configuration,
            yaw_rate: f64::NAN,
            inputs: *inputs,
            derivative: [0.0; PACKED],
            evaluation: Evaluation::blank(chassis),
        }
    }

    /// Whether this cache belongs to `state` evaluated with `yaw_rate` and `inputs`.
    pub fn matches(&self, state: &ChassisState, yaw_rate: f64, inputs: &ChassisInputs) -> bool {
        // The configuration first: at a served point it differs in its first field, the time,
        // where the inputs (≈ 130 instructions to compare) usually do not.
        self.configuration == state.configuration
            && self.yaw_rate == yaw_rate
            && self.inputs == *inputs
    }
}

/// Generalized coordinates q (base pose, passive joint angles), velocities ν, the prescribed yaw
/// joint, the leg cylinders and the clocks: everything the model is evaluated at (each
/// Runge–Kutta stage builds one).
///
/// ν = (ω_R, v_J, θ̇_pitch, θ̇_roll): the rear frame's angular velocity and the velocity of J, both
/// in rear-frame coordinates (Featherstone's body-fixed spatial velocity of the floating base).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Configuration<T: Real = f64> {
    /// Time since the start (s): the paper clock.
    pub time: f64,
    /// World position of the articulation joint J (m).
    pub joint_position: Vector3<T>,
    /// Orientation of the rear frame (rear-frame → world).
    pub rear_orientation: UnitQuaternion<T>,
    /// Prescribed steering (yaw) joint angle (rad).
    pub joint_yaw: T,
    /// Passive pitch joint angle (rad; positive = front frame nose down relative to the rear).
    pub joint_pitch: T,
    /// Passive roll joint angle (rad; positive = front frame left side up).
    pub joint_roll: T,
    /// ω_R, rear-frame coordinates (rad/s).
    pub rear_angular_velocity: Vector3<T>,
    /// v_J, rear-frame coordinates (m/s).
    pub joint_velocity: Vector3<T>,
    pub joint_pitch_rate: T,
    pub joint_roll_rate: T,
    /// Cylinder lengths per leg (m).
    pub cylinders: [Cylinders<T>; LEG_COUNT],
    /// Distance s travelled by J along the rear frame's heading since t = 0 (m).
    pub distance: T,
    /// Spin rate of each wheel about its axle (the carrier's y axis), absolute (rad/s, + rolls
    /// forward): the degrees of freedom of `drive.mode` = torque, constant (and unused) in the
    /// other drive modes.
    #[serde(default)]
    pub wheel_spins: [T; WHEEL_COUNT],
    /// The force-driven legs' degrees of freedom (`legs.mode` = force): a separate block of
    /// the state, packed after the wheel spins.
    #[serde(default)]
    pub leg_coordinates: [LegCoordinates<T>; LEG_COUNT],
}

impl<T: Real> Configuration<T> {
    /// The integrated part as one vector (quaternion as w, i, j, k), in the scalar `T` (for
    /// `Dual64`: the start's states with their derivative in the inputs, `equilibrium/tangent.rs`).
    pub(crate) fn pack(&self) -> [T; PACKED] {
        let w = &self.rear_angular_velocity;
        let v = &self.joint_velocity;
        assemble(
            &self.joint_position,
            self.rear_orientation.as_ref(),
            [self.joint_pitch, self.joint_roll],
            [
                w.x,
                w.y,
                w.z,
                v.x,
                v.y,
                v.z,
                self.joint_pitch_rate,
                self.joint_roll_rate,
            ],
            &self.cylinders,
            self.distance,
            &self.wheel_spins,
            &self.leg_coordinates,
        )
    }
}

impl Configuration {
    /// The configuration with the integrated part `y` (the quaternion is normalized).
    pub(crate) fn from_packed(y: &Packed, time: f64, joint_yaw: f64) -> Self {
        Self::from_packed_with(y, time, joint_yaw, UnitQuaternion::from_quaternion)
    }
}

impl<T: Real> Configuration<T> {
    /// The configuration with the integrated part `y`, in the scalar `T`, its quaternion put on
    /// the unit sphere by `normalize` (nalgebra's for `f64`; the dual evaluation divides by the
    /// norm itself, `Configuration::from_ode_states_of`). The one reading of the packed layout
    /// that [`assemble`] writes.
    pub(crate) fn from_packed_with(
        y: &[T; PACKED],
        time: f64,
        joint_yaw: T,
        normalize: impl FnOnce(Quaternion<T>) -> UnitQuaternion<T>,
    ) -> Self {
        let (head, legs) = y.split_at(BASE_PACKED + WHEEL_COUNT);
        let leg_coordinates = std::array::from_fn(|leg| {
            let at = |offset: usize| {
                legs.get(LEG_STRIDE * leg + offset)
                    .copied()
                    .unwrap_or(T::zero())
            };
            LegCoordinates {
                theta1: at(0),
                phi: at(1),
                theta1_rate: at(2),
                phi_rate: at(3),
            }
        });
        let head: [T; BASE_PACKED + WHEEL_COUNT] = head
            .try_into()
            .unwrap_or([T::zero(); BASE_PACKED + WHEEL_COUNT]);
        let [px, py, pz, qw, qi, qj, qk, pitch, roll, wx, wy, wz, vx, vy, vz, pitch_rate, roll_rate, l1, d1, l2, d2, l3, d3, l4, d4, distance, s1, s2, s3, s4, s5, s6] =
            head;
        let cylinder = |lift, drop| Cylinders { lift, drop };
        Self {
            time,
            joint_position: Vector3::new(px, py, pz),
            rear_orientation: normalize(Quaternion::new(qw, qi, qj, qk)),
            joint_yaw,
            joint_pitch: pitch,
            joint_roll: roll,
            rear_angular_velocity: Vector3::new(wx, wy, wz),
            joint_velocity: Vector3::new(vx, vy, vz),
            joint_pitch_rate: pitch_rate,
            joint_roll_rate: roll_rate,
            cylinders: [
                cylinder(l1, d1),
                cylinder(l2, d2),
                cylinder(l3, d3),
                cylinder(l4, d4),
            ],
            distance,
            wheel_spins: [s1, s2, s3, s4, s5, s6],
            leg_coordinates,
        }
    }
}

impl Configuration {
    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.pack().iter().all(|v| v.is_finite())
            && self.time.is_finite()
            && self.joint_yaw.is_finite()
    }
}

/// Inputs held constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ChassisInputs<T: Real = f64> {
    /// Imposed circumferential wheel speed ω·r of all six wheels (m/s).
    pub drive_speed: T,
    /// Target steering (yaw joint) angle (rad).
    pub steering_angle: T,
    /// Cylinder velocities per leg (m/s), used in `LegMode::External`.
    pub cylinder_velocities: [Cylinders<T>; LEG_COUNT],
    /// Force on the rear frame at the crane mount (world axes, N).
    #[serde(default)]
    pub crane_force: Vector3<T>,
    /// Torque on the rear frame from the crane (world axes, N·m).
    #[serde(default)]
    pub crane_torque: Vector3<T>,
    /// Drive torque on each wheel about its axle (N·m, + drives forward), reacting on its
    /// carrier frame; used in `drive.mode` = torque.
    #[serde(default)]
    pub drive_torques: [T; WHEEL_COUNT],
    /// Forces the cylinders apply per leg (N, push > 0), used in `legs.mode` = force.
    #[serde(default)]
    pub cylinder_forces: [Cylinders<T>; LEG_COUNT],
}

impl ChassisInputs {
    /// The default scenario's inputs: 0.42 m/s, straight ahead.
    pub fn driving(drive_speed: f64) -> Self {
        Self {
            drive_speed,
            ..Self::default()
        }
    }
}

/// Length of the integrated vector: r_J 3, quaternion 4, pitch, roll, ν 8, cylinders 8, s, then
/// the six wheel spins of `drive.mode` = torque, then the force-driven legs' (θ1, φ, θ̇1, φ̇)
/// leg by leg (`legs.mode` = force).
pub(crate) const PACKED: usize = BASE_PACKED + WHEEL_COUNT + LEG_PACKED;
/// The force-driven legs' block at the end of the packed vector: (θ1, φ, θ̇1, φ̇) per leg.
pub(crate) const LEG_STRIDE: usize = 4;
pub(crate) const LEG_PACKED: usize = LEG_STRIDE * LEG_COUNT;
/// The components integrated in every mode; the wheel spins follow them (the error norm counts
/// them only in `drive.mode` = torque, where they move).
pub(crate) const BASE_PACKED: usize = 26;
pub(crate) type Packed = [f64; PACKED];

/// Serde for a [`Packed`] vector (serde's arrays stop at 32): a sequence of its numbers. A
/// sequence without the force-driven legs' block (the layout before it) reads with that block
/// zero, which no other leg mode reads.
pub(crate) mod packed_serde {
    use super::{Packed, LEG_PACKED, PACKED};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(packed: &Packed, serializer: S) -> Result<S::Ok, S::Error> {
        packed.as_slice().serialize(serializer)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Packed, D::Error> {
        let values = Vec::<f64>::deserialize(deserializer)?;
        let mut packed = [0.0; PACKED];
        if values.len() != PACKED && values.len() != PACKED - LEG_PACKED {
            return Err(serde::de::Error::invalid_length(
                values.len(),
                &"the packed state's length",
            ));
        }
        for (slot, value) in packed.iter_mut().zip(values) {
            *slot = value;
        }
        Ok(packed)
    }
}

/// Lays out the integrated quantities (or their rates) in the packed order.
#[allow(clippy::too_many_arguments)]
pub(crate) fn assemble<T: Real>(
    position: &Vector3<T>,
    quaternion: &Quaternion<T>,
    joint_angles: [T; 2],
    velocities: [T; 8],
    cylinders: &[Cylinders<T>; LEG_COUNT],
    distance: T,
    spins: &[T; WHEEL_COUNT],
    legs: &[LegCoordinates<T>; LEG_COUNT],
) -> [T; PACKED] {
    let [pitch, roll] = joint_angles;
    let [w0, w1, w2, v0, v1, v2, pitch_rate, roll_rate] = velocities;
    let [c1, c2, c3, c4] = cylinders;
    let [s1, s2, s3, s4, s5, s6] = *spins;
    let [g1, g2, g3, g4] = legs;
    [
        position.x,
        position.y,
        position.z,
        // (w, i, j, k); `coords` stores them as (i, j, k, w).
        quaternion.coords.w,
        quaternion.coords.x,
        quaternion.coords.y,
        quaternion.coords.z,
        pitch,
        roll,
        w0,
        w1,
        w2,
        v0,
        v1,
        v2,
        pitch_rate,
        roll_rate,
        c1.lift,
        c1.drop,
        c2.lift,
        c2.drop,
        c3.lift,
        c3.drop,
        c4.lift,
        c4.drop,
        distance,
        s1,
        s2,
        s3,
        s4,
        s5,
        s6,
        g1.theta1,
        g1.phi,
        g1.theta1_rate,
        g1.phi_rate,
        g2.theta1,
        g2.phi,
        g2.theta1_rate,
        g2.phi_rate,
        g3.theta1,
        g3.phi,
        g3.theta1_rate,
        g3.phi_rate,
        g4.theta1,
        g4.phi,
        g4.theta1_rate,
        g4.phi_rate,
    ]
}

impl ChassisState {
    /// A state at `configuration`, off every stop, before the first step.
    pub fn at(configuration: Configuration) -> Self {
        Self {
            configuration,
            stops: StopFlags::default(),
            suggested_step: 0.0,
            comfort: VibrationMeter::new(),
            cache: None,
            straddle: None,
            last_drive: None,
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.configuration.is_finite()
    }

    /// The whole-body vibration meter.
    pub fn comfort(&self) -> &VibrationMeter {
        &self.comfort
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_round_trips() {
        // Every number distinct, so that two fields swapped in pack or from_packed show.
        let state = Configuration {
            time: 1.5,
            joint_position: Vector3::new(1.0, 2.0, 3.0),
            rear_orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
            joint_yaw: 0.05,
            joint_pitch: 0.21,
            joint_roll: -0.11,
            rear_angular_velocity: Vector3::new(0.12, 0.22, 0.32),
            joint_velocity: Vector3::new(0.4, 0.5, 0.6),
            joint_pitch_rate: 0.7,
            joint_roll_rate: 0.8,
            cylinders: [
                Cylinders {
                    lift: 0.25,
                    drop: 0.38,
                },
                Cylinders {
                    lift: 0.2,
                    drop: 0.41,
                },
                Cylinders {
                    lift: 0.18,
                    drop: 0.33,
                },
                Cylinders {
                    lift: 0.16,
                    drop: 0.47,
                },
            ],
            distance: 4.2,
            wheel_spins: [2.1, 2.2, 2.3, 2.4, 2.5, 2.6],
            leg_coordinates: std::array::from_fn(|leg| LegCoordinates {
                theta1: 1.1 + 0.01 * leg as f64,
                phi: 1.3 + 0.01 * leg as f64,
                theta1_rate: -0.9 - 0.01 * leg as f64,
                phi_rate: 3.1 + 0.01 * leg as f64,
            }),
        };
        let packed = state.pack();
        let back = Configuration::from_packed(&packed, state.time, state.joint_yaw);
        // Every field: the quaternion is renormalized, hence the angle, the rest is copied.
        assert_eq!(back.time, state.time);
        assert_eq!(back.joint_position, state.joint_position);
        assert!(back.rear_orientation.angle_to(&state.rear_orientation) < 1e-12);
        assert_eq!(back.joint_yaw, state.joint_yaw);
        assert_eq!(back.joint_pitch, state.joint_pitch);
        assert_eq!(back.joint_roll, state.joint_roll);
        assert_eq!(back.rear_angular_velocity, state.rear_angular_velocity);
        assert_eq!(back.joint_velocity, state.joint_velocity);
        assert_eq!(back.joint_pitch_rate, state.joint_pitch_rate);
        assert_eq!(back.joint_roll_rate, state.joint_roll_rate);
        assert_eq!(back.cylinders, state.cylinders);
        assert_eq!(back.distance, state.distance);
        assert_eq!(back.wheel_spins, state.wheel_spins);
        assert_eq!(back.leg_coordinates, state.leg_coordinates);
        // And the whole packed vector, component by component.
        let repacked = back.pack();
        for (index, (a, b)) in packed.iter().zip(repacked.iter()).enumerate() {
            assert!((a - b).abs() < 1e-15, "component {index}: {a} vs {b}");
        }
        let distinct = packed.iter().enumerate().all(|(i, a)| {
            packed
                .iter()
                .enumerate()
                .all(|(j, b)| i == j || (a - b).abs() > 1e-3)
        });
        assert!(distinct, "the packed components must differ: {packed:?}");
    }
}
