//! The mass matrix M(q) = J_Rᵀ·I_R·J_R + J_Fᵀ·I_F·J_F of the two-body tree and the solution of
//! M·ν̇ = Q − C by its block structure.
//!
//! With both body frames at J, M = [[A, B], [Bᵀ, D]]: A (6×6) is the spatial inertia of both
//! frames about J in rear coordinates, itself a rigid-body inertia (total mass m, centre c,
//! rotational inertia I_c about c), so A·(α, a) = (τ, F) is solved by I_c·α = τ − c × F,
//! a = F/m + c × α; B's columns are the front frame's momenta for unit pitch and roll rates in
//! rear coordinates, D their projections on the two joint axes. The joint accelerations follow
//! from the 2×2 Schur complement D − Bᵀ·A⁻¹·B, the base accelerations by back-substitution.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::dynamics::Velocities;
use super::kinematics::Frames;
use super::model::Chassis;
use crate::model::scalar::{constant, Real, Spatial};
use crate::model::spatial::{constant3, constant33, Force, Motion, RigidBodyInertia};

/// [c]×·[c]×ᵀ = |c|²·1 − c·cᵀ (the parallel-axis term per unit mass).
fn parallel_axis<T: Real>(c: &Vector3<T>) -> Matrix3<T> {
    // c·c is nalgebra's norm_squared (0 + x² + y² + z²) bit for bit.
    Matrix3::from_diagonal_element(c.dot(c)) - c * c.transpose()
}

/// The lower Cholesky factor of a symmetric 3×3 matrix, or `None` when it is not positive
/// definite.
fn cholesky3<T: Real>(m: &Matrix3<T>) -> Option<Matrix3<T>> {
    let l11 = m.m11;
    if l11 <= 0.0 {
        return None;
    }
    let l11 = l11.sqrt();
    let l21 = m.m21 / l11;
    let l31 = m.m31 / l11;
    let d22 = m.m22 - l21 * l21;
    if d22 <= 0.0 {
        return None;
    }
    let l22 = d22.sqrt();
    let l32 = (m.m32 - l31 * l21) / l22;
    let d33 = m.m33 - l31 * l31 - l32 * l32;
    if d33 <= 0.0 {
        return None;
    }
    Some(Matrix3::new(
        l11,
        T::zero(),
        T::zero(),
        l21,
        l22,
        T::zero(),
        l31,
        l32,
        d33.sqrt(),
    ))
}

/// Solves L·Lᵀ·x = r for the lower factor L given with the reciprocals of its diagonal.
fn cholesky3_solve<T: Real>(
    l: &Matrix3<T>,
    inverse_diagonal: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    let y1 = r.x * inverse_diagonal.x;
    let y2 = (r.y - l.m21 * y1) * inverse_diagonal.y;
    let y3 = (r.z - l.m31 * y1 - l.m32 * y2) * inverse_diagonal.z;
    let x3 = y3 * inverse_diagonal.z;
    let x2 = (y2 - l.m32 * x3) * inverse_diagonal.y;
    let x1 = (y1 - l.m21 * x2 - l.m31 * x3) * inverse_diagonal.x;
    Vector3::new(x1, x2, x3)
}

/// The parts of M that depend on the parameters only (computed once by [`Chassis::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct MassConstants {
    /// Rotational inertia of each frame about J in its own coordinates (I_c + m·[c]×·[c]×ᵀ).
    rear_about_joint: Matrix3<f64>,
    front_about_joint: Matrix3<f64>,
    /// The front frame's momentum for a unit roll rate (front coordinates; the roll axis is x).
    roll_momentum: Force,
}

impl MassConstants {
    /// The constants of the rear and front frames' inertias.
    pub(crate) fn new(rear: &RigidBodyInertia, front: &RigidBodyInertia) -> Self {
        let about_joint =
            |body: &RigidBodyInertia| body.inertia_at_com + parallel_axis(&body.com) * body.mass;
        Self {
            rear_about_joint: about_joint(rear),
            front_about_joint: about_joint(front),
            roll_momentum: front.momentum(&Motion::new(Vector3::x(), Vector3::zeros())),
        }
    }
}

/// A factored composite rigid-body inertia about J.
struct CompositeInertia<T: Real> {
    mass: f64,
    centre: Vector3<T>,
    /// Cholesky factor of the rotational inertia about the centre, and its inverse diagonal.
    factor: Matrix3<T>,
    inverse_diagonal: Vector3<T>,
}

impl<T: Real> CompositeInertia<T> {
    /// The spatial acceleration (α, a) with A·(α, a) = (τ, F).
    fn solve(&self, wrench: &Force<T>) -> Motion<T> {
        let angular = cholesky3_solve(
            &self.factor,
            &self.inverse_diagonal,
            &(wrench.moment - self.centre.cross(&wrench.force)),
        );
        Motion::new(
            angular,
            wrench.force / constant::<T>(self.mass) + self.centre.cross(&angular),
        )
    }
}

/// The pairing f·v of a force and a motion vector (the rows of Bᵀ times a base vector).
fn dot<T: Real>(force: &Force<T>, motion: &Motion<T>) -> T {
    force.moment.dot(&motion.angular) + force.force.dot(&motion.linear)
}

impl Chassis {
    /// ν̇ = M⁻¹·(Q − C) for the generalized forces `generalized`; `None` when M is not
    /// positive definite.
    pub(crate) fn solve_accelerations<T: Spatial>(
        &self,
        frames: &Frames<T>,
        generalized: &Velocities<T>,
    ) -> Option<Velocities<T>> {
        let joint = &frames.joint_rotation;
        let rear = &self.rear_inertia;
        let front = &self.front_inertia;
        let front_centre = joint * constant3::<T>(&front.com);
        let mass = rear.mass + front.mass;
        let centre = (constant3::<T>(&(rear.com * rear.mass))
            + front_centre * constant::<T>(front.mass))
            / constant::<T>(mass);
        // The front frame's inertia about J turns with the joint: R·A_F·Rᵀ.
        let constants = &self.mass_constants;
        let about_joint = constant33::<T>(&constants.rear_about_joint)
            + joint * constant33::<T>(&constants.front_about_joint) * joint.transpose();
        let factor = cholesky3(&(about_joint - parallel_axis(&centre) * constant::<T>(mass)))?;
        let one = T::one();
        let composite = CompositeInertia {
            mass,
            centre,
            inverse_diagonal: Vector3::new(one / factor.m11, one / factor.m22, one / factor.m33),
            factor,
        };
        // Columns of B: front momenta of unit joint rates, rotated into rear coordinates.
        let axes = [frames.pitch_axis, Vector3::x()];
        let pitch = front.momentum(&Motion::new(frames.pitch_axis, Vector3::zeros()));
        let roll_momentum = Force::new(
            constant3(&constants.roll_momentum.moment),
            constant3(&constants.roll_momentum.force),
        );
        let columns = [pitch, roll_momentum].map(|momentum| {
            (
                Force::new(joint * momentum.moment, joint * momentum.force),
                momentum.moment,
            )
        });
        let [(pitch_column, pitch_momentum), (roll_column, roll_momentum)] = columns;
        let [pitch_axis, roll_axis] = axes;
        let base_force = Force::new(
            generalized.fixed_rows::<3>(0).into_owned(),
            generalized.fixed_rows::<3>(3).into_owned(),
        );
        let [_, _, _, _, _, _, pitch_force, roll_force]: [T; 8] = (*generalized).into();
        let pitch_response = composite.solve(&pitch_column);
        let roll_response = composite.solve(&roll_column);
        let base_response = composite.solve(&base_force);
        // Schur complement S = D − Bᵀ·A⁻¹·B and right-hand side g_j − Bᵀ·A⁻¹·g_b.
        let s11 = pitch_axis.dot(&pitch_momentum) - dot(&pitch_column, &pitch_response);
        let s12 = pitch_axis.dot(&roll_momentum) - dot(&pitch_column, &roll_response);
        let s22 = roll_axis.dot(&roll_momentum) - dot(&roll_column, &roll_response);
        let r1 = pitch_force - dot(&pitch_column, &base_response);
        let r2 = roll_force - dot(&roll_column, &base_response);
        let determinant = s11 * s22 - s12 * s12;
        if !(s11 > 0.0 && determinant > 0.0) {
            return None;
        }
        let pitch_acceleration = (s22 * r1 - s12 * r2) / determinant;
        let roll_acceleration = (s11 * r2 - s12 * r1) / determinant;
        let angular = base_response.angular
            - pitch_response.angular * pitch_acceleration
            - roll_response.angular * roll_acceleration;
        let linear = base_response.linear
            - pitch_response.linear * pitch_acceleration
            - roll_response.linear * roll_acceleration;
        Some(Velocities::from([
            angular.x,
            angular.y,
            angular.z,
            linear.x,
            linear.y,
            linear.z,
            pitch_acceleration,
            roll_acceleration,
        ]))
    }

    /// M(q) assembled as the product of the body Jacobians (the definition; for tests).
    #[cfg(test)]
    pub(crate) fn mass_matrix(&self, frames: &Frames) -> nalgebra::SMatrix<f64, 8, 8> {
        self.mass_matrix_with(&self.rear_inertia, frames)
    }

    /// M(q) of the two frames with the rear frame's inertia `rear`, from the definition
    /// J_Rᵀ·I_R·J_R + J_Fᵀ·I_F·J_F (the force-driven legs add their bodies to it). Generic over
    /// the scalar (the force-driven legs' partial derivatives; `f64`: the same operations).
    pub(crate) fn mass_matrix_with<T: Spatial>(
        &self,
        rear: &RigidBodyInertia,
        frames: &Frames<T>,
    ) -> nalgebra::SMatrix<T, 8, 8> {
        let mut jacobian = nalgebra::SMatrix::<T, 6, 8>::from_element(T::zero());
        let rear_to_front = frames.joint_rotation.transpose();
        jacobian
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&rear_to_front);
        jacobian
            .fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&rear_to_front);
        jacobian
            .fixed_view_mut::<3, 1>(0, 6)
            .copy_from(&frames.pitch_axis);
        jacobian
            .fixed_view_mut::<3, 1>(0, 7)
            .copy_from(&constant3::<T>(&Vector3::x()));
        let mut mass =
            jacobian.transpose() * self.front_inertia.matrix().map(constant::<T>) * jacobian;
        let mut base = mass.fixed_view_mut::<6, 6>(0, 0);
        base += rear.matrix().map(constant::<T>);
        mass
    }
}

#[cfg(test)]
mod tests {
    use super::super::kinematics::frames;
    use super::super::parameters::ChassisParameters;
    use super::super::state::Configuration;
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn block_solve_matches_the_full_cholesky() {
        let chassis = Chassis::new(&ChassisParameters::default()).unwrap_or_else(|e| panic!("{e}"));
        let configuration = Configuration {
            time: 0.0,
            joint_position: Vector3::new(0.1, 0.2, 0.5),
            rear_orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
            joint_yaw: 0.4,
            joint_pitch: -0.3,
            joint_roll: 0.2,
            rear_angular_velocity: Vector3::new(0.3, -0.5, 0.7),
            joint_velocity: Vector3::new(1.0, 0.2, -0.3),
            joint_pitch_rate: 0.8,
            joint_roll_rate: -0.6,
            cylinders: Default::default(),
            distance: 0.0,
            wheel_spins: Default::default(),
            leg_coordinates: Default::default(),
        };
        let frames = frames(&configuration, 0.2);
        let forces = Velocities::from([120.0, -340.0, 55.0, 900.0, -2100.0, 10900.0, 75.0, -30.0]);
        let full = chassis
            .mass_matrix(&frames)
            .cholesky()
            .map(|factor| factor.solve(&forces))
            .unwrap_or_else(|| panic!("not positive definite"));
        let blocks = chassis
            .solve_accelerations(&frames, &forces)
            .unwrap_or_else(|| panic!("not positive definite"));
        assert!(
            (full - blocks).amax() < 1e-12 * full.amax(),
            "{full} vs {blocks}"
        );
    }
}
