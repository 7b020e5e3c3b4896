//! The FMI shell with this project's three FMUs, in-process (no packaged library): its Real
//! setters, which variables may be set when, and the model-facing diagnostics. The C-ABI suite in `tests/` checks the same through
//! the `.so` files, which `cargo mutants` on this crate cannot see (issue 20, docs/testing.md
//! "Mutation testing").

use modeldescription::{
    Causality, Dependencies, Initial, RealAttributes, ScalarType, Variability, VariableDecl,
};

use crate::fmi2::ffi::fmi2Status;
use crate::fmi2::instance::Instance;
use crate::fmi2::logging::Logger;
use crate::fmi2::state::{may_set, Interface, State};
use crate::fmi2::{Access, Diagnostics, FmuModel, Severity};
use crate::fmus::forestry_chassis::ForestryChassis;
use crate::fmus::leveling_controller::LevelingController;
use crate::fmus::luffing_wheel_leg::LuffingWheelLeg;

fn fresh<M: FmuModel>() -> Instance<M> {
    Instance::new(
        "guid",
        Interface::CoSimulation,
        Logger::new(None, std::ptr::null_mut(), "test", false),
        None,
    )
}

/// A value just outside `bound` (relative step, so that it is not lost in rounding).
fn beyond(bound: f64, direction: f64) -> f64 {
    bound + direction * 1e-9 * (1.0 + bound.abs())
}

/// FMI 2.0 §2.2.7: `min` and `max` are inclusive. Every Real variable that may be set after
/// instantiation accepts exactly its bounds and refuses a value just
/// beyond either bound; returns how many bounds were checked.
fn bounds_are_inclusive<M: FmuModel>() -> usize {
    let mut checked = 0;
    for variable in M::variables().iter() {
        let ScalarType::Real(attributes) = &variable.decl.ty else {
            continue;
        };
        let Access::Real(_, Some(_)) = &variable.access else {
            continue;
        };
        if !may_set(&variable.decl, State::Instantiated) {
            continue;
        }
        let vr = variable.decl.value_reference;
        let name = &variable.decl.name;
        for (bound, direction) in [(attributes.min, -1.0), (attributes.max, 1.0)] {
            let Some(bound) = bound else { continue };
            let mut instance = fresh::<M>();
            assert_eq!(
                instance.set_real(&[vr], &[bound]),
                fmi2Status::OK,
                "{name} = {bound}"
            );
            let outside = beyond(bound, direction);
            let mut instance = fresh::<M>();
            assert_eq!(
                instance.set_real(&[vr], &[outside]),
                fmi2Status::Error,
                "{name} = {outside}"
            );
            assert_eq!(instance.state(), State::Error, "{name}");
            checked += 1;
        }
    }
    checked
}

#[test]
fn real_bounds_are_inclusive_and_a_value_beyond_them_is_refused() {
    let checked = [
        bounds_are_inclusive::<LuffingWheelLeg>(),
        bounds_are_inclusive::<ForestryChassis>(),
        bounds_are_inclusive::<LevelingController>(),
    ];
    // Each FMU declares bounded parameters (e.g. the stroke lengths, the friction coefficient).
    assert!(checked.iter().all(|&n| n > 0), "{checked:?}");
}

/// Records what a model reports.
#[derive(Default)]
struct Recorded(Vec<(Severity, String)>);

impl Diagnostics for Recorded {
    fn report(&mut self, severity: Severity, message: &str) {
        self.0.push((severity, message.to_owned()));
    }
}

/// The shorthands of [`Diagnostics`] report with their own severity (the shell maps each onto
/// its own FMI status and log category: docs/fmi-shell.md, "Statuses").
#[test]
fn the_diagnostics_shorthands_report_with_their_own_severity() {
    let mut recorded = Recorded::default();
    recorded.event("contact made");
    recorded.notice("held on the stroke stop");
    recorded.warning("outside the validated range");
    assert_eq!(
        recorded.0,
        [
            (Severity::Event, "contact made".to_owned()),
            (Severity::Notice, "held on the stroke stop".to_owned()),
            (Severity::Warning, "outside the validated range".to_owned()),
        ]
    );
}

fn declaration(
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
) -> VariableDecl {
    VariableDecl {
        name: "x".to_owned(),
        value_reference: 0,
        description: String::new(),
        causality,
        variability,
        initial,
        ty: ScalarType::Real(RealAttributes::default()),
        dependencies: Dependencies::Unknown,
        initial_dependencies: Dependencies::Unknown,
        derivative_of: None,
    }
}

/// Which variables fmi2SetXXX may set in which state: FMI 2.0 §4.2.4, the calling-sequence
/// table's footnotes (inputs always; after instantiation what is not constant and has initial
/// exact or approx; in Initialization Mode initial exact; after a step tunable parameters).
#[test]
fn may_set_follows_the_footnotes_of_the_calling_sequence_table() {
    use Causality::*;
    use Variability::*;
    let states = [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
    ];
    let cases = [
        (
            "fixed parameter",
            declaration(Parameter, Fixed, Some(Initial::Exact)),
            [true, true, false],
        ),
        (
            "tunable parameter",
            declaration(Parameter, Tunable, Some(Initial::Exact)),
            [true, true, true],
        ),
        (
            "continuous input",
            declaration(Input, Continuous, None),
            [true, true, true],
        ),
        (
            "constant output",
            declaration(Output, Constant, Some(Initial::Exact)),
            [false, false, false],
        ),
        (
            "approx local",
            declaration(Local, Continuous, Some(Initial::Approx)),
            [true, false, false],
        ),
        (
            "calculated output",
            declaration(Output, Continuous, Some(Initial::Calculated)),
            [false, false, false],
        ),
        (
            "calculated parameter",
            declaration(CalculatedParameter, Fixed, Some(Initial::Calculated)),
            [false, false, false],
        ),
    ];
    for (what, decl, expected) in cases {
        for (state, settable) in states.into_iter().zip(expected) {
            assert_eq!(may_set(&decl, state), settable, "{what} in {state:?}");
        }
        for state in [
            State::Terminated,
            State::Error,
            State::Fatal,
            State::StepFailed,
        ] {
            assert!(!may_set(&decl, state), "{what} in {state:?}");
        }
    }
}
