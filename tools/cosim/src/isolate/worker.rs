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
use crate::isolate::protocol::{self, Read, ReadKind, Reply, Request, receive, send};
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
        scratch: Scratch::default(),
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
        let (mut exit, mut step_failed) = (false, false);
        replies.clear();
        while !rest.is_empty() {
            let Some((index, request)) = receive::<(u32, Request)>(&mut rest).map_err(lost)? else {
                break;
            };
            exit |= matches!(request, Request::Exit);
            // After a failed step the run ends: the group's members after it in the batch are
            // not stepped (nor set, nor read), as they would not be in the master's process.
            if step_failed && request.moves_values() {
                send(&mut replies, &Reply::Failed((&not_made()).into())).map_err(lost)?;
                continue;
            }
            link.note(crate::isolate::protocol::note(index, request.code()));
            step_failed |= worker
                .answer(index as usize, request, &|what| link.note(what), &mut replies)
                .map_err(lost)?;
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
    scratch: Scratch,
}

/// Buffers kept from call to call, so that a step allocates nothing: the value references and
/// values of a request, and the values read for a reply.
#[derive(Default)]
struct Scratch {
    vrs: Vec<u32>,
    reals: Vec<f64>,
    integers: Vec<i32>,
    out: Outputs,
}

/// The values read for a reply.
#[derive(Default)]
struct Outputs {
    reals: Vec<f64>,
    integers: Vec<i32>,
}

/// One instance, and the reads its master makes after each of its steps.
struct Served {
    instance: Instance,
    reads: Vec<Read>,
}

/// Why a call after a failed step of the same batch was not made.
fn not_made() -> fmi_import::Error {
    usage("not made: a step before it in its worker's batch failed".into())
}

/// A request the worker cannot make sense of.
fn usage(why: String) -> fmi_import::Error {
    fmi_import::Error::new(fmi_import::ErrorKind::Usage, why)
}

/// Instance `index`, unless it was never made or is freed.
fn served(instances: &mut [Option<Served>], index: usize) -> fmi_import::Result<&mut Served> {
    instances
        .get_mut(index)
        .and_then(Option::as_mut)
        .ok_or_else(|| usage(format!("the worker has no instance {index}")))
}

/// The FMU instance of [`served`].
fn instance(instances: &mut [Option<Served>], index: usize) -> fmi_import::Result<&mut Instance> {
    served(instances, index).map(|served| &mut served.instance)
}

/// The values of `array` in `out`, or why not (the master sent a broken array).
fn decode<T: bytemuck::Pod>(array: &protocol::Array<'_, T>, out: &mut Vec<T>) -> fmi_import::Result<()> {
    if array.read_into(out) {
        Ok(())
    } else {
        Err(usage("an array of a broken number of bytes".into()))
    }
}

impl Worker {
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

    /// Answers `request` for instance `index` in `replies`: one reply, or for a step its
    /// status and then one reply per read; `note` tells the master of any other call it makes
    /// on the way (a linked setter's reads), so that a crash there names that call. Whether
    /// it was a step that failed.
    fn answer(
        &mut self,
        index: usize,
        request: Request<'_>,
        note: &dyn Fn(u32),
        replies: &mut Vec<u8>,
    ) -> std::io::Result<bool> {
        if let Request::DoStep { t, h, then } = request {
            return self.step(index, t, h, then, replies);
        }
        let reply = self
            .reply(index, request, note)
            .unwrap_or_else(|e| Reply::Failed((&e).into()));
        send(replies, &reply).map(|()| false)
    }

    /// `fmi2DoStep` of instance `index`, then the reads its master makes after it (`then`
    /// when they changed), each reply a frame of its own after [`Reply::Stepped`]; whether the
    /// step failed.
    fn step(
        &mut self,
        index: usize,
        t: f64,
        h: f64,
        then: Option<Cow<'_, [Read]>>,
        replies: &mut Vec<u8>,
    ) -> std::io::Result<bool> {
        let out = &mut self.scratch.out;
        let served = match served(&mut self.instances, index) {
            Ok(served) => served,
            Err(e) => return send(replies, &Reply::Failed((&e).into())).map(|()| true),
        };
        if let Some(then) = then {
            served.reads = then.into_owned();
        }
        if let Err(e) = served.instance.do_step(t, h, false) {
            return send(replies, &Reply::Failed((&e).into())).map(|()| true);
        }
        send(replies, &Reply::Stepped(served.reads.len() as u32))?;
        for r in &served.reads {
            let (kind, vrs) = r.parts();
            let reply =
                read(&mut served.instance, kind, vrs, out).unwrap_or_else(|e| Reply::Failed((&e).into()));
            send(replies, &reply)?;
        }
        Ok(false)
    }

    /// The reply to any request but a step.
    fn reply(
        &mut self,
        index: usize,
        request: Request<'_>,
        note: &dyn Fn(u32),
    ) -> fmi_import::Result<Reply<'_>> {
        let done = |_| Reply::Done;
        let noted = protocol::note(index as u32, request.code());
        if let Request::Instantiate {
            name,
            root,
            shown,
            model_exchange,
        } = &request
        {
            if index != self.instances.len() {
                return Err(usage(format!("instance {index} asked for out of order")));
            }
            self.instantiate(name, root, shown, *model_exchange)?;
            return Ok(Reply::Done);
        }
        let instances = &mut self.instances;
        let Scratch {
            vrs,
            reals,
            integers,
            out,
        } = &mut self.scratch;
        if let Some((kind, wanted)) = request.read() {
            decode(wanted, vrs)?;
            return read(instance(instances, index)?, kind, vrs, out);
        }
        Ok(match request {
            // Steps and instantiations are answered before, and so are the getters above.
            Request::Instantiate { .. }
            | Request::DoStep { .. }
            | Request::GetReal(_)
            | Request::GetInteger(_)
            | Request::GetBoolean(_)
            | Request::GetString(_) => {
                return Err(usage(format!("{} out of place", request.function())));
            }
            Request::SetupExperiment { start, stop } => instance(instances, index)?
                .setup_experiment(None, start, stop)
                .map(done)?,
            Request::EnterInitializationMode => instance(instances, index)?
                .enter_initialization_mode()
                .map(done)?,
            Request::ExitInitializationMode => {
                instance(instances, index)?.exit_initialization_mode().map(done)?
            }
            Request::SetReal(to, values) => {
                decode(&to, vrs)?;
                decode(&values, reals)?;
                instance(instances, index)?.set_real(vrs, reals).map(done)?
            }
            Request::SetInteger(to, values) => {
                decode(&to, vrs)?;
                decode(&values, integers)?;
                instance(instances, index)?.set_integer(vrs, integers).map(done)?
            }
            Request::SetBoolean(to, values) => {
                decode(&to, vrs)?;
                instance(instances, index)?.set_boolean(vrs, &values).map(done)?
            }
            Request::SetRealLinked(to, values, links) => {
                decode(&to, vrs)?;
                decode(&values, reals)?;
                for link in links.iter() {
                    let mut x = [0.0];
                    note(protocol::note(link.from, Request::GET_REAL));
                    instance(instances, link.from as usize)?.get_real(&[link.vr], &mut x)?;
                    let slot = reals.get_mut(link.at as usize).ok_or_else(|| {
                        usage(format!("a linked value at {} of {} values", link.at, vrs.len()))
                    })?;
                    // The master's own arithmetic, so that the bits agree.
                    *slot = match link.linear {
                        Some((factor, offset)) => Transform::Linear { factor, offset }.real(x[0]),
                        None => x[0],
                    };
                }
                note(noted);
                instance(instances, index)?.set_real(vrs, reals).map(done)?
            }
            Request::SetString(to, values) => {
                decode(&to, vrs)?;
                let texts: Vec<&str> = values.iter().map(Cow::as_ref).collect();
                instance(instances, index)?.set_string(vrs, &texts).map(done)?
            }
            Request::GetRealStatus(kind) => Reply::Real(instance(instances, index)?.get_real_status(kind)?),
            Request::GetBooleanStatus(kind) => {
                Reply::Boolean(instance(instances, index)?.get_boolean_status(kind)?)
            }
            Request::Free => {
                if let Some(slot) = instances.get_mut(index) {
                    *slot = None;
                }
                Reply::Done
            }
            Request::Exit => {
                instances.clear();
                Reply::Done
            }
        })
    }
}

/// The values of `vrs` of type `kind` that `instance` gives, as a reply borrowing `out`.
fn read<'o>(
    instance: &mut Instance,
    kind: ReadKind,
    vrs: &[u32],
    out: &'o mut Outputs,
) -> fmi_import::Result<Reply<'o>> {
    Ok(match kind {
        ReadKind::Real => {
            out.reals.clear();
            out.reals.resize(vrs.len(), 0.0);
            instance.get_real(vrs, &mut out.reals)?;
            Reply::Reals(protocol::Array::of(&out.reals))
        }
        ReadKind::Integer => {
            out.integers.clear();
            out.integers.resize(vrs.len(), 0);
            instance.get_integer(vrs, &mut out.integers)?;
            Reply::Integers(protocol::Array::of(&out.integers))
        }
        ReadKind::Boolean => {
            let mut values = vec![false; vrs.len()];
            instance.get_boolean(vrs, &mut values)?;
            Reply::Booleans(values)
        }
        ReadKind::String => Reply::Strings(instance.get_string(vrs)?),
    })
}
