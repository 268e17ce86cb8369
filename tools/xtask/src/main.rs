//! `cargo xtask <command>`: packaging, the demo and the full test suite, in one place.
#![forbid(unsafe_code)]

mod bench;
mod package;
mod python;
mod teleoperation;
mod wine;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const HELP: &str = "\
usage: cargo xtask <command>

commands:
  package   build the release FMUs, write them and Teleoperation.ssp to target/fmu/
  demo      package, then run the paper's case in our master: out/ gets the CSV, metrics.json, Fig. 2-8
  test      package, run every Rust test (the master's also for Windows, under Wine), install teleop_fmi, then the pytest suite (FMPy, libcosim) in target/venv
  bench     the paper's case in our master, the floor (model code without FMI), libcosim and FMPy
  help      this text
";

/// The repository root (the workspace that contains this crate).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace root exists")
}

/// Runs a command in the repository root, failing with the command line if it fails.
fn run(command: &mut Command) -> Result<(), String> {
    let line = format!("{command:?}");
    let status = command
        .current_dir(root())
        .status()
        .map_err(|e| format!("cannot start {line}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{line} failed ({status})"))
    }
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn test() -> Result<(), String> {
    let started = std::time::Instant::now();
    package::package_all()?;
    run(cargo().args(["build", "--release", "-p", "cosim-cli"]))?;
    // The Windows build of the master, which the tests run under Wine.
    run(cargo().args([
        "build",
        "--release",
        "-p",
        "cosim-cli",
        "--target",
        package::WINDOWS,
    ]))?;
    run(cargo().args(["test", "--workspace", "--quiet"]))?;
    wine::test()?;
    // The bench's own workspace: its monolithic loop must stay an honest limit.
    run(cargo()
        .args(["test", "--quiet", "--manifest-path", "tools/bench/Cargo.toml"])
        .env("CARGO_TARGET_DIR", root().join("target/bench-build")))?;
    let python = python::venv()?;
    python::install_teleop_fmi(&python)?;
    run(Command::new(python).args(["-m", "pytest", "tests", "-q", "-p", "no:cacheprovider"]))?;
    println!(
        "cargo xtask test: the FMUs packaged, the Rust tests of both workspaces and the pytest suite all passed in {:.0} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn demo() -> Result<(), String> {
    package::package_all()?;
    eprintln!(
        "cargo xtask demo: building cosim (cargo build --release -p cosim-cli; quick when it is up to date)"
    );
    run(cargo().args(["build", "--release", "-p", "cosim-cli"]))?;
    eprintln!("cargo xtask demo: the paper's case, 20 s at a 1 ms step, into out/");
    run(Command::new("target/release/cosim").args(["demo", "target/fmu/Teleoperation.ssp", "--out", "out"]))
}

fn main() -> ExitCode {
    let command = std::env::args().nth(1).unwrap_or_else(|| "help".into());
    let result = match command.as_str() {
        "package" => package::package_all(),
        "demo" => demo(),
        "test" => test(),
        "bench" => bench::bench(),
        "help" | "--help" | "-h" => {
            print!("{HELP}");
            Ok(())
        }
        other => Err(format!("unknown command `{other}`\n\n{HELP}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
