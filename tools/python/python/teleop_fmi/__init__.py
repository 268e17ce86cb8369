"""teleop_fmi: the teleop-fmi co-simulation master from Python.

Runs SSP 1.0 systems and FMI 2.0 Co-Simulation FMUs with the same master as the `cosim`
command (exact ordered stepping, or FMPy's Jacobi stepping), returning numpy structured arrays
shaped like FMPy's results, and runs parameter sweeps on local cores or any
`concurrent.futures` executor or Dask client::

    import teleop_fmi
    result = teleop_fmi.simulate_ssp("Teleoperation.ssp", stop_time=5.0)
    print(result["slave_arm.q[1]"][-1])
"""

import contextlib
import os
import pathlib
import signal
import sys
import threading
from concurrent.futures import ThreadPoolExecutor, wait

import numpy as np

from ._teleop_fmi import Error, __version__, describe, info_text
from ._teleop_fmi import __file__ as _native_file
from ._teleop_fmi import cancel as _cancel
from ._teleop_fmi import cases_at_once as _cases_at_once
from ._teleop_fmi import metric_names as _metric_names
from ._teleop_fmi import PreparedSystem as _PreparedSystem
from ._teleop_fmi import metrics as _metrics
from ._teleop_fmi import simulate as _simulate
from ._teleop_fmi import simulate_single as _simulate_single

__all__ = ["Error", "__version__", "simulate_ssp", "simulate_fmu", "info", "sweep"]

_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


def _text(value):
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    return str(value)


def _parameter_set(parameter_set):
    """A path (inside the archive or not) stays a path; FMPy's `read_ssv` result becomes
    `component.variable=value` settings."""
    if parameter_set is None:
        return [], []
    if isinstance(parameter_set, (str, os.PathLike)):
        return [os.fspath(parameter_set)], []
    if isinstance(parameter_set, (list, tuple)) and all(isinstance(p, (str, os.PathLike)) for p in parameter_set):
        return [os.fspath(p) for p in parameter_set], []
    items = getattr(parameter_set, "parameters", parameter_set)
    if not all(hasattr(p, "name") and hasattr(p, "value") for p in items):
        raise TypeError("parameter_set: expected an .ssv path, a list of them, or what fmpy.ssp.ssd.read_ssv "
                        f"returns, not {type(parameter_set).__name__}")
    settings = []
    for p in items:
        value = p.value
        if getattr(p, "type", None) == "Boolean" and isinstance(value, str):
            value = value.strip().lower() in ("true", "1")
        settings.append(f"{p.name}={_text(value)}")
    return [], settings


def _result(names, kinds, columns, strip=None):
    fields, arrays = [], []
    for name, kind, column in zip(names, kinds, columns):
        if strip and name.startswith(strip):
            name = name[len(strip):]
        if kind == "String":
            fields.append((name, object))
            arrays.append(np.array(column, dtype=object))
        else:
            fields.append((name, _DTYPES[kind]))
            arrays.append(np.frombuffer(column, dtype=_DTYPES[kind]))
    result = np.empty(len(arrays[0]), dtype=fields)
    for (name, _), values in zip(fields, arrays):
        result[name] = values
    return result


def simulate_ssp(filename, stop_time=None, step_size=None, parameter_set=None, parameters=None,
                 output_interval=None, outputs=None, mode="ordered", interfaces=None, solver="bdf",
                 relative_tolerance=None, absolute_tolerance=None, threads=None, isolate=None,
                 isolate_groups=None, call_timeout=None):
    """Simulates an SSP system (an .ssp, an .ssd or a folder holding SystemStructure.ssd).

    filename: the system.
    stop_time: stop time in s (default: the system's DefaultExperiment, else start + 1).
    step_size: communication step in s (default 0.001).
    parameter_set: a path to an .ssv (inside the archive, e.g. "resources/paper.ssv", or
        outside), or what FMPy's `read_ssv` returns.
    parameters: {"component.variable": value}, applied last.
    output_interval: a row every this many seconds (a multiple of the step); the row at the
        stop time is always there.
    outputs: patterns selecting columns ("slave_arm.*", "master_arm.q[?]"); default all.
    mode: "ordered" (exact sampled-data stepping, as `cosim run`) or "jacobi" (as FMPy's
        simulate_ssp: same rows, same values).
    interfaces: "me" to run every FMU that has Model Exchange through it (integrated with
        CVODE), or {"component": "me" or "cs"}; default Co-Simulation where an FMU has it.
    solver: the Model Exchange method, "bdf" (stiff, FMPy's CVode) or "adams" (non-stiff).
    relative_tolerance, absolute_tolerance: the Model Exchange solver's (default: the FMU's
        DefaultExperiment tolerance, else 1e-5; and that times each state's nominal).
    threads: how many threads step the components that do not wait on each other within a
        step (the same values for any number); default None, as `cosim run --threads auto`:
        one per core if the first steps show two such components each worth a thread.
    isolate: a component name, a list of them, or "all": each runs in a worker process of
        its own (as `cosim run --isolate`), so that its crash, abort or exit raises
        teleop_fmi.Error with the rows so far lost but this process alive; the same values.
    isolate_groups: a list of groups, each a list of component names or "all", each group
        in one worker process (as `cosim run --isolate-group`).
    call_timeout: seconds an isolated call may take before its worker is stopped.

    Returns a numpy structured array: a "time" field, then one field per output named
    "component.variable". Raises teleop_fmi.Error with the master's message on failure.
    """
    if mode not in ("ordered", "jacobi"):
        raise Error(f"mode must be 'ordered' or 'jacobi', not {mode!r}")
    sets, settings = _parameter_set(parameter_set)
    settings += [f"{name}={_text(value)}" for name, value in (parameters or {}).items()]
    isolated, groups = _isolation(isolate, isolate_groups)
    with _signals_seen(isolated or groups) as signal_fd:
        names, kinds, columns = _simulate(os.fspath(filename), stop_time, step_size, sets, settings,
                                          output_interval, list(outputs or []), mode == "jacobi",
                                          _interfaces(interfaces), solver, relative_tolerance,
                                          absolute_tolerance, threads, isolated, groups, call_timeout,
                                          _WORKER, signal_fd)
    return _result(names, kinds, columns)


@contextlib.contextmanager
def _signals_seen(isolating):
    """A pipe Python's signal handler writes each signal's number to at once
    (`signal.set_wakeup_fd`), which the master watches while it waits for an isolated FMU, so
    that Ctrl-C stops a call that hangs; None where nothing is isolated, off the main thread
    (where Python takes no signals) or off Unix."""
    if not isolating or os.name != "posix" or threading.current_thread() is not threading.main_thread():
        yield None
        return
    read, write = os.pipe()
    os.set_blocking(write, False)
    previous = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    try:
        yield read
    finally:
        signal.set_wakeup_fd(previous)
        os.close(write)
        os.close(read)


# How a worker process starts: this interpreter, loading only the extension module (not this
# package, nor numpy) and serving the master's calls on its standard input until told to exit.
_WORKER = [sys.executable, "-c",
           "import importlib.util as u, sys; "
           f"s = u.spec_from_file_location('teleop_fmi._teleop_fmi', {_native_file!r}); "
           "m = u.module_from_spec(s); s.loader.exec_module(m); sys.exit(m._serve_worker(sys.argv[1:]))"]


def _isolation(isolate, isolate_groups):
    """`--isolate` and `--isolate-group` settings from the keywords of `simulate_ssp`."""
    names = [isolate] if isinstance(isolate, str) else list(isolate or [])
    groups = [group if isinstance(group, str) else ",".join(group) for group in isolate_groups or []]
    return names, groups


def _interfaces(interfaces):
    """`--interface` settings from "me", "cs" or {"component": "me"}."""
    if interfaces is None:
        return []
    if isinstance(interfaces, str):
        return [interfaces]
    return [f"{component}={interface}" for component, interface in interfaces.items()]


def simulate_fmu(filename, stop_time=None, step_size=None, start_values=None, output_interval=None,
                 outputs=None, fmi_type=None, solver="bdf", relative_tolerance=None,
                 absolute_tolerance=None, isolate=False, call_timeout=None):
    """Simulates one FMU (an .fmu or an unpacked folder): FMI 2.0 or FMI 3.0 Co-Simulation, or
    FMI 2.0 Model Exchange integrated with CVODE, as FMPy's simulate_fmu does: start values set
    before initialization, then a row of the outputs read after initialization and after every
    step, at the time that step reached. FMI 3.0 arrays come as one field per element (`q[1]`,
    `M[1,2]`).

    start_values: {"variable": value} (parameters and inputs).
    outputs: patterns of variable names to keep (default all outputs).
    fmi_type: "CoSimulation" or "ModelExchange" (FMPy's names); default Co-Simulation when the
        FMU has it.
    solver, relative_tolerance, absolute_tolerance: the Model Exchange solver, as for
        simulate_ssp (FMPy's default relative tolerance, 1e-5, unless the FMU gives one).
    isolate: True runs the FMU in a worker process, so that its crash, abort, exit or (with
        call_timeout, or Ctrl-C) hang raises teleop_fmi.Error and this process lives on.
    call_timeout: seconds an isolated call may take before its worker is stopped.
    Returns a structured array with "time" and one field per output, named as in the FMU.
    """
    component = pathlib.Path(filename).stem
    settings = [f"{component}.{name}={_text(value)}" for name, value in (start_values or {}).items()]
    patterns = [f"{component}.{p}" for p in (outputs or [])]
    types = {None: [], "CoSimulation": [f"{component}=cs"], "ModelExchange": [f"{component}=me"]}
    if fmi_type not in types:
        raise Error(f"fmi_type must be 'CoSimulation' or 'ModelExchange', not {fmi_type!r}")
    with _signals_seen(isolate) as signal_fd:
        names, kinds, columns = _simulate_single(os.fspath(filename), stop_time, step_size, settings,
                                                 output_interval, patterns, types[fmi_type], solver,
                                                 relative_tolerance, absolute_tolerance, bool(isolate),
                                                 call_timeout, _WORKER, signal_fd)
    return _result(names, kinds, columns, strip=f"{component}.")


def info(filename):
    """What `cosim info` shows, as data: {"name", "components": [{"name", "source", "model",
    "fmi_version", "variables": [{"name", "value_reference", "causality", "variability", "type",
    "fmi_type", "unit", "start"}]}], "connections": [("a.y", "b.u")], "text": what cosim info
    prints}. `type` is the FMI 2.0 type a value travels as, `fmi_type` the FMU's own (FMI 3.0:
    Float64, UInt8, ...; an FMI 3.0 array is one variable per element). No FMU binary is loaded."""
    data = describe(os.fspath(filename))
    data["text"] = info_text(os.fspath(filename))
    return data


def _base_settings(simulate_args):
    """(stop, step, parameter sets, settings, isolation) of a sweep's keyword arguments, the
    isolation as the native calls' keywords."""
    args = dict(simulate_args)
    sets, settings = _parameter_set(args.pop("parameter_set", None))
    settings += [f"{name}={_text(value)}" for name, value in (args.pop("parameters", None) or {}).items()]
    isolated, groups = _isolation(args.pop("isolate", None), args.pop("isolate_groups", None))
    isolation = {"isolate": isolated, "isolate_groups": groups, "call_timeout": args.pop("call_timeout", None),
                 "worker": _WORKER}
    return args.pop("stop_time", None), args.pop("step_size", None), sets, settings, isolation


def _isolates_any(isolation):
    """Whether the native calls' isolation keywords isolate any component."""
    return bool(isolation["isolate"] or isolation["isolate_groups"])


def _case_settings(case):
    return [f"{name}={_text(value)}" for name, value in case.items()]


def _record(case, metrics_of, names):
    """A case's record: its metrics (those named), or the error that stopped it."""
    try:
        found = metrics_of()
    except Error as e:
        return {"parameters": dict(case), "metrics": None, "error": str(e)}
    if names is not None:
        found = {name: found[name] for name in names}
    return {"parameters": dict(case), "metrics": found, "error": None}


def _run_case(filename, case, simulate_args, names=None):
    """One sweep case, the system prepared for it alone: its record (a module-level function,
    so that process pools and Dask workers can run it)."""
    stop, step, sets, settings, isolation = _base_settings(simulate_args)

    def metrics_of():
        with _signals_seen(_isolates_any(isolation)) as signal_fd:
            return _metrics(os.fspath(filename), stop, step, sets, settings + _case_settings(case),
                            signal_fd=signal_fd, **isolation)

    return _record(case, metrics_of, names)


def _run_prepared_case(system, case, names=None):
    """One sweep case of a system prepared once for all of them (threads share it)."""
    return _record(case, lambda: system.metrics(_case_settings(case)), names)


def sweep(filename, cases, metrics=None, executor=None, **simulate_args):
    """Runs the teleoperation system once per case and returns one record per case, in order:
    {"parameters": the case, "metrics": {name: [joint 1, joint 2]} or None, "error": None or
    the master's message}. The metrics are `cosim sweep`'s (tracking_rms_rad, ...).

    cases: a list of {"component.variable": value} dicts.
    metrics: the metric names to keep (default all).
    executor: None for all local cores (threads, half as many with isolation, as in `cosim
        sweep`; the GIL is released while stepping), any
        concurrent.futures.Executor, or a dask.distributed Client (anything with `submit`
        returning futures with `result()`). On threads (None, or a ThreadPoolExecutor) the
        system is prepared once and its FMUs shared by the cases; elsewhere each case prepares
        its own.
    simulate_args: stop_time, step_size, parameter_set, parameters, isolate, isolate_groups
        and call_timeout, as simulate_ssp takes them (another keyword is a TypeError, an unknown
        metric a ValueError, before any case runs). An isolated FMU's crash, abort, exit or
        hang is its case's error; the other cases run on.

    Ctrl-C cancels the cases still to run, stops the running local ones at their next check
    (an isolated call that hangs at once), and raises KeyboardInterrupt with the records
    finished by then as its `records` (None for the others).
    """
    unknown = sorted(set(simulate_args) - _SWEEP_ARGS)
    if unknown:
        raise TypeError(f"sweep() got an unexpected keyword argument {unknown[0]!r} "
                        f"(it takes {', '.join(sorted(_SWEEP_ARGS))})")
    if metrics is not None:
        known = _metric_names()
        wrong = [m for m in metrics if m not in known]
        if wrong:
            raise ValueError(f"metrics: no metric {wrong[0]!r} (the metrics are {', '.join(known)})")
    cases = [dict(c) for c in cases]
    if executor is not None and not isinstance(executor, ThreadPoolExecutor):
        futures = [executor.submit(_run_case, os.fspath(filename), c, simulate_args, metrics) for c in cases]
        return _results(futures)
    # Threads share one prepared system: its FMUs unpacked and loaded once, not per case.
    stop, step, sets, settings, isolation = _base_settings(simulate_args)
    try:
        system = _PreparedSystem(os.fspath(filename), stop, step, sets, settings, **isolation)
    except Error as e:
        return [{"parameters": dict(c), "metrics": None, "error": str(e)} for c in cases]
    own = executor is None
    # Fewer at once when FMUs are isolated: an isolated case keeps two cores busy.
    at_once = _cases_at_once(os.cpu_count() or 1, _isolates_any(isolation))
    pool = ThreadPoolExecutor(max_workers=at_once) if own else executor
    futures = []
    try:
        futures = [pool.submit(_run_prepared_case, system, c, metrics) for c in cases]
        return _results(futures, on_interrupt=_cancel)
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
        else:
            for f in futures:
                f.cancel()
            wait(futures)
        _cancel(uncancel=True)


_SWEEP_ARGS = {"stop_time", "step_size", "parameter_set", "parameters", "isolate", "isolate_groups", "call_timeout"}


def _results(futures, on_interrupt=None):
    """The records in order. On Ctrl-C, the cases still to run are cancelled (and, with
    `on_interrupt`, the running ones told to stop at their next check), and KeyboardInterrupt
    is raised with the records finished by then, None for the others, as its `records`."""
    try:
        return [f.result() for f in futures]
    except KeyboardInterrupt as interrupt:
        interrupt.records = [f.result() if f.done() and not f.cancelled() else None for f in futures]
        for f in futures:
            f.cancel()
        if on_interrupt is not None:
            on_interrupt()
        raise
