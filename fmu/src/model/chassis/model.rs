//! The chassis model: constants derived once from validated parameters (the "model" half of the
//! model/data split; the state is the "data").

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::scalar::Real;
use crate::model::spatial::constant3;

use super::mass::MassConstants;
use super::parameters::{ChassisParameters, FrameParameters, ParameterError};
use crate::model::leg::{LegJacobian, LegKinematics, LegPose};
use crate::model::spatial::RigidBodyInertia;
use crate::model::terrain::{Ground, LayerSpec, Terrain};

/// Number of wheel-legs and of wheels.
pub const LEG_COUNT: usize = 4;
pub const WHEEL_COUNT: usize = 6;

/// Where one wheel-leg is mounted on the rear frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegMount {
    /// Leg origin O relative to J, rear-frame coordinates (m).
    pub origin: Vector3<f64>,
    /// +1 when the leg's +X points forward (front pair), −1 when rearward (rear pair).
    pub direction: f64,
}

impl LegMount {
    /// A leg-frame point (X, Y; +Y down) in rear-frame coordinates relative to J.
    pub fn to_frame<T: Real>(&self, leg_point: &nalgebra::Vector2<T>) -> Vector3<T> {
        constant3::<T>(&self.origin) + self.to_frame_vector(leg_point)
    }

    /// A leg-frame vector in rear-frame coordinates.
    pub fn to_frame_vector<T: Real>(&self, leg_vector: &nalgebra::Vector2<T>) -> Vector3<T> {
        Vector3::new(leg_vector.x * self.direction, T::zero(), -leg_vector.y)
    }

    /// A rear-frame vector in leg-frame coordinates (its out-of-plane part is dropped).
    pub fn to_leg_vector<T: Real>(&self, frame_vector: &Vector3<T>) -> nalgebra::Vector2<T> {
        nalgebra::Vector2::new(frame_vector.x * self.direction, -frame_vector.z)
    }
}

/// The validated, derived constants of the chassis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chassis {
    pub(crate) parameters: ChassisParameters,
    pub(crate) rear_inertia: RigidBodyInertia,
    /// The rear frame's own body: `rear_inertia` without the leg bodies at the neutral pose
    /// with force-driven legs (`force_legs`), `rear_inertia` itself in the other leg modes.
    pub(crate) rear_body_inertia: RigidBodyInertia,
    pub(crate) front_inertia: RigidBodyInertia,
    /// Front wheel centres relative to J, front-frame coordinates (left, right).
    pub(crate) front_wheels: [Vector3<f64>; 2],
    /// Leg mounts in leg order (front-left, front-right, rear-left, rear-right).
    pub(crate) legs: [LegMount; LEG_COUNT],
    pub(crate) terrain: Terrain,
    /// The ground the obstacle stands on: the base plane and the extra layers (issue 13).
    pub(crate) ground: Ground,
    /// World x of J at t = 0 (front axle at x = 0).
    pub(crate) initial_joint_x: f64,
    /// Distance s travelled by J when the undeflected front wheel first touches the obstacle.
    pub(crate) first_contact_distance: f64,
    /// World x of each wheel centre in the design pose at t = 0 (wheel order), for the
    /// terrain-following legs.
    pub(crate) design_wheel_x: [f64; WHEEL_COUNT],
    /// The legs' pose and Jacobian at the neutral cylinder lengths (the common case).
    pub(crate) neutral_pose: LegPose,
    pub(crate) neutral_jacobian: LegJacobian,
    /// The leg mechanism's derived constants, for poses away from neutral.
    pub(crate) leg_kinematics: LegKinematics,
    /// The constant parts of the mass matrix.
    pub(crate) mass_constants: MassConstants,
    /// Relative-and-absolute tolerance of the step-size control (see `step`).
    pub(crate) tolerance: f64,
}

fn inertia(frame: &FrameParameters) -> RigidBodyInertia {
    RigidBodyInertia {
        mass: frame.mass,
        com: frame.centre_of_mass,
        inertia_at_com: Matrix3::from_diagonal(&Vector3::new(
            frame.roll_inertia,
            frame.pitch_inertia,
            frame.yaw_inertia,
        )),
    }
}

/// `frame` with a point mass `mass` at `point` (frame coordinates) added: the combined mass,
/// centre and rotational inertia about the new centre (parallel-axis theorem). A zero mass
/// returns `frame` unchanged, bit for bit.
fn with_point_mass(frame: RigidBodyInertia, mass: f64, point: &Vector3<f64>) -> RigidBodyInertia {
    if mass <= 0.0 {
        return frame;
    }
    let total = frame.mass + mass;
    let com = (frame.com * frame.mass + point * mass) / total;
    let shift = |offset: Vector3<f64>| {
        Matrix3::from_diagonal_element(offset.norm_squared()) - offset * offset.transpose()
    };
    RigidBodyInertia {
        mass: total,
        com,
        inertia_at_com: frame.inertia_at_com
            + shift(frame.com - com) * frame.mass
            + shift(point - com) * mass,
    }
}

impl Chassis {
    /// Validates the parameters and derives the constants.
    pub fn new(parameters: &ChassisParameters) -> Result<Self, ParameterError> {
        parameters.validate()?;
        let p = parameters;
        let y = p.half_track;
        let front_wheels = [
            Vector3::new(p.front_axle_x, y, p.front_axle_z),
            Vector3::new(p.front_axle_x, -y, p.front_axle_z),
        ];
        let front = |side: f64| LegMount {
            origin: Vector3::new(p.front_leg_origin_x, side, p.front_leg_origin_z),
            direction: 1.0,
        };
        let rear = |side: f64| LegMount {
            origin: Vector3::new(p.rear_leg_origin_x, side, p.rear_leg_origin_z),
            direction: -1.0,
        };
        let legs = [front(y), front(-y), rear(y), rear(-y)];
        let terrain = Terrain::new(&p.obstacle).with_rule(p.contact_rule);
        let initial_joint_x = -p.front_axle_x;
        // s is measured from t = 0, when the front axle stands at x_J(0) + frontAxle.x.
        let first_contact_distance = p.obstacle.start_x
            - terrain.first_contact_offset(p.tyre.radius)
            - (initial_joint_x + p.front_axle_x);
        let neutral = p
            .leg_geometry
            .pose(p.neutral_lift_length, p.neutral_drop_length);
        let mut design_wheel_x = [initial_joint_x + p.front_axle_x; WHEEL_COUNT];
        for (slot, leg) in design_wheel_x.iter_mut().skip(2).zip(&legs) {
            *slot = initial_joint_x + leg.to_frame(&neutral.wheel).x;
        }
        // The crane's payload is part of the rear frame (its weight and inertia).
        let rear_inertia = with_point_mass(
            inertia(&p.rear_frame),
            p.crane.payload_mass,
            &p.crane.position,
        );
        let front_inertia = inertia(&p.front_frame);
        let rear_body_inertia = super::force_legs::rear_body(p, &rear_inertia, &legs, &neutral)?;
        super::force_legs::check_fixed_step_stops(p, &neutral)?;
        Ok(Self {
            rear_body_inertia,
            parameters: *parameters,
            mass_constants: MassConstants::new(&rear_inertia, &front_inertia),
            rear_inertia,
            front_inertia,
            front_wheels,
            legs,
            terrain,
            ground: Ground::new(p.terrain_plane),
            initial_joint_x,
            first_contact_distance,
            design_wheel_x,
            neutral_pose: neutral,
            neutral_jacobian: p.leg_geometry.jacobian(
                &neutral,
                p.neutral_lift_length,
                p.neutral_drop_length,
            ),
            leg_kinematics: LegKinematics::new(&p.leg_geometry),
            tolerance: super::step::DEFAULT_TOLERANCE,
        })
    }

    /// The same chassis with the step-size control's tolerance `tolerance`, clamped to
    /// [`TOLERANCE_FLOOR`](super::step::TOLERANCE_FLOOR) (a non-finite or non-positive value
    /// keeps the current one).
    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        if tolerance.is_finite() && tolerance > 0.0 {
            self.tolerance = tolerance.max(super::step::TOLERANCE_FLOOR);
        }
        self
    }

    /// The step-size control's tolerance (see `step`).
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    pub fn parameters(&self) -> &ChassisParameters {
        &self.parameters
    }

    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The ground under the obstacle: base plane and extra layers.
    pub fn ground(&self) -> &Ground {
        &self.ground
    }

    /// After deserialization: reads a terrain grid whose saved path is gone from `path`
    /// ([`Ground::relocate_unbuilt_grid`]).
    pub fn relocate_unbuilt_grid(&mut self, path: Option<&std::path::Path>) -> Result<(), String> {
        self.ground.relocate_unbuilt_grid(path)
    }

    /// The same chassis on the base plane plus the terrain layers built from `specs`
    /// (immutable data shared by every copy of the chassis; they replace any layers it had; a
    /// serialized chassis holds their specs and rebuilds them). Fails with the layer's message
    /// (a grid file's name, line and problem).
    pub fn with_layers(mut self, specs: &[LayerSpec]) -> Result<Self, String> {
        self.ground = self.ground.with_layers(specs)?;
        Ok(self)
    }

    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.rear_inertia.mass + self.front_inertia.mass
    }

    /// The distance s at which the distance clock reads 3.8 s (see [`Chassis::new`]).
    pub fn first_contact_distance(&self) -> f64 {
        self.first_contact_distance
    }

    pub fn leg_mounts(&self) -> &[LegMount; LEG_COUNT] {
        &self.legs
    }
}
