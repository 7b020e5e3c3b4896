//! The FC-3DOF&LW chassis as a 3-D multibody model (MODEL.md §5–9, issue 3), plain Rust, SI.
//!
//! Model/data split in the style of Featherstone, Pinocchio and RBDL:
//! * [`ChassisParameters`]: every parameter, defaults of MODEL.md §9;
//! * [`Chassis`]: the validated model (derived constants), built by [`Chassis::new`];
//! * [`ChassisState`]: generalized coordinates q = (r_J, rear-frame quaternion, joint pitch,
//!   joint roll) plus the prescribed joint yaw, velocities ν = (ω_R, v_J, θ̇_pitch, θ̇_roll), leg
//!   cylinders and clocks;
//! * [`Chassis::equilibrium`] (initial state), [`Chassis::step`] / [`Chassis::advance`] (RK4
//!   sub-steps), [`Chassis::outputs`] ([`ChassisOutputs`]).
//!
//! Bodies: the rear frame is the floating base; the front frame hangs on J through yaw
//! (prescribed, the steering) → pitch → roll (passive). Four kinematic wheel-legs on the rear
//! frame (MODEL.md A7, A20), two wheels on the front frame, six tyres on a flat-ground-plus-one-
//! obstacle terrain. See docs/chassis-model.md for every modelling choice.

mod comfort;
mod continuation;
mod dynamics;
mod equilibrium;
mod force_legs;
mod kinematics;
mod legs;
mod mass;
mod model;
mod ode;
mod outputs;
mod parameters;
mod ports;
mod scanner;
mod state;
mod step;
mod terrain_following_partials;

#[cfg(test)]
mod tests;

pub use equilibrium::Start;
pub use legs::{schedule_velocity, Channel, FIRST_CONTACT_TIME};
pub use model::{Chassis, LegMount, LEG_COUNT, WHEEL_COUNT};
pub use ode::{
    DualLegOutputs, DualOutputs, DualWheelOutputs, MeterFeed, OdeStates, JOINT_INDICATORS,
    ODE_EVENT_INDICATORS, ODE_STATES, ORIENTATION_DRIFT, ORIENTATION_STATE, SCHEDULE_INDICATORS,
    STEERING_TIME_CONSTANT, STROKE_INDICATORS, TYRE_INDICATORS, YAW_STATE,
};
pub use outputs::{ChassisOutputs, FrameOutputs, LegOutputs, WheelOutputs};
pub use parameters::{
    ChassisParameters, CraneMount, CylinderStops, EndStop, FrameParameters, LegClock, LegMode,
    ParameterError, SolverMode, DEFAULT_SEAT, DEFAULT_WHEEL_SPIN_INERTIA, MAX_CRANE_MOUNT_REACH,
    SEAT_REACH,
};
pub use ports::PowerFlows;
pub use scanner::{
    scanner_offset, Scan, ScannerParameters, DEFAULT_SCANNER_RANGE, MAX_SCANNER_NOISE,
    MAX_SCANNER_RANGE, SCANNER_POINTS,
};
pub use state::{ChassisInputs, ChassisState, Configuration, Cylinders, LegCoordinates, StopFlags};
pub use step::{
    fixed_step_evaluation_bound, integrator_description, max_attempts, substep_count, StepReport,
    DEFAULT_TOLERANCE, TOLERANCE_FLOOR,
};

/// Default `solver.maxStep` (s), from the convergence study in docs/chassis-model.md: one
/// step-size-controlled sub-step per 7.5 ms communication step when nothing happens.
pub const DEFAULT_MAX_STEP: f64 = 0.0075;

/// Why the chassis could not be built, initialized or stepped.
#[derive(Debug, Clone, PartialEq)]
pub enum ChassisError {
    /// A parameter is out of range.
    Parameter(ParameterError),
    /// The state left the model's validity at `time` (s); the step was not taken.
    Invalid { time: f64, message: &'static str },
    /// The initial equilibrium could not be found.
    Equilibrium(String),
}

impl ChassisError {
    pub(crate) fn invalid(time: f64, message: &'static str) -> Self {
        Self::Invalid { time, message }
    }
}

impl std::fmt::Display for ChassisError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Parameter(error) => error.fmt(f),
            Self::Invalid { time, message } => write!(f, "at t = {time} s: {message}"),
            Self::Equilibrium(message) => write!(f, "initial equilibrium: {message}"),
        }
    }
}

impl std::error::Error for ChassisError {}

impl From<ParameterError> for ChassisError {
    fn from(error: ParameterError) -> Self {
        Self::Parameter(error)
    }
}
