"""Teleoperation.ssp, unchanged, in FMPy and in libcosim: the paper's case end to end."""

import numpy as np
import pytest

from system import DELAY_STEPS, H, chattering_fraction, parameter_set, run_fmpy, run_libcosim

GAMMA, EPS = 100.0, 0.1
ARMS = [f"{arm}.{v}[{k}]" for arm in ("master_arm", "slave_arm") for v in ("q", "qd") for k in (1, 2)]
TORQUES = [f"{c}.u[{k}]" for c in ("master_ctrl", "slave_ctrl") for k in (1, 2)]
GAINS = [f"{c}.{v}[{k}]" for c in ("master_ctrl", "slave_ctrl") for v in ("k_hat", "s") for k in (1, 2)]


@pytest.fixture(scope="module")
def noiseless():
    return run_fmpy(parameter_set("paper_noiseless"), record=GAINS)


def test_the_paper_case_runs_and_stays_finite(noiseless):
    result, extra = noiseless
    assert len(result) == 20_000
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name])), name
    for values in extra.values():
        assert len(values) == 20_000 and np.all(np.isfinite(values))


def test_the_slave_velocity_follows_the_master_velocity_delayed(noiseless):
    result, _ = noiseless
    for k in (1, 2):
        master, slave = result[f"master_arm.qd[{k}]"], result[f"slave_arm.qd[{k}]"]
        delayed = np.corrcoef(slave[DELAY_STEPS:], master[:-DELAY_STEPS])[0, 1]
        simultaneous = np.corrcoef(slave, master)[0, 1]
        # It follows the master as it was 2.5 s ago, not as it is now.
        assert delayed > 0.8, f"joint {k}: r = {delayed:.3f} with the delayed master velocity"
        assert abs(simultaneous) < 0.3, f"joint {k}: r = {simultaneous:.3f} with the current master velocity"


# When each pulse acts on each side: the master feels the hand, the slave 2.5 s later.
PULSES = {"master_ctrl": [1.0, 6.0, 11.0, 16.0], "slave_ctrl": [3.5, 8.5, 13.5]}


def test_the_gain_rises_in_each_pulse_and_decays_after(noiseless):
    _, extra = noiseless
    for ctrl, starts in PULSES.items():
        k_hat = np.column_stack([extra[f"{ctrl}.k_hat[1]"], extra[f"{ctrl}.k_hat[2]"]])
        for t0 in starts:
            start, end = int(t0 / H), int((t0 + 2.0) / H)
            peak = k_hat[start:end].max()
            assert peak > 1.0 and peak > 10 * k_hat[start].max(), f"{ctrl}: no rise in the pulse at {t0} s"
            after = k_hat[end + int(1.0 / H)]
            assert np.all(after < 0.15 * peak), f"{ctrl}: k_hat {after} 1 s after the pulse at {t0} s (peak {peak:.2f})"


def test_the_gain_obeys_eq_33_with_the_leakage_time_constant(noiseless):
    """Solve k' = Gamma (|s| - eps k) exactly (exponential integrator, time constant
    1/(Gamma eps) = 0.1 s) driven by the recorded |s|: the FMU's forward-Euler k_hat must agree
    to within Euler's error, (Gamma eps h)^2 / 2 = 5e-5 relative per step."""
    _, extra = noiseless
    decay = np.exp(-GAMMA * EPS * H)
    for ctrl in PULSES:
        for k in (1, 2):
            s, k_hat = extra[f"{ctrl}.s[{k}]"], extra[f"{ctrl}.k_hat[{k}]"]
            exact = np.empty_like(k_hat)
            value = 0.0
            for n in range(len(s)):
                value = decay * value + (1 - decay) * abs(s[n]) / EPS
                exact[n] = value
            assert np.max(np.abs(exact - k_hat)) < 0.02 * k_hat.max(), ctrl
            # A wrong time constant would not fit: twice the leakage is far off.
            wrong = np.exp(-2 * GAMMA * EPS * H)
            value, worst = 0.0, 0.0
            for n in range(len(s)):
                value = wrong * value + (1 - wrong) * abs(s[n]) / (2 * EPS)
                worst = max(worst, abs(value - k_hat[n]))
            assert worst > 0.1 * k_hat.max()


def test_no_sustained_chattering_unlike_a_fixed_gain(noiseless):
    """Measure: the fraction of 0.1 s windows in which u reverses direction by more than
    0.1 N.m more than 100 times a second. Threshold: under 10 % of the run for the adaptive
    controller. The same measure on the conventional SMC (adaptive = false, K = 5) over the
    first 6 s finds it chattering most of the time, so the measure can tell them apart."""
    result, _ = noiseless
    for name in TORQUES:
        assert chattering_fraction(result[name]) < 0.10, name
    fixed = parameter_set("paper_noiseless", **{f"{c}.{v}": x for c in ("master_ctrl", "slave_ctrl")
                                                 for v, x in (("adaptive", False), ("k0", 5.0))})
    baseline, _ = run_fmpy(fixed, stop_time=6.0)
    assert max(chattering_fraction(baseline[name]) for name in TORQUES) > 0.3


def test_libcosim_agrees_with_fmpy_on_the_paper_case():
    """Both masters are Jacobi-type: each step, every FMU gets the outputs of the previous step,
    then all step. FMPy starts every connector at 0.0 while libcosim first passes the initial
    outputs; with noise these differ (q(0) = noise, u(0) = G(noise)), by 2e-3 N.m in the first
    torque. The sign(s) term amplifies that difference over 20 s, to about 6e-5 rad measured
    here; so the two runs must agree to 1e-3 rad, two orders below the 0.1 rad motions."""
    fmpy_run, _ = run_fmpy(parameter_set("paper"))
    cosim = run_libcosim(ARMS, 20_000)
    for j, name in enumerate(ARMS):
        assert np.max(np.abs(cosim[:, j] - fmpy_run[name])) < 1e-3, name
    assert np.max(np.abs(fmpy_run["master_arm.q[2]"])) > 0.1


def test_libcosim_and_fmpy_agree_to_rounding_without_noise(noiseless):
    """Without noise every initial output is 0, so both masters start alike; what remains is
    time: FMPy adds h to a float, libcosim counts integer nanoseconds, so the operator's force
    is evaluated at times that differ by rounding. Agreement to 1e-9 rad."""
    result, _ = noiseless
    cosim = run_libcosim(ARMS, 20_000, initial_values={"master_arm.noise": 0.0, "slave_arm.noise": 0.0})
    for j, name in enumerate(ARMS):
        assert np.max(np.abs(cosim[:, j] - result[name])) < 1e-9, name
