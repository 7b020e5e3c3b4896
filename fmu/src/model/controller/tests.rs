//! Tests of the control law on its own: signs, limits, and stability on a simple plant.

use super::allocation::wheel_drop;
use super::*;
use crate::model::chassis::{Cylinders, LEG_COUNT};

const H: f64 = 0.0075;

fn neutral_lengths() -> [Cylinders; LEG_COUNT] {
    [Cylinders {
        lift: 0.25,
        drop: 0.38,
    }; LEG_COUNT]
}

fn at_rest() -> Measurements {
    Measurements {
        rear_pitch: 0.001,
        rear_roll: 0.0,
        rear_vz: 0.0,
        joint_pitch: -0.0064,
        joint_roll: 0.0,
        cylinders: neutral_lengths(),
        distance: 0.0,
        speed: 0.42,
        ..Measurements::default()
    }
}

/// A controller that has latched its targets on `at_rest()`.
fn latched(parameters: LevelingParameters) -> LevelingController {
    let mut controller = match LevelingController::new(parameters) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let first = controller.step(&at_rest(), H);
    assert!(closed_loop::is_at_rest(&first));
    controller
}

/// Feeds `measured` until the filters have settled on it; returns the last commands.
fn settle(controller: &mut LevelingController, measured: &Measurements) -> Commands {
    let mut commands = Commands::default();
    for _ in 0..400 {
        commands = controller.step(measured, H);
    }
    commands
}

#[test]
fn a_vehicle_at_its_latched_targets_gets_no_command() {
    let mut controller = latched(LevelingParameters::default());
    let commands = settle(&mut controller, &at_rest());
    assert!(closed_loop::is_at_rest(&commands));
    assert_eq!(controller.targets().joint_pitch, -0.0064);
}

#[test]
fn fixed_targets_are_used_when_not_latched() {
    let parameters = LevelingParameters {
        latch_targets: false,
        ..LevelingParameters::default()
    };
    let mut controller = match LevelingController::new(parameters) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let commands = settle(&mut controller, &at_rest());
    // Rear pitch +0.001 (nose down) against a zero target: the frame is pitched nose up, and
    // joint pitch −0.0064 against zero: J is raised. Both show in the heave and pitch rates.
    assert!(commands.pitch_rate < 0.0);
    // At rest the rates are the proportional terms (law.rs): heave = L_f·(joint rate + pitch
    // rate), times (1 + c_z) with the J velocity at zero, times the feedback schedule.
    let p = LevelingParameters::default();
    let schedule = law::feedback_schedule(&p, at_rest().speed);
    let joint_rate = -p.joint_pitch.gain * at_rest().joint_pitch;
    let pitch_rate = -p.pitch.gain * at_rest().rear_pitch;
    let expected = schedule
        * (1.0 + p.heave_velocity_gain)
        * p.layout.front_axle_x
        * (joint_rate + pitch_rate);
    assert!(expected > 1e-3, "the case needs a clear heave: {expected}");
    assert!(
        (commands.heave_rate - expected).abs() < 1e-9,
        "heave rate {} vs {expected}",
        commands.heave_rate
    );
    assert!((commands.pitch_rate - schedule * pitch_rate).abs() < 1e-9);
}

#[test]
fn rear_frame_nose_down_lowers_the_rear_legs_more_than_the_front_ones() {
    let mut controller = latched(LevelingParameters::default());
    let measured = Measurements {
        rear_pitch: at_rest().rear_pitch + 0.01,
        ..at_rest()
    };
    let c = settle(&mut controller, &measured);
    // Rotation about the front axle: the wheel rates are proportional to the distance from it.
    let [front, _, rear, _] = c.wheel_rates;
    assert!(front < 0.0 && rear < front);
    let ratio = rear / front;
    assert!(
        (ratio - (0.80 + 2.10) / (0.80 + 0.38)).abs() < 1e-9,
        "{ratio}"
    );
    // Retracting from neutral is the lifting cylinders' job.
    for leg in c.cylinder_velocities {
        assert!(leg.lift < 0.0 && leg.drop == 0.0);
    }
    // The joint angle is left alone: the J heave equals L_f times the pitch rate.
    assert!((c.heave_rate - 0.80 * c.pitch_rate).abs() < 1e-12);
}

#[test]
fn left_side_up_lowers_the_left_legs_and_raises_the_right_ones() {
    let mut controller = latched(LevelingParameters::default());
    let measured = Measurements {
        rear_roll: 0.01,
        ..at_rest()
    };
    let c = settle(&mut controller, &measured);
    let [front_left, front_right, rear_left, rear_right] = c.wheel_rates;
    assert!(front_left < 0.0 && rear_left < 0.0);
    assert!(front_right > 0.0 && rear_right > 0.0);
    assert!((front_left + front_right).abs() < 1e-12);
    // Raising the right wheels' frame side from neutral uses the dropping cylinders.
    assert!(c.cylinder_velocities[1].drop > 0.0 && c.cylinder_velocities[0].lift < 0.0);
}

#[test]
fn joint_nose_down_lowers_all_legs_alike() {
    // Positive joint pitch: J stands too high for the front axle; the rear frame sinks.
    let mut controller = latched(LevelingParameters::default());
    let measured = Measurements {
        joint_pitch: at_rest().joint_pitch + 0.02,
        ..at_rest()
    };
    let c = settle(&mut controller, &measured);
    let gain = LevelingParameters::default().joint_pitch.gain;
    assert!((c.heave_rate + 0.80 * gain * 0.02).abs() < 1e-9);
    for rate in c.wheel_rates {
        assert!((rate - c.heave_rate).abs() < 1e-12);
    }
}

#[test]
fn a_large_error_saturates_at_the_cylinder_speed_limit() {
    let mut controller = latched(LevelingParameters::default());
    let measured = Measurements {
        joint_pitch: 0.3,
        ..at_rest()
    };
    let c = settle(&mut controller, &measured);
    let fastest = c
        .cylinder_velocities
        .iter()
        .map(|v| v.lift.abs().max(v.drop.abs()))
        .fold(0.0, f64::max);
    assert!((fastest - 0.2).abs() < 1e-12, "{fastest}");
    assert!(c.scale < 0.5);
}

#[test]
fn parameters_out_of_range_are_named() {
    let bad = LevelingParameters {
        filter_frequency: -1.0,
        ..LevelingParameters::default()
    };
    match LevelingController::new(bad) {
        Err(e) => assert_eq!(e.name, "filter.frequency"),
        Ok(_) => panic!("a negative filter frequency was accepted"),
    }
    let mut p = LevelingParameters::default();
    p.layout.rear_legs_x = p.layout.front_legs_x;
    assert!(LevelingController::new(p).is_err());
}

/// A simple plant for the law: a rigid rear frame on four legs whose pose follows the legs'
/// kinematic pose through a lightly damped second-order "tyre" mode (6.5 Hz, ζ = 0.2, the
/// chassis' bounce), a front axle at fixed height, and a bump `bump[i]` (m) under each leg wheel.
struct SimplePlant {
    lengths: [Cylinders; LEG_COUNT],
    /// (z_J, θ, φ) and their rates.
    pose: [f64; 3],
    rates: [f64; 3],
}

impl SimplePlant {
    fn new() -> Self {
        Self {
            lengths: neutral_lengths(),
            pose: [0.0; 3],
            rates: [0.0; 3],
        }
    }

    fn kinematic_pose(&self, p: &LevelingParameters, bump: &[f64; LEG_COUNT]) -> [f64; 3] {
        // Least squares of d_i + bump_i = z_J − x_i·θ + y_i·φ over the four wheels; with the
        // symmetric layout the normal equations separate.
        let drops: Vec<f64> = self
            .lengths
            .iter()
            .zip(bump)
            .map(|(l, b)| wheel_drop(p, l) + b)
            .collect();
        let (xf, xr, y) = (
            p.layout.front_legs_x,
            p.layout.rear_legs_x,
            p.layout.half_track,
        );
        let front = 0.5 * (drops[0] + drops[1]);
        let rear = 0.5 * (drops[2] + drops[3]);
        // front = z − xf·θ, rear = z − xr·θ
        let theta = (front - rear) / (xr - xf);
        let z = front + xf * theta;
        let phi = (drops[0] - drops[1] + drops[2] - drops[3]) / (4.0 * y);
        [z, theta, phi]
    }

    fn measure(&self, p: &LevelingParameters) -> Measurements {
        Measurements {
            rear_pitch: self.pose[1],
            rear_roll: self.pose[2],
            rear_vz: self.rates[0] - p.layout.rear_cg_x * self.rates[1],
            joint_pitch: self.pose[0] / p.layout.front_axle_x - self.pose[1],
            joint_roll: 0.0,
            cylinders: self.lengths,
            distance: 0.0,
            speed: 0.0,
            ..Measurements::default()
        }
    }

    fn advance(&mut self, p: &LevelingParameters, commands: &Commands, bump: &[f64; 4], h: f64) {
        let omega = 2.0 * std::f64::consts::PI * 6.5;
        let zeta = 0.2;
        let substeps = 50;
        let dt = h / substeps as f64;
        for _ in 0..substeps {
            for (lengths, rates) in self.lengths.iter_mut().zip(&commands.cylinder_velocities) {
                lengths.lift = (lengths.lift + rates.lift * dt).clamp(0.15, 0.25);
                lengths.drop = (lengths.drop + rates.drop * dt).clamp(0.32, 0.48);
            }
            let target = self.kinematic_pose(p, bump);
            for ((x, v), t) in self.pose.iter_mut().zip(self.rates.iter_mut()).zip(target) {
                let a = omega * omega * (t - *x) - 2.0 * zeta * omega * *v;
                *v += a * dt;
                *x += *v * dt;
            }
        }
    }
}

/// Runs the law on the simple plant with a bump of `height` under the two front legs, rising
/// over 0.5–1.5 s; returns the joint-pitch history.
fn simple_plant_run(parameters: LevelingParameters, height: f64, seconds: f64) -> Vec<f64> {
    let mut plant = SimplePlant::new();
    let mut controller = match LevelingController::new(parameters) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let mut history = Vec::new();
    let steps = (seconds / H) as usize;
    for k in 0..steps {
        let t = k as f64 * H;
        let rise = height * ((t - 0.5) / 1.0).clamp(0.0, 1.0);
        let bump = [rise, rise, 0.0, 0.0];
        let commands = *controller.commands();
        plant.advance(&parameters, &commands, &bump, H);
        let measured = plant.measure(&parameters);
        history.push(measured.joint_pitch);
        controller.step(&measured, H);
    }
    history
}

fn amplitude(history: &[f64], from: usize) -> f64 {
    let tail = history.get(from..).unwrap_or(&[]);
    let high = tail.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let low = tail.iter().cloned().fold(f64::INFINITY, f64::min);
    high - low
}

#[test]
fn the_default_law_rejects_a_step_bump_on_the_simple_plant() {
    let history = simple_plant_run(LevelingParameters::default(), 0.05, 6.0);
    let peak = history.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    // Locked legs (zero gains) leave ψ at 0.05·(2.10/1.72)/0.8 + 0.05/1.72 = 0.105 rad.
    let mut locked = LevelingParameters::default();
    for gains in [&mut locked.pitch, &mut locked.roll, &mut locked.joint_pitch] {
        *gains = ModeGains {
            gain: 0.0,
            rate_gain: 0.0,
        };
    }
    let open = simple_plant_run(locked, 0.05, 6.0);
    let open_last = open.last().copied().unwrap_or(f64::NAN);
    assert!((open_last - 0.105).abs() < 0.002, "{open_last}");
    // The bump raises ψ at 0.105 rad/s; a first-order loop of K_ψ = 8 1/s lags by about 0.013.
    assert!(peak > 0.005 && peak < 0.3 * open_last, "{peak}");
    // Back to the target (0) and quiet: no limit cycle at the bounce frequency.
    let last = history.last().copied().unwrap_or(f64::NAN);
    assert!(last.abs() < 1e-4, "{last}");
    assert!(amplitude(&history, history.len() - 200) < 1e-4);
}

#[test]
fn a_high_gain_unfiltered_pd_oscillates_on_the_same_plant() {
    // The failure the filter and the modest gains avoid: the bounce mode is excited and the
    // loop ends in a saturated limit cycle.
    let mut parameters = LevelingParameters {
        filter_frequency: 60.0,
        ..LevelingParameters::default()
    };
    parameters.joint_pitch = ModeGains {
        gain: 30.0,
        rate_gain: 3.0,
    };
    parameters.pitch = parameters.joint_pitch;
    let history = simple_plant_run(parameters, 0.05, 6.0);
    assert!(
        amplitude(&history, history.len() - 200) > 0.01,
        "{}",
        amplitude(&history, history.len() - 200)
    );
}

/// Height of the front-left wheel centre above its start when J had travelled `x`.
fn s_wheel(run: &closed_loop::ClosedLoopRun, x: f64) -> f64 {
    let start = run
        .samples
        .first()
        .map_or(0.0, |s| s.outputs.wheels[0].centre.z);
    run.samples
        .iter()
        .find(|s| s.outputs.distance >= x)
        .map_or(0.0, |s| s.outputs.wheels[0].centre.z - start)
}

/// Tuning aid: `cargo test --release -p fmu --lib tuning -- --ignored --nocapture` with the
/// gains in the environment (LC_KPSI, LC_DPSI, LC_KTH, LC_DTH, LC_CZ, LC_FILTER, LC_LEAD).
#[test]
#[ignore]
fn tuning() {
    use crate::model::chassis::ChassisParameters;
    let env = |name: &str, default: f64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let mut p = LevelingParameters::default();
    p.joint_pitch.gain = env("LC_KPSI", p.joint_pitch.gain);
    p.joint_pitch.rate_gain = env("LC_DPSI", p.joint_pitch.rate_gain);
    p.pitch.gain = env("LC_KTH", p.pitch.gain);
    p.pitch.rate_gain = env("LC_DTH", p.pitch.rate_gain);
    p.roll = p.pitch;
    p.heave_velocity_gain = env("LC_CZ", p.heave_velocity_gain);
    p.filter_frequency = env("LC_FILTER", p.filter_frequency);
    p.filter_damping = env("LC_ZETA", p.filter_damping);
    p.preview.horizon = env("LC_HORIZON", p.preview.horizon);
    p.preview.rate_share = env("LC_SHARE", p.preview.rate_share);
    p.preview.follow_front_axle = env("LC_FRONT", 1.0) != 0.0;
    p.feedback_reference_speed = env("LC_VREF", p.feedback_reference_speed);
    p.max_cylinder_speed = env("LC_VMAX", p.max_cylinder_speed);
    p.wheelbase_preview = env("LC_WHEELBASE", 1.0) != 0.0;
    let speeds: Vec<f64> = std::env::var("LC_SPEEDS")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.parse().ok()).collect())
        .unwrap_or_else(|| vec![0.42, 2.0]);
    for speed in speeds {
        let previews: Vec<bool> = match std::env::var("LC_PREVIEW").as_deref() {
            Ok("0") => vec![false],
            Ok("1") => vec![true],
            _ => vec![false, true],
        };
        for preview in previews {
            let mut chassis = ChassisParameters::default();
            chassis.obstacle.start_x = speed * 3.8 + 0.0478;
            chassis.obstacle.height = env("LC_HEIGHT", chassis.obstacle.height);
            let mut controller = p;
            if let Ok(offset) = std::env::var("LC_STEP") {
                // A step of the joint-pitch target (deg) on flat ground: the closed loop's damping.
                controller.latch_targets = false;
                controller.pitch_target = 0.065501f64.to_radians();
                controller.joint_pitch_target =
                    (-0.366642 + offset.parse::<f64>().unwrap_or(1.0)).to_radians();
            }
            controller.preview.enabled = preview;
            controller.preview.obstacle = chassis.obstacle;
            match closed_loop::run(&chassis, &controller, speed, 15.0, H) {
                Ok(run) => {
                    let late = run
                        .samples
                        .iter()
                        .filter(|s| s.time > 13.0)
                        .flat_map(|s| s.commands.cylinder_velocities)
                        .map(|c| c.lift.abs().max(c.drop.abs()))
                        .fold(0.0, f64::max);
                    let initial = run.samples.first().map_or(0.0, |s| s.outputs.joint_pitch);
                    let (peak_time, _) = run.samples.iter().fold((0.0, 0.0), |(t, m), s| {
                        let d = (s.outputs.joint_pitch - initial).abs();
                        if d > m {
                            (s.time, d)
                        } else {
                            (t, m)
                        }
                    });
                    println!(
                        "v {speed} preview {preview}: peak joint pitch {:.3} deg at {peak_time:.2} s, rear pitch {:.3} deg, fastest {:.3} m/s, late {late:.2e}",
                        run.peak_joint_pitch().to_degrees(),
                        run.peak_rear_pitch().to_degrees(),
                        run.fastest_command()
                    );
                    if std::env::var("LC_TRAIL").is_ok() {
                        // Feed a separate trail with the run's outputs and print its profile.
                        let l = &controller.layout;
                        let mut trail = super::trail::Trail::new(super::trail::TrailGeometry {
                            front_axle_x: l.front_axle_x,
                            front_axle_z: l.front_axle_z,
                            half_track: l.half_track,
                            rear_cg_x: l.rear_cg_x,
                            rear_cg_z: l.rear_cg_z,
                        });
                        for s in &run.samples {
                            let m = closed_loop::measurements(
                                &s.outputs,
                                &crate::model::chassis::Scan::default(),
                            );
                            trail.record(
                                &super::trail::TrailSample {
                                    distance: m.distance,
                                    rear_vz: m.rear_vz,
                                    rear_pitch: m.rear_pitch,
                                    rear_roll: m.rear_roll,
                                    joint_pitch: m.joint_pitch,
                                    joint_roll: m.joint_roll,
                                },
                                H,
                            );
                        }
                        let end = run.samples.last().map_or(0.0, |s| s.outputs.distance);
                        let mut x = (end - 3.9).max(0.0);
                        while x < end {
                            let wheel = s_wheel(&run, x);
                            println!("trail {x:.3} {:.5} truth {wheel:.5}", trail.ground(x, 1.0));
                            x += 0.05;
                        }
                    }
                    if let Ok(path) = std::env::var("LC_CSV") {
                        let mut text = String::from("t,joint_pitch,rear_pitch,rear_z,front_z,heave,pitch_rate,scale,l1,l2,l3,l4,d1,d2,d3,d4\n");
                        for s in &run.samples {
                            let o = &s.outputs;
                            let c = &s.commands;
                            text += &format!(
                                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                                s.time,
                                o.joint_pitch.to_degrees(),
                                o.rear_frame.pitch.to_degrees(),
                                o.rear_frame.z,
                                o.front_frame.z,
                                c.heave_rate,
                                c.pitch_rate,
                                c.scale,
                                o.legs[0].lift_length,
                                o.legs[0].drop_length,
                                o.legs[2].lift_length,
                                o.legs[2].drop_length,
                                c.wheel_rates[0],
                                c.wheel_rates[1],
                                c.wheel_rates[2],
                                c.wheel_rates[3]
                            );
                        }
                        let _ = std::fs::write(format!("{path}-{speed}-{preview}.csv"), text);
                    }
                }
                Err(e) => println!("v {speed} preview {preview}: {e}"),
            }
        }
    }
}

/// Plant identification aid: the chassis on flat ground, all four legs driven open loop with a
/// sinusoidal wheel-drop rate (heave, or pitch about the front axle with LC_MODE=pitch); prints
/// the gain and phase from the commanded mode rate to the measured joint pitch (heave) or rear
/// pitch rate (pitch) at each frequency.
#[test]
#[ignore]
fn identify() {
    use crate::model::chassis::{Chassis, ChassisInputs, ChassisParameters, LegMode};
    let pitch_mode = std::env::var("LC_MODE").as_deref() == Ok("pitch");
    let parameters = ChassisParameters {
        leg_mode: LegMode::External,
        obstacle: crate::model::terrain::Obstacle {
            height: 0.0,
            ..crate::model::terrain::Obstacle::default()
        },
        ..ChassisParameters::default()
    };
    let Ok(chassis) = Chassis::new(&parameters) else {
        panic!("chassis")
    };
    let controller = LevelingParameters::default();
    for frequency in [0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0] {
        let mut inputs = ChassisInputs::driving(0.42);
        let Ok(mut state) = chassis.equilibrium(&inputs) else {
            panic!("equilibrium")
        };
        let omega = 2.0 * std::f64::consts::PI * frequency;
        let amplitude = 0.01; // rad/s of ψ (or θ) rate
        let periods = 6.0;
        let steps = (periods / frequency / H).round() as usize;
        let (mut c, mut s) = (0.0, 0.0);
        let settle = steps / 3;
        let mut previous = None;
        for k in 0..steps {
            let t = k as f64 * H;
            // Command over [t, t+h]: the rate at the middle of the step.
            let rate = amplitude * (omega * (t + 0.5 * H)).cos();
            let wheel_rates: [f64; 4] = std::array::from_fn(|leg| {
                if pitch_mode {
                    (controller.layout.front_axle_x - super::preview::leg_x(&controller, leg))
                        * rate
                } else {
                    controller.layout.front_axle_x * rate
                }
            });
            let Ok(outputs) = chassis.outputs(&state, &inputs) else {
                panic!("outputs")
            };
            let measured =
                closed_loop::measurements(&outputs, &crate::model::chassis::Scan::default());
            // Gauss–Seidel here: the last command is already in the measured lengths.
            let allocation = super::allocation::allocate(
                &controller,
                &measured.cylinders,
                &wheel_rates,
                H,
                &super::allocation::InFlight::default(),
            );
            inputs.cylinder_velocities = allocation.rates;
            if chassis.advance(&mut state, &inputs, H).is_err() {
                panic!("step");
            }
            let Ok(outputs) = chassis.outputs(&state, &inputs) else {
                panic!("outputs")
            };
            let y = if pitch_mode {
                outputs.rear_frame.pitch
            } else {
                outputs.joint_pitch
            };
            // The measured angle's rate by central difference (sampled at t + h).
            if let Some(p) = previous {
                let rate_measured = (y - p) / H;
                let tm = t + 0.5 * H;
                if k >= settle {
                    c += rate_measured * (omega * tm).cos();
                    s += rate_measured * (omega * tm).sin();
                }
            }
            previous = Some(y);
        }
        let n = (steps - settle) as f64;
        let (a, b) = (2.0 * c / n, 2.0 * s / n);
        let gain = (a * a + b * b).sqrt() / amplitude;
        let phase = (-b).atan2(a).to_degrees();
        println!("f {frequency:5.2} Hz: gain {gain:.3}, phase {phase:7.1} deg");
    }
}

/// Peak |ψ − ψ(0)| (rad) over P1 with the legs locked: the reference of the closed-loop goals.
fn locked_peak_joint_pitch(chassis: &crate::model::chassis::ChassisParameters) -> f64 {
    use crate::model::chassis::{Chassis, ChassisInputs, ChassisParameters, LegMode};
    let parameters = ChassisParameters {
        leg_mode: LegMode::Locked,
        ..*chassis
    };
    let Ok(model) = Chassis::new(&parameters) else {
        panic!("chassis")
    };
    let inputs = ChassisInputs::driving(0.42);
    let Ok(mut state) = model.equilibrium(&inputs) else {
        panic!("equilibrium")
    };
    let pitch = |state: &_| match model.outputs(state, &inputs) {
        Ok(outputs) => outputs.joint_pitch,
        Err(e) => panic!("{e}"),
    };
    let initial = pitch(&state);
    let mut peak: f64 = 0.0;
    for _ in 0..(15.0 / H).round() as usize {
        if let Err(e) = model.advance(&mut state, &inputs, H) {
            panic!("{e}")
        }
        peak = peak.max((pitch(&state) - initial).abs());
    }
    peak
}

/// Issue 12, point 4: on P1 (0.42 m/s, no terrain preview, 7.5 ms), under a Gauss–Seidel and
/// under a Jacobi master, no communication step drives a cylinder at its stroke end (within
/// 1 µm) further out at more than 1 mm/s, and the peak joint pitch is cut by at least 75 %.
#[test]
fn p1_never_pushes_a_stroke_end_and_cuts_the_joint_pitch_under_both_master_orders() {
    let mut chassis = crate::model::chassis::ChassisParameters::default();
    chassis.obstacle.start_x = 0.42 * 3.8 + 0.0478;
    let controller = LevelingParameters::default();
    let locked = locked_peak_joint_pitch(&chassis);
    assert!(
        (locked.to_degrees() - 12.99).abs() < 1.0,
        "{}",
        locked.to_degrees()
    );
    for order in [
        closed_loop::MasterOrder::GaussSeidel,
        closed_loop::MasterOrder::Jacobi,
    ] {
        let run = match closed_loop::run_in_order(&chassis, &controller, 0.42, 15.0, H, order) {
            Ok(run) => run,
            Err(e) => panic!("{order:?}: {e}"),
        };
        let pushes = run.stroke_pushes(&controller, 1e-6, 1e-3);
        let cut = 100.0 * (1.0 - run.peak_joint_pitch() / locked);
        println!("{order:?}: {pushes} steps pushing a stroke end, cut {cut:.1} %");
        assert_eq!(pushes, 0, "{order:?}");
        assert!(cut >= 75.0, "{order:?}: {cut}");
        // The legs did move through their strokes: the test is not vacuous.
        assert!(run.fastest_command() > 0.1, "{order:?}");
    }
}
