//! The physical ports of issue 14: the crane mount's wrench and payload, the wheel-torque drive.

use nalgebra::Vector3;

use super::*;
use crate::model::tyre::Drive;

/// Linear momentum and angular momentum about the world origin (world axes) of the frames and
/// the wheel rotors' spins.
fn momenta(
    chassis: &Chassis,
    state: &ChassisState,
    inputs: &ChassisInputs,
) -> (Vector3<f64>, Vector3<f64>) {
    chassis
        .with_evaluation(state, inputs, |evaluation| {
            let frames = &evaluation.frames;
            let rear = chassis.rear_inertia.momentum(&frames.rear_velocity);
            let front = chassis.front_inertia.momentum(&frames.front_velocity);
            let linear = frames.rear_rotation * rear.force + frames.front_rotation * front.force;
            let mut about_joint =
                frames.rear_rotation * rear.moment + frames.front_rotation * front.moment;
            for (wheel, spin) in evaluation
                .wheels
                .iter()
                .zip(state.configuration.wheel_spins)
            {
                let rotation = match wheel.carrier {
                    kinematics::Carrier::Front => &frames.front_rotation,
                    kinematics::Carrier::Rear => &frames.rear_rotation,
                };
                about_joint += rotation.column(1) * (chassis.parameters.wheel_spin_inertia * spin);
            }
            let joint = state.configuration.joint_position;
            (linear, about_joint + joint.cross(&linear))
        })
        .unwrap_or_else(|e| panic!("{e}"))
}

/// In free flight without gravity the port inputs alone change the momenta: the linear one by
/// the crane force's impulse, the angular one (about the world origin) by the crane torque's and
/// the moment of the force at the moving mount; the drive torques only exchange angular
/// momentum between the wheels and the frames (their reaction on the carriers).
#[test]
fn in_free_flight_the_ports_change_the_momenta_by_their_impulses() {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        drive: Drive::Torque,
        gravity: 0.0,
        ..ChassisParameters::default()
    };
    parameters.crane.payload_mass = 300.0;
    parameters.crane.position = Vector3::new(-2.2, 0.3, 0.5);
    let chassis = build(&parameters);
    let inputs = ChassisInputs {
        drive_speed: 0.0,
        crane_force: Vector3::new(120.0, -80.0, 200.0),
        crane_torque: Vector3::new(30.0, 60.0, -40.0),
        drive_torques: [40.0, 40.0, -25.0, 35.0, 20.0, -30.0],
        ..ChassisInputs::default()
    };
    let mut state = settle(&chassis, &ChassisInputs::default());
    state.configuration.joint_position.z += 1.0;
    let (linear0, angular0) = momenta(&chassis, &state, &inputs);
    let step: f64 = 0.0025;
    let steps = 400;
    let mut impulse_moment = Vector3::zeros();
    let mount = |s: &ChassisState| outputs(&chassis, s, &inputs).crane_mount_position;
    for _ in 0..steps {
        let start = mount(&state);
        chassis
            .advance(&mut state, &inputs, 0.5 * step)
            .unwrap_or_else(|e| panic!("{e}"));
        let middle = mount(&state);
        chassis
            .advance(&mut state, &inputs, 0.5 * step)
            .unwrap_or_else(|e| panic!("{e}"));
        let end = mount(&state);
        let arm = (start + middle * 4.0 + end) / 6.0;
        impulse_moment += (arm.cross(&inputs.crane_force) + inputs.crane_torque) * step;
    }
    let duration = step * f64::from(steps);
    let out = outputs(&chassis, &state, &inputs);
    assert!(
        out.wheels.iter().all(|w| !w.contact),
        "the vehicle must stay airborne"
    );
    let (linear1, angular1) = momenta(&chassis, &state, &inputs);
    let linear_error = (linear1 - linear0 - inputs.crane_force * duration).norm();
    let angular_error = (angular1 - angular0 - impulse_moment).norm();
    // The wheels spin up against the frames: the drive torques did move angular momentum.
    let spin_momentum: f64 = state
        .configuration
        .wheel_spins
        .iter()
        .map(|w| (w * parameters.wheel_spin_inertia).abs())
        .sum();
    println!(
        "linear momentum error {linear_error:.3e} N·s of {:.1}, angular {angular_error:.3e} N·m·s \
         of {:.1} (wheel spins {spin_momentum:.1} N·m·s)",
        (inputs.crane_force * duration).norm(),
        impulse_moment.norm()
    );
    assert!(spin_momentum > 10.0, "{spin_momentum}");
    assert!(linear_error < 1e-6 * (inputs.crane_force * duration).norm());
    assert!(angular_error < 1e-9 * impulse_moment.norm().max(spin_momentum));
}

/// A crane payload is its weight at the mount: the equilibrium with `crane.payload.mass` equals
/// the one with that weight applied as `crane.force.z` (the inertia differs, the statics not),
/// and the ground carries the whole mass.
#[test]
fn a_payload_weighs_as_much_as_its_weight_applied_at_the_mount() {
    let payload = 300.0;
    let mount = Vector3::new(-2.1, 0.25, 0.45);
    let base = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        ..ChassisParameters::default()
    };
    let mut loaded = base;
    loaded.crane.payload_mass = payload;
    loaded.crane.position = mount;
    let mut pulled = base;
    pulled.crane.position = mount;
    let loaded_chassis = build(&loaded);
    let pulled_chassis = build(&pulled);
    let still = ChassisInputs::driving(0.42);
    let pulling = ChassisInputs {
        crane_force: Vector3::new(0.0, 0.0, -payload * base.gravity),
        ..still
    };
    let with_payload = settle(&loaded_chassis, &still);
    let with_force = settle(&pulled_chassis, &pulling);
    let loads = |chassis: &Chassis, state: &ChassisState, inputs: &ChassisInputs| {
        outputs(chassis, state, inputs)
            .wheels
            .map(|wheel| wheel.normal_force)
    };
    let a = loads(&loaded_chassis, &with_payload, &still);
    let b = loads(&pulled_chassis, &with_force, &pulling);
    let total: f64 = a.iter().sum();
    let expected = (base.front_frame.mass + base.rear_frame.mass + payload) * base.gravity;
    assert!(
        (total - expected).abs() < 1e-6 * expected,
        "{total} vs {expected}"
    );
    for (wheel, (a, b)) in a.iter().zip(&b).enumerate() {
        assert!((a - b).abs() < 1e-6 * expected, "wheel {wheel}: {a} vs {b}");
    }
    // Off the centre line, the payload loads the rear frame's left wheels more (the front axle
    // hangs on the passive roll joint and carries no roll moment).
    assert!(a[2] > a[3] + 100.0 && a[4] > a[5] + 100.0, "{a:?}");
    // The mount's outputs: on the rear frame at rest, moving with it at the drive speed.
    let out = outputs(&loaded_chassis, &with_payload, &still);
    let rotation = with_payload.configuration.rear_orientation;
    let expected_position = with_payload.configuration.joint_position + rotation * mount;
    assert!((out.crane_mount_position - expected_position).norm() < 1e-12);
    assert!((out.crane_mount_velocity - Vector3::new(0.42, 0.0, 0.0)).norm() < 1e-9);
}

/// The torque drive with a speed controller in place of the ideal speed control: per wheel a
/// PI controller on the wheel's circumferential speed relative to its carrier, sampled every
/// communication step as a master would, reproduces the ideal speed control's P1 peak joint
/// pitch within 0.5° (issue 14).
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn a_speed_controller_on_the_wheel_torques_reproduces_the_ideal_p1_peak() {
    use super::scenarios::{run, scenario, OUTPUT_INTERVAL};
    let speed = 0.42;
    let ideal = run(
        &scenario(speed, LegMode::Locked, 0.1, DEFAULT_MAX_STEP),
        speed,
        15.0,
    )
    .peak_pitch
    .to_degrees();
    let parameters = ChassisParameters {
        drive: Drive::Torque,
        ..scenario(speed, LegMode::Locked, 0.1, DEFAULT_MAX_STEP)
    };
    let chassis = build(&parameters);
    let radius = parameters.tyre.radius;
    // Gains (N·m per m/s, N·m per m): the wheel's time constant J/(K_p·r) = 11 ms ≈ 1.5
    // communication steps, the integral time K_p/K_i = 0.1 s.
    let (proportional, integral) = (200.0, 2000.0);
    let mut inputs = ChassisInputs::driving(speed);
    let mut state = settle(&chassis, &inputs);
    let first = outputs(&chassis, &state, &inputs);
    let mut integrals = [0.0; WHEEL_COUNT];
    let mut peak: f64 = 0.0;
    let mut worst_speed_error: f64 = 0.0;
    let mut out = first;
    for _ in 0..(15.0 / OUTPUT_INTERVAL).round() as usize {
        for ((torque, integral_error), wheel) in inputs
            .drive_torques
            .iter_mut()
            .zip(&mut integrals)
            .zip(&out.wheels)
        {
            let error = speed - wheel.angular_velocity * radius;
            worst_speed_error = worst_speed_error.max(error.abs());
            *integral_error += error * OUTPUT_INTERVAL;
            *torque = proportional * error + integral * *integral_error;
        }
        chassis
            .advance(&mut state, &inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
        out = outputs(&chassis, &state, &inputs);
        peak = peak.max((out.joint_pitch - first.joint_pitch).abs());
    }
    let peak = peak.to_degrees();
    println!(
        "P1 peak joint pitch: ideal speed control {ideal:.4}°, PI on the wheel torques \
         {peak:.4}° (largest wheel-speed error {worst_speed_error:.4} m/s)"
    );
    assert!(
        state.configuration.joint_position.x > 5.0,
        "the vehicle must cross"
    );
    assert!((peak - ideal).abs() < 0.5, "{peak}° vs {ideal}°");
}
