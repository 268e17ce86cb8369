//! `cosim demo`: the paper's case in one run: its CSV, `metrics.json`, Fig. 2-8, a summary.

use cosim::error::Result;
use cosim::setup::prepare;
use teleop::demo::Demo;

use crate::cli::RunArgs;
use crate::run::{Finish, simulate};

/// Runs the system with the metrics and the figures listening, then writes them.
pub fn command(args: &RunArgs) -> Result<Finish> {
    cosim::output::check_writable(&args.out)?;
    let prepared = prepare(&args.config())?;
    let mut demo = Demo::new(&prepared.checked, &prepared.grid)?;
    let master = prepared.master(&prepared.checked)?;
    let finish = simulate(&prepared, master, args, demo.sinks())?;
    let complete = !matches!(finish, Finish::Interrupted(_));
    match demo.write(&args.out, &prepared.system.name, &prepared.grid, complete) {
        Ok(summary) => {
            let case = summary
                .trim()
                .lines()
                .next()
                .unwrap_or_default()
                .trim_end_matches(':');
            let report = teleop::report::write(&args.out, case)?;
            crate::say(&format!("{summary}\nwrote {}", fmi_import::text::path(&report)));
        }
        // An interrupted run too short for the metrics keeps its CSV; say why nothing else.
        Err(e) if !complete => eprintln!("no metrics or figures: {e}"),
        Err(e) => return Err(e),
    }
    Ok(finish)
}
