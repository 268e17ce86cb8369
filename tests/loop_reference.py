"""The teleoperator's sampled-data loop written out from the paper and INTERFACE.md alone,
with numpy: no FMU, no master. At each t_k the controllers sample their inputs and hold u over
[t_k, t_k + h]; the arms integrate eq. (1) with the held torques (the master's J^T F along the
trajectory, F held); each delay line returns the sample from `delay` before (the start value
before that)."""

import math

import numpy as np

from reference import arm_matrices

H = 1e-3


def operator_pulses(t, a=5.0):
    def rc(t0):
        return (1 - math.cos(2 * math.pi * (t - t0) / 2.0)) / 2 if t0 <= t <= t0 + 2.0 else 0.0
    return np.array([a * (rc(6) - rc(16)), a * (rc(1) - rc(11))])


def acceleration(q, qd, torque, force, arm):
    M, Cqd, G, J = arm_matrices(q, qd, **arm)
    return np.linalg.solve(M, torque + J.T @ force - Cqd - G)


def rk4(q, qd, torque, force, arm, h, substeps=4):
    dt = h / substeps
    for _ in range(substeps):
        a1 = acceleration(q, qd, torque, force, arm)
        q2, v2 = q + dt / 2 * qd, qd + dt / 2 * a1
        a2 = acceleration(q2, v2, torque, force, arm)
        q3, v3 = q + dt / 2 * v2, qd + dt / 2 * a2
        a3 = acceleration(q3, v3, torque, force, arm)
        q4, v4 = q + dt * v3, qd + dt * a3
        a4 = acceleration(q4, v4, torque, force, arm)
        q, qd = q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4), qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, qd


class Controller:
    """eq. (15)-(18), (24)-(26), (33), sampled; forward Euler on I and k_hat."""

    def __init__(self, C1=2.0, C2=0.001, W=2.0, Gamma=100.0, eps=0.1, k0=0.0, nominal=None):
        self.C1, self.C2, self.W, self.Gamma, self.eps = C1, C2, W, Gamma, eps
        self.nominal = nominal or dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81)
        self.integral = np.zeros(2)
        self.k_hat = np.full(2, k0)

    def sample(self, q, qd, q_remote, qd_remote, tau_ff, h):
        e, ed = q - q_remote, qd - qd_remote
        sigma = ed + self.C1 * e
        s = ed + self.C2 * self.integral
        v = -self.k_hat * np.sign(s) - self.W * s - self.C2 * sigma
        M, Cqd, G, _ = arm_matrices(q, qd, **self.nominal)
        u = M @ v + Cqd + G + tau_ff
        self.integral = self.integral + h * sigma
        self.k_hat = self.k_hat + h * self.Gamma * (np.abs(s) - self.eps * self.k_hat)
        return u


def simulate(stop=20.0, delay=2.5, mass=1.01, h=H):
    """Returns times t_k and, per k, the master's and slave's q and qd at t_k."""
    arm = dict(m1=mass, m2=mass, l1=1.0, l2=1.0, g=9.81)
    lag = int(round(delay / h))
    n = int(round(stop / h))
    qm, vm, qs, vs = (np.zeros(2) for _ in range(4))
    master, slave = Controller(), Controller()
    fwd, bwd = [], []  # the samples each delay line has taken, one per t_k
    rows = []
    for k in range(n):
        t = k * h
        force = operator_pulses(t)
        tau_h = arm_matrices(qm, vm, **arm)[3].T @ force
        fwd.append(np.concatenate([qm, vm, tau_h]))
        bwd.append(np.concatenate([qs, vs]))
        y_fwd, y_bwd = fwd[max(k - lag, 0)], bwd[max(k - lag, 0)]
        rows.append(np.concatenate([[t], qm, vm, qs, vs]))
        um = master.sample(qm, vm, y_bwd[:2], y_bwd[2:], np.zeros(2), h)
        us = slave.sample(qs, vs, y_fwd[:2], y_fwd[2:4], y_fwd[4:], h)
        qm, vm = rk4(qm, vm, um, force, arm, h)
        qs, vs = rk4(qs, vs, us, np.zeros(2), arm, h)
    return np.array(rows)


def operator_step(t, a=3.0):
    """INTERFACE.md's `step` profile: y rises smoothly from 1 s to 1.2 s."""
    r = 0.0 if t < 1.0 else (1 - math.cos(math.pi * (t - 1.0) / 0.2)) / 2 if t <= 1.2 else 1.0
    return np.array([0.0, a * r])


def simulate_shared(stop=20.0, delays=(2.5, 1.0), alpha=0.7, mass=1.01, h=H):
    """Dual-master, single-slave shared control (Multilateral.ssp, INTERFACE.md): two masters,
    each with its own operator and controller and its own delay each way; the slave's controller
    tracks alpha * master 1 + (1 - alpha) * master 2 of the delayed states and human torques.
    Returns per t_k: t, then q, qd of master 1, master 2 and the slave."""
    arm = dict(m1=mass, m2=mass, l1=1.0, l2=1.0, g=9.81)
    lags = [int(round(d / h)) for d in delays]
    n = int(round(stop / h))
    masters = [[np.zeros(2), np.zeros(2)] for _ in range(2)]
    qs, vs = np.zeros(2), np.zeros(2)
    controllers = [Controller(), Controller()]
    slave = Controller()
    operators = [operator_pulses, operator_step]
    fwd, bwd = [[], []], []
    rows = []
    for k in range(n):
        t = k * h
        forces = [op(t) for op in operators]
        for i, (q, v) in enumerate(masters):
            tau_h = arm_matrices(q, v, **arm)[3].T @ forces[i]
            fwd[i].append(np.concatenate([q, v, tau_h]))
        bwd.append(np.concatenate([qs, vs]))
        rows.append(np.concatenate([[t], *masters[0], *masters[1], qs, vs]))
        received = [fwd[i][max(k - lags[i], 0)] for i in range(2)]
        blended = alpha * received[0] + (1 - alpha) * received[1]
        torques = []
        for i, (q, v) in enumerate(masters):
            y = bwd[max(k - lags[i], 0)]
            torques.append(controllers[i].sample(q, v, y[:2], y[2:], np.zeros(2), h))
        us = slave.sample(qs, vs, blended[:2], blended[2:4], blended[4:], h)
        for i in range(2):
            masters[i] = list(rk4(*masters[i], torques[i], forces[i], arm, h))
        qs, vs = rk4(qs, vs, us, np.zeros(2), arm, h)
    return np.array(rows)
