//! `cosim`: run FMI 2.0 Co-Simulation FMUs and SSP systems, write CSV results, and the
//! teleoperation application's demo and sweeps. A thin layer over the `cosim` library: flags in,
//! progress and one-line reports out.
#![forbid(unsafe_code)]

mod cli;
mod demo;
mod interrupt;
mod progress;
mod run;
mod sweep;

use std::process::ExitCode;

use clap::Parser;
use cli::{Cli, Command};
use cosim::info;
use run::Finish;

/// Prints `text` on stdout; a closed stdout (`cosim info X | head -1`) is not an error.
fn say(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}").and_then(|()| out.flush());
}

fn dispatch(command: &Command) -> cosim::error::Result<Finish> {
    match command {
        Command::Info { path } => {
            say(info::text(path)?.trim_end());
            Ok(Finish::Done)
        }
        Command::Run(args) => run::command(args),
        Command::Demo(args) => demo::command(args),
        Command::Sweep {
            run,
            vary,
            seeds,
            resume,
        } => sweep::command(run, vary, *seeds, *resume),
        Command::Report { folder } => {
            let case = format!("results in {}", fmi_import::text::path(folder));
            let path = teleop::report::write(folder, &case)?;
            say(&format!("wrote {}", fmi_import::text::path(&path)));
            Ok(Finish::Done)
        }
        Command::Plot {
            csv,
            columns,
            out,
            title,
            ylabel,
            system,
        } => {
            // Without a title or label, the chart says what it draws and from which file.
            let file = csv
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned());
            let title = if title.is_empty() {
                format!("{} in {file}", columns.join(", "))
            } else {
                title.clone()
            };
            let mut ylabel = if ylabel.is_empty() {
                columns.join(", ")
            } else {
                ylabel.clone()
            };
            if let Some(system) = system {
                let units = cosim::info::column_units(system)?;
                let drawn = cosim::plot::matching_columns(csv, columns)?;
                let found: std::collections::BTreeSet<&String> =
                    drawn.iter().filter_map(|c| units.get(c)).collect();
                if let [unit] = found.into_iter().collect::<Vec<_>>()[..]
                    && drawn.iter().all(|c| units.contains_key(c))
                {
                    ylabel = format!("{ylabel} ({unit})");
                }
            }
            cosim::plot::csv_columns(csv, columns, out, &title, &ylabel)?;
            say(&format!("wrote {}", fmi_import::text::path(out)));
            Ok(Finish::Done)
        }
        #[cfg(unix)]
        Command::Worker { flags } => {
            let options = cosim::isolate::worker_options(flags).map_err(cosim::error::Error::Invalid)?;
            cosim::isolate::worker::serve(options).map(|()| Finish::Done)
        }
    }
}

fn main() -> ExitCode {
    // Help and version print as clap prints them; a mistake is our one `error:` line, exit 1.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's message up to its usage lines, on one line.
            let text = e.render().to_string();
            let said: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .filter(|l| !l.is_empty())
                .collect();
            let said = said.join(" ");
            let said = said.trim_start_matches("error: ");
            eprintln!("error: {said} (`cosim --help` lists the options)");
            return ExitCode::FAILURE;
        }
    };
    interrupt::flag();
    std::panic::set_hook(Box::new(|_| {}));
    let outcome = std::panic::catch_unwind(|| dispatch(&cli.command));
    fmi_import::scratch::remove_run_folder();
    match outcome {
        Ok(Ok(Finish::Done)) => ExitCode::SUCCESS,
        Ok(Ok(Finish::Interrupted(signal))) => ExitCode::from(interrupt::exit_code(signal)),
        Ok(Err(error)) if error.interrupted().is_some() => {
            eprintln!("{error}");
            ExitCode::from(interrupt::exit_code(error.interrupted().unwrap_or(2)))
        }
        Ok(Err(error)) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
        Err(panic) => {
            let text = panic
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| panic.downcast_ref::<String>().map(String::as_str));
            eprintln!(
                "error: internal error ({}); please report it",
                text.unwrap_or("unknown")
            );
            ExitCode::FAILURE
        }
    }
}
