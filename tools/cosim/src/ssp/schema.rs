//! What the SSP 1.0 schemas allow where, for warnings: an element or attribute they do not
//! define is named with its file and line (the run goes on; what could change a number is
//! refused where it is read).

use fmi_import::text::cap;
use model_description::xml::Element;

/// The file format a document is checked as.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    /// `SystemStructure.ssd`.
    Ssd,
    /// `.ssv`, or an inline `ssv:ParameterSet`.
    Ssv,
    /// `.ssm`, or an inline `ssm:ParameterMapping`.
    Ssm,
}

const BASE: [&str; 2] = ["id", "description"];
const TOP: [&str; 9] = [
    "version",
    "name",
    "id",
    "description",
    "author",
    "fileversion",
    "copyright",
    "license",
    "generationTool",
];
const TRANSFORMATIONS: [&str; 4] = [
    "LinearTransformation",
    "BooleanMappingTransformation",
    "IntegerMappingTransformation",
    "EnumerationMappingTransformation",
];

/// What an element may hold.
enum Allowed {
    /// These attributes and children; with `true`, `id` and `description` too (SSP's
    /// `ABaseElement`).
    Only(&'static [&'static str], &'static [&'static str], bool),
    /// Anything: its content is another format, or free (annotations, meta data).
    Anything,
}

use Allowed::{Anything, Only};

/// What `name` (inside `parent`) may hold in `format`, or `None` where it may not appear.
fn allowed(format: Format, parent: &str, name: &str) -> Option<Allowed> {
    Some(match (name, parent) {
        ("Annotations", _) => Only(&[], &["Annotation"], false),
        ("Annotation" | "MetaData" | "Signature", _) => Anything,
        ("Units", _) => Only(&[], &["Unit"], false),
        ("Unit", "Units") => Only(&["name"], &["BaseUnit", "Annotations"], true),
        ("BaseUnit", "Unit") => Only(
            &["kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset"],
            &[],
            false,
        ),
        ("Enumerations", _) => Only(&[], &["Enumeration"], false),
        ("Enumeration", "Enumerations") => Only(&["name"], &["Item", "Annotations"], true),
        ("Item", "Enumeration") => Only(&["name", "value"], &[], false),
        ("LinearTransformation", "Connection" | "MappingEntry") => Only(&["factor", "offset"], &[], false),
        (
            "BooleanMappingTransformation"
            | "IntegerMappingTransformation"
            | "EnumerationMappingTransformation",
            "Connection" | "MappingEntry",
        ) => Only(&[], &["MapEntry"], false),
        ("MapEntry", _) => Only(&["source", "target"], &[], false),
        _ => match format {
            Format::Ssd => ssd(parent, name)?,
            Format::Ssv => ssv(parent, name)?,
            Format::Ssm => match (name, parent) {
                ("MappingEntry", "ParameterMapping") => Only(
                    &["source", "target", "suppressUnitConversion"],
                    &[
                        TRANSFORMATIONS[0],
                        TRANSFORMATIONS[1],
                        TRANSFORMATIONS[2],
                        TRANSFORMATIONS[3],
                        "Annotations",
                    ],
                    true,
                ),
                _ => return None,
            },
        },
    })
}

fn ssd(parent: &str, name: &str) -> Option<Allowed> {
    const ELEMENT: [&str; 4] = [
        "Connectors",
        "ElementGeometry",
        "ParameterBindings",
        "Annotations",
    ];
    Some(match (name, parent) {
        ("System", "SystemStructureDescription" | "Elements") => Only(
            &["name"],
            &[
                ELEMENT[0],
                ELEMENT[1],
                ELEMENT[2],
                ELEMENT[3],
                "Elements",
                "Connections",
                "SignalDictionaries",
                "SystemGeometry",
                "GraphicalElements",
            ],
            true,
        ),
        ("Elements", "System") => Only(&[], &["Component", "System", "SignalDictionaryReference"], false),
        ("Component", "Elements") => Only(&["name", "type", "source", "implementation"], &ELEMENT, true),
        ("SignalDictionaryReference" | "SignalDictionaries", _) => Anything,
        ("Connectors", "System" | "Component") => Only(&[], &["Connector"], false),
        ("Connector", "Connectors") => Only(
            &["name", "kind"],
            &[
                "Real",
                "Integer",
                "Boolean",
                "String",
                "Enumeration",
                "Binary",
                "ConnectorGeometry",
                "Annotations",
            ],
            true,
        ),
        ("Real", "Connector") => Only(&["unit"], &[], false),
        ("Integer" | "Boolean" | "String", "Connector") => Only(&[], &[], false),
        ("Enumeration", "Connector") => Only(&["name"], &[], false),
        ("Binary", "Connector") => Only(&["mime-type"], &[], false),
        ("ConnectorGeometry", "Connector") => Only(&["x", "y"], &[], false),
        ("ElementGeometry", "System" | "Component") => Only(
            &[
                "x1",
                "y1",
                "x2",
                "y2",
                "rotation",
                "iconSource",
                "iconRotation",
                "iconFlip",
                "iconFixedAspectRatio",
            ],
            &[],
            false,
        ),
        ("Connections", "System") => Only(&[], &["Connection"], false),
        ("Connection", "Connections") => Only(
            &[
                "startElement",
                "startConnector",
                "endElement",
                "endConnector",
                "suppressUnitConversion",
            ],
            &[
                TRANSFORMATIONS[0],
                TRANSFORMATIONS[1],
                TRANSFORMATIONS[2],
                TRANSFORMATIONS[3],
                "ConnectionGeometry",
                "Annotations",
            ],
            true,
        ),
        ("ConnectionGeometry", "Connection") => Only(&["pointsX", "pointsY"], &[], false),
        ("SystemGeometry", "System") => Only(&["x1", "y1", "x2", "y2"], &[], false),
        ("GraphicalElements", "System") => Only(&[], &["Note"], false),
        ("Note", "GraphicalElements") => Only(&["x1", "y1", "x2", "y2", "text"], &[], false),
        ("ParameterBindings", "System" | "Component") => Only(&[], &["ParameterBinding"], false),
        ("ParameterBinding", "ParameterBindings") => Only(
            &["type", "source", "sourceBase", "prefix"],
            &["ParameterValues", "ParameterMapping", "Annotations"],
            true,
        ),
        // Their content is an ssv:ParameterSet or ssm:ParameterMapping, checked as such.
        ("ParameterValues", "ParameterBinding") => Anything,
        ("ParameterMapping", "ParameterBinding") => {
            return Some(Only(
                &["type", "source", "sourceBase"],
                &["ParameterMapping"],
                true,
            ));
        }
        ("ParameterMapping", "ParameterMapping") => Anything,
        ("DefaultExperiment", "SystemStructureDescription") => {
            Only(&["startTime", "stopTime"], &["Annotations"], false)
        }
        _ => return None,
    })
}

fn ssv(parent: &str, name: &str) -> Option<Allowed> {
    Some(match (name, parent) {
        ("Parameters", "ParameterSet") => Only(&[], &["Parameter"], false),
        ("Parameter", "Parameters") => Only(
            &["name"],
            &[
                "Real",
                "Integer",
                "Boolean",
                "String",
                "Enumeration",
                "Binary",
                "Annotations",
            ],
            true,
        ),
        ("Real", "Parameter") => Only(&["value", "unit"], &[], false),
        ("Integer" | "Boolean" | "String", "Parameter") => Only(&["value"], &[], false),
        ("Enumeration", "Parameter") => Only(&["value", "name"], &[], false),
        ("Binary", "Parameter") => Only(&["value", "mime-type"], &[], false),
        _ => return None,
    })
}

/// Appends a warning for each element and attribute of `root` (a document of `format`) that
/// the SSP 1.0 schema does not allow there.
pub fn check(root: &Element, file: &str, format: Format, warnings: &mut Vec<String>) {
    let (attributes, children): (&[&str], &[&str]) = match format {
        Format::Ssd => (
            &TOP,
            &[
                "System",
                "Enumerations",
                "Units",
                "DefaultExperiment",
                "Annotations",
                "MetaData",
                "Signature",
            ],
        ),
        Format::Ssv => (
            &TOP,
            &[
                "Parameters",
                "Enumerations",
                "Units",
                "Annotations",
                "MetaData",
                "Signature",
            ],
        ),
        Format::Ssm => (&TOP, &["MappingEntry", "Annotations", "MetaData", "Signature"]),
    };
    let extra: &[&str] = &["generationDateAndTime"];
    visit(root, file, format, attributes, extra, children, warnings);
}

fn visit(
    element: &Element,
    file: &str,
    format: Format,
    attributes: &[&str],
    extra: &[&str],
    children: &[&str],
    warnings: &mut Vec<String>,
) {
    for (key, _) in &element.attributes {
        if !attributes.contains(&key.as_str()) && !extra.contains(&key.as_str()) {
            warnings.push(format!(
                "{file} line {}: <{}> has an attribute `{}`, which SSP 1.0 does not define there (ignored)",
                element.line,
                cap(&element.name),
                cap(key)
            ));
        }
    }
    for child in &element.children {
        let spec = children
            .contains(&child.name.as_str())
            .then(|| allowed(format, &element.name, &child.name))
            .flatten();
        match spec {
            None => warnings.push(format!(
                "{file} line {}: <{}> is not an element SSP 1.0 allows inside <{}> (ignored)",
                child.line,
                cap(&child.name),
                cap(&element.name)
            )),
            Some(Anything) => {}
            Some(Only(attrs, kids, base)) => {
                let extra: &[&str] = if base { &BASE } else { &[] };
                visit(child, file, format, attrs, extra, kids, warnings)
            }
        }
    }
}
