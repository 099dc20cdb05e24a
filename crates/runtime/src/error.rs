//! The runtime's typed error: what went wrong, kept apart by what the caller does about it
//! (the binary maps [`Error::Invalid`] and [`Error::Source`] to exit code 2, the rest to 1).

use std::io;

use follower_capture::CaptureError;
use follower_core::ConfigIssue;

/// A failure of the runtime library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The configuration, an override or an input is unusable; each problem names its key.
    /// Nothing has moved.
    #[error("{}", join(.0))]
    Invalid(Vec<ConfigIssue>),
    /// The camera or recording cannot be opened as asked (a bad source spec or setting).
    #[error(transparent)]
    Source(CaptureError),
    /// The frame source failed while running.
    #[error(transparent)]
    Capture(#[from] CaptureError),
    /// The motor driver or its guard failed.
    #[error(transparent)]
    Motor(#[from] follower_motor::MotorError),
    /// An operating-system call failed (a thread, a signal handler, the output).
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: &'static str,
        /// The operating system's error.
        #[source]
        source: io::Error,
    },
    /// The reader of the output went away (a closed pipe): a quiet end.
    #[error("the output was closed")]
    OutputClosed,
    /// A thread of the daemon panicked (the motors were stopped by the guard's hook).
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

fn join(issues: &[ConfigIssue]) -> String {
    issues
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

impl Error {
    /// One problem with `key`.
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Error::Invalid(vec![ConfigIssue::new(key, problem)])
    }

    /// A failed write of the output: a closed pipe is [`Error::OutputClosed`].
    pub fn output(e: io::Error) -> Self {
        if e.kind() == io::ErrorKind::BrokenPipe {
            Error::OutputClosed
        } else {
            Error::Io {
                what: "writing the output",
                source: e,
            }
        }
    }
}

impl From<ConfigIssue> for Error {
    fn from(issue: ConfigIssue) -> Self {
        Error::Invalid(vec![issue])
    }
}

impl From<Vec<ConfigIssue>> for Error {
    fn from(issues: Vec<ConfigIssue>) -> Self {
        Error::Invalid(issues)
    }
}
