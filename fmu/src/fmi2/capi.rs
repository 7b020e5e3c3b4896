//! The C side of the shell: raw FMI arguments in, Rust values out.
//!
//! Each function here is generic over the model and is called by the symbols that
//! [`crate::export_fmu!`] emits. Every one of them
//! 1. refuses a NULL (or foreign) instance with `fmi2Error`,
//! 2. asks the legality table whether the call is allowed in the instance's state,
//! 3. checks its pointer arguments (NULL arrays with `nvr > 0`, NULL out-pointers),
//! 4. runs the body under `catch_unwind`: a panic never crosses the C boundary; it is logged,
//!    answered with `fmi2Error`, and leaves that one instance accepting only fmi2FreeInstance.
#![allow(clippy::missing_safety_doc)]

use std::ffi::CStr;
use std::os::raw::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::ffi::*;
use super::instance::{Header, Instance, INSTANCE_MAGIC};
use super::logging::{Category, Logger};
use super::model::FmuModel;
use super::simulation::Simulation;
use super::state::{Call, Interface};
use super::uri::resource_folder;

/// `fmi2GetTypesPlatform`.
pub const TYPES_PLATFORM: &CStr = c"default";
/// `fmi2GetVersion`.
pub const VERSION: &CStr = c"2.0";

const STATE_MAGIC: u64 = 0x464d_5532_5354_4154;

/// What an `fmi2FMUstate` points to; `repr(C)` keeps [`Header`] first.
#[repr(C)]
struct StateBox<M> {
    header: Header,
    simulation: Simulation<M>,
}

/// Whether `pointer` starts with `expected` (the header of an object of this FMU's model).
///
/// # Safety
/// `pointer` must be non-NULL and point to at least `size_of::<Header>()` readable bytes: an
/// instance or FMU state of any FMU of this project, or other memory the importer owns.
unsafe fn has_header(pointer: *const std::ffi::c_void, expected: Header) -> bool {
    // SAFETY: guaranteed by the caller; unaligned because foreign memory need not be aligned.
    unsafe { pointer.cast::<Header>().read_unaligned() == expected }
}

fn panic_reason(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        format!("panic: {text}")
    } else if let Some(text) = payload.downcast_ref::<String>() {
        format!("panic: {text}")
    } else {
        "panic".to_owned()
    }
}

/// The instance behind `component`, if it is one of ours and alive.
///
/// # Safety
/// `component` must be NULL or a pointer returned by [`instantiate`] for the same `M`.
unsafe fn instance<'a, M: FmuModel>(component: fmi2Component) -> Option<&'a mut Instance<M>> {
    let pointer = component as *mut Instance<M>;
    if pointer.is_null() || !pointer.is_aligned() {
        return None;
    }
    // SAFETY: the importer passes back the pointer fmi2Instantiate returned (of this or another
    // FMU); the header check rejects other FMUs' instances, and freed instances as long as their
    // memory was not reused, before the whole instance is read.
    if !unsafe { has_header(component, Header::of::<M>(INSTANCE_MAGIC)) } {
        return None;
    }
    // SAFETY: the header says this is a live `Instance<M>`.
    Some(unsafe { &mut *pointer })
}

/// Run `body` for the instance behind `component` if `call` is legal now.
///
/// # Safety
/// As for [`instance`].
unsafe fn with_instance<M: FmuModel>(
    component: fmi2Component,
    call: Call,
    body: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    let Some(instance) = (unsafe { instance::<M>(component) }) else {
        return fmi2Status::Error;
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        if instance.logger.is_enabled(Category::Calls) {
            instance
                .logger
                .log_in(Category::Calls, fmi2Status::OK, call.name());
        }
        if let Err(status) = instance.admit(call) {
            return status;
        }
        body(instance)
    }));
    match outcome {
        Ok(status) => status,
        Err(payload) => {
            instance.poison(call, &panic_reason(payload.as_ref()));
            fmi2Status::Error
        }
    }
}

/// A slice from a C array, `None` for a NULL array with `count > 0`.
///
/// # Safety
/// A non-NULL `pointer` must point to `count` valid elements.
unsafe fn slice<'a, T>(pointer: *const T, count: usize) -> Option<&'a [T]> {
    if count == 0 {
        return Some(&[]);
    }
    if pointer.is_null() {
        return None;
    }
    // SAFETY: the caller guarantees `count` elements behind a non-NULL pointer.
    Some(unsafe { std::slice::from_raw_parts(pointer, count) })
}

/// # Safety
/// A non-NULL `pointer` must point to `count` writable elements.
unsafe fn slice_mut<'a, T>(pointer: *mut T, count: usize) -> Option<&'a mut [T]> {
    if count == 0 {
        return Some(&mut []);
    }
    if pointer.is_null() {
        return None;
    }
    // SAFETY: the caller guarantees `count` writable elements behind a non-NULL pointer.
    Some(unsafe { std::slice::from_raw_parts_mut(pointer, count) })
}

/// # Safety
/// A non-NULL `text` must be a NUL-terminated string.
unsafe fn text<'a>(text: fmi2String) -> Option<&'a str> {
    if text.is_null() {
        return None;
    }
    // SAFETY: the caller guarantees a NUL-terminated string.
    unsafe { CStr::from_ptr(text) }.to_str().ok()
}

fn null_argument<M: FmuModel>(instance: &mut Instance<M>, call: Call, what: &str) -> fmi2Status {
    instance.fail(call, &format!("{what} is NULL"))
}

// ----- instantiation ------------------------------------------------------------------------

/// `fmi2Instantiate`.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate<M: FmuModel>(
    own_guid: &'static str,
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL, and the standard makes it point to an fmi2CallbackFunctions; it is
        // copied because the importer need not keep it alive.
        let callbacks = unsafe { *functions };
        // SAFETY: NUL-terminated per the standard when non-NULL.
        let name = unsafe { text(instance_name) };
        let logger = Logger::new(
            callbacks.logger,
            callbacks.component_environment,
            name.unwrap_or("?"),
            logging_on != FMI2_FALSE,
        );
        let refuse = |message: String| {
            logger.log(fmi2Status::Error, &format!("fmi2Instantiate: {message}"));
            std::ptr::null_mut()
        };
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return refuse("instanceName must be a non-empty UTF-8 string".to_owned());
        };
        let identifier = M::info().model_identifier;
        let interface = match fmu_type {
            FMI2_CO_SIMULATION => Interface::CoSimulation,
            FMI2_MODEL_EXCHANGE if M::model_exchange().is_some() => Interface::ModelExchange,
            FMI2_MODEL_EXCHANGE => {
                return refuse(format!(
                    "fmuType fmi2ModelExchange (0) is not provided: {identifier} offers \
                     Co-Simulation only ({}); instantiate it with fmi2CoSimulation (1)",
                    M::co_simulation_only_reason()
                ))
            }
            other => {
                return refuse(format!(
                    "fmuType {other} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1) \
                     (instance `{name}`)"
                ))
            }
        };
        // SAFETY: NUL-terminated per the standard when non-NULL.
        let guid = unsafe { text(fmu_guid) };
        match guid {
            None => return refuse("fmuGUID is NULL (or not UTF-8)".to_owned()),
            Some(guid) if guid != own_guid => {
                return refuse(format!(
                    "fmuGUID `{guid}` does not match this binary's GUID `{own_guid}`: the \
                     modelDescription.xml and the shared library come from different builds"
                ))
            }
            Some(_) => {}
        }
        // SAFETY: NUL-terminated per the standard when non-NULL.
        let folder = match unsafe { text(fmu_resource_location) } {
            None | Some("") => None,
            Some(uri) => match resource_folder(uri) {
                Ok(folder) => Some(folder),
                Err(reason) => {
                    // A model reads resources only for some parameter values (and says so
                    // when initialized), so this is a notice (fmi2OK), not a warning
                    // (docs/fmi-shell.md, "Statuses").
                    logger.notice(&format!(
                        "fmi2Instantiate: {reason}; continuing without resources (a model \
                         that needs a file from them reports it at initialization)"
                    ));
                    None
                }
            },
        };
        let instance = Box::new(Instance::<M>::new(own_guid, interface, logger, folder));
        Box::into_raw(instance) as fmi2Component
    }));
    outcome.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`: NULL is ignored.
pub unsafe fn free_instance<M: FmuModel>(component: fmi2Component) {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    let status = unsafe { with_instance::<M>(component, Call::FreeInstance, |_| fmi2Status::OK) };
    if status == fmi2Status::OK {
        let pointer = component as *mut Instance<M>;
        // SAFETY: `with_instance` verified that this is a live instance made by Box::into_raw in
        // `instantiate`; clearing the magic first makes a second free a refused call.
        unsafe {
            (*pointer).header.magic = 0;
            drop(Box::from_raw(pointer));
        }
    }
}

// ----- common functions ---------------------------------------------------------------------

pub unsafe fn set_debug_logging<M: FmuModel>(
    component: fmi2Component,
    logging_on: fmi2Boolean,
    count: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetDebugLogging, |instance| {
            let Some(pointers) = slice(categories, count) else {
                return null_argument(instance, Call::SetDebugLogging, "categories");
            };
            let mut names = Vec::with_capacity(count);
            for pointer in pointers {
                match text(*pointer) {
                    Some(name) => names.push(name),
                    None => {
                        return instance.fail(
                            Call::SetDebugLogging,
                            "a category name is NULL or not UTF-8",
                        )
                    }
                }
            }
            instance.set_debug_logging(logging_on != FMI2_FALSE, &names)
        })
    }
}

pub unsafe fn setup_experiment<M: FmuModel>(
    component: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetupExperiment, |instance| {
            instance.setup_experiment(
                (tolerance_defined != FMI2_FALSE).then_some(tolerance),
                start_time,
                (stop_time_defined != FMI2_FALSE).then_some(stop_time),
            )
        })
    }
}

pub unsafe fn enter_initialization_mode<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::EnterInitializationMode, |instance| {
            instance.enter_initialization_mode()
        })
    }
}

pub unsafe fn exit_initialization_mode<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::ExitInitializationMode, |instance| {
            instance.exit_initialization_mode()
        })
    }
}

pub unsafe fn terminate<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe { with_instance::<M>(component, Call::Terminate, |instance| instance.terminate()) }
}

pub unsafe fn reset<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe { with_instance::<M>(component, Call::Reset, |instance| instance.reset()) }
}

// ----- getters and setters ------------------------------------------------------------------

pub unsafe fn get_real<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::GetReal, |instance| {
            match (slice(vr, nvr), slice_mut(value, nvr)) {
                (Some(vrs), Some(values)) => instance.get_real(vrs, values),
                (None, _) => null_argument(instance, Call::GetReal, "vr"),
                (_, None) => null_argument(instance, Call::GetReal, "value"),
            }
        })
    }
}

pub unsafe fn get_integer<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::GetInteger, |instance| {
            match (slice(vr, nvr), slice_mut(value, nvr)) {
                (Some(vrs), Some(values)) => instance.get_integer(vrs, values),
                (None, _) => null_argument(instance, Call::GetInteger, "vr"),
                (_, None) => null_argument(instance, Call::GetInteger, "value"),
            }
        })
    }
}

pub unsafe fn get_boolean<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::GetBoolean, |instance| {
            match (slice(vr, nvr), slice_mut(value, nvr)) {
                (Some(vrs), Some(values)) => {
                    let mut read = vec![false; vrs.len()];
                    let status = instance.get_boolean(vrs, &mut read);
                    if status == fmi2Status::OK {
                        for (out, flag) in values.iter_mut().zip(read) {
                            *out = if flag { FMI2_TRUE } else { FMI2_FALSE };
                        }
                    }
                    status
                }
                (None, _) => null_argument(instance, Call::GetBoolean, "vr"),
                (_, None) => null_argument(instance, Call::GetBoolean, "value"),
            }
        })
    }
}

pub unsafe fn get_string<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::GetString, |instance| {
            match (slice(vr, nvr), slice_mut(value, nvr)) {
                (Some(vrs), Some(values)) => match instance.get_string(vrs) {
                    Ok(pointers) => {
                        for (out, pointer) in values.iter_mut().zip(pointers) {
                            *out = pointer;
                        }
                        fmi2Status::OK
                    }
                    Err(status) => status,
                },
                (None, _) => null_argument(instance, Call::GetString, "vr"),
                (_, None) => null_argument(instance, Call::GetString, "value"),
            }
        })
    }
}

pub unsafe fn set_real<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetReal, |instance| {
            match (slice(vr, nvr), slice(value, nvr)) {
                (Some(vrs), Some(values)) => instance.set_real(vrs, values),
                (None, _) => null_argument(instance, Call::SetReal, "vr"),
                (_, None) => null_argument(instance, Call::SetReal, "value"),
            }
        })
    }
}

pub unsafe fn set_integer<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetInteger, |instance| {
            match (slice(vr, nvr), slice(value, nvr)) {
                (Some(vrs), Some(values)) => instance.set_integer(vrs, values),
                (None, _) => null_argument(instance, Call::SetInteger, "vr"),
                (_, None) => null_argument(instance, Call::SetInteger, "value"),
            }
        })
    }
}

pub unsafe fn set_boolean<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetBoolean, |instance| {
            match (slice(vr, nvr), slice(value, nvr)) {
                (Some(vrs), Some(values)) => {
                    let flags: Vec<bool> = values.iter().map(|v| *v != FMI2_FALSE).collect();
                    instance.set_boolean(vrs, &flags)
                }
                (None, _) => null_argument(instance, Call::SetBoolean, "vr"),
                (_, None) => null_argument(instance, Call::SetBoolean, "value"),
            }
        })
    }
}

pub unsafe fn set_string<M: FmuModel>(
    component: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetString, |instance| {
            match (slice(vr, nvr), slice(value, nvr)) {
                (Some(vrs), Some(pointers)) => {
                    let mut values = Vec::with_capacity(nvr);
                    for pointer in pointers {
                        match text(*pointer) {
                            Some(value) => values.push(value),
                            None => {
                                return instance
                                    .fail(Call::SetString, "a value is NULL or not UTF-8")
                            }
                        }
                    }
                    instance.set_string(vrs, &values)
                }
                (None, _) => null_argument(instance, Call::SetString, "vr"),
                (_, None) => null_argument(instance, Call::SetString, "value"),
            }
        })
    }
}

// ----- FMU state ----------------------------------------------------------------------------

/// The snapshot behind an `fmi2FMUstate`, if it is one of ours.
///
/// # Safety
/// `state` must be NULL or a pointer this library returned for the same `M`.
unsafe fn state_box<'a, M: FmuModel>(state: fmi2FMUstate) -> Option<&'a mut StateBox<M>> {
    let pointer = state as *mut StateBox<M>;
    if pointer.is_null() || !pointer.is_aligned() {
        return None;
    }
    // SAFETY: the importer passes back a state this library (or another FMU) made; the header
    // check rejects other FMUs' states before the whole state is read.
    if !unsafe { has_header(state, Header::of::<M>(STATE_MAGIC)) } {
        return None;
    }
    // SAFETY: the header says this is a live `StateBox<M>`.
    Some(unsafe { &mut *pointer })
}

/// Store `simulation` into `*target`: overwrite the state there, or allocate a new one.
///
/// # Safety
/// `target` must be a valid pointer to an `fmi2FMUstate` that is NULL or one of ours.
unsafe fn store_state<M: FmuModel>(
    instance: &mut Instance<M>,
    call: Call,
    target: *mut fmi2FMUstate,
    simulation: Simulation<M>,
) -> fmi2Status {
    if target.is_null() {
        return null_argument(instance, call, "FMUstate");
    }
    // SAFETY: non-NULL out-pointer given by the importer.
    let existing = unsafe { *target };
    if existing.is_null() {
        let boxed = Box::new(StateBox {
            header: Header::of::<M>(STATE_MAGIC),
            simulation,
        });
        // SAFETY: as above.
        unsafe { *target = Box::into_raw(boxed) as fmi2FMUstate };
        return fmi2Status::OK;
    }
    // SAFETY: a non-NULL *FMUstate must be a state this library returned earlier.
    match unsafe { state_box::<M>(existing) } {
        Some(state) => {
            state.simulation = simulation;
            fmi2Status::OK
        }
        None => instance.fail(call, "*FMUstate is neither NULL nor a state of this FMU"),
    }
}

pub unsafe fn get_fmu_state<M: FmuModel>(
    component: fmi2Component,
    target: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::GetFmuState, |instance| {
            let snapshot = instance.snapshot();
            store_state(instance, Call::GetFmuState, target, snapshot)
        })
    }
}

pub unsafe fn set_fmu_state<M: FmuModel>(
    component: fmi2Component,
    state: fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::SetFmuState, |instance| {
            match state_box::<M>(state) {
                Some(saved) => instance.restore(Call::SetFmuState, &saved.simulation),
                None => instance.fail(
                    Call::SetFmuState,
                    "FMUstate is NULL or not a state of this FMU",
                ),
            }
        })
    }
}

pub unsafe fn free_fmu_state<M: FmuModel>(
    component: fmi2Component,
    target: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::FreeFmuState, |instance| {
            if target.is_null() || (*target).is_null() {
                return fmi2Status::OK;
            }
            match state_box::<M>(*target) {
                Some(state) => {
                    state.header.magic = 0;
                    // SAFETY: made by Box::into_raw in `store_state`; the magic was cleared so a
                    // second free of the same pointer is refused.
                    drop(Box::from_raw(state as *mut StateBox<M>));
                    *target = std::ptr::null_mut();
                    fmi2Status::OK
                }
                None => instance.fail(Call::FreeFmuState, "*FMUstate is not a state of this FMU"),
            }
        })
    }
}

pub unsafe fn serialized_fmu_state_size<M: FmuModel>(
    component: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let call = Call::SerializedFmuStateSize;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            if size.is_null() {
                return null_argument(instance, call, "size");
            }
            let Some(saved) = state_box::<M>(state) else {
                return instance.fail(call, "FMUstate is NULL or not a state of this FMU");
            };
            match instance.serialize(&saved.simulation) {
                Ok(bytes) => {
                    *size = bytes.len();
                    fmi2Status::OK
                }
                Err(reason) => instance.fail(call, &reason),
            }
        })
    }
}

pub unsafe fn serialize_fmu_state<M: FmuModel>(
    component: fmi2Component,
    state: fmi2FMUstate,
    buffer: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let call = Call::SerializeFmuState;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            let Some(saved) = state_box::<M>(state) else {
                return instance.fail(call, "FMUstate is NULL or not a state of this FMU");
            };
            let bytes = match instance.serialize(&saved.simulation) {
                Ok(bytes) => bytes,
                Err(reason) => return instance.fail(call, &reason),
            };
            if size < bytes.len() {
                return instance.fail(
                    call,
                    &format!(
                        "the buffer of {size} bytes is too small for the {} bytes of the state \
                         (ask fmi2SerializedFMUstateSize)",
                        bytes.len()
                    ),
                );
            }
            let Some(out) = slice_mut(buffer as *mut u8, bytes.len()) else {
                return null_argument(instance, call, "serializedState");
            };
            out.copy_from_slice(&bytes);
            fmi2Status::OK
        })
    }
}

pub unsafe fn deserialize_fmu_state<M: FmuModel>(
    component: fmi2Component,
    buffer: *const fmi2Byte,
    size: usize,
    target: *mut fmi2FMUstate,
) -> fmi2Status {
    let call = Call::DeSerializeFmuState;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            let Some(bytes) = slice(buffer as *const u8, size) else {
                return null_argument(instance, call, "serializedState");
            };
            match instance.deserialize(bytes) {
                Ok(simulation) => store_state(instance, call, target, simulation),
                Err(reason) => instance.fail(call, &reason),
            }
        })
    }
}

// ----- Co-Simulation ------------------------------------------------------------------------

pub unsafe fn do_step<M: FmuModel>(
    component: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_fmu_state_prior_to_current_point: fmi2Boolean,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, Call::DoStep, |instance| {
            instance.do_step(current_communication_point, communication_step_size)
        })
    }
}

/// Functions whose capability flags say they are not provided.
pub unsafe fn not_provided<M: FmuModel>(
    component: fmi2Component,
    call: Call,
    flag: &str,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            instance.fail(call, &format!("not provided by this FMU ({flag})"))
        })
    }
}

fn kind_name(kind: fmi2StatusKind) -> Option<&'static str> {
    match kind {
        FMI2_DO_STEP_STATUS => Some("fmi2DoStepStatus"),
        FMI2_PENDING_STATUS => Some("fmi2PendingStatus"),
        FMI2_LAST_SUCCESSFUL_TIME => Some("fmi2LastSuccessfulTime"),
        FMI2_TERMINATED => Some("fmi2Terminated"),
        _ => None,
    }
}

/// The common checks of the five status getters; `read` answers `None` for a kind it lacks.
unsafe fn get_status_value<M: FmuModel, T>(
    component: fmi2Component,
    call: Call,
    kind: fmi2StatusKind,
    out: *mut T,
    read: impl FnOnce(&Instance<M>, fmi2StatusKind) -> Option<T>,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            let Some(name) = kind_name(kind) else {
                return instance.fail(call, &format!("{kind} is not an fmi2StatusKind"));
            };
            if out.is_null() {
                return null_argument(instance, call, "value");
            }
            match read(instance, kind) {
                Some(value) => {
                    *out = value;
                    fmi2Status::OK
                }
                None => {
                    // The standard's answer for a status the slave cannot give.
                    instance.logger.log(
                        fmi2Status::Discard,
                        &format!(
                            "{}: {name} is not available (this FMU never runs asynchronous steps)",
                            call.name()
                        ),
                    );
                    fmi2Status::Discard
                }
            }
        })
    }
}

pub unsafe fn get_status<M: FmuModel>(
    component: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe { get_status_value::<M, _>(component, Call::GetStatus, kind, value, |_, _| None) }
}

pub unsafe fn get_real_status<M: FmuModel>(
    component: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        get_status_value::<M, _>(
            component,
            Call::GetRealStatus,
            kind,
            value,
            |instance, kind| {
                (kind == FMI2_LAST_SUCCESSFUL_TIME)
                    .then_some(instance.simulation.last_successful_time)
            },
        )
    }
}

pub unsafe fn get_integer_status<M: FmuModel>(
    component: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe { get_status_value::<M, _>(component, Call::GetIntegerStatus, kind, value, |_, _| None) }
}

pub unsafe fn get_boolean_status<M: FmuModel>(
    component: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        get_status_value::<M, _>(
            component,
            Call::GetBooleanStatus,
            kind,
            value,
            |instance, kind| {
                (kind == FMI2_TERMINATED).then_some(if instance.simulation.wants_termination {
                    FMI2_TRUE
                } else {
                    FMI2_FALSE
                })
            },
        )
    }
}

pub unsafe fn get_string_status<M: FmuModel>(
    component: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every pointer argument is NULL or valid for the count passed.
    unsafe {
        get_status_value::<M, _>(component, Call::GetStringStatus, kind, value, |_, _| {
            None::<*const c_char>
        })
    }
}

// ----- Model Exchange -----------------------------------------------------------------------

fn boolean(value: bool) -> fmi2Boolean {
    if value {
        FMI2_TRUE
    } else {
        FMI2_FALSE
    }
}

pub unsafe fn enter_event_mode<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`.
    unsafe {
        with_instance::<M>(component, Call::EnterEventMode, |instance| {
            instance.enter_event_mode()
        })
    }
}

pub unsafe fn enter_continuous_time_mode<M: FmuModel>(component: fmi2Component) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`.
    unsafe {
        with_instance::<M>(component, Call::EnterContinuousTimeMode, |instance| {
            instance.enter_continuous_time_mode()
        })
    }
}

pub unsafe fn new_discrete_states<M: FmuModel>(
    component: fmi2Component,
    event_info: *mut fmi2EventInfo,
) -> fmi2Status {
    let call = Call::NewDiscreteStates;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and `event_info` is NULL or points to a writable fmi2EventInfo.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            if event_info.is_null() {
                return null_argument(instance, call, "fmi2EventInfo");
            }
            match instance.new_discrete_states() {
                Ok((update, status)) => {
                    *event_info = fmi2EventInfo {
                        new_discrete_states_needed: boolean(update.new_discrete_states_needed),
                        terminate_simulation: FMI2_FALSE,
                        nominals_of_continuous_states_changed: FMI2_FALSE,
                        values_of_continuous_states_changed: boolean(
                            update.values_of_continuous_states_changed,
                        ),
                        next_event_time_defined: boolean(update.next_event_time.is_some()),
                        next_event_time: update.next_event_time.unwrap_or(0.0),
                    };
                    status
                }
                Err(status) => status,
            }
        })
    }
}

pub unsafe fn completed_integrator_step<M: FmuModel>(
    component: fmi2Component,
    _no_set_fmu_state_prior_to_current_point: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate_simulation: *mut fmi2Boolean,
) -> fmi2Status {
    let call = Call::CompletedIntegratorStep;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and the two out-pointers are NULL or writable.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            if enter_event_mode.is_null() {
                return null_argument(instance, call, "enterEventMode");
            }
            if terminate_simulation.is_null() {
                return null_argument(instance, call, "terminateSimulation");
            }
            // No step events: every switch of the models is a state event located by the
            // importer; a model may sample the accepted step (completed_integrator_step).
            *enter_event_mode = FMI2_FALSE;
            *terminate_simulation = FMI2_FALSE;
            instance.completed_integrator_step()
        })
    }
}

pub unsafe fn set_time<M: FmuModel>(component: fmi2Component, time: fmi2Real) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`.
    unsafe { with_instance::<M>(component, Call::SetTime, |instance| instance.set_time(time)) }
}

pub unsafe fn set_continuous_states<M: FmuModel>(
    component: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    let call = Call::SetContinuousStates;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and `x` is NULL or points to `nx` values.
    unsafe {
        with_instance::<M>(component, call, |instance| match slice(x, nx) {
            Some(values) => instance.set_continuous_states(values),
            None => null_argument(instance, call, "x"),
        })
    }
}

/// The common shape of the four Model Exchange getters of a vector.
unsafe fn get_vector<M: FmuModel>(
    component: fmi2Component,
    call: Call,
    name: &str,
    out: *mut fmi2Real,
    count: usize,
    read: impl FnOnce(&mut Instance<M>, &mut [f64]) -> fmi2Status,
) -> fmi2Status {
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and `out` is NULL or points to `count` writable values.
    unsafe {
        with_instance::<M>(component, call, |instance| match slice_mut(out, count) {
            Some(values) => read(instance, values),
            None => null_argument(instance, call, name),
        })
    }
}

pub unsafe fn get_derivatives<M: FmuModel>(
    component: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract (see `get_vector`).
    unsafe {
        get_vector::<M>(
            component,
            Call::GetDerivatives,
            "derivatives",
            derivatives,
            nx,
            |i, v| i.get_derivatives(v),
        )
    }
}

pub unsafe fn get_event_indicators<M: FmuModel>(
    component: fmi2Component,
    indicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract (see `get_vector`).
    unsafe {
        get_vector::<M>(
            component,
            Call::GetEventIndicators,
            "eventIndicators",
            indicators,
            ni,
            |i, v| i.get_event_indicators(v),
        )
    }
}

pub unsafe fn get_continuous_states<M: FmuModel>(
    component: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract (see `get_vector`).
    unsafe {
        get_vector::<M>(component, Call::GetContinuousStates, "x", x, nx, |i, v| {
            i.get_continuous_states(v)
        })
    }
}

pub unsafe fn get_nominals_of_continuous_states<M: FmuModel>(
    component: fmi2Component,
    nominals: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract (see `get_vector`).
    unsafe {
        get_vector::<M>(
            component,
            Call::GetNominalsOfContinuousStates,
            "x_nominal",
            nominals,
            nx,
            |i, v| i.get_nominals(v),
        )
    }
}

// ----- partial derivatives ------------------------------------------------------------------

/// `fmi2GetDirectionalDerivative` (FMI 2.0.4 section 2.1.9): the arrays, then the checks of
/// `fmi2::partials`.
pub unsafe fn get_directional_derivative<M: FmuModel>(
    component: fmi2Component,
    unknown: *const fmi2ValueReference,
    n_unknown: usize,
    known: *const fmi2ValueReference,
    n_known: usize,
    dv_known: *const fmi2Real,
    dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    let call = Call::GetDirectionalDerivative;
    // SAFETY: this function's contract, forwarded: `component` is NULL or an instance made by
    // `instantiate`, and every array is NULL or holds the count of elements passed with it.
    unsafe {
        with_instance::<M>(component, call, |instance| {
            match (
                slice(unknown, n_unknown),
                slice(known, n_known),
                slice(dv_known, n_known),
                slice_mut(dv_unknown, n_unknown),
            ) {
                (Some(unknowns), Some(knowns), Some(seed), Some(out)) => {
                    instance.get_directional_derivative(unknowns, knowns, seed, out)
                }
                (None, ..) => null_argument(instance, call, "vUnknown_ref"),
                (_, None, ..) => null_argument(instance, call, "vKnown_ref"),
                (_, _, None, _) => null_argument(instance, call, "dvKnown"),
                (.., None) => null_argument(instance, call, "dvUnknown"),
            }
        })
    }
}

#[cfg(test)]
mod tests;
