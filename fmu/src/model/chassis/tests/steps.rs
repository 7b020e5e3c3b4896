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

/// Issue 12, point 5: the sub-step loop of `Chassis::step` is bounded by `max_attempts`, which
/// depends on dt/`solver.maxStep` alone. Hard steps (a box obstacle at 2 m/s, a drop onto the
/// ground, cylinders driven at their top speed into their stops) count their attempts against it.
#[test]
fn hard_steps_stay_within_the_attempt_bound() {
    use crate::model::terrain::{Obstacle, ObstacleShape};
    let h = 0.0075;
    let box_obstacle = Obstacle {
        shape: ObstacleShape::Box,
        start_x: 1.0,
        ..Obstacle::default()
    };
    let cases: [(&str, ChassisParameters, f64, f64); 3] = [
        (
            "box at 2 m/s",
            ChassisParameters {
                obstacle: box_obstacle,
                ..ChassisParameters::default()
            },
            2.0,
            0.0,
        ),
        (
            "dropped from 0.3 m at 1 m/s",
            ChassisParameters {
                obstacle: flat(),
                ..ChassisParameters::default()
            },
            0.42,
            -1.0,
        ),
        (
            "cylinders into their stops",
            ChassisParameters {
                obstacle: box_obstacle,
                leg_mode: LegMode::External,
                ..ChassisParameters::default()
            },
            0.42,
            0.0,
        ),
    ];
    let mut hardest = 0_u64;
    for (name, parameters, speed, fall) in cases {
        let chassis = build(&parameters);
        let bound = chassis.attempt_bound(h);
        // 2·1024 + 1 starts, each with at most 67 shrinks, 3 relocations and the accepted one.
        assert_eq!(bound, 2049 * 71, "{name}");
        let mut inputs = ChassisInputs::driving(speed);
        let mut state = settle(&chassis, &inputs);
        if fall != 0.0 {
            state.configuration.joint_position.z += 0.3;
            state.configuration.joint_velocity.z = fall;
        }
        for k in 0..400 {
            if parameters.leg_mode == LegMode::External {
                let sign = if (k / 40) % 2 == 0 { 1.0 } else { -1.0 };
                for cylinders in &mut inputs.cylinder_velocities {
                    cylinders.lift = sign * 0.2;
                    cylinders.drop = -sign * 0.2;
                }
            }
            let report = chassis
                .step(&mut state, &inputs, h)
                .unwrap_or_else(|e| panic!("{name}, step {k}: {e}"));
            // `step` refuses a step past `bound` itself, so what is checked here is how far
            // below it hard steps stay: a step that needed hundreds of attempts would mean the
            // error control fights itself long before the bound is reached.
            let attempts = u64::from(report.substeps) + u64::from(report.rejected);
            assert!(attempts < 100, "{name}, step {k}: {attempts} attempts");
            hardest = hardest.max(attempts);
        }
    }
    // The bound is generous: real steps take a handful of attempts.
    assert!(hardest >= 2, "{hardest}");
    println!("most attempts in one step: {hardest} (bound {})", 2049 * 71);
}

#[test]
fn the_attempt_bound_grows_with_the_step_over_the_shortest_sub_step_only() {
    assert_eq!(max_attempts(0.0075, 0.0075 / 1024.0), 2049 * 71);
    // A step no longer than the shortest sub-step: one start, one attempt and the retries.
    assert_eq!(max_attempts(1e-6, 1e-6), 3 * 5);
    // Twice the ratio: twice the starts, ln 2 / ln(1/0.9) ≈ 7 more shrinks.
    assert_eq!(max_attempts(0.015, 0.0075 / 1024.0), 4097 * 78);
    // Any finite ratio gives a finite bound.
    assert!(max_attempts(1e300, 5e-324) > 0);
}
