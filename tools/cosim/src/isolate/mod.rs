//! Isolation mode: a component's FMU runs in a `cosim worker` child process, alone or with the
//! other components of its group. Its FMI calls cross as batches of requests and replies
//! through a region of shared memory ([`shm_link`]): the setters the master posts travel with
//! the next call that needs an answer, and a step carries the reads that followed the previous
//! one, so a step is one round trip. A Unix socket beside the region carries the region itself
//! at start-up and any batch too large for it. A crash, an `exit` or a hang of an FMU ends only
//! its worker (and so its group's run); the master reports it in one line and keeps its rows.

#[cfg(unix)]
mod connection;
// Windows has no counterpart here yet: a connection there cannot be made, and says why.
#[cfg(not(unix))]
#[path = "unsupported.rs"]
mod connection;
// Only its requests are built where no worker can be started.
#[cfg_attr(not(unix), allow(dead_code))]
mod protocol;
#[cfg(unix)]
pub mod worker;

use std::borrow::Cow;
use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use crate::setup::OptionNames;
use fmi_import::{Error, ErrorKind, Fmu, PythonPreload, Result};

use connection::Connection;

/// How long a worker gets to free its instances and exit before it is killed.
const FREE_GRACE: Duration = Duration::from_secs(5);
pub use protocol::Link;
use protocol::{Array, Read, ReadKind, Reply, Request, receive, send};

/// How a worker process is started: `program`, then `args`, then the worker's own flags
/// (`--python`, `--verbose`, `--solver`, `--rtol`, `--atol`).
#[derive(Debug, Clone)]
pub struct WorkerProgram {
    /// The program to run.
    pub program: std::path::PathBuf,
    /// Its arguments before the worker's flags.
    pub args: Vec<String>,
}

/// What `--python` of a worker calls each way of treating libpython.
const PYTHON_PRELOADS: [(&str, PythonPreload); 3] = [
    ("auto", PythonPreload::Automatic),
    ("always", PythonPreload::Always),
    ("never", PythonPreload::Never),
];

/// The import options a worker's `flags` ask for: those [`Isolation::worker_flags`] writes
/// (`cosim worker`, and the Python package's worker, read them here).
pub fn worker_options(flags: &[String]) -> std::result::Result<fmi_import::Options, String> {
    let (python, verbose, solver) = read_worker_flags(flags)?;
    Ok(fmi_import::Options {
        solver,
        ..crate::options::import_options(python, verbose)
    })
}

/// How to treat libpython, whether to print every FMU message and the Model Exchange solver,
/// as a worker's `flags` say.
fn read_worker_flags(
    flags: &[String],
) -> std::result::Result<(PythonPreload, bool, fmi_import::me::Solver), String> {
    let (mut python, mut verbose) = (PythonPreload::Automatic, false);
    let mut solver = fmi_import::me::Solver::default();
    let mut rest = flags.iter();
    let number = |flag: &str, value: Option<&String>| {
        value
            .and_then(|v| v.parse::<f64>().ok())
            .ok_or_else(|| format!("worker: {flag} needs a number"))
    };
    while let Some(flag) = rest.next() {
        match flag.as_str() {
            "--verbose" => verbose = true,
            "--python" => {
                let name = rest.next().map(String::as_str);
                python = PYTHON_PRELOADS
                    .iter()
                    .find(|(n, _)| Some(*n) == name)
                    .map(|(_, p)| *p)
                    .ok_or("worker: --python takes auto, always or never")?;
            }
            "--solver" => {
                solver.method = rest
                    .next()
                    .and_then(|name| fmi_import::Method::named(name))
                    .ok_or("worker: --solver takes bdf or adams")?;
            }
            "--rtol" => solver.rtol = Some(number("--rtol", rest.next())?),
            "--atol" => solver.atol = Some(number("--atol", rest.next())?),
            other => {
                return Err(format!(
                    "worker: unknown flag {:?} (a master starts its workers, not a user)",
                    fmi_import::text::cap(other)
                ));
            }
        }
    }
    Ok((python, verbose, solver))
}

/// Which components run isolated, and how long one of their calls may take.
#[derive(Clone)]
pub struct Isolation {
    /// Component names, or `all`: each in a worker of its own.
    pub components: Vec<String>,
    /// Groups of component names (or `all`), each group in one worker.
    pub groups: Vec<Vec<String>>,
    /// A call that takes longer stops the worker and the run.
    pub call_timeout: Option<Duration>,
    /// How messages name the isolation options (the caller's words: flags, or keywords).
    pub names: OptionNames,
    /// How a worker is started (`None`: this program's `worker` command).
    pub worker: Option<WorkerProgram>,
    /// How the worker treats libpython.
    pub python: PythonPreload,
    /// Whether the worker prints every FMU message.
    pub verbose: bool,
    /// How a Model Exchange FMU is integrated in the worker.
    pub solver: fmi_import::me::Solver,
    /// The run's interrupt flag (a signal number, 0 for none): a wait for a worker ends when
    /// it is set, as a step in this process would.
    pub interrupt: Option<&'static AtomicUsize>,
}

impl Default for Isolation {
    fn default() -> Isolation {
        Isolation {
            components: Vec::new(),
            groups: Vec::new(),
            call_timeout: None,
            names: OptionNames::FIELDS,
            worker: None,
            python: PythonPreload::default(),
            verbose: false,
            solver: fmi_import::me::Solver::default(),
            interrupt: None,
        }
    }
}

impl Isolation {
    /// The flags its workers start with, which [`worker_options`] reads back: how they treat
    /// libpython, whether they print every FMU message, how they integrate Model Exchange.
    #[cfg_attr(not(unix), allow(dead_code))]
    fn worker_flags(&self) -> Vec<String> {
        let python = PYTHON_PRELOADS.iter().find(|(_, p)| *p == self.python);
        let mut flags = vec![
            "--python".to_string(),
            python.map_or("auto", |(n, _)| n).to_string(),
        ];
        if self.verbose {
            flags.push("--verbose".into());
        }
        flags.extend(["--solver".to_string(), self.solver.method.name().to_string()]);
        for (flag, value) in [("--rtol", self.solver.rtol), ("--atol", self.solver.atol)] {
            if let Some(value) = value {
                flags.extend([flag.to_string(), value.to_string()]);
            }
        }
        flags
    }

    /// Whether any component runs in a worker.
    pub fn isolates_any(&self) -> bool {
        !self.components.is_empty() || !self.groups.is_empty()
    }

    /// Whether component `name` runs in a worker.
    pub fn applies_to(&self, name: &str) -> bool {
        self.group_of(name).is_some() || self.components.iter().any(|c| c == "all" || c == name)
    }

    /// The group component `name` belongs to (the first that names it).
    fn group_of(&self, name: &str) -> Option<usize> {
        self.groups
            .iter()
            .position(|g| g.iter().any(|c| c == "all" || c == name))
    }
}

/// The environment variable that tells a worker its master's process id.
pub const MASTER_PID: &str = "COSIM_MASTER_PID";

/// The workers of one run's groups, started by their first member.
#[derive(Default)]
pub struct Workers {
    groups: Vec<(usize, Arc<Mutex<Connection>>)>,
}

impl Workers {
    /// The worker component `name` runs in: its group's, or a new one of its own.
    fn for_component(&mut self, name: &str, isolation: &Isolation) -> Result<Arc<Mutex<Connection>>> {
        let Some(group) = isolation.group_of(name) else {
            return Ok(Arc::new(Mutex::new(Connection::spawn(name, isolation)?)));
        };
        if let Some((_, worker)) = self.groups.iter().find(|(g, _)| *g == group) {
            return Ok(worker.clone());
        }
        let worker = Arc::new(Mutex::new(Connection::spawn(name, isolation)?));
        self.groups.push((group, worker.clone()));
        Ok(worker)
    }
}

/// The master's end of one isolated instance.
pub struct Proxy {
    name: String,
    /// Its index among its worker's instances.
    index: u32,
    worker: Arc<Mutex<Connection>>,
    /// The requests not yet published, as frames.
    batch: Vec<u8>,
    /// The functions whose replies are still to be read, oldest first.
    posted: Vec<&'static str>,
    /// The reads that follow a step, so that a step with its reads is one round trip.
    foreseen: Foreseen,
}

/// The reads the master makes after a step, learned from the steps before: sent with a step
/// (only when they change: the worker keeps them), answered with it, and taken in order.
#[derive(Default)]
struct Foreseen {
    /// The reads sent with the last step.
    reads: Vec<Read>,
    /// The frames of their replies, as they came after the step, and where each ends (kept
    /// from step to step, so that taking them allocates nothing).
    replies: Vec<u8>,
    ends: Vec<usize>,
    /// How many of them were asked for since, in order.
    matched: usize,
    /// The reads made since the step once they left `reads` (otherwise `reads[..matched]`).
    diverged: Option<Vec<Read>>,
    /// Whether reads are still being recorded (until another call follows the step).
    recording: bool,
}

impl Proxy {
    /// Instantiates `fmu` as `name` in its worker (started here unless its group's is running).
    pub fn spawn(fmu: &Fmu, name: &str, isolation: &Isolation, workers: &mut Workers) -> Result<Proxy> {
        let worker = workers.for_component(name, isolation)?;
        let index = {
            let mut connection = lock(&worker);
            connection.names.push(name.to_string());
            (connection.names.len() - 1) as u32
        };
        let mut proxy = Proxy {
            name: name.to_string(),
            index,
            worker,
            batch: Vec::new(),
            posted: Vec::new(),
            foreseen: Foreseen::default(),
        };
        proxy.call(&Request::Instantiate {
            name: Cow::Borrowed(name),
            root: Cow::Borrowed(fmu.root().as_os_str().as_encoded_bytes()),
            shown: Cow::Borrowed(fmu.shown()),
            model_exchange: fmu.interface() == fmi_import::Interface::ModelExchange,
        })?;
        Ok(proxy)
    }

    /// Which worker it runs in (the same number for the members of one group).
    pub fn worker_id(&self) -> usize {
        Arc::as_ptr(&self.worker) as usize
    }

    /// Its index among its worker's instances, which a [`Link`] names.
    pub fn index(&self) -> u32 {
        self.index
    }

    /// Sends a request whose reply is only a status without waiting for it: a setter's error
    /// comes back with the next call (one round trip per step instead of three).
    fn post(&mut self, request: &Request<'_>) -> Result<()> {
        lock(&self.worker).check_alive()?;
        self.foreseen.recording = false;
        self.queue(request)?;
        self.posted.push(request.function());
        Ok(())
    }

    /// Adds `request` to the batch to publish.
    fn queue(&mut self, request: &Request<'_>) -> Result<()> {
        send(&mut self.batch, &(self.index, request)).map_err(|e| {
            Error::new(
                ErrorKind::Usage,
                format!(
                    "{}: {} cannot be sent to its worker ({e})",
                    self.name,
                    request.function()
                ),
            )
        })
    }

    /// One request and its reply, after the replies to what was posted; a failed call comes
    /// back as the FMU's error, a dead or silent worker as a Fatal error saying what happened.
    fn call(&mut self, request: &Request<'_>) -> Result<Reply<'static>> {
        self.foreseen.recording = false;
        self.queue(request)?;
        self.flush(request.function())
    }

    /// Publishes the batch, the last request of which is `function`, and reads the replies.
    fn flush(&mut self, function: &'static str) -> Result<Reply<'static>> {
        let worker = self.worker.clone();
        let mut connection = lock(&worker);
        if !connection.pending.is_empty() {
            self.batch.clear();
            return Err(Error::new(
                ErrorKind::Usage,
                format!("{}: {function} while a step of its worker is pending", self.name),
            ));
        }
        let exchanged = connection.exchange(&self.batch, &self.name, function);
        self.batch.clear();
        exchanged?;
        self.replies(&mut connection, function)
    }

    /// This instance's replies in the connection's batch: those to what was posted, then the
    /// one to `function` (after a step, with the replies to its reads kept as they came).
    fn replies(&mut self, connection: &mut Connection, function: &'static str) -> Result<Reply<'static>> {
        let mut first_failure = None;
        // Taken and given back emptied, so that posting the next step's setters allocates nothing.
        let mut posted = std::mem::take(&mut self.posted);
        for &function in &posted {
            if let Reply::Failed(e) = connection.reply(&self.name, function)?
                && first_failure.is_none()
            {
                first_failure = Some(e);
            }
        }
        posted.clear();
        self.posted = posted;
        let reply = connection.reply(&self.name, function)?.into_owned();
        // Only a step's reply has frames after it (any other that says so is out of turn).
        if let Reply::Stepped(reads) = reply
            && function == Request::DO_STEP
        {
            let foreseen = &mut self.foreseen;
            connection.take_frames(
                reads,
                &self.name,
                function,
                &mut foreseen.replies,
                &mut foreseen.ends,
            )?;
        }
        match (first_failure, reply) {
            (Some(e), _) | (None, Reply::Failed(e)) => Err(e.into()),
            (None, reply) => Ok(reply),
        }
    }

    fn done(&mut self, request: &Request<'_>) -> Result<()> {
        self.call(request).map(drop)
    }

    fn unexpected(&self, reply: &Reply<'_>) -> Error {
        Error::new(
            ErrorKind::Usage,
            format!("{}: its worker answered out of turn ({reply:?})", self.name),
        )
    }

    /// `fmi2SetupExperiment` in the worker.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        self.done(&Request::SetupExperiment { start, stop })
    }

    /// `fmi2EnterInitializationMode` in the worker.
    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        self.done(&Request::EnterInitializationMode)
    }

    /// `fmi2ExitInitializationMode` in the worker.
    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        self.done(&Request::ExitInitializationMode)
    }

    /// `fmi2GetReal` in the worker.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        self.read(ReadKind::Real, vrs, |r| match r {
            Reply::Reals(values) => values.copy_to(out).then_some(()),
            _ => None,
        })
    }

    /// `fmi2GetInteger` in the worker.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        self.read(ReadKind::Integer, vrs, |r| match r {
            Reply::Integers(values) => values.copy_to(out).then_some(()),
            _ => None,
        })
    }

    /// `fmi2GetBoolean` in the worker.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<()> {
        self.read(ReadKind::Boolean, vrs, |r| match r {
            Reply::Booleans(values) if values.len() == out.len() => {
                out.copy_from_slice(values);
                Some(())
            }
            _ => None,
        })
    }

    /// `fmi2GetString` in the worker.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        self.read(ReadKind::String, vrs, |r| match r {
            Reply::Strings(values) if values.len() == vrs.len() => Some(values.clone()),
            _ => None,
        })
    }

    /// `fmi2SetReal`, posted.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        self.post(&Request::SetReal(Array::of(vrs), Array::of(values)))
    }

    /// `fmi2SetReal`, posted, with the values `links` name read in the worker when it comes.
    pub fn set_real_linked(&mut self, vrs: &[u32], values: &[f64], links: &[Link]) -> Result<()> {
        self.post(&Request::SetRealLinked(
            Array::of(vrs),
            Array::of(values),
            Cow::Borrowed(links),
        ))
    }

    /// `fmi2SetInteger`, posted.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        self.post(&Request::SetInteger(Array::of(vrs), Array::of(values)))
    }

    /// `fmi2SetBoolean`, posted.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        self.post(&Request::SetBoolean(Array::of(vrs), Cow::Borrowed(values)))
    }

    /// `fmi2SetString`, posted.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        let texts = values.iter().map(|&s| Cow::Borrowed(s)).collect();
        self.post(&Request::SetString(Array::of(vrs), texts))
    }

    /// `fmi2DoStep` in the worker, with the reads the master made after the previous step.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        self.queue_step(t, h)?;
        let reply = self.flush(Request::DO_STEP);
        self.stepped(reply)
    }

    /// Starts `fmi2DoStep`: it and the setters before it join the worker's pending batch, to
    /// cross with the steps of the other instances of its group in one round trip. Every
    /// started step is finished with [`Proxy::finish_step`], in the order they were started,
    /// before any other call to the worker.
    pub fn start_step(&mut self, t: f64, h: f64) -> Result<()> {
        self.queue_step(t, h)?;
        let worker = self.worker.clone();
        let mut connection = lock(&worker);
        let alive = connection.check_alive();
        match alive {
            Ok(()) => connection.pending.extend_from_slice(&self.batch),
            Err(_) => self.posted.clear(),
        }
        self.batch.clear();
        alive
    }

    /// The outcome of the step [`Proxy::start_step`] started (the first instance to finish
    /// publishes the pending batch and waits for its replies).
    pub fn finish_step(&mut self) -> Result<()> {
        let worker = self.worker.clone();
        let reply = {
            let mut connection = lock(&worker);
            let mut pending = std::mem::take(&mut connection.pending);
            let exchanged = match pending.is_empty() {
                true => connection.check_alive(),
                false => connection.exchange(&pending, &self.name, Request::DO_STEP),
            };
            // Given back emptied: the next step's batch fills the same buffer.
            pending.clear();
            connection.pending = pending;
            exchanged.and_then(|()| self.replies(&mut connection, Request::DO_STEP))
        };
        self.stepped(reply)
    }

    /// Queues `fmi2DoStep` with the reads learned from the steps before, sent if they changed.
    fn queue_step(&mut self, t: f64, h: f64) -> Result<()> {
        let foreseen = &mut self.foreseen;
        let changed = match foreseen.diverged.take() {
            Some(reads) => {
                foreseen.reads = reads;
                true
            }
            None => {
                let changed = foreseen.matched != foreseen.reads.len();
                foreseen.reads.truncate(foreseen.matched);
                changed
            }
        };
        let reads = std::mem::take(&mut foreseen.reads);
        let queued = self.queue(&Request::DoStep {
            t,
            h,
            then: changed.then_some(Cow::Borrowed(&reads)),
        });
        let foreseen = &mut self.foreseen;
        foreseen.reads = reads;
        foreseen.replies.clear();
        foreseen.ends.clear();
        foreseen.matched = 0;
        foreseen.recording = false;
        queued
    }

    /// After a step: its reads' replies came with it.
    fn stepped(&mut self, reply: Result<Reply<'_>>) -> Result<()> {
        match reply? {
            Reply::Stepped(_) => {
                self.foreseen.recording = true;
                Ok(())
            }
            other => Err(self.unexpected(&other)),
        }
    }

    /// A read after a step, its reply handed to `take` (`None`: not the reply asked for): from
    /// the replies that came with the step if it was foreseen, otherwise one round trip (and
    /// remembered for the next step).
    fn read<R>(
        &mut self,
        kind: ReadKind,
        vrs: &[u32],
        take: impl FnOnce(&Reply<'_>) -> Option<R>,
    ) -> Result<R> {
        let foreseen = &mut self.foreseen;
        let next = foreseen.matched;
        if foreseen.recording
            && foreseen.diverged.is_none()
            && next < foreseen.reads.len().min(foreseen.ends.len())
            && foreseen.reads[next].is(kind, vrs)
        {
            foreseen.matched += 1;
            let start = if next == 0 { 0 } else { foreseen.ends[next - 1] };
            let mut frame = &self.foreseen.replies[start..self.foreseen.ends[next]];
            return match receive::<Reply>(&mut frame) {
                Ok(Some(reply)) => self.taken(reply, take),
                _ => Err(lock(&self.worker).garbled(&self.name, kind.function())),
            };
        }
        let recording = foreseen.recording;
        if recording && foreseen.diverged.is_none() {
            foreseen.diverged = Some(foreseen.reads[..next.min(foreseen.reads.len())].to_vec());
        }
        let read = Read::new(kind, vrs);
        let reply = self.call(&read.request())?;
        if recording {
            self.foreseen.recording = true;
            self.foreseen.diverged.get_or_insert_with(Vec::new).push(read);
        }
        self.taken(reply, take)
    }

    /// What `take` makes of a read's `reply`: the FMU's error if the call failed, the worker
    /// answering out of turn if it is not the reply asked for.
    fn taken<R>(&self, reply: Reply<'_>, take: impl FnOnce(&Reply<'_>) -> Option<R>) -> Result<R> {
        match reply {
            Reply::Failed(e) => Err(e.into()),
            reply => take(&reply).ok_or_else(|| self.unexpected(&reply)),
        }
    }

    /// `fmi2GetRealStatus` in the worker.
    pub fn get_real_status(&mut self, kind: i32) -> Result<f64> {
        match self.call(&Request::GetRealStatus(kind))? {
            Reply::Real(value) => Ok(value),
            other => Err(self.unexpected(&other)),
        }
    }

    /// `fmi2GetBooleanStatus` in the worker.
    pub fn get_boolean_status(&mut self, kind: i32) -> Result<bool> {
        match self.call(&Request::GetBooleanStatus(kind))? {
            Reply::Boolean(value) => Ok(value),
            other => Err(self.unexpected(&other)),
        }
    }
}

impl Drop for Proxy {
    /// The worker frees the instance (the worker itself exits when its last instance's proxy,
    /// and so its connection, is dropped).
    fn drop(&mut self) {
        let alive = {
            let mut connection = lock(&self.worker);
            connection.timeout = Some(FREE_GRACE);
            !connection.is_gone()
        };
        if alive {
            let _ = self.call(&Request::Free);
        }
    }
}

/// The connection, even if a thread panicked while holding it (it holds no invariant a panic
/// could break half-way: a broken exchange marks the worker gone).
fn lock(worker: &Mutex<Connection>) -> MutexGuard<'_, Connection> {
    worker.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    use std::path::Path;

    /// This test's name, by which its binary runs it again as a hostile worker.
    #[cfg(unix)]
    const HOSTILE: &str = "isolate::tests::a_worker_s_malformed_replies_are_errors_that_stop_it";

    /// The frame of a reply written by hand: what no honest worker would send.
    #[cfg(unix)]
    fn raw_frame(batch: &mut Vec<u8>, bytes: &[u8]) {
        batch.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        batch.extend_from_slice(bytes);
    }

    /// A worker that answers its instantiation, setters and freeing as an honest one does, and
    /// the rest as `mode` says: `short-array` a Real read with 7 bytes for one value, `no-reads`
    /// anything with a step's promise of 1 000 read replies and none, `noise` anything with a frame
    /// longer than the batch.
    #[cfg(unix)]
    fn serve_hostile(mode: &str) {
        use std::os::fd::AsFd;
        let socket = std::io::stdin().as_fd().try_clone_to_owned().expect("a socket");
        let mut link = shm_link::Link::accept(std::os::unix::net::UnixStream::from(socket)).expect("a link");
        let (mut batch, mut replies) = (Vec::new(), Vec::new());
        while let Ok(shm_link::Waited::Arrived) = link.wait(Duration::from_secs(10)) {
            link.take(&mut batch).expect("a batch");
            replies.clear();
            let mut rest = batch.as_slice();
            let mut exit = false;
            while let Ok(Some((_, request))) = receive::<(u32, Request)>(&mut rest) {
                exit |= matches!(request, Request::Exit);
                match (mode, request) {
                    (
                        _,
                        Request::Instantiate { .. } | Request::SetReal(..) | Request::Free | Request::Exit,
                    ) => send(&mut replies, &Reply::Done).expect("a reply"),
                    ("short-array", _) => raw_frame(&mut replies, &[1, 7, 1, 2, 3, 4, 5, 6, 7]),
                    ("no-reads", _) => send(&mut replies, &Reply::Stepped(1000)).expect("a reply"),
                    _ => replies.extend_from_slice(&[0xff, 0xff, 0xff, 0x0f, 9, 9]),
                }
            }
            link.publish(&replies).expect("published");
            if exit {
                return;
            }
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_worker_s_malformed_replies_are_errors_that_stop_it() {
        let mut args = std::env::args();
        if let Some(mode) = args.find(|a| a == "--").and_then(|_| args.next()) {
            serve_hostile(&mode);
            std::process::exit(0);
        }
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/crasher");
        let fmu = Fmu::described_as(
            fmi_import::Source::Path(&folder),
            "crasher.fmu",
            &fmi_import::Options::default(),
        )
        .expect("the crasher's description");
        let program = std::env::current_exe().expect("this test's binary");
        let worker = |mode: &str| Isolation {
            components: vec!["all".into()],
            call_timeout: Some(Duration::from_secs(20)),
            worker: Some(WorkerProgram {
                program: program.clone(),
                args: [HOSTILE, "--exact", "-q", "--", mode].map(String::from).to_vec(),
            }),
            ..Isolation::default()
        };
        let mut out = [0.0];
        for (mode, expected) in [
            ("short-array", "its worker answered out of turn"),
            (
                "noise",
                "its worker answered fmi2GetReal with a malformed reply; it was stopped",
            ),
        ] {
            let mut proxy =
                Proxy::spawn(&fmu, "h", &worker(mode), &mut Workers::default()).expect("a worker");
            let error = proxy.get_real(&[0], &mut out).expect_err("a malformed reply");
            assert!(error.message().contains(expected), "{mode}: {error}");
        }
        // A step's reply to a read is out of turn; no frames are taken for it.
        let mut proxy =
            Proxy::spawn(&fmu, "h", &worker("no-reads"), &mut Workers::default()).expect("a worker");
        let error = proxy
            .get_real(&[0], &mut out)
            .expect_err("a step's reply to a read");
        assert!(
            error.message().contains("its worker answered out of turn"),
            "{error}"
        );
        let mut proxy =
            Proxy::spawn(&fmu, "h", &worker("no-reads"), &mut Workers::default()).expect("a worker");
        proxy.set_real(&[1], &[0.5]).expect("posted");
        let error = proxy.do_step(0.0, 0.1).expect_err("a step without its reads");
        assert!(
            error
                .message()
                .contains("answered fmi2DoStep with a malformed reply; it was stopped"),
            "{error}"
        );
        let later = proxy.get_real(&[0], &mut out).expect_err("a stopped worker");
        assert!(later.message().contains("malformed reply"), "{later}");
    }

    #[test]
    fn a_worker_reads_back_the_flags_its_master_writes() {
        let isolation = Isolation {
            python: PythonPreload::Never,
            verbose: true,
            solver: fmi_import::me::Solver {
                method: fmi_import::Method::Adams,
                rtol: Some(1e-7),
                atol: Some(2.5e-9),
            },
            ..Isolation::default()
        };
        let read = read_worker_flags(&isolation.worker_flags()).unwrap();
        assert_eq!(read, (PythonPreload::Never, true, isolation.solver));
        let defaults = read_worker_flags(&Isolation::default().worker_flags()).unwrap();
        assert_eq!(
            defaults,
            (PythonPreload::Automatic, false, fmi_import::me::Solver::default())
        );
    }

    #[test]
    fn a_worker_refuses_flags_no_master_writes() {
        let refused = |flags: &[&str]| {
            let flags: Vec<String> = flags.iter().map(|f| f.to_string()).collect();
            read_worker_flags(&flags).unwrap_err()
        };
        assert!(refused(&["--python", "sometimes"]).contains("--python takes auto, always or never"));
        assert!(refused(&["--solver", "rk4"]).contains("--solver takes bdf or adams"));
        assert!(refused(&["--rtol"]).contains("--rtol needs a number"));
        assert!(refused(&["--threads", "2"]).contains("unknown flag \"--threads\""));
    }
}
