//! What the whole-body vibration meter reads at one evaluation (docs/chassis-model.md, "Ride
//! comfort (ISO 2631-1)"): the accelerations of the seat along the front frame's axes and of
//! each frame's barycentre along its own z axis, gravity excluded, the frames' rotation included.

use super::dynamics::Evaluation;
use super::model::Chassis;
use super::outputs::{frame_accelerations, point_acceleration};
use crate::model::comfort::MeterInput;

impl Chassis {
    /// The meter's input at `evaluation`: a = v̇_J + ω×v_J + α×r + ω×(ω×r) of the seat
    /// (`seat.*`, front frame), the front frame's and the rear frame's barycentre, each in its
    /// frame's axes (so that at seat height pitch and roll make fore-aft and lateral vibration).
    pub(crate) fn comfort_input(&self, evaluation: &Evaluation) -> MeterInput {
        let frames = &evaluation.frames;
        let (rear, front) = frame_accelerations(evaluation);
        let seat = point_acceleration(&frames.front_velocity, &front, &self.parameters.seat);
        let front_barycentre =
            point_acceleration(&frames.front_velocity, &front, &self.front_inertia.com);
        let rear_barycentre =
            point_acceleration(&frames.rear_velocity, &rear, &self.rear_inertia.com);
        MeterInput {
            seat: [seat.x, seat.y, seat.z],
            vertical: [front_barycentre.z, rear_barycentre.z],
        }
    }
}
