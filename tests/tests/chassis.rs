//! ForestryChassis through the C ABI, as an importer drives it: the default scenario with start
//! values only, independence of the communication step, bad start values refused at the right
//! moment with the variable named, and ignored leg inputs reported.

use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";

/// One row of tests/data/reference_peaks.json (MODEL.md §11), the table the unit and the fmpy
/// tests read too: (run, speed m/s, `legs.mode`, obstacle height m, peak joint pitch deg), and
/// the tolerance (deg).
type ReferenceRun = (String, f64, i32, f64, f64);

fn reference_runs() -> (Vec<ReferenceRun>, f64) {
    let table: serde_json::Value =
        serde_json::from_str(include_str!("../data/reference_peaks.json"))
            .unwrap_or_else(|e| panic!("tests/data/reference_peaks.json: {e}"));
    let number = |value: &serde_json::Value, key: &str| {
        value[key]
            .as_f64()
            .unwrap_or_else(|| panic!("reference_peaks.json: {key} missing in {value}"))
    };
    let runs = table["runs"]
        .as_array()
        .unwrap_or_else(|| panic!("reference_peaks.json: no runs"))
        .iter()
        .map(|run| {
            (
                run["run"].as_str().unwrap_or_default().to_owned(),
                number(run, "speed"),
                number(run, "legs_mode") as i32,
                number(run, "obstacle_height"),
                number(run, "peak_joint_pitch_deg"),
            )
        })
        .collect();
    (runs, number(&table, "tolerance_deg"))
}

/// The reference peak (deg) of the §11 run `name`, and the tolerance.
fn reference_peak(name: &str) -> (f64, f64) {
    let (runs, tolerance) = reference_runs();
    let peak = runs
        .iter()
        .find(|run| run.0 == name)
        .unwrap_or_else(|| panic!("{name} is not in reference_peaks.json"))
        .4;
    (peak, tolerance)
}

/// Peak joint pitch (deg, max |ψ(t) − ψ(0)| over the communication points) and peak |joint roll|
/// (deg) of a 15 s run with communication step `step`; `joint.pitch` is also returned every
/// `sample` seconds so that runs with different steps can be compared at common instants.
struct Run {
    peak_pitch: f64,
    peak_roll: f64,
    sampled_pitch: Vec<f64>,
}

fn run(setup: impl FnOnce(&mut Instance), step: f64, stop: f64, sample: f64) -> Run {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("chassis");
    instance.initialize_with(Some(stop), setup);
    let pitch_vr = instance.vr("joint.pitch");
    let roll_vr = instance.vr("joint.roll");
    let read = |instance: &mut Instance| {
        let (status, values) = instance.get_real(&[pitch_vr, roll_vr]);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        (values[0], values[1])
    };
    let (pitch0, _) = read(&mut instance);
    let steps = (stop / step).round() as usize;
    let every = (sample / step).round() as usize;
    let mut result = Run {
        peak_pitch: 0.0,
        peak_roll: 0.0,
        sampled_pitch: vec![pitch0],
    };
    for index in 0..steps {
        let status = instance.do_step(index as f64 * step, step);
        assert!(
            matches!(status, Status::Ok | Status::Warning),
            "step {index}: {status:?} {}",
            instance.log().dump()
        );
        let (pitch, roll) = read(&mut instance);
        assert!(pitch.is_finite() && roll.is_finite());
        result.peak_pitch = result.peak_pitch.max((pitch - pitch0).abs().to_degrees());
        result.peak_roll = result.peak_roll.max(roll.abs().to_degrees());
        if (index + 1) % every == 0 {
            result.sampled_pitch.push(pitch);
        }
    }
    result
}

fn set_integer(instance: &mut Instance, name: &str, value: i32) -> Status {
    let vr = instance.vr(name);
    instance.set_integer(&[vr], &[value])
}

#[test]
fn the_default_scenario_with_start_values_only_is_p3() {
    let result = run(|_| {}, 0.0075, 15.0, 0.0075);
    // MODEL.md §11, P3 ("wheel" reading, distance clock).
    let (expected, tolerance) = reference_peak("P3");
    assert!(
        (result.peak_pitch - expected).abs() < tolerance,
        "peak joint pitch {:.4}° vs MODEL.md §11 {expected}°",
        result.peak_pitch
    );
    assert!(
        result.peak_roll < 0.01,
        "joint roll {:.2e}°",
        result.peak_roll
    );
}

#[test]
fn results_do_not_depend_on_the_communication_step() {
    // FC-3DOF (legs locked): compare joint pitch every 30 ms (a multiple of all three steps).
    let locked = |instance: &mut Instance| {
        assert_eq!(set_integer(instance, "legs.mode", 0), Status::Ok);
    };
    let runs: Vec<Run> = [0.0075, 0.0025, 0.015]
        .iter()
        .map(|&step| run(locked, step, 15.0, 0.03))
        .collect();
    let reference = &runs[0];
    for other in &runs[1..] {
        assert_eq!(reference.sampled_pitch.len(), other.sampled_pitch.len());
        let largest = reference
            .sampled_pitch
            .iter()
            .zip(&other.sampled_pitch)
            .map(|(a, b)| (a - b).abs().to_degrees())
            .fold(0.0, f64::max);
        assert!(
            largest < 0.1,
            "joint pitch differs by {largest:.4}° between communication steps"
        );
    }
    let (expected, tolerance) = reference_peak("P1");
    assert!(
        (reference.peak_pitch - expected).abs() < tolerance,
        "P1 peak {:.4}° vs MODEL.md §11 {expected}°",
        reference.peak_pitch
    );
}

#[test]
fn every_reference_run_reproduces_its_model_md_11_peak_through_the_c_api() {
    let (runs, tolerance) = reference_runs();
    for (name, speed, mode, height, expected) in runs {
        let result = run(
            |instance| {
                assert_eq!(set_integer(instance, "legs.mode", mode), Status::Ok);
                assert_eq!(instance.set("drive.speed", speed), Status::Ok);
                assert_eq!(instance.set("obstacle.height", height), Status::Ok);
                // MODEL.md §7.6: the front wheels reach the ramp at 3.8 s.
                assert_eq!(instance.set("obstacle.x", speed * 3.8 + 0.0478), Status::Ok);
            },
            0.0075,
            15.0,
            0.0075,
        );
        assert!(
            (result.peak_pitch - expected).abs() < tolerance,
            "{name}: peak joint pitch {:.4}° vs MODEL.md §11 {expected}° (tolerance {tolerance}°)",
            result.peak_pitch
        );
    }
}

#[test]
fn out_of_range_start_values_are_refused_naming_the_variable() {
    let fmu = Fmu::open(CHASSIS);
    for (name, value) in [
        ("obstacle.height", -0.1),
        ("legs.neutral.liftLength", 0.30),
        ("legs.neutral.dropLength", 0.30),
        ("obstacle.x", f64::NAN),
        ("tyre.radius", f64::INFINITY),
        ("terrain.grade", 1.0),
        ("terrain.crossSlope", f64::NAN),
    ] {
        let mut instance = fmu.instantiate("refused");
        assert_eq!(instance.setup_experiment(None, 0.0, Some(15.0)), Status::Ok);
        let status = instance.set(name, value);
        instance.assert_error(status, &[name]);
    }
    for (name, value) in [("legs.mode", 6), ("legs.clock", 2), ("obstacle.shape", -1)] {
        let mut instance = fmu.instantiate("refused");
        let status = set_integer(&mut instance, name, value);
        instance.assert_error(status, &[name, "enumeration"]);
    }
}

#[test]
fn inconsistent_parameters_are_refused_at_initialization() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("inconsistent");
    assert_eq!(instance.setup_experiment(None, 0.0, Some(15.0)), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    // Inside its declared range, but not below the tyre radius (0.1785 m).
    assert_eq!(instance.set("tyre.rollingResistance", 0.2), Status::Ok);
    let status = instance.exit_initialization_mode();
    instance.assert_error(status, &["tyre.rollingResistance", "tyre.radius"]);
}

fn set_text(instance: &mut Instance, name: &str, value: &str) -> Status {
    let vr = instance.vr(name);
    instance.set_string(&[vr], &[value])
}

/// The paper's obstacle as the example grid of the FMU's resources (`terrain.file` =
/// "obstacle.asc", resolved against the resources folder the importer passes) gives P1's peak
/// within 0.05° of the built-in obstacle under the contact rule a smooth surface has (each
/// penetration once: `tyre.contactRule` = 1; docs/chassis-model.md).
#[test]
fn the_papers_obstacle_as_the_example_grid_gives_p1s_peak() {
    let p1 = |instance: &mut Instance| {
        assert_eq!(set_integer(instance, "legs.mode", 0), Status::Ok);
    };
    let built_in = run(
        |instance| {
            p1(instance);
            assert_eq!(set_integer(instance, "tyre.contactRule", 1), Status::Ok);
        },
        0.0075,
        15.0,
        0.0075,
    );
    let grid = run(
        |instance| {
            p1(instance);
            assert_eq!(instance.set("obstacle.height", 0.0), Status::Ok);
            assert_eq!(
                set_text(instance, "terrain.file", "obstacle.asc"),
                Status::Ok
            );
        },
        0.0075,
        15.0,
        0.0075,
    );
    println!(
        "P1 through the C API: built-in obstacle {:.4}°, as the example grid {:.4}°",
        built_in.peak_pitch, grid.peak_pitch
    );
    assert!(
        (built_in.peak_pitch - grid.peak_pitch).abs() < 0.05,
        "{} vs {}",
        built_in.peak_pitch,
        grid.peak_pitch
    );
}

#[test]
fn bad_terrain_input_is_refused_naming_it() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("missing grid");
    assert_eq!(instance.setup_experiment(None, 0.0, Some(1.0)), Status::Ok);
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert_eq!(
        set_text(&mut instance, "terrain.file", "no-such-file.asc"),
        Status::Ok
    );
    let status = instance.exit_initialization_mode();
    instance.assert_error(status, &["terrain.file", "no-such-file.asc"]);
    let mut instance = fmu.instantiate("roughness class");
    let status = set_integer(&mut instance, "terrain.roughness.class", 9);
    instance.assert_error(status, &["terrain.roughness.class", "enumeration"]);
}

/// A side slope (issue 13) through the C API: the load moves to the downhill (right) wheels as
/// the model-level statics say, and each wheel reports the plane's height below it.
#[test]
fn on_a_side_slope_the_load_moves_downhill() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("side slope");
    let slope = 10f64.to_radians();
    instance.initialize_with(Some(2.0), |instance| {
        for (name, value) in [
            ("terrain.crossSlope", slope),
            ("obstacle.height", 0.0),
            ("drive.speed", 0.0),
            ("tyre.friction", 0.8),
            ("tyre.corneringStiffness", 20_000.0),
        ] {
            assert_eq!(instance.set(name, value), Status::Ok, "{name}");
        }
    });
    for index in 0..200 {
        let status = instance.do_step(f64::from(index) * 0.01, 0.01);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    }
    let transfer = instance.real("stability.lateralLoadTransfer");
    // Model level: −0.1434 against the rigid −(h/b)·tan φ = −0.1424 (docs/chassis-model.md).
    assert!((transfer + 0.1434).abs() < 0.002, "{transfer}");
    // The ground rises to the left (+y); the wheels stand 2·0.735 m apart along the slope, so
    // 2·0.735·cos φ apart horizontally.
    let left = instance.real("wheel[1].groundHeight");
    let right = instance.real("wheel[2].groundHeight");
    let across = (left - right) / slope.tan();
    assert!(
        (across - 1.47 * slope.cos()).abs() < 0.002,
        "{left} {right}"
    );
}

/// Inputs the chosen `legs.mode` ignores are handled as designed: fmi2OK, and one notice in the
/// default-on `logNotices` (docs/fmi-shell.md, "Statuses").
#[test]
fn leg_inputs_outside_external_mode_are_reported_once() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("ignored");
    instance.initialize(Some(1.0));
    assert_eq!(
        instance.set("leg[1].liftCylinder.velocity", -0.05),
        Status::Ok
    );
    for index in 0..10 {
        let status = instance.do_step(index as f64 * 0.01, 0.01);
        assert_eq!(
            status,
            Status::Ok,
            "step {index}: {}",
            instance.log().dump()
        );
    }
    let notices: Vec<_> = instance
        .messages()
        .into_iter()
        .filter(|m| m.category == "logNotices" && m.text.contains("ignored"))
        .collect();
    assert_eq!(notices.len(), 1, "{}", instance.log().dump());
    assert_eq!(notices[0].status, Status::Ok as i32);
}

/// The applied cylinder forces outside `legs.mode` = 5 are ignored with one notice; in force
/// mode, applied forces that do not hold the legs at t0 are a notice naming the holding forces,
/// and the holding forces applied then keep every step fmi2OK with the legs still.
#[test]
fn applied_cylinder_forces_are_reported_and_the_holding_forces_hold() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("ignored forces");
    instance.initialize(Some(1.0));
    assert_eq!(
        instance.set("leg[2].dropCylinder.appliedForce", 3000.0),
        Status::Ok
    );
    for index in 0..5 {
        assert_eq!(instance.do_step(index as f64 * 0.01, 0.01), Status::Ok);
    }
    let ignored = instance
        .messages()
        .into_iter()
        .filter(|m| {
            m.category == "logNotices" && m.text.contains("appliedForce inputs are ignored")
        })
        .count();
    assert_eq!(ignored, 1, "{}", instance.log().dump());

    let mut force = fmu.instantiate("force legs");
    force.initialize_with(Some(1.0), |i| {
        let mode = i.vr("legs.mode");
        assert_eq!(i.set_integer(&[mode], &[5]), Status::Ok);
    });
    let unheld = force
        .messages()
        .into_iter()
        .filter(|m| m.category == "logNotices" && m.text.contains("do not hold them"))
        .count();
    assert_eq!(unheld, 1, "{}", force.log().dump());
    let cylinders: Vec<String> = (1..=4)
        .flat_map(|leg| ["liftCylinder", "dropCylinder"].map(|c| format!("leg[{leg}].{c}")))
        .collect();
    let forces: Vec<String> = cylinders.iter().map(|c| format!("{c}.force")).collect();
    let lengths: Vec<String> = cylinders.iter().map(|c| format!("{c}.length")).collect();
    let held = force.reals(&forces.iter().map(String::as_str).collect::<Vec<_>>());
    let start = force.reals(&lengths.iter().map(String::as_str).collect::<Vec<_>>());
    for (cylinder, value) in cylinders.iter().zip(&held) {
        assert!(*value > 1000.0, "{cylinder}.force = {value}");
        assert_eq!(
            force.set(&format!("{cylinder}.appliedForce"), *value),
            Status::Ok
        );
    }
    for index in 0..100 {
        let status = force.do_step(index as f64 * 0.0075, 0.0075);
        assert_eq!(status, Status::Ok, "{}", force.log().dump());
    }
    let end = force.reals(&lengths.iter().map(String::as_str).collect::<Vec<_>>());
    for ((name, a), b) in lengths.iter().zip(&start).zip(&end) {
        assert!((a - b).abs() < 1e-6, "{name}: {a} -> {b}");
    }
}

/// An FMU state of a force-mode run (the leg block of the state, the straddling sub-step) set
/// back, and one serialized and deserialized, go on bit for bit as the run it came from.
#[test]
fn a_force_mode_state_round_trip_continues_bit_for_bit() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fmu.instantiate("force legs state");
    instance.initialize_with(Some(3.0), |i| {
        let mode = i.vr("legs.mode");
        assert_eq!(i.set_integer(&[mode], &[5]), Status::Ok);
    });
    let names: Vec<String> = (1..=4)
        .flat_map(|leg| {
            ["liftCylinder", "dropCylinder"].map(|c| format!("leg[{leg}].{c}.lengthRate"))
        })
        .chain(["rearFrame.az".to_owned(), "joint.pitch".to_owned()])
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    // Slack cylinders: the legs swing from t0, every leg coordinate moves.
    let step = 0.001;
    for index in 0..50 {
        assert_eq!(instance.do_step(index as f64 * step, step), Status::Ok);
    }
    let (status, state) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok);
    let bytes = instance.serialize(state);
    let run = |instance: &mut fmu_tests::Instance| -> Vec<u64> {
        let mut trace = Vec::new();
        for index in 50..120 {
            assert_eq!(instance.do_step(index as f64 * step, step), Status::Ok);
            trace.extend(instance.reals(&names).iter().map(|v| v.to_bits()));
        }
        trace
    };
    let first = run(&mut instance);
    assert_eq!(instance.set_fmu_state(state), Status::Ok);
    let again = run(&mut instance);
    let (status, restored) = instance.deserialize(&bytes);
    assert_eq!(status, Status::Ok);
    assert_eq!(instance.set_fmu_state(restored), Status::Ok);
    let deserialized = run(&mut instance);
    assert!(first.iter().any(|&bits| f64::from_bits(bits).abs() > 1e-3));
    assert_eq!(first, again);
    assert_eq!(first, deserialized);
    let (mut state, mut restored) = (state, restored);
    assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
    assert_eq!(instance.free_fmu_state(&mut restored), Status::Ok);
}
