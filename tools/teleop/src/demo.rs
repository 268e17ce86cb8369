//! The paper's case in one run: the sinks that listen to it (metrics and Fig. 2-8), then
//! `metrics.json`, the figures and a summary.

use std::path::Path;

use cosim::error::{Error, Result};
use cosim::grid::Grid;
use cosim::plan::Plan;
use cosim::sink::Sink;

use crate::figures::Figures;
use crate::metrics::MetricsSink;
use crate::{BACKWARD_DELAY, forward_delay};

/// What a demo run streams into besides its CSV.
pub struct Demo {
    metrics: MetricsSink,
    figures: Figures,
    delay: f64,
    backward: Option<f64>,
}

impl Demo {
    /// The listeners for a run of `plan` on `grid`.
    pub fn new(plan: &Plan, grid: &Grid) -> Result<Demo> {
        let delay = forward_delay(plan).map_err(Error::Invalid)?;
        let backward = match plan.value_of(BACKWARD_DELAY, "delay") {
            Some(cosim::plan::Scalar::Real(d)) => Some(d),
            _ => None,
        };
        Ok(Demo {
            metrics: MetricsSink::new(grid.step, delay),
            figures: Figures::new(grid.points(), grid.step, delay),
            delay,
            backward,
        })
    }

    /// The delays, as the summary and the figures' captions state them.
    pub fn delays(&self) -> String {
        match self.backward {
            Some(b) => format!("delays T = {} s forward, {b} s backward", self.delay),
            None => format!("delay T = {} s forward", self.delay),
        }
    }

    /// The sinks to run the master with.
    pub fn sinks(&mut self) -> Vec<&mut (dyn Sink + 'static)> {
        vec![&mut self.metrics, &mut self.figures]
    }

    /// Writes `metrics.json` and the figures into `out`; returns the summary to show, naming
    /// the system `name` run on `grid`. A run that did not reach its stop time (`complete`
    /// false) is written over the rows it has, and marked partial in both.
    pub fn write(&self, out: &Path, name: &str, grid: &Grid, complete: bool) -> Result<String> {
        let metrics = self.metrics.metrics()?;
        let (first, last) = self.metrics.span();
        let json = out.join("metrics.json");
        cosim::output::write(&json, metrics.to_json((!complete).then_some(last)).as_bytes())?;
        let written = self
            .figures
            .write(out, &self.delays(), (!complete).then_some(last))?;
        let partial = if complete {
            String::new()
        } else {
            format!(" (partial: interrupted, the metrics and figures cover {first} to {last} s)")
        };
        let mut summary = format!(
            "\n{} from {} to {} s, step {} s, {}{partial}:\n  {:<36} {:>12} {:>12}\n",
            fmi_import::text::cap(name),
            grid.start,
            grid.stop,
            grid.step,
            self.delays(),
            "metric",
            "joint 1",
            "joint 2"
        );
        for (metric, [a, b]) in metrics.rows() {
            summary.push_str(&format!("  {metric:<36} {a:>12.5} {b:>12.5}\n"));
        }
        summary.push_str(&format!(
            "wrote {} and {} figures: {}",
            fmi_import::text::path(&json),
            written.len(),
            written.join(", ")
        ));
        Ok(summary)
    }
}
