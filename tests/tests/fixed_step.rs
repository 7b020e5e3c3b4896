//! `solver.mode` = fixedStep through the C API (issue 16, real time): P3 at 1 ms with an input
//! changed before every step, as a hardware-in-the-loop rig runs it; its peak against the
//! default mode's; bit-for-bit replay from a serialized FMU state in a fresh instance (which
//! brings the mode with it); an unknown mode refused.

use std::sync::Arc;

use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
const RIG_STEP: f64 = 0.001;
const PAPER_STEP: f64 = 0.0075;
const FIXED: i32 = 1;

fn started(fmu: &Arc<Fmu>, name: &str, mode: Option<i32>) -> Instance {
    let mut instance = fmu.instantiate(name);
    instance.initialize_with(None, |i| {
        if let Some(mode) = mode {
            let vr = i.vr("solver.mode");
            assert_eq!(i.set_integer(&[vr], &[mode]), Status::Ok);
        }
    });
    instance
}

/// Steps `first..first + count` of `step`, `drive.speed` alternating by 10⁻⁹ m/s before each
/// (a closed loop's pattern of calls); joint.pitch's bits after each.
fn run(instance: &mut Instance, first: usize, count: usize, step: f64) -> Vec<u64> {
    let speed = instance.vr("drive.speed");
    let pitch = instance.vr("joint.pitch");
    let mut trace = Vec::with_capacity(count);
    for index in first..first + count {
        let value = if index % 2 == 0 { 0.42 + 1e-9 } else { 0.42 };
        assert_eq!(instance.set_real(&[speed], &[value]), Status::Ok);
        let status = instance.do_step(index as f64 * step, step);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        let (status, values) = instance.get_real(&[pitch]);
        assert_eq!(status, Status::Ok);
        trace.extend(values.iter().map(|v| v.to_bits()));
    }
    trace
}

/// max |pitch − pitch(0)| on the 7.5 ms points of a trace in steps of `step` (deg).
fn peak_on_paper_points(initial: f64, trace: &[u64], step: f64) -> f64 {
    let every = (PAPER_STEP / step).round() as usize;
    trace
        .iter()
        .skip(every - 1)
        .step_by(every)
        .map(|bits| (f64::from_bits(*bits) - initial).abs().to_degrees())
        .fold(0.0, f64::max)
}

#[test]
fn p3_in_fixed_steps_through_the_c_api_keeps_the_peak_and_replays_bit_for_bit() {
    let fmu = Fmu::open(CHASSIS);
    let mut default = started(&fmu, "default", None);
    let pitch = default.vr("joint.pitch");
    let initial = default.get_real(&[pitch]).1[0];
    let default_trace = run(&mut default, 0, 2000, PAPER_STEP);
    default.free();
    let default_peak = peak_on_paper_points(initial, &default_trace, PAPER_STEP);

    let mut fixed = started(&fmu, "fixed", Some(FIXED));
    // 3.8 s in: the front wheels reach the obstacle.
    let before = 3800;
    let head = run(&mut fixed, 0, before, RIG_STEP);
    let (status, mut state) = fixed.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", fixed.log().dump());
    let bytes = fixed.serialize(state);
    assert_eq!(fixed.free_fmu_state(&mut state), Status::Ok);
    let tail = run(&mut fixed, before, 15000 - before, RIG_STEP);
    fixed.free();
    let whole: Vec<u64> = head.iter().chain(&tail).copied().collect();
    let fixed_peak = peak_on_paper_points(initial, &whole, RIG_STEP);
    // docs/chassis-model.md, fixed-step mode: within 0.05° of the default (model-level test).
    assert!(
        (fixed_peak - default_peak).abs() < 0.05,
        "fixed 1 ms {fixed_peak}° against the default's {default_peak}°"
    );

    // A fresh instance in the default mode takes the fixed mode from the deserialized state.
    let mut restored = started(&fmu, "restored", None);
    let (status, mut copy) = restored.deserialize(&bytes);
    assert_eq!(status, Status::Ok, "{}", restored.log().dump());
    assert_eq!(restored.set_fmu_state(copy), Status::Ok);
    assert_eq!(restored.free_fmu_state(&mut copy), Status::Ok);
    let mode = restored.vr("solver.mode");
    assert_eq!(restored.get_integer(&[mode]).1, vec![FIXED]);
    assert_eq!(
        run(&mut restored, before, 15000 - before, RIG_STEP),
        tail,
        "after fmi2DeSerializeFMUstate in a fresh instance"
    );
    restored.free();
}

#[test]
fn an_unknown_solver_mode_is_refused() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("unknown mode");
    let vr = instance.vr("solver.mode");
    assert_ne!(instance.set_integer(&[vr], &[2]), Status::Ok);
    assert_eq!(instance.get_integer(&[vr]).1, vec![0]);
    instance.free();
}

/// Sets `names` = `values` in initialization mode and exits it: the exit's status.
fn exit_with(instance: &mut Instance, integers: &[(&str, i32)], reals: &[(&str, f64)]) -> Status {
    assert_eq!(instance.setup_experiment(Some(1e-6), 0.0, None), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    for (name, value) in integers {
        let vr = instance.vr(name);
        assert_eq!(instance.set_integer(&[vr], &[*value]), Status::Ok);
    }
    for (name, value) in reals {
        let vr = instance.vr(name);
        assert_eq!(instance.set_real(&[vr], &[*value]), Status::Ok);
    }
    instance.exit_initialization_mode()
}

/// Fixed RK4 sub-steps too long for the force-driven legs' end stops (docs/chassis-model.md,
/// "Fixed-step mode") are refused at initialization with the parameter named; a short enough
/// `solver.maxStep` starts and steps at 1 ms, and the fixed mode says once that the importer's
/// tolerance is not used.
#[test]
fn force_legs_in_fixed_steps_need_a_short_max_step() {
    let fmu = Fmu::open(CHASSIS);
    let mut refused = fmu.instantiate("fixed force 7.5 ms");
    let status = exit_with(
        &mut refused,
        &[("solver.mode", FIXED), ("legs.mode", 5)],
        &[],
    );
    assert_eq!(status, Status::Error, "{}", refused.log().dump());
    assert!(
        refused
            .messages()
            .iter()
            .any(|m| m.text.contains("solver.maxStep") && m.text.contains("0.38 ms")),
        "{}",
        refused.log().dump()
    );
    refused.free();

    let mut accepted = fmu.instantiate("fixed force 0.25 ms");
    let status = exit_with(
        &mut accepted,
        &[("solver.mode", FIXED), ("legs.mode", 5)],
        &[("solver.maxStep", 0.00025)],
    );
    assert_eq!(status, Status::Ok, "{}", accepted.log().dump());
    let notices = accepted
        .messages()
        .iter()
        .filter(|m| m.text.contains("tolerance") && m.text.contains("is not used"))
        .count();
    assert_eq!(notices, 1, "{}", accepted.log().dump());
    for index in 0..200 {
        let status = accepted.do_step(index as f64 * RIG_STEP, RIG_STEP);
        assert_eq!(status, Status::Ok, "{}", accepted.log().dump());
    }
    // The slack legs fold onto their stops: the lift cylinder leaves its neutral 250 mm.
    let lift = accepted.vr("leg[1].liftCylinder.length");
    let (status, length) = accepted.get_real(&[lift]);
    assert_eq!(status, Status::Ok);
    println!("leg[1].liftCylinder.length after 0.2 s: {:?} m", length);
    assert!(length.iter().all(|l| (l - 0.25).abs() > 1e-3), "{length:?}");
    accepted.free();
}
