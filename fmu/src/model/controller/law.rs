//! The leveling control law: measurements in, cylinder speeds out, one sample at a time.
//!
//! Three modes, each a first-order loop on a leg motion that moves only that mode (small angles,
//! rigid tyres):
//!
//! * rear-frame **pitch** θ (positive nose down) by rotating the rear frame about the front axle,
//!   which leaves the joint angle unchanged: θ̇* = −K_θ·(θ − θ_t) − D_θ·θ̇;
//! * rear-frame **roll** φ (positive left side up) about the centre line:
//!   φ̇* = −K_φ·(φ − φ_t) − D_φ·φ̇;
//! * **joint pitch** ψ (front relative to rear, positive front nose down) by heaving J: since
//!   ψ = (z_J − z_front axle)/L_f − θ, ψ̇* = −K_ψ·(ψ − ψ_t) − D_ψ·ψ̇ needs ż_J* = L_f·(ψ̇* + θ̇*).
//!
//! An optional skyhook-type term corrects ż_J* by C_z·(ż_J* − ż_J), ż_J from `rearFrame.vz`.
//! Leg i (wheel at x_i, y_i relative to J) must then lower its wheel relative to the frame at
//! ḋ_i = ż_J* − x_i·θ̇* + y_i·φ̇*, plus the preview's feed-forward; [`super::allocation`] turns
//! that into cylinder speeds within the speed limit and the strokes.
//!
//! All measured angles and ż_J pass a second-order low-pass filter (first-order hold between
//! samples) whose rate output is the damping signal; its corner (default 3 Hz) and the gains keep
//! the loop well below the ~5–7 Hz bounce modes, which a high-gain unfiltered PD would excite.
//!
//! Sampling. [`LevelingController::evaluate`] takes a sample and returns the commands for it
//! (without changing the controller: a pure function of the state and the sample);
//! [`LevelingController::commit`] then makes that sample the controller's state. The commands
//! thus depend directly on the sample (the filters' first-order hold, the cylinder lengths, the
//! distance), so a master that passes the chassis outputs to the controller before reading its
//! outputs closes the loop without a step of delay. The first sample latches the targets and
//! starts the filters at rest.

use serde::{Deserialize, Serialize};

use super::allocation::{allocate, wheel_drop, InFlight};
use super::filter::{FilterState, LowPass};
use super::parameters::{InvalidParameter, LevelingParameters};
use super::preview::{leg_x, side, Preview};
use crate::model::chassis::{Cylinders, LEG_COUNT, SCANNER_POINTS};

/// What the controller reads (SI; the names of the chassis outputs in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Measurements {
    /// `rearFrame.pitch` (rad, positive nose down).
    pub rear_pitch: f64,
    /// `rearFrame.roll` (rad, positive left side up).
    pub rear_roll: f64,
    /// `rearFrame.vz`: vertical velocity of the rear frame's barycentre (m/s).
    pub rear_vz: f64,
    /// `joint.pitch` (rad, front relative to rear, positive front nose down).
    pub joint_pitch: f64,
    /// `joint.roll` (rad, front relative to rear, positive front left side up), for the
    /// wheelbase preview.
    pub joint_roll: f64,
    /// `leg[i].liftCylinder.length`, `leg[i].dropCylinder.length` (m).
    pub cylinders: [Cylinders; LEG_COUNT],
    /// `distance` travelled by J since t = 0 (m), for the preview.
    pub distance: f64,
    /// `speed` of J along the heading (m/s), for the preview.
    pub speed: f64,
    /// `scanner.left.height[1..16]`, `scanner.right.height[1..16]` (m, world z), for the
    /// scanner preview.
    pub scan_left: [f64; SCANNER_POINTS],
    pub scan_right: [f64; SCANNER_POINTS],
}

/// What the controller commands for the next interval, and why.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Commands {
    /// `leg[i].liftCylinder.velocity`, `leg[i].dropCylinder.velocity` (m/s).
    pub cylinder_velocities: [Cylinders; LEG_COUNT],
    /// Requested wheel-drop speed per leg (m/s, + = frame up at that wheel), before the limits.
    pub wheel_rates: [f64; LEG_COUNT],
    /// Commanded J heave rate (m/s), rear pitch rate and roll rate (rad/s).
    pub heave_rate: f64,
    pub pitch_rate: f64,
    pub roll_rate: f64,
    /// Factor (≤ 1) the speed limit applied to the request.
    pub scale: f64,
}

/// The targets of the three modes (rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Targets {
    pub pitch: f64,
    pub roll: f64,
    pub joint_pitch: f64,
}

/// Filter states of the measured channels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Filtered {
    pitch: FilterState,
    roll: FilterState,
    joint_pitch: FilterState,
    joint_vz: FilterState,
}

/// The last committed sample: the filters at its time and what was measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Sample {
    filtered: Filtered,
    measured: Measurements,
}

/// The commands for one sample and the state the sample leads to (see [`LevelingController::commit`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub commands: Commands,
    filtered: Filtered,
    measured: Measurements,
    targets: Targets,
    /// The preview's feed-forward request, booked at commit with the allocation's scale.
    feed_forward: Option<[f64; LEG_COUNT]>,
    /// Time since the previous sample (s) and the step the commands are for (s).
    elapsed: f64,
    step: f64,
}

/// The controller: parameters and its discrete state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelingController {
    parameters: LevelingParameters,
    /// `None` until the first sample is committed.
    last: Option<Sample>,
    targets: Targets,
    preview: Option<Preview>,
    commands: Commands,
}

/// J's vertical velocity from the barycentre's: ż_J = ż_G + x_G·θ̇ (a point at x behind J rises by
/// −x·θ when the frame pitches nose down by θ).
fn joint_vertical_velocity(parameters: &LevelingParameters, vz: f64, pitch_rate: f64) -> f64 {
    vz + parameters.layout.rear_cg_x * pitch_rate
}

/// The factor on every feedback term: 1 up to `feedback_reference_speed`, then
/// (reference speed / |speed|)² (1 everywhere when the reference speed is 0). The square makes
/// the feedback fade quickly where an obstacle passes faster than the legs can follow.
pub fn feedback_schedule(parameters: &LevelingParameters, speed: f64) -> f64 {
    let reference = parameters.feedback_reference_speed;
    if reference > 0.0 && speed.abs() > reference {
        (reference / speed.abs()).powi(2)
    } else {
        1.0
    }
}

impl LevelingController {
    pub fn new(parameters: LevelingParameters) -> Result<Self, InvalidParameter> {
        parameters.validate()?;
        Ok(Self {
            last: None,
            targets: Targets {
                pitch: parameters.pitch_target,
                roll: parameters.roll_target,
                joint_pitch: parameters.joint_pitch_target,
            },
            preview: Preview::new(&parameters),
            commands: Commands {
                scale: 1.0,
                ..Commands::default()
            },
            parameters,
        })
    }

    pub fn parameters(&self) -> &LevelingParameters {
        &self.parameters
    }

    /// Changes the gains (tunable parameters) without touching the state.
    pub fn set_parameters(
        &mut self,
        parameters: LevelingParameters,
    ) -> Result<(), InvalidParameter> {
        parameters.validate()?;
        self.parameters = parameters;
        Ok(())
    }

    /// The commands of the last committed sample (zero before the first).
    pub fn commands(&self) -> &Commands {
        &self.commands
    }

    pub fn targets(&self) -> &Targets {
        &self.targets
    }

    /// The commands for the sample `measured`, taken `elapsed` seconds (> 0) after the last
    /// committed one, to be held over the next `step` seconds (> 0). Changes nothing. Toward a
    /// stroke end the last committed commands count as still in flight over `elapsed` (see
    /// [`super::allocation::InFlight`]), so the result holds whether the master passes it to
    /// the chassis at once (Gauss–Seidel) or one exchange later (Jacobi).
    pub fn evaluate(&self, measured: &Measurements, elapsed: f64, step: f64) -> Evaluation {
        let p = self.parameters;
        let (filtered, targets) = match &self.last {
            Some(last) => {
                let filter = LowPass::new(p.filter_omega(), p.filter_damping, elapsed);
                let previous = &last.filtered;
                let before = &last.measured;
                let vz_before = joint_vertical_velocity(&p, before.rear_vz, previous.pitch.rate);
                let pitch =
                    filter.advance_linear(&previous.pitch, before.rear_pitch, measured.rear_pitch);
                let vz_now = joint_vertical_velocity(&p, measured.rear_vz, pitch.rate);
                (
                    Filtered {
                        pitch,
                        roll: filter.advance_linear(
                            &previous.roll,
                            before.rear_roll,
                            measured.rear_roll,
                        ),
                        joint_pitch: filter.advance_linear(
                            &previous.joint_pitch,
                            before.joint_pitch,
                            measured.joint_pitch,
                        ),
                        joint_vz: filter.advance_linear(&previous.joint_vz, vz_before, vz_now),
                    },
                    self.targets,
                )
            }
            None => (
                Filtered {
                    pitch: FilterState::at_rest(measured.rear_pitch),
                    roll: FilterState::at_rest(measured.rear_roll),
                    joint_pitch: FilterState::at_rest(measured.joint_pitch),
                    joint_vz: FilterState::at_rest(measured.rear_vz),
                },
                if p.latch_targets {
                    Targets {
                        pitch: measured.rear_pitch,
                        roll: measured.rear_roll,
                        joint_pitch: measured.joint_pitch,
                    }
                } else {
                    self.targets
                },
            ),
        };
        let t = targets;
        let pitch_rate = -p.pitch.gain * (filtered.pitch.value - t.pitch)
            - p.pitch.rate_gain * filtered.pitch.rate;
        let roll_rate =
            -p.roll.gain * (filtered.roll.value - t.roll) - p.roll.rate_gain * filtered.roll.rate;
        let joint_rate = -p.joint_pitch.gain * (filtered.joint_pitch.value - t.joint_pitch)
            - p.joint_pitch.rate_gain * filtered.joint_pitch.rate;
        let heave = p.layout.front_axle_x * (joint_rate + pitch_rate);
        let heave_rate = heave + p.heave_velocity_gain * (heave - filtered.joint_vz.value);
        // Above the reference speed the terrain's disturbances are faster than the legs, and the
        // feedback would only chase transients it cannot catch (a front wheel in flight).
        let schedule = feedback_schedule(&p, measured.speed);
        let (heave_rate, pitch_rate, roll_rate) = (
            schedule * heave_rate,
            schedule * pitch_rate,
            schedule * roll_rate,
        );
        let mut wheel_rates: [f64; LEG_COUNT] = std::array::from_fn(|leg| {
            heave_rate - leg_x(&p, leg) * pitch_rate + side(leg) * p.layout.half_track * roll_rate
        });
        let feed_forward = self
            .preview
            .as_ref()
            .map(|preview| preview.request(&p, measured, step));
        if let Some(extra) = &feed_forward {
            for (rate, add) in wheel_rates.iter_mut().zip(extra) {
                *rate += add;
            }
        }
        // The chassis may still be moving with the last committed commands before these take
        // effect (a parallel master exchanges them one interval later): the stroke limit
        // reserves their travel over the last interval.
        let in_flight = InFlight {
            velocities: self.commands.cylinder_velocities,
            interval: elapsed,
        };
        let allocation = allocate(&p, &measured.cylinders, &wheel_rates, step, &in_flight);
        Evaluation {
            commands: Commands {
                cylinder_velocities: allocation.rates,
                wheel_rates,
                heave_rate,
                pitch_rate,
                roll_rate,
                scale: allocation.scale,
            },
            filtered,
            measured: *measured,
            targets,
            feed_forward,
            elapsed,
            step,
        }
    }

    /// Makes `evaluation` (of this controller's current state) the controller's state: its
    /// sample becomes the last one, the preview records it and books its feed-forward.
    pub fn commit(&mut self, evaluation: &Evaluation) {
        if let Some(preview) = self.preview.as_mut() {
            preview.commit(
                &self.parameters,
                &evaluation.measured,
                evaluation.elapsed,
                evaluation.feed_forward.as_ref(),
                evaluation.commands.scale,
                evaluation.step,
            );
        }
        self.last = Some(Sample {
            filtered: evaluation.filtered,
            measured: evaluation.measured,
        });
        self.targets = evaluation.targets;
        self.commands = evaluation.commands;
    }

    /// Evaluates and commits one sample taken `step` seconds after the previous one; returns the
    /// commands for the next `step` seconds.
    pub fn step(&mut self, measured: &Measurements, step: f64) -> Commands {
        let evaluation = self.evaluate(measured, step, step);
        self.commit(&evaluation);
        evaluation.commands
    }

    /// Each leg's wheel drop from its neutral pose (m, + = down) at the measured lengths.
    pub fn wheel_drops(&self, measured: &Measurements) -> [f64; LEG_COUNT] {
        std::array::from_fn(|leg| {
            measured
                .cylinders
                .get(leg)
                .map_or(0.0, |lengths| wheel_drop(&self.parameters, lengths))
        })
    }
}
