//! `rotorfdi demo`: one simulated motor failure, end to end, through the replay path.
//!
//! Simulate a flight with a motor stop, write it as MCAP, read that file back exactly as
//! `rotorfdi replay` would, push it through the detector built from the shipped weights, and
//! show when the failure happened, when the region and the motor were named, and the figure.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use rotorfdi::feed::seconds;
use rotorfdi::replay::{PlotOptions, ReplayEvent};
use rotorfdi_sim::{Airframe, Fault, Scenario, SimOptions, Simulation};

use super::common::load_monitor;
use super::replay::{Outputs, replay_file, write_outputs};

/// Arguments of `rotorfdi demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Airframe file (the weights must be trained for it).
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    pub airframe: PathBuf,
    /// Scenario file.
    #[arg(long, default_value_os_t = super::common::shipped("sim/scenarios/orbit.toml"))]
    pub scenario: PathBuf,
    /// Motor that stops (1-based).
    #[arg(long, default_value_t = 8)]
    pub motor: usize,
    /// Flight time of the stop, seconds.
    #[arg(long, default_value_t = 20.0)]
    pub fault_time: f64,
    /// Simulation seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Folder for flight.mcap, figure18.png and annotated.mcap.
    #[arg(long, default_value = "demo-out")]
    pub out_dir: PathBuf,
    /// Folder with the trained weights (default: `weights/<airframe name>/`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: DemoArgs) -> Result<ExitCode> {
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("reading airframe {}", args.airframe.display()))?;
    let weights = super::common::weights_for(args.weights.as_deref(), &airframe)?;
    let monitor = load_monitor(&weights, &airframe)?;
    let scenario = Scenario::from_file(&args.scenario)
        .with_context(|| format!("reading scenario {}", args.scenario.display()))?;
    if !(args.fault_time.is_finite() && args.fault_time >= 0.0) {
        bail!("--fault-time must be a non-negative number of seconds");
    }
    let fault = Fault::stop(args.motor, args.fault_time);
    let sim = Simulation::new(
        &airframe,
        &scenario,
        vec![fault],
        args.seed,
        SimOptions::default(),
    )?;
    let duration_s = sim.truth().plan.duration_s;
    if args.fault_time >= duration_s {
        bail!(
            "the {} flight with seed {} lasts {duration_s:.1} s: --fault-time {} is too late",
            scenario.name,
            args.seed,
            args.fault_time
        );
    }
    let flight = sim.run();
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("creating {}", args.out_dir.display()))?;
    let log_path = args.out_dir.join("flight.mcap");
    write_flight(&flight, &log_path)?;
    println!(
        "rotorfdi demo: {} on {} ({} rotors), seed {}, {:.1} s flight, motor {} stops at {:.2} s",
        scenario.name,
        airframe.name,
        airframe.rotor_count(),
        args.seed,
        duration_s,
        args.motor,
        args.fault_time
    );
    println!(
        "  simulated: {} ({} attitude, {} setpoint samples)",
        log_path.display(),
        flight.attitude.len(),
        flight.setpoint.len()
    );

    // From here on only the file is used, exactly as `rotorfdi replay` reads it.
    let done = replay_file(
        &log_path,
        &monitor,
        rotorfdi::replay::ReplayOptions::default(),
    )
    .with_context(|| format!("replaying {}", log_path.display()))?;
    let Some(replay) = &done.replay else {
        bail!(
            "the simulated log cannot be replayed: {:?}",
            done.summary.status
        );
    };
    let origin = seconds(flight.truth.boot_offset_us);
    let outputs = Outputs {
        plot: Some(args.out_dir.join("figure18.png")),
        mcap: Some(args.out_dir.join("annotated.mcap")),
    };
    let title = format!(
        "{} on {}: motor {} stops at {:.2} s (seed {})",
        scenario.name, airframe.name, args.motor, args.fault_time, args.seed
    );
    let problems = write_outputs(
        &done,
        &outputs,
        &PlotOptions {
            title,
            origin_s: origin,
            ..PlotOptions::default()
        },
    );
    if let Some(speed) = done.summary.speed() {
        println!(
            "  replayed from the file: {} samples, {} residual steps in {:.3} s ({speed:.0}× real time)",
            replay.counters.samples, replay.counters.steps, replay.wall_s
        );
    }

    let failure_s = done
        .summary
        .markers
        .iter()
        .find(|m| m.motor == Some(args.motor))
        .map(|m| m.time_s);
    let region_name = |number: usize| {
        monitor
            .detector()
            .partition()
            .regions
            .iter()
            .find(|r| r.number == number)
            .map_or("?", |r| r.name)
    };
    let since = |t: f64| failure_s.map_or(String::new(), |f| format!("{:+.3} s", t - f));
    let mut timeline: Vec<(f64, String, String)> = Vec::new();
    if let Some(f) = failure_s {
        timeline.push((
            f,
            format!(
                "fault injected: motor {} stops (ground truth read from the log)",
                args.motor
            ),
            String::new(),
        ));
    }
    for event in &replay.events {
        match event {
            ReplayEvent::Ready { vehicle_time_s } => timeline.push((
                *vehicle_time_s,
                "windows full, detector watching".into(),
                String::new(),
            )),
            ReplayEvent::InputsChanged {
                vehicle_time_s,
                inputs,
            } => timeline.push((
                *vehicle_time_s,
                format!("deciding from {}", inputs.name()),
                String::new(),
            )),
            ReplayEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                vehicle_time_s,
            } => {
                timeline.push((
                    *first_evidence_time_s,
                    format!(
                        "first evidence for region {region} ({})",
                        region_name(*region)
                    ),
                    since(*first_evidence_time_s),
                ));
                timeline.push((
                    *vehicle_time_s,
                    format!("region {region} ({}) detected", region_name(*region)),
                    since(*vehicle_time_s),
                ));
            }
            ReplayEvent::RegionReleased {
                region,
                vehicle_time_s,
            } => timeline.push((
                *vehicle_time_s,
                format!(
                    "region {region} ({}) released, no motor named",
                    region_name(*region)
                ),
                since(*vehicle_time_s),
            )),
            ReplayEvent::FaultDetected {
                motor,
                decision_time_s,
                ..
            } => {
                let verdict = if *motor == args.motor {
                    "correct"
                } else {
                    "WRONG MOTOR"
                };
                timeline.push((
                    *decision_time_s,
                    format!("motor {motor} located ({verdict})"),
                    since(*decision_time_s),
                ));
            }
            ReplayEvent::SeverityEstimated {
                text,
                vehicle_time_s,
                ..
            } => timeline.push((*vehicle_time_s, text.clone(), since(*vehicle_time_s))),
            ReplayEvent::Reset {
                reason,
                vehicle_time_s,
                ..
            } => timeline.push((
                *vehicle_time_s,
                format!("segment reset: {reason}"),
                String::new(),
            )),
        }
    }
    timeline.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("  timeline (flight time):");
    for (t, text, latency) in &timeline {
        println!("    t = {:8.3} s  {text:<64} {latency}", t - origin);
    }
    match (replay.decisions.first(), failure_s) {
        (Some(d), Some(f)) if d.decision_time_s >= f => println!(
            "  latency: {:.3} s from the failure to the decision (region after {:.3} s)",
            d.decision_time_s - f,
            d.region_confirmed_time_s - f
        ),
        (Some(d), _) => println!(
            "  false alarm: motor {} flagged at {:.3} s, before the failure",
            d.motor,
            d.decision_time_s - origin
        ),
        (None, _) => println!("  no fault was detected"),
    }
    for (label, path) in [("figure", &outputs.plot), ("annotated MCAP", &outputs.mcap)] {
        if let Some(path) = path {
            println!("  {label}: {}", path.display());
        }
    }
    if let Some(problem) = problems.into_iter().next() {
        return Err(problem);
    }
    Ok(ExitCode::SUCCESS)
}

fn write_flight(flight: &rotorfdi_sim::Flight, path: &Path) -> Result<()> {
    let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    rotorfdi_sim::log::write_mcap(flight, BufWriter::new(file))
        .with_context(|| format!("writing {}", path.display()))?
        .into_inner()
        .map_err(|e| anyhow::anyhow!("flushing {}: {}", path.display(), e.error()))?;
    Ok(())
}
