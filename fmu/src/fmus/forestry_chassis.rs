//! `ForestryChassis.fmu`: the FC-3DOF&LW chassis (MODEL.md §5–9, issue 3) as an FMI 2.0
//! Co-Simulation and Model Exchange FMU (the ODE form: `forestry_chassis_ode.rs`).
//!
//! The physics is [`crate::model::chassis`]; this file only declares the variables (one
//! declaration each, with accessors) and maps the shell's calls onto the model:
//! `initialize` validates the parameters and settles the vehicle into static equilibrium,
//! `advance` is one RK4 sub-step of the chassis, `update_outputs` evaluates the outputs at the
//! current state and inputs.

use std::cell::OnceCell;
use std::sync::OnceLock;

mod ports;

use modeldescription::{Causality, Dependencies, ModelInfo, RealAttributes, Variability};
use serde::{Deserialize, Serialize};

use super::info::{enumeration, project_model_info};
use crate::field_path;
use crate::fmi2::variables::{
    dependencies, depends_on, depends_on_groups, real, real_unset, FieldPath, OutputDependencies,
    RealAttributesExt, TableCell,
};
use crate::fmi2::{Diagnostics, FmuModel, ModelError, VariableTable};
use crate::model::chassis::SEAT_REACH;
use crate::model::chassis::{
    integrator_description, scanner_offset, Chassis, ChassisError, ChassisInputs, ChassisOutputs,
    ChassisParameters, ChassisState, EndStop, FrameOutputs, FrameParameters, LegClock, LegMode,
    LegOutputs, Scan, ScannerParameters, SolverMode, Start, StopFlags, WheelOutputs,
    DEFAULT_SCANNER_RANGE, DEFAULT_SEAT, DEFAULT_TOLERANCE, LEG_COUNT, MAX_SCANNER_NOISE,
    MAX_SCANNER_RANGE, SCANNER_POINTS, TOLERANCE_FLOOR, WHEEL_COUNT,
};
use crate::model::comfort::{ChannelValues, MeterValues};
use crate::model::terrain::{
    resolve_terrain_file, ContactRule, GridPlacement, LayerSpec, ObstacleShape, RoughnessClass,
    MAX_SLOPE,
};
use crate::model::tyre::Drive;

/// The chassis FMU: parameters, inputs, the validated model, its state and the last outputs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ForestryChassis {
    parameters: ChassisParameters,
    inputs: ChassisInputs,
    /// Built from `parameters` by `initialize`.
    chassis: Option<Chassis>,
    state: Option<ChassisState>,
    outputs: ChassisOutputs,
    /// Nonzero leg inputs while `legs.mode` ignores them are reported once.
    ignored_leg_inputs_reported: bool,
    /// Nonzero drive torques while `drive.mode` ignores them are reported once.
    #[serde(default)]
    ignored_drive_torques_reported: bool,
    /// Nonzero applied cylinder forces while `legs.mode` is not force are reported once.
    #[serde(default)]
    ignored_cylinder_forces_reported: bool,
    /// The step-size control's tolerance: [`DEFAULT_TOLERANCE`], or the tighter one an importer
    /// passed to fmi2SetupExperiment (see [`step_tolerance_for`]); given to the chassis by
    /// `initialize`.
    step_tolerance: f64,
    /// The data layers' parameters (issue 13): `terrain.roughness.*`, `terrain.file*`.
    terrain: TerrainLayerParameters,
    /// The FMU's resources folder (from the shell, before `initialize`): where a relative
    /// `terrain.file` is found. Not serialized: a state carries the resolved path.
    #[serde(skip)]
    resources: Option<std::path::PathBuf>,
    /// `scanner.*` (issue 18).
    scanner: ScannerParameters,
    /// The scan at the pose of `outputs` and `outputs_time`, computed when a scanner output is
    /// first read after the outputs (issue 16: 32 terrain samples, ≈ 2 k instructions, that a
    /// master reading no scanner output does not pay). A restored state computes it again from
    /// the restored outputs, the same function of the same values (see `lazy_scan`).
    #[serde(with = "lazy_scan")]
    scan: OnceCell<Scan>,
    /// The simulation time of `outputs` (it keys the scanner's noise); set again from the state
    /// after a restore (`after_deserialize`), where the outputs were computed.
    #[serde(skip)]
    outputs_time: f64,
    /// Model Exchange: the importer's quaternion (w, x, y, z) as set, when it is not the
    /// normalized one the configuration holds; dropped at the next event (renormalization).
    #[serde(default)]
    raw_orientation: Option<[f64; 4]>,
    /// `wheel[i].holdingTorque`: the drive torques that hold the start (ports.rs).
    #[serde(default)]
    holding_torques: [f64; WHEEL_COUNT],
    /// Which start `initialize` took: the equations whose root the start is, which its
    /// derivative in the inputs differentiates (Initialization Mode, forestry_chassis_partials).
    #[serde(skip)]
    start: Option<Start>,
}

/// The lazily computed scan in an FMU state: written as the `Scan` the state held before issue
/// 16's change, so that the layout (and `FORMAT_VERSION`) stays, but always as zeros, so that a
/// state's bytes do not depend on whether a scanner output was read; read back as not yet
/// computed, since it is a function of the restored outputs.
mod lazy_scan {
    use std::cell::OnceCell;

    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::model::chassis::Scan;

    pub fn serialize<S: Serializer>(_: &OnceCell<Scan>, serializer: S) -> Result<S::Ok, S::Error> {
        Scan::default().serialize(serializer)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<OnceCell<Scan>, D::Error> {
        Scan::deserialize(deserializer).map(|_| OnceCell::new())
    }
}

/// `terrain.roughness.class`, `.seed`, `terrain.file` and its placement.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct TerrainLayerParameters {
    roughness_class: RoughnessClass,
    roughness_seed: i32,
    file: String,
    placement: GridPlacement,
}

impl TerrainLayerParameters {
    /// The layers to build: rough ground (unless `none`), then the grid (unless no file).
    fn specs(&self, resources: Option<&std::path::Path>) -> Result<Vec<LayerSpec>, ModelError> {
        let mut specs = Vec::new();
        if self.roughness_class != RoughnessClass::None {
            specs.push(LayerSpec::Rough {
                class: self.roughness_class,
                seed: self.roughness_seed,
            });
        }
        if !self.file.trim().is_empty() {
            let path = resolve_terrain_file(&self.file, resources)
                .map_err(|e| ModelError::Invalid(format!("terrain.file: {e}")))?;
            specs.push(LayerSpec::Grid {
                path,
                placement: self.placement,
            });
        }
        Ok(specs)
    }
}

/// The step-error tolerance used for an importer's `requested` one: the importer's tolerance is
/// an upper bound. A tighter request than the validated default is used, down to
/// [`TOLERANCE_FLOOR`]; a looser one keeps the default, so a master that always passes its own
/// (OMSimulator: 10⁻⁴) gets the validated default results (docs/chassis-model.md).
fn step_tolerance_for(requested: f64) -> f64 {
    requested.clamp(TOLERANCE_FLOOR, DEFAULT_TOLERANCE)
}

const LEG_NAMES: [&str; LEG_COUNT] = ["front-left", "front-right", "rear-left", "rear-right"];
const WHEEL_NAMES: [&str; WHEEL_COUNT] = [
    "front-left (front frame)",
    "front-right (front frame)",
    "leg 1 (rear frame, front-left)",
    "leg 2 (rear frame, front-right)",
    "leg 3 (rear frame, rear-left)",
    "leg 4 (rear frame, rear-right)",
];

fn leg_mode_index(mode: LegMode) -> i32 {
    match mode {
        LegMode::Locked => 0,
        LegMode::External => 1,
        LegMode::ScheduleCylinder => 2,
        LegMode::ScheduleWheel => 3,
        LegMode::TerrainFollowing => 4,
        LegMode::Force => 5,
    }
}

fn metres(start: f64) -> RealAttributes {
    real(start).unit("m", "mm")
}

fn radians(start: f64) -> RealAttributes {
    real(start).unit("rad", "deg")
}

type Get<T> = fn(&T) -> f64;
type Set<T> = fn(&mut T, f64);

/// One Real parameter: name, description, attributes and accessors into a part `T` of the model.
type ParameterRow<T> = (&'static str, &'static str, RealAttributes, Get<T>, Set<T>);

/// Declare fixed Real parameters whose accessors reach `T` through `part` / `part_mut`.
fn declare_rows<T: 'static, const N: usize>(
    table: &mut VariableTable<ForestryChassis>,
    rows: [ParameterRow<T>; N],
    part: fn(&ForestryChassis) -> &T,
    part_mut: fn(&mut ForestryChassis) -> &mut T,
) {
    for (name, description, attributes, get, set) in rows {
        table.real_parameter(
            name,
            description,
            Variability::Fixed,
            attributes,
            move |m| get(part(m)),
            move |m, v| set(part_mut(m), v),
        );
    }
}

/// The mass properties of one frame, as parameters named `<prefix>.mass` etc.
fn frame_parameters(
    table: &mut VariableTable<ForestryChassis>,
    prefix: &'static str,
    frame: fn(&ForestryChassis) -> &FrameParameters,
    frame_mut: fn(&mut ForestryChassis) -> &mut FrameParameters,
    defaults: &FrameParameters,
    what: &str,
) {
    let fixed = Variability::Fixed;
    table.real_parameter(
        &format!("{prefix}.mass"),
        &format!("Mass of the {what}, legs and wheels included (MODEL.md A4, A20)"),
        fixed,
        real(defaults.mass).unit_only("kg").min(0.0),
        move |m| frame(m).mass,
        move |m, v| frame_mut(m).mass = v,
    );
    let inertias: [ParameterRow<FrameParameters>; 3] = [
        (
            "rollInertia",
            "about x",
            real(defaults.roll_inertia).unit_only("kg.m2").min(0.0),
            |f| f.roll_inertia,
            |f, v| f.roll_inertia = v,
        ),
        (
            "pitchInertia",
            "about y",
            real(defaults.pitch_inertia).unit_only("kg.m2").min(0.0),
            |f| f.pitch_inertia,
            |f, v| f.pitch_inertia = v,
        ),
        (
            "yawInertia",
            "about z",
            real(defaults.yaw_inertia).unit_only("kg.m2").min(0.0),
            |f| f.yaw_inertia,
            |f, v| f.yaw_inertia = v,
        ),
    ];
    for (name, axis, attributes, get, set) in inertias {
        table.real_parameter(
            &format!("{prefix}.{name}"),
            &format!("Moment of inertia of the {what} {axis} through its centre of mass (MODEL.md A5, A5b)"),
            fixed,
            attributes,
            move |m| get(frame(m)),
            move |m, v| set(frame_mut(m), v),
        );
    }
    let axes: [(&str, f64, usize); 3] = [
        ("x", defaults.centre_of_mass.x, 0),
        ("y", defaults.centre_of_mass.y, 1),
        ("z", defaults.centre_of_mass.z, 2),
    ];
    for (axis, start, index) in axes {
        table.real_parameter(
            &format!("{prefix}.cg.{axis}"),
            &format!("Centre of mass of the {what} relative to the articulation joint J, {axis} in frame axes (MODEL.md A9)"),
            fixed,
            metres(start),
            move |m| frame(m).centre_of_mass.get(index).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(c) = frame_mut(m).centre_of_mass.get_mut(index) {
                    *c = v;
                }
            },
        );
    }
}

fn declare_parameters(table: &mut VariableTable<ForestryChassis>) {
    let d = ChassisParameters::default();
    let fixed = Variability::Fixed;
    table.real_parameter(
        "gravity",
        "Acceleration of gravity",
        fixed,
        real(d.gravity).unit_only("m/s2").min(0.0),
        |m| m.parameters.gravity,
        |m, v| m.parameters.gravity = v,
    );
    frame_parameters(
        table,
        "frontFrame",
        |m| &m.parameters.front_frame,
        |m| &mut m.parameters.front_frame,
        &d.front_frame,
        "front frame",
    );
    frame_parameters(
        table,
        "rearFrame",
        |m| &m.parameters.rear_frame,
        |m| &mut m.parameters.rear_frame,
        &d.rear_frame,
        "rear frame",
    );

    let lengths: [ParameterRow<ChassisParameters>; 8] = [
        ("frontAxle.x", "Front wheel centres ahead of J, front frame (MODEL.md A6)", metres(d.front_axle_x), |p| p.front_axle_x, |p, v| p.front_axle_x = v),
        ("frontAxle.z", "Front wheel centres relative to J, vertical, front frame (MODEL.md A7)", metres(d.front_axle_z), |p| p.front_axle_z, |p, v| p.front_axle_z = v),
        ("halfTrack", "Lateral offset of every wheel centre and leg origin from the centre line", metres(d.half_track), |p| p.half_track, |p, v| p.half_track = v),
        ("legs.frontPairOrigin.x", "Leg origin O of the front leg pair relative to J, x, rear frame (MODEL.md A7)", metres(d.front_leg_origin_x), |p| p.front_leg_origin_x, |p, v| p.front_leg_origin_x = v),
        ("legs.frontPairOrigin.z", "Leg origin O of the front leg pair relative to J, z, rear frame (MODEL.md A7)", metres(d.front_leg_origin_z), |p| p.front_leg_origin_z, |p, v| p.front_leg_origin_z = v),
        ("legs.rearPairOrigin.x", "Leg origin O of the rear leg pair relative to J, x, rear frame (MODEL.md A7)", metres(d.rear_leg_origin_x), |p| p.rear_leg_origin_x, |p, v| p.rear_leg_origin_x = v),
        ("legs.rearPairOrigin.z", "Leg origin O of the rear leg pair relative to J, z, rear frame (MODEL.md A7)", metres(d.rear_leg_origin_z), |p| p.rear_leg_origin_z, |p, v| p.rear_leg_origin_z = v),
        ("joint.designHeight", "Height of J above flat ground in the design pose, undeflected tyres (MODEL.md A8); start guess of the equilibrium", metres(d.joint_design_height), |p| p.joint_design_height, |p, v| p.joint_design_height = v),
    ];
    declare_rows(table, lengths, |m| &m.parameters, |m| &mut m.parameters);

    let t = &d.tyre;
    let tyre: [ParameterRow<ChassisParameters>; 9] = [
        ("tyre.radius", "Unloaded tyre radius (Table 2: diameter 357 mm)", metres(t.radius).range(0.0, 2.0), |p| p.tyre.radius, |p, v| p.tyre.radius = v),
        ("tyre.verticalStiffness", "Radial stiffness per tyre (Table 3: 310 N/mm)", real(t.vertical_stiffness).unit("N/m", "N/mm").min(0.0), |p| p.tyre.vertical_stiffness, |p, v| p.tyre.vertical_stiffness = v),
        ("tyre.verticalDamping", "Radial damping per tyre (Table 3: 3.1 N/(mm/s))", real(t.vertical_damping).unit("N.s/m", "N.s/mm").min(0.0), |p| p.tyre.vertical_damping, |p, v| p.tyre.vertical_damping = v),
        ("tyre.slipStiffness", "Fiala CSLIP: dFx/d(slip) at zero slip, per tyre (Table 3, MODEL.md A15)", real(t.slip_stiffness).unit_only("N").min(0.0), |p| p.tyre.slip_stiffness, |p, v| p.tyre.slip_stiffness = v),
        ("tyre.corneringStiffness", "CALPHA: dFy/d(slip angle) at zero, per tyre (Table 3)", real(t.cornering_stiffness).unit_only("N/rad").min(0.0), |p| p.tyre.cornering_stiffness, |p, v| p.tyre.cornering_stiffness = v),
        ("tyre.friction", "Friction coefficient U_max = U_min (Table 2, MODEL.md A16)", real(t.friction).unit_only("1").min(0.0), |p| p.tyre.friction, |p, v| p.tyre.friction = v),
        ("tyre.rollingResistance", "Rolling-resistance arm (Table 3 '0.9' read as mm, MODEL.md A17); changes only the drive torque under speed control", metres(t.rolling_resistance).min(0.0), |p| p.tyre.rolling_resistance, |p, v| p.tyre.rolling_resistance = v),
        ("tyre.freeRollingResistance", "Rolling-resistance coefficient of the free-rolling drive (Table 2: 0.025)", real(t.free_rolling_resistance).unit_only("1").min(0.0), |p| p.tyre.free_rolling_resistance, |p, v| p.tyre.free_rolling_resistance = v),
        ("tyre.slipVelocityFloor", "Velocity floor v_eps of the slip and slip-angle definitions (MODEL.md §6.2)", real(t.slip_velocity_floor).unit("m/s", "mm/s").min(0.0), |p| p.tyre.slip_velocity_floor, |p, v| p.tyre.slip_velocity_floor = v),
    ];
    declare_rows(table, tyre, |m| &m.parameters, |m| &mut m.parameters);
    table.enumeration_parameter(
        "tyre.contactRule",
        "Which terrain features a wheel touches: 0 closest point per segment (MODEL.md §6.1, the prototype's rule), 1 each penetration once (Voronoi regions)",
        "ContactRule",
        0,
        |m| match m.parameters.contact_rule {
            ContactRule::ClosestPointPerSegment => 0,
            ContactRule::Voronoi => 1,
        },
        |m, v| m.parameters.contact_rule = if v == 1 { ContactRule::Voronoi } else { ContactRule::ClosestPointPerSegment },
    );
    table.enumeration_parameter(
        "drive.mode",
        "0 ideal speed control of all six wheels (MODEL.md A13), 1 free rolling with rolling resistance only, 2 wheel torques: each wheel spins (wheel.spinInertia) under its wheel[i].driveTorque input",
        "DriveMode",
        0,
        |m| match m.parameters.drive {
            Drive::SpeedControlled => 0,
            Drive::FreeRolling => 1,
            Drive::Torque => 2,
        },
        |m, v| {
            m.parameters.drive = match v {
                1 => Drive::FreeRolling,
                2 => Drive::Torque,
                _ => Drive::SpeedControlled,
            }
        },
    );

    let o = &d.obstacle;
    table.enumeration_parameter(
        "obstacle.shape",
        "Cross-section of the obstacle: 0 trapezoid (ramps, plateau), 1 box (vertical faces)",
        "ObstacleShape",
        0,
        |m| match m.parameters.obstacle.shape {
            ObstacleShape::Trapezoid => 0,
            ObstacleShape::Box => 1,
        },
        |m, v| {
            m.parameters.obstacle.shape = if v == 1 {
                ObstacleShape::Box
            } else {
                ObstacleShape::Trapezoid
            }
        },
    );
    let obstacle: [ParameterRow<ChassisParameters>; 4] = [
        (
            "obstacle.height",
            "Height of the obstacle above the ground (0 = flat ground)",
            metres(o.height).range(0.0, 1.0),
            |p| p.obstacle.height,
            |p, v| p.obstacle.height = v,
        ),
        (
            "obstacle.x",
            "World x where the obstacle begins (P placement: v*3.8 s + 0.0478 m)",
            metres(o.start_x).range(-1e5, 1e5),
            |p| p.obstacle.start_x,
            |p, v| p.obstacle.start_x = v,
        ),
        (
            "obstacle.topLength",
            "Length of the obstacle's plateau",
            metres(o.top_length).min(0.0),
            |p| p.obstacle.top_length,
            |p, v| p.obstacle.top_length = v,
        ),
        (
            "obstacle.rampAngle",
            "Ramp angle of the trapezoid (unused for a box)",
            radians(o.ramp_angle).range(0.0, std::f64::consts::FRAC_PI_2),
            |p| p.obstacle.ramp_angle,
            |p, v| p.obstacle.ramp_angle = v,
        ),
    ];
    declare_rows(table, obstacle, |m| &m.parameters, |m| &mut m.parameters);
    table.boolean_parameter(
        "obstacle.fullWidth",
        "true: the obstacle spans the whole width; false: only y >= 0, under the left wheels (excites roll)",
        o.full_width,
        |m| m.parameters.obstacle.full_width,
        |m, v| m.parameters.obstacle.full_width = v,
    );

    table.enumeration_parameter(
        "legs.mode",
        "Leg actuation: 0 locked at neutral (FC-3DOF), 1 external cylinder velocities, 2 paper schedule read as cylinder speed, 3 paper schedule read as wheel speed, 4 terrain following (MODEL.md §7.4), 5 force-driven legs (2-DOF leg dynamics of MODEL.md §4.4 driven by leg[i].*Cylinder.appliedForce)",
        "LegMode",
        leg_mode_index(d.leg_mode),
        |m| leg_mode_index(m.parameters.leg_mode),
        |m, v| {
            if let Some(mode) = LegMode::from_index(v) {
                m.parameters.leg_mode = mode;
            }
        },
    );
    table.enumeration_parameter(
        "legs.clock",
        "Clock of the paper schedule: 0 paper time, 1 distance (tau = 3.8 s + (s - s_c)/legs.referenceSpeed, MODEL.md §7.4)",
        "LegClock",
        match d.leg_clock {
            LegClock::Time => 0,
            LegClock::Distance => 1,
        },
        |m| match m.parameters.leg_clock {
            LegClock::Time => 0,
            LegClock::Distance => 1,
        },
        |m, v| m.parameters.leg_clock = if v == 0 { LegClock::Time } else { LegClock::Distance },
    );
    let lift = d.leg_geometry.lift_stroke;
    let drop = d.leg_geometry.drop_stroke;
    let legs: [ParameterRow<ChassisParameters>; 4] = [
        ("legs.referenceSpeed", "Reference speed v_ref of the distance clock", real(d.leg_reference_speed).unit("m/s", "mm/s").min(0.0), |p| p.leg_reference_speed, |p, v| p.leg_reference_speed = v),
        ("legs.scheduleSpeed", "The paper's schedule speed '200 mm/s' (MODEL.md §7.2): rod speed (mode 2) or vertical wheel speed (mode 3)", real(d.leg_schedule_speed).unit("m/s", "mm/s").min(0.0), |p| p.leg_schedule_speed, |p, v| p.leg_schedule_speed = v),
        ("legs.neutral.liftLength", "Neutral (and start) length of every lifting cylinder L1 (MODEL.md §2.4)", metres(d.neutral_lift_length).range(lift.min, lift.max), |p| p.neutral_lift_length, |p, v| p.neutral_lift_length = v),
        ("legs.neutral.dropLength", "Neutral (and start) length of every dropping cylinder L2 (MODEL.md §2.4)", metres(d.neutral_drop_length).range(drop.min, drop.max), |p| p.neutral_drop_length, |p, v| p.neutral_drop_length = v),
    ];
    declare_rows(table, legs, |m| &m.parameters, |m| &mut m.parameters);

    for (prefix, what) in [("joint.pitchStop", "pitch"), ("joint.rollStop", "roll")] {
        let is_pitch = what == "pitch";
        table.boolean_parameter(
            &format!("{prefix}.enabled"),
            &format!("Whether the passive {what} joint has end stops"),
            false,
            move |m| {
                if is_pitch {
                    m.parameters.pitch_stop.enabled
                } else {
                    m.parameters.roll_stop.enabled
                }
            },
            move |m, v| {
                if is_pitch {
                    m.parameters.pitch_stop.enabled = v
                } else {
                    m.parameters.roll_stop.enabled = v
                }
            },
        );
        let stop = if is_pitch { d.pitch_stop } else { d.roll_stop };
        let fields: [ParameterRow<EndStop>; 3] = [
            (
                "limit",
                "|angle| beyond which the stop acts",
                radians(stop.limit).range(0.0, std::f64::consts::FRAC_PI_2),
                |s| s.limit,
                |s, v| s.limit = v,
            ),
            (
                "stiffness",
                "Stiffness of the stop",
                real(stop.stiffness).unit_only("N.m/rad").min(0.0),
                |s| s.stiffness,
                |s, v| s.stiffness = v,
            ),
            (
                "damping",
                "Damping of the stop while engaged",
                real(stop.damping).unit_only("N.m.s/rad").min(0.0),
                |s| s.damping,
                |s, v| s.damping = v,
            ),
        ];
        for (name, description, attributes, get, set) in fields {
            table.real_parameter(
                &format!("{prefix}.{name}"),
                &format!("{description} ({what} joint)"),
                fixed,
                attributes,
                move |m| {
                    get(if is_pitch {
                        &m.parameters.pitch_stop
                    } else {
                        &m.parameters.roll_stop
                    })
                },
                move |m, v| {
                    set(
                        if is_pitch {
                            &mut m.parameters.pitch_stop
                        } else {
                            &mut m.parameters.roll_stop
                        },
                        v,
                    )
                },
            );
        }
    }
    table.real_parameter(
        "steering.maxRate",
        "Largest rate at which the prescribed yaw joint follows steering.angle",
        fixed,
        real(d.steering_max_rate).unit("rad/s", "deg/s").min(0.0),
        |m| m.parameters.steering_max_rate,
        |m, v| m.parameters.steering_max_rate = v,
    );
    table.real_parameter(
        "solver.maxStep",
        &max_step_description(),
        fixed,
        real(d.max_step).unit("s", "ms").range(1e-6, 0.1),
        |m| m.parameters.max_step,
        |m, v| m.parameters.max_step = v,
    );
}

/// The description of `solver.maxStep` is this prefix, the integrator's own description
/// ([`integrator_description`]) and this suffix: the one place the model description says how
/// the chassis is integrated. `tools reproduce` reads it back from the FMU it ran for REPORT.md.
/// (The tolerance is part of that text, not a parameter: it is the importer's `fmi2SetupExperiment`
/// tolerance, bounded as [`step_tolerance_for`] says.)
pub const MAX_STEP_DESCRIPTION: (&str, &str) = (
    "Longest sub-step of the integrator: ",
    " (default from the convergence study, docs/chassis-model.md)",
);

fn max_step_description() -> String {
    let (prefix, suffix) = MAX_STEP_DESCRIPTION;
    format!("{prefix}{}{suffix}", integrator_description())
}

fn declare_inputs(table: &mut VariableTable<ForestryChassis>) {
    let d = ChassisInputs::driving(0.42);
    table.real_input(
        "drive.speed",
        "Imposed circumferential speed of all six wheels (ideal speed-controlled drive, MODEL.md A13)",
        real(d.drive_speed).unit("m/s", "mm/s").range(-3.0, 5.0),
        |m| m.inputs.drive_speed,
        |m, v| m.inputs.drive_speed = v,
    );
    table.real_input(
        "steering.angle",
        "Target angle of the yaw (steering) joint, followed at most at steering.maxRate",
        radians(0.0).range(-0.82, 0.82),
        |m| m.inputs.steering_angle,
        |m, v| m.inputs.steering_angle = v,
    );
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let index = leg + 1;
        table.real_input(
            &format!("leg[{index}].liftCylinder.velocity"),
            &format!("Rod velocity of the lifting cylinder L1 of leg {index} ({name}), used when legs.mode = 1"),
            real(0.0).unit("m/s", "mm/s").range(-1.0, 1.0),
            move |m| m.inputs.cylinder_velocities.get(leg).map_or(0.0, |c| c.lift),
            move |m, v| {
                if let Some(c) = m.inputs.cylinder_velocities.get_mut(leg) {
                    c.lift = v;
                }
            },
        );
        table.real_input(
            &format!("leg[{index}].dropCylinder.velocity"),
            &format!("Rod velocity of the dropping cylinder L2 of leg {index} ({name}), used when legs.mode = 1"),
            real(0.0).unit("m/s", "mm/s").range(-1.0, 1.0),
            move |m| m.inputs.cylinder_velocities.get(leg).map_or(0.0, |c| c.drop),
            move |m, v| {
                if let Some(c) = m.inputs.cylinder_velocities.get_mut(leg) {
                    c.drop = v;
                }
            },
        );
    }
}

/// Parameters only the time step reads: they do not enter the state or the outputs at the end of
/// initialization (the outputs are evaluated with the steering joint at rest).
const STEP_ONLY_PARAMETERS: [&str; 6] = [
    "steering.maxRate",
    "solver.maxStep",
    "solver.mode",
    // The seat is read by the vibration meter, which the steps feed; its outputs are 0 at t0.
    "seat.x",
    "seat.y",
    "seat.z",
];

fn leg_velocity_inputs(leg: usize) -> [String; 2] {
    let index = leg + 1;
    [
        format!("leg[{index}].liftCylinder.velocity"),
        format!("leg[{index}].dropCylinder.velocity"),
    ]
}

/// What the chassis outputs depend on (docs/chassis-model.md, "Direct dependencies").
///
/// At a communication point the state is fixed; an output reads the state alone, or also the
/// model evaluated with the current inputs: the drive speed enters every tyre's slip, hence the
/// traction forces; a leg's cylinder velocities (used in legs.mode = 1) move its wheel centre,
/// hence its tyre's penetration rate (damping) and slip. The steering angle acts through the
/// yaw rate the step prescribes, never within a communication point.
///
/// At initialization the static equilibrium is solved with the model evaluated at the inputs,
/// so every output that reads the pose depends on every initial known but the step-only
/// parameters (declared as "all but", which keeps the table small: it is built once per loaded
/// library); the exceptions are listed where they are declared.
struct ChassisDependencies {
    /// The initial knowns that reach no output at t0: the step-only parameters, and for the
    /// outputs that read parameters only, also every input.
    step_only: Vec<String>,
    step_only_and_inputs: Vec<String>,
    drive_speed: Vec<String>,
    all_leg_velocities: Vec<String>,
    /// The crane wrench and the drive torques: every tyre and port force reaches the
    /// accelerations.
    port_inputs: Vec<String>,
    /// The crane wrench and the drive torques alone (see `ports::wrench_inputs`).
    wrench_inputs: Vec<String>,
    /// The Model Exchange states (`forestry_chassis_ode.rs`): knowns of every output that reads
    /// the configuration (FMI 2.0 section 2.2.8: the knowns of `<Outputs>` are the inputs and
    /// the continuous states; an empty list would say the pose is constant in Model Exchange).
    states: Vec<String>,
}

impl ChassisDependencies {
    fn of(table: &VariableTable<ForestryChassis>) -> Self {
        let step_only: Vec<String> = STEP_ONLY_PARAMETERS
            .iter()
            .chain(&ports::STEP_ONLY_PORT_PARAMETERS)
            .map(|name| (*name).to_owned())
            .collect();
        // The port inputs are declared after the outputs (value references), so by name here.
        let inputs = table.names_where(|decl| decl.causality == Causality::Input);
        let port_inputs = ports::port_inputs();
        Self {
            step_only_and_inputs: [step_only.as_slice(), inputs.as_slice(), &port_inputs].concat(),
            step_only,
            drive_speed: vec!["drive.speed".to_owned()],
            all_leg_velocities: (0..LEG_COUNT).flat_map(leg_velocity_inputs).collect(),
            port_inputs,
            wrench_inputs: ports::wrench_inputs(),
            states: ode::state_names(),
        }
    }

    /// The equilibrium: every initial known but the step-only parameters.
    fn equilibrium(&self) -> Dependencies {
        Dependencies::AllExcept(self.step_only.clone())
    }

    /// The states and the inputs of `groups`: the run-time knowns of an output that reads the
    /// configuration.
    fn state_and(&self, groups: &[&[String]]) -> Dependencies {
        depends_on_groups(&[&[self.states.as_slice()], groups].concat())
    }

    /// Reads the state only, which the equilibrium sets up.
    fn pose(&self) -> OutputDependencies {
        dependencies(self.state_and(&[]), self.equilibrium())
    }

    /// Reads the accelerations: every tyre force.
    fn accelerations(&self) -> OutputDependencies {
        dependencies(
            self.state_and(&[
                &self.drive_speed,
                &self.all_leg_velocities,
                &self.port_inputs,
            ]),
            self.equilibrium(),
        )
    }

    /// Reads the cylinder rates of leg `leg`: its cylinder velocity inputs (legs.mode = 1), the
    /// state otherwise.
    fn leg_rates(&self, leg: usize) -> OutputDependencies {
        dependencies(
            self.state_and(&[&leg_velocity_inputs(leg)]),
            self.equilibrium(),
        )
    }

    /// Reads the tyre force of leg `leg`'s wheel (traction and normal force) and its rates;
    /// with force-driven legs the holding forces also read the vehicle's legs-locked
    /// acceleration, which the crane wrench and the drive torques reach.
    fn leg_force(&self, leg: usize) -> OutputDependencies {
        dependencies(
            self.state_and(&[
                &self.drive_speed,
                &leg_velocity_inputs(leg),
                &self.wrench_inputs,
            ]),
            self.equilibrium(),
        )
    }

    /// Reads the normal force of wheel `wheel` (0, 1 front; 2.. the legs' wheels): stiffness
    /// times penetration plus damping times penetration rate; the drive speed changes the slip,
    /// not the normal force.
    fn normal_force(&self, wheel: usize) -> OutputDependencies {
        let direct = match wheel.checked_sub(2) {
            Some(leg) => self.state_and(&[&leg_velocity_inputs(leg)]),
            None => self.state_and(&[]),
        };
        dependencies(direct, self.equilibrium())
    }

    /// Reads every wheel's normal force: the leg wheels' penetration rates carry every leg's
    /// cylinder rates.
    fn all_normal_forces(&self) -> OutputDependencies {
        dependencies(
            self.state_and(&[&self.all_leg_velocities]),
            self.equilibrium(),
        )
    }

    /// Reads only parameters at t0 and only the state later: the leg cylinders start at their
    /// neutral lengths (or, in terrain following, where the obstacle at distance 0 puts them),
    /// and the schedule clock at t0 is 0 or 3.8 s − s_c / v_ref.
    fn parameters_then_state(&self) -> OutputDependencies {
        dependencies(
            self.state_and(&[]),
            Dependencies::AllExcept(self.step_only_and_inputs.clone()),
        )
    }
}

fn declare_outputs(table: &mut VariableTable<ForestryChassis>) -> ChassisDependencies {
    let depends = ChassisDependencies::of(table);
    type FrameField = (
        &'static str,
        &'static str,
        RealAttributes,
        FieldPath<FrameOutputs, f64>,
    );
    for (prefix, what) in [("frontFrame", "front frame"), ("rearFrame", "rear frame")] {
        // Plain fields, read by the shell at their offsets (issue 16).
        let frame = if prefix == "frontFrame" {
            field_path!(ForestryChassis, outputs.front_frame)
        } else {
            field_path!(ForestryChassis, outputs.rear_frame)
        };
        let fields: [FrameField; 3] = [
            (
                "x",
                "World x of the barycentre",
                real_unset().unit("m", "mm"),
                field_path!(FrameOutputs, x),
            ),
            (
                "y",
                "World y of the barycentre",
                real_unset().unit("m", "mm"),
                field_path!(FrameOutputs, y),
            ),
            (
                "z",
                "World z of the barycentre (Fig. 6: its change from t = 0)",
                real_unset().unit("m", "mm"),
                field_path!(FrameOutputs, z),
            ),
        ];
        for (name, description, attributes, field) in fields {
            table.real_output_field(
                &format!("{prefix}.{name}"),
                &format!("{description} of the {what}"),
                attributes,
                depends.pose(),
                frame.then(field),
            );
        }
        table.real_output_field(
            &format!("{prefix}.az"),
            &format!(
                "Vertical acceleration of the {what}'s barycentre, gravity not included (Fig. 9)"
            ),
            real_unset().unit_only("m/s2"),
            depends.accelerations(),
            frame.then(field_path!(FrameOutputs, az)),
        );
        let angles: [FrameField; 3] = [
            (
                "roll",
                "Roll angle (z-y-x Euler; positive = left side up)",
                real_unset().unit("rad", "deg"),
                field_path!(FrameOutputs, roll),
            ),
            (
                "pitch",
                "Pitch angle (z-y-x Euler; positive = nose down)",
                real_unset().unit("rad", "deg"),
                field_path!(FrameOutputs, pitch),
            ),
            (
                "yaw",
                "Yaw angle (z-y-x Euler; positive = to the left)",
                real_unset().unit("rad", "deg"),
                field_path!(FrameOutputs, yaw),
            ),
        ];
        for (name, description, attributes, field) in angles {
            table.real_output_field(
                &format!("{prefix}.{name}"),
                &format!("{description} of the {what}"),
                attributes,
                depends.pose(),
                frame.then(field),
            );
        }
    }
    table.real_output_field(
        "joint.yaw",
        "Articulation joint yaw (steering) angle",
        real_unset().unit("rad", "deg"),
        // The equilibrium starts the joint at the steering angle.
        dependencies(
            depends_on(&["state.joint.yaw"]),
            depends_on(&["steering.angle"]),
        ),
        field_path!(ForestryChassis, outputs.joint_yaw),
    );
    table.real_output_field("joint.pitch", "Articulation joint pitch angle, front relative to rear frame, positive = front nose down; the paper's Fig. 7 angle is -joint.pitch", real_unset().unit("rad", "deg"), depends.pose(), field_path!(ForestryChassis, outputs.joint_pitch));
    table.real_output_field("joint.roll", "Articulation joint roll angle, front relative to rear frame, positive = front left side up", real_unset().unit("rad", "deg"), depends.pose(), field_path!(ForestryChassis, outputs.joint_roll));
    table.real_output_field(
        "speed",
        "Forward speed of the articulation joint along the rear frame's heading",
        real_unset().unit("m/s", "mm/s"),
        depends.pose(),
        field_path!(ForestryChassis, outputs.speed),
    );
    table.real_output_field(
        "distance",
        "Distance travelled by the articulation joint since t = 0",
        real_unset().unit("m", "mm"),
        // 0 at t0, whatever the parameters and inputs.
        dependencies(depends_on(&["state.distance"]), depends_on(&[])),
        field_path!(ForestryChassis, outputs.distance),
    );
    table.real_output_field("legs.scheduleTime", "Time on the leg schedule's clock (paper time, or 3.8 s + distance since first contact / legs.referenceSpeed)", real_unset().unit_only("s"), depends.parameters_then_state(), field_path!(ForestryChassis, outputs.schedule_time));
    let leg_fields = field_path!(ForestryChassis, outputs.legs).each();
    for ((leg, name), fields) in LEG_NAMES.iter().enumerate().zip(leg_fields) {
        let index = leg + 1;
        table.real_output_field(
            &format!("leg[{index}].liftCylinder.length"),
            &format!("Length L1 of the lifting cylinder of leg {index} ({name})"),
            real_unset().unit("m", "mm"),
            depends.parameters_then_state(),
            fields.then(field_path!(LegOutputs, lift_length)),
        );
        table.real_output_field(
            &format!("leg[{index}].dropCylinder.length"),
            &format!("Length L2 of the dropping cylinder of leg {index} ({name})"),
            real_unset().unit("m", "mm"),
            depends.parameters_then_state(),
            fields.then(field_path!(LegOutputs, drop_length)),
        );
        table.real_output_field(&format!("leg[{index}].liftCylinder.force"), &format!("Force in the lifting cylinder of leg {index} from its tyre load and the leg's weight (MODEL.md §4.4; positive = pushing); in legs.mode = 5 the force that holds the leg still relative to the rear frame (at t0 the static holding force to apply)"), real_unset().unit_only("N"), depends.leg_force(leg), fields.then(field_path!(LegOutputs, lift_force)));
        table.real_output_field(
            &format!("leg[{index}].dropCylinder.force"),
            &format!(
                "Force in the dropping cylinder of leg {index} (MODEL.md §4.4; positive = pushing); in legs.mode = 5 the force that holds the leg still relative to the rear frame (at t0 the static holding force to apply)"
            ),
            real_unset().unit_only("N"),
            depends.leg_force(leg),
            fields.then(field_path!(LegOutputs, drop_force)),
        );
    }
    let wheel_fields = field_path!(ForestryChassis, outputs.wheels).each();
    for ((wheel, name), fields) in WHEEL_NAMES.iter().enumerate().zip(wheel_fields) {
        let index = wheel + 1;
        table.real_output_field(
            &format!("wheel[{index}].normalForce"),
            &format!("Normal force of wheel {index}, {name}: sum over its contacts"),
            real_unset().unit_only("N"),
            depends.normal_force(wheel),
            fields.then(field_path!(WheelOutputs, normal_force)),
        );
        table.boolean_output(
            &format!("wheel[{index}].contact"),
            &format!("Whether wheel {index} ({name}) touches the ground"),
            // Carries load = its normal force is positive.
            depends.normal_force(wheel),
            move |m| m.outputs.wheels.get(wheel).is_some_and(|w| w.contact),
        );
    }
    // Declared last so that the value references above keep their numbers.
    table.real_output_field(
        "rearFrame.vz",
        "Vertical velocity of the rear frame's barycentre (for a leveling controller)",
        real_unset().unit("m/s", "mm/s"),
        depends.pose(),
        field_path!(ForestryChassis, outputs.rear_frame.vz),
    );
    table.real_output_field(
        "frontFrame.vz",
        "Vertical velocity of the front frame's barycentre",
        real_unset().unit("m/s", "mm/s"),
        depends.pose(),
        field_path!(ForestryChassis, outputs.front_frame.vz),
    );
    depends
}

/// The seat and the whole-body vibration outputs of issue 13 (docs/chassis-model.md, "Ride
/// comfort (ISO 2631-1)"), declared after the variables of main before issues 13 and 14, so
/// that the value references above keep their numbers.
fn declare_comfort(table: &mut VariableTable<ForestryChassis>) {
    let seat: [(&str, f64, usize); 3] = [
        ("x", DEFAULT_SEAT.x, 0),
        ("y", DEFAULT_SEAT.y, 1),
        ("z", DEFAULT_SEAT.z, 2),
    ];
    for (axis, start, index) in seat {
        table.real_parameter(
            &format!("seat.{axis}"),
            &format!("Seat reference point of the operator relative to the articulation joint J, {axis} in front-frame axes, where the comfort.seat.* outputs are measured (default: above the front frame's barycentre, 0.8 m above J; docs/chassis-model.md)"),
            Variability::Fixed,
            metres(start).range(-SEAT_REACH, SEAT_REACH),
            move |m| m.parameters.seat.get(index).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(c) = m.parameters.seat.get_mut(index) {
                    *c = v;
                }
            },
        );
    }
    // 0 at t0 whatever the knowns: the measures start with the run.
    let history = || dependencies(depends_on(&[]), depends_on(&[]));
    // Plain fields, read by the shell at their offsets (issue 16).
    type Reading = FieldPath<MeterValues, f64>;
    let [seat_x, seat_y, seat_z] = field_path!(MeterValues, seat).each();
    let [front, rear] = field_path!(MeterValues, vertical).each();
    let rms = field_path!(ChannelValues, rms);
    let mtvv = field_path!(ChannelValues, mtvv);
    let acceleration = || real_unset().unit("m/s2", "mm/s2");
    let rows: [(&str, String, RealAttributes, Reading); 10] = [
        ("comfort.seat.awx", "Overall frequency-weighted r.m.s. acceleration at the seat along the front frame's x axis since the start, Wd (ISO 2631-1 §6.1, §6.4)".to_owned(), acceleration(), seat_x.then(rms)),
        ("comfort.seat.awy", "Overall frequency-weighted r.m.s. acceleration at the seat along the front frame's y axis since the start, Wd (ISO 2631-1)".to_owned(), acceleration(), seat_y.then(rms)),
        ("comfort.seat.awz", "Overall frequency-weighted r.m.s. acceleration at the seat along the front frame's z axis since the start, Wk (ISO 2631-1)".to_owned(), acceleration(), seat_z.then(rms)),
        ("comfort.seat.av", "Vibration total value at the seat: sqrt((1.4 awx)^2 + (1.4 awy)^2 + awz^2) (ISO 2631-1 §7.2.3)".to_owned(), acceleration(), field_path!(MeterValues, seat_vector_sum)),
        ("comfort.seat.vdvz", "Vibration dose value at the seat along z since the start, (integral of awz^4 dt)^(1/4), in m/s^1.75 (ISO 2631-1 §6.3.2; no unit attribute: FMI 2.0 base units take integer exponents)".to_owned(), real_unset(), seat_z.then(field_path!(ChannelValues, vdv))),
        ("comfort.seat.mtvvz", running("the seat along the front frame's z axis"), acceleration(), seat_z.then(mtvv)),
        ("comfort.frontFrame.awz", "Overall Wk-weighted r.m.s. acceleration of the front frame's barycentre along the front frame's z axis since the start (ISO 2631-1)".to_owned(), acceleration(), front.then(rms)),
        ("comfort.rearFrame.awz", "Overall Wk-weighted r.m.s. acceleration of the rear frame's barycentre along the rear frame's z axis since the start (ISO 2631-1)".to_owned(), acceleration(), rear.then(rms)),
        ("comfort.frontFrame.mtvvz", running("the front frame's barycentre along its z axis"), acceleration(), front.then(mtvv)),
        ("comfort.rearFrame.mtvvz", running("the rear frame's barycentre along its z axis"), acceleration(), rear.then(mtvv)),
    ];
    let comfort = field_path!(ForestryChassis, outputs.comfort);
    for (name, description, attributes, field) in rows {
        table.real_output_field(
            name,
            &description,
            attributes,
            history(),
            comfort.then(field),
        );
    }
}

/// The description of an MTVV output at `where_`.
fn running(where_: &str) -> String {
    format!("Maximum transient vibration value at {where_}: the largest running r.m.s. of the Wk-weighted acceleration so far, exponential form with tau = 1 s (ISO 2631-1 §6.3.1, eq. 3)")
}

/// The terrain's parameters and outputs (issue 13), declared after every earlier variable so
/// that their value references keep their numbers.
fn declare_terrain(table: &mut VariableTable<ForestryChassis>) {
    let plane: [ParameterRow<ChassisParameters>; 2] = [
        (
            "terrain.grade",
            "Grade of the base plane: the ground rises by tan(grade) per metre of world +x (|grade| < 45 deg)",
            radians(0.0).range(-MAX_SLOPE, MAX_SLOPE),
            |p| p.terrain_plane.grade,
            |p, v| p.terrain_plane.grade = v,
        ),
        (
            "terrain.crossSlope",
            "Cross slope of the base plane: the ground rises by tan(crossSlope) per metre of world +y, to the left (|crossSlope| < 45 deg)",
            radians(0.0).range(-MAX_SLOPE, MAX_SLOPE),
            |p| p.terrain_plane.cross_slope,
            |p, v| p.terrain_plane.cross_slope = v,
        ),
    ];
    declare_rows(table, plane, |m| &m.parameters, |m| &mut m.parameters);
    table.enumeration_parameter(
        "terrain.roughness.class",
        "ISO 8608 roughness class of a random rough-ground layer (none, A ... H; Gd(0.1 cycle/m) the class's geometric mean, waviness 2), generated at initialization from terrain.roughness.seed",
        "RoughnessClass",
        0,
        |m| m.terrain.roughness_class.index(),
        |m, v| {
            if let Some(class) = RoughnessClass::from_index(v) {
                m.terrain.roughness_class = class;
            }
        },
    );
    table.integer_parameter(
        "terrain.roughness.seed",
        "Seed of the rough ground: the same class and seed give the same surface bit for bit",
        0,
        i32::MIN,
        i32::MAX,
        |m| m.terrain.roughness_seed,
        |m, v| m.terrain.roughness_seed = v,
    );
    table.string_parameter(
        "terrain.file",
        "A measured terrain patch: an ESRI ASCII grid (.asc); a relative path is resolved against the FMU's resources folder (the FMU ships obstacle.asc, the paper's obstacle), absolute paths and file:// URIs are accepted; empty = none",
        "",
        |m| m.terrain.file.as_str(),
        |m, v| m.terrain.file = v.to_owned(),
    );
    let placement: [ParameterRow<GridPlacement>; 4] = [
        (
            "terrain.file.originX",
            "Map x of the grid point placed at the world origin",
            metres(0.0),
            |g| g.origin_x,
            |g, v| g.origin_x = v,
        ),
        (
            "terrain.file.originY",
            "Map y of the grid point placed at the world origin",
            metres(0.0),
            |g| g.origin_y,
            |g, v| g.origin_y = v,
        ),
        (
            "terrain.file.heading",
            "Map bearing of the world x axis, counter-clockwise from the map's +x",
            radians(0.0),
            |g| g.heading,
            |g, v| g.heading = v,
        ),
        (
            "terrain.file.datum",
            "Elevation subtracted from every cell of the grid",
            metres(0.0),
            |g| g.datum,
            |g, v| g.datum = v,
        ),
    ];
    declare_rows(
        table,
        placement,
        |m| &m.terrain.placement,
        |m| &mut m.terrain.placement,
    );
    let depends = ChassisDependencies::of(table);
    let wheel_fields = field_path!(ForestryChassis, outputs.wheels).each();
    for ((wheel, name), fields) in WHEEL_NAMES.iter().enumerate().zip(wheel_fields) {
        let index = wheel + 1;
        table.real_output_field(
            &format!("wheel[{index}].groundHeight"),
            &format!("Height of the surface (every terrain layer and the obstacle) directly below the centre of wheel {index}, {name}"),
            real_unset().unit("m", "mm"),
            depends.pose(),
            fields.then(field_path!(WheelOutputs, ground_height)),
        );
    }
    table.real_output_field(
        "stability.lateralLoadTransfer",
        "Lateral load transfer (sum N_left - sum N_right) / sum N over the six tyres, left = wheels 1, 3, 5 (+1: all load on the left wheels, the right side lifting); 0 while no tyre touches",
        real_unset().unit_only("1"),
        depends.all_normal_forces(),
        field_path!(ForestryChassis, outputs.lateral_load_transfer),
    );
}

fn table() -> VariableTable<ForestryChassis> {
    let mut table = VariableTable::new();
    declare_parameters(&mut table);
    declare_inputs(&mut table);
    let depends = declare_outputs(&mut table);
    declare_comfort(&mut table);
    ports::declare_ports(&mut table, &depends);
    declare_terrain(&mut table);
    declare_scanner(&mut table);
    declare_solver_mode(&mut table);
    ports::declare_holding_torques(&mut table, &depends);
    // Last, so that every earlier value reference keeps its number.
    ode::declare_states(&mut table, &depends.equilibrium());
    table
}

/// The terrain scanner's parameters and its 32 heights (issue 18; docs/chassis-model.md,
/// "Terrain scanner"), declared after every earlier variable.
fn declare_scanner(table: &mut VariableTable<ForestryChassis>) {
    table.real_parameter(
        "scanner.range",
        "Terrain scanner: distance from the front axle to the farthest of its 16 points per wheel track, along the front frame's heading projected on the horizontal plane (default 3 m, about the chassis' length; docs/chassis-model.md)",
        Variability::Fixed,
        metres(DEFAULT_SCANNER_RANGE).max(MAX_SCANNER_RANGE),
        |m| m.scanner.range,
        |m, v| m.scanner.range = v,
    );
    table.real_parameter(
        "scanner.noise",
        "Terrain scanner: r.m.s. of the measurement noise added to each height (0 = exact), counter-based from scanner.noiseSeed, the time and the point (reproducible)",
        Variability::Fixed,
        metres(0.0).min(0.0).max(MAX_SCANNER_NOISE),
        |m| m.scanner.noise,
        |m, v| m.scanner.noise = v,
    );
    table.integer_parameter(
        "scanner.noiseSeed",
        "Terrain scanner: seed of the measurement noise",
        0,
        i32::MIN,
        i32::MAX,
        |m| m.scanner.noise_seed,
        |m, v| m.scanner.noise_seed = v,
    );
    let depends = ChassisDependencies::of(table);
    for (side, wheel_name) in [("left", "front-left"), ("right", "front-right")] {
        for point in 0..SCANNER_POINTS {
            let index = point + 1;
            let share = scanner_offset(1.0, point);
            let right = side == "right";
            table.real_output(
                &format!("scanner.{side}.height[{index}]"),
                &format!("Terrain scanner, {side} wheel track: world-z height of the surface (every terrain layer and the obstacle) {share:.4} x scanner.range ahead of the {wheel_name} wheel's centre along the front frame's horizontal heading, plus scanner.noise"),
                real_unset().unit("m", "mm"),
                depends.pose(),
                move |m| {
                    let scan = m.scan();
                    let line = if right { &scan.right } else { &scan.left };
                    line.get(point).copied().unwrap_or(0.0)
                },
            );
        }
    }
}

/// `solver.mode` (issue 16), declared after every earlier variable so that their value
/// references keep their numbers.
fn declare_solver_mode(table: &mut VariableTable<ForestryChassis>) {
    table.enumeration_parameter(
        "solver.mode",
        "0 variable step: RK4 sub-steps under the step-size control, contact onsets and leg-schedule boundaries located, short communication steps continued along the integrator's sub-steps; 1 fixed step (real time, hardware in the loop): every fmi2DoStep is ceil(step / solver.maxStep) equal RK4 sub-steps, no rejections, no event location, bounded work per step at a documented accuracy loss (docs/chassis-model.md, fixed-step mode); with legs.mode = 5 (force) the end stops need solver.maxStep <= 0.38 ms (default legs.endStop.*), a longer one is refused at initialization",
        "SolverMode",
        0,
        |m| m.parameters.solver_mode.index(),
        |m, v| {
            if let Some(mode) = SolverMode::from_index(v) {
                m.parameters.solver_mode = mode;
            }
        },
    );
}

/// Which cylinder reached a stop: a notice (held there, or with force-driven legs on its
/// end-stop spring, as designed: fmi2OK; docs/fmi-shell.md).
fn report_stops(
    diagnostics: &mut dyn Diagnostics,
    stops: &StopFlags,
    state: &ChassisState,
    time: f64,
    leg_mode: LegMode,
) {
    let held = if leg_mode == LegMode::Force {
        "its end stop is engaged (a spring-damper, legs.endStop.*)"
    } else {
        "it is held there (MODEL.md §7.2)"
    };
    for leg in 0..LEG_COUNT {
        let cylinders = state
            .configuration
            .cylinders
            .get(leg)
            .copied()
            .unwrap_or_default();
        if stops.lift.get(leg).copied().unwrap_or(false) {
            diagnostics.notice(&format!(
                "leg[{}].liftCylinder reached a stroke stop at L1 = {:.4} m at t = {time:.6} s; {held}",
                leg + 1,
                cylinders.lift
            ));
        }
        if stops.drop.get(leg).copied().unwrap_or(false) {
            diagnostics.notice(&format!(
                "leg[{}].dropCylinder reached a stroke stop at L2 = {:.4} m at t = {time:.6} s; {held}",
                leg + 1,
                cylinders.drop
            ));
        }
    }
}

/// With force-driven legs: the start is static at the neutral pose whatever the applied forces
/// are (docs/chassis-model.md, "Force-driven legs"); say which forces hold it, and, as a notice,
/// when the applied ones differ (by more than 1 % + 1 N), so that the legs start moving.
fn report_holding_forces(
    diagnostics: &mut dyn Diagnostics,
    chassis: &Chassis,
    state: &ChassisState,
    inputs: &ChassisInputs,
) {
    let Ok(outputs) = chassis.outputs(state, inputs) else {
        return;
    };
    let mut listed = Vec::new();
    let mut differs = false;
    for (leg, (held, applied)) in outputs.legs.iter().zip(&inputs.cylinder_forces).enumerate() {
        listed.push(format!(
            "leg[{}] lift {:.1} N, drop {:.1} N",
            leg + 1,
            held.lift_force,
            held.drop_force
        ));
        let off = |held: f64, applied: f64| (held - applied).abs() > 0.01 * held.abs() + 1.0;
        differs |= off(held.lift_force, applied.lift) || off(held.drop_force, applied.drop);
    }
    let forces = listed.join("; ");
    if differs {
        diagnostics.notice(&format!(
            "legs.mode = 5 (force): the legs start at rest at the neutral pose, but the applied \
             cylinder forces do not hold them there, so they start moving at t0; the forces that \
             hold them (leg[i].*Cylinder.force): {forces}"
        ));
    } else {
        diagnostics.event(&format!(
            "legs.mode = 5 (force): the applied cylinder forces hold the legs at the neutral \
             pose: {forces}"
        ));
    }
}

impl ForestryChassis {
    /// The scan at the pose of the last outputs, computed at its first read after them.
    #[inline]
    fn scan(&self) -> &Scan {
        match self.scan.get() {
            Some(scan) => scan,
            None => self.first_scan(),
        }
    }

    /// Out of line: inlined into each of the 32 getters it cost them 8 instructions a read.
    #[cold]
    #[inline(never)]
    fn first_scan(&self) -> &Scan {
        self.scan.get_or_init(|| {
            self.chassis.as_ref().map_or_else(Scan::default, |chassis| {
                chassis.scan(&self.outputs, self.outputs_time, &self.scanner)
            })
        })
    }

    fn leg_inputs_nonzero(&self) -> bool {
        self.inputs
            .cylinder_velocities
            .iter()
            .any(|c| c.lift != 0.0 || c.drop != 0.0)
    }
}

/// The variable table, freed when the library is unloaded (`FmuModel::release_variables`).
static TABLE: TableCell<ForestryChassis> = TableCell::new();

impl FmuModel for ForestryChassis {
    // `update_outputs` only computes outputs: deferred to the first getter after a step.
    const OUTPUTS_WHEN_READ: bool = true;

    fn info() -> ModelInfo {
        let mut info = project_model_info(
            "ForestryChassis",
            "FC-3DOF&LW forestry chassis (Zhu, Kan, Li & Kang 2018): articulated 3-DOF body with four luffing wheel-legs crossing an obstacle; 3-D multibody model with six Fiala tyres",
            15.0,
            0.0075,
            vec![
                enumeration("LegMode", "Leg actuation", &[
                    ("locked", "Legs locked at the neutral pose (FC-3DOF)"),
                    ("external", "Cylinder velocities from the leg[i].*.velocity inputs"),
                    ("scheduleCylinder", "Paper schedule, 200 mm/s read as the cylinder rod speed"),
                    ("scheduleWheel", "Paper schedule, 200 mm/s read as the vertical wheel-centre speed"),
                    ("terrainFollowing", "Inverse kinematics so that every rear wheel follows the obstacle envelope"),
                    ("force", "Force-driven legs: the 2-DOF leg dynamics driven by the leg[i].*Cylinder.appliedForce inputs, end-stop springs at the stroke ends"),
                ]),
                enumeration("LegClock", "Clock of the leg schedule", &[
                    ("time", "The paper's absolute time"),
                    ("distance", "3.8 s + distance since first contact / legs.referenceSpeed"),
                ]),
                enumeration("DriveMode", "Wheel drive", &[
                    ("speedControlled", "Ideal speed control of all six wheels"),
                    ("freeRolling", "No drive torque; rolling resistance only"),
                    ("torque", "Each wheel spins under its wheel[i].driveTorque input"),
                ]),
                enumeration("ObstacleShape", "Obstacle cross-section", &[
                    ("trapezoid", "Ramps and a plateau"),
                    ("box", "Vertical faces"),
                ]),
                enumeration("RoughnessClass", "ISO 8608 road roughness class", &[
                    ("none", "No rough ground"),
                    ("A", "Gd(n0) = 16e-6 m3"),
                    ("B", "Gd(n0) = 64e-6 m3"),
                    ("C", "Gd(n0) = 256e-6 m3"),
                    ("D", "Gd(n0) = 1024e-6 m3"),
                    ("E", "Gd(n0) = 4096e-6 m3"),
                    ("F", "Gd(n0) = 16384e-6 m3"),
                    ("G", "Gd(n0) = 65536e-6 m3"),
                    ("H", "Gd(n0) = 262144e-6 m3"),
                ]),
                enumeration("ContactRule", "Tyre-terrain contact rule", &[
                    ("closestPointPerSegment", "MODEL.md §6.1: closest point of every segment, shared vertices merged"),
                    ("voronoi", "Each penetration counted once"),
                ]),
                enumeration("SolverMode", "Time integration", &[
                    ("variableStep", "RK4 under step-size control, events located"),
                    ("fixedStep", "Fixed RK4 sub-steps, bounded work per step (real time)"),
                ]),
            ],
        );
        // The tolerance the model runs at when the importer passes none (or a looser one).
        if let Some(experiment) = info.default_experiment.as_mut() {
            experiment.tolerance = Some(DEFAULT_TOLERANCE);
        }
        info
    }

    fn documentation() -> &'static str {
        // The integration bullet is the integrator's own description, so it cannot go stale.
        static DOCUMENTATION: OnceLock<String> = OnceLock::new();
        DOCUMENTATION.get_or_init(|| {
            include_str!("forestry_chassis.html").replace("{integrator}", &integrator_description())
        })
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
            parameters: ChassisParameters::default(),
            inputs: ChassisInputs::driving(0.42),
            chassis: None,
            state: None,
            outputs: ChassisOutputs::default(),
            ignored_leg_inputs_reported: false,
            ignored_drive_torques_reported: false,
            ignored_cylinder_forces_reported: false,
            step_tolerance: DEFAULT_TOLERANCE,
            terrain: TerrainLayerParameters::default(),
            resources: None,
            scanner: ScannerParameters::default(),
            scan: OnceCell::new(),
            outputs_time: 0.0,
            raw_orientation: None,
            holding_torques: [0.0; WHEEL_COUNT],
            start: None,
        }
    }

    fn use_resources(&mut self, folder: Option<&std::path::Path>) {
        self.resources = folder.map(std::path::Path::to_path_buf);
    }

    /// A state records the grid's resolved path; when it was saved from an importer's temporary
    /// unzip folder that path may be gone. A relative `terrain.file` is then resolved against
    /// this instance's resources folder and the grid read from there, checked against the saved
    /// fingerprint (docs/chassis-model.md, "Limits").
    fn after_deserialize(&mut self, folder: Option<&std::path::Path>) -> Result<(), String> {
        self.resources = folder.map(std::path::Path::to_path_buf);
        if let Some(state) = &self.state {
            self.outputs_time = state.configuration.time;
        }
        let Some(chassis) = self.chassis.as_mut() else {
            return Ok(());
        };
        let relocated = if self.terrain.file.trim().is_empty() {
            None
        } else {
            resolve_terrain_file(&self.terrain.file, folder).ok()
        };
        chassis
            .relocate_unbuilt_grid(relocated.as_deref())
            .map_err(|e| format!("terrain.file: {e}"))
    }

    fn use_tolerance(&mut self, tolerance: Option<f64>, diagnostics: &mut dyn Diagnostics) {
        let Some(tolerance) = tolerance else {
            // No tolerance defined by this (last) fmi2SetupExperiment: the default.
            self.step_tolerance = DEFAULT_TOLERANCE;
            return;
        };
        self.step_tolerance = step_tolerance_for(tolerance);
        let how = if tolerance >= DEFAULT_TOLERANCE {
            "looser than or equal to the validated default, which is kept"
        } else if tolerance < TOLERANCE_FLOOR {
            "tighter than the floor of the step-size control, which is used instead"
        } else {
            "tighter than the default, so it is used"
        };
        diagnostics.notice(&format!(
            "tolerance = {tolerance:e} is an upper bound of the step-error tolerance: {how}; \
             step-error tolerance {:e} (default {DEFAULT_TOLERANCE:e}, floor {TOLERANCE_FLOOR:e})",
            self.step_tolerance
        ));
    }

    fn initialize(&mut self, diagnostics: &mut dyn Diagnostics) -> Result<(), ModelError> {
        let specs = self.terrain.specs(self.resources.as_deref())?;
        self.scanner
            .validate()
            .map_err(|e| ModelError::Invalid(e.to_string()))?;
        let chassis = Chassis::new(&self.parameters)
            .map_err(|e| ModelError::Invalid(e.to_string()))?
            .with_tolerance(self.step_tolerance)
            .with_layers(&specs)
            // Only a grid can fail to build (rough ground is generated).
            .map_err(|e| ModelError::Invalid(format!("terrain.file: {e}")))?;
        if !specs.is_empty() {
            diagnostics.event(&format!(
                "terrain: {} data layer(s), {} bytes of terrain data shared by every FMU state \
                 copy of this instance (not counted in, nor serialized with, its state)",
                specs.len(),
                chassis.ground().memory_bytes()
            ));
        }
        let sloped = self.parameters.terrain_plane.grade != 0.0
            || self.parameters.terrain_plane.cross_slope != 0.0;
        if (sloped || !specs.is_empty()) && self.parameters.leg_mode == LegMode::TerrainFollowing {
            // A documented limit, handled as designed: a notice (fmi2OK).
            diagnostics.notice(
                "legs.mode = 4 (terrain following) previews the obstacle's profile only: the base \
                 plane's slopes, rough ground and terrain.file are not followed by the legs",
            );
        }
        if sloped && self.parameters.drive == Drive::Torque {
            diagnostics.notice(
                "drive.mode = torque on a slope: the start is the vehicle's creep balance with \
                 the wheel spins set from drive.speed; the spins' own equations are not part of \
                 that balance, so the wheels accelerate from t0 under the input torques \
                 (wheel[i].holdingTorque: the torques that hold the balance)",
            );
        }
        if self.parameters.solver_mode == SolverMode::FixedStep {
            // The setting is the user's (issue 16): what it leaves out is said once, fmi2OK.
            diagnostics.notice(&format!(
                "solver.mode = 1 (fixedStep): each step is ceil(dt / solver.maxStep) equal RK4 \
                 sub-steps (solver.maxStep = {:e} s) without error control or event location; \
                 the step-error tolerance {:e} (and an importer's tolerance) is not used",
                self.parameters.max_step, self.step_tolerance
            ));
        }
        let (state, start) = chassis
            .start(&self.inputs)
            .map_err(|e| ModelError::Invalid(e.to_string()))?;
        if let Some(notice) = start.notice() {
            // A fallback start handled as designed: said once, fmi2OK.
            diagnostics.notice(notice);
        }
        diagnostics.event(&format!(
            "static equilibrium: J at z = {:.6} m, joint pitch {:.4} deg",
            state.configuration.joint_position.z,
            state.configuration.joint_pitch.to_degrees()
        ));
        if self.parameters.leg_mode == LegMode::Force {
            report_holding_forces(diagnostics, &chassis, &state, &self.inputs);
        }
        self.holding_torques = ports::holding_torques(&chassis, &state, &self.inputs);
        self.chassis = Some(chassis);
        self.state = Some(state);
        self.start = Some(start);
        Ok(())
    }

    fn max_substep(&self) -> f64 {
        self.parameters.max_step
    }

    fn advance(
        &mut self,
        _time: f64,
        dt: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError> {
        if !self.ignored_leg_inputs_reported
            && self.parameters.leg_mode != LegMode::External
            && self.leg_inputs_nonzero()
        {
            self.ignored_leg_inputs_reported = true;
            // The chosen mode ignores them by design: a notice (fmi2OK), once per run.
            diagnostics.notice(
                "nonzero leg[i].*Cylinder.velocity inputs are ignored: legs.mode is not 1 (external)",
            );
        }
        if !self.ignored_cylinder_forces_reported
            && self.parameters.leg_mode != LegMode::Force
            && self
                .inputs
                .cylinder_forces
                .iter()
                .any(|c| c.lift != 0.0 || c.drop != 0.0)
        {
            self.ignored_cylinder_forces_reported = true;
            diagnostics.notice(
                "nonzero leg[i].*Cylinder.appliedForce inputs are ignored: legs.mode is not 5 (force)",
            );
        }
        if !self.ignored_drive_torques_reported
            && self.parameters.drive != Drive::Torque
            && self
                .inputs
                .drive_torques
                .iter()
                .any(|&torque| torque != 0.0)
        {
            self.ignored_drive_torques_reported = true;
            diagnostics.notice(
                "nonzero wheel[i].driveTorque inputs are ignored: drive.mode is not 2 (torque)",
            );
        }
        let (Some(chassis), Some(state)) = (&self.chassis, &mut self.state) else {
            return Err(ModelError::Invalid(
                "the chassis was not initialized".to_owned(),
            ));
        };
        let time = state.configuration.time;
        let report = chassis
            .step(state, &self.inputs, dt)
            .map_err(|error| match error {
                ChassisError::Invalid { .. } => ModelError::Discard(error.to_string()),
                other => ModelError::Invalid(other.to_string()),
            })?;
        if report.new_stops.any() {
            let leg_mode = chassis.parameters().leg_mode;
            report_stops(diagnostics, &report.new_stops, state, time + dt, leg_mode);
        }
        Ok(())
    }

    fn model_exchange() -> Option<crate::fmi2::ode::ModelExchange<Self>> {
        Some(crate::fmi2::ode::ModelExchange::of())
    }

    fn update_outputs(&mut self) {
        if let (Some(chassis), Some(state)) = (&self.chassis, &self.state) {
            // In place: the outputs are ≈ 1 kB, moved twice through a `Result` before.
            if chassis
                .outputs_into(state, &self.inputs, &mut self.outputs)
                .is_ok()
            {
                self.outputs_time = state.configuration.time;
                self.scan = OnceCell::new();
            }
        }
    }
}

#[path = "forestry_chassis_ode.rs"]
mod ode;

#[cfg(test)]
#[path = "forestry_chassis_comfort_tests.rs"]
mod comfort_tests;

#[cfg(test)]
#[path = "forestry_chassis_scanner_tests.rs"]
mod scanner_tests;

#[cfg(test)]
#[path = "forestry_chassis_field_tests.rs"]
mod field_tests;
