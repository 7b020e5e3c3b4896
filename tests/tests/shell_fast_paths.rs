//! The shell's per-call fast paths (issue 16: legality as bit masks, setter checks worked out
//! per variable, one table lookup per call) against what they replace, through the C API: the
//! values set and read must not depend on the order of the value references, on repeats, or on
//! how many are passed in one call, and a refused call must change nothing.

use fmu_tests::description::VariableType;
use fmu_tests::{Fmu, Instance, Status, LUFFING_WHEEL_LEG};

fn stepping_instance(name: &str) -> Instance {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate(name);
    instance.initialize(None);
    instance
}

fn vrs(instance: &Instance, names: &[&str]) -> Vec<u32> {
    names.iter().map(|name| instance.vr(name)).collect()
}

/// The leg's Real inputs (its six), in declaration order.
fn inputs(instance: &Instance) -> Vec<u32> {
    instance
        .fmu()
        .description
        .of_causality("input")
        .filter(|v| v.ty == VariableType::Real)
        .map(|v| v.value_reference)
        .collect()
}

#[test]
fn values_do_not_depend_on_the_order_or_repeats_of_the_value_references() {
    let mut forward = stepping_instance("forward");
    let mut backward = stepping_instance("backward");
    let mut one_by_one = stepping_instance("one by one");
    let all = inputs(&forward);
    // Velocities, the wheel force, the applied forces (the leg's declaration order).
    let values = [0.01, -0.02, 150.0, -1815.0, 2900.0, 2700.0];
    assert_eq!(all.len(), values.len());
    assert_eq!(forward.set_real(&all, &values), Status::Ok);
    let reversed: Vec<u32> = all.iter().rev().copied().collect();
    let reversed_values: Vec<f64> = values.iter().rev().copied().collect();
    assert_eq!(backward.set_real(&reversed, &reversed_values), Status::Ok);
    for (vr, value) in all.iter().zip(values) {
        assert_eq!(one_by_one.set_real(&[*vr], &[value]), Status::Ok);
    }
    // A repeated reference: the values are applied in order, so the last one stays.
    assert_eq!(
        one_by_one.set_real(&[all[0], all[0]], &[0.5, values[0]]),
        Status::Ok
    );
    for instance in [&mut forward, &mut backward, &mut one_by_one] {
        assert_eq!(instance.do_step(0.0, 0.01), Status::Ok);
    }
    let outputs = vrs(
        &forward,
        &[
            "liftCylinder.length",
            "dropCylinder.length",
            "liftCylinder.force",
            "dropCylinder.force",
            "wheel.x",
            "wheel.y",
        ],
    );
    let (status, reference) = forward.get_real(&outputs);
    assert_eq!(status, Status::Ok);
    for instance in [&mut backward, &mut one_by_one] {
        assert_eq!(instance.get_real(&outputs), (Status::Ok, reference.clone()));
    }
    // Read in another order, with repeats, and one at a time: the same values.
    let mixed: Vec<u32> = [5, 0, 3, 3, 1, 4, 2, 0]
        .iter()
        .map(|&i| outputs[i])
        .collect();
    let (status, read) = forward.get_real(&mixed);
    assert_eq!(status, Status::Ok);
    for (vr, value) in mixed.iter().zip(&read) {
        let index = outputs.iter().position(|o| o == vr).unwrap_or(usize::MAX);
        assert_eq!(value.to_bits(), reference[index].to_bits());
        assert_eq!(forward.get_real(&[*vr]), (Status::Ok, vec![*value]));
    }
    // The inputs read back as set, whatever way they were set.
    let (_, forward_inputs) = forward.get_real(&all);
    assert_eq!(forward_inputs, values);
    for instance in [&mut backward, &mut one_by_one] {
        assert_eq!(instance.get_real(&all), (Status::Ok, values.to_vec()));
    }
}

#[test]
fn a_refused_value_anywhere_in_the_call_changes_nothing() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let lift = fmu.vr("liftCylinder.appliedForce");
    let drop = fmu.vr("dropCylinder.appliedForce");
    let max_step = fmu.vr("solver.maxStep");
    let length = fmu.vr("liftCylinder.length");
    let unknown = u32::MAX;
    // (value references, values, what must be refused), each call on a fresh instance that
    // had 1000 N and 2000 N set.
    let cases: [(&[u32], &[f64], &str); 6] = [
        (&[lift, unknown], &[5.0, 6.0], "unknown value reference"),
        (&[unknown, lift], &[5.0, 6.0], "unknown value reference"),
        (&[lift, drop], &[5.0, f64::NAN], "not a finite number"),
        (&[lift, drop], &[f64::INFINITY, 6.0], "not a finite number"),
        (&[lift, length], &[5.0, 0.3], "cannot be set"),
        (&[drop, max_step], &[5.0, 1e-3], "cannot be set"),
    ];
    for (refs, values, reason) in cases {
        let mut instance = stepping_instance("refused");
        assert_eq!(
            instance.set_real(&[lift, drop], &[1000.0, 2000.0]),
            Status::Ok
        );
        assert_eq!(instance.set_real(refs, values), Status::Error, "{refs:?}");
        assert!(
            instance.log().dump().contains(reason),
            "{refs:?}: {}",
            instance.log().dump()
        );
        // fmi2GetReal is legal in the Error state: nothing of the refused call was applied.
        assert_eq!(
            instance.get_real(&[lift, drop]),
            (Status::Ok, vec![1000.0, 2000.0]),
            "{refs:?}"
        );
    }
}

#[test]
fn a_value_at_a_declared_bound_passes_and_one_beyond_it_is_refused() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let max_step = fmu.vr("solver.maxStep");
    for (value, status) in [
        (1e-6, Status::Ok),
        (1.0, Status::Ok),
        (1e-6 * (1.0 - 1e-12), Status::Error),
        (1.0 + 1e-12, Status::Error),
    ] {
        let mut instance = fmu.instantiate("bounds");
        assert_eq!(
            instance.set_real(&[max_step], &[value]),
            status,
            "{value:e}"
        );
        if status == Status::Error {
            assert!(instance.log().dump().contains("outside its range"));
        }
    }
}
