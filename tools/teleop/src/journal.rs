//! A sweep's journal: every case that finished, appended as it finishes, so that an interrupted
//! sweep resumes with only the missing cases. Values are written in their shortest round-trip
//! form, so a resumed sweep's results equal an uninterrupted one's to the bit.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use cosim::error::{Error, Result};

/// Identifies a case: its grid point and its seed.
pub type Case = (usize, Option<i32>);

/// The journal file of a sweep, and the cases it already holds.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    done: HashMap<Case, Vec<f64>>,
}

/// The journal's name in a sweep's folder.
pub const NAME: &str = "sweep.journal";

fn header(fingerprint: &str) -> String {
    format!("# cosim sweep journal, one finished case a line: {fingerprint}\n")
}

fn line((point, seed): Case, values: &[f64]) -> String {
    let mut text = format!("{point},{}", seed.map_or(String::new(), |s| s.to_string()));
    for v in values {
        text.push_str(&format!(",{v:?}"));
    }
    text.push('\n');
    text
}

/// A case's line, when it is whole: `columns` values after the point and the seed.
fn parse(text: &str, columns: usize) -> Option<(Case, Vec<f64>)> {
    let cells: Vec<&str> = text.split(',').collect();
    if cells.len() != 2 + columns {
        return None;
    }
    let point = cells[0].parse().ok()?;
    let seed = match cells[1] {
        "" => None,
        s => Some(s.parse().ok()?),
    };
    let values: Vec<f64> = cells[2..].iter().map(|c| c.parse().ok()).collect::<Option<_>>()?;
    Some(((point, seed), values))
}

impl Journal {
    /// A new journal in `folder` for the sweep `fingerprint` describes (any old one replaced).
    pub fn start(folder: &Path, fingerprint: &str) -> Result<Journal> {
        let path = folder.join(NAME);
        let mut file = std::fs::File::create(&path).map_err(|e| Error::io("write", &path, e))?;
        file.write_all(header(fingerprint).as_bytes())
            .map_err(|e| Error::io("write", &path, e))?;
        Ok(Journal {
            path,
            file: Mutex::new(file),
            done: HashMap::new(),
        })
    }

    /// The journal an interrupted sweep left in `folder`, to go on with (each case with
    /// `columns` values); refused when it belongs to another sweep.
    pub fn resume(folder: &Path, fingerprint: &str, columns: usize) -> Result<Journal> {
        let path = folder.join(NAME);
        let shown = fmi_import::text::path(&path);
        let text = fmi_import::archive::read_limited(&path, 1 << 30).map_err(|e| {
            Error::Invalid(format!(
                "--resume: {shown}: {e}; there is nothing to resume (run without --resume)"
            ))
        })?;
        let mut lines = text.lines();
        if lines.next().map(|l| format!("{l}\n")) != Some(header(fingerprint)) {
            return Err(Error::Invalid(format!(
                "--resume: {shown} is the journal of another sweep (other axes, seeds, parameters or grid); resume with the same options, or start afresh without --resume"
            )));
        }
        let mut done = HashMap::new();
        // A line cut short by the interruption does not parse: that case runs again.
        for (case, values) in lines.filter_map(|l| parse(l, columns)) {
            done.insert(case, values);
        }
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| Error::io("write", &path, e))?;
        Ok(Journal {
            path,
            file: Mutex::new(file),
            done,
        })
    }

    /// The values of `case` if it finished before.
    pub fn finished(&self, case: Case) -> Option<Vec<f64>> {
        self.done.get(&case).cloned()
    }

    /// Appends a case that finished (written at once: an interruption keeps it).
    pub fn record(&self, case: Case, values: &[f64]) -> Result<()> {
        let mut file = self
            .file
            .lock()
            .map_err(|_| Error::Invalid("the sweep journal's lock was poisoned".into()))?;
        file.write_all(line(case, values).as_bytes())
            .map_err(|e| Error::io("write", &self.path, e))
    }

    /// The sweep finished: its journal is no longer needed.
    pub fn remove(self) -> Result<()> {
        std::fs::remove_file(&self.path).map_err(|e| Error::io("remove", &self.path, e))
    }
}
