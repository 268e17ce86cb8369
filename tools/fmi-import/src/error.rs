//! One error type: what went wrong, said so that the user can act on it.
#![forbid(unsafe_code)]

use std::fmt;

/// An import or call failure, with a message naming the file, entry, variable or function.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// What kind of failure it is.
    pub kind: ErrorKind,
    /// The whole message.
    pub message: String,
}

/// The kinds of failure a caller may want to tell apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The archive is unsafe or unreadable.
    Archive,
    /// modelDescription.xml is invalid.
    Description,
    /// The shared library is missing or cannot be loaded.
    Library,
    /// An FMI function returned Discard, Error, Fatal or Pending (or fmi2Instantiate NULL).
    Call(crate::Status),
    /// A value or argument the caller gave is wrong.
    Usage,
}

impl Error {
    /// An error of `kind` saying `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

/// Results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
