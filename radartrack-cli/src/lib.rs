#![doc = include_str!("../README.md")]

mod args;
mod commands;
mod exit;
mod hardware;
mod live;
mod mcap_sink;
mod output;
mod readout;
mod ros2;
mod session;
mod sink;

pub mod dashboard;

use std::process::ExitCode;

use clap::Parser as _;

use crate::args::{Cli, Command};

/// Runs `radartrack` with the process's arguments and returns its exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            let code = if err.use_stderr() { 2 } else { 0 };
            // clap prints help, version and usage errors itself.
            if err.print().is_err() {
                return ExitCode::from(2);
            }
            return ExitCode::from(code);
        }
    };
    init_logging(&cli.log);
    match dispatch(cli.command) {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(code)) => ExitCode::from(code),
        Err(err) if exit::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            report(&err);
            exit::code_for(&err)
        }
    }
}

/// Runs a command; `Some(code)` for a non-zero exit that is not an error (an interrupted run).
fn dispatch(command: Command) -> anyhow::Result<Option<u8>> {
    match command {
        Command::Simulate(args) => commands::simulate::run(&args),
        Command::Info(args) => commands::info::run(&args).map(|()| None),
        Command::Estimate(args) => commands::estimate::run(&args),
        Command::Demo(args) => commands::demo::run(&args),
        Command::Configure(args) => commands::configure::run(&args).map(|()| None),
        Command::Capture(args) => commands::capture::run(&args),
        Command::Run(args) => commands::run::run(&args),
        Command::Convert(args) => commands::convert::run(&args).map(|()| None),
        Command::EmulateDca(args) => commands::emulate_dca::run(&args).map(|()| None),
        Command::Cfg(args) => commands::cfg::run(&args).map(|()| None),
        Command::Ports(args) => commands::ports::run(&args).map(|()| None),
        Command::EmulateRadar(args) => commands::emulate_radar::run(&args).map(|()| None),
        Command::Plot(args) => commands::plot::run(&args).map(|()| None),
    }
}

#[expect(clippy::print_stderr, reason = "the one place errors reach the user")]
fn report(err: &anyhow::Error) {
    eprintln!("radartrack: error: {}", exit::message(err));
}

fn init_logging(level: &str) {
    let filter = std::env::var("RADARTRACK_LOG").unwrap_or_else(|_| level.to_owned());
    let filter = tracing_subscriber::EnvFilter::try_new(&filter)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    // A second initialisation (tests calling main twice) is harmless; ignore it.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}
