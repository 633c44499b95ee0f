//! `rotorfdi sim`: one flight to one MCAP or ULog file, or a randomized batch into a folder.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rotorfdi_sim::{
    Airframe, Fault, PhysicsMember, Randomization, Scenario, SimOptions, Simulation,
};

use super::common::scenario_files;

/// Arguments of `rotorfdi sim`.
#[derive(Args, Debug)]
pub struct SimArgs {
    /// Airframe file (sim/airframes/*.toml).
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    pub airframe: PathBuf,
    /// Scenario file; with --batch, several files or folders of them (flights cycle through them).
    #[arg(long, num_args = 1.., required = true)]
    pub scenario: Vec<PathBuf>,
    /// Motor failure MOTOR@SECONDS (a stop, spun down through the motor lag),
    /// MOTOR@SECONDS:MODE (MODE: coast, propeller_loss, brake, spin_down) or
    /// MOTOR@SECONDS:REMAINING[:ramp=S][:vibration=V] (partial loss, as a step or a ramp over S
    /// seconds, V the cut propeller's once-per-rev thrust fluctuation); repeatable.
    #[arg(long = "fault", value_parser = parse_fault)]
    pub faults: Vec<Fault>,
    /// Random seed: the same seed gives a byte-identical log.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output file (single flight: `.ulg` writes a PX4 ULog, anything else MCAP) or folder
    /// (--batch, MCAP files).
    #[arg(long)]
    pub out: PathBuf,
    /// Fly the nominal vehicle in still air with noise-free sensors.
    #[arg(long)]
    pub no_randomize: bool,
    /// Reallocate on B_f this many seconds after each motor stops (an oracle fault manager).
    #[arg(long)]
    pub realloc_delay: Option<f64>,
    /// Write this many randomized flights (seeds seed, seed+1, ...) into the --out folder.
    #[arg(long)]
    pub batch: Option<usize>,
    /// With --batch: probability that a flight gets one random motor stop.
    #[arg(long, default_value_t = 0.8)]
    pub fault_probability: f64,
    /// Fly as a live MAVLink vehicle on this link (e.g. udpout:127.0.0.1:14550), taking
    /// MAV_CMD_INJECT_FAILURE and FDI_MASK; the flight is written to --out at the end.
    #[arg(long, value_parser = parse_address)]
    pub mavlink: Option<rotorfdi::link::Address>,
    /// Fly only this member of the physics family (repeatable): e.g. `coast` makes every
    /// drawn stop of `--batch` a coast, `ardupilot` flies ArduPilot's attitude controller.
    #[arg(long, value_name = "MEMBER", value_parser = PhysicsMember::parse)]
    pub physics: Vec<PhysicsMember>,
    /// With --mavlink: fly in real time (the default).
    #[arg(long, requires = "mavlink", conflicts_with = "speed")]
    pub realtime: bool,
    /// With --mavlink: fly this many times faster than real time.
    #[arg(long, requires = "mavlink")]
    pub speed: Option<f64>,
}

fn parse_address(text: &str) -> Result<rotorfdi::link::Address, String> {
    text.parse()
        .map_err(|e: rotorfdi::link::AddressError| e.to_string())
}

fn parse_fault(text: &str) -> Result<Fault, String> {
    Fault::parse(text)
}

/// Runs the subcommand.
pub fn run(args: SimArgs) -> Result<ExitCode> {
    if let Some(address) = &args.mavlink {
        return super::sim_mavlink::run(&args, address);
    }
    let airframe = Airframe::from_file(&args.airframe)?;
    let options = SimOptions {
        oracle_reallocation_delay_s: args.realloc_delay,
        ..SimOptions::default()
    };
    match args.batch {
        None => {
            let [scenario_path] = args.scenario.as_slice() else {
                bail!("a single flight takes exactly one --scenario (use --batch for several)");
            };
            let mut scenario = Scenario::from_file(scenario_path)?;
            if args.no_randomize {
                scenario.randomization = Randomization::none();
            }
            restrict_physics(&mut scenario, &args.physics);
            let flight =
                Simulation::new(&airframe, &scenario, args.faults, args.seed, options)?.run();
            write_flight(&flight, &airframe, &args.out)?;
            println!(
                "{}: {} on {}, seed {}, {:.1} s, {} attitude / {} setpoint samples, faults {:?}",
                args.out.display(),
                scenario.name,
                airframe.name,
                args.seed,
                flight.truth.plan.duration_s,
                flight.attitude.len(),
                flight.setpoint.len(),
                flight
                    .truth
                    .faults
                    .iter()
                    .map(|f| format!(
                        "motor {}@{:.2}s ({})",
                        f.motor,
                        f.time_s,
                        rotorfdi::eval::stop_mode_name(&f.kind)
                    ))
                    .collect::<Vec<_>>()
            );
            Ok(ExitCode::SUCCESS)
        }
        Some(count) => batch(&airframe, &args, count, &options),
    }
}

/// Narrows a scenario's physics family to the `--physics` members.
fn restrict_physics(scenario: &mut Scenario, members: &[PhysicsMember]) {
    let r = &mut scenario.randomization;
    for member in members {
        member.restrict(&mut r.physics, &mut r.spin_inertia_scale);
    }
}

/// The flight as MCAP, or as PX4 ULog for a `.ulg` path: the ULog starts with the airframe's
/// `CA_ROTOR*` parameters, as a PX4 log does, so replay can check it against the weights.
fn write_flight(flight: &rotorfdi_sim::Flight, airframe: &Airframe, path: &Path) -> Result<()> {
    // Write next to the target and rename, so an interrupted run never leaves a half file
    // under the final name.
    let ulog = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ulg"));
    let tmp = path.with_extension(if ulog { "ulg.tmp" } else { "mcap.tmp" });
    let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let written = if ulog {
        rotorfdi_sim::log::write_ulog_of(flight, airframe, BufWriter::new(file))
    } else {
        rotorfdi_sim::log::write_mcap(flight, BufWriter::new(file))
    };
    written
        .with_context(|| format!("writing {}", tmp.display()))?
        .into_inner()
        .map_err(|e| anyhow::anyhow!("flushing {}: {}", tmp.display(), e.error()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

fn batch(
    airframe: &Airframe,
    args: &SimArgs,
    count: usize,
    options: &SimOptions,
) -> Result<ExitCode> {
    if !(0.0..=1.0).contains(&args.fault_probability) {
        bail!("--fault-probability must be in [0, 1]");
    }
    let mut scenarios: Vec<Scenario> = scenario_files(&args.scenario)?
        .iter()
        .map(|p| Scenario::from_file(p))
        .collect::<Result<_, _>>()?;
    for scenario in &mut scenarios {
        restrict_physics(scenario, &args.physics);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let progress = ProgressBar::new(count as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} flights {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let next = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(count.max(1));
    let results: Vec<Result<()>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= count {
                            return Ok(());
                        }
                        let seed = args.seed + i as u64;
                        let scenario = &scenarios[i % scenarios.len()];
                        let mut sim =
                            Simulation::new(airframe, scenario, vec![], seed, options.clone())?;
                        let fault = random_fault(
                            airframe,
                            sim.truth().plan.duration_s,
                            seed,
                            args.fault_probability,
                        );
                        // The stop mode is drawn from the scenario's physics family.
                        let fault = match fault {
                            Some(f) => Some(sim.inject_drawn_stop(f.motor, f.time_s)?),
                            None => None,
                        };
                        let flight = sim.run();
                        let tag =
                            fault.map_or("nofault".to_string(), |f| format!("m{:02}", f.motor));
                        write_flight(
                            &flight,
                            airframe,
                            &args
                                .out
                                .join(format!("flight-{seed:06}-{}-{tag}.mcap", scenario.name)),
                        )?;
                        progress.inc(1);
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("worker panicked")))
            })
            .collect()
    });
    progress.finish_and_clear();
    for r in results {
        r?;
    }
    println!("wrote {count} flights to {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// A fault drawn from the flight's own seed, so a batch entry is reproducible alone (its
/// motor and time; the simulation draws how it stops).
fn random_fault(
    airframe: &Airframe,
    duration_s: f64,
    seed: u64,
    probability: f64,
) -> Option<Fault> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_fa17);
    if !rng.random_bool(probability) {
        return None;
    }
    let motor = rng.random_range(1..=airframe.rotor_count());
    // After the start-up transient, and early enough to see the vehicle's response.
    let latest = (duration_s - 5.0).max(5.0);
    Some(Fault::stop(motor, rng.random_range(5.0..=latest)))
}
