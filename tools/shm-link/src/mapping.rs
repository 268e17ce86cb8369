//! A shared mapping of a whole memfd, unmapped when dropped: the one place the link and the
//! bells make, receive and map their regions.

use std::ffi::c_void;
use std::io;
use std::os::fd::OwnedFd;

use rustix::fs::{MemfdFlags, fstat, ftruncate, memfd_create};
use rustix::mm::{MapFlags, ProtFlags, mmap, munmap};

/// A read-write shared mapping of `size` bytes of a file.
pub(crate) struct Mapping {
    base: *mut c_void,
    size: usize,
}

// SAFETY: the mapping belongs to its Mapping alone, and its users access it only through
// atomics, from any thread.
unsafe impl Send for Mapping {}
// SAFETY: as above.
unsafe impl Sync for Mapping {}

impl Mapping {
    /// A new region of `size` zero bytes named `name` (a name for debugging only: a memfd is
    /// in no folder), and its file, to hand to another process.
    pub(crate) fn create(name: &str, size: usize) -> io::Result<(OwnedFd, Mapping)> {
        let fd = memfd_create(name, MemfdFlags::CLOEXEC)?;
        ftruncate(&fd, size as u64)?;
        let mapping = Mapping::of(&fd, size)?;
        Ok((fd, mapping))
    }

    /// The region of another process's file `fd`, `what` it should be (for the error if it is
    /// not `size` bytes long).
    pub(crate) fn received(fd: &OwnedFd, size: usize, what: &str) -> io::Result<Mapping> {
        if fstat(fd)?.st_size != size as i64 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{what} has the wrong size"),
            ));
        }
        Mapping::of(fd, size)
    }

    fn of(fd: &OwnedFd, size: usize) -> io::Result<Mapping> {
        // SAFETY: a fresh shared mapping at an address the kernel chooses; it aliases nothing
        // in this process and is unmapped only by Drop.
        let base = unsafe {
            mmap(
                std::ptr::null_mut(),
                size,
                ProtFlags::READ | ProtFlags::WRITE,
                MapFlags::SHARED,
                fd,
                0,
            )?
        };
        Ok(Mapping { base, size })
    }

    /// The first byte (page-aligned), valid for `size` bytes as long as self lives.
    pub(crate) fn base(&self) -> *mut c_void {
        self.base
    }
}

impl Drop for Mapping {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `of`; nothing borrows it any more.
        let _ = unsafe { munmap(self.base, self.size) };
    }
}
