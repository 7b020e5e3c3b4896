//! Every parameter of the chassis model (issue 3) with the defaults of MODEL.md §9, and their
//! validation: an error names the parameter (by its FMU variable name) and its admissible range.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::model::leg::{LegGeometry, LegInertia};
use crate::model::terrain::{BasePlane, ContactRule, Obstacle, ObstacleShape, MAX_SLOPE};
use crate::model::tyre::{Drive, TyreParameters};

/// How the four wheel-legs are actuated (`legs.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegMode {
    /// 0: locked at the neutral pose (FC-3DOF).
    Locked,
    /// 1: cylinder velocities from the inputs.
    External,
    /// 2: paper schedule, 200 mm/s read as the cylinder rod speed (MODEL.md §7.4 a).
    ScheduleCylinder,
    /// 3: paper schedule, 200 mm/s read as the wheel centre's vertical speed (§7.4 b).
    ScheduleWheel,
    /// 4: terrain following by inverse kinematics with preview of the obstacle (§7.4 c).
    TerrainFollowing,
    /// 5: force-driven legs: each leg is the 2-DOF dynamic leg of MODEL.md §4.4 (θ1, φ)
    /// coupled to the rear frame, driven by the applied cylinder forces, with end-stop springs
    /// at the stroke ends (issue 14).
    Force,
}

impl LegMode {
    /// The enumeration value of `legs.mode`.
    pub fn from_index(index: i32) -> Option<Self> {
        Some(match index {
            0 => Self::Locked,
            1 => Self::External,
            2 => Self::ScheduleCylinder,
            3 => Self::ScheduleWheel,
            4 => Self::TerrainFollowing,
            5 => Self::Force,
            _ => return None,
        })
    }
}

/// How a time step is integrated (`solver.mode`, docs/chassis-model.md "Fixed-step mode").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SolverMode {
    /// 0: sub-steps under the step-size control (rejected and retried shorter when their error
    /// estimate exceeds the tolerance), contact onsets and leg-schedule boundaries located as
    /// events, short communication steps continued along the integrator's own sub-steps.
    #[default]
    VariableStep,
    /// 1: for real time (hardware in the loop): every step is ⌈dt / `solver.maxStep`⌉ equal
    /// classical RK4 sub-steps ending on the communication point, each accepted as it is: no
    /// rejections, no event relocation, no continuation, so the work per step is bounded by the
    /// step's length alone (4 model evaluations per sub-step, one more after a stroke clamp,
    /// one more at the start when an input changed).
    FixedStep,
}

impl SolverMode {
    /// The enumeration value of `solver.mode`.
    pub fn from_index(index: i32) -> Option<Self> {
        Some(match index {
            0 => Self::VariableStep,
            1 => Self::FixedStep,
            _ => return None,
        })
    }

    pub fn index(self) -> i32 {
        match self {
            Self::VariableStep => 0,
            Self::FixedStep => 1,
        }
    }
}

/// Which clock runs the paper schedule (`legs.clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegClock {
    /// 0: the paper's absolute time.
    Time,
    /// 1: τ = 3.8 s + (s − s_c)/v_ref (MODEL.md §7.4).
    Distance,
}

/// Optional end stop of a passive joint: a one-sided spring-damper beyond ±`limit`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EndStop {
    pub enabled: bool,
    /// |angle| beyond which the stop acts (rad).
    pub limit: f64,
    /// Stiffness (N·m/rad).
    pub stiffness: f64,
    /// Damping while engaged (N·m·s/rad).
    pub damping: f64,
}

impl Default for EndStop {
    fn default() -> Self {
        Self {
            enabled: false,
            limit: 30f64.to_radians(),
            stiffness: 1.0e6,
            damping: 1.0e4,
        }
    }
}

/// The stroke-end stops of the cylinders of force-driven legs (`legs.endStop.*`): beyond a
/// stroke end a cylinder meets a linear spring-damper along its axis, F = −k·x − c·ẋ with x the
/// length past the end (it pushes the cylinder back into its stroke; the damper acts only while
/// the stop is engaged, like the joint stops).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderStops {
    /// k (N/m): 10⁷ N/m, 0.4 mm of overtravel under the 4.2 kN a lift cylinder holds at the
    /// neutral pose (MODEL.md §4.4), the stiffness of a rod bottoming on a cushioned head.
    pub stiffness: f64,
    /// c (N·s/m): 10⁴ N·s/m, 1.3 times critical for the light mode of the leg at the neutral
    /// pose (the rotary structure, ≈ 1.4 kg in cylinder-length coordinates) and 0.1 for the
    /// heavy one (the leg, ≈ 330 kg): a stop that does not ring.
    pub damping: f64,
}

impl Default for CylinderStops {
    fn default() -> Self {
        Self {
            stiffness: 1.0e7,
            damping: 1.0e4,
        }
    }
}

/// Mass properties of one frame (about its own centre of mass, frame axes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameParameters {
    /// kg
    pub mass: f64,
    /// Centre of mass from the articulation joint J, frame coordinates (m).
    pub centre_of_mass: Vector3<f64>,
    /// Principal moments about x (roll), y (pitch), z (yaw) through the CG (kg·m²).
    pub roll_inertia: f64,
    pub pitch_inertia: f64,
    pub yaw_inertia: f64,
}

/// The crane mount on the rear frame (`crane.*`): where an external wrench (a crane model's
/// slewing base, or the `crane.force` / `crane.torque` inputs) acts, and an optional payload
/// carried there as a point mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CraneMount {
    /// `crane.mount.x/y/z`: the mount point relative to J, rear-frame axes (m).
    pub position: Vector3<f64>,
    /// `crane.payload.mass` (kg): a point mass at the mount, part of the rear frame's mass
    /// properties (its weight and its inertia); 0 leaves them as given.
    pub payload_mass: f64,
}

impl Default for CraneMount {
    fn default() -> Self {
        Self {
            // Above the rear frame's centre of mass (rearFrame.cg.x), 0.3 m above J: where a
            // forwarder's crane pillar stands on the rear frame, and neutral for the default
            // (zero) wrench and payload.
            position: Vector3::new(-1.45, 0.0, 0.30),
            payload_mass: 0.0,
        }
    }
}

/// Farthest crane mount point from J (m): the rear frame ends about 2.4 m behind J (its rear
/// wheels at x = -2.10 m, MODEL.md A6, plus a 0.30 m overhang) and is 1.47 m wide (y = ±0.735 m,
/// A7), so a mount farther than 5 m lies off the vehicle: a typing or unit mistake (millimetres
/// for metres), whose lever arm would turn a modest crane load into an absurd moment.
pub const MAX_CRANE_MOUNT_REACH: f64 = 5.0;

/// [`MAX_CRANE_MOUNT_REACH`] as the error message states it.
const CRANE_MOUNT_RANGE: &str = "finite, with the mount point |crane.mount.x/y/z| within 5 m of J";

/// Spin inertia of each wheel about its axle for `drive.mode` = torque (kg·m²): tyre and rim of
/// a 357 mm wheel of about 25 kg, ½·m·r² ≈ 0.40 kg·m² (the paper gives no value).
pub const DEFAULT_WHEEL_SPIN_INERTIA: f64 = 0.4;

/// All parameters of the chassis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChassisParameters {
    /// `gravity` (m/s²).
    pub gravity: f64,
    /// `frontFrame.*` (A4, A5, A5b, A9).
    pub front_frame: FrameParameters,
    /// `rearFrame.*`.
    pub rear_frame: FrameParameters,
    /// `frontAxle.x`: front wheel centres ahead of J, front frame (m, A6).
    pub front_axle_x: f64,
    /// `frontAxle.z`: front wheel centres relative to J, front frame (m, A7).
    pub front_axle_z: f64,
    /// `halfTrack` (m): lateral offset of every wheel centre and leg origin.
    pub half_track: f64,
    /// `legs.frontPairOrigin.x`, `.z`: leg origin O of the front pair, rear frame (m, A7).
    pub front_leg_origin_x: f64,
    pub front_leg_origin_z: f64,
    /// `legs.rearPairOrigin.x`, `.z`: leg origin O of the rear pair, rear frame (m, A7).
    pub rear_leg_origin_x: f64,
    pub rear_leg_origin_z: f64,
    /// `joint.designHeight`: height of J above flat ground in the design pose (m, A8); only the
    /// start guess of the equilibrium.
    pub joint_design_height: f64,
    /// `tyre.*`.
    pub tyre: TyreParameters,
    /// `tyre.contactRule`: which terrain features a wheel touches (see [`ContactRule`]).
    pub contact_rule: ContactRule,
    /// `drive.mode`.
    pub drive: Drive,
    /// `obstacle.*`.
    pub obstacle: Obstacle,
    /// `terrain.grade`, `terrain.crossSlope`: the base plane the obstacle stands on (issue 13).
    pub terrain_plane: BasePlane,
    /// `legs.mode`.
    pub leg_mode: LegMode,
    /// `legs.clock`.
    pub leg_clock: LegClock,
    /// `legs.referenceSpeed` v_ref of the distance clock (m/s).
    pub leg_reference_speed: f64,
    /// `legs.scheduleSpeed`: the paper's "200" (m/s) of MODEL.md §7.2.
    pub leg_schedule_speed: f64,
    /// `legs.neutral.liftLength` L1,0 (m).
    pub neutral_lift_length: f64,
    /// `legs.neutral.dropLength` L2,0 (m).
    pub neutral_drop_length: f64,
    /// The leg mechanism (Table 1, SI), shared by the four legs.
    pub leg_geometry: LegGeometry,
    /// The legs' moving masses (A3, `legs.leg.*`, `legs.rotaryStructure.*`): the bodies of the
    /// force-driven legs, and the cylinder-force outputs of the kinematic modes (A20).
    pub leg_inertia: LegInertia,
    /// `legs.endStop.*`: the cylinders' stroke-end stops in `legs.mode` = force.
    #[serde(default)]
    pub cylinder_stops: CylinderStops,
    /// `joint.pitchStop.*`, `joint.rollStop.*`.
    pub pitch_stop: EndStop,
    pub roll_stop: EndStop,
    /// `steering.maxRate`: the prescribed yaw joint follows `steering.angle` at most this fast
    /// (rad/s).
    pub steering_max_rate: f64,
    /// `solver.maxStep`: the longest integration sub-step (s).
    pub max_step: f64,
    /// `seat.x`, `.y`, `.z`: the operator's seat reference point relative to J, front-frame
    /// axes (m), where the whole-body vibration outputs are measured (docs/chassis-model.md,
    /// "Ride comfort"); read by the step only.
    pub seat: Vector3<f64>,
    /// `crane.*`: the crane mount and its payload.
    #[serde(default)]
    pub crane: CraneMount,
    /// `wheel.spinInertia`: each wheel's spin inertia about its axle (kg·m²), used by
    /// `drive.mode` = torque only.
    #[serde(default = "default_wheel_spin_inertia")]
    pub wheel_spin_inertia: f64,
    /// `solver.mode`: variable sub-steps under error control (default) or fixed sub-steps.
    #[serde(default)]
    pub solver_mode: SolverMode,
}

fn default_wheel_spin_inertia() -> f64 {
    DEFAULT_WHEEL_SPIN_INERTIA
}

impl Default for ChassisParameters {
    fn default() -> Self {
        Self {
            gravity: 9.81,
            front_frame: FrameParameters {
                mass: 450.0,
                centre_of_mass: Vector3::new(0.45, 0.0, 0.05),
                roll_inertia: 120.0,
                pitch_inertia: 90.0,
                yaw_inertia: 170.0,
            },
            rear_frame: FrameParameters {
                mass: 660.0,
                centre_of_mass: Vector3::new(-1.45, 0.0, 0.05),
                roll_inertia: 200.0,
                pitch_inertia: 330.0,
                yaw_inertia: 450.0,
            },
            front_axle_x: 0.80,
            front_axle_z: -0.3715,
            half_track: 0.735,
            front_leg_origin_x: -1.089813,
            front_leg_origin_z: -0.013821,
            rear_leg_origin_x: -1.390187,
            rear_leg_origin_z: -0.013821,
            joint_design_height: 0.55,
            tyre: TyreParameters::default(),
            contact_rule: ContactRule::ClosestPointPerSegment,
            drive: Drive::SpeedControlled,
            obstacle: Obstacle::default(),
            terrain_plane: BasePlane::default(),
            leg_mode: LegMode::ScheduleWheel,
            leg_clock: LegClock::Distance,
            leg_reference_speed: 0.42,
            leg_schedule_speed: 0.2,
            neutral_lift_length: 0.25,
            neutral_drop_length: 0.38,
            leg_geometry: LegGeometry::default(),
            leg_inertia: LegInertia::default(),
            cylinder_stops: CylinderStops::default(),
            pitch_stop: EndStop::default(),
            roll_stop: EndStop::default(),
            steering_max_rate: 1.0,
            max_step: super::DEFAULT_MAX_STEP,
            seat: DEFAULT_SEAT,
            crane: CraneMount::default(),
            wheel_spin_inertia: DEFAULT_WHEEL_SPIN_INERTIA,
            solver_mode: SolverMode::VariableStep,
        }
    }
}

/// The default seat reference point (m, front-frame axes from J): above the front frame's
/// barycentre (x = 0.45 m, on the centre line) and 0.8 m above J, a seat surface about 1.35 m
/// above level ground. The paper shows no cab; a forwarder's cab sits on its front frame, and
/// at this height the frames' pitch and roll make the fore-aft and lateral vibration the issue
/// asks for (docs/chassis-model.md, "Ride comfort").
pub const DEFAULT_SEAT: Vector3<f64> = Vector3::new(0.45, 0.0, 0.8);

/// The farthest a seat may be from J along any axis (m): a point on the vehicle, not beyond.
pub const SEAT_REACH: f64 = 10.0;

/// A parameter outside its admissible range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterError {
    /// The FMU variable name of the parameter.
    pub name: &'static str,
    pub value: f64,
    /// Human-readable admissible range.
    pub range: &'static str,
}

impl std::fmt::Display for ParameterError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is out of range: must be {}",
            self.name, self.value, self.range
        )
    }
}

impl std::error::Error for ParameterError {}

fn check(
    name: &'static str,
    value: f64,
    range: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), ParameterError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(ParameterError { name, value, range })
    }
}

const POSITIVE: &str = "finite and > 0";
const NON_NEGATIVE: &str = "finite and >= 0";
const FINITE: &str = "finite";

impl ChassisParameters {
    /// Checks every number; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParameterError> {
        let positive = |v: f64| v > 0.0;
        let non_negative = |v: f64| v >= 0.0;
        let any = |_: f64| true;
        check("gravity", self.gravity, NON_NEGATIVE, non_negative)?;
        for (prefix, frame) in [("front", &self.front_frame), ("rear", &self.rear_frame)] {
            let names: [&'static str; 7] = if prefix == "front" {
                [
                    "frontFrame.mass",
                    "frontFrame.rollInertia",
                    "frontFrame.pitchInertia",
                    "frontFrame.yawInertia",
                    "frontFrame.cg.x",
                    "frontFrame.cg.y",
                    "frontFrame.cg.z",
                ]
            } else {
                [
                    "rearFrame.mass",
                    "rearFrame.rollInertia",
                    "rearFrame.pitchInertia",
                    "rearFrame.yawInertia",
                    "rearFrame.cg.x",
                    "rearFrame.cg.y",
                    "rearFrame.cg.z",
                ]
            };
            let [mass, roll, pitch, yaw, cx, cy, cz] = names;
            check(mass, frame.mass, POSITIVE, positive)?;
            check(roll, frame.roll_inertia, POSITIVE, positive)?;
            check(pitch, frame.pitch_inertia, POSITIVE, positive)?;
            check(yaw, frame.yaw_inertia, POSITIVE, positive)?;
            // Principal moments of a real body obey the triangle inequality.
            let (a, b, c) = (frame.roll_inertia, frame.pitch_inertia, frame.yaw_inertia);
            check(
                roll,
                a,
                "<= pitch + yaw inertia (triangle inequality)",
                |_| a <= b + c,
            )?;
            check(
                pitch,
                b,
                "<= roll + yaw inertia (triangle inequality)",
                |_| b <= a + c,
            )?;
            check(
                yaw,
                c,
                "<= roll + pitch inertia (triangle inequality)",
                |_| c <= a + b,
            )?;
            check(cx, frame.centre_of_mass.x, FINITE, any)?;
            check(cy, frame.centre_of_mass.y, FINITE, any)?;
            check(cz, frame.centre_of_mass.z, FINITE, any)?;
        }
        for (name, value) in [
            ("seat.x", self.seat.x),
            ("seat.y", self.seat.y),
            ("seat.z", self.seat.z),
        ] {
            check(name, value, "finite, |value| <= 10 m", |v| {
                v.abs() <= SEAT_REACH
            })?;
        }
        check("frontAxle.x", self.front_axle_x, POSITIVE, positive)?;
        check("frontAxle.z", self.front_axle_z, FINITE, any)?;
        check("halfTrack", self.half_track, POSITIVE, positive)?;
        check(
            "legs.frontPairOrigin.x",
            self.front_leg_origin_x,
            FINITE,
            any,
        )?;
        check(
            "legs.frontPairOrigin.z",
            self.front_leg_origin_z,
            FINITE,
            any,
        )?;
        check("legs.rearPairOrigin.x", self.rear_leg_origin_x, FINITE, any)?;
        check("legs.rearPairOrigin.z", self.rear_leg_origin_z, FINITE, any)?;
        check(
            "joint.designHeight",
            self.joint_design_height,
            POSITIVE,
            positive,
        )?;
        self.validate_tyre()?;
        self.validate_obstacle()?;
        self.validate_legs()?;
        for (names, stop) in [
            (
                [
                    "joint.pitchStop.limit",
                    "joint.pitchStop.stiffness",
                    "joint.pitchStop.damping",
                ],
                &self.pitch_stop,
            ),
            (
                [
                    "joint.rollStop.limit",
                    "joint.rollStop.stiffness",
                    "joint.rollStop.damping",
                ],
                &self.roll_stop,
            ),
        ] {
            let [limit, stiffness, damping] = names;
            check(limit, stop.limit, "in (0, pi/2)", |v| {
                v > 0.0 && v < std::f64::consts::FRAC_PI_2
            })?;
            check(stiffness, stop.stiffness, NON_NEGATIVE, non_negative)?;
            check(damping, stop.damping, NON_NEGATIVE, non_negative)?;
        }
        check(
            "steering.maxRate",
            self.steering_max_rate,
            POSITIVE,
            positive,
        )?;
        check("solver.maxStep", self.max_step, "in (0, 0.1] s", |v| {
            v > 0.0 && v <= 0.1
        })?;
        self.validate_ports()
    }

    fn validate_ports(&self) -> Result<(), ParameterError> {
        let mount = &self.crane.position;
        check("crane.mount.x", mount.x, FINITE, |_| true)?;
        check("crane.mount.y", mount.y, FINITE, |_| true)?;
        check("crane.mount.z", mount.z, FINITE, |_| true)?;
        if mount.norm() > MAX_CRANE_MOUNT_REACH {
            // Named by the coordinate that reaches farthest (the likeliest mistake).
            let (name, value) = [
                ("crane.mount.x", mount.x),
                ("crane.mount.y", mount.y),
                ("crane.mount.z", mount.z),
            ]
            .into_iter()
            .fold(("crane.mount.x", 0.0_f64), |far, (name, value)| {
                if value.abs() > far.1.abs() {
                    (name, value)
                } else {
                    far
                }
            });
            return Err(ParameterError {
                name,
                value,
                range: CRANE_MOUNT_RANGE,
            });
        }
        check(
            "crane.payload.mass",
            self.crane.payload_mass,
            NON_NEGATIVE,
            |v| v >= 0.0,
        )?;
        check(
            "wheel.spinInertia",
            self.wheel_spin_inertia,
            POSITIVE,
            |v| v > 0.0,
        )
    }

    fn validate_tyre(&self) -> Result<(), ParameterError> {
        let t = &self.tyre;
        let positive = |v: f64| v > 0.0;
        let non_negative = |v: f64| v >= 0.0;
        check("tyre.radius", t.radius, "in (0, 2) m", |v| {
            v > 0.0 && v < 2.0
        })?;
        check(
            "tyre.verticalStiffness",
            t.vertical_stiffness,
            POSITIVE,
            positive,
        )?;
        check(
            "tyre.verticalDamping",
            t.vertical_damping,
            NON_NEGATIVE,
            non_negative,
        )?;
        check(
            "tyre.slipStiffness",
            t.slip_stiffness,
            NON_NEGATIVE,
            non_negative,
        )?;
        check(
            "tyre.corneringStiffness",
            t.cornering_stiffness,
            NON_NEGATIVE,
            non_negative,
        )?;
        check("tyre.friction", t.friction, NON_NEGATIVE, non_negative)?;
        check(
            "tyre.rollingResistance",
            t.rolling_resistance,
            "in [0, tyre.radius)",
            |v| v >= 0.0 && v < t.radius,
        )?;
        check(
            "tyre.freeRollingResistance",
            t.free_rolling_resistance,
            NON_NEGATIVE,
            non_negative,
        )?;
        check(
            "tyre.slipVelocityFloor",
            t.slip_velocity_floor,
            POSITIVE,
            positive,
        )
    }

    fn validate_obstacle(&self) -> Result<(), ParameterError> {
        let o = &self.obstacle;
        check("obstacle.height", o.height, "in [0, 1] m", |v| {
            (0.0..=1.0).contains(&v)
        })?;
        check("obstacle.x", o.start_x, "finite, |x| < 1e5 m", |v| {
            v.abs() < 1e5
        })?;
        check("obstacle.topLength", o.top_length, NON_NEGATIVE, |v| {
            v >= 0.0
        })?;
        let steep_enough = |v: f64| v.abs() < MAX_SLOPE;
        let plane = &self.terrain_plane;
        check(
            "terrain.grade",
            plane.grade,
            "in (-pi/4, pi/4) rad (|slope| < 45 deg)",
            steep_enough,
        )?;
        check(
            "terrain.crossSlope",
            plane.cross_slope,
            "in (-pi/4, pi/4) rad (|slope| < 45 deg)",
            steep_enough,
        )?;
        if o.shape == ObstacleShape::Trapezoid {
            check(
                "obstacle.rampAngle",
                o.ramp_angle,
                "in (0, pi/2) rad",
                |v| v > 0.0 && v < std::f64::consts::FRAC_PI_2,
            )?;
        }
        Ok(())
    }

    fn validate_legs(&self) -> Result<(), ParameterError> {
        let g = &self.leg_geometry;
        check(
            "legs.referenceSpeed",
            self.leg_reference_speed,
            POSITIVE,
            |v| v > 0.0,
        )?;
        check(
            "legs.scheduleSpeed",
            self.leg_schedule_speed,
            NON_NEGATIVE,
            |v| v >= 0.0,
        )?;
        check(
            "legs.neutral.liftLength",
            self.neutral_lift_length,
            "inside the lift stroke [0.15, 0.25] m",
            |v| g.lift_stroke.contains(v),
        )?;
        check(
            "legs.neutral.dropLength",
            self.neutral_drop_length,
            "inside the drop stroke [0.32, 0.48] m",
            |v| g.drop_stroke.contains(v),
        )?;
        let i = &self.leg_inertia;
        // The leg bodies' numbers are read in every mode (the cylinder-force outputs).
        for (name, value) in [
            ("legs.leg.mass", i.leg_mass),
            ("legs.leg.cgDistance", i.leg_cg_from_c),
            ("legs.rotaryStructure.mass", i.rotary_mass),
            ("legs.rotaryStructure.cgDistance", i.rotary_cg_from_d),
        ] {
            check(name, value, NON_NEGATIVE, |v| v >= 0.0)?;
        }
        let point_mass = |mass: f64, distance: f64| mass * distance * distance;
        // Force mode needs both inertias about the pivots positive (a finite acceleration); in
        // every mode they are at least m·R² (parallel-axis theorem).
        let force = self.leg_mode == LegMode::Force;
        let leg_floor = point_mass(i.leg_mass, i.leg_cg_from_c);
        check(
            "legs.leg.inertia",
            i.leg_inertia_about_c,
            ">= legs.leg.mass * legs.leg.cgDistance^2, and > 0 in legs.mode = 5 (force)",
            |v| v >= leg_floor * (1.0 - 1e-12) && (!force || v > 0.0),
        )?;
        let rotary_floor = point_mass(i.rotary_mass, i.rotary_cg_from_d);
        check(
            "legs.rotaryStructure.inertia",
            i.rotary_inertia_about_d,
            ">= legs.rotaryStructure.mass * legs.rotaryStructure.cgDistance^2, and > 0 in legs.mode = 5 (force)",
            |v| v >= rotary_floor * (1.0 - 1e-12) && (!force || v > 0.0),
        )?;
        check(
            "legs.endStop.stiffness",
            self.cylinder_stops.stiffness,
            POSITIVE,
            |v| v > 0.0,
        )?;
        check(
            "legs.endStop.damping",
            self.cylinder_stops.damping,
            NON_NEGATIVE,
            |v| v >= 0.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(ChassisParameters::default().validate(), Ok(()));
    }

    #[test]
    fn errors_name_the_parameter() {
        type Spoil = fn(&mut ChassisParameters);
        let cases: [(&str, Spoil); 10] = [
            ("obstacle.height", |p| p.obstacle.height = -0.1),
            ("legs.neutral.liftLength", |p| p.neutral_lift_length = 0.3),
            ("legs.neutral.dropLength", |p| {
                p.neutral_drop_length = f64::NAN
            }),
            ("tyre.radius", |p| p.tyre.radius = 0.0),
            ("rearFrame.mass", |p| p.rear_frame.mass = f64::INFINITY),
            ("frontFrame.yawInertia", |p| {
                p.front_frame.yaw_inertia = 1000.0
            }),
            ("solver.maxStep", |p| p.max_step = 0.0),
            ("obstacle.rampAngle", |p| p.obstacle.ramp_angle = 2.0),
            ("terrain.grade", |p| p.terrain_plane.grade = 0.8),
            ("terrain.crossSlope", |p| {
                p.terrain_plane.cross_slope = f64::NAN
            }),
        ];
        for (name, spoil) in cases {
            let mut parameters = ChassisParameters::default();
            spoil(&mut parameters);
            let error = parameters.validate().err();
            assert_eq!(error.as_ref().map(|e| e.name), Some(name), "{error:?}");
            let message = error.map(|e| e.to_string()).unwrap_or_default();
            assert!(
                message.contains(name) && message.contains("must be"),
                "{message}"
            );
        }
    }

    #[test]
    fn a_crane_mount_beyond_its_reach_is_refused_by_its_farthest_coordinate() {
        assert!(CRANE_MOUNT_RANGE.contains(&format!("within {MAX_CRANE_MOUNT_REACH} m")));
        let with_mount = |x: f64, y: f64, z: f64| {
            let mut parameters = ChassisParameters::default();
            parameters.crane.position = Vector3::new(x, y, z);
            parameters.validate()
        };
        // At the reach (3-4-0 triangle scaled to 5 m) and just inside: accepted.
        assert_eq!(with_mount(-3.0, 4.0, 0.0), Ok(()));
        assert_eq!(with_mount(-2.4, 0.735, 1.5), Ok(()));
        // Millimetres for metres: refused, naming crane.mount.x with its value.
        let error = with_mount(-1450.0, 0.0, 300.0).err();
        assert_eq!(error.as_ref().map(|e| e.name), Some("crane.mount.x"));
        assert_eq!(error.as_ref().map(|e| e.value), Some(-1450.0));
        // No coordinate alone beyond 5 m, the point is (|r| = 5.2 m): the largest one is named.
        let error = with_mount(-3.0, 3.0, 3.0 + 0.1).err();
        assert_eq!(error.as_ref().map(|e| e.name), Some("crane.mount.z"));
        let message = error.map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.contains(
                "crane.mount.z = 3.1 is out of range: must be finite, with the mount point"
            ) && message.contains("within 5 m of J"),
            "{message}"
        );
    }

    #[test]
    fn enumeration_values_map() {
        assert_eq!(LegMode::from_index(3), Some(LegMode::ScheduleWheel));
        assert_eq!(LegMode::from_index(5), Some(LegMode::Force));
        assert_eq!(LegMode::from_index(6), None);
        assert_eq!(LegMode::from_index(-1), None);
    }
}
