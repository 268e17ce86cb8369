//! The bells: one small region that a master and all its workers map, a word per worker that
//! the worker sleeps on. Any of them can ring another's. The worker that has just answered
//! rings the one the master called after it last time, on its own core and before it sleeps
//! itself, so that among workers taking turns on a core the core never idles between them:
//! waking an idle core takes an interrupt between processors, the dearest part of a round trip
//! on a virtual machine.
//!
//! Nothing in the region is trusted. The batches and whether a worker sleeps stay in each
//! link's own region, so a bell rung for nothing, a wrong `next` or a scribbled word costs a
//! sleeper a spurious wake-up and a short spin, never a lost wake-up or a wrong value.

use std::cell::Cell;
use std::io;
use std::os::fd::OwnedFd;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rustix::thread::futex;

use crate::mapping::Mapping;

/// How many workers one master's bells serve at once; later ones go without.
pub(crate) const SLOTS: u32 = 1024;
/// No slot.
pub(crate) const NONE: u32 = u32::MAX;
const SIZE: usize = SLOTS as usize * std::mem::size_of::<Bell>();

/// One worker's bell, in a cache line of its own.
#[repr(C, align(64))]
pub(crate) struct Bell {
    /// The word the worker sleeps on: changed by the master when it publishes a batch.
    pub(crate) ring: AtomicU32,
    /// Whether the worker sleeps on it (a hint for its siblings, which may be wrong).
    pub(crate) asleep: AtomicU32,
    /// The slot of the worker the master called after this one, last time.
    pub(crate) next: AtomicU32,
}

/// A mapping of the bells' region.
pub(crate) struct Bells {
    mapping: Mapping,
    /// The region's file (the master hands it to each new worker).
    fd: OwnedFd,
}

impl Bells {
    fn create() -> io::Result<Bells> {
        let (fd, mapping) = Mapping::create("cosim-bells", SIZE)?;
        Ok(Bells { mapping, fd })
    }

    /// The bells whose file the master sent (a worker's end).
    pub(crate) fn received(fd: OwnedFd) -> io::Result<Bells> {
        let mapping = Mapping::received(&fd, SIZE, "the bells' region")?;
        Ok(Bells { mapping, fd })
    }

    /// The region's file, to hand to a new worker.
    pub(crate) fn fd(&self) -> &OwnedFd {
        &self.fd
    }

    /// Nudges the worker the master called after `slot`'s last time (the answering worker's
    /// end), unless that is `slot` itself.
    pub(crate) fn nudge_after(&self, slot: u32) {
        if let Some(next) = self.bell(slot).map(Bell::next)
            && next != slot
            && let Some(bell) = self.bell(next)
        {
            bell.nudge();
        }
    }

    /// The bell of `slot`, if there is one (a slot read from shared memory may be anything).
    pub(crate) fn bell(&self, slot: u32) -> Option<&Bell> {
        if slot >= SLOTS {
            return None;
        }
        // SAFETY: slot < SLOTS bells fit in the SIZE bytes mapped, all-zero bytes (or anything
        // another process writes) are valid atomics, and the mapping lives as long as self.
        Some(unsafe { &*(self.mapping.base() as *const Bell).add(slot as usize) })
    }
}

impl Bell {
    /// Wakes the worker for a batch just published (the master's end). Everyone asleep on the
    /// bell is woken, not one: should another process sleep on it too (a hostile worker, or the
    /// worker of a forked copy of the master), the one it is for is never left asleep. (The
    /// kernel reads the count as an `int`: `u32::MAX` would be -1 and wake one.)
    pub(crate) fn ring(&self) -> io::Result<()> {
        self.ring.fetch_add(1, Ordering::SeqCst);
        futex::wake(&self.ring, futex::Flags::empty(), i32::MAX as u32)?;
        Ok(())
    }

    /// Wakes the worker if it seems to sleep, with no batch for it yet (a sibling's end).
    pub(crate) fn nudge(&self) {
        if self.asleep.load(Ordering::Relaxed) != 0 {
            let _ = futex::wake(&self.ring, futex::Flags::empty(), 1);
        }
    }

    /// The word to read before checking for a batch, and to sleep on if there is none.
    pub(crate) fn before_sleep(&self) -> u32 {
        self.ring.load(Ordering::SeqCst)
    }

    /// Sleeps until rung, nudged or `timeout`, unless the bell rang since `seen` was read.
    pub(crate) fn sleep(&self, seen: u32, timeout: Duration) -> io::Result<()> {
        self.asleep.store(1, Ordering::Relaxed);
        let slept = crate::sleep_on(&self.ring, seen, timeout);
        self.asleep.store(0, Ordering::Relaxed);
        slept
    }

    /// The slot of the worker to nudge after answering.
    pub(crate) fn next(&self) -> u32 {
        self.next.load(Ordering::Relaxed)
    }
}

/// The master's bells and their free slots: made by its first link, shared by every later one.
struct Pool {
    /// The process that made them: a forked child makes its own.
    pid: u32,
    bells: Arc<Bells>,
    free: Vec<u32>,
}

static POOL: Mutex<Option<Pool>> = Mutex::new(None);

/// `work` on this process's bells, made if there are none yet; `None` without them (no memfd:
/// links still work, each worker woken by its master only).
fn with_pool<R>(work: impl FnOnce(&mut Pool) -> R) -> Option<R> {
    let mut pool = POOL.lock().ok()?;
    let pid = std::process::id();
    if pool.as_ref().is_none_or(|pool| pool.pid != pid) {
        *pool = Bells::create().ok().map(|bells| Pool {
            pid,
            bells: Arc::new(bells),
            free: (0..SLOTS).rev().collect(),
        });
    }
    pool.as_mut().map(work)
}

/// A slot of the master's bells, with the bells, for a new link; none when all are taken.
pub(crate) fn take_slot() -> Option<(Arc<Bells>, u32)> {
    let (bells, slot) = with_pool(|pool| Some((Arc::clone(&pool.bells), pool.free.pop()?)))??;
    if let Some(bell) = bells.bell(slot) {
        bell.next.store(NONE, Ordering::Relaxed);
    }
    Some((bells, slot))
}

/// Gives back a slot of `bells` when its link is dropped (unless they are no longer this
/// process's: a link inherited across a fork).
pub(crate) fn give_back(bells: &Arc<Bells>, slot: u32) {
    with_pool(|pool| {
        if Arc::ptr_eq(&pool.bells, bells) {
            pool.free.push(slot);
        }
    });
}

thread_local! {
    /// The slot of the worker this thread of the master last published to.
    static LAST_CALLED: Cell<u32> = const { Cell::new(NONE) };
}

/// Notes that this thread publishes to `slot` now: the worker it last published to will ring
/// this one's bell after its next answer (the master's calls repeat from step to step).
/// Whether that worker was to nudge this one after the answer it has just given (the bells are
/// shared with every worker: a wrong answer only delays a ring).
pub(crate) fn calling(bells: &Bells, slot: u32) -> bool {
    let last = LAST_CALLED.replace(slot);
    if last == slot {
        return false;
    }
    let Some(bell) = bells.bell(last) else {
        return false;
    };
    let expected = bell.next() == slot;
    bell.next.store(slot, Ordering::Relaxed);
    expected
}
