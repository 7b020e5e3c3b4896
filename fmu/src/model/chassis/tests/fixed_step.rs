//! `solver.mode` = fixed step (issue 16, real time): bounded work per step, determinism, and
//! the accuracy it costs against the default variable-step mode.

use super::scenarios::{reference_runs, scenario, ReferenceRun, OUTPUT_INTERVAL};
use super::*;

/// The communication step of a hardware-in-the-loop rig (s).
const RIG_STEP: f64 = 0.001;

fn fixed(parameters: ChassisParameters) -> ChassisParameters {
    ChassisParameters {
        solver_mode: SolverMode::FixedStep,
        ..parameters
    }
}

/// What a 15 s run in steps of `step` gave: the peak |pitch − pitch(0)| on the 7.5 ms points
/// (deg), the most evaluations, sub-steps and rejections of one step, and every served
/// configuration packed (for bit comparisons).
struct Run {
    peak_deg: f64,
    most_evaluations: u32,
    fewest_evaluations: u32,
    most_substeps: u32,
    rejected: u32,
    trace: Vec<[f64; state::PACKED]>,
}

/// A 15 s run in steps of `step`; `changing`: `drive.speed` alternates by 10⁻⁹ m/s before
/// every step (a closed loop's pattern of calls, the same physics).
fn run_in_steps(chassis: &Chassis, speed: f64, step: f64, changing: bool) -> Run {
    let mut inputs = ChassisInputs::driving(speed);
    let mut state = settle(chassis, &inputs);
    let first = outputs(chassis, &state, &inputs).joint_pitch;
    let per_point = (OUTPUT_INTERVAL / step).round() as usize;
    let mut run = Run {
        peak_deg: 0.0,
        most_evaluations: 0,
        fewest_evaluations: u32::MAX,
        most_substeps: 0,
        rejected: 0,
        trace: Vec::new(),
    };
    for index in 0..(15.0 / step).round() as usize {
        if changing {
            inputs.drive_speed = if index % 2 == 0 { speed + 1e-9 } else { speed };
        }
        let report = chassis
            .step(&mut state, &inputs, step)
            .unwrap_or_else(|e| panic!("{e}"));
        run.most_evaluations = run.most_evaluations.max(report.evaluations);
        run.fewest_evaluations = run.fewest_evaluations.min(report.evaluations);
        run.most_substeps = run.most_substeps.max(report.substeps);
        run.rejected += report.rejected;
        run.trace.push(state.configuration.pack());
        if (index + 1) % per_point == 0 {
            let pitch = outputs(chassis, &state, &inputs).joint_pitch;
            run.peak_deg = run.peak_deg.max((pitch - first).abs().to_degrees());
        }
    }
    run
}

/// Every step of P1, P3, P4 and V1 at 1 ms with an input changed before it, and at the paper's
/// 7.5 ms, makes exactly ⌈dt / solver.maxStep⌉ sub-steps, none rejected, and at most
/// [`fixed_step_evaluation_bound`] evaluations (counted by the step, not timed); the
/// variable-step mode on the same runs makes more in some steps (it retries at events).
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn a_fixed_step_makes_a_bounded_number_of_evaluations() {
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
        let parameters = scenario(speed, mode, height, DEFAULT_MAX_STEP);
        let chassis = build(&fixed(parameters));
        for (step, changing) in [
            (RIG_STEP, true),
            (RIG_STEP, false),
            (OUTPUT_INTERVAL, false),
        ] {
            let run = run_in_steps(&chassis, speed, step, changing);
            let substeps = substep_count(step, DEFAULT_MAX_STEP);
            let bound = fixed_step_evaluation_bound(step, DEFAULT_MAX_STEP);
            println!(
                "{name} fixed, {:.1} ms steps{}: {}–{} evaluations per step (bound {bound}), \
                 {} sub-steps",
                step * 1e3,
                if changing { ", input changed" } else { "" },
                run.fewest_evaluations,
                run.most_evaluations,
                run.most_substeps,
            );
            assert_eq!(run.rejected, 0, "{name}");
            assert_eq!(u64::from(run.most_substeps), substeps, "{name}");
            assert!(u64::from(run.most_evaluations) <= bound, "{name}");
            // Every sub-step's four stages are counted.
            assert!(u64::from(run.fewest_evaluations) >= 4 * substeps, "{name}");
        }
        let variable = run_in_steps(&build(&parameters), speed, RIG_STEP, true);
        println!(
            "{name} variable, 1 ms steps, input changed: up to {} evaluations per step, {} \
             rejected or retried",
            variable.most_evaluations, variable.rejected
        );
    }
}

/// The same calls give the same states bit for bit: two runs, a run continued from a copy and
/// from a serialized copy of its state.
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn the_fixed_step_mode_is_deterministic() {
    let chassis = build(&fixed(scenario(
        0.42,
        LegMode::ScheduleWheel,
        0.1,
        DEFAULT_MAX_STEP,
    )));
    let first = run_in_steps(&chassis, 0.42, RIG_STEP, true);
    let second = run_in_steps(&chassis, 0.42, RIG_STEP, true);
    assert!(first.trace == second.trace, "two runs differ");
    // Split at 4.2 s (on the obstacle, legs moving): a copy and a deserialized copy go on alike.
    let inputs = ChassisInputs::driving(0.42);
    let mut state = settle(&chassis, &inputs);
    for _ in 0..4200 {
        chassis
            .step(&mut state, &inputs, RIG_STEP)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    // The run takes its start by reference and copies it: a closure that takes a large state by
    // value and steps it in place was miscompiled by rustc 1.95 at opt-level 3 (the caller's
    // variable passed by pointer without the copy, so a second call went on from where the first
    // ended: rust-lang/rust#155241; docs/performance.md, "A copied state").
    let go_on = |start: &ChassisState| {
        let mut state = *start;
        (0..500)
            .map(|_| {
                chassis
                    .step(&mut state, &inputs, RIG_STEP)
                    .unwrap_or_else(|e| panic!("{e}"));
                state.configuration.pack()
            })
            .collect::<Vec<_>>()
    };
    let serialized = postcard::to_stdvec(&state).unwrap_or_else(|e| panic!("{e}"));
    let restored: ChassisState =
        postcard::from_bytes(&serialized).unwrap_or_else(|e| panic!("{e}"));
    let reference = go_on(&state);
    assert!(go_on(&state) == reference, "a copy of the state");
    assert!(go_on(&restored) == reference, "a deserialized copy");
}

/// The accuracy the fixed step costs: the P1/P3/P4/V1 peaks read on the 7.5 ms points, in
/// fixed 1 ms steps with an input changed every step (one 1 ms RK4 sub-step each) and in fixed
/// 7.5 ms steps (one 7.5 ms sub-step each, touchdowns and schedule boundaries not located),
/// against the default mode's 7.5 ms run, within [`FIXED_STEP_PEAK_BOUND`].
#[test]
#[cfg_attr(debug_assertions, ignore = "long run: cargo test --release")]
fn fixed_step_peaks_stay_within_their_documented_bound_of_the_default() {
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
        let parameters = scenario(speed, mode, height, DEFAULT_MAX_STEP);
        let default = run_in_steps(&build(&parameters), speed, OUTPUT_INTERVAL, false);
        let chassis = build(&fixed(parameters));
        for step in [RIG_STEP, OUTPUT_INTERVAL] {
            let run = run_in_steps(&chassis, speed, step, step < OUTPUT_INTERVAL);
            println!(
                "{name}: fixed {:.1} ms {:.4}°, default {:.4}°, difference {:+.4}°",
                step * 1e3,
                run.peak_deg,
                default.peak_deg,
                run.peak_deg - default.peak_deg
            );
            assert!(
                (run.peak_deg - default.peak_deg).abs() < FIXED_STEP_PEAK_BOUND,
                "{name} fixed at {step} s: {}° against the default's {}°",
                run.peak_deg,
                default.peak_deg
            );
        }
    }
}

/// The documented bound (deg) of the fixed step's peaks (1 ms and 7.5 ms steps) against the
/// default mode's (docs/chassis-model.md, fixed-step mode; measured: at most 0.023°, P3 at 1 ms).
const FIXED_STEP_PEAK_BOUND: f64 = 0.05;
