//! The chassis as an ODE with events, for an importer's own integrator (FMI 2.0 Model Exchange;
//! docs/chassis-model.md, "Model Exchange"). The model side only: the FMU maps it onto the shell.
//!
//! **States**: the packed vector the Co-Simulation integrator integrates (`state::PACKED`:
//! r_J, the rear-frame quaternion, joint pitch and roll, ν, the eight cylinder lengths, the
//! distance s, the six wheel spins, the force-driven legs' (θ1, φ, θ̇1, φ̇)) and the prescribed
//! yaw joint angle. The set is the maximal one in every mode: a block a mode does not move (the
//! spins without the torque drive, the leg coordinates outside `legs.mode` = force) has a zero
//! derivative there, so one state vector serves every parameter set.
//!
//! **Derivative**: [`Chassis::evaluate`] and [`Chassis::packed_derivative`] at the configuration
//! the state vector describes (the quaternion read as its direction), exactly what every
//! Runge–Kutta stage of the Co-Simulation step evaluates, so RK4 over it reproduces the fixed
//! sub-steps bit for bit (test below). The yaw joint follows the steering input at
//! [`Chassis::steering_rate`], the continuous-time form of the Co-Simulation step's rate limit.
//!
//! **Event indicators** ([`ODE_EVENT_INDICATORS`], in this order): the gap of every terrain
//! segment of every tyre (a touchdown or lift-off on any segment, where the damped normal force
//! jumps, as the Co-Simulation step locates them), every wheel's reach entering and leaving the
//! obstacle and crossing its lateral edge (so that no importer's step, however long, jumps over
//! the obstacle: `Terrain::reach_indicators`), each cylinder's distance to its two stroke
//! ends (with LuffingWheelLeg's 1 nm hysteresis, so never identically 0 on a stroke end), each passive joint's distance to its end stop, the schedule clock's distance to every
//! schedule boundary on the distance clock (on the time clock these are time events,
//! [`Chassis::next_schedule_event`]), the quaternion's norm drift and the steering rate limit's
//! saturation boundary. Each is continuous in the states between the events it marks.
//!
//! **Event update** ([`Chassis::settle_ode_state`]): what the Co-Simulation integrator does
//! between sub-steps — the cylinder lengths clamped to their strokes (stop flags set) — plus the
//! quaternion put back on the unit sphere by the caller. Idempotent, so one round ends the event
//! iteration; no indicator is moved across zero by it except onto the stop it marks, so a held
//! stop does not chatter.

use super::dynamics::Evaluation;
use super::legs::schedule_boundaries;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::parameters::{LegClock, LegMode};
use super::state::{ChassisInputs, ChassisState, Configuration, StopFlags, PACKED};
use super::ChassisError;
use crate::model::terrain::{REACH_INDICATORS, SEGMENTS};

/// Number of continuous states: the packed vector and the yaw joint angle.
pub const ODE_STATES: usize = PACKED + 1;
/// Index of the yaw joint angle in the state vector (after the packed vector).
pub const YAW_STATE: usize = PACKED;
/// Index of the quaternion's first component (w) in the state vector.
pub const ORIENTATION_STATE: usize = 3;

/// The yaw joint's time constant (s) near its target: the rate is (target − yaw)/T, limited to
/// `steering.maxRate`. T is the default communication step, over which the Co-Simulation step
/// closes the same gap (its rate is (target − yaw)/dt, limited alike).
pub const STEERING_TIME_CONSTANT: f64 = 0.0075;
/// How far the integrated quaternion's norm may drift from 1 before an event renormalizes it.
/// The dynamics reads only its direction, so the drift changes no result; the bound keeps the
/// states well scaled and the events rare (an integrator's error in the norm is of the order of
/// its tolerance per step).
pub const ORIENTATION_DRIFT: f64 = 1e-4;
/// The indicator of a terrain segment out of the tyre's reach (its gap is +∞ there) (m).
const OUT_OF_REACH_GAP: f64 = 1.0;

pub const TYRE_INDICATORS: usize = WHEEL_COUNT * SEGMENTS;
/// Per wheel, its reach entering and leaving the obstacle and crossing its lateral edge.
pub const WHEEL_REACH_INDICATORS: usize = WHEEL_COUNT * REACH_INDICATORS;
/// Per leg: lift cylinder upper and lower end, drop cylinder upper and lower end.
pub const STROKE_INDICATORS: usize = 4 * LEG_COUNT;
/// Pitch and roll end stops.
pub const JOINT_INDICATORS: usize = 2;
/// The schedule's segment boundaries (three channels, two segments each, start and end).
pub const SCHEDULE_INDICATORS: usize = 12;
pub const ODE_EVENT_INDICATORS: usize = TYRE_INDICATORS
    + WHEEL_REACH_INDICATORS
    + STROKE_INDICATORS
    + JOINT_INDICATORS
    + SCHEDULE_INDICATORS
    + 2;

/// When the vibration meter reads the ODE form's state ([`Chassis::feed_ode_meter`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeterFeed {
    CompletedStep,
    AfterEvent,
}

/// The state vector of the ODE form.
pub type OdeStates = [f64; ODE_STATES];

impl Configuration {
    /// The ODE form's state vector of this configuration.
    pub fn ode_states(&self) -> OdeStates {
        let mut x = [0.0; ODE_STATES];
        let (packed, yaw) = x.split_at_mut(PACKED);
        packed.copy_from_slice(&self.pack());
        if let Some(slot) = yaw.first_mut() {
            *slot = self.joint_yaw;
        }
        x
    }

    /// The configuration at time `time` the state vector `x` describes (its quaternion
    /// normalized), or `None` when `x` has not [`ODE_STATES`] components.
    pub fn from_ode_states(x: &[f64], time: f64) -> Option<Self> {
        let (packed, yaw) = x.split_at_checked(PACKED)?;
        let packed: &[f64; PACKED] = packed.try_into().ok()?;
        match yaw {
            [yaw] => Some(Self::from_packed(packed, time, *yaw)),
            _ => None,
        }
    }
}

impl Chassis {
    /// The yaw joint's rate toward the steering input in continuous time: (target − yaw) /
    /// [`STEERING_TIME_CONSTANT`], limited to `steering.maxRate`.
    pub fn steering_rate(&self, yaw: f64, inputs: &ChassisInputs) -> f64 {
        let limit = self.parameters.steering_max_rate;
        ((inputs.steering_angle - yaw) / STEERING_TIME_CONSTANT).clamp(-limit, limit)
    }

    /// The model evaluated at `configuration` with the yaw rate of [`Self::steering_rate`].
    fn ode_evaluation(
        &self,
        configuration: &Configuration,
        inputs: &ChassisInputs,
    ) -> Result<(f64, Evaluation), ChassisError> {
        let yaw_rate = self.steering_rate(configuration.joint_yaw, inputs);
        let mut work = Evaluation::blank(self);
        self.evaluate(configuration, yaw_rate, inputs, &mut work)?;
        Ok((yaw_rate, work))
    }

    /// dx/dt at `configuration` (`dx.len() == ODE_STATES`): the packed derivative every
    /// Runge–Kutta stage of the Co-Simulation step computes, and the yaw rate. Pure.
    pub fn ode_derivatives(
        &self,
        configuration: &Configuration,
        inputs: &ChassisInputs,
        dx: &mut [f64],
    ) -> Result<(), ChassisError> {
        let (yaw_rate, work) = self.ode_evaluation(configuration, inputs)?;
        let packed = Self::packed_derivative(configuration, &work);
        for (slot, value) in dx.iter_mut().zip(packed.iter().chain([&yaw_rate])) {
            *slot = *value;
        }
        Ok(())
    }

    /// The event indicators at `configuration` (`z.len() == ODE_EVENT_INDICATORS`, order in
    /// the module documentation); `orientation_norm` is the norm of the importer's quaternion
    /// (the configuration holds it normalized).
    pub fn ode_event_indicators(
        &self,
        configuration: &Configuration,
        stops: &StopFlags,
        orientation_norm: f64,
        inputs: &ChassisInputs,
        z: &mut [f64],
    ) -> Result<(), ChassisError> {
        if z.len() != ODE_EVENT_INDICATORS {
            return Err(ChassisError::invalid(
                configuration.time,
                "the event indicators do not match their count",
            ));
        }
        let (_, work) = self.ode_evaluation(configuration, inputs)?;
        let p = &self.parameters;
        // Written straight into the importer's array (no allocation on this hot path); a
        // value that is not finite (a gap out of reach is +∞) reads as out of reach.
        let mut slots = z.iter_mut();
        let mut written = 0;
        let mut put = |value: f64| {
            written += 1;
            if let Some(slot) = slots.next() {
                *slot = if value.is_finite() {
                    value
                } else {
                    OUT_OF_REACH_GAP
                };
            }
        };
        for gap in work.gaps.as_flattened() {
            put(gap.min(OUT_OF_REACH_GAP));
        }
        let radius = p.tyre.radius;
        for wheel in &work.wheels {
            for value in self
                .terrain
                .reach_indicators(&wheel.centre, &wheel.heading, radius)
            {
                put(value);
            }
        }
        let geometry = &p.leg_geometry;
        for ((motion, &lift_held), &drop_held) in work.legs.iter().zip(&stops.lift).zip(&stops.drop)
        {
            if p.leg_mode == LegMode::Locked {
                // Constant lengths: nothing to locate.
                for _ in 0..4 {
                    put(1.0);
                }
                continue;
            }
            let (lift, drop) = (motion.lengths.lift, motion.lengths.drop);
            let [to_lift_max, to_lift_min] = stroke_indicators(
                geometry.lift_stroke.max - lift,
                lift - geometry.lift_stroke.min,
                lift_held,
            );
            let [to_drop_max, to_drop_min] = stroke_indicators(
                geometry.drop_stroke.max - drop,
                drop - geometry.drop_stroke.min,
                drop_held,
            );
            for value in [to_lift_max, to_lift_min, to_drop_max, to_drop_min] {
                put(value);
            }
        }
        for (stop, angle) in [
            (&p.pitch_stop, configuration.joint_pitch),
            (&p.roll_stop, configuration.joint_roll),
        ] {
            put(if stop.enabled {
                stop.limit - angle.abs()
            } else {
                1.0
            });
        }
        let schedule = matches!(
            p.leg_mode,
            LegMode::ScheduleCylinder | LegMode::ScheduleWheel
        ) && p.leg_clock == LegClock::Distance;
        let (tau, _) = self.schedule_clock(configuration.time, configuration.distance, 0.0);
        for boundary in schedule_boundaries().take(SCHEDULE_INDICATORS) {
            put(if schedule { tau - boundary } else { 1.0 });
        }
        put(ORIENTATION_DRIFT - (orientation_norm - 1.0).abs());
        let saturation = p.steering_max_rate * STEERING_TIME_CONSTANT;
        put(saturation - (inputs.steering_angle - configuration.joint_yaw).abs());
        if written != ODE_EVENT_INDICATORS {
            return Err(ChassisError::invalid(
                configuration.time,
                "the event indicators do not match their count",
            ));
        }
        Ok(())
    }

    /// The event update of the ODE form: the cylinder lengths put on their strokes (the
    /// Co-Simulation integrator's clamp after every sub-step) and the stop flags set. Returns
    /// the cylinders newly on a stop.
    pub fn settle_ode_state(
        &self,
        state: &mut ChassisState,
        inputs: &ChassisInputs,
    ) -> Result<StopFlags, ChassisError> {
        let (_, work) = self.ode_evaluation(&state.configuration, inputs)?;
        let flags = self.settle_cylinders(&mut state.configuration.cylinders, &work.legs);
        let mut new = StopFlags::default();
        for (slot, (now, before)) in new
            .lift
            .iter_mut()
            .zip(flags.lift.iter().zip(&state.stops.lift))
        {
            *slot = *now && !*before;
        }
        for (slot, (now, before)) in new
            .drop
            .iter_mut()
            .zip(flags.drop.iter().zip(&state.stops.drop))
        {
            *slot = *now && !*before;
        }
        state.stops = flags;
        Ok(new)
    }

    /// The vibration meter reads `state` (the model evaluated as the ODE form does): after an
    /// importer's completed step it samples the piece from its last input, linear in between
    /// (what the Co-Simulation integrator does at every accepted sub-step); after an event,
    /// where states or inputs may have jumped, its next piece starts here (the Co-Simulation
    /// step's restart at its start).
    pub fn feed_ode_meter(
        &self,
        state: &mut ChassisState,
        inputs: &ChassisInputs,
        feed: MeterFeed,
    ) -> Result<(), ChassisError> {
        let (_, work) = self.ode_evaluation(&state.configuration, inputs)?;
        let input = self.comfort_input(&work);
        let time = state.configuration.time;
        match feed {
            MeterFeed::CompletedStep => state.comfort.accept(time, &input),
            MeterFeed::AfterEvent => state.comfort.restart(time, &input),
        }
        Ok(())
    }

    /// The next schedule boundary after `time` on the time clock (a time event of the ODE
    /// form), if the legs follow the schedule on it.
    pub fn next_schedule_event(&self, time: f64) -> Option<f64> {
        let p = &self.parameters;
        let schedule = matches!(
            p.leg_mode,
            LegMode::ScheduleCylinder | LegMode::ScheduleWheel
        ) && p.leg_clock == LegClock::Time;
        if !schedule {
            return None;
        }
        schedule_boundaries()
            .filter(|boundary| *boundary > time)
            .reduce(f64::min)
    }
}

/// The hysteresis of the stroke-end indicators (as LuffingWheelLeg's, 1 nm): a free cylinder's
/// indicator is its distance to the end plus 1 nm, a held one's the distance to the end it is
/// held on minus 1 nm. So no indicator is identically 0 while a cylinder rests on a stroke end
/// (CVODE warns of and drops a root function that is 0 at the start, and the default lift
/// cylinders start on their maximum), and a held stop does not chatter: it changes sign only
/// once the cylinder has left the end by 1 nm.
const STROKE_HYSTERESIS: f64 = 1e-9;

/// `[to_max, to_min]` indicators of one cylinder from its distances to the two stroke ends;
/// `held` is its stop flag (the end it is held on is the nearer one).
fn stroke_indicators(to_max: f64, to_min: f64, held: bool) -> [f64; 2] {
    if !held {
        [to_max + STROKE_HYSTERESIS, to_min + STROKE_HYSTERESIS]
    } else if to_max <= to_min {
        [to_max - STROKE_HYSTERESIS, to_min]
    } else {
        [to_max, to_min - STROKE_HYSTERESIS]
    }
}
