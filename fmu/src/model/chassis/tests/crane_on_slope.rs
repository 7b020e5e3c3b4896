//! Issue 14's crane payload on issue 13's cross slope: a 300 kg payload at a crane mount behind
//! the rear axle raises the barycentre and so the lateral load transfer on a 10° cross slope, by
//! what the static moment balance of a rigid vehicle says.

use super::*;
use crate::model::terrain::BasePlane;

/// The payload (kg) and the cross slope (°) of the example.
const PAYLOAD: f64 = 300.0;
const CROSS_SLOPE_DEGREES: f64 = 10.0;

/// The static-check tyre of the slope statics (μ = 0.8, C_α = 20 000 N/rad), legs locked, a
/// payload of `payload` kg at the crane mount `mount_x` m behind J.
fn loaded(cross_degrees: f64, payload: f64, mount_x: f64) -> ChassisParameters {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        terrain_plane: BasePlane {
            grade: 0.0,
            cross_slope: cross_degrees.to_radians(),
        },
        ..ChassisParameters::default()
    };
    parameters.tyre.friction = 0.8;
    parameters.tyre.cornering_stiffness = 20_000.0;
    parameters.crane.payload_mass = payload;
    parameters.crane.position.x = mount_x;
    parameters
}

/// The whole vehicle's barycentre height above flat ground in its own equilibrium (m), payload
/// included (the rear frame's outputs are its barycentre with the payload).
fn barycentre_height(parameters: &ChassisParameters) -> f64 {
    let chassis = build(parameters);
    let inputs = ChassisInputs::driving(0.0);
    let state = settle(&chassis, &inputs);
    let out = outputs(&chassis, &state, &inputs);
    let front = chassis.parameters().front_frame.mass;
    let rear = chassis.mass() - front;
    (front * out.front_frame.z + rear * out.rear_frame.z) / chassis.mass()
}

/// Where the example mounts the crane: 0.3 m behind the rear axle (whose wheels are 2.100 m
/// behind J in the design pose), at the default height 0.30 m above J.
const MOUNT_X: f64 = -2.4;

/// The lateral load transfer after 2 s of creep on the cross slope, held at drive speed 0.
fn held_lateral_load_transfer(parameters: &ChassisParameters) -> f64 {
    let chassis = build(parameters);
    let inputs = ChassisInputs::driving(0.0);
    let mut state = settle(&chassis, &inputs);
    chassis
        .advance(&mut state, &inputs, 2.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let out = outputs(&chassis, &state, &inputs);
    assert!(out.wheels.iter().all(|w| w.contact), "{:?}", out.wheels);
    out.lateral_load_transfer
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn a_crane_payload_on_a_cross_slope_moves_load_downhill_as_the_moment_balance_says() {
    // The mount lies behind the rear axle.
    let chassis = build(&loaded(0.0, 0.0, MOUNT_X));
    let inputs = ChassisInputs::driving(0.0);
    let state = settle(&chassis, &inputs);
    let joint_x = state.configuration.joint_position.x;
    let rear_axle = outputs(&chassis, &state, &inputs)
        .wheels
        .iter()
        .map(|wheel| wheel.centre.x - joint_x)
        .fold(f64::INFINITY, f64::min);
    assert!(MOUNT_X < rear_axle - 0.2, "rear axle {rear_axle} m");

    let half_track = ChassisParameters::default().half_track;
    let tan_phi = CROSS_SLOPE_DEGREES.to_radians().tan();
    let [bare, laden] = [0.0, PAYLOAD].map(|payload| {
        let height = barycentre_height(&loaded(0.0, payload, MOUNT_X));
        let transfer = held_lateral_load_transfer(&loaded(CROSS_SLOPE_DEGREES, payload, MOUNT_X));
        (height, transfer)
    });
    // A rigid vehicle's static moment balance about the downhill wheels' line: the slope's
    // downhill weight component W·sin φ at the barycentre height h against the normal forces'
    // difference over the track 2b: LTR = −(h/b)·tan φ.
    let rigid = |height: f64| -(height / half_track) * tan_phi;
    let change = laden.1 - bare.1;
    let rigid_change = rigid(laden.0) - rigid(bare.0);
    println!(
        "{CROSS_SLOPE_DEGREES}° cross slope, {PAYLOAD} kg at x = {MOUNT_X} m (rear axle at \
         {rear_axle:.3} m): barycentre {:.4} → {:.4} m; LTR {:.4} → {:.4} (change {change:+.4}) \
         against the rigid {:.4} → {:.4} (change {rigid_change:+.4})",
        bare.0,
        laden.0,
        bare.1,
        laden.1,
        rigid(bare.0),
        rigid(laden.0)
    );
    // More load downhill with the payload, by the rigid balance's change within 10 %.
    assert!(change < 0.0, "{change}");
    assert!(
        (change - rigid_change).abs() < 0.1 * rigid_change.abs(),
        "change {change} against the rigid {rigid_change}"
    );
    assert!((laden.1 - rigid(laden.0)).abs() < 0.04, "{laden:?}");
}
