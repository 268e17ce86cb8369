//! From command-line words to a runnable system: `--param` values, a single FMU as a system.

use std::path::Path;

use crate::ssp::{Component, Parameter, System, Value};

/// Parses `component.variable=value`; the value's type is read from its spelling (`true`,
/// `false`, an integer, a real) and checked against the variable when it is applied.
pub fn parse_param(text: &str) -> Result<Parameter, String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("--param `{text}`: expected component.variable=value"))?;
    let (component, variable) = name
        .trim()
        .split_once('.')
        .ok_or_else(|| format!("--param `{text}`: `{name}` is not of the form component.variable"))?;
    let value = value.trim();
    let value =
        match value {
            "true" => Value::Boolean(true),
            "false" => Value::Boolean(false),
            _ => {
                match value.parse::<i32>() {
                    Ok(i) => Value::Integer(i),
                    Err(_) => Value::Real(value.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(
                        || format!("--param `{text}`: `{value}` is not a number or true/false"),
                    )?),
                }
            }
        };
    Ok(Parameter {
        component: component.to_string(),
        variable: variable.to_string(),
        value,
    })
}

/// A single FMU as a system of one component named after the file, with no connections.
pub fn single_fmu(path: &Path) -> System {
    let name = path
        .file_stem()
        .map_or("fmu".to_string(), |s| s.to_string_lossy().into_owned());
    System::single(Component {
        name,
        source: path.to_path_buf(),
        connectors: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_by_spelling_and_refuse_nonsense() {
        assert_eq!(parse_param("a.b=2").unwrap().value, Value::Integer(2));
        assert_eq!(parse_param("a.b = 2.5").unwrap().value, Value::Real(2.5));
        assert_eq!(parse_param("a.b=false").unwrap().value, Value::Boolean(false));
        assert!(parse_param("a.b=fast").unwrap_err().contains("not a number"));
        assert!(parse_param("ab=1").unwrap_err().contains("component.variable"));
        assert!(parse_param("a.b").unwrap_err().contains("expected"));
        assert!(parse_param("a.b=nan").is_err());
    }
}
