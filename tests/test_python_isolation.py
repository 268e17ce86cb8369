"""Isolation from Python: `teleop_fmi.simulate_ssp(isolate=..., isolate_groups=...)` runs
components in worker processes (this interpreter, loading only the extension module), so that
an FMU's crash, abort, exit or hang raises teleop_fmi.Error naming the component and the call,
and the Python process that asked lives on; the values are the in-process run's bit for bit."""

import os
import signal
import subprocess
import sys
import time

import pytest

import teleop_fmi
from conftest import MODELS, build_fixture, fmu_path
from system import SSP
from test_isolation import crasher_pair
from test_untrusted import edited_ssp


@pytest.fixture(scope="module")
def crasher(tmp_path_factory):
    root = tmp_path_factory.mktemp("python-isolation-crasher")
    return build_fixture(root, "crasher", "crasher.c")


@pytest.fixture(scope="module")
def pair(tmp_path_factory, crasher):
    return crasher_pair(tmp_path_factory.mktemp("python-isolation"), {"crasher": crasher})


def no_python_workers_left():
    return python_workers() == []


@pytest.mark.parametrize("isolation", [{"isolate": "all"}, {"isolate": ["slave_arm", "fwd_delay"]},
                                       {"isolate_groups": ["all"]},
                                       {"isolate_groups": [["slave_arm", "slave_ctrl"], "master_arm"]}],
                         ids=["all", "two", "one group", "two groups"])
def test_the_paper_case_isolated_from_python_equals_the_in_process_run_bit_for_bit(isolation):
    alone = teleop_fmi.simulate_ssp(SSP, stop_time=2.0)
    isolated = teleop_fmi.simulate_ssp(SSP, stop_time=2.0, **isolation)
    assert isolated.dtype == alone.dtype and len(isolated) == len(alone) == 2001
    assert isolated.tobytes() == alone.tobytes()
    assert no_python_workers_left()


@pytest.mark.parametrize("mode,isolation,words", [
    (1, {"isolate": "b"}, "b crashed (SIGSEGV) in fmi2DoStep"),
    (2, {"isolate_groups": [["a", "b"]]}, "b crashed (SIGABRT) in fmi2DoStep"),
    (3, {"isolate": "all"}, "b exited with status 3 in fmi2DoStep"),
], ids=["segfault", "abort in a group", "exit"])
def test_a_crash_of_an_isolated_fmu_raises_and_this_process_lives_on(mode, isolation, words, pair):
    with pytest.raises(teleop_fmi.Error, match=rf"at t = 0\.5: {words.replace('(', '[(]').replace(')', '[)]')}"):
        teleop_fmi.simulate_ssp(pair, stop_time=1.0, step_size=0.1, parameters={"b.mode": mode}, **isolation)
    assert no_python_workers_left()
    # The same process runs the next system as if nothing had happened.
    rows = teleop_fmi.simulate_ssp(pair, stop_time=1.0, step_size=0.1, isolate="all")
    assert list(rows["a.y"]) == pytest.approx([0.1 * k for k in range(11)], abs=1e-12)


def test_a_hang_of_an_isolated_fmu_hits_the_call_timeout_named_as_the_keyword(pair):
    with pytest.raises(teleop_fmi.Error, match=r"a did not return from fmi2DoStep within 0\.5 s \(call_timeout\)"):
        teleop_fmi.simulate_ssp(pair, stop_time=1.0, step_size=0.1, parameters={"a.mode": 4}, isolate="a",
                                call_timeout=0.5)
    assert no_python_workers_left()


@pytest.mark.parametrize("isolation,words", [
    ({"isolate": "nobody"}, "isolate nobody: no such component (the system has a, b, or say `all`)"),
    ({"isolate_groups": [["a", "nobody"]]}, "isolate_groups a,nobody: no component `nobody`"),
    ({"isolate_groups": [["a"], ["a", "b"]]}, "`a` is in another group already"),
    ({"call_timeout": 1.0}, "call_timeout needs isolate or isolate_groups"),
    ({"isolate": "a", "call_timeout": 0.0}, "call_timeout 0: must be a number of seconds from 0.001"),
])
def test_isolation_keywords_are_checked_in_their_own_names(isolation, words, pair):
    with pytest.raises(teleop_fmi.Error) as raised:
        teleop_fmi.simulate_ssp(pair, stop_time=1.0, step_size=0.1, **isolation)
    assert words in str(raised.value), str(raised.value)


def python_workers():
    listed = subprocess.run(["pgrep", "-f", "_serve_worker"], capture_output=True, text=True).stdout
    return [int(pid) for pid in listed.split()]


def test_a_python_master_killed_mid_run_takes_its_workers_with_it(tmp_path):
    """The workers of a Python process killed with SIGKILL (nothing of it runs again to stop
    them) end too: the kernel's parent-death signal, or their own check that the master lives."""
    env = dict(os.environ, TMPDIR=str(tmp_path))
    code = f"import teleop_fmi; teleop_fmi.simulate_ssp({str(SSP)!r}, stop_time=1e4, output_interval=100, isolate='all')"
    process = subprocess.Popen([sys.executable, "-c", code], env=env)
    deadline = time.monotonic() + 60
    while len(python_workers()) < 7 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(python_workers()) == 7, "the seven workers never started"
    process.kill()
    process.wait(timeout=10)
    deadline = time.monotonic() + 10
    while python_workers() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert python_workers() == []


def test_ctrl_c_stops_an_isolated_call_that_hangs_and_restores_the_wakeup_fd(pair):
    """The signal ends the wait for `a`, which never returns from its step (the call timeout
    is only a backstop, far later): the master sees it through Python's wakeup fd at once,
    stops the worker, and the interpreter raises KeyboardInterrupt, with its own wakeup fd
    back as it was."""
    import threading
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))  # a real SIGINT, as Ctrl-C sends
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        teleop_fmi.simulate_ssp(pair, stop_time=1.0, step_size=0.1, parameters={"a.mode": 4}, isolate="a",
                                call_timeout=6)
    assert time.monotonic() - started < 4
    assert no_python_workers_left()
    assert signal.set_wakeup_fd(-1) == -1


@pytest.mark.parametrize("model", MODELS)
def test_simulate_fmu_isolated_equals_the_in_process_run_bit_for_bit(model):
    alone = teleop_fmi.simulate_fmu(fmu_path(model), stop_time=0.5, step_size=0.001)
    isolated = teleop_fmi.simulate_fmu(fmu_path(model), stop_time=0.5, step_size=0.001, isolate=True)
    assert len(alone) == 501 and isolated.tobytes() == alone.tobytes()
    assert no_python_workers_left()


@pytest.mark.parametrize("mode,words", [(1, "crashed [(]SIGSEGV[)]"), (2, "crashed [(]SIGABRT[)]"),
                                        (3, "exited with status 3")])
def test_simulate_fmu_isolated_turns_a_crash_into_an_error(mode, words, crasher):
    with pytest.raises(teleop_fmi.Error, match=rf"at t = 0\.5: crasher {words} in fmi2DoStep"):
        teleop_fmi.simulate_fmu(crasher, stop_time=1.0, step_size=0.1, start_values={"mode": mode}, isolate=True)
    assert no_python_workers_left()


def test_simulate_fmu_isolated_stops_a_hang_at_the_call_timeout(crasher):
    with pytest.raises(teleop_fmi.Error, match=r"crasher did not return from fmi2DoStep within 0\.5 s \(call_timeout\)"):
        teleop_fmi.simulate_fmu(crasher, stop_time=1.0, step_size=0.1, start_values={"mode": 4}, isolate=True,
                                call_timeout=0.5)
    assert no_python_workers_left()


@pytest.fixture(scope="module")
def teleoperation_with_crasher(tmp_path_factory, crasher):
    """The paper's system with a crasher FMU beside it, unconnected, that misbehaves at 0.5 s
    as its `mode` says: a sweep case of each mode."""
    component = b'<ssd:Component name="crasher" type="application/x-fmu-sharedlibrary" source="resources/crasher.fmu"/>'
    return edited_ssp(tmp_path_factory.mktemp("python-isolation-sweep") / "with_crasher.ssp",
                      lambda ssd: ssd.replace(b"</ssd:Elements>", component + b"</ssd:Elements>", 1),
                      {"resources/crasher.fmu": crasher.read_bytes()})


CRASH_CASES = [{"crasher.mode": 0}, {"crasher.mode": 1}, {"crasher.mode": 3}, {"crasher.mode": 0, "fwd_delay.delay": 0.5}]


@pytest.mark.parametrize("isolation", [{"isolate": "crasher"}, {"isolate": "all"},
                                       {"isolate_groups": [["crasher", "slave_arm"]]}],
                         ids=["crasher", "all", "group"])
def test_a_sweep_with_isolation_records_a_crash_as_its_case_and_runs_the_others(isolation,
                                                                               teleoperation_with_crasher):
    """On local threads (one prepared system) and case by case (as a process pool or Dask runs
    them), a crash or exit of the isolated FMU is its case's error; the other cases' metrics
    are the in-process ones."""
    quiet = [CRASH_CASES[0], CRASH_CASES[3]]
    alone = teleop_fmi.sweep(teleoperation_with_crasher, quiet, stop_time=3.0)
    assert all(r["error"] is None for r in alone)
    for records in (teleop_fmi.sweep(teleoperation_with_crasher, CRASH_CASES, stop_time=3.0, **isolation),
                    [teleop_fmi._run_case(teleoperation_with_crasher, case, dict(stop_time=3.0, **isolation))
                     for case in CRASH_CASES]):
        assert [r["parameters"] for r in records] == CRASH_CASES
        assert [records[0], records[3]] == alone
        assert records[1]["metrics"] is None and "crasher crashed (SIGSEGV) in fmi2DoStep" in records[1]["error"]
        assert records[2]["metrics"] is None and "crasher exited with status 3 in fmi2DoStep" in records[2]["error"]
    assert no_python_workers_left()


def test_a_sweep_case_whose_isolated_fmu_hangs_ends_at_the_call_timeout(teleoperation_with_crasher):
    records = teleop_fmi.sweep(teleoperation_with_crasher, [{"crasher.mode": 4}, {"crasher.mode": 0}],
                               stop_time=3.0, isolate="crasher", call_timeout=0.5)
    assert "crasher did not return from fmi2DoStep within 0.5 s (call_timeout)" in records[0]["error"]
    assert records[1]["error"] is None
    assert no_python_workers_left()


def test_ctrl_c_stops_a_sweep_whose_isolated_fmu_hangs_at_once(teleoperation_with_crasher):
    """The hung case's wait for its worker ends at the sweep's cancel, not at the far later
    call timeout."""
    import threading
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt) as raised:
        teleop_fmi.sweep(teleoperation_with_crasher, [{"crasher.mode": 4}] * 2, stop_time=3.0,
                         isolate="crasher", call_timeout=8)
    assert time.monotonic() - started < 5
    assert raised.value.records == [None, None]
    assert no_python_workers_left()
    again = teleop_fmi.sweep(teleoperation_with_crasher, [{"crasher.mode": 0}], stop_time=3.0, isolate="crasher")
    assert again[0]["error"] is None
