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
    #[cfg(feature = "lab")]
    /// Simulate one flight (or a batch of randomized flights) and write MCAP logs.
    Sim(cli::sim::SimArgs),
    #[cfg(feature = "lab")]
    /// Evaluate the weights end to end on fresh simulated flights (and the baseline beside them).
    Eval(cli::eval::EvalArgs),
    /// The live daemon: watch a vehicle over MAVLink and report motor failures.
    Run(cli::run::RunArgs),
    /// Replay flight logs (MCAP, ULog, tlog, DataFlash) through the detector: events, plot, MCAP.
    Replay(cli::replay::ReplayArgs),
    /// Airframe files from autopilot parameters (`import`), and log-against-airframe checks.
    Airframe(cli::airframe::AirframeArgs),
    #[cfg(feature = "lab")]
    /// Simulate a motor failure and show the detector catching it, end to end.
    Demo(cli::demo::DemoArgs),
}

/// Log lines to stderr at `RUST_LOG`'s level (`info` by default; `target=level,...`
/// directives as `tracing_subscriber::filter::Targets` parses them). A `RUST_LOG` that does not
/// parse is reported, not ignored in silence.
fn init_logging() {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    use tracing_subscriber::prelude::*;
    let default = Targets::new().with_default(LevelFilter::INFO);
    let (filter, bad) = match std::env::var("RUST_LOG") {
        Ok(text) => match text.parse::<Targets>() {
            Ok(filter) => (filter, None),
            Err(e) => (default, Some(format!("RUST_LOG={text:?} ignored: {e}"))),
        },
        Err(_) => (default, None),
    };
    tracing_subscriber::registry()
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(filter)
        .init();
    if let Some(message) = bad {
        tracing::warn!("{message}");
    }
}

fn main() -> ExitCode {
    init_logging();
    let args = Args::parse();
    let result = match args.command {
        #[cfg(feature = "lab")]
        Command::Sim(a) => cli::sim::run(a),
        #[cfg(feature = "lab")]
        Command::Eval(a) => cli::eval::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::Replay(a) => cli::replay::run(a),
        Command::Airframe(a) => cli::airframe::run(a),
        #[cfg(feature = "lab")]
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
