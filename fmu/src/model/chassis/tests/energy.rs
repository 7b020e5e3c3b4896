//! Energy conservation of the undamped, frictionless model.

use super::*;
use crate::model::tyre::Drive;

#[test]
fn energy_is_conserved_after_a_drop_onto_flat_ground() {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        drive: Drive::FreeRolling,
        ..ChassisParameters::default()
    };
    parameters.tyre.vertical_damping = 0.0;
    parameters.tyre.slip_stiffness = 0.0;
    parameters.tyre.cornering_stiffness = 0.0;
    parameters.tyre.free_rolling_resistance = 0.0;
    parameters.tyre.rolling_resistance = 0.0;
    let chassis = build(&parameters);
    let inputs = ChassisInputs::default();
    let mut state = settle(&chassis, &inputs);
    state.configuration.joint_position.z += 0.05;
    // A small pitch and roll disturbance so that every mode is excited.
    state.configuration.rear_angular_velocity = nalgebra::Vector3::new(0.05, -0.08, 0.0);
    state.configuration.joint_pitch_rate = 0.1;
    state.configuration.joint_roll_rate = -0.05;
    let energy = |s: &ChassisState| {
        chassis
            .mechanical_energy(s, &inputs)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let initial = energy(&state);
    let mut worst: f64 = 0.0;
    let mut airborne = false;
    for _ in 0..(10.0 / 0.0075_f64).round() as usize {
        chassis
            .advance(&mut state, &inputs, 0.0075)
            .unwrap_or_else(|e| panic!("{e}"));
        worst = worst.max((energy(&state) - initial).abs());
        let out = outputs(&chassis, &state, &inputs);
        airborne |= out.wheels.iter().all(|w| !w.contact);
    }
    assert!(airborne, "the drop must lift every wheel off at least once");
    assert!(
        worst < 1e-4 * initial,
        "energy drift {worst} J of {initial} J"
    );
    println!(
        "energy drift {worst:.3e} J of {initial:.1} J ({:.2e})",
        worst / initial
    );
}

#[test]
fn damping_dissipates() {
    // The same drop with the default tyre damping settles: the energy falls.
    let parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        drive: Drive::FreeRolling,
        ..ChassisParameters::default()
    };
    let chassis = build(&parameters);
    let inputs = ChassisInputs::default();
    let mut state = settle(&chassis, &inputs);
    let rest = chassis
        .mechanical_energy(&state, &inputs)
        .unwrap_or_else(|e| panic!("{e}"));
    state.configuration.joint_position.z += 0.05;
    let initial = chassis
        .mechanical_energy(&state, &inputs)
        .unwrap_or_else(|e| panic!("{e}"));
    chassis
        .advance(&mut state, &inputs, 3.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let later = chassis
        .mechanical_energy(&state, &inputs)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        later < initial - 0.9 * (initial - rest),
        "{rest} {initial} {later}"
    );
}
