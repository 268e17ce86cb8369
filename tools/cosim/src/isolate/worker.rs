//! `cosim worker`: the child process of an isolated component, or of a group's. It takes the
//! shared region from the socket it was given as standard input, opens the FMUs and makes the
//! instances the master asks for, answers each batch of requests with a batch of replies, and
//! exits when told to or when the master is gone.

use std::borrow::Cow;
use std::os::fd::AsFd;
use std::os::unix::net::UnixStream;
use std::path::Path;

use fmi_import::{Fmu, Instance};

use crate::error::{Error, Result};
use crate::isolate::protocol::{self, Read, Reply, Request, receive, send};
use crate::plan::Transform;

/// Makes the kernel kill this worker when its master dies (however it dies), and ends at
/// once if the master died before that was asked.
fn die_with_master() -> Result<()> {
    use rustix::process::{Signal, getppid, set_parent_process_death_signal};
    set_parent_process_death_signal(Some(Signal::KILL))
        .map_err(|e| Error::Invalid(format!("cosim worker: cannot follow its master ({e})")))?;
    let master = std::env::var(crate::isolate::MASTER_PID).ok();
    let parent = getppid().map(|p| p.as_raw_nonzero().to_string());
    if master.is_some() && master != parent {
        return Err(Error::Invalid("cosim worker: its master is gone".into()));
    }
    Ok(())
}

/// Serves the instances the master asks for, opening their FMUs with `options`, until told to
/// exit or the master is gone.
pub fn serve(options: fmi_import::Options) -> Result<()> {
    die_with_master()?;
    let socket = std::io::stdin()
        .as_fd()
        .try_clone_to_owned()
        .map_err(|e| Error::Invalid(format!("cosim worker: no socket on standard input ({e})")))?;
    let stream = UnixStream::from(socket);
    let mut link = shm_link::Link::accept(stream)
        .map_err(|e| Error::Invalid(format!("cosim worker: no shared region from the master ({e})")))?;
    let mut worker = Worker {
        options,
        fmus: Vec::new(),
        instances: Vec::new(),
    };
    let (mut batch, mut replies) = (Vec::new(), Vec::new());
    let lost = |e: std::io::Error| Error::Invalid(format!("cosim worker: the master is gone ({e})"));
    loop {
        if link.wait(MASTER_CHECK).map_err(lost)? == shm_link::Waited::TimedOut {
            if master_gone(&link) {
                return Ok(());
            }
            continue;
        }
        link.take(&mut batch).map_err(lost)?;
        let mut rest = batch.as_slice();
        let mut exit = false;
        replies.clear();
        while !rest.is_empty() {
            let Some((index, request)) = receive::<(u32, Request)>(&mut rest).map_err(lost)? else {
                break;
            };
            exit |= matches!(request, Request::Exit);
            link.note(crate::isolate::protocol::note(index, request.code()));
            let answer = worker
                .answer(index as usize, request, &|what| link.note(what))
                .unwrap_or_else(|e| Reply::Failed((&e).into()));
            send(&mut replies, &answer).map_err(lost)?;
        }
        link.publish(&replies).map_err(lost)?;
        if exit {
            return Ok(());
        }
    }
}

/// How often an idle worker checks that its master still holds the other end.
const MASTER_CHECK: std::time::Duration = std::time::Duration::from_secs(1);

/// Whether the master closed its end of the socket (it dropped the instance without freeing it).
fn master_gone(link: &shm_link::Link) -> bool {
    let mut fds = [rustix::event::PollFd::new(
        link.socket(),
        rustix::event::PollFlags::IN,
    )];
    match rustix::event::poll(
        &mut fds,
        Some(&rustix::time::Timespec {
            tv_sec: 0,
            tv_nsec: 0,
        }),
    ) {
        Ok(0) => false,
        Ok(_) => fds[0]
            .revents()
            .intersects(rustix::event::PollFlags::HUP | rustix::event::PollFlags::ERR),
        Err(_) => true,
    }
}

/// The worker's FMUs (each opened once, by root and interface) and instances (by index).
struct Worker {
    options: fmi_import::Options,
    // Instances before FMUs: they are freed first.
    instances: Vec<Option<Served>>,
    fmus: Vec<((Vec<u8>, bool), Fmu)>,
}

/// One instance, and the reads its master makes after each of its steps.
struct Served {
    instance: Instance,
    reads: Vec<Read>,
}

impl Worker {
    fn served(&mut self, index: usize) -> fmi_import::Result<&mut Served> {
        self.instances
            .get_mut(index)
            .and_then(Option::as_mut)
            .ok_or_else(|| {
                fmi_import::Error::new(
                    fmi_import::ErrorKind::Usage,
                    format!("the worker has no instance {index}"),
                )
            })
    }

    fn instance(&mut self, index: usize) -> fmi_import::Result<&mut Instance> {
        self.served(index).map(|served| &mut served.instance)
    }

    /// Opens (once) the FMU at `root` and instantiates it as `name` at the next index.
    fn instantiate(
        &mut self,
        name: &str,
        root: &[u8],
        shown: &str,
        model_exchange: bool,
    ) -> fmi_import::Result<()> {
        use std::os::unix::ffi::OsStrExt;
        let key = (root.to_vec(), model_exchange);
        let fmu = match self.fmus.iter().position(|(k, _)| *k == key) {
            Some(i) => &self.fmus[i].1,
            None => {
                let options = fmi_import::Options {
                    interface: if model_exchange {
                        fmi_import::Interface::ModelExchange
                    } else {
                        fmi_import::Interface::CoSimulation
                    },
                    ..self.options.clone()
                };
                let fmu = Fmu::open_as(Path::new(std::ffi::OsStr::from_bytes(root)), shown, &options)?;
                self.fmus.push((key, fmu));
                &self.fmus[self.fmus.len() - 1].1
            }
        };
        let instance = fmu.instantiate(name, false)?;
        self.instances.push(Some(Served {
            instance,
            reads: Vec::new(),
        }));
        Ok(())
    }

    /// The reply to `request` for instance `index`; `note` tells the master of any other call
    /// it makes on the way (a linked setter's reads), so that a crash there names that call.
    fn answer(
        &mut self,
        index: usize,
        request: Request<'_>,
        note: &dyn Fn(u32),
    ) -> fmi_import::Result<Reply> {
        let done = |_| Reply::Done;
        let noted = protocol::note(index as u32, request.code());
        Ok(match request {
            Request::Instantiate {
                name,
                root,
                shown,
                model_exchange,
            } => {
                if index != self.instances.len() {
                    return Err(fmi_import::Error::new(
                        fmi_import::ErrorKind::Usage,
                        format!("instance {index} asked for out of order"),
                    ));
                }
                self.instantiate(&name, &root, &shown, model_exchange)?;
                Reply::Done
            }
            Request::SetupExperiment { start, stop } => self
                .instance(index)?
                .setup_experiment(None, start, stop)
                .map(done)?,
            Request::EnterInitializationMode => {
                self.instance(index)?.enter_initialization_mode().map(done)?
            }
            Request::ExitInitializationMode => self.instance(index)?.exit_initialization_mode().map(done)?,
            Request::GetReal(vrs) => read(self.instance(index)?, &Read::Real(vrs.into_owned()))?,
            Request::GetInteger(vrs) => read(self.instance(index)?, &Read::Integer(vrs.into_owned()))?,
            Request::GetBoolean(vrs) => read(self.instance(index)?, &Read::Boolean(vrs.into_owned()))?,
            Request::GetString(vrs) => read(self.instance(index)?, &Read::String(vrs.into_owned()))?,
            Request::SetReal(vrs, values) => self.instance(index)?.set_real(&vrs, &values).map(done)?,
            Request::SetInteger(vrs, values) => self.instance(index)?.set_integer(&vrs, &values).map(done)?,
            Request::SetBoolean(vrs, values) => self.instance(index)?.set_boolean(&vrs, &values).map(done)?,
            Request::SetRealLinked(vrs, values, links) => {
                let mut values = values.into_owned();
                for link in links.iter() {
                    let mut x = [0.0];
                    note(protocol::note(link.from, Request::GET_REAL));
                    self.instance(link.from as usize)?.get_real(&[link.vr], &mut x)?;
                    let slot = values.get_mut(link.at as usize).ok_or_else(|| {
                        fmi_import::Error::new(
                            fmi_import::ErrorKind::Usage,
                            format!("a linked value at {} of {} values", link.at, vrs.len()),
                        )
                    })?;
                    // The master's own arithmetic, so that the bits agree.
                    *slot = match link.linear {
                        Some((factor, offset)) => Transform::Linear { factor, offset }.real(x[0]),
                        None => x[0],
                    };
                }
                note(noted);
                self.instance(index)?.set_real(&vrs, &values).map(done)?
            }
            Request::SetString(vrs, values) => {
                let texts: Vec<&str> = values.iter().map(Cow::as_ref).collect();
                self.instance(index)?.set_string(&vrs, &texts).map(done)?
            }
            Request::DoStep { t, h, then } => {
                let served = self.served(index)?;
                if let Some(then) = then {
                    served.reads = then.into_owned();
                }
                served.instance.do_step(t, h, false)?;
                let replies = served
                    .reads
                    .iter()
                    .map(|r| read(&mut served.instance, r).unwrap_or_else(|e| Reply::Failed((&e).into())))
                    .collect();
                Reply::Stepped(replies)
            }
            Request::GetRealStatus(kind) => Reply::Real(self.instance(index)?.get_real_status(kind)?),
            Request::GetBooleanStatus(kind) => {
                Reply::Boolean(self.instance(index)?.get_boolean_status(kind)?)
            }
            Request::Free => {
                if let Some(slot) = self.instances.get_mut(index) {
                    *slot = None;
                }
                Reply::Done
            }
            Request::Exit => {
                self.instances.clear();
                Reply::Done
            }
        })
    }
}

/// The values `read` asks of `instance`.
fn read(instance: &mut Instance, read: &Read) -> fmi_import::Result<Reply> {
    Ok(match read {
        Read::Real(vrs) => {
            let mut out = vec![0.0; vrs.len()];
            instance.get_real(vrs, &mut out)?;
            Reply::Reals(out)
        }
        Read::Integer(vrs) => {
            let mut out = vec![0; vrs.len()];
            instance.get_integer(vrs, &mut out)?;
            Reply::Integers(out)
        }
        Read::Boolean(vrs) => {
            let mut out = vec![false; vrs.len()];
            instance.get_boolean(vrs, &mut out)?;
            Reply::Booleans(out)
        }
        Read::String(vrs) => Reply::Strings(instance.get_string(vrs)?),
    })
}
