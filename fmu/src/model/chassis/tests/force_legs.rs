//! Force-driven legs (`legs.mode` = force, issue 14): the legs' own dynamics inside the vehicle.

use super::*;
use crate::model::tyre::Drive;

fn force_parameters() -> ChassisParameters {
    ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Force,
        ..ChassisParameters::default()
    }
}

/// The cylinder forces that hold the legs at `state` (the `leg[i].*Cylinder.force` outputs).
fn holding(chassis: &Chassis, state: &ChassisState, inputs: &ChassisInputs) -> [Cylinders; 4] {
    outputs(chassis, state, inputs).legs.map(|leg| Cylinders {
        lift: leg.lift_force,
        drop: leg.drop_force,
    })
}

/// Free flight high above the ground with the cylinders slack: the legs swing under gravity
/// and the inertial coupling, bounce off their undamped end stops, and the rear frame takes
/// every reaction; the total mechanical energy is conserved.
#[test]
fn in_free_flight_the_swinging_legs_conserve_the_energy() {
    let mut parameters = force_parameters();
    parameters.cylinder_stops.damping = 0.0;
    parameters.drive = Drive::FreeRolling;
    let chassis = build(&parameters);
    let inputs = ChassisInputs::default();
    let mut state = settle(&chassis, &inputs);
    let configuration = &mut state.configuration;
    configuration.joint_position.z += 5.0;
    configuration.rear_angular_velocity = nalgebra::Vector3::new(0.3, -0.4, 0.2);
    configuration.joint_velocity = nalgebra::Vector3::new(0.5, 0.1, 2.0);
    configuration.joint_pitch_rate = 0.2;
    for (leg, coordinates) in configuration.leg_coordinates.iter_mut().enumerate() {
        coordinates.theta1_rate = 0.5 - 0.3 * leg as f64;
        coordinates.phi_rate = -0.6 + 0.4 * leg as f64;
    }
    let energy = |s: &ChassisState| {
        chassis
            .mechanical_energy(s, &inputs)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let initial = energy(&state);
    // The kinetic energy at the start: what gravity, the legs and their stops exchange.
    let mut at_rest = state;
    let rest = &mut at_rest.configuration;
    rest.rear_angular_velocity = nalgebra::Vector3::zeros();
    rest.joint_velocity = nalgebra::Vector3::zeros();
    rest.joint_pitch_rate = 0.0;
    for coordinates in rest.leg_coordinates.iter_mut() {
        coordinates.theta1_rate = 0.0;
        coordinates.phi_rate = 0.0;
    }
    let kinetic = initial - energy(&at_rest);
    let (mut worst, mut kinetic_scale): (f64, f64) = (0.0, 0.0);
    let mut stops_reached = false;
    let geometry = &parameters.leg_geometry;
    for _ in 0..(0.6 / 0.0075_f64).round() as usize {
        chassis
            .advance(&mut state, &inputs, 0.0075)
            .unwrap_or_else(|e| panic!("{e}"));
        worst = worst.max((energy(&state) - initial).abs());
        let out = outputs(&chassis, &state, &inputs);
        assert!(out.wheels.iter().all(|w| !w.contact), "in the air");
        stops_reached |= out.legs.iter().any(|leg| {
            !geometry.lift_stroke.contains(leg.lift_length)
                || !geometry.drop_stroke.contains(leg.drop_length)
        });
        let speeds = out
            .legs
            .iter()
            .map(|l| l.lift_rate.abs() + l.drop_rate.abs());
        kinetic_scale = kinetic_scale.max(speeds.fold(0.0, f64::max));
    }
    println!(
        "energy drift {worst:.3e} J, {:.2e} of the initial kinetic energy {kinetic:.1} J; fastest \
         cylinder {kinetic_scale:.3} m/s",
        worst / kinetic
    );
    assert!(stops_reached, "the legs must swing onto their end stops");
    assert!(kinetic_scale > 0.05, "the legs must move: {kinetic_scale}");
    // The bound of the frames' own drop test (`energy`), relative to the energy in motion;
    // the drift falls with the tolerance (3.5·10⁻³ J at 10⁻⁷, from the stiff stops' kinks).
    assert!(
        worst < 1e-4 * kinetic,
        "energy drift {worst} J of {kinetic} J"
    );
}

/// A static start: the equilibrium at the neutral pose at rest, and the cylinder forces the
/// outputs report, applied as the inputs, hold every leg still.
#[test]
fn the_reported_holding_forces_keep_the_legs_still() {
    let chassis = build(&force_parameters());
    let mut inputs = ChassisInputs::default();
    let mut state = settle(&chassis, &inputs);
    inputs.cylinder_forces = holding(&chassis, &state, &inputs);
    let start = state.configuration;
    for cylinders in &inputs.cylinder_forces {
        // MODEL.md §4.4: about 4.2 kN and 3.4 kN at 1/6 of the vehicle's weight per wheel.
        assert!(
            cylinders.lift > 1000.0 && cylinders.drop > 1000.0,
            "{cylinders:?}"
        );
    }
    chassis
        .advance(&mut state, &inputs, 2.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut worst: f64 = 0.0;
    for (now, then) in state
        .configuration
        .leg_coordinates
        .iter()
        .zip(&start.leg_coordinates)
    {
        worst = worst
            .max((now.theta1 - then.theta1).abs())
            .max((now.phi - then.phi).abs());
    }
    let sink = (state.configuration.joint_position - start.joint_position).norm();
    println!("largest leg angle change {worst:.3e} rad, J moved {sink:.3e} m in 2 s");
    assert!(worst < 1e-6, "the legs moved by {worst} rad");
    assert!(sink < 1e-6, "the vehicle moved by {sink} m");
    // Without them (the cylinders slack) the legs fold up under the load.
    let mut slack = settle(&chassis, &ChassisInputs::default());
    chassis
        .advance(&mut slack, &ChassisInputs::default(), 0.05)
        .unwrap_or_else(|e| panic!("{e}"));
    let moved = slack
        .configuration
        .leg_coordinates
        .iter()
        .zip(&start.leg_coordinates)
        .map(|(a, b)| (a.phi - b.phi).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "slack cylinders must let the legs move: {moved}"
    );
}

/// At a static start the holding forces are MODEL.md §4.4's static cylinder forces under the
/// wheel load and the leg's weight: what the kinematic modes' force outputs give at the same
/// equilibrium.
#[test]
fn the_holding_forces_at_rest_are_the_static_cylinder_forces() {
    let force = build(&force_parameters());
    let locked = build(&ChassisParameters {
        leg_mode: LegMode::Locked,
        ..force_parameters()
    });
    let inputs = ChassisInputs::default();
    let force_state = settle(&force, &inputs);
    let locked_state = settle(&locked, &inputs);
    let held = outputs(&force, &force_state, &inputs);
    let quasi_static = outputs(&locked, &locked_state, &inputs);
    for (a, b) in held.legs.iter().zip(&quasi_static.legs) {
        assert!(
            (a.lift_force - b.lift_force).abs() < 1e-6 * b.lift_force.abs(),
            "{a:?} {b:?}"
        );
        assert!(
            (a.drop_force - b.drop_force).abs() < 1e-6 * b.drop_force.abs(),
            "{a:?} {b:?}"
        );
        assert!((a.lift_length - b.lift_length).abs() < 1e-12, "{a:?} {b:?}");
        assert!((a.drop_length - b.drop_length).abs() < 1e-12, "{a:?} {b:?}");
    }
    // The same equilibrium: the vehicle's mass and centre are those of the other modes.
    let dz = (force_state.configuration.joint_position - locked_state.configuration.joint_position)
        .norm();
    assert!(dz < 1e-9, "{dz}");
}

/// `solver.mode` = fixed step with force legs: a `solver.maxStep` the end stops' light mode
/// makes unstable for RK4 (its fastest root −6150 s⁻¹ at the neutral pose, faster at the folded
/// stroke ends: h ≤ 0.38 ms with the default stops) is refused at initialization naming it (before, 7.5 ms flipped a frame after 23 ms with slack
/// cylinders and sank a wheel after 0.15 s with held ones); a shorter one integrates the legs
/// falling onto their stops to the pose the variable-step mode finds.
#[test]
fn fixed_steps_too_long_for_the_end_stops_are_refused() {
    let fixed = |max_step: f64| ChassisParameters {
        solver_mode: SolverMode::FixedStep,
        max_step,
        ..force_parameters()
    };
    for max_step in [super::super::DEFAULT_MAX_STEP, 0.001, 0.0005, 0.00039] {
        match Chassis::new(&fixed(max_step)) {
            Err(error) => {
                assert_eq!(error.name, "solver.maxStep", "{error}");
                assert!(error.to_string().contains("0.38 ms"), "{error}");
            }
            Ok(_) => panic!("solver.maxStep = {max_step} s accepted"),
        }
    }
    // Only this combination: the variable-step mode and the other leg modes keep 7.5 ms.
    assert!(Chassis::new(&fixed(0.00038)).is_ok());
    assert!(Chassis::new(&force_parameters()).is_ok());
    assert!(Chassis::new(&ChassisParameters {
        leg_mode: LegMode::Locked,
        ..fixed(super::super::DEFAULT_MAX_STEP)
    })
    .is_ok());
    // Slack cylinders: the legs fold onto their stops within 1.5 s.
    let end_pose = |parameters: &ChassisParameters| {
        let chassis = build(parameters);
        let inputs = ChassisInputs::default();
        let mut state = settle(&chassis, &inputs);
        for _ in 0..200 {
            chassis
                .step(&mut state, &inputs, 0.0075)
                .unwrap_or_else(|e| panic!("{e}"));
        }
        state.configuration.leg_coordinates
    };
    let neutral_theta1 = build(&force_parameters()).neutral_pose.theta1;
    let reference = end_pose(&force_parameters());
    let fixed_end = end_pose(&fixed(0.0002));
    for (a, b) in fixed_end.iter().zip(&reference) {
        assert!((a.theta1 - b.theta1).abs() < 1e-4, "{a:?} against {b:?}");
        assert!((a.phi - b.phi).abs() < 1e-4, "{a:?} against {b:?}");
        assert!((b.theta1 - neutral_theta1).abs() > 0.1, "the legs fold");
    }
}

/// The rough-ground start where the creep search stalls (the pose at rest, issue 13) gives the
/// force-driven legs the start of every other mode: the same frames' pose as with locked legs
/// (the whole vehicle's mass distribution is the same at the neutral pose), the legs at their
/// neutral coordinates at rest and the cylinder lengths the neutral ones.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn the_pose_at_rest_start_is_the_locked_legs_one() {
    use super::rough::{rough_chassis, STALLED_STARTS};
    for (class, seed) in STALLED_STARTS {
        let locked = rough_chassis(class, seed, 0.8);
        let force = Chassis::new(&ChassisParameters {
            leg_mode: LegMode::Force,
            ..*locked.parameters()
        })
        .unwrap_or_else(|e| panic!("{e}"))
        .with_layers(&[crate::model::terrain::LayerSpec::Rough { class, seed }])
        .unwrap_or_else(|e| panic!("{e}"));
        let inputs = ChassisInputs::driving(1.0);
        let a = locked
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{class:?} {seed}: {e}"));
        let b = force
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{class:?} {seed}: {e}"));
        let (a, b) = (&a.configuration, &b.configuration);
        let moved = (a.joint_position - b.joint_position).norm();
        let turned = a.rear_orientation.angle_to(&b.rear_orientation);
        println!("{class:?} {seed}: J {moved:.3e} m, rear frame {turned:.3e} rad apart");
        assert!(moved < 1e-6 && turned < 1e-6, "{class:?} {seed}");
        assert!(
            (a.joint_pitch - b.joint_pitch).abs() < 1e-6,
            "{class:?} {seed}"
        );
        assert_eq!(b.leg_coordinates, force.neutral_leg_coordinates());
        assert_eq!(b.cylinders, a.cylinders);
    }
}

/// End stops engaged in force mode are reported like the kinematic modes' stroke stops (a
/// notice from the FMU, once per engagement), but not a cylinder that sits within rounding of
/// its stroke end: the holding forces keep the lift cylinders at the default neutral L1, which
/// is the lift stroke's end.
#[test]
fn an_engaged_end_stop_is_reported_once() {
    let chassis = build(&force_parameters());
    let mut inputs = ChassisInputs::default();
    let mut state = settle(&chassis, &inputs);
    inputs.cylinder_forces = holding(&chassis, &state, &inputs);
    let events = |state: &mut ChassisState, inputs: &ChassisInputs| {
        let mut count = StopFlags::default();
        for _ in 0..40 {
            let report = chassis
                .advance(state, inputs, 0.0075)
                .unwrap_or_else(|e| panic!("{e}"));
            for (total, new) in count
                .lift
                .iter_mut()
                .chain(count.drop.iter_mut())
                .zip(report.new_stops.lift.iter().chain(&report.new_stops.drop))
            {
                *total |= *new;
            }
        }
        count
    };
    // Held at the neutral pose: the lift cylinders on their stroke end, the stops idle.
    let held = events(&mut state, &inputs);
    assert!(!held.any(), "{held:?}");
    // Leg 1's lift cylinder pushed 2 kN beyond its holding force runs onto its stop.
    inputs.cylinder_forces[0].lift += 2000.0;
    let pushed = events(&mut state, &inputs);
    let expected = StopFlags {
        lift: [true, false, false, false],
        drop: [false; 4],
    };
    assert_eq!(pushed, expected);
    assert_eq!(state.stops, expected);
    let overtravel =
        state.configuration.cylinders[0].lift - force_parameters().leg_geometry.lift_stroke.max;
    // 2 kN on the 10⁷ N/m stop: 0.2 mm.
    assert!((overtravel - 2e-4).abs() < 2e-5, "{overtravel}");
}
