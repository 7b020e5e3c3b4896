//! FMU states carry the parameters (issue 20): a state saved from an instance whose every
//! parameter has a non-default start value, restored into an instance with the default ones
//! (in the same process, and after the library was dlclosed and dlopened again), must make
//! every getter — parameters, calculated parameters, inputs, outputs, locals — answer as in the
//! saved instance, and the restored instance must then step exactly as the saved one. The replay
//! tests of fmu_state.rs restore into instances with the same defaults, so a snapshot that
//! forgot a parameter would pass them.

use fmu_tests::description::{ModelVariable, VariableType};
use fmu_tests::{Fmu, Instance, Status};

const PACKAGED: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];
const STEP: f64 = 0.01;
const STEPS_BEFORE: usize = 20;
const STEPS_AFTER: usize = 20;

/// A start value different from the default, inside the declared range: Reals moved by 10⁻⁴ of
/// their magnitude (or of the range next to zero: small, so that the changed set stays a
/// plausible vehicle near the validated defaults); Integers and enumerations by one; Booleans flipped. The changed set must still be consistent (the test
/// fails, naming the variable, if the FMU refuses it).
fn changed_value(variable: &ModelVariable) -> Option<Changed> {
    let start = variable.start.as_deref()?;
    match variable.ty {
        VariableType::Real => {
            let start: f64 = start.parse().ok()?;
            let (min, max) = (
                variable.min.unwrap_or(f64::NEG_INFINITY),
                variable.max.unwrap_or(f64::INFINITY),
            );
            let step = if start != 0.0 {
                1e-4 * start.abs()
            } else if max.is_finite() && min.is_finite() {
                1e-4 * (max - min)
            } else {
                1e-4
            };
            let up = start + step;
            let value = if up <= max { up } else { start - step };
            (value >= min && value != start).then_some(Changed::Real(value))
        }
        VariableType::Integer | VariableType::Enumeration => {
            // Down by one where that stays in range (an enumeration's items are 0, 1, …).
            let start: i32 = start.parse().ok()?;
            let max = variable.max.map_or(i32::MAX, |m| m as i32);
            let min = variable.min.map_or(0, |m| m as i32);
            let value = if start > min { start - 1 } else { start + 1 };
            (value <= max).then_some(Changed::Integer(value))
        }
        VariableType::Boolean => Some(Changed::Boolean(start != "true" && start != "1")),
        VariableType::String => None,
    }
}

#[derive(Debug, Clone, Copy)]
enum Changed {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

fn set_changed(instance: &mut Instance, variable: &ModelVariable, value: Changed) -> Status {
    let vr = [variable.value_reference];
    match value {
        Changed::Real(v) => instance.set_real(&vr, &[v]),
        Changed::Integer(v) => instance.set_integer(&vr, &[v]),
        Changed::Boolean(v) => instance.set_boolean(&vr, &[i32::from(v)]),
    }
}

/// The parameters an importer may give start values, with a changed value each.
fn changed_parameters(fmu: &Fmu) -> Vec<(ModelVariable, Changed)> {
    fmu.description
        .variables
        .iter()
        .filter(|v| v.causality == "parameter" && v.settable_before_initialization())
        .filter_map(|v| changed_value(v).map(|c| (v.clone(), c)))
        .collect()
}

/// Every variable's value as bits, by type, in declaration order (names kept for messages).
fn every_value(instance: &mut Instance) -> Vec<(String, u64)> {
    let variables = instance.fmu().description.variables.clone();
    let mut values = Vec::with_capacity(variables.len());
    for variable in &variables {
        let vr = [variable.value_reference];
        let bits = match variable.ty {
            VariableType::Real => {
                let (status, v) = instance.get_real(&vr);
                assert_eq!(status, Status::Ok, "{}", variable.name);
                v[0].to_bits()
            }
            VariableType::Integer | VariableType::Enumeration => {
                let (status, v) = instance.get_integer(&vr);
                assert_eq!(status, Status::Ok, "{}", variable.name);
                v[0] as u64
            }
            VariableType::Boolean => {
                let (status, v) = instance.get_boolean(&vr);
                assert_eq!(status, Status::Ok, "{}", variable.name);
                v[0] as u64
            }
            VariableType::String => {
                let (status, v) = instance.get_string(&vr);
                assert_eq!(status, Status::Ok, "{}", variable.name);
                v[0].bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
                    (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
                })
            }
        };
        values.push((variable.name.clone(), bits));
    }
    values
}

fn assert_same_values(saved: &[(String, u64)], restored: &[(String, u64)], what: &str) {
    assert_eq!(saved.len(), restored.len());
    let differing: Vec<&str> = saved
        .iter()
        .zip(restored)
        .filter(|(a, b)| a.1 != b.1)
        .map(|(a, _)| a.0.as_str())
        .collect();
    assert!(
        differing.is_empty(),
        "{what}: differ after the restore: {differing:?}"
    );
}

/// Steps `count` times from `time`, returning every value after each step.
fn run(instance: &mut Instance, time: f64, count: usize) -> Vec<Vec<(String, u64)>> {
    (0..count)
        .map(|index| {
            let status = instance.do_step(time + index as f64 * STEP, STEP);
            assert!(
                matches!(status, Status::Ok | Status::Warning),
                "{status:?}: {}",
                instance.log().dump()
            );
            every_value(instance)
        })
        .collect()
}

/// The instance with every changed start value, after `STEPS_BEFORE` steps; the serialized
/// state there; every value there; and every value over the next `STEPS_AFTER` steps.
struct Saved {
    bytes: Vec<u8>,
    values: Vec<(String, u64)>,
    continued: Vec<Vec<(String, u64)>>,
}

fn save_with_changed_parameters(fmu: &std::sync::Arc<Fmu>) -> Saved {
    let changed = changed_parameters(fmu);
    assert!(
        !changed.is_empty(),
        "{}: no parameter to change",
        fmu.description.model_identifier
    );
    let mut instance = fmu.instantiate("changed parameters");
    instance.initialize_with(None, |instance| {
        for (variable, value) in &changed {
            let status = set_changed(instance, variable, *value);
            assert_eq!(
                status,
                Status::Ok,
                "{} = {value:?}: {}",
                variable.name,
                instance.log().dump()
            );
        }
    });
    run(&mut instance, 0.0, STEPS_BEFORE);
    let (status, mut state) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    let bytes = instance.serialize(state);
    assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
    let values = every_value(&mut instance);
    let continued = run(&mut instance, STEPS_BEFORE as f64 * STEP, STEPS_AFTER);
    // The changed start values are really in effect (else the test would prove nothing).
    let defaults = {
        let mut default = fmu.instantiate("defaults");
        default.initialize(None);
        every_value(&mut default)
    };
    for (variable, _) in &changed {
        let index = fmu
            .description
            .variables
            .iter()
            .position(|v| v.name == variable.name)
            .unwrap_or_else(|| panic!("{} vanished", variable.name));
        assert_ne!(
            values[index].1, defaults[index].1,
            "{}: the changed start value of {} did not take",
            fmu.description.model_identifier, variable.name
        );
    }
    Saved {
        bytes,
        values,
        continued,
    }
}

/// A default instance (initialized with the default start values) into which `bytes` are
/// restored: every value, then the next steps, must be the saved instance's.
fn check_restored_into_default(fmu: &std::sync::Arc<Fmu>, saved: &Saved, what: &str) {
    let mut instance = fmu.instantiate("default, restored");
    instance.initialize(None);
    let (status, mut state) = instance.deserialize(&saved.bytes);
    assert_eq!(status, Status::Ok, "{what}: {}", instance.log().dump());
    assert_eq!(
        instance.set_fmu_state(state),
        Status::Ok,
        "{what}: {}",
        instance.log().dump()
    );
    assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
    assert_same_values(&saved.values, &every_value(&mut instance), what);
    let continued = run(&mut instance, STEPS_BEFORE as f64 * STEP, STEPS_AFTER);
    for (step, (a, b)) in saved.continued.iter().zip(&continued).enumerate() {
        assert_same_values(a, b, &format!("{what}, step {step} after the restore"));
    }
}

#[test]
fn a_restored_state_brings_its_parameters_into_a_default_instance() {
    for name in PACKAGED {
        let fmu = Fmu::open(name);
        let saved = save_with_changed_parameters(&fmu);
        check_restored_into_default(&fmu, &saved, &format!("{name}, same library"));
    }
}

#[test]
fn a_restored_state_brings_its_parameters_after_dlclose_and_dlopen() {
    for name in PACKAGED {
        let saved = {
            let fmu = Fmu::open(name);
            save_with_changed_parameters(&fmu)
        };
        // Every instance and the library handle are gone: the next open loads it afresh.
        let fmu = Fmu::open(name);
        check_restored_into_default(&fmu, &saved, &format!("{name}, reloaded library"));
    }
}
