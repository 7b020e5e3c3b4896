//! Time integration: embedded explicit Runge–Kutta sub-steps with step-size control inside each
//! `step`, quaternion renormalized at every stage, cylinder lengths clamped to their strokes
//! after every sub-step (hard stops). A step that leaves the model's validity fails and leaves
//! the configuration untouched. See docs/chassis-model.md (integrator and convergence study).

use super::continuation::Straddle;
use super::dynamics::Evaluation;
use super::legs::first_schedule_boundary;
use super::model::{Chassis, WHEEL_COUNT};
use super::parameters::{LegMode, SolverMode};
use super::state::{
    ChassisInputs, ChassisState, Configuration, DerivativeCache, Packed, StepDrive, StopFlags,
    BASE_PACKED, LEG_PACKED, PACKED,
};
use super::ChassisError;
use crate::model::comfort::{MeterInput, VibrationMeter};
use crate::model::terrain::SEGMENTS;

// The method: classical RK4, k₁…k₄ at the nodes (0, ½, ½, 1) with the couplings
// (½·k₁, ½·k₂, k₃) and the weights (1/6, 1/3, 1/3, 1/6), and the embedded third-order formula
// b̂ = (1/6, 1/3, 1/3, 0, 1/6) that uses k₅ = f(y₁), the derivative at the new state, as its
// fifth stage (first same as last: k₅ is the next sub-step's k₁). The error estimate is
// y₁ − ŷ₁ = h/6·(k₄ − k₅), written out in `attempt`.

/// −1/(q + 1) for the order q = 3 of the embedded formula.
const ERROR_EXPONENT: f64 = -0.25;

/// Local error tolerance of the root mean square over the 26 integrated components (32 with
/// the torque drive's wheel spins), each
/// relative to 1 + |y| (SI units): one component alone may reach √26 ≈ 5.1 times it; with
/// locked or terrain-following legs the eight cylinder components add no error.
/// Validated in docs/chassis-model.md (energy drift, convergence of the §11 peaks).
pub const DEFAULT_TOLERANCE: f64 = 1e-5;
/// The tightest tolerance the step-size control accepts ([`Chassis::with_tolerance`] clamps to
/// it): at 10⁻¹⁰ every §11 peak is within 0.0003° of the converged solution, and each further
/// decade changes no peak by more than 0.0003° while it costs 1.6–1.7 times the sub-steps
/// (docs/chassis-model.md, tolerance table), so a tighter request only multiplies the cost.
pub const TOLERANCE_FLOOR: f64 = 1e-10;
/// The shortest sub-step is `solver.maxStep` divided by this; it is accepted whatever its error.
const MIN_FRACTION: f64 = 1024.0;
/// Safety factor and growth limits of the step-size controller.
const SAFETY: f64 = 0.9;
const MAX_GROWTH: f64 = 5.0;
const MAX_SHRINK: f64 = 0.1;

/// The integrator in one sentence, built from the constants the step-size control runs on, so
/// that what the FMU documents (the `solver.maxStep` description, the HTML documentation) and
/// what `tools reproduce` reports cannot drift from what is integrated. The tolerance is
/// [`DEFAULT_TOLERANCE`] unless an importer passes a tighter one (down to [`TOLERANCE_FLOOR`]).
pub fn integrator_description() -> String {
    format!(
        "classical RK4 with an embedded third-order error estimate; a sub-step is accepted when \
         the root mean square of its estimated error over the {BASE_PACKED} integrated components \
         (and the {WHEEL_COUNT} wheel spins with the torque drive, the {LEG_PACKED} leg coordinates \
         and rates with force-driven legs), each \
         relative to 1 + |y|, is within the local tolerance ({DEFAULT_TOLERANCE:e} by default; an \
         importer may ask for a tighter one, down to {TOLERANCE_FLOOR:e}), otherwise it is retried \
         shorter; sub-steps run from 1/{MIN_FRACTION} of the maximum sub-step up to the \
         maximum sub-step, and contact onsets and leg-schedule boundaries are located as events"
    )
}

/// The sub-steps a quiet `interval` takes with sub-steps of at most `max_step`: ⌈interval /
/// max_step⌉, with a relative 10⁻¹² shrink so that 7.5 ms / 2.5 ms is 3, not 4.
pub fn substep_count(interval: f64, max_step: f64) -> u64 {
    (interval / max_step * (1.0 - 1e-12)).ceil().max(1.0) as u64
}

/// A sub-step that contains a touchdown (a segment gap turning negative; a lift-off too for an
/// undamped tyre, see `integrate`) or a leg
/// schedule boundary (the commanded cylinder rates jump; located so that a stroke that ends on
/// a stop reaches it with the segment, not a sub-step early) is retried
/// to end just past it, by this fraction of the length to the estimated crossing, at most this
/// many times from the same start (then the error control alone decides).
const EVENT_MARGIN: f64 = 1e-3;
const MAX_RELOCATIONS: u32 = 3;

/// The most sub-step attempts (accepted or not) one [`Chassis::step`] of length `dt` may make
/// when the shortest sub-step is `shortest`, so that its cost is bounded by dt/shortest (that
/// is, by dt/`solver.maxStep`) and by nothing else (issue 12: no loop may run a number of times
/// that depends on a value such as a speed or a stiffness). The bound, by construction of
/// `integrate`:
/// * every accepted sub-step but the last is at least `shortest`/2 long (h ≥ `shortest`, half
///   the remainder when that is shorter than 2·h, or an event target past `shortest`), so there
///   are at most 2·dt/`shortest` + 1 of them;
/// * from one start, each rejection by the error estimate or the validity shrinks the attempt
///   by at least the factor `SAFETY` (the error is above 1; a validity failure quarters it), and
///   an attempt of at most `shortest` is accepted (or fails the step), so there are at most
///   ln(dt/`shortest`)/ln(1/`SAFETY`) + 1 of them, plus `MAX_RELOCATIONS` event retries.
///
/// The loop stops with an error at this bound; `tests/steps.rs` counts the attempts of hard
/// steps against it.
pub fn max_attempts(dt: f64, shortest: f64) -> u64 {
    // The small shrink keeps an exact ratio (7.5 ms over 7.5 ms / 1024) from rounding up.
    let ratio = (dt / shortest * (1.0 - 1e-12)).max(1.0);
    let shrinks = (ratio.ln() / (1.0 / SAFETY).ln()).ceil() + 1.0;
    let starts = 2.0 * ratio.ceil() + 1.0;
    let attempts = starts * (shrinks + f64::from(MAX_RELOCATIONS) + 1.0);
    // dt/shortest ≤ MIN_FRACTION for the steps `advance` takes; the cast saturates otherwise.
    attempts.min(u64::MAX as f64) as u64
}

/// The most model evaluations one [`Chassis::step`] of length `dt` makes in `solver.mode` = fixed
/// step with sub-steps of at most `max_step` (see `integrate_fixed`): 5 per sub-step (4 stages
/// and a re-evaluation after a stroke clamp) and one first stage.
pub fn fixed_step_evaluation_bound(dt: f64, max_step: f64) -> u64 {
    5 * substep_count(dt, max_step) + 1
}

/// `base + factor·rate`, component by component over the first `active` components (the rest
/// are copied: their rates are exactly 0, see [`Chassis::active_components`]).
fn advanced(base: &Packed, factor: f64, rate: &Packed, active: usize) -> Packed {
    let mut out = *base;
    for (value, rate) in out.iter_mut().zip(rate).take(active) {
        *value += factor * rate;
    }
    out
}

/// The earliest fraction of a sub-step beyond `after` at which a gap changes sign (linear
/// interpolation between its values at the start and the end), if any does: touchdowns (a gap
/// turning negative) always, lift-offs (turning positive) only when `lift_offs`.
fn first_crossing(
    start: &[[f64; SEGMENTS]; WHEEL_COUNT],
    end: &[[f64; SEGMENTS]; WHEEL_COUNT],
    after: f64,
    lift_offs: bool,
) -> Option<f64> {
    let (start, end) = (start.as_flattened(), end.as_flattened());
    // Almost always no gap changes sign at all: a branch-free count of every sign change first
    // (it vectorizes; counting only the located ones below costs 1 % more of P3, measured).
    let changes: u32 = start
        .iter()
        .zip(end)
        .map(|(a, b)| u32::from((*a > 0.0) != (*b > 0.0)))
        .sum();
    if changes == 0 {
        return None;
    }
    let mut earliest: Option<f64> = None;
    for (a, b) in start.iter().zip(end) {
        let counted = if *a > 0.0 {
            *b <= 0.0
        } else {
            lift_offs && *b > 0.0
        };
        if counted && a.is_finite() && b.is_finite() {
            let fraction = a / (a - b);
            if fraction > after && fraction < 1.0 && earliest.is_none_or(|e| fraction < e) {
                earliest = Some(fraction);
            }
        }
    }
    earliest
}

/// What happened during a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepReport {
    /// Cylinders that reached a stroke stop during this step (they were not on it before), so
    /// that a caller can warn once per event.
    pub new_stops: StopFlags,
    /// Sub-steps taken, and attempts not taken (rejected by the error estimate, retried to end
    /// at an event, or outside the model's validity); each attempt costs four evaluations
    /// (k₂…k₅).
    pub substeps: u32,
    pub rejected: u32,
    /// Model evaluations (right-hand sides) the step made, every kind counted: the stages of
    /// every attempt, a start's first stage when no cached derivative serves it, the
    /// re-evaluation after a stroke clamp.
    pub evaluations: u32,
}

impl StepReport {
    fn merge(&mut self, other: &StepReport) {
        self.substeps += other.substeps;
        self.rejected += other.rejected;
        self.evaluations += other.evaluations;
        for (mine, theirs) in self
            .new_stops
            .lift
            .iter_mut()
            .chain(self.new_stops.drop.iter_mut())
            .zip(other.new_stops.lift.iter().chain(&other.new_stops.drop))
        {
            *mine |= *theirs;
        }
    }

    /// The stops in `now` that are not in `before`.
    fn new_stops(now: &StopFlags, before: &StopFlags) -> Self {
        let mut report = Self::default();
        for (new, (now, before)) in report
            .new_stops
            .lift
            .iter_mut()
            .chain(report.new_stops.drop.iter_mut())
            .zip(
                now.lift
                    .iter()
                    .chain(&now.drop)
                    .zip(before.lift.iter().chain(&before.drop)),
            )
        {
            *new = *now && !*before;
        }
        report
    }
}

/// Where a step starts: the state's configuration, its cached derivative (when it belongs to
/// this configuration and these inputs), the stops and the proposed sub-step.
struct StepStart {
    configuration: Configuration,
    first: FirstStage,
    stops: StopFlags,
    suggested_step: f64,
}

/// How a step ended (its configuration and the derivative there are in the derivative cache the
/// sub-steps ran in), with the next proposed sub-step.
struct StepEnd {
    stops: StopFlags,
    suggested_step: f64,
    report: StepReport,
    /// When the last sub-step ended past the target: where it started.
    straddle: Option<LastStart>,
}

/// The start of a sub-step that ends past the step's target.
struct LastStart {
    start: Configuration,
    start_derivative: Packed,
    start_stops: StopFlags,
    new_stops: StopFlags,
    /// The vibration meter's input at the sub-step's end (the meter stops at the target).
    end_comfort: MeterInput,
}

/// Where a step's first stage comes from. One per step, on the stack: the large variant costs
/// nothing there, and boxing it would allocate.
#[allow(clippy::large_enum_variant)]
enum FirstStage {
    /// The derivative cached at the start: already in the cache the sub-steps run in (not
    /// copied out and back).
    Cached,
    /// The straddling sub-step's derivative at its end (the cached evaluation is that state's).
    Given(Packed),
    /// Neither: evaluated anew.
    Evaluate,
}

/// Where a step ends: its time and yaw, its length, and whether the last sub-step may run past
/// it (`open`, see `Chassis::step`).
#[derive(Clone, Copy)]
struct StepTarget {
    time: f64,
    joint_yaw: f64,
    dt: f64,
    open: bool,
}

/// The (last, length) of an open step's next sub-step of length `this` with `remaining` to go:
/// one that reaches within rounding of the end ends on it (its length is then `remaining`).
fn open_substep(this: f64, remaining: f64) -> (bool, f64) {
    if (this - remaining).abs() <= 1e-9 * remaining {
        (true, remaining)
    } else {
        (this > remaining, this)
    }
}

/// One sub-step's result: the new configuration, the derivative there and the error estimate
/// relative to the tolerance. Written in place by `attempt` (moving these ≈ 430 bytes by value
/// cost a `memcpy` each time).
struct Attempt {
    next: Configuration,
    derivative: Packed,
    error: f64,
    /// Model evaluations made by the attempts written here (counted before each is made).
    evaluations: u32,
}

impl Chassis {
    /// The rate at which the prescribed yaw joint moves toward the steering input over `dt`.
    fn yaw_rate(&self, state: &ChassisState, inputs: &ChassisInputs, dt: f64) -> f64 {
        let limit = self.parameters.steering_max_rate;
        ((inputs.steering_angle - state.configuration.joint_yaw) / dt).clamp(-limit, limit)
    }

    /// Evaluates the model at `configuration` into `work` and writes dy/dt into `rate`.
    fn derivative(
        &self,
        configuration: &Configuration,
        yaw_rate: f64,
        inputs: &ChassisInputs,
        work: &mut Evaluation,
        rate: &mut Packed,
    ) -> Result<(), ChassisError> {
        self.evaluate(configuration, yaw_rate, inputs, work)?;
        *rate = Self::packed_derivative(configuration, work);
        Ok(())
    }

    /// One integration step of length `dt` (s): sub-steps of the embedded pair above, each
    /// accepted when its error estimate is within the tolerance, otherwise retried shorter
    /// (down to `solver.maxStep`/1024, accepted whatever its error). A sub-step that leaves the
    /// model's validity is retried shorter as well; at the shortest sub-step the step fails.
    /// On error the configuration, the stops and the proposed sub-step are unchanged; the
    /// derivative cache is dropped (its evaluation was overwritten in place while its key still
    /// names the start state, so it would match a state it no longer describes).
    pub fn step(
        &self,
        state: &mut ChassisState,
        inputs: &ChassisInputs,
        dt: f64,
    ) -> Result<StepReport, ChassisError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ChassisError::invalid(
                state.configuration.time,
                "the step size must be finite and > 0",
            ));
        }
        if !(inputs.drive_speed.is_finite()
            && inputs.steering_angle.is_finite()
            && inputs
                .cylinder_velocities
                .iter()
                .all(|c| c.lift.is_finite() && c.drop.is_finite())
            && inputs.crane_force.iter().all(|v| v.is_finite())
            && inputs.crane_torque.iter().all(|v| v.is_finite())
            && inputs.drive_torques.iter().all(|v| v.is_finite()))
        {
            return Err(ChassisError::invalid(
                state.configuration.time,
                "an input is not finite",
            ));
        }
        let yaw_rate = self.yaw_rate(state, inputs, dt);
        // Where this step ends: the time and the yaw a step of `dt` from the state reaches.
        let target = StepTarget {
            time: state.configuration.time + dt,
            joint_yaw: state.configuration.joint_yaw + yaw_rate * dt,
            dt,
            open: false,
        };
        // Going on inside the sub-step that straddles the last communication point (see
        // `continuation`): when it reaches this step's end, the step is served from it alone.
        let continuing = state
            .straddle
            .as_ref()
            .is_some_and(|straddle| straddle.continues(&state.configuration, yaw_rate, inputs));
        if let Some(straddle) = state.straddle.as_mut().filter(|_| continuing) {
            // In place: a straddle is ≈ 1 kB, and this is every short step's whole work.
            if straddle.reaches(target.time) {
                let served = self.dense_output(straddle, target.time, target.joint_yaw);
                straddle.served = served;
                state.configuration = served;
                state
                    .comfort
                    .accept_toward(served.time, straddle.end.time, &straddle.end_comfort);
                return Ok(StepReport::default());
            }
        }
        // Borrowed, not copied: a straddle is ≈ 1 kB, and the copy was made at every step.
        let straddle = state.straddle.as_ref().filter(|_| continuing);
        let cached_first = |state: &ChassisState, configuration: &Configuration| {
            // The configuration before the inputs: it usually differs, in its first field (the
            // time), where the inputs (≈ 130 instructions to compare) usually do not.
            state.cache.as_ref().is_some_and(|cache| {
                cache.yaw_rate == yaw_rate
                    && cache.configuration == *configuration
                    && cache.inputs == *inputs
            })
        };
        // The vibration meter (≈ 600 B) is copied once into the step and once back when it
        // succeeds (a failed step leaves it as it was), not carried by value through the
        // step's start and end.
        let mut comfort = state.comfort;
        if let Some(straddle) = straddle {
            // The meter stopped at the served point: the rest of the straddling sub-step's
            // piece first.
            comfort.accept(straddle.end.time, &straddle.end_comfort);
        }
        // The sub-steps work in the cached evaluation in place (a few kB, not copied): its leg
        // poses seed the pose cache. When it does not belong to the start (a deserialized state
        // going on from a straddling sub-step), the first stage is evaluated anew into it, so
        // that its contact gaps are the start's. (A cached first stage belongs to it by the
        // comparison that found it, so only the straddle's own derivative needs the check.)
        let evaluated_at = |configuration: &Configuration| {
            state
                .cache
                .as_ref()
                .is_some_and(|cache| cache.configuration == *configuration)
        };
        let (start, carried) = match straddle {
            // From the straddling sub-step's end, where the integrator is; its stops are
            // reported now that a step passes them.
            Some(straddle) => (
                StepStart {
                    configuration: straddle.end,
                    first: if cached_first(state, &straddle.end) {
                        FirstStage::Cached
                    } else if evaluated_at(&straddle.end) {
                        FirstStage::Given(straddle.end_derivative)
                    } else {
                        FirstStage::Evaluate
                    },
                    stops: straddle.end_stops,
                    suggested_step: straddle.suggested_step,
                },
                StepReport {
                    new_stops: straddle.new_stops,
                    ..StepReport::default()
                },
            ),
            None => (
                StepStart {
                    configuration: state.configuration,
                    // The derivative cached at the end of the last step is this step's first
                    // stage.
                    first: if cached_first(state, &state.configuration) {
                        FirstStage::Cached
                    } else {
                        FirstStage::Evaluate
                    },
                    stops: state.stops,
                    suggested_step: state.suggested_step,
                },
                StepReport::default(),
            ),
        };
        // Short steps run on the integrator's own sub-steps, past the communication point, when
        // the inputs and the yaw rate are those of the last step: the derivative is still the
        // one the integrator holds (a changed input restarts the integration at the
        // communication point, its last sub-step ending on it). Steps of more than half
        // `solver.maxStep` end their last sub-step on the communication point as before: that
        // costs at most a short sub-step per step and serves every point from the grid. The
        // decision rests on serialized fields only, so that a state round trip reproduces it.
        let this_drive = StepDrive {
            yaw_rate,
            inputs: *inputs,
        };
        let fixed = self.parameters.solver_mode == SolverMode::FixedStep;
        let target = StepTarget {
            open: !fixed
                && dt <= 0.5 * self.parameters.max_step
                && state.last_drive == Some(this_drive),
            ..target
        };
        // A failed step drops the cache (see above) and leaves the state as it was.
        let cache = state
            .cache
            .get_or_insert_with(|| DerivativeCache::unset(self, &start.configuration, inputs));
        let integrated = if fixed {
            self.integrate_fixed(&start, yaw_rate, inputs, &target, cache, &mut comfort)
        } else {
            self.integrate(&start, yaw_rate, inputs, &target, cache, &mut comfort)
        };
        match integrated {
            Ok(mut end) => {
                // The sub-steps left their end and its derivative in the cache.
                cache.yaw_rate = yaw_rate;
                cache.inputs = *inputs;
                end.report.merge(&carried);
                match end.straddle {
                    Some(last) => {
                        // Built in its place in the state (≈ 1.3 kB), then served from there.
                        let straddle = state.straddle.insert(Straddle {
                            start: last.start,
                            start_derivative: last.start_derivative,
                            end: cache.configuration,
                            end_derivative: cache.derivative,
                            end_stops: end.stops,
                            new_stops: last.new_stops,
                            suggested_step: end.suggested_step,
                            yaw_rate,
                            inputs: *inputs,
                            end_comfort: last.end_comfort,
                            served: cache.configuration,
                        });
                        let served = self.dense_output(straddle, target.time, target.joint_yaw);
                        straddle.served = served;
                        state.configuration = served;
                        state.stops = last.start_stops;
                    }
                    None => {
                        state.configuration = cache.configuration;
                        state.stops = end.stops;
                        state.straddle = None;
                    }
                }
                state.suggested_step = end.suggested_step;
                state.comfort = comfort;
                state.last_drive = Some(this_drive);
                Ok(end.report)
            }
            Err(error) => {
                state.cache = None;
                Err(error)
            }
        }
    }

    /// What both solver modes' sub-steps start from: the first stage's derivative (the cached
    /// one, or evaluated into `work`), the vibration meter restarted there (it reads every
    /// accepted sub-step's end, `work` being the evaluation there, linear in between, so this
    /// step's first piece starts at the start's evaluation) and the first attempt, which counts
    /// that evaluation.
    fn begin_substeps(
        &self,
        start: &StepStart,
        yaw_rate: f64,
        inputs: &ChassisInputs,
        work: &mut Evaluation,
        comfort: &mut VibrationMeter,
        first: &mut Packed,
    ) -> Result<Attempt, ChassisError> {
        let mut evaluations = 0;
        match &start.first {
            FirstStage::Cached => {}
            FirstStage::Given(derivative) => *first = *derivative,
            FirstStage::Evaluate => {
                evaluations = 1;
                self.derivative(&start.configuration, yaw_rate, inputs, work, first)?;
            }
        }
        comfort.restart(start.configuration.time, &self.comfort_input(work));
        let candidate = Attempt {
            next: start.configuration,
            derivative: *first,
            error: 0.0,
            evaluations,
        };
        Ok(candidate)
    }

    /// The sub-steps of one `step` from `start` to `target`, evaluating into `work`. An open
    /// target lets the last sub-step run past its time (see `step`); it is then the returned
    /// `straddle`.
    fn integrate(
        &self,
        start: &StepStart,
        yaw_rate: f64,
        inputs: &ChassisInputs,
        target: &StepTarget,
        cache: &mut DerivativeCache,
        comfort: &mut VibrationMeter,
    ) -> Result<StepEnd, ChassisError> {
        // The sub-steps run in the cache in place: the evaluation, the current configuration
        // and its derivative (≈ 0.8 kB not copied out at the end; a failed step drops it).
        let DerivativeCache {
            configuration: current,
            derivative: first,
            evaluation: work,
            ..
        } = cache;
        let dt = target.dt;
        let open = target.open;
        let max_step = self.parameters.max_step;
        *current = start.configuration;
        let mut candidate = self.begin_substeps(start, yaw_rate, inputs, work, comfort, first)?;
        // On its own grid (open) the integrator's sub-steps do not depend on the step's length.
        let shortest = if open {
            max_step / MIN_FRACTION
        } else {
            max_step.min(dt) / MIN_FRACTION
        };
        let (end_time, end_yaw) = (target.time, target.joint_yaw);
        // The start of the last accepted sub-step, its derivative and stops, and the stops new
        // over it: the straddling sub-step when it ends past `end_time`.
        let mut last_start: Option<LastStart> = None;
        let lengths_from_state = !matches!(
            self.parameters.leg_mode,
            LegMode::Locked | LegMode::TerrainFollowing | LegMode::Force
        );
        let follows_schedule = matches!(
            self.parameters.leg_mode,
            LegMode::ScheduleCylinder | LegMode::ScheduleWheel
        );
        // The normal force k·δ + c·δ̇ jumps by c·δ̇ at a touchdown; at a lift-off it is already
        // zero (clamped) when the gap reaches zero unless the tyre is undamped, where the gap's
        // sign change is the force's kink. Smooth crossings are not located.
        let lift_off_events = self.parameters.tyre.vertical_damping == 0.0;
        let mut stops = start.stops;
        let mut report = StepReport::default();
        // The last rejected sub-step from the current start: (length, error).
        let mut rejected: Option<(f64, f64)> = None;
        // Start from the sub-step the controller proposed at the end of the last step.
        let mut h = match (start.suggested_step > 0.0, open) {
            (true, false) => start.suggested_step.min(dt),
            (true, true) => start.suggested_step.min(max_step),
            (false, _) => dt,
        };
        // Contact events: the segment gaps at the current start, the sub-step length that ends
        // just past the earliest crossing inside the last attempt, and how often it was moved
        // from this start.
        let mut start_gaps = work.gaps;
        let mut event_target: Option<f64> = None;
        let mut relocations = 0_u32;
        // An open step integrates from the straddling sub-step's end, at most one longest
        // sub-step past the target.
        let most_attempts = if open {
            max_attempts(end_time - current.time + max_step, shortest)
        } else {
            max_attempts(dt, shortest)
        };
        let mut attempts = 0_u64;
        loop {
            attempts += 1;
            if attempts > most_attempts {
                return Err(ChassisError::invalid(
                    current.time,
                    "the step needed more sub-step attempts than its bound (see max_attempts)",
                ));
            }
            let remaining = end_time - current.time;
            let (last, this) = match event_target.take() {
                // Open: the proposed sub-step (or the event target), past the end if it gets
                // there; one that ends within rounding of it ends on it.
                Some(this) if open => open_substep(this, remaining),
                None if open => open_substep(h.min(max_step), remaining),
                Some(target) if target < remaining * (1.0 - 1e-9) => (false, target),
                Some(_) => (true, remaining),
                None => {
                    let last = h >= remaining * (1.0 - 1e-9);
                    let this = if last {
                        remaining
                    } else if 2.0 * h > remaining {
                        0.5 * remaining
                    } else {
                        h
                    };
                    (last, this)
                }
            };
            let end = if last && this == remaining {
                (end_time, end_yaw)
            } else {
                (current.time + this, current.joint_yaw + yaw_rate * this)
            };
            let outcome = self.attempt(
                current,
                first,
                end,
                yaw_rate,
                inputs,
                this,
                work,
                &mut candidate,
            );
            if let (Ok(()), true) = (&outcome, relocations < MAX_RELOCATIONS) {
                // A crossing within the shortest sub-step of the start is left to the error
                // control (it costs at most that much straddling).
                let after = shortest / this;
                let contact = first_crossing(&start_gaps, &work.gaps, after, lift_off_events);
                let schedule = if follows_schedule {
                    first_schedule_boundary(
                        self.schedule_clock(current.time, current.distance, 0.0).0,
                        self.schedule_clock(candidate.next.time, candidate.next.distance, 0.0)
                            .0,
                        after,
                    )
                } else {
                    None
                };
                let earliest = match (contact, schedule) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                };
                if let Some(fraction) = earliest {
                    let before = fraction * this;
                    let margin = (EVENT_MARGIN * before).max(shortest * EVENT_MARGIN);
                    if this - before > 2.0 * margin {
                        relocations += 1;
                        report.rejected += 1;
                        event_target = Some(before + margin);
                        continue;
                    }
                }
            }
            match outcome {
                Ok(()) if candidate.error <= 1.0 || this <= shortest => {
                    let error = candidate.error;
                    let next = &mut candidate.next;
                    let integrated = next.cylinders;
                    let flags = self.settle_cylinders(&mut next.cylinders, &work.legs);
                    if lengths_from_state && next.cylinders != integrated {
                        candidate.evaluations += 1;
                        self.derivative(next, yaw_rate, inputs, work, &mut candidate.derivative)?;
                    }
                    // No growth right after a rejection by the error estimate (Hairer, Nørsett &
                    // Wanner I, §II.4); event retries and validity retries do not count.
                    let growth = if rejected.is_some() { 1.0 } else { MAX_GROWTH };
                    rejected = None;
                    start_gaps = work.gaps;
                    relocations = 0;
                    let new_stops = StepReport::new_stops(&flags, &stops);
                    // The vibration meter reads every accepted sub-step's end (`work` is the
                    // evaluation there), linear in between.
                    let comfort_input = self.comfort_input(work);
                    let straddling = last && this != remaining;
                    if straddling {
                        // Straddling: its stops count when a step passes its end.
                        last_start = Some(LastStart {
                            start: *current,
                            start_derivative: *first,
                            start_stops: stops,
                            new_stops: new_stops.new_stops,
                            end_comfort: comfort_input,
                        });
                    } else {
                        report.merge(&new_stops);
                    }
                    report.substeps += 1;
                    stops = flags;
                    *current = candidate.next;
                    *first = candidate.derivative;
                    if straddling {
                        // Only up to the communication point: the meter's values belong to the
                        // state served there.
                        comfort.accept_toward(end_time, current.time, &comfort_input);
                    } else {
                        comfort.accept(current.time, &comfort_input);
                    }
                    h = this * (SAFETY * error.max(1e-12).powf(ERROR_EXPONENT)).min(growth);
                    if last {
                        break;
                    }
                }
                Ok(()) => {
                    let error = candidate.error;
                    // A discontinuity inside the sub-step makes the error fall more slowly than
                    // the method's order: after a second rejection from the same start, use the
                    // order the two estimates show (between 1 and the method's).
                    let exponent = match rejected {
                        Some((previous_h, previous_error)) if previous_error > error => {
                            let order = (previous_error / error).ln() / (previous_h / this).ln();
                            -1.0 / order.clamp(1.0, -1.0 / ERROR_EXPONENT)
                        }
                        _ => ERROR_EXPONENT,
                    };
                    rejected = Some((this, error));
                    report.rejected += 1;
                    h = this * (SAFETY * error.powf(exponent)).max(MAX_SHRINK);
                }
                Err(error) => {
                    if this <= shortest {
                        return Err(error);
                    }
                    report.rejected += 1;
                    h = this * 0.25;
                }
            }
            h = h.max(shortest);
        }
        report.evaluations = candidate.evaluations;
        Ok(StepEnd {
            stops,
            suggested_step: h,
            report,
            straddle: last_start,
        })
    }

    /// The sub-steps of one `step` in `solver.mode` = fixed step (real time): ⌈dt /
    /// `solver.maxStep`⌉ equal RK4 sub-steps from `start` to `target`, each taken as it is. No
    /// error control (the embedded estimate is computed by `attempt` and ignored), no event
    /// location (a touchdown or a schedule boundary inside a sub-step is integrated across, the
    /// accuracy loss docs/chassis-model.md measures), no continuation past the target, no retry:
    /// a sub-step that leaves the model's validity fails the step. The work is therefore fixed by
    /// dt alone: 4 evaluations per sub-step (k₂, k₃, k₄ and k₅ = f(y₁), the next sub-step's k₁
    /// and the evaluation the outputs read), one more after a sub-step whose cylinders were
    /// clamped to a stroke stop (moving legs only), and one at the start when no cached derivative
    /// serves it (an input changed): [`fixed_step_evaluation_bound`].
    fn integrate_fixed(
        &self,
        start: &StepStart,
        yaw_rate: f64,
        inputs: &ChassisInputs,
        target: &StepTarget,
        cache: &mut DerivativeCache,
        comfort: &mut VibrationMeter,
    ) -> Result<StepEnd, ChassisError> {
        // The sub-steps run in the cache in place: the evaluation, the current configuration
        // and its derivative (≈ 0.8 kB not copied out at the end; a failed step drops it).
        let DerivativeCache {
            configuration: current,
            derivative: first,
            evaluation: work,
            ..
        } = cache;
        let count = substep_count(target.dt, self.parameters.max_step);
        let h = target.dt / count as f64;
        let origin = start.configuration;
        *current = origin;
        let mut candidate = self.begin_substeps(start, yaw_rate, inputs, work, comfort, first)?;
        // As in `integrate`: in force mode the lengths follow the leg coordinates (nothing is
        // clamped), so a settled length needs no new evaluation.
        let lengths_from_state = !matches!(
            self.parameters.leg_mode,
            LegMode::Locked | LegMode::TerrainFollowing | LegMode::Force
        );
        let mut stops = start.stops;
        let mut report = StepReport::default();
        for index in 1..=count {
            // Each sub-step's end from the step's start (no sum of rounded lengths), the last
            // exactly on the target.
            let end = if index == count {
                (target.time, target.joint_yaw)
            } else {
                let offset = index as f64 * h;
                (origin.time + offset, origin.joint_yaw + yaw_rate * offset)
            };
            self.attempt(
                current,
                first,
                end,
                yaw_rate,
                inputs,
                h,
                work,
                &mut candidate,
            )?;
            let next = &mut candidate.next;
            let integrated = next.cylinders;
            let flags = self.settle_cylinders(&mut next.cylinders, &work.legs);
            if lengths_from_state && next.cylinders != integrated {
                candidate.evaluations += 1;
                self.derivative(next, yaw_rate, inputs, work, &mut candidate.derivative)?;
            }
            report.merge(&StepReport::new_stops(&flags, &stops));
            report.substeps += 1;
            stops = flags;
            *current = candidate.next;
            *first = candidate.derivative;
            comfort.accept(current.time, &self.comfort_input(work));
        }
        report.evaluations = candidate.evaluations;
        Ok(StepEnd {
            stops,
            // The variable-step proposal is untouched, so that nothing of this mode carries
            // into a state that is later stepped otherwise.
            suggested_step: start.suggested_step,
            report,
            straddle: None,
        })
    }

    /// One sub-step of length `h` from `start` (whose derivative is `first`) to the time and
    /// yaw `end`, with the error estimate relative to the tolerance (the root mean square over the
    /// components of error / (tolerance·(1 + max(|y₀|, |y₁|))), the norm of Hairer, Nørsett &
    /// Wanner I, §II.4), written into `out`. `work` ends as the evaluation at the new
    /// configuration.
    #[allow(clippy::too_many_arguments)]
    fn attempt(
        &self,
        start: &Configuration,
        first: &Packed,
        end: (f64, f64),
        yaw_rate: f64,
        inputs: &ChassisInputs,
        h: f64,
        work: &mut Evaluation,
        out: &mut Attempt,
    ) -> Result<(), ChassisError> {
        let y0 = start.pack();
        let active = self.active_components();
        // The stage at `node`·h with the integrated part y₀ + `factor`·h·`rate`, into `stage`.
        let evaluate_stage =
            |node: f64, factor: f64, rate: &Packed, work: &mut Evaluation, stage: &mut Packed| {
                let offset = node * h;
                let configuration = Configuration::from_packed(
                    &advanced(&y0, factor * h, rate, active),
                    start.time + offset,
                    start.joint_yaw + yaw_rate * offset,
                );
                self.derivative(&configuration, yaw_rate, inputs, work, stage)
            };
        let k1 = first;
        let (mut k2, mut k3, mut k4) = ([0.0; PACKED], [0.0; PACKED], [0.0; PACKED]);
        out.evaluations += 1;
        evaluate_stage(0.5, 0.5, k1, work, &mut k2)?;
        out.evaluations += 1;
        evaluate_stage(0.5, 0.5, &k2, work, &mut k3)?;
        out.evaluations += 1;
        evaluate_stage(1.0, 1.0, &k3, work, &mut k4)?;
        let mut y1 = y0;
        let sixth = h / 6.0;
        for ((y, a), ((b, c), d)) in y1
            .iter_mut()
            .zip(k1)
            .zip(k2.iter().zip(&k3).zip(&k4))
            .take(active)
        {
            *y += sixth * (a + 2.0 * (b + c) + d);
        }
        out.next = Configuration::from_packed(&y1, end.0, end.1);
        // `Configuration::is_finite` without packing the state again: y₁ is its packed form but
        // for the normalized quaternion (a non-finite y₁ quaternion normalizes to non-finite).
        let finite = y1.iter().all(|v| v.is_finite())
            && out
                .next
                .rear_orientation
                .coords
                .iter()
                .all(|v| v.is_finite())
            && end.0.is_finite()
            && end.1.is_finite();
        if !finite {
            return Err(ChassisError::invalid(
                start.time,
                "the state became non-finite",
            ));
        }
        out.evaluations += 1;
        self.derivative(&out.next, yaw_rate, inputs, work, &mut out.derivative)?;
        let tolerance = self.tolerance;
        let mut squares = 0.0_f64;
        // Over the active components only: the others' estimates are exactly 0 and add nothing.
        for ((k4, k5), (a, b)) in k4
            .iter()
            .zip(&out.derivative)
            .zip(y0.iter().zip(&y1))
            .take(active)
        {
            let estimate = sixth * (k4 - k5);
            let scaled = estimate / (tolerance * (1.0 + a.abs().max(b.abs())));
            squares += scaled * scaled;
        }
        out.error = (squares / self.integrated_components() as f64).sqrt();
        Ok(())
    }

    /// Advances by `interval` in equal sub-steps no longer than `solver.maxStep`. On error the
    /// state is left at the last good sub-step.
    pub fn advance(
        &self,
        state: &mut ChassisState,
        inputs: &ChassisInputs,
        interval: f64,
    ) -> Result<StepReport, ChassisError> {
        if !(interval.is_finite() && interval > 0.0) {
            return Err(ChassisError::invalid(
                state.configuration.time,
                "the interval must be finite and > 0",
            ));
        }
        let count = (interval / self.parameters.max_step * (1.0 - 1e-12))
            .ceil()
            .max(1.0);
        let dt = interval / count;
        let mut report = StepReport::default();
        // `count` is a small positive integer here (the interval and the step are validated).
        let steps = count as u64;
        for _ in 0..steps {
            let one = self.step(state, inputs, dt)?;
            report.merge(&one);
        }
        Ok(report)
    }

    /// The most sub-step attempts one [`Chassis::step`] of length `dt` may make
    /// ([`max_attempts`]).
    pub fn attempt_bound(&self, dt: f64) -> u64 {
        max_attempts(dt, self.parameters.max_step.min(dt) / MIN_FRACTION)
    }

    /// The components the error norm averages over: the 26 of every mode, and the six wheel
    /// spins with the torque drive (constant otherwise, where they would only dilute it).
    fn integrated_components(&self) -> usize {
        let spins = match self.parameters.drive {
            crate::model::tyre::Drive::Torque => WHEEL_COUNT,
            _ => 0,
        };
        // The force-driven legs' (θ1, φ, θ̇1, φ̇) block moves only in legs.mode = force.
        let legs = match self.parameters.leg_mode {
            LegMode::Force => LEG_PACKED,
            _ => 0,
        };
        BASE_PACKED + spins + legs
    }

    /// How many leading packed components move in this mode: the 26 of every mode, the six wheel
    /// spins after them with the torque drive, and the force-driven legs' block after the spins
    /// in legs.mode = force (the spins then come along). The rates of the components beyond are
    /// exactly 0 (`packed_derivative` writes the blank spin accelerations and leg rates there), so
    /// a stage, the new state and the error norm over the active components alone are the same
    /// numbers: y + c·0 = y for the constant values there (+0 or non-zero: the spins 0, the
    /// neutral leg angles, their rates 0), and a zero estimate adds nothing to the sum of squares.
    fn active_components(&self) -> usize {
        match (self.parameters.leg_mode, self.parameters.drive) {
            (LegMode::Force, _) => PACKED,
            (_, crate::model::tyre::Drive::Torque) => BASE_PACKED + WHEEL_COUNT,
            _ => BASE_PACKED,
        }
    }

    /// Number of sub-steps `advance` uses for `interval`.
    pub fn substeps(&self, interval: f64) -> u64 {
        substep_count(interval, self.parameters.max_step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_earliest_sign_change_of_a_gap_is_located_by_interpolation() {
        let mut start = [[f64::INFINITY; SEGMENTS]; WHEEL_COUNT];
        let mut end = start;
        assert_eq!(first_crossing(&start, &end, 0.0, true), None);
        // Touchdown of wheel 2 a quarter of the way, lift-off of wheel 4 at 60 %.
        start[2][0] = 0.01;
        end[2][0] = -0.03;
        start[4][3] = -0.006;
        end[4][3] = 0.004;
        assert_eq!(first_crossing(&start, &end, 0.0, true), Some(0.25));
        end[2][0] = 0.005;
        assert_eq!(first_crossing(&start, &end, 0.0, true), Some(0.6));
        // Lift-offs only when asked for (an undamped tyre).
        assert_eq!(first_crossing(&start, &end, 0.0, false), None);
        // Crossings before `after` are skipped.
        assert_eq!(first_crossing(&start, &end, 0.7, true), None);
        // A segment coming into reach (from +∞) is no event.
        end[5][1] = -0.001;
        assert_eq!(first_crossing(&start, &end, 0.0, true), Some(0.6));
    }
}
