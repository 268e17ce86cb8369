//! What a control researcher reads first: tracking, torques, chattering and gains of a
//! teleoperation run, computed from the CSV columns of INTERFACE.md's system.

use crate::master::Run;

/// A column of a run by name.
pub fn column(run: &Run, name: &str) -> Result<Vec<f64>, String> {
    let index = run.columns.iter().position(|c| c == name).ok_or_else(|| {
        format!("the run has no column `{name}`; is this INTERFACE.md's teleoperation system?")
    })?;
    Ok(run.rows.iter().map(|r| r[index]).collect())
}

fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        f64::NAN
    } else {
        (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
    }
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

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

/// The metrics of one run (`metrics.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The delay used for the tracking error, s.
    pub delay: f64,
    /// RMS over t > delay of `q_m(t - delay) - q_s(t)`, rad.
    pub tracking_rms: Pair,
    /// Max over t > delay of `|q_m(t - delay) - q_s(t)|`, rad.
    pub tracking_max: Pair,
    /// RMS of the controllers' `e = q - q_remote`.
    pub e_master_rms: Pair,
    pub e_slave_rms: Pair,
    /// Max |u| per joint, N.m.
    pub u_master_max: Pair,
    pub u_slave_max: Pair,
    /// Chattering: the total variation of u per second, sum |u(t_k+1) - u(t_k)| / T, N.m/s.
    pub u_master_tv: Pair,
    pub u_slave_tv: Pair,
    /// The adaptive gains at the end of the run and at their peak.
    pub k_hat_master_final: Pair,
    pub k_hat_slave_final: Pair,
    pub k_hat_master_peak: Pair,
    pub k_hat_slave_peak: Pair,
}

fn pair(f: impl Fn(usize) -> Result<f64, String>) -> Result<Pair, String> {
    Ok([f(1)?, f(2)?])
}

impl Metrics {
    /// Computes the metrics of `run`, whose communication step is `step`, for a channel delay
    /// `delay` (the forward one: the slave sees the master `delay` late).
    pub fn of(run: &Run, step: f64, delay: f64) -> Result<Metrics, String> {
        if run.rows.len() < 2 {
            return Err("the run has fewer than two rows".into());
        }
        let time = column(run, "time")?;
        let duration = time[time.len() - 1] - time[0] + step;
        let lag = delay / step;
        let tracking = |j: usize| -> Result<Vec<f64>, String> {
            let master = column(run, &format!("master_arm.q[{j}]"))?;
            let slave = column(run, &format!("slave_arm.q[{j}]"))?;
            // q_m(t - delay), linear between rows when the delay is not a whole number of steps.
            Ok((0..time.len())
                .filter(|&k| k as f64 > lag + 1e-9)
                .map(|k| {
                    let back = k as f64 - lag;
                    let (i, w) = (back.floor() as usize, back - back.floor());
                    let qm = if w < 1e-9 {
                        master[i]
                    } else {
                        master[i] + w * (master[i + 1] - master[i])
                    };
                    qm - slave[k]
                })
                .collect())
        };
        let variation = |name: String| -> Result<f64, String> {
            let u = column(run, &name)?;
            Ok(u.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / duration)
        };
        let last =
            |name: String| -> Result<f64, String> { Ok(*column(run, &name)?.last().unwrap_or(&f64::NAN)) };
        let peak = |name: String| -> Result<f64, String> {
            Ok(column(run, &name)?.iter().fold(f64::MIN, |m, &v| m.max(v)))
        };
        Ok(Metrics {
            delay,
            tracking_rms: pair(|j| Ok(rms(&tracking(j)?)))?,
            tracking_max: pair(|j| Ok(max_abs(&tracking(j)?)))?,
            e_master_rms: pair(|j| Ok(rms(&column(run, &format!("master_ctrl.e[{j}]"))?)))?,
            e_slave_rms: pair(|j| Ok(rms(&column(run, &format!("slave_ctrl.e[{j}]"))?)))?,
            u_master_max: pair(|j| Ok(max_abs(&column(run, &format!("master_ctrl.u[{j}]"))?)))?,
            u_slave_max: pair(|j| Ok(max_abs(&column(run, &format!("slave_ctrl.u[{j}]"))?)))?,
            u_master_tv: pair(|j| variation(format!("master_ctrl.u[{j}]")))?,
            u_slave_tv: pair(|j| variation(format!("slave_ctrl.u[{j}]")))?,
            k_hat_master_final: pair(|j| last(format!("master_ctrl.k_hat[{j}]")))?,
            k_hat_slave_final: pair(|j| last(format!("slave_ctrl.k_hat[{j}]")))?,
            k_hat_master_peak: pair(|j| peak(format!("master_ctrl.k_hat[{j}]")))?,
            k_hat_slave_peak: pair(|j| peak(format!("slave_ctrl.k_hat[{j}]")))?,
        })
    }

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

    /// `metrics.json`: every metric as `[joint 1, joint 2]`, with the definitions.
    pub fn to_json(&self) -> String {
        let mut out = String::from("{\n");
        out.push_str(&format!("  \"delay_s\": {:?},\n", self.delay));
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
