//! Step-level behaviour: invalid states are refused without touching the state; stop events.

use super::*;

/// The default chassis at rest on flat ground, driving at 0.42 m/s.
fn driving_on_flat() -> (Chassis, ChassisInputs, ChassisState) {
    let chassis = build(&ChassisParameters {
        obstacle: flat(),
        ..ChassisParameters::default()
    });
    let inputs = ChassisInputs::driving(0.42);
    let state = settle(&chassis, &inputs);
    (chassis, inputs, state)
}

#[test]
fn a_step_that_leaves_validity_fails_and_keeps_the_state() {
    let (chassis, inputs, mut state) = driving_on_flat();
    // Falling at 200 m/s: the wheels sink below the ground within one sub-step.
    state.configuration.joint_velocity.z = -200.0;
    let before = state;
    let error = chassis.step(&mut state, &inputs, 0.002);
    assert!(
        matches!(error, Err(ChassisError::Invalid { .. })),
        "{error:?}"
    );
    assert_eq!(state, before);
    // Non-finite input.
    let mut state = settle(&chassis, &inputs);
    let before = state;
    let bad = ChassisInputs::driving(f64::NAN);
    assert!(chassis.advance(&mut state, &bad, 0.0075).is_err());
    assert_eq!(state, before);
    // Upside down.
    let mut flipped = settle(&chassis, &inputs);
    flipped.configuration.rear_orientation =
        nalgebra::UnitQuaternion::from_euler_angles(3.0, 0.0, 0.0);
    flipped.configuration.joint_position.z = 2.0;
    let before = flipped;
    assert!(chassis.step(&mut flipped, &inputs, 0.002).is_err());
    assert_eq!(flipped, before);
}

#[test]
fn a_failed_step_after_a_good_one_keeps_the_state_and_drops_its_cache() {
    let (chassis, inputs, mut state) = driving_on_flat();
    chassis
        .step(&mut state, &inputs, 0.0075)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        state.cache.is_some(),
        "a good step leaves its derivative cached"
    );
    // The same inputs but a shifted configuration, so the cache no longer matches; then a step
    // that fails (falling at 200 m/s) from there.
    state.configuration.joint_velocity.z = -200.0;
    let before = state;
    assert!(chassis.step(&mut state, &inputs, 0.002).is_err());
    assert_eq!(state.configuration, before.configuration);
    assert_eq!(state.stops, before.stops);
    assert_eq!(state.suggested_step, before.suggested_step);
    assert!(state.cache.is_none());
    // And the model still steps from a valid state afterwards, as it did before.
    let mut again = settle(&chassis, &inputs);
    let mut reference = again;
    chassis
        .step(&mut reference, &inputs, 0.0075)
        .unwrap_or_else(|e| panic!("{e}"));
    again.cache = None;
    chassis
        .step(&mut again, &inputs, 0.0075)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(again.configuration, reference.configuration);
}

#[test]
fn external_cylinders_stop_at_their_strokes_and_report_once() {
    let chassis = build(&ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::External,
        ..ChassisParameters::default()
    });
    let mut inputs = ChassisInputs::driving(0.42);
    let mut state = settle(&chassis, &inputs);
    inputs.cylinder_velocities[0].lift = -0.5;
    inputs.cylinder_velocities[2].drop = 0.5;
    let mut lift_events = 0;
    let mut drop_events = 0;
    for _ in 0..40 {
        let report = chassis
            .advance(&mut state, &inputs, 0.0075)
            .unwrap_or_else(|e| panic!("{e}"));
        lift_events += usize::from(report.new_stops.lift[0]);
        drop_events += usize::from(report.new_stops.drop[2]);
        assert!(!report.new_stops.lift[1] && !report.new_stops.drop[0]);
    }
    assert_eq!((lift_events, drop_events), (1, 1));
    assert_eq!(state.configuration.cylinders[0].lift, 0.15);
    assert_eq!(state.configuration.cylinders[2].drop, 0.48);
    assert!(state.stops.lift[0] && state.stops.drop[2]);
    // Hold the cylinders and let the chassis settle.
    inputs.cylinder_velocities = Default::default();
    chassis
        .advance(&mut state, &inputs, 4.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let out = outputs(&chassis, &state, &inputs);
    assert_eq!(out.legs[0].lift_length, 0.15);
    assert_eq!(out.legs[2].drop_length, 0.48);
    // Lifting the front-left and lowering the rear-left wheel warps the rear frame's support by
    // about 380 mm: it rocks onto three of its wheels, and the rear-right one hangs in the air.
    assert!(
        !out.wheels[5].contact && out.wheels[5].centre.z > 0.4,
        "{:?}",
        out.wheels
    );
    assert!(
        out.wheels[..5].iter().all(|w| w.contact),
        "{:?}",
        out.wheels
    );
    let total: f64 = out.wheels.iter().map(|w| w.normal_force).sum();
    assert!((total - 1110.0 * 9.81).abs() < 1.0, "{total}");
    // Loaded legs push; the hanging leg's cylinders hold its weight (they pull).
    for (leg, wheel) in out.legs.iter().zip(&out.wheels[2..]) {
        let pushing = leg.lift_force > 0.0 && leg.drop_force > 0.0;
        assert_eq!(pushing, wheel.contact, "{:?}", out.legs);
    }
}
