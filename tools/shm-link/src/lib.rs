//! A link between a master and one worker process: batches of bytes cross in a region of
//! shared memory (a memfd both processes map: it has no name in `/dev/shm`, and the kernel frees
//! it when the last of them exits, however it exits), one buffer per direction. A batch is
//! published by bumping a counter; the other side spins on it for a bounded time, then sleeps
//! on it as a futex, which the publisher wakes only if it sleeps. A batch too large for its
//! buffer goes over the Unix socket the two also share (kept for set-up and liveness). A
//! worker sleeps on its bell (see `bells`), which the worker answering before it rings.
//!
//! Nothing read from the region is trusted: a worker can write anything into it, at any time.
//! Every access is an atomic load or store (no data race, whatever the other side does), a
//! length is checked against the buffer before it is used, and a batch is copied out before it
//! is decoded.
//!
//! Unix only (memfd, futex, `SCM_RIGHTS`): the crate is empty elsewhere.
#![cfg(unix)]

mod bells;
mod mapping;

use std::io::{self, Read, Write};
use std::mem::MaybeUninit;
use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use bells::{Bells, NONE};
use mapping::Mapping;

use rustix::net::{
    RecvAncillaryBuffer, RecvAncillaryMessage, RecvFlags, SendAncillaryBuffer, SendAncillaryMessage,
    SendFlags, recvmsg, sendmsg,
};
use rustix::thread::futex;

/// Each direction's buffer, in bytes (only the pages a batch touches are ever backed).
pub const CAPACITY: usize = 4 << 20;
/// The largest batch that may go over the socket instead.
pub const MAX_OVER_SOCKET: usize = 256 << 20;

const MAGIC: u32 = 0x636f_736c;
const HEADER_WORDS: usize = std::mem::size_of::<Header>() / 8;
const BUFFER_WORDS: usize = CAPACITY / 8;
const SIZE: usize = 8 * (HEADER_WORDS + 2 * BUFFER_WORDS);
/// The length that says "this batch is on the socket".
const ON_THE_SOCKET: u32 = u32::MAX;

/// One direction's control words, in a cache line (pair) of their own, so that the side
/// spinning on one direction is not disturbed by writes to the other.
#[repr(C, align(128))]
struct Lane {
    /// The batches published so far.
    published: AtomicU32,
    /// Whether its receiver sleeps (or is about to) on `published`.
    sleeping: AtomicU32,
    /// The length of its batch.
    length: AtomicU32,
}

/// The region's first bytes, all atomics: per direction (0: to the worker, 1: to the master)
/// its lane, then the magic number.
#[repr(C)]
struct Header {
    lanes: [Lane; 2],
    /// What the worker is doing, as it last noted (see [`Link::note`]).
    note: Note,
    magic: AtomicU32,
    /// The worker's slot among its master's bells, or `NONE`.
    bell: AtomicU32,
}

/// A word the worker writes and the master reads only after something went wrong, in a cache
/// line of its own so that writing it never contends with the lanes' counters.
#[repr(C, align(128))]
struct Note(AtomicU32);

/// Which end of the link this process holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The master: publishes requests, receives replies.
    Master,
    /// The worker: receives requests, publishes replies.
    Worker,
}

impl End {
    /// The direction this end receives.
    fn inbox(self) -> usize {
        match self {
            End::Master => 1,
            End::Worker => 0,
        }
    }

    /// How long this end spins, at most, before it sleeps: the master waits on one FMU call and
    /// has nothing else to do; a worker waits for the master's whole step, during which other
    /// processes need the cores.
    fn max_spin(self) -> Duration {
        match self {
            End::Master => Duration::from_micros(200),
            End::Worker => Duration::from_micros(20),
        }
    }

    /// The longest wait after which this end still spins next time. The master keeps
    /// spinning for answers a few times slower than its spin (waking up from the futex adds
    /// tens of microseconds on a virtual machine). A worker spins only while its spin catches
    /// the next batch: among several workers taking turns, one whose next request comes only
    /// after the others' would spin for nothing on the core the next worker needs.
    fn spins_after(self) -> Duration {
        match self {
            End::Master => 4 * self.max_spin(),
            End::Worker => self.max_spin(),
        }
    }
}

/// After how many waits without spinning an end tries spinning again, in case the other side
/// got faster.
const PROBE_EVERY: u32 = 64;

/// How long a worker woken by its bell with no batch yet spins for the batch the master is
/// about to publish (a microsecond or two after the answer that rang it).
const NUDGED_SPIN: Duration = Duration::from_micros(20);

/// How long the master waits for a worker that the worker before it is about to nudge to wake
/// up before it rings the worker's bell itself. Ringing at once, while the nudged worker is still
/// waking up, cost a round trip about 3 us more on a virtual machine (measured with seven echo
/// processes: 8.6 us against 5.7); the nudged worker is awake well within this.
const NUDGE_GRACE: Duration = Duration::from_micros(15);

/// What a wait for the other side's batch found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waited {
    /// A batch is there to take.
    Arrived,
    /// None within the time given.
    TimedOut,
}

/// One end of the link: the mapping, the socket beside it, and how long it spins.
pub struct Link {
    mapping: Mapping,
    end: End,
    socket: UnixStream,
    /// The count of batches this end has taken.
    taken: u32,
    /// How long the next wait spins before it sleeps.
    spin: Duration,
    /// The waits since this end last spun.
    unspun: u32,
    /// The master's bells and the worker's slot among them, if it has one.
    bells: Option<(Arc<Bells>, u32)>,
    /// The master's end: the worker slept when its batch was published, but the worker before
    /// it was about to nudge it, so the ring is left to the wait, should it still sleep then.
    ring_due: bool,
}

impl Link {
    /// The master's end: a new region, whose file `socket` carries to the worker.
    pub fn create(socket: UnixStream) -> io::Result<Link> {
        let (fd, mapping) = Mapping::create("cosim-link", SIZE)?;
        let mut link = Link::new(mapping, End::Master, socket);
        link.bells = bells::take_slot();
        let slot = link.bells.as_ref().map_or(NONE, |(_, slot)| *slot);
        link.header().bell.store(slot, Ordering::Relaxed);
        match &link.bells {
            Some((bells, _)) => send_fds(&link.socket, &[&fd, bells.fd()])?,
            None => send_fds(&link.socket, &[&fd])?,
        }
        link.header().magic.store(MAGIC, Ordering::Release);
        Ok(link)
    }

    /// The worker's end: the region whose file comes first on `socket` (and the bells, whose
    /// file may follow it).
    pub fn accept(socket: UnixStream) -> io::Result<Link> {
        let mut fds = receive_fds(&socket)?.into_iter();
        let fd = fds.next().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidData, "no shared region came on the socket")
        })?;
        let mapping = Mapping::received(&fd, SIZE, "the shared region")?;
        let mut link = Link::new(mapping, End::Worker, socket);
        if link.header().magic.load(Ordering::Acquire) != MAGIC {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "the shared region is not a cosim link",
            ));
        }
        let slot = link.header().bell.load(Ordering::Relaxed);
        link.bells = match (fds.next(), slot) {
            (None, NONE) => None,
            (Some(fd), slot) if slot < bells::SLOTS => Some((Arc::new(Bells::received(fd)?), slot)),
            _ => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    "the bells came without a slot, or a slot without them",
                ));
            }
        };
        Ok(link)
    }

    fn new(mapping: Mapping, end: End, socket: UnixStream) -> Link {
        Link {
            mapping,
            end,
            socket,
            taken: 0,
            spin: end.max_spin(),
            unspun: 0,
            bells: None,
            ring_due: false,
        }
    }

    /// The socket beside the region.
    pub fn socket(&self) -> &UnixStream {
        &self.socket
    }

    fn header(&self) -> &Header {
        // SAFETY: the mapping is page-aligned, at least a Header long, lives as long as self,
        // and all-zero bytes (or anything another process writes) are valid atomics.
        unsafe { &*(self.mapping.base() as *const Header) }
    }

    fn buffer(&self, direction: usize) -> &[AtomicU64] {
        // SAFETY: as for the header: direction 0 or 1 picks one of the two word arrays that
        // follow it inside the mapping.
        unsafe {
            let words =
                (self.mapping.base() as *const AtomicU64).add(HEADER_WORDS + direction * BUFFER_WORDS);
            std::slice::from_raw_parts(words, BUFFER_WORDS)
        }
    }

    /// Publishes `batch` to the other side, waking it if it sleeps (a batch over the buffer's
    /// capacity follows on the socket, which the other side reads as this one writes). A worker
    /// that the one before is about to nudge is rung by the master's next [`Link::wait`], if
    /// it still sleeps then.
    pub fn publish(&mut self, batch: &[u8]) -> io::Result<()> {
        let direction = 1 - self.end.inbox();
        if batch.len() > MAX_OVER_SOCKET {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("a batch of {} bytes is over the limit", batch.len()),
            ));
        }
        let on_the_socket = batch.len() > CAPACITY;
        let nudge_coming = match (self.end, &self.bells) {
            (End::Master, Some((bells, slot))) => bells::calling(bells, *slot),
            _ => false,
        };
        let header = self.header();
        if on_the_socket {
            header.lanes[direction]
                .length
                .store(ON_THE_SOCKET, Ordering::Relaxed);
        } else {
            let words = self.buffer(direction);
            let mut chunks = batch.chunks_exact(8);
            for (word, chunk) in words.iter().zip(&mut chunks) {
                word.store(
                    u64::from_le_bytes(chunk.try_into().unwrap_or_default()),
                    Ordering::Relaxed,
                );
            }
            let rest = chunks.remainder();
            if !rest.is_empty() {
                let mut last = [0; 8];
                last[..rest.len()].copy_from_slice(rest);
                words[batch.len() / 8].store(u64::from_le_bytes(last), Ordering::Relaxed);
            }
            header.lanes[direction]
                .length
                .store(batch.len() as u32, Ordering::Relaxed);
        }
        header.lanes[direction].published.fetch_add(1, Ordering::SeqCst);
        let mut ring_due = false;
        if header.lanes[direction].sleeping.load(Ordering::SeqCst) != 0 {
            match self.own_bell() {
                // (A nudge comes only to a master's worker.)
                Some(_) if nudge_coming => ring_due = true,
                Some(bell) if self.end == End::Master => bell.ring()?,
                _ => {
                    futex::wake(&header.lanes[direction].published, futex::Flags::empty(), 1)?;
                }
            }
        }
        if let (End::Worker, Some((bells, slot))) = (self.end, &self.bells) {
            bells.nudge_after(*slot);
        }
        self.ring_due |= ring_due;
        if on_the_socket {
            let mut socket = &self.socket;
            socket.write_all(&(batch.len() as u32).to_le_bytes())?;
            socket.write_all(batch)?;
        }
        Ok(())
    }

    /// Waits up to `slice` for the other side's next batch: spinning first while spinning
    /// pays (see [`End::spins_after`]), then asleep: the master on its lane, a worker on its
    /// bell.
    pub fn wait(&mut self, slice: Duration) -> io::Result<Waited> {
        let ring_due = std::mem::take(&mut self.ring_due);
        let direction = self.end.inbox();
        let header = self.header();
        let published = &header.lanes[direction].published;
        let arrived = |taken: u32| published.load(Ordering::Acquire) != taken;
        let start = Instant::now();
        if arrived(self.taken) {
            return Ok(Waited::Arrived);
        }
        let spinner = Spinner::enter();
        let spin = match spinner {
            Some(_) => self.spin.min(slice),
            None => Duration::ZERO,
        };
        let mut spun = Duration::ZERO;
        if ring_due {
            // The other side's lane is this end's outbox.
            spun = NUDGE_GRACE.min(spin);
            if spin_until(|| arrived(self.taken), spun) {
                return Ok(Waited::Arrived);
            }
            if header.lanes[1 - direction].sleeping.load(Ordering::SeqCst) != 0
                && let Some(bell) = self.own_bell()
            {
                bell.ring()?;
            }
        }
        if spin_until(|| arrived(self.taken), spin - spun) {
            return Ok(Waited::Arrived);
        }
        drop(spinner);
        // The master sleeps on its lane; a worker on its bell, if it has one.
        let bell = match self.end {
            End::Worker => self.own_bell(),
            End::Master => None,
        };
        header.lanes[direction].sleeping.store(1, Ordering::SeqCst);
        let result = loop {
            // Read before the check, so that a ring after the check is not slept through.
            let seen = bell.map(|bell| bell.before_sleep());
            if published.load(Ordering::SeqCst) != self.taken {
                break Ok(Waited::Arrived);
            }
            let left = slice.saturating_sub(start.elapsed());
            if left.is_zero() {
                break Ok(Waited::TimedOut);
            }
            if let (Some(bell), Some(seen)) = (bell, seen) {
                if let Err(e) = bell.sleep(seen, left) {
                    break Err(e);
                }
                // Nudged by the worker before this one, the master publishes in a moment:
                // awake, so that the master need not ring.
                header.lanes[direction].sleeping.store(0, Ordering::SeqCst);
                if spin_until(|| arrived(self.taken), NUDGED_SPIN.min(left)) {
                    break Ok(Waited::Arrived);
                }
                header.lanes[direction].sleeping.store(1, Ordering::SeqCst);
                continue;
            }
            if let Err(e) = sleep_on(published, self.taken, left) {
                break Err(e);
            }
        };
        header.lanes[direction].sleeping.store(0, Ordering::SeqCst);
        self.unspun = if spin.is_zero() { self.unspun + 1 } else { 0 };
        let fast = start.elapsed() <= self.end.spins_after();
        self.spin = if fast || self.unspun >= PROBE_EVERY {
            self.end.max_spin()
        } else {
            Duration::ZERO
        };
        result
    }

    /// The bell of this link's worker, if it has one.
    fn own_bell(&self) -> Option<&bells::Bell> {
        let (bells, slot) = self.bells.as_ref()?;
        bells.bell(*slot)
    }

    /// Notes what this end (the worker) is about to do, for the other end to read with
    /// [`Link::noted`] if it never comes back (a crash, a hang).
    pub fn note(&self, what: u32) {
        self.header().note.0.store(what, Ordering::Relaxed);
    }

    /// What the other end last noted (untrusted: whatever it wrote).
    pub fn noted(&self) -> u32 {
        self.header().note.0.load(Ordering::Relaxed)
    }

    /// Takes the batch that [`Link::wait`] saw arrive, into `out`.
    pub fn take(&mut self, out: &mut Vec<u8>) -> io::Result<()> {
        let direction = self.end.inbox();
        let taken = self.header().lanes[direction].published.load(Ordering::Acquire);
        self.taken = taken;
        let length = self.header().lanes[direction].length.load(Ordering::Relaxed);
        out.clear();
        if length == ON_THE_SOCKET {
            let mut prefix = [0; 4];
            let mut socket = &self.socket;
            socket.read_exact(&mut prefix)?;
            let length = u32::from_le_bytes(prefix) as usize;
            if length > MAX_OVER_SOCKET {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    "a batch over the limit",
                ));
            }
            out.resize(length, 0);
            return socket.read_exact(out);
        }
        let length = length as usize;
        if length > CAPACITY {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "a batch longer than its buffer",
            ));
        }
        let words = self.buffer(direction);
        out.reserve(length + 8);
        for word in &words[..length.div_ceil(8)] {
            out.extend_from_slice(&word.load(Ordering::Relaxed).to_le_bytes());
        }
        out.truncate(length);
        Ok(())
    }
}

/// One of this process's threads spinning in [`Link::wait`]. At most one fewer than the cores
/// spin at once: one more (say, the master's threads stepping isolated FMUs in parallel) would
/// take the core that the other side needs to answer.
struct Spinner(&'static AtomicUsize);

impl Spinner {
    /// A place among this process's spinners, if one is free.
    fn enter() -> Option<Spinner> {
        static SPINNING: AtomicUsize = AtomicUsize::new(0);
        static MOST: OnceLock<usize> = OnceLock::new();
        let most = *MOST.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()) - 1);
        Spinner::enter_among(&SPINNING, most)
    }

    fn enter_among(spinning: &'static AtomicUsize, most: usize) -> Option<Spinner> {
        let took = spinning.fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
            (n < most).then_some(n + 1)
        });
        // Not `then_some`: its Spinner, made even when unused, would leave on drop.
        if took.is_ok() {
            Some(Spinner(spinning))
        } else {
            None
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Sleeps on the futex `word` while it holds `seen`, for at most `timeout`. A wake-up, a word
/// changed before the sleep, a signal and the timeout all return: the caller looks again.
fn sleep_on(word: &AtomicU32, seen: u32, timeout: Duration) -> io::Result<()> {
    let timeout = rustix::time::Timespec {
        tv_sec: timeout.as_secs() as _,
        tv_nsec: timeout.subsec_nanos() as _,
    };
    match futex::wait(word, futex::Flags::empty(), seen, Some(&timeout)) {
        Ok(()) | Err(rustix::io::Errno::AGAIN | rustix::io::Errno::INTR | rustix::io::Errno::TIMEDOUT) => {
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}

/// Spins until `arrived` or for `time`; whether it arrived.
fn spin_until(arrived: impl Fn() -> bool, time: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < time {
        for _ in 0..64 {
            if arrived() {
                return true;
            }
            std::hint::spin_loop();
        }
    }
    arrived()
}

impl Drop for Link {
    fn drop(&mut self) {
        if let (End::Master, Some((bells, slot))) = (self.end, &self.bells) {
            bells::give_back(bells, *slot);
        }
    }
}

/// Sends `fds` over `socket` (with one byte, as a message with rights must carry some).
fn send_fds(socket: &UnixStream, fds: &[&OwnedFd]) -> io::Result<()> {
    let mut space = [MaybeUninit::uninit(); rustix::cmsg_space!(ScmRights(2))];
    let mut control = SendAncillaryBuffer::new(&mut space);
    let fds: Vec<_> = fds.iter().map(|fd| fd.as_fd()).collect();
    if !control.push(SendAncillaryMessage::ScmRights(&fds)) {
        return Err(io::Error::other("no room for the shared regions' files"));
    }
    sendmsg(
        socket,
        &[io::IoSlice::new(b"L")],
        &mut control,
        SendFlags::empty(),
    )?;
    Ok(())
}

/// The files sent by [`send_fds`] (at most two: the link's region, then the bells).
fn receive_fds(socket: &UnixStream) -> io::Result<Vec<OwnedFd>> {
    let mut space = [MaybeUninit::uninit(); rustix::cmsg_space!(ScmRights(2))];
    let mut control = RecvAncillaryBuffer::new(&mut space);
    let mut byte = [0; 1];
    recvmsg(
        socket,
        &mut [io::IoSliceMut::new(&mut byte)],
        &mut control,
        RecvFlags::CMSG_CLOEXEC,
    )?;
    let mut received = Vec::new();
    for message in control.drain() {
        if let RecvAncillaryMessage::ScmRights(fds) = message {
            received.extend(fds);
        }
    }
    received.truncate(2);
    Ok(received)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair() -> (Link, Link) {
        let (ours, theirs) = UnixStream::pair().unwrap();
        let master = Link::create(ours).unwrap();
        let worker = Link::accept(theirs).unwrap();
        (master, worker)
    }

    #[test]
    fn batches_cross_both_ways_whole_whatever_their_length() {
        let (mut master, mut worker) = pair();
        let mut out = Vec::new();
        for length in [0, 1, 7, 8, 9, 1000, CAPACITY, CAPACITY + 1, CAPACITY + 12345] {
            let batch: Vec<u8> = (0..length).map(|i| (i * 7 + length) as u8).collect();
            let sender = std::thread::spawn(move || {
                master.publish(&batch).unwrap();
                (master, batch)
            });
            assert_eq!(worker.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
            worker.take(&mut out).unwrap();
            let (back, batch) = sender.join().unwrap();
            master = back;
            assert_eq!(out, batch, "{length}");
            worker.publish(&out[..length / 2]).unwrap();
            assert_eq!(master.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
            master.take(&mut out).unwrap();
            assert_eq!(out, batch[..length / 2]);
        }
    }

    #[test]
    fn a_wait_ends_at_its_time_and_a_sleeper_is_woken() {
        let (mut master, mut worker) = pair();
        let start = Instant::now();
        assert_eq!(master.wait(Duration::from_millis(30)).unwrap(), Waited::TimedOut);
        assert!(start.elapsed() >= Duration::from_millis(30));
        let replier = std::thread::spawn(move || {
            assert_eq!(worker.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
            let mut out = Vec::new();
            worker.take(&mut out).unwrap();
            std::thread::sleep(Duration::from_millis(20));
            worker.publish(&out).unwrap();
        });
        master.publish(b"ping").unwrap();
        assert_eq!(master.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
        let mut out = Vec::new();
        master.take(&mut out).unwrap();
        assert_eq!(out, b"ping");
        replier.join().unwrap();
    }

    /// A link's slot among the bells.
    fn slot(link: &Link) -> u32 {
        link.bells.as_ref().unwrap().1
    }

    /// A first step over two links, a then b, each worker having taken its batch: a has learned
    /// to nudge b after its answers. `(master_a, worker_a, master_b, worker_b)`.
    fn called_a_then_b() -> (Link, Link, Link, Link) {
        let ((mut master_a, mut worker_a), (mut master_b, mut worker_b)) = (pair(), pair());
        let mut out = Vec::new();
        master_a.publish(b"a").unwrap();
        master_b.publish(b"b").unwrap();
        for worker in [&mut worker_a, &mut worker_b] {
            assert_eq!(worker.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
            worker.take(&mut out).unwrap();
        }
        (master_a, worker_a, master_b, worker_b)
    }

    #[test]
    fn the_master_rings_a_worker_whose_nudge_never_came() {
        let (mut master_a, mut worker_a, mut master_b, mut worker_b) = called_a_then_b();
        let (slot_a, slot_b) = (slot(&master_a), slot(&master_b));
        let mut out = Vec::new();
        let sleeper = std::thread::spawn(move || {
            let waited = worker_b.wait(Duration::from_secs(10)).unwrap();
            worker_b.take(&mut out).unwrap();
            worker_b.publish(b"done").unwrap();
            (waited, out)
        });
        std::thread::sleep(Duration::from_millis(50));
        // The second step: a answers without nudging b (as a hostile worker might), then says
        // it would have, so that the master leaves the ring to its wait.
        master_a.publish(b"a2").unwrap();
        let bells = Arc::clone(&worker_a.bells.as_ref().unwrap().0);
        assert_eq!(worker_a.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
        bells.bell(slot_a).unwrap().next.store(NONE, Ordering::Relaxed);
        worker_a.publish(b"answer").unwrap();
        assert_eq!(master_a.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
        bells.bell(slot_a).unwrap().next.store(slot_b, Ordering::Relaxed);
        master_b.publish(b"b2").unwrap();
        assert!(master_b.ring_due, "the ring was left to the wait");
        let start = Instant::now();
        assert_eq!(master_b.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "b slept until the wait ran out"
        );
        let (waited, out) = sleeper.join().unwrap();
        assert_eq!((waited, out.as_slice()), (Waited::Arrived, &b"b2"[..]));
    }

    #[test]
    fn a_worker_learns_whom_to_nudge_and_a_nudge_is_not_a_batch() {
        let (mut master_a, mut worker_a, mut master_b, mut worker_b) = called_a_then_b();
        let (slot_a, slot_b) = (slot(&master_a), slot(&master_b));
        assert_eq!(slot(&worker_b), slot_b, "the worker knows its slot");
        let (bells, _) = worker_a.bells.as_ref().unwrap();
        assert_eq!(bells.bell(slot_a).unwrap().next(), slot_b, "b was called after a");
        // Both workers have taken their batch; b now sleeps until its next one.
        let mut out = Vec::new();
        let sleeper = std::thread::spawn(move || {
            let start = Instant::now();
            let waited = worker_b.wait(Duration::from_secs(10)).unwrap();
            worker_b.take(&mut out).unwrap();
            (waited, out, start.elapsed())
        });
        std::thread::sleep(Duration::from_millis(50));
        // a's answer nudges b, which must not take it for a batch.
        worker_a.publish(b"answer").unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert!(!sleeper.is_finished(), "a nudge ended the wait");
        master_b.publish(b"second").unwrap();
        let (waited, out, took) = sleeper.join().unwrap();
        assert_eq!((waited, out.as_slice()), (Waited::Arrived, &b"second"[..]));
        assert!(took >= Duration::from_millis(100));
        assert_eq!(master_a.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
    }

    #[test]
    fn a_ring_wakes_everyone_asleep_on_the_bell() {
        let (master, worker) = pair();
        let (bells, slot) = worker.bells.clone().unwrap();
        // Each reads the bell before the ring, as a worker does: one that only gets to sleep
        // after it finds the bell changed and does not sleep.
        let ready = Arc::new(std::sync::Barrier::new(3));
        let sleepers: Vec<_> = (0..2)
            .map(|_| {
                let (bells, ready) = (Arc::clone(&bells), Arc::clone(&ready));
                std::thread::spawn(move || {
                    let bell = bells.bell(slot).unwrap();
                    let (seen, start) = (bell.before_sleep(), Instant::now());
                    ready.wait();
                    bell.sleep(seen, Duration::from_secs(10)).unwrap();
                    start.elapsed()
                })
            })
            .collect();
        ready.wait();
        std::thread::sleep(Duration::from_millis(100));
        master.own_bell().unwrap().ring().unwrap();
        for sleeper in sleepers {
            assert!(
                sleeper.join().unwrap() < Duration::from_secs(5),
                "a sleeper was left asleep"
            );
        }
    }

    #[test]
    fn bells_scribbled_on_by_a_worker_lose_no_batch() {
        let (mut master, mut worker) = pair();
        let (bells, _) = worker.bells.clone().unwrap();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let scribbler = {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut x = 12345u32;
                while !stop.load(Ordering::Relaxed) {
                    x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    let bell = bells.bell(x % bells::SLOTS).unwrap();
                    bell.ring.store(x, Ordering::Relaxed);
                    bell.asleep.store(x & 1, Ordering::Relaxed);
                    bell.next.store(x.rotate_left(7), Ordering::Relaxed);
                    bell.nudge();
                }
            })
        };
        let echo = std::thread::spawn(move || {
            let mut batch = Vec::new();
            loop {
                assert_eq!(worker.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
                worker.take(&mut batch).unwrap();
                if batch.is_empty() {
                    return;
                }
                worker.publish(&batch).unwrap();
                // Now and then the worker sleeps before its next batch.
                if batch[0] % 16 == 0 {
                    std::thread::sleep(Duration::from_micros(300));
                }
            }
        });
        let mut reply = Vec::new();
        for i in 0..2000u32 {
            if i % 32 == 0 {
                std::thread::sleep(Duration::from_micros(500));
            }
            let batch = i.to_le_bytes();
            master.publish(&batch).unwrap();
            assert_eq!(master.wait(Duration::from_secs(10)).unwrap(), Waited::Arrived);
            master.take(&mut reply).unwrap();
            assert_eq!(reply, batch);
        }
        master.publish(&[]).unwrap();
        echo.join().unwrap();
        stop.store(true, Ordering::Relaxed);
        scribbler.join().unwrap();
    }

    #[test]
    fn no_more_threads_spin_at_once_than_one_fewer_than_the_cores() {
        static SPINNING: AtomicUsize = AtomicUsize::new(0);
        let mut spinners: Vec<Spinner> = (0..3).map_while(|_| Spinner::enter_among(&SPINNING, 3)).collect();
        assert_eq!(spinners.len(), 3);
        assert!(Spinner::enter_among(&SPINNING, 3).is_none(), "a fourth spins");
        assert!(
            Spinner::enter_among(&SPINNING, 3).is_none(),
            "a refusal freed a place"
        );
        spinners.pop();
        assert!(
            Spinner::enter_among(&SPINNING, 3).is_some(),
            "a place left is not free"
        );
        drop(spinners);
        assert_eq!(SPINNING.load(Ordering::Relaxed), 0);
        assert!(
            Spinner::enter_among(&SPINNING, 0).is_none(),
            "one core, yet a spinner"
        );
    }

    #[test]
    fn a_length_written_past_its_buffer_is_refused() {
        let (mut master, worker) = pair();
        worker.header().lanes[1]
            .length
            .store(CAPACITY as u32 + 1, Ordering::Relaxed);
        worker.header().lanes[1].published.fetch_add(1, Ordering::SeqCst);
        assert_eq!(master.wait(Duration::from_secs(1)).unwrap(), Waited::Arrived);
        let error = master.take(&mut Vec::new()).unwrap_err();
        assert_eq!(error.kind(), io::ErrorKind::InvalidData);
    }
}
