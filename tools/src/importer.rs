//! The scenario runner's FMU instances: typed Co-Simulation calls (instantiate, setup,
//! initialization, get/set of Real/Integer/Boolean, doStep, terminate) that hand the FMU's log
//! messages to a Rust closure after every call and turn fmi2Error/fmi2Fatal into errors. The C
//! types, the loaded library and the logger callback are the shared `fmi2-importer` crate's.

use std::ffi::CString;
use std::sync::Arc;

use fmi2_importer::fmi2::{
    self, status_name, Boolean, CallbackFunctions, Component, RawStatus, Status,
};
use fmi2_importer::logger::{callbacks, LogBuffer};

pub use fmi2_importer::library::Fmi2Library as FmuLibrary;
pub use fmi2_importer::logger::LogMessage;

/// The outcome of a call that did not fail: fmi2OK, fmi2Warning or fmi2Discard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Ok,
    Warning,
    Discard,
}

/// Receives every log message of an instance, right after the call that produced it.
pub type LogHandler<'a> = Box<dyn FnMut(&LogMessage) + Send + 'a>;

/// One instance of an FMU. Dropping it calls fmi2FreeInstance.
pub struct Instance<'a> {
    library: Arc<FmuLibrary>,
    component: Component,
    /// The logger's `componentEnvironment`: kept alive until after fmi2FreeInstance.
    log: Arc<LogBuffer>,
    /// The callback struct itself, kept as long: FMI 2.0.0-era FMUs may keep the pointer
    /// rather than a copy.
    _callbacks: Box<CallbackFunctions>,
    handler: LogHandler<'a>,
}

// SAFETY: an FMI instance may be used from any thread as long as one thread at a time calls it
// (FMI 2.0 §2.1.4); `&mut self` on every call guarantees that.
unsafe impl Send for Instance<'_> {}

impl<'a> Instance<'a> {
    /// fmi2Instantiate as a Co-Simulation slave, without a resource location.
    pub fn instantiate(
        library: &Arc<FmuLibrary>,
        name: &str,
        guid: &str,
        logging_on: bool,
        handler: LogHandler<'a>,
    ) -> Result<Self, String> {
        let c_name = CString::new(name).map_err(|_| "the instance name contains NUL")?;
        let c_guid = CString::new(guid).map_err(|_| "the GUID contains NUL")?;
        let log = LogBuffer::new();
        let callbacks = Box::new(callbacks(&log));
        // SAFETY: the strings live across the call (the FMU copies them); `callbacks` and the
        // environment pointer in it stay valid while the instance holds them.
        let component = unsafe {
            (library.instantiate)(
                c_name.as_ptr(),
                fmi2::CO_SIMULATION,
                c_guid.as_ptr(),
                std::ptr::null(),
                &*callbacks,
                fmi2::FALSE,
                Boolean::from(logging_on),
            )
        };
        let mut instance = Self {
            library: Arc::clone(library),
            component,
            log,
            _callbacks: callbacks,
            handler,
        };
        instance.forward_messages();
        if component.is_null() {
            return Err(format!(
                "fmi2Instantiate of {} returned NULL (the FMU's messages are above)",
                library.path().display()
            ));
        }
        Ok(instance)
    }

    fn forward_messages(&mut self) {
        for message in &self.log.take() {
            (self.handler)(message);
        }
    }

    /// Forward the messages and turn fmi2Error/fmi2Fatal into an error.
    fn check(&mut self, call: &str, status: RawStatus) -> Result<Outcome, String> {
        self.forward_messages();
        match fmi2::status(status) {
            Ok(Status::Ok) => Ok(Outcome::Ok),
            Ok(Status::Warning) => Ok(Outcome::Warning),
            Ok(Status::Discard) => Ok(Outcome::Discard),
            _ => Err(format!("{call} returned {}", status_name(status))),
        }
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Outcome, String> {
        // SAFETY: `component` is a live instance of this library.
        let status = unsafe {
            (self.library.setup_experiment)(
                self.component,
                Boolean::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start_time,
                Boolean::from(stop_time.is_some()),
                stop_time.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", status)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<Outcome, String> {
        // SAFETY: `component` is a live instance of this library.
        let status = unsafe { (self.library.enter_initialization_mode)(self.component) };
        self.check("fmi2EnterInitializationMode", status)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<Outcome, String> {
        // SAFETY: `component` is a live instance of this library.
        let status = unsafe { (self.library.exit_initialization_mode)(self.component) };
        self.check("fmi2ExitInitializationMode", status)
    }

    pub fn terminate(&mut self) -> Result<Outcome, String> {
        // SAFETY: `component` is a live instance of this library.
        let status = unsafe { (self.library.terminate)(self.component) };
        self.check("fmi2Terminate", status)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<Outcome, String> {
        let n = vrs.len().min(values.len());
        // SAFETY: both arrays hold at least `n` elements and outlive the call.
        let status =
            unsafe { (self.library.set_real)(self.component, vrs.as_ptr(), n, values.as_ptr()) };
        self.check("fmi2SetReal", status)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<Outcome, String> {
        let n = vrs.len().min(values.len());
        // SAFETY: both arrays hold at least `n` elements and outlive the call.
        let status =
            unsafe { (self.library.set_integer)(self.component, vrs.as_ptr(), n, values.as_ptr()) };
        self.check("fmi2SetInteger", status)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<Outcome, String> {
        let owned: Vec<CString> = values
            .iter()
            .map(|v| CString::new(*v).map_err(|_| "a String value contains NUL".to_owned()))
            .collect::<Result<_, _>>()?;
        let raw: Vec<fmi2::FmiString> = owned.iter().map(|c| c.as_ptr()).collect();
        let n = vrs.len().min(raw.len());
        // SAFETY: both arrays hold at least `n` elements, and the strings `raw` points to
        // (`owned`) outlive the call; the FMU copies them (FMI 2.0 §2.1.7).
        let status =
            unsafe { (self.library.set_string)(self.component, vrs.as_ptr(), n, raw.as_ptr()) };
        self.check("fmi2SetString", status)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<Outcome, String> {
        let raw: Vec<Boolean> = values.iter().map(|&b| Boolean::from(b)).collect();
        let n = vrs.len().min(raw.len());
        // SAFETY: both arrays hold at least `n` elements and outlive the call.
        let status =
            unsafe { (self.library.set_boolean)(self.component, vrs.as_ptr(), n, raw.as_ptr()) };
        self.check("fmi2SetBoolean", status)
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<Outcome, String> {
        let n = vrs.len().min(values.len());
        // SAFETY: both arrays hold at least `n` elements; the FMU writes `n` values.
        let status = unsafe {
            (self.library.get_real)(self.component, vrs.as_ptr(), n, values.as_mut_ptr())
        };
        self.check("fmi2GetReal", status)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<Outcome, String> {
        let n = vrs.len().min(values.len());
        // SAFETY: both arrays hold at least `n` elements; the FMU writes `n` values.
        let status = unsafe {
            (self.library.get_integer)(self.component, vrs.as_ptr(), n, values.as_mut_ptr())
        };
        self.check("fmi2GetInteger", status)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<Outcome, String> {
        let mut raw: Vec<Boolean> = vec![0; values.len()];
        let n = vrs.len().min(raw.len());
        // SAFETY: both arrays hold at least `n` elements; the FMU writes `n` values.
        let status = unsafe {
            (self.library.get_boolean)(self.component, vrs.as_ptr(), n, raw.as_mut_ptr())
        };
        for (value, raw) in values.iter_mut().zip(&raw) {
            *value = *raw != 0;
        }
        self.check("fmi2GetBoolean", status)
    }

    /// fmi2DoStep from `time` over `step`; a step may be discarded (`Outcome::Discard`).
    pub fn do_step(&mut self, time: f64, step: f64) -> Result<Outcome, String> {
        // SAFETY: `component` is a live instance of this library.
        let status = unsafe { (self.library.do_step)(self.component, time, step, fmi2::TRUE) };
        self.check("fmi2DoStep", status)
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        if self.component.is_null() {
            return;
        }
        // SAFETY: `component` is a live instance of this library, freed exactly once here;
        // `log` (the logger's environment) is dropped only after this call.
        unsafe { (self.library.free_instance)(self.component) };
        self.forward_messages();
    }
}
