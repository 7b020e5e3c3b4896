//! Continuing the integrator's sub-step across communication points (issue 16).
//!
//! When the steps asked of [`Chassis::step`](super::Chassis::step) are short against
//! `solver.maxStep` and nothing the derivative depends on changed since the last step (the
//! inputs, the yaw rate; the parameters are fixed after initialization), the integrator keeps
//! its own sub-steps and runs past the communication point; the point is served from the
//! sub-step's dense output, and the sub-step that straddles it is kept here, so that the next
//! step goes on from its end instead of starting a fresh sub-step. The served state is a plain
//! state: outputs, FMU states and a later change of an input all start from it (a changed input
//! restarts the integration there).
//!
//! The dense output is the cubic Hermite interpolant of the state between the sub-step's ends,
//! from the values and the derivatives there (y₀, f₀, y₁, f₁), which the method has computed
//! anyway (f₁ is the first-same-as-last stage). It is the classical continuous extension of
//! RK4, of order 3 (local error O(h⁴), one order below the step's: Hairer, Nørsett & Wanner I,
//! §II.6); at h = 7.5 ms it changes the §11 peaks by far less than the step-size control does
//! (docs/chassis-model.md, accuracy across communication steps).

use serde::{Deserialize, Serialize};

use super::model::Chassis;
use super::state::{ChassisInputs, Configuration, Packed, StopFlags};
use crate::model::comfort::MeterInput;

/// The accepted sub-step that straddles the served communication point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct Straddle {
    /// The sub-step's start and the derivative there (f₀).
    pub start: Configuration,
    #[serde(with = "super::state::packed_serde")]
    pub start_derivative: Packed,
    /// Its end (where the integrator is) and the derivative there (f₁).
    pub end: Configuration,
    #[serde(with = "super::state::packed_serde")]
    pub end_derivative: Packed,
    /// The stop flags at its end, and the ones among them that are new over the sub-step (they
    /// are reported when a step reaches the end).
    pub end_stops: StopFlags,
    pub new_stops: StopFlags,
    /// The sub-step the step-size control proposes after it.
    pub suggested_step: f64,
    /// What the sub-step was integrated with.
    pub yaw_rate: f64,
    pub inputs: ChassisInputs,
    /// The vibration meter's input at its end: the meter is fed up to each served point along
    /// the line toward it, and to the end when a step passes it.
    pub end_comfort: MeterInput,
    /// The state this sub-step served last: the continuation holds only while the state is it.
    pub served: Configuration,
}

impl Straddle {
    /// Whether a step from `configuration` with `yaw_rate` and `inputs` may go on from here.
    pub fn continues(
        &self,
        configuration: &Configuration,
        yaw_rate: f64,
        inputs: &ChassisInputs,
    ) -> bool {
        self.yaw_rate == yaw_rate && self.inputs == *inputs && self.served == *configuration
    }

    /// Whether the sub-step reaches `time` (within the rounding of the time sums).
    pub fn reaches(&self, time: f64) -> bool {
        time <= self.end.time + 1e-12 * self.end.time.abs().max(1.0)
    }
}

/// The cubic Hermite interpolant between (y₀, f₀) and (y₁, f₁) over a sub-step of length `h`,
/// at the fraction `theta` ∈ [0, 1].
fn hermite(y0: &Packed, f0: &Packed, y1: &Packed, f1: &Packed, h: f64, theta: f64) -> Packed {
    let t2 = theta * theta;
    let t3 = t2 * theta;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = (t3 - 2.0 * t2 + theta) * h;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = (t3 - t2) * h;
    let mut out = [0.0; super::state::PACKED];
    for (o, (((a, da), b), db)) in out.iter_mut().zip(y0.iter().zip(f0).zip(y1).zip(f1)) {
        *o = h00 * a + h10 * da + h01 * b + h11 * db;
    }
    out
}

impl Chassis {
    /// The state inside `straddle` at `time`, with the yaw joint at `joint_yaw` (it moves at a
    /// constant rate, so the caller's linear value is exact): the dense output, the quaternion
    /// renormalized, the cylinders clamped to their strokes (the interpolant may overshoot a
    /// stop the sub-step's ends sit on).
    pub(crate) fn dense_output(
        &self,
        straddle: &Straddle,
        time: f64,
        joint_yaw: f64,
    ) -> Configuration {
        let h = straddle.end.time - straddle.start.time;
        let theta = if h > 0.0 {
            ((time - straddle.start.time) / h).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let y = hermite(
            &straddle.start.pack(),
            &straddle.start_derivative,
            &straddle.end.pack(),
            &straddle.end_derivative,
            h,
            theta,
        );
        let mut configuration = Configuration::from_packed(&y, time, joint_yaw);
        let geometry = &self.parameters.leg_geometry;
        for cylinders in &mut configuration.cylinders {
            cylinders.lift = geometry.lift_stroke.clamp(cylinders.lift);
            cylinders.drop = geometry.drop_stroke.clamp(cylinders.drop);
        }
        configuration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hermite_interpolant_is_exact_for_cubics_and_meets_both_ends() {
        // y(t) = 1 + 2t − t² + 0.5t³ on [0.2, 0.7] in every component (scaled by the index).
        let y = |t: f64| 1.0 + 2.0 * t - t * t + 0.5 * t * t * t;
        let dy = |t: f64| 2.0 - 2.0 * t + 1.5 * t * t;
        let (t0, t1) = (0.2, 0.7);
        let scaled = |f: &dyn Fn(f64) -> f64, t: f64| -> Packed {
            std::array::from_fn(|i| (i as f64 + 1.0) * f(t))
        };
        let (y0, f0, y1, f1) = (
            scaled(&y, t0),
            scaled(&dy, t0),
            scaled(&y, t1),
            scaled(&dy, t1),
        );
        for theta in [0.0, 0.1, 0.37, 0.5, 0.9, 1.0] {
            let t = t0 + theta * (t1 - t0);
            let out = hermite(&y0, &f0, &y1, &f1, t1 - t0, theta);
            for (i, value) in out.iter().enumerate() {
                let exact = (i as f64 + 1.0) * y(t);
                assert!(
                    (value - exact).abs() < 1e-12 * exact.abs().max(1.0),
                    "{i} at {theta}"
                );
            }
        }
        assert_eq!(hermite(&y0, &f0, &y1, &f1, t1 - t0, 0.0), y0);
        assert_eq!(hermite(&y0, &f0, &y1, &f1, t1 - t0, 1.0), y1);
    }
}
