//! Declarations to `<ScalarVariable>`s and `<TypeDefinitions>` (already validated).

use crate::decl::{EnumerationType, Initial, ScalarType, VariableDecl};
use crate::schema::{
    BooleanVariable, EnumerationItem, EnumerationSimpleType, EnumerationVariable, IntegerVariable,
    ModelVariables, RealVariable, ScalarVariable, SimpleType, SimpleTypeKind, StringVariable,
    TypeDefinitions, VariableType,
};

/// Empty text means "attribute absent".
pub(crate) fn non_empty(text: &str) -> Option<String> {
    (!text.is_empty()).then(|| text.to_owned())
}

/// `initial` is written explicitly (the effective value, so no reader needs the default table);
/// inputs and the independent variable have none.
/// A state derivative's `derivative` attribute is its state's 1-based index (names resolved and
/// checked by [`crate::structure`] before this runs).
pub(crate) fn model_variables(
    variables: &[VariableDecl],
    initials: &[Option<Initial>],
) -> ModelVariables {
    let index_of = |name: &str| {
        (1u32..)
            .zip(variables)
            .find(|(_, v)| v.name == name)
            .map(|(index, _)| index)
    };
    ModelVariables {
        variables: variables
            .iter()
            .zip(initials)
            .map(|(variable, initial)| {
                let derivative = variable.derivative_of.as_deref().and_then(index_of);
                scalar_variable(variable, *initial, derivative)
            })
            .collect(),
    }
}

fn scalar_variable(
    variable: &VariableDecl,
    initial: Option<Initial>,
    derivative: Option<u32>,
) -> ScalarVariable {
    ScalarVariable {
        name: variable.name.clone(),
        value_reference: variable.value_reference,
        description: non_empty(&variable.description),
        causality: variable.causality,
        variability: variable.variability,
        initial,
        can_handle_multiple_set_per_time_instant: None,
        ty: variable_type(&variable.ty, derivative),
    }
}

fn variable_type(ty: &ScalarType, derivative: Option<u32>) -> VariableType {
    match ty {
        ScalarType::Real(real) => VariableType::Real(RealVariable {
            derivative,
            unit: real.unit.clone(),
            display_unit: real.display_unit.clone(),
            min: real.min,
            max: real.max,
            nominal: real.nominal,
            start: real.start,
            ..RealVariable::default()
        }),
        ScalarType::Integer(integer) => VariableType::Integer(IntegerVariable {
            min: integer.min,
            max: integer.max,
            start: integer.start,
            ..IntegerVariable::default()
        }),
        ScalarType::Boolean(boolean) => VariableType::Boolean(BooleanVariable {
            declared_type: None,
            start: boolean.start,
        }),
        ScalarType::String(string) => VariableType::String(StringVariable {
            declared_type: None,
            start: string.start.clone(),
        }),
        ScalarType::Enumeration(enumeration) => VariableType::Enumeration(EnumerationVariable {
            declared_type: enumeration.declared_type.clone(),
            start: enumeration.start,
            ..EnumerationVariable::default()
        }),
    }
}

/// `<TypeDefinitions>` in declaration order; `None` when there are no types (the XSD wants at
/// least one `<SimpleType>` in the element).
pub(crate) fn type_definitions(types: &[EnumerationType]) -> Option<TypeDefinitions> {
    let simple_types: Vec<SimpleType> = types
        .iter()
        .map(|ty| SimpleType {
            name: ty.name.clone(),
            description: non_empty(&ty.description),
            kind: SimpleTypeKind::Enumeration(EnumerationSimpleType {
                quantity: None,
                items: ty
                    .items
                    .iter()
                    .map(|item| EnumerationItem {
                        name: item.name.clone(),
                        value: item.value,
                        description: non_empty(&item.description),
                    })
                    .collect(),
            }),
        })
        .collect();
    (!simple_types.is_empty()).then_some(TypeDefinitions { simple_types })
}
