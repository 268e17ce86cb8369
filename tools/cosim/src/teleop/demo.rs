//! `cosim demo`: the paper's case in one run: its CSV, `metrics.json`, Fig. 2-8, a summary.

use crate::cli::RunArgs;
use crate::error::{Error, Result};
use crate::run::{Finish, simulate};
use crate::setup::prepare;
use crate::teleop::figures::Figures;
use crate::teleop::forward_delay;
use crate::teleop::metrics::MetricsSink;

/// Runs the system with the metrics and the figures listening, then writes them.
pub fn command(args: &RunArgs) -> Result<Finish> {
    let prepared = prepare(args)?;
    let delay = forward_delay(&prepared, &[])?;
    let grid = prepared.grid.clone();
    let mut metrics = MetricsSink::new(grid.step, delay);
    let mut figures = Figures::new(grid.points(), grid.step, delay);
    let master = prepared.master(&[])?;
    let finish = simulate(
        &prepared,
        master,
        &args.out,
        &args.outputs,
        args.quiet,
        vec![&mut metrics, &mut figures],
    )?;
    if let Finish::Interrupted(_) = finish {
        return Ok(finish);
    }
    let metrics = metrics.metrics()?;
    let json = args.out.join("metrics.json");
    std::fs::write(&json, metrics.to_json()).map_err(|e| Error::io("write", &json, e))?;
    let written = figures.write(&args.out)?;
    let mut summary = format!(
        "\n{} over {} s at h = {} s, delay {delay} s:\n  {:<36} {:>12} {:>12}\n",
        fmi_import::text::cap(&prepared.system.name),
        grid.stop - grid.start,
        grid.step,
        "metric",
        "joint 1",
        "joint 2"
    );
    for (name, [a, b]) in metrics.rows() {
        summary.push_str(&format!("  {name:<36} {a:>12.5} {b:>12.5}\n"));
    }
    summary.push_str(&format!(
        "wrote {} and {} figures: {}",
        fmi_import::text::path(&json),
        written.len(),
        written.join(", ")
    ));
    crate::say(&summary);
    Ok(finish)
}
