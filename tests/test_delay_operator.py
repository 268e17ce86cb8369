"""TransportDelay and OperatorForce alone through FMPy, against formulas evaluated here."""

import math

import numpy as np
import pytest

from conftest import expect_failure


@pytest.fixture
def delay(slave_of):
    return lambda **kwargs: slave_of("TransportDelay", **kwargs)


def signal(t):
    return np.array([math.sin(3 * t) + 0.5 * t + k for k in range(6)])


def run_channel(slave, steps):
    """Feeds signal(t) through the channel; returns the times, the inputs sent and the outputs."""
    u_vr = [slave.vr[f"u[{k}]"] for k in range(1, 7)]
    y_vr = [slave.vr[f"y[{k}]"] for k in range(1, 7)]
    t, times, sent, received = 0.0, [0.0], [], []
    for h in steps:
        u = signal(t)
        slave.fmu.setReal(u_vr, list(u))
        slave.fmu.doStep(t, h)
        t += h
        times.append(t)
        sent.append(u)
        received.append(slave.fmu.getReal(y_vr))
    return np.array(times), np.array(sent), np.array(received)


def test_returns_exactly_the_sample_from_delay_ago(delay):
    slave = delay()
    slave.start(delay=0.05)
    _, sent, received = run_channel(slave, [1e-3] * 300)
    for k in range(300):
        # After step k the time is (k + 1) h; 50 steps before that the channel sampled step k - 49.
        expected = sent[max(k - 49, 0)]
        assert list(received[k]) == list(expected), f"step {k}"


def test_interpolates_between_samples_also_with_variable_steps(delay):
    slave = delay()
    slave.start(delay=0.0505)
    steps = [1e-3 if k % 4 else 2.5e-3 for k in range(300)]
    times, sent, received = run_channel(slave, steps)
    for k in range(300):
        target = times[k + 1] - 0.0505
        for channel in range(6):
            expected = np.interp(target, times[:-1], sent[:, channel])  # holds sent[0] before t = 0
            assert received[k, channel] == pytest.approx(expected, abs=1e-12)


def test_a_delay_shorter_than_the_step_acts_as_one_step(delay):
    slave = delay()
    slave.start(delay=1e-4)
    _, sent, received = run_channel(slave, [1e-3] * 20)
    assert np.array_equal(received, sent)


def test_serialized_state_does_not_grow_with_the_run(delay):
    slave = delay()
    slave.start(delay=2.5)
    u_vr = [slave.vr[f"u[{k}]"] for k in range(1, 7)]
    sizes = {}
    for k in range(120_000):
        slave.fmu.setReal(u_vr, [k * 1e-3] * 6)
        slave.fmu.doStep(k * 1e-3, 1e-3)
        if k + 1 in (10_000, 120_000):
            state = slave.fmu.getFMUstate()
            sizes[k + 1] = len(slave.fmu.serializeFMUstate(state))
            slave.fmu.freeFMUstate(state)
    assert sizes[10_000] == sizes[120_000]
    assert sizes[10_000] < 2600 * 7 * 8 + 200  # delay / step samples of 7 numbers, and a header
    assert slave.get("y[1]")[0] == pytest.approx(120.0 - 2.5, abs=1e-9)


def test_a_negative_delay_is_refused(delay):
    slave = delay()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.set(delay=-1.0)
    slave.fmu.enterInitializationMode()
    expect_failure(slave, slave.fmu.exitInitializationMode, "delay = -1", ">= 0")


def rc(t, t0, period):
    return (1 - math.cos(2 * math.pi * (t - t0) / period)) / 2 if t0 <= t <= t0 + period else 0.0


def expected_force(profile, t, a=5.0, f=0.1):
    if profile == 0:
        return [0.0, 0.0]
    if profile == 1:
        return [a * (rc(t, 6, 2) - rc(t, 16, 2)), a * (rc(t, 1, 2) - rc(t, 11, 2))]
    if profile == 2:
        return [a * math.sin(2 * math.pi * f * t), a * math.cos(2 * math.pi * f * t)]
    r = 0.0 if t < 1 else (1 - math.cos(math.pi * (t - 1) / 0.2)) / 2 if t <= 1.2 else 1.0
    return [0.0, a * r]


@pytest.mark.parametrize("profile", [0, 1, 2, 3])
def test_operator_force_follows_the_profile_formulas(slave_of, profile):
    slave = slave_of("OperatorForce")
    slave.start(profile=profile, amplitude=4.0, frequency=0.3)
    assert slave.get("F[1]", "F[2]") == pytest.approx(expected_force(profile, 0.0, 4.0, 0.3), abs=1e-15)
    h = 0.01
    for k in range(2000):
        slave.fmu.doStep(k * h, h)
        t = (k + 1) * h
        assert slave.get("F[1]", "F[2]") == pytest.approx(expected_force(profile, t, 4.0, 0.3), abs=1e-12), t


def test_an_unknown_profile_is_refused(slave_of):
    slave = slave_of("OperatorForce")
    slave.fmu.setupExperiment(startTime=0.0)
    slave.set(profile=7)
    slave.fmu.enterInitializationMode()
    expect_failure(slave, slave.fmu.exitInitializationMode, "profile = 7", "pulses")
