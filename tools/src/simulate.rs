//! Run one experiment on an unpacked FMU: start values by the variable's type from the model
//! description, the FMU's own checks and messages, a fixed communication grid, every requested
//! output recorded at every communication point.
//!
//! The grid is fmpy's (`fmpy.simulation.simulateCS`): point n is `start + n·interval`, each step
//! is the difference of two points, and a last partial step ends exactly at the stop time. Two
//! importers that follow it call the FMU with bit-identical step sizes, so the FMU's outputs are
//! bit-identical too (tests/python/test_reproduce.py checks this against fmpy).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use modeldescription::schema::{ScalarVariable, SimpleTypeKind, VariableType};
use modeldescription::{Causality, FmiModelDescription};

use crate::importer::{FmuLibrary, Instance, LogHandler, Outcome};

/// An unpacked FMU: its model description and its loaded shared library.
pub struct Fmu {
    pub dir: PathBuf,
    pub description: FmiModelDescription,
    library: Arc<FmuLibrary>,
}

/// The platform folder of `binaries/` for this build of the tools.
fn platform() -> Result<&'static str, String> {
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        Ok("linux64")
    } else {
        Err("this runner loads FMU binaries for linux64 only".to_owned())
    }
}

impl Fmu {
    /// Read `dir/modelDescription.xml` and load `dir/binaries/linux64/<modelIdentifier>.so`.
    pub fn open(dir: &Path) -> Result<Self, String> {
        let xml_path = dir.join("modelDescription.xml");
        let xml = std::fs::read_to_string(&xml_path)
            .map_err(|e| format!("cannot read {}: {e}", xml_path.display()))?;
        let description =
            modeldescription::from_xml(&xml).map_err(|e| format!("{}: {e}", xml_path.display()))?;
        let library_path = dir
            .join("binaries")
            .join(platform()?)
            .join(format!("{}.so", description.co_simulation.model_identifier));
        let library = Arc::new(FmuLibrary::load(&library_path)?);
        Ok(Self {
            dir: dir.to_owned(),
            description,
            library,
        })
    }

    /// The loaded shared library, to instantiate the FMU outside [`run`].
    pub fn library(&self) -> &Arc<FmuLibrary> {
        &self.library
    }

    pub fn model_identifier(&self) -> &str {
        &self.description.co_simulation.model_identifier
    }

    fn variables(&self) -> &[ScalarVariable] {
        &self.description.model_variables.variables
    }

    /// The variable called `name`; the error names similar variables.
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable, String> {
        if let Some(variable) = self.variables().iter().find(|v| v.name == name) {
            return Ok(variable);
        }
        let key = name.rsplit('.').next().unwrap_or(name).to_lowercase();
        let similar: Vec<&str> = self
            .variables()
            .iter()
            .filter(|v| {
                let candidate = v.name.to_lowercase();
                let last = candidate.rsplit('.').next().unwrap_or(&candidate);
                candidate.contains(&key) || (key.len() >= 4 && last.get(..4) == key.get(..4))
            })
            .map(|v| v.name.as_str())
            .take(8)
            .collect();
        let hint = if similar.is_empty() {
            String::new()
        } else {
            format!("; similar: {}", similar.join(", "))
        };
        Err(format!(
            "{} has no variable `{name}`{hint}",
            self.model_identifier()
        ))
    }

    /// Names of every variable with causality output, in model-description order.
    pub fn output_names(&self) -> Vec<String> {
        self.variables()
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.name.clone())
            .collect()
    }

    /// The `start` attribute of a Real, Integer, Enumeration or Boolean variable as a number.
    pub fn start_of(&self, name: &str) -> Option<f64> {
        let variable = self.variables().iter().find(|v| v.name == name)?;
        match &variable.ty {
            VariableType::Real(r) => r.start,
            VariableType::Integer(i) => i.start.map(f64::from),
            VariableType::Enumeration(e) => e.start.map(f64::from),
            VariableType::Boolean(b) => b.start.map(|b| if b { 1.0 } else { 0.0 }),
            VariableType::String(_) => None,
        }
    }

    /// `(startTime, stopTime, stepSize)` of the `<DefaultExperiment>`, with 0, 1 and 0.01 where
    /// it says nothing.
    pub fn default_experiment(&self) -> (f64, f64, f64) {
        let d = self.description.default_experiment.as_ref();
        (
            d.and_then(|d| d.start_time).unwrap_or(0.0),
            d.and_then(|d| d.stop_time).unwrap_or(1.0),
            d.and_then(|d| d.step_size).unwrap_or(0.01),
        )
    }

    /// The value of enumeration item `item` of the variable's declared type.
    fn enumeration_value(&self, declared_type: &str, item: &str) -> Option<i32> {
        let types = self.description.type_definitions.as_ref()?;
        let simple = types
            .simple_types
            .iter()
            .find(|t| t.name == declared_type)?;
        match &simple.kind {
            SimpleTypeKind::Enumeration(e) => {
                e.items.iter().find(|i| i.name == item).map(|i| i.value)
            }
            _ => None,
        }
    }
}

/// A start value as given by a scenario or on the command line; [`Fmu`] converts it to the
/// variable's type.
#[derive(Debug, Clone, PartialEq)]
pub enum StartValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    /// Text to parse by the variable's type (a number, `true`/`false`, or an enumeration item).
    Text(String),
}

impl From<f64> for StartValue {
    fn from(value: f64) -> Self {
        Self::Real(value)
    }
}

impl From<i32> for StartValue {
    fn from(value: i32) -> Self {
        Self::Integer(value)
    }
}

impl From<bool> for StartValue {
    fn from(value: bool) -> Self {
        Self::Boolean(value)
    }
}

impl From<&str> for StartValue {
    fn from(value: &str) -> Self {
        Self::Text(value.to_owned())
    }
}

impl std::fmt::Display for StartValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Real(v) => write!(f, "{v:?}"),
            Self::Integer(v) => write!(f, "{v}"),
            Self::Boolean(v) => write!(f, "{v}"),
            Self::Text(v) => write!(f, "{v}"),
        }
    }
}

/// A start value converted to the variable's FMI type.
#[derive(Debug, Clone, PartialEq)]
enum Typed {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    Text(String),
}

fn resolve(fmu: &Fmu, name: &str, value: &StartValue) -> Result<(u32, Typed), String> {
    let variable = fmu.variable(name)?;
    let vr = variable.value_reference;
    let wrong = |expected: &str| format!("{name} is {expected}; `{value}` is not one");
    let typed = match (&variable.ty, value.clone()) {
        (VariableType::Real(_), StartValue::Real(v)) => Typed::Real(v),
        (VariableType::Real(_), StartValue::Integer(v)) => Typed::Real(f64::from(v)),
        (VariableType::Real(_), StartValue::Text(t)) => Typed::Real(
            t.trim()
                .parse()
                .map_err(|_| wrong("a Real (a number such as 0.15 or 1e-3)"))?,
        ),
        (VariableType::Integer(_), StartValue::Integer(v)) => Typed::Integer(v),
        (VariableType::Integer(_), StartValue::Text(t)) => {
            Typed::Integer(t.trim().parse().map_err(|_| wrong("an Integer"))?)
        }
        (VariableType::Enumeration(_), StartValue::Integer(v)) => Typed::Integer(v),
        (VariableType::Enumeration(e), StartValue::Text(t)) => {
            let t = t.trim();
            match t.parse() {
                Ok(v) => Typed::Integer(v),
                Err(_) => {
                    Typed::Integer(fmu.enumeration_value(&e.declared_type, t).ok_or_else(|| {
                        wrong(&format!(
                            "an Enumeration {} (an item name or its value)",
                            e.declared_type
                        ))
                    })?)
                }
            }
        }
        (VariableType::Boolean(_), StartValue::Boolean(v)) => Typed::Boolean(v),
        (VariableType::Boolean(_), StartValue::Text(t)) => Typed::Boolean(match t.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(wrong("a Boolean (true, false, 1 or 0)")),
        }),
        (VariableType::String(_), StartValue::Text(t)) => Typed::Text(t),
        (VariableType::String(_), _) => return Err(wrong("a String")),
        (VariableType::Real(_), _) => return Err(wrong("a Real")),
        (VariableType::Integer(_), _) => return Err(wrong("an Integer")),
        (VariableType::Enumeration(_), _) => return Err(wrong("an Enumeration")),
        (VariableType::Boolean(_), _) => return Err(wrong("a Boolean")),
    };
    Ok((vr, typed))
}

/// What to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub start_time: f64,
    pub stop_time: f64,
    /// The communication step, which is also the output interval.
    pub output_interval: f64,
    /// Set in this order after fmi2SetupExperiment, before fmi2EnterInitializationMode.
    pub start_values: Vec<(String, StartValue)>,
    /// Variables to record; empty = every output.
    pub outputs: Vec<String>,
}

/// How a recorded column is typed in the FMU (the values are stored as f64 either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    Real,
    Integer,
    Boolean,
}

/// Recorded values: `names[0]` is `time`; `columns[i]` holds one value per communication point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub names: Vec<String>,
    pub kinds: Vec<ColumnKind>,
    pub columns: Vec<Vec<f64>>,
}

impl Trajectory {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let index = self.names.iter().position(|n| n == name)?;
        self.columns.get(index).map(Vec::as_slice)
    }

    /// The column, or an error naming it.
    pub fn require(&self, name: &str) -> Result<&[f64], String> {
        self.column(name)
            .ok_or_else(|| format!("the run did not record `{name}`"))
    }

    pub fn time(&self) -> &[f64] {
        self.columns.first().map(Vec::as_slice).unwrap_or(&[])
    }

    pub fn len(&self) -> usize {
        self.time().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// `math.isclose(a, b)` with Python's defaults (rel_tol = 1e-9, abs_tol = 0), as fmpy uses it.
fn is_close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The communication steps `(time, next)` of fmpy's grid from `start` to `stop`; the step size
/// is `next - time` and the outputs after the step are recorded at `next`.
pub fn communication_steps(start: f64, stop: f64, interval: f64) -> Vec<(f64, f64)> {
    let mut steps = Vec::new();
    let mut time = start;
    let mut n: u32 = 0;
    while !(time > stop || is_close(time, stop)) {
        let mut next = start + f64::from(n + 1) * interval;
        if next > stop && !is_close(next, stop) {
            next = stop;
        }
        steps.push((time, next));
        time = next;
        n += 1;
    }
    steps
}

/// A model coupled to the FMU in a closed loop (for example a levelling controller): before each
/// communication step it reads the FMU's outputs and writes its inputs through a [`Port`].
pub trait Controller: Send {
    /// Called before the step from `time` over `step`.
    fn exchange(&mut self, time: f64, step: f64, fmu: &mut Port<'_, '_>) -> Result<(), String>;
}

/// Access to the running FMU's variables by name, for a [`Controller`].
pub struct Port<'i, 'a> {
    fmu: &'i Fmu,
    instance: &'i mut Instance<'a>,
}

impl Port<'_, '_> {
    /// The FMU being simulated.
    pub fn fmu(&self) -> &Fmu {
        self.fmu
    }

    pub fn get_real(&mut self, name: &str) -> Result<f64, String> {
        let vr = self.fmu.variable(name)?.value_reference;
        let mut value = [0.0];
        self.instance.get_real(&[vr], &mut value)?;
        Ok(value[0])
    }

    pub fn get_integer(&mut self, name: &str) -> Result<i32, String> {
        let vr = self.fmu.variable(name)?.value_reference;
        let mut value = [0];
        self.instance.get_integer(&[vr], &mut value)?;
        Ok(value[0])
    }

    pub fn get_boolean(&mut self, name: &str) -> Result<bool, String> {
        let vr = self.fmu.variable(name)?.value_reference;
        let mut value = [false];
        self.instance.get_boolean(&[vr], &mut value)?;
        Ok(value[0])
    }

    pub fn set_real(&mut self, name: &str, value: f64) -> Result<(), String> {
        let vr = self.fmu.variable(name)?.value_reference;
        self.instance.set_real(&[vr], &[value]).map(|_| ())
    }
}

/// What a run reports while it goes.
pub struct Hooks<'a> {
    /// Every FMU log message, right after the call that produced it.
    pub log: LogHandler<'a>,
    /// Called with 1 after every communication step.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    pub controller: Option<Box<dyn Controller + 'a>>,
}

impl Hooks<'_> {
    /// Messages to stderr, no progress, no controller.
    pub fn stderr() -> Hooks<'static> {
        Hooks {
            log: Box::new(|m| eprintln!("{m}")),
            progress: None,
            controller: None,
        }
    }
}

/// The recorded outputs, grouped by the FMI getter that reads them.
struct Recorder {
    real_vrs: Vec<u32>,
    integer_vrs: Vec<u32>,
    boolean_vrs: Vec<u32>,
    /// Per column (after time): its kind and index in its group.
    slots: Vec<(ColumnKind, usize)>,
    reals: Vec<f64>,
    integers: Vec<i32>,
    booleans: Vec<bool>,
    trajectory: Trajectory,
}

impl Recorder {
    fn new(fmu: &Fmu, names: &[String], capacity: usize) -> Result<Self, String> {
        let mut recorder = Recorder {
            real_vrs: Vec::new(),
            integer_vrs: Vec::new(),
            boolean_vrs: Vec::new(),
            slots: Vec::new(),
            reals: Vec::new(),
            integers: Vec::new(),
            booleans: Vec::new(),
            trajectory: Trajectory {
                names: vec!["time".to_owned()],
                kinds: vec![ColumnKind::Real],
                columns: vec![Vec::with_capacity(capacity)],
            },
        };
        for name in names {
            let variable = fmu.variable(name)?;
            let vr = variable.value_reference;
            let (kind, group) = match variable.ty {
                VariableType::Real(_) => (ColumnKind::Real, &mut recorder.real_vrs),
                VariableType::Integer(_) | VariableType::Enumeration(_) => {
                    (ColumnKind::Integer, &mut recorder.integer_vrs)
                }
                VariableType::Boolean(_) => (ColumnKind::Boolean, &mut recorder.boolean_vrs),
                VariableType::String(_) => {
                    return Err(format!(
                        "{name} is a String variable and cannot be recorded"
                    ))
                }
            };
            recorder.slots.push((kind, group.len()));
            group.push(vr);
            recorder.trajectory.names.push(name.clone());
            recorder.trajectory.kinds.push(kind);
            recorder
                .trajectory
                .columns
                .push(Vec::with_capacity(capacity));
        }
        recorder.reals = vec![0.0; recorder.real_vrs.len()];
        recorder.integers = vec![0; recorder.integer_vrs.len()];
        recorder.booleans = vec![false; recorder.boolean_vrs.len()];
        Ok(recorder)
    }

    fn sample(&mut self, time: f64, instance: &mut Instance<'_>) -> Result<(), String> {
        if !self.real_vrs.is_empty() {
            instance.get_real(&self.real_vrs, &mut self.reals)?;
        }
        if !self.integer_vrs.is_empty() {
            instance.get_integer(&self.integer_vrs, &mut self.integers)?;
        }
        if !self.boolean_vrs.is_empty() {
            instance.get_boolean(&self.boolean_vrs, &mut self.booleans)?;
        }
        let columns = &mut self.trajectory.columns;
        if let Some(times) = columns.first_mut() {
            times.push(time);
        }
        for ((kind, index), column) in self.slots.iter().zip(columns.iter_mut().skip(1)) {
            let value = match kind {
                ColumnKind::Real => self.reals.get(*index).copied(),
                ColumnKind::Integer => self.integers.get(*index).map(|&i| f64::from(i)),
                ColumnKind::Boolean => self
                    .booleans
                    .get(*index)
                    .map(|&b| if b { 1.0 } else { 0.0 }),
            };
            column.push(value.unwrap_or(f64::NAN));
        }
        Ok(())
    }
}

fn check_experiment(experiment: &Experiment) -> Result<(), String> {
    let Experiment {
        start_time,
        stop_time,
        output_interval,
        ..
    } = *experiment;
    if !start_time.is_finite() || !stop_time.is_finite() || stop_time < start_time {
        return Err(format!(
            "the stop time {stop_time} must be finite and not before the start time {start_time}"
        ));
    }
    if !(output_interval.is_finite() && output_interval > 0.0) {
        return Err(format!(
            "the step {output_interval} must be a positive number"
        ));
    }
    Ok(())
}

/// Simulate `experiment` on a new instance of `fmu`.
///
/// The calls are those of fmpy's `simulate_fmu` for a Co-Simulation FMU without inputs:
/// fmi2Instantiate, fmi2SetupExperiment (no tolerance, stop time defined), one fmi2Set* per start
/// value, fmi2EnterInitializationMode, fmi2ExitInitializationMode, then fmi2DoStep and the getters
/// at every communication point, fmi2Terminate. fmi2Warning goes on (the message is logged);
/// fmi2Discard, fmi2Error and fmi2Fatal end the run with an error.
pub fn run(fmu: &Fmu, experiment: &Experiment, hooks: Hooks<'_>) -> Result<Trajectory, String> {
    check_experiment(experiment)?;
    let Hooks {
        log,
        progress,
        mut controller,
    } = hooks;
    let typed: Vec<(&str, u32, Typed)> = experiment
        .start_values
        .iter()
        .map(|(name, value)| resolve(fmu, name, value).map(|(vr, t)| (name.as_str(), vr, t)))
        .collect::<Result<_, _>>()?;
    let outputs = if experiment.outputs.is_empty() {
        fmu.output_names()
    } else {
        experiment.outputs.clone()
    };
    let steps = communication_steps(
        experiment.start_time,
        experiment.stop_time,
        experiment.output_interval,
    );
    let mut recorder = Recorder::new(fmu, &outputs, steps.len() + 1)?;

    let mut instance = Instance::instantiate(
        &fmu.library,
        fmu.model_identifier(),
        &fmu.description.guid,
        false,
        log,
    )?;
    instance.setup_experiment(None, experiment.start_time, Some(experiment.stop_time))?;
    for (name, vr, value) in typed {
        let set = match value {
            Typed::Real(v) => instance.set_real(&[vr], &[v]),
            Typed::Integer(v) => instance.set_integer(&[vr], &[v]),
            Typed::Boolean(v) => instance.set_boolean(&[vr], &[v]),
            Typed::Text(v) => instance.set_string(&[vr], &[v.as_str()]),
        };
        set.map_err(|e| format!("cannot set {name}: {e} (the FMU's message is above)"))?;
    }
    let initialization =
        |e: String| format!("initialization failed: {e} (the FMU's message is above)");
    instance
        .enter_initialization_mode()
        .map_err(initialization)?;
    instance
        .exit_initialization_mode()
        .map_err(initialization)?;
    recorder.sample(experiment.start_time, &mut instance)?;

    for (time, next) in steps {
        let step = next - time;
        if let Some(controller) = controller.as_mut() {
            let mut port = Port {
                fmu,
                instance: &mut instance,
            };
            controller
                .exchange(time, step, &mut port)
                .map_err(|e| format!("the controller failed at t = {time} s: {e}"))?;
        }
        match instance.do_step(time, step) {
            Ok(Outcome::Discard) => {
                return Err(format!(
                    "fmi2DoStep from t = {time} s over {step} s was discarded (the FMU's message is above)"
                ))
            }
            Ok(_) => {}
            Err(e) => {
                return Err(format!(
                    "{e} at t = {time} s (the FMU's message is above)"
                ))
            }
        }
        recorder.sample(next, &mut instance)?;
        if let Some(progress) = progress {
            progress(1);
        }
    }
    instance.terminate()?;
    Ok(recorder.trajectory)
}
