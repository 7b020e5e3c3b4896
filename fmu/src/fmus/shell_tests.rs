//! The FMI shell's setters with this project's three FMUs, in-process (no packaged library): the
//! C-ABI suite in `tests/` checks the same through the `.so` files, which `cargo mutants` on this
//! crate cannot see (issue 20, docs/testing.md "Mutation testing").

use modeldescription::ScalarType;

use crate::fmi2::ffi::fmi2Status;
use crate::fmi2::instance::Instance;
use crate::fmi2::logging::Logger;
use crate::fmi2::state::{may_set, State};
use crate::fmi2::{Access, FmuModel};
use crate::fmus::forestry_chassis::ForestryChassis;
use crate::fmus::leveling_controller::LevelingController;
use crate::fmus::luffing_wheel_leg::LuffingWheelLeg;

fn fresh<M: FmuModel>() -> Instance<M> {
    Instance::new(
        "guid",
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
