//! Driving on ISO 8608 rough ground (issue 13): every wheel centre stays above the surface and
//! the tyre forces stay plausible.

use super::*;
use crate::model::terrain::{LayerSpec, RoughnessClass};

/// What a rough-ground drive measured.
#[derive(Debug, Default)]
struct RoughDrive {
    /// Largest |joint pitch| (rad).
    peak_pitch: f64,
    /// Smallest clearance of a wheel centre above the surface under it (m).
    least_clearance: f64,
    /// Largest normal force of one tyre (N).
    peak_tyre_force: f64,
    distance: f64,
}

fn drive(
    class: RoughnessClass,
    seed: i32,
    speed: f64,
    duration: f64,
) -> Result<RoughDrive, String> {
    let chassis = build(&ChassisParameters {
        obstacle: crate::model::terrain::Obstacle {
            start_x: 1000.0,
            ..flat()
        },
        leg_mode: LegMode::Locked,
        ..ChassisParameters::default()
    })
    .with_layers(&[LayerSpec::Rough { class, seed }])?;
    let inputs = ChassisInputs::driving(speed);
    let mut state = chassis.equilibrium(&inputs).map_err(|e| e.to_string())?;
    let mut summary = RoughDrive {
        least_clearance: f64::INFINITY,
        ..RoughDrive::default()
    };
    let step = 0.01;
    let steps = (duration / step).round() as usize;
    for k in 0..steps {
        chassis
            .advance(&mut state, &inputs, step)
            .map_err(|e| format!("step {k}: {e}"))?;
        let out = chassis
            .outputs(&state, &inputs)
            .map_err(|e| e.to_string())?;
        summary.peak_pitch = summary.peak_pitch.max(out.joint_pitch.abs());
        for wheel in &out.wheels {
            summary.least_clearance = summary
                .least_clearance
                .min(wheel.centre.z - wheel.ground_height);
            summary.peak_tyre_force = summary.peak_tyre_force.max(wheel.normal_force);
        }
        summary.distance = out.distance;
        if std::env::var("ROUGH_TRACE").is_ok() && seed == 2 {
            let f: Vec<String> = out
                .wheels
                .iter()
                .map(|w| format!("{:6.0}/{:.3}", w.normal_force, w.centre.z - w.ground_height))
                .collect();
            println!(
                "t {:.2} pitch {:.2} roll {:.2} speed {:.2} {}",
                state.configuration.time,
                out.joint_pitch.to_degrees(),
                out.joint_roll.to_degrees(),
                out.speed,
                f.join(" ")
            );
        }
    }
    Ok(summary)
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn class_d_at_1_m_per_s_for_10_s() {
    let weight = {
        let chassis = build(&ChassisParameters::default());
        chassis.mass() * chassis.parameters().gravity
    };
    let tyre_stiffness = ChassisParameters::default().tyre.vertical_stiffness;
    for seed in [1, 2, 3] {
        let started = std::time::Instant::now();
        let run = drive(RoughnessClass::D, seed, 1.0, 10.0)
            .unwrap_or_else(|e| panic!("class D seed {seed}: {e}"));
        let elapsed = started.elapsed();
        println!(
            "class D seed {seed}: peak pitch {:.3}°, least clearance {:.4} m, peak tyre force \
             {:.0} N ({:.2} of the weight, deflection ≈ {:.1} mm), distance {:.2} m, {:.1} ms wall \
             (equilibrium included; printed, not asserted)",
            run.peak_pitch.to_degrees(),
            run.least_clearance,
            run.peak_tyre_force,
            run.peak_tyre_force / weight,
            1e3 * run.peak_tyre_force / tyre_stiffness,
            run.distance,
            elapsed.as_secs_f64() * 1e3
        );
        assert!(run.least_clearance > 0.1, "{seed}: {run:?}");
        assert!(run.peak_tyre_force < weight, "{seed}: {run:?}");
        assert!(run.distance > 9.0, "{seed}: {run:?}");
    }
}

/// The vehicle starts in a stable creep on class E ground and drives off (seeds 0 and 2 of
/// class E start from the pose at rest: `it_starts_where_the_creep_search_stalled_and_drives_off`).
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn it_starts_on_class_e_ground() {
    for (class, seed) in [(RoughnessClass::E, 1), (RoughnessClass::E, 3)] {
        let run = drive(class, seed, 1.0, 1.0)
            .unwrap_or_else(|e| panic!("class {class:?} seed {seed}: {e}"));
        println!("class {class:?} seed {seed}: {run:?}");
        assert!(run.least_clearance > 0.1, "{class:?} {seed}: {run:?}");
        assert!(run.distance > 0.9, "{class:?} {seed}: {run:?}");
    }
}

/// The grounds where the creep Newton from the footprint and tangent-plane starts stalled
/// (issue 13): the start from the pose at rest finds a steady creep on four of them and starts
/// class F seed 1 from the pose at rest; all five drive off.
pub(in crate::model::chassis) const STALLED_STARTS: [(RoughnessClass, i32); 5] = [
    (RoughnessClass::D, 0),
    (RoughnessClass::E, 0),
    (RoughnessClass::E, 2),
    (RoughnessClass::F, 1),
    (RoughnessClass::F, 2),
];

pub(in crate::model::chassis) fn rough_chassis(
    class: RoughnessClass,
    seed: i32,
    friction: f64,
) -> Chassis {
    let mut parameters = ChassisParameters {
        obstacle: crate::model::terrain::Obstacle {
            start_x: 1000.0,
            ..flat()
        },
        leg_mode: LegMode::Locked,
        ..ChassisParameters::default()
    };
    parameters.tyre.friction = friction;
    build(&parameters)
        .with_layers(&[LayerSpec::Rough { class, seed }])
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn it_starts_where_the_creep_search_stalled_and_drives_off() {
    let weight = {
        let chassis = build(&ChassisParameters::default());
        chassis.mass() * chassis.parameters().gravity
    };
    let duration = 3.0;
    for (class, seed) in STALLED_STARTS {
        let run = drive(class, seed, 1.0, duration)
            .unwrap_or_else(|e| panic!("class {class:?} seed {seed}: {e}"));
        println!("class {class:?} seed {seed}: {run:?}");
        assert!(run.least_clearance > 0.1, "{class:?} {seed}: {run:?}");
        assert!(run.peak_tyre_force < weight, "{class:?} {seed}: {run:?}");
        assert!(run.distance > 0.9 * duration, "{class:?} {seed}: {run:?}");
    }
}

/// Where the tyres' friction cannot hold the vehicle at rest, no start exists and the error
/// says so, naming the parameters.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn without_grip_for_the_pose_at_rest_the_error_names_the_parameters() {
    let chassis = rough_chassis(RoughnessClass::F, 2, 0.005);
    let error = chassis
        .equilibrium(&ChassisInputs::driving(1.0))
        .map(|_| ())
        .expect_err("a start with μ = 0.005 on class F ground");
    let message = error.to_string();
    for needed in [
        "no static start",
        "tyre.friction",
        "terrain.roughness.class",
    ] {
        assert!(message.contains(needed), "{message}");
    }
}
