//! The library's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in ptseg-rs.
///
/// Messages are lower case and say what was expected, so that they read well
/// after a caller's own context ("cannot load frame 000001: ...").
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is malformed.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file concerned (or a stand-in such as `<buffer>`).
        path: PathBuf,
        /// 1-based line number, where the problem is on one line.
        line: Option<usize>,
        /// What was wrong.
        message: String,
    },
    /// An argument is outside what the function accepts.
    #[error("invalid {argument}: {message}")]
    InvalidArgument {
        /// The argument's name as the caller knows it.
        argument: String,
        /// What was expected.
        message: String,
    },
    /// A point cloud holds a NaN or infinite coordinate.
    #[error("{what}: point {index} has a non-finite coordinate ({value})")]
    NonFinite {
        /// The cloud concerned (a file name or an argument name).
        what: String,
        /// Index of the first offending point.
        index: usize,
        /// The offending value.
        value: f32,
    },
    /// An objectness scorer failed or broke its contract.
    #[error("scorer: {0}")]
    Scorer(String),
    /// An objectness model could not be loaded or has the wrong shape.
    #[error("model: {0}")]
    Model(String),
    /// The caller's interruption hook fired (Ctrl-C in Python; see
    /// [`with_interrupt_hook`](crate::with_interrupt_hook)).
    #[error("interrupted")]
    Interrupted,
}

/// `Result` with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidArgument`] for `argument`.
    pub fn invalid(argument: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidArgument { argument: argument.into(), message: message.into() }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    /// An [`Error::Parse`] at `line` (1-based) of `path`.
    pub fn parse(path: impl Into<PathBuf>, line: Option<usize>, message: impl Into<String>) -> Self {
        Error::Parse { path: path.into(), line, message: message.into() }
    }
}
