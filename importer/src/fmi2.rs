//! The FMI 2.0 C API as Rust types, written from the standard's `fmi2TypesPlatform.h` /
//! `fmi2FunctionTypes.h` declarations (FMI 2.0.4, sections 2.1, 3.2 and 4.2).

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type Component = *mut c_void;
pub type ComponentEnvironment = *mut c_void;
pub type FmuState = *mut c_void;
pub type ValueReference = c_uint;
pub type Real = f64;
pub type Integer = c_int;
pub type Boolean = c_int;
pub type Char = c_char;
pub type FmiString = *const c_char;
pub type Byte = c_char;

pub const TRUE: Boolean = 1;
pub const FALSE: Boolean = 0;

/// `fmi2Status`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(dead_code)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// `fmi2Type`.
pub type FmuType = c_int;
pub const MODEL_EXCHANGE: FmuType = 0;
pub const CO_SIMULATION: FmuType = 1;

/// `fmi2StatusKind`.
pub type StatusKind = c_int;
pub const DO_STEP_STATUS: StatusKind = 0;
pub const PENDING_STATUS: StatusKind = 1;
pub const LAST_SUCCESSFUL_TIME: StatusKind = 2;
pub const TERMINATED: StatusKind = 3;

/// The status as the raw integer the FMU returned, so that an out-of-range value from a broken
/// FMU is reported instead of being undefined behaviour in a `#[repr(C)] enum`.
pub type RawStatus = c_int;

/// The standard's name of a returned status.
pub fn status_name(raw: RawStatus) -> &'static str {
    match status(raw) {
        Ok(Status::Ok) => "fmi2OK",
        Ok(Status::Warning) => "fmi2Warning",
        Ok(Status::Discard) => "fmi2Discard",
        Ok(Status::Error) => "fmi2Error",
        Ok(Status::Fatal) => "fmi2Fatal",
        Ok(Status::Pending) => "fmi2Pending",
        Err(_) => "an unknown status",
    }
}

/// Interpret a returned status.
pub fn status(raw: RawStatus) -> Result<Status, RawStatus> {
    Ok(match raw {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        4 => Status::Fatal,
        5 => Status::Pending,
        other => return Err(other),
    })
}

/// `fmi2CallbackLogger`. The standard declares it variadic:
/// `void (*)(fmi2ComponentEnvironment, fmi2String instanceName, fmi2Status, fmi2String category,
/// fmi2String message, ...)`. Our shell always passes the format "%s" and exactly one `char*`
/// argument, so the importer declares the sixth parameter explicitly (see `logger.rs`).
pub type Logger = unsafe extern "C" fn(
    ComponentEnvironment,
    FmiString,
    RawStatus,
    FmiString,
    FmiString,
    FmiString,
);
pub type AllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
pub type FreeMemory = unsafe extern "C" fn(*mut c_void);
pub type StepFinished = unsafe extern "C" fn(ComponentEnvironment, RawStatus);

/// `fmi2CallbackFunctions`. This project's FMUs copy it in `fmi2Instantiate`; an importer keeps
/// it alive as long as the instance anyway (FMUs written to the 2.0.0 headers may keep the
/// pointer).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct CallbackFunctions {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<AllocateMemory>,
    pub free_memory: Option<FreeMemory>,
    pub step_finished: Option<StepFinished>,
    pub component_environment: ComponentEnvironment,
}

pub type GetTypesPlatformFn = unsafe extern "C" fn() -> *const c_char;
pub type GetVersionFn = unsafe extern "C" fn() -> *const c_char;
pub type SetDebugLoggingFn =
    unsafe extern "C" fn(Component, Boolean, usize, *const FmiString) -> RawStatus;
pub type InstantiateFn = unsafe extern "C" fn(
    FmiString,
    FmuType,
    FmiString,
    FmiString,
    *const CallbackFunctions,
    Boolean,
    Boolean,
) -> Component;
pub type FreeInstanceFn = unsafe extern "C" fn(Component);
pub type SetupExperimentFn =
    unsafe extern "C" fn(Component, Boolean, Real, Real, Boolean, Real) -> RawStatus;
pub type ComponentFn = unsafe extern "C" fn(Component) -> RawStatus;
pub type GetRealFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut Real) -> RawStatus;
pub type GetIntegerFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut Integer) -> RawStatus;
pub type GetBooleanFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut Boolean) -> RawStatus;
pub type GetStringFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut FmiString) -> RawStatus;
pub type SetRealFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const Real) -> RawStatus;
pub type SetIntegerFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const Integer) -> RawStatus;
pub type SetBooleanFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const Boolean) -> RawStatus;
pub type SetStringFn =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const FmiString) -> RawStatus;
pub type GetFmuStateFn = unsafe extern "C" fn(Component, *mut FmuState) -> RawStatus;
pub type SetFmuStateFn = unsafe extern "C" fn(Component, FmuState) -> RawStatus;
pub type FreeFmuStateFn = unsafe extern "C" fn(Component, *mut FmuState) -> RawStatus;
pub type SerializedFmuStateSizeFn =
    unsafe extern "C" fn(Component, FmuState, *mut usize) -> RawStatus;
pub type SerializeFmuStateFn =
    unsafe extern "C" fn(Component, FmuState, *mut Byte, usize) -> RawStatus;
pub type DeSerializeFmuStateFn =
    unsafe extern "C" fn(Component, *const Byte, usize, *mut FmuState) -> RawStatus;
pub type GetDirectionalDerivativeFn = unsafe extern "C" fn(
    Component,
    *const ValueReference,
    usize,
    *const ValueReference,
    usize,
    *const Real,
    *mut Real,
) -> RawStatus;
pub type SetRealInputDerivativesFn = unsafe extern "C" fn(
    Component,
    *const ValueReference,
    usize,
    *const Integer,
    *const Real,
) -> RawStatus;
pub type GetRealOutputDerivativesFn = unsafe extern "C" fn(
    Component,
    *const ValueReference,
    usize,
    *const Integer,
    *mut Real,
) -> RawStatus;
pub type DoStepFn = unsafe extern "C" fn(Component, Real, Real, Boolean) -> RawStatus;
pub type GetStatusFn = unsafe extern "C" fn(Component, StatusKind, *mut RawStatus) -> RawStatus;
pub type GetRealStatusFn = unsafe extern "C" fn(Component, StatusKind, *mut Real) -> RawStatus;
pub type GetIntegerStatusFn =
    unsafe extern "C" fn(Component, StatusKind, *mut Integer) -> RawStatus;
pub type GetBooleanStatusFn =
    unsafe extern "C" fn(Component, StatusKind, *mut Boolean) -> RawStatus;
pub type GetStringStatusFn =
    unsafe extern "C" fn(Component, StatusKind, *mut FmiString) -> RawStatus;

/// `fmi2EventInfo` (Model Exchange, fmi2NewDiscreteStates).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: Boolean,
    pub terminate_simulation: Boolean,
    pub nominals_of_continuous_states_changed: Boolean,
    pub values_of_continuous_states_changed: Boolean,
    pub next_event_time_defined: Boolean,
    pub next_event_time: Real,
}

pub type NewDiscreteStatesFn = unsafe extern "C" fn(Component, *mut EventInfo) -> RawStatus;
pub type CompletedIntegratorStepFn =
    unsafe extern "C" fn(Component, Boolean, *mut Boolean, *mut Boolean) -> RawStatus;
pub type SetTimeFn = unsafe extern "C" fn(Component, Real) -> RawStatus;
pub type SetContinuousStatesFn = unsafe extern "C" fn(Component, *const Real, usize) -> RawStatus;
/// fmi2GetDerivatives, fmi2GetEventIndicators, fmi2GetContinuousStates and
/// fmi2GetNominalsOfContinuousStates share this type.
pub type GetRealVectorFn = unsafe extern "C" fn(Component, *mut Real, usize) -> RawStatus;

/// The functions of the FMI 2.0 Model Exchange interface only (section 3.2).
pub const MODEL_EXCHANGE_FUNCTIONS: [&str; 10] = [
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];

/// Every function of the FMI 2.0 Co-Simulation API (common functions and CS-specific ones).
pub const CO_SIMULATION_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
