//! The variable table: one declaration per variable, with its accessors.
//!
//! Every fact about a variable (name, value reference, type, causality, variability, initial,
//! start, unit, display unit, range, description, direct and initial dependencies) is stated once,
//! here, by the model. The model description, the get/set dispatch of the shell and the generated documentation
//! all read this table. Value references are assigned in declaration order (0, 1, 2, ...), so they
//! are unique by construction.

use std::sync::atomic::{AtomicPtr, Ordering};
use std::sync::Mutex;

use super::state::SettableStates;

mod field_path;
pub use field_path::FieldPath;

use modeldescription::{
    BooleanAttributes, Causality, Dependencies, EnumerationAttributes, Initial, IntegerAttributes,
    RealAttributes, ScalarType, StringAttributes, Variability, VariableDecl,
};

pub type Getter<M, T> = Box<dyn Fn(&M) -> T + Send + Sync>;
pub type Setter<M, T> = Box<dyn Fn(&mut M, T) + Send + Sync>;
pub type StringGetter<M> = Box<dyn for<'a> Fn(&'a M) -> &'a str + Send + Sync>;
pub type StringSetter<M> = Box<dyn Fn(&mut M, &str) + Send + Sync>;

/// What an output depends on: directly at a communication point (`<Outputs>`), and for its value
/// at the end of initialization (`<InitialUnknowns>`); see `modeldescription::structure`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputDependencies {
    /// Inputs whose change changes the output without an fmi2DoStep in between.
    pub direct: Dependencies,
    /// Initial knowns (inputs, exact parameters) the initial value is computed from.
    pub initial: Dependencies,
}

/// Run-time dependencies alone leave the initial ones undeclared (the attribute is omitted:
/// "depends on every initial known"), which is never wrong.
impl From<Dependencies> for OutputDependencies {
    fn from(direct: Dependencies) -> Self {
        Self {
            direct,
            initial: Dependencies::Unknown,
        }
    }
}

/// Both lists of an output.
pub fn dependencies(direct: Dependencies, initial: Dependencies) -> OutputDependencies {
    OutputDependencies { direct, initial }
}

/// How the shell reads and writes one variable of model `M`.
pub enum Access<M> {
    Real(Getter<M, f64>, Option<Setter<M, f64>>),
    /// Integer and Enumeration variables (both travel through fmi2Get/SetInteger).
    Integer(Getter<M, i32>, Option<Setter<M, i32>>),
    Boolean(Getter<M, bool>, Option<Setter<M, bool>>),
    String(StringGetter<M>, Option<StringSetter<M>>),
}

/// One variable: its declaration and its accessors.
pub struct Variable<M> {
    pub decl: VariableDecl,
    pub access: Access<M>,
    /// What the setters check of every value, derived from `decl` when the table is built.
    pub(crate) checks: SetterChecks,
}

/// The facts of a declaration that a setter checks on every call, in the form that costs least
/// to test (issue 16: the shell's `fmi2SetReal` of two inputs was ≈ 300 instructions, most of
/// them re-deriving these). They only let a value pass quickly: a value that fails them goes
/// through the full checks of the shell, which word the message from `decl` itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SetterChecks {
    /// Where the variable may be set ([`may_set`](super::state::may_set), empty without a
    /// setter).
    pub settable: SettableStates,
    /// A Real's `[min, max]`, ±∞ where a bound is not declared (NaN for other types: no
    /// value passes quickly).
    pub real_range: [f64; 2],
}

impl SetterChecks {
    fn of<M>(decl: &VariableDecl, access: &Access<M>) -> Self {
        let has_setter = match access {
            Access::Real(_, set) => set.is_some(),
            Access::Integer(_, set) => set.is_some(),
            Access::Boolean(_, set) => set.is_some(),
            Access::String(_, set) => set.is_some(),
        };
        let real_range = match &decl.ty {
            ScalarType::Real(a) => [
                a.min.unwrap_or(f64::NEG_INFINITY),
                a.max.unwrap_or(f64::INFINITY),
            ],
            _ => [f64::NAN; 2],
        };
        Self {
            settable: if has_setter {
                SettableStates::of(decl)
            } else {
                SettableStates::NONE
            },
            real_range,
        }
    }

    /// Whether a Real `value` is finite and inside the declared range (NaN fails).
    #[inline]
    pub fn real_in_range(&self, value: f64) -> bool {
        let [min, max] = self.real_range;
        value.is_finite() && value >= min && value <= max
    }
}

/// Where a model keeps its [`VariableTable`]: built on first use, like a `OnceLock`, and freed by
/// [`TableCell::release`] when the library is unloaded (`export_fmu!` registers the finalizer), so
/// that an importer that loads and unloads the FMU again and again does not leak a table per
/// cycle (a `OnceLock` in a static is never dropped: Rust runs no destructors of statics).
pub struct TableCell<M: 'static> {
    table: AtomicPtr<VariableTable<M>>,
    building: Mutex<()>,
}

impl<M: 'static> Default for TableCell<M>
where
    VariableTable<M>: Send + Sync,
{
    fn default() -> Self {
        Self::new()
    }
}

impl<M: 'static> TableCell<M>
where
    VariableTable<M>: Send + Sync,
{
    pub const fn new() -> Self {
        Self {
            table: AtomicPtr::new(std::ptr::null_mut()),
            building: Mutex::new(()),
        }
    }

    /// The table, built by `build` on the first call (one thread builds; the others wait).
    pub fn get_or_init(
        &'static self,
        build: impl FnOnce() -> VariableTable<M>,
    ) -> &'static VariableTable<M> {
        let existing = self.table.load(Ordering::Acquire);
        if !existing.is_null() {
            // SAFETY: a non-null pointer is the box stored below, freed only by `release`, whose
            // contract is that no reference handed out here is used after it.
            return unsafe { &*existing };
        }
        let _building = self
            .building
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let existing = self.table.load(Ordering::Acquire);
        if !existing.is_null() {
            // SAFETY: as above (another thread built it while this one waited).
            return unsafe { &*existing };
        }
        let built = Box::into_raw(Box::new(build()));
        self.table.store(built, Ordering::Release);
        // SAFETY: the box just stored; as above.
        unsafe { &*built }
    }

    /// Drops the table (a later [`Self::get_or_init`] would build it anew).
    ///
    /// # Safety
    /// No reference returned by [`Self::get_or_init`] is used after this call, and no call of it
    /// runs meanwhile: the library's finalizer, run by the loader when no code of the library
    /// runs any more, is the one caller.
    pub unsafe fn release(&self) {
        let table = self.table.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !table.is_null() {
            // SAFETY: the pointer came from `Box::into_raw` in `get_or_init` and was swapped out,
            // so it is freed once; the caller guarantees no reference to it is used any more.
            drop(unsafe { Box::from_raw(table) });
        }
    }
}

/// All variables of a model, indexed by value reference.
pub struct VariableTable<M> {
    variables: Vec<Variable<M>>,
    /// How `fmi2GetReal` reads each variable, by value reference: the byte offset of a plain
    /// `f64` field in the model (a [`FieldPath`]), or [`THROUGH_GETTER`] or [`NOT_REAL`].
    /// Beside `variables` and 4 bytes a value, so that the shell's loop reads a word a value,
    /// not a row of ≈ 300 bytes (issue 16).
    real_reads: Vec<u32>,
}

/// In `real_reads`: a Real read through its getter.
const THROUGH_GETTER: u32 = u32::MAX;
/// In `real_reads`: not a Real variable.
const NOT_REAL: u32 = u32::MAX - 1;

impl<M> Default for VariableTable<M> {
    fn default() -> Self {
        Self {
            variables: Vec::new(),
            real_reads: Vec::new(),
        }
    }
}

/// Real attributes in builder form: `real(0.25).unit("m", "mm").range(0.15, 0.25)`.
pub fn real(start: f64) -> RealAttributes {
    RealAttributes {
        start: Some(start),
        ..RealAttributes::default()
    }
}

/// Real attributes without a start value (outputs and calculated parameters).
pub fn real_unset() -> RealAttributes {
    RealAttributes::default()
}

/// Builder methods on [`RealAttributes`].
pub trait RealAttributesExt {
    fn unit(self, unit: &str, display_unit: &str) -> Self;
    fn unit_only(self, unit: &str) -> Self;
    fn range(self, min: f64, max: f64) -> Self;
    fn min(self, min: f64) -> Self;
    fn max(self, max: f64) -> Self;
}

impl RealAttributesExt for RealAttributes {
    fn unit(mut self, unit: &str, display_unit: &str) -> Self {
        self.unit = Some(unit.to_owned());
        self.display_unit = Some(display_unit.to_owned());
        self
    }
    fn unit_only(mut self, unit: &str) -> Self {
        self.unit = Some(unit.to_owned());
        self
    }
    fn range(self, min: f64, max: f64) -> Self {
        self.min(min).max(max)
    }
    fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }
    fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }
}

impl<M> VariableTable<M> {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn iter(&self) -> impl Iterator<Item = &Variable<M>> {
        self.variables.iter()
    }

    pub fn len(&self) -> usize {
        self.variables.len()
    }

    pub fn is_empty(&self) -> bool {
        self.variables.is_empty()
    }

    /// The variable with value reference `vr`.
    pub fn get(&self, vr: u32) -> Option<&Variable<M>> {
        self.variables.get(vr as usize)
    }

    /// The values of the Real variables `vrs` in `model` into `values` (pairwise); `Err(vr)`
    /// for the first `vr` that is no variable or not a Real (the values before it are
    /// written). A field output is a load at its offset, any other through its getter.
    #[inline]
    pub fn read_reals(&self, model: &M, vrs: &[u32], values: &mut [f64]) -> Result<(), u32> {
        let reads = self.real_reads.as_slice();
        for (vr, slot) in vrs.iter().zip(values.iter_mut()) {
            let read = reads.get(*vr as usize).copied().unwrap_or(NOT_REAL);
            *slot = if read < NOT_REAL {
                // SAFETY: offsets (values below `NOT_REAL`) are written only by
                // `real_output_field`, from a `FieldPath<M, f64>` of this table's `M`.
                unsafe { field_path::read_f64_at(model, read as usize) }
            } else {
                match self.variables.get(*vr as usize).map(|v| &v.access) {
                    Some(Access::Real(get, _)) => get(model),
                    _ => return Err(*vr),
                }
            };
        }
        Ok(())
    }

    /// The variable named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Variable<M>> {
        self.variables.iter().find(|v| v.decl.name == name)
    }

    /// Names of the variables declared so far that `select` picks, in declaration order (to
    /// declare a dependency on a whole group, e.g. every parameter, from the table itself).
    pub fn names_where(&self, select: impl Fn(&VariableDecl) -> bool) -> Vec<String> {
        self.variables
            .iter()
            .filter(|v| select(&v.decl))
            .map(|v| v.decl.name.clone())
            .collect()
    }

    /// The declarations, in value-reference order (input of the model-description builder).
    pub fn declarations(&self) -> Vec<VariableDecl> {
        self.variables.iter().map(|v| v.decl.clone()).collect()
    }

    /// Add a variable of any kind; the value reference is the next free one. Returns it.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        name: &str,
        description: &str,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        ty: ScalarType,
        dependencies: OutputDependencies,
        access: Access<M>,
    ) -> u32 {
        let value_reference = self.variables.len() as u32;
        let decl = VariableDecl {
            name: name.to_owned(),
            value_reference,
            description: description.to_owned(),
            causality,
            variability,
            initial,
            ty,
            dependencies: dependencies.direct,
            initial_dependencies: dependencies.initial,
            derivative_of: None,
        };
        let checks = SetterChecks::of(&decl, &access);
        self.real_reads.push(match access {
            Access::Real(..) => THROUGH_GETTER,
            _ => NOT_REAL,
        });
        self.variables.push(Variable {
            decl,
            access,
            checks,
        });
        value_reference
    }

    /// A state derivative (Model Exchange): a continuous calculated Real local that is the
    /// derivative of the declared variable `state`, with the states and inputs it depends on
    /// (`<Derivatives>`). Declared by [`super::ode::declare_derivatives`] from the model's
    /// state list.
    pub fn real_derivative(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        state: &str,
        dependencies: Dependencies,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
    ) -> u32 {
        let value_reference = self.push(
            name,
            description,
            Causality::Local,
            Variability::Continuous,
            Some(Initial::Calculated),
            ScalarType::Real(attributes),
            dependencies.into(),
            Access::Real(Box::new(get), None),
        );
        if let Some(variable) = self.variables.last_mut() {
            variable.decl.derivative_of = Some(state.to_owned());
        }
        value_reference
    }

    /// A continuous Real local (`initial="calculated"`), e.g. a state that is no output, with
    /// the initial knowns its start is computed from (`<InitialUnknowns>`).
    pub fn real_local(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        initial_dependencies: Dependencies,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Local,
            Variability::Continuous,
            Some(Initial::Calculated),
            ScalarType::Real(attributes),
            dependencies(Dependencies::Unknown, initial_dependencies),
            Access::Real(Box::new(get), None),
        )
    }

    /// Write `nominal` into the declaration of the Real variable `name` (a state's nominal is
    /// declared with the state list and copied here, so the XML and
    /// fmi2GetNominalsOfContinuousStates agree). Returns whether the variable exists.
    pub fn set_nominal(&mut self, name: &str, nominal: f64) -> bool {
        let found = self.variables.iter_mut().find(|v| v.decl.name == name);
        match found.map(|v| &mut v.decl.ty) {
            Some(ScalarType::Real(attributes)) => {
                attributes.nominal = Some(nominal);
                true
            }
            _ => false,
        }
    }

    /// A Real parameter (`initial="exact"`) with `Variability::Fixed` or `Variability::Tunable`.
    pub fn real_parameter(
        &mut self,
        name: &str,
        description: &str,
        variability: Variability,
        attributes: RealAttributes,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut M, f64) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Parameter,
            variability,
            Some(Initial::Exact),
            ScalarType::Real(attributes),
            Dependencies::Unknown.into(),
            Access::Real(Box::new(get), Some(Box::new(set))),
        )
    }

    /// A Real calculated parameter (`variability="fixed"`, `initial="calculated"`), computed from
    /// the parameters named in `initial_dependencies`.
    pub fn real_calculated_parameter(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        initial_dependencies: Dependencies,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::CalculatedParameter,
            Variability::Fixed,
            Some(Initial::Calculated),
            ScalarType::Real(attributes),
            dependencies(Dependencies::Unknown, initial_dependencies),
            Access::Real(Box::new(get), None),
        )
    }

    /// A continuous Real input (start value required by the standard).
    pub fn real_input(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut M, f64) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Input,
            Variability::Continuous,
            None,
            ScalarType::Real(attributes),
            Dependencies::Unknown.into(),
            Access::Real(Box::new(get), Some(Box::new(set))),
        )
    }

    /// A continuous Real output (`initial="calculated"`) with its dependencies (a bare
    /// [`Dependencies`] declares the direct ones only).
    pub fn real_output(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        dependencies: impl Into<OutputDependencies>,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
            ScalarType::Real(attributes),
            dependencies.into(),
            Access::Real(Box::new(get), None),
        )
    }

    /// [`Self::real_output`] of a plain `f64` field of the model: `fmi2GetReal` reads it at its
    /// offset (see [`FieldPath`]); every other reader uses the getter made from the same path.
    pub fn real_output_field(
        &mut self,
        name: &str,
        description: &str,
        attributes: RealAttributes,
        dependencies: impl Into<OutputDependencies>,
        field: FieldPath<M, f64>,
    ) -> u32
    where
        M: 'static,
    {
        let vr = self.real_output(name, description, attributes, dependencies, move |m| {
            field.read(m)
        });
        // A model of 4 GiB or more keeps reading through the getter.
        if let (Some(read), Ok(offset)) = (
            self.real_reads.get_mut(vr as usize),
            u32::try_from(field.offset()),
        ) {
            if offset < NOT_REAL {
                *read = offset;
            }
        }
        vr
    }

    /// A discrete Boolean output (`initial="calculated"`).
    pub fn boolean_output(
        &mut self,
        name: &str,
        description: &str,
        dependencies: impl Into<OutputDependencies>,
        get: impl Fn(&M) -> bool + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Output,
            Variability::Discrete,
            Some(Initial::Calculated),
            ScalarType::Boolean(BooleanAttributes::default()),
            dependencies.into(),
            Access::Boolean(Box::new(get), None),
        )
    }

    /// A fixed String parameter.
    pub fn string_parameter(
        &mut self,
        name: &str,
        description: &str,
        start: &str,
        get: impl for<'a> Fn(&'a M) -> &'a str + Send + Sync + 'static,
        set: impl Fn(&mut M, &str) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            ScalarType::String(StringAttributes {
                start: Some(start.to_owned()),
            }),
            Dependencies::Unknown.into(),
            Access::String(Box::new(get), Some(Box::new(set))),
        )
    }

    /// A fixed Boolean parameter.
    pub fn boolean_parameter(
        &mut self,
        name: &str,
        description: &str,
        start: bool,
        get: impl Fn(&M) -> bool + Send + Sync + 'static,
        set: impl Fn(&mut M, bool) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            ScalarType::Boolean(BooleanAttributes { start: Some(start) }),
            Dependencies::Unknown.into(),
            Access::Boolean(Box::new(get), Some(Box::new(set))),
        )
    }

    /// A fixed Integer parameter with a range.
    #[allow(clippy::too_many_arguments)]
    pub fn integer_parameter(
        &mut self,
        name: &str,
        description: &str,
        start: i32,
        min: i32,
        max: i32,
        get: impl Fn(&M) -> i32 + Send + Sync + 'static,
        set: impl Fn(&mut M, i32) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            ScalarType::Integer(IntegerAttributes {
                start: Some(start),
                min: Some(min),
                max: Some(max),
            }),
            Dependencies::Unknown.into(),
            Access::Integer(Box::new(get), Some(Box::new(set))),
        )
    }

    /// A fixed Enumeration parameter of the declared type `declared_type` (one of the model's
    /// `ModelInfo::enumeration_types`; the shell refuses values that are not one of its items).
    pub fn enumeration_parameter(
        &mut self,
        name: &str,
        description: &str,
        declared_type: &str,
        start: i32,
        get: impl Fn(&M) -> i32 + Send + Sync + 'static,
        set: impl Fn(&mut M, i32) + Send + Sync + 'static,
    ) -> u32 {
        self.push(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            ScalarType::Enumeration(EnumerationAttributes {
                declared_type: declared_type.to_owned(),
                start: Some(start),
            }),
            Dependencies::Unknown.into(),
            Access::Integer(Box::new(get), Some(Box::new(set))),
        )
    }
}

/// Dependencies on the named variables.
pub fn depends_on(names: &[&str]) -> Dependencies {
    Dependencies::On(names.iter().map(|n| (*n).to_owned()).collect())
}

/// Dependencies on the variables of several groups of names (duplicates are harmless: the
/// builder writes each index once).
pub fn depends_on_groups(groups: &[&[String]]) -> Dependencies {
    Dependencies::On(
        groups
            .iter()
            .flat_map(|group| group.iter().cloned())
            .collect(),
    )
}

#[cfg(test)]
#[path = "variables/setter_checks_tests.rs"]
mod setter_checks_tests;
