//! `cosim`: run FMI 2.0 Co-Simulation FMUs and SSP systems, write CSV results.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use cosim::csv;
use cosim::master::{Master, Options, Run};
use cosim::metrics::Metrics;
use cosim::setup::{parse_param, single_fmu};
use cosim::ssp::{self, System};
use cosim::{plots, sweep};
use std::sync::Arc;

use fmi_import::{Fmu, LogRecord, PythonPreload, Status};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "cosim",
    version,
    about = "Co-simulation master for FMI 2.0 Co-Simulation FMUs and SSP 1.0 systems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Python {
    /// Make libpython global only when an FMU fails for lack of it (pythonfmu FMUs).
    Auto,
    /// Always, before loading any FMU.
    Always,
    /// Never.
    Never,
}

#[derive(Subcommand)]
enum Command {
    /// Show an FMU's variables and capabilities, or an SSP system's components and connections.
    Info {
        /// An .fmu, an .ssp, an .ssd or a folder holding SystemStructure.ssd.
        path: PathBuf,
    },
    /// Simulate an SSP system (or a single FMU) and write a CSV of every output.
    Run(RunArgs),
    /// Run INTERFACE.md's teleoperation system and write its CSV, metrics.json and the paper's
    /// Fig. 2-8 as PNG files, with a summary on the terminal.
    Demo(RunArgs),
    /// Run a teleoperation system many times in parallel, varying parameters; writes one
    /// metrics row per case (sweep.csv) and the tracking error against the value (sweep.png).
    Sweep {
        #[command(flatten)]
        run: RunArgs,
        /// What to vary: `component.variable[,component.variable]=start:stop:step` (stop
        /// included) or `=v1,v2,...`; e.g. `fwd_delay.delay,bwd_delay.delay=0:5:0.5`.
        #[arg(long, required = true)]
        vary: String,
    },
}

/// The options of `cosim run`.
#[derive(Args)]
struct RunArgs {
    /// An .ssp, an .ssd, a folder holding SystemStructure.ssd, or an .fmu.
    path: PathBuf,
    /// Stop time in s [default: the DefaultExperiment's, else 1].
    #[arg(long)]
    stop: Option<f64>,
    /// Communication step in s [default: the FMU's DefaultExperiment stepSize, else 0.001].
    #[arg(long)]
    step: Option<f64>,
    /// Set a parameter, e.g. `--param fwd_delay.delay=1.5`; may be repeated, applied last.
    #[arg(long = "param", value_name = "COMPONENT.VARIABLE=VALUE")]
    params: Vec<String>,
    /// Apply a parameter set (.ssv with component.variable names); a path inside the SSP
    /// (e.g. resources/paper_noiseless.ssv) works too.
    #[arg(long = "parameter-set", value_name = "FILE.ssv")]
    parameter_sets: Vec<PathBuf>,
    /// Folder for the results.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Step like FMPy's simulate_ssp (Jacobi, connectors starting at 0, rows labelled with
    /// the step's start and holding the values after it).
    #[arg(long)]
    jacobi: bool,
    /// How to treat libpython for FMUs built with pythonfmu.
    #[arg(long, value_enum, default_value = "auto")]
    python: Python,
    /// Treat COMPONENT's outputs as independent of its inputs at the same instant, for FMUs
    /// whose ModelStructure omits dependencies (pythonfmu FMUs); may be repeated.
    #[arg(long = "no-feedthrough", value_name = "COMPONENT")]
    no_feedthrough: Vec<String>,
    /// Print every message the FMUs log (errors always come with the error).
    #[arg(long, short)]
    verbose: bool,
}

fn load(path: &Path) -> Result<System, String> {
    if !path.exists() {
        return Err(format!("{}: no such file or folder", path.display()));
    }
    if path.extension().is_some_and(|e| e == "fmu") {
        Ok(single_fmu(path))
    } else {
        System::load(path)
    }
}

fn info(path: &Path) -> Result<(), String> {
    let options = fmi_import::Options::default();
    if path.extension().is_some_and(|e| e == "fmu") {
        let fmu = Fmu::open(path, &options).map_err(|e| e.to_string())?;
        let md = fmu.description();
        let cs = md.co_simulation.clone().unwrap_or_default();
        println!("{} (FMI {}, GUID {})", md.model_name, md.fmi_version, md.guid);
        println!(
            "binary: {} reports FMI {} on platform {}",
            cs.model_identifier,
            fmu.version(),
            fmu.types_platform()
        );
        println!(
            "capabilities: variable step {}, get/set state {}, serialize state {}",
            cs.can_handle_variable_communication_step_size,
            cs.can_get_and_set_fmu_state,
            cs.can_serialize_fmu_state
        );
        if let Some(e) = md.default_experiment {
            println!(
                "default experiment: start {:?}, stop {:?}, step {:?}",
                e.start_time, e.stop_time, e.step_size
            );
        }
        println!(
            "{:<16} {:<12} {:<11} {:<8} {:<8} {:<6} depends on",
            "variable", "causality", "variability", "type", "start", "unit"
        );
        for (i, v) in md.variables.iter().enumerate() {
            let deps = md
                .outputs
                .iter()
                .find(|u| u.index == i + 1)
                .map(|u| match &u.dependencies {
                    None => "all inputs".to_string(),
                    Some(d) if d.is_empty() => "no input".to_string(),
                    Some(d) => d
                        .iter()
                        .map(|&j| md.variables[j - 1].name.as_str())
                        .collect::<Vec<_>>()
                        .join(" "),
                });
            println!(
                "{:<16} {:<12} {:<11} {:<8} {:<8} {:<6} {}",
                v.name,
                v.causality.as_str(),
                v.variability.as_str(),
                format!("{:?}", v.kind),
                v.start.as_deref().unwrap_or(""),
                v.unit.as_deref().unwrap_or(""),
                deps.unwrap_or_default()
            );
        }
        return Ok(());
    }
    let system = load(path)?;
    println!(
        "system {}: {} components, {} connections",
        system.name,
        system.components.len(),
        system.connections.len()
    );
    for c in &system.components {
        println!(
            "  {:<14} {}",
            c.name,
            c.source.strip_prefix(&system.root).unwrap_or(&c.source).display()
        );
    }
    println!("connections:");
    for c in &system.connections {
        println!("  {}.{} -> {}.{}", c.from.0, c.from.1, c.to.0, c.to.1);
    }
    println!("bound parameters: {}", system.parameters.len());
    for p in &system.parameters {
        println!("  {}.{} = {:?}", p.component, p.variable, p.value);
    }
    if let (Some(start), Some(stop)) = (system.start_time, system.stop_time) {
        println!("default experiment: {start} to {stop} s");
    }
    Ok(())
}

/// The system and the options of a run, from the command line.
fn prepare(args: &RunArgs) -> Result<(System, Options), String> {
    let RunArgs {
        path,
        stop,
        step,
        params,
        parameter_sets: sets,
        out: _,
        jacobi,
        python,
        verbose,
        no_feedthrough,
    } = args;
    let (stop, step, jacobi, python, verbose) = (*stop, *step, *jacobi, *python, *verbose);
    let system = load(path)?;
    let mut parameters = Vec::new();
    for set in sets {
        let file = if set.exists() {
            set.clone()
        } else {
            system.root.join(set)
        };
        if !file.exists() {
            return Err(format!(
                "--parameter-set {}: no such file (looked here and inside {})",
                set.display(),
                path.display()
            ));
        }
        parameters.extend(ssp::read_ssv(&file)?);
    }
    for p in params {
        parameters.push(parse_param(p)?);
    }
    for p in &parameters {
        if !system.components.iter().any(|c| c.name == p.component) {
            let names: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
            return Err(format!(
                "parameter {}.{}: there is no component `{}` (components: {})",
                p.component,
                p.variable,
                p.component,
                names.join(", ")
            ));
        }
    }
    let import = fmi_import::Options {
        python: match python {
            Python::Auto => PythonPreload::Automatic,
            Python::Always => PythonPreload::Always,
            Python::Never => PythonPreload::Never,
        },
        limits: fmi_import::Limits::default(),
        sink: Arc::new(move |r: &LogRecord| {
            // Errors reach the user with the error itself; warnings always, the rest on request.
            let shown = match r.status {
                Some(Status::Warning) => true,
                Some(Status::Ok | Status::Pending) | None => verbose,
                _ => verbose,
            };
            if shown {
                let status = r.status.map_or("?".to_string(), |s| format!("{s:?}"));
                eprintln!("[{}] {status} {}: {}", r.instance, r.category, r.message);
            }
        }),
    };
    let experiment = if system.components.len() == 1 && system.connections.is_empty() {
        Fmu::open(&system.components[0].source, &import)
            .ok()
            .and_then(|f| f.description().default_experiment)
    } else {
        None
    };
    let start = system
        .start_time
        .or(experiment.and_then(|e| e.start_time))
        .unwrap_or(0.0);
    let stop = stop
        .or(system.stop_time)
        .or(experiment.and_then(|e| e.stop_time))
        .unwrap_or(start + 1.0);
    let step = step.or(experiment.and_then(|e| e.step_size)).unwrap_or(1e-3);
    if !(step.is_finite() && step > 0.0) {
        return Err(format!("--step {step}: the communication step must be > 0"));
    }
    if !(stop.is_finite() && stop > start) {
        return Err(format!(
            "--stop {stop}: the stop time must be after the start time {start}"
        ));
    }
    let options = Options {
        step,
        start,
        stop,
        jacobi,
        parameters,
        import,
        no_feedthrough: no_feedthrough.clone(),
    };
    Ok((system, options))
}

/// Runs the system with a progress bar and writes its CSV; returns the run and the options.
fn simulate(args: &RunArgs) -> Result<(Run, Options, System), String> {
    let (system, options) = prepare(args)?;
    let mut master = Master::new(&system, options.clone())?;
    let (start, stop, step) = (options.start, options.stop, options.step);
    let bar = ProgressBar::new(((stop - start) / step).round() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let result: Run = master.run(|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let file = args.out.join(format!("{}.csv", system.name));
    csv::write(&file, &result)?;
    println!(
        "wrote {} ({} rows, {} columns)",
        file.display(),
        result.rows.len(),
        result.columns.len()
    );
    match &result.stopped_by {
        None => Ok((result, options, system)),
        Some(why) => Err(format!(
            "the run stopped early, {why}; the rows up to then are in {}",
            file.display()
        )),
    }
}

fn run(args: &RunArgs) -> Result<(), String> {
    simulate(args).map(|_| ())
}

fn demo(args: &RunArgs) -> Result<(), String> {
    let (result, options, system) = simulate(args)?;
    let parameters: Vec<_> = system
        .parameters
        .iter()
        .chain(&options.parameters)
        .cloned()
        .collect();
    let delay = sweep::forward_delay(&parameters);
    let metrics = Metrics::of(&result, options.step, delay)?;
    let json = args.out.join("metrics.json");
    std::fs::write(&json, metrics.to_json()).map_err(|e| format!("cannot write {}: {e}", json.display()))?;
    let figures = plots::paper_figures(&result, options.step, delay, &args.out)?;
    println!(
        "\n{} over {} s at h = {} s, delay {delay} s:",
        system.name,
        options.stop - options.start,
        options.step
    );
    println!("  {:<36} {:>12} {:>12}", "metric", "joint 1", "joint 2");
    for (name, [a, b]) in metrics.rows() {
        println!("  {name:<36} {a:>12.5} {b:>12.5}");
    }
    println!(
        "wrote {} and {} figures: {}",
        json.display(),
        figures.len(),
        figures.join(", ")
    );
    Ok(())
}

fn run_sweep(args: &RunArgs, vary: &str) -> Result<(), String> {
    let vary = sweep::parse_vary(vary)?;
    let (system, options) = prepare(args)?;
    let bar = ProgressBar::new(vary.values.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let cases = sweep::sweep(&system, &options, &vary, || bar.inc(1))?;
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out).map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let csv = args.out.join("sweep.csv");
    sweep::write_csv(&csv, &vary, &cases)?;
    let png = args.out.join("sweep.png");
    sweep::plot(&png, &vary, &cases)?;
    println!(
        "{:>10} {:>16} {:>16}   (RMS of q_m(t - h) - q_s(t), rad)",
        vary.names.join("+"),
        "joint 1",
        "joint 2"
    );
    for case in &cases {
        match &case.metrics {
            Ok(m) => println!(
                "{:>10} {:>16.6} {:>16.6}",
                case.value, m.tracking_rms[0], m.tracking_rms[1]
            ),
            Err(why) => println!("{:>10} failed: {why}", case.value),
        }
    }
    println!("wrote {} and {}", csv.display(), png.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    std::panic::set_hook(Box::new(|_| {}));
    let outcome = std::panic::catch_unwind(|| match &cli.command {
        Command::Info { path } => info(path),
        Command::Run(args) => run(args),
        Command::Demo(args) => demo(args),
        Command::Sweep { run, vary } => run_sweep(run, vary),
    });
    match outcome {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(message)) => {
            eprintln!("error: {message}");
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
