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
    /// The control law and its gains (`adaptive, C1 = 1, C2 = 0.001, Gamma = 100, eps = 0.1`).
    law: String,
    /// The operator's force profile (`pulses, A = 5 N`).
    profile: String,
}

/// `component.variable` as the run starts it, in words (`?` when it has no such variable).
fn start_value(plan: &Plan, component: &str, variable: &str) -> String {
    match plan.value_of(component, variable) {
        Some(cosim::plan::Scalar::Real(x)) => format!("{x}"),
        Some(cosim::plan::Scalar::Integer(i)) => format!("{i}"),
        Some(cosim::plan::Scalar::Boolean(b)) => format!("{b}"),
        Some(cosim::plan::Scalar::String(s)) => s,
        None => "?".into(),
    }
}

/// The control law of the master's controller, in words.
fn law(plan: &Plan) -> String {
    let gain = |v: &str| start_value(plan, "master_ctrl", v);
    let gains = format!("C1 = {}, C2 = {}", gain("C1"), gain("C2"));
    if gain("adaptive") == "false" {
        format!("fixed gain k0 = {}, {gains}", gain("k0"))
    } else {
        format!(
            "adaptive, {gains}, Gamma = {}, eps = {}",
            gain("Gamma"),
            gain("eps")
        )
    }
}

/// The operator's force profile, in words.
fn profile(plan: &Plan) -> String {
    let amplitude = start_value(plan, "operator", "amplitude");
    match start_value(plan, "operator", "profile").as_str() {
        "0" => "no operator force".into(),
        "1" => format!("pulses, A = {amplitude} N"),
        "2" => format!(
            "sine, A = {amplitude} N, f = {} Hz",
            start_value(plan, "operator", "frequency")
        ),
        "3" => format!("step, A = {amplitude} N"),
        other => format!("profile {other}"),
    }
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
            law: law(plan),
            profile: profile(plan),
        })
    }

    /// The delays, as the summary and the figures' captions state them.
    pub fn delays(&self) -> String {
        match self.backward {
            Some(b) => format!("delays T = {} s forward, {b} s backward", self.delay),
            None => format!("delay T = {} s forward", self.delay),
        }
    }

    /// The case in one line: the delays, the control law and its gains, the operator's profile.
    pub fn case(&self) -> String {
        format!("{}; {}; {}", self.delays(), self.law, self.profile)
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
            .write(out, &self.case(), (!complete).then_some(last))?;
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
            self.case(),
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
