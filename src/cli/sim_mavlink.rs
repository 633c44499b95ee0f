//! `rotorfdi sim --mavlink ADDRESS`: the simulator as a live MAVLink vehicle.

use std::fs::File;
use std::io::BufWriter;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use rotorfdi::link::{Address, Link, Pace, SimVehicle, publish_at_internal_rate, run_vehicle};
use rotorfdi_sim::{Airframe, Randomization, Scenario, SimOptions, Simulation};

use super::run::{print_event, shutdown_signal};
use super::sim::SimArgs;

/// MAVLink system id of the simulated vehicle (PX4 SITL's default).
const VEHICLE_SYSTEM_ID: u8 = 1;

/// Flies one flight of `args` as a MAVLink vehicle on `address`, printing what it did as JSON
/// lines, then writes the flight (with the failures injected over MAVLink) to `--out`.
pub fn run(args: &SimArgs, address: &Address) -> Result<ExitCode> {
    if args.batch.is_some() {
        bail!("--mavlink flies one vehicle; it does not combine with --batch");
    }
    let pace = match args.speed {
        Some(speed) if !(speed.is_finite() && speed > 0.0) => {
            bail!("--speed must be a positive number (got {speed})")
        }
        Some(speed) => Pace::Speed(speed),
        None => Pace::Speed(1.0),
    };
    let [scenario_path] = args.scenario.as_slice() else {
        bail!("--mavlink flies exactly one --scenario");
    };
    let airframe = Airframe::from_file(&args.airframe)?;
    let mut scenario = Scenario::from_file(scenario_path)?;
    if args.no_randomize {
        scenario.randomization = Randomization::none();
    }
    publish_at_internal_rate(&mut scenario);
    let options = SimOptions {
        oracle_reallocation_delay_s: args.realloc_delay,
        ..SimOptions::default()
    };
    let sim = Simulation::new(
        &airframe,
        &scenario,
        args.faults.clone(),
        args.seed,
        options,
    )?;
    let duration_s = sim.truth().plan.duration_s;
    let vehicle = SimVehicle::new(sim, VEHICLE_SYSTEM_ID)?.with_airframe_parameters(&airframe);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let vehicle = runtime.block_on(async {
        let link = Link::open(address).await?;
        print_event(&serde_json::json!({
            "event": "started",
            "link": link.description(),
            "airframe": airframe.name,
            "scenario": scenario.name,
            "seed": args.seed,
            "duration_s": duration_s,
            "speed": match pace { Pace::Speed(s) => s, Pace::Unlimited => f64::INFINITY },
            "system_id": VEHICLE_SYSTEM_ID,
        }));
        let vehicle = run_vehicle(vehicle, link, pace, shutdown_signal(), print_event).await;
        Ok::<SimVehicle, anyhow::Error>(vehicle)
    })?;
    let flight = vehicle.into_flight();
    let tmp = args.out.with_extension("mcap.tmp");
    let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    rotorfdi_sim::log::write_mcap(&flight, BufWriter::new(file))
        .with_context(|| format!("writing {}", tmp.display()))?
        .into_inner()
        .map_err(|e| anyhow::anyhow!("flushing {}: {}", tmp.display(), e.error()))?;
    std::fs::rename(&tmp, &args.out)
        .with_context(|| format!("renaming {} to {}", tmp.display(), args.out.display()))?;
    print_event(&serde_json::json!({
        "event": "written",
        "out": args.out.display().to_string(),
        "flight_time_s": flight.attitude.last().map_or(0.0, |a| (a.timestamp_us - flight.truth.boot_offset_us) as f64 * 1e-6),
        "faults": flight.truth.faults,
    }));
    Ok(ExitCode::SUCCESS)
}
