//! A one-sided obstacle excites roll.

use super::scenarios::{scenario, OUTPUT_INTERVAL};
use super::*;

#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn left_only_obstacle_rolls_the_joint_and_transfers_load() {
    let mut parameters = scenario(0.42, LegMode::Locked, 0.1, DEFAULT_MAX_STEP);
    parameters.obstacle.full_width = false;
    let chassis = build(&parameters);
    let inputs = ChassisInputs::driving(0.42);
    let mut state = settle(&chassis, &inputs);
    let plateau = |x: f64| {
        let start = parameters.obstacle.start_x + 0.1 / parameters.obstacle.ramp_angle.tan();
        x > start + 0.02 && x < start + parameters.obstacle.top_length - 0.02
    };
    let (mut front_up_roll, mut middle_up_roll, mut middle_transfer) = (None, None, None);
    let mut peak_roll: f64 = 0.0;
    for _ in 0..(12.0 / OUTPUT_INTERVAL) as usize {
        chassis
            .advance(&mut state, &inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
        let out = outputs(&chassis, &state, &inputs);
        peak_roll = peak_roll.max(out.joint_roll.abs());
        let w = &out.wheels;
        if plateau(w[0].centre.x) && front_up_roll.is_none() {
            front_up_roll = Some(out.joint_roll);
        }
        if plateau(w[2].centre.x) && middle_up_roll.is_none() {
            middle_up_roll = Some(out.joint_roll);
            middle_transfer = Some((
                w[2].normal_force - w[3].normal_force,
                w[5].normal_force - w[4].normal_force,
            ));
        }
        // The right wheels stay on the flat right half.
        assert!(
            w[1].centre.y < 0.0 && w[3].centre.y < 0.0 && w[5].centre.y < 0.0,
            "{w:?}"
        );
    }
    let yaw = outputs(&chassis, &state, &inputs)
        .rear_frame
        .yaw
        .to_degrees();
    println!("heading change {yaw:.2}°");
    println!("roll with front-left up {front_up_roll:?}, middle-left up {middle_up_roll:?}, transfer {middle_transfer:?}, peak {peak_roll}");
    // Regression values, not an independent reference: the figures docs/chassis-model.md
    // quotes for this run (test table), pinned within ±10 % so that a change of the contact,
    // tyre or joint model that moves them shows; the signs are the physics.
    let within = |value: f64, documented: f64| (value - documented).abs() <= 0.1 * documented.abs();
    let front_up = front_up_roll
        .unwrap_or_else(|| panic!("the front-left wheel never reached the plateau"))
        .to_degrees();
    let middle_up = middle_up_roll
        .unwrap_or_else(|| panic!("the middle-left wheel never reached the plateau"))
        .to_degrees();
    let (middle, rear) = middle_transfer.unwrap_or_else(|| panic!("no load transfer recorded"));
    // Front-left wheel up: the front frame's left side rises relative to the rear (+roll).
    assert!(
        within(front_up, 4.0),
        "front-left up: {front_up}° (documented +4.0°)"
    );
    // Middle-left wheel up: the rear frame's left side rises, the front stays level (−roll).
    assert!(
        within(middle_up, -3.8),
        "middle-left up: {middle_up}° (documented −3.8°)"
    );
    // The raised corner and its diagonal (rear-right) carry more than their partners.
    assert!(
        within(middle, 2346.0),
        "middle-left transfer {middle} N (documented 2346 N)"
    );
    assert!(
        within(rear, 3667.0),
        "rear-right transfer {rear} N (documented 3667 N)"
    );
    assert!(
        state.configuration.joint_position.x > parameters.obstacle.start_x,
        "did not cross"
    );
}
