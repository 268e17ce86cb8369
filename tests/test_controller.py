"""AdaptiveSmc alone through FMPy: the law of eq. (15)-(34) against formulas evaluated here."""

import numpy as np
import pytest

from conftest import expect_failure
from reference import arm_matrices

GAINS = dict(C1=2.0, C2=0.001, W=2.0, Gamma=100.0, eps=0.1)
NOMINAL = dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81)


@pytest.fixture
def ctrl(slave_of):
    return lambda **kwargs: slave_of("AdaptiveSmc", **kwargs)


INPUTS = dict(q=[0.3, -0.2], qd=[0.5, 0.1], q_remote=[0.1, 0.05], qd_remote=[-0.2, 0.3], tau_ff=[0.7, -0.4])


def set_inputs(slave, inputs):
    for name, pair in inputs.items():
        slave.set(**{f"{name}_1": pair[0], f"{name}_2": pair[1]})


def law(inputs, integral, k_hat, C1, C2, W, **_):
    """eq. (15)-(18), (24)-(26), written out here from INTERFACE.md."""
    q, qd = np.array(inputs["q"]), np.array(inputs["qd"])
    e = q - np.array(inputs["q_remote"])
    ed = qd - np.array(inputs["qd_remote"])
    sigma = ed + C1 * e
    s = ed + C2 * integral
    v = -k_hat * np.sign(s) - W * s - C2 * sigma
    M, Cqd, G, _J = arm_matrices(q, qd, **NOMINAL)
    u = M @ v + Cqd + G + np.array(inputs["tau_ff"])
    return e, sigma, s, u


def outputs(slave):
    pairs = [slave.get(f"{n}[1]", f"{n}[2]") for n in ("e", "sigma", "s", "u", "k_hat")]
    return [np.array(p) for p in pairs]


def test_law_and_euler_updates_match_the_formulas(ctrl):
    slave = ctrl()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.set(k0=0.4)
    slave.fmu.enterInitializationMode()
    set_inputs(slave, INPUTS)
    integral, k_hat = np.zeros(2), np.full(2, 0.4)
    e, sigma, s, u = law(INPUTS, integral, k_hat, **GAINS)
    got = outputs(slave)  # In Initialization Mode, from the inputs set there.
    for name, want, have in zip(("e", "sigma", "s", "u"), (e, sigma, s, u), got):
        assert np.allclose(have, want, rtol=0, atol=1e-14), name
    slave.fmu.exitInitializationMode()
    h = 0.01
    for k in range(5):
        inputs = {n: [v[0] + 0.1 * k, v[1] - 0.05 * k] for n, v in INPUTS.items()}
        set_inputs(slave, inputs)
        slave.fmu.doStep(k * h, h)
        e, sigma, s, u = law(inputs, integral, k_hat, **GAINS)
        got_e, got_sigma, got_s, got_u, got_k = outputs(slave)
        # u, e, sigma, s are the sampled values at t_k, held over the step ...
        assert np.allclose(got_u, u, rtol=0, atol=1e-13)
        assert np.allclose(got_s, s, rtol=0, atol=1e-15)
        assert np.allclose(got_sigma, sigma, rtol=0, atol=1e-15)
        assert np.allclose(got_e, e, rtol=0, atol=1e-15)
        # ... k_hat is the state at t_k + h after one forward-Euler step of eq. (33).
        integral = integral + h * sigma
        k_hat = k_hat + h * GAINS["Gamma"] * (np.abs(s) - GAINS["eps"] * k_hat)
        assert np.allclose(got_k, k_hat, rtol=0, atol=1e-14)


def test_fixed_gain_mode_holds_k0(ctrl):
    slave = ctrl()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.setBoolean([slave.vr["adaptive"]], [False])
    slave.set(k0=3.0)
    slave.fmu.enterInitializationMode()
    slave.fmu.exitInitializationMode()
    set_inputs(slave, INPUTS)
    for k in range(100):
        slave.fmu.doStep(k * 1e-3, 1e-3)
        assert slave.get("k_hat[1]", "k_hat[2]") == [3.0, 3.0]
    e, sigma, s, u = law(INPUTS, 99e-3 * outputs(slave)[1], np.full(2, 3.0), **GAINS)
    assert np.allclose(outputs(slave)[3], u, atol=1e-12)


def test_sign_of_zero_is_zero(ctrl):
    slave = ctrl()
    slave.start(k0=5.0)
    set_inputs(slave, {n: [0.0, 0.0] for n in INPUTS})
    slave.fmu.doStep(0.0, 1e-3)
    assert slave.get("u[1]", "u[2]") == [0.0, 0.0]


@pytest.mark.parametrize("name,value", [("Gamma", 0.0), ("eps", -0.1), ("C1", 0.0), ("W", -2.0), ("k0", -1.0), ("m2", 0.0)])
def test_impossible_gains_are_refused_by_name(ctrl, name, value):
    slave = ctrl()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.set(**{name: value})
    slave.fmu.enterInitializationMode()
    expect_failure(slave, slave.fmu.exitInitializationMode, f"{name} = {value:g}")
