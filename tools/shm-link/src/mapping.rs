//! A shared mapping of a whole memfd, unmapped when dropped: the one place the link and the
//! bells call `mmap`.

use std::ffi::c_void;
use std::io;
use std::os::fd::OwnedFd;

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
    /// Maps the first `size` bytes of `fd`, shared with every other process that maps it.
    pub(crate) fn of(fd: &OwnedFd, size: usize) -> io::Result<Mapping> {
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
