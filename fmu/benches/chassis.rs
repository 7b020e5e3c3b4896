//! Speed of the chassis model at model level (issue 6, docs/performance.md):
//!
//! * `p3_run`: the paper scenario P3 (15 s: equilibrium, then 2000 steps of 7.5 ms with every
//!   output read after each step), as the FMU runs it;
//! * `evaluation`: one model evaluation (the integrator's unit of cost), on flat ground and on
//!   the obstacle;
//! * `step`: one 7.5 ms step (at the default `solver.maxStep`, one controlled sub-step when
//!   nothing happens) and `outputs` (every output, from the evaluation the step cached);
//! * `comfort_meter_7_5ms`: the whole-body vibration meter's work in one quiet step.
//!
//! `cargo bench -p fmu --bench chassis` prints the median, minimum and maximum of at least ten
//! runs of each and writes them to `<target>/bench/chassis.json` (an own harness, like the C-API
//! bench: criterion's statistics added nothing the medians of repeated runs do not show, and its
//! dependencies were a third of the test build).

// A benchmark is no importer-reachable path: failing loudly on a broken scenario is right.
#![allow(clippy::panic, clippy::indexing_slicing)]

use std::hint::black_box;
use std::time::Instant;

use fmu::model::chassis::{
    Chassis, ChassisInputs, ChassisParameters, ChassisState, LegClock, LegMode,
};
use fmu::model::comfort::{MeterInput, VibrationMeter};
use fmu::model::terrain::Obstacle;

const OUTPUT_INTERVAL: f64 = 0.0075;
const SPEED: f64 = 0.42;

/// P3 of MODEL.md §11: 0.42 m/s, the schedule in its wheel reading on the distance clock.
fn p3() -> (Chassis, ChassisInputs) {
    let parameters = ChassisParameters {
        obstacle: Obstacle {
            start_x: SPEED * 3.8 + 0.0478,
            ..Obstacle::default()
        },
        leg_mode: LegMode::ScheduleWheel,
        leg_clock: LegClock::Distance,
        ..ChassisParameters::default()
    };
    match Chassis::new(&parameters) {
        Ok(chassis) => (chassis, ChassisInputs::driving(SPEED)),
        Err(error) => panic!("P3 parameters: {error}"),
    }
}

/// The whole run; returns the peak joint pitch (rad) and the sub-step counts.
fn run_p3(chassis: &Chassis, inputs: &ChassisInputs) -> (f64, u32, u32) {
    let mut state = chassis
        .equilibrium(inputs)
        .unwrap_or_else(|e| panic!("equilibrium: {e}"));
    let first = chassis
        .outputs(&state, inputs)
        .unwrap_or_else(|e| panic!("{e}"))
        .joint_pitch;
    let (mut peak, mut substeps, mut rejected) = (0.0_f64, 0, 0);
    for _ in 0..2000 {
        let report = chassis
            .advance(&mut state, inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
        substeps += report.substeps;
        rejected += report.rejected;
        let outputs = chassis
            .outputs(&state, inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        peak = peak.max((black_box(outputs).joint_pitch - first).abs());
    }
    (peak, substeps, rejected)
}

/// The P3 state at `time` (s).
fn state_at(chassis: &Chassis, inputs: &ChassisInputs, time: f64) -> ChassisState {
    let mut state = chassis
        .equilibrium(inputs)
        .unwrap_or_else(|e| panic!("equilibrium: {e}"));
    for _ in 0..(time / OUTPUT_INTERVAL).round() as usize {
        chassis
            .advance(&mut state, inputs, OUTPUT_INTERVAL)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    state
}

/// Median, minimum and maximum wall time per iteration (s) over `runs` runs of `iterations`.
struct Summary {
    name: &'static str,
    runs: usize,
    iterations: usize,
    median: f64,
    min: f64,
    max: f64,
}

fn summarize(
    name: &'static str,
    runs: usize,
    iterations: usize,
    mut work: impl FnMut(),
) -> Summary {
    work();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..iterations {
                work();
            }
            start.elapsed().as_secs_f64() / iterations as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let median = if times.len() % 2 == 1 {
        times[times.len() / 2]
    } else {
        0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2])
    };
    Summary {
        name,
        runs,
        iterations,
        median,
        min: times[0],
        max: times[times.len() - 1],
    }
}

fn format_time(seconds: f64) -> String {
    if seconds >= 1e-3 {
        format!("{:.3} ms", seconds * 1e3)
    } else if seconds >= 1e-6 {
        format!("{:.3} µs", seconds * 1e6)
    } else {
        format!("{:.1} ns", seconds * 1e9)
    }
}

fn target_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join("target")
        })
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn summary() {
    let (chassis, inputs) = p3();
    let (peak, substeps, rejected) = run_p3(&chassis, &inputs);
    println!(
        "P3: peak joint pitch {:.4}° (MODEL.md §11: 7.15°), {substeps} sub-steps, {rejected} \
         rejected, over 2000 steps of 7.5 ms; load average {}",
        peak.to_degrees(),
        load_average()
    );
    println!(
        "sizes: Chassis {} B, ChassisState {} B, ForestryChassis (the FMU model) {} B",
        std::mem::size_of::<Chassis>(),
        std::mem::size_of::<ChassisState>(),
        std::mem::size_of::<fmu::fmus::forestry_chassis::ForestryChassis>()
    );
    let flat = state_at(&chassis, &inputs, 2.0);
    let climbing = state_at(&chassis, &inputs, 4.0);
    let (mut meter, mut meter_time) = (VibrationMeter::new(), 0.0);
    meter.restart(0.0, &MeterInput::default());
    let results = [
        summarize("p3_run", 10, 1, || {
            black_box(run_p3(&chassis, &inputs));
        }),
        summarize("evaluation_flat", 15, 2000, || {
            black_box(
                chassis
                    .evaluate_accelerations(black_box(&flat), &inputs)
                    .ok(),
            );
        }),
        summarize("evaluation_on_obstacle", 15, 2000, || {
            black_box(
                chassis
                    .evaluate_accelerations(black_box(&climbing), &inputs)
                    .ok(),
            );
        }),
        summarize("step_7_5ms_flat", 15, 200, || {
            let mut state = flat;
            black_box(chassis.step(&mut state, &inputs, OUTPUT_INTERVAL).ok());
        }),
        summarize("outputs", 15, 2000, || {
            black_box(chassis.outputs(black_box(&flat), &inputs).ok());
        }),
        summarize("comfort_meter_7_5ms", 15, 2000, || {
            // The vibration meter's share of one quiet step: one piece of 7.5 ms (3 samples of
            // the 5 weighted channels at 400 Hz); the step adds one `comfort_input` per
            // sub-step (a few cross products).
            meter_time += OUTPUT_INTERVAL;
            let phase = meter_time * 37.0;
            meter.accept(
                meter_time,
                black_box(&MeterInput {
                    seat: [phase.sin(), phase.cos(), 0.5 * phase.sin()],
                    vertical: [phase.cos(), 0.3],
                }),
            );
            black_box(&meter);
        }),
    ];
    let mut json = format!(
        "{{\n  \"bench\": \"fmu/benches/chassis.rs\",\n  \"load_average\": \"{}\",\n  \"p3_peak_pitch_deg\": {:.6},\n  \"p3_substeps\": {substeps},\n  \"p3_rejected\": {rejected},\n  \"results\": {{\n",
        load_average(),
        peak.to_degrees()
    );
    for (index, r) in results.iter().enumerate() {
        println!(
            "{:<24} median {:>11}  min {:>11}  max {:>11}  ({} runs × {})",
            r.name,
            format_time(r.median),
            format_time(r.min),
            format_time(r.max),
            r.runs,
            r.iterations
        );
        json.push_str(&format!(
            "    \"{}\": {{ \"median_s\": {:e}, \"min_s\": {:e}, \"max_s\": {:e}, \"runs\": {}, \"iterations\": {} }}{}\n",
            r.name,
            r.median,
            r.min,
            r.max,
            r.runs,
            r.iterations,
            if index + 1 < results.len() { "," } else { "" }
        ));
    }
    json.push_str("  }\n}\n");
    let dir = target_dir().join("bench");
    let path = dir.join("chassis.json");
    match std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, json)) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(error) => eprintln!("cannot write {}: {error}", path.display()),
    }
}

fn main() {
    // Arguments are ignored (cargo passes `--bench`; five workloads need no filter).
    summary();
}
