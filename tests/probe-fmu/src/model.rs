//! The probe model: `x' = rate`, with switches that make a step fail or panic on purpose, so that
//! the tests can drive every branch of the shell through the C ABI (in a release build).

use fmu::fmi2::description::CAPABILITIES;
use fmu::fmi2::variables::{depends_on, real, real_unset, RealAttributesExt};
use fmu::fmi2::{Diagnostics, FmuModel, ModelError, VariableTable};
use fmu::modeldescription::{
    DefaultExperimentDecl, EnumerationItem, EnumerationType, ModelInfo, RealAttributes, Variability,
};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Probe {
    gain: f64,
    rate: f64,
    discard_at: f64,
    panic_at: f64,
    mode: i32,
    enabled: bool,
    max_step: f64,
    state: f64,
    output: f64,
    steps: u64,
}

impl FmuModel for Probe {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "Probe".to_owned(),
            model_identifier: "Probe".to_owned(),
            description: "Test-only FMU of the shell".to_owned(),
            author: String::new(),
            version: "1".to_owned(),
            copyright: String::new(),
            license: String::new(),
            generation_tool: "fmu shell tests".to_owned(),
            capabilities: CAPABILITIES,
            model_exchange: None,
            log_categories: Vec::new(),
            default_experiment: Some(DefaultExperimentDecl {
                start_time: Some(0.0),
                stop_time: Some(1.0),
                tolerance: None,
                step_size: Some(0.01),
            }),
            enumeration_types: vec![EnumerationType {
                name: "ProbeMode".to_owned(),
                description: "A test enumeration".to_owned(),
                items: vec![
                    EnumerationItem {
                        name: "first".to_owned(),
                        value: 1,
                        description: String::new(),
                    },
                    EnumerationItem {
                        name: "second".to_owned(),
                        value: 2,
                        description: String::new(),
                    },
                ],
            }],
        }
    }

    fn variables() -> &'static VariableTable<Self> {
        static TABLE: std::sync::OnceLock<VariableTable<Probe>> = std::sync::OnceLock::new();
        TABLE.get_or_init(|| {
            let mut t = VariableTable::new();
            t.real_parameter(
                "gain",
                "Output gain",
                Variability::Tunable,
                real(2.0).range(-10.0, 10.0),
                |m: &Probe| m.gain,
                |m, v| m.gain = v,
            );
            t.real_parameter(
                "discardAt",
                "Time from which a step is discarded",
                Variability::Fixed,
                real(1e9).unit_only("s"),
                |m: &Probe| m.discard_at,
                |m, v| m.discard_at = v,
            );
            t.real_parameter(
                "panicAt",
                "Time from which a step panics",
                Variability::Fixed,
                real(1e9).unit_only("s"),
                |m: &Probe| m.panic_at,
                |m, v| m.panic_at = v,
            );
            t.real_parameter(
                "solver.maxStep",
                "Longest sub-step",
                Variability::Fixed,
                real(0.001).unit_only("s").range(1e-6, 1.0),
                |m: &Probe| m.max_step,
                |m, v| m.max_step = v,
            );
            t.enumeration_parameter(
                "mode",
                "A test enumeration",
                "ProbeMode",
                1,
                |m: &Probe| m.mode,
                |m, v| m.mode = v,
            );
            t.boolean_parameter(
                "enabled",
                "Integrate at all",
                true,
                |m: &Probe| m.enabled,
                |m, v| m.enabled = v,
            );
            t.real_input(
                "rate",
                "Rate of the state",
                real(1.0).unit_only("m/s").range(-100.0, 100.0),
                |m: &Probe| m.rate,
                |m, v| m.rate = v,
            );
            t.real_output(
                "state",
                "Integral of rate",
                real_unset_m(),
                depends_on(&[]),
                |m: &Probe| m.state,
            );
            t.real_output(
                "output",
                "gain · rate",
                real_unset_m(),
                depends_on(&["rate"]),
                |m: &Probe| m.output,
            );
            t.boolean_output("running", "Integrating", depends_on(&[]), |m: &Probe| {
                m.enabled
            });
            t
        })
    }

    fn new() -> Self {
        Self {
            gain: 0.0,
            rate: 0.0,
            discard_at: 0.0,
            panic_at: 0.0,
            mode: 0,
            enabled: false,
            max_step: 0.0,
            state: 0.0,
            output: 0.0,
            steps: 0,
        }
    }

    fn initialize(&mut self, diagnostics: &mut dyn Diagnostics) -> Result<(), ModelError> {
        if self.gain == 0.0 {
            diagnostics.warning("gain is 0: the output stays 0");
        }
        Ok(())
    }

    fn max_substep(&self) -> f64 {
        self.max_step
    }

    fn advance(
        &mut self,
        time: f64,
        dt: f64,
        _diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError> {
        if time + dt > self.panic_at {
            panic!("probe told to panic at t = {}", self.panic_at);
        }
        if time + dt > self.discard_at + 1e-12 {
            return Err(ModelError::Discard(format!(
                "probe told to fail after t = {}",
                self.discard_at
            )));
        }
        if self.enabled {
            self.state += self.rate * dt;
        }
        self.steps += 1;
        Ok(())
    }

    fn update_outputs(&mut self) {
        self.output = self.gain * self.rate;
    }
}

fn real_unset_m() -> RealAttributes {
    real_unset().unit_only("m")
}
