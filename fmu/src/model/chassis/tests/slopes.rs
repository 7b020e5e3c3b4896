//! Statics on the base plane (issue 13): a grade and a cross slope, the vehicle held at drive
//! speed 0 and creeping steadily (the paper's tyre has no static friction).

use super::*;
use crate::model::chassis::dynamics::Evaluation;
use crate::model::terrain::{surface_normal, BasePlane};

/// The static-check tyre: μ = 0.8 and C_α = 20 000 N/rad, so that the creep is slow.
fn on_plane(grade_degrees: f64, cross_degrees: f64) -> ChassisParameters {
    let mut parameters = ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::Locked,
        terrain_plane: BasePlane {
            grade: grade_degrees.to_radians(),
            cross_slope: cross_degrees.to_radians(),
        },
        ..ChassisParameters::default()
    };
    parameters.tyre.friction = 0.8;
    parameters.tyre.cornering_stiffness = 20_000.0;
    parameters
}

/// Σ normal forces and |Σ tangential force| (in the plane's tangent plane) at `state`.
fn ground_force_split(
    chassis: &Chassis,
    state: &ChassisState,
    inputs: &ChassisInputs,
) -> (f64, f64) {
    let mut work = Evaluation::blank(chassis);
    chassis
        .evaluate(&state.configuration, 0.0, inputs, &mut work)
        .unwrap_or_else(|e| panic!("{e}"));
    let plane = chassis.parameters().terrain_plane;
    let normal = surface_normal(plane.grade.tan(), plane.cross_slope.tan());
    let total: nalgebra::Vector3<f64> = work.ground_forces.iter().sum();
    let along_normal = total.dot(&normal);
    let normal_sum: f64 = work.normal_forces.iter().sum();
    // Every contact's normal is the plane's: Σ F_n is the normal component of the total.
    assert!(
        (normal_sum - along_normal).abs() < 1e-6 * normal_sum,
        "{normal_sum} vs {along_normal}"
    );
    (normal_sum, (total - normal * along_normal).norm())
}

/// Settles on the plane, lets it creep for `seconds`, returns the chassis, state and inputs.
fn creep(parameters: &ChassisParameters, seconds: f64) -> (Chassis, ChassisState, ChassisInputs) {
    let chassis = build(parameters);
    let inputs = ChassisInputs::driving(0.0);
    let mut state = settle(&chassis, &inputs);
    chassis
        .advance(&mut state, &inputs, seconds)
        .unwrap_or_else(|e| panic!("{e}"));
    (chassis, state, inputs)
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn on_a_grade_the_tyres_carry_the_weight_normal_and_tangential() {
    for degrees in [5.0, 10.0, 15.0] {
        let (chassis, state, inputs) = creep(&on_plane(degrees, 0.0), 2.0);
        let weight = chassis.mass() * chassis.parameters().gravity;
        let theta: f64 = f64::to_radians(degrees);
        let (normal, tangential) = ground_force_split(&chassis, &state, &inputs);
        let normal_error = normal / (weight * theta.cos()) - 1.0;
        let tangential_error = tangential / (weight * theta.sin()) - 1.0;
        println!(
            "grade {degrees}°: ΣN {normal:.3} N (error {normal_error:+.2e}), Σ tangential \
             {tangential:.3} N (error {tangential_error:+.2e}), creep {:.4} m/s",
            outputs(&chassis, &state, &inputs).speed
        );
        assert!(normal_error.abs() < 0.005, "{degrees}°: {normal_error}");
        assert!(
            tangential_error.abs() < 0.005,
            "{degrees}°: {tangential_error}"
        );
        // It creeps downhill, slowly.
        let speed = outputs(&chassis, &state, &inputs).speed;
        assert!(speed < 0.0 && speed > -0.1, "{degrees}°: {speed}");
    }
}

/// Barycentre height above flat ground in the model's own equilibrium (m).
fn barycentre_height() -> f64 {
    let chassis = build(&on_plane(0.0, 0.0));
    let inputs = ChassisInputs::driving(0.0);
    let state = settle(&chassis, &inputs);
    let out = outputs(&chassis, &state, &inputs);
    let p = chassis.parameters();
    (p.front_frame.mass * out.front_frame.z + p.rear_frame.mass * out.rear_frame.z) / chassis.mass()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn on_a_cross_slope_the_load_moves_downhill_as_the_moment_balance_says() {
    let height = barycentre_height();
    let half_track = ChassisParameters::default().half_track;
    println!(
        "barycentre height {height:.4} m, half-track {half_track} m: rigid tip-over slope \
         atan(b/h) = {:.2}°",
        (half_track / height).atan().to_degrees()
    );
    for degrees in [5.0, 10.0, 15.0, 20.0] {
        let (chassis, state, inputs) = creep(&on_plane(0.0, degrees), 2.0);
        let out = outputs(&chassis, &state, &inputs);
        let expected = -(height / half_track) * f64::to_radians(degrees).tan();
        let error = out.lateral_load_transfer - expected;
        println!(
            "cross slope {degrees}°: LTR {:.4} vs rigid {expected:.4} (error {error:+.4})",
            out.lateral_load_transfer
        );
        assert!(error.abs() < 0.04, "{degrees}°: {error}");
        // The downhill (right) side carries more; the forces balance the weight.
        let weight = chassis.mass() * chassis.parameters().gravity;
        let (normal, tangential) = ground_force_split(&chassis, &state, &inputs);
        let phi = f64::to_radians(degrees);
        assert!(
            (normal / (weight * phi.cos()) - 1.0).abs() < 0.005,
            "{normal}"
        );
        assert!(
            (tangential / (weight * phi.sin()) - 1.0).abs() < 0.005,
            "{tangential}"
        );
    }
}

#[test]
fn flat_ground_has_no_load_transfer_and_ground_height_zero() {
    let chassis = build(&on_plane(0.0, 0.0));
    let inputs = ChassisInputs::driving(0.42);
    let state = settle(&chassis, &inputs);
    let out = outputs(&chassis, &state, &inputs);
    assert!(
        out.lateral_load_transfer.abs() < 1e-9,
        "{}",
        out.lateral_load_transfer
    );
    assert!(out.wheels.iter().all(|w| w.ground_height == 0.0));
}

#[test]
fn ground_height_follows_the_plane_below_each_wheel() {
    let chassis = build(&on_plane(10.0, 5.0));
    let inputs = ChassisInputs::driving(0.0);
    let state = settle(&chassis, &inputs);
    let out = outputs(&chassis, &state, &inputs);
    for wheel in &out.wheels {
        let c = wheel.centre;
        let plane = c.x * 10f64.to_radians().tan() + c.y * 5f64.to_radians().tan();
        assert!((wheel.ground_height - plane).abs() < 1e-12);
        assert!(wheel.contact);
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn the_papers_tyre_slides_beyond_its_slope_with_a_clear_error() {
    // μ = 0.3: a grade of 14° still creeps, 20° (beyond 14.3°) and a cross slope of 20°
    // (beyond atan 0.3 = 16.7°) do not (docs/chassis-model.md, "Tyres on slopes").
    let paper = |grade: f64, cross: f64| {
        let mut parameters = on_plane(grade, cross);
        parameters.tyre = crate::model::tyre::TyreParameters::default();
        build(&parameters).equilibrium(&ChassisInputs::driving(0.0))
    };
    assert!(paper(14.0, 0.0).is_ok());
    for (grade, cross) in [(20.0, 0.0), (0.0, 20.0)] {
        match paper(grade, cross) {
            Err(ChassisError::Equilibrium(message)) => {
                assert!(message.contains("no steady creep"), "{message}")
            }
            other => panic!("{grade}°/{cross}°: {other:?}"),
        }
    }
}
