//! The terrain-following legs (MODEL.md §7.4 c, `Chassis::terrain_following`) in dual numbers,
//! for the exact partial derivatives (docs/chassis-model.md, "Partial derivatives").
//!
//! The leg's lengths are a function of the distance clock s: the wheel-centre envelope z_c at
//! the front wheel and at this leg's wheel sets the target height, the height the leg angle φ,
//! and φ one cylinder length through the leg's inverse kinematics. The `f64` leg is computed as
//! the simulation computes it (its branch, its stroke stops, its lengths); the derivatives are
//! carried by the chain rule: dz_c = z_c′·ds and dz_c′ = z_c″·ds from the envelope's slope and
//! curvature, and the inverse kinematics' root by the implicit function theorem,
//! dL = dφ / (∂φ/∂L) at the root (a length held on its stop has none). The pose, its Jacobian
//! and the rates φ̇/(∂φ/∂L) are then the generic leg evaluation at those dual lengths.

use super::legs::LegMotion;
use super::model::Chassis;
use super::state::Cylinders;
use crate::model::scalar::{seeded, Dual64, DualNum};

impl Chassis {
    /// `Chassis::terrain_following` in dual numbers: the same values, and their directional
    /// derivative along the seeds of `distance` and `speed`.
    pub(crate) fn terrain_following_dual(
        &self,
        leg: usize,
        distance: Dual64,
        speed: Dual64,
        motion: &mut LegMotion<Dual64>,
    ) {
        let mut plain = self.neutral_leg_motion();
        self.terrain_following(leg, distance.re, speed.re, &mut plain, false);
        let p = &self.parameters;
        let geometry = &p.leg_geometry;
        let radius = p.tyre.radius;
        let (side, front_design_x, leg_design_x) = self.terrain_following_wheels(leg);
        // The envelope at a wheel s ahead of its design position: height and slope as duals.
        let envelope = |design_x: f64| {
            let x = design_x + distance.re;
            let (z, slope, curvature) = self
                .terrain
                .wheel_centre_envelope_curvature(x, side, radius);
            (
                seeded(z, slope * distance.eps),
                seeded(slope, curvature * distance.eps),
            )
        };
        let (front_z, front_slope) = envelope(front_design_x);
        let (leg_z, leg_slope) = envelope(leg_design_x);
        let neutral = &self.neutral_pose;
        let target_y = Dual64::from(neutral.wheel.y) + (front_z - leg_z);
        let target_y_rate = (front_slope - leg_slope) * speed;
        // φ = asin((y − C.y)/L_CF) (`LegGeometry::phi_for_wheel_y`), constant where clamped.
        let sine = (target_y - geometry.point_c().y) / geometry.leg_cf;
        let phi = if sine.re.abs() < 1.0 {
            sine.asin()
        } else {
            Dual64::from(sine.re.clamp(-1.0, 1.0).asin())
        };
        let phi_rate = target_y_rate / (phi.cos() * geometry.leg_cf);
        let (on_lift_stop, on_drop_stop) = plain.pushing_stop;
        let moving = |length: f64, on_stop: bool, dphi_dlength: f64| {
            if on_stop {
                Dual64::from(length)
            } else {
                seeded(length, phi.eps / dphi_dlength)
            }
        };
        let dropping = phi.re >= neutral.phi;
        let lengths = if dropping {
            Cylinders {
                lift: Dual64::from(plain.lengths.lift),
                drop: moving(plain.lengths.drop, on_drop_stop, plain.jacobian.dphi_ddrop),
            }
        } else {
            Cylinders {
                lift: moving(plain.lengths.lift, on_lift_stop, plain.jacobian.dphi_dlift),
                drop: Dual64::from(plain.lengths.drop),
            }
        };
        let (pose, jacobian) = self
            .leg_kinematics
            .pose_and_jacobian(lengths.lift, lengths.drop);
        let zero = Dual64::from(0.0);
        let rates = if dropping {
            Cylinders {
                lift: zero,
                drop: if on_drop_stop {
                    zero
                } else {
                    phi_rate / jacobian.dphi_ddrop
                },
            }
        } else {
            Cylinders {
                lift: if on_lift_stop {
                    zero
                } else {
                    phi_rate / jacobian.dphi_dlift
                },
                drop: zero,
            }
        };
        *motion = LegMotion {
            lengths,
            rates,
            pose,
            jacobian,
            pushing_stop: plain.pushing_stop,
        };
    }
}
