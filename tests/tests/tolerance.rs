//! The importer's tolerance (fmi2SetupExperiment, issue 12 point 2), through the C ABI: every FMU
//! accepts any positive tolerance with fmi2OK and says in a notice what it does with it; the
//! chassis takes it as an upper bound of its step-error tolerance (a tighter one is used down to
//! the floor, a looser one keeps the validated default); the tolerance is instance state that
//! fmi2Reset restores and FMU states carry. `tolerance_table` (ignored) measures the table of
//! docs/chassis-model.md.

use std::time::Instant;

use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
/// docs/chassis-model.md: the validated default and the floor of the step-error tolerance.
const DEFAULT_TOLERANCE: f64 = 1e-5;
const TOLERANCE_FLOOR: f64 = 1e-10;

/// A MODEL.md §7.6 run: drive speed (m/s), `legs.mode`, `legs.clock`.
#[derive(Clone, Copy)]
struct Scenario {
    name: &'static str,
    speed: f64,
    mode: i32,
    clock: i32,
}

const P1: Scenario = Scenario {
    name: "P1",
    speed: 0.42,
    mode: 0,
    clock: 1,
};
const P3: Scenario = Scenario {
    name: "P3",
    speed: 0.42,
    mode: 3,
    clock: 1,
};
const P4: Scenario = Scenario {
    name: "P4",
    speed: 0.42,
    mode: 4,
    clock: 1,
};
const V1: Scenario = Scenario {
    name: "V1",
    speed: 2.0,
    mode: 0,
    clock: 1,
};

fn set_integer(instance: &mut Instance, name: &str, value: i32) {
    let vr = instance.vr(name);
    assert_eq!(instance.set_integer(&[vr], &[value]), Status::Ok);
}

/// Instantiate the chassis for `scenario` (100 mm trapezoid, first contact at 3.8 s) and set up
/// the experiment with `tolerance`, asserting fmi2OK; not yet initialized.
fn set_up(fmu: &std::sync::Arc<Fmu>, scenario: Scenario, tolerance: Option<f64>) -> Instance {
    let mut instance = fmu.instantiate(scenario.name);
    assert_eq!(
        instance.setup_experiment(tolerance, 0.0, None),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
    assert_eq!(instance.set("drive.speed", scenario.speed), Status::Ok);
    assert_eq!(instance.set("obstacle.height", 0.1), Status::Ok);
    assert_eq!(
        instance.set("obstacle.x", scenario.speed * 3.8 + 0.0478),
        Status::Ok
    );
    set_integer(&mut instance, "legs.mode", scenario.mode);
    set_integer(&mut instance, "legs.clock", scenario.clock);
    instance
}

fn initialize(instance: &mut Instance) {
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert_eq!(
        instance.exit_initialization_mode(),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
}

/// `joint.pitch` at every 7.5 ms communication point from t = `from` for `seconds`.
fn pitch_history(instance: &mut Instance, from: f64, seconds: f64) -> Vec<f64> {
    let step = 0.0075;
    let steps = (seconds / step).round() as usize;
    let mut history = vec![instance.real("joint.pitch")];
    for index in 0..steps {
        let status = instance.do_step(from + index as f64 * step, step);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        history.push(instance.real("joint.pitch"));
    }
    history
}

/// Peak joint pitch (deg): max over the communication points of |ψ(t) − ψ(0)| (MODEL.md §11).
fn peak(history: &[f64]) -> f64 {
    history
        .iter()
        .map(|p| (p - history[0]).abs().to_degrees())
        .fold(0.0, f64::max)
}

/// P1 through the first contact and the climb (6 s) at `tolerance`: the pitch history and the
/// notices logged.
fn p1(tolerance: Option<f64>) -> (Vec<f64>, Vec<String>) {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = set_up(&fmu, P1, tolerance);
    initialize(&mut instance);
    let history = pitch_history(&mut instance, 0.0, 6.0);
    let notices = instance
        .messages()
        .into_iter()
        .filter(|m| m.category == "logNotices")
        .map(|m| m.text)
        .collect();
    (history, notices)
}

fn bits(history: &[f64]) -> Vec<u64> {
    history.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn every_fmu_accepts_any_tolerance_with_ok_and_says_what_it_does_with_it() {
    for name in [fmu_tests::LUFFING_WHEEL_LEG, CHASSIS, "LevelingController"] {
        let fmu = Fmu::open(name);
        for tolerance in [1e-14, 1e-8, 1e-5, 1e-4, 1.0, 1e6] {
            let mut instance = fmu.instantiate("tolerance");
            assert_eq!(
                instance.setup_experiment(Some(tolerance), 0.0, None),
                Status::Ok,
                "{name}: {}",
                instance.log().dump()
            );
            let notes: Vec<String> = instance
                .messages()
                .into_iter()
                .filter(|m| m.category == "logNotices" && m.status == Status::Ok as i32)
                .map(|m| m.text)
                .collect();
            assert_eq!(notes.len(), 1, "{name}: {notes:?}");
            assert!(
                notes[0].contains(&format!("tolerance = {tolerance:e}")),
                "{name}: {}",
                notes[0]
            );
            if name == CHASSIS {
                assert!(notes[0].contains("step-error tolerance"), "{}", notes[0]);
            } else {
                assert!(notes[0].contains("not used"), "{name}: {}", notes[0]);
            }
            initialize(&mut instance);
            assert_eq!(instance.do_step(0.0, 0.0075), Status::Ok);
        }
    }
}

#[test]
fn a_looser_tolerance_keeps_the_validated_default_bit_for_bit() {
    let (default, _) = p1(None);
    for looser in [DEFAULT_TOLERANCE, 1e-4, 0.1] {
        let (history, notices) = p1(Some(looser));
        assert_eq!(bits(&history), bits(&default), "tolerance {looser:e}");
        assert!(
            notices
                .iter()
                .any(|n| n.contains(&format!("step-error tolerance {DEFAULT_TOLERANCE:e}"))),
            "{notices:?}"
        );
    }
}

#[test]
fn a_tighter_tolerance_is_used_down_to_the_floor() {
    let (default, _) = p1(None);
    let (tighter, notices) = p1(Some(1e-7));
    assert_ne!(bits(&tighter), bits(&default), "1e-7 changed nothing");
    assert!(
        notices
            .iter()
            .any(|n| n.contains("step-error tolerance 1e-7")),
        "{notices:?}"
    );
    // Still the same solution: within the 0.01° of the reference peaks (docs/chassis-model.md).
    assert!((peak(&tighter) - peak(&default)).abs() < 0.01);
    let (floor, _) = p1(Some(TOLERANCE_FLOOR));
    let (below, notices) = p1(Some(1e-13));
    assert_eq!(
        bits(&below),
        bits(&floor),
        "1e-13 is not clamped to the floor"
    );
    assert!(
        notices
            .iter()
            .any(|n| n.contains(&format!("step-error tolerance {TOLERANCE_FLOOR:e}"))),
        "{notices:?}"
    );
}

#[test]
fn the_last_setup_experiment_defines_the_tolerance() {
    let (default, _) = p1(None);
    let fmu = Fmu::open(CHASSIS);
    // 1e-7 first, then again without a tolerance: the default, bit for bit.
    let mut instance = set_up(&fmu, P1, Some(1e-7));
    assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
    initialize(&mut instance);
    assert_eq!(
        bits(&pitch_history(&mut instance, 0.0, 6.0)),
        bits(&default)
    );
}

#[test]
fn reset_restores_the_default_tolerance() {
    let (default, _) = p1(None);
    let fmu = Fmu::open(CHASSIS);
    let mut instance = set_up(&fmu, P1, Some(1e-7));
    initialize(&mut instance);
    let tight = pitch_history(&mut instance, 0.0, 6.0);
    assert_ne!(bits(&tight), bits(&default));
    assert_eq!(instance.reset(), Status::Ok);
    assert_eq!(instance.setup_experiment(None, 0.0, None), Status::Ok);
    assert_eq!(instance.set("obstacle.height", 0.1), Status::Ok);
    assert_eq!(instance.set("obstacle.x", 0.42 * 3.8 + 0.0478), Status::Ok);
    assert_eq!(instance.set("drive.speed", 0.42), Status::Ok);
    set_integer(&mut instance, "legs.mode", 0);
    set_integer(&mut instance, "legs.clock", 1);
    initialize(&mut instance);
    let after_reset = pitch_history(&mut instance, 0.0, 6.0);
    assert_eq!(bits(&after_reset), bits(&default));
}

#[test]
fn an_fmu_state_carries_the_tolerance() {
    let fmu = Fmu::open(CHASSIS);
    // A run at 1e-7, saved (serialized) at t = 0.
    let mut tight = set_up(&fmu, P1, Some(1e-7));
    initialize(&mut tight);
    let (status, state) = tight.get_fmu_state();
    assert_eq!(status, Status::Ok);
    let bytes = tight.serialize(state);
    let expected = pitch_history(&mut tight, 0.0, 6.0);
    // Restored into an instance set up without a tolerance: the run is the 1e-7 one.
    let mut other = set_up(&fmu, P1, None);
    initialize(&mut other);
    let (status, restored) = other.deserialize(&bytes);
    assert_eq!(status, Status::Ok, "{}", other.log().dump());
    assert_eq!(other.set_fmu_state(restored), Status::Ok);
    let replayed = pitch_history(&mut other, 0.0, 6.0);
    assert_eq!(bits(&replayed), bits(&expected));
}

/// The tolerance table of docs/chassis-model.md, through fmi2SetupExperiment: peak joint pitch
/// of P1, P3, P4 and V1 (15 s) and the wall time of the four runs (release build; the machine's
/// load shows in it). `cargo test --release -p fmu-tests --test tolerance -- --ignored
/// --nocapture`.
#[test]
#[ignore = "a measurement (about 10 s in release), not a check"]
fn tolerance_table() {
    let fmu = Fmu::open(CHASSIS);
    println!("| tolerance passed | P1 | P3 | P4 | V1 | wall time of the four runs (s) |");
    println!("|---|---|---|---|---|---|");
    let rows: [Option<f64>; 9] = [
        None,
        Some(1e-4),
        Some(1e-5),
        Some(1e-6),
        Some(1e-7),
        Some(1e-8),
        Some(1e-9),
        Some(1e-10),
        Some(1e-12),
    ];
    for tolerance in rows {
        let started = Instant::now();
        let peaks: Vec<String> = [P1, P3, P4, V1]
            .iter()
            .map(|&scenario| {
                let mut instance = set_up(&fmu, scenario, tolerance);
                initialize(&mut instance);
                format!("{:.4}", peak(&pitch_history(&mut instance, 0.0, 15.0)))
            })
            .collect();
        let label = tolerance.map_or("none".to_owned(), |t| format!("{t:e}"));
        println!(
            "| {label} | {} | {:.2} |",
            peaks.join(" | "),
            started.elapsed().as_secs_f64()
        );
    }
}
