//! The declared `<ModelStructure>` against what the FMUs do, through the C ABI (issue 12,
//! point 3): for every FMU, "numerically observed ⊆ declared".
//!
//! * `<Outputs>`: at several communication points (after initialization, after steps of the
//!   default experiment; the chassis in every legs.mode) each input is perturbed on a copy of
//!   the state (fmi2GetFMUstate/fmi2SetFMUstate) and every output read again without an
//!   fmi2DoStep; an output that changes (any bit) depends directly on that input.
//! * `<InitialUnknowns>`: on fresh instances, each initial known (input, parameter with
//!   initial="exact") is perturbed in Initialization Mode and every initial unknown read after
//!   fmi2ExitInitializationMode, compared with an unperturbed instance of the same
//!   configuration (the chassis in every legs.mode).
//! * The closed loop chassis ⇄ controller, wired by name, has no algebraic loop with the
//!   declared dependencies, neither at communication points nor at initialization.
//!
//! The counts (declared vs observed pairs) are printed: `cargo test --release -p fmu-tests
//! --test dependencies -- --nocapture`.

use std::collections::BTreeSet;
use std::sync::Arc;

use fmu_tests::dependencies::{
    algebraic_loop, check_no_algebraic_loop, connections_by_name, is_known, Component, Connection,
    Phase, Structure,
};
use fmu_tests::description::{ModelVariable, VariableType};
use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
const CONTROLLER: &str = "LevelingController";
const LEG: &str = "LuffingWheelLeg";

/// (unknown, known) pairs.
type Pairs = BTreeSet<(String, String)>;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

fn start_value(variable: &ModelVariable) -> Option<Value> {
    let start = variable.start.as_deref()?;
    Some(match variable.ty {
        VariableType::Real => Value::Real(start.parse().ok()?),
        VariableType::Integer | VariableType::Enumeration => Value::Integer(start.parse().ok()?),
        VariableType::Boolean => Value::Boolean(start == "true" || start == "1"),
        VariableType::String => return None,
    })
}

/// Values near `current` to try, in order (within the variable's range): a Real moves by 1 % of
/// its magnitude (at least 0.01), then by 100 times less (the chassis' equilibrium does not
/// converge 2.5 mm off the neutral lift length), an integer or enumeration by one item, a
/// Boolean flips.
fn perturbations(variable: &ModelVariable, current: Value) -> Vec<Value> {
    let within =
        |v: f64| variable.min.is_none_or(|min| v >= min) && variable.max.is_none_or(|max| v <= max);
    match current {
        Value::Real(v) => {
            let delta = 0.01 * v.abs().max(1.0);
            [v + delta, v - delta, v + delta / 100.0, v - delta / 100.0]
                .into_iter()
                .filter(|x| within(*x))
                .map(Value::Real)
                .collect()
        }
        Value::Integer(v) => [v + 1, v - 1]
            .into_iter()
            .filter(|x| within(f64::from(*x)))
            .map(Value::Integer)
            .collect(),
        Value::Boolean(v) => vec![Value::Boolean(!v)],
    }
}

fn set(instance: &mut Instance, name: &str, value: Value) -> Status {
    let vr = instance.vr(name);
    match value {
        Value::Real(v) => instance.set_real(&[vr], &[v]),
        Value::Integer(v) => instance.set_integer(&[vr], &[v]),
        Value::Boolean(v) => instance.set_boolean(&[vr], &[i32::from(v)]),
    }
}

/// Every variable of `names`, read with the getter of its type, as raw bits (exact, NaN-safe).
fn read_bits(instance: &mut Instance, variables: &[ModelVariable]) -> Vec<u64> {
    variables
        .iter()
        .map(|variable| {
            let vr = variable.value_reference;
            let (status, bits) = match variable.ty {
                VariableType::Real => {
                    let (status, values) = instance.get_real(&[vr]);
                    (status, values[0].to_bits())
                }
                VariableType::Integer | VariableType::Enumeration => {
                    let (status, values) = instance.get_integer(&[vr]);
                    (status, values[0] as u64)
                }
                VariableType::Boolean => {
                    let (status, values) = instance.get_boolean(&[vr]);
                    (status, values[0] as u64)
                }
                VariableType::String => (Status::Ok, 0),
            };
            assert_eq!(
                status,
                Status::Ok,
                "get {}: {}",
                variable.name,
                instance.log().dump()
            );
            bits
        })
        .collect()
}

fn changed(
    unknowns: &[ModelVariable],
    before: &[u64],
    after: &[u64],
    known: &str,
    into: &mut Pairs,
) {
    for ((unknown, b), a) in unknowns.iter().zip(before).zip(after) {
        if b != a {
            into.insert((unknown.name.clone(), known.to_owned()));
        }
    }
}

fn variables_where(fmu: &Fmu, keep: impl Fn(&ModelVariable) -> bool) -> Vec<ModelVariable> {
    fmu.description
        .variables
        .iter()
        .filter(|v| keep(v))
        .cloned()
        .collect()
}

/// The outputs that change when one input is perturbed at the current communication point, the
/// state restored before each perturbation and at the end.
fn observe_direct(instance: &mut Instance, into: &mut Pairs) {
    let fmu = Arc::clone(instance.fmu());
    let outputs = variables_where(&fmu, |v| v.causality == "output");
    let inputs = variables_where(&fmu, |v| v.causality == "input");
    let (status, mut saved) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    let baseline = read_bits(instance, &outputs);
    for input in &inputs {
        let (status, current) = instance.get_real(&[input.value_reference]);
        assert_eq!(status, Status::Ok);
        for value in perturbations(input, Value::Real(current[0])) {
            assert_eq!(instance.set_fmu_state(saved), Status::Ok);
            if set(instance, &input.name, value) == Status::Ok {
                let after = read_bits(instance, &outputs);
                changed(&outputs, &baseline, &after, &input.name, into);
                break;
            }
        }
    }
    assert_eq!(instance.set_fmu_state(saved), Status::Ok);
    assert_eq!(read_bits(instance, &outputs), baseline, "restored state");
    assert_eq!(instance.free_fmu_state(&mut saved), Status::Ok);
}

/// A fresh instance with `settings` (and `extra`) applied in Initialization Mode, initialized;
/// `None` when initialization refuses them.
fn initialized(
    fmu: &Arc<Fmu>,
    settings: &[(&str, Value)],
    extra: Option<(&str, Value)>,
) -> Option<Instance> {
    let mut instance = fmu.instantiate("dependencies");
    assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    for (name, value) in settings.iter().copied().chain(extra) {
        if set(&mut instance, name, value) != Status::Ok {
            return None;
        }
    }
    matches!(
        instance.exit_initialization_mode(),
        Status::Ok | Status::Warning
    )
    .then_some(instance)
}

/// What the initial unknowns depend on in the configuration `settings`: each initial known
/// perturbed on a fresh instance. Returns the knowns no perturbation could initialize with.
fn observe_initial(fmu: &Arc<Fmu>, settings: &[(&str, Value)], into: &mut Pairs) -> Vec<String> {
    let structure = Structure::of(&fmu.description).expect("structure");
    let unknowns = variables_where(fmu, |v| structure.initial_unknowns.contains_key(&v.name));
    let knowns = variables_where(fmu, |v| {
        is_known(v, Phase::Initialization)
            && matches!(v.causality.as_str(), "input" | "parameter")
            && v.variability != "constant"
    });
    let Some(mut base) = initialized(fmu, settings, None) else {
        panic!(
            "{}: the configuration {settings:?} does not initialize",
            fmu.description.model_identifier
        )
    };
    let baseline = read_bits(&mut base, &unknowns);
    let mut untested = Vec::new();
    for known in &knowns {
        let current = settings
            .iter()
            .find(|(name, _)| *name == known.name)
            .map(|(_, value)| *value)
            .or_else(|| start_value(known));
        let Some(current) = current else {
            untested.push(known.name.clone());
            continue;
        };
        let tested = perturbations(known, current).into_iter().any(|value| {
            let Some(mut instance) = initialized(fmu, settings, Some((&known.name, value))) else {
                return false;
            };
            let after = read_bits(&mut instance, &unknowns);
            changed(&unknowns, &baseline, &after, &known.name, into);
            true
        });
        if !tested {
            untested.push(known.name.clone());
        }
    }
    untested
}

/// `(declared pairs, violations)` of `observed` against the declared structure in `phase`.
fn check(fmu: &Fmu, phase: Phase, observed: &Pairs) -> (usize, Vec<String>) {
    let structure = Structure::of(&fmu.description).expect("structure");
    let knowns = fmu
        .description
        .variables
        .iter()
        .filter(|v| is_known(v, phase))
        .count();
    let declared: usize = structure
        .unknowns(phase)
        .values()
        .map(|d| d.as_ref().map_or(knowns, BTreeSet::len))
        .sum();
    let violations = observed
        .iter()
        .filter(|(unknown, known)| !structure.declares(phase, unknown, known))
        .map(|(unknown, known)| format!("{unknown} changes with {known}"))
        .collect();
    (declared, violations)
}

/// The declared pairs never observed, grouped by known: `known: unknowns`.
fn declared_unobserved(fmu: &Fmu, phase: Phase, observed: &Pairs) -> Vec<String> {
    let structure = Structure::of(&fmu.description).expect("structure");
    let mut by_known: std::collections::BTreeMap<String, Vec<String>> = Default::default();
    for (unknown, declared) in structure.unknowns(phase) {
        let knowns: Vec<String> = match declared {
            Some(knowns) => knowns.iter().cloned().collect(),
            None => fmu
                .description
                .variables
                .iter()
                .filter(|v| is_known(v, phase))
                .map(|v| v.name.clone())
                .collect(),
        };
        for known in knowns {
            if !observed.contains(&(unknown.clone(), known.clone())) {
                by_known.entry(known).or_default().push(unknown.clone());
            }
        }
    }
    by_known
        .into_iter()
        .map(|(known, unknowns)| format!("{known}: {} ({})", unknowns.len(), unknowns.join(" ")))
        .collect()
}

fn report(fmu: &Fmu, phase: Phase, observed: &Pairs, situations: &str) {
    let (declared, violations) = check(fmu, phase, observed);
    if std::env::var_os("DEPENDENCIES_VERBOSE").is_some() {
        for line in declared_unobserved(fmu, phase, observed) {
            println!("  declared, not observed: {line}");
        }
    }
    let list = match phase {
        Phase::CommunicationPoint => "<Outputs> output/input",
        Phase::Initialization => "<InitialUnknowns> unknown/known",
    };
    println!(
        "{}: {list} pairs declared {declared}, observed {} ({situations})",
        fmu.description.model_identifier,
        observed.len()
    );
    assert!(
        violations.is_empty(),
        "{}: under-declared {list} dependencies:\n{}",
        fmu.description.model_identifier,
        violations.join("\n")
    );
    assert!(
        !observed.is_empty(),
        "nothing observed: the perturbations do not reach the outputs"
    );
}

fn step(instance: &mut Instance, time: f64, step: f64) {
    let status = instance.do_step(time, step);
    assert!(
        matches!(status, Status::Ok | Status::Warning),
        "t = {time}: {status:?} {}",
        instance.log().dump()
    );
}

#[test]
fn leg_outputs_depend_on_no_more_than_declared() {
    let fmu = Fmu::open(LEG);
    let step_size = 0.01;
    let mut observed = Pairs::new();
    let mut states = 0;
    for actuation in [0, 1] {
        let mut instance = fmu.instantiate("leg");
        instance.initialize_with(None, |i| {
            assert_eq!(set(i, "actuation", Value::Integer(actuation)), Status::Ok);
        });
        let mut time = 0.0;
        for steps in [0, 50, 100] {
            for _ in 0..steps {
                for (name, value) in fmu_tests::run::inputs(time) {
                    assert_eq!(instance.set(name, value), Status::Ok);
                }
                // Force mode: a push that keeps the leg moving.
                for (name, value) in [
                    ("liftCylinder.appliedForce", 2500.0),
                    ("dropCylinder.appliedForce", -800.0),
                ] {
                    assert_eq!(instance.set(name, value), Status::Ok);
                }
                step(&mut instance, time, step_size);
                time += step_size;
            }
            observe_direct(&mut instance, &mut observed);
            states += 1;
        }
    }
    report(
        &fmu,
        Phase::CommunicationPoint,
        &observed,
        &format!("{states} states, both actuations"),
    );

    let mut initial = Pairs::new();
    for actuation in [0, 1] {
        // Off the stops, moving and loaded, so that every input can show in the outputs.
        let mut settings = vec![
            ("actuation", Value::Integer(actuation)),
            ("liftCylinder.length0", Value::Real(0.2)),
            ("dropCylinder.length0", Value::Real(0.4)),
            ("liftCylinder.appliedForce", Value::Real(2500.0)),
            ("dropCylinder.appliedForce", Value::Real(-800.0)),
        ];
        settings
            .extend(fmu_tests::run::inputs(0.3).map(|(name, value)| (name, Value::Real(value))));
        let untested = observe_initial(&fmu, &settings, &mut initial);
        println!("{LEG}: actuation {actuation}: knowns that no perturbation initialized with: {untested:?}");
    }
    report(&fmu, Phase::Initialization, &initial, "both actuations");
}

/// Small cylinder velocities that keep the legs inside their strokes for the run (legs.mode 1).
fn leg_velocities() -> Vec<(String, Value)> {
    (1..=4)
        .flat_map(|leg| {
            let sign = if leg % 2 == 0 { -1.0 } else { 1.0 };
            [
                (
                    format!("leg[{leg}].liftCylinder.velocity"),
                    Value::Real(0.004 * sign),
                ),
                (
                    format!("leg[{leg}].dropCylinder.velocity"),
                    Value::Real(-0.003 * sign),
                ),
            ]
        })
        .collect()
}

/// Cylinder forces near the static ones of MODEL.md §4.4 (4227 N, 3414 N at the neutral pose),
/// so that the force-driven legs (legs.mode 5) move only slowly over the checked steps.
fn leg_forces() -> Vec<(String, Value)> {
    (1..=4)
        .flat_map(|leg| {
            [
                (
                    format!("leg[{leg}].liftCylinder.appliedForce"),
                    Value::Real(4200.0),
                ),
                (
                    format!("leg[{leg}].dropCylinder.appliedForce"),
                    Value::Real(3400.0),
                ),
            ]
        })
        .collect()
}

#[test]
fn chassis_outputs_depend_on_no_more_than_declared_in_every_leg_mode() {
    let fmu = Fmu::open(CHASSIS);
    let step_size = 0.0075;
    let mut observed = Pairs::new();
    let mut initial = Pairs::new();
    let mut states = 0;
    for mode in 0..=5 {
        let moving = leg_velocities();
        let pushing = leg_forces();
        let mut settings: Vec<(&str, Value)> = vec![("legs.mode", Value::Integer(mode))];
        if mode == 1 {
            settings.extend(moving.iter().map(|(name, value)| (name.as_str(), *value)));
        }
        if mode == 5 {
            settings.extend(pushing.iter().map(|(name, value)| (name.as_str(), *value)));
        }
        let mut instance = initialized(&fmu, &settings, None).expect("initializes");
        let mut time = 0.0;
        // t = 0, before the obstacle (1.5 s), the front wheels on it (5 s); the force-driven
        // legs (held by forces near the static ones, not exactly) only over the first 0.3 s.
        let checkpoints: [usize; 3] = if mode == 5 {
            [0, 20, 20]
        } else {
            [0, 200, 467]
        };
        for steps in checkpoints {
            for _ in 0..steps {
                step(&mut instance, time, step_size);
                time += step_size;
            }
            observe_direct(&mut instance, &mut observed);
            states += 1;
        }
        let untested = observe_initial(&fmu, &settings, &mut initial);
        println!("{CHASSIS}: legs.mode {mode}: knowns that no perturbation initialized with: {untested:?}");
    }
    report(
        &fmu,
        Phase::CommunicationPoint,
        &observed,
        &format!("{states} states, legs.mode 0-5"),
    );
    report(&fmu, Phase::Initialization, &initial, "legs.mode 0-5");
    // The documented direct feedthrough is really there (docs/chassis-model.md).
    for (output, input) in [
        ("rearFrame.az", "drive.speed"),
        ("rearFrame.az", "leg[3].liftCylinder.velocity"),
        ("wheel[3].normalForce", "leg[1].dropCylinder.velocity"),
        ("leg[2].liftCylinder.force", "drive.speed"),
        ("rearFrame.az", "leg[4].dropCylinder.appliedForce"),
        (
            "leg[1].liftCylinder.lengthRate",
            "leg[1].liftCylinder.velocity",
        ),
    ] {
        assert!(
            observed.contains(&(output.to_owned(), input.to_owned())),
            "{output} does not change with {input}"
        );
    }
}

/// The controller in closed loop with the chassis (legs.mode = 1), exchanging by name each step
/// as tools/src/leveling.rs does; both observed at t = 0, 3 s and 6 s.
#[test]
fn controller_outputs_depend_on_no_more_than_declared() {
    let chassis_fmu = Fmu::open(CHASSIS);
    let controller_fmu = Fmu::open(CONTROLLER);
    let mut chassis =
        initialized(&chassis_fmu, &[("legs.mode", Value::Integer(1))], None).expect("chassis");
    let mut controller = initialized(&controller_fmu, &[], None).expect("controller");
    let to_controller = connections_by_name(
        Component {
            name: CHASSIS,
            description: &chassis_fmu.description,
        },
        Component {
            name: CONTROLLER,
            description: &controller_fmu.description,
        },
    );
    let to_chassis = connections_by_name(
        Component {
            name: CONTROLLER,
            description: &controller_fmu.description,
        },
        Component {
            name: CHASSIS,
            description: &chassis_fmu.description,
        },
    );
    let step_size = 0.0075;
    let mut observed = Pairs::new();
    let mut time = 0.0;
    for steps in [0, 400, 400] {
        for _ in 0..steps {
            for connection in &to_controller {
                let value = chassis.real(&connection.from.1);
                assert_eq!(controller.set(&connection.to.1, value), Status::Ok);
            }
            for connection in &to_chassis {
                let value = controller.real(&connection.from.1);
                assert_eq!(chassis.set(&connection.to.1, value), Status::Ok);
            }
            step(&mut chassis, time, step_size);
            step(&mut controller, time, step_size);
            time += step_size;
        }
        observe_direct(&mut controller, &mut observed);
    }
    report(
        &controller_fmu,
        Phase::CommunicationPoint,
        &observed,
        "3 closed-loop states",
    );
    let mut initial = Pairs::new();
    let untested = observe_initial(&controller_fmu, &[], &mut initial);
    println!("{CONTROLLER}: knowns that no perturbation initialized with: {untested:?}");
    // The controller starts at rest whatever it is given: nothing to observe, nothing declared.
    let (declared, violations) = check(&controller_fmu, Phase::Initialization, &initial);
    println!(
        "{CONTROLLER}: <InitialUnknowns> unknown/known pairs declared {declared}, observed {}",
        initial.len()
    );
    assert!(violations.is_empty(), "{violations:?}");
}

#[test]
fn the_closed_loop_has_no_algebraic_loop() {
    let chassis_fmu = Fmu::open(CHASSIS);
    let controller_fmu = Fmu::open(CONTROLLER);
    let chassis = Component {
        name: CHASSIS,
        description: &chassis_fmu.description,
    };
    let controller = Component {
        name: CONTROLLER,
        description: &controller_fmu.description,
    };
    // Every controller input reads a chassis output, every leg command drives a chassis input.
    let connections = connections_by_name(chassis, controller);
    let back = connections_by_name(controller, chassis);
    let inputs = controller_fmu.description.of_causality("input").count();
    assert_eq!(connections.len(), inputs, "{connections:?}");
    assert_eq!(back.len(), 8, "{back:?}");
    if let Err(cycle) = check_no_algebraic_loop(chassis, controller) {
        panic!("{cycle}");
    }
    // The check sees a loop where there is one: the controller's outputs depend on its inputs
    // and the chassis' accelerations on its leg velocities, so feeding rearFrame.az back to a
    // controller input closes one.
    let looped = [
        connections,
        back,
        vec![Connection {
            from: (CHASSIS.to_owned(), "rearFrame.az".to_owned()),
            to: (CONTROLLER.to_owned(), "rearFrame.vz".to_owned()),
        }],
    ]
    .concat();
    let cycle = algebraic_loop(&[chassis, controller], &looped, Phase::CommunicationPoint)
        .expect("structure");
    assert!(cycle.is_some_and(|c| c.iter().any(|n| n.ends_with("rearFrame.az"))));
    // At initialization the controller starts at rest whatever it reads: no loop there.
    let cycle =
        algebraic_loop(&[chassis, controller], &looped, Phase::Initialization).expect("structure");
    assert_eq!(cycle, None);
}
