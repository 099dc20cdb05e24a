//! # follower
//!
//! The `follower` command-line tool: the on-robot daemon (`run`), the lockstep bridge
//! (`step`), the detector on recorded frames (`detect`, `bench`), recording and listing
//! cameras (`record`, `cameras`), calibration, the marker's print (`marker`), configuration
//! checks (`check-config`), and the research tools (`sim`, `render`, `train`, `compare`,
//! `generalize`).
//!
//! The research tools, and the PNG plots of `calibrate --plot`, come with the `research`
//! feature (on by default). The robot's build, `--no-default-features`, has neither: its
//! `--help` lists only the robot's commands, and a research command given to it stops with
//! a "built without the research feature" error (exit 2).
//!
//! The daemon itself, its configuration and settings live in the `follower-runtime` library;
//! this binary parses arguments ([`cli`]), calls the library or a subcommand's module, and
//! turns errors into exit codes here and nowhere else: 2 for bad usage, configuration or
//! input, 1 for a failure while running, 0 when stdout's reader goes away.

mod bench;
mod calibrate;
mod cameras;
mod check_config;
mod cli;
#[cfg(feature = "research")]
mod compare;
mod detect;
mod error;
#[cfg(feature = "research")]
mod font;
#[cfg(feature = "research")]
mod generalize;
mod inputs;
mod logging;
mod marker_svg;
mod output;
mod record;
#[cfg(feature = "research")]
mod render;
mod report;
mod run;
#[cfg(feature = "research")]
mod sim;
mod step;
#[cfg(feature = "research")]
mod train;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command};
use crate::error::CliError;

/// The subcommands that only a build with the `research` feature has.
#[cfg(not(feature = "research"))]
const RESEARCH_COMMANDS: [&str; 5] = ["sim", "render", "train", "compare", "generalize"];

fn main() -> ExitCode {
    #[cfg(not(feature = "research"))]
    if let Some(name) = std::env::args_os()
        .nth(1)
        .and_then(|a| a.into_string().ok())
        .filter(|a| RESEARCH_COMMANDS.contains(&a.as_str()))
    {
        eprintln!(
            "error: `follower {name}` is a research tool: {}",
            error::RESEARCH_HINT
        );
        return ExitCode::from(error::EXIT_USAGE);
    }
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Detect(args) => detect::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Marker(args) => marker_svg::run(args),
        Command::CheckConfig(args) => check_config::run(args),
        Command::Step(args) => step::run(args),
        Command::Run(args) => {
            logging::init(args.verbose);
            run::run(args)
        }
        #[cfg(feature = "research")]
        Command::Sim(args) => sim::run(args),
        #[cfg(feature = "research")]
        Command::Render(args) => render::run(args),
        Command::Record(args) => record::run(args),
        Command::Cameras(args) => cameras::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        #[cfg(feature = "research")]
        Command::Train(args) => train::run(args),
        #[cfg(feature = "research")]
        Command::Compare(args) => compare::run(args),
        #[cfg(feature = "research")]
        Command::Generalize(args) => generalize::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            match &e {
                CliError::Usage(lines) => {
                    for line in lines {
                        eprintln!("error: {line}");
                    }
                }
                CliError::Runtime(err) => eprintln!("error: {err:#}"),
                CliError::OutputClosed => {}
            }
            ExitCode::from(e.exit_code())
        }
    }
}
