//! Accuracy and reproducibility across communication steps (issue 16): short steps run on the
//! integrator's own sub-steps and are served from their dense output (`continuation`).

use super::scenarios::{
    converged_chassis, reference_runs, scenario, ReferenceRun, OUTPUT_INTERVAL,
};
use super::*;

/// The communication steps of issue 16 (s).
const STEPS: [f64; 6] = [0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.0075];

/// max |joint.pitch(t) − joint.pitch(0)| read on the 7.5 ms points of a 15 s run in
/// communication steps of `step`, with the sub-steps and rejections it took.
fn peak_on_paper_points(chassis: &Chassis, speed: f64, step: f64) -> (f64, u32, u32) {
    let inputs = ChassisInputs::driving(speed);
    let mut state = settle(chassis, &inputs);
    let first = outputs(chassis, &state, &inputs).joint_pitch;
    let per_point = (OUTPUT_INTERVAL / step).round() as usize;
    let (mut peak, mut substeps, mut rejected) = (0.0_f64, 0, 0);
    for index in 0..(15.0 / step).round() as usize {
        let report = chassis
            .advance(&mut state, &inputs, step)
            .unwrap_or_else(|e| panic!("{e}"));
        substeps += report.substeps;
        rejected += report.rejected;
        if (index + 1) % per_point == 0 {
            let pitch = outputs(chassis, &state, &inputs).joint_pitch;
            peak = peak.max((pitch - first).abs());
        }
    }
    (peak.to_degrees(), substeps, rejected)
}

/// Issue 16: for communication steps of 0.1 … 7.5 ms the P1/P3/P4/V1 peaks read on the 7.5 ms
/// points stay within 0.05° of the converged values (`solver.maxStep` 0.5 ms, tol 10⁻¹²).
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn the_peaks_on_the_paper_points_hold_for_every_communication_step() {
    let (runs, _) = reference_runs();
    for ReferenceRun {
        name,
        speed,
        mode,
        height,
        ..
    } in runs
        .into_iter()
        .filter(|run| ["P1", "P3", "P4", "V1"].contains(&run.name.as_str()))
    {
        let converged = converged_chassis(speed, mode, height);
        let (reference, _, _) = peak_on_paper_points(&converged, speed, OUTPUT_INTERVAL);
        let chassis = build(&scenario(speed, mode, height, DEFAULT_MAX_STEP));
        for step in STEPS {
            let (peak, substeps, rejected) = peak_on_paper_points(&chassis, speed, step);
            println!(
                "{name} at {:.2} ms: peak {peak:.4}° (converged {reference:.4}°), {substeps} \
                 sub-steps, {rejected} rejected",
                step * 1e3
            );
            assert!(
                (peak - reference).abs() < 0.05,
                "{name} at {step} s: {peak}° vs converged {reference}°"
            );
        }
    }
}

/// Short steps cost about what the physics needs: the sub-steps of P3 at 0.1 ms are those of
/// the 7.5 ms run within 10 %, not one per communication step.
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn short_steps_go_on_along_the_integrators_own_sub_steps() {
    let chassis = build(&scenario(
        0.42,
        LegMode::ScheduleWheel,
        0.1,
        DEFAULT_MAX_STEP,
    ));
    let (_, coarse, _) = peak_on_paper_points(&chassis, 0.42, OUTPUT_INTERVAL);
    let (_, fine, _) = peak_on_paper_points(&chassis, 0.42, 0.0001);
    assert!(
        f64::from(fine) < 1.1 * f64::from(coarse),
        "{fine} sub-steps at 0.1 ms against {coarse} at 7.5 ms"
    );
}

/// A run in 0.5 ms steps, split at a point inside a straddling sub-step, goes on bit for bit
/// from a copy and from a serialized copy of its state; a changed input restarts from the
/// served state.
#[test]
fn a_state_inside_a_straddling_sub_step_goes_on_bit_for_bit() {
    let (chassis, inputs, state, step) = inside_a_straddle();
    // The run takes its start by reference and copies it: a closure that takes a large state by
    // value and steps it in place was miscompiled by rustc 1.95 at opt-level 3 (the caller's
    // variable passed by pointer without the copy, so a second call went on from where the first
    // ended: rust-lang/rust#155241; docs/performance.md, "A copied state").
    let go_on = |start: &ChassisState| {
        let mut state = *start;
        let mut trace = Vec::new();
        for _ in 0..40 {
            chassis
                .advance(&mut state, &inputs, step)
                .unwrap_or_else(|e| panic!("{e}"));
            trace.push(state.configuration.pack());
        }
        trace
    };
    // postcard, as fmi2SerializeFMUstate (it writes an f64 as its 8 bytes).
    let serialized = postcard::to_stdvec(&state).unwrap_or_else(|e| panic!("{e}"));
    let restored: ChassisState =
        postcard::from_bytes(&serialized).unwrap_or_else(|e| panic!("{e}"));
    assert!(restored.cache.is_none());
    let reference = go_on(&state);
    assert_eq!(go_on(&state), reference, "a copy of the state");
    let mut without_cache = state;
    without_cache.cache = None;
    assert_eq!(
        go_on(&without_cache),
        reference,
        "the state without its cache"
    );
    assert_eq!(
        go_on(&restored),
        reference,
        "a deserialized copy of the state"
    );
    // A changed input: the next step starts at the served state (no straddle is used).
    let faster = ChassisInputs::driving(0.5);
    let mut changed = state;
    chassis
        .step(&mut changed, &faster, step)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut restarted = state;
    restarted.straddle = None;
    restarted.last_drive = None;
    chassis
        .step(&mut restarted, &faster, step)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(changed.configuration, restarted.configuration);
}

/// The vibration meter belongs to the served state: in 1 ms steps (where sub-steps run past the
/// communication points) it has sampled exactly up to each point, never into the straddling
/// sub-step beyond it, with or without an input changed on the way; and P1's seat values agree
/// with the 7.5 ms run's (the same dynamics on slightly different sub-steps): the overall
/// r.m.s. values within 1 %, the MTVV, the maximum of a 1 s running r.m.s. over the obstacle's
/// jolts and so the most sensitive to where the sub-steps fall around a touchdown, within 2 %.
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn the_vibration_meter_stops_at_the_served_point() {
    let chassis = build(&scenario(0.42, LegMode::Locked, 0.1, DEFAULT_MAX_STEP));
    let run = |step: f64, change_at: Option<usize>| {
        let mut inputs = ChassisInputs::driving(0.42);
        let mut state = settle(&chassis, &inputs);
        let count = (15.0 / step).round() as usize;
        for index in 0..count {
            if Some(index) == change_at {
                inputs.drive_speed = 0.43;
            }
            chassis
                .advance(&mut state, &inputs, step)
                .unwrap_or_else(|e| panic!("{e}"));
            let served = state.configuration.time;
            let sampled = state.comfort().duration();
            // Sampled up to the last grid instant at or before the served point.
            assert!(
                sampled <= served + 1e-9
                    && sampled > served - crate::model::comfort::SAMPLE_INTERVAL - 1e-9,
                "step {index}: meter at {sampled} s, served point {served} s"
            );
        }
        outputs(&chassis, &state, &inputs).comfort
    };
    let coarse = run(OUTPUT_INTERVAL, None);
    let fine = run(0.001, None);
    for (name, a, b, bound) in [
        ("seat awx", coarse.seat[0].rms, fine.seat[0].rms, 0.01),
        ("seat awz", coarse.seat[2].rms, fine.seat[2].rms, 0.01),
        ("seat mtvvz", coarse.seat[2].mtvv, fine.seat[2].mtvv, 0.02),
        (
            "seat av",
            coarse.seat_vector_sum,
            fine.seat_vector_sum,
            0.01,
        ),
    ] {
        println!("{name}: 7.5 ms {a}, 1 ms {b}");
        assert!(
            (a - b).abs() <= bound * a.abs(),
            "{name}: 7.5 ms {a}, 1 ms {b}"
        );
    }
    // An input changed between two points inside a straddling sub-step restarts there.
    let changed = run(0.001, Some(4321));
    assert!(changed.seat[2].rms.is_finite());
}
