//! Initial unknowns read in Initialization Mode (FMI 2.0.4 §3.2.1: between
//! `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode` a master may read the outputs
//! and calculated parameters, computed from the values set so far; a strict master such as
//! OMSimulator orders the coupled FMUs' initialization by `<InitialUnknowns>` and reads them
//! there). What a getter answers in Initialization Mode must be what it answers right after
//! `fmi2ExitInitializationMode`, bit for bit, and must follow a value set in between.

use fmu_tests::description::VariableType;
use fmu_tests::{Fmu, Instance, Status};

const PACKAGED: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

/// Every Real output and calculated parameter of `fmu`, by value reference.
fn initial_unknowns(fmu: &Fmu) -> Vec<(String, u32)> {
    fmu.description
        .variables
        .iter()
        .filter(|v| v.ty == VariableType::Real)
        .filter(|v| v.causality == "output" || v.causality == "calculatedParameter")
        .map(|v| (v.name.clone(), v.value_reference))
        .collect()
}

fn read(instance: &mut Instance, unknowns: &[(String, u32)]) -> Vec<f64> {
    let vrs: Vec<u32> = unknowns.iter().map(|(_, vr)| *vr).collect();
    let (status, values) = instance.get_real(&vrs);
    assert_eq!(status, Status::Ok);
    values
}

/// In Initialization Mode with `set` applied: the values read there, then after
/// `fmi2ExitInitializationMode`.
fn before_and_after(fmu_name: &str, set: impl FnOnce(&mut Instance)) -> (Vec<f64>, Vec<f64>) {
    let fmu = Fmu::open(fmu_name);
    let unknowns = initial_unknowns(&fmu);
    assert!(!unknowns.is_empty(), "{fmu_name}: no Real initial unknowns");
    let mut instance = fmu.instantiate("initialization-mode");
    assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    set(&mut instance);
    let during = read(&mut instance, &unknowns);
    // Read twice: the provisional initialization is cached, and reading does not change it.
    assert_eq!(
        read(&mut instance, &unknowns)
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>(),
        during.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(instance.exit_initialization_mode(), Status::Ok);
    let after = read(&mut instance, &unknowns);
    for ((name, _), (d, a)) in unknowns.iter().zip(during.iter().zip(&after)) {
        assert_eq!(
            d.to_bits(),
            a.to_bits(),
            "{fmu_name}: {name} is {d} in Initialization Mode but {a} after it"
        );
    }
    (during, after)
}

#[test]
fn initial_unknowns_read_in_initialization_mode_are_the_initialized_values() {
    for name in PACKAGED {
        before_and_after(name, |_| {});
    }
}

#[test]
fn the_chassis_equilibrium_follows_a_value_set_in_initialization_mode() {
    let (default, _) = before_and_after("ForestryChassis", |_| {});
    let (heavier, _) = before_and_after("ForestryChassis", |instance| {
        // Read once before the change: the cache must not outlive it.
        let z = instance.vr("rearFrame.z");
        let (status, _) = instance.get_real(&[z]);
        assert_eq!(status, Status::Ok);
        assert_eq!(instance.set("rearFrame.mass", 900.0), Status::Ok);
    });
    assert_ne!(default, heavier, "a heavier rear frame settles lower");
}

#[test]
fn knowns_that_cannot_be_initialized_are_noticed_and_refused_at_exit() {
    let fmu = Fmu::open("LuffingWheelLeg");
    let unknowns = initial_unknowns(&fmu);
    let mut instance = fmu.instantiate("initialization-mode");
    assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    // The stroke moved below the start length (0.25 m): each setter accepts its value, the
    // combination cannot be initialized.
    assert_eq!(instance.set("liftCylinder.maxLength", 0.2), Status::Ok);
    let before = instance.messages().len();
    read(&mut instance, &unknowns);
    read(&mut instance, &unknowns);
    let notices: Vec<String> = instance.messages()[before..]
        .iter()
        .filter(|m| m.category == "logNotices" && m.text.contains("cannot be computed"))
        .map(|m| m.text.clone())
        .collect();
    assert_eq!(
        notices.len(),
        1,
        "one notice until a setter changes the knowns: {notices:?}"
    );
    assert!(notices[0].contains("liftCylinder"), "{}", notices[0]);
    assert_eq!(instance.exit_initialization_mode(), Status::Error);
}
