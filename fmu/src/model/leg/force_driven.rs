//! Force mode: the §4.4 dynamics integrated forward in time from applied cylinder forces, with
//! hard stroke stops.
//!
//! State: cylinder lengths and rates (L, L̇). In these coordinates a stroke stop fixes one
//! coordinate, so a blocked cylinder is exact: L̇_i = L̈_i = 0 and its force becomes whatever the
//! dynamics needs ([`super::CylinderDrive::Acceleration`]). Which cylinders are blocked is decided at
//! the start of each sub-step as a two-cylinder complementarity problem, solved by enumeration
//! (M_L is positive definite, so exactly one choice is consistent): a cylinder on its stop stays
//! blocked while the stop has to push back on it, and is released as soon as the applied loads
//! would move it away from the stop. The integrator is the classical 4-stage Runge–Kutta method
//! with that set frozen over the sub-step (fourth order; energy drift of free motion ~1e-12
//! relative per second at 1 ms, see the tests). When a free cylinder runs into its stop during a
//! sub-step, the step is cut at the (linearly interpolated) arrival time, the cylinder is put on
//! the stop with a perfectly plastic impact (the impulse acts along that cylinder only: its rate
//! becomes 0, the other cylinder's rate changes through the inertia coupling), and the rest of
//! the sub-step continues with the new blocked set.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::angle_response::AngleSpace;
use super::dynamics::{CylinderResponse, LegInertia, LengthSpaceDynamics};
use super::geometry::{LegGeometry, Stroke};
use super::precomputed::LegKinematics;
use crate::model::scalar::Real;

/// Cylinder lengths and their rates (lift, drop), in m and m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
///
/// `T` is `f64`, or a dual number for exact partial derivatives ([`crate::model::scalar`]):
/// the ODE of force mode ([`force_driven_derivative`]) and the stop response are generic.
pub struct LegMotion<T: Real = f64> {
    pub lengths: Vector2<T>,
    pub rates: Vector2<T>,
}

/// Everything that pushes the leg, held constant over a sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LegLoads<T: Real = f64> {
    /// Forces the cylinders apply (lift, drop), N, push > 0.
    pub cylinder_forces: Vector2<T>,
    /// Ground force on the wheel at F, leg frame (N).
    pub wheel_force: Vector2<T>,
    /// Gravity in the leg frame (m/s²); (0, +g) for an upright leg (+Y down).
    pub gravity: Vector2<T>,
}

/// Which end of its stroke a cylinder sits on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StrokeEnd {
    Min,
    Max,
}

impl StrokeEnd {
    /// The length of this end of `stroke`.
    pub fn length(self, stroke: &Stroke) -> f64 {
        match self {
            StrokeEnd::Min => stroke.min,
            StrokeEnd::Max => stroke.max,
        }
    }

    /// +1 for Max (outward = lengthening), −1 for Min.
    fn outward(self) -> f64 {
        match self {
            StrokeEnd::Min => -1.0,
            StrokeEnd::Max => 1.0,
        }
    }

    /// Names for messages: "minimum" / "maximum".
    pub fn name(self) -> &'static str {
        match self {
            StrokeEnd::Min => "minimum",
            StrokeEnd::Max => "maximum",
        }
    }
}

/// Which cylinders are blocked by a stop (lift, drop).
pub type Stops = [Option<StrokeEnd>; 2];

/// A cylinder counts as being on its stop within this distance (m).
const STOP_TOLERANCE: f64 = 1e-12;

/// A sub-step is cut at most this many times at stop arrivals (both cylinders arriving, plus
/// margin); the last segment settles whatever is left.
const MAX_SEGMENTS: usize = 4;

/// Component `index` (0 = lift, 1 = drop) of a pair.
fn part<T: Real>(pair: &Vector2<T>, index: usize) -> T {
    if index == 0 {
        pair.x
    } else {
        pair.y
    }
}

fn part_mut<T: Real>(pair: &mut Vector2<T>, index: usize) -> &mut T {
    if index == 0 {
        &mut pair.x
    } else {
        &mut pair.y
    }
}

fn stroke_of(geometry: &LegGeometry, index: usize) -> Stroke {
    if index == 0 {
        geometry.lift_stroke
    } else {
        geometry.drop_stroke
    }
}

/// The stop a cylinder is on and not moving away from, if any.
fn touching<T: Real>(stroke: &Stroke, length: T, rate: T) -> Option<StrokeEnd> {
    if length <= stroke.min + STOP_TOLERANCE && rate <= 0.0 {
        Some(StrokeEnd::Min)
    } else if length >= stroke.max - STOP_TOLERANCE && rate >= 0.0 {
        Some(StrokeEnd::Max)
    } else {
        None
    }
}

/// The dynamics at `motion`, the pose's points from the mechanism's precomputed constants (no
/// transcendental call, against the 10 of `LegGeometry::pose`; equal up to rounding).
fn dynamics_at<T: Real>(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    motion: &LegMotion<T>,
    loads: &LegLoads<T>,
) -> LengthSpaceDynamics<T> {
    let pose = kinematics.points(motion.lengths.x, motion.lengths.y);
    LengthSpaceDynamics::at_points(
        kinematics.geometry(),
        inertia,
        &pose,
        motion.lengths,
        motion.rates,
        loads.wheel_force,
        loads.gravity,
    )
}

/// Whether every acceleration and force of `response` is finite (not so where the mechanism is
/// singular).
fn is_finite<T: Real>(response: &CylinderResponse<T>) -> bool {
    response
        .accelerations
        .iter()
        .chain(response.forces.iter())
        .all(|v| v.is_all_finite())
}

/// Whether the response to blocking `blocked` is consistent for cylinder `index` on `candidate`:
/// a stop can only push its cylinder back into the stroke, and a free cylinder on its stop must
/// not accelerate out of the stroke.
fn consistent<T: Real>(
    response: &CylinderResponse<T>,
    loads: &LegLoads<T>,
    index: usize,
    candidate: Option<StrokeEnd>,
    blocked: Option<StrokeEnd>,
) -> bool {
    match (candidate, blocked) {
        (Some(end), Some(_)) => {
            let reaction = part(&response.forces, index) - part(&loads.cylinder_forces, index);
            reaction * end.outward() <= 0.0
        }
        (Some(end), None) => part(&response.accelerations, index) * end.outward() <= 0.0,
        _ => true,
    }
}

/// The consistent blocked set at `motion` and the resulting accelerations and total cylinder
/// forces (applied force + stop reaction). `None` if the dynamics is singular or not finite.
/// Generic over the scalar: with a dual number, the derivative of the response for the blocked
/// set chosen at the value (a set that is the same on both sides of the state away from the
/// switching surfaces).
pub fn stop_response<T: Real>(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    motion: &LegMotion<T>,
    loads: &LegLoads<T>,
) -> Option<(CylinderResponse<T>, Stops)> {
    stop_response_with(&LegKinematics::new(geometry), inertia, motion, loads)
}

/// [`stop_response`] with the mechanism's constants at hand.
fn stop_response_with<T: Real>(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    motion: &LegMotion<T>,
    loads: &LegLoads<T>,
) -> Option<(CylinderResponse<T>, Stops)> {
    let geometry = kinematics.geometry();
    let dynamics = AngleSpace::at(kinematics, inertia, motion, loads);
    let candidates: Stops = [
        touching(&geometry.lift_stroke, motion.lengths.x, motion.rates.x),
        touching(&geometry.drop_stroke, motion.lengths.y, motion.rates.y),
    ];
    let [lift_candidate, drop_candidate] = candidates;
    let mut last = None;
    // Every subset of the candidates, fewest blocked first.
    for blocked in [
        [None, None],
        [lift_candidate, None],
        [None, drop_candidate],
        candidates,
    ] {
        let response = dynamics.respond(loads.cylinder_forces, &blocked);
        if !is_finite(&response) {
            return None;
        }
        let [lift_blocked, drop_blocked] = blocked;
        if consistent(&response, loads, 0, lift_candidate, lift_blocked)
            && consistent(&response, loads, 1, drop_candidate, drop_blocked)
        {
            return Some((response, blocked));
        }
        last = Some((response, blocked));
    }
    // Not reached for a positive-definite M_L (the problem is then uniquely solvable).
    last
}

/// Derivative of (L, L̇) with the blocked cylinders frozen.
fn derivative<T: Real>(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    motion: &LegMotion<T>,
    loads: &LegLoads<T>,
    blocked: &Stops,
) -> Option<LegMotion<T>> {
    let response =
        AngleSpace::at(kinematics, inertia, motion, loads).respond(loads.cylinder_forces, blocked);
    slope_from(motion, &response, blocked)
}

/// (L̇, L̈) from the response to the drives of `blocked`, the blocked cylinders frozen.
fn slope_from<T: Real>(
    motion: &LegMotion<T>,
    response: &CylinderResponse<T>,
    blocked: &Stops,
) -> Option<LegMotion<T>> {
    let mut slope = LegMotion {
        lengths: motion.rates,
        rates: response.accelerations,
    };
    for (index, stop) in blocked.iter().enumerate() {
        if stop.is_some() {
            *part_mut(&mut slope.lengths, index) = T::from(0.0);
            *part_mut(&mut slope.rates, index) = T::from(0.0);
        }
    }
    let finite = slope
        .lengths
        .iter()
        .chain(slope.rates.iter())
        .all(|v| v.is_all_finite());
    finite.then_some(slope)
}

/// One RK4 step from `start`, whose slope `k1` is known (the blocked set's response there).
fn runge_kutta_4(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    start: &LegMotion,
    k1: LegMotion,
    loads: &LegLoads,
    blocked: &Stops,
    dt: f64,
) -> Option<LegMotion> {
    let stage = |motion: &LegMotion| derivative(kinematics, inertia, motion, loads, blocked);
    let offset = |slope: &LegMotion, h: f64| LegMotion {
        lengths: start.lengths + slope.lengths * h,
        rates: start.rates + slope.rates * h,
    };
    let k2 = stage(&offset(&k1, 0.5 * dt))?;
    let k3 = stage(&offset(&k2, 0.5 * dt))?;
    let k4 = stage(&offset(&k3, dt))?;
    let sixth = dt / 6.0;
    Some(LegMotion {
        lengths: start.lengths
            + (k1.lengths + 2.0 * k2.lengths + 2.0 * k3.lengths + k4.lengths) * sixth,
        rates: start.rates + (k1.rates + 2.0 * k2.rates + 2.0 * k3.rates + k4.rates) * sixth,
    })
}

/// The stroke end that `length` lies beyond, if any.
fn overshoot(stroke: &Stroke, length: f64) -> Option<StrokeEnd> {
    if length > stroke.max {
        Some(StrokeEnd::Max)
    } else if length < stroke.min {
        Some(StrokeEnd::Min)
    } else {
        None
    }
}

/// The earliest stop crossing from `start` to `end`: (cylinder, stroke end, fraction of the
/// sub-step at which it arrives, by linear interpolation of the length).
fn first_crossing(
    geometry: &LegGeometry,
    start: &LegMotion,
    end: &LegMotion,
) -> Option<(usize, StrokeEnd, f64)> {
    let mut first: Option<(usize, StrokeEnd, f64)> = None;
    for index in 0..2 {
        let stroke = stroke_of(geometry, index);
        let (from, to) = (part(&start.lengths, index), part(&end.lengths, index));
        let Some(side) = overshoot(&stroke, to) else {
            continue;
        };
        let fraction = if to != from {
            ((side.length(&stroke) - from) / (to - from)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let earlier = match first {
            Some((_, _, earliest)) => fraction < earliest,
            None => true,
        };
        if earlier {
            first = Some((index, side, fraction));
        }
    }
    first
}

/// Put cylinder `index` on its stop `side` with a perfectly plastic impact: the impulse acts on
/// that cylinder only, so a free other cylinder keeps its share of the momentum through M_L.
fn impact(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    motion: &mut LegMotion,
    loads: &LegLoads,
    other_blocked: bool,
    index: usize,
    side: StrokeEnd,
) {
    *part_mut(&mut motion.lengths, index) = side.length(&stroke_of(kinematics.geometry(), index));
    let mass = dynamics_at(kinematics, inertia, motion, loads).mass_matrix;
    let other = 1 - index;
    let jump = -part(&motion.rates, index);
    let (coupling, own) = if index == 0 {
        (mass.m21, mass.m22)
    } else {
        (mass.m12, mass.m11)
    };
    *part_mut(&mut motion.rates, index) = 0.0;
    let other_rate = part_mut(&mut motion.rates, other);
    if other_blocked || own <= 0.0 {
        *other_rate = 0.0;
    } else {
        // Row `other` of M_L·ΔL̇ = impulse along `index` only.
        *other_rate -= coupling * jump / own;
    }
}

/// The result of one force-mode sub-step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceStep {
    /// The state at the end of the sub-step.
    pub motion: LegMotion,
    /// The cylinders that sit on a stop at the end of the sub-step (arrived or held).
    pub stops: Stops,
}

fn not_finite(motion: &LegMotion) -> String {
    format!(
        "the leg dynamics stopped being finite at lengths ({}, {}) m, rates ({}, {}) m/s",
        motion.lengths.x, motion.lengths.y, motion.rates.x, motion.rates.y
    )
}

/// Advance the force-driven leg by `dt` (s) under constant `loads`. `Err` (with the reason) when
/// the leg has no inertia or the state would stop being finite.
pub fn advance_force_driven(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    motion: &LegMotion,
    loads: &LegLoads,
    dt: f64,
) -> Result<ForceStep, String> {
    advance_force_driven_with(&LegKinematics::new(geometry), inertia, motion, loads, dt)
}

/// [`advance_force_driven`] with the mechanism's constants at hand (a caller that steps one
/// mechanism many times makes them once).
pub fn advance_force_driven_with(
    kinematics: &LegKinematics,
    inertia: &LegInertia,
    motion: &LegMotion,
    loads: &LegLoads,
    dt: f64,
) -> Result<ForceStep, String> {
    if !inertia.has_inertia() {
        return Err(
            "force mode needs both inertias > 0 (leg about C, rotary structure about D)".to_owned(),
        );
    }
    let geometry = kinematics.geometry();
    let mut state = *motion;
    let mut remaining = dt;
    let mut stops: Stops = [None, None];
    for segment in 0..MAX_SEGMENTS {
        let (response, blocked) = stop_response_with(kinematics, inertia, &state, loads)
            .ok_or_else(|| not_finite(&state))?;
        for (stop, block) in stops.iter_mut().zip(blocked) {
            *stop = stop.or(block);
        }
        // The blocked set's response at the start is the first stage (the same evaluation).
        let k1 = slope_from(&state, &response, &blocked).ok_or_else(|| not_finite(&state))?;
        let end = runge_kutta_4(kinematics, inertia, &state, k1, loads, &blocked, remaining)
            .ok_or_else(|| not_finite(&state))?;
        let Some((index, side, fraction)) = first_crossing(geometry, &state, &end) else {
            state = end;
            break;
        };
        let last = segment + 1 == MAX_SEGMENTS;
        let h = if last {
            remaining
        } else {
            remaining * fraction
        };
        state = if h == remaining {
            end
        } else {
            runge_kutta_4(kinematics, inertia, &state, k1, loads, &blocked, h)
                .ok_or_else(|| not_finite(&state))?
        };
        remaining -= h;
        let other_blocked = blocked.get(1 - index).copied().flatten().is_some();
        impact(
            kinematics,
            inertia,
            &mut state,
            loads,
            other_blocked,
            index,
            side,
        );
        if let Some(stop) = stops.get_mut(index) {
            *stop = Some(side);
        }
        if last {
            // Out of cuts: put the other cylinder on its stop too if it overshot.
            let other = 1 - index;
            let stroke = stroke_of(geometry, other);
            if let Some(other_side) = overshoot(&stroke, part(&state.lengths, other)) {
                impact(
                    kinematics, inertia, &mut state, loads, true, other, other_side,
                );
                if let Some(stop) = stops.get_mut(other) {
                    *stop = Some(other_side);
                }
            }
        }
        if remaining <= 0.0 {
            break;
        }
    }
    // A cylinder that ended the sub-step off its stop is no longer held.
    for (index, stop) in stops.iter_mut().enumerate() {
        let stroke = stroke_of(geometry, index);
        let length = part(&state.lengths, index);
        if stop.is_some_and(|side| (length - side.length(&stroke)).abs() > STOP_TOLERANCE) {
            *stop = None;
        }
    }
    let finite = state
        .lengths
        .iter()
        .chain(state.rates.iter())
        .all(|v| v.is_finite());
    if !finite {
        return Err(not_finite(&state));
    }
    Ok(ForceStep {
        motion: state,
        stops,
    })
}

/// The ODE of force mode, for an importer's integrator (FMI Model Exchange): the derivative of
/// (L, L̇) with the cylinders of `blocked` held, the same function the sub-steps above
/// integrate (one ODE, two interfaces). `None` when the dynamics is singular or not finite.
/// Generic over the scalar: with a dual number, its exact directional derivative.
pub fn force_driven_derivative<T: Real>(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    motion: &LegMotion<T>,
    loads: &LegLoads<T>,
    blocked: &Stops,
) -> Option<LegMotion<T>> {
    derivative(
        &LegKinematics::new(geometry),
        inertia,
        motion,
        loads,
        blocked,
    )
}

/// How hard each blocked stop pushes its cylinder back into the stroke (N, ≥ 0 while the block
/// is consistent, MODEL.md §7.2); `None` for a free cylinder, and for both when the dynamics is
/// singular. Crosses zero where a block must be released: an event indicator.
pub fn stop_pushes(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    motion: &LegMotion,
    loads: &LegLoads,
    blocked: &Stops,
) -> Option<[Option<f64>; 2]> {
    let kinematics = LegKinematics::new(geometry);
    let response =
        AngleSpace::at(&kinematics, inertia, motion, loads).respond(loads.cylinder_forces, blocked);
    if !is_finite(&response) {
        return None;
    }
    let push = |index: usize| {
        let side = blocked.get(index).copied().flatten()?;
        let reaction = part(&response.forces, index) - part(&loads.cylinder_forces, index);
        Some(-reaction * side.outward())
    };
    Some([push(0), push(1)])
}

/// The discrete update of force mode at an event (FMI Model Exchange, Event Mode): every
/// cylinder at or beyond a stroke end is put on it with the plastic impact of the sub-steps
/// ([`impact`]), then the blocked set is the consistent one of [`stop_response`], as at the
/// start of every sub-step. Returns the new state, the blocked set and the cylinders that
/// arrived (were moving into their stop). Idempotent: a second update at its result changes
/// nothing, so the event iteration ends after one round.
pub fn settle_on_stops(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    motion: &LegMotion,
    loads: &LegLoads,
) -> Option<(LegMotion, Stops, [bool; 2])> {
    let kinematics = LegKinematics::new(geometry);
    let mut state = *motion;
    let mut arrived = [false; 2];
    let mut on_stop: Stops = [None, None];
    for index in 0..2 {
        let stroke = stroke_of(geometry, index);
        let length = part(&state.lengths, index);
        let side = if length >= stroke.max {
            Some(StrokeEnd::Max)
        } else if length <= stroke.min {
            Some(StrokeEnd::Min)
        } else {
            None
        };
        let Some(side) = side else {
            continue;
        };
        let moving_in = part(&state.rates, index) * side.outward() > 0.0;
        let other_on_stop = on_stop.get(1 - index).copied().flatten().is_some();
        impact(
            &kinematics,
            inertia,
            &mut state,
            loads,
            other_on_stop,
            index,
            side,
        );
        if let Some(slot) = on_stop.get_mut(index) {
            *slot = Some(side);
        }
        if let Some(flag) = arrived.get_mut(index) {
            *flag = moving_in;
        }
    }
    let (_, blocked) = stop_response_with(&kinematics, inertia, &state, loads)?;
    Some((state, blocked, arrived))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::leg::dynamics::{cylinder_forces, kinetic_energy, potential_energy};

    fn energy(
        geometry: &LegGeometry,
        inertia: &LegInertia,
        motion: &LegMotion,
        gravity: Vector2<f64>,
    ) -> f64 {
        let pose = geometry.pose(motion.lengths.x, motion.lengths.y);
        kinetic_energy(geometry, inertia, &pose, motion.lengths, motion.rates)
            + potential_energy(inertia, &pose, gravity)
    }

    /// Runs `steps` sub-steps and returns the final state, the largest energy deviation and the
    /// largest kinetic energy seen; fails if a stop is touched.
    fn free_run(
        geometry: &LegGeometry,
        inertia: &LegInertia,
        start: LegMotion,
        gravity: Vector2<f64>,
        dt: f64,
        steps: usize,
    ) -> (LegMotion, f64, f64) {
        let loads = LegLoads {
            gravity,
            ..LegLoads::default()
        };
        let initial = energy(geometry, inertia, &start, gravity);
        let mut motion = start;
        let (mut drift, mut kinetic_max) = (0.0f64, 0.0f64);
        for _ in 0..steps {
            let step = advance_force_driven(geometry, inertia, &motion, &loads, dt);
            let step = step.unwrap_or_else(|e| panic!("the sub-step failed: {e}"));
            assert_eq!(
                step.stops,
                [None, None],
                "the free run touched a stop at {:?}",
                motion
            );
            motion = step.motion;
            drift = drift.max((energy(geometry, inertia, &motion, gravity) - initial).abs());
            let pose = geometry.pose(motion.lengths.x, motion.lengths.y);
            kinetic_max = kinetic_max.max(kinetic_energy(
                geometry,
                inertia,
                &pose,
                motion.lengths,
                motion.rates,
            ));
        }
        (motion, drift, kinetic_max)
    }

    #[test]
    fn free_swing_conserves_energy() {
        // Gravity tilted so that the leg swings about an equilibrium inside the stroke box; the
        // rotary structure (no mass, so no gravity torque) turns at a constant rate meanwhile, so
        // both cylinders move and the coupled length-space dynamics is exercised.
        let geometry = LegGeometry::default();
        let inertia = LegInertia {
            rotary_mass: 0.0,
            ..LegInertia::default()
        };
        let lengths = Vector2::new(0.2, 0.4);
        let phi0 = geometry.pose(lengths.x, lengths.y).phi;
        let equilibrium = phi0 + 0.05;
        let gravity = 9.81 * Vector2::new(equilibrium.cos(), equilibrium.sin());
        let start = LegMotion {
            lengths,
            rates: Vector2::new(0.004, 0.0),
        };
        let (end, drift, kinetic_max) = free_run(&geometry, &inertia, start, gravity, 1e-3, 2000);
        // Pendulum: J_C·φ̈ = −m·g·R·sin(φ − φ_eq); amplitude 0.05 rad, T ≈ 1.7 s.
        assert!(kinetic_max > 0.3, "the leg must swing: {kinetic_max} J");
        assert!(
            drift < 1e-9 * kinetic_max,
            "energy drift {drift:e} J of {kinetic_max} J"
        );
        assert!(end.lengths.x > 0.2, "the rotary structure keeps turning");
    }

    #[test]
    fn upright_fall_conserves_energy_until_a_stop() {
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let gravity = Vector2::new(0.0, 9.81);
        let start = LegMotion {
            lengths: Vector2::new(0.2, 0.4),
            rates: Vector2::zeros(),
        };
        let (end, drift, kinetic_max) = free_run(&geometry, &inertia, start, gravity, 1e-3, 60);
        assert!(
            kinetic_max > 1.0 && end.lengths.y > 0.4,
            "the leg falls: {kinetic_max} J"
        );
        assert!(
            drift < 1e-9 * kinetic_max,
            "energy drift {drift:e} J of {kinetic_max} J"
        );
    }

    #[test]
    fn runge_kutta_converges_at_fourth_order() {
        // Loads near the holding forces, so that no stop is reached during the run.
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let gravity = Vector2::new(0.0, 9.81);
        let wheel_force = Vector2::new(50.0, -1000.0);
        let start = LegMotion {
            lengths: Vector2::new(0.2, 0.4),
            rates: Vector2::new(0.01, -0.02),
        };
        let pose = geometry.pose(0.2, 0.4);
        let (f1, f2) = cylinder_forces(
            &geometry,
            &inertia,
            &pose,
            start.lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            wheel_force,
            gravity,
        );
        let loads = LegLoads {
            cylinder_forces: Vector2::new(f1 + 5.0, f2 - 10.0),
            wheel_force,
            gravity,
        };
        let run = |dt: f64, steps: usize| {
            let mut motion = start;
            for _ in 0..steps {
                motion = advance_force_driven(&geometry, &inertia, &motion, &loads, dt)
                    .map(|s| s.motion)
                    .unwrap_or_else(|e| panic!("the sub-step failed: {e}"));
            }
            motion.lengths
        };
        let coarse = run(8e-3, 25);
        let fine = run(4e-3, 50);
        let finest = run(2e-3, 100);
        assert!(geometry.lift_stroke.contains(finest.x) && finest.x < geometry.lift_stroke.max);
        let ratio = (coarse - fine).norm() / (fine - finest).norm();
        assert!(
            ratio > 12.0 && ratio < 20.0,
            "error ratio {ratio} (16 for 4th order)"
        );
    }

    #[test]
    fn a_pushed_cylinder_is_held_at_its_stop() {
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let gravity = Vector2::new(0.0, 9.81);
        // Hold the leg's weight on the drop cylinder; push the lift cylinder hard outward.
        let lengths = Vector2::new(0.245, 0.4);
        let pose = geometry.pose(lengths.x, lengths.y);
        let (_, hold) = cylinder_forces(
            &geometry,
            &inertia,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
            gravity,
        );
        let loads = LegLoads {
            cylinder_forces: Vector2::new(2000.0, hold),
            wheel_force: Vector2::zeros(),
            gravity,
        };
        let mut motion = LegMotion {
            lengths,
            rates: Vector2::zeros(),
        };
        let mut arrived = None;
        for step in 0..400 {
            let result = advance_force_driven(&geometry, &inertia, &motion, &loads, 1e-3);
            let result = result.unwrap_or_else(|e| panic!("the sub-step failed: {e}"));
            if arrived.is_none() && result.stops[0].is_some() {
                arrived = Some(step);
            }
            motion = result.motion;
        }
        assert!(arrived.is_some(), "the lift cylinder must reach its stop");
        assert_eq!(motion.lengths.x, geometry.lift_stroke.max);
        assert_eq!(motion.rates.x, 0.0);
        assert!(geometry.drop_stroke.contains(motion.lengths.y));
        let response = stop_response(&geometry, &inertia, &motion, &loads);
        let (response, stops) = response.unwrap_or_else(|| panic!("no response at the stops"));
        assert_eq!(stops, [Some(StrokeEnd::Max), None]);
        assert!(
            response.forces.x < 2000.0,
            "the stop takes part of the push: {}",
            response.forces.x
        );
        // Reverse the push: the cylinder leaves the stop at once.
        let pull = LegLoads {
            cylinder_forces: Vector2::new(-2000.0, hold),
            ..loads
        };
        let next = advance_force_driven(&geometry, &inertia, &motion, &pull, 1e-3);
        let next = next.unwrap_or_else(|e| panic!("the sub-step failed: {e}"));
        assert_eq!(next.stops[0], None);
        assert!(next.motion.lengths.x < geometry.lift_stroke.max);
    }

    #[test]
    fn both_blocked_forces_equal_inverse_dynamics() {
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let gravity = Vector2::new(0.0, 9.81);
        let wheel_force = Vector2::new(30.0, -1815.0);
        let lengths = Vector2::new(0.25, 0.48);
        let loads = LegLoads {
            cylinder_forces: Vector2::new(1e5, 1e5),
            wheel_force,
            gravity,
        };
        let motion = LegMotion {
            lengths,
            rates: Vector2::zeros(),
        };
        let pose = geometry.pose(lengths.x, lengths.y);
        let (f1, f2) = cylinder_forces(
            &geometry,
            &inertia,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            wheel_force,
            gravity,
        );
        let (response, stops) = stop_response(&geometry, &inertia, &motion, &loads)
            .unwrap_or_else(|| panic!("no response at the stops"));
        assert_eq!(stops, [Some(StrokeEnd::Max), Some(StrokeEnd::Max)]);
        assert!((response.forces - Vector2::new(f1, f2)).norm() < 1e-9 * (f1.abs() + f2.abs()));
        assert_eq!(response.accelerations, Vector2::zeros());
        let step = advance_force_driven(&geometry, &inertia, &motion, &loads, 1e-3);
        assert_eq!(step.map(|s| s.motion), Ok(motion));
    }

    #[test]
    fn an_impact_is_plastic_and_loses_energy() {
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let loads = LegLoads {
            gravity: Vector2::new(0.0, 9.81),
            ..LegLoads::default()
        };
        // Both cylinders moving; the drop cylinder hits its maximum within the sub-step.
        let motion = LegMotion {
            lengths: Vector2::new(0.2, 0.4799),
            rates: Vector2::new(0.02, 0.3),
        };
        let before = energy(&geometry, &inertia, &motion, loads.gravity);
        let step = advance_force_driven(&geometry, &inertia, &motion, &loads, 1e-3);
        let step = step.unwrap_or_else(|e| panic!("the sub-step failed: {e}"));
        assert_eq!(step.stops, [None, Some(StrokeEnd::Max)]);
        assert_eq!(step.motion.lengths.y, geometry.drop_stroke.max);
        assert_eq!(step.motion.rates.y, 0.0);
        assert!(
            step.motion.rates.x != 0.02,
            "the impulse couples into the lift cylinder"
        );
        let after = energy(&geometry, &inertia, &step.motion, loads.gravity);
        assert!(after < before, "{after} ≥ {before}");
    }

    #[test]
    fn massless_force_mode_is_refused() {
        let geometry = LegGeometry::default();
        let motion = LegMotion {
            lengths: Vector2::new(0.2, 0.4),
            rates: Vector2::zeros(),
        };
        let result = advance_force_driven(
            &geometry,
            &LegInertia::MASSLESS,
            &motion,
            &LegLoads::default(),
            1e-3,
        );
        assert!(result.is_err());
    }
}
