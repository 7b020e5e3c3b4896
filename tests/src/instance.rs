//! One FMU instance with typed wrappers of every per-instance FMI function. Wrappers return
//! the FMI status exactly as the FMU answered; checking it is the test's job.

use std::ffi::{c_char, CString};
use std::sync::Arc;

use crate::fmi2::{self, CallbackFunctions, Component, FmuState, Status};

/// An `fmi2FMUstate` handed out by the FMU (opaque; NULL = no state).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateHandle(pub(crate) FmuState);

impl StateHandle {
    pub fn null() -> Self {
        Self(std::ptr::null_mut())
    }

    pub fn is_null(&self) -> bool {
        self.0.is_null()
    }
}

// SAFETY: the handle is an opaque token; the FMU only dereferences it inside its own calls.
unsafe impl Send for StateHandle {}
use crate::fmu::Fmu;
use crate::library::c_text;
use crate::logger::{LogBuffer, LogMessage};

pub struct Instance {
    fmu: Arc<Fmu>,
    component: Component,
    log: Arc<LogBuffer>,
    // The FMU copies the callbacks, but a careless one might keep the pointer: keep it valid.
    _callbacks: Box<CallbackFunctions>,
    freed: bool,
}

// SAFETY: an FMI component may be used from any thread as long as calls are not concurrent;
// `Instance` methods take `&mut self`, so a moved instance is used by one thread at a time.
unsafe impl Send for Instance {}

/// Turn a raw status into [`Status`]; an out-of-range value fails the test.
pub fn checked(raw: fmi2::RawStatus) -> Status {
    fmi2::status(raw).unwrap_or_else(|raw| panic!("the FMU returned the invalid status {raw}"))
}

impl Instance {
    pub(crate) fn from_parts(
        fmu: Arc<Fmu>,
        component: Component,
        log: Arc<LogBuffer>,
        callbacks: Box<CallbackFunctions>,
    ) -> Self {
        Self {
            fmu,
            component,
            log,
            _callbacks: callbacks,
            freed: false,
        }
    }

    pub fn fmu(&self) -> &Arc<Fmu> {
        &self.fmu
    }

    /// The raw component pointer (for tests that call the library directly).
    pub fn component(&self) -> Component {
        self.component
    }

    pub fn log(&self) -> &Arc<LogBuffer> {
        &self.log
    }

    pub fn messages(&self) -> Vec<LogMessage> {
        self.log.messages()
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.fmu.vr(name)
    }

    fn lib(&self) -> &crate::library::Fmi2Library {
        &self.fmu.library
    }

    /// `fmi2FreeInstance`; later calls of `free` and `Drop` do nothing.
    pub fn free(&mut self) {
        if !self.freed {
            self.freed = true;
            // SAFETY: the component came from fmi2Instantiate and is freed once.
            unsafe { (self.lib().free_instance)(self.component) }
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let owned: Vec<CString> = categories
            .iter()
            .map(|c| CString::new(*c).expect("no NUL"))
            .collect();
        let pointers: Vec<*const c_char> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: `pointers` holds `categories.len()` valid C strings for the call.
        checked(unsafe {
            (self.lib().set_debug_logging)(
                self.component,
                i32::from(on),
                pointers.len(),
                pointers.as_ptr(),
            )
        })
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        // SAFETY: plain values.
        checked(unsafe {
            (self.lib().setup_experiment)(
                self.component,
                i32::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                i32::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        })
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        // SAFETY: valid component.
        checked(unsafe { (self.lib().enter_initialization_mode)(self.component) })
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        // SAFETY: valid component.
        checked(unsafe { (self.lib().exit_initialization_mode)(self.component) })
    }

    pub fn terminate(&mut self) -> Status {
        // SAFETY: valid component.
        checked(unsafe { (self.lib().terminate)(self.component) })
    }

    pub fn reset(&mut self) -> Status {
        // SAFETY: valid component.
        checked(unsafe { (self.lib().reset)(self.component) })
    }

    pub fn cancel_step(&mut self) -> Status {
        // SAFETY: valid component.
        checked(unsafe { (self.lib().cancel_step)(self.component) })
    }

    pub fn do_step(&mut self, time: f64, step: f64) -> Status {
        // SAFETY: plain values.
        checked(unsafe { (self.lib().do_step)(self.component, time, step, fmi2::FALSE) })
    }

    /// Setup (start 0, optional stop), enter and exit initialization, each asserted OK.
    pub fn initialize(&mut self, stop: Option<f64>) {
        self.initialize_with(stop, |_| {});
    }

    /// As [`initialize`](Self::initialize), calling `set` in initialization mode.
    pub fn initialize_with(&mut self, stop: Option<f64>, set: impl FnOnce(&mut Self)) {
        assert_eq!(
            self.setup_experiment(None, 0.0, stop),
            Status::Ok,
            "{}",
            self.log.dump()
        );
        assert_eq!(
            self.enter_initialization_mode(),
            Status::Ok,
            "{}",
            self.log.dump()
        );
        set(self);
        assert_eq!(
            self.exit_initialization_mode(),
            Status::Ok,
            "{}",
            self.log.dump()
        );
    }

    pub fn get_real(&mut self, vrs: &[u32]) -> (Status, Vec<f64>) {
        let mut values = vec![f64::NAN; vrs.len()];
        // SAFETY: both arrays have `vrs.len()` elements.
        let status = checked(unsafe {
            (self.lib().get_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        });
        (status, values)
    }

    /// `fmi2GetReal` into the caller's buffer, the raw status returned: no allocation and no
    /// status check, for the benchmarks' inner loops.
    pub fn get_real_into(&self, vrs: &[u32], values: &mut [f64]) -> i32 {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays have `vrs.len()` elements; the component is alive while `self` is.
        unsafe {
            (self.lib().get_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        }
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays have `vrs.len()` elements.
        checked(unsafe {
            (self.lib().set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        })
    }

    pub fn get_integer(&mut self, vrs: &[u32]) -> (Status, Vec<i32>) {
        let mut values = vec![i32::MIN; vrs.len()];
        // SAFETY: both arrays have `vrs.len()` elements.
        let status = checked(unsafe {
            (self.lib().get_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        });
        (status, values)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays have `vrs.len()` elements.
        checked(unsafe {
            (self.lib().set_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        })
    }

    pub fn get_boolean(&mut self, vrs: &[u32]) -> (Status, Vec<i32>) {
        let mut values = vec![-1; vrs.len()];
        // SAFETY: both arrays have `vrs.len()` elements.
        let status = checked(unsafe {
            (self.lib().get_boolean)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        });
        (status, values)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays have `vrs.len()` elements.
        checked(unsafe {
            (self.lib().set_boolean)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        })
    }

    /// `fmi2GetString`; the strings are copied at once (they are valid until the next call).
    pub fn get_string(&mut self, vrs: &[u32]) -> (Status, Vec<String>) {
        let mut values: Vec<fmi2::FmiString> = vec![std::ptr::null(); vrs.len()];
        // SAFETY: both arrays have `vrs.len()` elements.
        let status = checked(unsafe {
            (self.lib().get_string)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        });
        // SAFETY: the FMU filled NULL or valid C strings.
        let texts = values.iter().map(|p| unsafe { c_text(*p) }).collect();
        (status, texts)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        assert_eq!(vrs.len(), values.len());
        let owned: Vec<CString> = values
            .iter()
            .map(|v| CString::new(*v).expect("no NUL"))
            .collect();
        let pointers: Vec<fmi2::FmiString> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: both arrays have `vrs.len()` elements; the strings live through the call.
        checked(unsafe {
            (self.lib().set_string)(self.component, vrs.as_ptr(), vrs.len(), pointers.as_ptr())
        })
    }

    /// `fmi2GetReal` of the named variables, asserted OK.
    pub fn reals(&mut self, names: &[&str]) -> Vec<f64> {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        let (status, values) = self.get_real(&vrs);
        assert_eq!(
            status,
            Status::Ok,
            "fmi2GetReal {names:?}: {}",
            self.log.dump()
        );
        values
    }

    pub fn real(&mut self, name: &str) -> f64 {
        self.reals(&[name])[0]
    }

    /// `fmi2SetReal` of one named variable (status returned).
    pub fn set(&mut self, name: &str, value: f64) -> Status {
        let vr = self.vr(name);
        self.set_real(&[vr], &[value])
    }

    pub fn get_fmu_state(&mut self) -> (Status, StateHandle) {
        let mut state: FmuState = std::ptr::null_mut();
        // SAFETY: `state` is a valid out pointer.
        let status = checked(unsafe { (self.lib().get_fmu_state)(self.component, &mut state) });
        (status, StateHandle(state))
    }

    /// `fmi2GetFMUstate` into an existing state (the standard lets the FMU reuse it).
    pub fn update_fmu_state(&mut self, state: &mut StateHandle) -> Status {
        // SAFETY: `state` is a state of this instance.
        checked(unsafe { (self.lib().get_fmu_state)(self.component, &mut state.0) })
    }

    pub fn set_fmu_state(&mut self, state: StateHandle) -> Status {
        // SAFETY: the state came from this FMU.
        checked(unsafe { (self.lib().set_fmu_state)(self.component, state.0) })
    }

    pub fn free_fmu_state(&mut self, state: &mut StateHandle) -> Status {
        // SAFETY: `state` came from this instance; the FMU sets it to NULL.
        checked(unsafe { (self.lib().free_fmu_state)(self.component, &mut state.0) })
    }

    pub fn serialized_size(&mut self, state: StateHandle) -> (Status, usize) {
        let mut size = 0usize;
        // SAFETY: valid out pointer.
        let status = checked(unsafe {
            (self.lib().serialized_fmu_state_size)(self.component, state.0, &mut size)
        });
        (status, size)
    }

    /// Serialize into a buffer of exactly `size` bytes.
    pub fn serialize_into(&mut self, state: StateHandle, size: usize) -> (Status, Vec<u8>) {
        let mut buffer = vec![0u8; size];
        // SAFETY: `buffer` has `size` bytes.
        let status = checked(unsafe {
            (self.lib().serialize_fmu_state)(
                self.component,
                state.0,
                buffer.as_mut_ptr().cast(),
                size,
            )
        });
        (status, buffer)
    }

    /// Size query plus serialization, both asserted OK.
    pub fn serialize(&mut self, state: StateHandle) -> Vec<u8> {
        let (status, size) = self.serialized_size(state);
        assert_eq!(status, Status::Ok, "{}", self.log.dump());
        let (status, bytes) = self.serialize_into(state, size);
        assert_eq!(status, Status::Ok, "{}", self.log.dump());
        bytes
    }

    pub fn deserialize(&mut self, bytes: &[u8]) -> (Status, StateHandle) {
        let mut state: FmuState = std::ptr::null_mut();
        // SAFETY: `bytes` is valid for its length; `state` is a valid out pointer.
        let status = checked(unsafe {
            (self.lib().de_serialize_fmu_state)(
                self.component,
                bytes.as_ptr().cast(),
                bytes.len(),
                &mut state,
            )
        });
        (status, StateHandle(state))
    }

    pub fn get_status(&mut self, kind: fmi2::StatusKind) -> (Status, fmi2::RawStatus) {
        let mut value = -1;
        // SAFETY: valid out pointer.
        let status = checked(unsafe { (self.lib().get_status)(self.component, kind, &mut value) });
        (status, value)
    }

    pub fn get_real_status(&mut self, kind: fmi2::StatusKind) -> (Status, f64) {
        let mut value = f64::NAN;
        // SAFETY: valid out pointer.
        let status =
            checked(unsafe { (self.lib().get_real_status)(self.component, kind, &mut value) });
        (status, value)
    }

    pub fn get_integer_status(&mut self, kind: fmi2::StatusKind) -> (Status, i32) {
        let mut value = i32::MIN;
        // SAFETY: valid out pointer.
        let status =
            checked(unsafe { (self.lib().get_integer_status)(self.component, kind, &mut value) });
        (status, value)
    }

    pub fn get_boolean_status(&mut self, kind: fmi2::StatusKind) -> (Status, i32) {
        let mut value = -1;
        // SAFETY: valid out pointer.
        let status =
            checked(unsafe { (self.lib().get_boolean_status)(self.component, kind, &mut value) });
        (status, value)
    }

    pub fn get_string_status(&mut self, kind: fmi2::StatusKind) -> (Status, String) {
        let mut value: fmi2::FmiString = std::ptr::null();
        // SAFETY: valid out pointer; the string is copied at once.
        let status =
            checked(unsafe { (self.lib().get_string_status)(self.component, kind, &mut value) });
        // SAFETY: NULL or a valid C string.
        (status, unsafe { c_text(value) })
    }

    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
    ) -> (Status, Vec<f64>) {
        assert_eq!(knowns.len(), seed.len());
        let mut sensitivity = vec![f64::NAN; unknowns.len()];
        // SAFETY: array lengths match the counts passed.
        let status = checked(unsafe {
            (self.lib().get_directional_derivative)(
                self.component,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                sensitivity.as_mut_ptr(),
            )
        });
        (status, sensitivity)
    }

    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Status {
        // SAFETY: array lengths match `vrs.len()` (asserted by the caller's construction).
        assert!(orders.len() == vrs.len() && values.len() == vrs.len());
        checked(unsafe {
            (self.lib().set_real_input_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                values.as_ptr(),
            )
        })
    }

    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
    ) -> (Status, Vec<f64>) {
        assert_eq!(orders.len(), vrs.len());
        let mut values = vec![f64::NAN; vrs.len()];
        // SAFETY: array lengths match `vrs.len()`.
        let status = checked(unsafe {
            (self.lib().get_real_output_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                values.as_mut_ptr(),
            )
        });
        (status, values)
    }

    /// The last message with status fmi2Error (or worse), if any.
    pub fn last_error(&self) -> Option<LogMessage> {
        self.log
            .messages()
            .into_iter()
            .rev()
            .find(|m| m.status >= Status::Error as i32)
    }

    /// Assert that the last call answered `fmi2Error` with a logged error message containing
    /// every one of `needles` (case-insensitive); returns that message.
    pub fn assert_error(&self, status: Status, needles: &[&str]) -> String {
        assert_eq!(
            status,
            Status::Error,
            "expected fmi2Error; log:\n{}",
            self.log.dump()
        );
        let message = self
            .last_error()
            .unwrap_or_else(|| {
                panic!(
                    "fmi2Error without an error message; log:\n{}",
                    self.log.dump()
                )
            })
            .text;
        let lower = message.to_lowercase();
        for needle in needles {
            assert!(
                lower.contains(&needle.to_lowercase()),
                "the error message {message:?} does not mention {needle:?}"
            );
        }
        message
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        self.free();
    }
}
