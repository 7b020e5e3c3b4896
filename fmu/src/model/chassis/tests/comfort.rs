//! Whole-body vibration of the paper's runs (issue 13): plausible values, ordering by obstacle
//! height, and a meter that reads the dynamics without acting on them.

use super::scenarios::{scenario, OUTPUT_INTERVAL};
use super::*;
use crate::model::comfort::MeterValues;

/// Runs `parameters` at `speed` for `end` s; returns the meter's values at the end, the r.m.s.
/// of the Fig. 9 output rearFrame.az sampled at the communication points, and every
/// configuration along the way.
fn comfort_run(
    parameters: &ChassisParameters,
    speed: f64,
    end: f64,
) -> (MeterValues, f64, Vec<Configuration>) {
    let chassis = build(parameters);
    let inputs = ChassisInputs::driving(speed);
    let mut state = settle(&chassis, &inputs);
    assert_eq!(
        outputs(&chassis, &state, &inputs).comfort,
        MeterValues::default()
    );
    let steps = (end / OUTPUT_INTERVAL).round() as usize;
    let (mut squares, mut trajectory) = (0.0, Vec::with_capacity(steps));
    for _ in 0..steps {
        chassis
            .advance(&mut state, &inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
        let out = outputs(&chassis, &state, &inputs);
        squares += out.rear_frame.az * out.rear_frame.az;
        trajectory.push(state.configuration);
    }
    let values = outputs(&chassis, &state, &inputs).comfort;
    assert!((state.comfort().duration() - end).abs() < 1e-9);
    (values, (squares / steps as f64).sqrt(), trajectory)
}

fn p1(height: f64) -> ChassisParameters {
    scenario(0.42, LegMode::Locked, height, DEFAULT_MAX_STEP)
}

#[test]
fn the_paper_p1_run_gives_finite_plausible_vibration_values() {
    let (values, rear_az_rms, _) = comfort_run(&p1(0.1), 0.42, 15.0);
    println!("P1 comfort: {values:#?}\nrearFrame.az r.m.s. (unweighted, world z) {rear_az_rms:.4}");
    let [x, y, z] = values.seat;
    let [front, rear] = values.vertical;
    for channel in [x, z, front, rear] {
        assert!(channel.rms.is_finite() && channel.vdv.is_finite() && channel.mtvv.is_finite());
        // A crossing at walking speed: well above a sensor's noise, below what a seat endures.
        assert!(channel.rms > 0.005 && channel.rms < 5.0, "{values:#?}");
        // A transient event in a quiet run: the peak of the 1 s running r.m.s. exceeds the 15 s
        // r.m.s., and the VDV the r.m.s. times T^¼ (ISO 2631-1 §6.3.3: crest-type ratios).
        assert!(channel.mtvv > channel.rms, "{values:#?}");
        assert!(channel.vdv > channel.rms * 15f64.powf(0.25), "{values:#?}");
    }
    // The full-width obstacle is symmetric: no roll, hence no lateral vibration.
    assert!(y.rms < 1e-6 * x.rms, "{values:#?}");
    // Pitch at seat height makes fore-aft vibration comparable to the vertical one.
    assert!(x.rms > 0.1 * z.rms, "{values:#?}");
    assert!(
        (values.seat_vector_sum - ((1.4 * x.rms).powi(2) + z.rms.powi(2)).sqrt()).abs() < 1e-12
    );
    // The weighted r.m.s. of the rear frame is of the order of its unweighted vertical r.m.s.
    // (Wk is 0.5–1.05 over 1–10 Hz, where a crossing at 0.42 m/s puts its energy).
    assert!(
        rear.rms > 0.2 * rear_az_rms && rear.rms < 2.0 * rear_az_rms,
        "{rear:?} {rear_az_rms}"
    );
}

/// P1 over an obstacle of `height` whose ramps keep the paper obstacle's length (0.1 m at 30°,
/// 0.173 m): a higher obstacle is a steeper one. With the ramp angle fixed instead, the jolt at
/// the ramp's foot (the slope jumps by 30° whatever the height) dominates and the 15 s a_wz is
/// not ordered by height (0.523, 0.448, 0.437 m/s² for 0.05, 0.10, 0.15 m).
fn p1_same_ramp_length(height: f64) -> ChassisParameters {
    let mut parameters = p1(height);
    let ramp_length = 0.1 / 30f64.to_radians().tan();
    parameters.obstacle.ramp_angle = (height / ramp_length).atan();
    parameters
}

#[test]
fn the_seats_vertical_vibration_rises_with_the_obstacle_height() {
    let heights = [0.05, 0.1, 0.15];
    let values: Vec<MeterValues> = heights
        .iter()
        .map(|&h| comfort_run(&p1_same_ramp_length(h), 0.42, 15.0).0)
        .collect();
    for (pair, h) in values.windows(2).zip(heights.windows(2)) {
        let (low, high) = (pair[0].seat[2], pair[1].seat[2]);
        println!(
            "h {:.2} → {:.2} m: awz {:.4} → {:.4}, vdvz {:.4} → {:.4}, mtvvz {:.4} → {:.4}",
            h[0], h[1], low.rms, high.rms, low.vdv, high.vdv, low.mtvv, high.mtvv
        );
        assert!(high.rms > low.rms, "{low:?} {high:?}");
        assert!(
            high.vdv > low.vdv && high.mtvv > low.mtvv,
            "{low:?} {high:?}"
        );
    }
    // Flat ground at constant speed: nothing to feel once the vehicle rolls.
    let (flat, _, _) = comfort_run(&p1(0.0), 0.42, 3.0);
    assert!(flat.seat[2].rms < 1e-3 * values[0].seat[2].rms, "{flat:?}");
}

#[test]
fn the_meter_reads_the_dynamics_without_acting_on_them() {
    // Two seats far apart: the trajectories are the same bit for bit, the seat values are not.
    let mut elsewhere = p1(0.1);
    elsewhere.seat = nalgebra::Vector3::new(-0.3, 0.4, 1.5);
    let (default_values, _, default_run) = comfort_run(&p1(0.1), 0.42, 7.5);
    let (other_values, _, other_run) = comfort_run(&elsewhere, 0.42, 7.5);
    assert!(default_run == other_run, "the seat changed the dynamics");
    assert_ne!(default_values.seat, other_values.seat);
    assert_eq!(default_values.vertical, other_values.vertical);
}

#[test]
fn a_seat_at_the_front_barycentre_reads_the_front_frames_vertical_channel() {
    // The same point through the same weighting: the seat's z channel is comfort.frontFrame.*.
    let mut at_barycentre = p1(0.1);
    at_barycentre.seat = at_barycentre.front_frame.centre_of_mass;
    let (values, _, _) = comfort_run(&at_barycentre, 0.42, 7.5);
    assert_eq!(values.seat[2], values.vertical[0]);
    // The default seat, 0.75 m higher, feels more fore-aft vibration (pitch × height).
    let (default_values, _, _) = comfort_run(&p1(0.1), 0.42, 7.5);
    assert!(
        default_values.seat[0].rms > 1.5 * values.seat[0].rms,
        "{default_values:?} {values:?}"
    );
}

#[test]
fn a_seat_off_the_vehicle_is_refused_naming_the_parameter() {
    let mut parameters = p1(0.1);
    parameters.seat.z = 11.0;
    let error = Chassis::new(&parameters).err().map(|e| e.name);
    assert_eq!(error, Some("seat.z"));
    parameters.seat.z = f64::NAN;
    assert_eq!(
        Chassis::new(&parameters).err().map(|e| e.name),
        Some("seat.z")
    );
}
