//! `rotorfdi airframe`: airframe files from the autopilot's parameters, and whether a log's
//! vehicle is a given airframe.
//!
//! `import` reads a parameter file (QGroundControl `.params`, ArduPilot `.param` / `.parm`) or
//! a flight log (ULog, tlog, DataFlash: the parameters it starts with) and writes the airframe
//! TOML, with the source and every assumption in its header and on stderr. `check` says, per
//! log, whether its vehicle matches an airframe file: what replay does before it replays.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use rotorfdi_flightlog::{
    LogFormat, detect_format, parse_parameter_file, read_dataflash, read_flight,
};
use rotorfdi_sim::Airframe;
use rotorfdi_sim::import::{self, Assumed, Parameters, Verdict};

/// Arguments of `rotorfdi airframe`.
#[derive(Args, Debug)]
pub struct AirframeArgs {
    #[command(subcommand)]
    command: AirframeCommand,
}

#[derive(Subcommand, Debug)]
enum AirframeCommand {
    /// Write an airframe file from PX4 (CA_ROTOR*) or ArduPilot (FRAME_CLASS/TYPE) parameters.
    Import(ImportArgs),
    /// Say whether each log's vehicle is the given airframe (rotor count, geometry, numbering).
    Check(CheckArgs),
}

/// Arguments of `rotorfdi airframe import`.
#[derive(Args, Debug)]
struct ImportArgs {
    /// A parameter file (.params, .param, .parm) or a flight log (ULog, tlog, DataFlash .BIN).
    source: PathBuf,
    /// The airframe's name (default: the source's file stem).
    #[arg(long)]
    name: Option<String>,
    /// Arm length in metres, for ArduPilot frames (their tables give angles only).
    #[arg(long)]
    arm_length: Option<f64>,
    /// Full-command thrust of one rotor in newtons, for ArduPilot frames.
    #[arg(long)]
    max_thrust: Option<f64>,
    /// Write the file here instead of standard output.
    #[arg(long, short)]
    out: Option<PathBuf>,
}

/// Arguments of `rotorfdi airframe check`.
#[derive(Args, Debug)]
struct CheckArgs {
    /// Flight logs or parameter files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The airframe file to compare with (the one the weights were trained for).
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    airframe: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: AirframeArgs) -> Result<ExitCode> {
    match args.command {
        AirframeCommand::Import(a) => run_import(a),
        AirframeCommand::Check(a) => run_check(a),
    }
}

/// The parameters (and heartbeat vehicle type) a parameter file or a log gives.
fn parameters_of(path: &Path) -> Result<(Parameters, Option<u8>)> {
    let bytes = std::fs::read(path).context("cannot read the file")?;
    if let Some(format) = detect_format(&bytes) {
        // The parameters, not the flight: a DataFlash log too slow to replay (10 Hz attitude)
        // still says what the vehicle is.
        let flight = match format {
            LogFormat::DataFlash => read_dataflash(&bytes),
            _ => read_flight(&bytes),
        }
        .context("reading the log")?;
        return Ok((flight.parameters, flight.vehicle_type));
    }
    let text = std::str::from_utf8(&bytes)
        .context("neither a flight log (MCAP, ULog, tlog, DataFlash) nor a text parameter file")?;
    let file = parse_parameter_file(text).context("reading the parameter file")?;
    for warning in &file.warnings {
        eprintln!("{}: note: {warning}", path.display());
    }
    Ok((file.parameters, None))
}

fn run_import(args: ImportArgs) -> Result<ExitCode> {
    let source = args.source.display().to_string();
    let (params, _) = parameters_of(&args.source).with_context(|| source.clone())?;
    let mut assumed = Assumed::default();
    for (value, slot, what) in [
        (args.arm_length, &mut assumed.arm_length_m, "--arm-length"),
        (args.max_thrust, &mut assumed.max_thrust_n, "--max-thrust"),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > 0.0) {
                bail!("{what} {v}: must be a positive number");
            }
            *slot = v;
        }
    }
    let name = args.name.unwrap_or_else(|| {
        args.source
            .file_stem()
            .map_or_else(|| "imported".into(), |s| s.to_string_lossy().into_owned())
    });
    let imported = import::import(&params, &name, &assumed).with_context(|| source.clone())?;
    eprintln!(
        "{source}: {} rotors from {}",
        imported.airframe.rotor_count(),
        imported.source
    );
    for line in &imported.assumptions {
        eprintln!("  assumed: {line}");
    }
    let text = import::to_toml(&imported);
    // What was written must load as an airframe file: the same checks as every other.
    Airframe::from_toml(&text).context("the imported airframe does not load back")?;
    match &args.out {
        Some(path) => {
            std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?
        }
        None => print!("{text}"),
    }
    Ok(ExitCode::SUCCESS)
}

fn run_check(args: CheckArgs) -> Result<ExitCode> {
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("reading airframe {}", args.airframe.display()))?;
    let mut failed = false;
    for path in &args.files {
        let name = path.display();
        match parameters_of(path) {
            Ok((params, mav_type)) => {
                match import::check(&airframe, &import::claim(&params, mav_type)) {
                    Verdict::Match { evidence } => println!("{name}: match: {evidence}"),
                    Verdict::Unknown => println!(
                        "{name}: unknown: the file names no airframe (no CA_ROTOR_COUNT, \
                         FRAME_CLASS, MAV_TYPE or heartbeat)"
                    ),
                    Verdict::Mismatch { reason } => {
                        failed = true;
                        println!("{name}: mismatch: {reason}");
                    }
                }
            }
            Err(e) => {
                failed = true;
                eprintln!("error: {name}: {e:#}");
            }
        }
    }
    Ok(if failed {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
