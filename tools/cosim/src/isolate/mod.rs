//! Isolation mode: a component's FMU runs in a `cosim worker` child process. Its FMI calls cross
//! as batches of requests and replies through a region of shared memory ([`shm_link`]): the
//! setters the master posts travel with the next call that needs an answer, and a step carries
//! the reads that followed the previous one, so a step is one round trip. A Unix socket beside
//! the region carries the region itself at start-up and any batch too large for it. A crash, an
//! `exit` or a hang of the FMU ends only the worker; the master reports it in one line and
//! keeps its rows.

mod protocol;
pub mod worker;

use std::borrow::Cow;
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::os::unix::process::ExitStatusExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use fmi_import::{Error, ErrorKind, Fmu, PythonPreload, Result, Status};

use protocol::{Read, Reply, Request, receive, send};
use shm_link::{Link, Waited};

/// Which components run isolated, and how long one of their calls may take.
#[derive(Clone, Default)]
pub struct Isolation {
    /// Component names, or `all`.
    pub components: Vec<String>,
    /// A call that takes longer stops the worker and the run.
    pub call_timeout: Option<Duration>,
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

impl Isolation {
    /// Whether component `name` runs in a worker.
    pub fn applies_to(&self, name: &str) -> bool {
        self.components.iter().any(|c| c == "all" || c == name)
    }
}

/// How often a wait for a worker looks at the interrupt flag and whether the worker is alive.
const POLL: Duration = Duration::from_millis(10);

/// The environment variable that tells a worker its master's process id.
pub const MASTER_PID: &str = "COSIM_MASTER_PID";

/// How long a worker gets to free its instance and exit before it is killed.
const FREE_GRACE: Duration = Duration::from_secs(5);

/// The master's end of one isolated instance.
pub struct Proxy {
    name: String,
    child: Child,
    link: Link,
    /// The requests not yet published, as frames.
    batch: Vec<u8>,
    /// The last batch of replies, and where its next frame starts.
    replies: Vec<u8>,
    next_reply: usize,
    sent: Vec<u8>,
    received: Vec<u8>,
    /// How long a call may take.
    timeout: Option<Duration>,
    /// The run's interrupt flag.
    interrupt: Option<&'static AtomicUsize>,
    /// The functions whose replies are still to be read, oldest first.
    posted: Vec<&'static str>,
    /// Why the worker is gone, once it is.
    gone: Option<String>,
    /// The reads made since the last step: sent with the next step, so that a step with its
    /// reads is one round trip.
    reads_after_step: Vec<Read>,
    /// Whether reads are still being recorded (until another call follows the step).
    recording: bool,
    /// Replies to the reads sent with the last step, not yet asked for.
    prefetched: std::collections::VecDeque<(Read, Reply)>,
}

fn signal_name(signal: i32) -> String {
    let name = match signal {
        4 => "SIGILL",
        6 => "SIGABRT",
        7 => "SIGBUS",
        8 => "SIGFPE",
        9 => "SIGKILL",
        11 => "SIGSEGV",
        13 => "SIGPIPE",
        15 => "SIGTERM",
        _ => return format!("signal {signal}"),
    };
    name.to_string()
}

fn describe(status: ExitStatus) -> String {
    match (status.signal(), status.code()) {
        (Some(signal), _) => format!("crashed ({})", signal_name(signal)),
        (None, Some(code)) => format!("exited with status {code}"),
        (None, None) => "ended".to_string(),
    }
}

impl Proxy {
    /// Starts a worker for `fmu` and instantiates it there as `name`.
    pub fn spawn(fmu: &Fmu, name: &str, isolation: &Isolation) -> Result<Proxy> {
        let failed = |why: String| {
            Error::new(
                ErrorKind::Library,
                format!("{name}: cannot start its worker process: {why}"),
            )
        };
        let (ours, theirs) = UnixStream::pair().map_err(|e| failed(e.to_string()))?;
        let exe = std::env::current_exe().map_err(|e| failed(e.to_string()))?;
        let python = match isolation.python {
            PythonPreload::Automatic => "auto",
            PythonPreload::Always => "always",
            PythonPreload::Never => "never",
        };
        let mut command = Command::new(exe);
        command
            .arg("worker")
            .arg("--root")
            .arg(fmu.root())
            .arg("--shown")
            .arg(fmu.shown())
            .arg("--python")
            .arg(python)
            .env(MASTER_PID, std::process::id().to_string())
            .stdin(Stdio::from(OwnedFd::from(theirs)));
        if isolation.verbose {
            command.arg("--verbose");
        }
        let solver = &isolation.solver;
        command
            .arg("--interface")
            .arg(fmu.interface().name())
            .arg("--solver")
            .arg(solver.method.name());
        if let Some(rtol) = solver.rtol {
            command.arg("--rtol").arg(rtol.to_string());
        }
        if let Some(atol) = solver.atol {
            command.arg("--atol").arg(atol.to_string());
        }
        let mut child = command.spawn().map_err(|e| failed(e.to_string()))?;
        // The command holds the worker's end of the socket: without dropping it, a worker that
        // dies would never be seen to close it.
        drop(command);
        ours.set_read_timeout(isolation.call_timeout)
            .map_err(|e| failed(e.to_string()))?;
        let link = match Link::create(ours) {
            Ok(link) => link,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(failed(format!("cannot share memory with it ({e})")));
            }
        };
        let mut proxy = Proxy {
            name: name.to_string(),
            child,
            link,
            batch: Vec::new(),
            replies: Vec::new(),
            next_reply: 0,
            sent: Vec::new(),
            received: Vec::new(),
            timeout: isolation.call_timeout,
            interrupt: isolation.interrupt,
            posted: Vec::new(),
            gone: None,
            reads_after_step: Vec::new(),
            recording: false,
            prefetched: Default::default(),
        };
        proxy.call(&Request::Instantiate {
            name: Cow::Borrowed(name),
        })?;
        Ok(proxy)
    }

    fn check_alive(&self) -> Result<()> {
        match &self.gone {
            Some(why) => Err(Error::new(ErrorKind::Call(Status::Fatal), why.clone())),
            None => Ok(()),
        }
    }

    /// Sends a request whose reply is only a status without waiting for it: a setter's error
    /// comes back with the next call (one round trip per step instead of three).
    fn post(&mut self, request: &Request<'_>) -> Result<()> {
        self.check_alive()?;
        self.recording = false;
        self.prefetched.clear();
        self.queue(request)?;
        self.posted.push(request.function());
        Ok(())
    }

    /// Adds `request` to the batch to publish.
    fn queue(&mut self, request: &Request<'_>) -> Result<()> {
        send(&mut self.batch, request, &mut self.sent).map_err(|e| {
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
    fn call(&mut self, request: &Request<'_>) -> Result<Reply> {
        self.check_alive()?;
        self.recording = false;
        self.prefetched.clear();
        self.queue(request)?;
        let published = self.link.publish(&self.batch);
        self.batch.clear();
        if published.is_err() {
            return Err(self.lost(request.function(), None));
        }
        self.wait_for_replies(request.function())?;
        let mut first_failure = None;
        for function in std::mem::take(&mut self.posted) {
            if let Reply::Failed(e) = self.reply(function)?
                && first_failure.is_none()
            {
                first_failure = Some(e);
            }
        }
        let reply = self.reply(request.function())?;
        match (first_failure, reply) {
            (Some(e), _) | (None, Reply::Failed(e)) => Err(e.into()),
            (None, reply) => Ok(reply),
        }
    }

    /// Waits for the batch of replies to the last one published: `Err` when the call outlived
    /// `--call-timeout`, the worker died, or the run was interrupted (the worker is then stopped).
    fn wait_for_replies(&mut self, function: &'static str) -> Result<()> {
        let started = Instant::now();
        loop {
            let slice = self
                .timeout
                .map_or(POLL, |t| t.saturating_sub(started.elapsed()).min(POLL));
            match self.link.wait(slice) {
                Ok(Waited::Arrived) => break,
                Ok(Waited::TimedOut) => {}
                Err(_) => return Err(self.lost(function, None)),
            }
            if let Some(signal) = self
                .interrupt
                .map(|f| f.load(Ordering::Relaxed))
                .filter(|&s| s != 0)
            {
                let _ = self.child.kill();
                let _ = self.child.wait();
                let why = format!(
                    "interrupted (signal {signal}) while {} was in {function}; its worker was stopped",
                    self.name
                );
                self.gone = Some(why.clone());
                return Err(Error::new(ErrorKind::Call(Status::Fatal), why));
            }
            if !matches!(self.child.try_wait(), Ok(None)) {
                return Err(self.lost(function, None));
            }
            if self.timeout.is_some_and(|t| started.elapsed() >= t) {
                return Err(self.lost(function, Some(started.elapsed())));
            }
        }
        self.next_reply = 0;
        match self.link.take(&mut self.replies) {
            Ok(()) => Ok(()),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Err(self.lost(function, Some(started.elapsed())))
            }
            Err(_) => Err(self.garbled(function)),
        }
    }

    /// The next reply of the batch, which answers `function`.
    fn reply(&mut self, function: &'static str) -> Result<Reply> {
        let mut rest = &self.replies[self.next_reply.min(self.replies.len())..];
        let before = rest.len();
        match receive::<Reply>(&mut rest, &mut self.received) {
            Ok(Some(reply)) => {
                self.next_reply += before - rest.len();
                Ok(reply)
            }
            Ok(None) | Err(_) => Err(self.garbled(function)),
        }
    }

    /// The worker answered with something that is not the replies asked for: it is stopped.
    fn garbled(&mut self, function: &str) -> Error {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let why = format!(
            "{}: its worker answered {function} with a malformed reply; it was stopped",
            self.name
        );
        self.gone = Some(why.clone());
        Error::new(ErrorKind::Call(Status::Fatal), why)
    }

    /// The worker is gone (or silent for `waited`): stop it and say why.
    fn lost(&mut self, function: &str, waited: Option<Duration>) -> Error {
        let why = match waited {
            Some(waited) => {
                let _ = self.child.kill();
                let _ = self.child.wait();
                format!(
                    "{} did not return from {function} within {} s (--call-timeout); its worker was stopped",
                    self.name,
                    self.timeout.unwrap_or(waited).as_secs_f64()
                )
            }
            None => {
                let status = self.exit_status();
                format!("{} {status} in {function}", self.name)
            }
        };
        self.gone = Some(why.clone());
        Error::new(ErrorKind::Call(Status::Fatal), why)
    }

    /// How the worker ended, given a second to end if it has not yet (then it is killed).
    fn exit_status(&mut self) -> String {
        let deadline = Instant::now() + Duration::from_secs(1);
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => return describe(status),
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(1)),
                Ok(None) => {
                    let _ = self.child.kill();
                    return match self.child.wait() {
                        Ok(_) => "stopped answering and was stopped".into(),
                        Err(e) => format!("was lost ({e})"),
                    };
                }
                Err(e) => return format!("was lost ({e})"),
            }
        }
    }

    fn done(&mut self, request: &Request<'_>) -> Result<()> {
        self.call(request).map(drop)
    }

    fn unexpected(&self, reply: Reply) -> Error {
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

    /// A read whose reply `values` picks, copied into `out` if it has the right length.
    fn read_into<T: Copy>(
        &mut self,
        read: Read,
        out: &mut [T],
        values: fn(&Reply) -> Option<&[T]>,
    ) -> Result<()> {
        let reply = self.read(read)?;
        match values(&reply) {
            Some(values) if values.len() == out.len() => {
                out.copy_from_slice(values);
                Ok(())
            }
            _ => Err(self.unexpected(reply)),
        }
    }

    /// `fmi2GetReal` in the worker.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        self.read_into(Read::Real(vrs.to_vec()), out, |r| match r {
            Reply::Reals(v) => Some(v),
            _ => None,
        })
    }

    /// `fmi2GetInteger` in the worker.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        self.read_into(Read::Integer(vrs.to_vec()), out, |r| match r {
            Reply::Integers(v) => Some(v),
            _ => None,
        })
    }

    /// `fmi2GetBoolean` in the worker.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<()> {
        self.read_into(Read::Boolean(vrs.to_vec()), out, |r| match r {
            Reply::Booleans(v) => Some(v),
            _ => None,
        })
    }

    /// `fmi2GetString` in the worker.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        match self.read(Read::String(vrs.to_vec()))? {
            Reply::Strings(values) if values.len() == vrs.len() => Ok(values),
            other => Err(self.unexpected(other)),
        }
    }

    /// `fmi2SetReal`, posted.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        self.post(&Request::SetReal(Cow::Borrowed(vrs), Cow::Borrowed(values)))
    }

    /// `fmi2SetInteger`, posted.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        self.post(&Request::SetInteger(Cow::Borrowed(vrs), Cow::Borrowed(values)))
    }

    /// `fmi2SetBoolean`, posted.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        self.post(&Request::SetBoolean(Cow::Borrowed(vrs), Cow::Borrowed(values)))
    }

    /// `fmi2SetString`, posted.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        let texts = values.iter().map(|&s| Cow::Borrowed(s)).collect();
        self.post(&Request::SetString(Cow::Borrowed(vrs), texts))
    }

    /// `fmi2DoStep` in the worker, with the reads the master made after the previous step.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let reads = std::mem::take(&mut self.reads_after_step);
        let reply = self.call(&Request::DoStep {
            t,
            h,
            then: Cow::Borrowed(&reads),
        })?;
        let Reply::Stepped(replies) = reply else {
            return Err(self.unexpected(reply));
        };
        self.prefetched = reads.into_iter().zip(replies).collect();
        self.recording = true;
        Ok(())
    }

    /// A read after a step: from the replies that came with the step if it was foreseen,
    /// otherwise one round trip (and remembered for the next step).
    fn read(&mut self, read: Read) -> Result<Reply> {
        let reply = match self.prefetched.front() {
            Some((foreseen, _)) if *foreseen == read => self.prefetched.pop_front().map(|(_, reply)| reply),
            _ => None,
        };
        let recording = self.recording;
        let reply = match reply {
            Some(Reply::Failed(e)) => return Err(e.into()),
            Some(reply) => reply,
            None => {
                let request = match &read {
                    Read::Real(vrs) => Request::GetReal(Cow::Borrowed(vrs)),
                    Read::Integer(vrs) => Request::GetInteger(Cow::Borrowed(vrs)),
                    Read::Boolean(vrs) => Request::GetBoolean(Cow::Borrowed(vrs)),
                    Read::String(vrs) => Request::GetString(Cow::Borrowed(vrs)),
                };
                self.call(&request)?
            }
        };
        if recording {
            self.recording = true;
            self.reads_after_step.push(read);
        }
        Ok(reply)
    }

    /// `fmi2GetRealStatus` in the worker.
    pub fn get_real_status(&mut self, kind: i32) -> Result<f64> {
        match self.call(&Request::GetRealStatus(kind))? {
            Reply::Real(value) => Ok(value),
            other => Err(self.unexpected(other)),
        }
    }

    /// `fmi2GetBooleanStatus` in the worker.
    pub fn get_boolean_status(&mut self, kind: i32) -> Result<bool> {
        match self.call(&Request::GetBooleanStatus(kind))? {
            Reply::Boolean(value) => Ok(value),
            other => Err(self.unexpected(other)),
        }
    }
}

impl Drop for Proxy {
    /// The worker frees its instance and exits; one that does not within the grace time is killed.
    fn drop(&mut self) {
        if self.gone.is_none() {
            let _ = self.link.socket().set_read_timeout(Some(FREE_GRACE));
            self.timeout = Some(FREE_GRACE);
            let _ = self.call(&Request::Free);
        }
        let deadline = Instant::now() + FREE_GRACE;
        loop {
            match self.child.try_wait() {
                Ok(Some(_)) | Err(_) => return,
                Ok(None) if Instant::now() >= deadline => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    return;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    }
}
