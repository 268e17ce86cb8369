//! Parameter sweeps: many runs of one system in parallel (rayon), one metrics row per case;
//! a failing case is a row with its error, and makes the sweep exit non-zero.

use std::path::Path;
use std::sync::atomic::Ordering;

use rayon::prelude::*;

use crate::cli::RunArgs;
use crate::error::{Error, Result};
use crate::master::{End, Watch};
use crate::plot::{Series, line_chart};
use crate::progress::Progress;
use crate::run::Finish;
use crate::setup::{Prepared, prepare};
use crate::ssp::{Parameter, Value};
use crate::teleop::forward_delay;
use crate::teleop::metrics::{Metrics, MetricsSink, NAMES};

/// What varies: one or more parameters set together to each value.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// `component.variable` names, all set to the same value.
    pub names: Vec<String>,
    /// The values, in order.
    pub values: Vec<f64>,
}

/// Parses `a.b[,c.d]=SPEC` where SPEC is `start:stop:step` (stop included) or `v1,v2,...`.
pub fn parse_vary(text: &str) -> Result<Vary> {
    let fail = |why: String| Error::Invalid(format!("--vary `{}`: {why}", fmi_import::text::cap(text)));
    let (names, spec) = text
        .split_once('=')
        .ok_or_else(|| fail("expected component.variable[,component.variable]=values".into()))?;
    let names: Vec<String> = names.split(',').map(|n| n.trim().to_string()).collect();
    if let Some(name) = names.iter().find(|n| !n.contains('.')) {
        return Err(fail(format!("`{name}` is not of the form component.variable")));
    }
    let number = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| fail(format!("`{}` is not a number", s.trim())))
    };
    let values = if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        let [start, stop, step] = parts[..] else {
            return Err(fail("a range is start:stop:step".into()));
        };
        let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
        if step <= 0.0 || stop < start {
            return Err(fail(format!(
                "the range {start}:{stop}:{step} is empty (need stop >= start and step > 0)"
            )));
        }
        let count = ((stop - start) / step + 1e-9).floor() + 1.0;
        if count > 10_000.0 {
            return Err(fail(format!("{count} cases is more than the 10000 allowed")));
        }
        (0..count as usize).map(|k| start + k as f64 * step).collect()
    } else {
        spec.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(number)
            .collect::<Result<Vec<_>>>()?
    };
    if values.is_empty() {
        return Err(fail("no values".into()));
    }
    Ok(Vary { names, values })
}

/// The result of one case.
#[derive(Debug)]
pub struct Case {
    /// The value every swept parameter had.
    pub value: f64,
    /// Its metrics, or why it failed.
    pub metrics: Result<Metrics>,
}

impl Vary {
    fn parameters(&self, value: f64) -> Vec<Parameter> {
        self.names
            .iter()
            .map(|name| {
                let (component, variable) = name.split_once('.').unwrap_or((name, ""));
                Parameter {
                    component: component.into(),
                    variable: variable.into(),
                    value: Value::Real(value),
                    origin: "--vary".into(),
                }
            })
            .collect()
    }

    /// The axis label: the names, and the unit of the first.
    fn label(&self, prepared: &Prepared) -> String {
        let unit = self.names.first().and_then(|name| {
            let (component, variable) = name.split_once('.')?;
            let i = prepared
                .system
                .components
                .iter()
                .position(|c| c.name == component)?;
            prepared.fmus[i].description().variable(variable)?.unit.clone()
        });
        let names = self.names.join(" = ");
        match unit {
            Some(unit) => format!("{names} ({unit})"),
            None => names,
        }
    }
}

fn run_case(prepared: &Prepared, vary: &Vary, value: f64) -> Result<Metrics> {
    let parameters = vary.parameters(value);
    let delay = forward_delay(prepared, &parameters).map_err(Error::Invalid)?;
    let mut master = prepared.master(&parameters)?;
    let mut sink = MetricsSink::new(prepared.grid.step, delay);
    let outcome = master.run(
        &mut sink,
        &mut Watch {
            interrupt: crate::interrupt::flag(),
            progress: &mut |_, _| {},
        },
    );
    match outcome.end {
        End::Completed | End::Terminated { .. } => sink.metrics(),
        End::Interrupted { time, .. } => Err(Error::Invalid(format!("interrupted at t = {time}"))),
        End::Failed(e) => Err(e),
    }
}

/// Runs every case on all cores; `done()` is called as each case finishes.
pub fn sweep(prepared: &Prepared, vary: &Vary, done: impl Fn() + Sync) -> Result<Vec<Case>> {
    // Check the names once, before any case runs: an unknown one is an error, not N failures.
    prepared.plan(&vary.parameters(vary.values[0]))?;
    Ok(vary
        .values
        .par_iter()
        .map(|&value| {
            let metrics = run_case(prepared, vary, value);
            done();
            Case { value, metrics }
        })
        .collect())
}

/// `sweep.csv`: the swept value, then every metric per joint (empty cells for a failed case,
/// whose reason is in the last column).
pub fn write_csv(path: &Path, vary: &Vary, cases: &[Case]) -> Result<()> {
    let mut out = format!("\"{}\"", vary.names.join("+"));
    for name in NAMES {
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
                out.push_str(&",".repeat(2 * NAMES.len()));
                out.push_str(&format!(",\"{}\"\n", why.to_string().replace('"', "\"\"")));
            }
        }
    }
    std::fs::write(path, out).map_err(|e| Error::io("write", path, e))
}

/// `sweep.png`: RMS tracking error per joint against the swept value, every case marked.
pub fn plot(path: &Path, label: &str, cases: &[Case]) -> Result<()> {
    let series: Vec<Series> = (0..2)
        .map(|j| Series {
            name: format!("joint {} RMS of q_m(t - h) - q_s(t)", j + 1),
            points: cases
                .iter()
                .filter_map(|c| c.metrics.as_ref().ok().map(|m| (c.value, m.tracking_rms[j])))
                .collect(),
            markers: true,
        })
        .collect();
    line_chart(
        path,
        "Tracking error against the swept parameter",
        label,
        "RMS tracking error (rad)",
        &series,
    )
    .map_err(Error::Invalid)
}

/// `cosim sweep`.
pub fn command(args: &RunArgs, vary: &str) -> Result<Finish> {
    let vary = parse_vary(vary)?;
    let prepared = prepare(args)?;
    let total = vary.values.len() as u64;
    let progress = std::sync::Mutex::new((Progress::new(total, "cases", args.quiet), 0u64));
    let cases = sweep(&prepared, &vary, || {
        if let Ok(mut p) = progress.lock() {
            p.1 += 1;
            let done = p.1;
            p.0.update(done, total);
        }
    })?;
    if let Ok(p) = progress.lock() {
        p.0.finish();
    }
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io("create", &args.out, e))?;
    let csv = args.out.join("sweep.csv");
    write_csv(&csv, &vary, &cases)?;
    let png = args.out.join("sweep.png");
    plot(&png, &vary.label(&prepared), &cases)?;
    let mut table = format!(
        "{:>10} {:>16} {:>16}   (RMS of q_m(t - h) - q_s(t), rad)\n",
        vary.names.join("+"),
        "joint 1",
        "joint 2"
    );
    for case in &cases {
        if let Ok(m) = &case.metrics {
            table.push_str(&format!(
                "{:>10} {:>16.6} {:>16.6}\n",
                case.value, m.tracking_rms[0], m.tracking_rms[1]
            ));
        }
    }
    table.push_str(&format!(
        "wrote {} and {}",
        fmi_import::text::path(&csv),
        fmi_import::text::path(&png)
    ));
    crate::say(&table);
    let signal = crate::interrupt::flag().load(Ordering::Relaxed);
    if signal != 0 {
        eprintln!(
            "interrupted; the cases finished before are in {}",
            fmi_import::text::path(&csv)
        );
        return Ok(Finish::Interrupted(signal));
    }
    let failed: Vec<&Case> = cases.iter().filter(|c| c.metrics.is_err()).collect();
    for case in &failed {
        if let Err(why) = &case.metrics {
            eprintln!("case {} = {}: failed: {why}", vary.names.join("+"), case.value);
        }
    }
    if failed.is_empty() {
        Ok(Finish::Done)
    } else {
        Err(Error::Invalid(format!(
            "{} of {} cases failed (listed above; their rows in {} say why)",
            failed.len(),
            cases.len(),
            fmi_import::text::path(&csv)
        )))
    }
}
