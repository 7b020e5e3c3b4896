//! Extreme but finite values for every Real input and parameter of every packaged FMU (issue 12,
//! point 5): ±1e6, ±1e300, the smallest subnormal and −0. Each must give a result (finite
//! outputs) or a clear refusal (`fmi2Error` / `fmi2Discard` with a logged message), and no call
//! may hang: the cost of a call must not grow with an input or parameter value.
//!
//! The hang guard is generous and no timing assertion: the case runs in a worker thread that
//! reports after every FMI call, and the test fails if a call has not returned after
//! [`CALL_GUARD`].

use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

use fmu_tests::description::{ModelVariable, VariableType};
use fmu_tests::robust;
use fmu_tests::{Fmu, Instance, Status};

/// The values of issue 12: large, astronomically large, subnormal and negative zero.
const EXTREMES: [f64; 6] = [1e6, -1e6, 1e300, -1e300, 5e-324, -0.0];
/// Communication step and steps after the value is set.
const STEP: f64 = 0.0075;
const STEPS: usize = 3;
/// Longest any single FMI call may take before the case counts as hung (s).
const CALL_GUARD: Duration = Duration::from_secs(10);

/// The Real inputs and non-constant parameters of `fmu`.
fn extreme_targets(fmu: &Fmu) -> Vec<ModelVariable> {
    fmu.description
        .variables
        .iter()
        .filter(|v| v.ty == VariableType::Real)
        .filter(|v| {
            v.causality == "input" || (v.causality == "parameter" && v.variability != "constant")
        })
        .cloned()
        .collect()
}

/// What one case ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Accepted and stepped: every output finite after every step.
    Result,
    /// Refused with a logged message (fmi2Error or fmi2Discard).
    Refused,
}

/// A refusal must come with a message of at least that severity.
fn refused(instance: &Instance, status: Status, what: &str) -> Result<Outcome, String> {
    let logged = instance
        .messages()
        .iter()
        .any(|m| m.status >= status as i32 && !m.text.trim().is_empty());
    if logged {
        Ok(Outcome::Refused)
    } else {
        Err(format!("{what}: {status:?} without a message"))
    }
}

/// Sets `variable` to `value` (a parameter before initialization, an input after the first
/// step), initializes and steps; reports after every call on `progress`.
fn run_case(
    fmu: &Arc<Fmu>,
    variable: &ModelVariable,
    value: f64,
    progress: &mpsc::Sender<&'static str>,
) -> Result<Outcome, String> {
    let what = format!(
        "{}: {} = {value:e}",
        fmu.description.model_identifier, variable.name
    );
    let report = |call: &'static str| {
        let _ = progress.send(call);
    };
    let outputs = robust::outputs_of_type(fmu, VariableType::Real);
    let mut instance = fmu.instantiate("extremes");
    report("fmi2Instantiate");
    let vr = variable.value_reference;
    let is_input = variable.causality == "input";
    if !is_input {
        let status = instance.set_real(&[vr], &[value]);
        report("fmi2SetReal");
        match status {
            Status::Ok => {}
            Status::Error => return refused(&instance, status, &what),
            other => return Err(format!("{what}: fmi2SetReal answered {other:?}")),
        }
    }
    let status = instance.setup_experiment(None, 0.0, None);
    report("fmi2SetupExperiment");
    if status != Status::Ok {
        return Err(format!("{what}: fmi2SetupExperiment answered {status:?}"));
    }
    let status = instance.enter_initialization_mode();
    report("fmi2EnterInitializationMode");
    if status != Status::Ok {
        return Err(format!(
            "{what}: fmi2EnterInitializationMode answered {status:?}"
        ));
    }
    let status = instance.exit_initialization_mode();
    report("fmi2ExitInitializationMode");
    match status {
        Status::Ok | Status::Warning => {}
        Status::Error => return refused(&instance, status, &what),
        other => {
            return Err(format!(
                "{what}: fmi2ExitInitializationMode answered {other:?}"
            ))
        }
    }
    let mut time = 0.0;
    if is_input {
        // One ordinary step first, so the value arrives at a running model.
        let status = instance.do_step(time, STEP);
        report("fmi2DoStep");
        if !matches!(status, Status::Ok | Status::Warning) {
            return Err(format!(
                "{what}: the first, ordinary step answered {status:?}"
            ));
        }
        time += STEP;
        let status = instance.set_real(&[vr], &[value]);
        report("fmi2SetReal");
        match status {
            Status::Ok => {}
            Status::Error => return refused(&instance, status, &what),
            other => return Err(format!("{what}: fmi2SetReal answered {other:?}")),
        }
        // The controller evaluates its inputs as they are read: read before stepping.
        let (status, _) = instance.get_real(&outputs);
        report("fmi2GetReal");
        if status == Status::Error {
            return refused(&instance, status, &what);
        }
    }
    for _ in 0..STEPS {
        let status = instance.do_step(time, STEP);
        report("fmi2DoStep");
        match status {
            Status::Ok | Status::Warning => {}
            Status::Discard | Status::Error => return refused(&instance, status, &what),
            other => return Err(format!("{what}: fmi2DoStep answered {other:?}")),
        }
        time += STEP;
        let (status, values) = instance.get_real(&outputs);
        report("fmi2GetReal");
        if status != Status::Ok {
            return Err(format!("{what}: fmi2GetReal answered {status:?}"));
        }
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "{what}: accepted, but output {} reads {} after a step",
                bad, values[bad]
            ));
        }
    }
    Ok(Outcome::Result)
}

/// Runs one case in a worker thread under the per-call hang guard.
fn guarded(fmu: &Arc<Fmu>, variable: &ModelVariable, value: f64) -> Result<Outcome, String> {
    let (progress, calls) = mpsc::channel();
    let (done, result) = mpsc::channel();
    let worker = {
        let fmu = Arc::clone(fmu);
        let variable = variable.clone();
        std::thread::spawn(move || {
            let outcome = run_case(&fmu, &variable, value, &progress);
            let _ = done.send(outcome);
        })
    };
    let mut last = "nothing yet";
    loop {
        if let Ok(outcome) = result.try_recv() {
            let _ = worker.join();
            return outcome;
        }
        match calls.recv_timeout(CALL_GUARD) {
            Ok(call) => last = call,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                // The worker ended (its result is waiting, or it panicked).
                return match result.recv() {
                    Ok(outcome) => {
                        let _ = worker.join();
                        outcome
                    }
                    Err(_) => Err(format!(
                        "{}: {} = {value:e}: the case panicked",
                        fmu.description.model_identifier, variable.name
                    )),
                };
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                // The thread is left behind; the test fails now.
                return Err(format!(
                    "{}: {} = {value:e}: a call after {last} did not return within {CALL_GUARD:?}",
                    fmu.description.model_identifier, variable.name
                ));
            }
        }
    }
}

#[test]
fn extreme_finite_values_give_a_result_or_a_clear_refusal_and_never_hang() {
    let mut failures = Vec::new();
    let (mut results, mut refusals) = (0, 0);
    for fmu in robust::packaged() {
        let targets = extreme_targets(&fmu);
        assert!(
            !targets.is_empty(),
            "{}: no Real input or parameter",
            fmu.description.model_identifier
        );
        for variable in &targets {
            for value in EXTREMES {
                match guarded(&fmu, variable, value) {
                    Ok(Outcome::Result) => results += 1,
                    Ok(Outcome::Refused) => refusals += 1,
                    Err(failure) => failures.push(failure),
                }
            }
        }
    }
    println!("{results} cases gave a result, {refusals} were refused with a message");
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Both kinds occur: the test is not vacuous either way.
    assert!(results > 0 && refusals > 0, "{results} {refusals}");
}
