//! The leg's ODE form (FMI 2.0 Model Exchange): the same equations the Co-Simulation steps
//! integrate, with every switch (a stroke stop engaging or releasing) made in Event Mode.
//!
//! **States** (in this order): the cylinder lengths L1, L2 and their rates L̇1, L̇2. These are
//! the coordinates the Co-Simulation force mode integrates in (`model::leg::force_driven`); they
//! are equivalent to the angles (θ1, φ) of MODEL.md §4.4 on the admissible strokes (θ1 depends
//! on L1 alone, φ on both, with a non-singular Jacobian there), and in them a stroke stop is a
//! bound of one state, so the stop indicators are linear in the states and the blocked
//! cylinder's equation is exact (L̇ = L̈ = 0).
//!
//! * **Force mode**: the derivative is `force_driven_derivative` with the blocked set of the
//!   last event (a discrete state), the function of the RK4 stages of the Co-Simulation step.
//! * **Velocity mode**: L̇_i is the commanded velocity, 0 while a held stop would be pushed
//!   further (the rule of MODEL.md §7.2 the Co-Simulation step applies); the rate states have no
//!   dynamics in this mode and stay 0 (the kinematic leg has no inertia-driven rates).
//!
//! **Event indicators** (two per cylinder, its upper then its lower stroke end): while free,
//! the distance to the stop plus [`HYSTERESIS`] (so a cylinder that rests free exactly on its
//! stop, as after a release, still sees an arrival); while held, in velocity mode the distance
//! minus [`HYSTERESIS`] (−1 nm while held, > 0 once the cylinder has left by 1 nm: never
//! identically 0, which CVODE's root finding reports as a warning and then ignores), in force
//! mode the push of the stop (≥ 0
//! while the stop must push back, MODEL.md §7.2). The event update puts every cylinder at or
//! beyond a stroke end on it (force mode: with the plastic impact of the Co-Simulation step),
//! then chooses the blocked set as the Co-Simulation sub-step does. It is idempotent, so the
//! event iteration ends after one round; a held stop is left only through its indicator, so
//! contact does not chatter.

use nalgebra::Vector2;

use super::{report_arrival, LuffingWheelLeg, DROP, FORCE, LIFT};
use crate::fmi2::ode::{ContinuousState, EventUpdate, OdeModel};
use crate::fmi2::partials::{Seed, Unknown};
use crate::fmi2::{Diagnostics, ModelError};
use crate::model::leg::{
    force_driven_derivative, settle_on_stops, stop_pushes, LegLoads, LegMotion, StrokeEnd,
};
use crate::model::scalar::Real;

/// The free stop indicators' offset (m): an arrival is seen 1 nm past the stop, and the event
/// update puts the cylinder back on it (`valuesOfContinuousStatesChanged`).
pub const HYSTERESIS: f64 = 1e-9;

/// Lengths: a stroke is 0.1 m (MODEL.md Table 1); rates: a stroke per second.
const LENGTH_NOMINAL: f64 = 0.1;
const RATE_NOMINAL: f64 = 0.1;

/// What a rate derivative depends on in force mode: every state and every load.
const DYNAMICS: [&str; 8] = [
    "liftCylinder.length",
    "dropCylinder.length",
    "liftCylinder.rate",
    "dropCylinder.rate",
    "wheel.force.x",
    "wheel.force.y",
    "liftCylinder.appliedForce",
    "dropCylinder.appliedForce",
];

/// The rate of a velocity-driven cylinder held on `stop`: 0 while the command pushes into it
/// (generic over the scalar for the partial derivatives).
pub(super) fn held_rate<T: Real>(stop: Option<StrokeEnd>, velocity: T) -> T {
    match stop {
        Some(StrokeEnd::Max) if velocity > 0.0 => T::from(0.0),
        Some(StrokeEnd::Min) if velocity < 0.0 => T::from(0.0),
        _ => velocity,
    }
}

fn component(pair: &Vector2<f64>, index: usize) -> f64 {
    if index == 0 {
        pair.x
    } else {
        pair.y
    }
}

/// A force-mode state at which the §4.4 dynamics is not finite: fmi2Discard (the importer's
/// integrator tries a shorter step).
pub(super) fn not_finite(motion: &LegMotion) -> ModelError {
    ModelError::Discard(format!(
        "the leg dynamics is not finite at lengths ({}, {}) m, rates ({}, {}) m/s",
        motion.lengths.x, motion.lengths.y, motion.rates.x, motion.rates.y
    ))
}

impl LuffingWheelLeg {
    /// The state derivatives (L̇1, L̇2, L̈1, L̈2) at `motion` under `loads` and the velocity
    /// commands `velocities`, in any scalar: `f64` for fmi2GetDerivatives, dual numbers for the
    /// partial derivatives. Force mode: `force_driven_derivative` with the last event's blocked
    /// set (`None` where it is not finite); velocity mode: the commanded rates, 0 while a held
    /// stop would be pushed further.
    pub(super) fn state_derivatives<T: Real>(
        &self,
        motion: &LegMotion<T>,
        loads: &LegLoads<T>,
        velocities: Vector2<T>,
    ) -> Option<[T; 4]> {
        if self.actuation == FORCE {
            let slope =
                force_driven_derivative(&self.geometry, &self.inertia, motion, loads, &self.stops)?;
            Some([
                slope.lengths.x,
                slope.lengths.y,
                slope.rates.x,
                slope.rates.y,
            ])
        } else {
            let [lift_stop, drop_stop] = self.stops;
            let zero = T::from(0.0);
            Some([
                held_rate(lift_stop, velocities.x),
                held_rate(drop_stop, velocities.y),
                zero,
                zero,
            ])
        }
    }

    fn velocity_command(&self, index: usize) -> f64 {
        if index == 0 {
            self.lift_velocity
        } else {
            self.drop_velocity
        }
    }

    /// Velocity mode's event update: a cylinder at or beyond a stroke end is put on it and held.
    fn settle_velocity(&mut self, time: f64, diagnostics: &mut dyn Diagnostics) -> bool {
        let mut changed = false;
        for index in 0..2 {
            let stroke = self.stroke(index);
            let length = component(&self.motion.lengths, index);
            let side = if length >= stroke.max {
                Some(StrokeEnd::Max)
            } else if length <= stroke.min {
                Some(StrokeEnd::Min)
            } else {
                None
            };
            let previous = self.stops.get(index).copied().flatten();
            if let Some(side) = side {
                let held = side.length(&stroke);
                if held.to_bits() != length.to_bits() {
                    changed = true;
                }
                if index == 0 {
                    self.motion.lengths.x = held;
                } else {
                    self.motion.lengths.y = held;
                }
                let pushing = held_rate(Some(side), self.velocity_command(index)) == 0.0
                    && self.velocity_command(index) != 0.0;
                if previous != Some(side) && pushing {
                    let name = if index == 0 { LIFT } else { DROP };
                    report_arrival(diagnostics, name, side, &stroke, time);
                }
            }
            if let Some(slot) = self.stops.get_mut(index) {
                *slot = side;
            }
        }
        changed
    }

    /// Force mode's event update (see `settle_on_stops`).
    fn settle_force(
        &mut self,
        time: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<bool, ModelError> {
        let settled = settle_on_stops(&self.geometry, &self.inertia, &self.motion, &self.loads());
        let Some((motion, blocked, arrived)) = settled else {
            return Err(ModelError::Invalid(format!(
                "the leg dynamics is not finite at lengths ({}, {}) m, rates ({}, {}) m/s",
                self.motion.lengths.x,
                self.motion.lengths.y,
                self.motion.rates.x,
                self.motion.rates.y
            )));
        };
        for (index, (side, arrived)) in blocked.iter().zip(arrived).enumerate() {
            if let Some(side) = side.filter(|_| arrived) {
                let name = if index == 0 { LIFT } else { DROP };
                report_arrival(diagnostics, name, side, &self.stroke(index), time);
            }
        }
        let changed = motion != self.motion;
        self.motion = motion;
        self.stops = blocked;
        Ok(changed)
    }
}

impl OdeModel for LuffingWheelLeg {
    const STATES: &'static [ContinuousState] = &[
        ContinuousState {
            name: "liftCylinder.length",
            derivative_description: "Rate of the lifting cylinder's length (force mode: liftCylinder.rate; velocity mode: liftCylinder.velocity, 0 while a stop holds it)",
            derivative_unit: "m/s",
            nominal: LENGTH_NOMINAL,
            dependencies: &["liftCylinder.rate", "liftCylinder.velocity"],
        },
        ContinuousState {
            name: "dropCylinder.length",
            derivative_description: "Rate of the dropping cylinder's length (force mode: dropCylinder.rate; velocity mode: dropCylinder.velocity, 0 while a stop holds it)",
            derivative_unit: "m/s",
            nominal: LENGTH_NOMINAL,
            dependencies: &["dropCylinder.rate", "dropCylinder.velocity"],
        },
        ContinuousState {
            name: "liftCylinder.rate",
            derivative_description: "Acceleration of the lifting cylinder from the §4.4 dynamics (force mode; 0 in velocity mode and while a stop holds it)",
            derivative_unit: "m/s2",
            nominal: RATE_NOMINAL,
            dependencies: &DYNAMICS,
        },
        ContinuousState {
            name: "dropCylinder.rate",
            derivative_description: "Acceleration of the dropping cylinder from the §4.4 dynamics (force mode; 0 in velocity mode and while a stop holds it)",
            derivative_unit: "m/s2",
            nominal: RATE_NOMINAL,
            dependencies: &DYNAMICS,
        },
    ];
    const EVENT_INDICATORS: usize = 4;

    fn continuous_states(&self, x: &mut [f64]) {
        let values = [
            self.motion.lengths.x,
            self.motion.lengths.y,
            self.motion.rates.x,
            self.motion.rates.y,
        ];
        for (slot, value) in x.iter_mut().zip(values) {
            *slot = value;
        }
    }

    fn set_continuous_states(&mut self, x: &[f64]) {
        if let [lift, drop, lift_rate, drop_rate] = *x {
            self.motion = LegMotion {
                lengths: Vector2::new(lift, drop),
                rates: Vector2::new(lift_rate, drop_rate),
            };
            self.outputs = std::cell::OnceCell::new();
        }
    }

    fn derivatives(&self, dx: &mut [f64]) -> Result<(), ModelError> {
        let velocities = Vector2::new(self.lift_velocity, self.drop_velocity);
        let values = self
            .state_derivatives(&self.motion, &self.loads(), velocities)
            .ok_or_else(|| not_finite(&self.motion))?;
        for (slot, value) in dx.iter_mut().zip(values) {
            *slot = value;
        }
        Ok(())
    }

    fn event_indicators(&self, z: &mut [f64]) -> Result<(), ModelError> {
        let pushes = if self.actuation == FORCE {
            stop_pushes(
                &self.geometry,
                &self.inertia,
                &self.motion,
                &self.loads(),
                &self.stops,
            )
            .ok_or_else(|| {
                ModelError::Discard("the leg dynamics is singular at this state".to_owned())
            })?
        } else {
            [None, None]
        };
        let mut values = [0.0; 4];
        for (index, pair) in values.chunks_exact_mut(2).enumerate() {
            let stroke = self.stroke(index);
            let length = component(&self.motion.lengths, index);
            let stop = self.stops.get(index).copied().flatten();
            let push = pushes.get(index).copied().flatten();
            let to_max = stroke.max - length;
            let to_min = length - stroke.min;
            let (upper, lower) = match (stop, push) {
                (Some(StrokeEnd::Max), Some(push)) => (push, to_min),
                (Some(StrokeEnd::Min), Some(push)) => (to_max, push),
                (Some(StrokeEnd::Max), None) => (to_max - HYSTERESIS, to_min),
                (Some(StrokeEnd::Min), None) => (to_max, to_min - HYSTERESIS),
                (None, _) => (to_max + HYSTERESIS, to_min + HYSTERESIS),
            };
            if let [first, second] = pair {
                *first = upper;
                *second = lower;
            }
        }
        for (slot, value) in z.iter_mut().zip(values) {
            *slot = value;
        }
        Ok(())
    }

    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = true;

    fn directional_derivative(
        &self,
        seed: &Seed,
        unknowns: &[Unknown],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        self.exact_directional_derivative(seed, unknowns, out)
    }

    fn event_update(
        &mut self,
        time: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<EventUpdate, ModelError> {
        let stops_before = self.stops;
        let clamped = if self.actuation == FORCE {
            self.settle_force(time, diagnostics)?
        } else {
            self.settle_velocity(time, diagnostics)
        };
        self.outputs = std::cell::OnceCell::new();
        // A cylinder held or released switches the right-hand side even where no state moved:
        // reported as changed, so that an importer restarts its integrator there instead of
        // carrying a multistep history across the switch (fmusim restarts CVODE only on this
        // flag; the chassis does the same). A round that changes nothing reports false, so the
        // event iteration ends.
        let switched = stops_before != self.stops;
        Ok(EventUpdate {
            values_of_continuous_states_changed: clamped || switched,
            new_discrete_states_needed: false,
            next_event_time: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::fresh_model;
    use crate::fmi2::{Access, FmuModel, Severity};

    type M = LuffingWheelLeg;

    #[derive(Default)]
    struct Notices(Vec<String>);

    impl Diagnostics for Notices {
        fn report(&mut self, severity: Severity, message: &str) {
            assert_eq!(severity, Severity::Notice, "{message}");
            self.0.push(message.to_owned());
        }
    }

    fn set(model: &mut M, name: &str, value: f64) {
        if let Some(Access::Real(_, Some(setter))) = M::variables().by_name(name).map(|v| &v.access)
        {
            setter(model, value);
        } else {
            panic!("{name} is not a settable Real");
        }
    }

    fn initialized(configure: impl FnOnce(&mut M)) -> M {
        let mut model: M = fresh_model();
        configure(&mut model);
        assert_eq!(model.initialize(&mut Notices::default()), Ok(()));
        model
    }

    fn get(model: &M, name: &str) -> f64 {
        match M::variables().by_name(name).map(|v| &v.access) {
            Some(Access::Real(getter, _)) => getter(model),
            _ => f64::NAN,
        }
    }

    /// Force mode at (`lift`, 0.4) m under a wheel load, with the cylinder forces that hold the
    /// leg at rest (velocity mode's inverse dynamics) and `extra` N more on each cylinder.
    fn force_mode(lift: f64, extra: [f64; 2]) -> M {
        let configure = |m: &mut M| {
            set(m, "liftCylinder.length0", lift);
            set(m, "dropCylinder.length0", 0.4);
            set(m, "wheel.force.x", 150.0);
            set(m, "wheel.force.y", -1815.0);
        };
        let mut kinematic = initialized(configure);
        kinematic.update_outputs();
        let (lift_force, drop_force) = (
            get(&kinematic, "liftCylinder.force"),
            get(&kinematic, "dropCylinder.force"),
        );
        initialized(|m| {
            configure(m);
            m.actuation = FORCE;
            set(m, "liftCylinder.appliedForce", lift_force + extra[0]);
            set(m, "dropCylinder.appliedForce", drop_force + extra[1]);
        })
    }

    fn states(model: &M) -> [f64; 4] {
        let mut x = [0.0; 4];
        model.continuous_states(&mut x);
        x
    }

    fn derivatives(model: &M) -> [f64; 4] {
        let mut dx = [f64::NAN; 4];
        assert_eq!(model.derivatives(&mut dx), Ok(()));
        dx
    }

    fn indicators(model: &M) -> [f64; 4] {
        let mut z = [f64::NAN; 4];
        assert_eq!(model.event_indicators(&mut z), Ok(()));
        z
    }

    /// One classical RK4 step over the ODE form, as an importer's integrator would take it.
    fn rk4(model: &mut M, h: f64) {
        let x0 = states(model);
        let at = |model: &mut M, x: [f64; 4]| {
            model.set_continuous_states(&x);
            derivatives(model)
        };
        let offset = |k: [f64; 4], s: f64| std::array::from_fn(|i| x0[i] + k[i] * s);
        let k1 = at(model, x0);
        let k2 = at(model, offset(k1, 0.5 * h));
        let k3 = at(model, offset(k2, 0.5 * h));
        let k4 = at(model, offset(k3, h));
        let sixth = h / 6.0;
        let x: [f64; 4] =
            std::array::from_fn(|i| x0[i] + (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) * sixth);
        model.set_continuous_states(&x);
    }

    #[test]
    fn the_ode_is_the_one_the_co_simulation_step_integrates() {
        // Off the stops, RK4 over the ODE form gives the Co-Simulation sub-step bit for bit.
        let mut exchanged = force_mode(0.2, [0.0, 200.0]);
        let mut stepped = exchanged.clone();
        for step in 0..200 {
            let time = f64::from(step) * 1e-3;
            assert_eq!(stepped.advance(time, 1e-3, &mut Notices::default()), Ok(()));
            rk4(&mut exchanged, 1e-3);
            let (a, b) = (states(&stepped), states(&exchanged));
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "step {step}");
        }
        assert_eq!(stepped.stops, [None, None]);
        assert!(
            states(&stepped)[3] > 0.01,
            "the leg moves: {:?}",
            states(&stepped)
        );
    }

    #[test]
    fn force_mode_stop_arrival_is_an_event_with_a_plastic_impact() {
        // The lift cylinder starts on its maximum and is pushed onto it: held from the start.
        let mut model = force_mode(0.25, [2000.0, 30.0]);
        let mut notices = Notices::default();
        let first = model.event_update(0.0, &mut notices);
        assert_eq!(first.map(|u| u.new_discrete_states_needed), Ok(false));
        assert_eq!(model.stops, [Some(StrokeEnd::Max), None]);
        assert_eq!(notices.0.len(), 0, "resting on a stop is no arrival");
        let mut time = 0.0;
        // Integrate until the drop cylinder's upper indicator changes sign.
        let before = indicators(&model);
        assert!(before.iter().all(|z| *z > 0.0), "{before:?}");
        assert_eq!(derivatives(&model)[0], 0.0);
        let mut crossed = false;
        for _ in 0..200_000 {
            rk4(&mut model, 1e-4);
            time += 1e-4;
            if indicators(&model)[2] <= 0.0 {
                crossed = true;
                break;
            }
        }
        assert!(
            crossed,
            "the drop cylinder reaches its stop: {:?}",
            states(&model)
        );
        assert!(model.motion.lengths.y > model.geometry.drop_stroke.max);
        let update = model.event_update(time, &mut notices);
        let update = update.unwrap_or_default();
        assert!(update.values_of_continuous_states_changed);
        assert!(!update.new_discrete_states_needed);
        assert_eq!(model.motion.lengths.y, model.geometry.drop_stroke.max);
        assert_eq!(model.motion.rates.y, 0.0);
        assert_eq!(model.stops, [Some(StrokeEnd::Max), Some(StrokeEnd::Max)]);
        assert_eq!(notices.0.len(), 1, "{:?}", notices.0);
        assert!(notices.0[0].contains("dropCylinder") && notices.0[0].contains("maximum"));
        // Held: no motion of the held cylinder, the stop pushes back (indicator > 0).
        let dx = derivatives(&model);
        assert_eq!(dx, [0.0; 4]);
        assert!(indicators(&model)[2] > 0.0, "{:?}", indicators(&model));
        // A second round changes nothing: the event iteration ends.
        let again = model.event_update(time, &mut notices).unwrap_or_default();
        assert!(!again.values_of_continuous_states_changed);
        assert_eq!(notices.0.len(), 1);
        // Pulled back: the push crosses zero, and the update releases the cylinder.
        set(&mut model, "dropCylinder.appliedForce", -3000.0);
        assert!(indicators(&model)[2] < 0.0, "{:?}", indicators(&model));
        let released = model.event_update(time, &mut notices).unwrap_or_default();
        // No state moved, but the right-hand side switched: the importer must restart.
        assert!(released.values_of_continuous_states_changed);
        assert_eq!(model.stops[1], None);
        assert!(derivatives(&model)[3] < 0.0);
        assert!(
            indicators(&model)[2] > 0.0,
            "free again: {:?}",
            indicators(&model)
        );
    }

    #[test]
    fn velocity_mode_holds_and_leaves_a_stop_through_events() {
        // Neutral pose: L1 starts on its maximum; the drop cylinder extends towards its stop.
        let mut model = initialized(|m| {
            set(m, "liftCylinder.velocity", 0.05);
            set(m, "dropCylinder.velocity", 0.2);
        });
        let mut notices = Notices::default();
        let update = model.event_update(0.0, &mut notices).unwrap_or_default();
        // Held on its stop from here on: a switch of the right-hand side (no state moved).
        assert!(update.values_of_continuous_states_changed);
        assert_eq!(model.stops, [Some(StrokeEnd::Max), None]);
        let again = model.event_update(0.0, &mut notices).unwrap_or_default();
        assert!(
            !again.values_of_continuous_states_changed,
            "the iteration ends"
        );
        assert_eq!(
            notices.0.len(),
            1,
            "pushing on a stop at the start is reported"
        );
        assert_eq!(derivatives(&model), [0.0, 0.2, 0.0, 0.0]);
        let z = indicators(&model);
        assert_eq!(z[0], -HYSTERESIS, "held: on the stop, never identically 0");
        assert!(z[2] > 0.0);
        // 0.5 s to the drop stop (0.38 → 0.48 m at 0.2 m/s); Euler is exact here.
        let mut x = states(&model);
        x[1] += 0.2 * 0.5000001;
        model.set_continuous_states(&x);
        assert!(indicators(&model)[2] <= 0.0);
        let update = model.event_update(0.5, &mut notices).unwrap_or_default();
        assert!(update.values_of_continuous_states_changed);
        assert_eq!(model.motion.lengths.y, 0.48);
        assert_eq!(derivatives(&model), [0.0, 0.0, 0.0, 0.0]);
        assert_eq!(notices.0.len(), 2);
        // Reversing the command moves the cylinder off the stop at once (the rate is continuous
        // in the command); the indicator turns positive, and the next update frees it.
        set(&mut model, "dropCylinder.velocity", -0.1);
        assert_eq!(derivatives(&model)[1], -0.1);
        let mut x = states(&model);
        x[1] -= 1e-3;
        model.set_continuous_states(&x);
        assert!(indicators(&model)[2] > 0.0);
        let released = model.event_update(0.51, &mut notices).unwrap_or_default();
        assert!(
            released.values_of_continuous_states_changed,
            "released: a switch"
        );
        assert_eq!(model.stops[1], None);
        assert!(indicators(&model)[2] > 0.0);
        assert_eq!(notices.0.len(), 2);
    }

    #[test]
    fn the_model_description_has_the_states_and_derivatives() {
        let description = crate::fmi2::description::model_description::<M>();
        let description = description.unwrap_or_else(|e| panic!("{e}"));
        let me = description.model_exchange.as_ref();
        assert!(me.is_some_and(|me| me.model_identifier == "LuffingWheelLeg"));
        assert_eq!(description.number_of_event_indicators, Some(4));
        let derivatives = description.model_structure.derivatives.unwrap_or_default();
        assert_eq!(derivatives.unknowns.len(), 4);
        let variables = &description.model_variables.variables;
        for (unknown, state) in derivatives.unknowns.iter().zip(M::STATES) {
            let derivative = &variables[unknown.index as usize - 1];
            assert_eq!(derivative.name, format!("der({})", state.name));
            let modeldescription::schema::VariableType::Real(real) = &derivative.ty else {
                panic!("{} is not Real", derivative.name);
            };
            let state_index = real.derivative.unwrap_or(0) as usize;
            assert_eq!(variables[state_index - 1].name, state.name);
        }
    }
}
