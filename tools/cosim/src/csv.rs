//! Results as CSV: a `time` column, then `component.variable`, readable by FMPy's `read_csv`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::master::Run;

/// Writes the run's rows to `path` (creating its folder), full precision.
pub fn write(path: &Path, run: &Run) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(fail)?;
    }
    let mut out = BufWriter::new(File::create(path).map_err(fail)?);
    let header: Vec<String> = run.columns.iter().map(|c| format!("\"{c}\"")).collect();
    writeln!(out, "{}", header.join(",")).map_err(fail)?;
    for row in &run.rows {
        let mut line = String::with_capacity(row.len() * 20);
        for (i, value) in row.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            // `{:?}` is the shortest text that reads back to the same f64.
            line.push_str(&format!("{value:?}"));
        }
        writeln!(out, "{line}").map_err(fail)?;
    }
    out.flush().map_err(fail)
}
