//! Spatial (6-D) vector algebra in the style of Featherstone, "Rigid Body Dynamics Algorithms"
//! (2008), ch. 2: motion vectors (twists), force vectors (wrenches), rigid-body inertias.
//!
//! Every vector is expressed in the coordinates of one body frame and refers to that frame's
//! origin: a motion vector holds the angular velocity and the velocity of the body-fixed point at
//! the origin; a force vector holds the moment about the origin and the resultant force.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::scalar::{constant, Real, Spatial};

/// A spatial motion vector (angular part, linear part at the frame origin).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion<T: Real = f64> {
    pub angular: Vector3<T>,
    pub linear: Vector3<T>,
}

/// A spatial force vector (moment about the frame origin, resultant force).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Force<T: Real = f64> {
    pub moment: Vector3<T>,
    pub force: Vector3<T>,
}

/// A constant 3-vector in `T` (the identity for `f64`).
#[inline(always)]
pub fn constant3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    Vector3::new(constant(v.x), constant(v.y), constant(v.z))
}

/// A constant 3×3 matrix in `T` (the identity for `f64`).
#[inline(always)]
pub fn constant33<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(constant)
}

impl<T: Real> Motion<T> {
    pub const fn new(angular: Vector3<T>, linear: Vector3<T>) -> Self {
        Self { angular, linear }
    }

    /// A pure rotation about an axis through the frame origin.
    pub fn rotation(axis: Vector3<f64>, rate: T) -> Self {
        Self::new(
            constant3::<T>(&axis) * rate,
            Vector3::from_element(T::zero()),
        )
    }

    /// The same vector in a frame rotated by `rotation` relative to this one
    /// (new coordinates = rotationᵀ·old), with the same origin.
    pub fn in_rotated_frame(&self, rotation: &Matrix3<T>) -> Self {
        Self::new(
            rotation.tr_mul(&self.angular),
            rotation.tr_mul(&self.linear),
        )
    }

    /// Featherstone's v ×ₘ m.
    pub fn cross_motion(&self, other: &Motion<T>) -> Motion<T> {
        Motion::new(
            self.angular.cross(&other.angular),
            self.angular.cross(&other.linear) + self.linear.cross(&other.angular),
        )
    }

    /// Featherstone's v ×* f.
    pub fn cross_force(&self, other: &Force<T>) -> Force<T> {
        Force::new(
            self.angular.cross(&other.moment) + self.linear.cross(&other.force),
            self.angular.cross(&other.force),
        )
    }

    /// The power f·v.
    pub fn dot(&self, force: &Force<T>) -> T {
        self.angular.dot(&force.moment) + self.linear.dot(&force.force)
    }
}

impl<T: Real> std::ops::Add for Motion<T> {
    type Output = Motion<T>;
    fn add(self, other: Motion<T>) -> Motion<T> {
        Motion::new(self.angular + other.angular, self.linear + other.linear)
    }
}

impl<T: Real> Force<T> {
    pub const fn new(moment: Vector3<T>, force: Vector3<T>) -> Self {
        Self { moment, force }
    }

    /// The zero wrench.
    pub fn zero() -> Self {
        Self::new(
            Vector3::from_element(T::zero()),
            Vector3::from_element(T::zero()),
        )
    }

    /// A force `force` acting at `point` (both in this frame's coordinates).
    pub fn at_point(point: &Vector3<T>, force: &Vector3<T>) -> Self {
        Self::new(point.cross(force), *force)
    }

    /// The same wrench in a frame rotated by `rotation` relative to this one (same origin).
    pub fn in_rotated_frame(&self, rotation: &Matrix3<T>) -> Self {
        Self::new(rotation.tr_mul(&self.moment), rotation.tr_mul(&self.force))
    }
}

impl<T: Real> std::ops::Add for Force<T> {
    type Output = Force<T>;
    fn add(self, other: Force<T>) -> Force<T> {
        Force::new(self.moment + other.moment, self.force + other.force)
    }
}

impl<T: Real> std::ops::AddAssign for Force<T> {
    fn add_assign(&mut self, other: Force<T>) {
        self.moment += other.moment;
        self.force += other.force;
    }
}

impl<T: Real> std::ops::Sub for Force<T> {
    type Output = Force<T>;
    fn sub(self, other: Force<T>) -> Force<T> {
        Force::new(self.moment - other.moment, self.force - other.force)
    }
}

/// Mass properties of a rigid body: mass, centre of mass `com` (from the frame origin) and the
/// rotational inertia about the centre of mass, all in body coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidBodyInertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_at_com: Matrix3<f64>,
}

impl RigidBodyInertia {
    /// The spatial momentum I·v (Featherstone eq 2.63 written out).
    pub fn momentum<T: Real>(&self, velocity: &Motion<T>) -> Force<T> {
        let com = constant3::<T>(&self.com);
        let com_velocity = velocity.linear + velocity.angular.cross(&com);
        let linear = com_velocity * constant::<T>(self.mass);
        let moment = constant33::<T>(&self.inertia_at_com) * velocity.angular + com.cross(&linear);
        Force::new(moment, linear)
    }

    /// The net force I·a + v ×* I·v that produces spatial acceleration `acceleration` at velocity
    /// `velocity` (Newton–Euler, Featherstone eq 2.72).
    pub fn newton_euler<T: Real>(
        &self,
        acceleration: &Motion<T>,
        velocity: &Motion<T>,
    ) -> Force<T> {
        self.momentum(acceleration) + velocity.cross_force(&self.momentum(velocity))
    }

    /// Kinetic energy ½·vᵀ·I·v.
    pub fn kinetic_energy(&self, velocity: &Motion) -> f64 {
        0.5 * velocity.dot(&self.momentum(velocity))
    }

    /// The same body described in a frame rotated by `rotation` (new = rotationᵀ·old), same origin.
    pub fn in_rotated_frame(&self, rotation: &Matrix3<f64>) -> Self {
        Self {
            mass: self.mass,
            com: rotation.tr_mul(&self.com),
            inertia_at_com: rotation.transpose() * self.inertia_at_com * rotation,
        }
    }

    /// The 6×6 matrix in (angular, linear) ordering (Featherstone eq 2.63).
    pub fn matrix(&self) -> nalgebra::Matrix6<f64> {
        let c = skew(&self.com);
        let m = self.mass;
        let mut out = nalgebra::Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.inertia_at_com + c * c.transpose() * m));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(c * m));
        out.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(c.transpose() * m));
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * m));
        out
    }
}

/// The matrix [a]× with [a]×·b = a × b.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation about x by `angle` (right hand).
pub fn rotation_x(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `angle` (right hand).
pub fn rotation_y(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `angle` (right hand).
pub fn rotation_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// z-y-x Euler angles (yaw, pitch, roll) of a rotation matrix R = Rz(yaw)·Ry(pitch)·Rx(roll).
pub fn yaw_pitch_roll<T: Spatial>(rotation: &Matrix3<T>) -> (T, T, T) {
    let sin_pitch = (-rotation.m31).clamped(-1.0, 1.0);
    let yaw = rotation.m21.atan2(rotation.m11);
    let roll = rotation.m32.atan2(rotation.m33);
    (yaw, sin_pitch.asin(), roll)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> RigidBodyInertia {
        RigidBodyInertia {
            mass: 3.0,
            com: Vector3::new(0.2, -0.1, 0.4),
            inertia_at_com: Matrix3::new(2.0, 0.1, 0.0, 0.1, 3.0, 0.2, 0.0, 0.2, 4.0),
        }
    }

    fn as_vector(motion: &Motion) -> nalgebra::Vector6<f64> {
        nalgebra::Vector6::new(
            motion.angular.x,
            motion.angular.y,
            motion.angular.z,
            motion.linear.x,
            motion.linear.y,
            motion.linear.z,
        )
    }

    #[test]
    fn momentum_equals_matrix_product() {
        let velocity = Motion::new(Vector3::new(0.3, -1.2, 0.7), Vector3::new(2.0, 0.5, -0.4));
        let from_matrix = body().matrix() * as_vector(&velocity);
        let momentum = body().momentum(&velocity);
        let direct = nalgebra::Vector6::new(
            momentum.moment.x,
            momentum.moment.y,
            momentum.moment.z,
            momentum.force.x,
            momentum.force.y,
            momentum.force.z,
        );
        assert!((from_matrix - direct).norm() < 1e-12);
    }

    #[test]
    fn kinetic_energy_is_translation_plus_rotation_at_com() {
        let velocity = Motion::new(Vector3::new(0.3, -1.2, 0.7), Vector3::new(2.0, 0.5, -0.4));
        let b = body();
        let com_velocity = velocity.linear + velocity.angular.cross(&b.com);
        let expected = 0.5 * b.mass * com_velocity.norm_squared()
            + 0.5 * velocity.angular.dot(&(b.inertia_at_com * velocity.angular));
        assert!((b.kinetic_energy(&velocity) - expected).abs() < 1e-12);
    }

    #[test]
    fn rotated_inertia_gives_the_same_energy() {
        let rotation = rotation_z(0.4) * rotation_y(-0.3) * rotation_x(1.1);
        let velocity = Motion::new(Vector3::new(0.3, -1.2, 0.7), Vector3::new(2.0, 0.5, -0.4));
        let rotated = body().in_rotated_frame(&rotation);
        let energy = rotated.kinetic_energy(&velocity.in_rotated_frame(&rotation));
        assert!((energy - body().kinetic_energy(&velocity)).abs() < 1e-12);
    }

    #[test]
    fn euler_angles_round_trip() {
        let (yaw, pitch, roll) = (0.7, -0.4, 0.25);
        let rotation = rotation_z(yaw) * rotation_y(pitch) * rotation_x(roll);
        let (y, p, r) = yaw_pitch_roll(&rotation);
        assert!((y - yaw).abs() < 1e-14 && (p - pitch).abs() < 1e-14 && (r - roll).abs() < 1e-14);
        // Positive pitch puts the nose (+x) down, positive roll the left side (+y) up.
        assert!((rotation_y(0.1) * Vector3::x()).z < 0.0);
        assert!((rotation_x(0.1) * Vector3::y()).z > 0.0);
    }

    #[test]
    fn cross_products_are_dual() {
        // (v ×ₘ m)·f = −m·(v ×* f)
        let v = Motion::new(Vector3::new(0.3, -1.2, 0.7), Vector3::new(2.0, 0.5, -0.4));
        let m = Motion::new(Vector3::new(-0.5, 0.2, 0.9), Vector3::new(0.1, -0.7, 1.3));
        let f = Force::new(Vector3::new(1.0, 2.0, -3.0), Vector3::new(0.4, 0.6, -0.2));
        let lhs = v.cross_motion(&m).dot(&f);
        let rhs = -m.dot(&v.cross_force(&f));
        assert!((lhs - rhs).abs() < 1e-12);
    }
}
