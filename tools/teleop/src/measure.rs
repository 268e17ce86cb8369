//! What a sweep measures of each run: the teleoperation metrics of docs/INTERFACE.md's system
//! (per joint), or, for any system, the RMS, the largest magnitude and the final value of the
//! output columns a user chooses.

use cosim::error::{Error, Result};
use cosim::plan::{Column, Kind, Plan};
use cosim::sink::{Row, Sink};

use crate::forward_delay;
use crate::metrics::{MetricsSink, NAMES};

/// What a sweep measures.
#[derive(Debug, Clone, PartialEq)]
pub enum Measure {
    /// The metrics of `metrics.rs`, per joint.
    Teleoperation,
    /// RMS, largest magnitude and final value of each of these Real columns.
    Outputs(Vec<String>),
}

/// Value columns drawn together: one heatmap shows the largest of them.
pub struct Group {
    /// Its name in file names (`tracking_rms_rad`).
    pub name: String,
    /// What it measures, in words with its unit.
    pub words: String,
    /// Its value columns.
    pub columns: Vec<usize>,
    /// Whether its colours follow the logarithm.
    pub log: bool,
}

/// The statistics taken of each chosen column.
const STATISTICS: [&str; 3] = ["rms", "max_abs", "final"];

impl Measure {
    /// The measure of `plan` when the user chose `outputs` (patterns): those columns, or the
    /// teleoperation metrics when none is chosen (refused for another system).
    pub fn of(plan: &Plan, outputs: &[String], option: &str) -> Result<Measure> {
        if outputs.is_empty() {
            forward_delay(plan).map_err(|why| {
                Error::Invalid(format!(
                    "{why}; to sweep another system, choose the outputs to measure with {option} (their RMS, largest magnitude and final value)"
                ))
            })?;
            return Ok(Measure::Teleoperation);
        }
        let reals: Vec<Column> = plan
            .columns
            .iter()
            .filter(|c| c.kind == Kind::Real)
            .cloned()
            .collect();
        let chosen = cosim::csv::select_named(&reals, outputs, option)?;
        Ok(Measure::Outputs(chosen.into_iter().map(|c| c.name).collect()))
    }

    /// The value columns of one run, in order.
    pub fn columns(&self) -> Vec<String> {
        match self {
            Measure::Teleoperation => NAMES
                .iter()
                .flat_map(|n| (1..=2).map(move |j| format!("{n}[{j}]")))
                .collect(),
            Measure::Outputs(names) => names
                .iter()
                .flat_map(|n| STATISTICS.iter().map(move |s| format!("{n} {s}")))
                .collect(),
        }
    }

    /// The heatmaps of a two-axis sweep: one per group.
    pub fn groups(&self) -> Vec<Group> {
        match self {
            Measure::Teleoperation => NAMES
                .iter()
                .enumerate()
                .map(|(k, n)| Group {
                    name: n.to_string(),
                    words: format!("{}, larger joint", crate::metrics::describe(n)),
                    columns: vec![2 * k, 2 * k + 1],
                    log: n.contains("total_variation"),
                })
                .collect(),
            Measure::Outputs(_) => self
                .columns()
                .into_iter()
                .enumerate()
                .map(|(k, c)| Group {
                    name: c.replace(' ', "_"),
                    words: c,
                    columns: vec![k],
                    log: false,
                })
                .collect(),
        }
    }

    /// What the table and `sweep.png` show: their caption and (legend, value column) pairs.
    pub fn shown(&self) -> (String, Vec<(String, usize)>) {
        match self {
            Measure::Teleoperation => (
                "RMS of q_m(t - T) - q_s(t), T the forward delay, rad".into(),
                (0..2)
                    .map(|j| (format!("joint {} RMS of q_m(t - T) - q_s(t)", j + 1), j))
                    .collect(),
            ),
            Measure::Outputs(names) => (
                "RMS of each output".into(),
                names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| (format!("{n} RMS"), i * STATISTICS.len()))
                    .collect(),
            ),
        }
    }

    /// A sink that measures one run of `plan` stepping by `step`.
    pub fn sink(&self, plan: &Plan, step: f64) -> Result<Box<dyn Measuring>> {
        Ok(match self {
            Measure::Teleoperation => {
                let delay = forward_delay(plan).map_err(Error::Invalid)?;
                Box::new(MetricsSink::new(step, delay))
            }
            Measure::Outputs(names) => Box::new(OutputsSink {
                names: names.clone(),
                slots: Vec::new(),
                squares: vec![0.0; names.len()],
                largest: vec![0.0; names.len()],
                last: vec![f64::NAN; names.len()],
                rows: 0,
            }),
        })
    }
}

/// A sink whose run ends in measured values (the measure's columns, in order).
pub trait Measuring: Sink {
    /// The values measured over the rows seen, or why they are not defined.
    fn values(&self) -> Result<Vec<f64>>;
}

impl Measuring for MetricsSink {
    fn values(&self) -> Result<Vec<f64>> {
        Ok(self
            .metrics()?
            .rows()
            .into_iter()
            .flat_map(|(_, pair)| pair)
            .collect())
    }
}

/// RMS, largest magnitude and final value of chosen Real columns.
struct OutputsSink {
    names: Vec<String>,
    slots: Vec<usize>,
    squares: Vec<f64>,
    largest: Vec<f64>,
    last: Vec<f64>,
    rows: u64,
}

impl Sink for OutputsSink {
    fn start(&mut self, columns: &[Column]) -> Result<()> {
        self.slots = self
            .names
            .iter()
            .map(|n| crate::metrics::real_slot(columns, n))
            .collect::<Result<_>>()?;
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        for (k, &slot) in self.slots.iter().enumerate() {
            let x = row.real[slot];
            self.squares[k] += x * x;
            self.largest[k] = self.largest[k].max(x.abs());
            self.last[k] = x;
        }
        self.rows += 1;
        Ok(())
    }
}

impl Measuring for OutputsSink {
    fn values(&self) -> Result<Vec<f64>> {
        if self.rows == 0 {
            return Err(Error::Invalid("the run has no rows".into()));
        }
        let n = self.rows as f64;
        Ok((0..self.names.len())
            .flat_map(|k| [(self.squares[k] / n).sqrt(), self.largest[k], self.last[k]])
            .collect())
    }
}
