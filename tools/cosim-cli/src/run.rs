//! `cosim run`: one run streamed to its CSV (and to any other sinks), reported in one line.

use std::path::{Path, PathBuf};

use cosim::csv::CsvSink;
use cosim::error::{Error, Result};
use cosim::master::{End, Master, Watch};
use cosim::setup::Prepared;
use cosim::sink::{Sink, Tee};

use crate::cli::RunArgs;
use crate::interrupt;
use crate::progress::Progress;

/// How a finished run is reported to the user.
pub enum Finish {
    /// It reached its stop time or a component asked to end it: exit 0.
    Done,
    /// A signal stopped it: exit 128 + the signal.
    Interrupted(usize),
}

fn rows(n: u64) -> String {
    if n == 1 {
        "1 row".into()
    } else {
        format!("{n} rows")
    }
}

/// The CSV file of a system's run in `out` (a plain name: the SSD cannot choose the path).
pub fn csv_path(prepared: &Prepared, out: &Path) -> PathBuf {
    out.join(format!("{}.csv", prepared.system.file_stem()))
}

/// Runs `master` with its CSV (`--outputs`, `--output-interval`) and `extra` sinks; prints what
/// was written, or returns the error that stopped it (the rows so far stay in the file).
pub fn simulate(
    prepared: &Prepared,
    mut master: Master,
    args: &RunArgs,
    extra: Vec<&mut (dyn Sink + 'static)>,
) -> Result<Finish> {
    for warning in prepared.warnings() {
        eprintln!("warning: {warning}");
    }
    // Columns that match nothing are refused before the run, not at its first row.
    cosim::csv::select_named(&prepared.checked.columns, &args.outputs, "--outputs")?;
    let path = csv_path(prepared, &args.out);
    let mut csv = CsvSink::create(&path, &args.outputs, prepared.every)?.raw_strings(args.raw_strings);
    let mut progress = Progress::new(master.grid().steps(), "steps", args.quiet);
    let outcome = {
        let mut sinks: Vec<&mut (dyn Sink + 'static)> = vec![&mut csv];
        sinks.extend(extra);
        let mut tee = Tee(sinks);
        let mut update = |done, total| progress.update(done, total);
        master.run(
            &mut tee,
            &mut Watch {
                interrupt: interrupt::flag(),
                progress: &mut update,
            },
        )
    };
    progress.finish();
    let shown = fmi_import::text::path(&path);
    let written = match outcome.threads {
        1 => rows(csv.rows()),
        n => format!("{}; stepped on {n} threads", rows(csv.rows())),
    };
    match outcome.end {
        End::Completed => {
            crate::say(&format!("wrote {shown} ({written})"));
            Ok(Finish::Done)
        }
        End::Terminated { component, time } => {
            crate::say(&format!(
                "{component} asked to end the simulation at t = {time}; wrote {shown} ({written})"
            ));
            Ok(Finish::Done)
        }
        End::Interrupted { signal, time } => {
            eprintln!("interrupted at t = {time}; {written} in {shown}");
            Ok(Finish::Interrupted(signal))
        }
        End::Failed(error) => Err(Error::Invalid(format!(
            "the run stopped early, {error}; {}",
            on_disk(&path)
        ))),
    }
}

/// What a failed run's CSV holds, counted in the file (a full disk may have cut it short of
/// the rows the master handed over).
fn on_disk(path: &Path) -> String {
    use std::io::Read;
    let shown = fmi_import::text::path(path);
    let Ok(file) = std::fs::File::open(path) else {
        return format!("{shown} could not be written");
    };
    let (mut lines, mut last, mut buffer) = (0u64, b'\n', vec![0; 1 << 16]);
    let mut reader = std::io::BufReader::new(file);
    while let Ok(n @ 1..) = reader.read(&mut buffer) {
        lines += buffer[..n].iter().filter(|&&b| b == b'\n').count() as u64;
        last = buffer[n - 1];
    }
    let whole = lines.saturating_sub(1);
    let cut = if last == b'\n' { "" } else { " and a cut one" };
    format!("the {} up to then{cut} are in {shown}", rows(whole))
}

/// `cosim run`.
pub fn command(args: &crate::cli::RunArgs) -> Result<Finish> {
    let prepared = cosim::setup::prepare(&args.config())?;
    let master = prepared.master(&prepared.checked)?;
    simulate(&prepared, master, args, Vec::new())
}
