//! Parameters of the leveling controller (SI), with defaults and their validation.

use serde::{Deserialize, Serialize};

use crate::model::leg::{LegGeometry, Stroke};
use crate::model::terrain::Obstacle;

/// Gains of one controlled mode: the rate command is −gain·error − rate_gain·(filtered rate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeGains {
    /// Proportional gain (1/s): the inverse time constant of the mode's closed loop.
    pub gain: f64,
    /// Rate (damping) gain (dimensionless), on the filtered rate of the mode.
    pub rate_gain: f64,
}

/// Where the vehicle's wheels and mass centre are, relative to the articulation joint J, in the
/// rear frame (MODEL.md A6, A7, A9), for the mode allocation and the preview.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleLayout {
    /// Front wheel centres relative to J, front frame: ahead (x) and height (z) (m).
    pub front_axle_x: f64,
    pub front_axle_z: f64,
    /// Wheel centres of the front leg pair (legs 1, 2), x relative to J at the neutral pose (m).
    pub front_legs_x: f64,
    /// Wheel centres of the rear leg pair (legs 3, 4), x relative to J at the neutral pose (m).
    pub rear_legs_x: f64,
    /// Lateral offset of every wheel from the centre line (m).
    pub half_track: f64,
    /// Rear frame's centre of mass relative to J, x and z (m): converts `rearFrame.vz` to J's
    /// velocity.
    pub rear_cg_x: f64,
    pub rear_cg_z: f64,
}

impl Default for VehicleLayout {
    fn default() -> Self {
        Self {
            front_axle_x: 0.80,
            front_axle_z: -0.3715,
            front_legs_x: -0.38,
            rear_legs_x: -2.10,
            half_track: 0.735,
            rear_cg_x: -1.45,
            rear_cg_z: 0.05,
        }
    }
}

/// The terrain preview: the obstacle (as the chassis FMU's `obstacle.*` parameters) and where the
/// vehicle starts, so that the controller knows where each wheel meets it from `distance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreviewParameters {
    pub enabled: bool,
    /// Where the terrain preview's ground comes from (issue 18).
    pub source: PreviewSource,
    /// `scanner.range` of the chassis (m): where its 16 points per track lie.
    pub scanner_range: f64,
    pub obstacle: Obstacle,
    /// Tyre radius of the wheel-centre envelope (m).
    pub tyre_radius: f64,
    /// World x of the front axle at t = 0 (m; the chassis starts with it at 0).
    pub front_axle_start_x: f64,
    /// Half-width (s) of the window over which a rate-limited leg plans its feed-forward: it
    /// starts early enough to centre its motion on the terrain's (see `preview.rs`).
    pub horizon: f64,
    /// Share of each leg's top wheel speed the feed-forward may plan with (the rest is left to
    /// the feedback).
    pub rate_share: f64,
    /// Whether the terrain preview's reference includes the front wheel's envelope (the rear
    /// frame rises with the front axle); if not, only each leg's own obstacle is absorbed and
    /// the rise is left to the joint-pitch feedback.
    pub follow_front_axle: bool,
}

impl Default for PreviewParameters {
    fn default() -> Self {
        Self {
            enabled: false,
            source: PreviewSource::Scanner,
            scanner_range: crate::model::chassis::DEFAULT_SCANNER_RANGE,
            obstacle: Obstacle::default(),
            tyre_radius: 0.1785,
            front_axle_start_x: 0.0,
            horizon: 0.1,
            rate_share: 1.0,
            follow_front_axle: true,
        }
    }
}

/// The terrain preview's source of the ground ahead (`preview.source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PreviewSource {
    /// The chassis' terrain scanner (`scanner.*.height[k]` inputs), mapped against `distance`:
    /// any terrain, measured as a machine measures it (default).
    Scanner,
    /// The obstacle's parameters (`obstacle.*`), known exactly in advance: the paper's one
    /// obstacle on flat ground only; an upper bound of what a perfect sensor could give.
    Obstacle,
}

/// Every parameter of the control law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LevelingParameters {
    /// Rear-frame pitch to its target, by pitching the rear frame about the front axle.
    pub pitch: ModeGains,
    /// Rear-frame roll to its target, by rolling about the centre line.
    pub roll: ModeGains,
    /// Joint pitch to its target, by heaving J.
    pub joint_pitch: ModeGains,
    /// Skyhook-type gain on J's vertical velocity error (measured vs. commanded heave rate).
    pub heave_velocity_gain: f64,
    /// Above this speed (m/s) the feedback is scaled by (reference / speed)² (0 = never).
    pub feedback_reference_speed: f64,
    /// Natural frequency (Hz) and damping ratio of the second-order measurement filter.
    pub filter_frequency: f64,
    pub filter_damping: f64,
    /// Fastest rod speed of any cylinder (m/s).
    pub max_cylinder_speed: f64,
    /// Leg mechanism (MODEL.md Table 1) and strokes.
    pub leg_geometry: LegGeometry,
    /// The neutral pose (MODEL.md A2): where the allocation switches between the cylinders.
    pub neutral_lift_length: f64,
    pub neutral_drop_length: f64,
    pub layout: VehicleLayout,
    /// Latch the targets of pitch, roll and joint pitch at their values at the first step.
    pub latch_targets: bool,
    /// Replay the front axle's measured path for the legs (no terrain knowledge needed);
    /// used when the terrain preview is off.
    pub wheelbase_preview: bool,
    /// Targets used when `latch_targets` is false (rad).
    pub pitch_target: f64,
    pub roll_target: f64,
    pub joint_pitch_target: f64,
    pub preview: PreviewParameters,
}

impl Default for LevelingParameters {
    fn default() -> Self {
        Self {
            pitch: ModeGains {
                gain: 6.0,
                rate_gain: 0.25,
            },
            roll: ModeGains {
                gain: 6.0,
                rate_gain: 0.25,
            },
            joint_pitch: ModeGains {
                gain: 8.0,
                rate_gain: 0.25,
            },
            heave_velocity_gain: 0.0,
            feedback_reference_speed: 0.5,
            filter_frequency: 3.0,
            filter_damping: 1.0,
            max_cylinder_speed: 0.2,
            leg_geometry: LegGeometry::default(),
            neutral_lift_length: 0.25,
            neutral_drop_length: 0.38,
            layout: VehicleLayout::default(),
            latch_targets: true,
            wheelbase_preview: true,
            pitch_target: 0.0,
            roll_target: 0.0,
            joint_pitch_target: 0.0,
            preview: PreviewParameters::default(),
        }
    }
}

/// A parameter out of its range: the FMU variable name, the value and the admissible range.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidParameter {
    pub name: &'static str,
    pub value: f64,
    pub range: &'static str,
}

impl std::fmt::Display for InvalidParameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is outside {}",
            self.name, self.value, self.range
        )
    }
}

fn check(
    name: &'static str,
    value: f64,
    range: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), InvalidParameter> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(InvalidParameter { name, value, range })
    }
}

impl LevelingParameters {
    /// Checks every number; the error names the FMU variable. `step` is the controller's sample
    /// period (s): the filter must stay well below its Nyquist frequency.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        let positive = |v: f64| v > 0.0;
        check("pitch.gain", self.pitch.gain, "[0, 1000] 1/s", |v| {
            (0.0..=1000.0).contains(&v)
        })?;
        check("pitch.rateGain", self.pitch.rate_gain, "[0, 100]", |v| {
            (0.0..=100.0).contains(&v)
        })?;
        check("roll.gain", self.roll.gain, "[0, 1000] 1/s", |v| {
            (0.0..=1000.0).contains(&v)
        })?;
        check("roll.rateGain", self.roll.rate_gain, "[0, 100]", |v| {
            (0.0..=100.0).contains(&v)
        })?;
        check(
            "jointPitch.gain",
            self.joint_pitch.gain,
            "[0, 1000] 1/s",
            |v| (0.0..=1000.0).contains(&v),
        )?;
        check(
            "jointPitch.rateGain",
            self.joint_pitch.rate_gain,
            "[0, 100]",
            |v| (0.0..=100.0).contains(&v),
        )?;
        check(
            "heave.velocityGain",
            self.heave_velocity_gain,
            "[0, 100]",
            |v| (0.0..=100.0).contains(&v),
        )?;
        check(
            "filter.frequency",
            self.filter_frequency,
            "(0, 1000] Hz",
            |v| v > 0.0 && v <= 1000.0,
        )?;
        check("filter.damping", self.filter_damping, "[0.1, 10]", |v| {
            (0.1..=10.0).contains(&v)
        })?;
        check(
            "cylinder.maxSpeed",
            self.max_cylinder_speed,
            "(0, 1] m/s",
            |v| v > 0.0 && v <= 1.0,
        )?;
        let lift = self.leg_geometry.lift_stroke;
        let drop = self.leg_geometry.drop_stroke;
        check(
            "legs.neutral.liftLength",
            self.neutral_lift_length,
            "the lift stroke",
            |v| lift.contains(v),
        )?;
        check(
            "legs.neutral.dropLength",
            self.neutral_drop_length,
            "the drop stroke",
            |v| drop.contains(v),
        )?;
        let l = &self.layout;
        check("geometry.frontAxle.x", l.front_axle_x, "(0, 10] m", |v| {
            v > 0.0 && v <= 10.0
        })?;
        check("geometry.frontLegs.x", l.front_legs_x, "[-10, 10] m", |v| {
            v.abs() <= 10.0
        })?;
        check("geometry.rearLegs.x", l.rear_legs_x, "[-10, 10] m", |v| {
            v.abs() <= 10.0
        })?;
        if (l.front_legs_x - l.rear_legs_x).abs() < 0.1 {
            return Err(InvalidParameter {
                name: "geometry.rearLegs.x",
                value: l.rear_legs_x,
                range:
                    "at least 0.1 m from geometry.frontLegs.x (the legs must span a pitch lever)",
            });
        }
        check("geometry.halfTrack", l.half_track, "[0.1, 5] m", |v| {
            (0.1..=5.0).contains(&v)
        })?;
        check("geometry.rearCg.x", l.rear_cg_x, "[-10, 10] m", |v| {
            v.abs() <= 10.0
        })?;
        check("geometry.rearCg.z", l.rear_cg_z, "[-10, 10] m", |v| {
            v.abs() <= 10.0
        })?;
        check("geometry.frontAxle.z", l.front_axle_z, "[-10, 10] m", |v| {
            v.abs() <= 10.0
        })?;
        for (name, value) in [
            ("rearFrame.pitchTarget", self.pitch_target),
            ("rearFrame.rollTarget", self.roll_target),
            ("joint.pitchTarget", self.joint_pitch_target),
        ] {
            check(name, value, "[-0.5, 0.5] rad", |v| v.abs() <= 0.5)?;
        }
        let p = &self.preview;
        let o = &p.obstacle;
        check("obstacle.height", o.height, "[0, 1] m", |v| {
            (0.0..=1.0).contains(&v)
        })?;
        check("obstacle.x", o.start_x, "[-1e5, 1e5] m", |v| v.abs() <= 1e5)?;
        check("obstacle.topLength", o.top_length, "[0, 100] m", |v| {
            (0.0..=100.0).contains(&v)
        })?;
        check("obstacle.rampAngle", o.ramp_angle, "(0, pi/2] rad", |v| {
            v > 0.0 && v <= std::f64::consts::FRAC_PI_2
        })?;
        check("tyre.radius", p.tyre_radius, "(0, 2] m", |v| {
            positive(v) && v <= 2.0
        })?;
        check(
            "preview.frontAxleStart",
            p.front_axle_start_x,
            "[-1e5, 1e5] m",
            |v| v.abs() <= 1e5,
        )?;
        check("preview.horizon", p.horizon, "[0, 2] s", |v| {
            (0.0..=2.0).contains(&v)
        })?;
        check("scanner.range", p.scanner_range, "(0, 50] m", |v| {
            v > 0.0 && v <= crate::model::chassis::MAX_SCANNER_RANGE
        })?;
        check("preview.rateShare", p.rate_share, "(0, 1]", |v| {
            v > 0.0 && v <= 1.0
        })?;
        Ok(())
    }

    /// The stroke of the lifting cylinder L1.
    pub fn lift_stroke(&self) -> Stroke {
        self.leg_geometry.lift_stroke
    }

    /// The stroke of the dropping cylinder L2.
    pub fn drop_stroke(&self) -> Stroke {
        self.leg_geometry.drop_stroke
    }

    /// The filter's natural angular frequency (rad/s).
    pub fn filter_omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.filter_frequency
    }
}
