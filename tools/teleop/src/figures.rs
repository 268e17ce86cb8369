//! The paper's Fig. 2-8 from one run, recorded as the rows stream past: at most
//! [`MAX_POINTS`] points a curve, so a run of any length draws in bounded memory.

use std::collections::VecDeque;
use std::path::Path;

use crate::metrics::real_slot;
use cosim::error::{Error, Result};
use cosim::plan::Column;
use cosim::plot::{LineChart, Series, line_chart};
use cosim::sink::{Row, Sink};

/// Most points kept per curve.
pub const MAX_POINTS: u64 = 4000;

/// The columns the figures draw.
const DRAWN: [&str; 22] = [
    "operator.F[1]",
    "operator.F[2]",
    "master_ctrl.u[1]",
    "master_ctrl.u[2]",
    "slave_ctrl.u[1]",
    "slave_ctrl.u[2]",
    "master_arm.tau_ext[1]",
    "master_arm.tau_ext[2]",
    "master_ctrl.k_hat[1]",
    "master_ctrl.k_hat[2]",
    "slave_ctrl.k_hat[1]",
    "slave_ctrl.k_hat[2]",
    "master_ctrl.s[1]",
    "master_ctrl.s[2]",
    "slave_ctrl.s[1]",
    "slave_ctrl.s[2]",
    "master_arm.x[1]",
    "master_arm.x[2]",
    "slave_arm.x[1]",
    "slave_arm.x[2]",
    "master_arm.q[1]",
    "master_arm.q[2]",
];

/// Records thinned curves of a teleoperation run, and the tracking error of Fig. 6.
pub struct Figures {
    every: u64,
    lag: usize,
    delay: f64,
    slots: Vec<usize>,
    slave_q: [usize; 2],
    time: Vec<f64>,
    curves: Vec<Vec<f64>>,
    history: VecDeque<[f64; 2]>,
    tracking: [Vec<(f64, f64)>; 2],
    /// The unit each drawn column declares (from the FMU or the SSD), if it declares one.
    units: Vec<Option<String>>,
}

impl Figures {
    /// For a run of `points` rows at `step`, with the forward `delay`.
    pub fn new(points: u64, step: f64, delay: f64) -> Figures {
        Figures {
            every: points.div_ceil(MAX_POINTS).max(1),
            lag: (delay / step).round().max(0.0) as usize,
            delay,
            slots: Vec::new(),
            slave_q: [0; 2],
            time: Vec::new(),
            curves: vec![Vec::new(); DRAWN.len()],
            history: VecDeque::new(),
            tracking: [Vec::new(), Vec::new()],
            units: vec![None; DRAWN.len()],
        }
    }

    /// `what` with the unit column `name` declares: `force (N)`, or `s` when it declares none.
    fn label(&self, what: &str, name: &str) -> String {
        match DRAWN
            .iter()
            .position(|d| *d == name)
            .and_then(|i| self.units[i].as_deref())
        {
            Some(unit) => format!("{what} ({unit})"),
            None => what.to_string(),
        }
    }

    /// The recorded values of column `name` (one of [`DRAWN`]).
    fn recorded(&self, name: &str) -> Result<&[f64]> {
        DRAWN
            .iter()
            .position(|d| *d == name)
            .and_then(|i| self.curves.get(i))
            .map(Vec::as_slice)
            .ok_or_else(|| Error::Invalid(format!("the figures record no column `{name}`")))
    }

    fn curve(&self, name: &str, legend: String) -> Result<Series> {
        Ok(Series {
            name: legend,
            points: self
                .time
                .iter()
                .copied()
                .zip(self.recorded(name)?.iter().copied())
                .collect(),
            markers: false,
        })
    }

    fn joints(&self, prefix: &str, legend: &str) -> Result<Vec<Series>> {
        (1..=2)
            .map(|j| self.curve(&format!("{prefix}[{j}]"), format!("{legend} {j}")))
            .collect()
    }

    fn both_sides(&self, variable: &str) -> Result<Vec<Series>> {
        let mut series = self.joints(&format!("master_ctrl.{variable}"), &format!("master {variable}"))?;
        series.extend(self.joints(&format!("slave_ctrl.{variable}"), &format!("slave {variable}"))?);
        Ok(series)
    }

    fn path_of(&self, arm: &str) -> Result<Series> {
        let x = self.recorded(&format!("{arm}.x[1]"))?;
        let y = self.recorded(&format!("{arm}.x[2]"))?;
        Ok(Series {
            name: arm.replace('_', " "),
            points: y.iter().copied().zip(x.iter().map(|v| -v)).collect(),
            markers: false,
        })
    }

    /// Writes `fig2_force.png` ... `fig8_sliding_surfaces.png` (and an SVG of each) into
    /// `dir`; every title states `case`, and a run that stopped early (`stopped_at`) says so.
    /// Returns the PNGs' names.
    pub fn write(&self, dir: &Path, case: &str, stopped_at: Option<f64>) -> Result<Vec<String>> {
        let case = match stopped_at {
            Some(t) => format!("{case}; interrupted at t = {t} s"),
            None => case.to_string(),
        };
        let time_charts: [(&str, &str, String, Vec<Series>); 5] = [
            (
                "fig2_force.png",
                "Fig. 2  Operator force on the master's end effector",
                self.label("force", "operator.F[1]"),
                vec![
                    self.curve("operator.F[1]", "F x (down)".into())?,
                    self.curve("operator.F[2]", "F y (horizontal)".into())?,
                ],
            ),
            (
                "fig4_torques.png",
                "Fig. 4  Input torques u",
                self.label("torque", "master_ctrl.u[1]"),
                self.both_sides("u")?,
            ),
            (
                "fig5_human_torque.png",
                "Fig. 5  Human torque on the master, J(q)^T F",
                self.label("torque", "master_arm.tau_ext[1]"),
                self.joints("master_arm.tau_ext", "tau_h")?,
            ),
            (
                "fig7_adaptive_gains.png",
                "Fig. 7  Adaptive gains",
                self.label("k_hat", "master_ctrl.k_hat[1]"),
                self.both_sides("k_hat")?,
            ),
            (
                "fig8_sliding_surfaces.png",
                "Fig. 8  Sliding surfaces",
                self.label("s", "master_ctrl.s[1]"),
                self.both_sides("s")?,
            ),
        ];
        let draw = |file: &str, title: &str, x: &str, y: &str, series: &[Series], equal_axes: bool| {
            line_chart(
                &dir.join(file),
                &LineChart {
                    title,
                    x_label: x,
                    y_label: y,
                    series,
                    equal_axes,
                    subtitle: Some(&case),
                },
            )
            .map_err(Error::Invalid)
        };
        let mut written = Vec::new();
        for (file, title, y, series) in &time_charts {
            draw(file, title, "time (s)", y, series, false)?;
            written.push(file.to_string());
        }
        // The plane of the arm with x pointing down (INTERFACE.md): drawn with up as up.
        let length = self.label("", "master_arm.x[1]");
        draw(
            "fig3_end_effector.png",
            "Fig. 3  End-effector paths",
            &format!("horizontal, x[2]{length}"),
            &format!("up, -x[1]{length}"),
            &[self.path_of("master_arm")?, self.path_of("slave_arm")?],
            true,
        )?;
        written.push("fig3_end_effector.png".into());
        let errors: Vec<Series> = (0..2)
            .map(|j| Series {
                name: format!("joint {}", j + 1),
                points: self.tracking[j].clone(),
                markers: false,
            })
            .collect();
        draw(
            "fig6_tracking_error.png",
            &format!("Fig. 6  Tracking error q_m(t - {} s) - q_s(t)", self.delay),
            "time (s)",
            &self.label("error", "master_arm.q[1]"),
            &errors,
            false,
        )?;
        written.push("fig6_tracking_error.png".into());
        written.sort();
        Ok(written)
    }
}

impl Sink for Figures {
    fn start(&mut self, columns: &[Column]) -> Result<()> {
        let find = |name: &str| real_slot(columns, name);
        self.slots = DRAWN.iter().map(|n| find(n)).collect::<Result<_>>()?;
        self.units = DRAWN
            .iter()
            .map(|n| columns.iter().find(|c| c.name == *n).and_then(|c| c.unit.clone()))
            .collect();
        self.slave_q = [find("slave_arm.q[1]")?, find("slave_arm.q[2]")?];
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        let n = DRAWN.len();
        let master_q = [row.real[self.slots[n - 2]], row.real[self.slots[n - 1]]];
        self.history.push_back(master_q);
        if self.history.len() > self.lag + 1 {
            self.history.pop_front();
        }
        let drawn = row.last || row.index.is_multiple_of(self.every);
        if !drawn {
            return Ok(());
        }
        self.time.push(row.time());
        for (curve, &slot) in self.curves.iter_mut().zip(&self.slots) {
            curve.push(row.real[slot]);
        }
        if row.index as usize >= self.lag
            && let Some(back) = self.history.front()
        {
            for ((curve, &q_m), &slot) in self.tracking.iter_mut().zip(back).zip(&self.slave_q) {
                curve.push((row.time(), q_m - row.real[slot]));
            }
        }
        Ok(())
    }
}
