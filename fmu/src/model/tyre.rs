//! Tyre forces of one contact (MODEL.md §6.1–6.2): radial spring-damper, Fiala longitudinal force
//! against an imposed circumferential speed, linear-in-slip-angle lateral force, friction circle,
//! rolling resistance.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::scalar::{constant, Spatial};
use super::terrain::Contact;

/// How the wheels are driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Drive {
    /// Ideal speed control: every wheel's circumferential speed ω·r is the drive speed (A13).
    SpeedControlled,
    /// No drive torque; the only longitudinal force is rolling resistance −f_rr·F_n·sign(v_t).
    FreeRolling,
    /// Every wheel spins freely on its carrier, driven by an input torque (`drive.mode` =
    /// torque): the Fiala slip comes from the wheel's own circumferential speed ω·r, passed as
    /// the drive speed, exactly as under speed control; the chassis integrates ω.
    Torque,
}

/// Per-tyre data (SI; defaults of MODEL.md Table 3 and §9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TyreParameters {
    /// Unloaded radius r_w (m).
    pub radius: f64,
    /// Radial stiffness k (N/m).
    pub vertical_stiffness: f64,
    /// Radial damping c (N·s/m).
    pub vertical_damping: f64,
    /// Fiala CSLIP: ∂F_x/∂κ at κ = 0 (N).
    pub slip_stiffness: f64,
    /// CALPHA: ∂F_y/∂α at α = 0 (N/rad).
    pub cornering_stiffness: f64,
    /// Friction coefficient μ (U_max = U_min).
    pub friction: f64,
    /// Rolling-resistance arm (m): moment −arm·F_n·sign(ω) about the axle (A17).
    pub rolling_resistance: f64,
    /// Rolling-resistance coefficient f_rr of the free-rolling drive.
    pub free_rolling_resistance: f64,
    /// Velocity floor v_eps of the slip definitions (m/s).
    pub slip_velocity_floor: f64,
}

impl Default for TyreParameters {
    fn default() -> Self {
        Self {
            radius: 0.1785,
            vertical_stiffness: 3.1e5,
            vertical_damping: 3100.0,
            slip_stiffness: 1000.0,
            cornering_stiffness: 800.0,
            friction: 0.3,
            rolling_resistance: 0.0009,
            free_rolling_resistance: 0.025,
            slip_velocity_floor: 0.1,
        }
    }
}

/// The tyre's action on the vehicle at one contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TyreForce<T: Spatial = f64> {
    /// Force from the ground on the wheel, acting at the contact point (world).
    pub force: Vector3<T>,
    /// Torque the drive applies to the wheel about its axle (N·m, + drives forward): traction
    /// F_x·(r − δ) plus the rolling-resistance moment arm·F_n (A17: with an imposed wheel speed
    /// the rolling resistance only changes this torque, not the motion). Zero when free rolling.
    pub drive_torque: T,
    /// Normal force F_n ≥ 0 (N).
    pub normal_force: T,
}

impl<T: Spatial> TyreForce<T> {
    /// No force (the contact does not push).
    fn none() -> Self {
        Self {
            force: Vector3::zeros(),
            drive_torque: T::zero(),
            normal_force: T::zero(),
        }
    }
}

/// Fiala longitudinal force (MODEL.md §6.2, ADAMS form) for slip ratio `slip`.
pub fn fiala_longitudinal<T: Spatial>(
    slip: T,
    normal_force: T,
    slip_stiffness: f64,
    friction: f64,
) -> T {
    let limit = normal_force * friction;
    if limit <= 0.0 || slip_stiffness <= 0.0 {
        return T::zero();
    }
    // |κ| ≤ κ_crit = μ·F_n/(2·CSLIP), without the division.
    if slip.abs() * (2.0 * slip_stiffness) <= limit {
        slip * slip_stiffness
    } else {
        slip.signum() * (limit - limit * limit / (slip.abs() * (4.0 * slip_stiffness)))
    }
}

/// A sign function that is linear within ±`floor` (avoids chattering at rest).
pub(crate) fn soft_sign<T: Spatial>(value: T, floor: f64) -> T {
    (value / floor).clamped(-1.0, 1.0)
}

/// atan(`x`): the slip angle from its tangent. Driving straight, the tangent is tiny, where
/// the Taylor series to x¹³ is exact to rounding (truncation < 10⁻¹⁸ relative for |x| ≤ 1/16)
/// and costs a quarter of a libm `atan` call (the series saved 3 % of P3's instructions).
/// ±0 goes to `atan` too, which keeps its sign.
fn slip_angle<T: Spatial>(x: T) -> T {
    if x.abs() > 0.0625 || x == 0.0 {
        return x.atan();
    }
    let x2 = x * x;
    let series = x2 / 13.0 + (-1.0 / 11.0);
    let series = x2 * series + 1.0 / 9.0;
    let series = x2 * series + (-1.0 / 7.0);
    let series = x2 * series + 1.0 / 5.0;
    let series = x2 * series + (-1.0 / 3.0);
    x + x * x2 * series
}

/// The tyre force at `contact` of a wheel whose centre moves at `wheel_velocity` (world) and
/// whose imposed circumferential speed is `drive_speed`. Inlined into the evaluation's contact
/// visitor: called out of line, its arguments and result went through memory for every contact
/// (2.7 % of P3's instructions).
#[inline(always)]
pub fn contact_force<T: Spatial>(
    tyre: &TyreParameters,
    drive: Drive,
    contact: &Contact<T>,
    wheel_velocity: &Vector3<T>,
    drive_speed: T,
) -> TyreForce<T> {
    let depth_rate = -wheel_velocity.dot(&contact.normal);
    let normal_force = (contact.depth * tyre.vertical_stiffness
        + depth_rate * tyre.vertical_damping)
        .maximum(T::zero());
    if normal_force <= 0.0 {
        return TyreForce::none();
    }
    let floor = tyre.slip_velocity_floor;
    let forward_speed = wheel_velocity.dot(&contact.tangent);
    let lateral_speed = wheel_velocity.dot(&contact.lateral);
    // Both slips divide by the same speed.
    let per_speed = T::one() / forward_speed.abs().maximum(constant(floor));
    let (longitudinal, rolling_moment) = match drive {
        // With the torque drive, `drive_speed` is the wheel's own circumferential speed.
        Drive::SpeedControlled | Drive::Torque => {
            let slip = (drive_speed - forward_speed) * per_speed;
            let force = fiala_longitudinal(slip, normal_force, tyre.slip_stiffness, tyre.friction);
            let arm = soft_sign(drive_speed, floor) * tyre.rolling_resistance;
            (force, Some(arm * normal_force))
        }
        Drive::FreeRolling => (
            normal_force * -tyre.free_rolling_resistance * soft_sign(forward_speed, floor),
            None,
        ),
    };
    let slip_angle = slip_angle(lateral_speed * per_speed);
    let lateral = slip_angle * -tyre.cornering_stiffness;
    // Friction circle: the pair (F_x, F_y) is scaled into μ·F_n.
    let limit = normal_force * tyre.friction;
    // No overflow to guard against at tyre-force magnitudes: a plain square root, taken only
    // when the pair lies outside the circle (|F|² > limit², limit > 0 here), the rare case.
    let magnitude_squared = longitudinal * longitudinal + lateral * lateral;
    let scale = if magnitude_squared > limit * limit {
        limit / magnitude_squared.sqrt()
    } else {
        T::one()
    };
    let traction = longitudinal * scale;
    TyreForce {
        force: contact.normal * normal_force
            + contact.tangent * traction
            + contact.lateral * (lateral * scale),
        drive_torque: rolling_moment.map_or(T::zero(), |moment| {
            traction * (-contact.depth + tyre.radius) + moment
        }),
        normal_force,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fiala_matches_model_md_6_2_table() {
        let table = [
            (0.01, 2000.0, 10.0),
            (0.10, 2000.0, 100.0),
            (0.30, 2000.0, 300.0),
            (1.00, 2000.0, 510.0),
            (-0.20, 1500.0, -200.0),
            (0.7, 0.0, 0.0),
        ];
        for (slip, load, expected) in table {
            let force = fiala_longitudinal(slip, load, 1000.0, 0.3);
            assert!((force - expected).abs() < 5e-10, "κ = {slip}: {force}");
        }
        // Continuous at κ_crit and saturating at μ·F_n.
        let critical = 0.3 * 2000.0 / 2000.0;
        let below = fiala_longitudinal(critical - 1e-9, 2000.0, 1000.0, 0.3);
        let above = fiala_longitudinal(critical + 1e-9, 2000.0, 1000.0, 0.3);
        assert!((below - above).abs() < 1e-5);
        assert!((fiala_longitudinal(1e6, 2000.0, 1000.0, 0.3) - 600.0).abs() < 1e-3);
    }

    #[test]
    fn slip_angle_series_matches_atan() {
        let mut worst = 0.0_f64;
        // The series' whole range, its edge and just past it (where `atan` takes over).
        let edge = 0.0625_f64;
        let past = f64::from_bits(edge.to_bits() + 1);
        let points = (-4000..=4000)
            .map(|i| f64::from(i) * edge / 4000.0)
            .chain([edge, -edge, past, -past]);
        for x in points {
            let exact = x.atan();
            let error = (slip_angle(x) - exact).abs();
            worst = worst.max(error / exact.abs().max(f64::MIN_POSITIVE));
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        assert_eq!(slip_angle(0.0).to_bits(), 0.0_f64.to_bits());
        assert_eq!(slip_angle(-0.0).to_bits(), (-0.0_f64).to_bits());
        assert_eq!(slip_angle(-1e-300), -1e-300);
        assert!(slip_angle(f64::NAN).is_nan());
    }

    fn flat_contact(depth: f64) -> Contact {
        Contact {
            point: Vector3::zeros(),
            normal: Vector3::z(),
            tangent: Vector3::x(),
            lateral: Vector3::y(),
            depth,
        }
    }

    #[test]
    fn spring_damper_never_pulls() {
        let tyre = TyreParameters::default();
        let contact = flat_contact(0.005);
        let pressing = contact_force(
            &tyre,
            Drive::SpeedControlled,
            &contact,
            &Vector3::new(0.42, 0.0, -0.1),
            0.42,
        );
        assert!((pressing.normal_force - (3.1e5 * 0.005 + 3100.0 * 0.1)).abs() < 1e-9);
        let leaving = contact_force(
            &tyre,
            Drive::SpeedControlled,
            &contact,
            &Vector3::new(0.42, 0.0, 1.0),
            0.42,
        );
        assert_eq!(leaving.normal_force, 0.0);
        assert_eq!(leaving.force, Vector3::zeros());
    }

    #[test]
    fn slip_drives_forward_and_cornering_opposes_side_slip() {
        let tyre = TyreParameters::default();
        let contact = flat_contact(0.01);
        let load = 3100.0;
        // Wheel centre slower than the imposed speed: κ = (0.42 − 0.40)/0.40 = 0.05, F_x = 50 N.
        let slow = contact_force(
            &tyre,
            Drive::SpeedControlled,
            &contact,
            &Vector3::new(0.40, 0.0, 0.0),
            0.42,
        );
        assert!((slow.force.x - 50.0).abs() < 1e-9);
        assert!((slow.normal_force - load).abs() < 1e-9);
        // Drive torque: traction at the loaded radius plus the 0.9 mm rolling-resistance arm.
        let expected = 50.0 * (0.1785 - 0.01) + 0.0009 * load;
        assert!((slow.drive_torque - expected).abs() < 1e-9);
        // Side slip 0.01 m/s at 0.42 m/s: F_y = −800·atan(0.01/0.42).
        let side = contact_force(
            &tyre,
            Drive::SpeedControlled,
            &contact,
            &Vector3::new(0.42, 0.01, 0.0),
            0.42,
        );
        assert!((side.force.y + 800.0 * (0.01f64 / 0.42).atan()).abs() < 1e-9);
    }

    #[test]
    fn friction_circle_scales_both_components() {
        let tyre = TyreParameters {
            slip_stiffness: 1e5,
            cornering_stiffness: 1e5,
            ..TyreParameters::default()
        };
        let contact = flat_contact(0.001);
        let result = contact_force(
            &tyre,
            Drive::SpeedControlled,
            &contact,
            &Vector3::new(0.2, 0.2, 0.0),
            0.42,
        );
        let horizontal = result.force.x.hypot(result.force.y);
        assert!((horizontal - 0.3 * result.normal_force).abs() < 1e-9);
        assert!(result.force.x > 0.0 && result.force.y < 0.0);
    }

    #[test]
    fn free_rolling_only_resists() {
        let tyre = TyreParameters::default();
        let contact = flat_contact(0.01);
        let result = contact_force(
            &tyre,
            Drive::FreeRolling,
            &contact,
            &Vector3::new(1.0, 0.0, 0.0),
            5.0,
        );
        assert!((result.force.x + 0.025 * 3100.0).abs() < 1e-9);
        assert_eq!(result.drive_torque, 0.0);
    }
}
