//! The closed-loop system as an SSP 1.0 package: `ClosedLoopChassis.ssp` holds
//! `SystemStructure.ssd` (written here with quick-xml) and both FMUs under `resources/`.
//!
//! The connections are derived by name: every `LevelingController` input is named after the
//! `ForestryChassis` output it reads, every cylinder-velocity output after the chassis input it
//! drives. The chassis inputs that the controller does not drive (`drive.speed`,
//! `steering.angle`) are inputs of the system itself (system connectors connected to the chassis,
//! start values the chassis' own in a parameter binding of the system), so an importer can drive
//! the vehicle. The chassis component carries a parameter binding `legs.mode = external`, without
//! which it would ignore the controller; `legs.mode` is also a parameter of the system, bound the
//! same and connected to the chassis, for readers that apply no component binding. [`read_ssd`] parses a description back and [`check`]
//! verifies each connector against the FMUs' own model descriptions (existence, causality, type)
//! and every connection's direction (SSP 1.0, `ssd:Connection`).

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Write};

use modeldescription::{Causality, FmiModelDescription, RealAttributes, ScalarType};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::{Reader, Writer};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime};

use crate::describe::FmuDescription;

const SSD_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// The SSP type of a connector or parameter (the FMI 2.0 scalar types).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl Type {
    fn element(self) -> &'static str {
        match self {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
            Type::Enumeration => "Enumeration",
        }
    }

    fn from_element(name: &str) -> Option<Self> {
        Some(match name {
            "Real" => Type::Real,
            "Integer" => Type::Integer,
            "Boolean" => Type::Boolean,
            "String" => Type::String,
            "Enumeration" => Type::Enumeration,
            _ => return None,
        })
    }

    fn of_declaration(ty: &ScalarType) -> Self {
        match ty {
            ScalarType::Real(_) => Type::Real,
            ScalarType::Integer(_) => Type::Integer,
            ScalarType::Boolean(_) => Type::Boolean,
            ScalarType::String(_) => Type::String,
            ScalarType::Enumeration(_) => Type::Enumeration,
        }
    }

    fn of_variable(ty: &modeldescription::schema::VariableType) -> Self {
        use modeldescription::schema::VariableType as V;
        match ty {
            V::Real(_) => Type::Real,
            V::Integer(_) => Type::Integer,
            V::Boolean(_) => Type::Boolean,
            V::String(_) => Type::String,
            V::Enumeration(_) => Type::Enumeration,
        }
    }
}

/// A connector: the name of an FMU variable, its kind and its type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connector {
    pub name: String,
    /// `input`, `output`, `parameter` or `calculatedParameter` (SSP 1.0 §5.3.4).
    pub kind: String,
    pub ty: Option<Type>,
}

/// A parameter value bound inline to a component (`ssv:ParameterSet`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    /// The enumeration item's name.
    Enumeration(String),
}

impl Value {
    fn ty(&self) -> Type {
        match self {
            Value::Real(_) => Type::Real,
            Value::Integer(_) => Type::Integer,
            Value::Boolean(_) => Type::Boolean,
            Value::Enumeration(_) => Type::Enumeration,
        }
    }

    fn text(&self) -> String {
        match self {
            Value::Real(v) => format!("{v:?}"),
            Value::Integer(v) => v.to_string(),
            Value::Boolean(v) => v.to_string(),
            Value::Enumeration(v) => v.clone(),
        }
    }
}

/// One FMU in the system.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    pub name: String,
    /// `resources/<modelIdentifier>.fmu`.
    pub source: String,
    pub connectors: Vec<Connector>,
    pub parameters: Vec<(String, Value)>,
}

/// A directed connection from an output connector to an input connector, or from an input of the
/// system to an input of a component. An element `None` is the system itself (SSP 1.0 omits
/// `startElement` / `endElement` for the system's own connectors).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    pub start_element: Option<String>,
    pub start_connector: String,
    pub end_element: Option<String>,
    pub end_connector: String,
}

/// The system: its own connectors and their start values, components in their Gauss–Seidel
/// order, connections, default experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    pub name: String,
    /// The system's own connectors: the chassis inputs no component drives, and `legs.mode`.
    pub connectors: Vec<Connector>,
    /// Start values of the system's connectors (a parameter binding of the system).
    pub parameters: Vec<(String, Value)>,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub start_time: f64,
    pub stop_time: f64,
}

/// Component names in the SSD.
pub const CHASSIS: &str = "chassis";
pub const CONTROLLER: &str = "controller";

fn kind_of(causality: Causality) -> &'static str {
    match causality {
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        _ => "unspecified",
    }
}

fn source_of(description: &FmuDescription) -> String {
    format!("resources/{}.fmu", description.info.model_identifier)
}

/// The chassis in `legs.mode = external` and the controller, wired by name; the chassis inputs
/// the controller leaves free are inputs of the system, starting at the chassis' start values.
pub fn closed_loop(
    chassis: &FmuDescription,
    controller: &FmuDescription,
) -> Result<System, String> {
    let find =
        |d: &FmuDescription, name: &str| d.variables.iter().find(|v| v.name == name).cloned();
    let mut connections = Vec::new();
    let mut chassis_connectors = Vec::new();
    let mut controller_connectors = Vec::new();
    for variable in &controller.variables {
        let ty = Type::of_declaration(&variable.ty);
        let (wanted, from_chassis) = match variable.causality {
            Causality::Input => (Causality::Output, true),
            Causality::Output => (Causality::Input, false),
            _ => continue,
        };
        let Some(partner) = find(chassis, &variable.name) else {
            if from_chassis {
                return Err(format!(
                    "controller input {} has no chassis output of that name",
                    variable.name
                ));
            }
            continue; // a diagnostic output of the controller
        };
        if partner.causality != wanted || Type::of_declaration(&partner.ty) != ty {
            return Err(format!(
                "{}: the chassis variable is {:?} {:?}, the controller's {:?} {:?}",
                variable.name,
                partner.causality,
                Type::of_declaration(&partner.ty),
                variable.causality,
                ty
            ));
        }
        let connector = |causality| Connector {
            name: variable.name.clone(),
            kind: kind_of(causality).to_owned(),
            ty: Some(ty),
        };
        chassis_connectors.push(connector(partner.causality));
        controller_connectors.push(connector(variable.causality));
        let (start, end) = if from_chassis {
            (CHASSIS, CONTROLLER)
        } else {
            (CONTROLLER, CHASSIS)
        };
        connections.push(Connection {
            start_element: Some(start.to_owned()),
            start_connector: variable.name.clone(),
            end_element: Some(end.to_owned()),
            end_connector: variable.name.clone(),
        });
    }
    let mut system_connectors = Vec::new();
    let mut system_parameters = Vec::new();
    for variable in &chassis.variables {
        let driven = connections
            .iter()
            .any(|c| c.end_element.as_deref() == Some(CHASSIS) && c.end_connector == variable.name);
        if variable.causality != Causality::Input || driven {
            continue;
        }
        let ScalarType::Real(attributes) = &variable.ty else {
            return Err(format!(
                "free chassis input {} is not Real: the system exposes Real inputs only",
                variable.name
            ));
        };
        let connector = Connector {
            name: variable.name.clone(),
            kind: kind_of(Causality::Input).to_owned(),
            ty: Some(Type::Real),
        };
        chassis_connectors.push(connector.clone());
        system_connectors.push(connector);
        if let Some(start) = attributes.start {
            system_parameters.push((variable.name.clone(), Value::Real(start)));
        }
        connections.push(Connection {
            start_element: None,
            start_connector: variable.name.clone(),
            end_element: Some(CHASSIS.to_owned()),
            end_connector: variable.name.clone(),
        });
    }
    let legs_mode = "legs.mode";
    let Some(mode) = find(chassis, legs_mode) else {
        return Err("the chassis has no legs.mode parameter".to_owned());
    };
    let mode_connector = Connector {
        name: legs_mode.to_owned(),
        kind: kind_of(mode.causality).to_owned(),
        ty: None,
    };
    chassis_connectors.push(mode_connector.clone());
    // legs.mode is also a parameter of the system, bound to `external` there and connected to the
    // chassis: a reader that applies no component binding (FMU Manipulation Toolbox 2.0) then
    // still shows it as a parameter of the system for the user to set (docs/controller.md).
    system_connectors.push(mode_connector);
    system_parameters.push((
        legs_mode.to_owned(),
        Value::Enumeration("external".to_owned()),
    ));
    connections.push(Connection {
        start_element: None,
        start_connector: legs_mode.to_owned(),
        end_element: Some(CHASSIS.to_owned()),
        end_connector: legs_mode.to_owned(),
    });
    // scanner.range: the controller's preview must file the scans where the chassis' scanner
    // takes them, so one parameter of the system (the chassis' start value) drives both.
    let range = "scanner.range";
    let (Some(chassis_range), Some(_)) = (find(chassis, range), find(controller, range)) else {
        return Err("the chassis or the controller has no scanner.range parameter".to_owned());
    };
    let ScalarType::Real(RealAttributes {
        start: Some(range_start),
        ..
    }) = &chassis_range.ty
    else {
        return Err("the chassis' scanner.range is not a Real with a start value".to_owned());
    };
    let range_connector = Connector {
        name: range.to_owned(),
        kind: kind_of(chassis_range.causality).to_owned(),
        ty: Some(Type::Real),
    };
    chassis_connectors.push(range_connector.clone());
    controller_connectors.push(range_connector.clone());
    system_connectors.push(range_connector);
    system_parameters.push((range.to_owned(), Value::Real(*range_start)));
    for element in [CHASSIS, CONTROLLER] {
        connections.push(Connection {
            start_element: None,
            start_connector: range.to_owned(),
            end_element: Some(element.to_owned()),
            end_connector: range.to_owned(),
        });
    }
    let experiment = chassis.info.default_experiment.as_ref();
    Ok(System {
        name: "ClosedLoopChassis".to_owned(),
        connectors: system_connectors,
        parameters: system_parameters,
        components: vec![
            Component {
                name: CHASSIS.to_owned(),
                source: source_of(chassis),
                connectors: chassis_connectors,
                parameters: vec![(
                    legs_mode.to_owned(),
                    Value::Enumeration("external".to_owned()),
                )],
            },
            Component {
                name: CONTROLLER.to_owned(),
                source: source_of(controller),
                connectors: controller_connectors,
                parameters: Vec::new(),
            },
        ],
        connections,
        start_time: experiment.and_then(|e| e.start_time).unwrap_or(0.0),
        stop_time: experiment.and_then(|e| e.stop_time).unwrap_or(15.0),
    })
}

type XmlResult = std::io::Result<()>;

fn start(writer: &mut Writer<Vec<u8>>, element: BytesStart) -> XmlResult {
    writer.write_event(Event::Start(element))
}

fn end(writer: &mut Writer<Vec<u8>>, name: &str) -> XmlResult {
    writer.write_event(Event::End(BytesEnd::new(name)))
}

fn empty(writer: &mut Writer<Vec<u8>>, element: BytesStart) -> XmlResult {
    writer.write_event(Event::Empty(element))
}

fn element<'a>(name: &'a str, attributes: &[(&'a str, &'a str)]) -> BytesStart<'a> {
    let mut element = BytesStart::new(name);
    for attribute in attributes {
        element.push_attribute(*attribute);
    }
    element
}

fn write_connectors(writer: &mut Writer<Vec<u8>>, connectors: &[Connector]) -> XmlResult {
    start(writer, element("ssd:Connectors", &[]))?;
    for connector in connectors {
        let attributes = [
            ("name", connector.name.as_str()),
            ("kind", connector.kind.as_str()),
        ];
        match connector.ty {
            // Enumeration connectors would need an SSD-level enumeration: leave their type to the FMU.
            Some(ty) if ty != Type::Enumeration => {
                start(writer, element("ssd:Connector", &attributes))?;
                empty(writer, element(&format!("ssc:{}", ty.element()), &[]))?;
                end(writer, "ssd:Connector")?;
            }
            _ => empty(writer, element("ssd:Connector", &attributes))?,
        }
    }
    end(writer, "ssd:Connectors")
}

/// An inline `ssd:ParameterBindings` of the system or a component `owner` (the names are the
/// owner's variables, or for the system its connectors, SSP 1.0 `ssd:ParameterBinding`).
fn write_parameters(
    writer: &mut Writer<Vec<u8>>,
    owner: &str,
    parameters: &[(String, Value)],
) -> XmlResult {
    if parameters.is_empty() {
        return Ok(());
    }
    start(writer, element("ssd:ParameterBindings", &[]))?;
    start(writer, element("ssd:ParameterBinding", &[]))?;
    start(writer, element("ssd:ParameterValues", &[]))?;
    let set_name = format!("{owner} parameters");
    start(
        writer,
        element(
            "ssv:ParameterSet",
            &[
                ("version", "1.0"),
                ("name", set_name.as_str()),
                ("xmlns:ssv", SSV_NS),
            ],
        ),
    )?;
    start(writer, element("ssv:Parameters", &[]))?;
    for (name, value) in parameters {
        start(writer, element("ssv:Parameter", &[("name", name.as_str())]))?;
        let text = value.text();
        empty(
            writer,
            element(
                &format!("ssv:{}", value.ty().element()),
                &[("value", text.as_str())],
            ),
        )?;
        end(writer, "ssv:Parameter")?;
    }
    end(writer, "ssv:Parameters")?;
    end(writer, "ssv:ParameterSet")?;
    end(writer, "ssd:ParameterValues")?;
    end(writer, "ssd:ParameterBinding")?;
    end(writer, "ssd:ParameterBindings")
}

fn write_system(writer: &mut Writer<Vec<u8>>, system: &System) -> XmlResult {
    writer.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    start(
        writer,
        element(
            "ssd:SystemStructureDescription",
            &[
                ("xmlns:ssd", SSD_NS),
                ("xmlns:ssc", SSC_NS),
                ("version", "1.0"),
                ("name", system.name.as_str()),
                ("generationTool", "tools ssp (FC-3DOF&LW FMUs)"),
            ],
        ),
    )?;
    start(
        writer,
        element("ssd:System", &[("name", system.name.as_str())]),
    )?;
    // TElement's order: Connectors, (ElementGeometry), ParameterBindings; then TSystem's Elements.
    if !system.connectors.is_empty() {
        write_connectors(writer, &system.connectors)?;
    }
    write_parameters(writer, &system.name, &system.parameters)?;
    start(writer, element("ssd:Elements", &[]))?;
    for component in &system.components {
        start(
            writer,
            element(
                "ssd:Component",
                &[
                    ("name", component.name.as_str()),
                    ("type", "application/x-fmu-sharedlibrary"),
                    ("source", component.source.as_str()),
                ],
            ),
        )?;
        write_connectors(writer, &component.connectors)?;
        write_parameters(writer, &component.name, &component.parameters)?;
        end(writer, "ssd:Component")?;
    }
    end(writer, "ssd:Elements")?;
    start(writer, element("ssd:Connections", &[]))?;
    for c in &system.connections {
        let mut attributes = Vec::new();
        if let Some(start_element) = &c.start_element {
            attributes.push(("startElement", start_element.as_str()));
        }
        attributes.push(("startConnector", c.start_connector.as_str()));
        if let Some(end_element) = &c.end_element {
            attributes.push(("endElement", end_element.as_str()));
        }
        attributes.push(("endConnector", c.end_connector.as_str()));
        empty(writer, element("ssd:Connection", &attributes))?;
    }
    end(writer, "ssd:Connections")?;
    end(writer, "ssd:System")?;
    let (start_time, stop_time) = (system.start_time.to_string(), system.stop_time.to_string());
    empty(
        writer,
        element(
            "ssd:DefaultExperiment",
            &[
                ("startTime", start_time.as_str()),
                ("stopTime", stop_time.as_str()),
            ],
        ),
    )?;
    end(writer, "ssd:SystemStructureDescription")
}

/// `SystemStructure.ssd` for `system`.
pub fn ssd_xml(system: &System) -> Result<String, String> {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    write_system(&mut writer, system).map_err(|e| format!("cannot write the SSD: {e}"))?;
    String::from_utf8(writer.into_inner()).map_err(|e| format!("the SSD is not UTF-8: {e}"))
}

/// The `.ssp` archive: the SSD and the FMU archives (`(source path, bytes)`), stored as they are
/// (an FMU is already compressed), with a fixed timestamp so that equal inputs give equal bytes.
pub fn ssp_bytes(ssd: &str, fmus: &[(String, Vec<u8>)]) -> Result<Vec<u8>, String> {
    let timestamp = DateTime::from_date_and_time(2018, 1, 1, 0, 0, 0)
        .map_err(|e| format!("bad archive timestamp: {e}"))?;
    let options = |method| {
        SimpleFileOptions::default()
            .compression_method(method)
            .last_modified_time(timestamp)
            .unix_permissions(0o644)
    };
    let mut writer = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let mut add = |name: &str, bytes: &[u8], method| -> Result<(), String> {
        writer
            .start_file(name, options(method))
            .map_err(|e| format!("zip: cannot add {name}: {e}"))?;
        writer
            .write_all(bytes)
            .map_err(|e| format!("zip: cannot write {name}: {e}"))
    };
    add(
        "SystemStructure.ssd",
        ssd.as_bytes(),
        CompressionMethod::Deflated,
    )?;
    for (name, bytes) in fmus {
        add(name, bytes, CompressionMethod::Stored)?;
    }
    let cursor = writer
        .finish()
        .map_err(|e| format!("zip: cannot finish the archive: {e}"))?;
    Ok(cursor.into_inner())
}

fn attribute(element: &BytesStart, name: &str) -> Result<Option<String>, String> {
    match element.try_get_attribute(name) {
        Ok(Some(value)) => value
            .unescape_value()
            .map(|v| Some(v.into_owned()))
            .map_err(|e| format!("attribute {name}: {e}")),
        Ok(None) => Ok(None),
        Err(e) => Err(format!("attribute {name}: {e}")),
    }
}

fn required(element: &BytesStart, name: &str) -> Result<String, String> {
    let tag = String::from_utf8_lossy(element.name().as_ref()).into_owned();
    attribute(element, name)?.ok_or_else(|| format!("<{tag}> has no {name} attribute"))
}

fn local_name(element: &BytesStart) -> String {
    String::from_utf8_lossy(element.local_name().as_ref()).into_owned()
}

/// Parses a `SystemStructure.ssd` back (components, connectors, parameter bindings, connections).
pub fn read_ssd(xml: &str) -> Result<System, String> {
    let mut reader = Reader::from_str(xml);
    let mut system = System {
        name: String::new(),
        connectors: Vec::new(),
        parameters: Vec::new(),
        components: Vec::new(),
        connections: Vec::new(),
        start_time: 0.0,
        stop_time: 0.0,
    };
    let mut stack: Vec<String> = Vec::new();
    let mut parameter: Option<String> = None;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("SSD at byte {}: {e}", reader.buffer_position()))?;
        let (element, is_start) = match &event {
            Event::Start(e) => (e, true),
            Event::Empty(e) => (e, false),
            Event::End(_) => {
                stack.pop();
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = local_name(element);
        let parent = stack.last().map(String::as_str);
        // Connectors and parameter bindings belong to the innermost open component, else to the
        // system.
        let in_component = stack.iter().any(|open| open == "Component");
        match (name.as_str(), parent) {
            ("SystemStructureDescription", _) => {
                if attribute(element, "version")?.as_deref() != Some("1.0") {
                    return Err("the SSD is not version 1.0".to_owned());
                }
                system.name = required(element, "name")?;
            }
            ("Component", _) => system.components.push(Component {
                name: required(element, "name")?,
                source: required(element, "source")?,
                connectors: Vec::new(),
                parameters: Vec::new(),
            }),
            ("Connector", _) => {
                let connector = Connector {
                    name: required(element, "name")?,
                    kind: required(element, "kind")?,
                    ty: None,
                };
                if !in_component {
                    system.connectors.push(connector);
                } else if let Some(component) = system.components.last_mut() {
                    component.connectors.push(connector);
                }
            }
            (ty, Some("Connector")) => {
                let connector = if in_component {
                    system
                        .components
                        .last_mut()
                        .and_then(|c| c.connectors.last_mut())
                } else {
                    system.connectors.last_mut()
                };
                if let Some(connector) = connector {
                    connector.ty = Type::from_element(ty);
                }
            }
            ("Parameter", _) => parameter = Some(required(element, "name")?),
            (ty, Some("Parameter")) => {
                let value = required(element, "value")?;
                let parsed = match ty {
                    "Real" => Value::Real(value.parse().map_err(|e| format!("{value}: {e}"))?),
                    "Integer" => {
                        Value::Integer(value.parse().map_err(|e| format!("{value}: {e}"))?)
                    }
                    "Boolean" => Value::Boolean(value == "true" || value == "1"),
                    _ => Value::Enumeration(value),
                };
                if let Some(name) = parameter.take() {
                    if !in_component {
                        system.parameters.push((name, parsed));
                    } else if let Some(component) = system.components.last_mut() {
                        component.parameters.push((name, parsed));
                    }
                }
            }
            ("Connection", _) => system.connections.push(Connection {
                start_element: attribute(element, "startElement")?,
                start_connector: required(element, "startConnector")?,
                end_element: attribute(element, "endElement")?,
                end_connector: required(element, "endConnector")?,
            }),
            ("DefaultExperiment", _) => {
                let time = |name| -> Result<f64, String> {
                    attribute(element, name)?
                        .map(|v| v.parse::<f64>().map_err(|e| format!("{name} = {v}: {e}")))
                        .unwrap_or(Ok(0.0))
                };
                system.start_time = time("startTime")?;
                system.stop_time = time("stopTime")?;
            }
            _ => {}
        }
        if is_start {
            stack.push(name);
        }
    }
    Ok(system)
}

/// Every problem of `system` against the model descriptions of its FMUs (keyed by `source`):
/// unknown components or variables, a connector's kind that is not its variable's causality, a
/// connector or parameter type that is not its variable's, a start value of the system that
/// names no system connector or has another type, connections between connectors that do not
/// exist or that run the wrong way (SSP 1.0 `ssd:Connection`: between two elements, or two
/// connectors of the system, from an output to an input; between the system and an element,
/// connectors of the same kind, input or parameter into the element or output out of it), an input driven
/// twice, and an FMU input that nothing drives (an importer could not set it). Empty when all is
/// well.
pub fn check(system: &System, descriptions: &BTreeMap<String, FmiModelDescription>) -> Vec<String> {
    let mut problems = Vec::new();
    // (element, connector) → (kind, type); element `None` is the system.
    let mut connectors: BTreeMap<(Option<String>, String), (String, Option<Type>)> =
        BTreeMap::new();
    let mut fmu_inputs = Vec::new();
    for connector in &system.connectors {
        connectors.insert(
            (None, connector.name.clone()),
            (connector.kind.clone(), connector.ty),
        );
    }
    for (name, value) in &system.parameters {
        match system.connectors.iter().find(|c| &c.name == name) {
            None => problems.push(format!(
                "system start value {name}: the system has no such connector"
            )),
            Some(c) if c.ty.is_some_and(|ty| ty != value.ty()) => problems.push(format!(
                "system start value {name}: {:?} for a {:?} connector",
                value.ty(),
                c.ty
            )),
            Some(_) => {}
        }
    }
    for component in &system.components {
        let Some(description) = descriptions.get(&component.source) else {
            problems.push(format!("{}: no FMU {}", component.name, component.source));
            continue;
        };
        let variables = &description.model_variables.variables;
        let variable = |name: &str| variables.iter().find(|v| v.name == name);
        fmu_inputs.extend(
            variables
                .iter()
                .filter(|v| v.causality == Causality::Input)
                .map(|v| (component.name.clone(), v.name.clone())),
        );
        for connector in &component.connectors {
            let Some(v) = variable(&connector.name) else {
                problems.push(format!(
                    "{}.{}: no such variable",
                    component.name, connector.name
                ));
                continue;
            };
            if kind_of(v.causality) != connector.kind {
                problems.push(format!(
                    "{}.{}: connector kind {} but causality {:?}",
                    component.name, connector.name, connector.kind, v.causality
                ));
            }
            if let Some(ty) = connector.ty {
                if ty != Type::of_variable(&v.ty) {
                    problems.push(format!(
                        "{}.{}: connector type {ty:?} but the variable is {:?}",
                        component.name,
                        connector.name,
                        Type::of_variable(&v.ty)
                    ));
                }
            }
            connectors.insert(
                (Some(component.name.clone()), connector.name.clone()),
                (connector.kind.clone(), Some(Type::of_variable(&v.ty))),
            );
        }
        for (name, value) in &component.parameters {
            match variable(name) {
                None => problems.push(format!("{}.{name}: no such parameter", component.name)),
                Some(v) if v.causality != Causality::Parameter => problems.push(format!(
                    "{}.{name}: bound as a parameter but its causality is {:?}",
                    component.name, v.causality
                )),
                Some(v) if Type::of_variable(&v.ty) != value.ty() => problems.push(format!(
                    "{}.{name}: bound as {:?}, the variable is {:?}",
                    component.name,
                    value.ty(),
                    Type::of_variable(&v.ty)
                )),
                Some(_) => {}
            }
        }
    }
    let label = |element: &Option<String>, connector: &str| match element {
        Some(element) => format!("{element}.{connector}"),
        None => format!("{}.{connector} (system)", system.name),
    };
    for c in &system.connections {
        let start = connectors.get(&(c.start_element.clone(), c.start_connector.clone()));
        let end = connectors.get(&(c.end_element.clone(), c.end_connector.clone()));
        let kinds = (
            start.map(|(kind, _)| kind.as_str()),
            end.map(|(kind, _)| kind.as_str()),
        );
        let direction_ok = match (c.start_element.is_some(), c.end_element.is_some()) {
            (false, true) => {
                matches!(kinds, (Some(a), Some(b)) if a == b && (a == "input" || a == "parameter"))
            }
            (true, false) => kinds == (Some("output"), Some("output")),
            _ => kinds == (Some("output"), Some("input")),
        };
        if !direction_ok {
            problems.push(format!(
                "connection {} -> {}: start is {:?}, end is {:?} (want an output into an input, or the system's \
                 input into an element's input)",
                label(&c.start_element, &c.start_connector),
                label(&c.end_element, &c.end_connector),
                kinds.0,
                kinds.1
            ));
        }
        if let (Some((_, Some(a))), Some((_, Some(b)))) = (start, end) {
            if a != b {
                problems.push(format!(
                    "connection {} -> {}: {a:?} into {b:?}",
                    label(&c.start_element, &c.start_connector),
                    label(&c.end_element, &c.end_connector)
                ));
            }
        }
    }
    let mut inputs: BTreeMap<(Option<String>, String), usize> = BTreeMap::new();
    for c in &system.connections {
        *inputs
            .entry((c.end_element.clone(), c.end_connector.clone()))
            .or_insert(0) += 1;
    }
    for ((element, connector), count) in &inputs {
        if *count > 1 {
            problems.push(format!(
                "{} is driven by {count} connections",
                label(element, connector)
            ));
        }
    }
    for (element, name) in fmu_inputs {
        if !inputs.contains_key(&(Some(element.clone()), name.clone())) {
            problems.push(format!(
                "{element}.{name}: an input of the FMU that no connection drives (neither a component nor \
                 the system's inputs)"
            ));
        }
    }
    problems
}

/// Reads an `.ssp` archive: the parsed SSD and the model description of every FMU it holds.
pub fn read_ssp(bytes: &[u8]) -> Result<(System, BTreeMap<String, FmiModelDescription>), String> {
    let mut archive =
        zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| format!("not a zip archive: {e}"))?;
    let mut ssd = String::new();
    archive
        .by_name("SystemStructure.ssd")
        .map_err(|e| format!("no SystemStructure.ssd: {e}"))?
        .read_to_string(&mut ssd)
        .map_err(|e| format!("SystemStructure.ssd: {e}"))?;
    let system = read_ssd(&ssd)?;
    let mut descriptions = BTreeMap::new();
    for component in &system.components {
        let mut fmu = Vec::new();
        archive
            .by_name(&component.source)
            .map_err(|e| format!("{}: {e}", component.source))?
            .read_to_end(&mut fmu)
            .map_err(|e| format!("{}: {e}", component.source))?;
        let mut inner = zip::ZipArchive::new(Cursor::new(fmu))
            .map_err(|e| format!("{} is not a zip archive: {e}", component.source))?;
        let mut xml = String::new();
        inner
            .by_name("modelDescription.xml")
            .map_err(|e| format!("{}: no modelDescription.xml: {e}", component.source))?
            .read_to_string(&mut xml)
            .map_err(|e| format!("{}: {e}", component.source))?;
        let description = modeldescription::from_xml(&xml)
            .map_err(|e| format!("{}: modelDescription.xml: {e}", component.source))?;
        descriptions.insert(component.source.clone(), description);
    }
    Ok((system, descriptions))
}

/// `tools ssp`: writes `<fmu_dir>/ClosedLoopChassis.ssp` from the packaged `ForestryChassis.fmu`
/// and `LevelingController.fmu` (run `tools build` first), reads it back and checks it. Returns
/// a summary for the terminal.
pub fn write_closed_loop(fmu_dir: &std::path::Path) -> Result<String, String> {
    use fmu::fmus::forestry_chassis::ForestryChassis;
    use fmu::fmus::leveling_controller::LevelingController;
    let chassis = crate::describe::describe::<ForestryChassis>()?;
    let controller = crate::describe::describe::<LevelingController>()?;
    let system = closed_loop(&chassis, &controller)?;
    let mut fmus = Vec::new();
    for description in [&chassis, &controller] {
        let id = &description.info.model_identifier;
        let path = fmu_dir.join(format!("{id}.fmu"));
        let bytes = std::fs::read(&path).map_err(|e| {
            format!(
                "cannot read {} ({e}); run `tools build` first",
                path.display()
            )
        })?;
        fmus.push((source_of(description), bytes));
    }
    let xml = ssd_xml(&system)?;
    let bytes = ssp_bytes(&xml, &fmus)?;
    let (back, descriptions) = read_ssp(&bytes)?;
    for description in [&chassis, &controller] {
        let packaged = descriptions
            .get(&source_of(description))
            .map(|d| d.guid.as_str());
        if packaged != Some(description.guid.as_str()) {
            return Err(format!(
                "{}.fmu is stale (GUID {packaged:?}, the adapter says {}); run `tools build`",
                description.info.model_identifier, description.guid
            ));
        }
    }
    let problems = check(&back, &descriptions);
    if !problems.is_empty() {
        return Err(format!(
            "the SSP does not check:\n  {}",
            problems.join("\n  ")
        ));
    }
    let path = fmu_dir.join(format!("{}.ssp", system.name));
    std::fs::write(&path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(format!(
        "{}: {} components, {} connections, system connectors {}, {} bytes; read back and checked against both \
         model descriptions",
        path.display(),
        back.components.len(),
        back.connections.len(),
        back.connectors
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        bytes.len()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::describe::describe;
    use fmu::fmus::forestry_chassis::ForestryChassis;
    use fmu::fmus::leveling_controller::LevelingController;

    fn descriptions() -> (FmuDescription, FmuDescription) {
        match (
            describe::<ForestryChassis>(),
            describe::<LevelingController>(),
        ) {
            (Ok(a), Ok(b)) => (a, b),
            (a, b) => panic!("{:?} {:?}", a.err(), b.err()),
        }
    }

    /// The chassis' port inputs (issue 14), free in the closed loop: inputs of the system.
    const PORT_INPUTS: [&str; 20] = [
        "crane.force.x",
        "crane.force.y",
        "crane.force.z",
        "crane.torque.x",
        "crane.torque.y",
        "crane.torque.z",
        "wheel[1].driveTorque",
        "wheel[2].driveTorque",
        "wheel[3].driveTorque",
        "wheel[4].driveTorque",
        "wheel[5].driveTorque",
        "wheel[6].driveTorque",
        "leg[1].liftCylinder.appliedForce",
        "leg[1].dropCylinder.appliedForce",
        "leg[2].liftCylinder.appliedForce",
        "leg[2].dropCylinder.appliedForce",
        "leg[3].liftCylinder.appliedForce",
        "leg[3].dropCylinder.appliedForce",
        "leg[4].liftCylinder.appliedForce",
        "leg[4].dropCylinder.appliedForce",
    ];

    fn parsed(description: &FmuDescription) -> FmiModelDescription {
        match modeldescription::from_xml(&description.model_description_xml) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn every_controller_input_and_cylinder_output_is_connected_by_name() {
        let (chassis, controller) = descriptions();
        let system = match closed_loop(&chassis, &controller) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let inputs = controller
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .count();
        // 5 attitude/velocity inputs, 8 cylinder lengths, distance, speed and the 32 terrain-
        // scanner heights (issue 18); 8 velocity outputs; the system's drive.speed,
        // steering.angle, the 20 port inputs of issue 14 and legs.mode into the chassis; the
        // system's scanner.range into both.
        assert_eq!(inputs, 15 + 32);
        assert_eq!(
            system.connections.len(),
            inputs + 8 + 3 + PORT_INPUTS.len() + 2
        );
        for c in &system.connections {
            assert_eq!(c.start_connector, c.end_connector);
        }
    }

    #[test]
    fn the_free_chassis_inputs_and_legs_mode_are_connectors_of_the_system() {
        let (chassis, controller) = descriptions();
        let Ok(system) = closed_loop(&chassis, &controller) else {
            panic!("system")
        };
        let connectors: Vec<(&str, &str, Option<Type>)> = system
            .connectors
            .iter()
            .map(|c| (c.name.as_str(), c.kind.as_str(), c.ty))
            .collect();
        let mut expected = vec![
            ("drive.speed", "input", Some(Type::Real)),
            ("steering.angle", "input", Some(Type::Real)),
        ];
        expected.extend(PORT_INPUTS.map(|name| (name, "input", Some(Type::Real))));
        expected.push(("legs.mode", "parameter", None));
        expected.push(("scanner.range", "parameter", Some(Type::Real)));
        assert_eq!(connectors, expected);
        let names = connectors.iter().map(|c| c.0);
        // Start values: the chassis' own (the P runs' 0.42 m/s, straight ahead), and the legs
        // driven by the controller.
        let mut expected_parameters = vec![
            ("drive.speed".to_owned(), Value::Real(0.42)),
            ("steering.angle".to_owned(), Value::Real(0.0)),
        ];
        expected_parameters.extend(PORT_INPUTS.map(|name| (name.to_owned(), Value::Real(0.0))));
        expected_parameters.push((
            "legs.mode".to_owned(),
            Value::Enumeration("external".to_owned()),
        ));
        expected_parameters.push((
            "scanner.range".to_owned(),
            Value::Real(fmu::model::chassis::DEFAULT_SCANNER_RANGE),
        ));
        assert_eq!(system.parameters, expected_parameters);
        for name in names {
            assert!(system.connections.contains(&Connection {
                start_element: None,
                start_connector: name.to_owned(),
                end_element: Some(CHASSIS.to_owned()),
                end_connector: name.to_owned(),
            }));
        }
        let xml = match ssd_xml(&system) {
            Ok(x) => x,
            Err(e) => panic!("{e}"),
        };
        assert!(
            xml.contains(r#"<ssd:Connection startConnector="drive.speed" endElement="chassis" endConnector="drive.speed"/>"#),
            "{xml}"
        );
    }

    #[test]
    fn the_check_finds_an_undriven_input_and_a_bad_start_value() {
        let (chassis, controller) = descriptions();
        let Ok(mut system) = closed_loop(&chassis, &controller) else {
            panic!("system")
        };
        let mut map = BTreeMap::new();
        map.insert(source_of(&chassis), parsed(&chassis));
        map.insert(source_of(&controller), parsed(&controller));
        // The SSP as it was before issue 19: drive.speed neither connected nor exposed.
        system
            .connections
            .retain(|c| c.end_connector != "drive.speed");
        system
            .parameters
            .push(("drive.sped".to_owned(), Value::Real(1.0)));
        system.parameters[1].1 = Value::Boolean(true);
        let problems = check(&system, &map);
        let has = |text: &str| problems.iter().any(|p| p.contains(text));
        assert!(
            has("chassis.drive.speed: an input of the FMU that no connection drives"),
            "{problems:?}"
        );
        assert!(
            has("drive.sped: the system has no such connector"),
            "{problems:?}"
        );
        assert!(
            has("steering.angle: Boolean for a Some(Real) connector"),
            "{problems:?}"
        );
        assert_eq!(problems.len(), 3, "{problems:?}");
    }

    /// The value an element's parameter `name` receives from the system: the system's binding
    /// of the connector connected to it.
    fn bound_to(system: &System, element: &str, name: &str) -> Option<Value> {
        let connection = system.connections.iter().find(|c| {
            c.start_element.is_none()
                && c.end_element.as_deref() == Some(element)
                && c.end_connector == name
        })?;
        let (_, value) = system
            .parameters
            .iter()
            .find(|(bound, _)| *bound == connection.start_connector)?;
        Some(value.clone())
    }

    #[test]
    fn a_changed_scanner_range_reaches_the_chassis_and_the_controller() {
        let (chassis, controller) = descriptions();
        let Ok(mut system) = closed_loop(&chassis, &controller) else {
            panic!("system")
        };
        for element in [CHASSIS, CONTROLLER] {
            assert_eq!(
                bound_to(&system, element, "scanner.range"),
                Some(Value::Real(fmu::model::chassis::DEFAULT_SCANNER_RANGE)),
                "{element}"
            );
        }
        let Some((_, range)) = system
            .parameters
            .iter_mut()
            .find(|(name, _)| name == "scanner.range")
        else {
            panic!("no scanner.range binding")
        };
        *range = Value::Real(12.0);
        // Through the SSD as written and read back, checked against both FMUs.
        let back = match ssd_xml(&system).and_then(|xml| read_ssd(&xml)) {
            Ok(back) => back,
            Err(e) => panic!("{e}"),
        };
        let mut map = BTreeMap::new();
        map.insert(source_of(&chassis), parsed(&chassis));
        map.insert(source_of(&controller), parsed(&controller));
        assert_eq!(check(&back, &map), Vec::<String>::new());
        for element in [CHASSIS, CONTROLLER] {
            assert_eq!(
                bound_to(&back, element, "scanner.range"),
                Some(Value::Real(12.0)),
                "{element}"
            );
        }
    }

    #[test]
    fn the_ssd_round_trips_and_checks_clean() {
        let (chassis, controller) = descriptions();
        let system = match closed_loop(&chassis, &controller) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let xml = match ssd_xml(&system) {
            Ok(x) => x,
            Err(e) => panic!("{e}"),
        };
        let back = match read_ssd(&xml) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(back, system);
        let mut map = BTreeMap::new();
        map.insert(source_of(&chassis), parsed(&chassis));
        map.insert(source_of(&controller), parsed(&controller));
        assert_eq!(check(&back, &map), Vec::<String>::new());
    }

    #[test]
    fn the_check_finds_wrong_kinds_types_names_and_directions() {
        let (chassis, controller) = descriptions();
        let Ok(mut system) = closed_loop(&chassis, &controller) else {
            panic!("system")
        };
        let mut map = BTreeMap::new();
        map.insert(source_of(&chassis), parsed(&chassis));
        map.insert(source_of(&controller), parsed(&controller));
        let chassis_connectors = &mut system.components[0].connectors;
        chassis_connectors[0].kind = "input".to_owned();
        chassis_connectors[1].ty = Some(Type::Boolean);
        chassis_connectors[2].name = "rearFrame.nonsense".to_owned();
        let reversed = system.connections[3].clone();
        system.connections.push(Connection {
            start_element: reversed.end_element,
            start_connector: reversed.end_connector,
            end_element: reversed.start_element,
            end_connector: reversed.start_connector,
        });
        system.components[0].parameters[0].1 = Value::Real(1.0);
        let problems = check(&system, &map);
        let has = |text: &str| problems.iter().any(|p| p.contains(text));
        assert!(has("connector kind input"), "{problems:?}");
        assert!(has("connector type Boolean"), "{problems:?}");
        assert!(has("rearFrame.nonsense: no such variable"), "{problems:?}");
        assert!(has("want an output into an input"), "{problems:?}");
        assert!(has("legs.mode: bound as Real"), "{problems:?}");
    }

    #[test]
    fn the_archive_holds_the_ssd_and_the_fmus() {
        let (chassis, controller) = descriptions();
        let Ok(system) = closed_loop(&chassis, &controller) else {
            panic!("system")
        };
        let Ok(xml) = ssd_xml(&system) else {
            panic!("xml")
        };
        // Stand-in FMUs: archives holding only their model descriptions.
        let fmu = |d: &FmuDescription| {
            let files = vec![(
                "modelDescription.xml".to_owned(),
                d.model_description_xml.clone().into_bytes(),
            )];
            match crate::package::zip_bytes(&files) {
                Ok(bytes) => (source_of(d), bytes),
                Err(e) => panic!("{e}"),
            }
        };
        let Ok(bytes) = ssp_bytes(&xml, &[fmu(&chassis), fmu(&controller)]) else {
            panic!("ssp")
        };
        let Ok((back, descriptions)) = read_ssp(&bytes) else {
            panic!("read")
        };
        assert_eq!(back, system);
        assert_eq!(descriptions.len(), 2);
        assert!(check(&back, &descriptions).is_empty());
    }
}
