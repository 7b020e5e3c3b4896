//! Forward kinematics of the two-body tree: rear frame (floating base) → yaw (prescribed) →
//! pitch → roll → front frame, all three joint axes through J; and the six wheel centres.
//!
//! Every body frame has its origin at J, so the joint transforms are pure rotations and the
//! spatial velocities of both bodies refer to the same point.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::legs::LegMotion;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::state::Configuration;
use crate::model::scalar::Spatial;
use crate::model::spatial::{constant3, Motion};

/// Poses and velocities of the two frames.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Frames<T: Spatial = f64> {
    /// Rear-frame → world.
    pub rear_rotation: Matrix3<T>,
    /// Front-frame → rear-frame: Rz(yaw)·Ry(pitch)·Rx(roll).
    pub joint_rotation: Matrix3<T>,
    /// Front-frame → world.
    pub front_rotation: Matrix3<T>,
    /// Spatial velocity of the rear frame, rear coordinates.
    pub rear_velocity: Motion<T>,
    /// Spatial velocity of the front frame, front coordinates.
    pub front_velocity: Motion<T>,
    /// Spatial acceleration of the front frame when ν̇ = 0 (velocity-product terms and the
    /// prescribed yaw rate), front coordinates.
    pub front_bias_acceleration: Motion<T>,
    /// The pitch joint's axis in front coordinates (the roll axis is x).
    pub pitch_axis: Vector3<T>,
}

/// Which frame carries a wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Carrier {
    #[default]
    Front,
    Rear,
}

/// Position and velocity of one wheel centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Wheel<T: Spatial = f64> {
    pub carrier: Carrier,
    /// World position of the wheel centre.
    pub centre: Vector3<T>,
    /// World velocity of the wheel centre.
    pub velocity: Vector3<T>,
    /// Horizontal unit heading of the wheel plane (the carrier's x axis projected).
    pub heading: Vector2<T>,
    /// The wheel's axle (the carrier's y axis, world): the normal of the wheel plane, for the
    /// 3-D contact on sloped or rough ground (issue 13).
    pub axle: Vector3<T>,
}

/// Horizontal unit projection of a world direction ((1, 0) when vertical).
pub(crate) fn horizontal_heading<T: Spatial>(direction: &Vector3<T>) -> Vector2<T> {
    let planar = Vector2::new(direction.x, direction.y);
    let norm = T::norm2(&planar);
    if norm > 1e-12 {
        planar / norm
    } else {
        Vector2::new(T::one(), T::zero())
    }
}

/// A rotation about one coordinate axis, by its sine and cosine.
#[derive(Clone, Copy)]
struct AxisRotation<T: Spatial> {
    axis: usize,
    sin: T,
    cos: T,
}

impl<T: Spatial> AxisRotation<T> {
    /// Axis 0 = x, 1 = y, 2 = z (right hand); an angle of exactly 0 costs no trigonometry (a
    /// dual angle of value 0 still has its derivative: sin_cos then).
    fn new(axis: usize, angle: T) -> Self {
        let (sin, cos) = if angle.is_exact_zero() {
            (T::zero(), T::one())
        } else {
            angle.sin_cos()
        };
        Self { axis, sin, cos }
    }

    /// Rᵀ·v: the coordinates of `v` in the rotated frame.
    fn transpose_mul(&self, v: &Vector3<T>) -> Vector3<T> {
        let (s, c) = (self.sin, self.cos);
        match self.axis {
            0 => Vector3::new(v.x, c * v.y + s * v.z, c * v.z - s * v.y),
            1 => Vector3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z),
            _ => Vector3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z),
        }
    }

    fn motion(&self, motion: &Motion<T>) -> Motion<T> {
        Motion::new(
            self.transpose_mul(&motion.angular),
            self.transpose_mul(&motion.linear),
        )
    }
}

/// Rz(yaw)·Ry(pitch)·Rx(roll) written out.
fn yaw_pitch_roll_matrix<T: Spatial>(
    yaw: &AxisRotation<T>,
    pitch: &AxisRotation<T>,
    roll: &AxisRotation<T>,
) -> Matrix3<T> {
    let (sz, cz) = (yaw.sin, yaw.cos);
    let (sy, cy) = (pitch.sin, pitch.cos);
    let (sx, cx) = (roll.sin, roll.cos);
    Matrix3::new(
        cz * cy,
        -cx * sz + sx * cz * sy,
        sx * sz + cx * cz * sy,
        sz * cy,
        cx * cz + sx * sz * sy,
        -sx * cz + cx * sz * sy,
        -sy,
        sx * cy,
        cx * cy,
    )
}

/// Ry(pitch)·Rx(roll): [`yaw_pitch_roll_matrix`] at yaw = 0 without its products by sin 0 and
/// cos 0 (the same numbers up to the sign of a zero).
fn pitch_roll_matrix<T: Spatial>(pitch: &AxisRotation<T>, roll: &AxisRotation<T>) -> Matrix3<T> {
    let (sy, cy) = (pitch.sin, pitch.cos);
    let (sx, cx) = (roll.sin, roll.cos);
    Matrix3::new(
        cy,
        sx * sy,
        cx * sy,
        T::zero(),
        cx,
        -sx,
        -sy,
        sx * cy,
        cx * cy,
    )
}

pub(crate) fn frames<T: Spatial>(state: &Configuration<T>, yaw_rate: T) -> Frames<T> {
    let rear_rotation = T::rotation_matrix(&state.rear_orientation);
    let pitch = AxisRotation::new(1, state.joint_pitch);
    let roll = AxisRotation::new(0, state.joint_roll);
    let rear_velocity = Motion::new(state.rear_angular_velocity, state.joint_velocity);
    let pitch_motion = Motion::rotation(Vector3::y(), state.joint_pitch_rate);
    // Featherstone's recursion with constant joint axes in the successor frames. Without
    // steering (yaw and its rate exactly 0, a dual number's derivatives included) the yaw
    // stage is the identity and adds no bias: it is left out (the default runs never steer).
    let (joint_rotation, pitched, pitched_bias) =
        if state.joint_yaw.is_exact_zero() && yaw_rate.is_exact_zero() {
            let pitched = pitch.motion(&rear_velocity) + pitch_motion;
            let bias = pitched.cross_motion(&pitch_motion);
            (pitch_roll_matrix(&pitch, &roll), pitched, bias)
        } else {
            let yaw = AxisRotation::new(2, state.joint_yaw);
            let yaw_motion = Motion::rotation(Vector3::z(), yaw_rate);
            let yawed = yaw.motion(&rear_velocity) + yaw_motion;
            let yawed_bias = yawed.cross_motion(&yaw_motion);
            let pitched = pitch.motion(&yawed) + pitch_motion;
            let bias = pitch.motion(&yawed_bias) + pitched.cross_motion(&pitch_motion);
            (yaw_pitch_roll_matrix(&yaw, &pitch, &roll), pitched, bias)
        };
    let roll_motion = Motion::rotation(Vector3::x(), state.joint_roll_rate);
    let front_velocity = roll.motion(&pitched) + roll_motion;
    let front_bias_acceleration =
        roll.motion(&pitched_bias) + front_velocity.cross_motion(&roll_motion);
    Frames {
        rear_rotation,
        joint_rotation,
        front_rotation: rear_rotation * joint_rotation,
        rear_velocity,
        front_velocity,
        front_bias_acceleration,
        pitch_axis: roll.transpose_mul(&Vector3::y()),
    }
}

impl Chassis {
    /// The six wheel centres (wheel order: front-left, front-right, legs 1–4), written into
    /// `wheels`; `rear_heading` is the rear frame's [`horizontal_heading`].
    pub(crate) fn wheels<T: Spatial>(
        &self,
        state: &Configuration<T>,
        frames: &Frames<T>,
        rear_heading: &Vector2<T>,
        legs: &[LegMotion<T>; LEG_COUNT],
        wheels: &mut [Wheel<T>; WHEEL_COUNT],
    ) {
        let front_heading = horizontal_heading(&frames.front_rotation.column(0).into_owned());
        let front_axle = frames.front_rotation.column(1).into_owned();
        let rear_axle = frames.rear_rotation.column(1).into_owned();
        let rear_heading = *rear_heading;
        let v_front = &frames.front_velocity;
        let v_rear = &frames.rear_velocity;
        let (front, rear) = wheels.split_at_mut(self.front_wheels.len());
        for (wheel, local) in front.iter_mut().zip(&self.front_wheels) {
            let local = &constant3::<T>(local);
            *wheel = Wheel {
                carrier: Carrier::Front,
                centre: state.joint_position + frames.front_rotation * local,
                velocity: frames.front_rotation * (v_front.linear + v_front.angular.cross(local)),
                heading: front_heading,
                axle: front_axle,
            };
        }
        let force_legs = self.parameters.leg_mode == super::parameters::LegMode::Force;
        let leg_cf = self.parameters.leg_geometry.leg_cf;
        for ((wheel, (mount, motion)), coordinates) in rear
            .iter_mut()
            .zip(self.legs.iter().zip(legs))
            .zip(&state.leg_coordinates)
        {
            let local = mount.to_frame(&motion.pose.wheel);
            // F moves on its circle about C: Ḟ = L_CF·(−sin φ, cos φ)·φ̇ with force-driven legs
            // (MODEL.md §4.4), J_W·L̇ with the length-driven ones (§3.4).
            let leg_velocity = if force_legs {
                motion.pose.leg_normal() * (coordinates.phi_rate * leg_cf)
            } else {
                motion
                    .jacobian
                    .wheel_velocity(Vector2::new(motion.rates.lift, motion.rates.drop))
            };
            let local_velocity = mount.to_frame_vector(&leg_velocity);
            *wheel = Wheel {
                carrier: Carrier::Rear,
                centre: state.joint_position + frames.rear_rotation * local,
                velocity: frames.rear_rotation
                    * (v_rear.linear + v_rear.angular.cross(&local) + local_velocity),
                heading: rear_heading,
                axle: rear_axle,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_acceleration_matches_finite_differences_of_the_velocity() {
        // Steered (the yaw stage) and not (the yaw stage left out).
        bias_acceleration_matches_finite_differences_at(0.3, 0.35);
        bias_acceleration_matches_finite_differences_at(0.0, 0.0);
    }

    #[test]
    fn the_unsteered_joint_rotation_is_the_yaw_pitch_roll_matrix_at_yaw_zero() {
        let (pitch, roll) = (AxisRotation::new(1, -0.4), AxisRotation::new(0, 0.25));
        let general = yaw_pitch_roll_matrix(&AxisRotation::new(2, 0.0), &pitch, &roll);
        assert_eq!(pitch_roll_matrix(&pitch, &roll), general);
    }

    fn bias_acceleration_matches_finite_differences_at(joint_yaw: f64, yaw_rate: f64) {
        // For ν̇ = 0 and a prescribed constant yaw rate, the front frame's spatial velocity in its
        // own coordinates changes at the rate A_F⁰ (Featherstone: body-frame derivative).
        use nalgebra::UnitQuaternion;
        let base = Configuration {
            time: 0.0,
            joint_position: Vector3::zeros(),
            rear_orientation: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            joint_yaw,
            joint_pitch: -0.4,
            joint_roll: 0.25,
            rear_angular_velocity: Vector3::new(0.3, -0.5, 0.7),
            joint_velocity: Vector3::new(1.0, 0.2, -0.3),
            joint_pitch_rate: 0.8,
            joint_roll_rate: -0.6,
            cylinders: Default::default(),
            distance: 0.0,
            wheel_spins: Default::default(),
            leg_coordinates: Default::default(),
        };
        let advance = |h: f64| {
            let mut s = base;
            // Integrate the pose only (ν constant): the rear frame's body twist is constant.
            let omega = s.rear_angular_velocity;
            s.rear_orientation *= UnitQuaternion::from_scaled_axis(omega * h);
            s.joint_yaw += yaw_rate * h;
            s.joint_pitch += s.joint_pitch_rate * h;
            s.joint_roll += s.joint_roll_rate * h;
            frames(&s, yaw_rate)
        };
        let h = 1e-6;
        let (plus, minus) = (advance(h), advance(-h));
        let f0 = frames(&base, yaw_rate);
        // Differentiate the front velocity expressed in world coordinates at J-fixed point:
        // compare through the world-frame angular velocity (linear part involves the point).
        let world_omega = |f: &Frames| f.front_rotation * f.front_velocity.angular;
        let numeric = (world_omega(&plus) - world_omega(&minus)) / (2.0 * h);
        let analytic = f0.front_rotation * f0.front_bias_acceleration.angular;
        assert!(
            (numeric - analytic).norm() < 1e-6,
            "{numeric} vs {analytic}"
        );
        // The linear part: the world velocity of a front-frame-fixed point r (front coordinates),
        // R_F·(v + ω × r), changes at R_F·(a + α × r + ω × (v + ω × r)) with (α, a) the bias
        // acceleration in the body's own coordinates (Featherstone 2008, §2.11).
        let point = Vector3::new(0.7, -0.4, 0.3);
        let world_point_velocity = |f: &Frames| {
            f.front_rotation * (f.front_velocity.linear + f.front_velocity.angular.cross(&point))
        };
        let numeric = (world_point_velocity(&plus) - world_point_velocity(&minus)) / (2.0 * h);
        let (omega, v) = (f0.front_velocity.angular, f0.front_velocity.linear);
        let bias = f0.front_bias_acceleration;
        let analytic = f0.front_rotation
            * (bias.linear + bias.angular.cross(&point) + omega.cross(&(v + omega.cross(&point))));
        assert!(
            (numeric - analytic).norm() < 1e-6,
            "point acceleration {numeric} vs {analytic}"
        );
        assert!(
            analytic.norm() > 0.1,
            "a test of the linear part needs a non-trivial acceleration"
        );
    }
}
