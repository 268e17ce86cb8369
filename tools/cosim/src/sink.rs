//! Where results go: the master hands every row to a [`Sink`] as it is produced, so that
//! nothing needs all rows in memory (a CSV file, metrics, figures, or several at once).

use std::fmt;

use crate::error::Result;
use crate::grid::Grid;
use crate::plan::Column;

/// A row's time, printed only by the sinks that write it (never on the stepping path).
#[derive(Debug, Clone, Copy)]
pub enum Label<'a> {
    /// Point `k` of a grid: the shortest decimal of the intended grid point (`0.009`).
    Grid(&'a Grid, u64),
    /// A time of its own (FMPy's running sum, an FMU's last successful time), printed as the
    /// shortest text that reads back to the same f64.
    Exact(f64),
}

impl Label<'_> {
    /// The time, s.
    pub fn time(&self) -> f64 {
        match *self {
            Label::Grid(grid, k) => grid.time(k),
            Label::Exact(t) => t,
        }
    }

    /// Appends the time's text to `out`.
    pub fn write(&self, out: &mut String) {
        match *self {
            Label::Grid(grid, k) => grid.write_label(k, out),
            Label::Exact(t) => crate::shortest::push_f64_text(out, t),
        }
    }
}

impl fmt::Display for Label<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut text = String::new();
        self.write(&mut text);
        f.write_str(&text)
    }
}

/// One row of results: the values at one communication point, indexed by output slot.
pub struct Row<'a> {
    /// The communication point's index (0 at the start time).
    pub index: u64,
    /// Whether it is the run's last row.
    pub last: bool,
    /// The time.
    pub label: Label<'a>,
    /// Real outputs by slot.
    pub real: &'a [f64],
    /// Integer and Enumeration outputs by slot.
    pub integer: &'a [i32],
    /// Boolean outputs by slot.
    pub boolean: &'a [bool],
    /// String outputs by slot.
    pub string: &'a [String],
}

impl Row<'_> {
    /// The time, s.
    pub fn time(&self) -> f64 {
        self.label.time()
    }
}

/// A consumer of rows.
pub trait Sink {
    /// Called once before the first row with every column of the run.
    fn start(&mut self, columns: &[Column]) -> Result<()>;
    /// Called for every row, in time order.
    fn row(&mut self, row: &Row<'_>) -> Result<()>;
    /// Called once after the last row, whatever ended the run.
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// Several sinks fed with the same rows, in order.
pub struct Tee<'a>(pub Vec<&'a mut (dyn Sink + 'static)>);

impl Sink for Tee<'_> {
    fn start(&mut self, columns: &[Column]) -> Result<()> {
        self.0.iter_mut().try_for_each(|s| s.start(columns))
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        self.0.iter_mut().try_for_each(|s| s.row(row))
    }

    fn finish(&mut self) -> Result<()> {
        // Every sink is finished (files flushed) even when an earlier one fails.
        let results: Vec<Result<()>> = self.0.iter_mut().map(|s| s.finish()).collect();
        results.into_iter().collect()
    }
}

/// Whether `name` matches `pattern`, where `*` stands for any text and `?` for one character;
/// everything else, `[` and `]` included, stands for itself (FMI names hold brackets: `q[1]`).
pub fn matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs_match_structured_names_literally() {
        assert!(matches("slave_arm.*", "slave_arm.q[1]"));
        assert!(matches("*.q[1]", "master_arm.q[1]"));
        assert!(matches("*.q[?]", "master_arm.q[2]"));
        assert!(!matches("*.q[1]", "master_arm.qd[1]"));
        assert!(matches("a*b*c", "aXbYbc"));
        assert!(!matches("slave_arm.*", "master_arm.q[1]"));
        assert!(matches("exact", "exact") && !matches("exact", "exactly"));
    }
}
