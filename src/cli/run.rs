//! `rotorfdi run`: the live daemon beside a flight controller.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use rotorfdi::link::{Address, DaemonConfig, DaemonCore, Link, Recorder, run_daemon};
use rotorfdi_sim::Airframe;

use super::common::load_monitor;

/// Arguments of `rotorfdi run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// MAVLink link: udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT or serial:DEVICE:BAUD.
    #[arg(long, default_value = "udpin:127.0.0.1:14550", value_parser = parse_address)]
    pub connect: Address,
    /// Listen to this vehicle (default: the first autopilot heard).
    #[arg(long)]
    pub system_id: Option<u8>,
    /// Send as this system id (default: the vehicle's).
    #[arg(long)]
    pub own_system_id: Option<u8>,
    /// Send as this component id (default 191, MAV_COMP_ID_ONBOARD_COMPUTER).
    #[arg(long, default_value_t = rotorfdi::link::DEFAULT_COMPONENT_ID)]
    pub component_id: u8,
    /// Folder with region.safetensors, locator-r*.safetensors and optionally detector.json.
    #[arg(long, default_value = "weights")]
    pub weights: PathBuf,
    /// Airframe file the weights were trained for.
    #[arg(long, default_value = "sim/airframes/hexadecarotor.toml")]
    pub airframe: PathBuf,
    /// Record what the daemon sees and decides to this MCAP file (replayable).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// A stream silent for this many milliseconds (wall clock) is stale.
    #[arg(long, default_value_t = 200)]
    pub stale_ms: u32,
}

fn parse_address(text: &str) -> Result<Address, String> {
    text.parse()
        .map_err(|e: rotorfdi::link::AddressError| e.to_string())
}

/// Runs the subcommand: everything that can be wrong with the configuration is checked before
/// the link opens; after that only a signal ends it.
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("reading airframe {}", args.airframe.display()))?;
    let monitor = load_monitor(&args.weights, &airframe)?;
    let config = DaemonConfig {
        vehicle_system_id: args.system_id,
        own_system_id: args.own_system_id,
        component_id: args.component_id,
        stale_after_s: f64::from(args.stale_ms.max(1)) / 1000.0,
        ..DaemonConfig::default()
    };
    let core = DaemonCore::new(monitor, config)?;
    let recorder = match &args.record {
        Some(path) => {
            let file =
                File::create(path).with_context(|| format!("creating {}", path.display()))?;
            Some(Recorder::new(BufWriter::new(file)).context("starting the recording")?)
        }
        None => None,
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async {
        let link = Link::open(&args.connect).await?;
        tracing::info!(
            "rotorfdi daemon on {} for {} ({} rotors)",
            link.description(),
            airframe.name,
            airframe.rotor_count()
        );
        let (_, written) = run_daemon(core, link, recorder, shutdown_signal(), print_event).await;
        if let (Some(path), Some(writer)) = (&args.record, written) {
            writer
                .into_inner()
                .map_err(|e| anyhow::anyhow!("flushing {}: {}", path.display(), e.error()))?;
            tracing::info!("recorded to {}", path.display());
        }
        Ok::<(), anyhow::Error>(())
    })?;
    Ok(ExitCode::SUCCESS)
}

/// One JSON object per line on stdout.
pub fn print_event<E: serde::Serialize>(event: &E) {
    match serde_json::to_string(event) {
        Ok(line) => println!("{line}"),
        Err(error) => tracing::error!("cannot print event: {error}"),
    }
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let interrupt = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut terminate) => {
                tokio::select! {
                    _ = interrupt => {},
                    _ = terminate.recv() => {},
                }
            }
            Err(_) => {
                let _ = interrupt.await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = interrupt.await;
    }
}
