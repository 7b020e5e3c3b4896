//! The meter as a whole: known signals through filters and measures, determinism, state.

use std::f64::consts::PI;

use super::*;

fn seat_z(value: f64) -> MeterInput {
    MeterInput {
        seat: [0.0, 0.0, value],
        vertical: [0.0; VERTICAL_POINTS],
    }
}

/// Feeds `signal` (a function of time giving the input) at the ends of pieces that follow the
/// lengths `pieces` cyclically, up to `duration`.
fn feed(
    meter: &mut VibrationMeter,
    signal: impl Fn(f64) -> MeterInput,
    pieces: &[f64],
    duration: f64,
) {
    let mut time = 0.0;
    meter.restart(time, &signal(time));
    for length in pieces.iter().cycle() {
        if time >= duration - 1e-12 {
            break;
        }
        time = (time + length).min(duration);
        meter.accept(time, &signal(time));
    }
}

fn hold(frequency: f64) -> f64 {
    let x = PI * frequency * SAMPLE_INTERVAL;
    (x.sin() / x).powi(2)
}

#[test]
fn a_vertical_sine_gives_the_weighted_rms_and_vdv() {
    // a = A·sin(2πft) on the seat's z fed every 2.5 ms (on the grid, so the pieces are sampled
    // exactly) for T = 60 s: a_wz = |Wk(f)|·sinc²(f/fs)·A/√2 and VDV = that amplitude·(3T/8)^¼,
    // but for the start-up transient of the filters.
    let (amplitude, frequency, duration) = (1.5, 4.0, 60.0);
    let mut meter = VibrationMeter::new();
    let sine = |t: f64| seat_z(amplitude * (2.0 * PI * frequency * t).sin());
    feed(&mut meter, sine, &[0.0025], duration);
    let values = meter.values();
    let weighted = Weighting::Wk.magnitude(frequency) * hold(frequency) * amplitude;
    let z = values.seat[2];
    assert!((meter.duration() - duration).abs() < 1e-9);
    assert!(
        (z.rms / (weighted / 2f64.sqrt()) - 1.0).abs() < 2e-3,
        "{z:?}"
    );
    let vdv = weighted * (3.0 * duration / 8.0).powf(0.25);
    assert!((z.vdv / vdv - 1.0).abs() < 2e-3, "{z:?} vs {vdv}");
    // Steady sine: the running r.m.s. tops out a little above the r.m.s. (ripple at 2f).
    assert!(
        z.mtvv > z.rms && z.mtvv < 1.02 * weighted / 2f64.sqrt(),
        "{z:?}"
    );
    // Nothing on the other channels; the vector sum is a_wz.
    assert_eq!(values.seat[0], ChannelValues::default());
    assert_eq!(values.vertical[1], ChannelValues::default());
    assert_eq!(values.seat_vector_sum, z.rms);
}

#[test]
fn the_vector_sum_weights_the_horizontal_axes_by_1_4() {
    let mut meter = VibrationMeter::new();
    let input = |t: f64| MeterInput {
        seat: [
            (2.0 * PI * 1.0 * t).sin(),
            0.5 * (2.0 * PI * 2.0 * t).sin(),
            (2.0 * PI * 6.0 * t).sin(),
        ],
        vertical: [(2.0 * PI * 3.0 * t).sin(), 0.0],
    };
    feed(&mut meter, input, &[0.0075], 20.0);
    let values = meter.values();
    let [x, y, z] = values.seat.map(|c| c.rms);
    let expected = ((1.4 * x).powi(2) + (1.4 * y).powi(2) + z * z).sqrt();
    assert!(x > 0.0 && y > 0.0 && z > 0.0 && values.vertical[0].rms > 0.0);
    assert!((values.seat_vector_sum - expected).abs() < 1e-15);
    // Wd passes 1 Hz (≈ 1.01), Wk weights 6 Hz by ≈ 1.05: the r.m.s. of unit sines.
    assert!(
        (x / (Weighting::Wd.magnitude(1.0) / 2f64.sqrt()) - 1.0).abs() < 0.02,
        "{x}"
    );
}

#[test]
fn the_same_input_gives_the_same_values_bit_for_bit() {
    let signal = |t: f64| MeterInput {
        seat: [(7.0 * t).sin(), (3.0 * t).cos() - 1.0, (20.0 * t).sin()],
        vertical: [(11.0 * t).sin(), (5.0 * t).sin()],
    };
    // Irregular pieces, as an integrator with step-size control and events makes them.
    let pieces = [0.0075, 0.0031, 0.0044, 0.0075, 0.000_7, 0.0068];
    let mut first = VibrationMeter::new();
    let mut second = VibrationMeter::new();
    feed(&mut first, signal, &pieces, 10.0);
    feed(&mut second, signal, &pieces, 10.0);
    assert_eq!(first, second);
    assert_eq!(first.values(), second.values());
}

#[test]
fn splitting_a_linear_piece_changes_nothing_but_rounding() {
    // The input is linear within each 7.5 ms piece; the same function fed as halves (the
    // midpoint value interpolated) must give the same samples.
    let knots = |t: f64| seat_z((9.0 * t).sin() + 0.3 * (41.0 * t).sin());
    let mut whole = VibrationMeter::new();
    feed(&mut whole, knots, &[0.0075], 4.5);
    let mut halves = VibrationMeter::new();
    let mut time = 0.0;
    halves.restart(time, &knots(time));
    while time < 4.5 - 1e-12 {
        let (a, b) = (knots(time).seat[2], knots(time + 0.0075).seat[2]);
        halves.accept(time + 0.00375, &seat_z(0.5 * (a + b)));
        time += 0.0075;
        halves.accept(time, &knots(time));
    }
    let (w, h) = (whole.values().seat[2], halves.values().seat[2]);
    assert!((w.rms - h.rms).abs() < 1e-12 * w.rms, "{w:?} {h:?}");
    assert!((w.vdv - h.vdv).abs() < 1e-12 * w.vdv);
    assert!((w.mtvv - h.mtvv).abs() < 1e-12 * w.mtvv);
}

#[test]
fn the_state_round_trips_through_serialization_mid_run() {
    let signal = |t: f64| seat_z((13.0 * t).sin());
    let mut reference = VibrationMeter::new();
    feed(&mut reference, signal, &[0.005], 2.0);
    let bytes = postcard::to_stdvec(&reference).unwrap();
    let mut restored: VibrationMeter = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(restored, reference);
    for meter in [&mut reference, &mut restored] {
        let mut time = 2.0;
        while time < 3.0 {
            time += 0.005;
            meter.accept(time, &signal(time));
        }
    }
    assert_eq!(restored.values(), reference.values());
}

#[test]
fn a_constant_acceleration_from_the_start_reads_zero() {
    // Filters start at rest under the first input: a vehicle standing still reads nothing.
    let mut meter = VibrationMeter::new();
    feed(&mut meter, |_| seat_z(0.7), &[0.0075], 3.0);
    assert!(meter.values().seat[2].rms < 1e-12);
}

#[test]
fn an_implausible_piece_is_not_sampled_and_costs_nothing() {
    let mut meter = VibrationMeter::new();
    meter.restart(0.0, &seat_z(0.0));
    meter.accept(1e12, &seat_z(1.0));
    meter.accept(f64::NAN, &seat_z(1.0));
    meter.accept(-5.0, &seat_z(1.0));
    assert_eq!(meter.duration(), 0.0);
    // And the meter goes on from a sane time.
    meter.restart(1.0, &seat_z(0.0));
    meter.accept(1.0075, &seat_z(1.0));
    assert!(
        (meter.duration() - 0.0075).abs() < 1e-12,
        "{}",
        meter.duration()
    );
}
