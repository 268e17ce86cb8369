//! One error type: what went wrong, said so that the user can act on it.
#![forbid(unsafe_code)]

use std::fmt;

/// An import or call failure, with a message naming the file, entry, variable or function.
/// Boxed: a `Result<(), Error>` is one pointer, returned in a register by every call on the
/// stepping path.
#[derive(Debug, Clone, PartialEq)]
pub struct Error(Box<Failure>);

#[derive(Debug, Clone, PartialEq)]
struct Failure {
    kind: ErrorKind,
    message: String,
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
    #[cold]
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error(Box::new(Failure {
            kind,
            message: message.into(),
        }))
    }

    /// What kind of failure it is.
    pub fn kind(&self) -> ErrorKind {
        self.0.kind
    }

    /// The whole message.
    pub fn message(&self) -> &str {
        &self.0.message
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0.message)
    }
}

impl std::error::Error for Error {}

/// Results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
