//! `teleop_fmi._teleop_fmi`: the master's Rust crates behind a few Python functions. The GIL is
//! released while a system steps; Python's signals are checked every 1000 steps, so Ctrl-C
//! raises `KeyboardInterrupt` promptly; every failure is a `teleop_fmi.Error` carrying the
//! master's one-line message. `python/teleop_fmi/__init__.py` shapes the results like FMPy's.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use cosim::grid::StepSizes;
use cosim::master::{End, Threads, Watch};
use cosim::plan::{Column, Kind};
use cosim::setup::{Integration, OptionNames, Prepared, RunConfig, prepare};
use cosim::sink::{Row, Sink};
use cosim::stepping::Stepping;
use pyo3::create_exception;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use teleop::metrics::MetricsSink;

create_exception!(
    _teleop_fmi,
    Error,
    PyRuntimeError,
    "A run that could not be done: the message is the master's one line."
);

fn error(e: impl std::fmt::Display) -> PyErr {
    Error::new_err(e.to_string())
}

/// Runs one Python entry point so that a Rust panic arrives as a `teleop_fmi.Error` (an
/// `Exception`), not as pyo3's `PanicException`.
fn guarded<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)).unwrap_or_else(|panic| {
        let text = panic
            .downcast_ref::<&str>()
            .copied()
            .or_else(|| panic.downcast_ref::<String>().map(String::as_str))
            .unwrap_or("unknown");
        Err(error(format!("internal error ({text}); please report it")))
    })
}

/// Set by `cancel()` to SIGINT's number (0 for none): every run of this process stops at its
/// next check, and an isolated run's wait for its worker at once (a sweep's Ctrl-C).
static CANCELLED: AtomicUsize = AtomicUsize::new(0);

/// Most bytes of results a run may hold in memory.
const MAX_GATHERED_BYTES: u64 = 1 << 30;

/// The run of `path` from `stop` by `step`, with parameter sets and then `params`
/// (`component.variable=value`) applied in that order.
fn run_config(
    path: PathBuf,
    stop: Option<f64>,
    step: Option<f64>,
    parameter_sets: Vec<PathBuf>,
    params: Vec<String>,
) -> RunConfig {
    RunConfig {
        stop,
        step,
        parameter_sets,
        params,
        names: KEYWORDS,
        ..RunConfig::new(path)
    }
}

/// How the master's messages name the run's options: by the keyword arguments of
/// `simulate_ssp` (and `simulate_fmu`).
const KEYWORDS: OptionNames = OptionNames {
    step: "step_size",
    stop: "stop_time",
    param: "parameters",
    parameter_set: "parameter_set",
    output_interval: "output_interval",
    outputs: "outputs",
    interface: "interface",
    isolate: "isolate",
    isolate_group: "isolate_groups",
    call_timeout: "call_timeout",
};

/// One column gathered in memory.
enum Values {
    Numbers(Vec<f64>),
    Integers(Vec<i32>),
    Booleans(Vec<u8>),
    Texts(Vec<String>),
}

/// Keeps the selected columns of every written row (as `cosim run` writes them to its CSV).
struct Gather {
    patterns: Vec<String>,
    every: u64,
    columns: Vec<Column>,
    time: Vec<f64>,
    values: Vec<Values>,
    label: String,
}

impl Sink for Gather {
    fn start(&mut self, columns: &[Column]) -> cosim::error::Result<()> {
        self.columns = cosim::csv::select_named(columns, &self.patterns, KEYWORDS.outputs)?;
        self.values = self
            .columns
            .iter()
            .map(|c| match c.kind {
                Kind::Real => Values::Numbers(Vec::new()),
                Kind::Integer => Values::Integers(Vec::new()),
                Kind::Boolean => Values::Booleans(Vec::new()),
                Kind::String => Values::Texts(Vec::new()),
            })
            .collect();
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> cosim::error::Result<()> {
        if !(row.last || row.index.is_multiple_of(self.every)) {
            return Ok(());
        }
        // The time as the CSV prints it (the grid point's shortest decimal), read back.
        self.label.clear();
        row.label.write(&mut self.label);
        self.time
            .push(self.label.parse().unwrap_or_else(|_| row.label.time()));
        for (column, values) in self.columns.iter().zip(&mut self.values) {
            match values {
                Values::Numbers(v) => v.push(row.real[column.slot]),
                Values::Integers(v) => v.push(row.integer[column.slot]),
                Values::Booleans(v) => v.push(u8::from(row.boolean[column.slot])),
                Values::Texts(v) => v.push(row.string[column.slot].clone()),
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> cosim::error::Result<()> {
        Ok(())
    }
}

/// Python's signals, checked now and then from a thread that released the GIL: the first
/// one raised (Ctrl-C's KeyboardInterrupt) is kept, to be raised once the GIL is back.
#[derive(Default)]
struct Signals {
    raised: Mutex<Option<PyErr>>,
}

impl Signals {
    /// Whether a signal arrived (takes the GIL for the check).
    fn arrived(&self) -> bool {
        Python::attach(|py| match py.check_signals() {
            Ok(()) => false,
            Err(e) => {
                if let Ok(mut slot) = self.raised.lock() {
                    *slot = Some(e);
                }
                true
            }
        })
    }

    /// The error a signal raised, if one did.
    fn take(&self) -> Option<PyErr> {
        self.raised.lock().ok().and_then(|mut slot| slot.take())
    }
}

/// Runs `prepared` into `sink` with the GIL released, checking Python's signals now and then.
fn step_detached(py: Python<'_>, prepared: &Prepared, sink: &mut (dyn Sink + Send)) -> PyResult<()> {
    step_master_detached(py, || prepared.master(&prepared.checked), sink)
}

/// Runs a sweep's case `plan` of `prepared` into `sink`, as [`step_detached`].
fn step_plan_detached(
    py: Python<'_>,
    prepared: &Prepared,
    plan: &cosim::plan::Plan,
    sink: &mut (dyn Sink + Send),
) -> PyResult<()> {
    step_master_detached(py, || prepared.case_master(plan), sink)
}

/// Runs the master `make` gives (or reports why there is none) into `sink`, as
/// [`step_detached`].
fn step_master_detached(
    py: Python<'_>,
    make: impl FnOnce() -> cosim::error::Result<cosim::master::Master> + Send,
    sink: &mut (dyn Sink + Send),
) -> PyResult<()> {
    let signals = Signals::default();
    let flag = AtomicUsize::new(0);
    let end = py.detach(|| {
        let mut master = make().map_err(|e| e.to_string())?;
        let mut check = |_, _| {
            if signals.arrived() || CANCELLED.load(Ordering::Relaxed) != 0 {
                flag.store(2, Ordering::Relaxed);
            }
        };
        let outcome = master.run(
            sink,
            &mut Watch {
                interrupt: &flag,
                progress: &mut check,
            },
        );
        Ok::<End, String>(outcome.end)
    });
    if let Some(e) = signals.take() {
        return Err(e);
    }
    match end.map_err(error)? {
        End::Completed | End::Terminated { .. } => Ok(()),
        End::Interrupted { time, .. } => Err(error(format!("interrupted at t = {time}"))),
        End::Failed(e) => Err(error(format!("the run stopped early, {e}"))),
    }
}

/// The interfaces (`me`, `cs`, `component=me`) and the Model Exchange solver (`bdf`,
/// `adams`) with its tolerances.
fn integration(
    interfaces: Vec<String>,
    solver: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> PyResult<Integration> {
    let method = fmi_import::Method::named(solver).ok_or_else(|| {
        error(format!(
            "solver must be 'bdf' (stiff) or 'adams' (non-stiff), not {:?}",
            fmi_import::text::cap(solver)
        ))
    })?;
    Ok(Integration {
        interfaces,
        solver: fmi_import::me::Solver { method, rtol, atol },
    })
}

/// Runs a system (or one FMU); returns (names, kinds, columns): `time` first, each numeric
/// column as the bytes of a native array, each String column as a list.
#[pyfunction]
#[pyo3(signature = (path, stop=None, step=None, parameter_sets=Vec::new(), params=Vec::new(), output_interval=None, outputs=Vec::new(), jacobi=false, interfaces=Vec::new(), solver="bdf".to_string(), rtol=None, atol=None, threads=None, isolate=Vec::new(), isolate_groups=Vec::new(), call_timeout=None, worker=Vec::new(), signal_fd=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    path: PathBuf,
    stop: Option<f64>,
    step: Option<f64>,
    parameter_sets: Vec<PathBuf>,
    params: Vec<String>,
    output_interval: Option<f64>,
    outputs: Vec<String>,
    jacobi: bool,
    interfaces: Vec<String>,
    solver: String,
    rtol: Option<f64>,
    atol: Option<f64>,
    threads: Option<usize>,
    isolate: Vec<String>,
    isolate_groups: Vec<String>,
    call_timeout: Option<f64>,
    worker: Vec<String>,
    signal_fd: Option<i32>,
) -> PyResult<(Vec<String>, Vec<&'static str>, Bound<'py, PyList>)> {
    guarded(|| {
        let threads = match threads.map(std::num::NonZeroUsize::new) {
            None => Threads::Auto,
            Some(Some(n)) => Threads::Fixed(n),
            Some(None) => {
                return Err(error(
                    "threads=0: at least 1 thread steps the components (threads=None takes one per core when two components of a step are each worth a thread)",
                ));
            }
        };
        let mut config = RunConfig {
            output_interval,
            threads,
            stepping: if jacobi {
                Stepping::Jacobi
            } else {
                Stepping::Ordered
            },
            integration: integration(interfaces, &solver, rtol, atol)?,
            ..run_config(path, stop, step, parameter_sets, params)
        };
        isolating(
            &mut config,
            (isolate, isolate_groups),
            call_timeout,
            worker,
            signal_fd,
        )?;
        gathered(py, &config, outputs)
    })
}

/// The number of the last signal Python's handler reported on a run's `signal_fd` (0 for
/// none): the master's waits for its workers end at it, as `cosim run`'s do at Ctrl-C.
static SIGNALLED: AtomicUsize = AtomicUsize::new(0);

/// Copies the signal numbers Python's handler writes to the pipe `fd` (`signal.set_wakeup_fd`,
/// at once, even while this thread waits for a worker) into [`SIGNALLED`], on a thread that
/// ends when the pipe's write end is closed.
fn watch_signals(fd: i32) -> PyResult<()> {
    use std::io::Read;
    let mut pipe = std::fs::File::open(format!("/dev/fd/{fd}"))
        .map_err(|e| error(format!("cannot watch for signals on file descriptor {fd}: {e}")))?;
    SIGNALLED.store(0, Ordering::Relaxed);
    std::thread::spawn(move || {
        let mut number = [0];
        // SIGINT and SIGTERM stop a run, as they stop `cosim run`; a handler the program set
        // for another signal reports it here too, and is left alone.
        while let Ok(1) = pipe.read(&mut number) {
            if matches!(number[0], 2 | 15) {
                SIGNALLED.store(usize::from(number[0]), Ordering::Relaxed);
            }
        }
    });
    Ok(())
}

/// Sets `config` to run the components `isolate` names, and the groups it names, in workers
/// started as `worker` says (the program, then its first arguments: the package gives its
/// interpreter and `_WORKER`), its waits for them ending at a signal on `signal_fd`, or
/// without one at `cancel()`.
fn isolating(
    config: &mut RunConfig,
    (isolate, isolate_groups): (Vec<String>, Vec<String>),
    call_timeout: Option<f64>,
    worker: Vec<String>,
    signal_fd: Option<i32>,
) -> PyResult<()> {
    config.interrupt = match signal_fd {
        Some(fd) => {
            watch_signals(fd)?;
            Some(&SIGNALLED)
        }
        None => Some(&CANCELLED),
    };
    let mut words = worker.into_iter();
    config.worker = words.next().map(|program| cosim::isolate::WorkerProgram {
        program: program.into(),
        args: words.collect(),
    });
    config.isolate = isolate;
    config.isolate_groups = isolate_groups;
    config.call_timeout = call_timeout;
    Ok(())
}

/// Serves an isolated component's calls: the body of a worker process (`_WORKER` in
/// `__init__.py`), started by a master in another Python process with the flags of `cosim
/// worker` (`--python`, `--verbose`, `--solver`, `--rtol`, `--atol`). Returns the exit code.
#[pyfunction]
fn _serve_worker(py: Python<'_>, flags: Vec<String>) -> i32 {
    let served = cosim::isolate::worker_options(&flags).and_then(|options| py.detach(|| serve(options)));
    match served {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

#[cfg(unix)]
fn serve(options: fmi_import::Options) -> Result<(), String> {
    cosim::isolate::worker::serve(options).map_err(|e| e.to_string())
}

#[cfg(not(unix))]
fn serve(_: fmi_import::Options) -> Result<(), String> {
    Err("teleop_fmi worker: isolation needs a Unix system".into())
}

/// Runs `config` with the GIL released, keeping the columns matching `outputs`.
fn gathered<'py>(
    py: Python<'py>,
    config: &RunConfig,
    outputs: Vec<String>,
) -> PyResult<(Vec<String>, Vec<&'static str>, Bound<'py, PyList>)> {
    let prepared = py.detach(|| prepare(config)).map_err(error)?;
    let selected =
        cosim::csv::select_named(&prepared.checked.columns, &outputs, KEYWORDS.outputs).map_err(error)?;
    let rows = prepared.grid.points().div_ceil(prepared.every) + 1;
    let bytes = rows.saturating_mul(selected.len() as u64 + 1).saturating_mul(8);
    if bytes > MAX_GATHERED_BYTES {
        return Err(error(format!(
            "the run would hold {rows} rows of {} columns in memory ({:.1} GB, more than the {} GB allowed); keep fewer with output_interval or outputs, or write a CSV with `cosim run`",
            selected.len() + 1,
            bytes as f64 / 1e9,
            MAX_GATHERED_BYTES >> 30
        )));
    }
    let mut gather = Gather {
        patterns: outputs,
        every: prepared.every,
        columns: Vec::new(),
        time: Vec::new(),
        values: Vec::new(),
        label: String::new(),
    };
    step_detached(py, &prepared, &mut gather)?;
    columns_of(py, &gather)
}

/// (names, kinds, columns) of gathered rows: `time` first, numbers as native-array bytes.
fn columns_of<'py>(
    py: Python<'py>,
    gather: &Gather,
) -> PyResult<(Vec<String>, Vec<&'static str>, Bound<'py, PyList>)> {
    let mut names = vec!["time".to_string()];
    let mut kinds = vec!["Real"];
    let columns = PyList::empty(py);
    columns.append(PyBytes::new(py, &bytes_of(&gather.time, f64::to_ne_bytes)))?;
    for (column, values) in gather.columns.iter().zip(&gather.values) {
        names.push(column.name.clone());
        match values {
            Values::Numbers(v) => {
                kinds.push("Real");
                columns.append(PyBytes::new(py, &bytes_of(v, f64::to_ne_bytes)))?;
            }
            Values::Integers(v) => {
                kinds.push("Integer");
                columns.append(PyBytes::new(py, &bytes_of(v, i32::to_ne_bytes)))?;
            }
            Values::Booleans(v) => {
                kinds.push("Boolean");
                columns.append(PyBytes::new(py, v))?;
            }
            Values::Texts(v) => {
                kinds.push("String");
                columns.append(PyList::new(py, v)?)?;
            }
        }
    }
    Ok((names, kinds, columns))
}

/// One FMU, recorded as FMPy's `simulate_fmu` records it; returns what `simulate` returns.
#[pyfunction]
#[pyo3(signature = (path, stop=None, step=None, params=Vec::new(), output_interval=None, outputs=Vec::new(), interfaces=Vec::new(), solver="bdf".to_string(), rtol=None, atol=None, isolate=false, call_timeout=None, worker=Vec::new(), signal_fd=None))]
#[allow(clippy::too_many_arguments)]
fn simulate_single<'py>(
    py: Python<'py>,
    path: PathBuf,
    stop: Option<f64>,
    step: Option<f64>,
    params: Vec<String>,
    output_interval: Option<f64>,
    outputs: Vec<String>,
    interfaces: Vec<String>,
    solver: String,
    rtol: Option<f64>,
    atol: Option<f64>,
    isolate: bool,
    call_timeout: Option<f64>,
    worker: Vec<String>,
    signal_fd: Option<i32>,
) -> PyResult<(Vec<String>, Vec<&'static str>, Bound<'py, PyList>)> {
    guarded(|| {
        if !cosim::setup::is_fmu(&path) {
            return Err(error(format!(
                "{}: simulate_fmu takes one FMU (an .fmu or an unpacked FMU folder); for an SSP system use simulate_ssp",
                fmi_import::text::path(&path)
            )));
        }
        // FMPy's simulate_fmu reads every output as the standard means it, and steps by the
        // difference of its grid points.
        let component = cosim::setup::single_fmu(&path).components[0].name.clone();
        let mut config = RunConfig {
            output_interval,
            step_sizes: StepSizes::GridDifferences,
            integration: integration(interfaces, &solver, rtol, atol)?,
            ..run_config(path, stop, step, Vec::new(), params)
        };
        config.overrides.standard_outputs.push(component);
        let isolate = if isolate {
            vec!["all".to_string()]
        } else {
            Vec::new()
        };
        isolating(
            &mut config,
            (isolate, Vec::new()),
            call_timeout,
            worker,
            signal_fd,
        )?;
        gathered(py, &config, outputs)
    })
}

fn bytes_of<T: Copy, const N: usize>(values: &[T], bytes: fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|&v| bytes(v)).collect()
}

/// The metrics of the teleoperation system's run (`cosim demo`'s metrics.json), as a dict of
/// `name: [joint 1, joint 2]`.
#[pyfunction]
#[pyo3(signature = (path, stop=None, step=None, parameter_sets=Vec::new(), params=Vec::new(), isolate=Vec::new(), isolate_groups=Vec::new(), call_timeout=None, worker=Vec::new(), signal_fd=None))]
#[allow(clippy::too_many_arguments)]
fn metrics<'py>(
    py: Python<'py>,
    path: PathBuf,
    stop: Option<f64>,
    step: Option<f64>,
    parameter_sets: Vec<PathBuf>,
    params: Vec<String>,
    isolate: Vec<String>,
    isolate_groups: Vec<String>,
    call_timeout: Option<f64>,
    worker: Vec<String>,
    signal_fd: Option<i32>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let mut config = run_config(path, stop, step, parameter_sets, params);
        isolating(
            &mut config,
            (isolate, isolate_groups),
            call_timeout,
            worker,
            signal_fd,
        )?;
        let prepared = py.detach(|| prepare(&config)).map_err(error)?;
        let delay = teleop::forward_delay(&prepared.checked).map_err(error)?;
        let mut sink = MetricsSink::new(prepared.grid.step, delay);
        step_detached(py, &prepared, &mut sink)?;
        metrics_dict(py, &sink)
    })
}

/// A system prepared once for many cases (a sweep's on local threads): its FMUs unpacked,
/// described and loaded once, each case a plan with its parameters applied last, as
/// `cosim sweep` runs its cases. The unpacked FMUs go when the object does.
#[pyclass(frozen)]
struct PreparedSystem {
    prepared: Prepared,
}

#[pymethods]
impl PreparedSystem {
    /// The system at `path`, its components isolated as `metrics` takes them (its waits for
    /// the workers ending at `cancel()`).
    #[new]
    #[pyo3(signature = (path, stop=None, step=None, parameter_sets=Vec::new(), params=Vec::new(), isolate=Vec::new(), isolate_groups=Vec::new(), call_timeout=None, worker=Vec::new()))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        path: PathBuf,
        stop: Option<f64>,
        step: Option<f64>,
        parameter_sets: Vec<PathBuf>,
        params: Vec<String>,
        isolate: Vec<String>,
        isolate_groups: Vec<String>,
        call_timeout: Option<f64>,
        worker: Vec<String>,
    ) -> PyResult<Self> {
        guarded(|| {
            let mut config = run_config(path, stop, step, parameter_sets, params);
            isolating(&mut config, (isolate, isolate_groups), call_timeout, worker, None)?;
            let prepared = py.detach(|| prepare(&config)).map_err(error)?;
            teleop::forward_delay(&prepared.checked).map_err(error)?;
            Ok(PreparedSystem { prepared })
        })
    }

    /// The metrics of one case (`component.variable=value` settings applied last), as
    /// `metrics` gives them.
    fn metrics<'py>(&self, py: Python<'py>, case: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let prepared = &self.prepared;
            let plan = py
                .detach(|| {
                    let parameters = case
                        .iter()
                        .map(|p| cosim::setup::parse_param_named(p, KEYWORDS.param))
                        .collect::<cosim::error::Result<Vec<_>>>()?;
                    prepared.plan(&parameters)
                })
                .map_err(error)?;
            let delay = teleop::forward_delay(&plan).map_err(error)?;
            let mut sink = MetricsSink::new(prepared.grid.step, delay);
            step_plan_detached(py, prepared, &plan, &mut sink)?;
            metrics_dict(py, &sink)
        })
    }
}

/// The metrics a sink gathered, as `name: [joint 1, joint 2]`.
fn metrics_dict<'py>(py: Python<'py>, sink: &MetricsSink) -> PyResult<Bound<'py, PyDict>> {
    let metrics = sink.metrics().map_err(error)?;
    let out = PyDict::new(py);
    for (name, pair) in metrics.rows() {
        out.set_item(name, pair.to_vec())?;
    }
    Ok(out)
}

/// What `cosim info` shows, as text (the Python side parses nothing from it; see `describe`).
#[pyfunction]
fn info_text(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    guarded(|| py.detach(|| cosim::info::text(&path)).map_err(error))
}

/// An FMU's or a system's structure as data: components with their FMU's variables, and the
/// connections. No binary is loaded.
#[pyfunction]
fn describe<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let system = py.detach(|| cosim::setup::load(&path)).map_err(error)?;
        let out = PyDict::new(py);
        out.set_item("name", &system.name)?;
        let components = PyList::empty(py);
        for component in &system.components {
            let description = fmi_import::read_description(
                system.fmu_source(component),
                &system.entry(&component.shown),
                fmi_import::Limits::default(),
            )
            .map_err(error)?;
            let entry = PyDict::new(py);
            entry.set_item("name", &component.name)?;
            entry.set_item("source", &component.shown)?;
            entry.set_item("model", &description.model_name)?;
            entry.set_item("fmi_version", &description.fmi_version)?;
            let variables = PyList::empty(py);
            let fmi3 = description.fmi3.as_deref();
            for (i, v) in description.variables.iter().enumerate() {
                let variable = PyDict::new(py);
                variable.set_item("name", &v.name)?;
                variable.set_item("value_reference", v.value_reference)?;
                variable.set_item("causality", v.causality.as_str())?;
                variable.set_item("variability", v.variability.as_str())?;
                variable.set_item("type", v.kind.as_str())?;
                // FMI 3.0: the FMU's own type (Float64, UInt8, ...), which `type` carries.
                let own = fmi3
                    .and_then(|e| e.get(i))
                    .map_or(v.kind.as_str(), |e| e.kind.name());
                variable.set_item("fmi_type", own)?;
                variable.set_item("unit", v.unit.as_deref())?;
                variable.set_item("start", v.start.as_deref())?;
                variables.append(variable)?;
            }
            entry.set_item("variables", variables)?;
            components.append(entry)?;
        }
        out.set_item("components", components)?;
        let connections = PyList::empty(py);
        for c in &system.connections {
            connections.append((fmi_import::text::cap(&c.from_name), c.to.to_string()))?;
        }
        out.set_item("connections", connections)?;
        Ok(out)
    })
}

/// The names of the teleoperation metrics, in `sweep.csv`'s order.
#[pyfunction]
fn metric_names() -> Vec<&'static str> {
    teleop::metrics::NAMES.to_vec()
}

/// How many sweep cases run at once on `threads`: `cosim sweep`'s rule (half as many when
/// components are isolated).
#[pyfunction]
fn cases_at_once(threads: usize, isolated: bool) -> usize {
    teleop::sweep::cases_at_once(threads, isolated)
}

/// Stops every run of this process at its next check (`uncancel` = true lets them run again).
#[pyfunction]
#[pyo3(signature = (uncancel=false))]
fn cancel(uncancel: bool) {
    CANCELLED.store(if uncancel { 0 } else { 2 }, Ordering::Relaxed);
}

#[pymodule]
fn _teleop_fmi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_single, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_class::<PreparedSystem>()?;
    m.add_function(wrap_pyfunction!(info_text, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(metric_names, m)?)?;
    m.add_function(wrap_pyfunction!(cases_at_once, m)?)?;
    m.add_function(wrap_pyfunction!(cancel, m)?)?;
    m.add_function(wrap_pyfunction!(_serve_worker, m)?)?;
    Ok(())
}
