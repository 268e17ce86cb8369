//! The co-simulation master: instantiates a [`Plan`], steps it through the communication
//! points of a [`Grid`] with one of the two [`Stepping`] strategies, and streams every row to a
//! [`Sink`] as it is produced. Both strategies run the one loop of [`Master::run`]; what differs
//! between them is decided by [`Stepping`].
//!
//! A row at `t_k` holds what the components report for `t_k`. By the standard (FMI 2.0 section
//! 4.1, Table 2) the outputs read after `fmi2DoStep(t_k, h)` belong to `t_k + h`, so a
//! component's row at `t_k` is what it left after the step that ended there (or after
//! initialization). A component that declares the sampled-data convention
//! ([`OutputTiming::SampleInstant`](fmi_import::description::OutputTiming)) reports its
//! input-dependent outputs after `fmi2DoStep(t_k, h)` at the sample instant `t_k`: those are
//! written in the row of `t_k`. No output is ever read between setting an input and the next
//! step.
//!
//! Under the ordered strategy, a consumer of an input-dependent output steps after its producer
//! and reads the value the producer has just reported (Gauss-Seidel); every other connection
//! carries the value from the end of the previous step (Jacobi).

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use fmi_import::{ErrorKind, Status};

use crate::isolate::{Isolation, Link};
use crate::slave::Slave;

mod banks;
mod parallel;

use banks::{Bank, Banks, Port, all_finite};
use parallel::{Pool, Trial};
pub use parallel::{TRIAL_STEPS, Threads, WORTH_A_THREAD};

use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::plan::{Column, Kind, Plan, Scalar, Transform};
use crate::sink::{Label, Row, Sink};
use crate::stepping::Stepping;
use fmi_import::status_kind::{LAST_SUCCESSFUL_TIME, TERMINATED};

/// One component of the system being simulated: its instance and its ports.
struct Member {
    name: String,
    instance: Slave,
    real: Port<f64>,
    integer: Port<i32>,
    boolean: Port<bool>,
    string: Port<String>,
    /// Whether it has inputs, or outputs, of a kind other than Real (most have none).
    other_inputs: bool,
    other_outputs: bool,
    inputs: crate::plan::PerKind<Vec<crate::plan::Input>>,
    /// The Real inputs its worker reads from the outputs of this step of the members it holds
    /// with it, when their steps cross in one round trip (see [`crossings`]).
    links: Vec<Link>,
    /// How its last staged step went (one on another thread, or one of a group's batch).
    stepped: Stepped,
}

/// How a member's staged step went: its outputs are read, but not yet written into the banks.
#[derive(Default)]
enum Stepped {
    #[default]
    Done,
    /// It asked to end the simulation (its outputs are staged).
    Terminated,
    Failed(fmi_import::Error),
    /// Its isolated step was started, to cross with its group's (see `Master::step_batched`).
    Started,
    /// Its started step came back so (its outputs are still to read).
    Finished(fmi_import::Result<()>),
}

impl Stepped {
    /// The outcome of staging a step: `Ok(true)` if it asked to terminate.
    fn staged(outcome: fmi_import::Result<bool>) -> Stepped {
        match outcome {
            Ok(true) => Stepped::Terminated,
            Ok(false) => Stepped::Done,
            Err(e) => Stepped::Failed(e),
        }
    }
}

/// One member's share of a step: its inputs, `fmi2DoStep`, its outputs into the bank; `true`
/// if it asked to terminate.
#[inline(always)]
fn step_member(member: &mut Member, banks: &mut Banks, t: f64, h: f64, first: bool) -> Result<bool> {
    member.set_inputs(banks, first)?;
    if let Err(e) = member.instance.do_step(t, h) {
        if member.requests_termination(&e) {
            member.get_outputs(banks, true)?;
            return Ok(true);
        }
        return Err(e.into());
    }
    member.get_outputs(banks, true)?;
    Ok(false)
}

impl Member {
    #[inline(always)]
    fn set_inputs(&mut self, banks: &Banks, first: bool) -> fmi_import::Result<()> {
        self.real.set_inputs(&mut self.instance, &banks.real, first)?;
        self.set_other_inputs(banks, first)
    }

    /// [`Member::set_inputs`] before the members its links read have stepped (in one batch).
    fn set_inputs_linked(&mut self, banks: &Banks, first: bool) -> fmi_import::Result<()> {
        self.real
            .set_inputs_linked(&mut self.instance, &banks.real, first, &self.links)?;
        self.set_other_inputs(banks, first)
    }

    /// The inputs of the kinds other than Real (most members have none).
    #[inline(always)]
    fn set_other_inputs(&mut self, banks: &Banks, first: bool) -> fmi_import::Result<()> {
        if !self.other_inputs {
            return Ok(());
        }
        let i = &mut self.instance;
        self.integer.set_inputs(i, &banks.integer, first)?;
        self.boolean.set_inputs(i, &banks.boolean, first)?;
        self.string.set_inputs(i, &banks.string, first)
    }

    #[inline(always)]
    fn get_outputs(&mut self, banks: &mut Banks, current: bool) -> fmi_import::Result<()> {
        self.real
            .get_outputs(&mut self.instance, &mut banks.real, current)?;
        if !self.other_outputs {
            return Ok(());
        }
        self.integer
            .get_outputs(&mut self.instance, &mut banks.integer, current)?;
        self.boolean
            .get_outputs(&mut self.instance, &mut banks.boolean, current)?;
        self.string
            .get_outputs(&mut self.instance, &mut banks.string, current)
    }

    fn set_initial_inputs(&mut self, banks: &Banks) -> fmi_import::Result<()> {
        let i = &mut self.instance;
        self.real.set_initial_inputs(i, &self.inputs.real, &banks.real)?;
        self.integer
            .set_initial_inputs(i, &self.inputs.integer, &banks.integer)?;
        self.boolean
            .set_initial_inputs(i, &self.inputs.boolean, &banks.boolean)?;
        self.string
            .set_initial_inputs(i, &self.inputs.string, &banks.string)
    }

    /// [`step_member`] with the outputs staged instead of written, for a step on another
    /// thread: the bank is only read.
    fn step_staged(&mut self, banks: &Banks, t: f64, h: f64, first: bool) {
        self.stepped = Stepped::staged(self.try_step_staged(banks, t, h, first));
    }

    fn try_step_staged(&mut self, banks: &Banks, t: f64, h: f64, first: bool) -> fmi_import::Result<bool> {
        self.set_inputs(banks, first)?;
        let stepped = self.instance.do_step(t, h);
        self.stage_after(stepped)
    }

    /// [`Member::step_staged`] for a member of a group: its inputs and its step are posted to
    /// its worker, to cross with the others' (a member in this process steps at once).
    fn start_staged(&mut self, banks: &Banks, t: f64, h: f64, first: bool) {
        if self.instance.worker().is_none() {
            return self.step_staged(banks, t, h, first);
        }
        self.stepped = match self
            .set_inputs_linked(banks, first)
            .and_then(|()| self.instance.start_step(t, h))
        {
            Ok(()) => Stepped::Started,
            Err(e) => Stepped::Failed(e),
        };
    }

    /// Takes the outcome of a started step (no other call to the worker comes between).
    fn finish_started(&mut self) {
        if matches!(self.stepped, Stepped::Started) {
            self.stepped = Stepped::Finished(self.instance.finish_step());
        }
    }

    /// Reads the outputs of a finished step (now that every reply of the group's batch is in).
    fn stage_finished(&mut self) {
        if let Stepped::Finished(stepped) = std::mem::take(&mut self.stepped) {
            self.stepped = Stepped::staged(self.stage_after(stepped));
        }
    }

    /// After `fmi2DoStep` returned `stepped`: whether it asked to terminate, its outputs staged.
    fn stage_after(&mut self, stepped: fmi_import::Result<()>) -> fmi_import::Result<bool> {
        let terminated = match stepped {
            Ok(()) => false,
            Err(e) if self.requests_termination(&e) => true,
            Err(e) => return Err(e),
        };
        let i = &mut self.instance;
        self.real.stage_outputs(i)?;
        if self.other_outputs {
            self.integer.stage_outputs(i)?;
            self.boolean.stage_outputs(i)?;
            self.string.stage_outputs(i)?;
        }
        Ok(terminated)
    }

    /// Writes the outputs [`Member::step_staged`] read into the banks.
    fn commit(&self, banks: &mut Banks) {
        self.real.commit(&mut banks.real);
        if self.other_outputs {
            self.integer.commit(&mut banks.integer);
            self.boolean.commit(&mut banks.boolean);
            self.string.commit(&mut banks.string);
        }
    }

    /// Whether a Discard from `fmi2DoStep` is the FMU asking to end the simulation.
    fn requests_termination(&mut self, error: &fmi_import::Error) -> bool {
        error.kind() == ErrorKind::Call(Status::Discard)
            && self.instance.get_boolean_status(TERMINATED).unwrap_or(false)
    }
}

/// What a run is watched by: an interrupt flag (a signal number, 0 for none) and progress.
pub struct Watch<'a> {
    /// Set (to the signal's number) to stop at the next communication point.
    pub interrupt: &'a AtomicUsize,
    /// Called now and then with (steps done, steps in all).
    pub progress: &'a mut dyn FnMut(u64, u64),
}

/// How a run ended.
#[derive(Debug)]
pub enum End {
    /// It reached the stop time.
    Completed,
    /// A component asked to end the simulation (Discard with `fmi2Terminated`).
    Terminated {
        /// The component that asked.
        component: String,
        /// When, as printed in the results.
        time: String,
    },
    /// A signal stopped it at a communication point.
    Interrupted {
        /// The signal's number (SIGINT 2, SIGTERM 15).
        signal: usize,
        /// The communication point it stopped at.
        time: String,
    },
    /// An FMU or a sink failed; the rows before are in the sink.
    Failed(Error),
}

/// The result of a run: how many rows went to the sink and how it ended.
#[derive(Debug)]
pub struct Outcome {
    /// Rows handed to the sink.
    pub rows: u64,
    /// Why it ended.
    pub end: End,
    /// The threads it stepped on at the end (more than one only where components stepped at
    /// once).
    pub threads: usize,
}

/// A system instantiated and initialized, ready to step.
pub struct Master {
    members: Vec<Member>,
    banks: Banks,
    columns: Vec<Column>,
    real_names: Vec<String>,
    stepping: Stepping,
    grid: Grid,
    allow_non_finite: bool,
    /// How many threads step the members.
    threads: Threads,
    /// Runs of consecutive members that may step at once (see [`parallel`]).
    segments: Vec<std::ops::Range<usize>>,
    /// The runs of members whose steps cross to their worker in one round trip, when run on
    /// one thread, and whether each is such a run (see [`crossings`]).
    crossings: Vec<(std::ops::Range<usize>, bool)>,
    /// The run's interrupt flag during set-up (the run itself is watched by its `Watch`).
    interrupt: Option<&'static std::sync::atomic::AtomicUsize>,
}

fn apply(instance: &mut Slave, setting: &crate::plan::Setting) -> fmi_import::Result<()> {
    let vr = [setting.vr];
    match &setting.value {
        Scalar::Real(x) => instance.set_real(&vr, &[*x]),
        Scalar::Integer(i) => instance.set_integer(&vr, &[*i]),
        Scalar::Boolean(b) => instance.set_boolean(&vr, &[*b]),
        Scalar::String(s) => instance.set_string(&vr, &[s.as_str()]),
    }
    .map(drop)
}

impl Master {
    /// Instantiates every component of `plan`, applies its settings and initializes, to step
    /// on `grid` with `stepping`, on `threads`. Non-finite Real outputs stop the run unless
    /// allowed.
    pub fn new(
        plan: &Plan,
        grid: Grid,
        stepping: Stepping,
        allow_non_finite: bool,
        isolation: &Isolation,
        threads: Threads,
    ) -> Result<Master> {
        let order = stepping.order(plan)?;
        if stepping == Stepping::Ordered && grid.has_partial_step() {
            let refusers = plan.variable_step_refusers();
            if !refusers.is_empty() {
                return Err(Error::Invalid(format!(
                    "the stop time {} is not a whole number of steps of {} s from {}, and {} cannot take a shorter last step (canHandleVariableCommunicationStepSize=\"false\"); choose a stop time on the grid",
                    grid.stop,
                    grid.step,
                    grid.start,
                    refusers.join(", ")
                )));
            }
        }
        let slots = &plan.slots;
        let mut members = Vec::with_capacity(order.len());
        let mut workers = crate::isolate::Workers::default();
        for &i in &order {
            Error::check_interrupt(isolation.interrupt)?;
            let component = &plan.components[i];
            let mut instance = Slave::instantiate(
                &component.fmu,
                &component.name,
                isolation,
                &mut workers,
                component.custom.as_ref(),
            )?;
            let stop = stepping.tells_stop_time().then_some(grid.stop);
            instance.setup_experiment(grid.start, stop)?;
            for setting in &component.settings {
                apply(&mut instance, setting)
                    .map_err(|e| Error::from(e).context(format!("parameter {}", setting.endpoint)))?;
            }
            let integer = Port::new(component, Kind::Integer, stepping, slots.integer);
            let boolean = Port::new(component, Kind::Boolean, stepping, slots.boolean);
            let string = Port::new(component, Kind::String, stepping, slots.string);
            members.push(Member {
                name: component.name.clone(),
                instance,
                real: Port::new(component, Kind::Real, stepping, slots.real),
                other_inputs: !(integer.input_vrs.is_empty()
                    && boolean.input_vrs.is_empty()
                    && string.input_vrs.is_empty()),
                other_outputs: !(integer.output_vrs.is_empty()
                    && boolean.output_vrs.is_empty()
                    && string.output_vrs.is_empty()),
                integer,
                boolean,
                string,
                inputs: component.inputs.clone(),
                links: Vec::new(),
                stepped: Stepped::Done,
            });
        }
        let mut real_names = vec![String::new(); slots.real];
        for column in plan
            .columns
            .iter()
            .filter(|c| c.kind == Kind::Real && !c.system_output)
        {
            real_names[column.slot] = column.name.clone();
        }
        let position: std::collections::HashMap<usize, usize> =
            order.iter().enumerate().map(|(p, &i)| (i, p)).collect();
        let init_order: Vec<usize> = plan
            .initialization_order(&order)
            .iter()
            .map(|i| position[i])
            .collect();
        let segments = parallel::segments(&fresh_sources(&members, stepping));
        let crossings = crossings(&mut members, &segments, stepping);
        let mut master = Master {
            members,
            banks: Banks {
                real: Bank::new(slots.real, &plan.sampled.real),
                integer: Bank::new(slots.integer, &plan.sampled.integer),
                boolean: Bank::new(slots.boolean, &plan.sampled.boolean),
                string: Bank::new(slots.string, &plan.sampled.string),
            },
            columns: plan.columns.clone(),
            real_names,
            stepping,
            grid,
            allow_non_finite,
            threads,
            segments,
            crossings,
            interrupt: isolation.interrupt,
        };
        master.initialize(&init_order)?;
        Ok(master)
    }

    /// The grid the run steps on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Initialization Mode. Ordered: every initial output is read, then each connected input
    /// gets its source's initial output, the members visited in `init_order` (producers of
    /// input-dependent initial outputs first), sweep after sweep until no value changes (one
    /// sweep settles a system without loops; at most one sweep per member); a signal ends it
    /// between sweeps. Jacobi: like FMPy, no values pass. Either way the outputs after it are
    /// the row at the start time.
    fn initialize(&mut self, init_order: &[usize]) -> Result<()> {
        for member in &mut self.members {
            member.instance.enter_initialization_mode()?;
        }
        if self.stepping.passes_initial_values() {
            // The outputs that depend on no input are known before any input is set.
            for member in &mut self.members {
                member.get_outputs(&mut self.banks, true)?;
            }
            for _ in 0..self.members.len() {
                Error::check_interrupt(self.interrupt)?;
                let before = self.banks.snapshot();
                for &m in init_order {
                    let member = &mut self.members[m];
                    member.set_initial_inputs(&self.banks)?;
                    member.get_outputs(&mut self.banks, true)?;
                }
                if self.banks.snapshot() == before {
                    break;
                }
            }
        }
        for member in &mut self.members {
            member.instance.exit_initialization_mode()?;
        }
        for member in &mut self.members {
            member.get_outputs(&mut self.banks, false)?;
        }
        self.check_finite(None)?;
        self.banks.seed();
        Ok(())
    }

    /// A non-finite Real output is an error naming the variable and the time.
    #[inline(always)]
    fn check_finite(&self, after: Option<Label<'_>>) -> Result<()> {
        if self.allow_non_finite {
            return Ok(());
        }
        let bank = &self.banks.real;
        let values = &bank.values[bank.half(match after {
            Some(_) => bank.current,
            None => bank.previous(),
        })];
        if all_finite(values) {
            return Ok(());
        }
        self.non_finite(values, after)
    }

    #[cold]
    fn non_finite(&self, values: &[f64], after: Option<Label<'_>>) -> Result<()> {
        let slot = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let when = match after {
            Some(t) => format!("after the step from t = {t}"),
            None => "at initialization".to_string(),
        };
        Err(Error::Invalid(format!(
            "{} became {} {when}; a non-finite result is an error (--allow-non-finite writes it anyway)",
            self.real_names[slot], values[slot]
        )))
    }

    /// One communication step from `t` by `h` (the run's `first`?); `Some(component)` if a
    /// component asked to terminate (its outputs are read: they are valid up to its last
    /// successful time).
    fn step(&mut self, t: f64, h: f64, first: bool) -> Result<Option<usize>> {
        for (i, member) in self.members.iter_mut().enumerate() {
            if step_member(member, &mut self.banks, t, h, first)? {
                return Ok(Some(i));
            }
        }
        Ok(None)
    }

    /// [`Master::step`], timing each member for `trial`.
    fn step_timed(&mut self, t: f64, h: f64, first: bool, trial: &mut Trial) -> Result<Option<usize>> {
        for (i, member) in self.members.iter_mut().enumerate() {
            if trial.time(i, || step_member(member, &mut self.banks, t, h, first))? {
                return Ok(Some(i));
            }
        }
        trial.count();
        Ok(None)
    }

    /// [`Master::step`] with each segment's members stepped at once on `pool`; their outputs
    /// are written in step order up to the first that failed or asked to terminate, which
    /// leaves the banks as one thread would have.
    fn step_segments(&mut self, t: f64, h: f64, first: bool, pool: &Pool) -> Result<Option<usize>> {
        for segment in &self.segments {
            let members = &mut self.members[segment.clone()];
            if let [member] = members {
                if step_member(member, &mut self.banks, t, h, first)? {
                    return Ok(Some(segment.start));
                }
                continue;
            }
            let banks = &self.banks;
            let in_process = members.iter().all(|m| m.instance.worker().is_none());
            pool.each(members, in_process, |m| m.step_staged(banks, t, h, first));
            if let Some(ended) = commit_in_order(members, &mut self.banks, segment.start)? {
                return Ok(Some(ended));
            }
        }
        Ok(None)
    }

    /// [`Master::step`] with the steps of the members of a crossing (members sharing a worker)
    /// crossing in one round trip: every member of it starts its step, then all finish, then
    /// their outputs are read and written in step order up to the first that failed or asked
    /// to terminate, which leaves the banks as [`Master::step`] would.
    fn step_batched(&mut self, t: f64, h: f64, first: bool) -> Result<Option<usize>> {
        for (segment, batched) in &self.crossings {
            if !batched {
                for m in segment.clone() {
                    if step_member(&mut self.members[m], &mut self.banks, t, h, first)? {
                        return Ok(Some(m));
                    }
                }
                continue;
            }
            let members = &mut self.members[segment.clone()];
            for member in members.iter_mut() {
                member.start_staged(&self.banks, t, h, first);
            }
            members.iter_mut().for_each(Member::finish_started);
            members.iter_mut().for_each(Member::stage_finished);
            if let Some(ended) = commit_in_order(members, &mut self.banks, segment.start)? {
                return Ok(Some(ended));
            }
        }
        Ok(None)
    }

    /// How the run starts stepping: on the threads asked for, or timing its first steps.
    fn first_pace(&self) -> Pace {
        let largest = self.segments.iter().map(|s| s.len()).max().unwrap_or(0);
        match self.threads {
            Threads::Fixed(n) => {
                Pool::new(n.get().min(largest)).map_or_else(|| self.one_thread(), Pace::Pool)
            }
            Threads::Auto if largest >= 2 && cores() >= 2 => Pace::Trial(Trial::new(self.members.len())),
            Threads::Auto => self.one_thread(),
        }
    }

    /// Stepping on one thread: with the steps of a group's members crossing together, if
    /// some segment has two members sharing a worker.
    fn one_thread(&self) -> Pace {
        if self.crossings.iter().any(|(_, batched)| *batched) {
            Pace::Batched
        } else {
            Pace::One
        }
    }

    /// One step from `t` by `h` at the run's pace, which a finished trial settles.
    #[inline(always)]
    fn step_at(&mut self, pace: &mut Pace, t: f64, h: f64, first: bool) -> Result<Option<usize>> {
        match pace {
            Pace::One => self.step(t, h, first),
            Pace::Batched => self.step_batched(t, h, first),
            // The first step, with its start-up, would skew the trial.
            Pace::Trial(_) if first => self.step(t, h, first),
            Pace::Trial(trial) => {
                let stepped = self.step_timed(t, h, first, trial);
                if trial.done() {
                    let workers: Vec<Option<usize>> =
                        self.members.iter().map(|m| m.instance.worker()).collect();
                    let threads = trial.threads(&self.segments, &workers, cores());
                    *pace = Pool::new(threads).map_or_else(|| self.one_thread(), Pace::Pool);
                }
                stepped
            }
            Pace::Pool(pool) => self.step_segments(t, h, first, pool),
        }
    }

    #[inline(always)]
    fn emit(
        &mut self,
        sink: &mut dyn Sink,
        index: u64,
        last: bool,
        time: Label<'_>,
        current: bool,
    ) -> Result<()> {
        let b = &mut self.banks;
        let (real, integer, boolean, string) = if current {
            (
                b.real.row_current(),
                b.integer.row_current(),
                b.boolean.row_current(),
                b.string.row_current(),
            )
        } else {
            (
                b.real.row_at_start(),
                b.integer.row_at_start(),
                b.boolean.row_at_start(),
                b.string.row_at_start(),
            )
        };
        sink.row(&Row {
            index,
            last,
            label: time,
            real,
            integer,
            boolean,
            string,
        })
    }

    /// Runs to the stop time, streaming every row to `sink`; a failing step, a terminate
    /// request or an interrupt ends the run with the rows so far in the sink.
    pub fn run(&mut self, sink: &mut dyn Sink, watch: &mut Watch<'_>) -> Outcome {
        let mut rows = 0;
        let mut pace = self.first_pace();
        let end = match sink.start(&self.columns) {
            Ok(()) => self.run_steps(sink, watch, &mut rows, &mut pace),
            Err(e) => End::Failed(e),
        };
        let end = match (sink.finish(), end) {
            (Err(e), End::Completed | End::Terminated { .. } | End::Interrupted { .. }) => End::Failed(e),
            (_, end) => end,
        };
        let threads = match &pace {
            Pace::Pool(pool) => pool.threads(),
            Pace::One | Pace::Batched | Pace::Trial(_) => 1,
        };
        Outcome { rows, end, threads }
    }

    /// The loop: a step from each point, then the row of that point; at the stop time, the
    /// row every output is left in by the last step.
    fn run_steps(
        &mut self,
        sink: &mut dyn Sink,
        watch: &mut Watch<'_>,
        rows: &mut u64,
        pace: &mut Pace,
    ) -> End {
        let grid = self.grid.clone();
        let mut clock = Clock::new(&grid, self.stepping);
        let total = clock.total();
        let mut last_row = None;
        while let Some((t, h)) = clock.step() {
            let (k, at) = (clock.k, clock.at());
            let signal = watch.interrupt.load(Ordering::Relaxed);
            if signal != 0 {
                // The time of the last row written (the start when none is).
                return End::Interrupted {
                    signal,
                    time: last_row.unwrap_or(at).to_string(),
                };
            }
            if k > 0 {
                self.banks.advance();
            }
            let stepped = self.step_at(pace, t, h, k == 0).and_then(|terminated| {
                self.check_finite(Some(at))?;
                Ok(terminated)
            });
            match stepped {
                Ok(None) => {}
                Ok(Some(member)) => return self.end_on_request(sink, rows, k, t, at, member),
                // A signal that ended a wait (for an isolated component) ends the run as one
                // between steps does.
                Err(_) if watch.interrupt.load(Ordering::Relaxed) != 0 => {
                    return End::Interrupted {
                        signal: watch.interrupt.load(Ordering::Relaxed),
                        time: last_row.unwrap_or(at).to_string(),
                    };
                }
                Err(e) => return End::Failed(e.context(format!("at t = {at}"))),
            }
            if let Err(e) = self.emit(sink, k, false, at, false) {
                return End::Failed(e);
            }
            *rows += 1;
            last_row = Some(at);
            if k % 1000 == 999 {
                (watch.progress)(k + 1, total);
            }
            clock.advance();
        }
        if let Err(e) = self.emit(sink, clock.k, true, clock.at(), true) {
            return End::Failed(e);
        }
        *rows += 1;
        (watch.progress)(total, total);
        End::Completed
    }

    /// A component asked to terminate in the step from point `k` at `t`: the row at `t` is
    /// written, then, if the FMU says how far it got, a row there with the values it left.
    fn end_on_request(
        &mut self,
        sink: &mut dyn Sink,
        rows: &mut u64,
        k: u64,
        t: f64,
        at: Label<'_>,
        member: usize,
    ) -> End {
        let reached = self.members[member]
            .instance
            .get_real_status(LAST_SUCCESSFUL_TIME)
            .ok()
            .filter(|&s| s.is_finite() && s > t);
        let written = self.emit(sink, k, reached.is_none(), at, false).and_then(|()| {
            *rows += 1;
            if let Some(time) = reached {
                self.emit(sink, k + 1, true, Label::Exact(time), true)?;
                *rows += 1;
            }
            Ok(())
        });
        match written {
            Ok(()) => End::Terminated {
                component: self.members[member].name.clone(),
                time: reached.map_or_else(|| at.to_string(), |time| Label::Exact(time).to_string()),
            },
            Err(e) => End::Failed(e),
        }
    }
}

/// Writes the staged outputs of a segment's members into the banks in step order, up to the
/// first that failed or asked to terminate (its index counted from `start`).
fn commit_in_order(members: &mut [Member], banks: &mut Banks, start: usize) -> Result<Option<usize>> {
    for (i, member) in members.iter_mut().enumerate() {
        match std::mem::take(&mut member.stepped) {
            Stepped::Done => member.commit(banks),
            Stepped::Terminated => {
                member.commit(banks);
                return Ok(Some(start + i));
            }
            Stepped::Failed(e) => return Err(e.into()),
            Stepped::Started | Stepped::Finished(_) => {
                return Err(Error::Invalid(format!(
                    "{}: a step was left unfinished",
                    member.name
                )));
            }
        }
    }
    Ok(None)
}

/// How a run steps its members: on its own thread, timing them to decide, or on a pool.
enum Pace {
    One,
    Batched,
    Trial(Trial),
    Pool(Pool),
}

/// The cores this process may use.
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// For each member, the members whose output of the same step it reads.
fn fresh_sources(members: &[Member], stepping: Stepping) -> Vec<Vec<usize>> {
    members
        .iter()
        .map(|m| {
            let mut sources: Vec<usize> = [Kind::Real, Kind::Integer, Kind::Boolean, Kind::String]
                .into_iter()
                .flat_map(|kind| {
                    m.inputs
                        .get(kind)
                        .iter()
                        .filter(|input| stepping.reads_current(input))
                        .filter_map(move |input| owner(members, kind, input.slot))
                })
                .collect();
            sources.sort_unstable();
            sources.dedup();
            sources
        })
        .collect()
}

/// The communication points of a run, one after the other.
struct Clock<'g> {
    grid: &'g Grid,
    /// The point's index.
    k: u64,
    /// FMPy's running sum of the step, when the stepping keeps time that way.
    running: Option<f64>,
}

impl<'g> Clock<'g> {
    fn new(grid: &'g Grid, stepping: Stepping) -> Clock<'g> {
        Clock {
            grid,
            k: 0,
            running: stepping.keeps_a_running_sum().then_some(grid.start),
        }
    }

    /// The steps in all.
    fn total(&self) -> u64 {
        match self.running {
            Some(_) => ((self.grid.stop - self.grid.start) / self.grid.step).ceil() as u64,
            None => self.grid.steps(),
        }
    }

    /// The current point's time label.
    #[inline(always)]
    fn at(&self) -> Label<'g> {
        match self.running {
            Some(t) => Label::Exact(t),
            None => Label::Grid(self.grid, self.k),
        }
    }

    /// The step from the current point, `(t, h)`; `None` at the stop time.
    #[inline(always)]
    fn step(&self) -> Option<(f64, f64)> {
        match self.running {
            // FMPy steps while the sum is below the stop time.
            Some(t) => (t < self.grid.stop).then_some((t, self.grid.step)),
            None => {
                (self.k < self.grid.steps()).then(|| (self.grid.time(self.k), self.grid.step_from(self.k)))
            }
        }
    }

    fn advance(&mut self) {
        self.k += 1;
        if let Some(t) = &mut self.running {
            *t += self.grid.step;
        }
    }
}

/// The member whose output of `kind` is at `slot` of its bank.
fn owner(members: &[Member], kind: Kind, slot: usize) -> Option<usize> {
    members.iter().position(|m| {
        let (first, count) = match kind {
            Kind::Real => (m.real.first_slot, m.real.output_vrs.len()),
            Kind::Integer => (m.integer.first_slot, m.integer.output_vrs.len()),
            Kind::Boolean => (m.boolean.first_slot, m.boolean.output_vrs.len()),
            Kind::String => (m.string.first_slot, m.string.output_vrs.len()),
        };
        (first..first + count).contains(&slot)
    })
}

/// The step order on one thread cut into crossings: each segment, with the segments after it
/// joined to it while all their members run in one worker and read the outputs of this step of
/// the members before them in it as Reals only. The members of a crossing that share a worker
/// step in one round trip: those of one segment are independent, and a later segment's member
/// gets the Real outputs it reads of the earlier ones through its [`Link`]s, which this sets,
/// read by the worker after their steps (through the connection's transformation), so that it
/// sees the values it would in this process. A group of all the components of the paper's
/// system steps in one round trip instead of one per segment.
fn crossings(
    members: &mut [Member],
    segments: &[Range<usize>],
    stepping: Stepping,
) -> Vec<(Range<usize>, bool)> {
    let mut crossings: Vec<(Range<usize>, bool)> = Vec::new();
    for segment in segments {
        match crossings.last_mut() {
            Some((last, batched)) if joins(members, last, segment, stepping) => {
                last.end = segment.end;
                *batched = true;
            }
            _ => crossings.push((segment.clone(), shares_a_worker(&members[segment.clone()]))),
        }
    }
    for (crossing, _) in crossings.iter().filter(|(_, batched)| *batched) {
        for m in crossing.clone() {
            members[m].links = links(members, m, crossing, stepping);
        }
    }
    crossings
}

/// Whether two of `members` run in one worker.
fn shares_a_worker(members: &[Member]) -> bool {
    let workers: Vec<usize> = members.iter().filter_map(|m| m.instance.worker()).collect();
    workers.iter().enumerate().any(|(i, w)| workers[..i].contains(w))
}

/// Whether `segment` joins the crossing `last` before it: all their members in one worker, and
/// none of its members reading another type than Real of their outputs of the same step.
fn joins(members: &[Member], last: &Range<usize>, segment: &Range<usize>, stepping: Stepping) -> bool {
    let workers: Vec<Option<usize>> = members[last.start..segment.end]
        .iter()
        .map(|m| m.instance.worker())
        .collect();
    let one_worker = workers[0].is_some() && workers.iter().all(|w| *w == workers[0]);
    one_worker
        && members[segment.clone()].iter().all(|m| {
            [Kind::Integer, Kind::Boolean, Kind::String]
                .into_iter()
                .all(|kind| {
                    m.inputs.get(kind).iter().all(|input| {
                        !stepping.reads_current(input)
                            || !owner(members, kind, input.slot).is_some_and(|o| last.contains(&o))
                    })
                })
        })
}

/// The links of member `m` of `crossing`: its Real inputs of the same step from the members
/// before it there, each naming the output and the connection's transformation.
fn links(members: &[Member], m: usize, crossing: &Range<usize>, stepping: Stepping) -> Vec<Link> {
    members[m]
        .inputs
        .real
        .iter()
        .enumerate()
        .filter(|(_, input)| stepping.reads_current(input))
        .filter_map(|(at, input)| {
            let o = owner(members, Kind::Real, input.slot).filter(|o| crossing.contains(o) && *o < m)?;
            let source = &members[o];
            Some(Link {
                at: at as u32,
                from: source.instance.worker_index()?,
                vr: source.real.output_vrs[input.slot - source.real.first_slot],
                linear: match &input.transform {
                    Some(Transform::Linear { factor, offset }) => Some((*factor, *offset)),
                    _ => None,
                },
            })
        })
        .collect()
}
