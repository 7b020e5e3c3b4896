//! Random sequences of FMI calls against the shell, checked against a model of what the answers
//! must be (issue 5), on Co-Simulation and Model Exchange instances (issue 15). The bytes of the input choose each call and its arguments; the same driver
//! serves the coverage-guided fuzzer (`fuzz/`) and the bounded property test
//! (`tests/tests/robust_proptest.rs`).
//!
//! The calls go straight to `fmu::fmi2::capi::*::<M>` (no dlopen), with pointers that are valid
//! or NULL — never dangling, which the standard forbids the importer. After every call:
//! * no panic escaped (a panic here fails the run);
//! * the status is one that function may answer (never fmi2Pending or fmi2Fatal);
//! * a call the shell's legality table forbids in the tracked state answers fmi2Error (the
//!   Co-Simulation table or the Model Exchange one, by the instance's `fmuType`);
//! * arguments known to be invalid (non-finite values, times that do not match, stop time before
//!   start time, unknown value references, NULL arrays, too small buffers, corrupted bytes,
//!   functions not provided) answer fmi2Error; valid reads and state operations succeed;
//! * every fmi2Error of an instance with a logger comes with an error message that names the
//!   function, and every message was sent with the format "%s";
//! * every value read with fmi2GetReal is finite, and so are the states, derivatives, event
//!   indicators and nominals (positive) read by the Model Exchange getters;
//! * the event iteration ends: fmi2NewDiscreteStates says `newDiscreteStatesNeeded = false` within
//!   [`EVENT_ROUNDS`] calls at one instant, and a next event time is not in the past.
//!
//! At the end every FMU state and instance is freed, so a leak checker sees only the shell's leaks.

use std::collections::HashMap;
use std::ffi::{c_char, CString};
use std::ptr::{null, null_mut};
use std::sync::{Arc, Mutex, OnceLock};

use fmu::fmi2::capi;
use fmu::fmi2::ffi::*;
use fmu::fmi2::state::{is_legal_for, Call, Interface, State};
use fmu::fmi2::FmuModel;
use fmu::modeldescription::ScalarType;

use crate::logger::{self, LogBuffer};

mod model_exchange;
use model_exchange::{after_initialization, Vector};

/// Relative time tolerance of the shell (docs/fmi-shell.md), doubled so that the oracle only
/// asserts refusals that are clearly outside it.
const TIME_MARGIN: f64 = 2e-9;

/// The most fmi2NewDiscreteStates calls one event iteration may need.
const EVENT_ROUNDS: usize = 16;

/// Interesting Real values; the last selector reads eight raw bytes instead.
const REALS: [f64; 30] = [
    0.0,
    -0.0,
    1e-3,
    5e-3,
    0.01,
    0.05,
    0.1,
    0.25,
    0.38,
    0.5,
    1.0,
    2.0,
    10.0,
    -1.0,
    -0.01,
    -1e3,
    1e3,
    1e9,
    1e300,
    -1e300,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    1e-6,
    1e-4,
    100.0,
];

/// Bounds that keep one run fast: how many calls, and how much simulated work one step may ask for.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub max_calls: usize,
    /// Finite step sizes above this (but below 1e9, which is refused at once) are cut to it.
    pub longest_step: f64,
    /// Values of `solver.maxStep` below this are raised to it (a tiny one makes steps slow, not
    /// wrong).
    pub shortest_solver_step: f64,
}

impl Limits {
    /// For the fuzzer (optimized build): at most ~1e4 sub-steps per call.
    pub const FUZZ: Limits = Limits {
        max_calls: 256,
        longest_step: 1.0,
        shortest_solver_step: 1e-4,
    };
    /// For the property test (debug build).
    pub const PROPTEST: Limits = Limits {
        max_calls: 64,
        longest_step: 0.5,
        shortest_solver_step: 1e-3,
    };
}

/// The GUID of `M`'s model description, computed once per model and kept for the process.
/// The array a getter writes into, or NULL when the fuzz input asks for a NULL array.
fn out_ptr<T>(values: &mut [T], null_values: bool) -> *mut T {
    if null_values {
        null_mut()
    } else {
        values.as_mut_ptr()
    }
}

/// The array a setter reads, or NULL when the fuzz input asks for a NULL array.
fn in_ptr<T>(values: &[T], null_values: bool) -> *const T {
    if null_values {
        null()
    } else {
        values.as_ptr()
    }
}

fn guid<M: FmuModel>() -> &'static str {
    static GUIDS: OnceLock<Mutex<HashMap<std::any::TypeId, &'static str>>> = OnceLock::new();
    let mut guids = GUIDS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    guids.entry(std::any::TypeId::of::<M>()).or_insert_with(|| {
        let guid = fmu::fmi2::description::guid::<M>().unwrap_or_else(|e| panic!("GUID: {e}"));
        Box::leak(guid.into_boxed_str())
    })
}

/// Replace the panic hook (once) by one that stays silent for the probe's deliberate panics,
/// which the shell catches, and reports every other panic as the default hook does. (libFuzzer's
/// hook aborts on every panic, caught or not; an uncaught one still aborts the fuzzer, through the
/// `catch_unwind` around each input.)
pub fn quiet_deliberate_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let text = info
                .payload()
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| info.payload().downcast_ref::<&str>().copied())
                .unwrap_or("");
            if !text.starts_with("probe told to panic") {
                default(info);
            }
        }));
    });
}

/// `ROBUST_TRACE=1` prints every checked call (to triage a fuzzer finding).
fn trace() -> bool {
    static TRACE: OnceLock<bool> = OnceLock::new();
    *TRACE.get_or_init(|| std::env::var_os("ROBUST_TRACE").is_some())
}

/// The input bytes, read front to back; zeros once exhausted.
struct Bytes<'a> {
    data: &'a [u8],
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((first, rest)) => {
                self.data = rest;
                *first
            }
            None => 0,
        }
    }

    fn flag(&mut self) -> bool {
        self.u8() & 1 == 1
    }

    fn below(&mut self, count: usize) -> usize {
        usize::from(self.u8()) % count.max(1)
    }

    fn raw_u64(&mut self) -> u64 {
        (0..8).fold(0u64, |acc, _| (acc << 8) | u64::from(self.u8()))
    }

    fn real(&mut self) -> f64 {
        let selector = self.below(REALS.len() + 1);
        REALS
            .get(selector)
            .copied()
            .unwrap_or_else(|| f64::from_bits(self.raw_u64()))
    }

    fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
}

/// What the oracle knows of an instance (or of a saved FMU state).
#[derive(Debug, Clone, Copy)]
struct Shadow {
    /// The `fmuType` it was instantiated with: which legality table applies.
    interface: Interface,
    state: State,
    time: f64,
    stop: Option<f64>,
    /// `state` is Error, but it may be Fatal: an instance without a logger cannot say whether
    /// its error was a caught panic.
    maybe_fatal: bool,
}

impl Shadow {
    fn new(interface: Interface) -> Self {
        Self {
            interface,
            state: State::Instantiated,
            time: 0.0,
            stop: None,
            maybe_fatal: false,
        }
    }
}

struct Slot {
    component: fmi2Component,
    log: Arc<LogBuffer>,
    _callbacks: Box<fmi2CallbackFunctions>,
    shadow: Shadow,
    /// Without a logger the shell cannot say why it refused.
    has_logger: bool,
}

/// The kinds of value a variable holds, by value reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

/// What the oracle noted about an instance just before a call.
#[derive(Debug, Clone, Copy)]
struct Before {
    shadow: Shadow,
    /// Messages logged so far.
    logged: usize,
}

/// One run of the driver over one model type.
pub struct Driver<M: FmuModel> {
    slots: [Option<Slot>; 2],
    states: Vec<(fmi2FMUstate, Shadow)>,
    serialized: Vec<(Vec<u8>, Shadow)>,
    kinds: Vec<(Kind, String)>,
    calls: usize,
    limits: Limits,
    _model: std::marker::PhantomData<M>,
}

/// Callbacks in the shell's own C types, logging into `log`. The importer crate's logger is
/// declared with a sixth `char*` parameter instead of `...`: on x86-64 System V a variadic call
/// passes its first six integer/pointer arguments exactly like a non-variadic one (see
/// `logger::collect_message`), and the shell always calls it with the format "%s".
fn shell_callbacks(log: &Arc<LogBuffer>, with_logger: bool) -> Box<fmi2CallbackFunctions> {
    let mut ours = logger::callbacks(log);
    if !with_logger {
        ours.logger = None;
    }
    // SAFETY: both are `repr(C)` structs of five pointer-sized fields in the same order, the
    // function pointers differ only in the variadic tail discussed above.
    Box::new(unsafe {
        std::mem::transmute::<crate::fmi2::CallbackFunctions, fmi2CallbackFunctions>(ours)
    })
}

/// The statuses each function may answer at all.
fn may_answer(call: Call, status: fmi2Status) -> bool {
    use fmi2Status::*;
    match status {
        OK | Error => true,
        // Only a model's Severity::Warning (a result that may be wrong) answers fmi2Warning,
        // from the two calls that run the model; everything handled as designed (an unused
        // tolerance, an unknown log category, stroke stops) is a notice answered fmi2OK
        // (docs/fmi-shell.md, "Statuses"), which strict masters require.
        Warning => matches!(
            call,
            Call::ExitInitializationMode | Call::DoStep | Call::NewDiscreteStates
        ),
        // Model Exchange: a trial state outside the model's domain (FMI 2.0.4 section 3.2.2).
        Discard => matches!(
            call,
            Call::DoStep
                | Call::GetDerivatives
                | Call::GetEventIndicators
                | Call::GetStatus
                | Call::GetRealStatus
                | Call::GetIntegerStatus
                | Call::GetBooleanStatus
                | Call::GetStringStatus
        ),
        Fatal | Pending => false,
    }
}

impl<M: FmuModel> Driver<M> {
    pub fn new(limits: Limits) -> Self {
        let kinds = M::variables()
            .iter()
            .map(|v| {
                let kind = match v.decl.ty {
                    ScalarType::Real(_) => Kind::Real,
                    ScalarType::Integer(_) | ScalarType::Enumeration(_) => Kind::Integer,
                    ScalarType::Boolean(_) => Kind::Boolean,
                    ScalarType::String(_) => Kind::String,
                };
                (kind, v.decl.name.clone())
            })
            .collect();
        Self {
            slots: [None, None],
            states: Vec::new(),
            serialized: Vec::new(),
            kinds,
            calls: 0,
            limits,
            _model: std::marker::PhantomData,
        }
    }

    /// Interpret `data` as calls, checking each; then free everything. Panics on the first
    /// violation. Returns the number of calls made.
    pub fn run(data: &[u8], limits: Limits) -> usize {
        let mut driver = Self::new(limits);
        let mut bytes = Bytes { data };
        while !bytes.is_empty() && driver.calls < limits.max_calls {
            driver.step(&mut bytes);
        }
        driver.clean_up();
        driver.calls
    }

    fn kind(&self, vr: u32) -> Option<Kind> {
        self.kinds.get(vr as usize).map(|(k, _)| *k)
    }

    fn name(&self, vr: u32) -> &str {
        self.kinds
            .get(vr as usize)
            .map(|(_, n)| n.as_str())
            .unwrap_or("?")
    }

    /// A value reference: mostly a declared one, sometimes just past the table or far away.
    fn vr(&self, bytes: &mut Bytes) -> u32 {
        let b = bytes.u8();
        let count = self.kinds.len() as u32;
        match b {
            0..=249 => u32::from(b) % (count + 2),
            _ => u32::MAX - u32::from(b - 250),
        }
    }

    fn live(&self) -> Vec<usize> {
        (0..self.slots.len())
            .filter(|i| self.slots[*i].is_some())
            .collect()
    }

    /// Check a call's answer and update the shadow of slot `index`. `must_fail`: the oracle knows
    /// the arguments are invalid. `must_succeed`: the oracle knows a legal call must succeed.
    fn check(
        &mut self,
        index: usize,
        call: Call,
        noted: Before,
        status: fmi2Status,
        must_fail: bool,
        must_succeed: bool,
    ) -> bool {
        self.calls += 1;
        let Before {
            shadow: before,
            logged: logged_before,
        } = noted;
        let legal = is_legal_for(before.interface, call, before.state);
        let what = format!("{} in {:?} answered {status:?}", call.name(), before.state);
        if trace() {
            eprintln!("[{index}] {what} (must fail {must_fail}, must succeed {must_succeed})");
        }
        assert!(
            may_answer(call, status),
            "{what}: not a status this function may answer"
        );
        if !legal || must_fail {
            assert_eq!(
                status,
                fmi2Status::Error,
                "{what}: must be refused (legal: {legal})"
            );
        }
        if legal && must_succeed && !must_fail && !before.maybe_fatal {
            assert_ne!(status, fmi2Status::Error, "{what}: must succeed");
        }
        let Some(slot) = self.slots.get_mut(index).and_then(Option::as_mut) else {
            return status != fmi2Status::Error;
        };
        let messages = slot.log.messages();
        assert!(
            messages.iter().all(|m| m.format == "%s"),
            "{what}: a message without \"%s\""
        );
        if status == fmi2Status::Error {
            let new = messages.get(logged_before..).unwrap_or(&[]);
            let error = new
                .iter()
                .find(|m| m.status >= fmi2Status::Error as i32 && m.text.starts_with(call.name()));
            assert!(
                error.is_some() || !slot.has_logger,
                "{what}: no error message naming the call in {new:?}"
            );
            // Without a logger a caught panic cannot be told from other errors; the Fatal state
            // is then only known from the refusals that follow (Error accepts more calls).
            let panicked = error.is_some_and(|m| m.text.contains("internal error"));
            slot.shadow.state = if before.state == State::Fatal || panicked {
                State::Fatal
            } else {
                State::Error
            };
            slot.shadow.maybe_fatal =
                slot.shadow.state == State::Error && (before.maybe_fatal || !slot.has_logger);
        }
        // Keep the log small.
        if messages.len() > 64 {
            slot.log.clear();
        }
        status != fmi2Status::Error
    }

    fn logged(&self, index: usize) -> usize {
        self.slots[index]
            .as_ref()
            .map_or(0, |s| s.log.messages().len())
    }

    /// What the oracle notes before a call on instance `index`.
    fn note(&self, index: usize) -> Before {
        Before {
            shadow: self.shadow(index),
            logged: self.logged(index),
        }
    }

    fn shadow(&self, index: usize) -> Shadow {
        self.slots[index]
            .as_ref()
            .map_or(Shadow::new(Interface::CoSimulation), |s| s.shadow)
    }

    /// After a call that succeeded (so the instance was not Fatal).
    fn set_shadow(&mut self, index: usize, shadow: Shadow) {
        if let Some(slot) = self.slots[index].as_mut() {
            slot.shadow = Shadow {
                maybe_fatal: false,
                ..shadow
            };
        }
    }

    /// Make one call without arguments (`invoke`, on the instance's component), check its answer
    /// and, if it was accepted, move the shadow to `next(before)`.
    fn transition(
        &mut self,
        index: usize,
        call: Call,
        must_succeed: bool,
        invoke: impl FnOnce(fmi2Component) -> fmi2Status,
        next: impl FnOnce(Shadow) -> Shadow,
    ) {
        let noted = self.note(index);
        let before = noted.shadow;
        let status = invoke(self.component(index));
        if self.check(index, call, noted, status, false, must_succeed) {
            self.set_shadow(index, next(before));
        }
    }

    fn component(&self, index: usize) -> fmi2Component {
        self.slots[index]
            .as_ref()
            .map_or(null_mut(), |s| s.component)
    }

    fn step(&mut self, bytes: &mut Bytes) {
        // A third of the calls are the next ordinary one (see `progress`), so that random inputs
        // get past initialization; the rest is any function with any arguments.
        let byte = bytes.u8();
        let op = if byte >= 170 {
            21
        } else {
            usize::from(byte) % 36
        };
        if op == 0 {
            return self.instantiate(bytes);
        }
        if op == 25 {
            return self.null_instance(bytes);
        }
        let live = self.live();
        if live.is_empty() {
            return self.instantiate(bytes);
        }
        let index = live[bytes.below(live.len())];
        let c = self.component(index);
        let noted = self.note(index);
        let before = noted.shadow;
        // SAFETY (every call below): `c` is a live instance of this driver; every other pointer
        // is NULL or valid for the counts passed.
        match op {
            1 => {
                unsafe { capi::free_instance::<M>(c) };
                self.calls += 1;
                self.slots[index] = None;
            }
            2 => {
                let tolerance = bytes.flag().then(|| bytes.real());
                let start = if bytes.flag() { bytes.real() } else { 0.0 };
                let stop = bytes.flag().then(|| bytes.real());
                let invalid = !start.is_finite()
                    || stop.is_some_and(|s| !s.is_finite() || s < start)
                    || tolerance.is_some_and(|t| !(t.is_finite() && t > 0.0));
                let status = unsafe {
                    capi::setup_experiment::<M>(
                        c,
                        i32::from(tolerance.is_some()),
                        tolerance.unwrap_or(0.0),
                        start,
                        i32::from(stop.is_some()),
                        stop.unwrap_or(0.0),
                    )
                };
                if self.check(
                    index,
                    Call::SetupExperiment,
                    noted,
                    status,
                    invalid,
                    !invalid,
                ) {
                    self.set_shadow(
                        index,
                        Shadow {
                            time: start,
                            stop,
                            ..before
                        },
                    );
                }
            }
            3 => {
                self.transition(
                    index,
                    Call::EnterInitializationMode,
                    true,
                    |c| unsafe { capi::enter_initialization_mode::<M>(c) },
                    |before| Shadow {
                        state: State::InitializationMode,
                        ..before
                    },
                );
            }
            4 => {
                self.transition(
                    index,
                    Call::ExitInitializationMode,
                    false,
                    |c| unsafe { capi::exit_initialization_mode::<M>(c) },
                    |before| Shadow {
                        state: after_initialization(before.interface),
                        ..before
                    },
                );
            }
            5 => {
                self.transition(
                    index,
                    Call::Terminate,
                    true,
                    |c| unsafe { capi::terminate::<M>(c) },
                    |before| Shadow {
                        state: State::Terminated,
                        ..before
                    },
                );
            }
            6 => {
                self.transition(
                    index,
                    Call::Reset,
                    true,
                    |c| unsafe { capi::reset::<M>(c) },
                    |before| Shadow::new(before.interface),
                );
            }
            7 | 8 => self.do_step(index, bytes),
            9 => self.get_values(index, bytes),
            10 | 11 => self.set_values(index, bytes),
            12 => self.get_state(index, bytes),
            13 => self.set_state(index, bytes),
            14 => self.free_state(index, bytes),
            15 => self.serialize(index, bytes),
            16 => self.deserialize(index, bytes),
            17 => self.debug_logging(index, bytes),
            18 => self.status_getter(index, bytes),
            19 => self.not_provided(index, bytes),
            20 => self.do_step(index, bytes),
            26 => self.enter_event_mode(index),
            27 => {
                let null_info = bytes.u8() == 9;
                self.new_discrete_states(index, null_info);
            }
            28 => self.enter_continuous_time_mode(index),
            29 => {
                let null_pointer = bytes.below(8);
                // A step event asking for Event Mode is the importer's to follow (the ordinary
                // progress does); a random sequence may ignore it.
                self.completed_integrator_step(index, null_pointer);
            }
            30 => {
                let time = match bytes.below(4) {
                    0 => bytes.real(),
                    k => before.time + [1e-3, 0.01, 0.1][k - 1],
                };
                self.set_time(index, time);
            }
            31 => self.set_continuous_states(index, bytes),
            32..=35 => {
                let vector = [
                    Vector::Derivatives,
                    Vector::EventIndicators,
                    Vector::States,
                    Vector::Nominals,
                ][op - 32];
                let length = self.length_choice(vector, bytes);
                let null_values = bytes.u8() == 11;
                self.read_vector(index, vector, length, null_values);
            }
            _ => self.progress(index, bytes),
        }
    }

    /// The next ordinary call for the instance's state (so that random inputs get deep):
    /// enter and exit initialization, step, or reset out of a final state.
    fn progress(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let before = noted.shadow;
        let c = self.component(index);
        // SAFETY (every call below): a live instance of this driver.
        match before.state {
            State::Instantiated => {
                self.transition(
                    index,
                    Call::EnterInitializationMode,
                    true,
                    |c| unsafe { capi::enter_initialization_mode::<M>(c) },
                    |before| Shadow {
                        state: State::InitializationMode,
                        ..before
                    },
                );
            }
            State::InitializationMode => {
                self.transition(
                    index,
                    Call::ExitInitializationMode,
                    false,
                    |c| unsafe { capi::exit_initialization_mode::<M>(c) },
                    |before| Shadow {
                        state: after_initialization(before.interface),
                        ..before
                    },
                );
            }
            State::EventMode => self.event_iteration(index),
            State::ContinuousTimeMode => {
                let step = [1e-3_f64, 0.01, 0.1][bytes.below(3)].min(self.limits.longest_step);
                self.integrator_step(index, step);
            }
            State::StepComplete => {
                let step =
                    [1e-3_f64, 0.01, 0.1, 0.25][bytes.below(4)].min(self.limits.longest_step);
                // The shell's documented margin (docs/fmi-shell.md, "Time checks"), as in
                // `do_step`: a step may end past the stop time by a relative TIME_MARGIN.
                let past_stop = before.stop.is_some_and(|stop| {
                    before.time + step - stop > TIME_MARGIN * stop.abs().max(1.0)
                });
                let status = unsafe { capi::do_step::<M>(c, before.time, step, 0) };
                if self.check(index, Call::DoStep, noted, status, past_stop, false) {
                    let (state, time) = if status == fmi2Status::Discard {
                        (State::StepFailed, before.time)
                    } else {
                        (State::StepComplete, before.time + step)
                    };
                    self.set_shadow(
                        index,
                        Shadow {
                            state,
                            time,
                            ..before
                        },
                    );
                }
            }
            _ => {
                self.transition(
                    index,
                    Call::Reset,
                    true,
                    |c| unsafe { capi::reset::<M>(c) },
                    |before| Shadow::new(before.interface),
                );
            }
        }
    }

    fn instantiate(&mut self, bytes: &mut Bytes) {
        let index = bytes.below(self.slots.len());
        if let Some(old) = self.slots[index].take() {
            // SAFETY: a live instance of this driver.
            unsafe { capi::free_instance::<M>(old.component) };
        }
        let names: [&[u8]; 5] = [
            b"fuzz",
            b"%s%n%x%p",
            b"",
            b"\xc3\x28",
            b"a name with spaces",
        ];
        // Mostly ordinary arguments (so that there is an instance to call), else any variant.
        let ordinary = bytes.u8() < 192;
        let mut choose = |count: usize| if ordinary { 0 } else { bytes.below(count) };
        let name_choice = choose(names.len() + 1);
        let guid_choice = choose(4);
        let type_choice = choose(4);
        let callback_choice = choose(4);
        let resource_choice = choose(4);
        // An ordinary instance is a Model Exchange one half of the time where the model has
        // that interface (types 0 and 1 are Co-Simulation, 2 Model Exchange, 3 invalid).
        let type_choice = if ordinary && M::model_exchange().is_some() && bytes.flag() {
            2
        } else {
            type_choice
        };
        let logging_on = bytes.flag();
        let name = names
            .get(name_choice)
            .map(|n| CString::new(n.to_vec()).unwrap_or_default());
        let right = guid::<M>();
        let guid = match guid_choice {
            0 | 1 => Some(CString::new(right).unwrap_or_default()),
            2 => Some(CString::new(format!("{right}x")).unwrap_or_default()),
            _ => None,
        };
        let fmu_type = [
            FMI2_CO_SIMULATION,
            FMI2_CO_SIMULATION,
            FMI2_MODEL_EXCHANGE,
            77,
        ][type_choice];
        let resource = match resource_choice {
            0 => None,
            1 => Some(c"file:///tmp/fmu%20resources/".to_owned()),
            2 => Some(c"http://example.com/%zz".to_owned()),
            _ => Some(c"file:".to_owned()),
        };
        let log = LogBuffer::new();
        let callbacks = shell_callbacks(&log, callback_choice != 3);
        let as_ptr = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        let functions: *const fmi2CallbackFunctions = if callback_choice == 2 {
            null()
        } else {
            &*callbacks
        };
        // SAFETY: NULL or valid C strings; callbacks that live as long as the instance.
        let component = unsafe {
            capi::instantiate::<M>(
                right,
                as_ptr(&name),
                fmu_type,
                as_ptr(&guid),
                as_ptr(&resource),
                functions,
                0,
                i32::from(logging_on),
            )
        };
        self.calls += 1;
        let valid_name = name_choice < 2 || name_choice == 4;
        // fmi2ModelExchange is valid for a model with an ODE form (issue 15).
        let valid_type = type_choice < 2 || (type_choice == 2 && M::model_exchange().is_some());
        let valid = valid_name && guid_choice < 2 && valid_type && callback_choice != 2;
        let what = format!("fmi2Instantiate: name {name_choice} guid {guid_choice} type {type_choice} callbacks {callback_choice}");
        if callback_choice == 3 {
            // A NULL logger: refusing or accepting are both reasonable (the standard does not
            // say); an accepted instance simply can never log.
            assert!(valid || component.is_null(), "{what}: accepted");
        } else {
            assert_eq!(!component.is_null(), valid, "{what}");
        }
        if !component.is_null() {
            let has_logger = callback_choice != 3;
            let interface = if type_choice == 2 {
                Interface::ModelExchange
            } else {
                Interface::CoSimulation
            };
            self.slots[index] = Some(Slot {
                component,
                log,
                _callbacks: callbacks,
                shadow: Shadow::new(interface),
                has_logger,
            });
        } else if callback_choice < 2 {
            let messages = log.messages();
            assert!(
                messages
                    .iter()
                    .any(|m| m.status >= fmi2Status::Error as i32),
                "a refused fmi2Instantiate said nothing"
            );
        }
    }

    fn null_instance(&mut self, bytes: &mut Bytes) {
        let mut real = 0.0;
        let vr = 0u32;
        // SAFETY: a NULL instance with valid other arguments.
        let status = unsafe {
            match bytes.below(8) {
                0 => capi::do_step::<M>(null_mut(), 0.0, 0.01, 0),
                1 => capi::get_real::<M>(null_mut(), &vr, 1, &mut real),
                2 => capi::reset::<M>(null_mut()),
                3 => capi::get_real_status::<M>(null_mut(), FMI2_LAST_SUCCESSFUL_TIME, &mut real),
                4 => capi::set_time::<M>(null_mut(), 0.0),
                5 => capi::get_derivatives::<M>(null_mut(), &mut real, 1),
                6 => capi::enter_continuous_time_mode::<M>(null_mut()),
                _ => {
                    capi::free_instance::<M>(null_mut());
                    fmi2Status::Error
                }
            }
        };
        self.calls += 1;
        assert_eq!(status, fmi2Status::Error, "a NULL instance was accepted");
    }

    fn do_step(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let before = noted.shadow;
        let time = if bytes.u8() < 230 {
            before.time
        } else {
            bytes.real()
        };
        let mut step = bytes.real();
        // Keep each run fast (see `Limits`); 1e9 and 1e300 stay (refused at once).
        if step.is_finite() && step > self.limits.longest_step && step < 1e9 {
            step = self.limits.longest_step;
        }
        let tolerance = |reference: f64| TIME_MARGIN * reference.abs().max(1.0);
        let invalid = !(step.is_finite() && step > 0.0 && time.is_finite())
            || (time - before.time).abs() > tolerance(before.time)
            || before
                .stop
                .is_some_and(|stop| time + step - stop > tolerance(stop));
        // SAFETY: a live instance.
        let status = unsafe {
            capi::do_step::<M>(self.component(index), time, step, i32::from(bytes.flag()))
        };
        if self.check(index, Call::DoStep, noted, status, invalid, false) {
            let state = if status == fmi2Status::Discard {
                State::StepFailed
            } else {
                State::StepComplete
            };
            let time = if status == fmi2Status::Discard {
                before.time
            } else {
                time + step
            };
            self.set_shadow(
                index,
                Shadow {
                    state,
                    time,
                    ..before
                },
            );
        }
    }

    /// `nvr` value references (and whether the arrays are NULL).
    fn references(&self, bytes: &mut Bytes) -> (Vec<u32>, bool, bool) {
        let count = bytes.below(4);
        let vrs: Vec<u32> = (0..count).map(|_| self.vr(bytes)).collect();
        let nulls = bytes.u8();
        (vrs, nulls == 1, nulls == 2)
    }

    fn get_values(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let c = self.component(index);
        let kind = [Kind::Real, Kind::Integer, Kind::Boolean, Kind::String][bytes.below(4)];
        let (vrs, null_vr, null_values) = self.references(bytes);
        let n = vrs.len();
        let vr_ptr = if null_vr { null() } else { vrs.as_ptr() };
        let valid = vrs.iter().all(|vr| self.kind(*vr) == Some(kind));
        let must_fail = !valid || (n > 0 && (null_vr || null_values));
        let mut reals = vec![f64::NAN; n];
        let mut integers = vec![0; n];
        let mut strings: Vec<fmi2String> = vec![null(); n];
        // SAFETY: arrays of `n` elements or NULL.
        let (call, status) = unsafe {
            match kind {
                Kind::Real => (
                    Call::GetReal,
                    capi::get_real::<M>(c, vr_ptr, n, out_ptr(&mut reals, null_values)),
                ),
                Kind::Integer => (
                    Call::GetInteger,
                    capi::get_integer::<M>(c, vr_ptr, n, out_ptr(&mut integers, null_values)),
                ),
                Kind::Boolean => (
                    Call::GetBoolean,
                    capi::get_boolean::<M>(c, vr_ptr, n, out_ptr(&mut integers, null_values)),
                ),
                Kind::String => (
                    Call::GetString,
                    capi::get_string::<M>(c, vr_ptr, n, out_ptr(&mut strings, null_values)),
                ),
            }
        };
        if self.check(index, call, noted, status, must_fail, true) && kind == Kind::Real {
            for (vr, value) in vrs.iter().zip(&reals) {
                assert!(
                    value.is_finite(),
                    "fmi2GetReal: `{}` = {value}",
                    self.name(*vr)
                );
            }
        }
        if status == fmi2Status::OK && kind == Kind::Boolean {
            assert!(
                integers.iter().all(|b| *b == FMI2_TRUE || *b == FMI2_FALSE),
                "fmi2GetBoolean: {integers:?}"
            );
        }
    }

    fn set_values(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let c = self.component(index);
        let kind = [
            Kind::Real,
            Kind::Real,
            Kind::Integer,
            Kind::Boolean,
            Kind::String,
        ][bytes.below(5)];
        let (vrs, null_vr, null_values) = self.references(bytes);
        let n = vrs.len();
        let vr_ptr = if null_vr { null() } else { vrs.as_ptr() };
        let mut reals: Vec<f64> = (0..n).map(|_| bytes.real()).collect();
        for (vr, value) in vrs.iter().zip(reals.iter_mut()) {
            let shortest = self.limits.shortest_solver_step;
            if self.name(*vr) == "solver.maxStep" && value.is_finite() && *value < shortest {
                *value = shortest;
            }
        }
        let integers: Vec<i32> = (0..n).map(|_| i32::from(bytes.u8() as i8)).collect();
        let texts = [c"", c"%s%n", c"text"];
        let strings: Vec<fmi2String> = (0..n).map(|_| texts[bytes.below(3)].as_ptr()).collect();
        let unknown_or_wrong = vrs.iter().any(|vr| self.kind(*vr) != Some(kind));
        let non_finite = kind == Kind::Real && reals.iter().any(|v| !v.is_finite());
        let must_fail = unknown_or_wrong || non_finite || (n > 0 && (null_vr || null_values));
        // SAFETY: arrays of `n` elements or NULL.
        let (call, status) = unsafe {
            match kind {
                Kind::Real => (
                    Call::SetReal,
                    capi::set_real::<M>(c, vr_ptr, n, in_ptr(&reals, null_values)),
                ),
                Kind::Integer => (
                    Call::SetInteger,
                    capi::set_integer::<M>(c, vr_ptr, n, in_ptr(&integers, null_values)),
                ),
                Kind::Boolean => (
                    Call::SetBoolean,
                    capi::set_boolean::<M>(c, vr_ptr, n, in_ptr(&integers, null_values)),
                ),
                Kind::String => (
                    Call::SetString,
                    capi::set_string::<M>(c, vr_ptr, n, in_ptr(&strings, null_values)),
                ),
            }
        };
        self.check(index, call, noted, status, must_fail, false);
    }

    fn get_state(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let before = noted.shadow;
        let reuse = bytes.flag() && !self.states.is_empty();
        let slot = if reuse {
            bytes.below(self.states.len())
        } else {
            usize::MAX
        };
        let null_target = bytes.u8() == 7;
        let mut target: fmi2FMUstate = if reuse {
            self.states[slot].0
        } else {
            null_mut()
        };
        let pointer: *mut fmi2FMUstate = if null_target { null_mut() } else { &mut target };
        // SAFETY: NULL or a valid pointer to NULL or one of this driver's states.
        let status = unsafe { capi::get_fmu_state::<M>(self.component(index), pointer) };
        if self.check(index, Call::GetFmuState, noted, status, null_target, true) {
            if reuse {
                assert_eq!(
                    target, self.states[slot].0,
                    "fmi2GetFMUstate moved an existing state"
                );
                self.states[slot].1 = before;
            } else {
                assert!(!target.is_null());
                self.states.push((target, before));
            }
        }
    }

    fn set_state(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let choice =
            (!self.states.is_empty() && !bytes.flag()).then(|| bytes.below(self.states.len()));
        let (state, saved) = choice
            .map_or((null_mut(), Shadow::new(noted.shadow.interface)), |i| {
                self.states[i]
            });
        // A state of the other interface is refused (its state belongs to the other table).
        let foreign = saved.interface != noted.shadow.interface;
        // SAFETY: NULL or one of this driver's live states.
        let status = unsafe { capi::set_fmu_state::<M>(self.component(index), state) };
        if self.check(
            index,
            Call::SetFmuState,
            noted,
            status,
            choice.is_none() || foreign,
            true,
        ) {
            self.set_shadow(index, saved);
        }
    }

    fn free_state(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        if self.states.is_empty() || bytes.flag() {
            let mut null_state: fmi2FMUstate = null_mut();
            // SAFETY: a pointer to NULL: ignored.
            let status =
                unsafe { capi::free_fmu_state::<M>(self.component(index), &mut null_state) };
            self.check(index, Call::FreeFmuState, noted, status, false, true);
            return;
        }
        let slot = bytes.below(self.states.len());
        let mut target = self.states[slot].0;
        // SAFETY: one of this driver's live states.
        let status = unsafe { capi::free_fmu_state::<M>(self.component(index), &mut target) };
        if self.check(index, Call::FreeFmuState, noted, status, false, true) {
            assert!(target.is_null(), "fmi2FreeFMUstate left the pointer set");
            self.states.swap_remove(slot);
        }
    }

    fn serialize(&mut self, index: usize, bytes: &mut Bytes) {
        let before = self.shadow(index);
        if self.states.is_empty() {
            return self.get_state(index, bytes);
        }
        let slot = bytes.below(self.states.len());
        let (state, saved) = self.states[slot];
        let c = self.component(index);
        let noted = Before {
            shadow: before,
            logged: self.logged(index),
        };
        let mut size = 0usize;
        let null_size = bytes.u8() == 3;
        let size_ptr: *mut usize = if null_size { null_mut() } else { &mut size };
        // SAFETY: a live state; NULL or a valid out-pointer.
        let status = unsafe { capi::serialized_fmu_state_size::<M>(c, state, size_ptr) };
        if !self.check(
            index,
            Call::SerializedFmuStateSize,
            noted,
            status,
            null_size,
            true,
        ) {
            return;
        }
        let short = bytes.below(3) == 0;
        let length = if short {
            size.saturating_sub(1 + bytes.below(8))
        } else {
            size + bytes.below(3)
        };
        let mut buffer = vec![0u8; length];
        let noted = self.note(index);
        // SAFETY: `buffer` holds `length` bytes.
        let status =
            unsafe { capi::serialize_fmu_state::<M>(c, state, buffer.as_mut_ptr().cast(), length) };
        if self.check(index, Call::SerializeFmuState, noted, status, short, true) {
            buffer.truncate(size);
            if self.serialized.len() < 4 {
                self.serialized.push((buffer, saved));
            } else {
                let at = bytes.below(4);
                self.serialized[at] = (buffer, saved);
            }
        }
    }

    fn deserialize(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let (mut data, saved) = if self.serialized.is_empty() || bytes.u8() == 0 {
            (
                (0..bytes.below(64)).map(|_| bytes.u8()).collect(),
                Shadow::new(noted.shadow.interface),
            )
        } else {
            self.serialized[bytes.below(self.serialized.len())].clone()
        };
        let original = data.clone();
        match bytes.below(4) {
            0 if !data.is_empty() => {
                let at = bytes.below(256) * data.len() / 256;
                data[at] ^= 1 << bytes.below(8);
            }
            1 => data.truncate(bytes.below(256) * data.len() / 256),
            2 => data.push(bytes.u8()),
            _ => {}
        }
        let known = data == original && self.serialized.iter().any(|(b, _)| *b == data);
        let null_buffer = bytes.u8() == 5;
        let mut target: fmi2FMUstate = null_mut();
        let pointer = if null_buffer {
            null()
        } else {
            data.as_ptr().cast::<c_char>()
        };
        // SAFETY: `data.len()` bytes or NULL; a valid out-pointer.
        let status = unsafe {
            capi::deserialize_fmu_state::<M>(
                self.component(index),
                pointer,
                data.len(),
                &mut target,
            )
        };
        let must_fail = !known || (null_buffer && !data.is_empty());
        if self.check(
            index,
            Call::DeSerializeFmuState,
            noted,
            status,
            must_fail,
            known,
        ) {
            assert!(!target.is_null());
            self.states.push((target, saved));
        } else {
            assert!(
                target.is_null(),
                "a refused fmi2DeSerializeFMUstate returned a state"
            );
        }
    }

    fn debug_logging(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let known = [
            c"logEvents",
            c"logStatusWarning",
            c"logStatusError",
            c"logAll",
            c"logCalls",
        ];
        let count = bytes.below(4);
        let mut unknown = false;
        let categories: Vec<*const c_char> = (0..count)
            .map(|_| match known.get(bytes.below(known.len() + 1)) {
                Some(name) => name.as_ptr(),
                None => {
                    unknown = true;
                    c"%s noSuchCategory".as_ptr()
                }
            })
            .collect();
        // SAFETY: `count` valid C strings.
        let status = unsafe {
            capi::set_debug_logging::<M>(
                self.component(index),
                i32::from(bytes.flag()),
                count,
                categories.as_ptr(),
            )
        };
        if self.check(index, Call::SetDebugLogging, noted, status, false, true) && unknown {
            assert_eq!(
                status,
                fmi2Status::OK,
                "an unknown category is noted, not warned about"
            );
        }
    }

    fn status_getter(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let c = self.component(index);
        let kind = match bytes.below(6) {
            4 => i32::from(bytes.u8() as i8),
            k => k as i32,
        };
        let mut status_value = fmi2Status::OK;
        let mut real = 0.0;
        let mut integer = 0;
        let mut text: fmi2String = null();
        let which = bytes.below(5);
        // SAFETY: valid out-pointers.
        let (call, status, provided) = unsafe {
            match which {
                0 => (
                    Call::GetStatus,
                    capi::get_status::<M>(c, kind, &mut status_value),
                    false,
                ),
                1 => (
                    Call::GetRealStatus,
                    capi::get_real_status::<M>(c, kind, &mut real),
                    kind == FMI2_LAST_SUCCESSFUL_TIME,
                ),
                2 => (
                    Call::GetIntegerStatus,
                    capi::get_integer_status::<M>(c, kind, &mut integer),
                    false,
                ),
                3 => (
                    Call::GetBooleanStatus,
                    capi::get_boolean_status::<M>(c, kind, &mut integer),
                    kind == FMI2_TERMINATED,
                ),
                _ => (
                    Call::GetStringStatus,
                    capi::get_string_status::<M>(c, kind, &mut text),
                    false,
                ),
            }
        };
        let valid_kind = (0..=3).contains(&kind);
        if self.check(index, call, noted, status, !valid_kind, false) {
            let expected = if provided {
                fmi2Status::OK
            } else {
                fmi2Status::Discard
            };
            assert_eq!(status, expected, "{} for kind {kind}", call.name());
            if provided && which == 1 {
                assert!(real.is_finite(), "fmi2LastSuccessfulTime = {real}");
            }
        }
    }

    fn not_provided(&mut self, index: usize, bytes: &mut Bytes) {
        let noted = self.note(index);
        let call = [
            Call::GetDirectionalDerivative,
            Call::SetRealInputDerivatives,
            Call::GetRealOutputDerivatives,
            Call::CancelStep,
        ][bytes.below(4)];
        // SAFETY: a live instance.
        let status =
            unsafe { capi::not_provided::<M>(self.component(index), call, "not provided") };
        self.check(index, call, noted, status, true, false);
    }

    /// Free every state (through a fresh instance, legal everywhere but Fatal) and instance.
    fn clean_up(&mut self) {
        if !self.states.is_empty() {
            let log = LogBuffer::new();
            let callbacks = shell_callbacks(&log, true);
            let right = guid::<M>();
            let guid = CString::new(right).unwrap_or_default();
            // SAFETY: valid arguments.
            let c = unsafe {
                capi::instantiate::<M>(
                    right,
                    c"clean-up".as_ptr(),
                    FMI2_CO_SIMULATION,
                    guid.as_ptr(),
                    null(),
                    &*callbacks,
                    0,
                    0,
                )
            };
            assert!(!c.is_null());
            for (mut state, _) in self.states.drain(..) {
                // SAFETY: one of this driver's live states.
                let status = unsafe { capi::free_fmu_state::<M>(c, &mut state) };
                assert_eq!(
                    status,
                    fmi2Status::OK,
                    "freeing a saved state: {}",
                    log.dump()
                );
            }
            // SAFETY: the clean-up instance.
            unsafe { capi::free_instance::<M>(c) };
        }
        for slot in self.slots.iter_mut() {
            if let Some(slot) = slot.take() {
                // SAFETY: a live instance of this driver.
                unsafe { capi::free_instance::<M>(slot.component) };
            }
        }
    }
}
