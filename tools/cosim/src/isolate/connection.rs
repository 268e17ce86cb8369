//! One `cosim worker` process and the link to it: started once, shared by the proxies of the
//! instances it holds (one, or a group's), and stopped when the last of them is dropped. A
//! call publishes a proxy's batch of requests and waits for the batch of replies, watching the
//! interrupt flag, the call timeout and whether the worker is alive.

use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::os::unix::process::ExitStatusExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use fmi_import::{Error, ErrorKind, Result, Status};
use shm_link::{Link, Waited};

use super::protocol::{Reply, Request, frame_length, receive, send};
use super::{FREE_GRACE, Isolation, MASTER_PID};

/// How often a wait for a worker looks at the interrupt flag and whether the worker is alive.
const POLL: Duration = Duration::from_millis(10);

/// The master's end of one worker process.
pub(super) struct Connection {
    child: Child,
    link: Link,
    /// How long a call may take.
    pub(super) timeout: Option<Duration>,
    /// How messages name the option that set it.
    timeout_option: &'static str,
    interrupt: Option<&'static std::sync::atomic::AtomicUsize>,
    /// Why the worker is gone, once it is: every later call of every instance gets it.
    gone: Option<String>,
    /// The last batch of replies, and where its next frame starts.
    replies: Vec<u8>,
    next_reply: usize,
    /// The requests of several instances' steps, to publish as one batch (see
    /// `Proxy::start_step`).
    pub(super) pending: Vec<u8>,
    /// The components of its instances, by index (the next one's index is its length).
    pub(super) names: Vec<String>,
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

impl Connection {
    /// Starts a worker for the component `name` (the first of its group).
    pub(super) fn spawn(name: &str, isolation: &Isolation) -> Result<Connection> {
        let failed = |why: String| {
            Error::new(
                ErrorKind::Library,
                format!("{name}: cannot start its worker process: {why}"),
            )
        };
        let (ours, theirs) = UnixStream::pair().map_err(|e| failed(e.to_string()))?;
        let mut command = match &isolation.worker {
            Some(worker) => {
                let mut command = Command::new(&worker.program);
                command.args(&worker.args);
                command
            }
            None => {
                let exe = std::env::current_exe().map_err(|e| failed(e.to_string()))?;
                let mut command = Command::new(exe);
                command.arg("worker");
                command
            }
        };
        command
            .args(isolation.worker_flags())
            .env(MASTER_PID, std::process::id().to_string())
            .stdin(Stdio::from(OwnedFd::from(theirs)));
        let mut child = command.spawn().map_err(|e| failed(e.to_string()))?;
        // The command holds the worker's end of the socket: without dropping it, a worker that
        // dies would never be seen to close it.
        drop(command);
        let link = ours
            .set_read_timeout(isolation.call_timeout)
            .and_then(|()| Link::create(ours));
        let link = match link {
            Ok(link) => link,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(failed(format!("cannot share memory with it ({e})")));
            }
        };
        Ok(Connection {
            child,
            link,
            timeout: isolation.call_timeout,
            timeout_option: isolation.names.call_timeout,
            interrupt: isolation.interrupt,
            gone: None,
            replies: Vec::new(),
            next_reply: 0,
            pending: Vec::new(),
            names: Vec::new(),
        })
    }

    /// An error if the worker is gone.
    pub(super) fn check_alive(&self) -> Result<()> {
        match &self.gone {
            Some(why) => Err(Error::new(ErrorKind::Call(Status::Fatal), why.clone())),
            None => Ok(()),
        }
    }

    /// Publishes `batch` (the requests of component `name`, the last of them `function`) and
    /// waits for the batch of replies, in [`Connection::replies`].
    pub(super) fn exchange(&mut self, batch: &[u8], name: &str, function: &'static str) -> Result<()> {
        self.check_alive()?;
        if self.link.publish(batch).is_err() {
            return Err(self.lost(name, function, None));
        }
        let started = Instant::now();
        loop {
            let slice = self
                .timeout
                .map_or(POLL, |t| t.saturating_sub(started.elapsed()).min(POLL));
            match self.link.wait(slice) {
                Ok(Waited::Arrived) => break,
                Ok(Waited::TimedOut) => {}
                Err(_) => return Err(self.lost(name, function, None)),
            }
            if let Some(signal) = self
                .interrupt
                .map(|f| f.load(Ordering::Relaxed))
                .filter(|&s| s != 0)
            {
                let _ = self.child.kill();
                let _ = self.child.wait();
                let why = format!(
                    "interrupted (signal {signal}) while {name} was in {function}; its worker was stopped"
                );
                self.gone = Some(why.clone());
                return Err(Error::new(ErrorKind::Call(Status::Fatal), why));
            }
            if !matches!(self.child.try_wait(), Ok(None)) {
                return Err(self.lost(name, function, None));
            }
            if self.timeout.is_some_and(|t| started.elapsed() >= t) {
                return Err(self.lost(name, function, Some(started.elapsed())));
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
                Err(self.lost(name, function, Some(started.elapsed())))
            }
            Err(_) => Err(self.garbled(name, function)),
        }
    }

    /// The worker is gone (or silent for `waited`) during `name`'s `function`: stop it and say
    /// why, naming the instance and the call the worker noted it was in, if it noted one.
    pub(super) fn lost(&mut self, name: &str, function: &str, waited: Option<Duration>) -> Error {
        let (index, noted) = super::protocol::noted(self.link.noted());
        let (name, function) = match (self.names.get(index), noted) {
            (Some(noted_name), Some(noted_function)) => (noted_name.clone(), noted_function),
            _ => (name.to_string(), function),
        };
        let why = match waited {
            Some(waited) => {
                let _ = self.child.kill();
                let _ = self.child.wait();
                format!(
                    "{name} did not return from {function} within {} s ({}); its worker was stopped",
                    self.timeout.unwrap_or(waited).as_secs_f64(),
                    self.timeout_option
                )
            }
            None => {
                let status = self.exit_status();
                format!("{name} {status} in {function}")
            }
        };
        self.gone = Some(why.clone());
        Error::new(ErrorKind::Call(Status::Fatal), why)
    }

    /// The worker answered `name`'s `function` with something that is not the replies asked
    /// for: it is stopped.
    pub(super) fn garbled(&mut self, name: &str, function: &str) -> Error {
        garbled(&mut self.child, &mut self.gone, name, function)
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

    /// Whether the worker is gone.
    pub(super) fn is_gone(&self) -> bool {
        self.gone.is_some()
    }

    /// The next reply of the last batch, which answers `name`'s `function`.
    pub(super) fn reply(&mut self, name: &str, function: &'static str) -> Result<Reply<'_>> {
        let mut rest = &self.replies[self.next_reply.min(self.replies.len())..];
        let before = rest.len();
        match receive::<Reply>(&mut rest) {
            Ok(Some(reply)) => {
                self.next_reply += before - rest.len();
                Ok(reply)
            }
            Ok(None) | Err(_) => Err(garbled(&mut self.child, &mut self.gone, name, function)),
        }
    }

    /// The next `count` frames of the last batch (the replies to the reads of `name`'s step,
    /// the call `function`), copied as they are into `frames`, where each ends into `ends`.
    pub(super) fn take_frames(
        &mut self,
        count: u32,
        name: &str,
        function: &str,
        frames: &mut Vec<u8>,
        ends: &mut Vec<usize>,
    ) -> Result<()> {
        for _ in 0..count {
            let rest = &self.replies[self.next_reply.min(self.replies.len())..];
            let Ok(length) = frame_length(rest) else {
                return Err(self.garbled(name, function));
            };
            frames.extend_from_slice(&rest[..length]);
            ends.push(frames.len());
            self.next_reply += length;
        }
        Ok(())
    }
}

/// Stops the worker `child` that answered `name`'s `function` with something that is not the
/// replies asked for, and says so (kept in `gone` for every later call).
fn garbled(child: &mut Child, gone: &mut Option<String>, name: &str, function: &str) -> Error {
    let _ = child.kill();
    let _ = child.wait();
    let why = format!("{name}: its worker answered {function} with a malformed reply; it was stopped");
    *gone = Some(why.clone());
    Error::new(ErrorKind::Call(Status::Fatal), why)
}

impl Drop for Connection {
    /// The worker exits when told; one that does not within the grace time is killed.
    fn drop(&mut self) {
        if self.gone.is_none() {
            let _ = self.link.socket().set_read_timeout(Some(FREE_GRACE));
            self.timeout = Some(FREE_GRACE);
            let mut batch = Vec::new();
            if send(&mut batch, &(u32::MAX, Request::Exit)).is_ok() {
                let _ = self.exchange(&batch, "the worker", "exit");
            }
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
