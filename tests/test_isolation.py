"""Isolation mode: an FMU in a worker process. Its crash, exit or hang ends
the run with one line naming the component, the call and the time, the rows so far kept and
nothing left behind; results equal the in-process run bit for bit."""

import os
import signal
import subprocess
import time

import pytest

from conftest import COSIM, build_fixture, cosim, one_error
from system import SSP
from test_master_tool import read_rows, typed_ssp


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    root = tmp_path_factory.mktemp("isolation")
    return {
        "crasher": build_fixture(root, "crasher", "crasher.c"),
        "typed": build_fixture(root, "typed", "typed.c"),
        "stopper": build_fixture(root, "stopper", "stopper.c", "stopper.xml", "stopper"),
        "failing": build_fixture(root, "failing", "failing.c"),
    }


@pytest.fixture
def sandbox(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    return tmp, dict(os.environ, TMPDIR=str(tmp))


def workers_end_within(seconds):
    """Whether every worker is gone within `seconds` (the kernel kills them once their master
    dies)."""
    deadline = time.monotonic() + seconds
    while not no_workers_left() and time.monotonic() < deadline:
        time.sleep(0.05)
    return no_workers_left()


def no_workers_left():
    listed = subprocess.run(["pgrep", "-f", f"{COSIM} worker"], capture_output=True, text=True).stdout
    return listed.strip() == ""


@pytest.mark.parametrize("isolate", [["slave_arm"], ["all"]])
def test_the_paper_case_isolated_equals_the_in_process_run_bit_for_bit(isolate, tmp_path):
    cosim("run", SSP, "--stop", "2", "--out", tmp_path / "here")
    cosim("run", SSP, "--stop", "2", *sum((["--isolate", c] for c in isolate), []), "--out", tmp_path / "there")
    here = (tmp_path / "here" / "Teleoperation.csv").read_bytes()
    assert here == (tmp_path / "there" / "Teleoperation.csv").read_bytes()
    assert here.count(b"\n") == 1 + 2001  # the header, t = 0 to 2 s


def test_every_fmi_type_and_a_terminate_request_cross_the_process_boundary(fixtures, tmp_path):
    ssp = typed_ssp(tmp_path / "typed.ssp", fixtures["typed"])
    args = ["--stop", "1", "--step", "0.1", "--param", "b.prefix=seen "]
    cosim("run", ssp, *args, "--out", tmp_path / "here")
    cosim("run", ssp, *args, "--isolate", "b", "--out", tmp_path / "there")
    assert read_rows(tmp_path / "here" / "Typed.csv") == read_rows(tmp_path / "there" / "Typed.csv")
    done = cosim("run", fixtures["stopper"], "--stop", "1", "--step", "0.1", "--param", "stopper.stop_at=0.55",
                 "--isolate", "all", "--out", tmp_path / "stop")
    assert "stopper asked to end the simulation at t = 0.55" in done.stdout
    assert read_rows(tmp_path / "stop" / "stopper.csv")[1][-1] == ["0.55", "0.55"]


@pytest.mark.parametrize("mode,words", [(1, "crashed (SIGSEGV)"), (2, "crashed (SIGABRT)"), (3, "exited with status 3")])
def test_a_crash_or_exit_becomes_one_line_with_the_rows_kept(mode, words, fixtures, tmp_path, sandbox):
    tmp, env = sandbox
    done = cosim("run", fixtures["crasher"], "--param", f"crasher.mode={mode}", "--isolate", "crasher",
                 "--out", tmp_path / "out", env=env, check=False)
    message = one_error(done)
    assert f"at t = 0.5: crasher {words} in fmi2DoStep; the 5 rows up to then are in" in message, message
    header, rows = read_rows(tmp_path / "out" / "crasher.csv")
    assert [r[0] for r in rows] == ["0", "0.1", "0.2", "0.3", "0.4"]
    assert list(tmp.iterdir()) == [] and no_workers_left()


def test_a_crash_in_instantiate_is_named(fixtures, tmp_path, sandbox):
    tmp, env = sandbox
    done = cosim("run", fixtures["crasher"], "--isolate", "all", "--out", tmp_path / "out",
                 env=dict(env, CRASHER_IN_INSTANTIATE="1"), check=False)
    assert "crasher crashed (SIGSEGV) in fmi2Instantiate" in one_error(done)
    assert not (tmp_path / "out").exists() and list(tmp.iterdir()) == []


def test_a_hang_hits_the_call_timeout(fixtures, tmp_path, sandbox):
    tmp, env = sandbox
    started = time.monotonic()
    done = cosim("run", fixtures["crasher"], "--param", "crasher.mode=4", "--isolate", "crasher",
                 "--call-timeout", "0.5", "--out", tmp_path / "out", env=env, check=False)
    assert "crasher did not return from fmi2DoStep within 0.5 s (--call-timeout)" in one_error(done)
    assert time.monotonic() - started < 10
    assert len(read_rows(tmp_path / "out" / "crasher.csv")[1]) == 5
    assert list(tmp.iterdir()) == [] and no_workers_left()


def test_without_isolation_a_crash_takes_the_process(fixtures, tmp_path):
    """What isolation is for: in process, the FMU's SIGSEGV is the master's."""
    done = cosim("run", fixtures["crasher"], "--param", "crasher.mode=1", "--out", tmp_path, check=False)
    assert done.returncode == -signal.SIGSEGV


def test_an_interrupt_stops_isolated_runs_cleanly(tmp_path, sandbox):
    """Ctrl-C reaches the whole process group: the workers finish their call and the master
    stops at the next communication point as without isolation."""
    tmp, env = sandbox
    process = subprocess.Popen([COSIM, "run", SSP, "--stop", "100000", "--isolate", "all", "-q",
                                "--out", tmp_path / "out"], env=env, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    time.sleep(1.5)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted at t = " in stderr
    assert list(tmp.iterdir()) == [] and no_workers_left()


@pytest.mark.parametrize("args,words", [
    (["--isolate", "nobody"], "--isolate nobody: no such component"),
    (["--call-timeout", "1"], "--call-timeout needs --isolate"),
    (["--isolate", "all", "--call-timeout", "0"], "--call-timeout 0: must be a number of seconds from 0.001 to 1000000"),
    (["--isolate", "all", "--call-timeout", "1e20"], "--call-timeout 1e20: must be a number of seconds from 0.001"),
    (["--isolate", "all", "--call-timeout", "1e-300"], "--call-timeout 1e-300: must be a number of seconds from"),
])
def test_isolation_options_are_checked(args, words, tmp_path):
    assert words in one_error(cosim("run", SSP, *args, "--out", tmp_path, check=False))


def test_a_signal_ends_the_wait_for_a_hung_worker_with_the_rows_kept(fixtures, tmp_path, sandbox):
    """No --call-timeout: SIGTERM to the master alone (not its group) still ends the run at
    once, with one line and the rows so far, and stops the worker."""
    tmp, env = sandbox
    process = subprocess.Popen([COSIM, "run", fixtures["crasher"], "--param", "crasher.mode=4", "--isolate",
                                "crasher", "-q", "--out", tmp_path / "out"], env=env, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    time.sleep(1.0)
    assert process.poll() is None  # hung in the worker's fmi2DoStep
    started = time.monotonic()
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=30)
    assert time.monotonic() - started < 5
    assert process.returncode == 143, stderr
    assert "interrupted at t = 0.4; 5 rows in" in stderr  # the last row's time
    assert len(read_rows(tmp_path / "out" / "crasher.csv")[1]) == 5
    assert list(tmp.iterdir()) == [] and no_workers_left()


def test_workers_die_with_their_master(fixtures, tmp_path, sandbox):
    _, env = sandbox
    process = subprocess.Popen([COSIM, "run", fixtures["crasher"], "--param", "crasher.mode=4", "--isolate",
                                "crasher", "-q", "--out", tmp_path / "out"], env=env, start_new_session=True)
    time.sleep(1.0)
    assert not no_workers_left()
    process.kill()
    process.wait(timeout=10)
    assert workers_end_within(10)


def shared_memory():
    return set(os.listdir("/dev/shm"))


def worker_pids():
    listed = subprocess.run(["pgrep", "-f", f"{COSIM} worker"], capture_output=True, text=True).stdout
    return [int(pid) for pid in listed.split()]


def long_run(args, out, env, workers):
    """A paper case that would run for hours with `args`, once its `workers` workers have started
    and it has stepped a while."""
    process = subprocess.Popen([COSIM, "run", SSP, "--stop", "100000", *args, "-q", "--out", out], env=env,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 20
    while len(worker_pids()) < workers and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert len(worker_pids()) == workers
    return process


def test_a_worker_killed_between_steps_is_one_line_and_leaves_nothing(tmp_path, sandbox):
    """The values cross in shared memory (a memfd, which has no name in /dev/shm); a worker
    killed from outside ends the run with one line naming it, the rows so far kept."""
    tmp, env = sandbox
    before = shared_memory()
    process = long_run(["--isolate", "slave_arm"], tmp_path / "out", env, 1)
    [worker] = worker_pids()
    os.kill(worker, signal.SIGKILL)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 1, stderr
    [line] = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert "slave_arm crashed (SIGKILL) in fmi2" in line, line
    rows = read_rows(tmp_path / "out" / "Teleoperation.csv")[1]
    assert len(rows) > 100 and f"the {len(rows)} rows up to then are in" in line, line
    assert no_workers_left() and shared_memory() <= before and list(tmp.iterdir()) == []


def test_a_master_killed_mid_run_leaves_no_worker_and_no_shared_memory(tmp_path, sandbox):
    tmp, env = sandbox
    before = shared_memory()
    process = long_run(["--isolate", "all"], tmp_path / "out", env, 7)
    process.kill()
    process.wait(timeout=10)
    assert workers_end_within(10)
    assert shared_memory() <= before


def unconnected_pair(path, a, b):
    """A system `Pair` of the FMUs `a` and `b` (paths), as the components `a` and `b`, unconnected."""
    import zipfile
    components = "".join(
        f'<ssd:Component name="{n}" type="application/x-fmu-sharedlibrary" source="resources/{fmu.name}"/>'
        for n, fmu in [("a", a), ("b", b)])
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="Pair">
  <ssd:System name="Pair"><ssd:Elements>{components}</ssd:Elements></ssd:System>
</ssd:SystemStructureDescription>"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for fmu in dict.fromkeys([a, b]):
            z.write(fmu, f"resources/{fmu.name}")
    return path


def crasher_pair(tmp_path, fixtures):
    """Two crasher FMUs, `a` and `b`, unconnected (their default step is 0.1 s)."""
    return unconnected_pair(tmp_path / "pair.ssp", fixtures["crasher"], fixtures["crasher"])


@pytest.mark.parametrize("stepping", [[], ["--jacobi"]], ids=["ordered", "jacobi"])
@pytest.mark.parametrize("group", [["--isolate-group", "all"], ["--isolate-group", "slave_arm,slave_ctrl,fwd_delay"],
                                   ["--isolate-group", "all", "--threads", "2"]])
def test_a_group_in_one_worker_equals_the_in_process_run_bit_for_bit(group, stepping, tmp_path):
    """Under Jacobi every component is in one segment: the group's steps cross in one round trip."""
    cosim("run", SSP, "--stop", "2", *stepping, "--out", tmp_path / "here")
    cosim("run", SSP, "--stop", "2", *stepping, *group, "--out", tmp_path / "there")
    assert (tmp_path / "here" / "Teleoperation.csv").read_bytes() == \
        (tmp_path / "there" / "Teleoperation.csv").read_bytes()


def test_a_group_is_one_worker_process(tmp_path, sandbox):
    tmp, env = sandbox
    process = long_run(["--isolate-group", "all"], tmp_path / "out", env, 1)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert list(tmp.iterdir()) == [] and no_workers_left()


@pytest.mark.parametrize("mode,words", [(1, "b crashed (SIGSEGV) in fmi2DoStep"), (2, "b crashed (SIGABRT) in fmi2DoStep"),
                                        (3, "b exited with status 3 in fmi2DoStep")])
def test_a_crash_in_a_group_ends_the_run_in_one_line_naming_the_component(mode, words, fixtures, tmp_path, sandbox):
    tmp, env = sandbox
    ssp = crasher_pair(tmp_path, fixtures)
    done = cosim("run", ssp, "--step", "0.1", "--stop", "1", "--param", f"b.mode={mode}", "--isolate-group", "a,b",
                 "--out", tmp_path / "out", env=env, check=False)
    message = one_error(done)
    assert f"at t = 0.5: {words}; the 5 rows up to then are in" in message, message
    assert [r[0] for r in read_rows(tmp_path / "out" / "Pair.csv")[1]] == ["0", "0.1", "0.2", "0.3", "0.4"]
    assert list(tmp.iterdir()) == [] and no_workers_left()


def failing_then_crasher(tmp_path, fixtures):
    """`a`, failing its step from 0.05 s, then `b`, a crasher that exits in that same step:
    unconnected, so one segment, whose steps a group sends in one batch."""
    return unconnected_pair(tmp_path / "failing_then_crasher.ssp", fixtures["failing"], fixtures["crasher"])


@pytest.mark.parametrize("isolation", [[], ["--isolate", "all"], ["--isolate-group", "all"]],
                         ids=["in process", "each alone", "one group"])
def test_after_a_failed_step_no_member_after_it_steps_whichever_the_isolation(isolation, fixtures, tmp_path,
                                                                              sandbox):
    """The run ends at `a`'s failure with `a`'s message: `b`, which would exit in that step, is
    not stepped, in this process as in a group's batch (its worker skips what follows a failed
    step) or in a worker of its own."""
    tmp, env = sandbox
    ssp = failing_then_crasher(tmp_path, fixtures)
    # One thread: `auto` would step one member at a time while it times the first 50 steps.
    done = cosim("run", ssp, "--step", "0.01", "--stop", "0.2", "--param", "b.mode=3", "--param", "b.crash_at=0.055",
                 "--threads", "1", *isolation, "--out", tmp_path / "out", env=env, check=False)
    message = one_error(done)
    assert "at t = 0.05: a: fmi2DoStep returned Error" in message, message
    assert "exited" not in message, message
    assert len(read_rows(tmp_path / "out" / "Pair.csv")[1]) == 5
    assert list(tmp.iterdir()) == [] and no_workers_left()


def test_a_hang_in_a_group_hits_the_call_timeout(fixtures, tmp_path, sandbox):
    tmp, env = sandbox
    ssp = crasher_pair(tmp_path, fixtures)
    done = cosim("run", ssp, "--step", "0.1", "--stop", "1", "--param", "a.mode=4", "--isolate-group", "all",
                 "--call-timeout", "0.5",
                 "--out", tmp_path / "out", env=env, check=False)
    assert "a did not return from fmi2DoStep within 0.5 s (--call-timeout)" in one_error(done)
    assert len(read_rows(tmp_path / "out" / "Pair.csv")[1]) == 5
    assert list(tmp.iterdir()) == [] and no_workers_left()


@pytest.mark.parametrize("args,words", [
    (["--isolate-group", "slave_arm,nobody"], "--isolate-group slave_arm,nobody: no component `nobody`"),
    (["--isolate-group", "slave_arm,slave_ctrl", "--isolate-group", "slave_arm"],
     "--isolate-group slave_arm: `slave_arm` is in another group already"),
    (["--isolate-group", "slave_arm,slave_arm"], "`slave_arm` is in another group already"),
])
def test_groups_are_checked(args, words, tmp_path):
    assert words in one_error(cosim("run", SSP, *args, "--out", tmp_path, check=False))
