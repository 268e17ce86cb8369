//! The physical limit of the benchmark: the paper's whole sampled-data loop (two arms, two
//! controllers, both delays, the operator) written as one plain loop of `f64` arithmetic from
//! the paper's equations and docs/INTERFACE.md, calling no model crate and no FMI: the same
//! RK4 at 1 ms, the same noise stream, the same delay lines, the same order within a step.
#![forbid(unsafe_code)]

use std::collections::VecDeque;
use std::f64::consts::PI;

use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const G: f64 = 9.81;
const TRUE_MASS: f64 = 1.01;
const NOMINAL_MASS: f64 = 1.0;
const NOISE: f64 = 1e-4;
const DELAY: f64 = 2.5;
const C1: f64 = 2.0;
const C2: f64 = 0.001;
const W: f64 = 2.0;
const GAMMA: f64 = 100.0;
const EPS: f64 = 0.1;

/// `[M11, M12, M22]`, `C qd`, `G` and `J` of a planar two-link arm with unit links, eq. (2)-(3).
#[inline(always)]
fn matrices(m: f64, q: [f64; 2], qd: [f64; 2]) -> ([f64; 3], [f64; 2], [f64; 2]) {
    let (s2, c2) = q[1].sin_cos();
    let s1 = q[0].sin();
    let s12 = (q[0] + q[1]).sin();
    let mass = [2.0 * m + m + 2.0 * m * c2, m + m * c2, m];
    let h = m * s2;
    let coriolis = [-h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]), h * qd[0] * qd[0]];
    let gravity = [2.0 * m * G * s1 + m * G * s12, m * G * s12];
    (mass, coriolis, gravity)
}

/// `J(q)^T F`.
#[inline(always)]
fn jacobian_transpose_times(q: [f64; 2], f: [f64; 2]) -> [f64; 2] {
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let (j11, j12, j21, j22) = (-s1 - s12, -s12, c1 + c12, c12);
    [j11 * f[0] + j21 * f[1], j12 * f[0] + j22 * f[1]]
}

#[inline(always)]
fn acceleration(q: [f64; 2], qd: [f64; 2], torque: [f64; 2]) -> [f64; 2] {
    let ([m11, m12, m22], c, g) = matrices(TRUE_MASS, q, qd);
    let b = [torque[0] - c[0] - g[0], torque[1] - c[1] - g[1]];
    let det = m11 * m22 - m12 * m12;
    [(m22 * b[0] - m12 * b[1]) / det, (m11 * b[1] - m12 * b[0]) / det]
}

/// One arm: its state and its measurement noise.
struct Arm {
    q: [f64; 2],
    qd: [f64; 2],
    noise: [f64; 2],
    rng: Xoshiro256PlusPlus,
}

impl Arm {
    fn new(seed: u64) -> Arm {
        let mut arm = Arm {
            q: [0.0; 2],
            qd: [0.0; 2],
            noise: [0.0; 2],
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        };
        arm.draw_noise();
        arm
    }

    fn draw_noise(&mut self) {
        let mut uniform = || (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let (a, b) = (uniform(), uniform());
        self.noise = [NOISE * (2.0 * a - 1.0), NOISE * (2.0 * b - 1.0)];
    }

    fn measured(&self) -> [f64; 2] {
        [self.q[0] + self.noise[0], self.q[1] + self.noise[1]]
    }

    /// Classic RK4 over one 1 ms step with `torque` and `force` held; returns `J^T F` at the start.
    fn step(&mut self, torque: [f64; 2], force: [f64; 2], h: f64) -> [f64; 2] {
        let total = |q: [f64; 2]| {
            let th = jacobian_transpose_times(q, force);
            [torque[0] + th[0], torque[1] + th[1]]
        };
        let tau_h = jacobian_transpose_times(self.q, force);
        let (q, v) = (self.q, self.qd);
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + b[0] * s, a[1] + b[1] * s];
        let a1 = acceleration(q, v, total(q));
        let (q2, v2) = (add(q, v, h / 2.0), add(v, a1, h / 2.0));
        let a2 = acceleration(q2, v2, total(q2));
        let (q3, v3) = (add(q, v2, h / 2.0), add(v, a2, h / 2.0));
        let a3 = acceleration(q3, v3, total(q3));
        let (q4, v4) = (add(q, v3, h), add(v, a3, h));
        let a4 = acceleration(q4, v4, total(q4));
        for j in 0..2 {
            self.q[j] = q[j] + (v[j] + v2[j] * 2.0 + v3[j] * 2.0 + v4[j]) * (h / 6.0);
            self.qd[j] = v[j] + (a1[j] + a2[j] * 2.0 + a3[j] * 2.0 + a4[j]) * (h / 6.0);
        }
        self.draw_noise();
        tau_h
    }
}

/// One adaptive sliding-mode controller, eq. (15)-(18), (24)-(26), (33), sampled.
#[derive(Default)]
struct Controller {
    integral: [f64; 2],
    k_hat: [f64; 2],
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Controller {
    fn sample(&mut self, q: [f64; 2], qd: [f64; 2], remote: [f64; 4], tau_ff: [f64; 2], h: f64) -> [f64; 2] {
        let mut v = [0.0; 2];
        let mut sigma = [0.0; 2];
        let mut s = [0.0; 2];
        for j in 0..2 {
            let e = q[j] - remote[j];
            let ed = qd[j] - remote[j + 2];
            sigma[j] = ed + e * C1;
            s[j] = ed + self.integral[j] * C2;
            v[j] = -self.k_hat[j] * sign(s[j]) - s[j] * W - sigma[j] * C2;
        }
        let ([m11, m12, m22], c, g) = matrices(NOMINAL_MASS, q, qd);
        let u = [
            m11 * v[0] + m12 * v[1] + c[0] + g[0] + tau_ff[0],
            m12 * v[0] + m22 * v[1] + c[1] + g[1] + tau_ff[1],
        ];
        for j in 0..2 {
            self.integral[j] += sigma[j] * h;
            self.k_hat[j] += (s[j].abs() - self.k_hat[j] * EPS) * (GAMMA * h);
        }
        u
    }
}

/// A delay line of whole steps: `y(t_k + h) = u(t_k + h - delay)`, the first sample before that.
struct Line {
    samples: VecDeque<[f64; 6]>,
    lag: usize,
    y: [f64; 6],
}

impl Line {
    fn new(lag: usize) -> Line {
        Line {
            samples: VecDeque::with_capacity(lag + 1),
            lag,
            y: [0.0; 6],
        }
    }

    fn step(&mut self, u: [f64; 6]) {
        self.samples.push_back(u);
        if self.samples.len() > self.lag {
            self.y = self.samples.pop_front().unwrap_or(u);
        } else {
            self.y = self.samples[0];
        }
    }
}

/// The operator's pulses (profile 1, 5 N): `y` at 1 s and back at 11 s, `x` at 6 s and 16 s.
fn pulses(t: f64) -> [f64; 2] {
    let rc = |t0: f64| {
        if (t0..=t0 + 2.0).contains(&t) {
            (1.0 - (2.0 * PI * (t - t0) / 2.0).cos()) / 2.0
        } else {
            0.0
        }
    };
    [5.0 * (rc(6.0) - rc(16.0)), 5.0 * (rc(1.0) - rc(11.0))]
}

/// The paper's case, `steps` of `h`, stepped in our master's order; returns the slave's `q`
/// output (noise included) and `qd` at the end.
pub fn run(steps: usize, h: f64) -> ([f64; 2], [f64; 2]) {
    let (mut master, mut slave) = (Arm::new(1), Arm::new(2));
    let (mut master_ctrl, mut slave_ctrl) = (Controller::default(), Controller::default());
    let lag = (DELAY / h).round() as usize - 1;
    let (mut fwd, mut bwd) = (Line::new(lag), Line::new(lag));
    // Initialization as the master does it: the delays start at the arms' initial outputs.
    fwd.y = {
        let q = master.measured();
        [q[0], q[1], 0.0, 0.0, 0.0, 0.0]
    };
    bwd.y = {
        let q = slave.measured();
        [q[0], q[1], 0.0, 0.0, 0.0, 0.0]
    };
    let mut force = pulses(0.0);
    for k in 0..steps {
        let t = k as f64 * h;
        let (qm, qdm) = (master.measured(), master.qd);
        let (qs, qds) = (slave.measured(), slave.qd);
        let (y_fwd, y_bwd) = (fwd.y, bwd.y);
        let um = master_ctrl.sample(qm, qdm, [y_bwd[0], y_bwd[1], y_bwd[2], y_bwd[3]], [0.0; 2], h);
        let tau_h = master.step(um, force, h);
        fwd.step([qm[0], qm[1], qdm[0], qdm[1], tau_h[0], tau_h[1]]);
        let us = slave_ctrl.sample(
            qs,
            qds,
            [y_fwd[0], y_fwd[1], y_fwd[2], y_fwd[3]],
            [y_fwd[4], y_fwd[5]],
            h,
        );
        slave.step(us, [0.0; 2], h);
        bwd.step([qs[0], qs[1], qds[0], qds[1], 0.0, 0.0]);
        force = pulses(t + h);
    }
    (slave.measured(), slave.qd)
}
