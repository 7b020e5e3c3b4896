//! `LevelingController.fmu` as the closed-loop controller of a `reproduce` run: loaded from the
//! unpacked tree next to the chassis (`<fmu dir>/LevelingController/`) and called through its C
//! API, as any importer would, wired to the chassis by name.
//!
//! The exchange is the Gauss–Seidel order of `tools/python/closed_loop.py` and of the fmpy
//! container (docs/controller.md), so the three give the same numbers. [`simulate::run`] calls
//! [`Controller::exchange`] before each chassis step from t_k; there the controller
//!
//! 1. steps over the previous interval [t_k−1, t_k] (committing the sample of t_k−1),
//! 2. reads the chassis outputs at t_k into its inputs (one `fmi2SetReal`),
//! 3. writes its outputs, computed from them, to the chassis' cylinder-velocity inputs.
//!
//! At t_0 nothing is exchanged: the controller is instantiated and initialized with the
//! terrain preview's obstacle and `scanner.range` copied from the chassis' own parameters (the
//! default preview reads the chassis' 32 scanner heights, wired by name like the rest), and the
//! chassis starts with its cylinder velocities at their start value 0.
//!
//! [`simulate::run`]: crate::simulate::run

use modeldescription::Causality;

use crate::importer::{Instance, LogMessage, Outcome};
use crate::simulate::{Controller, Fmu, Port};

/// The controller FMU's model identifier (names its unpacked folder).
pub const CONTROLLER: &str = "LevelingController";

/// Parameters the terrain preview copies from the chassis (same names in both FMUs): the
/// obstacle's (for `preview.source` = obstacle) and where the scanner's points lie (for the
/// default scanner preview).
const OBSTACLE_REALS: [&str; 5] = [
    "obstacle.height",
    "obstacle.x",
    "obstacle.topLength",
    "obstacle.rampAngle",
    "scanner.range",
];

/// The running controller FMU and its wiring.
struct Coupled {
    /// Kept alive for `instance` (the library is shared through an `Arc`).
    _fmu: Fmu,
    instance: Instance<'static>,
    /// Chassis output names, in the order of `input_vrs`.
    inputs: Vec<String>,
    input_vrs: Vec<u32>,
    /// Chassis input names, in the order of `output_vrs`.
    outputs: Vec<String>,
    output_vrs: Vec<u32>,
    /// The communication step to make before the next exchange (t, h).
    pending: Option<(f64, f64)>,
    input_values: Vec<f64>,
    output_values: Vec<f64>,
}

/// The controller of a closed-loop run; the FMU is loaded at the first exchange.
pub struct LevelingFmu {
    preview: bool,
    coupled: Option<Coupled>,
}

impl LevelingFmu {
    pub fn new(preview: bool) -> Self {
        Self {
            preview,
            coupled: None,
        }
    }

    fn start(&self, time: f64, chassis: &mut Port<'_, '_>) -> Result<Coupled, String> {
        let folder = chassis
            .fmu()
            .dir
            .parent()
            .map(|p| p.join(CONTROLLER))
            .ok_or("the chassis FMU folder has no parent")?;
        let fmu = Fmu::open(&folder)?;
        let mut inputs = Vec::new();
        let mut outputs = Vec::new();
        for v in &fmu.description.model_variables.variables {
            let partner = chassis.fmu().variable(&v.name).ok().map(|p| p.causality);
            match (v.causality, partner) {
                (Causality::Input, Some(Causality::Output)) => {
                    inputs.push((v.name.clone(), v.value_reference))
                }
                (Causality::Input, _) => {
                    return Err(format!(
                        "{CONTROLLER} input {} has no chassis output of that name",
                        v.name
                    ))
                }
                (Causality::Output, Some(Causality::Input)) => {
                    outputs.push((v.name.clone(), v.value_reference))
                }
                _ => {}
            }
        }
        let handler = Box::new(|m: &LogMessage| eprintln!("{CONTROLLER}: {m}"));
        let mut instance = Instance::instantiate(
            fmu.library(),
            "controller",
            &fmu.description.guid,
            false,
            handler,
        )?;
        instance.setup_experiment(None, time, None)?;
        let reference = |name: &str| fmu.variable(name).map(|v| v.value_reference);
        let mut vrs = Vec::new();
        let mut values = Vec::new();
        for name in OBSTACLE_REALS {
            vrs.push(reference(name)?);
            values.push(chassis.get_real(name)?);
        }
        instance.set_real(&vrs, &values)?;
        instance.set_integer(
            &[reference("obstacle.shape")?],
            &[chassis.get_integer("obstacle.shape")?],
        )?;
        instance.set_boolean(
            &[
                reference("obstacle.fullWidth")?,
                reference("preview.enabled")?,
            ],
            &[chassis.get_boolean("obstacle.fullWidth")?, self.preview],
        )?;
        instance.enter_initialization_mode()?;
        instance.exit_initialization_mode()?;
        let (inputs, input_vrs): (Vec<_>, Vec<_>) = inputs.into_iter().unzip();
        let (outputs, output_vrs): (Vec<_>, Vec<_>) = outputs.into_iter().unzip();
        Ok(Coupled {
            _fmu: fmu,
            instance,
            input_values: vec![0.0; inputs.len()],
            output_values: vec![0.0; outputs.len()],
            inputs,
            input_vrs,
            outputs,
            output_vrs,
            pending: None,
        })
    }
}

impl Controller for LevelingFmu {
    fn exchange(&mut self, time: f64, step: f64, chassis: &mut Port<'_, '_>) -> Result<(), String> {
        let coupled = match self.coupled.as_mut() {
            Some(coupled) => coupled,
            None => self.coupled.insert(self.start(time, chassis)?),
        };
        if let Some((t, h)) = coupled.pending.take() {
            if let Outcome::Discard = coupled.instance.do_step(t, h)? {
                return Err(format!("{CONTROLLER} discarded the step from t = {t} s"));
            }
            for (value, name) in coupled.input_values.iter_mut().zip(&coupled.inputs) {
                *value = chassis.get_real(name)?;
            }
            coupled
                .instance
                .set_real(&coupled.input_vrs, &coupled.input_values)?;
            coupled
                .instance
                .get_real(&coupled.output_vrs, &mut coupled.output_values)?;
            for (name, value) in coupled.outputs.iter().zip(&coupled.output_values) {
                chassis.set_real(name, *value)?;
            }
        }
        coupled.pending = Some((time, step));
        Ok(())
    }
}

/// Factories for [`crate::scenarios::ControllerFactory`].
pub fn without_preview() -> Result<Box<dyn Controller>, String> {
    Ok(Box::new(LevelingFmu::new(false)))
}

pub fn with_preview() -> Result<Box<dyn Controller>, String> {
    Ok(Box::new(LevelingFmu::new(true)))
}
