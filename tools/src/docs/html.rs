//! `documentation/index.html`: a self-contained page (no scripts, no external files) generated
//! from the FMU's declarations. Every text that comes from a declaration is escaped; only the
//! adapter's documentation fragment is HTML by contract and inserted as it is.

use std::fmt::Write;

use modeldescription::CoSimulationCapabilities;

use crate::describe::FmuDescription;
use crate::docs::rows::{cells, real, HEADINGS};
use crate::platforms::Platform;

/// Escape text for HTML element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:sans-serif;max-width:75em;margin:2em auto;padding:0 1em;line-height:1.4}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:0.25em 0.5em;vertical-align:top;text-align:left}\
th{background:#eee}td.name{font-family:monospace;white-space:nowrap}code,pre{background:#f4f4f4}";

/// The capability flags with their XML attribute names.
pub fn capability_flags(c: &CoSimulationCapabilities) -> Vec<(&'static str, String)> {
    vec![
        ("needsExecutionTool", c.needs_execution_tool.to_string()),
        (
            "canHandleVariableCommunicationStepSize",
            c.can_handle_variable_communication_step_size.to_string(),
        ),
        ("canInterpolateInputs", c.can_interpolate_inputs.to_string()),
        (
            "maxOutputDerivativeOrder",
            c.max_output_derivative_order.to_string(),
        ),
        (
            "canRunAsynchronuously",
            c.can_run_asynchronuously.to_string(),
        ),
        (
            "canBeInstantiatedOnlyOncePerProcess",
            c.can_be_instantiated_only_once_per_process.to_string(),
        ),
        (
            "canNotUseMemoryManagementFunctions",
            c.can_not_use_memory_management_functions.to_string(),
        ),
        (
            "canGetAndSetFMUstate",
            c.can_get_and_set_fmu_state.to_string(),
        ),
        (
            "canSerializeFMUstate",
            c.can_serialize_fmu_state.to_string(),
        ),
        (
            "providesDirectionalDerivative",
            c.provides_directional_derivative.to_string(),
        ),
    ]
}

fn key_value_table(out: &mut String, rows: &[(&str, String)]) {
    out.push_str("<table>\n");
    for (key, value) in rows {
        let _ = writeln!(
            out,
            "<tr><th>{}</th><td>{}</td></tr>",
            escape(key),
            escape(value)
        );
    }
    out.push_str("</table>\n");
}

/// The whole page, for an FMU that carries binaries for `platforms`.
pub fn page(description: &FmuDescription, platforms: &[Platform]) -> String {
    let info = &description.info;
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{} (FMI 2.0 Co-Simulation)</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>{}</h1>\n<p>{}</p>\n",
        escape(&info.model_name),
        escape(&info.model_name),
        escape(&info.description),
    );

    let mut about = vec![
        ("modelIdentifier", info.model_identifier.clone()),
        ("FMI", "2.0, Co-Simulation".to_owned()),
        ("GUID", description.guid.clone()),
        ("version", info.version.clone()),
        ("author", info.author.clone()),
        ("copyright", info.copyright.clone()),
        ("license", info.license.clone()),
        ("generation tool", info.generation_tool.clone()),
        ("variables", description.variables.len().to_string()),
        (
            "binaries",
            platforms
                .iter()
                .map(|p| {
                    format!(
                        "binaries/{}/{}: {}",
                        p.folder(),
                        p.library_file(&info.model_identifier),
                        p.baseline()
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        ),
    ];
    if let Some(experiment) = &info.default_experiment {
        let field = |v: Option<f64>| v.map(real).unwrap_or_else(|| "—".to_owned());
        about.push((
            "default experiment",
            format!(
                "start {} s, stop {} s, step {} s, tolerance {}",
                field(experiment.start_time),
                field(experiment.stop_time),
                field(experiment.step_size),
                field(experiment.tolerance)
            ),
        ));
    }
    about.retain(|(_, v)| !v.is_empty());
    out.push_str("<h2>About</h2>\n");
    key_value_table(&mut out, &about);

    out.push_str("<h2>Variables</h2>\n<p>Values are in SI units; the display unit is in brackets.</p>\n<table>\n<tr><th>vr</th>");
    for heading in HEADINGS {
        let _ = write!(out, "<th>{}</th>", escape(heading));
    }
    out.push_str("</tr>\n");
    for variable in &description.variables {
        let _ = write!(out, "<tr><td>{}</td>", variable.value_reference);
        for (column, cell) in cells(variable, &info.enumeration_types).iter().enumerate() {
            let class = if column == 0 { " class=\"name\"" } else { "" };
            let _ = write!(out, "<td{class}>{}</td>", escape(cell));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");

    for enumeration in &info.enumeration_types {
        let _ = writeln!(
            out,
            "<h3>Enumeration {}</h3>\n<p>{}</p>\n<table>\n<tr><th>value</th><th>item</th><th>meaning</th></tr>",
            escape(&enumeration.name),
            escape(&enumeration.description)
        );
        for item in &enumeration.items {
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                item.value,
                escape(&item.name),
                escape(&item.description)
            );
        }
        out.push_str("</table>\n");
    }

    // The fragment brings its own headings (equations, references).
    if !description.documentation.is_empty() {
        out.push_str(&description.documentation);
        out.push('\n');
    }

    out.push_str("<h2>Co-Simulation capabilities</h2>\n");
    key_value_table(&mut out, &capability_flags(&info.capabilities));

    if !info.log_categories.is_empty() {
        out.push_str("<h2>Log categories</h2>\n");
        let categories: Vec<(&str, String)> = info
            .log_categories
            .iter()
            .map(|c| (c.name.as_str(), c.description.clone()))
            .collect();
        key_value_table(&mut out, &categories);
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::describe::sample;

    #[test]
    fn escape_replaces_the_five_special_characters() {
        assert_eq!(escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
        assert_eq!(escape("plain µ°"), "plain µ°");
    }

    #[test]
    fn page_escapes_declared_text_and_keeps_the_fragment() {
        let page = page(&sample(), &[Platform::Linux64, Platform::Win64]);
        assert!(page.contains("<title>Sample &lt;Model&gt; (FMI 2.0 Co-Simulation)</title>"));
        assert!(page.contains("length0 &lt;&amp;&gt; &quot;quoted&quot; | piped"));
        assert!(!page.contains("<Model>"));
        assert!(page.contains("<p>x&sup2; <em>raw</em></p>"));
        assert!(page.contains("<td>m (mm)</td>"));
        assert!(page.contains("<td>0.15 … 0.25</td>"));
        assert!(page.contains("<td>1 (force)</td>"));
        assert!(page.contains("<tr><th>canSerializeFMUstate</th><td>true</td></tr>"));
        assert!(page.contains("<tr><th>providesDirectionalDerivative</th><td>false</td></tr>"));
        assert!(page.contains("{0000}"));
        assert!(page.contains("<tr><th>binaries</th><td>binaries/linux64/Sample.so: x86-64 Linux with glibc 2.17 or newer"));
        assert!(page.contains("; binaries/win64/Sample.dll: x86-64 Windows 10 or newer"));
        assert_eq!(page.matches("<tr><td>").count(), 3 + 2);
    }
}
