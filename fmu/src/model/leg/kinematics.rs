//! Coupled forward kinematics F(L1, L2) of the wheel-leg (MODEL.md §2.2), SI units.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::geometry::{clamped_acos, cross, unit, LegGeometry};
use crate::model::scalar::Real;

/// The pose of the mechanism for one pair of cylinder lengths (angles in rad, points in m, leg frame).
/// `T` is `f64`, or a dual number for the pose's derivatives ([`crate::model::scalar`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegPose<T: Real = f64> {
    /// θ1 = ∠ODE, rotation of the rotary structure about D (eq 1).
    pub theta1: T,
    /// L_BC = |B − C| (eq 2).
    pub lbc: T,
    /// α = ∠BCD, signed, by atan2 (eq 3, robust form of §2.2).
    pub alpha: T,
    /// β = θ2 = ∠BCA (eqs 4, 9).
    pub beta: T,
    /// γ = β − α = ∠DCA (eq 5).
    pub gamma: T,
    /// φ: polar angle of C→F, γ + polar angle of C→D (= γ − π/6 for Table 1).
    pub phi: T,
    /// Lifting-cylinder eye E on the rotary structure.
    pub e: Vector2<T>,
    /// Dropping-cylinder eye B on the rotary structure.
    pub b: Vector2<T>,
    /// Dropping-cylinder eye A on the leg.
    pub a: Vector2<T>,
    /// Wheel centre F.
    pub wheel: Vector2<T>,
    /// (cos φ, sin φ): the unit vector from C along the leg, through A to F.
    pub along_leg: Vector2<T>,
}

/// The points of a pose that the dynamics (§4.4) needs, without its angles: what
/// [`LegKinematics::points`](super::LegKinematics::points) computes with no transcendental call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPoints<T: Real = f64> {
    pub e: Vector2<T>,
    pub b: Vector2<T>,
    pub a: Vector2<T>,
    /// (cos φ, sin φ).
    pub along_leg: Vector2<T>,
}

impl<T: Real> LegPoints<T> {
    /// (−sin φ, cos φ), as [`LegPose::leg_normal`].
    pub fn leg_normal(&self) -> Vector2<T> {
        Vector2::new(-self.along_leg.y, self.along_leg.x)
    }
}

impl<T: Real> LegPose<T> {
    /// (−sin φ, cos φ): the leg's direction turned counter-clockwise, d/dφ of `along_leg` (the
    /// direction in which F and A move when φ grows).
    pub fn leg_normal(&self) -> Vector2<T> {
        Vector2::new(-self.along_leg.y, self.along_leg.x)
    }

    /// The points the dynamics needs.
    pub fn points(&self) -> LegPoints<T> {
        LegPoints {
            e: self.e,
            b: self.b,
            a: self.a,
            along_leg: self.along_leg,
        }
    }
}

impl LegGeometry {
    /// The pose for cylinder lengths `lift_length` (L1, O–E) and `drop_length` (L2, B–A), in m.
    ///
    /// MODEL.md §2.2: α by atan2, the arccos arguments clamped by 1e-12. The lengths are not
    /// checked against the strokes; lengths outside the mechanism's assembly range give the
    /// clamped (nearest assemblable) angles.
    pub fn pose(&self, lift_length: f64, drop_length: f64) -> LegPose {
        let theta1 = self.theta1_for_lift(lift_length);
        let e = self.point_e(theta1);
        let b = self.point_b(theta1);
        let c = self.point_c();
        let c_to_d = self.point_d() - c;
        let c_to_b = b - c;
        let lbc = c_to_b.norm();
        let alpha = -cross(&c_to_d, &c_to_b).atan2(c_to_d.dot(&c_to_b));
        let ca = self.leg_ca;
        let cos_beta = (lbc * lbc + ca * ca - drop_length * drop_length) / (2.0 * lbc * ca);
        let beta = clamped_acos(cos_beta);
        let gamma = beta - alpha;
        let phi = gamma + self.direction_cd();
        let along_leg = unit(phi);
        LegPose {
            theta1,
            lbc,
            alpha,
            beta,
            gamma,
            phi,
            e,
            b,
            a: c + ca * along_leg,
            wheel: c + self.leg_cf * along_leg,
            along_leg,
        }
    }

    /// L1 for a rotary-structure angle θ1 (the inverse of eq 1): |E(θ1) − O|.
    pub fn lift_length_for_theta1(&self, theta1: f64) -> f64 {
        self.point_e(theta1).norm()
    }

    /// L2 for a rotary-structure angle θ1 and a leg angle φ: |A(φ) − B(θ1)|.
    pub fn drop_length_for_angles(&self, theta1: f64, phi: f64) -> f64 {
        (self.point_c() + self.leg_ca * unit(phi) - self.point_b(theta1)).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinders_join_their_eyes() {
        // §1.2: |OE| = L1, |AB| = L2, and C, A, F collinear with |CA|, |CF| as given.
        let geometry = LegGeometry::default();
        for (lift, drop) in [(0.15, 0.32), (0.2, 0.4), (0.25, 0.48), (0.175, 0.35)] {
            let pose = geometry.pose(lift, drop);
            assert!((pose.e.norm() - lift).abs() < 1e-15);
            assert!(((pose.a - pose.b).norm() - drop).abs() < 1e-15);
            let c = geometry.point_c();
            assert!(((pose.a - c).norm() - geometry.leg_ca).abs() < 1e-15);
            assert!(((pose.wheel - c).norm() - geometry.leg_cf).abs() < 1e-15);
            assert!(cross(&(pose.a - c), &(pose.wheel - c)).abs() < 1e-15);
            assert!((geometry.lift_length_for_theta1(pose.theta1) - lift).abs() < 1e-15);
            let drop_again = geometry.drop_length_for_angles(pose.theta1, pose.phi);
            assert!((drop_again - drop).abs() < 1e-14);
        }
    }

    #[test]
    fn alpha_is_exact_near_the_neutral_pose() {
        // The arccos form of eq 3 loses ~0.1 % at L1 = 249.9999 mm; the atan2 form must not.
        let geometry = LegGeometry::default();
        let pose = geometry.pose(0.2499999, 0.38);
        let c = geometry.point_c();
        let to_d = geometry.point_d() - c;
        let to_b = pose.b - c;
        // Independent small-angle check: α = asin(cross/(|CD|·|CB|)) with the opposite sign.
        let reference = (-cross(&to_d, &to_b) / (to_d.norm() * to_b.norm())).asin();
        assert!(pose.alpha > 0.0);
        assert!((pose.alpha - reference).abs() <= 1e-12 * reference.abs());
    }
}
