//! PNG figures of a teleoperation run, in the spirit of the paper's Fig. 2-8 (`plotters`).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::master::Run;
use crate::metrics::column;

/// One curve: a legend and its points.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Makes a TrueType font available to plotters once (it draws no text without one).
fn ensure_font() -> Result<(), String> {
    static FONT: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    FONT.get_or_init(|| {
        let candidates = [
            std::env::var("COSIM_FONT").unwrap_or_default(),
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into(),
            "/usr/share/fonts/TTF/DejaVuSans.ttf".into(),
            "/usr/share/fonts/dejavu/DejaVuSans.ttf".into(),
        ];
        let path = candidates
            .iter()
            .find(|p| !p.is_empty() && Path::new(p).is_file())
            .ok_or(
                "no font for the plots: install fonts-dejavu-core (apt) or set COSIM_FONT to a .ttf file",
            )?;
        let bytes: &'static [u8] = Box::leak(
            std::fs::read(path)
                .map_err(|e| format!("cannot read {path}: {e}"))?
                .into_boxed_slice(),
        );
        register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{path} is not a usable TrueType font"))
    })
    .clone()
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for (px, py) in series.iter().flat_map(|s| s.points.iter()) {
        x = (x.0.min(*px), x.1.max(*px));
        y = (y.0.min(*py), y.1.max(*py));
    }
    // No points, or all on one value: widen to a unit span so the axes still draw.
    let widen = |(lo, hi): (f64, f64)| {
        if lo.is_finite() && hi.is_finite() && lo < hi {
            (lo, hi)
        } else {
            let c = if lo.is_finite() { lo } else { 0.0 };
            (c - 1.0, c + 1.0)
        }
    };
    let (x, y) = (widen(x), widen(y));
    let pad = (y.1 - y.0) * 0.05;
    (x, (y.0 - pad, y.1 + pad))
}

/// A line chart with labelled axes and a legend, 1000x560 pixels.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), String> {
    ensure_font()?;
    let fail = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let ((x0, x1), (y0, y1)) = bounds(series);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(18)
        .x_label_area_size(52)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

fn over_time(run: &Run, names: &[(&str, String)]) -> Result<Vec<Series>, String> {
    let time = column(run, "time")?;
    names
        .iter()
        .map(|(column_name, legend)| {
            let values = column(run, column_name)?;
            Ok(Series {
                name: legend.clone(),
                points: time.iter().copied().zip(values).collect(),
            })
        })
        .collect()
}

/// Fig. 2-8 of the paper from one run: writes `fig2_force.png` ... `fig8_sliding_surfaces.png`
/// into `dir`; returns the file names.
pub fn paper_figures(run: &Run, step: f64, delay: f64, dir: &Path) -> Result<Vec<String>, String> {
    let joints = |prefix: &str, legend: &str| -> Vec<(String, String)> {
        (1..=2)
            .map(|j| (format!("{prefix}[{j}]"), format!("{legend} {j}")))
            .collect()
    };
    let both_sides = |variable: &str| -> Vec<(String, String)> {
        let mut columns = joints(&format!("master_ctrl.{variable}"), &format!("master {variable}"));
        columns.extend(joints(
            &format!("slave_ctrl.{variable}"),
            &format!("slave {variable}"),
        ));
        columns
    };
    let mut written = Vec::new();
    let mut draw = |file: &str, title: &str, y: &str, columns: Vec<(String, String)>| -> Result<(), String> {
        let refs: Vec<(&str, String)> = columns.iter().map(|(c, l)| (c.as_str(), l.clone())).collect();
        line_chart(&dir.join(file), title, "time (s)", y, &over_time(run, &refs)?)?;
        written.push(file.to_string());
        Ok(())
    };
    draw(
        "fig2_force.png",
        "Fig. 2  Operator force on the master's end effector",
        "force (N)",
        vec![
            ("operator.F[1]".into(), "F x (down)".into()),
            ("operator.F[2]".into(), "F y (horizontal)".into()),
        ],
    )?;
    draw(
        "fig4_torques.png",
        "Fig. 4  Input torques",
        "torque (N.m)",
        both_sides("u"),
    )?;
    draw(
        "fig5_human_torque.png",
        "Fig. 5  Human torque on the master, J(q)^T F",
        "torque (N.m)",
        joints("master_arm.tau_ext", "tau_h"),
    )?;
    draw(
        "fig7_adaptive_gains.png",
        "Fig. 7  Adaptive gains",
        "k_hat (1)",
        both_sides("k_hat"),
    )?;
    draw(
        "fig8_sliding_surfaces.png",
        "Fig. 8  Sliding surfaces",
        "s (rad/s)",
        both_sides("s"),
    )?;

    // Fig. 3: the end-effector paths in the plane (y horizontal, x downwards).
    let path_of = |arm: &str| -> Result<Series, String> {
        let x = column(run, &format!("{arm}.x[1]"))?;
        let y = column(run, &format!("{arm}.x[2]"))?;
        Ok(Series {
            name: arm.replace('_', " "),
            points: y.into_iter().zip(x.into_iter().map(|v| -v)).collect(),
        })
    };
    line_chart(
        &dir.join("fig3_end_effector.png"),
        "Fig. 3  End-effector paths",
        "y (m, horizontal)",
        "-x (m, up)",
        &[path_of("master_arm")?, path_of("slave_arm")?],
    )?;
    written.push("fig3_end_effector.png".into());

    // Fig. 6: q_m(t - delay) - q_s(t).
    let time = column(run, "time")?;
    let lag = (delay / step).round() as usize;
    let mut errors = Vec::new();
    for j in 1..=2 {
        let qm = column(run, &format!("master_arm.q[{j}]"))?;
        let qs = column(run, &format!("slave_arm.q[{j}]"))?;
        let points = (lag..time.len())
            .map(|k| (time[k], qm[k - lag] - qs[k]))
            .collect();
        errors.push(Series {
            name: format!("joint {j}"),
            points,
        });
    }
    line_chart(
        &dir.join("fig6_tracking_error.png"),
        &format!("Fig. 6  Tracking error q_m(t - {delay} s) - q_s(t)"),
        "time (s)",
        "error (rad)",
        &errors,
    )?;
    written.push("fig6_tracking_error.png".into());
    written.sort();
    Ok(written)
}
