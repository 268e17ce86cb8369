//! PNG line charts (`plotters`), with a TrueType font read at run time.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// One curve: a legend and its points.
pub struct Series {
    /// The legend.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Whether each point gets a marker (sweeps: so that a single point shows).
    pub markers: bool,
}

/// A line chart: what it shows and how its axes are scaled.
pub struct LineChart<'a> {
    /// The title (it should state the case).
    pub title: &'a str,
    /// The x axis label, with its unit.
    pub x_label: &'a str,
    /// The y axis label, with its unit.
    pub y_label: &'a str,
    /// The curves.
    pub series: &'a [Series],
    /// Whether both axes are drawn at one scale (both are lengths: a path in a plane); the
    /// start and end of each curve are then marked too.
    pub equal_axes: bool,
    /// A line under the title (the case the chart shows), if any.
    pub subtitle: Option<&'a str>,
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
        let mut candidates = vec![std::env::var("COSIM_FONT").unwrap_or_default()];
        if cfg!(windows) {
            let fonts = Path::new(&std::env::var("WINDIR").unwrap_or_else(|_| r"C:\Windows".into())).join("Fonts");
            for font in ["DejaVuSans.ttf", "segoeui.ttf", "arial.ttf"] {
                candidates.push(fonts.join(font).to_string_lossy().into_owned());
            }
        } else {
            candidates.extend([
                "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into(),
                "/usr/share/fonts/TTF/DejaVuSans.ttf".into(),
                "/usr/share/fonts/dejavu/DejaVuSans.ttf".into(),
            ]);
        }
        let path = candidates
            .iter()
            .find(|p| !p.is_empty() && Path::new(p).is_file())
            .ok_or(if cfg!(windows) {
                "no font for the plots: none of DejaVu Sans, Segoe UI or Arial is in the Windows fonts folder; set COSIM_FONT to a .ttf file"
            } else {
                "no font for the plots: install fonts-dejavu-core (apt) or set COSIM_FONT to a .ttf file"
            })?;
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

/// The span of `(lo, hi)`, widened to a unit when empty or a single value.
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        (lo, hi)
    } else {
        let c = if lo.is_finite() { lo } else { 0.0 };
        (c - 1.0, c + 1.0)
    }
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for (px, py) in series.iter().flat_map(|s| s.points.iter()) {
        x = (x.0.min(*px), x.1.max(*px));
        y = (y.0.min(*py), y.1.max(*py));
    }
    let (x, y) = (widen(x), widen(y));
    let pad = (y.1 - y.0) * 0.05;
    (x, (y.0 - pad, y.1 + pad))
}

/// `(lo, hi)` grown about its middle to `span`.
fn grown((lo, hi): (f64, f64), span: f64) -> (f64, f64) {
    let middle = (lo + hi) / 2.0;
    (middle - span / 2.0, middle + span / 2.0)
}

/// Ranges that give both axes one scale in a plotting area of `pixels`: the axis with less
/// data per pixel is widened about its middle.
fn equal_scale(x: (f64, f64), y: (f64, f64), pixels: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let pad = |(lo, hi): (f64, f64)| (lo - (hi - lo) * 0.04, hi + (hi - lo) * 0.04);
    let (x, y) = (pad(x), pad(y));
    let per_pixel = ((x.1 - x.0) / f64::from(pixels.0)).max((y.1 - y.0) / f64::from(pixels.1));
    (
        grown(x, per_pixel * f64::from(pixels.0)),
        grown(y, per_pixel * f64::from(pixels.1)),
    )
}

/// Tick labels in one format for an axis spanning `span`: as many decimals as its ticks need,
/// and no `-0`.
pub fn tick_format(span: f64) -> impl Fn(&f64) -> String {
    // Plotters labels an axis at a step of 1, 2 or 5 times a power of ten, with no more than
    // about ten labels (up to twenty are allowed for here: a decimal too many, never too few).
    let least = span.abs().max(1e-300) / 20.0;
    let power = 10f64.powf(least.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|s| *s >= least * (1.0 - 1e-9))
        .unwrap_or(10.0 * power);
    let decimals = (-step.log10()).ceil().clamp(0.0, 12.0) as usize;
    move |v: &f64| {
        let text = format!("{v:.decimals$}");
        match text.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            _ => text,
        }
    }
}

const CHART_SIZE: (u32, u32) = (1000, 560);

/// Draws `chart` on `root`; the ranges are `(x, y)`.
fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &LineChart<'_>,
    (x, y): ((f64, f64), (f64, f64)),
) -> Result<(u32, u32), String>
where
    DB::ErrorType: 'static,
{
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let titled = root
        .titled(chart.title, ("sans-serif", 22))
        .map_err(|e| fail(&e))?;
    let area = match chart.subtitle {
        Some(line) => titled.titled(line, ("sans-serif", 15)).map_err(|e| fail(&e))?,
        None => titled,
    };
    let mut context = ChartBuilder::on(&area)
        .margin(18)
        .x_label_area_size(52)
        .y_label_area_size(80)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|e| fail(&e))?;
    let pixels = context.plotting_area().dim_in_pixel();
    let (x_ticks, y_ticks) = (tick_format(x.1 - x.0), tick_format(y.1 - y.0));
    context
        .configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .x_label_formatter(&x_ticks)
        .y_label_formatter(&y_ticks)
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, s) in chart.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        context
            .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
        if s.markers {
            context
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| fail(&e))?;
        }
        if chart.equal_axes
            && let (Some(&first), Some(&last)) = (s.points.first(), s.points.last())
        {
            let style = ("sans-serif", 15).into_font().color(&color);
            context
                .draw_series([EmptyElement::at(first)
                    + Circle::new((0, 0), 6, color.filled())
                    + Text::new("start", (8, -18), style.clone())])
                .map_err(|e| fail(&e))?;
            context
                .draw_series([EmptyElement::at(last)
                    + Rectangle::new([(-6, -6), (6, 6)], color.filled())
                    + Text::new("end", (8, 4), style)])
                .map_err(|e| fail(&e))?;
        }
    }
    context
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(pixels)
}

/// Writes `chart` as `path` (PNG, 1000x560 pixels) and beside it as SVG (`path` with the
/// extension `svg`).
pub fn line_chart(path: &Path, chart: &LineChart<'_>) -> Result<(), String> {
    ensure_font()?;
    let fail = |e: String| format!("cannot draw {}: {e}", path.display());
    let (mut x, mut y) = bounds(chart.series);
    if chart.equal_axes {
        // The plotting area's size is known once a chart is laid out: measure it first.
        let mut scratch = canvas(CHART_SIZE);
        let area = BitMapBackend::with_buffer(&mut scratch, CHART_SIZE).into_drawing_area();
        let pixels = draw_chart(&area, chart, (x, y)).map_err(fail)?;
        let span = |coordinate: fn(&(f64, f64)) -> f64| {
            chart
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(coordinate))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        (x, y) = equal_scale(widen(span(|p| p.0)), widen(span(|p| p.1)), pixels);
    }
    let mut pixels = canvas(CHART_SIZE);
    {
        let root = BitMapBackend::with_buffer(&mut pixels, CHART_SIZE).into_drawing_area();
        draw_chart(&root, chart, (x, y)).map_err(fail)?;
    }
    crate::output::write_png(path, CHART_SIZE, &pixels).map_err(|e| e.to_string())?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CHART_SIZE).into_drawing_area();
        draw_chart(&root, chart, (x, y)).map_err(fail)?;
    }
    crate::output::write(&path.with_extension("svg"), svg.as_bytes()).map_err(|e| e.to_string())
}

/// The RGB pixels of an image of `size`.
fn canvas(size: (u32, u32)) -> Vec<u8> {
    vec![0; size.0 as usize * size.1 as usize * 3]
}

/// A heatmap over a grid of two swept values: `cells[j * x.len() + i]` is the value at
/// `(x[i], y[j])`, `None` for a case that failed (drawn black).
pub struct Heatmap<'a> {
    /// The title.
    pub title: &'a str,
    /// The x axis: its label and values.
    pub x: (&'a str, &'a [f64]),
    /// The y axis: its label and values.
    pub y: (&'a str, &'a [f64]),
    /// What the colour says.
    pub value_label: &'a str,
    /// The values, row by row.
    pub cells: &'a [Option<f64>],
    /// Whether each case was not run (drawn grey, not black as a failure is).
    pub not_run: &'a [bool],
    /// Whether the colours follow the logarithm of the value (when all are positive).
    pub log: bool,
}

/// A heatmap with a colour bar (logarithmic when asked, or when the values span more than
/// 20x), 1100x700. Each cell is one swept case: the axes list the swept values in order,
/// evenly spaced whatever their spacing, and say so.
pub fn heatmap(path: &Path, map: &Heatmap<'_>) -> Result<(), String> {
    ensure_font()?;
    let fail = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let (nx, ny) = (map.x.1.len(), map.y.1.len());
    if map.cells.len() != nx * ny || nx == 0 || ny == 0 {
        return Err(format!(
            "cannot draw {}: the grid is not {nx} x {ny}",
            path.display()
        ));
    }
    let known: Vec<f64> = map
        .cells
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let lo = known.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = known.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo.min(0.0), lo.max(0.0) + 1.0)
    };
    let log = lo > 0.0 && (map.log || hi / lo > 20.0);
    let size = (1100, 700);
    let scale = Scale { lo, hi, log };
    let mut pixels = canvas(size);
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        draw_heatmap(&root, map, &scale).map_err(|e| fail(&e))?;
    }
    crate::output::write_png(path, size, &pixels).map_err(|e| e.to_string())?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_heatmap(&root, map, &scale).map_err(|e| fail(&e))?;
    }
    crate::output::write(&path.with_extension("svg"), svg.as_bytes()).map_err(|e| e.to_string())
}

/// A heatmap's colour scale: the values' range, and whether it is logarithmic.
struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Scale {
    /// The colour level of `v`, in [0, 1].
    fn level(&self, v: f64) -> f64 {
        let Scale { lo, hi, log } = *self;
        let t = if log {
            (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        };
        t.clamp(0.0, 1.0)
    }
}

/// Draws `map` with its colour bar on `root`.
fn draw_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    map: &Heatmap<'_>,
    scale: &Scale,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let (nx, ny) = (map.x.1.len(), map.y.1.len());
    let level = |v: f64| scale.level(v);
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(930);
    let (x_label, y_label) = (axis_label(map.x.1), axis_label(map.y.1));
    let (x_desc, y_desc) = (categorical(map.x), categorical(map.y));
    let mut chart = ChartBuilder::on(&main)
        .caption(map.title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&x_desc)
        .y_desc(&y_desc)
        .x_labels(nx.min(12))
        .y_labels(ny.min(12))
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 15))
        .draw()?;
    let cells = (0..ny).flat_map(|j| (0..nx).map(move |i| (i, j)));
    chart.draw_series(cells.map(|(i, j)| {
        let k = j * nx + i;
        let color = match map.cells[k] {
            Some(v) if v.is_finite() => ViridisRGB.get_color(level(v) as f32),
            _ if map.not_run.get(k) == Some(&true) => RGBColor(190, 190, 190),
            _ => BLACK,
        };
        let (x, y) = (i as f64, j as f64);
        Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], color.filled())
    }))?;
    draw_colour_bar(&bar, map.value_label, (scale.lo, scale.hi), scale.log)?;
    root.present()?;
    Ok(())
}

/// An axis's label, saying when its cells are not to scale (unevenly spaced values).
fn categorical((label, values): (&str, &[f64])) -> String {
    let steps: Vec<f64> = values.windows(2).map(|w| w[1] - w[0]).collect();
    let even = steps
        .iter()
        .all(|d| (d - steps[0]).abs() <= 1e-9 * steps[0].abs().max(1e-300));
    if even {
        label.to_string()
    } else {
        format!("{label}, the swept values in order (not to scale)")
    }
}

/// Labels grid index `i` of an axis with its swept value (none between grid points).
fn axis_label(values: &[f64]) -> impl Fn(&f64) -> String + '_ {
    move |i: &f64| {
        let k = i.round();
        if (i - k).abs() > 1e-6 || k < 0.0 || k as usize >= values.len() {
            return String::new();
        }
        format!("{}", values[k as usize])
    }
}

/// Labels of a colour bar over `(lo, hi)` in one format: fixed when every value fits in
/// a few characters, scientific for all otherwise.
fn bar_format((lo, hi): (f64, f64)) -> impl Fn(f64) -> String {
    let big = lo.abs().max(hi.abs());
    let fixed = (0.01..1e4).contains(&big) && (lo == 0.0 || lo.abs() >= 1e-3 || lo.abs() >= big * 1e-3);
    move |v: f64| {
        if fixed {
            format!("{v:.3}")
        } else {
            format!("{v:.2e}")
        }
    }
}

fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    (lo, hi): (f64, f64),
    log: bool,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    const STEPS: usize = 200;
    let format = bar_format((lo, hi));
    // The bar is drawn over the colour level in [0, 1]; its labels say the value at each level.
    let value = |t: f64| {
        if log {
            (lo.ln() + t * (hi.ln() - lo.ln())).exp()
        } else {
            lo + t * (hi - lo)
        }
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(72)
        .margin_right(10)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&|t: &f64| format(value(*t)))
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .draw()?;
    chart.draw_series((0..STEPS).map(|k| {
        let (t0, t1) = (k as f64 / STEPS as f64, (k + 1) as f64 / STEPS as f64);
        let color = ViridisRGB.get_color(((t0 + t1) / 2.0) as f32);
        Rectangle::new([(0.0, t0), (1.0, t1)], color.filled())
    }))?;
    Ok(())
}

/// Most points drawn per curve (a long run is thinned evenly).
const MAX_POINTS: usize = 4000;

/// The column names of a CSV header line (quotes removed).
pub fn header_names(line: &str) -> Vec<String> {
    line.trim_end()
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_string())
        .collect()
}

/// The header and the lines after it of the CSV text `text` (`shown` names it).
pub fn header_and_rows<'a>(
    text: &'a str,
    shown: &str,
) -> crate::error::Result<(Vec<String>, std::str::Lines<'a>)> {
    let mut lines = text.lines();
    let first = lines
        .next()
        .ok_or_else(|| crate::error::Error::Invalid(format!("{shown} is empty")))?;
    Ok((header_names(first), lines))
}

/// The names of the columns of `csv` that `patterns` match (its header alone is read).
pub fn matching_columns(csv: &Path, patterns: &[String]) -> crate::error::Result<Vec<String>> {
    use std::io::{BufRead, Read};
    let shown = fmi_import::text::path(csv);
    let file = std::fs::File::open(csv)
        .map_err(|e| crate::error::Error::Invalid(format!("{shown}: cannot read ({e})")))?;
    let mut header = String::new();
    std::io::BufReader::new(file.take(1 << 20))
        .read_line(&mut header)
        .map_err(|e| crate::error::Error::Invalid(format!("{shown}: cannot read ({e})")))?;
    Ok(header_names(&header)
        .into_iter()
        .skip(1)
        .filter(|h| patterns.iter().any(|p| crate::sink::matches(p, h)))
        .collect())
}

/// The matching columns of `csv` against its first column, time, drawn into `out`.
pub fn csv_columns(
    csv: &Path,
    patterns: &[String],
    out: &Path,
    title: &str,
    y_label: &str,
) -> crate::error::Result<()> {
    use crate::error::Error;
    let shown = fmi_import::text::path(csv);
    let text = fmi_import::archive::read_limited(csv, 1 << 30)
        .map_err(|e| Error::Invalid(format!("{shown}: {e}")))?;
    let (header, lines) = header_and_rows(&text, &shown)?;
    let wanted: Vec<usize> = (1..header.len())
        .filter(|&i| patterns.iter().any(|p| crate::sink::matches(p, &header[i])))
        .collect();
    if wanted.is_empty() {
        return Err(Error::Invalid(format!(
            "no column of {shown} matches {}; it has {}",
            patterns.join(" "),
            fmi_import::text::cap(&header[1..].join(", "))
        )));
    }
    let mut points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); wanted.len()];
    for (number, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let value = |i: usize| cells.get(i).and_then(|c| c.trim().parse::<f64>().ok());
        let Some(t) = value(0) else {
            return Err(Error::Invalid(format!(
                "{shown} line {}: the time is not a number",
                number + 2
            )));
        };
        for (series, &i) in points.iter_mut().zip(&wanted) {
            if let Some(v) = value(i).filter(|v| v.is_finite()) {
                series.push((t, v));
            }
        }
    }
    let series: Vec<Series> = wanted
        .iter()
        .zip(points)
        .map(|(&i, points)| {
            let every = points.len().div_ceil(MAX_POINTS).max(1);
            Series {
                name: header[i].clone(),
                points: points.into_iter().step_by(every).collect(),
                markers: false,
            }
        })
        .collect();
    line_chart(
        out,
        &LineChart {
            title,
            x_label: "time (s)",
            y_label,
            series: &series,
            equal_axes: false,
            subtitle: None,
        },
    )
    .map_err(Error::Invalid)
}
