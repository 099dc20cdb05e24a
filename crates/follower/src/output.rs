//! JSON lines on a locked, buffered stdout. A reader that goes away (`follower detect ... |
//! head`) ends the run quietly instead of with an error.

use std::io::{self, BufWriter, StdoutLock, Write};

use anyhow::Context;
use serde::Serialize;

use crate::error::CliError;

/// Buffered JSON-lines writer over the locked stdout.
pub struct JsonLines {
    out: BufWriter<StdoutLock<'static>>,
    line: Vec<u8>,
}

impl JsonLines {
    /// Locks stdout for the life of the writer.
    pub fn stdout() -> Self {
        Self {
            out: BufWriter::with_capacity(64 * 1024, io::stdout().lock()),
            line: Vec::with_capacity(1024),
        }
    }

    /// Writes `value` as one JSON line.
    pub fn write<T: Serialize>(&mut self, value: &T) -> Result<(), CliError> {
        self.line.clear();
        serde_json::to_writer(&mut self.line, value)
            .context("serialising an output line")
            .map_err(CliError::Runtime)?;
        self.line.push(b'\n');
        self.out.write_all(&self.line).map_err(io_error)
    }

    /// Flushes everything written so far.
    pub fn flush(&mut self) -> Result<(), CliError> {
        self.out.flush().map_err(io_error)
    }
}

/// Writes `line` and a newline to stdout, flushed (for the tables `compare` and `train`
/// print as they go); a closed pipe is a quiet end ([`io_error`]).
pub fn print_line(line: &str) -> Result<(), CliError> {
    let mut out = io::stdout().lock();
    writeln!(out, "{line}")
        .and_then(|()| out.flush())
        .map_err(io_error)
}

/// Maps a write error on stdout: a closed pipe is a quiet end, anything else a failure.
pub fn io_error(e: io::Error) -> CliError {
    if e.kind() == io::ErrorKind::BrokenPipe {
        CliError::OutputClosed
    } else {
        CliError::Runtime(anyhow::Error::new(e).context("writing to stdout"))
    }
}

pub use follower_core::stats::round;
