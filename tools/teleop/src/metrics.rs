//! What a control researcher reads first: tracking, torques, chattering and gains of a
//! teleoperation run, computed from the rows as they stream past (memory bounded by the delay).

use std::collections::VecDeque;

use cosim::error::{Error, Result};
use cosim::plan::{Column, Kind};
use cosim::sink::{Row, Sink};

/// Per joint, per arm or per controller: one number for each of the two joints.
pub type Pair = [f64; 2];

/// The metric names, as `metrics.json` and `sweep.csv` spell them.
pub const NAMES: [&str; 12] = [
    "tracking_rms_rad",
    "tracking_max_rad",
    "e_master_rms_rad",
    "e_slave_rms_rad",
    "u_master_max_Nm",
    "u_slave_max_Nm",
    "u_master_total_variation_Nm_per_s",
    "u_slave_total_variation_Nm_per_s",
    "k_hat_master_final",
    "k_hat_slave_final",
    "k_hat_master_peak",
    "k_hat_slave_peak",
];

/// What metric `name` (one of [`NAMES`]) measures, in words with its unit.
pub fn describe(name: &str) -> String {
    let side = if name.contains("master") {
        "master"
    } else {
        "slave"
    };
    match name {
        "tracking_rms_rad" => "RMS tracking error q_m(t - T) - q_s(t) (rad)".into(),
        "tracking_max_rad" => "largest tracking error |q_m(t - T) - q_s(t)| (rad)".into(),
        n if n.starts_with("e_") => format!("RMS of the {side} controller's e (rad)"),
        n if n.ends_with("_max_Nm") => format!("largest {side} torque |u| (N.m)"),
        n if n.contains("total_variation") => format!("{side} torque variation, chattering (N.m/s)"),
        n if n.ends_with("_final") => format!("{side} adaptive gain k_hat at the end"),
        n if n.ends_with("_peak") => format!("{side} adaptive gain k_hat, largest"),
        other => other.to_string(),
    }
}

/// The metrics of one run (`metrics.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The delay used for the tracking error, s.
    pub delay: f64,
    /// RMS over t > delay of `q_m(t - delay) - q_s(t)`, rad.
    pub tracking_rms: Pair,
    /// Max over t > delay of `|q_m(t - delay) - q_s(t)|`, rad.
    pub tracking_max: Pair,
    /// RMS of the master controller's `e = q - q_remote`.
    pub e_master_rms: Pair,
    /// RMS of the slave controller's `e`.
    pub e_slave_rms: Pair,
    /// Max |u| of the master controller per joint, N.m.
    pub u_master_max: Pair,
    /// Max |u| of the slave controller per joint, N.m.
    pub u_slave_max: Pair,
    /// Chattering of the master's u: sum |u(t_k+1) - u(t_k)| / run length, N.m/s.
    pub u_master_tv: Pair,
    /// Chattering of the slave's u.
    pub u_slave_tv: Pair,
    /// The master's adaptive gains at the end of the run.
    pub k_hat_master_final: Pair,
    /// The slave's adaptive gains at the end of the run.
    pub k_hat_slave_final: Pair,
    /// The master's adaptive gains at their peak.
    pub k_hat_master_peak: Pair,
    /// The slave's adaptive gains at their peak.
    pub k_hat_slave_peak: Pair,
}

/// The slots of the columns the metrics read: [joint] per name.
struct Slots {
    master_q: [usize; 2],
    slave_q: [usize; 2],
    e: [[usize; 2]; 2],
    u: [[usize; 2]; 2],
    k_hat: [[usize; 2]; 2],
}

/// The slot of the Real column `name`, or an error saying the system is not the expected one.
pub fn real_slot(columns: &[Column], name: &str) -> Result<usize> {
    columns
        .iter()
        .find(|c| c.name == name && c.kind == Kind::Real)
        .map(|c| c.slot)
        .ok_or_else(|| {
            Error::Invalid(format!(
                "the run has no Real column `{name}`; is this docs/INTERFACE.md's teleoperation system?"
            ))
        })
}

fn joints(columns: &[Column], prefix: &str) -> Result<[usize; 2]> {
    Ok([
        real_slot(columns, &format!("{prefix}[1]"))?,
        real_slot(columns, &format!("{prefix}[2]"))?,
    ])
}

/// Accumulates the metrics of a run row by row.
pub struct MetricsSink {
    delay: f64,
    lag: f64,
    slots: Option<Slots>,
    rows: u64,
    times: (f64, f64),
    /// `q_m` of the last rows, enough to interpolate `q_m(t - delay)`.
    history: VecDeque<Pair>,
    tracking: (Pair, Pair, u64),
    e_squares: [Pair; 2],
    u_max: [Pair; 2],
    u_variation: [Pair; 2],
    u_previous: Option<[Pair; 2]>,
    k_final: [Pair; 2],
    k_peak: [Pair; 2],
}

impl MetricsSink {
    /// The times of the first and last rows seen, s.
    pub fn span(&self) -> (f64, f64) {
        self.times
    }

    /// Metrics of a run stepping by `step` with the forward channel's `delay`.
    pub fn new(step: f64, delay: f64) -> MetricsSink {
        let lag = delay / step;
        MetricsSink {
            delay,
            lag,
            slots: None,
            rows: 0,
            times: (0.0, 0.0),
            history: VecDeque::with_capacity(lag.max(0.0) as usize + 3),
            tracking: ([0.0; 2], [0.0; 2], 0),
            e_squares: [[0.0; 2]; 2],
            u_max: [[0.0; 2]; 2],
            u_variation: [[0.0; 2]; 2],
            u_previous: None,
            k_final: [[f64::NAN; 2]; 2],
            k_peak: [[f64::MIN; 2]; 2],
        }
    }

    /// The metrics of the rows seen, or why they are not defined.
    pub fn metrics(&self) -> Result<Metrics> {
        if self.rows < 2 {
            return Err(Error::Invalid("the run has fewer than two rows".into()));
        }
        let duration = self.times.1 - self.times.0;
        let (squares, max, n) = self.tracking;
        if n == 0 {
            return Err(Error::Invalid(format!(
                "the run ({duration} s) is not longer than the delay ({} s), so the tracking error q_m(t - delay) - q_s(t) is not defined; run for longer than the delay",
                self.delay
            )));
        }
        let rms = |sum: Pair, count: u64| sum.map(|s| (s / count as f64).sqrt());
        let per_second = |tv: Pair| tv.map(|v| v / duration);
        Ok(Metrics {
            delay: self.delay,
            tracking_rms: rms(squares, n),
            tracking_max: max,
            e_master_rms: rms(self.e_squares[0], self.rows),
            e_slave_rms: rms(self.e_squares[1], self.rows),
            u_master_max: self.u_max[0],
            u_slave_max: self.u_max[1],
            u_master_tv: per_second(self.u_variation[0]),
            u_slave_tv: per_second(self.u_variation[1]),
            k_hat_master_final: self.k_final[0],
            k_hat_slave_final: self.k_final[1],
            k_hat_master_peak: self.k_peak[0],
            k_hat_slave_peak: self.k_peak[1],
        })
    }
}

impl Sink for MetricsSink {
    fn start(&mut self, columns: &[Column]) -> Result<()> {
        let sides = |name: &str| -> Result<[[usize; 2]; 2]> {
            Ok([
                joints(columns, &format!("master_ctrl.{name}"))?,
                joints(columns, &format!("slave_ctrl.{name}"))?,
            ])
        };
        self.slots = Some(Slots {
            master_q: joints(columns, "master_arm.q")?,
            slave_q: joints(columns, "slave_arm.q")?,
            e: sides("e")?,
            u: sides("u")?,
            k_hat: sides("k_hat")?,
        });
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        let Some(slots) = &self.slots else {
            return Ok(());
        };
        let value = |slot: usize| row.real[slot];
        let k = self.rows;
        if k == 0 {
            self.times.0 = row.time();
        }
        self.times.1 = row.time();
        // q_m(t - delay), linear between rows when the delay is not a whole number of steps.
        self.history.push_back(slots.master_q.map(value));
        let keep = self.lag.max(0.0).floor() as usize + 2;
        while self.history.len() > keep {
            self.history.pop_front();
        }
        if k as f64 > self.lag + 1e-9 {
            let back = k as f64 - self.lag;
            let (i, w) = (back.floor() as u64, back - back.floor());
            let oldest = k + 1 - self.history.len() as u64;
            let at = |n: u64| self.history[(n - oldest) as usize];
            for j in 0..2 {
                let qm = if w < 1e-9 {
                    at(i)[j]
                } else {
                    at(i)[j] + w * (at(i + 1)[j] - at(i)[j])
                };
                let error = qm - value(slots.slave_q[j]);
                self.tracking.0[j] += error * error;
                self.tracking.1[j] = self.tracking.1[j].max(error.abs());
            }
            self.tracking.2 += 1;
        }
        let u = slots.u.map(|side| side.map(value));
        for side in 0..2 {
            for j in 0..2 {
                let e = value(slots.e[side][j]);
                self.e_squares[side][j] += e * e;
                self.u_max[side][j] = self.u_max[side][j].max(u[side][j].abs());
                if let Some(previous) = self.u_previous {
                    self.u_variation[side][j] += (u[side][j] - previous[side][j]).abs();
                }
                let k_hat = value(slots.k_hat[side][j]);
                self.k_final[side][j] = k_hat;
                self.k_peak[side][j] = self.k_peak[side][j].max(k_hat);
            }
        }
        self.u_previous = Some(u);
        self.rows += 1;
        Ok(())
    }
}

impl Metrics {
    /// (name, joint 1, joint 2) for every metric, in the order of `NAMES`.
    pub fn rows(&self) -> Vec<(&'static str, Pair)> {
        let values = [
            self.tracking_rms,
            self.tracking_max,
            self.e_master_rms,
            self.e_slave_rms,
            self.u_master_max,
            self.u_slave_max,
            self.u_master_tv,
            self.u_slave_tv,
            self.k_hat_master_final,
            self.k_hat_slave_final,
            self.k_hat_master_peak,
            self.k_hat_slave_peak,
        ];
        NAMES.into_iter().zip(values).collect()
    }

    /// `metrics.json`: every metric as `[joint 1, joint 2]`, with the definitions;
    /// `stopped_at` marks the metrics of an interrupted run as partial.
    pub fn to_json(&self, stopped_at: Option<f64>) -> String {
        let mut out = String::from("{\n");
        out.push_str(&format!("  \"complete\": {},\n", stopped_at.is_none()));
        if let Some(t) = stopped_at {
            out.push_str(&format!("  \"stopped_at_s\": {},\n", json_number(t)));
        }
        out.push_str(&format!("  \"delay_s\": {},\n", json_number(self.delay)));
        out.push_str("  \"definitions\": {\n");
        out.push_str("    \"tracking\": \"q_m(t - delay) - q_s(t) over t > delay, per joint\",\n");
        out.push_str("    \"e\": \"the controller's e = q - q_remote, over the whole run\",\n");
        out.push_str(
            "    \"total_variation\": \"chattering measure: sum |u(t_k+1) - u(t_k)| / run length\"\n  },\n",
        );
        let rows = self.rows();
        for (i, (name, [a, b])) in rows.iter().enumerate() {
            let comma = if i + 1 < rows.len() { "," } else { "" };
            out.push_str(&format!(
                "  \"{name}\": [{}, {}]{comma}\n",
                json_number(*a),
                json_number(*b)
            ));
        }
        out.push_str("}\n");
        out
    }
}

fn json_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        "null".into()
    }
}
