//! The library's one error type. Input errors carry where the bad value is (file:line:column, or the
//! `--set` override that brought it) and what is allowed; the command line maps them to exit code 2.

use thiserror::Error;

/// Errors of the granite library.
#[derive(Debug, Error)]
pub enum Error {
    /// A scenario or command-line value that cannot be accepted. Refused before any step.
    #[error("{location}: {message}")]
    Input {
        /// `file:line:column`, or `--set KEY`.
        location: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The run cannot go on (an unstable state, a failed subdomain).
    #[error("{0}")]
    Runtime(String),
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().display().to_string(), source }
    }

    /// Whether this is an input error (exit code 2).
    pub fn is_input(&self) -> bool {
        matches!(self, Error::Input { .. })
    }
}

/// Result with the library's error.
pub type Result<T> = std::result::Result<T, Error>;
