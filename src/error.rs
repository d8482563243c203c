//! Typed errors of the library. Every variant that concerns input names the
//! file and, where known, the frame number, so a message can be acted on.

use std::path::PathBuf;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in eyetone's library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A frame file could not be decoded or is of a kind eyetone does not handle.
    #[error("{path}: frame {frame}: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Its frame number (`-` for a single file without a number).
        frame: FrameLabel,
        /// What was wrong, in words a user can act on.
        reason: String,
    },
    /// The input pattern matched nothing, or the sequence is not consistent.
    #[error("{0}")]
    Sequence(String),
    /// An option is out of its valid range.
    #[error("{0}")]
    InvalidOption(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A statistics, state or report file is malformed or does not match.
    #[error("{path}: {reason}")]
    StateFile {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A PNG could not be encoded or decoded.
    #[error("{path}: frame {frame}: {reason}")]
    Png {
        /// The file.
        path: PathBuf,
        /// Its frame number.
        frame: FrameLabel,
        /// What was wrong.
        reason: String,
    },
    /// A stage of the pipeline failed on a frame (a panic, caught: a bug).
    #[error("{path}: frame {frame}: {stage} failed: {reason}")]
    Stage {
        /// The frame's input file.
        path: PathBuf,
        /// Its frame number.
        frame: FrameLabel,
        /// `decode`, `statistics`, `plan`, `render`, `encode` or `write`.
        stage: &'static str,
        /// What happened.
        reason: String,
    },
    /// A line of a cut list (`--cuts`) is not a frame number.
    #[error("{path}:{line}: not a frame number: {text:?}")]
    CutList {
        /// The list.
        path: PathBuf,
        /// Its 1-based line number.
        line: usize,
        /// The line, without its comment.
        text: String,
    },
    /// A temporal-stability check failed (`eyetone check`).
    #[error("check failed: {0}")]
    CheckFailed(String),
    /// The run was cancelled.
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    /// A decode error for `path` at frame `frame`.
    pub fn decode(path: impl Into<PathBuf>, frame: Option<i64>, reason: impl Into<String>) -> Self {
        Error::Decode { path: path.into(), frame: FrameLabel(frame), reason: reason.into() }
    }

    /// Whether the error is the user's input (exit code 1) rather than a usage error.
    pub fn is_usage(&self) -> bool {
        matches!(self, Error::InvalidOption(_))
    }
}

/// The message of a caught panic (`catch_unwind`'s payload), or `fallback`.
pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send), fallback: &str) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| fallback.into())
}

/// A frame number for messages; `-` when the file carries none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLabel(pub Option<i64>);

impl std::fmt::Display for FrameLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => write!(f, "-"),
        }
    }
}
