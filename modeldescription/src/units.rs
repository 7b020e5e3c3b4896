//! The registry of the SI units the models use, and the `<UnitDefinitions>` derived from it.
//!
//! Each unit states its exponents of the SI base units (kg, m, s, A, K, mol, cd) and of rad, which
//! FMI 2.0 counts as a base unit too, so that "rad/s" and "1/s" stay distinct. Display units follow
//! the FMI convention `display_value = factor * unit_value + offset` (so "mm" has factor 1000).
//!
//! `<UnitDefinitions>` lists only the units some Real variable uses, sorted by name (byte order),
//! and of each unit only the display units some variable names as its `displayUnit`, sorted by
//! name: the description then claims nothing the FMU does not use, and every listed display unit
//! is one an importer is asked to show.

use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::PI;

use crate::decl::{ScalarType, VariableDecl};
use crate::schema::{BaseUnit, DisplayUnit, Unit, UnitDefinitions};

/// Exponents of kg, m, s, A, K, mol, cd, rad.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BaseExponents {
    pub kilogram: i32,
    pub metre: i32,
    pub second: i32,
    pub ampere: i32,
    pub kelvin: i32,
    pub mole: i32,
    pub candela: i32,
    pub radian: i32,
}

/// A display unit of a [`UnitSpec`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplayUnitSpec {
    pub name: &'static str,
    pub factor: f64,
    pub offset: f64,
}

/// A unit of the registry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSpec {
    pub name: &'static str,
    pub base: BaseExponents,
    pub display_units: &'static [DisplayUnitSpec],
}

impl UnitSpec {
    /// The display unit called `name`, if this unit has it.
    pub fn display_unit(&self, name: &str) -> Option<&'static DisplayUnitSpec> {
        self.display_units
            .iter()
            .find(|display| display.name == name)
    }
}

/// Mechanical units only need kg, m, s and rad.
const fn mechanical(kilogram: i32, metre: i32, second: i32, radian: i32) -> BaseExponents {
    BaseExponents {
        kilogram,
        metre,
        second,
        ampere: 0,
        kelvin: 0,
        mole: 0,
        candela: 0,
        radian,
    }
}

const fn scaled(name: &'static str, factor: f64) -> DisplayUnitSpec {
    DisplayUnitSpec {
        name,
        factor,
        offset: 0.0,
    }
}

const DEGREES_PER_RADIAN: f64 = 180.0 / PI;
const RADIANS_PER_DEGREE: f64 = PI / 180.0;

/// Every unit a variable may name.
#[rustfmt::skip]
pub static UNITS: &[UnitSpec] = &[
    UnitSpec { name: "1", base: mechanical(0, 0, 0, 0), display_units: &[scaled("%", 100.0)] },
    UnitSpec { name: "s", base: mechanical(0, 0, 1, 0), display_units: &[scaled("ms", 1000.0)] },
    UnitSpec { name: "1/s", base: mechanical(0, 0, -1, 0), display_units: &[] },
    UnitSpec { name: "m", base: mechanical(0, 1, 0, 0), display_units: &[scaled("mm", 1000.0)] },
    UnitSpec { name: "m/s", base: mechanical(0, 1, -1, 0), display_units: &[scaled("mm/s", 1000.0)] },
    UnitSpec { name: "m/s2", base: mechanical(0, 1, -2, 0), display_units: &[scaled("mm/s2", 1000.0)] },
    UnitSpec { name: "rad", base: mechanical(0, 0, 0, 1), display_units: &[scaled("deg", DEGREES_PER_RADIAN)] },
    UnitSpec { name: "rad/s", base: mechanical(0, 0, -1, 1), display_units: &[scaled("deg/s", DEGREES_PER_RADIAN)] },
    UnitSpec { name: "rad/s2", base: mechanical(0, 0, -2, 1), display_units: &[scaled("deg/s2", DEGREES_PER_RADIAN)] },
    UnitSpec { name: "kg", base: mechanical(1, 0, 0, 0), display_units: &[scaled("t", 0.001)] },
    UnitSpec { name: "kg.m2", base: mechanical(1, 2, 0, 0), display_units: &[] },
    UnitSpec { name: "N", base: mechanical(1, 1, -2, 0), display_units: &[scaled("kN", 0.001)] },
    UnitSpec { name: "N.m", base: mechanical(1, 2, -2, 0), display_units: &[scaled("kN.m", 0.001)] },
    UnitSpec { name: "N/m", base: mechanical(1, 0, -2, 0), display_units: &[scaled("N/mm", 0.001)] },
    UnitSpec { name: "N.s/m", base: mechanical(1, 0, -1, 0), display_units: &[scaled("N.s/mm", 0.001)] },
    UnitSpec { name: "N/rad", base: mechanical(1, 1, -2, -1), display_units: &[scaled("N/deg", RADIANS_PER_DEGREE)] },
    UnitSpec { name: "N.m/rad", base: mechanical(1, 2, -2, -1), display_units: &[scaled("N.m/deg", RADIANS_PER_DEGREE)] },
    UnitSpec {
        name: "N.m.s/rad",
        base: mechanical(1, 2, -1, -1),
        display_units: &[scaled("N.m.s/deg", RADIANS_PER_DEGREE)],
    },
];

/// The registry entry of `name`.
pub fn lookup(name: &str) -> Option<&'static UnitSpec> {
    UNITS.iter().find(|unit| unit.name == name)
}

/// `<UnitDefinitions>` for already validated variables (units and display units are known);
/// `None` when no variable has a unit (the XSD wants at least one `<Unit>` in the element).
pub(crate) fn unit_definitions(variables: &[VariableDecl]) -> Option<UnitDefinitions> {
    let mut used: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for variable in variables {
        if let ScalarType::Real(real) = &variable.ty {
            if let Some(unit) = &real.unit {
                let display_units = used.entry(unit.as_str()).or_default();
                if let Some(display) = &real.display_unit {
                    display_units.insert(display.as_str());
                }
            }
        }
    }
    let units: Vec<Unit> = used
        .into_iter()
        .filter_map(|(name, display_names)| {
            let spec = lookup(name)?;
            let display_units = display_names
                .into_iter()
                .filter_map(|display| spec.display_unit(display))
                .map(display_unit_element)
                .collect();
            Some(Unit {
                name: name.to_owned(),
                base_unit: Some(base_unit_element(spec.base)),
                display_units,
            })
        })
        .collect();
    (!units.is_empty()).then_some(UnitDefinitions { units })
}

fn base_unit_element(base: BaseExponents) -> BaseUnit {
    BaseUnit {
        kilogram: base.kilogram,
        metre: base.metre,
        second: base.second,
        ampere: base.ampere,
        kelvin: base.kelvin,
        mole: base.mole,
        candela: base.candela,
        radian: base.radian,
        factor: None,
        offset: None,
    }
}

fn display_unit_element(display: &DisplayUnitSpec) -> DisplayUnit {
    DisplayUnit {
        name: display.name.to_owned(),
        factor: (display.factor != 1.0).then_some(display.factor),
        offset: (display.offset != 0.0).then_some(display.offset),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_names_and_display_names_are_unique() {
        let names: BTreeSet<&str> = UNITS.iter().map(|unit| unit.name).collect();
        assert_eq!(names.len(), UNITS.len());
        for unit in UNITS {
            let displays: BTreeSet<&str> = unit.display_units.iter().map(|d| d.name).collect();
            assert_eq!(displays.len(), unit.display_units.len(), "{}", unit.name);
        }
    }

    #[test]
    fn exponents_follow_from_the_unit_names() {
        // N = kg.m/s2; each derived unit is checked against its definition, not against the table.
        let newton = mechanical(1, 1, -2, 0);
        assert_eq!(lookup("N").map(|u| u.base), Some(newton));
        assert_eq!(lookup("N.m").map(|u| u.base.metre), Some(newton.metre + 1));
        assert_eq!(lookup("N/m").map(|u| u.base.metre), Some(newton.metre - 1));
        assert_eq!(
            lookup("N.s/m").map(|u| u.base.second),
            Some(newton.second + 1)
        );
        assert_eq!(lookup("N/rad").map(|u| u.base.radian), Some(-1));
        assert_eq!(
            lookup("kg.m2").map(|u| (u.base.kilogram, u.base.metre)),
            Some((1, 2))
        );
        assert_eq!(lookup("1").map(|u| u.base), Some(BaseExponents::default()));
    }

    #[test]
    fn display_factors_convert_known_values() {
        let to_display = |unit: &str, display: &str, value: f64| {
            let spec = lookup(unit).and_then(|u| u.display_unit(display)).copied();
            spec.map(|d| d.factor * value + d.offset)
        };
        assert_eq!(to_display("m", "mm", 0.25), Some(250.0));
        let deg = to_display("rad", "deg", PI / 2.0).unwrap_or(f64::NAN);
        assert!((deg - 90.0).abs() < 1e-12, "{deg}");
        let per_deg = to_display("N/rad", "N/deg", 180.0 / PI).unwrap_or(f64::NAN);
        assert!((per_deg - 1.0).abs() < 1e-12, "{per_deg}");
        assert_eq!(to_display("m", "deg", 1.0), None);
        assert!(lookup("furlong").is_none());
    }
}
