"""Independent reference dynamics of INTERFACE.md's two-link arm, integrated with scipy."""

import numpy as np
from scipy.integrate import solve_ivp

RTOL, ATOL = 1e-12, 1e-14


def arm_matrices(q, qd, m1, m2, l1, l2, g):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    M = np.array([
        [(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m2 * l2**2 + m2 * l1 * l2 * c2],
        [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2],
    ])
    h = m2 * l1 * l2 * s2
    Cqd = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    G = np.array([(m1 + m2) * g * l1 * s1 + m2 * g * l2 * s12, m2 * g * l2 * s12])
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    return M, Cqd, G, J


def jacobian(q, l1=1.0, l2=1.0):
    return arm_matrices(q, np.zeros(2), 1.0, 1.0, l1, l2, 0.0)[3]


def rhs(params, tau, force, d):
    def f(_t, y):
        q, qd = y[:2], y[2:]
        M, Cqd, G, J = arm_matrices(q, qd, **params)
        qdd = np.linalg.solve(M, tau + J.T @ force + d - Cqd - G)
        return np.concatenate([qd, qdd])

    return f


def step(y, h, params, tau=np.zeros(2), force=np.zeros(2), d=np.zeros(2)):
    """The state after h seconds with the inputs held (DOP853, rtol 1e-12, atol 1e-14)."""
    sol = solve_ivp(rhs(params, tau, force, d), (0.0, h), y, method="DOP853", rtol=RTOL, atol=ATOL)
    return sol.y[:, -1]


def free_swing(y0, times, params):
    sol = solve_ivp(rhs(params, np.zeros(2), np.zeros(2), np.zeros(2)), (times[0], times[-1]), y0,
                    method="DOP853", rtol=RTOL, atol=ATOL, t_eval=times)
    return sol.y.T


DEFAULT_ARM = dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81)
