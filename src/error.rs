//! Errors and exit codes: 2 for usage errors, 1 for a file that could not be processed.

use std::path::{Path, PathBuf};

/// What went wrong, with the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The command line or options are wrong (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// A file could not be read, understood or written (exit code 1).
    #[error("{}: {message}", file.display())]
    File { file: PathBuf, message: String },
}

impl Error {
    /// A file error.
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        Error::File { file: file.to_path_buf(), message: message.into() }
    }

    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Usage(_) => 2,
            Error::File { .. } => 1,
        }
    }
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
