//! `follower run`: the daemon (`follower_runtime::daemon`) with the command line's options,
//! and the live view (`follower_web`) when `--web` or `[web] listen` asks for it.

use follower_runtime::daemon;
use follower_runtime::live::Live;
use follower_web::{WebOptions, WebServer};

use crate::cli::RunArgs;
use crate::error::CliError;

/// Runs `follower run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let options = args.options();
    let (setup, mut daemon) = daemon::prepare(&options)?;
    // The server lives as long as the run: dropped (stopped) after the daemon's last stop.
    let _server = match WebOptions::resolve(args.web, &setup.web)? {
        Some(web) => {
            let live = Live::new(web.stream_fps);
            let server = WebServer::start(&web, live.clone())?;
            daemon = daemon.with_live(live);
            Some(server)
        }
        None => None,
    };
    Ok(daemon::execute(&options, &setup, daemon)?)
}
