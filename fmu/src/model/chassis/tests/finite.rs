//! `Configuration::is_finite`, the guard that turns a Runge–Kutta step gone to NaN or infinity
//! into `ChassisError::Invalid` (step.rs) instead of a state the FMU would report: one non-finite
//! number anywhere, in the integrated part or in the clocks, is enough.

use super::state::{Packed, PACKED};
use super::*;

fn finite_packed() -> Packed {
    // Distinct, finite values; a unit quaternion at indices 3..7 (w, i, j, k).
    let mut y: Packed = std::array::from_fn(|i| 0.1 + 0.01 * i as f64);
    y[3..7].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
    y
}

#[test]
fn one_non_finite_number_anywhere_makes_the_configuration_non_finite() {
    let finite = Configuration::from_packed(&finite_packed(), 1.5, 0.05);
    assert!(finite.is_finite());
    assert!(ChassisState::at(finite).is_finite());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for index in 0..PACKED {
            let mut y = finite_packed();
            y[index] = bad;
            let configuration = Configuration::from_packed(&y, 1.5, 0.05);
            assert!(!configuration.is_finite(), "{bad} at packed index {index}");
            assert!(
                !ChassisState::at(configuration).is_finite(),
                "{bad} at {index}"
            );
        }
        assert!(
            !Configuration::from_packed(&finite_packed(), bad, 0.05).is_finite(),
            "time {bad}"
        );
        assert!(
            !Configuration::from_packed(&finite_packed(), 1.5, bad).is_finite(),
            "yaw {bad}"
        );
    }
}
