//! SSP's transformations of a value on its way along a connection or through a parameter
//! mapping (`ssc:GTransformationChoice`): linear for Reals, mapping tables for the rest.

use std::fmt;

use fmi_import::text::cap;
use model_description::xml::Element;

use super::at;

/// One `ssc:*Transformation`.
#[derive(Debug, Clone, PartialEq)]
pub enum Transformation {
    /// `target = factor * source + offset` (after any unit conversion).
    Linear {
        /// `factor` (default 1).
        factor: f64,
        /// `offset` (default 0).
        offset: f64,
    },
    /// `BooleanMappingTransformation`: (source, target) entries.
    Boolean(Vec<(bool, bool)>),
    /// `IntegerMappingTransformation`: (source, target) entries.
    Integer(Vec<(i64, i64)>),
    /// `EnumerationMappingTransformation`: (source item, target item) names.
    Enumeration(Vec<(String, String)>),
}

impl fmt::Display for Transformation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Transformation::Linear { factor, offset } => {
                write!(f, "LinearTransformation factor {factor} offset {offset}")
            }
            Transformation::Boolean(m) => write!(f, "BooleanMappingTransformation ({} entries)", m.len()),
            Transformation::Integer(m) => write!(f, "IntegerMappingTransformation ({} entries)", m.len()),
            Transformation::Enumeration(m) => {
                write!(f, "EnumerationMappingTransformation ({} entries)", m.len())
            }
        }
    }
}

impl Transformation {
    /// The SSP element's name, for messages.
    pub fn element(&self) -> &'static str {
        match self {
            Transformation::Linear { .. } => "LinearTransformation",
            Transformation::Boolean(_) => "BooleanMappingTransformation",
            Transformation::Integer(_) => "IntegerMappingTransformation",
            Transformation::Enumeration(_) => "EnumerationMappingTransformation",
        }
    }

    /// A Boolean through the table (a value without an entry passes unchanged).
    pub fn boolean(&self, x: bool) -> bool {
        match self {
            Transformation::Boolean(m) => m.iter().find(|(s, _)| *s == x).map_or(x, |(_, t)| *t),
            _ => x,
        }
    }

    /// An Integer through the table (a value without an entry passes unchanged).
    pub fn integer(&self, x: i64) -> i64 {
        match self {
            Transformation::Integer(m) => m.iter().find(|(s, _)| *s == x).map_or(x, |(_, t)| *t),
            _ => x,
        }
    }

    /// An enumeration item's name through the table (a name without an entry passes unchanged).
    pub fn item<'a>(&'a self, name: &'a str) -> &'a str {
        match self {
            Transformation::Enumeration(m) => m
                .iter()
                .find(|(s, _)| s == name)
                .map_or(name, |(_, t)| t.as_str()),
            _ => name,
        }
    }
}

/// The transformation among `parent`'s children, if any: one at most, of a kind SSP 1.0 has.
pub fn parse(parent: &Element, file: &str) -> Result<Option<Transformation>, String> {
    let mut found = parent
        .children
        .iter()
        .filter(|c| c.name.ends_with("Transformation"));
    let Some(t) = found.next() else {
        return Ok(None);
    };
    if let Some(second) = found.next() {
        return Err(at(
            file,
            second.line,
            "a second transformation; SSP allows one per connection or mapping entry",
        ));
    }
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
                        file,
                        t.line,
                        format!(
                            "LinearTransformation {name} `{}` is not a finite number",
                            cap(text)
                        ),
                    )
                }),
        }
    };
    let entries = |parse_one: &dyn Fn(&str) -> Option<()>| -> Result<Vec<(String, String)>, String> {
        let mut out = Vec::new();
        for e in t.children_named("MapEntry") {
            let get = |key: &str| -> Result<String, String> {
                let text = e.required(key).map_err(|err| at(file, e.line, err.message))?;
                parse_one(text.trim()).ok_or_else(|| {
                    at(
                        file,
                        e.line,
                        format!("{} MapEntry {key} `{}` is not valid", t.name, cap(text)),
                    )
                })?;
                Ok(text.trim().to_string())
            };
            out.push((get("source")?, get("target")?));
        }
        if out.is_empty() {
            return Err(at(file, t.line, format!("{} has no MapEntry", t.name)));
        }
        Ok(out)
    };
    let boolean = |s: &str| match s {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    };
    Ok(Some(match t.name.as_str() {
        "LinearTransformation" => Transformation::Linear {
            factor: number("factor", 1.0)?,
            offset: number("offset", 0.0)?,
        },
        "BooleanMappingTransformation" => Transformation::Boolean(
            entries(&|s| boolean(s).map(drop))?
                .iter()
                .map(|(s, t)| (boolean(s) == Some(true), boolean(t) == Some(true)))
                .collect(),
        ),
        "IntegerMappingTransformation" => Transformation::Integer(
            entries(&|s| s.parse::<i64>().ok().map(drop))?
                .iter()
                .map(|(s, t)| (s.parse().unwrap_or_default(), t.parse().unwrap_or_default()))
                .collect(),
        ),
        "EnumerationMappingTransformation" => Transformation::Enumeration(entries(&|_| Some(()))?),
        other => {
            return Err(at(
                file,
                t.line,
                format!(
                    "unknown transformation <{}>; SSP 1.0 has LinearTransformation and the Boolean, Integer and Enumeration mapping transformations",
                    cap(other)
                ),
            ));
        }
    }))
}
