//! `report.html`: one self-contained page of a results folder (a demo's or a sweep's): the
//! case, the metrics, every figure, and an interactive plot of any column of the CSV (zoom by
//! dragging, double-click to reset, pick columns). The plotting library (uPlot, MIT) is
//! bundled in the page and the figures are embedded, so it works from `file://` with no
//! network.

use std::fmt::Write;
use std::path::Path;

use base64::Engine;
use cosim::error::{Error, Result};

const UPLOT_JS: &str = include_str!("../assets/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../assets/uPlot.min.css");

/// Most values the page holds for the interactive plot; a larger CSV is thinned evenly (the
/// page says so).
const MAX_VALUES: usize = 4_000_000;

/// `text` safe inside HTML text and attributes.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A CSV of ours read for plotting: the header, and each numeric column (time first).
struct Table {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    rows: usize,
    kept: usize,
}

fn read_table(path: &Path) -> Result<Table> {
    let shown = fmi_import::text::path(path);
    let text = fmi_import::archive::read_limited(path, 1 << 31)
        .map_err(|e| Error::Invalid(format!("{shown}: {e}")))?;
    let (header, lines) = cosim::plot::header_and_rows(&text, &shown)?;
    let body: Vec<&str> = lines.filter(|l| !l.is_empty()).collect();
    let rows = body.len();
    let every = (rows * header.len()).div_ceil(MAX_VALUES).max(1);
    let mut columns = vec![Vec::new(); header.len()];
    for line in body.iter().step_by(every) {
        for (column, cell) in columns.iter_mut().zip(line.split(',')) {
            column.push(cell.trim().parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    let kept = columns.first().map_or(0, Vec::len);
    // Text columns (Strings) cannot be plotted: only columns with a number are offered.
    let numeric: Vec<bool> = columns.iter().map(|c| c.iter().any(|v| v.is_finite())).collect();
    let (names, columns) = header
        .into_iter()
        .zip(columns)
        .zip(numeric)
        .filter(|(_, n)| *n)
        .map(|(pair, _)| pair)
        .unzip();
    Ok(Table {
        names,
        columns,
        rows,
        kept,
    })
}

/// `text` as a JSON string.
fn json_string(text: &str) -> String {
    let mut out = String::from("\"");
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The table as JSON: `{"names": [...], "columns": [[...], ...]}` (NaN as null).
fn table_json(table: &Table) -> String {
    let mut out = String::from("{\"names\":[");
    for (i, n) in table.names.iter().enumerate() {
        let _ = write!(out, "{}{}", if i > 0 { "," } else { "" }, json_string(n));
    }
    out.push_str("],\"columns\":[");
    for (i, c) in table.columns.iter().enumerate() {
        out.push_str(if i > 0 { ",[" } else { "[" });
        for (k, v) in c.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            if v.is_finite() {
                let _ = write!(out, "{v:?}");
            } else {
                out.push_str("null");
            }
        }
        out.push(']');
    }
    out.push_str("]}");
    // Inside <script>, `</` must not appear: names are escaped so that it cannot.
    out.replace("</", "<\\/")
}

/// A number of `metrics.json` in five significant digits.
fn short(text: &str) -> String {
    match text.parse::<f64>() {
        Ok(v) if v == 0.0 || (1e-3..1e5).contains(&v.abs()) => {
            let digits = (4 - v.abs().max(1e-300).log10().floor() as i32).clamp(0, 8) as usize;
            format!("{v:.digits$}")
        }
        Ok(v) => format!("{v:.4e}"),
        Err(_) => text.to_string(),
    }
}

/// The metrics of `metrics.json` as an HTML table.
fn metrics_table(json: &str) -> String {
    let mut out = String::from("<table><tr><th>metric</th><th>joint 1</th><th>joint 2</th></tr>");
    for line in json.lines() {
        let line = line.trim().trim_end_matches(',');
        let Some((name, value)) = line.split_once(": [") else {
            continue;
        };
        let name = name.trim_matches('"');
        let values: Vec<&str> = value.trim_end_matches(']').split(',').map(str::trim).collect();
        if let [a, b] = values[..] {
            let _ = write!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&crate::metrics::describe(name)),
                escape(&short(a)),
                escape(&short(b))
            );
        }
    }
    out.push_str("</table>");
    out
}

/// Writes `folder/report.html` from what the folder holds; `case` describes the run (the
/// demo's summary line, or the sweep's axes). Returns its path.
pub fn write(folder: &Path, case: &str) -> Result<std::path::PathBuf> {
    let mut entries: Vec<std::path::PathBuf> = std::fs::read_dir(folder)
        .map_err(|e| Error::io("read", folder, e))?
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    let named = |ext: &str| -> Vec<&std::path::PathBuf> {
        entries
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .collect()
    };
    let mut body = format!(
        "<h1>{}</h1><p class=\"case\">{}</p>",
        escape("Results"),
        escape(case)
    );
    if let Ok(json) = std::fs::read_to_string(folder.join("metrics.json")) {
        if json.contains("\"complete\": false") {
            body.push_str("<p class=\"partial\">Partial: the run was interrupted; the metrics and figures cover the rows it wrote.</p>");
        }
        body.push_str("<h2>Metrics</h2>");
        body.push_str(&metrics_table(&json));
    }
    let csvs = named("csv");
    let data = match csvs.iter().find(|p| !p.ends_with("sweep.csv")).or(csvs.first()) {
        Some(csv) => {
            let table = read_table(csv)?;
            let name = csv
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned());
            let _ = write!(
                body,
                "<h2>Any column of {}</h2><p>{} rows{}. Drag to zoom, double-click to reset; pick columns below (or open with <code>#columns=a,b</code>).</p>\
                 <select id=\"columns\" multiple size=\"8\"></select><div id=\"plot\" data-points=\"0\"></div>",
                escape(&name),
                table.rows,
                if table.kept < table.rows {
                    format!(", every {}th shown here", table.rows.div_ceil(table.kept.max(1)))
                } else {
                    String::new()
                }
            );
            table_json(&table)
        }
        None => "{\"names\":[],\"columns\":[]}".into(),
    };
    let pngs = named("png");
    if !pngs.is_empty() {
        body.push_str("<h2>Figures</h2>");
    }
    for png in pngs {
        let bytes = std::fs::read(png).map_err(|e| Error::io("read", png, e))?;
        let name = png
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let _ = write!(
            body,
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
            escape(&name),
            base64::engine::general_purpose::STANDARD.encode(bytes)
        );
    }
    let page = format!(
        r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>{UPLOT_CSS}
body {{ font-family: sans-serif; margin: 2em; max-width: 1100px; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }}
td:first-child {{ text-align: left; }} img {{ max-width: 100%; }} .partial {{ color: #b00; }}
</style>
<script>window.reportErrors = []; window.addEventListener("error", e => {{ window.reportErrors.push(String(e.message)); document.documentElement.dataset.errors = window.reportErrors.length; }});</script>
</head><body>{body}
<script type="application/json" id="data">{data}</script>
<script>{UPLOT_JS}</script>
<script>
(function () {{
  const table = JSON.parse(document.getElementById("data").textContent);
  const select = document.getElementById("columns");
  const holder = document.getElementById("plot");
  if (!select || table.names.length < 2) return;
  table.names.slice(1).forEach((name, i) => {{
    const option = document.createElement("option");
    option.value = i + 1; option.textContent = name; select.appendChild(option);
  }});
  const wanted = decodeURIComponent((location.hash.match(/columns=([^&]*)/) || [])[1] || "").split(",").filter(Boolean);
  let picked = wanted.map(n => table.names.indexOf(n)).filter(i => i > 0);
  if (picked.length === 0) picked = [1];
  for (const option of select.options) option.selected = picked.includes(Number(option.value));
  let chart = null;
  function draw() {{
    const chosen = Array.from(select.selectedOptions).map(o => Number(o.value));
    if (chart) chart.destroy();
    const series = [{{ label: table.names[0] }}].concat(chosen.map((i, k) => ({{
      label: table.names[i], stroke: ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"][k % 4], width: 1.5 }})));
    chart = new uPlot({{ width: Math.min(1050, window.innerWidth - 60), height: 420, series: series,
      scales: {{ x: {{ time: false }} }},
      axes: [{{ label: table.names[0] + " (s)" }}, {{ size: 80, values: (u, ticks) => ticks.map(v => +v.toPrecision(4)) }}],
      cursor: {{ drag: {{ x: true, y: true }} }} }},
      [table.columns[0]].concat(chosen.map(i => table.columns[i])), holder);
    holder.dataset.points = chosen.length ? table.columns[chosen[0]].length : 0;
    holder.dataset.columns = chosen.map(i => table.names[i]).join(",");
  }}
  select.addEventListener("change", draw);
  draw();
}})();
</script>
</body></html>
"##,
        title = escape(case),
    );
    let path = folder.join("report.html");
    cosim::output::write(&path, page.as_bytes())?;
    Ok(path)
}
