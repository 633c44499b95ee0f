//! The `rotorfdi` command line: simulator front end, and (as they land) the live daemon,
//! log replay, evaluation and the demo. Each subcommand lives in its own module under `cli/`;
//! this file only parses arguments and sets up logging.
#![forbid(unsafe_code)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser)]
#[command(
    name = "rotorfdi",
    version,
    about = "Actuator fault detection and isolation for multirotors"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one flight (or a batch of randomized flights) and write MCAP logs.
    Sim(cli::sim::SimArgs),
    /// Evaluate the weights end to end on fresh simulated flights (and the baseline beside them).
    Eval(cli::eval::EvalArgs),
    /// The live daemon: watch a vehicle over MAVLink and report motor failures.
    Run(cli::run::RunArgs),
    /// Replay flight logs (MCAP, ULog, tlog) through the detector: events, summary, plot, MCAP.
    Replay(cli::replay::ReplayArgs),
    /// Simulate a motor failure and show the detector catching it, end to end.
    Demo(cli::demo::DemoArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    let args = Args::parse();
    let result = match args.command {
        Command::Sim(a) => cli::sim::run(a),
        Command::Eval(a) => cli::eval::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::Replay(a) => cli::replay::run(a),
        Command::Demo(a) => cli::demo::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
