//! The two rotations the start's pose needs, in the scalar of the generic physics: `f64` for
//! the Newton solves (nalgebra's own calls, so the start stays bit for bit what it was before the
//! pose was generic) and `Dual64` for the start's derivative in the inputs (`tangent.rs`), where
//! nalgebra's quaternion functions are not available (they need `RealField`, which the project's
//! dual numbers do not implement: `crate::model::scalar`).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::model::chassis::dynamics::ChassisScalar;
use crate::model::scalar::{Dual64, DualNum, Spatial};

/// A scalar the start's pose can be built in.
pub(crate) trait PoseScalar: ChassisScalar {
    /// The rear frame's orientation of roll `roll` and pitch `pitch` at heading 0:
    /// R = Ry(pitch)·Rx(roll) (z-y-x Euler angles with yaw 0).
    fn level_orientation(roll: Self, pitch: Self) -> UnitQuaternion<Self>;
    /// `world` in the frame `orientation` maps to world axes: Rᵀ·world.
    fn to_body(orientation: &UnitQuaternion<Self>, world: &Vector3<Self>) -> Vector3<Self>;
}

impl PoseScalar for f64 {
    #[inline(always)]
    fn level_orientation(roll: f64, pitch: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(roll, pitch, 0.0)
    }
    #[inline(always)]
    fn to_body(orientation: &UnitQuaternion<f64>, world: &Vector3<f64>) -> Vector3<f64> {
        orientation.inverse_transform_vector(world)
    }
}

impl PoseScalar for Dual64 {
    /// q = q_y(pitch) ⊗ q_x(roll) = (cos r/2·cos p/2, sin r/2·cos p/2, cos r/2·sin p/2,
    /// −sin r/2·sin p/2): the half-angle product of the z-y-x Euler angles with yaw 0.
    fn level_orientation(roll: Dual64, pitch: Dual64) -> UnitQuaternion<Dual64> {
        let (sin_roll, cos_roll) = (roll * 0.5).sin_cos();
        let (sin_pitch, cos_pitch) = (pitch * 0.5).sin_cos();
        UnitQuaternion::new_unchecked(Quaternion::new(
            cos_roll * cos_pitch,
            sin_roll * cos_pitch,
            cos_roll * sin_pitch,
            -(sin_roll * sin_pitch),
        ))
    }
    fn to_body(orientation: &UnitQuaternion<Dual64>, world: &Vector3<Dual64>) -> Vector3<Dual64> {
        Dual64::rotation_matrix(orientation).transpose() * world
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::scalar::seeded;

    /// The dual pose is nalgebra's in its values, and its derivative part is the central
    /// difference of nalgebra's.
    #[test]
    fn the_dual_pose_is_nalgebras_with_its_derivative() {
        let (roll, pitch) = (0.07, -0.12);
        let world = Vector3::new(0.4, -0.1, 0.05);
        for (d_roll, d_pitch) in [(1.0, 0.0), (0.0, 1.0)] {
            let q = Dual64::level_orientation(seeded(roll, d_roll), seeded(pitch, d_pitch));
            let h = 1e-6;
            let at = |s: f64| {
                UnitQuaternion::from_euler_angles(roll + s * d_roll, pitch + s * d_pitch, 0.0)
            };
            let (plus, minus, exact) = (at(h), at(-h), at(0.0));
            for (k, dual) in q.as_ref().coords.iter().enumerate() {
                let difference = (plus.as_ref().coords[k] - minus.as_ref().coords[k]) / (2.0 * h);
                assert!((dual.re - exact.as_ref().coords[k]).abs() < 1e-15);
                assert!(
                    (dual.eps - difference).abs() < 1e-9,
                    "{k}: {} vs {difference}",
                    dual.eps
                );
            }
            let body = Dual64::to_body(&q, &world.map(Dual64::from));
            let difference = (plus.inverse_transform_vector(&world)
                - minus.inverse_transform_vector(&world))
                / (2.0 * h);
            let value = exact.inverse_transform_vector(&world);
            for k in 0..3 {
                assert!((body[k].re - value[k]).abs() < 1e-15);
                assert!((body[k].eps - difference[k]).abs() < 1e-9);
            }
        }
    }
}
