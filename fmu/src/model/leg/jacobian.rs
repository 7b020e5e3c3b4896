//! Jacobians of the wheel-leg (MODEL.md §3): cylinder rates → angle rates → wheel-centre velocity.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::geometry::{cross, LegGeometry};
use super::kinematics::LegPose;
use crate::model::scalar::Real;

/// First derivatives of the pose with respect to the cylinder lengths (SI: rad/m, m/m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegJacobian<T: Real = f64> {
    /// dθ1/dL1, first entry of J(L) (eq 18–19).
    pub dtheta1_dlift: T,
    /// ∂θ2/∂L2 at fixed L_BC, second entry of J(L) (eq 18–19).
    pub dtheta2_ddrop: T,
    /// γ′ = dγ/dθ1 at fixed L2, the non-singular form of §3.2.
    pub dgamma_dtheta1: T,
    /// ∂φ/∂L1 = γ′·dθ1/dL1.
    pub dphi_dlift: T,
    /// ∂φ/∂L2 = ∂θ2/∂L2 (L2 does not move B).
    pub dphi_ddrop: T,
    /// ∂F/∂L1, first column of the exact coupled Jacobian J_W (§3.4).
    pub wheel_per_lift: Vector2<T>,
    /// ∂F/∂L2, second column of J_W (§3.4, the corrected eq 17′).
    pub wheel_per_drop: Vector2<T>,
}

impl<T: Real> LegJacobian<T> {
    /// Wheel-centre velocity Ḟ = J_W·L̇ for cylinder rates (L̇1, L̇2).
    pub fn wheel_velocity(&self, rates: Vector2<T>) -> Vector2<T> {
        self.wheel_per_lift * rates.x + self.wheel_per_drop * rates.y
    }

    /// Leg angular rate φ̇ for cylinder rates (L̇1, L̇2).
    pub fn phi_rate(&self, rates: Vector2<T>) -> T {
        self.dphi_dlift * rates.x + self.dphi_ddrop * rates.y
    }
}

impl LegGeometry {
    /// The Jacobians at `pose`, which must be `self.pose(lift_length, drop_length)`.
    pub fn jacobian(&self, pose: &LegPose, lift_length: f64, drop_length: f64) -> LegJacobian {
        let od = self.fixed_side_od;
        let de = self.rotary_arm_de;
        let ca = self.leg_ca;
        let (sin_theta1, _) = pose.theta1.sin_cos();
        let sin_beta = pose.beta.sin();
        // J(L), eqs 18–19: dL1/dθ1 = L_OD·L_DE·sinθ1/L1, ∂L2/∂θ2 = L_CA·L_BC·sinθ2/L2.
        let dtheta1_dlift = lift_length / (od * de * sin_theta1);
        let dtheta2_ddrop = drop_length / (ca * pose.lbc * sin_beta);
        // γ′ of §3.2, non-singular at θ1 = 90°.
        let (sin_psi, cos_psi) = (pose.theta1 + self.angle_bde).sin_cos();
        let db_dtheta1 = self.rotary_arm_db * Vector2::new(sin_psi, -cos_psi);
        let c_to_b = pose.b - self.point_c();
        let dphi_cb_dtheta1 = cross(&c_to_b, &db_dtheta1) / c_to_b.norm_squared();
        let dlbc_dtheta1 = c_to_b.dot(&db_dtheta1) / pose.lbc;
        let dbeta_dlbc = -(pose.lbc * pose.lbc - ca * ca + drop_length * drop_length)
            / (2.0 * ca * pose.lbc * pose.lbc * sin_beta);
        let dgamma_dtheta1 = dbeta_dlbc * dlbc_dtheta1 + dphi_cb_dtheta1;
        let dphi_dlift = dgamma_dtheta1 * dtheta1_dlift;
        let dphi_ddrop = dtheta2_ddrop;
        // §3.4: F moves on the circle of radius L_CF about C.
        let tangent = self.leg_cf * pose.leg_normal();
        LegJacobian {
            dtheta1_dlift,
            dtheta2_ddrop,
            dgamma_dtheta1,
            dphi_dlift,
            dphi_ddrop,
            wheel_per_lift: tangent * dphi_dlift,
            wheel_per_drop: tangent * dphi_ddrop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POINTS: [(f64, f64); 8] = [
        (0.15, 0.32),
        (0.15, 0.48),
        (0.25, 0.32),
        (0.25, 0.48),
        (0.2, 0.4),
        (0.25, 0.38),
        (0.2499999, 0.38),
        (0.161, 0.457),
    ];

    fn close(value: f64, reference: f64, relative: f64) -> bool {
        (value - reference).abs() <= relative * reference.abs().max(1e-3)
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let geometry = LegGeometry::default();
        let h = 1e-6;
        for (lift, drop) in POINTS {
            let pose = geometry.pose(lift, drop);
            let jac = geometry.jacobian(&pose, lift, drop);
            // Central differences, one sided into the stroke at the stroke ends.
            let lift_lo = (lift - h).max(geometry.lift_stroke.min);
            let lift_hi = (lift + h).min(geometry.lift_stroke.max);
            let drop_lo = (drop - h).max(geometry.drop_stroke.min);
            let drop_hi = (drop + h).min(geometry.drop_stroke.max);
            let (l1a, l1b) = (geometry.pose(lift_lo, drop), geometry.pose(lift_hi, drop));
            let (l2a, l2b) = (geometry.pose(lift, drop_lo), geometry.pose(lift, drop_hi));
            let d1 = lift_hi - lift_lo;
            let d2 = drop_hi - drop_lo;
            // A one-sided difference at a stroke end is only first order: a looser bound there.
            let tol1 = if d1 < 1.5 * h { 1e-4 } else { 1e-7 };
            let tol2 = if d2 < 1.5 * h { 1e-4 } else { 1e-7 };
            assert!(close(
                jac.dtheta1_dlift,
                (l1b.theta1 - l1a.theta1) / d1,
                tol1
            ));
            assert!(close(jac.dphi_dlift, (l1b.phi - l1a.phi) / d1, tol1));
            assert!(close(jac.dphi_ddrop, (l2b.phi - l2a.phi) / d2, tol2));
            assert!(close(jac.dtheta2_ddrop, (l2b.beta - l2a.beta) / d2, tol2));
            let fd_lift = (l1b.wheel - l1a.wheel) / d1;
            let fd_drop = (l2b.wheel - l2a.wheel) / d2;
            assert!(
                (jac.wheel_per_lift - fd_lift).norm() < tol1 * 3.0,
                "{lift} {drop}"
            );
            assert!(
                (jac.wheel_per_drop - fd_drop).norm() < tol2 * 3.0,
                "{lift} {drop}"
            );
        }
    }

    #[test]
    fn gamma_prime_matches_central_differences_in_theta1() {
        // γ′ = dγ/dθ1 at fixed L2; move θ1 through L1(θ1) so that 90° itself is covered.
        let geometry = LegGeometry::default();
        let h = 1e-6;
        for (lift, drop) in POINTS {
            let pose = geometry.pose(lift, drop);
            let jac = geometry.jacobian(&pose, lift, drop);
            let gamma_at = |theta1: f64| {
                geometry
                    .pose(geometry.lift_length_for_theta1(theta1), drop)
                    .gamma
            };
            // Past 90° L1 exceeds the stroke, but eq 1 stays monotonic and the pose assemblable.
            let fd = (gamma_at(pose.theta1 + h) - gamma_at(pose.theta1 - h)) / (2.0 * h);
            assert!(close(jac.dgamma_dtheta1, fd, 1e-7), "{lift} {drop}");
        }
    }

    #[test]
    fn coupled_jacobian_has_rank_one() {
        // §3.4: F moves on a circle, so the two columns of J_W are parallel.
        let geometry = LegGeometry::default();
        for (lift, drop) in POINTS {
            let pose = geometry.pose(lift, drop);
            let jac = geometry.jacobian(&pose, lift, drop);
            let det = cross(&jac.wheel_per_lift, &jac.wheel_per_drop);
            assert!(det.abs() < 1e-14);
            assert!(jac.dphi_dlift > 0.0 && jac.dphi_ddrop > 0.0);
            let rates = Vector2::new(0.03, -0.02);
            let velocity = jac.wheel_velocity(rates);
            let by_phi = geometry.leg_cf * jac.phi_rate(rates);
            assert!((velocity.norm() - by_phi.abs()).abs() < 1e-15);
        }
    }
}
