//! A leg body's spatial inertia at its pose, generic over the scalar: its centre of mass moves
//! with the leg coordinates (θ1, φ), its mass and its rotational inertia about the centre (planar,
//! about the fixed joint axis, so the same at every pose) are parameters.
//!
//! The same formulas as `RigidBodyInertia` (Featherstone 2008, eq 2.63), whose centre is an
//! `f64`; with `T = f64` every operation is the one `RigidBodyInertia` does, in its order, so the
//! simulation's force-driven legs keep their results bit for bit.

use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::model::scalar::{constant, Real};
use crate::model::spatial::{constant33, Force, Motion, RigidBodyInertia};

/// Mass properties of one leg body in rear-frame coordinates about J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegBodyInertia<T: Real = f64> {
    pub mass: f64,
    /// The centre of mass (m, from J): it follows the leg coordinates.
    pub com: Vector3<T>,
    /// Rotational inertia about the centre of mass (kg·m²).
    pub inertia_at_com: Matrix3<f64>,
}

/// The matrix [a]× with [a]×·b = a × b.
fn skew<T: Real>(a: &Vector3<T>) -> Matrix3<T> {
    let zero = T::zero();
    Matrix3::new(zero, -a.z, a.y, a.z, zero, -a.x, -a.y, a.x, zero)
}

impl<T: Real> LegBodyInertia<T> {
    /// The spatial momentum I·v.
    pub fn momentum(&self, velocity: &Motion<T>) -> Force<T> {
        let com_velocity = velocity.linear + velocity.angular.cross(&self.com);
        let linear = com_velocity * constant::<T>(self.mass);
        let moment =
            constant33::<T>(&self.inertia_at_com) * velocity.angular + self.com.cross(&linear);
        Force::new(moment, linear)
    }

    /// The 6×6 matrix in (angular, linear) ordering.
    pub fn matrix(&self) -> Matrix6<T> {
        let c = skew(&self.com);
        let m = constant::<T>(self.mass);
        let mut out = Matrix6::from_element(T::zero());
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(constant33::<T>(&self.inertia_at_com) + c * c.transpose() * m));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(c * m));
        out.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(c.transpose() * m));
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(constant33::<T>(&Matrix3::identity()) * m));
        out
    }
}

impl LegBodyInertia {
    /// The same body as a `RigidBodyInertia` (for the sums over bodies and the energy).
    pub fn rigid(&self) -> RigidBodyInertia {
        RigidBodyInertia {
            mass: self.mass,
            com: self.com,
            inertia_at_com: self.inertia_at_com,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generic_body_is_the_rigid_body_bit_for_bit() {
        let body = LegBodyInertia {
            mass: 45.0,
            com: Vector3::new(0.31, -0.72, 0.18),
            inertia_at_com: Matrix3::from_diagonal(&Vector3::new(0.0, 2.9, 0.0)),
        };
        let velocity = Motion::new(Vector3::new(0.3, -0.5, 0.7), Vector3::new(1.0, 0.2, -0.3));
        assert_eq!(body.momentum(&velocity), body.rigid().momentum(&velocity));
        assert_eq!(body.matrix(), body.rigid().matrix());
        // And in dual numbers, the value is the f64 body's.
        use crate::model::spatial::constant3;
        let dual = LegBodyInertia {
            mass: body.mass,
            com: constant3::<crate::model::scalar::Dual64>(&body.com),
            inertia_at_com: body.inertia_at_com,
        };
        let dual_velocity = Motion::new(constant3(&velocity.angular), constant3(&velocity.linear));
        let momentum = dual.momentum(&dual_velocity);
        assert_eq!(momentum.force.map(|x| x.re), body.momentum(&velocity).force);
    }
}
