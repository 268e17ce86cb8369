//! Where results go: the master hands every row to a [`Sink`] as it is produced, so that
//! nothing needs all rows in memory (a CSV file, metrics, figures, or several at once).

use crate::error::Result;
use crate::plan::{Column, Kind};

/// One row of results: the values at one communication point, indexed by output slot.
pub struct Row<'a> {
    /// The communication point's index (0 at the start time).
    pub index: u64,
    /// Whether it is the run's last row.
    pub last: bool,
    /// The time, s.
    pub time: f64,
    /// The time as the shortest decimal of the intended grid point.
    pub label: &'a str,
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
    /// The value of a Real column.
    #[inline]
    pub fn real(&self, column: &Column) -> f64 {
        debug_assert_eq!(column.kind, Kind::Real);
        self.real[column.slot]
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
