//! Parameter sweeps: many runs of one system in parallel, one metrics row per case.

use std::path::Path;

use rayon::prelude::*;

use crate::master::{Master, Options};
use crate::metrics::Metrics;
use crate::plots::{Series, line_chart};
use crate::setup::parse_param;
use crate::ssp::{Parameter, System, Value};

/// What varies: one or more parameters set together to each value.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// `component.variable` names, all set to the same value.
    pub names: Vec<String>,
    /// The values, in order.
    pub values: Vec<f64>,
}

/// Parses `a.b[,c.d]=SPEC` where SPEC is `start:stop:step` (stop included) or `v1,v2,...`.
pub fn parse_vary(text: &str) -> Result<Vary, String> {
    let (names, spec) = text
        .split_once('=')
        .ok_or_else(|| format!("--vary `{text}`: expected component.variable[,component.variable]=values"))?;
    let names: Vec<String> = names.split(',').map(|n| n.trim().to_string()).collect();
    for name in &names {
        if !name.contains('.') {
            return Err(format!(
                "--vary `{text}`: `{name}` is not of the form component.variable"
            ));
        }
    }
    let number = |s: &str| -> Result<f64, String> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--vary `{text}`: `{}` is not a number", s.trim()))
    };
    let values = if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        let [start, stop, step] = parts[..] else {
            return Err(format!("--vary `{text}`: a range is start:stop:step"));
        };
        let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
        if step <= 0.0 || stop < start {
            return Err(format!(
                "--vary `{text}`: the range {start}:{stop}:{step} is empty (need stop >= start and step > 0)"
            ));
        }
        let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
        if count > 10_000 {
            return Err(format!(
                "--vary `{text}`: {count} cases is more than the 10000 allowed"
            ));
        }
        (0..count).map(|k| start + k as f64 * step).collect()
    } else {
        spec.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(number)
            .collect::<Result<Vec<_>, _>>()?
    };
    if values.is_empty() {
        return Err(format!("--vary `{text}`: no values"));
    }
    Ok(Vary { names, values })
}

/// The result of one case.
#[derive(Debug, Clone)]
pub struct Case {
    pub value: f64,
    pub metrics: Result<Metrics, String>,
}

/// The delay the slave sees: the last `fwd_delay.delay` among the parameters, else the FMU's 2.5 s.
pub fn forward_delay(parameters: &[Parameter]) -> f64 {
    parameters
        .iter()
        .rev()
        .find(|p| p.component == "fwd_delay" && p.variable == "delay")
        .and_then(|p| match p.value {
            Value::Real(x) => Some(x),
            Value::Integer(i) => Some(f64::from(i)),
            _ => None,
        })
        .unwrap_or(2.5)
}

/// Runs every case on all cores; `done()` is called as each case finishes.
pub fn sweep(
    system: &System,
    base: &Options,
    vary: &Vary,
    done: impl Fn() + Sync,
) -> Result<Vec<Case>, String> {
    // Check the names once, before any case runs: an unknown one is an error, not N failures.
    for name in &vary.names {
        let p = parse_param(&format!("{name}={}", vary.values[0]))?;
        crate::master::check_parameter(system, &p, &base.import)?;
    }
    let cases = vary
        .values
        .par_iter()
        .map(|&value| {
            let mut options = base.clone();
            for name in &vary.names {
                let (component, variable) = name.split_once('.').unwrap_or((name, ""));
                options.parameters.push(Parameter {
                    component: component.into(),
                    variable: variable.into(),
                    value: Value::Real(value),
                });
            }
            let all: Vec<Parameter> = system
                .parameters
                .iter()
                .chain(&options.parameters)
                .cloned()
                .collect();
            let metrics = Master::new(system, options.clone()).and_then(|mut master| {
                let run = master.run(|_, _| {});
                match run.stopped_by {
                    Some(why) => Err(why),
                    None => Metrics::of(&run, options.step, forward_delay(&all)),
                }
            });
            done();
            Case { value, metrics }
        })
        .collect();
    Ok(cases)
}

/// `sweep.csv`: the swept value, then every metric per joint (empty cells for a failed case,
/// whose reason is in the last column).
pub fn write_csv(path: &Path, vary: &Vary, cases: &[Case]) -> Result<(), String> {
    let names = crate::metrics::NAMES;
    let mut out = format!("\"{}\"", vary.names.join("+"));
    for name in names {
        out.push_str(&format!(",\"{name}[1]\",\"{name}[2]\""));
    }
    out.push_str(",\"error\"\n");
    for case in cases {
        out.push_str(&format!("{:?}", case.value));
        match &case.metrics {
            Ok(m) => {
                for (_, [a, b]) in m.rows() {
                    out.push_str(&format!(",{a:?},{b:?}"));
                }
                out.push_str(",\n");
            }
            Err(why) => {
                out.push_str(&",".repeat(2 * names.len()));
                out.push_str(&format!(",\"{}\"\n", why.replace('"', "'")));
            }
        }
    }
    std::fs::write(path, out).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// `sweep.png`: RMS tracking error per joint against the swept value.
pub fn plot(path: &Path, vary: &Vary, cases: &[Case]) -> Result<(), String> {
    let series: Vec<Series> = (0..2)
        .map(|j| Series {
            name: format!("joint {} RMS of q_m(t - h) - q_s(t)", j + 1),
            points: cases
                .iter()
                .filter_map(|c| c.metrics.as_ref().ok().map(|m| (c.value, m.tracking_rms[j])))
                .collect(),
        })
        .collect();
    line_chart(
        path,
        "Tracking error against the swept parameter",
        &vary.names.join(" = "),
        "RMS tracking error (rad)",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_lists_and_mistakes() {
        assert_eq!(parse_vary("a.b=0:1:0.5").unwrap().values, vec![0.0, 0.5, 1.0]);
        assert_eq!(
            parse_vary("a.b,c.d=1,2.5").unwrap(),
            Vary {
                names: vec!["a.b".into(), "c.d".into()],
                values: vec![1.0, 2.5]
            }
        );
        assert!(parse_vary("a.b=1:0:1").unwrap_err().contains("empty"));
        assert!(parse_vary("a.b=0:1:0").unwrap_err().contains("empty"));
        assert!(parse_vary("a.b=1,x").unwrap_err().contains("`x` is not a number"));
        assert!(parse_vary("ab=1").unwrap_err().contains("component.variable"));
        assert!(parse_vary("a.b=").unwrap_err().contains("no values"));
    }
}
