//! Cost of the force-driven legs (issue 14, `legs.mode` = 5), through the C API: the default
//! experiment (P3: 15 s over the 0.1 m obstacle at 7.5 ms, every Real output read after every
//! step) with force-driven legs against the same run with kinematic legs.
//!
//! The force-driven legs are held by their holding forces: the `leg[i].*Cylinder.force` outputs
//! (the forces that hold each leg still relative to the rear frame, with no dependency on the
//! applied forces) read after each step and applied before the next, with a weak position loop
//! on each cylinder's length toward its start (the holding forces alone stop accelerations, not
//! the drift the obstacle's impacts leave): the simplest master that keeps the legs under the
//! vehicle. Compared with `legs.mode` = 3 (the default, P3 itself: the
//! schedule moves the legs) and 0 (locked, which the held legs approximate).
//!
//! `cargo bench -p fmu-tests --bench force_legs` (after `cargo run --release -p tools -- build`);
//! `-- --quick` runs 3 repetitions instead of 7. Prints the medians and the ratios.

use std::sync::Arc;
use std::time::Instant;

use fmu_tests::description::VariableType;
use fmu_tests::robust::outputs_of_type;
use fmu_tests::{Fmu, Status};

const CHASSIS: &str = "ForestryChassis";
const STOP: f64 = 15.0;
const STEP: f64 = 0.0075;
/// The position loop of the force-driven legs' master (per cylinder, on its length and rate):
/// weak enough for a loop sampled every 7.5 ms on the rotary structures' light mode (≈ 1.4 kg
/// in cylinder-length coordinates: ω·Δt < 0.5 and c·Δt/m < 1).
const GAIN: f64 = 5000.0;
const DAMPING: f64 = 150.0;

/// The run's figures: wall time (s), peak |joint pitch − its start| (deg), the largest leg
/// angle change as a cylinder length change from the start (m).
struct Run {
    wall: f64,
    peak_pitch: f64,
    drift: f64,
}

fn run(fmu: &Arc<Fmu>, mode: i32) -> Run {
    let vrs = outputs_of_type(fmu, VariableType::Real);
    let mut values = vec![0.0; vrs.len()];
    let names = |kind: &str| -> Vec<u32> {
        (1..=4)
            .flat_map(|leg| {
                ["liftCylinder", "dropCylinder"]
                    .map(|cylinder| fmu.vr(&format!("leg[{leg}].{cylinder}.{kind}")))
            })
            .collect()
    };
    let holding = names("force");
    let applied = names("appliedForce");
    let lengths = names("length");
    let rates = names("lengthRate");
    let mut now_rates = vec![0.0; rates.len()];
    let pitch = fmu.vr("joint.pitch");
    let mut forces = vec![0.0; holding.len()];
    let mut start_lengths = vec![0.0; lengths.len()];
    let mut now_lengths = vec![0.0; lengths.len()];
    let mode_vr = fmu.vr("legs.mode");
    let begin = Instant::now();
    let mut instance = fmu.instantiate("force-legs-bench");
    instance.initialize_with(Some(STOP), |i| {
        assert_eq!(i.set_integer(&[mode_vr], &[mode]), Status::Ok);
    });
    let (_, start_pitch) = instance.get_real(&[pitch]);
    assert_eq!(instance.get_real_into(&lengths, &mut start_lengths), 0);
    let (mut peak_pitch, mut drift) = (0.0_f64, 0.0_f64);
    for index in 0..(STOP / STEP).round() as usize {
        if mode == 5 {
            assert_eq!(instance.get_real_into(&holding, &mut forces), 0);
            assert_eq!(instance.get_real_into(&lengths, &mut now_lengths), 0);
            assert_eq!(instance.get_real_into(&rates, &mut now_rates), 0);
            for ((force, (length, start)), rate) in forces
                .iter_mut()
                .zip(now_lengths.iter().zip(&start_lengths))
                .zip(&now_rates)
            {
                *force -= GAIN * (length - start) + DAMPING * rate;
            }
            assert_eq!(instance.set_real(&applied, &forces), Status::Ok);
        }
        let status = instance.do_step(index as f64 * STEP, STEP);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        assert_eq!(instance.get_real_into(&vrs, &mut values), 0);
        let (_, now) = instance.get_real(&[pitch]);
        if let (Some(a), Some(b)) = (now.first(), start_pitch.first()) {
            peak_pitch = peak_pitch.max((a - b).abs().to_degrees());
        }
        assert_eq!(instance.get_real_into(&lengths, &mut now_lengths), 0);
        for (a, b) in now_lengths.iter().zip(&start_lengths) {
            drift = drift.max((a - b).abs());
        }
    }
    let wall = begin.elapsed().as_secs_f64();
    instance.free();
    Run {
        wall,
        peak_pitch,
        drift,
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let repetitions = if quick { 3 } else { 7 };
    let fmu = Fmu::open(CHASSIS);
    let modes = [
        (3, "kinematic legs, paper schedule (P3)"),
        (0, "locked legs"),
        (5, "force-driven legs, holding forces + PD"),
    ];
    let mut walls = vec![Vec::new(); modes.len()];
    let mut last = Vec::new();
    for repetition in 0..repetitions {
        last.clear();
        // Alternate the order, so that every mode sees the same moments of a drifting machine.
        for offset in 0..modes.len() {
            let slot = (offset + repetition) % modes.len();
            if let (Some((mode, _)), Some(times)) = (modes.get(slot), walls.get_mut(slot)) {
                let result = run(&fmu, *mode);
                times.push(result.wall);
                last.push((slot, result));
            }
        }
    }
    last.sort_by_key(|(slot, _)| *slot);
    let medians: Vec<f64> = walls.iter_mut().map(|times| median(times)).collect();
    println!("ForestryChassis, 15 s at 7.5 ms, every Real output after every step, median of {repetitions}:");
    for (((_, label), median), (_, result)) in modes.iter().zip(&medians).zip(&last) {
        println!(
            "  {label:<45} {:>8.1} ms   peak joint pitch {:.4} deg, largest cylinder length change {:.2e} m",
            median * 1e3,
            result.peak_pitch,
            result.drift
        );
    }
    if let [p3, locked, force] = medians[..] {
        println!(
            "  force / P3 {:.2}x, force / locked {:.2}x (goal <= 3x)",
            force / p3,
            force / locked
        );
    }
}
