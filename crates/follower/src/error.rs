//! How a subcommand fails, and the exit code that each kind of failure maps to.

use std::fmt;

/// Exit code for bad usage, an invalid configuration or unusable input.
pub const EXIT_USAGE: u8 = 2;
/// Exit code for a failure while running (an output that cannot be written, ...).
pub const EXIT_RUNTIME: u8 = 1;

/// How to get what a build without the `research` feature (the robot's) leaves out.
pub const RESEARCH_HINT: &str = "this follower was built without the research feature (the \
     robot's build); build with the default features: cargo build --release -p follower";

/// A subcommand's failure.
#[derive(Debug)]
pub enum CliError {
    /// Bad usage or unusable input: each line is printed as `error: <line>`, exit 2.
    Usage(Vec<String>),
    /// Something failed while running: printed with its causes, exit 1.
    Runtime(anyhow::Error),
    /// Stdout was closed by its reader (`| head`): stop quietly, exit 0.
    OutputClosed,
}

impl CliError {
    /// A usage error with one message.
    pub fn usage(message: impl fmt::Display) -> Self {
        CliError::Usage(vec![message.to_string()])
    }

    /// The process exit code for this failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => EXIT_USAGE,
            CliError::Runtime(_) => EXIT_RUNTIME,
            CliError::OutputClosed => 0,
        }
    }
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Runtime(e)
    }
}

impl From<follower_runtime::Error> for CliError {
    fn from(e: follower_runtime::Error) -> Self {
        use follower_runtime::Error;
        match e {
            Error::Invalid(issues) => {
                CliError::Usage(issues.iter().map(ToString::to_string).collect())
            }
            Error::Source(e) => CliError::usage(e),
            Error::OutputClosed => CliError::OutputClosed,
            other => CliError::Runtime(anyhow::Error::new(other)),
        }
    }
}

impl From<follower_web::WebError> for CliError {
    fn from(e: follower_web::WebError) -> Self {
        match e {
            // An address that cannot be listened on is the user's to fix: exit 2.
            follower_web::WebError::Listen { .. } => CliError::usage(e),
            other => CliError::Runtime(anyhow::Error::new(other)),
        }
    }
}
