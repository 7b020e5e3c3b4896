//! One paper scenario at model level, for profilers (`valgrind --tool=callgrind`, `perf`):
//! `cargo run --release -p fmu --example chassis_p3 -- [P1|P3|P4|V1|V3|D1|D2|D3|G1] [max_step_s] [runs]
//! [communication_step_s]`.
//! Every run: equilibrium, 15 s in steps of the communication step (7.5 ms by default) with all
//! outputs read after each (issue 6's P3 when the scenario is P3); prints the peak joint pitch
//! read on the 7.5 ms points, the sub-step counts and the wall time. `D1`…`D3` are issue 13's
//! cost figure instead: 30 s at 1 m/s on ISO 8608 class D ground of seed 1…3, legs locked, no
//! obstacle. `G1` is P1 on the shipped obstacle grid (`resources/obstacle.asc`, the built-in
//! obstacle flattened): the dense section search's cost.

use fmu::model::chassis::{
    Chassis, ChassisInputs, ChassisParameters, LegClock, LegMode, DEFAULT_MAX_STEP,
};
use fmu::model::terrain::{GridPlacement, LayerSpec, Obstacle, RoughnessClass};

const OUTPUT_INTERVAL: f64 = 0.0075;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "P3".to_owned());
    let max_step: f64 = args.next().map_or(Ok(DEFAULT_MAX_STEP), |s| s.parse())?;
    let runs: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    let communication_step: f64 = args.next().map_or(Ok(OUTPUT_INTERVAL), |s| s.parse())?;
    let rough_seed = name
        .strip_prefix('D')
        .and_then(|seed| seed.parse::<i32>().ok());
    let duration = if rough_seed.is_some() { 30.0 } else { 15.0 };
    let steps = (duration / communication_step).round() as usize;
    // Every how many steps a 7.5 ms point is reached (1 when the step does not divide 7.5 ms).
    let per_point = ((OUTPUT_INTERVAL / communication_step).round() as usize).max(1);
    let on_grid = name == "G1";
    let (speed, mode) = match name.as_str() {
        "P1" | "G1" => (0.42, LegMode::Locked),
        "P4" => (0.42, LegMode::TerrainFollowing),
        "V1" => (2.0, LegMode::Locked),
        "V3" => (2.0, LegMode::TerrainFollowing),
        _ if rough_seed.is_some() => (1.0, LegMode::Locked),
        _ => (0.42, LegMode::ScheduleWheel),
    };
    let parameters = ChassisParameters {
        obstacle: Obstacle {
            start_x: speed * 3.8 + 0.0478,
            ..Obstacle::default()
        },
        leg_mode: mode,
        leg_clock: LegClock::Distance,
        max_step,
        ..ChassisParameters::default()
    };
    let parameters = match rough_seed {
        Some(_) => ChassisParameters {
            obstacle: Obstacle {
                height: 0.0,
                start_x: 1000.0,
                ..Obstacle::default()
            },
            ..parameters
        },
        None => parameters,
    };
    let parameters = if on_grid {
        ChassisParameters {
            obstacle: Obstacle {
                height: 0.0,
                ..parameters.obstacle
            },
            ..parameters
        }
    } else {
        parameters
    };
    let mut chassis = Chassis::new(&parameters)?;
    if on_grid {
        chassis = chassis.with_layers(&[LayerSpec::Grid {
            path: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("forestry-chassis/resources/obstacle.asc"),
            placement: GridPlacement::default(),
        }])?;
    }
    if let Some(seed) = rough_seed {
        chassis = chassis.with_layers(&[LayerSpec::Rough {
            class: RoughnessClass::D,
            seed,
        }])?;
    }
    let inputs = ChassisInputs::driving(speed);
    for _ in 0..runs {
        let start = std::time::Instant::now();
        let mut state = chassis.equilibrium(&inputs)?;
        let first = chassis.outputs(&state, &inputs)?.joint_pitch;
        let (mut peak, mut substeps, mut rejected) = (0.0_f64, 0, 0);
        // CHASSIS_TRACE_HASH=1: a hash of every output after every step (for comparing builds).
        let mut trace = std::env::var_os("CHASSIS_TRACE_HASH").map(|_| 0xcbf2_9ce4_8422_2325_u64);
        for index in 0..steps {
            let report = chassis.advance(&mut state, &inputs, communication_step)?;
            substeps += report.substeps;
            rejected += report.rejected;
            let outputs = chassis.outputs(&state, &inputs)?;
            if let Some(hash) = trace.as_mut() {
                // FNV-1a over every output's shortest round-trip form: equal hashes, equal bits.
                for byte in format!("{outputs:?}").bytes() {
                    *hash = (*hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
                }
            }
            if (index + 1) % per_point == 0 {
                peak = peak.max((outputs.joint_pitch - first).abs());
            }
        }
        if let Some(hash) = trace {
            println!(
                "{name} outputs trace hash {hash:016x}, peak joint pitch {:.9}°",
                peak.to_degrees()
            );
        }
        println!(
            "{name} max_step {:.4} ms, communication step {:.4} ms: peak joint pitch {:.4}°, \
             {substeps} sub-steps, {rejected} rejected, wall {:.2} ms",
            max_step * 1e3,
            communication_step * 1e3,
            peak.to_degrees(),
            start.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}
