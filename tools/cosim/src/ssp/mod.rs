//! SSP 1.0 systems: `SystemStructure.ssd` (in an `.ssp` archive or a folder), its components,
//! connections, parameter bindings and default experiment. Everything here comes from a file
//! and is untrusted: references stay inside the archive (or the SSD's folder), every file read
//! is bounded, and every error names the entry and line, never a temporary path.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Component as PathPart, Path, PathBuf};

use fmi_import::archive::{self, Limits};
use fmi_import::text::cap;
use model_description::xml::{self, Element};

/// `component.variable`: one variable of one component, printed the way users write it.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Endpoint {
    /// The component's name.
    pub component: String,
    /// The variable's name in that component.
    pub variable: String,
}

impl Endpoint {
    /// The endpoint `component.variable`.
    pub fn new(component: &str, variable: &str) -> Endpoint {
        Endpoint {
            component: component.to_string(),
            variable: variable.to_string(),
        }
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", cap(&self.component), cap(&self.variable))
    }
}

/// A parameter value: typed (from an `.ssv` or SSD) or text typed by its variable (`--param`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `<ssv:Real>`.
    Real(f64),
    /// `<ssv:Integer>` or `<ssv:Enumeration>`.
    Integer(i32),
    /// `<ssv:Boolean>`.
    Boolean(bool),
    /// `<ssv:String>`.
    String(String),
    /// Text from the command line, read as the variable's type when it is applied.
    Text(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => write!(f, "\"{}\"", cap(s)),
            Value::Text(s) => write!(f, "{}", cap(s)),
        }
    }
}

/// `component.variable = value`, and where it was set.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The component's name.
    pub component: String,
    /// The variable's name in that component.
    pub variable: String,
    /// The value.
    pub value: Value,
    /// Where it comes from: `inline in SystemStructure.ssd line 12`, `resources/paper.ssv`,
    /// `--param`.
    pub origin: String,
}

impl Parameter {
    /// The variable it sets.
    pub fn endpoint(&self) -> Endpoint {
        Endpoint::new(&self.component, &self.variable)
    }
}

/// A component of the system.
#[derive(Debug, Clone)]
pub struct Component {
    /// Its name in the system.
    pub name: String,
    /// The FMU, resolved inside the system's folder.
    pub source: PathBuf,
    /// The FMU as the SSD names it, for messages (`resources/TwoLinkArm.fmu inside X.ssp`).
    pub shown: String,
    /// Declared connectors: (name, kind).
    pub connectors: Vec<(String, String)>,
}

/// A connection from an output connector to an input connector.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// The output it starts at.
    pub from: Endpoint,
    /// The input it drives.
    pub to: Endpoint,
    /// Its `ssc:LinearTransformation`, if it has one.
    pub linear: Option<Linear>,
}

/// `ssc:LinearTransformation`: the input receives `factor * output + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    /// `factor` (default 1).
    pub factor: f64,
    /// `offset` (default 0).
    pub offset: f64,
}

impl fmt::Display for Connection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} -> {}", self.from, self.to)
    }
}

/// A loaded SSP system.
#[derive(Debug)]
pub struct System {
    /// `<ssd:System name>`, as written (see [`System::file_stem`] for file names).
    pub name: String,
    /// The components, in SSD order.
    pub components: Vec<Component>,
    /// The connections, in SSD order.
    pub connections: Vec<Connection>,
    /// The bound parameters, in the order they apply (later ones win).
    pub parameters: Vec<Parameter>,
    /// The DefaultExperiment's start time.
    pub start_time: Option<f64>,
    /// The DefaultExperiment's stop time.
    pub stop_time: Option<f64>,
    /// The folder the SSD lives in (kept unpacked while the system lives).
    pub root: PathBuf,
    /// The `.ssp`, `.ssd` or folder as the user named it.
    pub origin: String,
    archived: bool,
    _unpacked: Option<tempfile::TempDir>,
    /// The `.fmu` entries of an `.ssp`, held back rather than written out (each is unpacked
    /// in turn, so a file of it would only be read back), and the open `.ssp` they lie in.
    kept: Option<archive::Kept>,
}

/// The `.fmu` entries an SSP's unpacking holds back: stored ones where they lie, deflated ones
/// in memory up to 256 MiB together (the rest are written out).
const KEEP_FMUS: archive::Keep = archive::Keep {
    suffix: ".fmu",
    max_bytes: 256 << 20,
};

fn at(file: &str, line: usize, message: impl fmt::Display) -> String {
    format!("{file} line {line}: {message}")
}

/// `reference` (from the SSD, or a user's path into the archive) as a path inside `root`,
/// or why it may not be one.
pub fn inside(root: &Path, reference: &str) -> Result<PathBuf, String> {
    let outside = || {
        format!(
            "`{}` points outside the system's folder; references must be relative paths inside it (resources/X.fmu)",
            cap(reference)
        )
    };
    if reference.is_empty() || reference.contains('\\') || reference.contains(':') {
        return Err(outside());
    }
    let mut path = root.to_path_buf();
    for part in Path::new(reference).components() {
        match part {
            PathPart::Normal(p) => path.push(p),
            PathPart::CurDir => {}
            PathPart::ParentDir | PathPart::RootDir | PathPart::Prefix(_) => return Err(outside()),
        }
    }
    // A symbolic link inside the folder must not lead out of it either.
    if let (Ok(real), Ok(real_root)) = (path.canonicalize(), root.canonicalize())
        && !real.starts_with(&real_root)
    {
        return Err(outside());
    }
    Ok(path)
}

fn parse_value(element: &Element, file: &str) -> Result<Value, String> {
    let raw = element
        .required("value")
        .map_err(|e| at(file, element.line, e.message))?;
    let bad = |what: &str| at(file, element.line, format!("`{}` is not {what}", cap(raw)));
    Ok(match element.name.as_str() {
        "Real" => Value::Real(
            raw.trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| bad("a finite Real"))?,
        ),
        "Integer" | "Enumeration" => Value::Integer(raw.trim().parse().map_err(|_| bad("an Integer"))?),
        "Boolean" => Value::Boolean(match raw.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad("a Boolean")),
        }),
        "String" => Value::String(raw.to_string()),
        other => {
            return Err(at(
                file,
                element.line,
                format!("unsupported parameter type <{}>", cap(other)),
            ));
        }
    })
}

/// The parameters of an `<ssv:ParameterSet>`; names split at the first `.` unless `component`
/// is given (a binding on a component names its variables directly).
fn parameter_set(
    set: &Element,
    file: &str,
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
                .ok_or_else(|| {
                    at(
                        file,
                        p.line,
                        format!("parameter `{}` has no value element", cap(full)),
                    )
                })?;
            let value = parse_value(typed, file)?;
            let (component, variable) = match component {
                Some(c) => (c.to_string(), name.to_string()),
                None => {
                    let (c, v) = name.split_once('.').ok_or_else(|| {
                        at(
                            file,
                            p.line,
                            format!("parameter `{}` is not of the form component.variable", cap(full)),
                        )
                    })?;
                    (c.to_string(), v.to_string())
                }
            };
            out.push(Parameter {
                component,
                variable,
                value,
                origin: file.to_string(),
            });
        }
    }
    Ok(out)
}

fn read_text(path: &Path, shown: &str) -> Result<String, String> {
    archive::read_limited(path, Limits::default().max_text_bytes)
        .map_err(|e| format!("{shown}: cannot read ({e})"))
}

/// Reads a stand-alone `.ssv` file whose names are `component.variable`; `shown` names it.
pub fn read_ssv(path: &Path, shown: &str) -> Result<Vec<Parameter>, String> {
    let text = read_text(path, shown)?;
    let root = xml::parse(&text).map_err(|e| format!("{shown} {e}"))?;
    if root.name != "ParameterSet" {
        return Err(at(
            shown,
            root.line,
            format!("the root is <{}>, expected <ssv:ParameterSet>", cap(&root.name)),
        ));
    }
    parameter_set(&root, shown, None, "")
}

/// Where the SSD's parts are read from, and how they are named in messages.
struct Source<'a> {
    root: &'a Path,
    ssd: &'a str,
}

impl Source<'_> {
    fn bindings(&self, element: &Element, component: Option<&str>) -> Result<Vec<Parameter>, String> {
        let mut out = Vec::new();
        for list in element.children_named("ParameterBindings") {
            for binding in list.children_named("ParameterBinding") {
                if let Some(mapping) = binding.child("ParameterMapping") {
                    return Err(at(
                        self.ssd,
                        mapping.line,
                        "a parameter mapping (ssd:ParameterMapping), which cosim does not apply yet; map the names in the .ssv instead",
                    ));
                }
                let prefix = binding.attr("prefix").unwrap_or("");
                if let Some(source) = binding.attr("source") {
                    let path = inside(self.root, source)
                        .map_err(|e| at(self.ssd, binding.line, format!("parameter binding {e}")))?;
                    let shown = cap(source);
                    let text = read_text(&path, &shown)
                        .map_err(|e| at(self.ssd, binding.line, format!("parameter binding {e}")))?;
                    let set = xml::parse(&text).map_err(|e| format!("{shown} {e}"))?;
                    out.extend(parameter_set(&set, &shown, component, prefix)?);
                }
                for values in binding.children_named("ParameterValues") {
                    for set in values.children_named("ParameterSet") {
                        let origin = format!("inline in {} line {}", self.ssd, set.line);
                        let mut inline = parameter_set(set, self.ssd, component, prefix)?;
                        for p in &mut inline {
                            p.origin = origin.clone();
                        }
                        out.extend(inline);
                    }
                }
            }
        }
        Ok(out)
    }

    fn component(&self, element: &Element) -> Result<(Component, Vec<Parameter>), String> {
        let ssd = self.ssd;
        let name = element
            .required("name")
            .map_err(|e| at(ssd, element.line, e.message))?
            .to_string();
        let source = element
            .required("source")
            .map_err(|e| at(ssd, element.line, e.message))?;
        match element.attr("type").unwrap_or(FMU_TYPE) {
            FMU_TYPE => {}
            nested @ ("application/x-ssp-definition" | "application/x-ssp-package") => {
                return Err(at(
                    ssd,
                    element.line,
                    format!(
                        "component `{}` is a nested system (type {nested}), which cosim does not run yet; flatten the system",
                        cap(&name)
                    ),
                ));
            }
            other => {
                return Err(at(
                    ssd,
                    element.line,
                    format!(
                        "component `{}` has type `{}`; cosim runs components of type {FMU_TYPE}",
                        cap(&name),
                        cap(other)
                    ),
                ));
            }
        }
        let path = inside(self.root, source).map_err(|e| {
            at(
                ssd,
                element.line,
                format!("component `{}`: source {e}", cap(&name)),
            )
        })?;
        let mut connectors = Vec::new();
        for list in element.children_named("Connectors") {
            for c in list.children_named("Connector") {
                let cname = c.required("name").map_err(|e| at(ssd, c.line, e.message))?;
                let kind = c.required("kind").map_err(|e| at(ssd, c.line, e.message))?;
                connectors.push((cname.to_string(), kind.to_string()));
            }
        }
        let parameters = self.bindings(element, Some(&name))?;
        let component = Component {
            name,
            source: path,
            shown: source.to_string(),
            connectors,
        };
        Ok((component, parameters))
    }
}

impl System {
    /// A system of one component and no connections.
    pub fn single(component: Component) -> System {
        let root = component.source.parent().unwrap_or(Path::new(".")).to_path_buf();
        System {
            name: component.name.clone(),
            origin: component.shown.clone(),
            components: vec![component],
            connections: Vec::new(),
            parameters: Vec::new(),
            start_time: None,
            stop_time: None,
            root,
            archived: false,
            _unpacked: None,
            kept: None,
        }
    }

    /// How an entry of the system is named in messages (`resources/X.fmu inside Y.ssp`).
    pub fn entry(&self, relative: &str) -> String {
        if self.archived {
            format!("{} inside {}", cap(relative), self.origin)
        } else {
            cap(relative)
        }
    }

    /// The system's name as a file name: the SSD cannot choose a path, only a plain name.
    pub fn file_stem(&self) -> String {
        let stem: String = self
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .take(100)
            .collect();
        if stem.trim_matches('_').is_empty() {
            "results".into()
        } else {
            stem
        }
    }

    /// The parameter sets (`.ssv`) shipped under `resources/`.
    pub fn parameter_sets(&self) -> Vec<String> {
        let mut sets: Vec<String> = std::fs::read_dir(self.root.join("resources"))
            .map(|dir| {
                dir.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.ends_with(".ssv"))
                    .map(|n| format!("resources/{}", cap(&n)))
                    .collect()
            })
            .unwrap_or_default();
        sets.sort();
        sets
    }

    /// A component's FMU as the `.ssp` holds it back, if it does, and the open `.ssp`.
    fn held(&self, component: &Component) -> Option<(&archive::Held, &std::fs::File)> {
        let kept = self.kept.as_ref()?;
        let held = kept
            .entries
            .get(component.source.strip_prefix(&self.root).ok()?)?;
        Some((held, &kept.archive))
    }

    /// Where a component's FMU is: where it lies in the `.ssp`, in memory, or at its path.
    pub fn fmu_source<'a>(&'a self, component: &'a Component) -> fmi_import::Source<'a> {
        match self.held(component) {
            Some((archive::Held::Bytes(bytes), _)) => fmi_import::Source::Bytes(bytes),
            Some((&archive::Held::Stored { start, len }, file)) => {
                fmi_import::Source::Part { file, start, len }
            }
            None => fmi_import::Source::Path(&component.source),
        }
    }

    /// Whether a component's FMU is there (held back from the `.ssp` or on disk).
    pub fn has_fmu(&self, component: &Component) -> bool {
        self.held(component).is_some() || component.source.exists()
    }

    /// Loads an `.ssp` archive (unpacked safely, once), an `.ssd` file, or a folder holding
    /// `SystemStructure.ssd`.
    pub fn load(path: &Path) -> Result<System, String> {
        let origin = fmi_import::text::path(path);
        let mut kept = None;
        let (ssd, unpacked) = if path.is_dir() {
            (path.join("SystemStructure.ssd"), None)
        } else if path.extension().is_some_and(|e| e == "ssd") {
            (path.to_path_buf(), None)
        } else {
            let dir = fmi_import::scratch::folder("ssp-")
                .map_err(|e| format!("cannot create a folder to unpack into: {e}"))?;
            kept = Some(
                archive::extract_keeping(path, dir.path(), Limits::default(), Some(KEEP_FMUS))
                    .map_err(|e| e.to_string())?,
            );
            (dir.path().join("SystemStructure.ssd"), Some(dir))
        };
        let archived = unpacked.is_some();
        let ssd_name = if archived {
            "SystemStructure.ssd".to_string()
        } else {
            fmi_import::text::path(&ssd)
        };
        let within = |message: String| {
            if archived {
                format!("{origin}: {message}")
            } else {
                message
            }
        };
        let root = ssd.parent().unwrap_or(Path::new(".")).to_path_buf();
        let text = read_text(&ssd, &ssd_name).map_err(within)?;
        let doc = xml::parse(&text).map_err(|e| within(format!("{ssd_name} {e}")))?;
        let source = Source {
            root: &root,
            ssd: &ssd_name,
        };
        let mut system = Self::parse(&doc, &source).map_err(within)?;
        system.root = root;
        system.origin = origin;
        system.archived = archived;
        system.kept = kept;
        system._unpacked = unpacked;
        Ok(system)
    }

    /// The system described by `doc`; the caller fills in where it lives.
    fn parse(doc: &Element, source: &Source<'_>) -> Result<System, String> {
        let ssd = source.ssd;
        if doc.name != "SystemStructureDescription" {
            return Err(at(
                ssd,
                doc.line,
                format!(
                    "the root is <{}>, expected <ssd:SystemStructureDescription>",
                    cap(&doc.name)
                ),
            ));
        }
        let system = doc
            .child("System")
            .ok_or_else(|| at(ssd, doc.line, "no <ssd:System>"))?;
        if let Some(d) = system
            .child("SignalDictionaries")
            .or(doc.child("SignalDictionaries"))
        {
            return Err(at(
                ssd,
                d.line,
                "signal dictionaries (ssd:SignalDictionaries), which cosim does not read yet",
            ));
        }
        let (components, mut parameters) = source.elements(system)?;
        // Bindings on the system come after the components': the enclosing level overrides.
        parameters.extend(source.bindings(system, None)?);
        let connections = source.connections(system, &components)?;
        let experiment = doc.child("DefaultExperiment");
        Ok(System {
            name: system.attr("name").unwrap_or("system").to_string(),
            components,
            connections,
            parameters,
            start_time: experiment_time(experiment, ssd, "startTime")?,
            stop_time: experiment_time(experiment, ssd, "stopTime")?,
            root: PathBuf::new(),
            origin: String::new(),
            archived: false,
            _unpacked: None,
            kept: None,
        })
    }
}

/// An `ssc:LinearTransformation`'s `factor` and `offset`, each a finite number.
fn linear(t: &Element, ssd: &str) -> Result<Linear, String> {
    let number = |name: &str, default: f64| -> Result<f64, String> {
        match t.attr(name) {
            None => Ok(default),
            Some(text) => text
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    at(
                        ssd,
                        t.line,
                        format!(
                            "LinearTransformation {name} `{}` is not a finite number",
                            cap(text)
                        ),
                    )
                }),
        }
    };
    Ok(Linear {
        factor: number("factor", 1.0)?,
        offset: number("offset", 0.0)?,
    })
}

/// The `type` of a component that is an FMU (the default).
const FMU_TYPE: &str = "application/x-fmu-sharedlibrary";

/// The `DefaultExperiment`'s `name` attribute (`startTime`, `stopTime`), if given.
fn experiment_time(experiment: Option<&Element>, ssd: &str, name: &str) -> Result<Option<f64>, String> {
    let Some((e, t)) = experiment.and_then(|e| Some((e, e.attr(name)?))) else {
        return Ok(None);
    };
    t.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .map(Some)
        .ok_or_else(|| at(ssd, e.line, format!("{name} `{}` is not a finite number", cap(t))))
}

impl Source<'_> {
    /// The components of `system`'s `<ssd:Elements>`, each named once, and their bindings.
    fn elements(&self, system: &Element) -> Result<(Vec<Component>, Vec<Parameter>), String> {
        let ssd = self.ssd;
        let mut components: Vec<Component> = Vec::new();
        let mut names: HashSet<String> = HashSet::new();
        let mut parameters = Vec::new();
        for element in system.child("Elements").iter().flat_map(|e| &e.children) {
            if element.name == "System" {
                return Err(at(
                    ssd,
                    element.line,
                    "nested systems are not supported; flatten the system",
                ));
            }
            if element.name != "Component" {
                continue;
            }
            let (component, bound) = self.component(element)?;
            if !names.insert(component.name.clone()) {
                return Err(at(
                    ssd,
                    element.line,
                    format!("component `{}` is declared twice", cap(&component.name)),
                ));
            }
            parameters.extend(bound);
            components.push(component);
        }
        Ok((components, parameters))
    }

    /// `system`'s connections, each end a connector its component declares.
    fn connections(&self, system: &Element, components: &[Component]) -> Result<Vec<Connection>, String> {
        let ssd = self.ssd;
        let index: HashMap<&str, usize> = components
            .iter()
            .enumerate()
            .map(|(i, c)| (c.name.as_str(), i))
            .collect();
        let connectors: Vec<HashSet<&str>> = components
            .iter()
            .map(|c| c.connectors.iter().map(|(n, _)| n.as_str()).collect())
            .collect();
        let mut connections = Vec::new();
        for c in system
            .child("Connections")
            .iter()
            .flat_map(|l| l.children_named("Connection"))
        {
            if let Some(t) = c
                .children
                .iter()
                .find(|t| t.name.ends_with("Transformation") && t.name != "LinearTransformation")
            {
                return Err(at(
                    ssd,
                    t.line,
                    format!(
                        "the connection has a {}, which cosim does not apply yet (it would change the value); remove it or transform in an FMU",
                        cap(&t.name)
                    ),
                ));
            }
            let end = |element: &str, connector: &str| -> Result<Endpoint, String> {
                let e = c.attr(element).ok_or_else(|| {
                    at(
                        ssd,
                        c.line,
                        format!(
                            "a connection without `{element}` (system-level connectors are not supported)"
                        ),
                    )
                })?;
                let k = c.required(connector).map_err(|e| at(ssd, c.line, e.message))?;
                let Some(&i) = index.get(e) else {
                    return Err(at(
                        ssd,
                        c.line,
                        format!("dangling connection: there is no component `{}`", cap(e)),
                    ));
                };
                if !connectors[i].contains(k) {
                    return Err(at(
                        ssd,
                        c.line,
                        format!(
                            "dangling connection: component `{}` declares no connector `{}`",
                            cap(e),
                            cap(k)
                        ),
                    ));
                }
                Ok(Endpoint::new(e, k))
            };
            let linear = c
                .child("LinearTransformation")
                .map(|t| linear(t, ssd))
                .transpose()?;
            connections.push(Connection {
                from: end("startElement", "startConnector")?,
                to: end("endElement", "endConnector")?,
                linear,
            });
        }
        Ok(connections)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_stay_inside_the_folder() {
        let root = Path::new("/tmp");
        assert!(inside(root, "resources/A.fmu").is_ok());
        assert!(inside(root, "./resources/A.fmu").is_ok());
        for bad in [
            "/etc/passwd",
            "../x.fmu",
            "resources/../../x",
            "file:///x",
            "a\\b",
            "",
        ] {
            assert!(inside(root, bad).unwrap_err().contains("points outside"), "{bad}");
        }
    }
}
