//! The leg's forward kinematics and Jacobians with the geometry's derived constants computed once
//! (MODEL.md §2.2, §3), for callers that evaluate many poses of one mechanism (the chassis does
//! it at every Runge–Kutta stage while a leg moves).
//!
//! Same equations as [`LegGeometry::pose`] and [`LegGeometry::jacobian`], fewer transcendental
//! calls: sin θ1 and sin β come from their cosines (both angles lie in (0, π)), B from the angle
//! sum with the constant ∠BDE, and the leg direction (cos φ, sin φ) from rotating C→B by β
//! (φ = polar angle of C→B + β, because α is the signed angle from C→D to C→B, negated).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::geometry::{clamped_acos, cross, LegGeometry, ACOS_CLAMP};
use super::jacobian::LegJacobian;
use super::kinematics::{LegPoints, LegPose};
use crate::model::scalar::{constant_vector, Real, Spatial};

/// One mechanism's constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegKinematics {
    geometry: LegGeometry,
    c: Vector2<f64>,
    d: Vector2<f64>,
    /// C→D and its polar angle.
    c_to_d: Vector2<f64>,
    direction_cd: f64,
    /// cos and sin of ∠BDE.
    cos_bde: f64,
    sin_bde: f64,
}

/// sin of an angle in [0, π] from its cosine, clamped like [`clamped_acos`].
fn sine_from_cosine<T: Real>(cosine: T) -> (T, T) {
    let limit = 1.0 - ACOS_CLAMP;
    let clamped = if cosine > limit {
        T::from(limit)
    } else if cosine < -limit {
        T::from(-limit)
    } else {
        cosine
    };
    // 1 − c² written as −(c·c) + 1: the same IEEE operation, with the scalar on the right.
    (clamped, (-(clamped * clamped) + 1.0).sqrt())
}

/// The intermediate results of the leg's construction shared by its points and its Jacobians.
struct Construction<T: Real> {
    cos_theta1: T,
    sin_theta1: T,
    cos_psi: T,
    sin_psi: T,
    c_to_b: Vector2<T>,
    lbc_squared: T,
    lbc: T,
    cos_beta: T,
    sin_beta: T,
    points: LegPoints<T>,
}

impl LegKinematics {
    pub fn new(geometry: &LegGeometry) -> Self {
        let (sin_bde, cos_bde) = geometry.angle_bde.sin_cos();
        let c = geometry.point_c();
        let d = geometry.point_d();
        Self {
            geometry: *geometry,
            c,
            d,
            c_to_d: d - c,
            direction_cd: geometry.direction_cd(),
            cos_bde,
            sin_bde,
        }
    }

    pub fn geometry(&self) -> &LegGeometry {
        &self.geometry
    }

    /// The pose alone (the Jacobian's arithmetic is left out by the optimizer once inlined).
    #[inline]
    pub fn pose(&self, lift_length: f64, drop_length: f64) -> LegPose {
        self.pose_and_jacobian(lift_length, drop_length).0
    }

    /// The pose's points alone, with no transcendental call (the construction that
    /// [`pose_and_jacobian`](Self::pose_and_jacobian) starts from, so the same values): what the
    /// dynamics of §4.4 needs at every Runge–Kutta stage of the force-driven leg.
    ///
    /// Generic over the scalar (`f64`, or a dual number for exact derivatives).
    pub fn points<T: Real>(&self, lift_length: T, drop_length: T) -> LegPoints<T> {
        self.construct(lift_length, drop_length).points
    }

    /// Eqs 1–5 without the angles: the points and the sines and cosines both the points and the
    /// Jacobians are made of.
    #[inline]
    ///
    /// Generic over the scalar; every `f64` operation is the one of the plain `f64` code (a
    /// scalar moved to the right of a commutative operation, `c − x` as `−x + c`, |v|² as v·v:
    /// the same IEEE results).
    fn construct<T: Real>(&self, lift_length: T, drop_length: T) -> Construction<T> {
        let g = &self.geometry;
        let od = g.fixed_side_od;
        let de = g.rotary_arm_de;
        let db = g.rotary_arm_db;
        let ca = g.leg_ca;
        let d = constant_vector::<T>(self.d);
        // Eq 1: θ1 = ∠ODE.
        let (cos_theta1, sin_theta1) = sine_from_cosine(
            (-(lift_length * lift_length) + (od * od + de * de)) / (2.0 * od * de),
        );
        let e = d - Vector2::new(cos_theta1, sin_theta1) * T::from(de);
        // ψ = θ1 + ∠BDE.
        let cos_psi = cos_theta1 * self.cos_bde - sin_theta1 * self.sin_bde;
        let sin_psi = sin_theta1 * self.cos_bde + cos_theta1 * self.sin_bde;
        let b = d - Vector2::new(cos_psi, sin_psi) * T::from(db);
        // Eqs 2–5.
        let c_to_b = b - constant_vector::<T>(self.c);
        let lbc_squared = c_to_b.dot(&c_to_b);
        let lbc = lbc_squared.sqrt();
        let (cos_beta, sin_beta) = sine_from_cosine(
            (lbc_squared + ca * ca - drop_length * drop_length) / (lbc * 2.0 * ca),
        );
        let toward_b = c_to_b / lbc;
        let along_leg = Vector2::new(
            toward_b.x * cos_beta - toward_b.y * sin_beta,
            toward_b.x * sin_beta + toward_b.y * cos_beta,
        );
        Construction {
            cos_theta1,
            sin_theta1,
            cos_psi,
            sin_psi,
            c_to_b,
            lbc_squared,
            lbc,
            cos_beta,
            sin_beta,
            points: LegPoints {
                e,
                b,
                a: constant_vector::<T>(self.c) + along_leg * T::from(ca),
                along_leg,
            },
        }
    }

    /// The pose for the angles θ1 (rotary structure about D) and φ (leg about C) themselves, the
    /// coordinates of the force-driven leg (MODEL.md §1.4, §4.4): E, B from θ1 and A, F from φ
    /// directly, the cylinder lengths as |E − O| and |A − B|. `lift_length` and `drop_length`
    /// are returned with it (no arccos: the inverse of [`pose_and_jacobian`](Self::pose_and_jacobian)'s
    /// construction).
    ///
    /// Generic over the scalar (the force-driven legs' exact partial derivatives); the `f64`
    /// instantiation is the plain `f64` code (its `sin_cos`, `atan2` and nalgebra's `norm`).
    pub fn pose_at_angles<T: Spatial>(&self, theta1: T, phi: T) -> (LegPose<T>, T, T) {
        let g = &self.geometry;
        let (c, d) = (constant_vector::<T>(self.c), constant_vector::<T>(self.d));
        let (sin_theta1, cos_theta1) = theta1.sin_cos();
        let e = d - Vector2::new(cos_theta1, sin_theta1) * T::from(g.rotary_arm_de);
        let cos_psi = cos_theta1 * self.cos_bde - sin_theta1 * self.sin_bde;
        let sin_psi = sin_theta1 * self.cos_bde + cos_theta1 * self.sin_bde;
        let b = d - Vector2::new(cos_psi, sin_psi) * T::from(g.rotary_arm_db);
        let (sin_phi, cos_phi) = phi.sin_cos();
        let along_leg = Vector2::new(cos_phi, sin_phi);
        let a = c + along_leg * T::from(g.leg_ca);
        let c_to_b = b - c;
        let c_to_d = constant_vector::<T>(self.c_to_d);
        let alpha = -cross(&c_to_d, &c_to_b).atan2(c_to_d.dot(&c_to_b));
        let gamma = phi - self.direction_cd;
        let pose = LegPose {
            theta1,
            lbc: T::norm2(&c_to_b),
            alpha,
            beta: gamma + alpha,
            gamma,
            phi,
            e,
            b,
            a,
            wheel: c + along_leg * T::from(g.leg_cf),
            along_leg,
        };
        (pose, T::norm2(&e), T::norm2(&(a - b)))
    }

    /// The pose and its Jacobians for cylinder lengths `lift_length` (L1) and `drop_length`
    /// (L2), equal to `geometry.pose(..)` and `geometry.jacobian(..)` up to rounding. Generic
    /// over the scalar, as [`points`](Self::points).
    #[inline]
    pub fn pose_and_jacobian<T: Real>(
        &self,
        lift_length: T,
        drop_length: T,
    ) -> (LegPose<T>, LegJacobian<T>) {
        let g = &self.geometry;
        let od = g.fixed_side_od;
        let de = g.rotary_arm_de;
        let db = g.rotary_arm_db;
        let ca = g.leg_ca;
        let Construction {
            cos_theta1,
            sin_theta1,
            cos_psi,
            sin_psi,
            c_to_b,
            lbc_squared,
            lbc,
            cos_beta,
            sin_beta,
            points: LegPoints { e, b, a, along_leg },
        } = self.construct(lift_length, drop_length);
        let theta1 = clamped_acos(cos_theta1);
        let c_to_d = constant_vector::<T>(self.c_to_d);
        let alpha = -cross(&c_to_d, &c_to_b).atan2(c_to_d.dot(&c_to_b));
        let beta = clamped_acos(cos_beta);
        let gamma = beta - alpha;
        let pose = LegPose {
            theta1,
            lbc,
            alpha,
            beta,
            gamma,
            phi: gamma + self.direction_cd,
            e,
            b,
            a,
            wheel: constant_vector::<T>(self.c) + along_leg * T::from(g.leg_cf),
            along_leg,
        };
        // §3: the same expressions as `LegGeometry::jacobian`.
        let dtheta1_dlift = lift_length / (sin_theta1 * (od * de));
        let dtheta2_ddrop = drop_length / (lbc * ca * sin_beta);
        let db_dtheta1 = Vector2::new(sin_psi, -cos_psi) * T::from(db);
        let dphi_cb_dtheta1 = cross(&c_to_b, &db_dtheta1) / lbc_squared;
        let dlbc_dtheta1 = c_to_b.dot(&db_dtheta1) / lbc;
        let dbeta_dlbc = -(lbc_squared - ca * ca + drop_length * drop_length)
            / (lbc_squared * (2.0 * ca) * sin_beta);
        let dgamma_dtheta1 = dbeta_dlbc * dlbc_dtheta1 + dphi_cb_dtheta1;
        let dphi_dlift = dgamma_dtheta1 * dtheta1_dlift;
        let tangent = pose.leg_normal() * T::from(g.leg_cf);
        let jacobian = LegJacobian {
            dtheta1_dlift,
            dtheta2_ddrop,
            dgamma_dtheta1,
            dphi_dlift,
            dphi_ddrop: dtheta2_ddrop,
            wheel_per_lift: tangent * dphi_dlift,
            wheel_per_drop: tangent * dtheta2_ddrop,
        };
        (pose, jacobian)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_points_are_the_poses_points() {
        let fast = LegKinematics::new(&LegGeometry::default());
        for (lift, drop) in [(0.15, 0.32), (0.2, 0.4), (0.25, 0.38), (0.3, 0.5)] {
            assert_eq!(fast.points(lift, drop), fast.pose(lift, drop).points());
        }
    }

    #[test]
    fn matches_the_geometry_over_the_strokes_and_beyond() {
        let geometry = LegGeometry::default();
        let fast = LegKinematics::new(&geometry);
        let mut worst: f64 = 0.0;
        for i in 0..=20 {
            for j in 0..=20 {
                // 10 % past each stroke end, where the clamps act.
                let lift = 0.14 + 0.12 * f64::from(i) / 20.0;
                let drop = 0.30 + 0.20 * f64::from(j) / 20.0;
                let pose = geometry.pose(lift, drop);
                let jacobian = geometry.jacobian(&pose, lift, drop);
                let (fast_pose, fast_jacobian) = fast.pose_and_jacobian(lift, drop);
                let pairs = [
                    (pose.theta1, fast_pose.theta1),
                    (pose.lbc, fast_pose.lbc),
                    (pose.alpha, fast_pose.alpha),
                    (pose.beta, fast_pose.beta),
                    (pose.gamma, fast_pose.gamma),
                    (pose.phi, fast_pose.phi),
                    (pose.e.x, fast_pose.e.x),
                    (pose.e.y, fast_pose.e.y),
                    (pose.b.x, fast_pose.b.x),
                    (pose.b.y, fast_pose.b.y),
                    (pose.a.x, fast_pose.a.x),
                    (pose.a.y, fast_pose.a.y),
                    (pose.wheel.x, fast_pose.wheel.x),
                    (pose.wheel.y, fast_pose.wheel.y),
                    (pose.along_leg.x, fast_pose.along_leg.x),
                    (pose.along_leg.y, fast_pose.along_leg.y),
                    (jacobian.dtheta1_dlift, fast_jacobian.dtheta1_dlift),
                    (jacobian.dtheta2_ddrop, fast_jacobian.dtheta2_ddrop),
                    (jacobian.dgamma_dtheta1, fast_jacobian.dgamma_dtheta1),
                    (jacobian.dphi_dlift, fast_jacobian.dphi_dlift),
                    (jacobian.dphi_ddrop, fast_jacobian.dphi_ddrop),
                    (jacobian.wheel_per_lift.x, fast_jacobian.wheel_per_lift.x),
                    (jacobian.wheel_per_lift.y, fast_jacobian.wheel_per_lift.y),
                    (jacobian.wheel_per_drop.x, fast_jacobian.wheel_per_drop.x),
                    (jacobian.wheel_per_drop.y, fast_jacobian.wheel_per_drop.y),
                ];
                for (reference, value) in pairs {
                    worst = worst.max((value - reference).abs() / reference.abs().max(1.0));
                }
            }
        }
        assert!(worst < 1e-9, "largest difference {worst:e}");
    }

    #[test]
    fn the_pose_at_angles_inverts_the_pose_of_lengths() {
        let geometry = LegGeometry::default();
        let fast = LegKinematics::new(&geometry);
        for (lift, drop) in [(0.15, 0.32), (0.2, 0.4), (0.25, 0.38), (0.16, 0.47)] {
            let pose = geometry.pose(lift, drop);
            let (again, lift_again, drop_again) = fast.pose_at_angles(pose.theta1, pose.phi);
            assert!((lift_again - lift).abs() < 1e-14 && (drop_again - drop).abs() < 1e-14);
            for (a, b) in [
                (pose.lbc, again.lbc),
                (pose.alpha, again.alpha),
                (pose.beta, again.beta),
                (pose.gamma, again.gamma),
                (pose.wheel.x, again.wheel.x),
                (pose.wheel.y, again.wheel.y),
                (pose.a.x, again.a.x),
                (pose.b.y, again.b.y),
                (pose.e.x, again.e.x),
            ] {
                assert!((a - b).abs() < 1e-12, "{a} vs {b} at ({lift}, {drop})");
            }
        }
    }
}
