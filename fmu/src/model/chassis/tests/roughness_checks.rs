//! The issue-13 checks of vibration on ISO 8608 ground at 1 m/s: the seat's a_wz and a_v
//! ordered by class (B < D < F) for several seeds, and the class-D run converged in the step
//! control (halving `solver.maxStep` and the tolerance changes the peak pitch and the seat's a_wz
//! by < 1 %).

use super::*;
use crate::model::comfort::MeterValues;
use crate::model::terrain::{LayerSpec, RoughnessClass};

/// The communication step of these runs (s): the peak pitch is read at these points.
const COMMUNICATION_STEP: f64 = 0.01;
/// Simulated time (s): 10 m of ground at 1 m/s, 40 wavelengths of the 0.25 m waves that reach a
/// tyre's 1 Hz and up, a few of the longest (1/0.05 cycle/m = 20 m) the band measures.
const DURATION: f64 = 10.0;

/// What one run measured.
#[derive(Debug)]
struct Vibration {
    /// Largest |joint pitch| at the communication points (rad).
    peak_pitch: f64,
    comfort: MeterValues,
}

fn rough_run(
    class: RoughnessClass,
    seed: i32,
    max_step: f64,
    tolerance: f64,
) -> Result<Vibration, String> {
    let chassis = build(&ChassisParameters {
        obstacle: crate::model::terrain::Obstacle {
            start_x: 1000.0,
            ..flat()
        },
        leg_mode: LegMode::Locked,
        max_step,
        ..ChassisParameters::default()
    })
    .with_tolerance(tolerance)
    .with_layers(&[LayerSpec::Rough { class, seed }])?;
    let inputs = ChassisInputs::driving(1.0);
    let mut state = chassis.equilibrium(&inputs).map_err(|e| e.to_string())?;
    let mut peak_pitch: f64 = 0.0;
    let steps = (DURATION / COMMUNICATION_STEP).round() as usize;
    for k in 0..steps {
        chassis
            .advance(&mut state, &inputs, COMMUNICATION_STEP)
            .map_err(|e| format!("step {k}: {e}"))?;
        peak_pitch = peak_pitch.max(state.configuration.joint_pitch.abs());
    }
    let comfort = chassis
        .outputs(&state, &inputs)
        .map_err(|e| e.to_string())?
        .comfort;
    Ok(Vibration {
        peak_pitch,
        comfort,
    })
}

fn default_run(class: RoughnessClass, seed: i32) -> Vibration {
    rough_run(class, seed, DEFAULT_MAX_STEP, DEFAULT_TOLERANCE)
        .unwrap_or_else(|e| panic!("class {class:?} seed {seed}: {e}"))
}

/// Rougher ground shakes the seat more, for every seed: a_wz and a_v rise from class B to D
/// to F. Each class has 4 times the previous-but-one's displacement amplitude (Gd ×16 over two
/// classes), so a linear ride would give a_w ×4 per step; the ratios are printed.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn seat_vibration_is_ordered_by_roughness_class() {
    for seed in [1, 2, 3] {
        let [b, d, f] = [RoughnessClass::B, RoughnessClass::D, RoughnessClass::F]
            .map(|class| default_run(class, seed));
        let awz = [&b, &d, &f].map(|run| run.comfort.seat[2].rms);
        let av = [&b, &d, &f].map(|run| run.comfort.seat_vector_sum);
        println!(
            "seed {seed}: seat a_wz B / D / F = {:.4} / {:.4} / {:.4} m/s² (×{:.2}, ×{:.2}), \
             a_v = {:.4} / {:.4} / {:.4} m/s² (×{:.2}, ×{:.2}), peak pitch {:.2} / {:.2} / {:.2}°, \
             VDV_z on D {:.3} m/s^1.75",
            awz[0],
            awz[1],
            awz[2],
            awz[1] / awz[0],
            awz[2] / awz[1],
            av[0],
            av[1],
            av[2],
            av[1] / av[0],
            av[2] / av[1],
            b.peak_pitch.to_degrees(),
            d.peak_pitch.to_degrees(),
            f.peak_pitch.to_degrees(),
            d.comfort.seat[2].vdv,
        );
        assert!(
            awz[0] < awz[1] && awz[1] < awz[2],
            "seed {seed}: a_wz {awz:?}"
        );
        assert!(av[0] < av[1] && av[1] < av[2], "seed {seed}: a_v {av:?}");
        // Near the linear ride's ×4 per two classes (within a factor 2): the ride is measured,
        // not only ordered (measured ×3.8–5.5).
        for ratio in [
            awz[1] / awz[0],
            awz[2] / awz[1],
            av[1] / av[0],
            av[2] / av[1],
        ] {
            assert!(
                (2.0..8.0).contains(&ratio),
                "seed {seed}: ×{ratio} (a_wz {awz:?}, a_v {av:?})"
            );
        }
    }
}

/// The class-D run is converged in the step control: with `solver.maxStep` and the tolerance
/// both halved, its peak pitch and the seat's a_wz change by less than 1 %.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn a_class_d_run_is_converged_in_the_step_control() {
    for seed in [1, 2] {
        let coarse = default_run(RoughnessClass::D, seed);
        let fine = rough_run(
            RoughnessClass::D,
            seed,
            DEFAULT_MAX_STEP / 2.0,
            DEFAULT_TOLERANCE / 2.0,
        )
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let change = |a: f64, b: f64| (a - b).abs() / b.abs();
        let pitch = change(coarse.peak_pitch, fine.peak_pitch);
        let awz = change(coarse.comfort.seat[2].rms, fine.comfort.seat[2].rms);
        println!(
            "class D seed {seed}: peak pitch {:.5}° → {:.5}° ({:.2e}), seat a_wz {:.6} → {:.6} \
             m/s² ({:.2e})",
            coarse.peak_pitch.to_degrees(),
            fine.peak_pitch.to_degrees(),
            pitch,
            coarse.comfort.seat[2].rms,
            fine.comfort.seat[2].rms,
            awz
        );
        assert!(pitch < 0.01, "seed {seed}: peak pitch changes by {pitch:e}");
        assert!(awz < 0.01, "seed {seed}: seat a_wz changes by {awz:e}");
    }
}
