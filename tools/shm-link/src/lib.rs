//! A link between a master and one worker process: batches of bytes cross in a region of
//! shared memory (a memfd both processes map: it has no name in `/dev/shm`, and the kernel frees
//! it when the last of them exits, however it exits), one buffer per direction. A batch is
//! published by bumping a counter; the other side spins on it for a bounded time, then sleeps
//! on it as a futex, which the publisher wakes only if it sleeps. A batch too large for its
//! buffer goes over the Unix socket the two also share (kept for set-up and liveness).
//!
//! Nothing read from the region is trusted: a worker can write anything into it, at any time.
//! Every access is an atomic load or store (no data race, whatever the other side does), a
//! length is checked against the buffer before it is used, and a batch is copied out before it
//! is decoded.
//!
//! Unix only (memfd, futex, `SCM_RIGHTS`): the crate is empty elsewhere.
#![cfg(unix)]

use std::ffi::c_void;
use std::io::{self, Read, Write};
use std::mem::MaybeUninit;
use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rustix::fs::{MemfdFlags, fstat, ftruncate, memfd_create};
use rustix::mm::{MapFlags, ProtFlags, mmap, munmap};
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
}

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
    base: *mut c_void,
    end: End,
    socket: UnixStream,
    /// The count of batches this end has taken.
    taken: u32,
    /// How long the next wait spins before it sleeps.
    spin: Duration,
}

// SAFETY: the mapping belongs to the Link alone (no other handle in this process) and is only
// ever accessed through atomics.
unsafe impl Send for Link {}

impl Link {
    /// The master's end: a new region, whose file `socket` carries to the worker.
    pub fn create(socket: UnixStream) -> io::Result<Link> {
        let fd = memfd_create("cosim-link", MemfdFlags::CLOEXEC)?;
        ftruncate(&fd, SIZE as u64)?;
        let link = Link::map(&fd, End::Master, socket)?;
        send_fd(&link.socket, &fd)?;
        link.header().magic.store(MAGIC, Ordering::Release);
        Ok(link)
    }

    /// The worker's end: the region whose file comes first on `socket`.
    pub fn accept(socket: UnixStream) -> io::Result<Link> {
        let fd = receive_fd(&socket)?;
        if fstat(&fd)?.st_size != SIZE as i64 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "the shared region has the wrong size",
            ));
        }
        let link = Link::map(&fd, End::Worker, socket)?;
        if link.header().magic.load(Ordering::Acquire) != MAGIC {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "the shared region is not a cosim link",
            ));
        }
        Ok(link)
    }

    fn map(fd: &OwnedFd, end: End, socket: UnixStream) -> io::Result<Link> {
        // SAFETY: a fresh shared mapping of a file of SIZE bytes, at an address the kernel
        // chooses; it aliases nothing in this process and is unmapped only by Drop.
        let base = unsafe {
            mmap(
                std::ptr::null_mut(),
                SIZE,
                ProtFlags::READ | ProtFlags::WRITE,
                MapFlags::SHARED,
                fd,
                0,
            )?
        };
        Ok(Link {
            base,
            end,
            socket,
            taken: 0,
            spin: end.max_spin(),
        })
    }

    /// The socket beside the region.
    pub fn socket(&self) -> &UnixStream {
        &self.socket
    }

    fn header(&self) -> &Header {
        // SAFETY: the mapping is page-aligned, at least a Header long, lives as long as self,
        // and all-zero bytes (or anything another process writes) are valid atomics.
        unsafe { &*(self.base as *const Header) }
    }

    fn buffer(&self, direction: usize) -> &[AtomicU64] {
        // SAFETY: as for the header: direction 0 or 1 picks one of the two word arrays that
        // follow it inside the mapping.
        unsafe {
            let words = (self.base as *const AtomicU64).add(HEADER_WORDS + direction * BUFFER_WORDS);
            std::slice::from_raw_parts(words, BUFFER_WORDS)
        }
    }

    /// Publishes `batch` to the other side, waking it if it sleeps (a batch over the buffer's
    /// capacity follows on the socket, which the other side reads as this one writes).
    pub fn publish(&mut self, batch: &[u8]) -> io::Result<()> {
        let direction = 1 - self.end.inbox();
        if batch.len() > MAX_OVER_SOCKET {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("a batch of {} bytes is over the limit", batch.len()),
            ));
        }
        let on_the_socket = batch.len() > CAPACITY;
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
        if header.lanes[direction].sleeping.load(Ordering::SeqCst) != 0 {
            futex::wake(&header.lanes[direction].published, futex::Flags::empty(), 1)?;
        }
        if on_the_socket {
            let mut socket = &self.socket;
            socket.write_all(&(batch.len() as u32).to_le_bytes())?;
            socket.write_all(batch)?;
        }
        Ok(())
    }

    /// Waits up to `slice` for the other side's next batch: spinning first, as long as the
    /// other side recently answered that fast, then asleep on the futex.
    pub fn wait(&mut self, slice: Duration) -> io::Result<Waited> {
        let direction = self.end.inbox();
        let header = self.header();
        let published = &header.lanes[direction].published;
        let arrived = |taken: u32| published.load(Ordering::Acquire) != taken;
        let start = Instant::now();
        if arrived(self.taken) {
            return Ok(Waited::Arrived);
        }
        let spin = self.spin.min(slice);
        'spinning: while start.elapsed() < spin {
            for _ in 0..64 {
                if arrived(self.taken) {
                    break 'spinning;
                }
                std::hint::spin_loop();
            }
        }
        if arrived(self.taken) {
            return Ok(Waited::Arrived);
        }
        header.lanes[direction].sleeping.store(1, Ordering::SeqCst);
        let result = loop {
            if published.load(Ordering::SeqCst) != self.taken {
                break Ok(Waited::Arrived);
            }
            let left = slice.saturating_sub(start.elapsed());
            if left.is_zero() {
                break Ok(Waited::TimedOut);
            }
            let timeout = rustix::time::Timespec {
                tv_sec: left.as_secs() as _,
                tv_nsec: left.subsec_nanos() as _,
            };
            match futex::wait(published, futex::Flags::empty(), self.taken, Some(&timeout)) {
                Ok(()) => {}
                Err(rustix::io::Errno::AGAIN | rustix::io::Errno::INTR | rustix::io::Errno::TIMEDOUT) => {}
                Err(e) => break Err(e.into()),
            }
        };
        header.lanes[direction].sleeping.store(0, Ordering::SeqCst);
        // Spin next time only if this answer came about as fast as spinning covers (waking up
        // from the futex adds tens of microseconds on a virtual machine).
        let waited = start.elapsed();
        self.spin = if waited <= 4 * self.end.max_spin() {
            self.end.max_spin()
        } else {
            Duration::ZERO
        };
        result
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

impl Drop for Link {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `map`, of SIZE bytes; nothing borrows it any more.
        let _ = unsafe { munmap(self.base, SIZE) };
    }
}

/// Sends `fd` over `socket` (with one byte, as a message with rights must carry some).
fn send_fd(socket: &UnixStream, fd: &OwnedFd) -> io::Result<()> {
    let mut space = [MaybeUninit::uninit(); rustix::cmsg_space!(ScmRights(1))];
    let mut control = SendAncillaryBuffer::new(&mut space);
    let fds = [fd.as_fd()];
    if !control.push(SendAncillaryMessage::ScmRights(&fds)) {
        return Err(io::Error::other("no room for the shared region's file"));
    }
    sendmsg(
        socket,
        &[io::IoSlice::new(b"L")],
        &mut control,
        SendFlags::empty(),
    )?;
    Ok(())
}

/// The file sent by [`send_fd`].
fn receive_fd(socket: &UnixStream) -> io::Result<OwnedFd> {
    let mut space = [MaybeUninit::uninit(); rustix::cmsg_space!(ScmRights(1))];
    let mut control = RecvAncillaryBuffer::new(&mut space);
    let mut byte = [0; 1];
    recvmsg(
        socket,
        &mut [io::IoSliceMut::new(&mut byte)],
        &mut control,
        RecvFlags::CMSG_CLOEXEC,
    )?;
    for message in control.drain() {
        if let RecvAncillaryMessage::ScmRights(mut fds) = message
            && let Some(fd) = fds.next()
        {
            return Ok(fd);
        }
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidData,
        "no shared region came on the socket",
    ))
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
