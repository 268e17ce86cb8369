//! `ssd:ParameterBindings`: parameter sets (`.ssv`, inline) with their `prefix` and parameter
//! mappings (`.ssm`, inline), each parameter named hierarchically as SSP 1.0 forms the names.

use fmi_import::text::cap;
use model_description::units::{Unit, parse_unit};
use model_description::xml::{self, Element};

use super::transform::{self, Transformation};
use super::{Parameter, Value, at, inside, read_text, schema};
use crate::ssp::hierarchy::File;

/// The value of `<ssv:Real>` (and the other types) in `element`.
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
        "Integer" => Value::Integer(raw.trim().parse().map_err(|_| bad("an Integer"))?),
        "Enumeration" => Value::Enumeration(raw.trim().to_string()),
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

/// The parameters of an `<ssv:ParameterSet>` as they are named in it, and the units it defines.
pub fn parameter_set(set: &Element, file: &str) -> Result<(Vec<Parameter>, Vec<Unit>), String> {
    if set.name != "ParameterSet" {
        return Err(at(
            file,
            set.line,
            format!("the root is <{}>, expected <ssv:ParameterSet>", cap(&set.name)),
        ));
    }
    let mut out = Vec::new();
    for parameters in set.children_named("Parameters") {
        for p in parameters.children_named("Parameter") {
            let name = p.required("name").map_err(|e| at(file, p.line, e.message))?;
            let typed = p
                .children
                .iter()
                .find(|c| c.name != "Annotations")
                .ok_or_else(|| {
                    at(
                        file,
                        p.line,
                        format!("parameter `{}` has no value element", cap(name)),
                    )
                })?;
            let mut parameter = Parameter::new(name, parse_value(typed, file)?, file);
            parameter.unit = typed.attr("unit").map(str::to_string);
            out.push(parameter);
        }
    }
    let units = set
        .child("Units")
        .iter()
        .flat_map(|u| u.children_named("Unit"))
        .map(|u| parse_unit(u).map_err(|e| at(file, u.line, e.message)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((out, units))
}

/// Reads a stand-alone `.ssv` file (`--parameter-set`): its names are the system's own.
pub fn read_ssv(path: &std::path::Path, shown: &str) -> Result<(Vec<Parameter>, Vec<Unit>), String> {
    let text = read_text(path, shown)?;
    let root = xml::parse(&text).map_err(|e| format!("{shown} {e}"))?;
    parameter_set(&root, shown)
}

/// One `ssm:MappingEntry`.
struct Entry {
    source: String,
    target: String,
    transformation: Option<Transformation>,
    suppress_unit_conversion: bool,
    line: usize,
}

/// The entries of an `<ssm:ParameterMapping>`.
fn mapping(root: &Element, file: &str, warnings: &mut Vec<String>) -> Result<Vec<Entry>, String> {
    if root.name != "ParameterMapping" {
        return Err(at(
            file,
            root.line,
            format!(
                "the root is <{}>, expected <ssm:ParameterMapping>",
                cap(&root.name)
            ),
        ));
    }
    schema::check(root, file, schema::Format::Ssm, warnings);
    root.children_named("MappingEntry")
        .map(|e| {
            let get = |key: &str| {
                e.required(key)
                    .map(str::to_string)
                    .map_err(|err| at(file, e.line, format!("mapping entry: {}", err.message)))
            };
            Ok(Entry {
                source: get("source")?,
                target: get("target")?,
                transformation: transform::parse(e, file)?,
                suppress_unit_conversion: matches!(e.attr("suppressUnitConversion"), Some("true" | "1")),
                line: e.line,
            })
        })
        .collect()
}

impl File<'_> {
    /// The parameters `element`'s bindings set, named relative to `scope` (`Sub.C.`: the
    /// element's own path and a dot), in the order they apply; the units their sets define.
    pub fn bindings(
        &self,
        element: &Element,
        scope: &str,
        warnings: &mut Vec<String>,
    ) -> Result<(Vec<Parameter>, Vec<Unit>), String> {
        let mut out = Vec::new();
        let mut units = Vec::new();
        for list in element.children_named("ParameterBindings") {
            for binding in list.children_named("ParameterBinding") {
                let (sets, set_units) = self.sets(binding, warnings)?;
                units.extend(set_units);
                let entries = match binding.child("ParameterMapping") {
                    None => Vec::new(),
                    Some(m) => self.mapping(m, warnings)?,
                };
                let prefix = binding.attr("prefix").unwrap_or("");
                for mut p in sets {
                    // The prefix is prepended before names are mapped (SSP 1.0, ParameterBinding).
                    let named = format!("{prefix}{}", p.name);
                    let mut mapped: Vec<Parameter> = entries
                        .iter()
                        .filter(|(_, e)| e.source == named)
                        .map(|(shown, e)| {
                            let mut m = p.clone();
                            m.name = format!("{scope}{}", e.target);
                            m.transformation = e.transformation.clone();
                            m.suppress_unit_conversion = e.suppress_unit_conversion;
                            m.origin = format!(
                                "{}, mapped by {shown} line {} from `{}`{}",
                                p.origin,
                                e.line,
                                cap(&named),
                                e.transformation
                                    .as_ref()
                                    .map(|t| format!(" ({t})"))
                                    .unwrap_or_default()
                            );
                            m
                        })
                        .collect();
                    if mapped.is_empty() {
                        p.name = format!("{scope}{named}");
                        mapped.push(p);
                    }
                    out.extend(mapped);
                }
            }
        }
        Ok((out, units))
    }

    /// The parameters of one binding: its `.ssv` or its inline set.
    fn sets(
        &self,
        binding: &Element,
        warnings: &mut Vec<String>,
    ) -> Result<(Vec<Parameter>, Vec<Unit>), String> {
        let kind = binding.attr("type").unwrap_or("application/x-ssp-parameter-set");
        if kind != "application/x-ssp-parameter-set" {
            return Err(at(
                self.shown,
                binding.line,
                format!(
                    "a parameter binding of type `{}`; cosim reads application/x-ssp-parameter-set",
                    cap(kind)
                ),
            ));
        }
        if binding.attr("sourceBase") == Some("component") {
            return Err(at(
                self.shown,
                binding.line,
                "a parameter binding with sourceBase=\"component\" (a file inside the FMU), which cosim does not read; copy the file next to the SSD",
            ));
        }
        let mut out = Vec::new();
        let mut units = Vec::new();
        if let Some(source) = binding.attr("source") {
            let path = inside(self.folder, source)
                .map_err(|e| at(self.shown, binding.line, format!("parameter binding {e}")))?;
            let shown = self.entry(source);
            let text = read_text(&path, &shown)
                .map_err(|e| at(self.shown, binding.line, format!("parameter binding {e}")))?;
            let set = xml::parse(&text).map_err(|e| format!("{shown} {e}"))?;
            schema::check(&set, &shown, schema::Format::Ssv, warnings);
            let (parameters, set_units) = parameter_set(&set, &shown)?;
            out.extend(parameters);
            units.extend(set_units);
        }
        for values in binding.children_named("ParameterValues") {
            if let Some(other) = values.children.iter().find(|c| c.name != "ParameterSet") {
                return Err(at(
                    self.shown,
                    other.line,
                    format!(
                        "<{}> inside ParameterValues; cosim reads inline parameters as an ssv:ParameterSet",
                        cap(&other.name)
                    ),
                ));
            }
            for set in values.children_named("ParameterSet") {
                schema::check(set, self.shown, schema::Format::Ssv, warnings);
                let origin = format!("inline in {} line {}", self.shown, set.line);
                let (mut inline, set_units) = parameter_set(set, self.shown)?;
                for p in &mut inline {
                    p.origin = origin.clone();
                }
                out.extend(inline);
                units.extend(set_units);
            }
        }
        Ok((out, units))
    }

    /// The entries of a binding's `ssd:ParameterMapping` (inline, or its `.ssm`), each with the
    /// file it is written in.
    fn mapping(&self, m: &Element, warnings: &mut Vec<String>) -> Result<Vec<(String, Entry)>, String> {
        let kind = m.attr("type").unwrap_or("application/x-ssp-parameter-mapping");
        if kind != "application/x-ssp-parameter-mapping" || m.attr("sourceBase") == Some("component") {
            return Err(at(
                self.shown,
                m.line,
                format!(
                    "a parameter mapping of type `{}`{}; cosim reads application/x-ssp-parameter-mapping files next to the SSD",
                    cap(kind),
                    if m.attr("sourceBase") == Some("component") {
                        " inside the FMU"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let entries = match m.attr("source") {
            Some(source) => {
                let path = inside(self.folder, source)
                    .map_err(|e| at(self.shown, m.line, format!("parameter mapping {e}")))?;
                let shown = self.entry(source);
                let text = read_text(&path, &shown)
                    .map_err(|e| at(self.shown, m.line, format!("parameter mapping {e}")))?;
                let root = xml::parse(&text).map_err(|e| format!("{shown} {e}"))?;
                mapping(&root, &shown, warnings)?
                    .into_iter()
                    .map(|e| (shown.clone(), e))
                    .collect()
            }
            None => {
                let inline = m.child("ParameterMapping").ok_or_else(|| {
                    at(
                        self.shown,
                        m.line,
                        "a parameter mapping with neither a source nor an inline <ssm:ParameterMapping>",
                    )
                })?;
                mapping(inline, self.shown, warnings)?
                    .into_iter()
                    .map(|e| (self.shown.to_string(), e))
                    .collect()
            }
        };
        Ok(entries)
    }
}
