//! Parameter sweeps: many runs of one system in parallel (rayon), one metrics row per case;
//! a failing case is a row with its error, and makes the sweep exit non-zero.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

use cosim::error::{Error, Result};
use cosim::master::{End, Watch};
use cosim::plot::{Heatmap, LineChart, Series, heatmap, line_chart};
use cosim::setup::Prepared;
use cosim::ssp::{Parameter, Value};
use rayon::prelude::*;

use crate::journal::Journal;
use crate::measure::Measure;

/// What varies: one or more parameters set together to each value.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// `component.variable` names, all set to the same value.
    pub names: Vec<String>,
    /// The values, in order.
    pub values: Vec<f64>,
}

/// Most values one axis of a sweep may have.
pub const MAX_VALUES: usize = 10_000;
/// Most runs a sweep may have: grid points times seeds.
pub const MAX_CASES: u64 = 100_000;
/// Most seeds a sweep may run every point with.
pub const MAX_SEEDS: u32 = 10_000;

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
        let [start_text, stop_text, step_text] = parts[..] else {
            return Err(fail("a range is start:stop:step".into()));
        };
        let (start, stop, step) = (number(start_text)?, number(stop_text)?, number(step_text)?);
        if step <= 0.0 || stop < start {
            return Err(fail(format!(
                "the range {start}:{stop}:{step} is empty (need stop >= start and step > 0)"
            )));
        }
        let decimal = DecimalRange::of([start_text, stop_text, step_text]);
        let count = decimal.as_ref().map_or_else(
            || ((stop - start) / step + 1e-9).floor() + 1.0,
            |range| range.count as f64,
        );
        if count > MAX_VALUES as f64 {
            return Err(fail(format!(
                "{count} values is more than the {MAX_VALUES} an axis may have"
            )));
        }
        match decimal {
            Some(range) => range.values(),
            None => (0..count as usize).map(|k| start + k as f64 * step).collect(),
        }
    } else {
        let listed: Vec<&str> = spec.split(',').filter(|s| !s.trim().is_empty()).collect();
        if listed.len() > MAX_VALUES {
            return Err(fail(format!(
                "{} values is more than the {MAX_VALUES} an axis may have",
                listed.len()
            )));
        }
        listed.into_iter().map(number).collect::<Result<Vec<_>>>()?
    };
    if values.is_empty() {
        return Err(fail("no values".into()));
    }
    Ok(Vary { names, values })
}

/// A range `start:stop:step` written in decimal, stepped in decimal: `0:0.3:0.1` gives the
/// numbers nearest 0.1, 0.2 and 0.3, not `3 * 0.1` = 0.30000000000000004, and ends where the
/// text says it does. Each bound is its digits scaled by a common power of ten.
struct DecimalRange {
    start: i128,
    step: i128,
    count: i128,
    exponent: i32,
}

impl DecimalRange {
    /// The range of `[start, stop, step]`; `None` for numbers too long or too far apart in
    /// magnitude to scale exactly (such a range is stepped in binary).
    fn of(texts: [&str; 3]) -> Option<DecimalRange> {
        let [start, stop, step] = texts.map(decimal);
        let [start, stop, step] = [start?, stop?, step?];
        let exponent = start.1.min(stop.1).min(step.1);
        let scaled = |(digits, power): (i128, i32)| {
            10i128
                .checked_pow(u32::try_from(power - exponent).ok()?)
                .and_then(|scale| digits.checked_mul(scale))
        };
        let [start, stop, step] = [scaled(start)?, scaled(stop)?, scaled(step)?];
        if step <= 0 || stop < start {
            return None;
        }
        Some(DecimalRange {
            start,
            step,
            count: (stop - start) / step + 1,
            exponent,
        })
    }

    /// Each value as the `f64` nearest its decimal.
    fn values(&self) -> Vec<f64> {
        (0..self.count)
            .map(|k| {
                let digits = self.start + k * self.step;
                format!("{digits}e{}", self.exponent).parse().unwrap_or(f64::NAN)
            })
            .collect()
    }
}

/// A number's digits and the power of ten they are scaled by (`-0.05` is -5 and -2), or
/// `None` for anything but plain decimal notation of at most 30 digits.
fn decimal(text: &str) -> Option<(i128, i32)> {
    let text = text.trim();
    let (mantissa, power) = match text.find(['e', 'E']) {
        Some(at) => (&text[..at], text[at + 1..].parse::<i32>().ok()?),
        None => (text, 0),
    };
    let (negative, unsigned) = match mantissa.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, mantissa.strip_prefix('+').unwrap_or(mantissa)),
    };
    let (whole, fraction) = unsigned.split_once('.').unwrap_or((unsigned, ""));
    let digits = format!("{whole}{fraction}");
    if digits.is_empty() || digits.len() > 30 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let magnitude: i128 = digits.parse().ok()?;
    let power = power.checked_sub(i32::try_from(fraction.len()).ok()?)?;
    Some((if negative { -magnitude } else { magnitude }, power))
}

/// The cases of a sweep: the grid of its axes, each point run over the seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// One or more axes (a heatmap per metric for two, a table beyond).
    pub axes: Vec<Vary>,
    /// `Some(n)`: every point runs with the seeds 1..=n.
    pub seeds: Option<u32>,
    /// What each run is measured by.
    pub measure: Measure,
}

impl Design {
    /// The grid points in the order given, the first axis varying fastest.
    pub fn points(&self) -> Vec<Vec<f64>> {
        let mut points: Vec<Vec<f64>> = vec![Vec::new()];
        for axis in &self.axes {
            points = axis
                .values
                .iter()
                .flat_map(|&v| {
                    points.iter().map(move |p| {
                        let mut point = p.clone();
                        point.push(v);
                        point
                    })
                })
                .collect();
        }
        if self.axes.is_empty() {
            Vec::new()
        } else {
            // Built with the last axis outermost: the first varies fastest.
            points
        }
    }

    fn seeds(&self) -> Vec<Option<i32>> {
        match self.seeds {
            None => vec![None],
            Some(n) => (1..=n as i32).map(Some).collect(),
        }
    }

    /// The runs in all: every grid point with every seed (counted without making them).
    pub fn cases(&self) -> u64 {
        let points: u64 = self.axes.iter().map(|a| a.values.len() as u64).product();
        points.saturating_mul(u64::from(self.seeds.unwrap_or(1)))
    }

    /// Refuses a design larger than a sweep may be, before any case is made.
    pub fn check(&self) -> Result<()> {
        for (i, axis) in self.axes.iter().enumerate() {
            for other in &self.axes[i + 1..] {
                if let Some(name) = axis.names.iter().find(|n| other.names.contains(n)) {
                    return Err(Error::Invalid(format!(
                        "--vary sets {} on both axes, so half the grid would overwrite the other; vary each parameter on one axis",
                        fmi_import::text::cap(name)
                    )));
                }
            }
        }
        if let Some(n) = self.seeds.filter(|&n| n == 0 || n > MAX_SEEDS) {
            return Err(Error::Invalid(format!(
                "--seeds {n}: give from 1 to {MAX_SEEDS} seeds"
            )));
        }
        let cases = self.cases();
        if cases > MAX_CASES {
            let sizes: Vec<String> = self.axes.iter().map(|a| a.values.len().to_string()).collect();
            return Err(Error::Invalid(format!(
                "the sweep has {cases} cases ({} values{}), more than the {MAX_CASES} allowed; use fewer values or seeds",
                sizes.join(" x "),
                self.seeds.map_or(String::new(), |n| format!(" x {n} seeds"))
            )));
        }
        Ok(())
    }
}

/// The result of one grid point (over its seeds).
#[derive(Debug)]
pub struct Point {
    /// The value of each axis.
    pub values: Vec<f64>,
    /// One run per seed (one run without seeds): its measured values.
    pub runs: Vec<Result<Vec<f64>>>,
}

impl Point {
    /// Whether a run of it was not run (the sweep was interrupted first).
    pub fn not_run(&self) -> bool {
        self.runs.iter().any(|r| matches!(r, Err(Error::Interrupted(_))))
    }

    /// The first failure, if any run failed.
    pub fn failure(&self) -> Option<&Error> {
        self.runs.iter().find_map(|r| r.as_ref().err())
    }

    /// Per value column, the mean and the largest value over the runs; `None` if any run
    /// failed.
    pub fn summary(&self) -> Option<Vec<(f64, f64)>> {
        let runs: Vec<&Vec<f64>> = self.runs.iter().map(|r| r.as_ref().ok()).collect::<Option<_>>()?;
        let n = runs.len() as f64;
        let columns = runs.first()?.len();
        Some(
            (0..columns)
                .map(|k| {
                    let mean = runs.iter().map(|r| r[k]).sum::<f64>() / n;
                    let worst = runs.iter().map(|r| r[k]).fold(f64::NEG_INFINITY, f64::max);
                    (mean, worst)
                })
                .collect(),
        )
    }
}

impl Vary {
    fn parameters(&self, value: f64) -> Vec<Parameter> {
        self.names
            .iter()
            .map(|name| Parameter::new(name.clone(), Value::Real(value), "--vary"))
            .collect()
    }

    /// The axis label: the names, and the unit of the first.
    fn label(&self, prepared: &Prepared) -> String {
        let unit = self.names.first().and_then(|name| {
            let cosim::ssp::Target::Variable(i, variable) = prepared.system.resolve(name)? else {
                return None;
            };
            prepared.fmus[i].description().variable(variable)?.unit.clone()
        });
        let names = self.names.join(" = ");
        match unit {
            Some(unit) => format!("{names} ({unit})"),
            None => names,
        }
    }
}

/// Every component's `seed` parameter set to `seed`.
fn seed_parameters(prepared: &Prepared, seed: i32) -> Vec<Parameter> {
    prepared
        .system
        .components
        .iter()
        .zip(&prepared.fmus)
        .filter(|(_, fmu)| {
            fmu.description()
                .variable("seed")
                .is_some_and(|v| v.causality == model_description::Causality::Parameter)
        })
        .map(|(component, _)| {
            Parameter::new(
                format!("{}.seed", component.name),
                Value::Integer(seed),
                "--seeds",
            )
        })
        .collect()
}

fn run_case(
    prepared: &Prepared,
    measure: &Measure,
    parameters: &[Parameter],
    interrupt: &AtomicUsize,
) -> Result<Vec<f64>> {
    let plan = prepared.plan(parameters)?;
    let mut sink = measure.sink(&plan, prepared.grid.step)?;
    let mut master = prepared.case_master(&plan)?;
    let outcome = master.run(
        &mut *sink,
        &mut Watch {
            interrupt,
            progress: &mut |_, _| {},
        },
    );
    match outcome.end {
        End::Completed | End::Terminated { .. } => sink.values(),
        End::Interrupted { signal, .. } => Err(Error::Interrupted(signal)),
        End::Failed(e) => Err(e),
    }
}

/// The parameters of one run: each axis at its value, then the seed.
fn case_parameters(
    prepared: &Prepared,
    design: &Design,
    values: &[f64],
    seed: Option<i32>,
) -> Vec<Parameter> {
    let mut parameters: Vec<Parameter> = design
        .axes
        .iter()
        .zip(values)
        .flat_map(|(axis, &v)| axis.parameters(v))
        .collect();
    if let Some(seed) = seed {
        parameters.extend(seed_parameters(prepared, seed));
    }
    parameters
}

/// Runs every case (grid point and seed) on all cores ([`cases_at_once`]); `done()` is called
/// as each finishes. A case that `journal` holds is not run again, and each that finishes is
/// recorded in it; a case still to run when `interrupt` is set is not run (its result is
/// [`Error::Interrupted`]).
pub fn sweep(
    prepared: &Prepared,
    design: &Design,
    interrupt: &AtomicUsize,
    journal: Option<&Journal>,
    done: impl Fn() + Sync,
) -> Result<Vec<Point>> {
    design.check()?;
    if design.seeds.is_some() && seed_parameters(prepared, 1).is_empty() {
        return Err(Error::Invalid(
            "--seeds: no component of this system has a `seed` parameter".into(),
        ));
    }
    let points = design.points();
    // Check the names once, before any case runs: an unknown one is an error, not N failures.
    prepared.plan(&case_parameters(
        prepared,
        design,
        &points[0],
        design.seeds.map(|_| 1),
    ))?;
    let seeds = design.seeds();
    let cases: Vec<(usize, Option<i32>)> = (0..points.len())
        .flat_map(|p| seeds.iter().map(move |&s| (p, s)))
        .collect();
    let at_once = cases_at_once(rayon::current_num_threads(), prepared.isolation.isolates_any());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(at_once)
        .build()
        .map_err(|e| Error::Invalid(format!("cannot start the sweep's threads: {e}")))?;
    let runs: Vec<Result<Vec<f64>>> = pool.install(|| {
        cases
            .par_iter()
            .map(|&(p, seed)| {
                if let Some(metrics) = journal.and_then(|j| j.finished((p, seed))) {
                    done();
                    return Ok(metrics);
                }
                let parameters = case_parameters(prepared, design, &points[p], seed);
                let metrics = run_case(prepared, &design.measure, &parameters, interrupt);
                match &metrics {
                    Err(Error::Interrupted(_)) => return metrics,
                    Ok(m) => {
                        if let Some(j) = journal {
                            j.record((p, seed), m)?;
                        }
                    }
                    Err(_) => {}
                }
                done();
                metrics
            })
            .collect()
    });
    let mut runs = runs.into_iter();
    Ok(points
        .into_iter()
        .map(|values| Point {
            values,
            runs: runs.by_ref().take(seeds.len()).collect(),
        })
        .collect())
}

/// How many cases run at once on `threads`: one each, but half as many when components are
/// isolated. An isolated case keeps two cores busy (its master and the worker it waits on spin
/// in turn), and two such cases on the same cores make each other's waits sleep: on two cores,
/// eight isolated cases took three times as long two at a time as one at a time.
pub fn cases_at_once(threads: usize, isolated: bool) -> usize {
    match isolated {
        true => (threads / 2).max(1),
        false => threads.max(1),
    }
}

/// The error cell of a case an interruption kept from running.
pub const NOT_RUN: &str = "not run (interrupted; cosim sweep ... --resume runs it)";

fn quoted(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
}

/// `sweep.csv`: the value of each axis, then every metric per joint (with `--seeds`, its mean
/// and, in the column after, its worst value), then the error of a failed point (its metric
/// cells empty).
pub fn write_csv(path: &Path, design: &Design, points: &[Point]) -> Result<()> {
    let mut columns: Vec<String> = axis_names(design);
    for name in design.measure.columns() {
        columns.push(name.clone());
        if design.seeds.is_some() {
            columns.push(format!("{name} worst"));
        }
    }
    columns.push("error".into());
    let mut out = columns.iter().map(|c| quoted(c)).collect::<Vec<_>>().join(",");
    out.push('\n');
    let per_value = if design.seeds.is_some() { 2 } else { 1 };
    let values_per_run = design.measure.columns().len();
    for point in points {
        let values: Vec<String> = point.values.iter().map(|v| format!("{v:?}")).collect();
        out.push_str(&values.join(","));
        match (point.summary(), point.failure()) {
            (Some(summary), _) => {
                for (mean, worst) in summary {
                    out.push_str(&format!(",{mean:?}"));
                    if design.seeds.is_some() {
                        out.push_str(&format!(",{worst:?}"));
                    }
                }
                out.push_str(",\n");
            }
            (None, failure) => {
                out.push_str(&",".repeat(per_value * values_per_run));
                let why = if point.not_run() {
                    NOT_RUN.to_string()
                } else {
                    failure.map_or(String::new(), |e| e.to_string())
                };
                out.push_str(&format!(",{}\n", quoted(&why)));
            }
        }
    }
    cosim::output::write(path, out.as_bytes())
}

/// `sweep.png`: what the measure shows (the RMS tracking error per joint, or each output's
/// RMS; the mean over seeds) against the swept value.
pub fn plot(path: &Path, label: &str, design: &Design, points: &[Point]) -> Result<()> {
    let (caption, shown) = design.measure.shown();
    let series: Vec<Series> = shown
        .iter()
        .map(|(legend, k)| Series {
            name: legend.clone(),
            points: points
                .iter()
                .filter_map(|p| p.summary().map(|s| (p.values[0], s[*k].0)))
                .collect(),
            markers: true,
        })
        .collect();
    line_chart(
        path,
        &LineChart {
            title: &format!("{caption}, against {label}"),
            x_label: label,
            y_label: &caption,
            series: &series,
            equal_axes: false,
            subtitle: None,
        },
    )
    .map_err(Error::Invalid)
}

/// `heatmap_<metric>.png` for every metric over a two-axis grid: the larger joint's value (the
/// mean over seeds); a failed point is black.
pub fn heatmaps(
    out: &Path,
    labels: [&str; 2],
    design: &Design,
    points: &[Point],
) -> Result<Vec<std::path::PathBuf>> {
    let (x, y) = (&design.axes[0].values, &design.axes[1].values);
    let summaries: Vec<Option<Vec<(f64, f64)>>> = points.iter().map(Point::summary).collect();
    let not_run: Vec<bool> = points.iter().map(Point::not_run).collect();
    let mut written = Vec::new();
    for group in design.measure.groups() {
        let cells: Vec<Option<f64>> = summaries
            .iter()
            .map(|s| {
                s.as_ref().map(|s| {
                    group
                        .columns
                        .iter()
                        .map(|&k| s[k].0)
                        .fold(f64::NEG_INFINITY, f64::max)
                })
            })
            .collect();
        let path = out.join(format!("heatmap_{}.png", group.name));
        let what = group.words.clone();
        let legend = if not_run.iter().any(|&n| n) {
            "black: failed, grey: not run"
        } else {
            "black: failed"
        };
        let title = match design.seeds {
            Some(n) => format!("{what}, mean of {n} seeds ({legend})"),
            None => format!("{what} ({legend})"),
        };
        heatmap(
            &path,
            &Heatmap {
                title: &title,
                x: (labels[0], x),
                y: (labels[1], y),
                value_label: &what,
                cells: &cells,
                not_run: &not_run,
                log: group.log,
            },
        )
        .map_err(Error::Invalid)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes `sweep.csv` into `out`, and `sweep.png` for one axis or a heatmap per metric for
/// two; returns the CSV and the figures.
pub fn write_outputs(
    out: &Path,
    prepared: &Prepared,
    design: &Design,
    points: &[Point],
) -> Result<(PathBuf, Vec<PathBuf>)> {
    std::fs::create_dir_all(out).map_err(|e| Error::io("create", out, e))?;
    let csv = out.join("sweep.csv");
    write_csv(&csv, design, points)?;
    let labels: Vec<String> = design.axes.iter().map(|a| a.label(prepared)).collect();
    let figures = match design.axes.len() {
        1 => {
            let png = out.join("sweep.png");
            plot(&png, &labels[0], design, points)?;
            vec![png]
        }
        2 => heatmaps(out, [&labels[0], &labels[1]], design, points)?,
        // Beyond two axes a grid does not fit one picture: the CSV, the table and the report.
        _ => Vec::new(),
    };
    Ok((csv, figures))
}

/// The axes' names as the CSV, the table and the failures name them: `a.b=c.d` for an axis
/// that sets both to each value.
pub fn axis_names(design: &Design) -> Vec<String> {
    design.axes.iter().map(|a| a.names.join("=")).collect()
}

/// The RMS tracking error of every point that ran, as a table with a header line.
pub fn table(design: &Design, points: &[Point]) -> String {
    let mut table = axis_names(design)
        .iter()
        .map(|n| format!("{n:>10}"))
        .collect::<Vec<_>>()
        .join(" ");
    let (caption, shown) = design.measure.shown();
    for (legend, _) in shown.iter().take(2) {
        table.push_str(&format!(" {:>16}", short_legend(legend)));
    }
    table.push_str(&format!(
        "   ({caption}{})\n",
        if design.seeds.is_some() {
            ", mean over seeds"
        } else {
            ""
        }
    ));
    for point in points {
        if let Some(summary) = point.summary() {
            let values: Vec<String> = point.values.iter().map(|v| format!("{v:>10}")).collect();
            table.push_str(&values.join(" "));
            for (_, k) in shown.iter().take(2) {
                table.push_str(&format!(" {:>16.6}", summary[*k].0));
            }
            table.push('\n');
        }
    }
    table
}

/// A legend in a table's header: its first words.
fn short_legend(legend: &str) -> String {
    legend
        .split(" RMS")
        .next()
        .unwrap_or(legend)
        .chars()
        .take(16)
        .collect()
}

/// Each failed point as `name = value, ...` and why it failed.
pub fn failures<'a>(design: &Design, points: &'a [Point]) -> Vec<(String, &'a Error)> {
    let names = axis_names(design);
    points
        .iter()
        .filter(|point| !point.not_run())
        .filter_map(|point| {
            let why = point.failure()?;
            let at: Vec<String> = names
                .iter()
                .zip(&point.values)
                .map(|(n, v)| format!("{n} = {v}"))
                .collect();
            Some((at.join(", "), why))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isolated_cases_run_half_as_many_at_once_and_never_none() {
        assert_eq!(cases_at_once(8, false), 8);
        assert_eq!(cases_at_once(8, true), 4);
        assert_eq!(cases_at_once(2, true), 1);
        assert_eq!(cases_at_once(3, true), 1);
        assert_eq!(cases_at_once(1, true), 1);
        assert_eq!(cases_at_once(0, false), 1);
    }

    #[test]
    fn a_range_steps_in_decimal_and_ends_where_it_is_written_to() {
        let vary = parse_vary("fwd_delay.delay=0:0.3:0.1").expect("a range");
        assert_eq!(vary.values, [0.0, 0.1, 0.2, 0.3]);
        let delays = parse_vary("d.delay=0:4.95:0.05").expect("a range").values;
        assert_eq!(delays.len(), 100);
        let nearest = |k: usize| format!("{}e-2", 5 * k).parse::<f64>().expect("a number");
        assert!(delays.iter().enumerate().all(|(k, &v)| v == nearest(k)));
        assert_eq!(delays[3], 0.15);
        assert_eq!(
            parse_vary("a.b=-1e-3:2E-3:0.5e-3").expect("a range").values,
            [-0.001, -0.0005, 0.0, 0.0005, 0.001, 0.0015, 0.002]
        );
        // A stop between two steps is not reached.
        assert_eq!(
            parse_vary("a.b=1:2:0.3").expect("a range").values,
            [1.0, 1.3, 1.6, 1.9]
        );
    }

    #[test]
    fn a_range_beyond_exact_scaling_is_stepped_in_binary() {
        let vary = parse_vary("a.b=1e-300:1e300:1e299").expect("a range");
        assert_eq!(vary.values.len(), 11);
        assert!(parse_vary("a.b=0:1:0.00001").is_err(), "100 001 values");
        assert!(parse_vary("a.b=0:1:-0.1").is_err());
        assert!(parse_vary("a.b=0:x:0.1").is_err());
    }
}
