//! Long runs over the obstacle (MODEL.md §7.6, §11).

use super::*;
use crate::model::terrain::{Obstacle, ObstacleShape};

/// Communication interval of the paper and of §11 (s).
pub(super) const OUTPUT_INTERVAL: f64 = 0.0075;

/// What a run produced, sampled at the output points.
#[derive(Debug, Clone, Default)]
pub(super) struct Summary {
    /// max |joint.pitch(t) − joint.pitch(0)| (rad).
    pub peak_pitch: f64,
    /// max |joint.roll| (rad).
    pub peak_roll: f64,
    /// Front- and rear-frame barycentre rise, min and max (m).
    pub front_rise: (f64, f64),
    pub rear_rise: (f64, f64),
    /// Largest |a_z| of each frame (m/s²).
    pub peak_az: (f64, f64),
    /// Final x of the articulation joint (m).
    pub final_x: f64,
    /// Largest left-minus-right normal force of the front axle and of the leg wheels (N).
    pub left_right_transfer: f64,
    /// Time with zero normal force per wheel (s).
    pub wheel_off: [f64; WHEEL_COUNT],
    pub time: f64,
    /// Accepted and rejected sub-steps of the whole run.
    pub substeps: u32,
    pub rejected: u32,
}

pub(super) fn scenario(speed: f64, mode: LegMode, height: f64, max_step: f64) -> ChassisParameters {
    ChassisParameters {
        obstacle: Obstacle {
            height,
            start_x: speed * 3.8 + 0.0478,
            ..Obstacle::default()
        },
        leg_mode: mode,
        leg_clock: LegClock::Distance,
        max_step,
        ..ChassisParameters::default()
    }
}

/// The converged reference of a scenario (docs/chassis-model.md, convergence study): sub-steps
/// of at most 0.5 ms and a local tolerance of 10⁻¹².
pub(super) fn converged_chassis(speed: f64, mode: LegMode, height: f64) -> Chassis {
    let mut chassis = build(&scenario(speed, mode, height, 0.0005));
    chassis.tolerance = 1e-12;
    chassis
}

pub(super) fn run(parameters: &ChassisParameters, speed: f64, end: f64) -> Summary {
    run_chassis(&build(parameters), speed, end)
}

pub(super) fn run_chassis(chassis: &Chassis, speed: f64, end: f64) -> Summary {
    let inputs = ChassisInputs::driving(speed);
    let mut state = settle(chassis, &inputs);
    let first = outputs(chassis, &state, &inputs);
    let mut summary = Summary {
        front_rise: (0.0, 0.0),
        rear_rise: (0.0, 0.0),
        ..Summary::default()
    };
    let steps = (end / OUTPUT_INTERVAL).round() as usize;
    for _ in 0..steps {
        let report = chassis
            .advance(&mut state, &inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
        summary.substeps += report.substeps;
        summary.rejected += report.rejected;
        let out = outputs(chassis, &state, &inputs);
        summary.peak_pitch = summary
            .peak_pitch
            .max((out.joint_pitch - first.joint_pitch).abs());
        summary.peak_roll = summary.peak_roll.max(out.joint_roll.abs());
        let front = out.front_frame.z - first.front_frame.z;
        let rear = out.rear_frame.z - first.rear_frame.z;
        summary.front_rise = (
            summary.front_rise.0.min(front),
            summary.front_rise.1.max(front),
        );
        summary.rear_rise = (summary.rear_rise.0.min(rear), summary.rear_rise.1.max(rear));
        summary.peak_az = (
            summary.peak_az.0.max(out.front_frame.az.abs()),
            summary.peak_az.1.max(out.rear_frame.az.abs()),
        );
        for pair in out.wheels.chunks(2) {
            summary.left_right_transfer = summary
                .left_right_transfer
                .max(pair[0].normal_force - pair[1].normal_force);
        }
        for (off, wheel) in summary.wheel_off.iter_mut().zip(&out.wheels) {
            if !wheel.contact {
                *off += OUTPUT_INTERVAL;
            }
        }
    }
    summary.final_x = state.configuration.joint_position.x;
    summary.time = state.configuration.time;
    summary
}

/// One §11 reference run of tests/data/reference_peaks.json (the table every peak test reads).
#[derive(Debug, Clone)]
pub(super) struct ReferenceRun {
    pub name: String,
    pub speed: f64,
    pub mode: LegMode,
    /// Obstacle height (m).
    pub height: f64,
    /// MODEL.md §11's max |ψ(t) − ψ(0)| (deg).
    pub peak_deg: f64,
}

/// The shared table of MODEL.md §11 peaks and its tolerance (deg): the C-ABI and the fmpy tests
/// read the same file.
pub(super) fn reference_runs() -> (Vec<ReferenceRun>, f64) {
    let table: serde_json::Value = serde_json::from_str(include_str!(
        "../../../../../tests/data/reference_peaks.json"
    ))
    .unwrap_or_else(|e| panic!("tests/data/reference_peaks.json: {e}"));
    let number = |value: &serde_json::Value, key: &str| {
        value[key]
            .as_f64()
            .unwrap_or_else(|| panic!("reference_peaks.json: {key} missing in {value}"))
    };
    let runs = table["runs"]
        .as_array()
        .unwrap_or_else(|| panic!("reference_peaks.json: no runs"))
        .iter()
        .map(|run| ReferenceRun {
            name: run["run"].as_str().unwrap_or_default().to_owned(),
            speed: number(run, "speed"),
            mode: LegMode::from_index(number(run, "legs_mode") as i32)
                .unwrap_or_else(|| panic!("reference_peaks.json: bad legs_mode in {run}")),
            height: number(run, "obstacle_height"),
            peak_deg: number(run, "peak_joint_pitch_deg"),
        })
        .collect::<Vec<_>>();
    assert!(runs.len() >= 7, "reference_peaks.json: {runs:?}");
    (runs, number(&table, "tolerance_deg"))
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn reproduces_the_planar_reference_peak_joint_pitch() {
    let (runs, tolerance) = reference_runs();
    for ReferenceRun {
        name,
        speed,
        mode,
        height,
        peak_deg: expected,
    } in runs
    {
        let summary = run(
            &scenario(speed, mode, height, DEFAULT_MAX_STEP),
            speed,
            15.0,
        );
        let peak = summary.peak_pitch.to_degrees();
        println!("{name}: peak joint pitch {peak:.4}° (reference {expected}°), roll {:.2e}°, {summary:?}", summary.peak_roll.to_degrees());
        assert!(
            (peak - expected).abs() < tolerance,
            "{name}: {peak}° vs MODEL.md §11 {expected}° (tolerance {tolerance}°)"
        );
        assert!(
            summary.peak_roll.to_degrees() < 0.01,
            "{name}: roll {}",
            summary.peak_roll
        );
        assert!(
            summary.final_x > 0.0,
            "{name} did not cross: {}",
            summary.final_x
        );
    }
}

/// docs/chassis-model.md: "at the default every peak is within 0.012° of the converged
/// solution" (tol = 10⁻¹², `solver.maxStep` = 0.5 ms).
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn every_default_peak_is_within_0_012_degree_of_the_converged_solution() {
    let (runs, _) = reference_runs();
    for ReferenceRun {
        name,
        speed,
        mode,
        height,
        ..
    } in runs
    {
        let parameters = scenario(speed, mode, height, DEFAULT_MAX_STEP);
        let default = run(&parameters, speed, 15.0).peak_pitch.to_degrees();
        let converged = run_chassis(&converged_chassis(speed, mode, height), speed, 15.0)
            .peak_pitch
            .to_degrees();
        println!("{name}: default {default:.4}°, converged {converged:.4}°");
        assert!(
            (default - converged).abs() < 0.012,
            "{name}: default {default}° vs converged {converged}°"
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn halving_the_default_sub_step_changes_the_peak_pitch_by_less_than_0_1_degree() {
    for ReferenceRun {
        name,
        speed,
        mode,
        height,
        ..
    } in reference_runs().0
    {
        let peak = |step: f64| {
            run(&scenario(speed, mode, height, step), speed, 15.0)
                .peak_pitch
                .to_degrees()
        };
        let (default, half) = (peak(DEFAULT_MAX_STEP), peak(DEFAULT_MAX_STEP / 2.0));
        println!(
            "{name}: {default:.4}° at {} ms, {half:.4}° at half",
            DEFAULT_MAX_STEP * 1e3
        );
        assert!((default - half).abs() < 0.1, "{name}: {default} vs {half}");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn box_obstacle_is_not_climbed_at_0_42() {
    let mut parameters = scenario(0.42, LegMode::Locked, 0.1, DEFAULT_MAX_STEP);
    parameters.obstacle.shape = ObstacleShape::Box;
    parameters.obstacle.top_length = 0.3;
    let summary = run(&parameters, 0.42, 8.0);
    // The front wheel stalls at the face (MODEL.md §6.3, §11): J never gets past x = obstacle.x − 0.8.
    assert!(
        summary.final_x < parameters.obstacle.start_x - 0.8 + 0.01,
        "{summary:?}"
    );
}

/// The convergence tables of docs/chassis-model.md (run with `--ignored --nocapture`, release;
/// the bound they back is asserted by the test above). `CHASSIS_STUDY_STEPS` (comma-separated
/// sub-steps in s) overrides the default list, `CHASSIS_STUDY_VORONOI` selects the alternative
/// contact rule.
#[test]
#[ignore]
fn convergence_study() {
    let steps: Vec<f64> = std::env::var("CHASSIS_STUDY_STEPS")
        .ok()
        .map(|list| {
            list.split(',')
                .filter_map(|s| s.trim().parse().ok())
                .collect()
        })
        .unwrap_or_else(|| vec![0.0075, 0.00375, 0.001875, 0.0009375]);
    let rolling: f64 = std::env::var("CHASSIS_STUDY_RR")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0009);
    for ReferenceRun {
        name,
        speed,
        mode,
        height,
        peak_deg: expected,
    } in reference_runs().0
    {
        for &step in &steps {
            let mut parameters = scenario(speed, mode, height, step);
            parameters.tyre.rolling_resistance = rolling;
            if std::env::var("CHASSIS_STUDY_VORONOI").is_ok() {
                parameters.contact_rule = crate::model::terrain::ContactRule::Voronoi;
            }
            let start = std::time::Instant::now();
            let summary = run(&parameters, speed, 15.0);
            let wall = start.elapsed().as_secs_f64();
            println!(
                "{name} step {:.4} ms: peak {:.4}° (ref {expected}°) sub-steps {} rejected {} wall {:.1} ms | rise F {:.1}..{:.1} R {:.1}..{:.1} mm, az {:.1}/{:.1}, off {:?}",
                step * 1e3,
                summary.peak_pitch.to_degrees(),
                summary.substeps,
                summary.rejected,
                wall * 1e3,
                summary.front_rise.0 * 1e3,
                summary.front_rise.1 * 1e3,
                summary.rear_rise.0 * 1e3,
                summary.rear_rise.1 * 1e3,
                summary.peak_az.0,
                summary.peak_az.1,
                summary.wheel_off.map(|t| (t * 1000.0).round() / 1000.0),
            );
        }
    }
}
