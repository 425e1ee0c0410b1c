//! [`Error`]: everything recording and reading can fail with, each naming the file (or the
//! option) at fault. The Python bindings map it to exceptions in one place.

use std::path::{Path, PathBuf};

/// Errors of recording and reading.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be created, written or read; `source` keeps the errno (a full disk
    /// is `ENOSPC`, a missing folder `ENOENT`).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file (or, for a live sink, what it writes to).
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid (or not a hooke) MCAP recording, or the recorder refused the
    /// request (it is closed, another recorder holds the file, another simulation).
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file (or, for a live sink, what it writes to).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An option outside its allowed values (a compression or a `draw` name); the message
    /// names the bad value and the allowed ones.
    #[error("{0}")]
    Argument(String),
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }

    /// A refusal or a malformed file at `path`.
    pub fn invalid(path: &Path, reason: impl Into<String>) -> Self {
        Self::Invalid { path: path.to_path_buf(), reason: reason.into() }
    }

    /// An error of the mcap writer: its I/O errors (a full disk: ENOSPC) stay I/O errors, with
    /// their errno, so that Python sees `OSError`; the rest mean the data was refused.
    pub(crate) fn from_mcap(path: &Path, e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::Io(io) => Self::io(path, io),
            other => Self::invalid(path, other.to_string()),
        }
    }
}

/// The result of this crate's fallible functions.
pub type Result<T, E = Error> = std::result::Result<T, E>;
