//! `follower step`: the lockstep bridge (`follower_runtime::bridge`) on stdin and stdout.

use std::io::{self, BufWriter};

use follower_runtime::bridge::bridge;
use follower_runtime::Settings;

use crate::cli::StepArgs;
use crate::error::CliError;

/// Runs `follower step` on stdin and stdout.
pub fn run(args: &StepArgs) -> Result<(), CliError> {
    let setup = Settings::from_config(args.config.as_deref())?;
    let stdin = io::stdin();
    let stdout = io::stdout();
    Ok(bridge(
        &setup,
        &mut stdin.lock(),
        &mut BufWriter::new(stdout.lock()),
    )?)
}
