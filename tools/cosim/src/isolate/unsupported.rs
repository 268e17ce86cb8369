//! The connection to a worker where this build cannot start one (Windows): a worker is a child
//! process reached through a Unix socket and a memfd, neither of which exists there. Asking for
//! isolation is refused in words; no connection ever exists, so the other methods cannot run.

use std::convert::Infallible;
use std::time::Duration;

use fmi_import::{Error, ErrorKind, Result};

use super::Isolation;

/// Never made: [`Connection::spawn`] always refuses.
pub(super) struct Connection {
    never: Infallible,
    /// How long a call may take.
    pub(super) timeout: Option<Duration>,
    /// The requests of several instances' steps, to publish as one batch.
    pub(super) pending: Vec<u8>,
    /// The components of its instances, by index.
    pub(super) names: Vec<String>,
}

impl Connection {
    /// Refuses: isolation needs Unix here.
    pub(super) fn spawn(name: &str, isolation: &Isolation) -> Result<Connection> {
        let names = &isolation.names;
        Err(Error::new(
            ErrorKind::Usage,
            format!(
                "{name}: isolation ({}, {}) runs FMUs in worker processes linked by Unix sockets and shared memory, which this Windows build does not have; run without it, or on Linux",
                names.isolate, names.isolate_group
            ),
        ))
    }

    /// Unreachable: no connection exists.
    pub(super) fn check_alive(&self) -> Result<()> {
        match self.never {}
    }

    /// Unreachable: no connection exists.
    pub(super) fn exchange(&mut self, _batch: &[u8], _name: &str, _function: &'static str) -> Result<()> {
        match self.never {}
    }

    /// Unreachable: no connection exists.
    pub(super) fn is_gone(&self) -> bool {
        match self.never {}
    }

    /// Unreachable: no connection exists.
    pub(super) fn reply(&mut self, _name: &str, _function: &'static str) -> Result<super::Reply<'_>> {
        match self.never {}
    }

    /// Unreachable: no connection exists.
    pub(super) fn take_frames(
        &mut self,
        _count: u32,
        _name: &str,
        _function: &str,
        _frames: &mut Vec<u8>,
        _ends: &mut Vec<usize>,
    ) -> Result<()> {
        match self.never {}
    }

    /// Unreachable: no connection exists.
    pub(super) fn garbled(&mut self, _name: &str, _function: &str) -> Error {
        match self.never {}
    }
}
