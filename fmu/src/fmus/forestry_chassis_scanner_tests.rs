//! The terrain scanner's outputs through the adapter (issue 18): exact heights on a plane, the
//! obstacle's shape, the noise's statistics, and reproducibility across FMU-state round trips.

use super::*;
use crate::fmi2::instance::fresh_model;
use crate::fmi2::snapshot::{decode, encode};
use crate::fmi2::{Access, Severity};

struct Quiet;

impl Diagnostics for Quiet {
    fn report(&mut self, _severity: Severity, _message: &str) {}
}

fn variable(name: &str) -> &'static Access<ForestryChassis> {
    match ForestryChassis::variables().by_name(name) {
        Some(v) => &v.access,
        None => panic!("no variable {name}"),
    }
}

fn get(model: &ForestryChassis, name: &str) -> f64 {
    match variable(name) {
        Access::Real(get, _) => get(model),
        _ => panic!("{name} is not Real"),
    }
}

fn set(model: &mut ForestryChassis, name: &str, value: f64) {
    match variable(name) {
        Access::Real(_, Some(set)) => set(model, value),
        _ => panic!("{name} is not a settable Real"),
    }
}

fn set_integer(model: &mut ForestryChassis, name: &str, value: i32) {
    match variable(name) {
        Access::Integer(_, Some(set)) => set(model, value),
        _ => panic!("{name} is not a settable Integer"),
    }
}

fn set_boolean(model: &mut ForestryChassis, name: &str, value: bool) {
    match variable(name) {
        Access::Boolean(_, Some(set)) => set(model, value),
        _ => panic!("{name} is not a settable Boolean"),
    }
}

/// Every scanner output, left line then right line, point 1 first.
fn scan(model: &ForestryChassis) -> Vec<f64> {
    ["left", "right"]
        .iter()
        .flat_map(|side| {
            (1..=SCANNER_POINTS).map(move |k| get(model, &format!("scanner.{side}.height[{k}]")))
        })
        .collect()
}

/// The world (x, y) of every scanner point from the wheel centres and the front frame's yaw.
fn points(model: &ForestryChassis) -> Vec<(f64, f64)> {
    let range = get(model, "scanner.range");
    let yaw = model.outputs.front_frame.yaw;
    [0, 1]
        .iter()
        .flat_map(|&wheel| {
            let centre = model.outputs.wheels[wheel].centre;
            (0..SCANNER_POINTS).map(move |k| {
                let ahead = range * k as f64 / 15.0;
                (centre.x + ahead * yaw.cos(), centre.y + ahead * yaw.sin())
            })
        })
        .collect()
}

fn initialized(configure: impl FnOnce(&mut ForestryChassis)) -> ForestryChassis {
    let mut model = fresh_model::<ForestryChassis>();
    configure(&mut model);
    model.initialize(&mut Quiet).unwrap();
    model.update_outputs();
    model
}

fn step(model: &mut ForestryChassis, count: usize) {
    for _ in 0..count {
        model.advance(0.0, 0.0075, &mut Quiet).unwrap();
    }
    model.update_outputs();
}

#[test]
fn on_a_plane_the_heights_are_the_planes_and_point_one_is_the_ground_under_the_wheel() {
    let (grade, cross) = (8f64.to_radians(), -5f64.to_radians());
    let mut model = initialized(|m| {
        set(m, "obstacle.height", 0.0);
        set(m, "terrain.grade", grade);
        set(m, "terrain.crossSlope", cross);
        set(m, "tyre.friction", 0.8);
        set(m, "tyre.corneringStiffness", 20_000.0);
        set(m, "scanner.range", 4.5);
    });
    step(&mut model, 100);
    let heights = scan(&model);
    for (height, (x, y)) in heights.iter().zip(points(&model)) {
        let plane = x * grade.tan() + y * cross.tan();
        assert!((height - plane).abs() < 1e-12, "{height} vs {plane}");
    }
    // The lines are 2 half-tracks apart across a cross slope, and rise along the grade.
    assert_eq!(heights[0], get(&model, "wheel[1].groundHeight"));
    assert_eq!(heights[16], get(&model, "wheel[2].groundHeight"));
    assert!(heights[15] - heights[0] > 4.4 * grade.tan());
}

/// The trapezoid of MODEL.md §6.3 from its parameters, written out independently.
fn trapezoid(x: f64, start: f64, height: f64, top: f64, ramp: f64) -> f64 {
    let run = height / ramp.tan();
    let along = x - start;
    if along <= 0.0 || along >= 2.0 * run + top {
        0.0
    } else if along < run {
        along * ramp.tan()
    } else if along <= run + top {
        height
    } else {
        (2.0 * run + top - along) * ramp.tan()
    }
}

#[test]
fn ahead_of_the_obstacle_the_profile_is_the_obstacles_shape_on_the_left_track_only() {
    // A half-width obstacle 1.2 m ahead of the front axle, scanned with 16 points over 1.6 m:
    // each scan samples the trapezoid at 0.107 m spacing.
    let mut model = initialized(|m| {
        set(m, "obstacle.x", 2.0);
        set_boolean(m, "obstacle.fullWidth", false);
        set(m, "scanner.range", 1.6);
    });
    let (start, height, top, ramp) = (2.0, 0.1, 0.15, 30f64.to_radians());
    let mut seen_top = false;
    for _ in 0..40 {
        step(&mut model, 5);
        let heights = scan(&model);
        for (k, (h, (x, _))) in heights.iter().zip(points(&model)).enumerate() {
            let expected = if k < SCANNER_POINTS {
                trapezoid(x, start, height, top, ramp)
            } else {
                0.0
            };
            assert!((h - expected).abs() < 1e-12, "point {k}: {h} vs {expected}");
            seen_top |= *h == height;
        }
    }
    assert!(seen_top, "the plateau was scanned");
}

#[test]
fn the_noise_has_the_set_rms_and_is_reproducible_across_state_round_trips() {
    let configure = |m: &mut ForestryChassis| {
        set(m, "obstacle.x", 2.0);
        set(m, "scanner.noise", 0.01);
        set_integer(m, "scanner.noiseSeed", 42);
    };
    let mut noisy = initialized(configure);
    let mut exact = initialized(|m| set(m, "obstacle.x", 2.0));
    let mut errors = Vec::new();
    for _ in 0..150 {
        step(&mut noisy, 1);
        step(&mut exact, 1);
        errors.extend(scan(&noisy).iter().zip(scan(&exact)).map(|(n, e)| n - e));
    }
    // The noise does not change the dynamics.
    assert_eq!(noisy.outputs, exact.outputs);
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    // 4800 samples: the standard error of the r.m.s. is about 1 %, of the mean 0.15 mm.
    assert!((rms - 0.01).abs() < 0.0005, "{rms}");
    assert!(mean.abs() < 0.0006, "{mean}");

    // fmi2GetFMUstate/SetFMUstate and Serialize/DeSerialize: the same scans, bit for bit.
    let saved = noisy.clone();
    let bytes = encode("{guid}", &noisy).unwrap();
    let run = |model: &mut ForestryChassis| -> Vec<u64> {
        (0..50)
            .flat_map(|_| {
                step(model, 1);
                scan(model).into_iter().map(f64::to_bits)
            })
            .collect()
    };
    let first = run(&mut noisy);
    let mut restored = saved;
    assert_eq!(run(&mut restored), first, "fmi2SetFMUstate");
    let mut deserialized: ForestryChassis = decode("{guid}", &bytes).unwrap();
    assert_eq!(run(&mut deserialized), first, "fmi2DeSerializeFMUstate");
    // Another seed, other noise; the same seed in a new instance, the same noise.
    let mut other = initialized(|m| {
        configure(m);
        set_integer(m, "scanner.noiseSeed", 43);
    });
    let mut again = initialized(configure);
    step(&mut other, 10);
    step(&mut again, 10);
    let mut reference = initialized(configure);
    step(&mut reference, 10);
    assert_ne!(scan(&other), scan(&reference));
    assert_eq!(scan(&again), scan(&reference));
}

#[test]
fn a_bad_scanner_range_is_refused_at_initialization_by_name() {
    let mut model = fresh_model::<ForestryChassis>();
    set(&mut model, "scanner.range", -1.0);
    match model.initialize(&mut Quiet) {
        Err(ModelError::Invalid(message)) => {
            assert!(message.contains("scanner.range"), "{message}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_default_scanner_does_not_change_the_dynamics() {
    let mut default = initialized(|m| set(m, "obstacle.x", 2.0));
    let mut long = initialized(|m| {
        set(m, "obstacle.x", 2.0);
        set(m, "scanner.range", 10.0);
        set(m, "scanner.noise", 0.05);
    });
    step(&mut default, 400);
    step(&mut long, 400);
    assert_eq!(default.outputs, long.outputs);
    assert_eq!(default.state, long.state);
}

#[test]
fn the_scan_is_computed_at_its_first_read_and_again_after_a_restore() {
    let configure = |m: &mut ForestryChassis| {
        set(m, "scanner.noise", 0.01);
        set_integer(m, "scanner.noiseSeed", 7);
    };
    let mut model = initialized(configure);
    step(&mut model, 20);
    // Issue 16: outputs that nobody reads cost nothing; the scan waits for its first reader.
    assert!(model.scan.get().is_none(), "computed with the outputs");
    let _ = get(&model, "drive.speed");
    assert!(model.scan.get().is_none(), "computed by another getter");
    let first = scan(&model);
    assert!(model.scan.get().is_some());
    // Written without the scan (zeros, whether read or not), restored, read before any step:
    // the same heights and noise, from the restored outputs and time.
    let bytes = encode("{guid}", &model).unwrap();
    let unread = initialized(configure);
    let mut unread_stepped = unread.clone();
    step(&mut unread_stepped, 20);
    assert_eq!(
        encode("{guid}", &unread_stepped).unwrap(),
        bytes,
        "bytes depend on reads"
    );
    let mut restored: ForestryChassis = decode("{guid}", &bytes).unwrap();
    restored.after_deserialize(None).unwrap();
    let bits = |values: Vec<f64>| values.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(scan(&restored)), bits(first));
}
