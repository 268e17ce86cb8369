//! `cosim`: run FMI 2.0 Co-Simulation FMUs and SSP systems, write CSV results.
#![forbid(unsafe_code)]

use std::process::ExitCode;

use clap::Parser;
use cosim::cli::{Cli, Command};
use cosim::run::Finish;
use cosim::{info, interrupt, isolate, run, say, teleop};

fn dispatch(command: &Command) -> cosim::error::Result<Finish> {
    match command {
        Command::Info { path } => {
            say(info::text(path)?.trim_end());
            Ok(Finish::Done)
        }
        Command::Run(args) => run::command(args),
        Command::Demo(args) => teleop::demo::command(args),
        Command::Sweep { run, vary, seeds } => teleop::sweep::command(run, vary, *seeds),
        Command::Plot {
            csv,
            columns,
            out,
            title,
            ylabel,
        } => cosim::plot::command(csv, columns, out, title, ylabel).map(|()| Finish::Done),
        Command::Worker {
            root,
            shown,
            python,
            verbose,
        } => isolate::worker::serve(root, shown, *python, *verbose).map(|()| Finish::Done),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::flag();
    std::panic::set_hook(Box::new(|_| {}));
    let outcome = std::panic::catch_unwind(|| dispatch(&cli.command));
    fmi_import::scratch::remove_run_folder();
    match outcome {
        Ok(Ok(Finish::Done)) => ExitCode::SUCCESS,
        Ok(Ok(Finish::Interrupted(signal))) => ExitCode::from(interrupt::exit_code(signal)),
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
