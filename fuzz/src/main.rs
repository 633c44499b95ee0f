//! `rotorfdi-fuzz`: runs every fuzz target (or the named ones) for a bounded time from a fixed
//! seed, prints executions per target, saves crashing inputs and exits 1 if there were any.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use rotorfdi_fuzz::{Budget, Campaign, Target, corpus, fuzz, seeds};

/// Fuzz rotorfdi's file readers on the stable toolchain.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Seconds per target.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Stop a target after this many executions instead (or as well).
    #[arg(long)]
    executions: Option<u64>,
    /// Only this target (repeatable): tlog, mcap, px4_msgs, ulog, weights, airframe, scenario.
    #[arg(long = "target", value_parser = parse_target)]
    targets: Vec<Target>,
    /// Seed of the mutation stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where crashing inputs are saved, one folder per target.
    #[arg(long)]
    crash_dir: Option<PathBuf>,
    /// Write every input to this file before running it (slow): leaves behind an input that
    /// aborts the process, which no panic handler can catch.
    #[arg(long)]
    last_input: Option<PathBuf>,
    /// Regenerate the generated seeds in fuzz/corpus/<target>/ and exit.
    #[arg(long)]
    write_seeds: bool,
}

fn parse_target(name: &str) -> Result<Target, String> {
    Target::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
        format!("unknown target {name:?}; targets: {}", names.join(", "))
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    let targets = if args.targets.is_empty() {
        Target::ALL.to_vec()
    } else {
        args.targets.clone()
    };
    if args.write_seeds {
        return write_seeds(&targets);
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        eprintln!("--seconds must be a positive number");
        return ExitCode::from(2);
    }
    let campaign = Campaign {
        seed: args.seed,
        budget: Budget {
            executions: args.executions,
            time: Some(Duration::from_secs_f64(args.seconds)),
        },
        crash_dir: Some(
            args.crash_dir
                .clone()
                .unwrap_or_else(|| corpus::crate_dir().join("crashes")),
        ),
        last_input: args.last_input.clone(),
        ..Campaign::default()
    };
    println!(
        "| target | seeds | executions | exec/s | truncations | outcomes | corpus | crashes |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut crashed = false;
    for target in targets {
        let (seeds, notes) = match corpus::all_seeds(target) {
            Ok(found) => found,
            Err(e) => {
                eprintln!("error: {}: {e}", target.name());
                return ExitCode::from(2);
            }
        };
        for note in notes {
            eprintln!("{}: {note}", target.name());
        }
        let report = fuzz(target, seeds, &campaign);
        println!(
            "| {} | {} | {} | {:.0} | {} | {} | {} | {} |",
            target.name(),
            report.seeds,
            report.executions,
            report.executions as f64 / report.elapsed.as_secs_f64().max(1e-9),
            report.truncations,
            report.outcomes,
            report.corpus,
            report.crashes.len()
        );
        for crash in &report.crashes {
            crashed = true;
            let place = match (&crash.saved, &crash.save_error) {
                (Some(path), _) => format!("saved to {}", path.display()),
                (None, Some(why)) => why.clone(),
                (None, None) => "not saved".into(),
            };
            eprintln!(
                "CRASH in {} ({} bytes, {place}):\n{}",
                target.name(),
                crash.input.len(),
                crash.message
            );
        }
    }
    if crashed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn write_seeds(targets: &[Target]) -> ExitCode {
    for &target in targets {
        let generated = match seeds::generated(target) {
            Ok(generated) => generated,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        let dir = corpus::corpus_dir(target);
        if let Err(e) = std::fs::create_dir_all(&dir) {
            eprintln!("error: creating {}: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        for (name, bytes) in generated {
            let path = dir.join(&name);
            if let Err(e) = std::fs::write(&path, &bytes) {
                eprintln!("error: writing {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
            println!("{} ({} bytes)", path.display(), bytes.len());
        }
    }
    ExitCode::SUCCESS
}
