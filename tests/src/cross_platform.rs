//! What the cross-platform tests (platform_win64.rs, platform_aarch64.rs) share: the default
//! experiment, the linux64 reference run in this process, the report of the C master
//! tests/wine/fmu_runner.c run on another platform (under Wine or qemu), and the comparison of
//! both (issue 21).

use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::description::VariableType;
use crate::{Fmu, Status};

/// The agreement issue 21 asks of linux64 and the other platforms after the default experiment.
const RELATIVE_TOLERANCE: f64 = 1e-9;
/// The absolute part of the agreement, in SI units (1 pm, 1 prad, 1 pm/s², 1 pN): after 15 s the
/// chassis has settled, and its accelerations and vertical velocities are round-off residuals of
/// 1e-10 .. 1e-9 whose last digits depend on the platform's libm (msvcrt's and glibc's `sin`,
/// `atan2`, `exp` differ in the last bit); relative to themselves those differ by up to 5e-5.
/// Two values agree when |a − b| ≤ 1e-9·max(|a|, |b|) + 1e-12, as numpy's `isclose` counts it.
const ABSOLUTE_TOLERANCE: f64 = 1e-12;
/// Outputs at least this large (SI) are "significant": the worst relative difference is reported
/// over these; smaller ones are residuals, reported by their absolute difference.
const SIGNIFICANT: f64 = 1e-6;

pub struct Experiment {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
}

pub fn default_experiment(fmu: &Fmu) -> Experiment {
    let element = fmu
        .description
        .root
        .child("DefaultExperiment")
        .expect("every FMU declares a DefaultExperiment");
    let read = |name: &str| element.attribute(name).and_then(|v| v.parse::<f64>().ok());
    Experiment {
        start: read("startTime").unwrap_or(0.0),
        stop: read("stopTime").expect("DefaultExperiment stopTime"),
        step: read("stepSize").expect("DefaultExperiment stepSize"),
    }
}

/// The step count both runs use (the runner rounds the same way).
pub fn step_count(experiment: &Experiment) -> u32 {
    ((experiment.stop - experiment.start) / experiment.step + 0.5) as u32
}

/// The Real outputs after the default experiment, through the linux64 `.so` in this process.
fn linux64_outputs(fmu: &Arc<Fmu>, experiment: &Experiment, vrs: &[u32]) -> Vec<f64> {
    let mut instance = fmu.instantiate("linux64 reference");
    assert_eq!(
        instance.setup_experiment(None, experiment.start, Some(experiment.stop)),
        Status::Ok
    );
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert_eq!(instance.exit_initialization_mode(), Status::Ok);
    for i in 0..step_count(experiment) {
        let time = experiment.start + f64::from(i) * experiment.step;
        assert_eq!(
            instance.do_step(time, experiment.step),
            Status::Ok,
            "{}",
            instance.log().dump()
        );
    }
    let (status, values) = instance.get_real(vrs);
    assert_eq!(status, Status::Ok);
    values
}

/// The runner's arguments after the library path (tests/wine/fmu_runner.c's usage): the GUID,
/// the resource URI `resources` (written as the platform sees the folder), the experiment's
/// start, stop and step, and the value references to report.
pub fn runner_arguments(
    fmu: &Fmu,
    experiment: &Experiment,
    vrs: &[u32],
    resources: String,
) -> [String; 6] {
    let references: Vec<String> = vrs.iter().map(u32::to_string).collect();
    [
        fmu.description.guid.clone(),
        resources,
        format!("{:e}", experiment.start),
        format!("{:e}", experiment.stop),
        format!("{:e}", experiment.step),
        references.join(","),
    ]
}

/// What the runner printed.
pub struct RunnerReport {
    pub version: String,
    pub outputs: Vec<f64>,
    /// The serialized FMU state right after initialization (the runner's `initial_state`).
    pub initial_state: Vec<u8>,
    pub checks: Vec<(String, String)>,
}

/// Run `command` (a runner with its arguments) with a hang guard of `timeout` and read what it
/// printed; panics with the runner's output if it failed.
pub fn run_runner(id: &str, mut command: Command, timeout: Duration) -> RunnerReport {
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{id}: cannot start the runner: {e}"));
    let started = Instant::now();
    while child.try_wait().expect("wait for the runner").is_none() {
        if started.elapsed() > timeout {
            let _ = child.kill();
            panic!("{id}: the runner did not finish in {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let output = child.wait_with_output().expect("the runner's output");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut report = RunnerReport {
        version: String::new(),
        outputs: Vec::new(),
        initial_state: Vec::new(),
        checks: Vec::new(),
    };
    for line in stdout.lines().map(str::trim_end) {
        if let Some(version) = line.strip_prefix("version ") {
            report.version = version.to_owned();
        } else if let Some(values) = line.strip_prefix("outputs") {
            report.outputs = values
                .split_whitespace()
                .map(|hex| {
                    u64::from_str_radix(hex, 16)
                        .map(f64::from_bits)
                        .unwrap_or_else(|e| panic!("{id}: bad output bits {hex:?}: {e}"))
                })
                .collect();
        } else if let Some(hex) = line.strip_prefix("initial_state ") {
            report.initial_state = (0..hex.len() / 2)
                .map(|i| {
                    hex.get(2 * i..2 * i + 2)
                        .and_then(|byte| u8::from_str_radix(byte, 16).ok())
                        .unwrap_or_else(|| panic!("{id}: bad state byte at {i}"))
                })
                .collect();
        } else if let Some(check) = line.strip_prefix("check ") {
            let (name, result) = check.split_once(' ').unwrap_or((check, ""));
            report.checks.push((name.to_owned(), result.to_owned()));
        }
    }
    assert!(
        output.status.success(),
        "{id}: the runner failed ({}):\n{stdout}\n{stderr}",
        output.status
    );
    report
}

fn relative_difference(a: f64, b: f64) -> f64 {
    let scale = a.abs().max(b.abs());
    if scale == 0.0 {
        0.0
    } else {
        (a - b).abs() / scale
    }
}

fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= RELATIVE_TOLERANCE * a.abs().max(b.abs()) + ABSOLUTE_TOLERANCE
}

/// Run FMU `id`'s `platform` binary through `run` (given the FMU, its default experiment and the
/// value references of its Real outputs): every check of the runner must pass, and the Real
/// outputs after the default experiment must agree with the linux64 binary run in this process.
/// Prints the worst differences.
pub fn check_runner_agrees_with_linux64(
    id: &str,
    platform: &str,
    run: impl FnOnce(&Fmu, &Experiment, &[u32]) -> RunnerReport,
) {
    let fmu = Fmu::open(id);
    let experiment = default_experiment(&fmu);
    let outputs = crate::robust::named_outputs_of_type(&fmu, VariableType::Real);
    assert!(!outputs.is_empty(), "{id} has no Real outputs");
    let vrs: Vec<u32> = outputs.iter().map(|o| o.1).collect();

    let report = run(&fmu, &experiment, &vrs);
    assert_eq!(report.version, "2.0", "{id}: fmi2GetVersion on {platform}");
    let names: Vec<&str> = report.checks.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "default",
            "state",
            "reset",
            "bad_arguments",
            "illegal_sequence"
        ],
        "{id}: the runner's checks"
    );
    for (name, result) in &report.checks {
        assert_eq!(result, "ok", "{id}: check {name}");
    }
    assert_eq!(report.outputs.len(), vrs.len(), "{id}: output count");

    let linux = linux64_outputs(&fmu, &experiment, &vrs);
    let compared: Vec<(&str, f64, f64)> = outputs
        .iter()
        .zip(linux.iter().zip(&report.outputs))
        .map(|((name, _), (l, w))| {
            assert!(l.is_finite() && w.is_finite(), "{id}: {name} = {l} / {w}");
            (name.as_str(), *l, *w)
        })
        .collect();
    let worst_by = |significant: bool, measure: fn(f64, f64) -> f64| {
        compared
            .iter()
            .filter(|(_, l, w)| (l.abs().max(w.abs()) >= SIGNIFICANT) == significant)
            .map(|(name, l, w)| (measure(*l, *w), *name, *l, *w))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let worst_relative = worst_by(true, relative_difference);
    let worst_residual = worst_by(false, |l, w| (l - w).abs());
    let identical = compared
        .iter()
        .filter(|(_, l, w)| l.to_bits() == w.to_bits())
        .count();
    println!(
        "{id}: {} steps of {} s; {} Real outputs, {identical} bit-identical on linux64 and {platform}",
        step_count(&experiment),
        experiment.step,
        vrs.len(),
    );
    if let Some((difference, name, l, w)) = worst_relative {
        println!(
            "  worst relative difference of the outputs >= {SIGNIFICANT:e}: {difference:.3e} \
             ({name}: linux64 {l:e}, {platform} {w:e})"
        );
    }
    if let Some((difference, name, l, w)) = worst_residual {
        println!(
            "  worst absolute difference of the outputs < {SIGNIFICANT:e}: {difference:.3e} \
             ({name}: linux64 {l:e}, {platform} {w:e}, relative {:.3e})",
            relative_difference(l, w)
        );
    }
    let disagreeing: Vec<String> = compared
        .iter()
        .filter(|(_, l, w)| !agree(*l, *w))
        .map(|(name, l, w)| format!("{name}: linux64 {l:e}, {platform} {w:e}"))
        .collect();
    assert!(
        disagreeing.is_empty(),
        "{id}: outputs differ by more than 1e-9 relative + 1e-12 between linux64 and {platform}:\n{}",
        disagreeing.join("\n")
    );
}
