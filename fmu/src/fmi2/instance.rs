//! One FMU instance: the FMI 2.0 Co-Simulation and Model Exchange behaviour in safe Rust.
//!
//! [`super::capi`] turns C arguments into Rust values and calls these methods; each method
//! assumes its call is legal in the current state (checked before by [`Instance::admit`]).
//! Any `fmi2Error` moves the instance to the Error state, as the standard requires.

use std::any::TypeId;
use std::ffi::CString;
use std::path::PathBuf;

use modeldescription::ScalarType;

use super::ffi::fmi2Status;
use super::logging::{CallLog, Logger};
use super::model::{Diagnostics, FmuModel, ModelError, Severity};
use super::ode::{EventUpdate, ModelExchange};
use super::simulation::Simulation;
use super::snapshot;
use super::state::{is_legal_for, Call, Interface, State};
use super::variables::{Access, Setter, Variable};

/// Relative tolerance of time comparisons (communication point, stop time).
const TIME_TOLERANCE: f64 = 1e-9;
/// More sub-steps than this in one fmi2DoStep is refused rather than run for hours.
const MAX_SUBSTEPS_PER_STEP: f64 = 1e8;
/// A marker that lets the C layer reject pointers that are not (or no longer) an instance.
pub const INSTANCE_MAGIC: u64 = 0x464d_5532_494e_5354;

/// The first bytes of every instance and FMU state, laid out alike for every model: the C layer
/// reads only these before it trusts a pointer, so an instance or state of *another* FMU loaded
/// in the same process (a master mixing up handles) is refused without reading past its end.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// [`INSTANCE_MAGIC`] or the FMU-state magic; cleared when freed.
    pub magic: u64,
    /// The model type the object belongs to.
    pub model: TypeId,
}

impl Header {
    pub fn of<M: 'static>(magic: u64) -> Self {
        Self {
            magic,
            model: TypeId::of::<M>(),
        }
    }
}

/// `repr(C)` keeps [`Header`] first.
#[repr(C)]
pub struct Instance<M: FmuModel> {
    pub header: Header,
    guid: &'static str,
    pub logger: Logger,
    resource_folder: Option<PathBuf>,
    pub simulation: Simulation<M>,
    /// Allowed values of each Enumeration variable, by value reference.
    enumeration_values: Vec<(u32, Vec<i32>)>,
    /// Keeps the strings returned by fmi2GetString alive until the next call.
    returned_strings: Vec<CString>,
    /// In Initialization Mode, the model as `fmi2ExitInitializationMode` would leave it for the
    /// values set so far; a cache, not part of the FMU state.
    provisional: Provisional<M>,
}

/// FMI 2.0 lets a master read the initial unknowns (outputs, calculated parameters) in
/// Initialization Mode, computed from the knowns set so far (a strict master orders the coupled
/// FMUs' initialization by `<InitialUnknowns>` and reads them there). The initial state (the
/// chassis' static equilibrium) is computed on a copy of the model when a getter first needs it
/// after a change, and dropped by every change of the knowns.
enum Provisional<M> {
    /// Not computed for the current knowns.
    Stale,
    Computed(Box<M>),
    /// The current knowns cannot be initialized (the reason was logged once); getters answer the
    /// values before initialization until a setter changes them, and `fmi2ExitInitializationMode`
    /// will refuse them with the same reason.
    Failed,
}

/// Discards a provisional initialization's messages: `fmi2ExitInitializationMode` reports them.
struct Silent;

impl Diagnostics for Silent {
    fn report(&mut self, _severity: Severity, _message: &str) {}
}

/// A model with every declared start value applied through the variable table (the table is the
/// one source of start values; `M::new()` only provides everything else).
pub fn fresh_model<M: FmuModel>() -> M {
    let mut model = M::new();
    for variable in M::variables().iter() {
        match (&variable.decl.ty, &variable.access) {
            (ScalarType::Real(a), Access::Real(_, Some(set))) => {
                if let Some(start) = a.start {
                    set(&mut model, start);
                }
            }
            (ScalarType::Integer(a), Access::Integer(_, Some(set))) => {
                if let Some(start) = a.start {
                    set(&mut model, start);
                }
            }
            (ScalarType::Enumeration(a), Access::Integer(_, Some(set))) => {
                if let Some(start) = a.start {
                    set(&mut model, start);
                }
            }
            (ScalarType::Boolean(a), Access::Boolean(_, Some(set))) => {
                if let Some(start) = a.start {
                    set(&mut model, start);
                }
            }
            (ScalarType::String(a), Access::String(_, Some(set))) => {
                if let Some(start) = &a.start {
                    set(&mut model, start);
                }
            }
            _ => {}
        }
    }
    model.start_values_applied();
    model
}

fn describe<M>(variable: &Variable<M>) -> String {
    format!(
        "`{}` (value reference {})",
        variable.decl.name, variable.decl.value_reference
    )
}

fn type_name(ty: &ScalarType) -> &'static str {
    match ty {
        ScalarType::Real(_) => "Real",
        ScalarType::Integer(_) => "Integer",
        ScalarType::Boolean(_) => "Boolean",
        ScalarType::String(_) => "String",
        ScalarType::Enumeration(_) => "Enumeration",
    }
}

/// The unit of a Real variable, for messages.
fn unit_suffix(ty: &ScalarType) -> String {
    match ty {
        ScalarType::Real(a) => a
            .unit
            .as_deref()
            .map(|u| format!(" {u}"))
            .unwrap_or_default(),
        _ => String::new(),
    }
}

impl<M: FmuModel> Instance<M> {
    pub fn new(
        guid: &'static str,
        interface: Interface,
        logger: Logger,
        resource_folder: Option<PathBuf>,
    ) -> Self {
        let info = M::info();
        let enumeration_values = M::variables()
            .iter()
            .filter_map(|v| match &v.decl.ty {
                ScalarType::Enumeration(a) => {
                    let values = info
                        .enumeration_types
                        .iter()
                        .find(|t| t.name == a.declared_type)
                        .map(|t| t.items.iter().map(|i| i.value).collect())
                        .unwrap_or_default();
                    Some((v.decl.value_reference, values))
                }
                _ => None,
            })
            .collect();
        Self {
            header: Header::of::<M>(INSTANCE_MAGIC),
            guid,
            logger,
            resource_folder,
            simulation: Simulation::new(interface, fresh_model::<M>()),
            enumeration_values,
            returned_strings: Vec::new(),
            provisional: Provisional::Stale,
        }
    }

    pub fn state(&self) -> State {
        self.simulation.state
    }

    pub fn resource_folder(&self) -> Option<&PathBuf> {
        self.resource_folder.as_ref()
    }

    /// Log `message` as an error of `call` and enter the Error state (Fatal stays Fatal).
    pub fn fail(&mut self, call: Call, message: &str) -> fmi2Status {
        self.logger
            .log(fmi2Status::Error, &format!("{}: {message}", call.name()));
        if self.simulation.state != State::Fatal {
            self.simulation.state = State::Error;
        }
        fmi2Status::Error
    }

    /// Refuse `call` unless the legality table of the instance's interface allows it in the
    /// current state. A Model Exchange function of a model without an ODE form is refused as
    /// not provided, a function of the other interface as illegal for this instance.
    #[inline]
    pub fn admit(&mut self, call: Call) -> Result<(), fmi2Status> {
        if is_legal_for(self.simulation.interface, call, self.simulation.state) {
            Ok(())
        } else {
            Err(self.refuse(call))
        }
    }

    /// An illegal call: the message says why, and the instance enters the Error state.
    #[cold]
    #[inline(never)]
    fn refuse(&mut self, call: Call) -> fmi2Status {
        let state = self.simulation.state;
        let interface = self.simulation.interface;
        let other = call.interface().filter(|i| *i != interface);
        let message = if state == State::Fatal {
            "the instance is unusable after an internal error; only fmi2FreeInstance is allowed"
                .to_owned()
        } else if other == Some(Interface::ModelExchange) && M::model_exchange().is_none() {
            format!(
                "not provided by this FMU: {} offers Co-Simulation only ({}); there is no \
                 <ModelExchange> element in its modelDescription.xml",
                M::info().model_identifier,
                M::co_simulation_only_reason()
            )
        } else if let Some(other) = other {
            format!(
                "illegal call in state {}: a {} function, and this instance was instantiated \
                 for {}",
                state.name(),
                other.name(),
                interface.name()
            )
        } else {
            format!("illegal call in state {}", state.name())
        };
        // An illegal call is an error of the caller; the standard's table does not let it change
        // a Fatal or Error instance into anything else.
        self.fail(call, &message)
    }

    /// A caught panic: the instance can only be freed from now on.
    pub fn poison(&mut self, call: Call, reason: &str) {
        self.simulation.state = State::Fatal;
        self.logger.log(
            fmi2Status::Error,
            &format!(
                "{}: internal error ({reason}); this instance can only be freed now",
                call.name()
            ),
        );
    }

    fn variable(&self, vr: u32) -> Option<&'static Variable<M>> {
        M::variables().get(vr)
    }

    /// After a step: the outputs now, or when a getter first reads (issue 16) for a model
    /// whose `update_outputs` only computes outputs.
    fn outputs_after_step(&mut self) {
        if M::OUTPUTS_WHEN_READ {
            self.simulation.outputs_stale = true;
        } else {
            self.simulation.model.update_outputs();
            self.simulation.outputs_stale = false;
        }
    }

    #[inline]
    pub(super) fn refresh_outputs(&mut self) {
        if self.simulation.outputs_stale {
            self.simulation.model.update_outputs();
            self.simulation.outputs_stale = false;
        }
        self.refresh_provisional();
    }

    /// In Initialization Mode: the provisional initialized model the getters read.
    #[inline]
    fn refresh_provisional(&mut self) {
        if self.simulation.state == State::InitializationMode
            && matches!(self.provisional, Provisional::Stale)
        {
            self.compute_provisional();
        }
    }

    /// The provisional initialization itself (Initialization Mode only, once per change of the
    /// knowns): out of the getters' line.
    #[cold]
    #[inline(never)]
    fn compute_provisional(&mut self) {
        let mut model = self.simulation.model.clone();
        model.use_resources(self.resource_folder.as_deref());
        self.provisional = match model.initialize(&mut Silent) {
            Ok(()) => {
                model.update_outputs();
                Provisional::Computed(Box::new(model))
            }
            Err(ModelError::Invalid(reason) | ModelError::Discard(reason)) => {
                self.logger.notice(&format!(
                    "the initial unknowns cannot be computed from the values set so far \
                     ({reason}); until a setter changes them, getters answer the values before \
                     initialization"
                ));
                Provisional::Failed
            }
        };
    }

    /// The model getters read: in Initialization Mode the provisionally initialized copy.
    pub(super) fn readable_model(&self) -> &M {
        match (&self.provisional, self.simulation.state) {
            (Provisional::Computed(model), State::InitializationMode) => model,
            _ => &self.simulation.model,
        }
    }

    /// The knowns (parameters, inputs, the experiment, the whole state) may have changed.
    fn knowns_changed(&mut self) {
        self.provisional = Provisional::Stale;
    }

    // ----- common functions -------------------------------------------------------------------

    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> fmi2Status {
        if categories.is_empty() {
            self.logger.set_all(logging_on);
            return fmi2Status::OK;
        }
        for name in categories {
            if !self.logger.set_category(name, logging_on) {
                // Nothing is computed differently: the name switches nothing, and saying so is
                // enough (docs/fmi-shell.md, "Statuses").
                self.logger.notice(&format!(
                    "fmi2SetDebugLogging: unknown log category `{name}` is ignored (the \
                     categories are listed in modelDescription.xml)"
                ));
            }
        }
        fmi2Status::OK
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> fmi2Status {
        let call = Call::SetupExperiment;
        if !start_time.is_finite() {
            return self.fail(call, &format!("startTime = {start_time} is not finite"));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() {
                return self.fail(call, &format!("stopTime = {stop} is not finite"));
            }
            if stop < start_time {
                return self.fail(
                    call,
                    &format!("stopTime = {stop} s is before startTime = {start_time} s"),
                );
            }
        }
        if let Some(tolerance) = tolerance {
            if !(tolerance.is_finite() && tolerance > 0.0) {
                return self.fail(
                    call,
                    &format!("tolerance = {tolerance} is not a positive number"),
                );
            }
        }
        // Also without a tolerance: the last call defines the experiment (the standard allows
        // fmi2SetupExperiment until initialization). The model says in a notice what it does
        // with a tolerance; a warning would make strict masters, which always pass one, fail
        // the run (docs/fmi-shell.md, "Statuses"), so a model warns only where the user must
        // look, and then the call says so as every other call does.
        let mut log = CallLog::new(&self.logger, call.name());
        if self.simulation.interface == Interface::ModelExchange {
            // The model integrates nothing here: the tolerance is the importer's own
            // integrator's (FMI 2.0 section 3.2.1), and the model's own integration settings
            // (its Co-Simulation sub-steps) do not act. Said once, fmi2OK.
            if let Some(tolerance) = tolerance {
                log.notice(&format!(
                    "tolerance = {tolerance:e}: in Model Exchange the importer's integrator \
                     uses it; this instance only evaluates derivatives and event indicators, \
                     so its Co-Simulation integration settings do not act"
                ));
            }
        } else {
            self.simulation.model.use_tolerance(tolerance, &mut log);
        }
        let warnings = log.warnings;
        self.knowns_changed();
        self.simulation.time = start_time;
        self.simulation.last_successful_time = start_time;
        self.simulation.stop_time = stop_time;
        if warnings > 0 {
            fmi2Status::Warning
        } else {
            fmi2Status::OK
        }
    }

    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        self.simulation.state = State::InitializationMode;
        self.knowns_changed();
        fmi2Status::OK
    }

    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        // The model is initialized itself now (with its messages logged); the copy is dropped.
        self.knowns_changed();
        let mut log = CallLog::new(&self.logger, Call::ExitInitializationMode.name());
        self.simulation
            .model
            .use_resources(self.resource_folder.as_deref());
        let result = self.simulation.model.initialize(&mut log);
        let warnings = log.warnings;
        let result = result.and_then(|()| self.model_exchange_available());
        match result {
            Ok(()) => {
                self.simulation.model.update_outputs();
                self.simulation.outputs_stale = false;
                // FMI 2.0.4 sections 3.2.3 and 4.2.4: Model Exchange continues in Event Mode.
                self.simulation.state = match self.simulation.interface {
                    Interface::CoSimulation => State::StepComplete,
                    Interface::ModelExchange => State::EventMode,
                };
                if warnings > 0 {
                    fmi2Status::Warning
                } else {
                    fmi2Status::OK
                }
            }
            Err(ModelError::Invalid(message) | ModelError::Discard(message)) => {
                self.fail(Call::ExitInitializationMode, &message)
            }
        }
    }

    /// For a Model Exchange instance: whether the initialized model's parameters have an ODE form.
    fn model_exchange_available(&self) -> Result<(), ModelError> {
        if self.simulation.interface != Interface::ModelExchange {
            return Ok(());
        }
        match M::model_exchange() {
            Some(ode) => (ode.available)(&self.simulation.model).map_err(ModelError::Invalid),
            None => Err(ModelError::Invalid(
                "this model has no Model Exchange form".to_owned(),
            )),
        }
    }

    pub fn terminate(&mut self) -> fmi2Status {
        self.simulation.state = State::Terminated;
        fmi2Status::OK
    }

    pub fn reset(&mut self) -> fmi2Status {
        self.simulation = Simulation::new(self.simulation.interface, fresh_model::<M>());
        self.returned_strings.clear();
        self.knowns_changed();
        fmi2Status::OK
    }

    // ----- getters ----------------------------------------------------------------------------

    /// Read `values[i]` of `vrs[i]` with `read`, which answers `None` for a variable of another type.
    fn get_values<T>(
        &mut self,
        call: Call,
        wanted: &str,
        vrs: &[u32],
        values: &mut [T],
        read: impl Fn(&Access<M>, &M) -> Option<T>,
    ) -> fmi2Status {
        self.refresh_outputs();
        // One table lookup for the whole call (the table is a `OnceLock`), not one per value.
        let table = M::variables();
        let model = self.readable_model();
        for (vr, slot) in vrs.iter().zip(values.iter_mut()) {
            match table
                .get(*vr)
                .and_then(|variable| read(&variable.access, model))
            {
                Some(value) => *slot = value,
                None => return self.refuse_read(call, wanted, *vr),
            }
        }
        fmi2Status::OK
    }

    /// The Real values of `vrs` (issue 16: the per-value path is the table's `read_reals`, a
    /// load for a field output; the refusal is worded out of the loop).
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> fmi2Status {
        self.refresh_outputs();
        let table = M::variables();
        let model = self.readable_model();
        match table.read_reals(model, vrs, values) {
            Ok(()) => fmi2Status::OK,
            Err(vr) => self.refuse_read(Call::GetReal, "Real", vr),
        }
    }

    /// A getter's refusal of `vr`: no such variable, or one of another type than `wanted`.
    #[cold]
    #[inline(never)]
    fn refuse_read(&mut self, call: Call, wanted: &str, vr: u32) -> fmi2Status {
        let message = match self.variable(vr) {
            None => format!("unknown value reference {vr}"),
            Some(variable) => format!(
                "{} is a {} variable, not {wanted}",
                describe(variable),
                type_name(&variable.decl.ty)
            ),
        };
        self.fail(call, &message)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> fmi2Status {
        self.get_values(
            Call::GetInteger,
            "Integer or Enumeration",
            vrs,
            values,
            |access, model| match access {
                Access::Integer(get, _) => Some(get(model)),
                _ => None,
            },
        )
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> fmi2Status {
        self.get_values(
            Call::GetBoolean,
            "Boolean",
            vrs,
            values,
            |access, model| match access {
                Access::Boolean(get, _) => Some(get(model)),
                _ => None,
            },
        )
    }

    /// The returned pointers stay valid until the next fmi2GetString (or the instance is freed).
    pub fn get_string(
        &mut self,
        vrs: &[u32],
    ) -> Result<Vec<*const std::os::raw::c_char>, fmi2Status> {
        self.refresh_outputs();
        let mut strings = Vec::with_capacity(vrs.len());
        for vr in vrs {
            let Some(variable) = self.variable(*vr) else {
                return Err(self.fail(Call::GetString, &format!("unknown value reference {vr}")));
            };
            match &variable.access {
                Access::String(get, _) => {
                    let text = get(self.readable_model()).replace('\0', "\\0");
                    strings.push(CString::new(text).unwrap_or_default());
                }
                _ => {
                    let message = format!(
                        "{} is a {} variable, not String",
                        describe(variable),
                        type_name(&variable.decl.ty)
                    );
                    return Err(self.fail(Call::GetString, &message));
                }
            }
        }
        self.returned_strings = strings;
        Ok(self.returned_strings.iter().map(|s| s.as_ptr()).collect())
    }

    // ----- setters ----------------------------------------------------------------------------

    /// Check every `(vr, value)` first (existence, type, settable now, value valid); only if all
    /// pass, apply them all: a refused call changes nothing. `setter` answers `None` for a
    /// variable of another type, `Some(None)` for one of this type that has no setter.
    /// `quick` may let a value pass without `check` (it must only pass values `check` accepts,
    /// see `SetterChecks`); a value it does not pass goes through `check`, which words the
    /// refusal.
    #[allow(clippy::too_many_arguments)]
    fn set_values<T: Copy>(
        &mut self,
        call: Call,
        wanted: &str,
        vrs: &[u32],
        values: &[T],
        setter: impl Fn(&Access<M>) -> Option<Option<&Setter<M, T>>>,
        quick: impl Fn(&Variable<M>, T) -> bool,
        check: impl Fn(&Self, &Variable<M>, T) -> Result<(), String>,
    ) -> fmi2Status {
        let state = self.simulation.state;
        // One table lookup for the whole call (the table is a `OnceLock`), not two per value.
        let table = M::variables();
        for (vr, value) in vrs.iter().zip(values.iter()) {
            let Some(variable) = table.get(*vr) else {
                return self.fail(call, &format!("unknown value reference {vr}"));
            };
            let Some(set) = setter(&variable.access) else {
                let message = format!(
                    "{} is a {} variable, not {wanted}",
                    describe(variable),
                    type_name(&variable.decl.ty)
                );
                return self.fail(call, &message);
            };
            // `settable` is `may_set` of the declaration, and empty without a setter.
            if set.is_none() || !variable.checks.settable.contains(state) {
                let message = format!(
                    "{} (causality {:?}, variability {:?}) cannot be set in state {}",
                    describe(variable),
                    variable.decl.causality,
                    variable.decl.variability,
                    state.name()
                );
                return self.fail(call, &message);
            }
            if quick(variable, *value) {
                continue;
            }
            if let Err(reason) = check(self, variable, *value) {
                let message = format!("{}: {reason}", describe(variable));
                return self.fail(call, &message);
            }
        }
        for (vr, value) in vrs.iter().zip(values.iter()) {
            if let Some(Some(set)) = table.get(*vr).and_then(|v| setter(&v.access)) {
                set(&mut self.simulation.model, *value);
            }
        }
        if !vrs.is_empty() {
            self.simulation.outputs_stale = true;
            self.knowns_changed();
        }
        fmi2Status::OK
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        self.set_values(
            Call::SetReal,
            "Real",
            vrs,
            values,
            |access| match access {
                Access::Real(_, set) => Some(set.as_ref()),
                _ => None,
            },
            |variable, value| variable.checks.real_in_range(value),
            |_, variable, value| {
                if !value.is_finite() {
                    return Err(format!("{value} is not a finite number"));
                }
                if let ScalarType::Real(a) = &variable.decl.ty {
                    let below = a.min.is_some_and(|min| value < min);
                    let above = a.max.is_some_and(|max| value > max);
                    if below || above {
                        let unit = unit_suffix(&variable.decl.ty);
                        return Err(format!(
                            "{value}{unit} is outside its range [{}, {}]{unit}",
                            a.min.map_or("-inf".to_owned(), |v| v.to_string()),
                            a.max.map_or("+inf".to_owned(), |v| v.to_string()),
                        ));
                    }
                }
                Ok(())
            },
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        self.set_values(
            Call::SetInteger,
            "Integer or Enumeration",
            vrs,
            values,
            |access| match access {
                Access::Integer(_, set) => Some(set.as_ref()),
                _ => None,
            },
            |_, _| false,
            |this, variable, value| match &variable.decl.ty {
                ScalarType::Integer(a) => {
                    if a.min.is_some_and(|min| value < min) || a.max.is_some_and(|max| value > max)
                    {
                        return Err(format!(
                            "{value} is outside its range [{}, {}]",
                            a.min.map_or("-inf".to_owned(), |v| v.to_string()),
                            a.max.map_or("+inf".to_owned(), |v| v.to_string()),
                        ));
                    }
                    Ok(())
                }
                ScalarType::Enumeration(a) => {
                    let allowed = this
                        .enumeration_values
                        .iter()
                        .find(|(vr, _)| *vr == variable.decl.value_reference)
                        .map(|(_, values)| values.as_slice())
                        .unwrap_or(&[]);
                    if allowed.contains(&value) {
                        Ok(())
                    } else {
                        Err(format!(
                            "{value} is not an item of the enumeration {} (allowed: {allowed:?})",
                            a.declared_type
                        ))
                    }
                }
                _ => Ok(()),
            },
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> fmi2Status {
        self.set_values(
            Call::SetBoolean,
            "Boolean",
            vrs,
            values,
            |access| match access {
                Access::Boolean(_, set) => Some(set.as_ref()),
                _ => None,
            },
            |_, _| true,
            |_, _, _| Ok(()),
        )
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> fmi2Status {
        let call = Call::SetString;
        let state = self.simulation.state;
        for vr in vrs {
            let Some(variable) = self.variable(*vr) else {
                return self.fail(call, &format!("unknown value reference {vr}"));
            };
            let Access::String(_, set) = &variable.access else {
                let message = format!(
                    "{} is a {} variable, not String",
                    describe(variable),
                    type_name(&variable.decl.ty)
                );
                return self.fail(call, &message);
            };
            if set.is_none() || !variable.checks.settable.contains(state) {
                let message = format!(
                    "{} cannot be set in state {}",
                    describe(variable),
                    state.name()
                );
                return self.fail(call, &message);
            }
        }
        for (vr, value) in vrs.iter().zip(values.iter()) {
            if let Some(Variable {
                access: Access::String(_, Some(set)),
                ..
            }) = self.variable(*vr)
            {
                set(&mut self.simulation.model, value);
            }
        }
        if !vrs.is_empty() {
            self.simulation.outputs_stale = true;
            self.knowns_changed();
        }
        fmi2Status::OK
    }

    // ----- FMU state --------------------------------------------------------------------------

    pub fn snapshot(&self) -> Simulation<M> {
        self.simulation.clone()
    }

    /// Restore a saved state; one saved from an instance of the other interface is refused
    /// (its state-machine state belongs to the other table).
    pub fn restore(&mut self, call: Call, snapshot: &Simulation<M>) -> fmi2Status {
        if snapshot.interface != self.simulation.interface {
            let message = format!(
                "the FMU state was taken from a {} instance and this instance is {}",
                snapshot.interface.name(),
                self.simulation.interface.name()
            );
            return self.fail(call, &message);
        }
        self.simulation.clone_from(snapshot);
        self.knowns_changed();
        fmi2Status::OK
    }

    pub fn serialize(&self, snapshot: &Simulation<M>) -> Result<Vec<u8>, String> {
        snapshot::encode(self.guid, snapshot)
    }

    pub fn deserialize(&self, bytes: &[u8]) -> Result<Simulation<M>, String> {
        let mut simulation: Simulation<M> = snapshot::decode(self.guid, bytes)?;
        simulation
            .model
            .after_deserialize(self.resource_folder.as_deref())?;
        Ok(simulation)
    }

    // ----- stepping ---------------------------------------------------------------------------

    pub fn do_step(&mut self, current_point: f64, step: f64) -> fmi2Status {
        let call = Call::DoStep;
        let time = self.simulation.time;
        if !current_point.is_finite() {
            return self.fail(
                call,
                &format!("currentCommunicationPoint = {current_point} is not finite"),
            );
        }
        if !(step.is_finite() && step > 0.0) {
            return self.fail(
                call,
                &format!("communicationStepSize = {step} s must be a finite number greater than 0"),
            );
        }
        if (current_point - time).abs() > TIME_TOLERANCE * time.abs().max(1.0) {
            return self.fail(
                call,
                &format!(
                    "currentCommunicationPoint = {current_point} s is not the instance's time {time} s"
                ),
            );
        }
        let end = current_point + step;
        if let Some(stop) = self.simulation.stop_time {
            if end - stop > TIME_TOLERANCE * stop.abs().max(1.0) {
                return self.fail(
                    call,
                    &format!("the step would end at {end} s, past the stop time {stop} s"),
                );
            }
        }
        let max_substep = self.simulation.model.max_substep();
        let count = if step <= max_substep {
            // What the division below gives for these (a quotient ≤ 1 shrunk below 1, whose
            // ceiling is at most 1), without the division and the `ceil` call: one sub-step.
            1.0
        } else if max_substep.is_finite() && max_substep > 0.0 {
            // The small shrink keeps 7.5 ms / 2.5 ms at 3 sub-steps despite rounding.
            (step / max_substep * (1.0 - 1e-12)).ceil().max(1.0)
        } else {
            1.0
        };
        if count > MAX_SUBSTEPS_PER_STEP {
            return self.fail(
                call,
                &format!(
                    "a step of {step} s would need {count:e} sub-steps of at most {max_substep} s; \
                     use shorter communication steps"
                ),
            );
        }
        let count = count as u64;
        let substep = step / count as f64;
        let mut log = CallLog::new(&self.logger, call.name());
        let mut failure = None;
        for index in 0..count {
            let start = current_point + index as f64 * substep;
            match self.simulation.model.advance(start, substep, &mut log) {
                Ok(()) => self.simulation.last_successful_time = start + substep,
                Err(error) => {
                    failure = Some((start, error));
                    break;
                }
            }
        }
        let warnings = log.warnings;
        match failure {
            None => {
                self.simulation.time = end;
                self.simulation.last_successful_time = end;
                self.outputs_after_step();
                if warnings > 0 {
                    fmi2Status::Warning
                } else {
                    fmi2Status::OK
                }
            }
            Some((at, ModelError::Discard(reason))) => {
                self.simulation.last_successful_time = at;
                self.simulation.wants_termination = true;
                self.simulation.state = State::StepFailed;
                self.outputs_after_step();
                self.logger.log(
                    fmi2Status::Discard,
                    &format!(
                        "fmi2DoStep: step discarded at t = {at} s: {reason}; the state of t = {at} s \
                         is kept (fmi2LastSuccessfulTime)"
                    ),
                );
                fmi2Status::Discard
            }
            Some((at, ModelError::Invalid(reason))) => {
                self.simulation.last_successful_time = at;
                self.fail(call, &format!("at t = {at} s: {reason}"))
            }
        }
    }

    // ----- Model Exchange ---------------------------------------------------------------------

    /// The model's ODE form; every Model Exchange call is legal only on a Model Exchange
    /// instance, which fmi2Instantiate makes only for a model that has one.
    fn ode(&mut self, call: Call) -> Result<ModelExchange<M>, fmi2Status> {
        M::model_exchange().ok_or_else(|| self.fail(call, "this model has no Model Exchange form"))
    }

    /// Refuse a vector whose length is not the model's count of `what`.
    fn check_length(&mut self, call: Call, what: &str, given: usize, expected: usize) -> bool {
        if given == expected {
            return true;
        }
        let message = format!(
            "{what}: {given} values given, and this model has {expected} (see \
             modelDescription.xml)"
        );
        self.fail(call, &message);
        false
    }

    pub fn enter_event_mode(&mut self) -> fmi2Status {
        self.simulation.state = State::EventMode;
        fmi2Status::OK
    }

    pub fn enter_continuous_time_mode(&mut self) -> fmi2Status {
        self.simulation.state = State::ContinuousTimeMode;
        fmi2Status::OK
    }

    /// fmi2NewDiscreteStates: the model's event update at the present time.
    pub fn new_discrete_states(&mut self) -> Result<(EventUpdate, fmi2Status), fmi2Status> {
        let call = Call::NewDiscreteStates;
        let ode = self.ode(call)?;
        let time = self.simulation.time;
        let mut log = CallLog::new(&self.logger, call.name());
        let result = (ode.event_update)(&mut self.simulation.model, time, &mut log);
        let warnings = log.warnings;
        self.simulation.outputs_stale = true;
        match result {
            Ok(update) if warnings > 0 => Ok((update, fmi2Status::Warning)),
            Ok(update) => Ok((update, fmi2Status::OK)),
            Err(ModelError::Invalid(reason) | ModelError::Discard(reason)) => {
                Err(self.fail(call, &format!("at t = {time} s: {reason}")))
            }
        }
    }

    /// fmi2CompletedIntegratorStep: the model samples the accepted step, if it wants to.
    pub fn completed_integrator_step(&mut self) -> fmi2Status {
        let ode = match self.ode(Call::CompletedIntegratorStep) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if ode.completed_step_needed {
            (ode.completed_step)(&mut self.simulation.model, self.simulation.time);
            self.simulation.outputs_stale = true;
        }
        fmi2Status::OK
    }

    pub fn set_time(&mut self, time: f64) -> fmi2Status {
        let call = Call::SetTime;
        let ode = match self.ode(call) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if !time.is_finite() {
            return self.fail(call, &format!("time = {time} is not finite"));
        }
        self.simulation.time = time;
        (ode.set_time)(&mut self.simulation.model, time);
        self.simulation.outputs_stale = true;
        fmi2Status::OK
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> fmi2Status {
        let call = Call::SetContinuousStates;
        let ode = match self.ode(call) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if !self.check_length(call, "nx", x.len(), ode.states.len()) {
            return fmi2Status::Error;
        }
        if let Some((state, value)) = ode
            .states
            .iter()
            .zip(x)
            .find(|(_, value)| !value.is_finite())
        {
            let message = format!("x for `{}` = {value} is not finite", state.name);
            return self.fail(call, &message);
        }
        (ode.set_states)(&mut self.simulation.model, x);
        self.simulation.outputs_stale = true;
        fmi2Status::OK
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> fmi2Status {
        let call = Call::GetContinuousStates;
        let ode = match self.ode(call) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if !self.check_length(call, "nx", x.len(), ode.states.len()) {
            return fmi2Status::Error;
        }
        self.refresh_outputs();
        (ode.get_states)(self.readable_model(), x);
        fmi2Status::OK
    }

    pub fn get_nominals(&mut self, nominals: &mut [f64]) -> fmi2Status {
        let call = Call::GetNominalsOfContinuousStates;
        let ode = match self.ode(call) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if !self.check_length(call, "nx", nominals.len(), ode.states.len()) {
            return fmi2Status::Error;
        }
        for (slot, state) in nominals.iter_mut().zip(ode.states) {
            *slot = state.nominal;
        }
        fmi2Status::OK
    }

    /// fmi2GetDerivatives and fmi2GetEventIndicators: `read` is the model's function.
    fn read_vector(
        &mut self,
        call: Call,
        what: &str,
        out: &mut [f64],
        expected: impl Fn(&ModelExchange<M>) -> usize,
        read: impl Fn(&ModelExchange<M>) -> fn(&M, &mut [f64]) -> Result<(), ModelError>,
    ) -> fmi2Status {
        let ode = match self.ode(call) {
            Ok(ode) => ode,
            Err(status) => return status,
        };
        if !self.check_length(call, what, out.len(), expected(&ode)) {
            return fmi2Status::Error;
        }
        // The model's ODE reads its states and inputs, not its outputs: a trial state of the
        // importer's integrator costs no output evaluation.
        self.refresh_provisional();
        let answer = read(&ode)(self.readable_model(), out);
        self.model_answer(call, answer)
    }

    /// The status of a model function evaluated for the importer (derivatives, indicators,
    /// partial derivatives): `Invalid` is fmi2Error, `Discard` fmi2Discard.
    pub(super) fn model_answer(
        &mut self,
        call: Call,
        answer: Result<(), ModelError>,
    ) -> fmi2Status {
        let time = self.simulation.time;
        match answer {
            Ok(()) => fmi2Status::OK,
            Err(ModelError::Invalid(reason)) => {
                self.fail(call, &format!("at t = {time} s: {reason}"))
            }
            Err(ModelError::Discard(reason)) => {
                // FMI 2.0.4 section 3.2.2: fmi2Discard tells the integrator to reduce its step
                // (the trial state lies outside the model's domain).
                self.logger.log(
                    fmi2Status::Discard,
                    &format!("{}: at t = {time} s: {reason}", call.name()),
                );
                fmi2Status::Discard
            }
        }
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> fmi2Status {
        self.read_vector(
            Call::GetDerivatives,
            "nx",
            dx,
            |ode| ode.states.len(),
            |ode| ode.derivatives,
        )
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> fmi2Status {
        self.read_vector(
            Call::GetEventIndicators,
            "ni",
            z,
            |ode| ode.event_indicators,
            |ode| ode.indicators,
        )
    }
}
