//! Typed wrappers of the FMI 2.0 Model Exchange functions (section 3.2) on an [`Instance`], and
//! instantiation with `fmuType = fmi2ModelExchange`. Like the Co-Simulation wrappers they return
//! the status exactly as the FMU answered.

use std::sync::Arc;

use crate::fmi2::{self, EventInfo, GetRealVectorFn};
use crate::instance::checked;
use crate::library::ModelExchangeFunctions;
use crate::{Fmu, Instance, Status};

impl Fmu {
    /// Instantiate with `fmuType = fmi2ModelExchange`, or fail the test with the log.
    pub fn instantiate_model_exchange(self: &Arc<Self>, instance_name: &str) -> Instance {
        let mut args = self.default_args(instance_name);
        args.fmu_type = fmi2::MODEL_EXCHANGE;
        let attempt = self.try_instantiate(&args);
        match attempt.instance {
            Some(instance) => instance,
            None => panic!(
                "fmi2Instantiate(fmi2ModelExchange) returned NULL; log:\n{}",
                attempt.log.dump()
            ),
        }
    }

    /// The library's Model Exchange functions (every library of this project exports them).
    pub fn model_exchange(&self) -> ModelExchangeFunctions {
        self.library.model_exchange.unwrap_or_else(|| {
            panic!(
                "{} lacks Model Exchange symbols",
                self.library.path().display()
            )
        })
    }
}

impl Instance {
    fn me(&self) -> ModelExchangeFunctions {
        self.fmu().model_exchange()
    }

    pub fn enter_event_mode(&mut self) -> Status {
        // SAFETY: a live component of this library.
        checked(unsafe { (self.me().enter_event_mode)(self.component()) })
    }

    pub fn enter_continuous_time_mode(&mut self) -> Status {
        // SAFETY: a live component of this library.
        checked(unsafe { (self.me().enter_continuous_time_mode)(self.component()) })
    }

    pub fn new_discrete_states(&mut self) -> (Status, EventInfo) {
        let mut info = EventInfo::default();
        // SAFETY: `info` is a writable fmi2EventInfo.
        let status =
            checked(unsafe { (self.me().new_discrete_states)(self.component(), &mut info) });
        (status, info)
    }

    /// fmi2CompletedIntegratorStep: (status, enterEventMode, terminateSimulation).
    pub fn completed_integrator_step(&mut self) -> (Status, bool, bool) {
        let (mut enter, mut terminate) = (fmi2::TRUE, fmi2::TRUE);
        // SAFETY: both out-pointers are writable.
        let status = checked(unsafe {
            (self.me().completed_integrator_step)(
                self.component(),
                fmi2::TRUE,
                &mut enter,
                &mut terminate,
            )
        });
        (status, enter != fmi2::FALSE, terminate != fmi2::FALSE)
    }

    pub fn set_time(&mut self, time: f64) -> Status {
        // SAFETY: a live component of this library.
        checked(unsafe { (self.me().set_time)(self.component(), time) })
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        // SAFETY: `x` has `x.len()` elements.
        checked(unsafe { (self.me().set_continuous_states)(self.component(), x.as_ptr(), x.len()) })
    }

    fn vector(&mut self, function: GetRealVectorFn, count: usize) -> (Status, Vec<f64>) {
        let mut values = vec![f64::NAN; count];
        // SAFETY: `values` has `count` writable elements.
        let status = checked(unsafe { function(self.component(), values.as_mut_ptr(), count) });
        (status, values)
    }

    pub fn get_derivatives(&mut self, nx: usize) -> (Status, Vec<f64>) {
        let function = self.me().get_derivatives;
        self.vector(function, nx)
    }

    pub fn get_event_indicators(&mut self, ni: usize) -> (Status, Vec<f64>) {
        let function = self.me().get_event_indicators;
        self.vector(function, ni)
    }

    pub fn get_continuous_states(&mut self, nx: usize) -> (Status, Vec<f64>) {
        let function = self.me().get_continuous_states;
        self.vector(function, nx)
    }

    pub fn get_nominals(&mut self, nx: usize) -> (Status, Vec<f64>) {
        let function = self.me().get_nominals_of_continuous_states;
        self.vector(function, nx)
    }
}
