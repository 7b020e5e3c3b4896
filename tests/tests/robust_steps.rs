//! fmi2SetupExperiment and fmi2DoStep with bad times, for every FMU of the suite (issue 5):
//! h ≤ 0, NaN, ±Inf; a non-finite or mismatched communication point (ahead and behind, and
//! after a start time other than 0); a step past the stop time; stopTime < startTime and
//! non-finite experiment times; and a very large step (1000 s), which the shell either completes
//! or refuses with a message, as docs/fmi-shell.md says ("more than 1e8 sub-steps in one call is
//! refused"). Every refusal is `fmi2Error` with a message naming the function, and leaves the
//! instance's time where it was.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use fmu_tests::fmi2;
use fmu_tests::robust::{self, SUBJECTS};
use fmu_tests::{Fmu, Instance, Status};

fn initialized(fmu: &Arc<Fmu>, start: f64, stop: Option<f64>) -> Instance {
    let mut instance = fmu.instantiate("steps");
    assert_eq!(
        instance.setup_experiment(None, start, stop),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert!(
        matches!(
            instance.exit_initialization_mode(),
            Status::Ok | Status::Warning
        ),
        "{}",
        instance.log().dump()
    );
    instance.log().clear();
    instance
}

/// The time the instance is at, seen through fmi2LastSuccessfulTime (legal in Error too).
fn last_successful_time(instance: &mut Instance) -> f64 {
    let (status, time) = instance.get_real_status(fmi2::LAST_SUCCESSFUL_TIME);
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    time
}

fn assert_step_refused(instance: &mut Instance, time: f64, step: f64, what: &str) {
    let before = last_successful_time(instance);
    let status = instance.do_step(time, step);
    let message = instance.assert_error(status, &["fmi2DoStep"]);
    assert!(message.len() > "fmi2DoStep: ".len(), "{what}: empty reason");
    assert_eq!(
        last_successful_time(instance).to_bits(),
        before.to_bits(),
        "{what}: the time moved"
    );
}

#[test]
fn step_sizes_that_are_not_positive_and_finite_are_refused() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let bad = [
            0.0,
            -0.0,
            -1e-300,
            -0.01,
            -1e300,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for step in bad {
            let mut instance = initialized(&fmu, 0.0, None);
            assert_step_refused(
                &mut instance,
                0.0,
                step,
                &format!("{}: h = {step}", subject.name()),
            );
            // After a step, too.
            let mut instance = initialized(&fmu, 0.0, None);
            assert_eq!(instance.do_step(0.0, 0.01), Status::Ok);
            assert_step_refused(
                &mut instance,
                0.01,
                step,
                &format!("{}: h = {step} after a step", subject.name()),
            );
        }
    }
}

#[test]
fn communication_points_that_are_not_the_current_time_are_refused() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        for start in [0.0_f64, 5.0, -3.0, 1e6] {
            let wrong = [
                start + 0.01,
                start - 0.01,
                start + 1e-6 * start.abs().max(1.0),
                -start - 1.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ];
            for time in wrong {
                let mut instance = initialized(&fmu, start, None);
                assert_step_refused(
                    &mut instance,
                    time,
                    0.01,
                    &format!("{}: start {start}, t = {time}", subject.name()),
                );
            }
            // The start time itself is the first communication point.
            let mut instance = initialized(&fmu, start, None);
            assert_eq!(
                instance.do_step(start, 0.01),
                Status::Ok,
                "{}: start {start}: {}",
                subject.name(),
                instance.log().dump()
            );
            // Behind and ahead of the current time after a step.
            for time in [start, start + 0.02] {
                let mut again = initialized(&fmu, start, None);
                assert_eq!(again.do_step(start, 0.01), Status::Ok);
                assert_step_refused(
                    &mut again,
                    time,
                    0.01,
                    &format!("{}: t = {time} after one step", subject.name()),
                );
            }
        }
    }
}

#[test]
fn a_step_past_the_stop_time_is_refused_and_one_up_to_it_is_not() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        for (start, stop) in [(0.0, 1.0), (2.0, 2.5), (-1.0, 0.0)] {
            let span = stop - start;
            for step in [span * (1.0 + 1e-6), span + 0.5, 1e3] {
                let mut instance = initialized(&fmu, start, Some(stop));
                assert_step_refused(
                    &mut instance,
                    start,
                    step,
                    &format!("{}: [{start}, {stop}], h = {step}", subject.name()),
                );
            }
            let mut instance = initialized(&fmu, start, Some(stop));
            assert_eq!(instance.do_step(start, span * 0.5), Status::Ok);
            assert_eq!(
                instance.do_step(start + span * 0.5, span * 0.5),
                Status::Ok,
                "{}",
                instance.log().dump()
            );
            assert_step_refused(
                &mut instance,
                stop,
                1e-3,
                &format!("{}: a step after the stop time", subject.name()),
            );
        }
    }
}

#[test]
fn experiments_ending_before_they_start_or_at_non_finite_times_are_refused() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let bad = [
            (0.0, Some(-1.0)),
            (10.0, Some(9.999)),
            (f64::NAN, None),
            (f64::INFINITY, None),
            (f64::NEG_INFINITY, Some(0.0)),
            (0.0, Some(f64::NAN)),
            (0.0, Some(f64::INFINITY)),
        ];
        for (start, stop) in bad {
            let mut instance = fmu.instantiate("experiment");
            let status = instance.setup_experiment(None, start, stop);
            instance.assert_error(status, &["fmi2SetupExperiment"]);
        }
        for tolerance in [f64::NAN, -1e-6, 0.0, f64::INFINITY] {
            let mut instance = fmu.instantiate("tolerance");
            let status = instance.setup_experiment(Some(tolerance), 0.0, None);
            instance.assert_error(status, &["fmi2SetupExperiment", "tolerance"]);
        }
        // stop == start is a legal (empty) experiment.
        let mut instance = fmu.instantiate("empty experiment");
        assert_eq!(
            instance.setup_experiment(None, 3.0, Some(3.0)),
            Status::Ok,
            "{}",
            instance.log().dump()
        );
    }
}

/// Aborts the test process if it is still alive after `limit` (a hang guard, not a speed check:
/// the speed of these calls is measured by `cargo bench -p fmu-tests --bench capi`). Disarmed
/// when dropped.
struct HangGuard(Arc<AtomicBool>);

impl HangGuard {
    fn arm(what: &'static str, limit: Duration) -> Self {
        let done = Arc::new(AtomicBool::new(false));
        let watched = Arc::clone(&done);
        std::thread::spawn(move || {
            let tick = Duration::from_millis(100);
            let mut waited = Duration::ZERO;
            while waited < limit {
                if watched.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(tick);
                waited += tick;
            }
            eprintln!("{what} hangs: still running after {limit:?}");
            std::process::abort();
        });
        Self(done)
    }
}

impl Drop for HangGuard {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Far above any machine's time for these calls (a 1000 s chassis step takes seconds).
const HANG_LIMIT: Duration = Duration::from_secs(600);

/// The `solver.maxStep` the instance uses (its start value unless `set`).
fn max_step(fmu: &Fmu) -> Option<f64> {
    fmu.description
        .variable("solver.maxStep")
        .and_then(|v| v.start_real())
}

#[test]
fn a_1000_s_step_is_completed_or_refused_with_a_message() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let mut instance = initialized(&fmu, 0.0, None);
        let guard = HangGuard::arm("a 1000 s step", HANG_LIMIT);
        let status = instance.do_step(0.0, 1000.0);
        drop(guard);
        match status {
            Status::Ok | Status::Warning => {
                assert_eq!(last_successful_time(&mut instance), 1000.0);
                let outputs =
                    robust::outputs_of_type(&fmu, fmu_tests::description::VariableType::Real);
                let (status, values) = instance.get_real(&outputs);
                assert_eq!(status, Status::Ok);
                assert!(
                    values.iter().all(|v| v.is_finite()),
                    "{}: {values:?}",
                    subject.name()
                );
                assert_eq!(
                    instance.do_step(1000.0, 0.01),
                    Status::Ok,
                    "{}: goes on",
                    subject.name()
                );
            }
            Status::Discard => {
                let (_, terminated) = instance.get_boolean_status(fmi2::TERMINATED);
                assert_eq!(terminated, fmi2::TRUE, "{}", subject.name());
                assert!(last_successful_time(&mut instance) < 1000.0);
            }
            _ => {
                instance.assert_error(status, &["fmi2DoStep"]);
            }
        }
    }
}

#[test]
fn the_sub_step_limit_refuses_steps_that_would_run_for_hours_as_documented() {
    // docs/fmi-shell.md: n = ceil(h / maxStep) sub-steps; more than 1e8 is refused with a message.
    let probe = robust::open_probe();
    let max = max_step(&probe).expect("the probe declares solver.maxStep");
    let limit = 1e8;
    // Just over the limit with the smallest maxStep the probe allows: refused at once.
    let mut instance = probe.instantiate("sub-step limit");
    assert_eq!(instance.set("solver.maxStep", 1e-6), Status::Ok);
    instance.initialize(None);
    let guard = HangGuard::arm("the refusal of a step over the sub-step limit", HANG_LIMIT);
    let status = instance.do_step(0.0, 1000.0);
    drop(guard);
    instance.assert_error(status, &["fmi2DoStep", "sub-step"]);
    // At the default maxStep a 1000 s step needs 1000 / maxStep ≤ 1e8 sub-steps: it runs.
    assert!(1000.0 / max <= limit);
    let mut instance = initialized(&probe, 0.0, None);
    assert_eq!(
        instance.do_step(0.0, 1000.0),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
    let rate = instance.real("rate");
    assert!(
        (instance.real("state") - rate * 1000.0).abs() < 1e-6,
        "the probe integrated x' = rate"
    );
}
