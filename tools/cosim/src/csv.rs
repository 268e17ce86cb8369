//! Results as CSV, streamed: a `time` column, then `component.variable`, written row by row.
//! Reals print as the shortest text that reads back to the same f64; Integers and Enumerations
//! as integers; Booleans as 1 and 0 (FMPy's `read_csv` reads all of these back exactly);
//! Strings quoted per RFC 4180.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plan::{Column, Kind};
use crate::sink::{Row, Sink, matches};

/// A CSV file fed row by row: every `every`-th row (and the last), the selected columns.
pub struct CsvSink {
    path: PathBuf,
    out: BufWriter<File>,
    patterns: Vec<String>,
    every: u64,
    selected: Vec<Column>,
    line: String,
    rows: u64,
}

fn quoted(text: &str, out: &mut String) {
    out.push('"');
    for c in text.chars() {
        if c == '"' {
            out.push('"');
        }
        out.push(c);
    }
    out.push('"');
}

impl CsvSink {
    /// Creates `path` (and its folder) now, so that even an interrupted run leaves its file.
    /// `patterns` select columns (`slave_arm.*`; empty: all); `every` thins the rows.
    pub fn create(path: &Path, patterns: &[String], every: u64) -> Result<CsvSink> {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io("create", parent, e))?;
        }
        let file = File::create(path).map_err(|e| Error::io("write", path, e))?;
        Ok(CsvSink {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            patterns: patterns.to_vec(),
            every: every.max(1),
            selected: Vec::new(),
            line: String::new(),
            rows: 0,
        })
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    fn write_line(&mut self) -> Result<()> {
        self.line.push('\n');
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| Error::io("write", &self.path, e))
    }
}

/// The columns `patterns` select (all for none); a pattern that selects nothing is an error.
pub fn select(columns: &[Column], patterns: &[String]) -> Result<Vec<Column>> {
    if patterns.is_empty() {
        return Ok(columns.to_vec());
    }
    for pattern in patterns {
        if !columns.iter().any(|c| matches(pattern, &c.name)) {
            let some: Vec<&str> = columns.iter().take(6).map(|c| c.name.as_str()).collect();
            return Err(Error::Invalid(format!(
                "--outputs {}: matches no output (outputs are named like {}{})",
                fmi_import::text::cap(pattern),
                some.join(", "),
                if columns.len() > 6 { ", ..." } else { "" }
            )));
        }
    }
    Ok(columns
        .iter()
        .filter(|c| patterns.iter().any(|p| matches(p, &c.name)))
        .cloned()
        .collect())
}

impl Sink for CsvSink {
    fn start(&mut self, columns: &[Column]) -> Result<()> {
        self.selected = select(columns, &self.patterns)?;
        self.line.clear();
        self.line.push_str("\"time\"");
        for column in &self.selected {
            self.line.push(',');
            quoted(&column.name, &mut self.line);
        }
        self.write_line()
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        if !(row.last || row.index.is_multiple_of(self.every)) {
            return Ok(());
        }
        let line = &mut self.line;
        line.clear();
        row.label.write(line);
        for column in &self.selected {
            line.push(',');
            let _ = match column.kind {
                Kind::Real => write!(line, "{:?}", row.real[column.slot]),
                Kind::Integer => write!(line, "{}", row.integer[column.slot]),
                Kind::Boolean => write!(line, "{}", u8::from(row.boolean[column.slot])),
                Kind::String => {
                    quoted(&row.string[column.slot], line);
                    Ok(())
                }
            };
        }
        self.rows += 1;
        self.write_line()
    }

    fn finish(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io("write", &self.path, e))
    }
}
