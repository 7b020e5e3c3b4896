//! Energy conservation of the undamped, frictionless model.

use super::*;
use crate::model::chassis::{LegOutputs, PowerFlows};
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

/// The inputs of the power-consistency run at time `t`: every port driven, each by its own
/// pattern (piecewise constant over a communication step, as a master holds them).
fn driven_ports(t: f64) -> ChassisInputs {
    use std::f64::consts::TAU;
    let wave = |period: f64, phase: f64| (TAU * t / period + phase).sin();
    ChassisInputs {
        drive_speed: 0.42,
        crane_force: nalgebra::Vector3::new(
            300.0 * wave(1.7, 0.0),
            400.0 * wave(2.3, 1.0),
            -500.0 + 800.0 * wave(1.1, 0.5),
        ),
        crane_torque: nalgebra::Vector3::new(
            600.0 * wave(0.9, 0.0),
            200.0 * wave(1.3, 2.0),
            80.0 * wave(2.0, 0.3),
        ),
        drive_torques: std::array::from_fn(|wheel| {
            8.0 + 30.0 * wave(3.0 + 0.4 * wheel as f64, 0.7 * wheel as f64)
        }),
        ..ChassisInputs::default()
    }
}

/// Power consistency (issue 14): over a run with every port driven (crane force and torque at
/// the mount with a 300 kg payload, six wheel torques), the work of the port inputs equals the
/// change of the mechanical energy plus what the tyres and the joint stops dissipate.
#[test]
fn port_work_balances_energy_and_dissipation() {
    port_balance(0.0, 0.0, false);
}

/// The same balance with force-driven legs (`legs.mode` = force): the eight cylinder ports'
/// work F·L̇ joins the crane's and the drives', the legs' bodies join the energy and their end
/// stops the dissipation.
#[test]
fn port_work_balances_energy_and_dissipation_with_force_driven_legs() {
    port_balance(0.0, 0.0, true);
}

/// The same balance on a base plane inclined both ways (issue 13's tilted-disk contact, whose
/// depth also changes as the wheel plane turns with its carrier).
#[test]
fn port_work_balances_energy_and_dissipation_on_a_slope() {
    port_balance(5.0, 5.0, false);
}

/// The cylinder forces of the force-legs balance at `t` for the legs' state `legs` (the
/// outputs at the communication point): the forces that held the legs at the start, a wave per
/// cylinder (the lift cylinders' pushes drive them onto their end stops at the neutral length,
/// which is the lift stroke's end), and a soft position loop toward the neutral lengths that
/// keeps the wheels under the vehicle while the crane and the drives load it.
fn driven_cylinders(
    hold: &[Cylinders; crate::model::chassis::LEG_COUNT],
    legs: &[LegOutputs; crate::model::chassis::LEG_COUNT],
    neutral: Cylinders,
    t: f64,
) -> [Cylinders; crate::model::chassis::LEG_COUNT] {
    use std::f64::consts::TAU;
    let (stiffness, damping) = (3.0e4, 500.0);
    std::array::from_fn(|leg| {
        let phase = 0.9 * leg as f64;
        let base = hold.get(leg).copied().unwrap_or_default();
        let now = legs.get(leg).copied().unwrap_or_default();
        Cylinders {
            lift: base.lift + 400.0 * (TAU * t / 1.3 + phase).sin()
                - stiffness * (now.lift_length - neutral.lift)
                - damping * now.lift_rate,
            drop: base.drop + 250.0 * (TAU * t / 0.8 + phase).sin()
                - stiffness * (now.drop_length - neutral.drop)
                - damping * now.drop_rate,
        }
    })
}

fn port_balance(grade_degrees: f64, cross_degrees: f64, force_legs: bool) {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: if force_legs {
            LegMode::Force
        } else {
            LegMode::Locked
        },
        drive: Drive::Torque,
        terrain_plane: crate::model::terrain::BasePlane {
            grade: grade_degrees.to_radians(),
            cross_slope: cross_degrees.to_radians(),
        },
        ..ChassisParameters::default()
    };
    if grade_degrees != 0.0 || cross_degrees != 0.0 {
        // The slope work's tyre (issue 13), so that the held start creeps slowly.
        parameters.tyre.friction = 0.8;
        parameters.tyre.cornering_stiffness = 20_000.0;
    }
    parameters.crane.payload_mass = 300.0;
    parameters.crane.position = nalgebra::Vector3::new(-2.2, 0.2, 0.4);
    // A roll stop that the crane torque engages, so that its spring and damper take part.
    parameters.roll_stop.enabled = true;
    parameters.roll_stop.limit = 0.01_f64.to_radians();
    let chassis = build(&parameters);
    let mut state = settle(&chassis, &driven_ports(0.0));
    let hold: [Cylinders; crate::model::chassis::LEG_COUNT] = if force_legs {
        outputs(&chassis, &state, &driven_ports(0.0))
            .legs
            .map(|leg| Cylinders {
                lift: leg.lift_force,
                drop: leg.drop_force,
            })
    } else {
        Default::default()
    };
    let neutral = Cylinders {
        lift: parameters.neutral_lift_length,
        drop: parameters.neutral_drop_length,
    };
    let driven_ports = |t: f64, state: &ChassisState| {
        let mut inputs = driven_ports(t);
        if force_legs {
            let legs = outputs(&chassis, state, &inputs).legs;
            inputs.cylinder_forces = driven_cylinders(&hold, &legs, neutral, t);
        }
        inputs
    };
    let energy = |s: &ChassisState, inputs: &ChassisInputs| {
        chassis
            .mechanical_energy(s, inputs)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let flows = |s: &ChassisState, inputs: &ChassisInputs| {
        chassis
            .power_flows(s, inputs)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    // The position loop on the light rotary structures (J_D = 0.05 kg·m²) needs a short
    // communication step (a sampled damper is stable for c·Δt/m well below 1).
    let step: f64 = if force_legs { 0.001 } else { 0.0075 };
    let initial = energy(&state, &driven_ports(0.0, &state));
    let (mut work, mut gross_work, mut tyres, mut stops) = (0.0, 0.0, 0.0, 0.0);
    let mut stop_engaged = false;
    let steps = (6.0 / step).round() as usize;
    for index in 0..steps {
        let inputs = driven_ports(index as f64 * step, &state);
        // Simpson's rule over each communication step (the inputs are held, the power is
        // smooth within it: every wheel stays on the flat ground).
        let mut samples = [PowerFlows::default(); 3];
        if let Some(first) = samples.first_mut() {
            *first = flows(&state, &inputs);
        }
        for sample in samples.iter_mut().skip(1) {
            chassis
                .advance(&mut state, &inputs, 0.5 * step)
                .unwrap_or_else(|e| panic!("{e}"));
            *sample = flows(&state, &inputs);
        }
        let simpson = |get: fn(&PowerFlows) -> f64| {
            let [a, b, c] = samples.map(|s| get(&s));
            step / 6.0 * (a + 4.0 * b + c)
        };
        work += simpson(|f| f.crane + f.drives + f.legs);
        gross_work += simpson(|f| (f.crane + f.drives).abs() + f.legs.abs());
        tyres += simpson(|f| f.tyre_dissipation);
        stops += simpson(|f| f.stop_dissipation);
        stop_engaged |= samples.iter().any(|s| s.stop_dissipation > 0.0);
        let out = outputs(&chassis, &state, &inputs);
        assert!(
            out.wheels.iter().all(|w| w.contact),
            "every wheel stays on the ground at t = {}: {:?}",
            state.configuration.time,
            out.legs
        );
    }
    let last = driven_ports(steps as f64 * step, &state);
    let change = energy(&state, &last) - initial;
    let residual = work - change - tyres - stops;
    println!(
        "port work {work:.3} J (gross {gross_work:.1} J), energy change {change:.3} J, tyre \
         dissipation {tyres:.3} J, stop dissipation {stops:.4} J, residual {residual:.3e} J \
         ({:.2e} of the port work)",
        residual / work
    );
    assert!(stop_engaged, "the roll stop must engage");
    assert!(tyres > 0.0 && stops > 0.0, "{tyres} {stops}");
    assert!(
        residual.abs() < 1e-3 * work.abs(),
        "residual {residual} J of {work} J"
    );
}
