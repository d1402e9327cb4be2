//! The one error type of the core crate.
//!
//! Every variant carries the context a user needs to fix the input: the file, and where
//! it applies the frame, line, dataset or key, plus what was expected. Solver outcomes
//! (converged or not) are *not* errors: they are statuses inside results.

use std::path::PathBuf;

/// Errors of `xrheo-core`. Bad input is reported before any work is done where possible.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system error while reading or writing a file.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error (in the message, not repeated as a source).
        error: std::io::Error,
    },
    /// A file whose content is not what was expected (format, shape, type, dataset).
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        msg: String,
    },
    /// A text file with a bad line.
    #[error("{}:{line}: {msg}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        msg: String,
    },
    /// A frame of a stack that cannot be used (wrong size, non-finite or non-positive pixels).
    #[error("{source_name}: frame {frame}: {msg}")]
    Frame {
        /// The stack (file, folder or dataset) the frame came from.
        source_name: String,
        /// 0-based frame index.
        frame: usize,
        /// What is wrong and what was expected.
        msg: String,
    },
    /// An experiment, scene or view description that is inconsistent.
    #[error("{context}: {msg}")]
    Config {
        /// Where: a file and key, or a parameter name.
        context: String,
        /// What is wrong and what was expected.
        msg: String,
    },
    /// An argument of a library call that is out of its domain.
    #[error("invalid {what}: {msg}")]
    Invalid {
        /// The parameter.
        what: String,
        /// What is wrong and what was expected.
        msg: String,
    },
}

/// Result alias of the core crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), error: source }
    }
    /// A bad file.
    pub fn file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::File { path: path.into(), msg: msg.into() }
    }
    /// A bad configuration value.
    pub fn config(context: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Config { context: context.into(), msg: msg.into() }
    }
    /// A bad argument.
    pub fn invalid(what: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Invalid { what: what.into(), msg: msg.into() }
    }
    /// True for errors caused by the input (exit code 2 in the CLI) rather than the system.
    /// A missing input file or one without read permission counts as input.
    pub fn is_input_error(&self) -> bool {
        match self {
            Error::Io { error, .. } => {
                matches!(error.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied)
            }
            _ => true,
        }
    }
}
