//! `<ModelStructure>`: outputs, state derivatives (Model Exchange) and initial unknowns.
//!
//! How the FMI 2.0 standard (section 2.2.8 and the annotations of fmi2ModelDescription.xsd and
//! fmi2VariableDependency.xsd) is read:
//!
//! * `dependencies` of an `<Unknown>`: absent means "depends on every known"; present and empty
//!   means "depends on none"; otherwise the 1-based ScalarVariable indices of exactly the knowns
//!   it depends on, ascending. Over-declaring is allowed (a master only loses the chance to break
//!   a loop), under-declaring is not (a master may then read the unknown before setting a known
//!   it depends on). `dependenciesKind` is never written: absent means "dependent", which is
//!   always true and claims no special structure (constant/fixed/tunable factor).
//! * `<Outputs>`: exactly the variables with causality="output", ordered by index. Their
//!   `dependencies` are the *direct* ones at a communication point: which knowns, when set, change
//!   the output without an fmi2DoStep in between. The knowns there are "inputs, continuous states
//!   and the independent variable": a [`Dependencies::On`] name in [`VariableDecl::dependencies`]
//!   must be an input, the independent variable or a continuous state (a variable some
//!   derivative names in [`VariableDecl::derivative_of`]). In a model without states an output
//!   that reads only the (hidden) state is `On(vec![])`, written `dependencies=""`; a model that
//!   exposes its states names them.
//! * `<Derivatives>`: every variable with [`VariableDecl::derivative_of`], in index order (which
//!   is the order of the state vector, FMI 2.0 section 2.2.8), with the same knowns as
//!   `<Outputs>`. A model without states (Co-Simulation only) has none: the element is omitted.
//! * `<InitialUnknowns>`: exactly (1) the outputs with initial="approx" or "calculated",
//!   (2) the calculated parameters and (3) the states and derivatives with initial="approx" or
//!   "calculated". Ordered by index. Their `dependencies` name the knowns of Initialization
//!   Mode: "inputs, variables with initial=exact, and the independent variable" (a parameter
//!   with initial="exact" is one, a calculated parameter or an output is not). They are declared
//!   separately, in [`VariableDecl::initial_dependencies`], and written exactly as declared:
//!   the run-time list does not bound them (the hidden state is initialized from parameters and
//!   possibly inputs, and an output reads that state), nor do they include the run-time list by
//!   rule (an input an output depends on at run time may not enter its initial value). Earlier
//!   versions listed every initial known for every initial unknown; that made two coupled FMUs
//!   look like an algebraic loop at initialization wherever one's output feeds the other's
//!   input, even where no value flows back within the initialization.
//!   [`Dependencies::Unknown`] omits the attribute ("depends on every known").
//! * [`Dependencies::AllExcept`] (either list) is written as the explicit list of every known of
//!   that list but the named ones, which must be knowns themselves.
//!
//! What the project's three FMUs declare, and why, is in docs/fmi-shell.md ("Model structure")
//! and, for the chassis, docs/chassis-model.md ("Direct dependencies"): there, for instance, the
//! frame accelerations depend directly on the drive speed and the leg-velocity inputs (every tyre
//! force), the attitudes and cylinder lengths on no input; `tests/tests/dependencies.rs` checks
//! the declarations against the FMUs' behaviour.

use std::collections::{BTreeSet, HashMap};

use crate::decl::{Causality, Dependencies, Initial, ScalarType, Variability, VariableDecl};
use crate::error::{DescriptionError, VariableProblem};
use crate::schema::{IndexList, ModelStructure, Unknown, UnknownList};

/// Builds the model structure of validated variables with their effective `initial`s.
pub(crate) fn model_structure(
    variables: &[VariableDecl],
    initials: &[Option<Initial>],
) -> Result<ModelStructure, DescriptionError> {
    let numbered: Vec<(u32, &VariableDecl, Option<Initial>)> = (1u32..)
        .zip(variables.iter().zip(initials.iter().copied()))
        .map(|(index, (variable, initial))| (index, variable, initial))
        .collect();
    let index_of: HashMap<&str, (u32, &VariableDecl)> = numbered
        .iter()
        .map(|&(index, variable, _)| (variable.name.as_str(), (index, variable)))
        .collect();
    let states = continuous_states(variables, &index_of)?;
    let initial_knowns: BTreeSet<u32> = numbered
        .iter()
        .filter(|(_, variable, initial)| {
            matches!(
                variable.causality,
                Causality::Input | Causality::Independent
            ) || *initial == Some(Initial::Exact)
        })
        .map(|(index, _, _)| *index)
        .collect();

    let run_time_known = |index: u32, known: &VariableDecl| {
        matches!(known.causality, Causality::Input | Causality::Independent)
            || states.contains(&index)
    };
    let mut outputs = Vec::new();
    let mut derivatives = Vec::new();
    let mut initial_unknowns = Vec::new();
    for &(index, variable, initial) in &numbered {
        let is_output = variable.causality == Causality::Output;
        if is_output {
            let dependencies = resolve_dependencies(
                variable,
                &variable.dependencies,
                &index_of,
                "Outputs",
                &run_time_known,
            )?;
            outputs.push(unknown(index, dependencies));
        }
        let is_derivative = variable.derivative_of.is_some();
        if is_derivative {
            let dependencies = resolve_dependencies(
                variable,
                &variable.dependencies,
                &index_of,
                "Derivatives",
                &run_time_known,
            )?;
            derivatives.push(unknown(index, dependencies));
        }
        let calculated = matches!(initial, Some(Initial::Approx | Initial::Calculated));
        let state_or_derivative = is_derivative || states.contains(&index);
        if ((is_output || state_or_derivative) && calculated)
            || variable.causality == Causality::CalculatedParameter
        {
            let dependencies = resolve_dependencies(
                variable,
                &variable.initial_dependencies,
                &index_of,
                "InitialUnknowns",
                &|known_index, _| initial_knowns.contains(&known_index),
            )?;
            initial_unknowns.push(unknown(index, dependencies));
        }
    }
    Ok(ModelStructure {
        outputs: non_empty(outputs),
        derivatives: non_empty(derivatives),
        initial_unknowns: non_empty(initial_unknowns),
    })
}

/// The indices of the continuous states: the variables the derivatives name, each a continuous
/// Real variable that is no derivative itself (and each derivative a continuous Real).
fn continuous_states(
    variables: &[VariableDecl],
    index_of: &HashMap<&str, (u32, &VariableDecl)>,
) -> Result<BTreeSet<u32>, DescriptionError> {
    let continuous_real = |v: &VariableDecl| {
        v.variability == Variability::Continuous && matches!(v.ty, ScalarType::Real(_))
    };
    let mut states = BTreeSet::new();
    for derivative in variables {
        let Some(state) = derivative.derivative_of.as_deref() else {
            continue;
        };
        let valid = index_of
            .get(state)
            .filter(|(_, s)| continuous_real(s) && s.derivative_of.is_none())
            .filter(|_| continuous_real(derivative));
        let Some(&(index, _)) = valid else {
            return Err(DescriptionError::variable_error(
                &derivative.name,
                VariableProblem::NotAContinuousState {
                    state: state.to_owned(),
                },
            ));
        };
        states.insert(index);
    }
    Ok(states)
}

/// The indices named by `dependencies` (declared by `variable`), each checked with `is_known`,
/// ascending without duplicates; `None` for [`Dependencies::Unknown`]. For
/// [`Dependencies::AllExcept`], every known of `index_of` but the named ones.
fn resolve_dependencies(
    variable: &VariableDecl,
    dependencies: &Dependencies,
    index_of: &HashMap<&str, (u32, &VariableDecl)>,
    list: &'static str,
    is_known: &dyn Fn(u32, &VariableDecl) -> bool,
) -> Result<Option<Vec<u32>>, DescriptionError> {
    let names = match dependencies {
        Dependencies::Unknown => return Ok(None),
        Dependencies::On(names) => names,
        Dependencies::AllExcept(excluded) => {
            let excluded = indices_of(variable, excluded, index_of, list, is_known)?;
            let all: BTreeSet<u32> = index_of
                .values()
                .filter(|(index, known)| is_known(*index, known))
                .map(|(index, _)| *index)
                .collect();
            return Ok(Some(all.difference(&excluded).copied().collect()));
        }
    };
    let indices = indices_of(variable, names, index_of, list, is_known)?;
    Ok(Some(indices.into_iter().collect()))
}

/// The indices of `names`, each checked to be a variable and a known (`is_known`).
fn indices_of(
    variable: &VariableDecl,
    names: &[String],
    index_of: &HashMap<&str, (u32, &VariableDecl)>,
    list: &'static str,
    is_known: &dyn Fn(u32, &VariableDecl) -> bool,
) -> Result<BTreeSet<u32>, DescriptionError> {
    let fail = |problem| Err(DescriptionError::variable_error(&variable.name, problem));
    let mut indices = BTreeSet::new();
    for name in names {
        let Some(&(index, known)) = index_of.get(name.as_str()) else {
            return fail(VariableProblem::UnknownDependency {
                dependency: name.clone(),
            });
        };
        if !is_known(index, known) {
            return fail(VariableProblem::DependencyNotAKnown {
                dependency: name.clone(),
                list,
            });
        }
        indices.insert(index);
    }
    Ok(indices)
}

fn unknown(index: u32, dependencies: Option<Vec<u32>>) -> Unknown {
    Unknown {
        index,
        dependencies: dependencies.map(IndexList),
        dependencies_kind: None,
    }
}

fn non_empty(unknowns: Vec<Unknown>) -> Option<UnknownList> {
    (!unknowns.is_empty()).then_some(UnknownList { unknowns })
}
