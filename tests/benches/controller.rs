//! Cost of one LevelingController sample (issue 18: the scanner preview), plain Rust, no FMI.
//!
//! The P1 (0.42 m/s) and V1 (2 m/s) closed loops and the rough ground of ISO 8608 class E (1 m/s) of the plain-Rust chassis and controller are run
//! once per preview (scanner, the default `preview.source`; obstacle parameters; wheelbase) to
//! record the controller's measurements at every communication step (7.5 ms, 15 s); then a fresh
//! controller replays them, each `LevelingController::step` timed on its own. Printed per case:
//! the median and the 90th percentile of the per-step times over all repetitions, and the
//! median of the whole replays (and "FMU": the same replay through the LevelingController FMU's
//! shell in-process, inputs set, outputs read, `fmi2DoStep`, per communication step),. The controller's work does not depend on whether its commands
//! act (the recorded measurements are those of the closed loop), so this is the cost a closed
//! loop pays per sample. `cargo bench -p fmu-tests --bench controller` (`-- --quick` for fewer
//! repetitions, `-- --once` one replay of the scanner P1 case, for `valgrind --tool=callgrind`).

use std::time::Instant;

use fmu::fmi2::instance::Instance;
use fmu::fmi2::logging::Logger;
use fmu::fmi2::state::Interface;
use fmu::fmi2::FmuModel;
use fmu::fmus::leveling_controller::LevelingController as ControllerFmu;
use fmu::model::chassis::{Chassis, ChassisInputs, ChassisParameters, LegMode, ScannerParameters};
use fmu::model::controller::closed_loop::measurements;
use fmu::model::controller::{LevelingController, LevelingParameters, Measurements, PreviewSource};
use fmu::model::terrain::{LayerSpec, RoughnessClass};

const STEP: f64 = 0.0075;
const STOP: f64 = 15.0;

#[derive(Clone, Copy)]
enum Preview {
    Scanner,
    Obstacle,
    Wheelbase,
}

fn controller_parameters(preview: Preview, chassis: &ChassisParameters) -> LevelingParameters {
    let mut p = LevelingParameters::default();
    match preview {
        Preview::Scanner | Preview::Obstacle => {
            p.preview.enabled = true;
            p.preview.source = if matches!(preview, Preview::Scanner) {
                PreviewSource::Scanner
            } else {
                PreviewSource::Obstacle
            };
            p.preview.obstacle = chassis.obstacle;
        }
        Preview::Wheelbase => p.wheelbase_preview = true,
    }
    p
}

/// The measurements of the closed loop at `speed` (MODEL.md §6.3's placement: the front wheel
/// meets the obstacle at 3.8 s; with `rough`, ISO 8608 class E ground of seed 1 instead, as the
/// field study's), one per communication step, Gauss–Seidel.
fn record(
    speed: f64,
    preview: Preview,
    rough: bool,
) -> Result<(LevelingParameters, Vec<Measurements>), String> {
    let mut chassis = ChassisParameters::default();
    chassis.obstacle.start_x = if rough { 1e4 } else { speed * 3.8 + 0.0478 };
    chassis.leg_mode = LegMode::External;
    let controller = controller_parameters(preview, &chassis);
    let mut model = Chassis::new(&chassis).map_err(|e| e.to_string())?;
    if rough {
        model = model.with_layers(&[LayerSpec::Rough {
            class: RoughnessClass::E,
            seed: 1,
        }])?;
    }
    let mut inputs = ChassisInputs::driving(speed);
    let mut state = model.equilibrium(&inputs).map_err(|e| e.to_string())?;
    let mut law = LevelingController::new(controller).map_err(|e| e.to_string())?;
    let scanner = ScannerParameters {
        range: controller.preview.scanner_range,
        ..ScannerParameters::default()
    };
    let mut recorded = Vec::new();
    for _ in 0..(STOP / STEP).round() as usize {
        model
            .advance(&mut state, &inputs, STEP)
            .map_err(|e| e.to_string())?;
        let outputs = model.outputs(&state, &inputs).map_err(|e| e.to_string())?;
        let scan = model.scan(&outputs, state.configuration.time, &scanner);
        let measured = measurements(&outputs, &scan);
        inputs.cylinder_velocities = law.step(&measured, STEP).cylinder_velocities;
        recorded.push(measured);
    }
    Ok((controller, recorded))
}

/// One replay: the time of every step (s), appended to `times`; returns the whole replay's.
fn replay(
    parameters: LevelingParameters,
    recorded: &[Measurements],
    times: &mut Vec<f64>,
) -> Result<(f64, u64), String> {
    let mut law = LevelingController::new(parameters).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let mut commanded = Vec::with_capacity(recorded.len());
    for measured in recorded {
        let before = Instant::now();
        let commands = law.step(std::hint::black_box(measured), STEP);
        times.push(before.elapsed().as_secs_f64());
        commanded.push(commands);
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok((elapsed, fingerprint(&commanded)))
}

/// FNV-1a over the bits of every commanded cylinder velocity: equal fingerprints of two builds
/// mean the same commands to the bit.
fn fingerprint(commanded: &[fmu::model::controller::Commands]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325_u64;
    for commands in commanded {
        for c in &commands.cylinder_velocities {
            for value in [c.lift, c.drop] {
                for byte in value.to_bits().to_le_bytes() {
                    hash = (hash ^ u64::from(byte)).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
    }
    hash
}

/// The measurements as the controller FMU's inputs, in [`input_names`]' order.
fn input_values(m: &Measurements) -> Vec<f64> {
    let mut values = vec![
        m.rear_pitch,
        m.rear_roll,
        m.rear_vz,
        m.joint_pitch,
        m.joint_roll,
    ];
    for c in &m.cylinders {
        values.extend([c.lift, c.drop]);
    }
    values.extend([m.distance, m.speed]);
    values.extend(m.scan_left);
    values.extend(m.scan_right);
    values
}

fn input_names() -> Vec<String> {
    let mut names: Vec<String> = [
        "rearFrame.pitch",
        "rearFrame.roll",
        "rearFrame.vz",
        "joint.pitch",
        "joint.roll",
    ]
    .map(String::from)
    .to_vec();
    for leg in 1..=4 {
        names.push(format!("leg[{leg}].liftCylinder.length"));
        names.push(format!("leg[{leg}].dropCylinder.length"));
    }
    names.extend(["distance".to_owned(), "speed".to_owned()]);
    for side in ["left", "right"] {
        for point in 1..=16 {
            names.push(format!("scanner.{side}.height[{point}]"));
        }
    }
    names
}

/// The replay through the LevelingController FMU's shell in-process (no dlopen), as a
/// Gauss–Seidel master drives it: all 46 inputs set, the 8 cylinder velocities read, one
/// `fmi2DoStep`, timed per communication step. Scanner preview.
fn fmu_replay(recorded: &[Measurements], times: &mut Vec<f64>) -> Result<(f64, u64), String> {
    let variables = ControllerFmu::variables();
    let reference = |name: &str| {
        variables
            .by_name(name)
            .map(|v| v.decl.value_reference)
            .ok_or_else(|| format!("no variable {name}"))
    };
    let inputs = input_names()
        .iter()
        .map(|n| reference(n))
        .collect::<Result<Vec<u32>, String>>()?;
    let mut outputs = Vec::new();
    for leg in 1..=4 {
        outputs.push(reference(&format!("leg[{leg}].liftCylinder.velocity"))?);
        outputs.push(reference(&format!("leg[{leg}].dropCylinder.velocity"))?);
    }
    let ok = |status: fmu::fmi2::ffi::fmi2Status, call: &str| {
        if status == fmu::fmi2::ffi::fmi2Status::OK {
            Ok(())
        } else {
            Err(format!("{call}: {status:?}"))
        }
    };
    let logger = Logger::new(None, std::ptr::null_mut(), "bench", false);
    let mut instance =
        Instance::<ControllerFmu>::new("bench", Interface::CoSimulation, logger, None);
    ok(instance.setup_experiment(None, 0.0, None), "setup")?;
    ok(instance.enter_initialization_mode(), "enter")?;
    ok(
        instance.set_boolean(&[reference("preview.enabled")?], &[true]),
        "preview.enabled",
    )?;
    ok(instance.exit_initialization_mode(), "exit")?;
    let mut velocities = [0.0; 8];
    let mut commanded = Vec::with_capacity(recorded.len());
    let start = Instant::now();
    for (k, measured) in recorded.iter().enumerate() {
        let values = input_values(measured);
        let before = Instant::now();
        ok(instance.set_real(&inputs, &values), "set")?;
        ok(instance.get_real(&outputs, &mut velocities), "get")?;
        ok(instance.do_step(k as f64 * STEP, STEP), "step")?;
        times.push(before.elapsed().as_secs_f64());
        commanded.push(velocities);
    }
    let elapsed = start.elapsed().as_secs_f64();
    let mut hash = 0xcbf2_9ce4_8422_2325_u64;
    for value in commanded.iter().flatten() {
        for byte in value.to_bits().to_le_bytes() {
            hash = (hash ^ u64::from(byte)).wrapping_mul(0x100_0000_01b3);
        }
    }
    Ok((elapsed, hash))
}

fn percentile(values: &[f64], share: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    if sorted.is_empty() {
        return f64::NAN;
    }
    let index = ((sorted.len() - 1) as f64 * share).round() as usize;
    sorted[index.min(sorted.len() - 1)]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let once = args.iter().any(|a| a == "--once");
    let quick = args.iter().any(|a| a == "--quick");
    let repetitions = if once {
        1
    } else if quick {
        3
    } else {
        10
    };
    let cases: &[(&str, f64, Preview, bool)] = if once {
        &[("scanner P1", 0.42, Preview::Scanner, false)]
    } else {
        &[
            ("scanner P1", 0.42, Preview::Scanner, false),
            ("scanner V1", 2.0, Preview::Scanner, false),
            ("scanner P1 FMU", 0.42, Preview::Scanner, false),
            ("scanner ISO E", 1.0, Preview::Scanner, true),
            ("obstacle P1", 0.42, Preview::Obstacle, false),
            ("wheelbase P1", 0.42, Preview::Wheelbase, false),
        ]
    };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average: {}", load.trim());
    for &(name, speed, preview, rough) in cases {
        let (parameters, recorded) = match record(speed, preview, rough) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1);
            }
        };
        let mut steps = Vec::new();
        let mut replays = Vec::new();
        let mut commands_fingerprint = 0;
        for _ in 0..repetitions {
            let through_fmu = matches!(preview, Preview::Scanner) && name.ends_with("FMU");
            let result = if through_fmu {
                fmu_replay(&recorded, &mut steps)
            } else {
                replay(parameters, &recorded, &mut steps)
            };
            match result {
                Ok((t, fingerprint)) => {
                    replays.push(t);
                    commands_fingerprint = fingerprint;
                }
                Err(e) => {
                    eprintln!("{name}: {e}");
                    std::process::exit(1);
                }
            }
        }
        println!(
            "{name:<14} per step: median {:8.2} us, p90 {:8.2} us; whole replay ({} steps) median {:8.2} ms; commands {commands_fingerprint:016x}",
            1e6 * percentile(&steps, 0.5),
            1e6 * percentile(&steps, 0.9),
            recorded.len(),
            1e3 * percentile(&replays, 0.5),
        );
    }
}
