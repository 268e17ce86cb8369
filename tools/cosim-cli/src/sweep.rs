//! `cosim sweep`: the cases of a sweep run on every core with a progress bar, then its CSV,
//! figures and table; a failed case makes the sweep exit non-zero.

use std::sync::atomic::Ordering;

use cosim::error::{Error, Result};
use cosim::setup::prepare;
use teleop::journal::Journal;
use teleop::measure::Measure;
use teleop::sweep::{Design, failures, parse_vary, sweep, table, write_outputs};

use crate::cli::RunArgs;
use crate::interrupt;
use crate::progress::Progress;
use crate::run::Finish;

/// Most `--vary` axes of one sweep.
const MAX_AXES: usize = 6;

/// The design `--vary` and `--seeds` describe.
fn design(vary: &[String], seeds: Option<u32>) -> Result<Design> {
    if vary.len() > MAX_AXES {
        return Err(Error::Invalid(format!(
            "--vary is given {} times; a sweep has at most {MAX_AXES} axes",
            vary.len()
        )));
    }
    let design = Design {
        axes: vary.iter().map(|v| parse_vary(v)).collect::<Result<_>>()?,
        seeds,
        // Chosen once the system is loaded (`Measure::of`).
        measure: Measure::Teleoperation,
    };
    design.check()?;
    Ok(design)
}

/// `cosim sweep`.
pub fn command(args: &RunArgs, vary: &[String], seeds: Option<u32>, resume: bool) -> Result<Finish> {
    if args.output_interval.is_some() {
        return Err(Error::Invalid(
            "--output-interval does nothing in a sweep, which writes one row of measures per case and no time series; remove it (cosim run writes a case's time series)".into(),
        ));
    }
    let mut design = design(vary, seeds)?;
    cosim::output::check_writable(&args.out)?;
    let prepared = prepare(&args.config())?;
    design.measure = Measure::of(&prepared.checked, &args.outputs, "--outputs")?;
    for warning in prepared.warnings() {
        eprintln!("warning: {warning}");
    }
    // What makes the cases what they are: a journal of other cases is not resumed.
    let fingerprint = format!(
        "{} from {} to {} step {}, jacobi {}, --param {:?}, --parameter-set {:?}, {:?}",
        fmi_import::text::path(&args.path),
        prepared.grid.start,
        prepared.grid.stop,
        prepared.grid.step,
        args.jacobi,
        args.params,
        args.parameter_sets,
        design
    );
    let journal = if resume {
        Journal::resume(&args.out, &fingerprint, design.measure.columns().len())?
    } else {
        Journal::start(&args.out, &fingerprint)?
    };
    let total = design.cases();
    let progress = std::sync::Mutex::new((Progress::new(total, "cases", args.quiet), 0u64));
    let points = sweep(&prepared, &design, interrupt::flag(), Some(&journal), || {
        if let Ok(mut p) = progress.lock() {
            p.1 += 1;
            let done = p.1;
            p.0.update(done, total);
        }
    })?;
    if let Ok(p) = progress.lock() {
        p.0.finish();
    }
    let (csv, figures) = write_outputs(&args.out, &prepared, &design, &points)?;
    let case = format!(
        "{} sweep: {}",
        prepared.system.name,
        design
            .axes
            .iter()
            .map(|a| format!("{} over {} values", a.names.join(" = "), a.values.len()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    teleop::report::write(&args.out, &case)?;
    let shown: Vec<String> = std::iter::once(&csv)
        .chain(figures.iter().take(1))
        .map(|p| fmi_import::text::path(p))
        .collect();
    let more = match figures.len() {
        0 | 1 => String::new(),
        n => format!(" (and {} more heatmaps)", n - 1),
    };
    crate::say(&format!(
        "{}wrote {}{more}",
        table(&design, &points),
        shown.join(" and ")
    ));
    let signal = interrupt::flag().load(Ordering::Relaxed);
    let not_run = points.iter().filter(|p| p.not_run()).count();
    if signal != 0 {
        eprintln!(
            "interrupted; the cases finished before are in {} ({not_run} of {} points not run: `cosim sweep` with the same options and --resume runs them)",
            fmi_import::text::path(&csv),
            points.len()
        );
        return Ok(Finish::Interrupted(signal));
    }
    journal.remove()?;
    let failed = failures(&design, &points);
    for (at, why) in &failed {
        eprintln!("case {at}: failed: {why}");
    }
    if failed.is_empty() {
        Ok(Finish::Done)
    } else {
        Err(Error::Invalid(format!(
            "{} of {} cases failed (listed above; their rows in {} say why)",
            failed.len(),
            points.len(),
            fmi_import::text::path(&csv)
        )))
    }
}
