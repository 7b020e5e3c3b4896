//! Static equilibrium on flat ground against MODEL.md §10.6.

use super::*;

/// §10.6 axle loads (N, two tyres each): front, rear-frame front pair, rear-frame rear pair.
const AXLE_LOADS: [f64; 3] = [2475.664, 4816.273, 3597.163];

/// Every §10.6 figure (axle loads within `tolerance` relative, z_J, pitches, wheel centres).
fn check(rolling_resistance: f64, tolerance: f64) {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        ..ChassisParameters::default()
    };
    parameters.tyre.rolling_resistance = rolling_resistance;
    let chassis = build(&parameters);
    let inputs = ChassisInputs::driving(0.42);
    let state = settle(&chassis, &inputs);
    let out = outputs(&chassis, &state, &inputs);
    let w = &out.wheels;
    let axles = [
        w[0].normal_force + w[1].normal_force,
        w[2].normal_force + w[3].normal_force,
        w[4].normal_force + w[5].normal_force,
    ];
    for (axle, expected) in axles.iter().zip(AXLE_LOADS) {
        let error = (axle - expected).abs() / expected;
        assert!(
            error < tolerance,
            "axle load {axle} vs {expected}: {error:e}"
        );
    }
    let total: f64 = w.iter().map(|w| w.normal_force).sum();
    assert!((total - 1110.0 * 9.81).abs() < 1e-6, "{total}");
    // Left and right carry the same load.
    for pair in w.chunks(2) {
        assert!((pair[0].normal_force - pair[1].normal_force).abs() < 1e-6);
    }
    assert!(
        (state.configuration.joint_position.z - 0.541797).abs() < 1e-6,
        "{}",
        state.configuration.joint_position.z
    );
    // MODEL.md θR (nose up) = −rear pitch; ψ = −joint pitch.
    assert!(
        (out.rear_frame.pitch.to_degrees() - 0.065501).abs() < 1e-5,
        "{}",
        out.rear_frame.pitch.to_degrees()
    );
    assert!(
        (out.joint_pitch.to_degrees() + 0.366642).abs() < 1e-5,
        "{}",
        out.joint_pitch.to_degrees()
    );
    assert!((out.front_frame.pitch.to_degrees() + 0.301141).abs() < 1e-5);
    // Wheel centres (x, z) of §10.6.
    let centres = [
        (0.001942, 0.174507),
        (-1.180424, 0.170732),
        (-2.900423, 0.172698),
    ];
    for (pair, (x, z)) in w.chunks(2).zip(centres) {
        assert!(
            (pair[0].centre.x - x).abs() < 2e-6 && (pair[0].centre.z - z).abs() < 2e-6,
            "{:?}",
            pair[0].centre
        );
    }
    assert!(out.joint_roll.abs() < 1e-12 && out.rear_frame.roll.abs() < 1e-12);
    assert_eq!(state.configuration.joint_position.x, -0.80);
    assert!((out.speed - 0.42).abs() < 1e-12);
}

#[test]
fn static_equilibrium_matches_model_md_10_6() {
    // The planar reference has no rolling-resistance moment: it agrees to 1e-6.
    check(0.0, 1e-5);
}

#[test]
fn static_equilibrium_with_rolling_resistance_matches_model_md_10_6_as_closely() {
    // The 0.9 mm rolling-resistance moment only changes the drive torque (docs/chassis-model.md,
    // A17), so every §10.6 figure holds as tightly as without it.
    check(0.0009, 1e-5);
}

/// Every neutral cylinder length inside its stroke, and a design height off by ±20 mm, settles:
/// a shorter lifting cylinder raises the rear wheels clear of the ground at the first guess.
#[test]
fn every_neutral_length_in_the_stroke_settles() {
    let defaults = ChassisParameters::default();
    let lifts = [0.15, 0.2, 0.24, 0.2475, 0.249, 0.25];
    let drops = [0.32, 0.38, 0.48];
    for lift in lifts {
        for drop in drops {
            for height in [-0.02, 0.0, 0.02] {
                let parameters = ChassisParameters {
                    obstacle: flat(),
                    neutral_lift_length: lift,
                    neutral_drop_length: drop,
                    joint_design_height: defaults.joint_design_height + height,
                    ..ChassisParameters::default()
                };
                let chassis = build(&parameters);
                let inputs = ChassisInputs::driving(0.42);
                if let Err(e) = chassis.equilibrium(&inputs) {
                    panic!("lift {lift}, drop {drop}, height {height:+}: {e}");
                }
            }
        }
    }
}
