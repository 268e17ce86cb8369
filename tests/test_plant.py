"""TwoLinkArm through FMPy: validation, dynamics against scipy, FMU state, bad input."""

import math
import threading

import numpy as np
import pytest
from fmpy import simulate_fmu

import reference
from conftest import Slave, expect_failure
from reference import DEFAULT_ARM, jacobian


def test_free_swing_matches_dop853(arm_fmu):
    result = simulate_fmu(arm_fmu, stop_time=10.0, output_interval=1e-3,
                          start_values={"q0[1]": 0.5, "q0[2]": -0.3})
    times = result["time"]
    expected = reference.free_swing(np.array([0.5, -0.3, 0.0, 0.0]), times, DEFAULT_ARM)
    dq = np.max(np.abs(np.column_stack([result["q[1]"], result["q[2]"]]) - expected[:, :2]))
    print(f"free swing: max |dq| = {dq:.3e} rad over 10 s")
    assert times[-1] == pytest.approx(10.0)
    assert dq < 1e-9, f"max |dq| = {dq:.3e} rad"


def test_closed_loop_at_1ms_matches_dop853_over_20s(arm):
    """A sampled PD loop with a Cartesian force and a disturbance: inputs held per step, the
    FMU and a step-by-step DOP853 solution each run their own loop; their angles must agree."""
    h, steps = 1e-3, 20_000
    params = dict(DEFAULT_ARM, m1=1.01, m2=1.01)
    slave = arm()
    slave.start(m1=1.01, m2=1.01, q0_1=0.2, q0_2=0.1)
    vr = slave.vr
    ins = [vr[n] for n in ("tau[1]", "tau[2]", "F[1]", "F[2]", "d[1]", "d[2]")]
    outs = [vr[n] for n in ("q[1]", "q[2]", "qd[1]", "qd[2]")]
    y_fmu = np.array(slave.fmu.getReal(outs))
    y_ref = y_fmu.copy()

    def inputs(t, y):
        target = np.array([0.6 * math.sin(0.8 * t), 0.4 * math.cos(0.5 * t)])
        tau = 30.0 * (target - y[:2]) - 6.0 * y[2:]
        force = np.array([2.0 * math.sin(0.7 * t), 3.0 * math.cos(0.3 * t)])
        return tau, force, np.array([0.1, -0.05])

    worst = 0.0
    for k in range(steps):
        t = k * h
        tau, force, d = inputs(t, y_fmu)
        slave.fmu.setReal(ins, [*tau, *force, *d])
        slave.fmu.doStep(t, h)
        y_fmu = np.array(slave.fmu.getReal(outs))
        tau, force, d = inputs(t, y_ref)
        y_ref = reference.step(y_ref, h, params, tau, force, d)
        worst = max(worst, np.max(np.abs(y_fmu[:2] - y_ref[:2])))
    print(f"closed loop: max |dq| = {worst:.3e} rad over 20 s")
    assert worst < 1e-9, f"max |dq| = {worst:.3e} rad over 20 s"


def test_tau_ext_is_j_transpose_f_at_the_start_of_the_step(arm):
    slave = arm()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.set(q0_1=0.4, q0_2=0.7)
    slave.fmu.enterInitializationMode()
    slave.set(F_1=3.0, F_2=-2.0)
    force = np.array([3.0, -2.0])
    # In Initialization Mode it follows the inputs set there.
    assert np.allclose(slave.get("tau_ext[1]", "tau_ext[2]"), jacobian([0.4, 0.7]).T @ force, atol=1e-15)
    slave.fmu.exitInitializationMode()
    for k in range(50):
        q_start = slave.get("q[1]", "q[2]")
        slave.fmu.doStep(k * 0.01, 0.01)
        tau_ext = slave.get("tau_ext[1]", "tau_ext[2]")
        assert np.allclose(tau_ext, jacobian(q_start).T @ force, rtol=0, atol=1e-14)
    assert slave.get("q[1]") != [0.4]


def run_steps(slave, n, t0, h=1e-3):
    rows = []
    for k in range(n):
        slave.set(tau_1=math.sin(t0 + k * h), F_2=1.0)
        slave.fmu.doStep(t0 + k * h, h)
        rows.append(slave.get("q[1]", "q[2]", "qd[1]", "qd[2]", "tau_ext[1]"))
    return rows


def test_fmu_state_get_set_and_serialize_continue_bit_for_bit(arm, arm_unpacked):
    slave = arm()
    slave.start(q0_1=0.5, noise=1e-4, seed=3)
    run_steps(slave, 50, 0.0)
    state = slave.fmu.getFMUstate()
    serialized = slave.fmu.serializeFMUstate(state)
    original = run_steps(slave, 100, 0.05)

    slave.fmu.setFMUstate(state)
    assert run_steps(slave, 100, 0.05) == original
    slave.fmu.freeFMUstate(state)

    other = arm(name="restored")
    other.fmu.setupExperiment(startTime=0.0)
    other.fmu.enterInitializationMode()
    other.fmu.exitInitializationMode()
    restored = other.fmu.deSerializeFMUstate(serialized)
    other.fmu.setFMUstate(restored)
    assert run_steps(other, 100, 0.05) == original
    other.fmu.freeFMUstate(restored)


def test_reset_returns_to_the_start_values(arm):
    slave = arm()
    slave.start(q0_1=0.3)
    first = run_steps(slave, 20, 0.0)
    slave.fmu.reset()
    slave.start(q0_1=0.3)
    assert run_steps(slave, 20, 0.0) == first


def test_instances_on_threads_stay_independent(arm):
    def trajectory(slave, q0):
        slave.start(q0_1=q0)
        return run_steps(slave, 2000, 0.0)

    alone = [trajectory(arm(name=f"alone{i}"), 0.1 * i) for i in range(4)]
    results = [None] * 4
    slaves = [arm(name=f"thread{i}") for i in range(4)]

    def worker(i):
        results[i] = trajectory(slaves[i], 0.1 * i)

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == alone


def test_bad_input_fails_cleanly_and_the_process_lives_on(arm):
    slave = arm()
    # Wrong call order: stepping before initialization.
    expect_failure(slave, lambda: slave.fmu.doStep(0.0, 1e-3), "fmi2DoStep", "not allowed", "instantiated")
    slave.fmu.setupExperiment(startTime=0.0)
    # An impossible parameter: named, with its value, at fmi2ExitInitializationMode.
    slave.set(m1=0.0)
    slave.fmu.enterInitializationMode()
    expect_failure(slave, slave.fmu.exitInitializationMode, "m1 = 0", "must be > 0")
    slave.set(m1=1.0)
    slave.fmu.exitInitializationMode()
    # NaN and infinite inputs are refused and change nothing.
    before = slave.get("q[1]", "q[2]", "tau_ext[1]")
    expect_failure(slave, lambda: slave.set(F_1=math.nan), "F[1]", "finite")
    expect_failure(slave, lambda: slave.set(tau_2=math.inf), "tau[2]", "finite")
    # A parameter cannot change once stepping.
    expect_failure(slave, lambda: slave.set(m2=2.0), "m2", "cannot be set")
    # Unknown value references and wrong types.
    expect_failure(slave, lambda: slave.fmu.getReal([999]), "value reference 999")
    expect_failure(slave, lambda: slave.fmu.getInteger([slave.vr["m1"]]), "m1", "Real")
    # A step that does not start where the last one ended, or has no length.
    expect_failure(slave, lambda: slave.fmu.doStep(5.0, 1e-3), "currentCommunicationPoint = 5", "t = 0")
    expect_failure(slave, lambda: slave.fmu.doStep(0.0, 0.0), "communicationStepSize")
    expect_failure(slave, lambda: slave.fmu.doStep(0.0, -1e-3), "communicationStepSize")
    # The instance is unharmed: it steps on from where it was.
    assert slave.get("q[1]", "q[2]", "tau_ext[1]") == before
    slave.fmu.doStep(0.0, 1e-3)
    assert all(math.isfinite(v) for v in slave.get("q[1]", "q[2]"))


def test_stop_time_is_enforced(arm):
    slave = arm()
    slave.fmu.setupExperiment(startTime=0.0, stopTime=0.01)
    slave.fmu.enterInitializationMode()
    slave.fmu.exitInitializationMode()
    slave.fmu.doStep(0.0, 0.01)
    expect_failure(slave, lambda: slave.fmu.doStep(0.01, 0.01), "stop time")


def test_wrong_guid_gives_no_instance_and_a_logged_reason(arm_unpacked):
    slave = Slave.__new__(Slave)
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.__init__(arm_unpacked, guid="{bad}")
    assert any("GUID mismatch" in m and "{bad}" in m for m in slave.errors()), slave.logs


def test_debug_logging_switches_the_call_trace(arm):
    slave = arm()
    slave.start()
    slave.fmu.doStep(0.0, 1e-3)
    assert not [m for (_, c, m) in slave.logs if c == "logCalls"]
    slave.fmu.setDebugLogging(True, ["logCalls"])
    slave.fmu.doStep(1e-3, 1e-3)
    assert any(c == "logCalls" and "fmi2DoStep" in m for (_, c, m) in slave.logs), slave.logs
    expect_failure(slave, lambda: slave.fmu.setDebugLogging(True, ["logEverything"]), "unknown log category `logEverything`")
