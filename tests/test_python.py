"""teleop_fmi, our master as a Python package: FMPy's results where the stepping is
FMPy's, `cosim run`'s where it is ours, sweeps locally, in a process pool and on Dask, errors as
teleop_fmi.Error, the GIL released while stepping, and Ctrl-C honoured promptly."""

import concurrent.futures
import csv
import os
import pathlib
import signal
import threading
import time
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu as fmpy_simulate_fmu

import teleop_fmi
from conftest import MODELS, cosim, fmu_path
from system import SSP, as_fmpy_labels, parameter_set, run_fmpy


def test_jacobi_mode_equals_fmpy_simulate_ssp_bit_for_bit():
    ours = teleop_fmi.simulate_ssp(SSP, stop_time=5.0, parameter_set=parameter_set("paper"), mode="jacobi")
    theirs, _ = run_fmpy(parameter_set("paper"), stop_time=5.0)
    relabelled = as_fmpy_labels(ours, len(theirs))
    assert np.array_equal(relabelled["time"], theirs["time"])
    compared = [n for n in theirs.dtype.names if n in ours.dtype.names and n != "time"]
    assert len(compared) == 26
    for name in compared:
        assert np.array_equal(relabelled[name], theirs[name]), name


def test_ordered_mode_equals_cosim_run_bit_for_bit(tmp_path):
    cosim("run", SSP, "--stop", "5", "--parameter-set", "resources/paper_noiseless.ssv", "--out", tmp_path)
    with open(tmp_path / "Teleoperation.csv", newline="") as f:
        rows = list(csv.reader(f))
    ours = teleop_fmi.simulate_ssp(SSP, stop_time=5.0, parameter_set="resources/paper_noiseless.ssv")
    assert list(ours.dtype.names) == rows[0] and len(ours) == len(rows) - 1 == 5001
    for j, name in enumerate(rows[0]):
        assert np.array_equal(ours[name], np.array([float(r[j]) for r in rows[1:]])), name


def test_parameters_outputs_and_intervals_work_as_in_cosim():
    result = teleop_fmi.simulate_ssp(SSP, stop_time=2.0, parameters={"fwd_delay.delay": 0.5, "bwd_delay.delay": 0.5},
                                     outputs=["slave_arm.q[?]"], output_interval=0.1)
    assert result.dtype.names == ("time", "slave_arm.q[1]", "slave_arm.q[2]")
    assert len(result) == 21 and result["time"][-1] == 2.0


@pytest.mark.parametrize("model", MODELS)
def test_simulate_fmu_equals_fmpy_on_each_of_our_fmus(model):
    start = {"TwoLinkArm": {"q0[1]": 0.3, "tau[2]": 0.5}, "TransportDelay": {"delay": 0.01, "u[1]": 2.0},
             "AdaptiveSmc": {"q[1]": 0.2}, "OperatorForce": {"profile": 2}, "Blend": {"u1[1]": 1.0, "u2[1]": 3.0}}
    values = start.get(model, {})
    ours = teleop_fmi.simulate_fmu(fmu_path(model), stop_time=0.5, step_size=1e-3, start_values=values)
    theirs = fmpy_simulate_fmu(str(fmu_path(model)), stop_time=0.5, step_size=1e-3, output_interval=1e-3,
                               start_values=values)
    assert np.allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    outputs = [n for n in theirs.dtype.names if n != "time"]
    assert outputs and set(outputs) <= set(ours.dtype.names)
    for name in outputs:
        assert np.array_equal(ours[name], theirs[name]), name


def test_simulate_fmu_equals_fmpy_on_a_pythonfmu_fmu(python_arm, monkeypatch):
    import sys
    monkeypatch.setenv("PYTHON", sys.executable)
    values = {"q0[1]": 0.3}
    ours = teleop_fmi.simulate_fmu(python_arm, stop_time=0.2, step_size=1e-3, start_values=values)
    theirs = fmpy_simulate_fmu(str(python_arm), stop_time=0.2, step_size=1e-3, output_interval=1e-3,
                               start_values=values)
    for name in ("q[1]", "q[2]", "qd[1]"):
        assert np.array_equal(ours[name], theirs[name]), name


def test_info_describes_components_variables_and_connections():
    data = teleop_fmi.info(SSP)
    assert data["name"] == "Teleoperation" and len(data["components"]) == 7
    arm = next(c for c in data["components"] if c["name"] == "slave_arm")
    m1 = next(v for v in arm["variables"] if v["name"] == "m1")
    assert (m1["causality"], m1["type"], m1["unit"], m1["start"]) == ("parameter", "Real", "kg", "1")
    assert ("slave_ctrl.u[1]", "slave_arm.tau[1]") in data["connections"]
    assert "slave_arm" in data["text"]


CASES = [{"fwd_delay.delay": d, "bwd_delay.delay": d} for d in (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5)] + \
        [{"slave_arm.m2": -1.0}]


@pytest.fixture(scope="module")
def local_records():
    return teleop_fmi.sweep(SSP, CASES, stop_time=3.0)


def check_records(records):
    assert [r["parameters"] for r in records] == CASES
    assert all(r["error"] is None and len(r["metrics"]["tracking_rms_rad"]) == 2 for r in records[:-1])
    assert records[-1]["metrics"] is None and "m2 = -1 is invalid" in records[-1]["error"]


def test_a_local_sweep_records_each_case_and_its_failure(local_records):
    check_records(local_records)
    # Each record is the single run's metrics.
    cosim_single = teleop_fmi.sweep(SSP, [CASES[2]], stop_time=3.0)[0]
    assert cosim_single == local_records[2]


def test_a_sweep_on_a_thread_pool_shares_one_prepared_system_and_gives_the_same_records(local_records):
    """On threads the system is prepared once (as `cosim sweep` does); each case on its own
    (a process pool, or teleop_fmi's per-case function) gives the same records."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as one:
        assert teleop_fmi.sweep(SSP, CASES, executor=one, stop_time=3.0) == local_records
    assert [teleop_fmi._run_case(SSP, case, {"stop_time": 3.0}) for case in CASES] == local_records
    broken = teleop_fmi.sweep(SSP.with_name("missing.ssp"), CASES[:2], stop_time=3.0)
    assert [r["metrics"] for r in broken] == [None, None] and "missing.ssp" in broken[0]["error"]


def test_a_sweep_in_a_process_pool_gives_the_same_records(local_records):
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        records = teleop_fmi.sweep(SSP, CASES, executor=pool, stop_time=3.0)
    assert records == local_records


def test_a_sweep_on_a_dask_cluster_gives_the_same_records(local_records):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        records = teleop_fmi.sweep(SSP, CASES, executor=client, stop_time=3.0)
    assert records == local_records


def hostile_fmu(path):
    with zipfile.ZipFile(fmu_path("TwoLinkArm")) as src, zipfile.ZipFile(path, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, src.read(name))
        dst.writestr("../escaped.txt", b"outside")
    return path


def test_threads_step_the_paper_case_to_the_same_values_as_one():
    """threads=2 steps the components of each segment of the step order at once (the operator
    and the master controller, the forward delay and the slave controller, ...): the values are
    those of one thread bit for bit, and of the default."""
    one = teleop_fmi.simulate_ssp(SSP, stop_time=1.0, parameter_set="resources/paper.ssv", threads=1)
    two = teleop_fmi.simulate_ssp(SSP, stop_time=1.0, parameter_set="resources/paper.ssv", threads=2)
    default = teleop_fmi.simulate_ssp(SSP, stop_time=1.0, parameter_set="resources/paper.ssv")
    assert len(one) == 1001 and one.dtype.names == two.dtype.names
    for name in one.dtype.names:
        assert one[name].tobytes() == two[name].tobytes() == default[name].tobytes(), name
    assert np.ptp(one["slave_arm.q[1]"]) > 1e-4, "the arms moved"


@pytest.mark.parametrize("call,words", [
    (lambda tmp: teleop_fmi.simulate_ssp(tmp / "missing.ssp"), "no such file or folder"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, parameters={"nobody.delay": 1.0}), "no component `nobody`"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, parameters={"operator.profile": 1.5}), "1.5 is not an Integer"),
    (lambda tmp: teleop_fmi.simulate_fmu(hostile_fmu(tmp / "hostile.fmu")), "contains a `..` component; refused"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, mode="sideways"), "mode must be"),
    # Messages name the keyword arguments, not the CLI's flags.
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, stop_time=1, step_size=0), "step_size 0: the communication step must be > 0"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, stop_time=1, output_interval=0.0015), "output_interval 0.0015: must be"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, parameters={"nobody.delay": 1.0}), "nobody.delay (parameters)"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, stop_time=1, outputs=["nothing.*"]), "outputs nothing.*: matches no output"),
    (lambda tmp: teleop_fmi.simulate_ssp(SSP, stop_time=1, threads=0), "threads=0: at least 1 thread"),
])
def test_bad_input_raises_teleop_fmi_error_with_the_masters_message(call, words, tmp_path):
    with pytest.raises(teleop_fmi.Error) as raised:
        call(tmp_path)
    assert words in str(raised.value)
    assert "--" not in str(raised.value), str(raised.value)
    assert isinstance(raised.value, RuntimeError)
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_the_gil_is_released_while_stepping():
    """Another Python thread runs freely during a simulation: it counts far more than it could
    if the stepping held the GIL (it would then only run between calls)."""
    counted, running = [0], threading.Event()

    def count():
        running.wait()
        while running.is_set():
            counted[0] += 1

    counter = threading.Thread(target=count)
    counter.start()
    running.set()
    started = counted[0]
    teleop_fmi.simulate_ssp(SSP, stop_time=60.0, outputs=["slave_arm.q[1]"])
    during = counted[0] - started
    running.clear()
    counter.join()
    assert during > 100_000, during


def test_ctrl_c_raises_keyboard_interrupt_promptly_and_leaves_no_folders():
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))  # a real SIGINT, as Ctrl-C sends
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        teleop_fmi.simulate_ssp(SSP, stop_time=100_000.0, outputs=["slave_arm.q[1]"], output_interval=1.0)
    assert time.monotonic() - started < 10
    # The unpacking folders are under $TMPDIR, or /dev/shm when TMPDIR is not set and it has room.
    bases = [pathlib.Path(os.environ.get("TMPDIR", "/tmp")), pathlib.Path("/dev/shm")]
    mine = [f for base in bases for f in (base / f"teleop-fmi-{os.getuid()}").glob(f"run-{os.getpid()}-*")]
    # This process's run folder lives on (with the lock that says so), holding no FMU.
    assert all([p.name for p in folder.iterdir()] == [".alive"] for folder in mine), [list(f.iterdir()) for f in mine]


def test_ctrl_c_in_a_sweep_stops_it_promptly_and_keeps_the_finished_records():
    timer = threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT))
    cases = [{"fwd_delay.delay": 0.1 + 0.01 * k} for k in range(200)]
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt) as raised:
        teleop_fmi.sweep(SSP, cases, stop_time=20.0)
    took = time.monotonic() - started
    records = raised.value.records
    assert took < 5, took  # 200 cases of 20 s would take far longer
    finished = [r for r in records if r is not None]
    assert len(records) == 200 and 0 < len(finished) < 200
    assert all(r["error"] is None for r in finished[:1])
    # A sweep after it runs normally.
    again = teleop_fmi.sweep(SSP, cases[:2], stop_time=1.0)
    assert all(r["error"] is None for r in again)


def test_mistakes_in_arguments_are_python_errors_before_anything_runs():
    with pytest.raises(TypeError, match="'stoptime'"):
        teleop_fmi.sweep(SSP, [{}], stoptime=3)
    with pytest.raises(ValueError, match="no metric 'tracking'.*tracking_rms_rad"):
        teleop_fmi.sweep(SSP, [{}] * 50, metrics=["tracking"], stop_time=20.0)
    with pytest.raises(TypeError, match="parameter_set"):
        teleop_fmi.simulate_ssp(SSP, stop_time=0.1, parameter_set=[1, 2])
    listed = teleop_fmi.simulate_ssp(SSP, stop_time=0.1, parameter_set=["resources/paper_noiseless.ssv"])
    assert len(listed) == 101
    with pytest.raises(teleop_fmi.Error, match="simulate_fmu takes one FMU"):
        teleop_fmi.simulate_fmu(SSP)
    assert issubclass(teleop_fmi.Error, Exception)


def test_results_held_in_memory_are_bounded_before_the_run():
    started = time.monotonic()
    with pytest.raises(teleop_fmi.Error, match="rows of .* columns in memory .* output_interval"):
        teleop_fmi.simulate_ssp(SSP, stop_time=20_000.0)
    assert time.monotonic() - started < 5


def test_the_package_says_its_version():
    from importlib.metadata import version

    assert teleop_fmi.__version__ == version("teleop_fmi") and teleop_fmi.__version__.count(".") == 2


def test_fmi3_fmus_and_systems_run_from_python_as_their_fmi2_twins():
    from test_fmi3 import fmu3_path

    starts = {"q0[1]": 0.3, "tau[2]": 0.4}
    two = teleop_fmi.simulate_fmu(fmu_path("TwoLinkArm"), stop_time=0.5, start_values=starts)
    three = teleop_fmi.simulate_fmu(fmu3_path("TwoLinkArm"), stop_time=0.5, start_values=starts)
    assert two.dtype.names == three.dtype.names and len(two) == 501
    for name in two.dtype.names:
        assert np.array_equal(two[name], three[name]), name
    a = teleop_fmi.simulate_ssp(SSP, stop_time=0.5)
    b = teleop_fmi.simulate_ssp(SSP.parent / "Teleoperation3.ssp", stop_time=0.5)
    assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names) and len(a.dtype.names) > 40


def test_info_gives_an_fmi3_fmus_own_types_beside_the_ones_they_travel_as():
    from test_fmi3 import fmu3_path

    (component,) = teleop_fmi.info(fmu3_path("TransportDelay"))["components"]
    assert component["fmi_version"] == "3.0"
    types = {v["name"]: (v["type"], v["fmi_type"]) for v in component["variables"]}
    assert types["y[6]"] == ("Real", "Float64") and types["seed"] == ("Integer", "Int32")
    assert types["trace"] == ("String", "String") and types["time"] == ("Real", "Float64")
    (two,) = teleop_fmi.info(fmu_path("TransportDelay"))["components"]
    assert two["fmi_version"] == "2.0" and {v["name"]: v["fmi_type"] for v in two["variables"]}["seed"] == "Integer"
