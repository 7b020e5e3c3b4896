//! One loaded FMU shared library: `dlopen` plus every FMI 2.0 Co-Simulation symbol resolved
//! into a typed function pointer (resolution fails if any function is missing), and the Model
//! Exchange functions when the library exports them all (older builds do not).

use std::path::{Path, PathBuf};

use libloading::Library;

use crate::fmi2::*;

/// The shared library and its functions. The function pointers are only valid while `library`
/// is loaded: use them only through a borrow of this struct (tests call them directly to pass
/// NULL pointers an ordinary importer would not).
pub struct Fmi2Library {
    path: PathBuf,
    pub get_types_platform: GetTypesPlatformFn,
    pub get_version: GetVersionFn,
    pub set_debug_logging: SetDebugLoggingFn,
    pub instantiate: InstantiateFn,
    pub free_instance: FreeInstanceFn,
    pub setup_experiment: SetupExperimentFn,
    pub enter_initialization_mode: ComponentFn,
    pub exit_initialization_mode: ComponentFn,
    pub terminate: ComponentFn,
    pub reset: ComponentFn,
    pub get_real: GetRealFn,
    pub get_integer: GetIntegerFn,
    pub get_boolean: GetBooleanFn,
    pub get_string: GetStringFn,
    pub set_real: SetRealFn,
    pub set_integer: SetIntegerFn,
    pub set_boolean: SetBooleanFn,
    pub set_string: SetStringFn,
    pub get_fmu_state: GetFmuStateFn,
    pub set_fmu_state: SetFmuStateFn,
    pub free_fmu_state: FreeFmuStateFn,
    pub serialized_fmu_state_size: SerializedFmuStateSizeFn,
    pub serialize_fmu_state: SerializeFmuStateFn,
    pub de_serialize_fmu_state: DeSerializeFmuStateFn,
    pub get_directional_derivative: GetDirectionalDerivativeFn,
    pub set_real_input_derivatives: SetRealInputDerivativesFn,
    pub get_real_output_derivatives: GetRealOutputDerivativesFn,
    pub do_step: DoStepFn,
    pub cancel_step: ComponentFn,
    pub get_status: GetStatusFn,
    pub get_real_status: GetRealStatusFn,
    pub get_integer_status: GetIntegerStatusFn,
    pub get_boolean_status: GetBooleanStatusFn,
    pub get_string_status: GetStringStatusFn,
    /// The Model Exchange functions, `None` when the library lacks any of them.
    pub model_exchange: Option<ModelExchangeFunctions>,
    // Last field: dropped (dlclose) after everything above; the pointers above live as long.
    _library: Library,
}

/// The Model Exchange functions of a library (FMI 2.0.4 section 3.2), valid while it is loaded.
#[derive(Clone, Copy)]
pub struct ModelExchangeFunctions {
    pub enter_event_mode: ComponentFn,
    pub new_discrete_states: NewDiscreteStatesFn,
    pub enter_continuous_time_mode: ComponentFn,
    pub completed_integrator_step: CompletedIntegratorStepFn,
    pub set_time: SetTimeFn,
    pub set_continuous_states: SetContinuousStatesFn,
    pub get_derivatives: GetRealVectorFn,
    pub get_event_indicators: GetRealVectorFn,
    pub get_continuous_states: GetRealVectorFn,
    pub get_nominals_of_continuous_states: GetRealVectorFn,
}

impl ModelExchangeFunctions {
    /// # Safety
    /// As for [`symbol`]: the library must export these names with the standard's types.
    unsafe fn resolve(library: &Library) -> Result<Self, String> {
        // SAFETY: each type is written from the FMI 2.0 header for that function.
        unsafe {
            Ok(Self {
                enter_event_mode: symbol(library, "fmi2EnterEventMode")?,
                new_discrete_states: symbol(library, "fmi2NewDiscreteStates")?,
                enter_continuous_time_mode: symbol(library, "fmi2EnterContinuousTimeMode")?,
                completed_integrator_step: symbol(library, "fmi2CompletedIntegratorStep")?,
                set_time: symbol(library, "fmi2SetTime")?,
                set_continuous_states: symbol(library, "fmi2SetContinuousStates")?,
                get_derivatives: symbol(library, "fmi2GetDerivatives")?,
                get_event_indicators: symbol(library, "fmi2GetEventIndicators")?,
                get_continuous_states: symbol(library, "fmi2GetContinuousStates")?,
                get_nominals_of_continuous_states: symbol(
                    library,
                    "fmi2GetNominalsOfContinuousStates",
                )?,
            })
        }
    }
}

/// Resolve `name` as a function pointer of type `T`.
///
/// # Safety
/// `T` must be the function type the library really exports under `name`.
unsafe fn symbol<T: Copy>(library: &Library, name: &str) -> Result<T, String> {
    let mut bytes = name.as_bytes().to_vec();
    bytes.push(0);
    // SAFETY: the caller guarantees the type; the pointer is copied out and only used while
    // `library` stays loaded (both live in the same `Fmi2Library`).
    unsafe { library.get::<T>(&bytes) }
        .map(|s| *s)
        .map_err(|e| format!("symbol {name} not found: {e}"))
}

impl Fmi2Library {
    /// `dlopen` the library at `path` and resolve every Co-Simulation function.
    pub fn load(path: &Path) -> Result<Self, String> {
        // SAFETY: loading runs the library's initialisers; ours are Rust cdylibs without
        // load-time side effects.
        let library = unsafe { Library::new(path) }
            .map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        // SAFETY: each type below is written from the FMI 2.0 header for that function.
        unsafe {
            Ok(Self {
                path: path.to_owned(),
                get_types_platform: symbol(&library, "fmi2GetTypesPlatform")?,
                get_version: symbol(&library, "fmi2GetVersion")?,
                set_debug_logging: symbol(&library, "fmi2SetDebugLogging")?,
                instantiate: symbol(&library, "fmi2Instantiate")?,
                free_instance: symbol(&library, "fmi2FreeInstance")?,
                setup_experiment: symbol(&library, "fmi2SetupExperiment")?,
                enter_initialization_mode: symbol(&library, "fmi2EnterInitializationMode")?,
                exit_initialization_mode: symbol(&library, "fmi2ExitInitializationMode")?,
                terminate: symbol(&library, "fmi2Terminate")?,
                reset: symbol(&library, "fmi2Reset")?,
                get_real: symbol(&library, "fmi2GetReal")?,
                get_integer: symbol(&library, "fmi2GetInteger")?,
                get_boolean: symbol(&library, "fmi2GetBoolean")?,
                get_string: symbol(&library, "fmi2GetString")?,
                set_real: symbol(&library, "fmi2SetReal")?,
                set_integer: symbol(&library, "fmi2SetInteger")?,
                set_boolean: symbol(&library, "fmi2SetBoolean")?,
                set_string: symbol(&library, "fmi2SetString")?,
                get_fmu_state: symbol(&library, "fmi2GetFMUstate")?,
                set_fmu_state: symbol(&library, "fmi2SetFMUstate")?,
                free_fmu_state: symbol(&library, "fmi2FreeFMUstate")?,
                serialized_fmu_state_size: symbol(&library, "fmi2SerializedFMUstateSize")?,
                serialize_fmu_state: symbol(&library, "fmi2SerializeFMUstate")?,
                de_serialize_fmu_state: symbol(&library, "fmi2DeSerializeFMUstate")?,
                get_directional_derivative: symbol(&library, "fmi2GetDirectionalDerivative")?,
                set_real_input_derivatives: symbol(&library, "fmi2SetRealInputDerivatives")?,
                get_real_output_derivatives: symbol(&library, "fmi2GetRealOutputDerivatives")?,
                do_step: symbol(&library, "fmi2DoStep")?,
                cancel_step: symbol(&library, "fmi2CancelStep")?,
                get_status: symbol(&library, "fmi2GetStatus")?,
                get_real_status: symbol(&library, "fmi2GetRealStatus")?,
                get_integer_status: symbol(&library, "fmi2GetIntegerStatus")?,
                get_boolean_status: symbol(&library, "fmi2GetBooleanStatus")?,
                get_string_status: symbol(&library, "fmi2GetStringStatus")?,
                model_exchange: ModelExchangeFunctions::resolve(&library).ok(),
                _library: library,
            })
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `fmi2GetVersion()` as text.
    pub fn version(&self) -> String {
        // SAFETY: the function takes no arguments and returns a static C string (or NULL).
        unsafe { c_text((self.get_version)()) }
    }

    /// `fmi2GetTypesPlatform()` as text.
    pub fn types_platform(&self) -> String {
        // SAFETY: as for `version`.
        unsafe { c_text((self.get_types_platform)()) }
    }
}

/// A C string returned by the FMU as owned text; NULL becomes "<NULL>".
///
/// # Safety
/// `pointer` is NULL or points to a NUL-terminated string valid for the duration of the call.
pub unsafe fn c_text(pointer: *const std::ffi::c_char) -> String {
    if pointer.is_null() {
        "<NULL>".to_owned()
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { std::ffi::CStr::from_ptr(pointer) }
            .to_string_lossy()
            .into_owned()
    }
}
