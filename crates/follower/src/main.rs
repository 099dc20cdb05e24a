//! # follower
//!
//! The `follower` command-line tool: the on-robot daemon (`run`), the lockstep bridge
//! (`step`), the detector on recorded frames (`detect`, `bench`), recording and listing
//! cameras (`record`, `cameras`), calibration, the marker's print (`marker`), configuration
//! checks (`check-config`), and the research tools (`sim`, `render`, `train`, `compare`).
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
mod compare;
mod detect;
mod error;
mod font;
mod inputs;
mod logging;
mod marker_svg;
mod output;
mod record;
mod render;
mod report;
mod run;
mod sim;
mod step;
mod train;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command};
use crate::error::CliError;

fn main() -> ExitCode {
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
        Command::Sim(args) => sim::run(args),
        Command::Render(args) => render::run(args),
        Command::Record(args) => record::run(args),
        Command::Cameras(args) => cameras::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Train(args) => train::run(args),
        Command::Compare(args) => compare::run(args),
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
