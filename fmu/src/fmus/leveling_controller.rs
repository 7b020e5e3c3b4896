//! `LevelingController.fmu`: the closed-loop leg controller of issue 7 as an FMI 2.0
//! Co-Simulation FMU.
//!
//! The control law is [`crate::model::controller`]; this file declares the variables and maps
//! the shell's calls onto it. Each input carries the name of the `ForestryChassis` output it
//! reads, each output the name of the chassis input it drives, so that a master can wire the two
//! FMUs by name.
//!
//! Sampling: whenever the inputs change (the shell calls `update_outputs`), the law evaluates them
//! as the sample of the current communication point and the outputs show the resulting cylinder
//! speeds at once (direct feedthrough: a master that passes the chassis outputs first and then
//! reads the controller closes the loop without delay). `fmi2DoStep` commits that sample and
//! advances. Until a master sets an input after `fmi2ExitInitializationMode`, no sample is taken
//! and the outputs are zero. After a step the sample of the inputs then held is evaluated when a
//! getter first reads (the shell's deferred outputs), or by the next `fmi2DoStep` if none does:
//! the same samples are committed as with an evaluation right after every step, and a master
//! that sets the inputs before reading pays for one evaluation per step instead of two.
//!
//! Co-Simulation only (issue 15): the law is a sampled controller discretized for its
//! communication step (its filter and its loops advance once per fmi2DoStep, with the step as
//! the sample period), so it has no continuous-time ODE to hand to an importer's integrator. An
//! ME form would need a `sampling.period` parameter and time events, and would change what the
//! controller does under a given master; that is left for later. Its library still exports every
//! FMI 2.0 function (full-API importers load it); the Model Exchange ones answer fmi2Error with
//! [`CO_SIMULATION_ONLY`], and fmi2Instantiate refuses `fmi2ModelExchange` with it.

mod scanner_inputs;

use modeldescription::{ModelInfo, RealAttributes, Variability};
use serde::{Deserialize, Serialize};

use super::info::{enumeration, project_model_info};
use crate::fmi2::variables::{real, real_unset, RealAttributesExt, TableCell};
use crate::fmi2::{Diagnostics, FmuModel, ModelError, VariableTable};
use crate::model::chassis::{Cylinders, LEG_COUNT, SCANNER_POINTS};
use crate::model::controller::law::Evaluation;
use crate::model::controller::{
    Commands, LevelingController as Law, LevelingParameters, Measurements, PreviewSource,
};
use crate::model::terrain::ObstacleShape;
use scanner_inputs::ScannerInputsSet;

/// The controller FMU: parameters, the latest inputs, the law and its last commands.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LevelingController {
    parameters: LevelingParameters,
    inputs: Measurements,
    /// Built from `parameters` by `initialize`.
    law: Option<Law>,
    /// The sample at the current communication point, committed by the next `advance`.
    pending: Option<Evaluation>,
    /// The inputs at the end of the last step while its sample is not evaluated yet: the
    /// evaluation after a step waits for the first getter (it is then of the inputs as they are,
    /// as always after a setter) or, if none comes, for the next `advance`, which evaluates
    /// these, as an evaluation right after the step would have.
    #[serde(default)]
    deferred: Option<Measurements>,
    /// Whether a master has set an input since initialization (before that no sample is taken).
    inputs_set: bool,
    /// Which scanner inputs a master has set since instantiation (the first step names the
    /// others when the scanner preview reads them).
    #[serde(default)]
    scanner_inputs_set: ScannerInputsSet,
    /// Length of the last communication step (s); the default experiment's before the first.
    last_step: Option<f64>,
    commands: Commands,
}

/// The step length assumed before the first `fmi2DoStep` (the default experiment's).
const DEFAULT_STEP: f64 = 0.0075;

const LEG_NAMES: [&str; LEG_COUNT] = ["front-left", "front-right", "rear-left", "rear-right"];

fn leg_lengths(m: &LevelingController, leg: usize) -> Cylinders {
    m.inputs.cylinders.get(leg).copied().unwrap_or_default()
}

fn set_leg_length(m: &mut LevelingController, leg: usize, lift: bool, value: f64) {
    m.inputs_set = true;
    if let Some(c) = m.inputs.cylinders.get_mut(leg) {
        if lift {
            c.lift = value;
        } else {
            c.drop = value;
        }
    }
}

fn command(m: &LevelingController, leg: usize) -> Cylinders {
    m.commands
        .cylinder_velocities
        .get(leg)
        .copied()
        .unwrap_or_default()
}

/// A loop gain in 1/s (the project's unit registry has no 1/s; the description says it).
fn gain() -> RealAttributes {
    real(0.0).range(0.0, 1000.0)
}

fn ratio(start: f64, max: f64) -> RealAttributes {
    real(start).unit_only("1").range(0.0, max)
}

fn metres(start: f64) -> RealAttributes {
    real(start).unit("m", "mm")
}

fn radians(start: f64) -> RealAttributes {
    real(start).unit("rad", "deg")
}

#[rustfmt::skip]
fn declare_parameters(t: &mut VariableTable<LevelingController>) {
    type M = LevelingController;
    let d = LevelingParameters::default();
    let tunable = Variability::Tunable;
    let fixed = Variability::Fixed;
    t.real_parameter("pitch.gain", "Rear-frame pitch loop gain (1/s): rate command per rad of pitch error (rotation about the front axle)", tunable, RealAttributes { start: Some(d.pitch.gain), ..gain() }, |m: &M| m.parameters.pitch.gain, |m, v| m.parameters.pitch.gain = v);
    t.real_parameter("pitch.rateGain", "Rear-frame pitch loop: rate command per rad/s of filtered pitch rate (damping)", tunable, ratio(d.pitch.rate_gain, 100.0), |m: &M| m.parameters.pitch.rate_gain, |m, v| m.parameters.pitch.rate_gain = v);
    t.real_parameter("roll.gain", "Rear-frame roll loop gain (1/s): rate command per rad of roll error", tunable, RealAttributes { start: Some(d.roll.gain), ..gain() }, |m: &M| m.parameters.roll.gain, |m, v| m.parameters.roll.gain = v);
    t.real_parameter("roll.rateGain", "Rear-frame roll loop: rate command per rad/s of filtered roll rate (damping)", tunable, ratio(d.roll.rate_gain, 100.0), |m: &M| m.parameters.roll.rate_gain, |m, v| m.parameters.roll.rate_gain = v);
    t.real_parameter("jointPitch.gain", "Joint-pitch loop gain (1/s, heave of J): rate command per rad of joint-pitch error", tunable, RealAttributes { start: Some(d.joint_pitch.gain), ..gain() }, |m: &M| m.parameters.joint_pitch.gain, |m, v| m.parameters.joint_pitch.gain = v);
    t.real_parameter("jointPitch.rateGain", "Joint-pitch loop: rate command per rad/s of filtered joint-pitch rate (damping)", tunable, ratio(d.joint_pitch.rate_gain, 100.0), |m: &M| m.parameters.joint_pitch.rate_gain, |m, v| m.parameters.joint_pitch.rate_gain = v);
    t.real_parameter("heave.velocityGain", "Skyhook-type correction of the heave command by J's measured vertical velocity (0 = off)", tunable, ratio(d.heave_velocity_gain, 100.0), |m: &M| m.parameters.heave_velocity_gain, |m, v| m.parameters.heave_velocity_gain = v);
    t.real_parameter("filter.frequency", "Natural frequency (Hz) of the second-order low-pass on every measured channel (keep well below the ~5-7 Hz tyre bounce modes)", fixed, real(d.filter_frequency).range(1e-3, 1000.0), |m: &M| m.parameters.filter_frequency, |m, v| m.parameters.filter_frequency = v);
    t.real_parameter("filter.damping", "Damping ratio of the measurement filter", fixed, ratio(d.filter_damping, 10.0).min(0.1), |m: &M| m.parameters.filter_damping, |m, v| m.parameters.filter_damping = v);
    t.real_parameter("cylinder.maxSpeed", "Fastest rod speed commanded to any cylinder; all legs are scaled together to respect it", tunable, real(d.max_cylinder_speed).unit("m/s", "mm/s").range(1e-6, 1.0), |m: &M| m.parameters.max_cylinder_speed, |m, v| m.parameters.max_cylinder_speed = v);
    let lift = d.leg_geometry.lift_stroke;
    let drop = d.leg_geometry.drop_stroke;
    t.real_parameter("liftCylinder.minLength", "Shortest length of every lifting cylinder L1 (stroke end)", fixed, metres(lift.min).min(0.0), |m: &M| m.parameters.leg_geometry.lift_stroke.min, |m, v| m.parameters.leg_geometry.lift_stroke.min = v);
    t.real_parameter("liftCylinder.maxLength", "Longest length of every lifting cylinder L1 (stroke end)", fixed, metres(lift.max).min(0.0), |m: &M| m.parameters.leg_geometry.lift_stroke.max, |m, v| m.parameters.leg_geometry.lift_stroke.max = v);
    t.real_parameter("dropCylinder.minLength", "Shortest length of every dropping cylinder L2 (stroke end)", fixed, metres(drop.min).min(0.0), |m: &M| m.parameters.leg_geometry.drop_stroke.min, |m, v| m.parameters.leg_geometry.drop_stroke.min = v);
    t.real_parameter("dropCylinder.maxLength", "Longest length of every dropping cylinder L2 (stroke end)", fixed, metres(drop.max).min(0.0), |m: &M| m.parameters.leg_geometry.drop_stroke.max, |m, v| m.parameters.leg_geometry.drop_stroke.max = v);
    t.real_parameter("legs.neutral.liftLength", "Neutral length of the lifting cylinders (MODEL.md §2.4): retracting uses L1 below it", fixed, metres(d.neutral_lift_length), |m: &M| m.parameters.neutral_lift_length, |m, v| m.parameters.neutral_lift_length = v);
    t.real_parameter("legs.neutral.dropLength", "Neutral length of the dropping cylinders (MODEL.md §2.4): extending uses L2 above it", fixed, metres(d.neutral_drop_length), |m: &M| m.parameters.neutral_drop_length, |m, v| m.parameters.neutral_drop_length = v);
    let l = d.layout;
    t.real_parameter("geometry.frontAxle.x", "Front wheel centres ahead of J, front frame (MODEL.md A6)", fixed, metres(l.front_axle_x), |m: &M| m.parameters.layout.front_axle_x, |m, v| m.parameters.layout.front_axle_x = v);
    t.real_parameter("geometry.frontAxle.z", "Front wheel centres relative to J, vertical, front frame (MODEL.md A7)", fixed, metres(l.front_axle_z), |m: &M| m.parameters.layout.front_axle_z, |m, v| m.parameters.layout.front_axle_z = v);
    t.real_parameter("geometry.frontLegs.x", "Wheel centres of legs 1 and 2 relative to J at the neutral pose, x (MODEL.md A7)", fixed, metres(l.front_legs_x), |m: &M| m.parameters.layout.front_legs_x, |m, v| m.parameters.layout.front_legs_x = v);
    t.real_parameter("geometry.rearLegs.x", "Wheel centres of legs 3 and 4 relative to J at the neutral pose, x (MODEL.md A7)", fixed, metres(l.rear_legs_x), |m: &M| m.parameters.layout.rear_legs_x, |m, v| m.parameters.layout.rear_legs_x = v);
    t.real_parameter("geometry.halfTrack", "Lateral offset of every wheel from the centre line", fixed, metres(l.half_track), |m: &M| m.parameters.layout.half_track, |m, v| m.parameters.layout.half_track = v);
    t.real_parameter("geometry.rearCg.x", "Rear frame's centre of mass relative to J, x (MODEL.md A9): rearFrame.vz to J's vertical velocity", fixed, metres(l.rear_cg_x), |m: &M| m.parameters.layout.rear_cg_x, |m, v| m.parameters.layout.rear_cg_x = v);
    t.real_parameter("geometry.rearCg.z", "Rear frame's centre of mass relative to J, z (MODEL.md A9)", fixed, metres(l.rear_cg_z), |m: &M| m.parameters.layout.rear_cg_z, |m, v| m.parameters.layout.rear_cg_z = v);
    t.boolean_parameter("target.latch", "true: the targets of rear pitch, rear roll and joint pitch are their values at the first step; false: the target.* parameters", d.latch_targets, |m: &M| m.parameters.latch_targets, |m, v| m.parameters.latch_targets = v);
    t.real_parameter("target.rearFrame.pitch", "Rear-frame pitch target when target.latch = false", tunable, radians(d.pitch_target).range(-0.5, 0.5), |m: &M| m.parameters.pitch_target, |m, v| m.parameters.pitch_target = v);
    t.real_parameter("target.rearFrame.roll", "Rear-frame roll target when target.latch = false", tunable, radians(d.roll_target).range(-0.5, 0.5), |m: &M| m.parameters.roll_target, |m, v| m.parameters.roll_target = v);
    t.real_parameter("target.joint.pitch", "Joint-pitch target when target.latch = false", tunable, radians(d.joint_pitch_target).range(-0.5, 0.5), |m: &M| m.parameters.joint_pitch_target, |m, v| m.parameters.joint_pitch_target = v);
    t.boolean_parameter("wheelbasePreview.enabled", "Replay the front axle's measured path (from rearFrame.vz, the attitudes and the joint angles, against distance) for each leg: feed-forward without terrain knowledge; used when preview.enabled = false", d.wheelbase_preview, |m: &M| m.parameters.wheelbase_preview, |m, v| m.parameters.wheelbase_preview = v);
    let p = d.preview;
    t.boolean_parameter("preview.enabled", "Terrain preview: the ground ahead is known (from the chassis' scanner or the obstacle's parameters, preview.source) and the legs follow it (MODEL.md §7.4 c) as feed-forward", p.enabled, |m: &M| m.parameters.preview.enabled, |m, v| m.parameters.preview.enabled = v);
    t.enumeration_parameter("preview.source", "Terrain preview's ground: 0 the chassis' terrain scanner (the scanner.*.height[k] inputs, mapped against distance; any terrain), 1 the obstacle.* parameters known exactly (the paper's one obstacle on flat ground only)", "PreviewSource", 0, |m: &M| match m.parameters.preview.source { PreviewSource::Scanner => 0, PreviewSource::Obstacle => 1 }, |m, v| m.parameters.preview.source = if v == 1 { PreviewSource::Obstacle } else { PreviewSource::Scanner });
    t.real_parameter("scanner.range", "The chassis' scanner.range (set both alike): distance from the front axle to the farthest scanner point", fixed, metres(p.scanner_range).max(crate::model::chassis::MAX_SCANNER_RANGE), |m: &M| m.parameters.preview.scanner_range, |m, v| m.parameters.preview.scanner_range = v);
    t.real_parameter("preview.horizon", "Half-width of the window over which the rate-limited feed-forward plans (it starts early enough to centre each leg's motion on the terrain's)", tunable, real(p.horizon).unit("s", "ms").range(0.0, 2.0), |m: &M| m.parameters.preview.horizon, |m, v| m.parameters.preview.horizon = v);
    t.real_parameter("preview.rateShare", "Share of each leg's top wheel speed (cylinder.maxSpeed through the leg Jacobian) the feed-forward plans with; the rest is left to the feedback", tunable, real(p.rate_share).unit_only("1").range(1e-3, 1.0), |m: &M| m.parameters.preview.rate_share, |m, v| m.parameters.preview.rate_share = v);
    t.real_parameter("preview.frontAxleStart", "World x of the front axle at t = 0 (the chassis starts with it at 0)", fixed, metres(p.front_axle_start_x).range(-1e5, 1e5), |m: &M| m.parameters.preview.front_axle_start_x, |m, v| m.parameters.preview.front_axle_start_x = v);
    t.real_parameter("tyre.radius", "Tyre radius of the preview's wheel-centre envelope (as the chassis)", fixed, metres(p.tyre_radius).range(1e-3, 2.0), |m: &M| m.parameters.preview.tyre_radius, |m, v| m.parameters.preview.tyre_radius = v);
    let o = p.obstacle;
    t.enumeration_parameter("obstacle.shape", "Preview: obstacle cross-section, 0 trapezoid, 1 box (as the chassis)", "ObstacleShape", 0, |m: &M| match m.parameters.preview.obstacle.shape { ObstacleShape::Trapezoid => 0, ObstacleShape::Box => 1 }, |m, v| m.parameters.preview.obstacle.shape = if v == 1 { ObstacleShape::Box } else { ObstacleShape::Trapezoid });
    t.real_parameter("obstacle.height", "Preview: obstacle height (as the chassis)", fixed, metres(o.height).range(0.0, 1.0), |m: &M| m.parameters.preview.obstacle.height, |m, v| m.parameters.preview.obstacle.height = v);
    t.real_parameter("obstacle.x", "Preview: world x where the obstacle begins (as the chassis)", fixed, metres(o.start_x).range(-1e5, 1e5), |m: &M| m.parameters.preview.obstacle.start_x, |m, v| m.parameters.preview.obstacle.start_x = v);
    t.real_parameter("obstacle.topLength", "Preview: length of the obstacle's plateau (as the chassis)", fixed, metres(o.top_length).range(0.0, 100.0), |m: &M| m.parameters.preview.obstacle.top_length, |m, v| m.parameters.preview.obstacle.top_length = v);
    t.real_parameter("obstacle.rampAngle", "Preview: ramp angle of the trapezoid (as the chassis)", fixed, radians(o.ramp_angle).range(1e-6, std::f64::consts::FRAC_PI_2), |m: &M| m.parameters.preview.obstacle.ramp_angle, |m, v| m.parameters.preview.obstacle.ramp_angle = v);
    t.boolean_parameter("obstacle.fullWidth", "Preview: true, the obstacle spans the width; false, only under the left wheels (as the chassis)", o.full_width, |m: &M| m.parameters.preview.obstacle.full_width, |m, v| m.parameters.preview.obstacle.full_width = v);
}

#[rustfmt::skip]
fn declare_inputs(t: &mut VariableTable<LevelingController>) {
    type M = LevelingController;
    t.real_input("rearFrame.pitch", "ForestryChassis output rearFrame.pitch: rear-frame pitch (positive nose down)", radians(0.0), |m: &M| m.inputs.rear_pitch, |m, v| { m.inputs.rear_pitch = v; m.inputs_set = true; });
    t.real_input("rearFrame.roll", "ForestryChassis output rearFrame.roll: rear-frame roll (positive left side up)", radians(0.0), |m: &M| m.inputs.rear_roll, |m, v| { m.inputs.rear_roll = v; m.inputs_set = true; });
    t.real_input("rearFrame.vz", "ForestryChassis output rearFrame.vz: vertical velocity of the rear frame's barycentre", real(0.0).unit("m/s", "mm/s"), |m: &M| m.inputs.rear_vz, |m, v| { m.inputs.rear_vz = v; m.inputs_set = true; });
    t.real_input("joint.pitch", "ForestryChassis output joint.pitch: articulation pitch, front relative to rear (positive front nose down)", radians(0.0), |m: &M| m.inputs.joint_pitch, |m, v| { m.inputs.joint_pitch = v; m.inputs_set = true; });
    t.real_input("joint.roll", "ForestryChassis output joint.roll: articulation roll (for the wheelbase preview's left/right split)", radians(0.0), |m: &M| m.inputs.joint_roll, |m, v| { m.inputs.joint_roll = v; m.inputs_set = true; });
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let index = leg + 1;
        t.real_input(&format!("leg[{index}].liftCylinder.length"), &format!("ForestryChassis output: length L1 of the lifting cylinder of leg {index} ({name})"), metres(0.25), move |m: &M| leg_lengths(m, leg).lift, move |m, v| set_leg_length(m, leg, true, v));
        t.real_input(&format!("leg[{index}].dropCylinder.length"), &format!("ForestryChassis output: length L2 of the dropping cylinder of leg {index} ({name})"), metres(0.38), move |m: &M| leg_lengths(m, leg).drop, move |m, v| set_leg_length(m, leg, false, v));
    }
    t.real_input("distance", "ForestryChassis output distance: travelled by J since t = 0 (wheelbase and terrain preview)", metres(0.0), |m: &M| m.inputs.distance, |m, v| { m.inputs.distance = v; m.inputs_set = true; });
    t.real_input("speed", "ForestryChassis output speed: forward speed of J (preview look-ahead)", real(0.0).unit("m/s", "mm/s"), |m: &M| m.inputs.speed, |m, v| { m.inputs.speed = v; m.inputs_set = true; });
    for (side, left) in [("left", true), ("right", false)] {
        for point in 0..SCANNER_POINTS {
            let index = point + 1;
            t.real_input(&format!("scanner.{side}.height[{index}]"), &format!("ForestryChassis output scanner.{side}.height[{index}]: terrain height (world z) at scanner point {index} of the {side} wheel track (scanner preview)"), metres(0.0), move |m: &M| scan_height(m, left, point), move |m, v| set_scan_height(m, left, point, v));
        }
    }
}

fn scan_height(m: &LevelingController, left: bool, point: usize) -> f64 {
    let line = if left {
        &m.inputs.scan_left
    } else {
        &m.inputs.scan_right
    };
    line.get(point).copied().unwrap_or(0.0)
}

fn set_scan_height(m: &mut LevelingController, left: bool, point: usize, value: f64) {
    m.inputs_set = true;
    m.scanner_inputs_set.mark(left, point);
    let line = if left {
        &mut m.inputs.scan_left
    } else {
        &mut m.inputs.scan_right
    };
    if let Some(height) = line.get_mut(point) {
        *height = value;
    }
}

#[rustfmt::skip]
fn declare_outputs(t: &mut VariableTable<LevelingController>) {
    type M = LevelingController;
    // Every output is computed from the current sample: it depends directly on all inputs. At
    // the end of initialization the law holds its initial commands (at rest, scale 1) whatever
    // the parameters and inputs: inputs set before fmi2ExitInitializationMode are not sampled
    // (see `initialize`), so the initial values depend on no initial known.
    let inputs = t.names_where(|decl| decl.causality == modeldescription::Causality::Input);
    let on_inputs = move || {
        crate::fmi2::variables::dependencies(
            modeldescription::Dependencies::On(inputs.clone()),
            modeldescription::Dependencies::On(Vec::new()),
        )
    };
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let index = leg + 1;
        t.real_output(&format!("leg[{index}].liftCylinder.velocity"), &format!("ForestryChassis input (legs.mode = 1): rod velocity of the lifting cylinder of leg {index} ({name}), held over the next step"), real_unset().unit("m/s", "mm/s"), on_inputs(), move |m: &M| command(m, leg).lift);
        t.real_output(&format!("leg[{index}].dropCylinder.velocity"), &format!("ForestryChassis input (legs.mode = 1): rod velocity of the dropping cylinder of leg {index} ({name}), held over the next step"), real_unset().unit("m/s", "mm/s"), on_inputs(), move |m: &M| command(m, leg).drop);
    }
    t.real_output("command.heaveRate", "Commanded vertical rate of J (joint-pitch loop plus the pitch loop's share)", real_unset().unit("m/s", "mm/s"), on_inputs(), |m: &M| m.commands.heave_rate);
    t.real_output("command.pitchRate", "Commanded rear-frame pitch rate (about the front axle)", real_unset().unit("rad/s", "deg/s"), on_inputs(), |m: &M| m.commands.pitch_rate);
    t.real_output("command.rollRate", "Commanded rear-frame roll rate", real_unset().unit("rad/s", "deg/s"), on_inputs(), |m: &M| m.commands.roll_rate);
    t.real_output("command.scale", "Factor (<= 1) by which the speed limit scaled the legs' request", real_unset().unit_only("1"), on_inputs(), |m: &M| m.commands.scale);
}

fn table() -> VariableTable<LevelingController> {
    let mut table = VariableTable::new();
    declare_parameters(&mut table);
    declare_inputs(&mut table);
    declare_outputs(&mut table);
    table
}

/// Why the controller has no Model Exchange form (the refusal messages say it).
const CO_SIMULATION_ONLY: &str = "a sampled control law discretized for its communication \
     step: it advances once per fmi2DoStep and has no continuous-time ODE";

/// The variable table, freed when the library is unloaded (`FmuModel::release_variables`).
static TABLE: TableCell<LevelingController> = TableCell::new();

impl FmuModel for LevelingController {
    fn co_simulation_only_reason() -> &'static str {
        CO_SIMULATION_ONLY
    }

    /// The evaluation after a step waits for a getter (`deferred`): a master that sets the
    /// inputs before it reads evaluates the law once per step, not twice.
    const OUTPUTS_WHEN_READ: bool = true;

    fn info() -> ModelInfo {
        project_model_info(
            "LevelingController",
            "Closed-loop leveling of the FC-3DOF&LW rear frame with its four luffing wheel-legs: reads the ForestryChassis attitude outputs, drives its cylinder velocity inputs (legs.mode = 1)",
            15.0,
            0.0075,
            vec![
                enumeration(
                    "ObstacleShape",
                    "Obstacle cross-section",
                    &[("trapezoid", "Ramps and a plateau"), ("box", "Vertical faces")],
                ),
                enumeration(
                    "PreviewSource",
                    "Ground of the terrain preview",
                    &[
                        ("scanner", "The chassis' terrain scanner, mapped against distance"),
                        ("obstacle", "The obstacle's parameters, known exactly"),
                    ],
                ),
            ],
        )
    }

    fn documentation() -> &'static str {
        DOCUMENTATION
    }

    fn variables() -> &'static VariableTable<Self> {
        TABLE.get_or_init(table)
    }

    unsafe fn release_variables() {
        // SAFETY: forwarded contract (the library's finalizer is the one caller).
        unsafe { TABLE.release() }
    }

    fn new() -> Self {
        Self {
            parameters: LevelingParameters::default(),
            inputs: Measurements {
                cylinders: [Cylinders {
                    lift: 0.25,
                    drop: 0.38,
                }; LEG_COUNT],
                ..Measurements::default()
            },
            law: None,
            pending: None,
            deferred: None,
            inputs_set: false,
            scanner_inputs_set: ScannerInputsSet::default(),
            last_step: None,
            commands: Commands {
                scale: 1.0,
                ..Commands::default()
            },
        }
    }

    fn initialize(&mut self, _diagnostics: &mut dyn Diagnostics) -> Result<(), ModelError> {
        let law = Law::new(self.parameters).map_err(|e| ModelError::Invalid(e.to_string()))?;
        self.commands = *law.commands();
        self.law = Some(law);
        self.pending = None;
        self.deferred = None;
        self.last_step = None;
        // The shell applies the start values through the setters, and inputs set before
        // fmi2ExitInitializationMode are start values too: the first sample is the first input a
        // master sets from now on.
        self.inputs_set = false;
        Ok(())
    }

    fn start_values_applied(&mut self) {
        // The start values went through the setters; from now on a setter is the master's.
        self.scanner_inputs_set = ScannerInputsSet::default();
    }

    fn use_tolerance(&mut self, tolerance: Option<f64>, diagnostics: &mut dyn Diagnostics) {
        let Some(tolerance) = tolerance else {
            return;
        };
        diagnostics.notice(&format!(
            "tolerance = {tolerance:e} is accepted and not used: the controller is a sampled law \
             (one sample per communication step), it integrates nothing"
        ));
    }

    fn max_substep(&self) -> f64 {
        // One controller sample per communication step.
        f64::INFINITY
    }

    fn advance(
        &mut self,
        _time: f64,
        dt: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError> {
        let Some(law) = &mut self.law else {
            return Err(ModelError::Invalid(
                "the controller was not initialized".to_owned(),
            ));
        };
        let preview = &self.parameters.preview;
        if self.last_step.is_none() && preview.enabled && preview.source == PreviewSource::Scanner {
            // First step: scanner inputs the master never set read as ground at z = 0.
            if let Some(notice) = self.scanner_inputs_set.notice() {
                diagnostics.notice(&notice);
            }
        }
        if self.pending.is_none() {
            // No getter since the last step: its sample, with the parameters it had then.
            if let Some(inputs) = self.deferred.take() {
                let step = self.last_step.unwrap_or(DEFAULT_STEP);
                self.pending = Some(law.evaluate(&inputs, step, step));
            }
        }
        if law.parameters() != &self.parameters {
            // A tunable parameter changed between steps.
            law.set_parameters(self.parameters)
                .map_err(|e| ModelError::Invalid(e.to_string()))?;
        }
        if let Some(sample) = self.pending.take() {
            law.commit(&sample);
        }
        self.last_step = Some(dt);
        self.deferred = self.inputs_set.then_some(self.inputs);
        Ok(())
    }

    fn update_outputs(&mut self) {
        let Some(law) = &mut self.law else {
            return;
        };
        if law.parameters() != &self.parameters && law.set_parameters(self.parameters).is_err() {
            // Refused here; `advance` reports it.
            return;
        }
        if !self.inputs_set {
            return;
        }
        let step = self.last_step.unwrap_or(DEFAULT_STEP);
        let sample = law.evaluate(&self.inputs, step, step);
        self.commands = sample.commands;
        self.pending = Some(sample);
        self.deferred = None;
    }
}

const DOCUMENTATION: &str = r#"<h2>Model</h2>
<p>A discrete-time leveling controller for the four luffing wheel-legs of the FC-3DOF&amp;LW
chassis, sampled once per communication step. Couple it to <code>ForestryChassis</code>
(<code>legs.mode = 1</code>) by name: every input is named after the chassis output it reads,
every output after the chassis input it drives. The outputs depend directly on the inputs: a
Gauss–Seidel master (chassis, controller, then chassis outputs to the controller and its outputs
to the chassis) closes the loop without a step of delay; under a parallel (Jacobi) master the
commands act one step later, and the stroke limiting reserves the travel of the commands still
held, so the chassis' stroke stops are not pushed in either order.</p>
<p>Co-Simulation only: the law is sampled once per communication step (the step is its sample
period), so it has no continuous-time form for a Model Exchange importer; the library exports
every FMI 2.0 function, and the Model Exchange ones answer fmi2Error saying so.</p>
<h3>Control law</h3>
<p>Three first-order loops on filtered measurements (second-order low-pass, natural frequency
<code>filter.frequency</code>): rear-frame pitch θ by rotating the rear frame about the front axle
(θ̇* = −K_θ(θ − θ_t) − D_θ θ̇), rear-frame roll φ about the centre line, and the joint pitch ψ by
heaving J (ψ̇* = −K_ψ(ψ − ψ_t) − D_ψ ψ̇, ż_J* = L_f (ψ̇* + θ̇*)). Leg i lowers its wheel at
ḋ_i = ż_J* − x_i θ̇* + y_i φ̇* plus a feed-forward: the terrain preview of MODEL.md §7.4 c
(<code>preview.enabled</code>) on the ground the chassis' scanner measured (the 32
<code>scanner.*.height[k]</code> inputs, <code>preview.source</code> = scanner, default; scanner
inputs a master never set read as ground at z = 0, and the first step names them in a notice) or
on the obstacle known from its parameters (<code>preview.source</code> = obstacle), otherwise the
wheelbase preview, the front axle's measured path replayed for each leg by distance. One cylinder per leg moves at a time
(dropping cylinder above neutral, lifting cylinder below, MODEL.md §7.4 c); the fastest cylinder
is held to <code>cylinder.maxSpeed</code> by scaling all legs together, and no rod is commanded
past a switch point or a stroke end within a step.</p>
<p>Design, tuning, stability margins and results: docs/controller.md of the project.</p>
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::Access;
    use modeldescription::Causality;

    #[test]
    fn inputs_and_outputs_carry_the_chassis_names_with_swapped_causality() {
        use crate::fmus::forestry_chassis::ForestryChassis;
        let chassis = ForestryChassis::variables();
        for variable in LevelingController::variables().iter() {
            let decl = &variable.decl;
            let wanted = match decl.causality {
                Causality::Input => Causality::Output,
                Causality::Output if decl.name.starts_with("leg[") => Causality::Input,
                _ => continue,
            };
            let Some(other) = chassis.by_name(&decl.name) else {
                panic!("{} is not a ForestryChassis variable", decl.name)
            };
            assert_eq!(other.decl.causality, wanted, "{}", decl.name);
            assert!(matches!(other.access, Access::Real(..)), "{}", decl.name);
        }
    }

    struct Quiet;

    impl Diagnostics for Quiet {
        fn report(&mut self, _severity: crate::fmi2::Severity, _message: &str) {}
    }

    /// The shell's side of the sampling: setters mark the outputs stale, a getter updates stale
    /// outputs, a step either updates them at once (`deferred` false: how the controller was
    /// driven before it deferred) or marks them stale (`OUTPUTS_WHEN_READ`).
    struct Shell {
        model: LevelingController,
        stale: bool,
        deferred: bool,
    }

    impl Shell {
        fn new(deferred: bool) -> Self {
            let mut model = crate::fmi2::instance::fresh_model::<LevelingController>();
            model.parameters.preview.enabled = true;
            model
                .initialize(&mut Quiet)
                .unwrap_or_else(|e| panic!("{e:?}"));
            model.update_outputs();
            Self {
                model,
                stale: false,
                deferred,
            }
        }
        fn set(&mut self, inputs: &Measurements) {
            self.model.inputs = *inputs;
            self.model.inputs_set = true;
            self.stale = true;
        }
        fn set_gain(&mut self, gain: f64) {
            self.model.parameters.pitch.gain = gain;
            self.stale = true;
        }
        fn get(&mut self) -> Commands {
            if self.stale {
                self.model.update_outputs();
                self.stale = false;
            }
            self.model.commands
        }
        fn step(&mut self, dt: f64) {
            self.model
                .advance(0.0, dt, &mut Quiet)
                .unwrap_or_else(|e| panic!("{e:?}"));
            if self.deferred {
                self.stale = true;
            } else {
                self.model.update_outputs();
                self.stale = false;
            }
        }
    }

    #[test]
    fn deferring_the_evaluation_after_a_step_commits_the_same_samples() {
        let h = 0.0075;
        let inputs = |k: usize| {
            let distance = 0.42 * h * k as f64;
            let bump = |u: f64| if (1.5..1.8).contains(&u) { 0.1 } else { 0.0 };
            Measurements {
                rear_pitch: 0.01 * (0.05 * k as f64).sin(),
                rear_roll: 0.005 * (0.03 * k as f64).cos(),
                joint_pitch: 0.02 * (0.02 * k as f64).sin(),
                distance,
                speed: 0.42,
                cylinders: [Cylinders {
                    lift: 0.25,
                    drop: 0.38,
                }; LEG_COUNT],
                scan_left: std::array::from_fn(|p| bump(distance + 1.18 + 0.2 * p as f64)),
                scan_right: [0.0; SCANNER_POINTS],
                ..Measurements::default()
            }
        };
        // Gauss–Seidel (set, get, step), Jacobi (get, set, step), a master that never reads,
        // and one that reads only now and then and changes a tunable gain without reading.
        for pattern in 0..4 {
            let (mut before, mut now) = (Shell::new(false), Shell::new(true));
            let mut reads: [Vec<Commands>; 2] = [Vec::new(), Vec::new()];
            for k in 0..700 {
                for (shell, read) in [&mut before, &mut now].into_iter().zip(reads.iter_mut()) {
                    match pattern {
                        0 => {
                            shell.set(&inputs(k));
                            read.push(shell.get());
                        }
                        1 => {
                            read.push(shell.get());
                            shell.set(&inputs(k));
                        }
                        2 => shell.set(&inputs(k)),
                        _ => {
                            if k % 3 == 0 {
                                read.push(shell.get());
                            }
                            shell.set(&inputs(k));
                            if k % 7 == 0 {
                                shell.set_gain(1.0 + 0.01 * (k % 5) as f64);
                            }
                            if k % 5 == 0 {
                                read.push(shell.get());
                            }
                        }
                    }
                }
                before.step(h);
                now.step(h);
                assert_eq!(before.model.law, now.model.law, "{pattern} {k}");
            }
            let [read_before, read_now] = &reads;
            assert_eq!(read_before, read_now, "{pattern}");
            // The samples reached the law: the legs were commanded (the bump under the left
            // track, the attitudes' swings).
            let commanded = before
                .get()
                .cylinder_velocities
                .iter()
                .chain(
                    read_before
                        .iter()
                        .flat_map(|c| c.cylinder_velocities.iter()),
                )
                .any(|c| c.lift != 0.0 || c.drop != 0.0);
            assert!(commanded, "{pattern}");
        }
    }

    /// Notices a model sent, in order.
    #[derive(Default)]
    struct Heard(Vec<String>);

    impl Diagnostics for Heard {
        fn report(&mut self, severity: crate::fmi2::Severity, message: &str) {
            assert!(
                matches!(severity, crate::fmi2::Severity::Notice),
                "{message}"
            );
            self.0.push(message.to_owned());
        }
    }

    /// Sets `name` through its declared setter, as fmi2SetReal/Boolean/Integer do.
    fn set_by_name(model: &mut LevelingController, name: &str, value: f64) {
        match LevelingController::variables()
            .by_name(name)
            .map(|v| &v.access)
        {
            Some(Access::Real(_, Some(set))) => set(model, value),
            Some(Access::Boolean(_, Some(set))) => set(model, value != 0.0),
            Some(Access::Integer(_, Some(set))) => set(model, value as i32),
            _ => panic!("{name} is not a settable variable"),
        }
    }

    /// The notices of two steps of an instance made as the shell makes it (start values through
    /// the setters), configured by `configure` through the variables' setters.
    fn notices_of_two_steps(configure: impl FnOnce(&mut LevelingController)) -> Vec<String> {
        let mut model = crate::fmi2::instance::fresh_model::<LevelingController>();
        configure(&mut model);
        let mut heard = Heard::default();
        model
            .initialize(&mut heard)
            .unwrap_or_else(|e| panic!("{e:?}"));
        set_by_name(&mut model, "distance", 0.0);
        for step in 0..2 {
            model.update_outputs();
            model
                .advance(f64::from(step) * 0.0075, 0.0075, &mut heard)
                .unwrap_or_else(|e| panic!("{e:?}"));
        }
        heard.0
    }

    #[test]
    fn scanner_inputs_never_set_are_named_once_at_the_first_step() {
        let preview_on = |m: &mut LevelingController| set_by_name(m, "preview.enabled", 1.0);
        // No scanner input wired: one notice at the first step naming all 32, none after.
        let unwired = notices_of_two_steps(preview_on);
        assert_eq!(unwired.len(), 1, "{unwired:?}");
        assert!(
            unwired[0].contains(
                "scanner.left.height[1] to [16], scanner.right.height[1] to [16] since \
                 instantiation"
            ),
            "{}",
            unwired[0]
        );
        assert!(unwired[0].contains("ground at z = 0 m"), "{}", unwired[0]);
        // All wired (flat ground at z = 0 set by the master, in Initialization Mode): silent.
        let wired = notices_of_two_steps(|m| {
            preview_on(m);
            for side in ["left", "right"] {
                for k in 1..=SCANNER_POINTS {
                    set_by_name(m, &format!("scanner.{side}.height[{k}]"), 0.0);
                }
            }
        });
        assert!(wired.is_empty(), "{wired:?}");
        // One missing: named alone.
        let one_missing = notices_of_two_steps(|m| {
            preview_on(m);
            for side in ["left", "right"] {
                for k in 1..=SCANNER_POINTS {
                    if (side, k) != ("right", 7) {
                        set_by_name(m, &format!("scanner.{side}.height[{k}]"), 0.1);
                    }
                }
            }
        });
        assert_eq!(one_missing.len(), 1, "{one_missing:?}");
        assert!(
            one_missing[0].contains("has not set scanner.right.height[7] since"),
            "{}",
            one_missing[0]
        );
        // The scanner is not read: the preview off (the default) or on the obstacle's parameters.
        assert!(notices_of_two_steps(|_| {}).is_empty());
        let obstacle = notices_of_two_steps(|m| {
            preview_on(m);
            set_by_name(m, "preview.source", 1.0);
        });
        assert!(obstacle.is_empty(), "{obstacle:?}");
    }

    #[test]
    fn the_model_description_builds() {
        if let Err(e) = crate::fmi2::description::model_description_xml::<LevelingController>() {
            panic!("{e}");
        }
    }
}
