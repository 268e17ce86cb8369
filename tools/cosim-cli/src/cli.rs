//! The command line of `cosim`, as clap definitions, and the typed run configuration of the
//! `cosim` library they become.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use cosim::master::Threads;
use cosim::plan::Overrides;
use cosim::setup::{OptionNames, RunConfig};
use cosim::stepping::Stepping;
use fmi_import::PythonPreload;

/// The command line: one subcommand.
#[derive(Parser)]
#[command(
    name = "cosim",
    version,
    about = "Co-simulation master for FMI 2.0 Co-Simulation FMUs and SSP 1.0 systems",
    after_help = "Exit status: 0 when the run reaches its stop time or an FMU asks to terminate; \
                  1 on an error (one `error:` line); 130 / 143 when SIGINT / SIGTERM stopped it \
                  (the rows up to then are in the CSV)."
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// How libpython is made available to FMUs built with pythonfmu.
#[derive(Clone, Copy, ValueEnum)]
pub enum Python {
    /// Make libpython global only when an FMU fails for lack of it (pythonfmu FMUs).
    Auto,
    /// Always, before loading any FMU.
    Always,
    /// Never.
    Never,
}

impl From<Python> for PythonPreload {
    fn from(python: Python) -> PythonPreload {
        match python {
            Python::Auto => PythonPreload::Automatic,
            Python::Always => PythonPreload::Always,
            Python::Never => PythonPreload::Never,
        }
    }
}

/// How the library's messages name the run's options: by their flags.
pub const FLAGS: OptionNames = OptionNames {
    step: "--step",
    stop: "--stop",
    param: "--param",
    parameter_set: "--parameter-set",
    output_interval: "--output-interval",
    outputs: "--outputs",
    interface: "--interface",
    isolate: "--isolate",
    isolate_group: "--isolate-group",
    call_timeout: "--call-timeout",
};

/// What `demo` and `sweep` run.
const TELEOPERATION_PATH: &str = "The teleoperation system of docs/INTERFACE.md (its fwd_delay, arms and controllers): an .ssp, an .ssd or a folder holding SystemStructure.ssd";

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Show an FMU's variables and capabilities, or an SSP system's components, connections,
    /// bound parameters and parameter sets (no FMU binary is loaded).
    Info {
        /// An .fmu, an .ssp, an .ssd or a folder holding SystemStructure.ssd.
        path: PathBuf,
    },
    /// Simulate an SSP system (or a single FMU) and write a CSV of its outputs.
    Run(RunArgs),
    /// Run the teleoperation system of docs/INTERFACE.md and write its CSV, metrics.json and the
    /// paper's Fig. 2-8 as PNG files, with a summary on the terminal.
    #[command(mut_arg("path", |a| a.help(TELEOPERATION_PATH)))]
    Demo(RunArgs),
    /// Run a system many times in parallel, varying parameters on one or more axes; writes one
    /// row of measures per case (sweep.csv: the teleoperation metrics, or with --outputs the
    /// RMS, largest magnitude and final value of those columns, for any system), sweep.png or
    /// a heatmap per measure over two axes, and report.html.
    Sweep {
        /// The run every case starts from.
        #[command(flatten)]
        run: RunArgs,
        /// What to vary: `component.variable[,component.variable]=start:stop:step` (stop
        /// included, stepped in decimal: `0:0.3:0.1` ends at 0.3) or `=v1,v2,...`; e.g.
        /// `fwd_delay.delay,bwd_delay.delay=0:5:0.5`. Given
        /// more than once (up to six times), the cases are the grid of all; two axes draw a
        /// heatmap per metric, more are in the CSV, the table and the report.
        #[arg(long, required = true, allow_hyphen_values = true)]
        vary: Vec<String>,
        /// Run every case with the seeds 1..=N (every component's `seed` parameter) and report
        /// the mean and the worst (largest) value of each metric.
        #[arg(long, value_name = "N")]
        seeds: Option<u32>,
        /// Go on with an interrupted sweep of the same options in the same --out: run only the
        /// cases its journal (OUT/sweep.journal) does not hold; the results equal an
        /// uninterrupted sweep's.
        #[arg(long)]
        resume: bool,
    },
    /// Write report.html for a results folder of `demo` or `sweep` (they write it too): the
    /// case, the metrics, every figure and an interactive plot of any CSV column, in one page
    /// that needs no network.
    Report {
        /// The folder.
        folder: PathBuf,
    },
    /// Draw columns of a results CSV (ours or FMPy's) against time as a PNG line chart (and an
    /// SVG beside it).
    Plot {
        /// The CSV: a `time` column, then one column per variable.
        csv: PathBuf,
        /// The columns to draw (`*` any text, `?` one character), e.g. `'slave_arm.q[?]'`.
        #[arg(long, value_name = "PATTERN", num_args = 1.., required = true)]
        columns: Vec<String>,
        /// The PNG to write.
        #[arg(long, default_value = "plot.png")]
        out: PathBuf,
        /// The chart's title.
        #[arg(long, default_value = "")]
        title: String,
        /// The y axis label.
        #[arg(long, default_value = "")]
        ylabel: String,
        /// The system (or FMU) the CSV came from: the y axis then says the drawn columns'
        /// unit, read from its descriptions.
        #[arg(long, value_name = "PATH")]
        system: Option<PathBuf>,
    },
    /// The process an isolated component runs in (started by `cosim run --isolate`).
    #[cfg(unix)]
    #[command(hide = true)]
    Worker {
        /// The flags its master gives it (`--python`, `--verbose`, `--solver`, `--rtol`,
        /// `--atol`), read by `cosim::isolate::worker_options`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        flags: Vec<String>,
    },
}

/// A Model Exchange integration method.
#[derive(Clone, Copy, ValueEnum)]
pub enum Solver {
    /// CVODE's BDF with Newton iteration and a dense Jacobian: stiff systems (FMPy's CVode).
    Bdf,
    /// CVODE's Adams-Moulton with fixed-point iteration: non-stiff systems.
    Adams,
}

impl From<Solver> for fmi_import::Method {
    fn from(solver: Solver) -> fmi_import::Method {
        match solver {
            Solver::Bdf => fmi_import::Method::Bdf,
            Solver::Adams => fmi_import::Method::Adams,
        }
    }
}

/// How Model Exchange FMUs are integrated (`--solver`, `--rtol`, `--atol`).
#[derive(Args, Clone)]
pub struct SolverArgs {
    /// The method that integrates Model Exchange FMUs (SUNDIALS CVODE).
    #[arg(long, value_enum, default_value = "bdf")]
    pub solver: Solver,
    /// Relative tolerance of the Model Exchange solver [default: the FMU's DefaultExperiment
    /// tolerance, else 1e-5, as FMPy].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the Model Exchange solver [default: rtol times each state's
    /// nominal, as FMPy].
    #[arg(long)]
    pub atol: Option<f64>,
}

impl SolverArgs {
    /// The importer's solver settings.
    pub fn solver(&self) -> fmi_import::me::Solver {
        fmi_import::me::Solver {
            method: self.solver.into(),
            rtol: self.rtol,
            atol: self.atol,
        }
    }
}

/// The options of `cosim run` (and of `demo` and `sweep`).
#[derive(Args, Clone)]
pub struct RunArgs {
    /// An .ssp, an .ssd, a folder holding SystemStructure.ssd, or an .fmu.
    pub path: PathBuf,
    /// Stop time in s [default: the DefaultExperiment's, else start + 1].
    #[arg(long, allow_hyphen_values = true)]
    pub stop: Option<f64>,
    /// Communication step in s [default: the FMU's DefaultExperiment stepSize, else 0.001].
    #[arg(long, allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// Write a row every DT seconds (a multiple of the step) instead of every step; the row at
    /// the stop time is always written.
    #[arg(long, value_name = "DT", allow_hyphen_values = true)]
    pub output_interval: Option<f64>,
    /// Write only the columns matching these patterns (`*` any text, `?` one character), e.g.
    /// `--outputs 'slave_arm.*' 'master_arm.q[?]'`.
    #[arg(long, value_name = "PATTERN", num_args = 1..)]
    pub outputs: Vec<String>,
    /// Set a parameter or an unconnected input, e.g. `--param fwd_delay.delay=1.5`, or a whole
    /// array, its values separated by spaces (`--param 'master_arm.q0=0.3 0.1'`); may be
    /// repeated, applied last.
    #[arg(
        long = "param",
        value_name = "COMPONENT.VARIABLE=VALUE",
        allow_hyphen_values = true
    )]
    pub params: Vec<String>,
    /// Apply a parameter set (.ssv with component.variable names); a path inside the SSP
    /// (e.g. resources/paper_noiseless.ssv) works too.
    #[arg(long = "parameter-set", value_name = "FILE.ssv")]
    pub parameter_sets: Vec<PathBuf>,
    /// Folder for the results.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Step like FMPy's simulate_ssp: every component on the previous step's outputs
    /// (Jacobi), connectors starting at 0, time a running sum of the step.
    #[arg(long)]
    pub jacobi: bool,
    /// How to treat libpython for FMUs built with pythonfmu.
    #[arg(long, value_enum, default_value = "auto")]
    pub python: Python,
    /// Treat COMPONENT's outputs as independent of its inputs at the same instant, for FMUs
    /// whose ModelStructure omits dependencies (pythonfmu FMUs); may be repeated.
    #[arg(long = "no-feedthrough", value_name = "COMPONENT")]
    pub no_feedthrough: Vec<String>,
    /// Take COMPONENT's input-dependent outputs read after fmi2DoStep(t, h) as values at the
    /// sample instant t (the sampled-data convention), for an FMU that documents it without
    /// declaring it; may be repeated.
    #[arg(long = "sampled-outputs", value_name = "COMPONENT")]
    pub sampled_outputs: Vec<String>,
    /// Take every output of COMPONENT read after fmi2DoStep(t, h) as its value at t + h (the
    /// FMI standard's meaning), even if it declares the sampled-data convention; may be
    /// repeated.
    #[arg(long = "standard-outputs", value_name = "COMPONENT")]
    pub standard_outputs: Vec<String>,
    /// Run COMPONENT's FMU in a child process, so that its crash, exit or hang ends the run
    /// with a message and the rows so far (`all` for every component); may be repeated.
    #[arg(long = "isolate", value_name = "COMPONENT")]
    pub isolate: Vec<String>,
    /// Run the components A,B,... together in one child process (`all` for every component):
    /// a crash of one ends the run as with --isolate, and a step costs one process round trip
    /// less per component; may be repeated.
    #[arg(long = "isolate-group", value_name = "A,B,...|all")]
    pub isolate_groups: Vec<String>,
    /// Run FMUs that have both interfaces as Model Exchange (`me`, integrated here with CVODE)
    /// or Co-Simulation (`cs`, the default); `COMPONENT=me|cs` for one component; may be
    /// repeated.
    #[arg(long = "interface", value_name = "me|cs|COMPONENT=me|cs")]
    pub interfaces: Vec<String>,
    /// How Model Exchange FMUs are integrated.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Stop an isolated FMU whose call takes longer than SECONDS (needs --isolate).
    #[arg(long, value_name = "SECONDS")]
    pub call_timeout: Option<f64>,
    /// Step components that do not wait on each other's outputs on N threads (the rows are the
    /// same for any N); `auto` times the first 50 steps and takes one thread per core if two
    /// such components each take over 40 us a step, else one (a sweep's cases take one).
    #[arg(long, value_name = "N|auto", default_value = "auto", value_parser = parse_threads)]
    pub threads: Threads,
    /// Write String outputs into the CSV as they are, even those a spreadsheet would run as a
    /// formula (cells starting with = + - @ get a leading ' by default).
    #[arg(long)]
    pub raw_strings: bool,
    /// Write NaN and infinite outputs instead of stopping the run at the first one.
    #[arg(long)]
    pub allow_non_finite: bool,
    /// Print every message the FMUs log (errors always come with the error).
    #[arg(long, short)]
    pub verbose: bool,
    /// No progress reports.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `--threads`: `auto` or a whole number from 1 to 1024.
fn parse_threads(text: &str) -> Result<Threads, String> {
    if text == "auto" {
        return Ok(Threads::Auto);
    }
    match text.parse::<usize>() {
        Ok(n @ 1..=1024) => Ok(Threads::Fixed(n.try_into().map_err(|_| "zero")?)),
        _ => Err("expected `auto` or a number of threads from 1 to 1024".into()),
    }
}

impl RunArgs {
    /// The run these options describe, as the library takes it.
    pub fn config(&self) -> RunConfig {
        RunConfig {
            path: self.path.clone(),
            stop: self.stop,
            step: self.step,
            step_sizes: Default::default(),
            output_interval: self.output_interval,
            parameter_sets: self.parameter_sets.clone(),
            params: self.params.clone(),
            stepping: if self.jacobi {
                Stepping::Jacobi
            } else {
                Stepping::Ordered
            },
            python: self.python.into(),
            overrides: Overrides {
                no_feedthrough: self.no_feedthrough.clone(),
                sampled_outputs: self.sampled_outputs.clone(),
                standard_outputs: self.standard_outputs.clone(),
            },
            isolate: self.isolate.clone(),
            isolate_groups: self.isolate_groups.clone(),
            integration: cosim::setup::Integration {
                interfaces: self.interfaces.clone(),
                solver: self.solver.solver(),
            },
            call_timeout: self.call_timeout,
            threads: self.threads,
            allow_non_finite: self.allow_non_finite,
            verbose: self.verbose,
            worker: None,
            interrupt: Some(crate::interrupt::flag()),
            names: FLAGS,
        }
    }
}
