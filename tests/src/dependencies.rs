//! `<ModelStructure>` as an importer reads it from `modelDescription.xml` (independently of the
//! project's `modeldescription` crate), and the algebraic-loop check of coupled FMUs a master
//! makes with it.
//!
//! A master that couples FMU A's output to FMU B's input and B's output back to A's input has an
//! algebraic loop when, following declared direct dependencies (input → output within an FMU)
//! and connections (output → input between FMUs), it comes back to where it started: it must
//! then iterate within a communication point (FMI 2.0 section 2.2.8, `<Outputs>`), or at
//! initialization with the `<InitialUnknowns>` dependencies. [`algebraic_loop`] finds such a
//! cycle; [`connections_by_name`] wires two FMUs as the project's tools do (an output feeds the
//! input of the same name: `tools/src/leveling.rs`, `tools/python/closed_loop.py`);
//! [`check_no_algebraic_loop`] does both for a pair of FMUs in both phases.

use std::collections::{BTreeMap, BTreeSet};

use crate::description::{ModelDescription, ModelVariable};

/// Which `<ModelStructure>` list the dependencies come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// `<Outputs>`: direct dependencies at a communication point.
    CommunicationPoint,
    /// `<InitialUnknowns>`: dependencies in Initialization Mode.
    Initialization,
}

/// The declared dependencies of one unknown: `None` when the attribute is absent ("depends on
/// every known"), otherwise the names of the knowns listed.
pub type Declared = Option<BTreeSet<String>>;

/// The `<Outputs>` and `<InitialUnknowns>` of one model description, by variable name.
#[derive(Debug, Clone, Default)]
pub struct Structure {
    pub outputs: BTreeMap<String, Declared>,
    pub initial_unknowns: BTreeMap<String, Declared>,
}

impl Structure {
    /// Reads `<ModelStructure>`; indices are 1-based positions in `<ModelVariables>`.
    pub fn of(description: &ModelDescription) -> Result<Self, String> {
        let structure = description
            .root
            .child("ModelStructure")
            .ok_or("no <ModelStructure>")?;
        let name_of = |index: &str| -> Result<String, String> {
            let position: usize = index
                .trim()
                .parse()
                .map_err(|_| format!("bad index `{index}`"))?;
            position
                .checked_sub(1)
                .and_then(|p| description.variables.get(p))
                .map(|v| v.name.clone())
                .ok_or_else(|| format!("index {index} names no ScalarVariable"))
        };
        let read = |list: &str| -> Result<BTreeMap<String, Declared>, String> {
            let mut unknowns = BTreeMap::new();
            let Some(element) = structure.child(list) else {
                return Ok(unknowns);
            };
            for unknown in element.children_named("Unknown") {
                let name = name_of(unknown.attribute("index").ok_or("Unknown without index")?)?;
                let declared = match unknown.attribute("dependencies") {
                    None => None,
                    Some(text) => Some(text.split_whitespace().map(name_of).collect::<Result<
                        BTreeSet<_>,
                        _,
                    >>(
                    )?),
                };
                unknowns.insert(name, declared);
            }
            Ok(unknowns)
        };
        Ok(Self {
            outputs: read("Outputs")?,
            initial_unknowns: read("InitialUnknowns")?,
        })
    }

    /// The unknowns of `phase` with their declared dependencies.
    pub fn unknowns(&self, phase: Phase) -> &BTreeMap<String, Declared> {
        match phase {
            Phase::CommunicationPoint => &self.outputs,
            Phase::Initialization => &self.initial_unknowns,
        }
    }

    /// Whether `unknown` is declared to depend on `known` in `phase` (an unknown that is not in
    /// the list depends on nothing there; an absent attribute means every known).
    pub fn declares(&self, phase: Phase, unknown: &str, known: &str) -> bool {
        match self.unknowns(phase).get(unknown) {
            Some(None) => true,
            Some(Some(knowns)) => knowns.contains(known),
            None => false,
        }
    }
}

/// The knowns of `phase` (FMI 2.0 section 2.2.8): at a communication point the inputs and the
/// independent variable (these FMUs expose no states); in Initialization Mode also every
/// variable with initial="exact" (explicit, or the default of a parameter or a constant).
pub fn is_known(variable: &ModelVariable, phase: Phase) -> bool {
    let input = matches!(variable.causality.as_str(), "input" | "independent");
    match phase {
        Phase::CommunicationPoint => input,
        Phase::Initialization => {
            let exact = match variable.initial.as_deref() {
                Some(initial) => initial == "exact",
                None => variable.causality == "parameter" || variable.variability == "constant",
            };
            input || exact
        }
    }
}

/// One FMU of a coupled system: an instance name and its model description.
#[derive(Debug, Clone, Copy)]
pub struct Component<'a> {
    pub name: &'a str,
    pub description: &'a ModelDescription,
}

/// `from.output` feeds `to.input`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Connection {
    pub from: (String, String),
    pub to: (String, String),
}

/// Every output of `from` connected to the input of `to` with the same name.
pub fn connections_by_name(from: Component<'_>, to: Component<'_>) -> Vec<Connection> {
    from.description
        .of_causality("output")
        .filter(|output| {
            to.description
                .variable(&output.name)
                .is_some_and(|input| input.causality == "input")
        })
        .map(|output| Connection {
            from: (from.name.to_owned(), output.name.clone()),
            to: (to.name.to_owned(), output.name.clone()),
        })
        .collect()
}

/// A cycle of the coupled system in `phase`, as the list of `component.variable` it passes, or
/// `None` when there is no algebraic loop. Within a component an input leads to every unknown of
/// `phase` declared to depend on it; a connection leads from an output to an input.
pub fn algebraic_loop(
    components: &[Component<'_>],
    connections: &[Connection],
    phase: Phase,
) -> Result<Option<Vec<String>>, String> {
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let node = |component: &str, variable: &str| format!("{component}.{variable}");
    for component in components {
        let structure = Structure::of(component.description)?;
        for (unknown, declared) in structure.unknowns(phase) {
            let knowns: Vec<&str> = match declared {
                Some(knowns) => knowns.iter().map(String::as_str).collect(),
                None => component
                    .description
                    .variables
                    .iter()
                    .filter(|v| is_known(v, phase))
                    .map(|v| v.name.as_str())
                    .collect(),
            };
            for known in knowns {
                edges
                    .entry(node(component.name, known))
                    .or_default()
                    .insert(node(component.name, unknown));
            }
        }
    }
    for connection in connections {
        edges
            .entry(node(&connection.from.0, &connection.from.1))
            .or_default()
            .insert(node(&connection.to.0, &connection.to.1));
    }
    Ok(find_cycle(&edges))
}

/// Two FMUs wired by name both ways (`a`'s outputs to `b`'s inputs of the same name and back):
/// `Err` naming the cycle when the declared dependencies close an algebraic loop at
/// communication points or at initialization, or when the two share no connection at all.
pub fn check_no_algebraic_loop(a: Component<'_>, b: Component<'_>) -> Result<(), String> {
    let forward = connections_by_name(a, b);
    let back = connections_by_name(b, a);
    if forward.is_empty() || back.is_empty() {
        return Err(format!(
            "{} and {} are not wired both ways ({} and {} connections)",
            a.name,
            b.name,
            forward.len(),
            back.len()
        ));
    }
    let connections = [forward, back].concat();
    for phase in [Phase::CommunicationPoint, Phase::Initialization] {
        if let Some(cycle) = algebraic_loop(&[a, b], &connections, phase)? {
            return Err(format!("{phase:?}: algebraic loop {}", cycle.join(" → ")));
        }
    }
    Ok(())
}

/// Depth-first search with the path on a stack; returns the first cycle met.
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        OnPath,
        Done,
    }
    let mut marks: BTreeMap<&str, Mark> = BTreeMap::new();
    for start in edges.keys() {
        if marks.contains_key(start.as_str()) {
            continue;
        }
        // Each frame: a node and the successors still to visit.
        let mut path: Vec<(&str, Vec<&str>)> = Vec::new();
        let successors = |n: &str| -> Vec<&str> {
            edges
                .get(n)
                .map(|s| s.iter().map(String::as_str).collect())
                .unwrap_or_default()
        };
        marks.insert(start, Mark::OnPath);
        path.push((start, successors(start)));
        while let Some((current, pending)) = path.last_mut() {
            let current: &str = current;
            match pending.pop() {
                Some(next) => match marks.get(next) {
                    Some(Mark::OnPath) => {
                        let from = path.iter().position(|(n, _)| *n == next).unwrap_or(0);
                        let mut cycle: Vec<String> =
                            path[from..].iter().map(|(n, _)| (*n).to_owned()).collect();
                        cycle.push(next.to_owned());
                        return Some(cycle);
                    }
                    Some(Mark::Done) => {}
                    None => {
                        marks.insert(next, Mark::OnPath);
                        path.push((next, successors(next)));
                    }
                },
                None => {
                    marks.insert(current, Mark::Done);
                    path.pop();
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::find_cycle;
    use std::collections::{BTreeMap, BTreeSet};

    fn graph(edges: &[(&str, &str)]) -> BTreeMap<String, BTreeSet<String>> {
        let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (from, to) in edges {
            graph
                .entry((*from).to_owned())
                .or_default()
                .insert((*to).to_owned());
        }
        graph
    }

    #[test]
    fn a_cycle_is_found_and_a_dag_has_none() {
        let dag = graph(&[("a", "b"), ("b", "c"), ("a", "c"), ("d", "b")]);
        assert_eq!(find_cycle(&dag), None);
        let looped = graph(&[("a", "b"), ("b", "c"), ("c", "d"), ("d", "b")]);
        let cycle = find_cycle(&looped).unwrap_or_default();
        assert_eq!(cycle.first(), cycle.last());
        assert_eq!(cycle.len(), 4, "{cycle:?}");
        assert!(find_cycle(&graph(&[("x", "x")])).is_some());
    }
}
