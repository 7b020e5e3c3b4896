//! Every call in every reachable state, for every FMU of the suite (issue 5).
//!
//! The expected answer comes twice: once from the shell's own table (`fmu::fmi2::state::LEGALITY`)
//! and once from an independent transcription of the FMI 2.0.4 table (§4.2.4, "State Machine of
//! Calling Sequence from Master to Slave") below, corrected only by the project's documented
//! readings (docs/fmi-shell.md), each a named exception. A data test checks that the two tables
//! agree cell by cell except for those exceptions; the C-ABI tests then check the library against
//! each table separately:
//! * an illegal call answers `fmi2Error` with a message naming the call and the state, and the
//!   instance is in the Error state afterwards (Fatal stays Fatal);
//! * a legal call is never refused as illegal.
//!
//! StepInProgress and StepCanceled exist only for asynchronous steps, which these FMUs do not
//! offer (`canRunAsynchronuously = false`), so they cannot be reached through the C ABI; their
//! columns are still compared in the data test. StepFailed and Fatal need a model that discards
//! or panics on request: the probe FMU.
//!
//! Model Exchange (issue 15) the same way: the shell's `ME_LEGALITY` against a transcription of
//! the §3.2.3 table, every cell through the C ABI on LuffingWheelLeg's Model Exchange instances,
//! and every Model Exchange function on every Co-Simulation instance (refused as illegal for
//! the other interface, or as not provided by a Co-Simulation-only FMU).

use fmu::fmi2::state::{is_legal_for, Call, Interface, State, LEGALITY, ME_LEGALITY};
use fmu_tests::fmi2;
use fmu_tests::robust::{self, letters, SUBJECTS};
use fmu_tests::{Fmu, Instance, StateHandle, Status};

// ----- the FMI 2.0.4 table, transcribed -------------------------------------------------------

/// Columns of the standard's table, in its order.
const STANDARD_COLUMNS: [&str; 10] = [
    "start, end",
    "instantiated",
    "initialization mode",
    "stepComplete",
    "stepInProgress",
    "stepFailed",
    "stepCanceled",
    "terminated",
    "error",
    "fatal",
];

/// One row per function: `x` = allowed, `-` = not allowed, a digit = allowed under the footnote
/// of that number:
/// 1 variability ≠ constant and initial = exact or approx;
/// 2 causality = output, or continuous-time states and their derivatives;
/// 3 variability ≠ constant and initial = exact, or causality = input;
/// 6 causality = input, or causality = parameter and variability = tunable;
/// 7 always, but retrieved values are usable for debugging only;
/// 8 always, but if the status is other than fmi2Terminated, retrieved values are usable for
///   debugging only.
/// The footnotes restrict *which variables*; whether the call itself is legal is decided here, the
/// per-variable rules are checked by the get/set tests.
const STANDARD_TABLE: [(&str, &str); 31] = [
    //                              s i I C P F X T E !
    ("fmi2SetDebugLogging", "- x x x x x x x x -"),
    ("fmi2FreeInstance", "- x x x - x x x x -"),
    ("fmi2SetupExperiment", "- x - - - - - - - -"),
    ("fmi2EnterInitializationMode", "- x - - - - - - - -"),
    ("fmi2ExitInitializationMode", "- - x - - - - - - -"),
    ("fmi2Terminate", "- - - x - x x - - -"),
    ("fmi2Reset", "- x x x - x x x x -"),
    ("fmi2GetReal", "- - 2 x - 8 7 x 7 -"),
    ("fmi2GetInteger", "- - 2 x - 8 7 x 7 -"),
    ("fmi2GetBoolean", "- - 2 x - 8 7 x 7 -"),
    ("fmi2GetString", "- - 2 x - 8 7 x 7 -"),
    ("fmi2SetReal", "- 1 3 6 - - - - - -"),
    ("fmi2SetInteger", "- 1 3 6 - - - - - -"),
    ("fmi2SetBoolean", "- 1 3 6 - - - - - -"),
    ("fmi2SetString", "- 1 3 6 - - - - - -"),
    ("fmi2GetFMUstate", "- x x x - 8 7 x 7 -"),
    ("fmi2SetFMUstate", "- x x x - x x x x -"),
    ("fmi2FreeFMUstate", "- x x x - x x x x -"),
    ("fmi2SerializedFMUstateSize", "- x x x - x x x x -"),
    ("fmi2SerializeFMUstate", "- x x x - x x x x -"),
    ("fmi2DeSerializeFMUstate", "- x x x - x x x x -"),
    ("fmi2GetDirectionalDerivative", "- - x x - 8 7 x 7 -"),
    ("fmi2SetRealInputDerivatives", "- x x x - - - - - -"),
    ("fmi2GetRealOutputDerivatives", "- - - x - 8 x x 7 -"),
    ("fmi2DoStep", "- - - x - - - - - -"),
    ("fmi2CancelStep", "- - - - x - - - - -"),
    ("fmi2GetStatus", "- - - x x x - x - -"),
    ("fmi2GetRealStatus", "- - - x x x - x - -"),
    ("fmi2GetIntegerStatus", "- - - x x x - x - -"),
    ("fmi2GetBooleanStatus", "- - - x x x - x - -"),
    ("fmi2GetStringStatus", "- - - x x x - x - -"),
];

/// Where the project deliberately answers otherwise than the standard's table (docs/fmi-shell.md,
/// "Choices beyond the letter of the standard"): (function, state, project's answer, why).
const EXCEPTIONS: &[(&str, State, bool, &str)] = &[
    // "In Error only FreeInstance, Reset, SetFMUstate, FreeFMUstate, DeSerializeFMUstate, the
    // getters, the status getters and SetDebugLogging are accepted."
    (
        "fmi2GetFMUstate",
        State::Error,
        false,
        "Error: no new state is taken of a failed computation",
    ),
    (
        "fmi2SerializedFMUstateSize",
        State::Error,
        false,
        "Error: only restoring, not saving",
    ),
    (
        "fmi2SerializeFMUstate",
        State::Error,
        false,
        "Error: only restoring, not saving",
    ),
    (
        "fmi2GetDirectionalDerivative",
        State::Error,
        false,
        "Error: no computation on a failed instance",
    ),
    (
        "fmi2GetRealOutputDerivatives",
        State::Error,
        false,
        "Error: no computation on a failed instance",
    ),
    (
        "fmi2GetStatus",
        State::Error,
        true,
        "Error: the status getters answer for debugging",
    ),
    (
        "fmi2GetRealStatus",
        State::Error,
        true,
        "Error: the status getters answer for debugging",
    ),
    (
        "fmi2GetIntegerStatus",
        State::Error,
        true,
        "Error: the status getters answer for debugging",
    ),
    (
        "fmi2GetBooleanStatus",
        State::Error,
        true,
        "Error: the status getters answer for debugging",
    ),
    (
        "fmi2GetStringStatus",
        State::Error,
        true,
        "Error: the status getters answer for debugging",
    ),
    (
        "fmi2GetStatus",
        State::StepCanceled,
        true,
        "status getters after a cancel (unreachable here)",
    ),
    (
        "fmi2GetRealStatus",
        State::StepCanceled,
        true,
        "status getters after a cancel (unreachable here)",
    ),
    (
        "fmi2GetIntegerStatus",
        State::StepCanceled,
        true,
        "status getters after a cancel (unreachable here)",
    ),
    (
        "fmi2GetBooleanStatus",
        State::StepCanceled,
        true,
        "status getters after a cancel (unreachable here)",
    ),
    (
        "fmi2GetStringStatus",
        State::StepCanceled,
        true,
        "status getters after a cancel (unreachable here)",
    ),
    // "A caught panic ... the instance then accepts only fmi2FreeInstance (state Fatal)": the
    // standard allows nothing after fmi2Fatal; the shell answers fmi2Error and lets the importer
    // free the memory.
    (
        "fmi2FreeInstance",
        State::Fatal,
        true,
        "Fatal: the memory of a poisoned instance can be freed",
    ),
];

fn standard_column(state: State) -> usize {
    match state {
        State::Instantiated => 1,
        State::InitializationMode => 2,
        State::StepComplete => 3,
        State::StepInProgress => 4,
        State::StepFailed => 5,
        State::StepCanceled => 6,
        State::Terminated => 7,
        State::Error => 8,
        State::Fatal => 9,
        State::EventMode | State::ContinuousTimeMode => {
            panic!("{state:?} is a Model Exchange state")
        }
    }
}

/// The standard's cell for `function` in `state` (footnoted cells count as allowed).
fn standard_allows(function: &str, state: State) -> bool {
    let (_, row) = STANDARD_TABLE
        .iter()
        .find(|(name, _)| *name == function)
        .unwrap_or_else(|| panic!("{function} is not in the transcribed table"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cells.len(), STANDARD_COLUMNS.len(), "{function}: {row}");
    cells[standard_column(state)] != "-"
}

/// The standard's answer with the project's named readings applied.
fn expected_by_standard(function: &str, state: State) -> bool {
    with_readings(EXCEPTIONS, function, state, standard_allows)
}

/// `standard`'s answer unless `exceptions` name a reading for this function and state.
fn with_readings(
    exceptions: &[(&str, State, bool, &str)],
    function: &str,
    state: State,
    standard: fn(&str, State) -> bool,
) -> bool {
    exceptions
        .iter()
        .find(|(name, s, _, _)| *name == function && *s == state)
        .map(|(_, _, answer, _)| *answer)
        .unwrap_or_else(|| standard(function, state))
}

fn expected_by_shell(call: Call, state: State) -> bool {
    fmu::fmi2::state::is_legal(call, state)
}

#[test]
fn the_shell_table_is_the_standard_table_except_for_the_named_readings() {
    let calls: Vec<Call> = LEGALITY.iter().map(|(call, _)| *call).collect();
    assert_tables_agree(
        &calls,
        &State::ALL,
        &STANDARD_TABLE,
        standard_allows,
        EXCEPTIONS,
        expected_by_shell,
    );
}

/// A table transcribed from the standard against the shell's (`calls` × `states`): every cell
/// agrees except the named readings, none of which restates the standard, and both tables list
/// the same functions.
fn assert_tables_agree(
    calls: &[Call],
    states: &[State],
    standard_table: &[(&str, &str)],
    standard_allows: fn(&str, State) -> bool,
    exceptions: &[(&str, State, bool, &str)],
    shell_allows: fn(Call, State) -> bool,
) {
    let mut differences = Vec::new();
    for call in calls {
        for &state in states {
            let shell = shell_allows(*call, state);
            let standard = standard_allows(call.name(), state);
            let exception = exceptions
                .iter()
                .find(|(n, s, _, _)| *n == call.name() && *s == state);
            match exception {
                Some((_, _, answer, why)) => {
                    assert_ne!(
                        standard,
                        *answer,
                        "{} in {state:?}: exception `{why}` restates the standard",
                        call.name()
                    );
                    if shell != *answer {
                        differences.push(format!(
                            "{} in {state:?}: shell {shell}, documented reading {answer} ({why})",
                            call.name()
                        ));
                    }
                }
                None if shell != standard => {
                    differences.push(format!(
                        "{} in {state:?}: shell {shell}, FMI 2.0.4 {standard}",
                        call.name()
                    ));
                }
                None => {}
            }
        }
    }
    assert!(
        differences.is_empty(),
        "the tables disagree:\n{}",
        differences.join("\n")
    );
    assert_eq!(calls.len(), standard_table.len());
    for call in calls {
        assert!(
            standard_table.iter().any(|(n, _)| *n == call.name()),
            "{}",
            call.name()
        );
    }
}

// ----- bringing an instance into a state ------------------------------------------------------

/// The states the C ABI can reach; the last two only with the probe.
const REACHABLE: [State; 7] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::Terminated,
    State::Error,
    State::StepFailed,
    State::Fatal,
];

/// What a call needs besides the instance: the current time, and FMU states taken before the
/// instance was brought into its state (getting one may be illegal there).
struct Context {
    time: f64,
    /// The start states (Model Exchange), for fmi2SetContinuousStates.
    states: Vec<f64>,
    saved: StateHandle,
    spare: StateHandle,
    serialized: Vec<u8>,
    size: usize,
}

fn set_parameter(instance: &mut Instance, name: &str, value: f64) {
    assert_eq!(
        instance.set(name, value),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
}

/// A fresh instance brought into `state`, or `None` if this FMU cannot reach it on request.
fn instance_in(fmu: &std::sync::Arc<Fmu>, state: State) -> Option<(Instance, Context)> {
    let probe = robust::is_probe(fmu);
    if matches!(state, State::StepFailed | State::Fatal) && !probe {
        return None;
    }
    if matches!(state, State::StepInProgress | State::StepCanceled) {
        return None;
    }
    let mut instance = fmu.instantiate(&format!(
        "{} in {state:?}",
        fmu.description.model_identifier
    ));
    let (status, saved) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    let (status, spare) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok);
    let serialized = instance.serialize(saved);
    let size = serialized.len();
    if state == State::StepFailed {
        set_parameter(&mut instance, "discardAt", 0.005);
    }
    if state == State::Fatal {
        set_parameter(&mut instance, "panicAt", 0.005);
    }
    let mut time = 0.0;
    match state {
        State::Instantiated => {}
        State::InitializationMode => {
            assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
            assert_eq!(instance.enter_initialization_mode(), Status::Ok);
        }
        State::StepComplete | State::Terminated | State::Error => {
            instance.initialize(None);
            assert!(
                matches!(instance.do_step(0.0, 0.01), Status::Ok | Status::Warning),
                "{}",
                instance.log().dump()
            );
            time = 0.01;
            if state == State::Terminated {
                assert_eq!(instance.terminate(), Status::Ok);
            }
            if state == State::Error {
                assert_eq!(
                    instance.do_step(time, -1.0),
                    Status::Error,
                    "a negative step"
                );
            }
        }
        State::StepFailed => {
            instance.initialize(None);
            assert_eq!(
                instance.do_step(0.0, 0.01),
                Status::Discard,
                "{}",
                instance.log().dump()
            );
        }
        State::Fatal => {
            instance.initialize(None);
            assert_eq!(
                instance.do_step(0.0, 0.01),
                Status::Error,
                "{}",
                instance.log().dump()
            );
        }
        State::StepInProgress
        | State::StepCanceled
        | State::EventMode
        | State::ContinuousTimeMode => unreachable!(),
    }
    instance.log().clear();
    Some((
        instance,
        Context {
            time,
            states: vec![0.25, 0.38, 0.0, 0.0]
                .into_iter()
                .take(states_of(fmu))
                .collect(),
            saved,
            spare,
            serialized,
            size,
        },
    ))
}

/// The number of continuous states the FMU declares (`<Derivatives>`; 0 without).
fn states_of(fmu: &Fmu) -> usize {
    fmu.description
        .root
        .child("ModelStructure")
        .and_then(|s| s.child("Derivatives"))
        .map_or(0, |d| d.children_named("Unknown").count())
}

/// `numberOfEventIndicators` (0 when absent).
fn indicators_of(fmu: &Fmu) -> usize {
    fmu.description
        .root
        .attribute("numberOfEventIndicators")
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

// ----- every call with valid arguments -------------------------------------------------------

/// Make `call` with valid arguments (so that only its legality can make it fail with an
/// "illegal call" message). `None` for fmi2FreeInstance, which returns nothing.
fn make_call(call: Call, instance: &mut Instance, context: &mut Context) -> Option<Status> {
    let fmu = std::sync::Arc::clone(instance.fmu());
    let input = robust::real_inputs(&fmu)
        .first()
        .map(|v| (v.value_reference, v.start_real().unwrap_or(0.0)))
        .expect("every FMU of the suite has a Real input");
    let status = match call {
        Call::SetDebugLogging => instance.set_debug_logging(true, &[]),
        Call::FreeInstance => {
            instance.free();
            return None;
        }
        Call::SetupExperiment => instance.setup_experiment(None, 0.0, None),
        Call::EnterInitializationMode => instance.enter_initialization_mode(),
        Call::ExitInitializationMode => instance.exit_initialization_mode(),
        Call::Terminate => instance.terminate(),
        Call::Reset => instance.reset(),
        Call::GetReal => instance.get_real(&[input.0]).0,
        Call::GetInteger => instance.get_integer(&[]).0,
        Call::GetBoolean => instance.get_boolean(&[]).0,
        Call::GetString => instance.get_string(&[]).0,
        Call::SetReal => instance.set_real(&[input.0], &[input.1]),
        Call::SetInteger => instance.set_integer(&[], &[]),
        Call::SetBoolean => instance.set_boolean(&[], &[]),
        Call::SetString => instance.set_string(&[], &[]),
        Call::GetFmuState => {
            let (status, mut state) = instance.get_fmu_state();
            if !state.is_null() {
                assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
            }
            status
        }
        Call::SetFmuState => instance.set_fmu_state(context.saved),
        Call::FreeFmuState => instance.free_fmu_state(&mut context.spare),
        Call::SerializedFmuStateSize => instance.serialized_size(context.saved).0,
        Call::SerializeFmuState => instance.serialize_into(context.saved, context.size).0,
        Call::DeSerializeFmuState => {
            let bytes = context.serialized.clone();
            let (status, mut state) = instance.deserialize(&bytes);
            if !state.is_null() {
                let _ = instance.free_fmu_state(&mut state);
            }
            status
        }
        Call::GetDirectionalDerivative => instance.get_directional_derivative(&[], &[], &[]).0,
        Call::SetRealInputDerivatives => instance.set_real_input_derivatives(&[], &[], &[]),
        Call::GetRealOutputDerivatives => instance.get_real_output_derivatives(&[], &[]).0,
        Call::DoStep => instance.do_step(context.time, 0.001),
        Call::CancelStep => instance.cancel_step(),
        Call::GetStatus => instance.get_status(fmi2::DO_STEP_STATUS).0,
        Call::GetRealStatus => instance.get_real_status(fmi2::LAST_SUCCESSFUL_TIME).0,
        Call::GetIntegerStatus => instance.get_integer_status(fmi2::DO_STEP_STATUS).0,
        Call::GetBooleanStatus => instance.get_boolean_status(fmi2::TERMINATED).0,
        Call::GetStringStatus => instance.get_string_status(fmi2::PENDING_STATUS).0,
        Call::EnterEventMode => instance.enter_event_mode(),
        Call::NewDiscreteStates => instance.new_discrete_states().0,
        Call::EnterContinuousTimeMode => instance.enter_continuous_time_mode(),
        Call::CompletedIntegratorStep => instance.completed_integrator_step().0,
        Call::SetTime => instance.set_time(context.time),
        Call::SetContinuousStates => {
            let states = context.states.clone();
            instance.set_continuous_states(&states)
        }
        Call::GetDerivatives => instance.get_derivatives(states_of(&fmu)).0,
        Call::GetEventIndicators => instance.get_event_indicators(indicators_of(&fmu)).0,
        Call::GetContinuousStates => instance.get_continuous_states(states_of(&fmu)).0,
        Call::GetNominalsOfContinuousStates => instance.get_nominals(states_of(&fmu)).0,
    };
    Some(status)
}

/// Words one of which the message about an illegal call in `state` contains.
fn state_words(state: State) -> Vec<String> {
    match state {
        State::Fatal => vec!["internalerror".into(), "fatal".into()],
        other => vec![letters(other.name())],
    }
}

fn is_illegal_call_message(text: &str) -> bool {
    let plain = letters(text);
    plain.contains("illegalcall") || plain.contains("onlyfmi2freeinstanceisallowed")
}

/// The capability flag (FMI 2.0.4 §4.3.1) that is false in `fmu`'s model description for an
/// optional function `call`, which the FMU then refuses with a message in every state.
fn unprovided_capability(fmu: &Fmu, call: Call) -> Option<&'static str> {
    let flag = match call {
        Call::SetRealInputDerivatives => "canInterpolateInputs",
        Call::GetDirectionalDerivative => "providesDirectionalDerivative",
        Call::CancelStep => "canRunAsynchronuously",
        Call::GetRealOutputDerivatives => {
            let order = fmu
                .description
                .root
                .child("CoSimulation")
                .and_then(|c| c.attribute("maxOutputDerivativeOrder"))
                .unwrap_or("0");
            return (order == "0").then_some("maxOutputDerivativeOrder");
        }
        _ => return None,
    };
    (!fmu.description.capability(flag)).then_some(flag)
}

/// Check every call in every reachable state of every FMU against `expected`.
fn check_against(table: &str, expected: impl Fn(Call, State) -> bool) {
    let mut checked = 0;
    for subject in SUBJECTS {
        let fmu = subject.open();
        for state in REACHABLE {
            for (call, _) in LEGALITY.iter() {
                let Some((mut instance, mut context)) = instance_in(&fmu, state) else {
                    continue;
                };
                let what = format!("{}: {} in {state:?} ({table})", subject.name(), call.name());
                let legal = expected(*call, state);
                let Some(status) = make_call(*call, &mut instance, &mut context) else {
                    assert!(
                        legal,
                        "{what}: fmi2FreeInstance is legal in every reachable state"
                    );
                    checked += 1;
                    continue;
                };
                let refusal = instance
                    .messages()
                    .into_iter()
                    .find(|m| m.status >= Status::Error as i32 && is_illegal_call_message(&m.text));
                if legal {
                    assert!(
                        refusal.is_none(),
                        "{what}: a legal call was refused: {:?}",
                        refusal.map(|m| m.text)
                    );
                    if let Some(flag) = unprovided_capability(&fmu, *call) {
                        // An optional function the FMU declares it does not provide: refused
                        // as such, never as illegal.
                        instance.assert_error(status, &["not provided", flag]);
                    } else {
                        // Legal, with valid arguments: answered, not failed for another reason.
                        assert!(
                            matches!(
                                status,
                                Status::Ok | Status::Warning | Status::Discard | Status::Pending
                            ),
                            "{what}: a legal call with valid arguments answered {status:?}: {}",
                            instance.log().dump()
                        );
                    }
                } else {
                    let message = instance.assert_error(status, &[]);
                    assert!(
                        refusal.is_some(),
                        "{what}: refused, but not as illegal: {message:?}"
                    );
                    let plain = letters(&message);
                    assert!(
                        plain.contains(&letters(call.name())),
                        "{what}: {message:?} does not name the call"
                    );
                    assert!(
                        state_words(state).iter().any(|w| plain.contains(w)),
                        "{what}: {message:?} does not name the state"
                    );
                    // The instance is now in Error (Fatal stays Fatal): entering
                    // initialization is refused as illegal there.
                    instance.log().clear();
                    let status = instance.enter_initialization_mode();
                    let after = instance.assert_error(status, &[]);
                    let expected_state = if state == State::Fatal {
                        State::Fatal
                    } else {
                        State::Error
                    };
                    assert!(
                        state_words(expected_state).iter().any(|w| letters(&after).contains(w)),
                        "{what}: after the illegal call the instance is not in {expected_state:?}: {after:?}"
                    );
                }
                checked += 1;
            }
        }
    }
    // Every cell: 5 reachable states × 31 calls for each of the three packaged FMUs, 7 × 31 for
    // the probe (which can also be made to fail a step and to panic).
    assert_eq!(LEGALITY.len(), 31);
    assert_eq!(checked, (3 * 5 + 7) * 31, "cells checked");
}

#[test]
fn every_call_in_every_state_answers_as_the_shell_table_says() {
    check_against("shell table", expected_by_shell);
}

#[test]
fn every_call_in_every_state_answers_as_the_fmi_2_0_4_table_says() {
    check_against("FMI 2.0.4 table with named readings", |call, state| {
        expected_by_standard(call.name(), state)
    });
}

// ----- Model Exchange (issue 15) ---------------------------------------------------------------

/// The FMI 2.0.4 table of section 3.2.3 ("State Machine of Calling Sequence", Model Exchange),
/// transcribed like [`STANDARD_TABLE`]. Columns: start/end, instantiated, initialization mode,
/// event mode, continuous-time mode, terminated, error, fatal. Footnotes as above, and for
/// fmi2SetReal in Event Mode (4: inputs and tunable parameters) and Continuous-Time Mode (5:
/// continuous-time inputs only).
const STANDARD_ME_TABLE: [(&str, &str); 32] = [
    //                              s i I E C T R !
    ("fmi2SetDebugLogging", "- x x x x x x -"),
    ("fmi2FreeInstance", "- x x x x x x -"),
    ("fmi2SetupExperiment", "- x - - - - - -"),
    ("fmi2EnterInitializationMode", "- x - - - - - -"),
    ("fmi2ExitInitializationMode", "- - x - - - - -"),
    ("fmi2Terminate", "- - - x x - - -"),
    ("fmi2Reset", "- x x x x x x -"),
    ("fmi2GetReal", "- - 2 x x x 7 -"),
    ("fmi2GetInteger", "- - 2 x x x 7 -"),
    ("fmi2GetBoolean", "- - 2 x x x 7 -"),
    ("fmi2GetString", "- - 2 x x x 7 -"),
    ("fmi2SetReal", "- 1 3 4 5 - - -"),
    ("fmi2SetInteger", "- 1 3 4 - - - -"),
    ("fmi2SetBoolean", "- 1 3 4 - - - -"),
    ("fmi2SetString", "- 1 3 4 - - - -"),
    ("fmi2GetFMUstate", "- x x x x x 8 -"),
    ("fmi2SetFMUstate", "- x x x x x x -"),
    ("fmi2FreeFMUstate", "- x x x x x x -"),
    ("fmi2SerializedFMUstateSize", "- x x x x x 8 -"),
    ("fmi2SerializeFMUstate", "- x x x x x 8 -"),
    ("fmi2DeSerializeFMUstate", "- x x x x x x -"),
    ("fmi2GetDirectionalDerivative", "- - x x x x 7 -"),
    ("fmi2EnterEventMode", "- - - x x - - -"),
    ("fmi2NewDiscreteStates", "- - - x - - - -"),
    ("fmi2EnterContinuousTimeMode", "- - - x - - - -"),
    ("fmi2CompletedIntegratorStep", "- - - - x - - -"),
    ("fmi2SetTime", "- - - x x - - -"),
    ("fmi2SetContinuousStates", "- - - - x - - -"),
    ("fmi2GetEventIndicators", "- - x x x x 7 -"),
    ("fmi2GetContinuousStates", "- - x x x x 7 -"),
    ("fmi2GetDerivatives", "- - x x x x 7 -"),
    ("fmi2GetNominalsOfContinuousStates", "- x - x x x 7 -"),
];

/// The project's readings of the Model Exchange table: those of the Co-Simulation table for the
/// common functions (the Error and Fatal columns, see [`EXCEPTIONS`]).
const ME_EXCEPTIONS: &[(&str, State, bool, &str)] = &[
    (
        "fmi2GetFMUstate",
        State::Error,
        false,
        "Error: no new state is taken of a failed computation",
    ),
    (
        "fmi2SerializedFMUstateSize",
        State::Error,
        false,
        "Error: only restoring, not saving",
    ),
    (
        "fmi2SerializeFMUstate",
        State::Error,
        false,
        "Error: only restoring, not saving",
    ),
    (
        "fmi2GetDirectionalDerivative",
        State::Error,
        false,
        "Error: no computation on a failed instance",
    ),
    (
        "fmi2FreeInstance",
        State::Fatal,
        true,
        "Fatal: the memory of a poisoned instance can be freed",
    ),
];

fn standard_me_allows(function: &str, state: State) -> bool {
    let (_, row) = STANDARD_ME_TABLE
        .iter()
        .find(|(name, _)| *name == function)
        .unwrap_or_else(|| panic!("{function} is not in the transcribed Model Exchange table"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cells.len(), 8, "{function}: {row}");
    let column = match state {
        State::Instantiated => 1,
        State::InitializationMode => 2,
        State::EventMode => 3,
        State::ContinuousTimeMode => 4,
        State::Terminated => 5,
        State::Error => 6,
        State::Fatal => 7,
        other => panic!("{other:?} is no Model Exchange state"),
    };
    cells[column] != "-"
}

fn expected_me_by_standard(function: &str, state: State) -> bool {
    with_readings(ME_EXCEPTIONS, function, state, standard_me_allows)
}

fn expected_me_by_shell(call: Call, state: State) -> bool {
    is_legal_for(Interface::ModelExchange, call, state)
}

#[test]
fn the_model_exchange_table_is_the_standard_table_except_for_the_named_readings() {
    let calls: Vec<Call> = ME_LEGALITY.iter().map(|(call, _)| *call).collect();
    assert_tables_agree(
        &calls,
        &State::MODEL_EXCHANGE,
        &STANDARD_ME_TABLE,
        standard_me_allows,
        ME_EXCEPTIONS,
        expected_me_by_shell,
    );
}

/// The Model Exchange states the C ABI can reach (Fatal needs a panicking model; the probe
/// offers Co-Simulation only).
const ME_REACHABLE: [State; 6] = [
    State::Instantiated,
    State::InitializationMode,
    State::EventMode,
    State::ContinuousTimeMode,
    State::Terminated,
    State::Error,
];

/// A fresh Model Exchange instance of the leg brought into `state`.
fn me_instance_in(fmu: &std::sync::Arc<Fmu>, state: State) -> (Instance, Context) {
    let mut instance = fmu.instantiate_model_exchange(&format!("ME in {state:?}"));
    let (status, saved) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    let (status, spare) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok);
    let serialized = instance.serialize(saved);
    let size = serialized.len();
    let enter_event_mode = |instance: &mut Instance| {
        instance.initialize(None);
        let (status, info) = instance.new_discrete_states();
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        assert_eq!(info.new_discrete_states_needed, fmi2::FALSE);
    };
    match state {
        State::Instantiated => {}
        State::InitializationMode => {
            assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
            assert_eq!(instance.enter_initialization_mode(), Status::Ok);
        }
        State::EventMode => enter_event_mode(&mut instance),
        State::ContinuousTimeMode | State::Terminated | State::Error => {
            enter_event_mode(&mut instance);
            assert_eq!(instance.enter_continuous_time_mode(), Status::Ok);
            if state == State::Terminated {
                assert_eq!(instance.terminate(), Status::Ok);
            }
            if state == State::Error {
                assert_eq!(instance.set_time(f64::NAN), Status::Error, "a NaN time");
            }
        }
        other => panic!("{other:?} is not reachable here"),
    }
    instance.log().clear();
    let context = Context {
        time: 0.0,
        states: vec![0.25, 0.38, 0.0, 0.0],
        saved,
        spare,
        serialized,
        size,
    };
    (instance, context)
}

#[test]
fn every_model_exchange_call_in_every_state_answers_as_both_tables_say() {
    let fmu = Fmu::open(fmu_tests::LUFFING_WHEEL_LEG);
    let mut checked = 0;
    for state in ME_REACHABLE {
        for (call, _) in ME_LEGALITY.iter() {
            let shell = expected_me_by_shell(*call, state);
            assert_eq!(
                shell,
                expected_me_by_standard(call.name(), state),
                "{call:?} {state:?}"
            );
            let (mut instance, mut context) = me_instance_in(&fmu, state);
            let what = format!("LuffingWheelLeg (ME): {} in {state:?}", call.name());
            let Some(status) = make_call(*call, &mut instance, &mut context) else {
                checked += 1;
                continue;
            };
            let refusal = instance
                .messages()
                .into_iter()
                .find(|m| m.status >= Status::Error as i32 && is_illegal_call_message(&m.text));
            if shell {
                assert!(
                    refusal.is_none(),
                    "{what}: refused: {:?}",
                    refusal.map(|m| m.text)
                );
                // An FMU without exact partials refuses it as not provided (issue 15).
                let provides = fmu
                    .description
                    .root
                    .child("ModelExchange")
                    .and_then(|e| e.attribute("providesDirectionalDerivative"))
                    == Some("true");
                if *call == Call::GetDirectionalDerivative && !provides {
                    instance
                        .assert_error(status, &["not provided", "providesDirectionalDerivative"]);
                } else {
                    assert!(
                        matches!(status, Status::Ok | Status::Warning),
                        "{what}: answered {status:?}: {}",
                        instance.log().dump()
                    );
                }
            } else {
                let message = instance.assert_error(status, &[]);
                assert!(
                    refusal.is_some(),
                    "{what}: refused, but not as illegal: {message:?}"
                );
                let plain = letters(&message);
                assert!(plain.contains(&letters(call.name())), "{what}: {message:?}");
                assert!(
                    plain.contains(&letters(state.name())),
                    "{what}: {message:?}"
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 6 * 32);
}

#[test]
fn model_exchange_functions_on_co_simulation_instances_are_refused_with_a_reason() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let offers_me = fmu.description.root.child("ModelExchange").is_some();
        for (call, _) in ME_LEGALITY.iter() {
            if call.interface() != Some(Interface::ModelExchange) {
                continue;
            }
            let Some((mut instance, mut context)) = instance_in(&fmu, State::StepComplete) else {
                continue;
            };
            let status = make_call(*call, &mut instance, &mut context);
            let status = status.unwrap_or(Status::Ok);
            let what = format!(
                "{}: {} on a Co-Simulation instance",
                subject.name(),
                call.name()
            );
            if offers_me {
                let message = instance.assert_error(status, &["illegal call", "Model Exchange"]);
                assert!(
                    letters(&message).contains("cosimulation"),
                    "{what}: {message}"
                );
            } else {
                let message =
                    instance.assert_error(status, &["not provided", "Co-Simulation only"]);
                assert!(
                    letters(&message).contains(&letters(call.name())),
                    "{what}: {message}"
                );
            }
        }
    }
}
