//! The force-driven leg's response to its loads, solved in the angle coordinates q = (θ1, φ)
//! of MODEL.md §4.4, where the mass matrix is the constant M = diag(J_D, J_C).
//!
//! [`LengthSpaceDynamics`](super::LengthSpaceDynamics) forms M_L = J⁻ᵀ·M·J⁻¹ and
//! b = J⁻ᵀ·(Q + M·J⁻¹·κ) and solves M_L·L̈ = F + b (J = ∂L/∂q): 2×2 products, a 2×2 inverse
//! and a dozen divisions per evaluation. The same equations read directly in q are
//!
//! ```text
//! J_D·θ̈1 = Q1 + a·F1 + c·F2,   J_C·φ̈ = Q2 + d·F2,   L̈ = J·q̈ + κ,   J = [[a, 0], [c, d]]
//! ```
//!
//! (MODEL.md §4.4's two equations of motion as written there, Q = Q_g + Q_w the gravity and
//! wheel terms, a = dL1/dθ1, c = ∂L2/∂θ1, d = ∂L2/∂φ), and a blocked cylinder (L̈_i = 0, its
//! force unknown) is one of these rows solved for its force instead: four cheap cases, one per
//! blocked set. The force-mode sub-steps evaluate this at every Runge–Kutta stage (issue 16:
//! ≈ 320 instructions per stage against ≈ 430 with the length-space solve); the results agree
//! with it to rounding (the unit test compares both for every blocked set), not bit for bit.

use nalgebra::Vector2;

use super::dynamics::{generalized_forces_at, CylinderResponse, LegInertia, LengthMap};
use super::force_driven::{LegLoads, LegMotion, Stops};
use super::precomputed::LegKinematics;
use crate::model::scalar::Real;

/// The state's part of the response, shared by every blocked set tried at one state.
pub(super) struct AngleSpace<T: Real> {
    /// ∂L1/∂θ1, ∂L2/∂θ1, ∂L2/∂φ: the entries of the lower-triangular J.
    a: T,
    c: T,
    d: T,
    /// κ = (q̇ᵀ·∂²L1/∂q²·q̇, q̇ᵀ·∂²L2/∂q²·q̇): L̈ = J·q̈ + κ.
    kappa: Vector2<T>,
    /// Q_g + Q_w (N·m).
    q_forces: Vector2<T>,
    /// J_D and J_C (kg·m²).
    rotary_inertia: f64,
    leg_inertia: f64,
}

impl<T: Real> AngleSpace<T> {
    /// At `motion` under `loads`, the pose's points from the mechanism's constants.
    pub fn at(
        kinematics: &LegKinematics,
        inertia: &LegInertia,
        motion: &LegMotion<T>,
        loads: &LegLoads<T>,
    ) -> Self {
        let geometry = kinematics.geometry();
        let points = kinematics.points(motion.lengths.x, motion.lengths.y);
        let map = LengthMap::at_points(geometry, &points, motion.lengths);
        let a = map.jacobian.m11;
        let c = map.jacobian.m21;
        let d = map.jacobian.m22;
        // q̇ = J⁻¹·L̇ by forward substitution.
        let theta_rate = motion.rates.x / a;
        let phi_rate = (motion.rates.y - c * theta_rate) / d;
        Self {
            a,
            c,
            d,
            kappa: map.second_order_terms(Vector2::new(theta_rate, phi_rate)),
            q_forces: generalized_forces_at(
                geometry,
                inertia,
                &points,
                loads.wheel_force,
                loads.gravity,
            ),
            rotary_inertia: inertia.rotary_inertia_about_d,
            leg_inertia: inertia.leg_inertia_about_c,
        }
    }

    /// The accelerations and total cylinder forces with the cylinders of `blocked` held
    /// (L̈_i = 0, force unknown) and the others pushing with `applied` (N). Not finite where
    /// the mechanism is singular (a or d = 0); the callers check.
    pub fn respond(&self, applied: Vector2<T>, blocked: &Stops) -> CylinderResponse<T> {
        let Self { a, c, d, .. } = *self;
        let (jd, jc) = (self.rotary_inertia, self.leg_inertia);
        let [q1, q2] = [self.q_forces.x, self.q_forces.y];
        let [k1, k2] = [self.kappa.x, self.kappa.y];
        let zero = T::from(0.0);
        // Each arm: the two rows of M·q̈ = Q + Jᵀ·F and the constraints of the held cylinders.
        let (accelerations, forces) = match blocked {
            [None, None] => {
                let theta = (q1 + a * applied.x + c * applied.y) / jd;
                let phi = (q2 + d * applied.y) / jc;
                (
                    Vector2::new(a * theta + k1, c * theta + d * phi + k2),
                    applied,
                )
            }
            [Some(_), None] => {
                let theta = -k1 / a;
                let phi = (q2 + d * applied.y) / jc;
                let lift = (theta * jd - q1 - c * applied.y) / a;
                (
                    Vector2::new(zero, c * theta + d * phi + k2),
                    Vector2::new(lift, applied.y),
                )
            }
            [None, Some(_)] => {
                // φ̈ = −(c·θ̈1 + κ2)/d into row 1, with F2 from row 2.
                let ratio = c / d;
                let theta =
                    (q1 + a * applied.x - ratio * (q2 + k2 * jc / d)) / (ratio * ratio * jc + jd);
                let phi = -(c * theta + k2) / d;
                let drop = (phi * jc - q2) / d;
                (
                    Vector2::new(a * theta + k1, zero),
                    Vector2::new(applied.x, drop),
                )
            }
            [Some(_), Some(_)] => {
                let theta = -k1 / a;
                let phi = -(c * theta + k2) / d;
                let drop = (phi * jc - q2) / d;
                let lift = (theta * jd - q1 - c * drop) / a;
                (Vector2::new(zero, zero), Vector2::new(lift, drop))
            }
        };
        CylinderResponse {
            accelerations,
            forces,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::leg::dynamics::{CylinderDrive, LengthSpaceDynamics};
    use crate::model::leg::force_driven::StrokeEnd;
    use crate::model::leg::LegGeometry;

    fn drive(blocked: Option<StrokeEnd>, force: f64) -> CylinderDrive {
        match blocked {
            Some(_) => CylinderDrive::Acceleration(0.0),
            None => CylinderDrive::Force(force),
        }
    }

    /// The angle-space response is the length-space one (M_L·L̈ = F + b) to rounding, for every
    /// blocked set, over the stroke, moving in both directions, under loads of both signs.
    #[test]
    fn the_angle_space_response_is_the_length_space_one() {
        let geometry = LegGeometry::default();
        let kinematics = LegKinematics::new(&geometry);
        let inertia = LegInertia::default();
        let (lift, drop) = (geometry.lift_stroke, geometry.drop_stroke);
        let mut compared = 0;
        for i in 0..=6 {
            for j in 0..=6 {
                let lengths = Vector2::new(
                    lift.min + (lift.max - lift.min) * f64::from(i) / 6.0,
                    drop.min + (drop.max - drop.min) * f64::from(j) / 6.0,
                );
                for (rates, applied, wheel) in [
                    ([0.0, 0.0], [3000.0, 2500.0], [0.0, -1815.0]),
                    ([0.3, -0.7], [-1200.0, 4100.0], [250.0, -900.0]),
                    ([-1.1, 0.4], [500.0, -300.0], [-400.0, 2000.0]),
                ] {
                    let motion = LegMotion {
                        lengths,
                        rates: Vector2::from(rates),
                    };
                    let loads = LegLoads {
                        cylinder_forces: Vector2::from(applied),
                        wheel_force: Vector2::from(wheel),
                        gravity: Vector2::new(0.0, 9.81),
                    };
                    let points = kinematics.points(lengths.x, lengths.y);
                    let reference = LengthSpaceDynamics::at_points(
                        &geometry,
                        &inertia,
                        &points,
                        lengths,
                        motion.rates,
                        loads.wheel_force,
                        loads.gravity,
                    );
                    let ours = AngleSpace::at(&kinematics, &inertia, &motion, &loads);
                    for blocked in [
                        [None, None],
                        [Some(StrokeEnd::Max), None],
                        [None, Some(StrokeEnd::Min)],
                        [Some(StrokeEnd::Min), Some(StrokeEnd::Max)],
                    ] {
                        let [b1, b2] = blocked;
                        let expected = reference
                            .respond([drive(b1, applied[0]), drive(b2, applied[1])])
                            .expect("M_L is positive definite here");
                        let got = ours.respond(loads.cylinder_forces, &blocked);
                        for (x, y, what) in [
                            (got.accelerations, expected.accelerations, "acceleration"),
                            (got.forces, expected.forces, "force"),
                        ] {
                            for k in 0..2 {
                                let tolerance = 1e-9 * (1.0 + y[k].abs());
                                assert!(
                                    (x[k] - y[k]).abs() <= tolerance,
                                    "{what} {k} at {lengths:?}, rates {rates:?}, {blocked:?}: \
                                     {} against {}",
                                    x[k],
                                    y[k]
                                );
                            }
                        }
                        // Where the force is given or the cylinder held, exactly so.
                        for k in 0..2 {
                            if blocked[k].is_some() {
                                assert_eq!(got.accelerations[k], 0.0);
                            } else {
                                assert_eq!(got.forces[k], applied[k]);
                            }
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert_eq!(compared, 7 * 7 * 3 * 4);
    }
}
