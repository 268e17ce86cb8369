//! SSP 1.0 systems: `SystemStructure.ssd` (in an `.ssp` archive or a folder), its components,
//! connections, parameter bindings and default experiment.

use std::path::{Path, PathBuf};

use fmi_import::archive::{self, Limits};
use model_description::xml::{self, Element};

/// A typed parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// `component.variable = value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The component's name.
    pub component: String,
    /// The variable's name in that component.
    pub variable: String,
    /// The value.
    pub value: Value,
}

/// A component of the system.
#[derive(Debug, Clone)]
pub struct Component {
    pub name: String,
    /// The FMU, resolved against the SSD's folder.
    pub source: PathBuf,
    /// Declared connectors: (name, kind).
    pub connectors: Vec<(String, String)>,
}

/// A connection from an output connector to an input connector.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    pub from: (String, String),
    pub to: (String, String),
}

/// A loaded SSP system.
#[derive(Debug)]
pub struct System {
    pub name: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    /// The bound parameters, in the order they apply (later ones win).
    pub parameters: Vec<Parameter>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    /// The folder the SSD lives in (kept unpacked while the system lives).
    pub root: PathBuf,
    _unpacked: Option<tempfile::TempDir>,
}

fn at(file: &Path, line: usize, message: impl std::fmt::Display) -> String {
    format!("{} line {line}: {message}", file.display())
}

fn parse_value(element: &Element, file: &Path) -> Result<Value, String> {
    let raw = element
        .required("value")
        .map_err(|e| at(file, element.line, e.message))?;
    let bad = |what: &str| at(file, element.line, format!("`{raw}` is not a valid {what}"));
    Ok(match element.name.as_str() {
        "Real" => Value::Real(raw.trim().parse().map_err(|_| bad("Real"))?),
        "Integer" | "Enumeration" => Value::Integer(raw.trim().parse().map_err(|_| bad("Integer"))?),
        "Boolean" => Value::Boolean(match raw.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad("Boolean")),
        }),
        "String" => Value::String(raw.to_string()),
        other => {
            return Err(at(
                file,
                element.line,
                format!("unsupported parameter type <{other}>"),
            ));
        }
    })
}

/// The parameters of an `<ssv:ParameterSet>`; names split at the first `.` unless `component`
/// is given (a binding on a component names its variables directly).
fn parameter_set(
    set: &Element,
    file: &Path,
    component: Option<&str>,
    prefix: &str,
) -> Result<Vec<Parameter>, String> {
    let mut out = Vec::new();
    for parameters in set.children_named("Parameters") {
        for p in parameters.children_named("Parameter") {
            let full = p.required("name").map_err(|e| at(file, p.line, e.message))?;
            let name = full.strip_prefix(prefix).unwrap_or(full);
            let typed = p
                .children
                .iter()
                .find(|c| {
                    matches!(
                        c.name.as_str(),
                        "Real" | "Integer" | "Boolean" | "String" | "Enumeration"
                    )
                })
                .ok_or_else(|| at(file, p.line, format!("parameter `{full}` has no value element")))?;
            let value = parse_value(typed, file)?;
            let (component, variable) = match component {
                Some(c) => (c.to_string(), name.to_string()),
                None => {
                    let (c, v) = name.split_once('.').ok_or_else(|| {
                        at(
                            file,
                            p.line,
                            format!("parameter `{full}` is not of the form component.variable"),
                        )
                    })?;
                    (c.to_string(), v.to_string())
                }
            };
            out.push(Parameter {
                component,
                variable,
                value,
            });
        }
    }
    Ok(out)
}

/// Reads a stand-alone `.ssv` file whose names are `component.variable`.
pub fn read_ssv(path: &Path) -> Result<Vec<Parameter>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read ({e})", path.display()))?;
    let root = xml::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if root.name != "ParameterSet" {
        return Err(at(
            path,
            root.line,
            format!("the root is <{}>, expected <ssv:ParameterSet>", root.name),
        ));
    }
    parameter_set(&root, path, None, "")
}

fn bindings(
    element: &Element,
    ssd: &Path,
    root: &Path,
    component: Option<&str>,
) -> Result<Vec<Parameter>, String> {
    let mut out = Vec::new();
    for list in element.children_named("ParameterBindings") {
        for binding in list.children_named("ParameterBinding") {
            let prefix = binding.attr("prefix").unwrap_or("");
            if let Some(source) = binding.attr("source") {
                let path = root.join(source);
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    at(
                        ssd,
                        binding.line,
                        format!("parameter binding `{source}` cannot be read ({e})"),
                    )
                })?;
                let set = xml::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
                out.extend(parameter_set(&set, &path, component, prefix)?);
            }
            for values in binding.children_named("ParameterValues") {
                for set in values.children_named("ParameterSet") {
                    out.extend(parameter_set(set, ssd, component, prefix)?);
                }
            }
        }
    }
    Ok(out)
}

impl System {
    /// A system of one component and no connections.
    pub fn single(component: Component) -> System {
        let root = component.source.parent().unwrap_or(Path::new(".")).to_path_buf();
        System {
            name: component.name.clone(),
            components: vec![component],
            connections: Vec::new(),
            parameters: Vec::new(),
            start_time: None,
            stop_time: None,
            root,
            _unpacked: None,
        }
    }

    /// Loads an `.ssp` archive (unpacked safely to a temporary folder), an `.ssd` file, or a
    /// folder holding `SystemStructure.ssd`.
    pub fn load(path: &Path) -> Result<System, String> {
        let (ssd, unpacked) = if path.is_dir() {
            (path.join("SystemStructure.ssd"), None)
        } else if path.extension().is_some_and(|e| e == "ssd") {
            (path.to_path_buf(), None)
        } else {
            let dir = tempfile::Builder::new()
                .prefix("ssp-")
                .tempdir()
                .map_err(|e| format!("cannot create a folder to unpack into: {e}"))?;
            archive::extract(path, dir.path(), Limits::default()).map_err(|e| e.to_string())?;
            (dir.path().join("SystemStructure.ssd"), Some(dir))
        };
        let root = ssd.parent().unwrap_or(Path::new(".")).to_path_buf();
        let text = std::fs::read_to_string(&ssd)
            .map_err(|e| format!("{}: cannot read SystemStructure.ssd ({e})", path.display()))?;
        let doc = xml::parse(&text).map_err(|e| format!("{}: {e}", ssd.display()))?;
        if doc.name != "SystemStructureDescription" {
            return Err(at(
                &ssd,
                doc.line,
                format!(
                    "the root is <{}>, expected <ssd:SystemStructureDescription>",
                    doc.name
                ),
            ));
        }
        let system = doc
            .child("System")
            .ok_or_else(|| at(&ssd, doc.line, "no <ssd:System>"))?;
        let mut components = Vec::new();
        let mut parameters = Vec::new();
        if let Some(elements) = system.child("Elements") {
            for element in &elements.children {
                if element.name == "System" {
                    return Err(at(
                        &ssd,
                        element.line,
                        "nested systems are not supported; flatten the system",
                    ));
                }
                if element.name != "Component" {
                    continue;
                }
                let name = element
                    .required("name")
                    .map_err(|e| at(&ssd, element.line, e.message))?
                    .to_string();
                let source = element
                    .required("source")
                    .map_err(|e| at(&ssd, element.line, e.message))?;
                if components.iter().any(|c: &Component| c.name == name) {
                    return Err(at(
                        &ssd,
                        element.line,
                        format!("component `{name}` is declared twice"),
                    ));
                }
                let mut connectors = Vec::new();
                for list in element.children_named("Connectors") {
                    for c in list.children_named("Connector") {
                        let cname = c.required("name").map_err(|e| at(&ssd, c.line, e.message))?;
                        let kind = c.required("kind").map_err(|e| at(&ssd, c.line, e.message))?;
                        connectors.push((cname.to_string(), kind.to_string()));
                    }
                }
                parameters.extend(bindings(element, &ssd, &root, Some(&name))?);
                components.push(Component {
                    name,
                    source: root.join(source),
                    connectors,
                });
            }
        }
        // Bindings on the system come after the components': the enclosing level overrides.
        parameters.extend(bindings(system, &ssd, &root, None)?);
        let mut connections = Vec::new();
        if let Some(list) = system.child("Connections") {
            for c in list.children_named("Connection") {
                let end = |element: &str, connector: &str| -> Result<(String, String), String> {
                    let e = c.attr(element).ok_or_else(|| {
                        at(
                            &ssd,
                            c.line,
                            format!(
                                "a connection without `{element}` (system-level connectors are not supported)"
                            ),
                        )
                    })?;
                    let k = c.required(connector).map_err(|e| at(&ssd, c.line, e.message))?;
                    Ok((e.to_string(), k.to_string()))
                };
                let connection = Connection {
                    from: end("startElement", "startConnector")?,
                    to: end("endElement", "endConnector")?,
                };
                for (element, connector) in [&connection.from, &connection.to] {
                    let Some(component) = components.iter().find(|k| &k.name == element) else {
                        return Err(at(
                            &ssd,
                            c.line,
                            format!("dangling connection: there is no component `{element}`"),
                        ));
                    };
                    if !component.connectors.iter().any(|(n, _)| n == connector) {
                        return Err(at(
                            &ssd,
                            c.line,
                            format!(
                                "dangling connection: component `{element}` declares no connector `{connector}`"
                            ),
                        ));
                    }
                }
                connections.push(connection);
            }
        }
        let experiment = doc.child("DefaultExperiment");
        let time = |name: &str| -> Result<Option<f64>, String> {
            match experiment.and_then(|e| e.attr(name)) {
                None => Ok(None),
                Some(t) => t.trim().parse().map(Some).map_err(|_| {
                    at(
                        &ssd,
                        experiment.map_or(0, |e| e.line),
                        format!("{name} `{t}` is not a number"),
                    )
                }),
            }
        };
        Ok(System {
            name: system.attr("name").unwrap_or("system").to_string(),
            components,
            connections,
            parameters,
            start_time: time("startTime")?,
            stop_time: time("stopTime")?,
            root,
            _unpacked: unpacked,
        })
    }
}
