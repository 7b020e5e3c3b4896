//! The whole-body vibration outputs through the adapter: they are part of the FMU state (saved,
//! restored, serialized), start from zero after a reset, and the seat parameters reach them.

use super::*;
use crate::fmi2::instance::fresh_model;
use crate::fmi2::snapshot::{decode, encode};
use crate::fmi2::{Access, Severity};

struct Quiet;

impl Diagnostics for Quiet {
    fn report(&mut self, _severity: Severity, _message: &str) {}
}

const COMFORT_OUTPUTS: [&str; 10] = [
    "comfort.seat.awx",
    "comfort.seat.awy",
    "comfort.seat.awz",
    "comfort.seat.av",
    "comfort.seat.vdvz",
    "comfort.seat.mtvvz",
    "comfort.frontFrame.awz",
    "comfort.rearFrame.awz",
    "comfort.frontFrame.mtvvz",
    "comfort.rearFrame.mtvvz",
];

fn get(model: &ForestryChassis, name: &str) -> f64 {
    match ForestryChassis::variables()
        .by_name(name)
        .map(|v| &v.access)
    {
        Some(Access::Real(get, _)) => get(model),
        _ => panic!("no Real variable {name}"),
    }
}

fn set(model: &mut ForestryChassis, name: &str, value: f64) {
    match ForestryChassis::variables()
        .by_name(name)
        .map(|v| &v.access)
    {
        Some(Access::Real(_, Some(set))) => set(model, value),
        _ => panic!("no settable Real variable {name}"),
    }
}

/// The default FMU (P3) with the obstacle where the paper's P1 meets it, initialized.
fn initialized() -> ForestryChassis {
    let mut model = fresh_model::<ForestryChassis>();
    set(&mut model, "obstacle.x", 0.42 * 3.8 + 0.0478);
    model.initialize(&mut Quiet).unwrap();
    model.update_outputs();
    model
}

fn steps(model: &mut ForestryChassis, count: usize) -> Vec<[u64; 10]> {
    (0..count)
        .map(|_| {
            model.advance(0.0, 0.0075, &mut Quiet).unwrap();
            model.update_outputs();
            COMFORT_OUTPUTS.map(|name| get(model, name).to_bits())
        })
        .collect()
}

#[test]
fn the_comfort_outputs_start_at_zero_and_grow_over_the_obstacle() {
    let mut model = initialized();
    for name in COMFORT_OUTPUTS {
        assert_eq!(get(&model, name), 0.0, "{name} at t0");
    }
    steps(&mut model, 1000);
    for name in COMFORT_OUTPUTS {
        let value = get(&model, name);
        assert!(value.is_finite() && value >= 0.0, "{name} = {value}");
    }
    assert!(get(&model, "comfort.seat.awz") > 0.01);
    assert!(get(&model, "comfort.seat.av") >= get(&model, "comfort.seat.awz"));
}

#[test]
fn the_meter_is_part_of_the_fmu_state_and_of_its_serialization() {
    let mut model = initialized();
    steps(&mut model, 600);
    let saved = model.clone();
    let bytes = encode("{guid}", &model).unwrap();
    let first = steps(&mut model, 300);
    let mut restored = saved;
    assert_eq!(steps(&mut restored, 300), first, "fmi2SetFMUstate");
    let mut deserialized: ForestryChassis = decode("{guid}", &bytes).unwrap();
    assert_eq!(
        steps(&mut deserialized, 300),
        first,
        "fmi2DeSerializeFMUstate"
    );
}

#[test]
fn a_reset_model_measures_from_zero_again() {
    // fmi2Reset builds a fresh model (`fresh_model`); its run reproduces the first one.
    let mut model = initialized();
    let first = steps(&mut model, 700);
    let mut again = initialized();
    assert_eq!(steps(&mut again, 700), first);
}

#[test]
fn the_seat_parameters_reach_the_seat_outputs_only() {
    let mut default = initialized();
    let mut moved = fresh_model::<ForestryChassis>();
    set(&mut moved, "obstacle.x", 0.42 * 3.8 + 0.0478);
    set(&mut moved, "seat.z", 1.6);
    assert_eq!(get(&moved, "seat.z"), 1.6);
    moved.initialize(&mut Quiet).unwrap();
    steps(&mut default, 800);
    steps(&mut moved, 800);
    // Higher above J: more fore-aft vibration from the pitching; the frames are unchanged.
    assert!(get(&moved, "comfort.seat.awx") > get(&default, "comfort.seat.awx"));
    assert_eq!(
        get(&moved, "comfort.rearFrame.awz"),
        get(&default, "comfort.rearFrame.awz")
    );
    assert_eq!(get(&moved, "joint.pitch"), get(&default, "joint.pitch"));
}
