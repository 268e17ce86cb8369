//! From a [`RunConfig`] to a runnable system: the system loaded once, its FMUs opened once, the
//! time grid and the parameters resolved, everything checked before anything runs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use fmi_import::text::cap;
use fmi_import::{Fmu, Interface, PythonPreload};

use crate::error::{Error, Result};
use crate::grid::{Grid, StepSizes};
use crate::isolate::{Isolation, WorkerProgram};
use crate::master::{Master, Threads};
use crate::plan::{Overrides, Plan};
use crate::ssp::{self, Component, Parameter, System, Value};
use crate::stepping::Stepping;

/// Parses `component.variable=value`; `true`/`false` are Booleans, other text is typed by the
/// variable when it is applied (so Strings need no quotes); non-finite numbers are refused.
pub fn parse_param(text: &str) -> Result<Parameter> {
    parse_param_named(text, OptionNames::FIELDS.param)
}

/// [`parse_param`], with the option named `option` in messages and as the origin.
pub fn parse_param_named(text: &str, option: &str) -> Result<Parameter> {
    let shown = cap(text);
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| Error::Invalid(format!("{option} `{shown}`: expected component.variable=value")))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(Error::Invalid(format!(
            "{option} `{shown}`: no name before `=`; write component.variable=value"
        )));
    }
    // Numbers and Booleans may have spaces around them; other text is kept as written.
    let value = match value.trim() {
        "true" => Value::Boolean(true),
        "false" => Value::Boolean(false),
        number => match number.parse::<f64>() {
            Ok(x) if !x.is_finite() => {
                return Err(Error::Invalid(format!("{option} `{shown}`: must be finite")));
            }
            Ok(_) => Value::Text(number.to_string()),
            Err(_) => Value::Text(value.to_string()),
        },
    };
    Ok(Parameter::new(name, value, option))
}

/// A single FMU as a system of one component named after the file, with no connections.
pub fn single_fmu(path: &Path) -> System {
    let name = path
        .file_stem()
        .map_or("fmu".to_string(), |s| s.to_string_lossy().into_owned());
    System::single(Component {
        name,
        source: path.to_path_buf(),
        shown: fmi_import::text::path(path),
        connectors: Vec::new(),
        connector_units: Vec::new(),
        implementation: None,
    })
}

/// Whether `path` names a single FMU (an `.fmu` archive or an unpacked FMU folder).
pub fn is_fmu(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "fmu")
        || (path.is_dir() && path.join("modelDescription.xml").is_file())
}

/// Loads an SSP system or a single FMU.
pub fn load(path: &Path) -> Result<System> {
    if !path.exists() {
        return Err(Error::Invalid(format!(
            "{}: no such file or folder",
            fmi_import::text::path(path)
        )));
    }
    if is_fmu(path) {
        Ok(single_fmu(path))
    } else {
        Ok(System::load(path)?)
    }
}

/// Which interface the FMUs run through, and how Model Exchange FMUs are integrated.
#[derive(Debug, Clone, Default)]
pub struct Integration {
    /// `cs` or `me` (for every FMU that has both), or `COMPONENT=cs|me` (that component's FMU
    /// through that interface, or an error).
    pub interfaces: Vec<String>,
    /// How Model Exchange FMUs are integrated.
    pub solver: fmi_import::me::Solver,
}

/// The interface each component asks for, from [`Integration::interfaces`].
#[derive(Debug, Clone, Default)]
pub struct Interfaces {
    preferred: Interface,
    chosen: Vec<(String, Interface)>,
    /// How messages name the setting.
    flag: String,
}

impl Interfaces {
    /// Reads the `--interface` settings against the system's components.
    pub fn parse(settings: &[String], system: &System, flag: &str) -> Result<Interfaces> {
        let mut interfaces = Interfaces {
            flag: flag.to_string(),
            ..Interfaces::default()
        };
        let interface = |setting: &str, text: &str, strict: bool| match text.trim() {
            "cs" if strict => Ok(Interface::CoSimulation),
            "me" if strict => Ok(Interface::ModelExchange),
            "cs" => Ok(Interface::Auto),
            "me" => Ok(Interface::PreferModelExchange),
            _ => Err(Error::Invalid(format!(
                "{flag} {}: the interface is `cs` (Co-Simulation) or `me` (Model Exchange), for every FMU that has both or as COMPONENT=cs|me",
                cap(setting)
            ))),
        };
        for setting in settings {
            match setting.split_once('=') {
                None => interfaces.preferred = interface(setting, setting, false)?,
                Some((name, value)) => {
                    let name = name.trim();
                    if !system.components.iter().any(|c| c.name == name) {
                        let known: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
                        return Err(Error::Invalid(format!(
                            "{flag} {}: no such component (the system has {})",
                            cap(setting),
                            known.join(", ")
                        )));
                    }
                    interfaces
                        .chosen
                        .push((name.to_string(), interface(setting, value, true)?));
                }
            }
        }
        Ok(interfaces)
    }

    /// The interface `component` runs through: `--interface COMPONENT=...`, else the SSD's
    /// `implementation`, else the preference.
    pub fn of(&self, component: &Component) -> Interface {
        self.chosen
            .iter()
            .rev()
            .find(|(n, _)| *n == component.name)
            .map(|(_, i)| *i)
            .or(component.implementation)
            .unwrap_or(self.preferred)
    }

    /// Whether the run asked for Model Exchange where an FMU has it.
    fn prefers_model_exchange(&self) -> bool {
        self.preferred == Interface::PreferModelExchange
    }
}

/// Opens each distinct FMU of `system` once per interface asked of it, in component order; the
/// binary is loaded in this process only if a component that is not isolated uses it.
pub fn open_fmus(
    system: &System,
    import: &fmi_import::Options,
    isolation: &Isolation,
    interfaces: &Interfaces,
) -> Result<Vec<Arc<Fmu>>> {
    let key = |c: &Component| (c.source.clone(), interfaces.of(c));
    let loaded_here = |wanted: &(std::path::PathBuf, Interface)| {
        system
            .components
            .iter()
            .any(|c| &key(c) == wanted && !isolation.applies_to(&c.name))
    };
    let open = |component: &&Component| -> Result<Arc<Fmu>> {
        let shown = system.entry(&component.shown);
        let context = || format!("component `{}`", cap(&component.name));
        if !system.has_fmu(component) {
            return Err(Error::Invalid(format!("{}: {shown}: no such file", context())));
        }
        let options = fmi_import::Options {
            interface: interfaces.of(component),
            ..import.clone()
        };
        let mut fmu = Fmu::unpack_as(system.fmu_source(component), &shown, &options)
            .map_err(|e| Error::from(e).context(context()))?;
        if loaded_here(&key(component)) {
            fmu.load(import.python)
                .map_err(|e| Error::from(e).context(context()))?;
        }
        Ok(Arc::new(fmu))
    };
    // Each FMU once, unpacked in parallel (unpacking is most of a start-up); the first failure
    // in the system's order is the one reported.
    let mut first_users: Vec<&Component> = Vec::new();
    for component in &system.components {
        if !first_users.iter().any(|c| key(c) == key(component)) {
            first_users.push(component);
        }
    }
    let unpacked = in_parallel(&first_users, open);
    let mut opened: HashMap<(std::path::PathBuf, Interface), Arc<Fmu>> = HashMap::new();
    for (component, fmu) in first_users.iter().zip(unpacked) {
        opened.insert(key(component), fmu?);
    }
    let fmus: Vec<Arc<Fmu>> = system
        .components
        .iter()
        .map(|component| opened[&key(component)].clone())
        .collect();
    if interfaces.prefers_model_exchange() && !fmus.iter().any(|f| f.interface() == Interface::ModelExchange)
    {
        return Err(Error::Invalid(format!(
            "{} me: no FMU of the system has a Model Exchange interface (FMI 2.0 <ModelExchange>)",
            interfaces.flag
        )));
    }
    Ok(fmus)
}

/// `work` on every item, on up to one scoped thread per core, results in the items' order.
/// Scoped threads, not a pool: nothing outlives the call, so a process that forks afterwards
/// (Python's multiprocessing) finds no pool whose threads its child lacks.
fn in_parallel<T: Sync, R: Send>(items: &[T], work: impl Fn(&T) -> Result<R> + Sync) -> Vec<Result<R>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done: Vec<(usize, Result<R>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..cores.min(items.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(i) else {
                            return mine;
                        };
                        mine.push((i, work(item)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|worker| worker.join().unwrap_or_default())
            .collect()
    });
    let mut results: Vec<Option<Result<R>>> = (0..items.len()).map(|_| None).collect();
    for (i, result) in done {
        results[i] = Some(result);
    }
    results
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(Error::Invalid("unpacking an FMU failed unexpectedly".into()))))
        .collect()
}

/// A system with its FMUs opened and its run settings resolved: each case of a sweep starts here.
pub struct Prepared {
    /// The system.
    pub system: System,
    /// Its components' FMUs, in component order.
    pub fmus: Vec<Arc<Fmu>>,
    /// The parameters from `--parameter-set` and `--param`, applied after the system's.
    pub parameters: Vec<Parameter>,
    /// The time grid.
    pub grid: Grid,
    /// Ordered or Jacobi.
    pub stepping: Stepping,
    /// What the run takes differently from the components' descriptions.
    pub overrides: Overrides,
    /// Whether non-finite outputs are written instead of stopping the run.
    pub allow_non_finite: bool,
    /// Rows written every this many steps.
    pub every: u64,
    /// Which components run in worker processes.
    pub isolation: Isolation,
    /// How many threads step the components of a run.
    pub threads: Threads,
    /// The plan of the run as configured, checked once.
    pub checked: Plan,
}

impl Prepared {
    /// The plan with `extra` parameters applied last (a case of a sweep).
    pub fn plan(&self, extra: &[Parameter]) -> Result<Plan> {
        let parameters: Vec<Parameter> = self.parameters.iter().chain(extra).cloned().collect();
        Plan::new(&self.system, &self.fmus, &parameters, &self.overrides)
    }

    /// What the components' descriptions get wrong that other tools accept (each read as they
    /// read it), once per FMU, naming it.
    pub fn warnings(&self) -> Vec<String> {
        let mut seen = Vec::new();
        let mut out = self.system.warnings.clone();
        for fmu in &self.fmus {
            if seen.contains(&fmu.shown()) {
                continue;
            }
            seen.push(fmu.shown());
            for w in &fmu.description().warnings {
                out.push(format!("{}: modelDescription.xml {w}", fmu.shown()));
            }
        }
        out
    }

    /// A master of `plan` (the checked one, or a case's), ready to step.
    pub fn master(&self, plan: &Plan) -> Result<Master> {
        self.master_on(plan, self.threads)
    }

    /// A master of a sweep's case `plan`: on one thread unless the run asked for more, since
    /// the sweep's cases already fill the cores.
    pub fn case_master(&self, plan: &Plan) -> Result<Master> {
        self.master_on(plan, self.threads.within_a_sweep())
    }

    fn master_on(&self, plan: &Plan, threads: Threads) -> Result<Master> {
        Master::new(
            plan,
            self.grid.clone(),
            self.stepping,
            self.allow_non_finite,
            &self.isolation,
            threads,
        )
    }
}

/// How messages name a run's options: the CLI gives its flags, a library caller its own words.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptionNames {
    /// The communication step.
    pub step: &'static str,
    /// The stop time.
    pub stop: &'static str,
    /// A `component.variable=value` setting.
    pub param: &'static str,
    /// A parameter set (`.ssv`).
    pub parameter_set: &'static str,
    /// The interval between rows.
    pub output_interval: &'static str,
    /// The patterns of the columns to keep.
    pub outputs: &'static str,
    /// The interface settings.
    pub interface: &'static str,
    /// The components run in a worker each.
    pub isolate: &'static str,
    /// The groups of components run in a worker each.
    pub isolate_group: &'static str,
    /// How long an isolated call may take.
    pub call_timeout: &'static str,
}

impl OptionNames {
    /// The names of [`RunConfig`]'s own fields.
    pub const FIELDS: OptionNames = OptionNames {
        step: "step",
        stop: "stop",
        param: "params",
        parameter_set: "parameter_sets",
        output_interval: "output_interval",
        outputs: "outputs",
        interface: "integration.interfaces",
        isolate: "isolate",
        isolate_group: "isolate_groups",
        call_timeout: "call_timeout",
    };
}

/// A run as the library takes it: what to load, how to step it, what to take differently from
/// the FMUs' descriptions. [`RunConfig::new`] gives the defaults `cosim run` has.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// An `.ssp`, an `.ssd`, a folder holding `SystemStructure.ssd`, or an `.fmu`.
    pub path: std::path::PathBuf,
    /// Stop time, s (default: the system's or FMU's default experiment, else start + 1).
    pub stop: Option<f64>,
    /// Communication step, s (default: the FMU's default experiment, else 0.001).
    pub step: Option<f64>,
    /// How long each step is.
    pub step_sizes: StepSizes,
    /// A row every this many seconds (a multiple of the step) instead of every step.
    pub output_interval: Option<f64>,
    /// Parameter sets (`.ssv`), on disk or inside the SSP, applied in order.
    pub parameter_sets: Vec<std::path::PathBuf>,
    /// `component.variable=value` settings, applied last.
    pub params: Vec<String>,
    /// Ordered or Jacobi.
    pub stepping: Stepping,
    /// How libpython is made available to FMUs built with pythonfmu.
    pub python: PythonPreload,
    /// What the run takes differently from the components' descriptions.
    pub overrides: Overrides,
    /// Components run in worker processes (`all` for every one).
    pub isolate: Vec<String>,
    /// Groups of components (`a,b,c`, or `all`), each run in one worker process.
    pub isolate_groups: Vec<String>,
    /// Which interface the FMUs run through, and how Model Exchange FMUs are integrated.
    pub integration: Integration,
    /// How long an isolated component's call may take, s.
    pub call_timeout: Option<f64>,
    /// How many threads step independent components.
    pub threads: Threads,
    /// Whether non-finite outputs are written instead of stopping the run.
    pub allow_non_finite: bool,
    /// Whether every message the FMUs log is printed.
    pub verbose: bool,
    /// How a worker process is started (default: this program's `worker` command).
    pub worker: Option<WorkerProgram>,
    /// The flag a signal handler sets (0 for none): a wait for an isolated component ends
    /// when it is set, as a run in this process stops at its next step.
    pub interrupt: Option<&'static std::sync::atomic::AtomicUsize>,
    /// How messages name the options above.
    pub names: OptionNames,
}

impl RunConfig {
    /// The run of `path` with every default.
    pub fn new(path: impl Into<std::path::PathBuf>) -> RunConfig {
        RunConfig {
            path: path.into(),
            stop: None,
            step: None,
            step_sizes: StepSizes::Constant,
            output_interval: None,
            parameter_sets: Vec::new(),
            params: Vec::new(),
            stepping: Stepping::Ordered,
            python: PythonPreload::Automatic,
            overrides: Overrides::default(),
            isolate: Vec::new(),
            isolate_groups: Vec::new(),
            integration: Integration::default(),
            call_timeout: None,
            threads: Threads::Auto,
            allow_non_finite: false,
            verbose: false,
            worker: None,
            interrupt: None,
            names: OptionNames::FIELDS,
        }
    }
}

/// `x` as a user would write it: the shortest text that reads back to it, `0` not `0.0`.
fn shown(x: f64) -> String {
    let text = crate::sink::Label::Exact(x).to_string();
    text.strip_suffix(".0")
        .map_or_else(|| text.clone(), str::to_string)
}

/// The shortest `--call-timeout`, s: below it the worker's own replies could not keep up.
const MIN_CALL_TIMEOUT: f64 = 0.001;
/// The longest `--call-timeout`, s (about 11 days).
const MAX_CALL_TIMEOUT: f64 = 1e6;

/// `--isolate` and `--call-timeout`, checked against the system's components.
fn isolation(args: &RunConfig, system: &System) -> Result<Isolation> {
    let options = &args.names;
    let known = || {
        let names: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
        names.join(", ")
    };
    for name in &args.isolate {
        if name != "all" && !system.components.iter().any(|c| &c.name == name) {
            return Err(Error::Invalid(format!(
                "{} {}: no such component (the system has {}, or say `all`)",
                options.isolate,
                cap(name),
                known()
            )));
        }
    }
    let mut groups: Vec<Vec<String>> = Vec::new();
    for group in &args.isolate_groups {
        let names: Vec<String> = group.split(',').map(|n| n.trim().to_string()).collect();
        for name in &names {
            if name == "all" && names.len() == 1 {
                continue;
            }
            if !system.components.iter().any(|c| &c.name == name) {
                return Err(Error::Invalid(format!(
                    "{} {}: no component `{}` (the system has {}; name them with commas, or say `all`)",
                    options.isolate_group,
                    cap(group),
                    cap(name),
                    known()
                )));
            }
            if groups.iter().flatten().any(|n| n == name || n == "all")
                || names.iter().filter(|n| *n == name).count() > 1
            {
                return Err(Error::Invalid(format!(
                    "{} {}: `{}` is in another group already (a component runs in one worker)",
                    options.isolate_group,
                    cap(group),
                    cap(name)
                )));
            }
        }
        groups.push(names);
    }
    let call_timeout = match args.call_timeout {
        None => None,
        Some(_) if args.isolate.is_empty() && groups.is_empty() => {
            return Err(Error::Invalid(format!(
                "{} needs {} or {}: only a call in a worker process can be stopped",
                options.call_timeout, options.isolate, options.isolate_group
            )));
        }
        Some(s) if !(MIN_CALL_TIMEOUT..=MAX_CALL_TIMEOUT).contains(&s) => {
            return Err(Error::Invalid(format!(
                "{} {}: must be a number of seconds from {MIN_CALL_TIMEOUT} to {MAX_CALL_TIMEOUT}",
                options.call_timeout,
                shown(s)
            )));
        }
        Some(s) => Some(std::time::Duration::from_secs_f64(s)),
    };
    Ok(Isolation {
        components: args.isolate.clone(),
        groups,
        call_timeout,
        names: *options,
        worker: args.worker.clone(),
        python: args.python,
        verbose: args.verbose,
        solver: args.integration.solver,
        interrupt: args.interrupt,
    })
}

/// Resolves a run: loads the system, opens its FMUs, reads the parameter sets, builds the
/// grid, and checks the plan once.
pub fn prepare(args: &RunConfig) -> Result<Prepared> {
    let names = &args.names;
    let mut system = load(&args.path)?;
    let mut parameters = Vec::new();
    for set in &args.parameter_sets {
        let shown = fmi_import::text::path(set);
        let file = if set.exists() {
            set.clone()
        } else {
            ssp::inside(&system.root, &set.to_string_lossy())
                .map_err(|e| Error::Invalid(format!("{} {e}", names.parameter_set)))?
        };
        // Whether it is a regular file is checked as it is read, not before (no race).
        if std::fs::symlink_metadata(&file).is_err() {
            return Err(Error::Invalid(format!(
                "{} {shown}: no such file (looked here and inside {})",
                names.parameter_set, system.origin
            )));
        }
        let (set, units) = ssp::read_ssv(&file, &shown)
            .map_err(|e| Error::Invalid(format!("{} {e}", names.parameter_set)))?;
        parameters.extend(set);
        system
            .add_units(units, &shown)
            .map_err(|e| Error::Invalid(format!("{} {e}", names.parameter_set)))?;
    }
    for p in &args.params {
        parameters.push(parse_param_named(p, names.param)?);
    }
    Error::check_interrupt(args.interrupt)?;
    let isolation = isolation(args, &system)?;
    let import = fmi_import::Options {
        solver: args.integration.solver,
        ..crate::options::import_options(args.python, args.verbose)
    };
    let interfaces = Interfaces::parse(&args.integration.interfaces, &system, names.interface)?;
    let fmus = open_fmus(&system, &import, &isolation, &interfaces)?;
    Error::check_interrupt(args.interrupt)?;
    let experiment = if system.components.len() == 1 && system.connections.is_empty() {
        fmus[0].description().default_experiment
    } else {
        None
    };
    let start = system
        .start_time
        .or(experiment.and_then(|e| e.start_time))
        .unwrap_or(0.0);
    let stop = args
        .stop
        .or(system.stop_time)
        .or(experiment.and_then(|e| e.stop_time))
        .unwrap_or(start + 1.0);
    let step = args.step.or(experiment.and_then(|e| e.step_size)).unwrap_or(1e-3);
    let grid = Grid::named(start, step, stop, names)?.with_step_sizes(args.step_sizes);
    let every = match args.output_interval {
        None => 1,
        Some(dt) => {
            let ratio = dt / step;
            let whole = ratio.round();
            if !(dt.is_finite() && whole >= 1.0 && (ratio - whole).abs() <= 1e-9 * whole) {
                return Err(Error::Invalid(format!(
                    "{} {dt}: must be a positive multiple of the step {step} s (e.g. {})",
                    names.output_interval,
                    10.0 * step
                )));
            }
            whole as u64
        }
    };
    let checked = Plan::new(&system, &fmus, &parameters, &args.overrides)?;
    args.stepping.order(&checked)?;
    Ok(Prepared {
        system,
        fmus,
        parameters,
        grid,
        stepping: args.stepping,
        overrides: args.overrides.clone(),
        allow_non_finite: args.allow_non_finite,
        every,
        isolation,
        threads: args.threads,
        checked,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_during_set_up_stops_it_before_anything_is_opened() {
        static SIGNALLED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(15);
        let fmu = tempfile::tempdir().unwrap();
        let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/clock/ramp.xml");
        std::fs::copy(xml, fmu.path().join("modelDescription.xml")).unwrap();
        let config = RunConfig {
            interrupt: Some(&SIGNALLED),
            ..RunConfig::new(fmu.path())
        };
        let error = prepare(&config).err().expect("an interrupted set-up");
        assert_eq!(error.interrupted(), Some(15));
        assert!(error.to_string().contains("nothing was written"), "{error}");
    }

    #[test]
    fn params_parse_by_spelling_and_refuse_nonsense() {
        assert_eq!(parse_param("a.b=2").unwrap().value, Value::Text("2".into()));
        assert_eq!(parse_param("a.b = 2.5").unwrap().value, Value::Text("2.5".into()));
        assert_eq!(parse_param("a.b=-1").unwrap().value, Value::Text("-1".into()));
        assert_eq!(parse_param("a.b=false").unwrap().value, Value::Boolean(false));
        let message = |t: &str| parse_param(t).unwrap_err().to_string();
        assert!(message("=1").contains("component.variable"));
        assert!(message("a.b").contains("expected"));
        assert!(message("a.b=nan").contains("must be finite"));
        assert!(message("a.b=inf").contains("must be finite"));
    }
}
