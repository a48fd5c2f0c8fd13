//! The crate's error type: every message names what is wrong and how to fix it.

use std::path::PathBuf;

/// Everything that can go wrong, as a value the CLI turns into a one-line message and exit code.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A command-line value is invalid; the message says which value to use instead.
    #[error("{0}")]
    Usage(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// An input file is malformed at a known place.
    #[error("{path}:{line}: field `{field}`: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// The field, as a JSON-like path (`steps[3].reward`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// Anything else, already phrased for the user.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// The process exit code: 2 for bad input, 1 for failures while working.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Usage(_) | Error::Malformed { .. } => 2,
            _ => 1,
        }
    }
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
