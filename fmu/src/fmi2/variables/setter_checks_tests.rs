//! The setters' quick checks ([`SetterChecks`]) against the declarations they are derived from,
//! for every variable of every model: a quick check that let through a value the full check
//! refuses would let a bad value in unnoticed (issue 16's fast path must not weaken a check).

use modeldescription::ScalarType;

use super::{Access, Variable, VariableTable};
use crate::fmi2::state::{may_set, State};
use crate::fmi2::FmuModel;
use crate::fmus::forestry_chassis::ForestryChassis;
use crate::fmus::leveling_controller::LevelingController;
use crate::fmus::luffing_wheel_leg::LuffingWheelLeg;

/// What `Instance::set_real` accepts, from the declaration alone (the full check).
fn declaration_accepts(variable_ty: &ScalarType, value: f64) -> bool {
    let ScalarType::Real(a) = variable_ty else {
        return false;
    };
    value.is_finite()
        && !a.min.is_some_and(|min| value < min)
        && !a.max.is_some_and(|max| value > max)
}

fn has_setter<M>(variable: &Variable<M>) -> bool {
    match &variable.access {
        Access::Real(_, set) => set.is_some(),
        Access::Integer(_, set) => set.is_some(),
        Access::Boolean(_, set) => set.is_some(),
        Access::String(_, set) => set.is_some(),
    }
}

fn check_table<M>(table: &VariableTable<M>) {
    for variable in table.iter() {
        let decl = &variable.decl;
        for state in State::ALL.into_iter().chain(State::MODEL_EXCHANGE) {
            assert_eq!(
                variable.checks.settable.contains(state),
                has_setter(variable) && may_set(decl, state),
                "{} in {state:?}",
                decl.name
            );
        }
        let mut probes = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        if let ScalarType::Real(a) = &decl.ty {
            for bound in [a.min, a.max, a.start].into_iter().flatten() {
                // The bound and values just inside and outside it.
                let nudge = (bound.abs() + 1.0) * 1e-12;
                probes.extend([bound, bound + nudge, bound - nudge]);
            }
        }
        for value in probes {
            assert_eq!(
                variable.checks.real_in_range(value),
                declaration_accepts(&decl.ty, value),
                "{} = {value:e}",
                decl.name
            );
        }
    }
}

#[test]
fn quick_setter_checks_agree_with_the_declarations_of_every_model() {
    check_table(LuffingWheelLeg::variables());
    check_table(ForestryChassis::variables());
    check_table(LevelingController::variables());
}
