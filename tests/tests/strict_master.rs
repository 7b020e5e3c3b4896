//! A strict master, as OMSimulator 3.0 behaves (issue 12): it always passes a tolerance to
//! fmi2SetupExperiment (here 1e-4), treats every status but fmi2OK as a failure, and reads the
//! declared dependencies (`<ModelStructure>`) to order the coupled FMUs. It runs the
//! DefaultExperiment of every FMU from its `modelDescription.xml` and the closed loop P1
//! (chassis with `legs.mode = 1` and `LevelingController.fmu`, Gauss–Seidel as
//! `tools/src/leveling.rs`), and prints how often each call answered which status (the table of
//! the note: `cargo test --release -p fmu-tests --test strict_master -- --nocapture`).
//! In Model Exchange (issue 15) it runs the DefaultExperiment of every FMU with a
//! `<ModelExchange>` element with its own fixed-step integrator (explicit Euler, state events
//! located to the step by the indicators' signs, the event iteration after each), under the same
//! rule: every ME call must answer fmi2OK, every message must be logged with fmi2OK.
//!
//! Handled-as-designed conditions (stroke stops, the unused or bounded tolerance) are notices
//! answered fmi2OK (docs/fmi-shell.md, "Statuses"); the probe's real warning still answers
//! fmi2Warning, so the rule is not "never warn".

use std::collections::BTreeMap;
use std::sync::Arc;

use fmu_tests::dependencies::{check_no_algebraic_loop, Component};
use fmu_tests::description::{Element, ModelVariable, VariableType};
use fmu_tests::fmi2;
use fmu_tests::robust::open_probe;
use fmu_tests::{Fmu, Instance, Status};

/// What OMSimulator 3.0 passes as `tolerance` whatever the FMU declares.
const STRICT_TOLERANCE: f64 = 1e-4;
const CHASSIS: &str = "ForestryChassis";
const CONTROLLER: &str = "LevelingController";

/// How often each (FMU, call) answered each status.
#[derive(Default)]
struct StatusTable {
    counts: BTreeMap<(String, &'static str), BTreeMap<String, usize>>,
}

impl StatusTable {
    fn record(&mut self, fmu: &str, call: &'static str, status: Status) {
        *self
            .counts
            .entry((fmu.to_owned(), call))
            .or_default()
            .entry(format!("{status:?}"))
            .or_default() += 1;
    }

    fn print(&self, title: &str) {
        println!("\n{title}\n\n| FMU | call | statuses |\n|---|---|---|");
        for ((fmu, call), statuses) in &self.counts {
            let text: Vec<String> = statuses
                .iter()
                .map(|(status, count)| format!("{count} × {status}"))
                .collect();
            println!("| {fmu} | {call} | {} |", text.join(", "));
        }
    }
}

/// One instance under the strict master's rule: every call must answer fmi2OK.
struct Strict<'t> {
    name: String,
    instance: Instance,
    table: &'t mut StatusTable,
}

impl<'t> Strict<'t> {
    /// fmi2Instantiate with `loggingOn = false` (the default logging a user gets); NULL or a
    /// message with a status other than fmi2OK fails.
    fn instantiate(fmu: &Arc<Fmu>, table: &'t mut StatusTable) -> Self {
        Self::instantiate_as(fmu, fmi2::CO_SIMULATION, table)
    }

    /// fmi2Instantiate with `fmuType` (fmi2CoSimulation or fmi2ModelExchange), as above.
    fn instantiate_as(fmu: &Arc<Fmu>, fmu_type: fmi2::FmuType, table: &'t mut StatusTable) -> Self {
        let name = fmu.description.model_identifier.clone();
        let mut args = fmu.default_args(&name);
        args.fmu_type = fmu_type;
        let attempt = fmu.try_instantiate(&args);
        let ok = attempt.instance.is_some()
            && attempt
                .log
                .messages()
                .iter()
                .all(|m| m.status == Status::Ok as i32);
        table.record(
            &name,
            "fmi2Instantiate",
            if ok { Status::Ok } else { Status::Error },
        );
        let instance = match attempt.instance {
            Some(instance) if ok => instance,
            _ => panic!("{name}: fmi2Instantiate failed: {}", attempt.log.dump()),
        };
        Self {
            name,
            instance,
            table,
        }
    }

    /// Record `status` of `call` and fail unless it is fmi2OK.
    fn ok(&mut self, call: &'static str, status: Status) {
        self.table.record(&self.name, call, status);
        assert_eq!(
            status,
            Status::Ok,
            "{}: {call} answered {status:?}; a strict master (OMSimulator) stops here. Log:\n{}",
            self.name,
            self.instance.log().dump()
        );
    }

    fn setup(&mut self, start: f64) {
        let status = self
            .instance
            .setup_experiment(Some(STRICT_TOLERANCE), start, None);
        self.ok("fmi2SetupExperiment", status);
    }

    fn set_real(&mut self, names: &[&str], values: &[f64]) {
        let vrs: Vec<u32> = names.iter().map(|n| self.instance.vr(n)).collect();
        let status = self.instance.set_real(&vrs, values);
        self.ok("fmi2SetReal", status);
    }

    fn set_integer(&mut self, name: &str, value: i32) {
        let vr = self.instance.vr(name);
        let status = self.instance.set_integer(&[vr], &[value]);
        self.ok("fmi2SetInteger", status);
    }

    fn set_boolean(&mut self, name: &str, value: bool) {
        let vr = self.instance.vr(name);
        let status = self.instance.set_boolean(&[vr], &[i32::from(value)]);
        self.ok("fmi2SetBoolean", status);
    }

    fn get_real(&mut self, names: &[&str]) -> Vec<f64> {
        let vrs: Vec<u32> = names.iter().map(|n| self.instance.vr(n)).collect();
        let (status, values) = self.instance.get_real(&vrs);
        self.ok("fmi2GetReal", status);
        values
    }

    fn get_integer(&mut self, name: &str) -> i32 {
        let vr = self.instance.vr(name);
        let (status, values) = self.instance.get_integer(&[vr]);
        self.ok("fmi2GetInteger", status);
        values[0]
    }

    fn get_boolean(&mut self, name: &str) -> bool {
        let vr = self.instance.vr(name);
        let (status, values) = self.instance.get_boolean(&[vr]);
        self.ok("fmi2GetBoolean", status);
        values[0] != 0
    }

    fn initialize(&mut self) {
        let status = self.instance.enter_initialization_mode();
        self.ok("fmi2EnterInitializationMode", status);
        let status = self.instance.exit_initialization_mode();
        self.ok("fmi2ExitInitializationMode", status);
    }

    fn do_step(&mut self, time: f64, step: f64) {
        let status = self.instance.do_step(time, step);
        self.ok("fmi2DoStep", status);
    }

    /// Read every output, by type, as a master does after each step.
    fn read_outputs(&mut self, outputs: &[ModelVariable]) {
        let by_type = |ty: VariableType| -> Vec<u32> {
            outputs
                .iter()
                .filter(|v| v.ty == ty)
                .map(|v| v.value_reference)
                .collect()
        };
        let reals = by_type(VariableType::Real);
        if !reals.is_empty() {
            let (status, values) = self.instance.get_real(&reals);
            self.ok("fmi2GetReal", status);
            assert!(values.iter().all(|v| v.is_finite()), "{}", self.name);
        }
        let integers: Vec<u32> = by_type(VariableType::Integer)
            .into_iter()
            .chain(by_type(VariableType::Enumeration))
            .collect();
        if !integers.is_empty() {
            let (status, _) = self.instance.get_integer(&integers);
            self.ok("fmi2GetInteger", status);
        }
        let booleans = by_type(VariableType::Boolean);
        if !booleans.is_empty() {
            let (status, _) = self.instance.get_boolean(&booleans);
            self.ok("fmi2GetBoolean", status);
        }
    }

    /// The texts of the notices logged so far (`logNotices`).
    fn notices(&self) -> Vec<String> {
        self.instance
            .messages()
            .into_iter()
            .filter(|m| m.category == "logNotices")
            .map(|m| m.text)
            .collect()
    }

    fn finish(mut self) {
        let status = self.instance.terminate();
        self.ok("fmi2Terminate", status);
        // Nothing logged with a status a strict master would report as a problem.
        let messages = self.instance.messages();
        assert!(
            messages.iter().all(|m| m.status == Status::Ok as i32),
            "{}: {}",
            self.name,
            self.instance.log().dump()
        );
        self.instance.free();
    }
}

/// `<DefaultExperiment>`: start, stop and communication step.
fn default_experiment(fmu: &Fmu) -> (f64, f64, f64) {
    let experiment = fmu
        .description
        .root
        .child("DefaultExperiment")
        .unwrap_or_else(|| panic!("{}: no DefaultExperiment", fmu.description.model_identifier));
    let read = |name: &str| -> f64 {
        experiment
            .attribute(name)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("DefaultExperiment has no {name}"))
    };
    (read("startTime"), read("stopTime"), read("stepSize"))
}

/// The declared direct dependencies of each output (by 1-based variable index): `None` when the
/// `dependencies` attribute is absent (the standard: the output may depend on every known).
fn declared_output_dependencies(fmu: &Fmu) -> BTreeMap<usize, Option<Vec<usize>>> {
    let outputs: Vec<&Element> = fmu
        .description
        .root
        .child("ModelStructure")
        .and_then(|s| s.child("Outputs"))
        .map(|o| o.children_named("Unknown").collect())
        .unwrap_or_default();
    outputs
        .into_iter()
        .map(|unknown| {
            let index = unknown
                .attribute("index")
                .and_then(|i| i.parse().ok())
                .unwrap_or_else(|| panic!("an <Unknown> without a valid index"));
            let dependencies = unknown.attribute("dependencies").map(|list| {
                list.split_whitespace()
                    .map(|i| i.parse().unwrap_or_else(|_| panic!("bad index {i:?}")))
                    .collect()
            });
            (index, dependencies)
        })
        .collect()
}

/// The dependency hook of the strict master: what it reads from `<ModelStructure>` before it
/// couples anything. Checked here as an importer relies on it: every output is listed exactly
/// once, and an output's dependencies name inputs or continuous states of the same FMU (the
/// knowns of FMI 2.0 section 2.2.8; the leg exposes its states for Model Exchange, issue 15,
/// and the same description serves Co-Simulation). Whether the declared dependencies are the *true* ones (observed ⊆ declared) is
/// checked by tests/tests/dependencies.rs (issue 12 point 3).
fn check_declared_dependencies(fmu: &Fmu) {
    let name = &fmu.description.model_identifier;
    let variables = &fmu.description.variables;
    let declared = declared_output_dependencies(fmu);
    let outputs: Vec<usize> = (1..=variables.len())
        .filter(|&i| variables[i - 1].causality == "output")
        .collect();
    let listed: Vec<usize> = declared.keys().copied().collect();
    assert_eq!(
        listed, outputs,
        "{name}: <ModelStructure><Outputs> must list every output once, in order"
    );
    // The continuous states: the variables a `derivative` attribute names.
    let states: Vec<usize> = fmu
        .description
        .root
        .child("ModelVariables")
        .map(|list| {
            list.children_named("ScalarVariable")
                .filter_map(|v| v.child("Real")?.attribute("derivative")?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    for (output, dependencies) in &declared {
        for dependency in dependencies.iter().flatten() {
            let causality = variables
                .get(dependency.wrapping_sub(1))
                .map(|v| v.causality.as_str());
            assert!(
                causality == Some("input") || states.contains(dependency),
                "{name}: output {} depends on index {dependency}, which is no input or state",
                variables[output - 1].name
            );
        }
    }
}

/// The closed loop's wiring by name (as tools/src/leveling.rs): (controller input = chassis
/// output) and (controller output = chassis input).
fn wiring(chassis: &Fmu, controller: &Fmu) -> (Vec<String>, Vec<String>) {
    let mut into_controller = Vec::new();
    let mut into_chassis = Vec::new();
    for v in &controller.description.variables {
        let partner = chassis
            .description
            .variable(&v.name)
            .map(|p| p.causality.as_str());
        match (v.causality.as_str(), partner) {
            ("input", Some("output")) => into_controller.push(v.name.clone()),
            ("input", _) => panic!("controller input {} has no chassis output", v.name),
            ("output", Some("input")) => into_chassis.push(v.name.clone()),
            _ => {}
        }
    }
    (into_controller, into_chassis)
}

/// A strict master orders a coupled system by the declared feedthrough: the loop
/// chassis → controller → chassis must not be algebraic, neither at communication points
/// (`<Outputs>`) nor at initialization (`<InitialUnknowns>`, where OMSimulator reported
/// `Alg. loop (size 23/263)` before issue 12). The check is the one tests/tests/dependencies.rs
/// also uses, which in addition proves the declared dependencies true to the model's behaviour.
fn assert_no_algebraic_loop(chassis: &Fmu, controller: &Fmu) {
    fn component(fmu: &Fmu) -> Component<'_> {
        Component {
            name: fmu.description.model_identifier.as_str(),
            description: &fmu.description,
        }
    }
    if let Err(cycle) = check_no_algebraic_loop(component(chassis), component(controller)) {
        panic!("{cycle}");
    }
}

/// Run `fmu`'s DefaultExperiment under the strict rule, with the start values `set` sets in
/// Instantiated; the number of steps made and the notices logged.
fn run_default_experiment(
    fmu: &Arc<Fmu>,
    table: &mut StatusTable,
    set: impl FnOnce(&mut Strict),
) -> (usize, Vec<String>) {
    check_declared_dependencies(fmu);
    let (start, stop, step) = default_experiment(fmu);
    let outputs: Vec<ModelVariable> = fmu.description.of_causality("output").cloned().collect();
    let mut strict = Strict::instantiate(fmu, table);
    strict.setup(start);
    set(&mut strict);
    strict.initialize();
    strict.read_outputs(&outputs);
    let steps = ((stop - start) / step).round() as usize;
    for index in 0..steps {
        strict.do_step(start + index as f64 * step, step);
        strict.read_outputs(&outputs);
    }
    let notices = strict.notices();
    strict.finish();
    (steps, notices)
}

#[test]
fn every_default_experiment_runs_under_a_strict_master() {
    let mut table = StatusTable::default();
    for name in [fmu_tests::LUFFING_WHEEL_LEG, CHASSIS, CONTROLLER] {
        let fmu = Fmu::open(name);
        let (steps, notices) = run_default_experiment(&fmu, &mut table, |_| {});
        assert!(steps > 0, "{name}: an empty DefaultExperiment");
        // What the model does with the importer's tolerance is said, with default logging.
        assert!(
            notices.iter().any(|n| n.contains("tolerance = 1e-4")),
            "{name}: {notices:?}"
        );
    }
    table.print("Strict master, DefaultExperiment of every FMU (tolerance 1e-4):");
}

/// MODEL.md §7.6 P2 (the paper's schedule read as cylinder speed, time clock) drives eight
/// cylinders onto their stroke stops: handled as designed, so every step answers fmi2OK, and
/// each arrival is still noted.
#[test]
fn stroke_stops_do_not_stop_a_strict_master() {
    let mut table = StatusTable::default();
    let fmu = Fmu::open(CHASSIS);
    let (_, notices) = run_default_experiment(&fmu, &mut table, |chassis| {
        chassis.set_real(
            &["drive.speed", "obstacle.height", "obstacle.x"],
            &[P1_SPEED, P1_HEIGHT, P1_OBSTACLE_X],
        );
        chassis.set_integer("legs.mode", 2);
        chassis.set_integer("legs.clock", 0);
    });
    let stops = notices.iter().filter(|n| n.contains("stroke stop")).count();
    assert_eq!(stops, 8, "{notices:?}");
    table.print("Strict master, P2 (stroke stops; chassis, tolerance 1e-4):");
}

/// MODEL.md §7.6 P1 (0.42 m/s, 100 mm trapezoid, first contact at 3.8 s) closed with the
/// controller without terrain preview: `P1c` of tools/src/scenarios.rs.
const P1_SPEED: f64 = 0.42;
const P1_HEIGHT: f64 = 0.1;
const P1_OBSTACLE_X: f64 = P1_SPEED * 3.8 + 0.0478;
const OBSTACLE_REALS: [&str; 4] = [
    "obstacle.height",
    "obstacle.x",
    "obstacle.topLength",
    "obstacle.rampAngle",
];

#[test]
fn the_closed_loop_p1_runs_under_a_strict_master() {
    let chassis_fmu = Fmu::open(CHASSIS);
    let controller_fmu = Fmu::open(CONTROLLER);
    check_declared_dependencies(&chassis_fmu);
    check_declared_dependencies(&controller_fmu);
    assert_no_algebraic_loop(&chassis_fmu, &controller_fmu);
    let (into_controller, into_chassis) = wiring(&chassis_fmu, &controller_fmu);
    let into_controller: Vec<&str> = into_controller.iter().map(String::as_str).collect();
    let into_chassis: Vec<&str> = into_chassis.iter().map(String::as_str).collect();
    let (start, stop, step) = default_experiment(&chassis_fmu);

    let mut chassis_table = StatusTable::default();
    let mut controller_table = StatusTable::default();
    let mut chassis = Strict::instantiate(&chassis_fmu, &mut chassis_table);
    let mut controller = Strict::instantiate(&controller_fmu, &mut controller_table);
    chassis.setup(start);
    controller.setup(start);
    chassis.set_real(
        &["drive.speed", "obstacle.height", "obstacle.x"],
        &[P1_SPEED, P1_HEIGHT, P1_OBSTACLE_X],
    );
    chassis.set_integer("legs.mode", 1);
    chassis.initialize();
    // The terrain preview's obstacle is the chassis' own (tools/src/leveling.rs).
    let obstacle = chassis.get_real(&OBSTACLE_REALS);
    controller.set_real(&OBSTACLE_REALS, &obstacle);
    let shape = chassis.get_integer("obstacle.shape");
    controller.set_integer("obstacle.shape", shape);
    let full_width = chassis.get_boolean("obstacle.fullWidth");
    controller.set_boolean("obstacle.fullWidth", full_width);
    controller.set_boolean("preview.enabled", false);
    controller.initialize();

    let pitch0 = chassis.get_real(&["joint.pitch"])[0];
    let mut peak_pitch: f64 = 0.0;
    let steps = ((stop - start) / step).round() as usize;
    for index in 0..steps {
        let time = start + index as f64 * step;
        if index > 0 {
            // Gauss–Seidel: the controller over [t_k−1, t_k], the chassis outputs at t_k in,
            // its commands out to the chassis, then the chassis from t_k.
            controller.do_step(time - step, step);
            let measured = chassis.get_real(&into_controller);
            controller.set_real(&into_controller, &measured);
            let commands = controller.get_real(&into_chassis);
            chassis.set_real(&into_chassis, &commands);
        }
        chassis.do_step(time, step);
        let pitch = chassis.get_real(&["joint.pitch"])[0];
        peak_pitch = peak_pitch.max((pitch - pitch0).abs().to_degrees());
    }
    chassis.finish();
    controller.finish();
    chassis_table.print("Strict master, closed loop P1 (chassis, tolerance 1e-4):");
    controller_table.print("Strict master, closed loop P1 (controller, tolerance 1e-4):");
    println!("closed loop P1: peak joint pitch {peak_pitch:.4}°");
    // docs/controller.md: the controller lowers P1's 12.99° (locked legs) by about 77 %.
    assert!(
        peak_pitch > 0.5 && peak_pitch < 0.5 * 12.99,
        "closed-loop P1 peak joint pitch {peak_pitch:.3}°"
    );
}

/// The rule is not "never warn": a result that may be wrong still answers fmi2Warning (the
/// probe warns at initialization when its gain is 0, the output then stays 0), in the
/// default-on `logStatusWarning`, so a strict master stops where the user must look.
#[test]
fn a_real_warning_still_answers_fmi2_warning() {
    let fmu = open_probe();
    let mut instance = fmu.instantiate("probe");
    assert_eq!(
        instance.setup_experiment(Some(STRICT_TOLERANCE), 0.0, None),
        Status::Ok
    );
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert_eq!(instance.set("gain", 0.0), Status::Ok);
    assert_eq!(instance.exit_initialization_mode(), Status::Warning);
    let warning = instance
        .messages()
        .into_iter()
        .find(|m| m.status == Status::Warning as i32)
        .expect("a warning message");
    assert_eq!(warning.category, "logStatusWarning");
    assert!(warning.text.contains("gain"), "{}", warning.text);
}

/// The sizes a Model Exchange master reads from the model description: the number of continuous
/// states (`<ModelStructure><Derivatives>`) and `numberOfEventIndicators`.
fn model_exchange_sizes(fmu: &Fmu) -> (usize, usize) {
    let states = fmu
        .description
        .root
        .child("ModelStructure")
        .and_then(|s| s.child("Derivatives"))
        .map_or(0, |d| d.children_named("Unknown").count());
    let indicators = fmu
        .description
        .root
        .attribute("numberOfEventIndicators")
        .map_or(0, |n| {
            n.parse()
                .unwrap_or_else(|_| panic!("numberOfEventIndicators {n:?}"))
        });
    (states, indicators)
}

/// The strict master's Model Exchange calls: every one must answer fmi2OK.
impl Strict<'_> {
    fn vector(&mut self, call: &'static str, count: usize) -> Vec<f64> {
        let (status, values) = match call {
            "fmi2GetContinuousStates" => self.instance.get_continuous_states(count),
            "fmi2GetDerivatives" => self.instance.get_derivatives(count),
            "fmi2GetEventIndicators" => self.instance.get_event_indicators(count),
            _ => self.instance.get_nominals(count),
        };
        self.ok(call, status);
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{}: {call} {values:?}",
            self.name
        );
        values
    }

    /// The event iteration (FMI 2.0.4 section 3.2.3): fmi2NewDiscreteStates until no new
    /// discrete states are needed; whether the states changed, and the next time event.
    fn event_iteration(&mut self) -> (bool, Option<f64>) {
        let mut changed = false;
        for _ in 0..16 {
            let (status, info) = self.instance.new_discrete_states();
            self.ok("fmi2NewDiscreteStates", status);
            assert_eq!(info.terminate_simulation, fmi2::FALSE, "{}", self.name);
            changed |= info.values_of_continuous_states_changed != fmi2::FALSE;
            if info.new_discrete_states_needed == fmi2::FALSE {
                let next =
                    (info.next_event_time_defined != fmi2::FALSE).then_some(info.next_event_time);
                return (changed, next);
            }
        }
        panic!(
            "{}: the event iteration did not end in 16 rounds",
            self.name
        );
    }

    fn enter_continuous_time_mode(&mut self) {
        let status = self.instance.enter_continuous_time_mode();
        self.ok("fmi2EnterContinuousTimeMode", status);
    }
}

/// What one Model Exchange run saw.
struct ModelExchangeRun {
    steps: usize,
    state_events: usize,
    time_events: usize,
    notices: Vec<String>,
}

/// `fmu`'s DefaultExperiment in Model Exchange under the strict rule, with the start values
/// `set` sets in Instantiated: explicit Euler of `substeps` steps per communication interval,
/// the outputs read at every communication point, a state event where an event indicator
/// changes between > 0 and ≤ 0 (handled at the end of the step that crossed), a time event at
/// `nextEventTime` (the step shortened to it).
fn run_model_exchange(
    fmu: &Arc<Fmu>,
    table: &mut StatusTable,
    substeps: usize,
    set: impl FnOnce(&mut Strict),
) -> ModelExchangeRun {
    check_declared_dependencies(fmu);
    let (start, stop, interval) = default_experiment(fmu);
    let (nx, nz) = model_exchange_sizes(fmu);
    assert!(
        nx > 0,
        "{}: no continuous states",
        fmu.description.model_identifier
    );
    let outputs: Vec<ModelVariable> = fmu.description.of_causality("output").cloned().collect();
    let mut strict = Strict::instantiate_as(fmu, fmi2::MODEL_EXCHANGE, table);
    strict.setup(start);
    set(&mut strict);
    strict.initialize();
    let nominals = strict.vector("fmi2GetNominalsOfContinuousStates", nx);
    assert!(nominals.iter().all(|n| *n > 0.0), "{nominals:?}");
    let (_, mut next_event) = strict.event_iteration();
    strict.enter_continuous_time_mode();
    strict.read_outputs(&outputs);
    let h = interval / substeps as f64;
    let points = ((stop - start) / interval).round() as usize;
    let mut time = start;
    let mut run = ModelExchangeRun {
        steps: 0,
        state_events: 0,
        time_events: 0,
        notices: Vec::new(),
    };
    let mut z = strict.vector("fmi2GetEventIndicators", nz);
    for point in 1..=points {
        let target = start + point as f64 * interval;
        while time < target - 1e-9 * interval {
            let mut step = h.min(target - time);
            let timed = next_event.is_some_and(|t| t <= time + step);
            if let Some(t) = next_event.filter(|_| timed) {
                step = t - time;
            }
            let x = strict.vector("fmi2GetContinuousStates", nx);
            let dx = strict.vector("fmi2GetDerivatives", nx);
            time += step;
            let status = strict.instance.set_time(time);
            strict.ok("fmi2SetTime", status);
            let x: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + step * d).collect();
            let status = strict.instance.set_continuous_states(&x);
            strict.ok("fmi2SetContinuousStates", status);
            let (status, enter, terminate) = strict.instance.completed_integrator_step();
            strict.ok("fmi2CompletedIntegratorStep", status);
            assert!(!terminate, "{}: terminateSimulation", strict.name);
            run.steps += 1;
            let next_z = strict.vector("fmi2GetEventIndicators", nz);
            let crossed = z.iter().zip(&next_z).any(|(a, b)| (*a > 0.0) != (*b > 0.0));
            z = next_z;
            if crossed || timed || enter {
                let status = strict.instance.enter_event_mode();
                strict.ok("fmi2EnterEventMode", status);
                let (_, next) = strict.event_iteration();
                next_event = next;
                strict.enter_continuous_time_mode();
                z = strict.vector("fmi2GetEventIndicators", nz);
                run.state_events += usize::from(crossed);
                run.time_events += usize::from(timed);
            }
        }
        strict.read_outputs(&outputs);
    }
    run.notices = strict.notices();
    strict.finish();
    run
}

/// Every FMU that offers Model Exchange.
fn model_exchange_fmus() -> Vec<Arc<Fmu>> {
    [fmu_tests::LUFFING_WHEEL_LEG, CHASSIS, CONTROLLER]
        .into_iter()
        .map(Fmu::open)
        .filter(|fmu| fmu.description.root.child("ModelExchange").is_some())
        .collect()
}

#[test]
fn every_default_experiment_runs_in_model_exchange_under_a_strict_master() {
    let mut table = StatusTable::default();
    let fmus = model_exchange_fmus();
    assert!(!fmus.is_empty(), "no FMU offers Model Exchange");
    for fmu in &fmus {
        let name = &fmu.description.model_identifier;
        let run = run_model_exchange(fmu, &mut table, 10, |_| {});
        assert!(run.steps > 0, "{name}: an empty DefaultExperiment");
        // The importer's tolerance is the importer's: said once, fmi2OK.
        assert!(
            run.notices.iter().any(|n| n.contains("tolerance = 1e-4")),
            "{name}: {:?}",
            run.notices
        );
        println!(
            "{name}: {} Euler steps, {} state events, {} time events",
            run.steps, run.state_events, run.time_events
        );
    }
    table.print(
        "Strict master, Model Exchange, DefaultExperiment (explicit Euler, tolerance 1e-4):",
    );
}

/// The leg's cylinders driven onto their stroke stops under the importer's integration: each
/// arrival is a state event handled in Event Mode (the length put back onto the stop,
/// valuesOfContinuousStatesChanged), noted, and every call still answers fmi2OK.
#[test]
fn stroke_stops_in_model_exchange_do_not_stop_a_strict_master() {
    let mut table = StatusTable::default();
    let fmu = Fmu::open(fmu_tests::LUFFING_WHEEL_LEG);
    // Velocity mode: the drop cylinder reaches its maximum after 0.5 s, the lift cylinder
    // (resting on its maximum) leaves it and reaches its minimum.
    let run = run_model_exchange(&fmu, &mut table, 10, |leg| {
        leg.set_real(
            &["dropCylinder.velocity", "liftCylinder.velocity"],
            &[0.2, -0.2],
        );
    });
    let stops = run
        .notices
        .iter()
        .filter(|n| n.contains("reached its"))
        .count();
    assert!(run.state_events >= 2, "{} state events", run.state_events);
    assert_eq!(stops, 2, "{:?}", run.notices);
    table.print("Strict master, Model Exchange, the leg onto its stroke stops:");
}
