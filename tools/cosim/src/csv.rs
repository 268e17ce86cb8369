//! Results as CSV, streamed: a `time` column, then `component.variable`, written row by row.
//! Reals print as the shortest text that reads back to the same f64; Integers and Enumerations
//! as integers; Booleans as 1 and 0 (FMPy's `read_csv` reads all of these back exactly);
//! Strings quoted per RFC 4180.
//!
//! Printing the numbers costs more than stepping the paper's system (1.7 times its
//! instructions, `tools/scripts/profile.py`), so it happens on threads of their own: the
//! stepping thread copies each row's selected values into a batch and hands full batches over
//! (printing one itself when no empty batch is left); `finish` hands over the rest and waits
//! until everything is in the file, so an interrupted or failed run keeps every row it
//! produced. (A crash of the whole process, which `--isolate` prevents, loses the rows still in
//! flight: at most `BATCH_ROWS * ((threads + 1) * BATCHES_PER_LANE + 1)`.)

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender, bounded};

use crate::error::{Error, Result};
use crate::output::{Committer, OutputFile};
use crate::plan::{Column, Kind};
use crate::shortest;
use crate::sink::{Row, Sink, matches};

/// Rows per batch handed to the printing threads: about 450 kB of text for the paper's system
/// (fewer hand-overs, each of which may wake a thread, than with smaller batches).
const BATCH_ROWS: usize = 512;

/// Batches per printing thread, plus one: the stepping thread fills one while the others wait
/// to be printed or are being printed, and waits when none is free. A fixed set, reused: their
/// memory is touched once (a first touch of a page costs the kernel a fault).
const BATCHES_PER_LANE: usize = 2;

/// A CSV file fed row by row: every `every`-th row (and the last), the selected columns.
pub struct CsvSink {
    path: PathBuf,
    file: Option<File>,
    /// What gives the file its name once the run has written it.
    committer: Option<Committer>,
    patterns: Vec<String>,
    every: u64,
    slots: Slots,
    batch: Batch,
    printer: Option<Printer>,
    rows: u64,
    raw_strings: bool,
}

/// Rows copied from the stepping thread: each row's time label and its selected values, kind
/// by kind, in column order.
#[derive(Default)]
struct Batch {
    labels: String,
    label_ends: Vec<usize>,
    real: Vec<f64>,
    integer: Vec<i32>,
    boolean: Vec<bool>,
    string: Vec<String>,
}

impl Batch {
    /// An empty batch with room for `BATCH_ROWS` rows of `slots`' values, so that filling it
    /// never reallocates.
    fn with_room(slots: &Slots) -> Batch {
        Batch {
            labels: String::with_capacity(BATCH_ROWS * 8),
            label_ends: Vec::with_capacity(BATCH_ROWS),
            real: Vec::with_capacity(BATCH_ROWS * slots.real.len()),
            integer: Vec::with_capacity(BATCH_ROWS * slots.integer.len()),
            boolean: Vec::with_capacity(BATCH_ROWS * slots.boolean.len()),
            string: Vec::with_capacity(BATCH_ROWS * slots.string.len()),
        }
    }

    fn rows(&self) -> usize {
        self.label_ends.len()
    }

    fn clear(&mut self) {
        self.labels.clear();
        self.label_ends.clear();
        self.real.clear();
        self.integer.clear();
        self.boolean.clear();
        self.string.clear();
    }

    fn push(&mut self, row: &Row<'_>, slots: &Slots) {
        row.label.write(&mut self.labels);
        self.label_ends.push(self.labels.len());
        if slots.every_real && row.real.len() == slots.real.len() {
            self.real.extend_from_slice(row.real);
        } else {
            self.real.extend(slots.real.iter().map(|&slot| row.real[slot]));
        }
        self.integer
            .extend(slots.integer.iter().map(|&slot| row.integer[slot]));
        self.boolean
            .extend(slots.boolean.iter().map(|&slot| row.boolean[slot]));
        self.string.extend(slots.string.iter().map(|&slot| {
            let text = &row.string[slot];
            if !slots.raw_strings && spreadsheet_formula(text) {
                format!("'{text}")
            } else {
                text.clone()
            }
        }));
    }

    /// Appends the batch's lines to `text`, the columns laid out as `runs`.
    fn print(&self, runs: &[Run], text: &mut Vec<u8>) {
        let (mut real, mut integer) = (self.real.iter(), self.integer.iter());
        let (mut boolean, mut string) = (self.boolean.iter(), self.string.iter());
        let mut label_start = 0;
        for &label_end in &self.label_ends {
            shortest::append_short(text, &self.labels.as_bytes()[label_start..label_end]);
            label_start = label_end;
            for &Run { kind, columns } in runs {
                match kind {
                    Kind::Real => {
                        // Two at a time: the second is formatted before the first is copied
                        // (see `shortest::digits`; an array of more measured slower).
                        let mut values = real.by_ref().take(columns).copied();
                        while let Some(first) = values.next() {
                            let (mut a, mut b) = (zmij::Buffer::new(), zmij::Buffer::new());
                            let first_digits = shortest::digits(&mut a, first);
                            let second = values.next();
                            let second_digits = second.and_then(|x| shortest::digits(&mut b, x));
                            text.push(b',');
                            shortest::push_digits(text, first, first_digits);
                            if let Some(second) = second {
                                text.push(b',');
                                shortest::push_digits(text, second, second_digits);
                            }
                        }
                    }
                    Kind::Integer => {
                        for &i in integer.by_ref().take(columns) {
                            text.push(b',');
                            push_i32(text, i);
                        }
                    }
                    Kind::Boolean => {
                        for &b in boolean.by_ref().take(columns) {
                            text.extend_from_slice(if b { b",1" } else { b",0" });
                        }
                    }
                    Kind::String => {
                        for s in string.by_ref().take(columns) {
                            text.push(b',');
                            quoted(s, text);
                        }
                    }
                }
            }
            text.push(b'\n');
        }
    }
}

/// Neighbouring columns of one kind: a row is printed run by run, not deciding column by column.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    kind: Kind,
    columns: usize,
}

/// `columns` as runs of one kind, in order.
fn runs(columns: &[Column]) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    for column in columns {
        match runs.last_mut() {
            Some(run) if run.kind == column.kind => run.columns += 1,
            _ => runs.push(Run {
                kind: column.kind,
                columns: 1,
            }),
        }
    }
    runs
}

/// The slots of the selected columns, kind by kind, in column order.
#[derive(Default)]
struct Slots {
    real: Vec<usize>,
    /// Whether the Real slots are `0, 1, 2, ...` (every Real column, in order: a row's Reals
    /// are then copied as they are).
    every_real: bool,
    integer: Vec<usize>,
    boolean: Vec<usize>,
    string: Vec<usize>,
    /// Whether String cells are written as they are, even when a spreadsheet would run them.
    raw_strings: bool,
}

/// Whether a spreadsheet would take `text` as a formula (OWASP's CSV injection list): such a
/// String cell is written with a leading `'`, which spreadsheets show and do not run.
fn spreadsheet_formula(text: &str) -> bool {
    text.starts_with(['=', '+', '-', '@', '\t', '\r'])
}

impl Slots {
    fn of(columns: &[Column]) -> Slots {
        let slots = |kind| {
            columns
                .iter()
                .filter(|c| c.kind == kind)
                .map(|c| c.slot)
                .collect()
        };
        let real: Vec<usize> = slots(Kind::Real);
        Slots {
            every_real: real.iter().enumerate().all(|(i, &slot)| slot == i),
            real,
            integer: slots(Kind::Integer),
            boolean: slots(Kind::Boolean),
            string: slots(Kind::String),
            raw_strings: false,
        }
    }
}

/// Appends `value` in decimal.
fn push_i32(out: &mut Vec<u8>, value: i32) {
    let mut digits = [0u8; 10];
    let mut rest = value.unsigned_abs();
    let mut start = digits.len();
    loop {
        start -= 1;
        digits[start] = b'0' + (rest % 10) as u8;
        rest /= 10;
        if rest == 0 {
            break;
        }
    }
    if value < 0 {
        out.push(b'-');
    }
    out.extend_from_slice(&digits[start..]);
}

/// The printing lanes: one thread per core but one (up to [`MAX_LANES`]), and the stepping
/// thread itself whenever it would otherwise wait for an empty batch (so that the cores stay
/// busy without more threads than cores: on a two-core machine, a third thread woken up often
/// waits milliseconds for a core while the other sits idle). Each lane takes the next batch
/// waiting, prints it, and files the text in order; whoever holds the next text in line writes
/// it (and any that follow), so no lane idles waiting for another's turn. Printed batches come
/// back for reuse. The first write error stops every lane, and `finish` reports it.
struct Printer {
    batches: Sender<(u64, Batch)>,
    handed: u64,
    empty: Receiver<Batch>,
    /// Told by a printing thread that stopped on a failed file.
    stop: Receiver<()>,
    lane: Lane,
    threads: Vec<JoinHandle<Result<()>>>,
    /// The error of a batch the stepping thread printed.
    failed: Option<Error>,
}

/// More printing threads than this gain nothing for one file.
const MAX_LANES: usize = 4;

/// What every printing lane shares.
#[derive(Clone)]
struct Lane {
    queue: Receiver<(u64, Batch)>,
    output: Arc<Mutex<Output>>,
    runs: Arc<[Run]>,
    path: Arc<Path>,
    /// Bytes to reserve for a batch's text, so that it is not grown (and copied) as it fills.
    room: usize,
}

impl Lane {
    /// Prints batch `k`, files its text and gives the batch back emptied; `None` once the file
    /// failed (the failing lane reports the error).
    fn print(&self, k: u64, mut batch: Batch) -> Result<Option<Batch>> {
        let spare = self.output().spare.pop();
        let mut text = spare.unwrap_or_else(|| Vec::with_capacity(self.room));
        batch.print(&self.runs, &mut text);
        let filed = self.output().file(k, text);
        if !filed.map_err(|e| Error::io("write", &self.path, e))? {
            return Ok(None);
        }
        batch.clear();
        Ok(Some(batch))
    }

    fn output(&self) -> std::sync::MutexGuard<'_, Output> {
        // A lane that panicked holding the lock leaves the file as it was: the rest go on.
        self.output
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// A printing thread: prints batches and sends them back to `recycle` until the queue
    /// closes or the file failed (then it tells `stop`, so that nobody waits for a batch).
    fn run(self, recycle: Sender<Batch>, stop: Sender<()>) -> Result<()> {
        while let Ok((k, batch)) = self.queue.recv() {
            match self.print(k, batch) {
                Ok(Some(batch)) => {
                    let _ = recycle.try_send(batch);
                }
                outcome => {
                    let _ = stop.try_send(());
                    return outcome.map(drop);
                }
            }
        }
        Ok(())
    }
}

/// The file, the next batch it takes, and the texts printed ahead of it.
struct Output {
    file: File,
    next: u64,
    ahead: BTreeMap<u64, Vec<u8>>,
    spare: Vec<Vec<u8>>,
    failed: bool,
}

impl Output {
    /// Files batch `k`'s `text` and writes every text now in line; `false` once a write failed
    /// (this one's or another lane's: only the failing lane reports the error).
    fn file(&mut self, k: u64, text: Vec<u8>) -> std::io::Result<bool> {
        if self.failed {
            return Ok(false);
        }
        self.ahead.insert(k, text);
        while let Some(mut text) = self.ahead.remove(&self.next) {
            if let Err(e) = self.file.write_all(&text) {
                self.failed = true;
                return Err(e);
            }
            self.next += 1;
            text.clear();
            self.spare.push(text);
        }
        Ok(true)
    }
}

impl Printer {
    fn start(file: File, path: PathBuf, columns: Vec<Column>, slots: &Slots) -> Result<Printer> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let count = (cores - 1).clamp(1, MAX_LANES);
        let pool = (count + 1) * BATCHES_PER_LANE + 1;
        let (batches, queue) = bounded::<(u64, Batch)>(pool);
        let (recycle, empty) = bounded::<Batch>(pool);
        let (stopped, stop) = bounded::<()>(MAX_LANES);
        // The first batch is the sink's own; the rest wait here.
        for _ in 1..pool {
            let _ = recycle.try_send(Batch::with_room(slots));
        }
        let lane = Lane {
            queue,
            output: Arc::new(Mutex::new(Output {
                file,
                next: 0,
                ahead: BTreeMap::new(),
                spare: Vec::new(),
                failed: false,
            })),
            // A Real takes at most 24 bytes and its comma; a time label about 16.
            room: BATCH_ROWS * (16 + 25 * columns.len()),
            runs: runs(&columns).into(),
            path: path.clone().into(),
        };
        let mut threads = Vec::new();
        for index in 0..count {
            let (lane, recycle, stopped) = (lane.clone(), recycle.clone(), stopped.clone());
            let thread = std::thread::Builder::new()
                .name(format!("csv printer {index}"))
                .spawn(move || {
                    // Printing takes only a core nobody steps on: a busy core (a worker process
                    // spinning for its master, a parallel step) keeps it, and the stepping
                    // thread prints the batches that find no printer free. Linux gives every
                    // thread its own nice value.
                    #[cfg(unix)]
                    let _ = rustix::process::setpriority_process(None, 19);
                    lane.run(recycle, stopped)
                })
                .map_err(|e| Error::io("start a thread to write", &path, e))?;
            threads.push(thread);
        }
        Ok(Printer {
            batches,
            handed: 0,
            empty,
            stop,
            lane,
            threads,
            failed: None,
        })
    }

    /// Hands `batch` over and takes an empty one: a batch still waiting, printed here, when
    /// none is free; `false` if printing has stopped (the error comes with `finish`).
    fn hand_over(&mut self, batch: &mut Batch) -> bool {
        let k = self.handed;
        self.handed += 1;
        let full = std::mem::take(batch);
        if self.batches.send((k, full)).is_err() {
            return false;
        }
        let next = match self.empty.try_recv() {
            Ok(next) => Some(next),
            Err(_) => match self.lane.queue.try_recv() {
                Ok((k, waiting)) => match self.lane.print(k, waiting) {
                    Ok(next) => next,
                    Err(e) => {
                        self.failed = Some(e);
                        None
                    }
                },
                // Every full batch is being printed: one comes back soon, unless the file failed.
                Err(_) => crossbeam_channel::select! {
                    recv(self.empty) -> next => next.ok(),
                    recv(self.stop) -> _ => None,
                },
            },
        };
        match next {
            Some(next) => {
                *batch = next;
                true
            }
            None => false,
        }
    }

    /// Hands over the `last` rows, prints here what still waits, and waits until every row is
    /// in the file.
    fn finish(self, last: Batch) -> Result<()> {
        let mut outcome = self.failed.map_or(Ok(()), Err);
        if last.rows() > 0 {
            let _ = self.batches.send((self.handed, last));
        }
        drop(self.batches);
        while outcome.is_ok()
            && let Ok((k, waiting)) = self.lane.queue.try_recv()
        {
            match self.lane.print(k, waiting) {
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(e) => outcome = Err(e),
            }
        }
        for thread in self.threads {
            let result = thread.join().unwrap_or_else(|_| Err(printer_failed()));
            if outcome.is_ok() {
                outcome = result;
            }
        }
        outcome
    }
}

/// A printing thread panicked (or left a lock poisoned): a bug, not the file's fault.
fn printer_failed() -> Error {
    Error::Invalid("a CSV printing thread failed (please report it); the rows before are in the file".into())
}

fn quoted(text: &str, out: &mut Vec<u8>) {
    out.push(b'"');
    for &byte in text.as_bytes() {
        if byte == b'"' {
            out.push(b'"');
        }
        out.push(byte);
    }
    out.push(b'"');
}

impl CsvSink {
    /// Starts `path` (and its folder) now, written beside it and given its name when the run
    /// ends however it ends (completed, failed or interrupted: the rows so far); a run that
    /// never starts leaves a previous file as it was. `patterns` select columns (`slave_arm.*`;
    /// empty: all); `every` thins the rows.
    pub fn create(path: &Path, patterns: &[String], every: u64) -> Result<CsvSink> {
        let (file, committer) = OutputFile::create(path)?.into_parts();
        Ok(CsvSink {
            path: path.to_path_buf(),
            file: Some(file),
            committer: Some(committer),
            patterns: patterns.to_vec(),
            every: every.max(1),
            slots: Slots::default(),
            batch: Batch::default(),
            printer: None,
            rows: 0,
            raw_strings: false,
        })
    }

    /// Writes String cells as they are, even those a spreadsheet would run as a formula
    /// (`=...`, `+...`, `-...`, `@...`); by default those get a leading `'`.
    pub fn raw_strings(mut self, raw: bool) -> CsvSink {
        self.raw_strings = raw;
        self
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    fn stopped(&mut self) -> Error {
        match self.printer.take().map(|p| p.finish(Batch::default())) {
            Some(Err(e)) => e,
            _ => Error::Invalid(format!(
                "{} is no longer written",
                fmi_import::text::path(&self.path)
            )),
        }
    }
}

/// The columns `patterns` select (all for none); a pattern that selects nothing is an error.
pub fn select(columns: &[Column], patterns: &[String]) -> Result<Vec<Column>> {
    select_named(columns, patterns, crate::setup::OptionNames::FIELDS.outputs)
}

/// [`select`], with the option named `option` in messages.
pub fn select_named(columns: &[Column], patterns: &[String], option: &str) -> Result<Vec<Column>> {
    if patterns.is_empty() {
        return Ok(columns.to_vec());
    }
    for pattern in patterns {
        if !columns.iter().any(|c| matches(pattern, &c.name)) {
            let some: Vec<&str> = columns.iter().take(6).map(|c| c.name.as_str()).collect();
            return Err(Error::Invalid(format!(
                "{option} {}: matches no output (outputs are named like {}{})",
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
        let selected = select(columns, &self.patterns)?;
        let mut file = self
            .file
            .take()
            .ok_or_else(|| Error::Invalid("a CSV file takes one run".into()))?;
        let mut header = b"\"time\"".to_vec();
        for column in &selected {
            header.push(b',');
            quoted(&column.name, &mut header);
        }
        header.push(b'\n');
        file.write_all(&header)
            .map_err(|e| Error::io("write", &self.path, e))?;
        self.slots = Slots {
            raw_strings: self.raw_strings,
            ..Slots::of(&selected)
        };
        self.batch = Batch::with_room(&self.slots);
        self.printer = Some(Printer::start(file, self.path.clone(), selected, &self.slots)?);
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        if !(row.last || row.index.is_multiple_of(self.every)) {
            return Ok(());
        }
        let Some(printer) = &mut self.printer else {
            return Err(self.stopped());
        };
        self.batch.push(row, &self.slots);
        self.rows += 1;
        if self.batch.rows() >= BATCH_ROWS && !printer.hand_over(&mut self.batch) {
            return Err(self.stopped());
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        let printed = match self.printer.take() {
            Some(printer) => printer.finish(std::mem::take(&mut self.batch)),
            None => Ok(()),
        };
        // A file whose header was written holds the rows so far: it gets its name.
        let named = if self.file.is_none() {
            self.committer.take().map_or(Ok(()), Committer::commit)
        } else {
            Ok(())
        };
        printed.and(named)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sink::Label;

    fn column(name: &str, kind: Kind, slot: usize) -> Column {
        Column {
            name: name.into(),
            kind,
            slot,
            unit: None,
            system_output: false,
        }
    }

    fn feed(sink: &mut CsvSink, rows: u64) -> Result<()> {
        let columns = [
            column("a.x", Kind::Real, 0),
            column("a.n", Kind::Integer, 0),
            column("a.on", Kind::Boolean, 0),
            column("a.say", Kind::String, 0),
            column("a.y", Kind::Real, 1),
        ];
        sink.start(&columns)?;
        let texts = [String::from("he said \"hi\"")];
        for k in 0..rows {
            let reals = [k as f64 * 0.1, -1e-7 * k as f64];
            sink.row(&Row {
                index: k,
                last: k + 1 == rows,
                label: Label::Exact(k as f64 / 8.0),
                real: &reals,
                integer: &[k as i32 - 3],
                boolean: &[k % 2 == 1],
                string: &texts,
            })?;
        }
        sink.finish()
    }

    #[test]
    fn neighbouring_columns_of_one_kind_make_one_run() {
        let columns = [
            column("a.x", Kind::Real, 0),
            column("a.y", Kind::Real, 1),
            column("a.n", Kind::Integer, 0),
            column("a.z", Kind::Real, 2),
        ];
        let run = |kind, columns| Run { kind, columns };
        assert_eq!(
            runs(&columns),
            [run(Kind::Real, 2), run(Kind::Integer, 1), run(Kind::Real, 1)]
        );
        assert!(runs(&[]).is_empty());
    }

    #[test]
    fn every_kind_is_printed_in_column_order_across_many_batches() {
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("r.csv");
        let rows = 3 * BATCH_ROWS as u64 + 5;
        let mut sink = CsvSink::create(&path, &[], 1).unwrap();
        feed(&mut sink, rows).unwrap();
        assert_eq!(sink.rows(), rows);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], r#""time","a.x","a.n","a.on","a.say","a.y""#);
        assert_eq!(lines.len() as u64, rows + 1);
        for (k, line) in lines[1..].iter().enumerate() {
            let expected = format!(
                "{:?},{:?},{},{},\"he said \"\"hi\"\"\",{:?}",
                k as f64 / 8.0,
                k as f64 * 0.1,
                k as i32 - 3,
                k % 2,
                -1e-7 * k as f64
            );
            assert_eq!(*line, expected);
        }
    }

    #[test]
    fn a_full_disk_is_an_error_naming_the_file() {
        let full = Path::new("/dev/full");
        if !full.exists() {
            return;
        }
        // A device is no result file.
        let refused = CsvSink::create(full, &[], 1).err().map(|e| e.to_string());
        assert!(refused.is_some_and(|e| e.contains("/dev/full is not a regular file")));
        // A disk that fills up while the rows are printed: the file's writes fail.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("full.csv");
        let mut sink = CsvSink::create(&path, &[], 1).unwrap();
        sink.file = Some(File::options().write(true).open(full).unwrap());
        let error = feed(&mut sink, 20 * BATCH_ROWS as u64).unwrap_err().to_string();
        assert!(error.contains("full.csv"), "{error}");
    }
}
