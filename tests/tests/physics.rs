//! The physics through the C ABI: constant cylinder velocities drive the leg from its neutral
//! pose to each pose of MODEL.md §10 (`test_vectors.json`), where lengths, angles, wheel
//! position, Jacobian and wheel velocity must equal the oracle (§2.2, §3.4) to 1e-12 absolute
//! plus 1e-9 relative.

use fmu_tests::oracle::{close, test_vectors, TestVector};
use fmu_tests::{Fmu, Instance, Status, LUFFING_WHEEL_LEG};

const ABSOLUTE: f64 = 1e-12;
const RELATIVE: f64 = 1e-9;
const DURATION: f64 = 1.0;
const STEPS: usize = 64; // 1/64 s is exact in binary, so the last point is exactly 1 s

fn check(instance: &mut Instance, name: &str, expected: f64, context: &str) {
    let actual = instance.real(name);
    assert!(
        close(actual, expected, ABSOLUTE, RELATIVE),
        "{context}: {name} = {actual:.15e}, oracle {expected:.15e} (difference {:.3e})",
        actual - expected
    );
}

fn check_pose(instance: &mut Instance, vector: &TestVector, context: &str) {
    check(
        instance,
        "liftCylinder.length",
        vector.metres("L1"),
        context,
    );
    check(
        instance,
        "dropCylinder.length",
        vector.metres("L2"),
        context,
    );
    check(instance, "theta1", vector.radians("theta1_deg"), context);
    check(instance, "theta2", vector.radians("theta2_deg"), context);
    check(instance, "gamma", vector.radians("gamma_deg"), context);
    check(instance, "phi", vector.radians("phi_deg"), context);
    check(instance, "wheel.x", vector.metres("Fx"), context);
    check(instance, "wheel.y", vector.metres("Fy"), context);
    check(instance, "jacobian.x_lift", vector.raw("dFx_dL1"), context);
    check(instance, "jacobian.y_lift", vector.raw("dFy_dL1"), context);
    check(instance, "jacobian.x_drop", vector.raw("dFx_dL2"), context);
    check(instance, "jacobian.y_drop", vector.raw("dFy_dL2"), context);
}

fn is_neutral(vector: &TestVector) -> bool {
    vector.raw("L1") == 250.0 && vector.raw("L2") == 380.0
}

#[test]
fn the_initial_outputs_are_the_neutral_pose() {
    let vectors = test_vectors();
    let neutral = vectors
        .iter()
        .find(|v| is_neutral(v))
        .expect("the (250, 380) vector");
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate("neutral");
    instance.initialize(None);
    check_pose(&mut instance, neutral, "after initialization");
    check(&mut instance, "wheel.vx", 0.0, "at rest");
    check(&mut instance, "wheel.vy", 0.0, "at rest");
}

#[test]
fn constant_velocities_reach_every_test_pose() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let vectors = test_vectors();
    assert_eq!(vectors.len(), 10);
    for vector in &vectors {
        let (lift_start, drop_start) = (0.25, 0.38);
        let lift_velocity = (vector.metres("L1") - lift_start) / DURATION;
        let drop_velocity = (vector.metres("L2") - drop_start) / DURATION;
        let context = format!("pose ({}, {}) mm", vector.raw("L1"), vector.raw("L2"));
        let mut instance = fmu.instantiate(&context);
        instance.initialize(None);
        assert_eq!(
            instance.set("liftCylinder.velocity", lift_velocity),
            Status::Ok
        );
        assert_eq!(
            instance.set("dropCylinder.velocity", drop_velocity),
            Status::Ok
        );
        let step = DURATION / STEPS as f64;
        for index in 0..STEPS {
            let status = instance.do_step(index as f64 * step, step);
            assert!(
                matches!(status, Status::Ok | Status::Warning),
                "{context}: step {index}: {status:?}\n{}",
                instance.log().dump()
            );
        }
        check_pose(&mut instance, vector, &context);

        // Strictly inside the strokes the cylinders still move at the end: Ḟ = J·L̇ (§3.4).
        let at_a_stop = [150.0, 250.0].contains(&vector.raw("L1"))
            || [320.0, 480.0].contains(&vector.raw("L2"));
        if !at_a_stop {
            let vx = vector.raw("dFx_dL1") * lift_velocity + vector.raw("dFx_dL2") * drop_velocity;
            let vy = vector.raw("dFy_dL1") * lift_velocity + vector.raw("dFy_dL2") * drop_velocity;
            check(&mut instance, "wheel.vx", vx, &context);
            check(&mut instance, "wheel.vy", vy, &context);
        }
    }
}

/// A stroke stop is handled as designed (docs/fmi-shell.md, "Statuses"): every step answers
/// fmi2OK, and the arrival is still logged once, in `logNotices`, with the default logging
/// (`loggingOn = false`, nothing switched on).
#[test]
fn a_cylinder_stops_at_its_stroke_limit_answers_ok_and_notes_it_once() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate("stroke stop");
    instance.initialize(None);
    // From 0.25 m at −0.2 m/s the lift cylinder reaches 0.15 m after 0.5 s, then rests there.
    assert_eq!(instance.set("liftCylinder.velocity", -0.2), Status::Ok);
    let step = 0.0075;
    for index in 0..200 {
        let status = instance.do_step(index as f64 * step, step);
        assert_eq!(
            status,
            Status::Ok,
            "step {index}: {}",
            instance.log().dump()
        );
    }
    assert_eq!(instance.real("liftCylinder.length"), 0.15);
    assert_eq!(instance.real("dropCylinder.length"), 0.38);
    let notices: Vec<_> = instance
        .messages()
        .into_iter()
        .filter(|m| m.category == "logNotices")
        .collect();
    assert_eq!(
        notices.len(),
        1,
        "one notice per stop event; log:\n{}",
        instance.log().dump()
    );
    assert_eq!(notices[0].status, Status::Ok as i32);
    assert!(
        notices[0].text.contains("liftCylinder") && notices[0].text.contains("stop"),
        "{}",
        notices[0].text
    );
}

#[test]
fn a_massless_leg_at_rest_holds_the_wheel_load_with_the_static_cylinder_forces() {
    // MODEL.md §4.4 / §10.3: F1 = N·∂y/∂L1, F2 = N·∂y/∂L2 for a vertical load N = 1815 N.
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    for vector in test_vectors() {
        let context = format!("pose ({}, {}) mm", vector.raw("L1"), vector.raw("L2"));
        let mut instance = fmu.instantiate(&context);
        instance.initialize_with(None, |i| {
            for (name, value) in [
                ("liftCylinder.length0", vector.metres("L1")),
                ("dropCylinder.length0", vector.metres("L2")),
                ("leg.mass", 0.0),
                ("rotaryStructure.mass", 0.0),
                ("wheel.force.y", -1815.0),
            ] {
                assert_eq!(
                    i.set(name, value),
                    Status::Ok,
                    "{context}: {name}: {}",
                    i.log().dump()
                );
            }
        });
        check(
            &mut instance,
            "liftCylinder.force",
            vector.raw("F1_hold"),
            &context,
        );
        check(
            &mut instance,
            "dropCylinder.force",
            vector.raw("F2_hold"),
            &context,
        );
        assert_eq!(instance.do_step(0.0, 0.1), Status::Ok);
        check(
            &mut instance,
            "liftCylinder.force",
            vector.raw("F1_hold"),
            &context,
        );
        check(
            &mut instance,
            "dropCylinder.force",
            vector.raw("F2_hold"),
            &context,
        );
    }
}
