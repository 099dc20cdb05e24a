//! `follower run`: the daemon (`follower_runtime::daemon`) with the command line's options.

use crate::cli::RunArgs;
use crate::error::CliError;

/// Runs `follower run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    Ok(follower_runtime::daemon::run(&args.options())?)
}
