//! `rotorfdi run`: the live daemon beside a flight controller.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use rotorfdi::link::{Address, DaemonConfig, DaemonCore, Link, Recorder, SigningKey, run_daemon};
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
    /// Folder with region.safetensors, locator-r*.safetensors and optionally detector.json
    /// (default: the shipped set for the airframe, `weights/<airframe name>/`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Airframe file the weights were trained for.
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    pub airframe: PathBuf,
    /// Record what the daemon sees and decides to this MCAP file (replayable). Written out
    /// every half second of flight, so a daemon killed outright loses at most that.
    #[arg(long, conflicts_with = "record_dir")]
    pub record: Option<PathBuf>,
    /// Record to a new file in this folder at every start, `flight-<unix seconds>-<pid>.mcap`
    /// (for a service that restarts: no recording overwrites the last one).
    #[arg(long, value_name = "DIR")]
    pub record_dir: Option<PathBuf>,
    /// A stream silent for this many milliseconds (wall clock) is stale.
    #[arg(long, default_value_t = 200)]
    pub stale_ms: u32,
    /// Watch for a second failure: rearm the detector this many seconds after each decision
    /// (flags kept, the autopilot having reallocated). Off by default: the shipped models know
    /// only healthy vehicles (57 % of second failures named on the octo-X, with false second
    /// flags; docs/partial-failures.md).
    #[arg(long, value_name = "SECONDS")]
    pub rearm_after: Option<f64>,
    /// Require MAVLink 2 signing with this 32-byte secret (as SETUP_SIGNING): 64 hex digits,
    /// or @FILE holding them (or the 32 raw bytes). Unsigned, badly signed and replayed frames
    /// are dropped and counted; our frames are signed. Prefer @FILE: a command line is visible
    /// to every user of the machine.
    #[arg(long, value_name = "HEX|@FILE")]
    pub signing_key: Option<String>,
}

/// The key of `--signing-key`: hex digits, or `@FILE`.
pub fn signing_key(arg: &str) -> Result<SigningKey> {
    match arg.strip_prefix('@') {
        Some(path) => {
            let contents =
                std::fs::read(path).with_context(|| format!("reading signing key {path}"))?;
            SigningKey::from_file_contents(&contents)
                .with_context(|| format!("signing key file {path}"))
        }
        None => SigningKey::from_hex(arg).context("--signing-key"),
    }
}

fn parse_address(text: &str) -> Result<Address, String> {
    text.parse()
        .map_err(|e: rotorfdi::link::AddressError| e.to_string())
}

/// A recording's file name unique to this start: the wall clock and the process id.
fn dated_recording_name() -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("flight-{seconds}-{}.mcap", std::process::id())
}

/// Runs the subcommand: everything that can be wrong with the configuration is checked before
/// the link opens; after that only a signal ends it.
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("reading airframe {}", args.airframe.display()))?;
    let weights = super::common::weights_for(args.weights.as_deref(), &airframe)?;
    let monitor = load_monitor(&weights, &airframe)?;
    let config = DaemonConfig {
        vehicle_system_id: args.system_id,
        own_system_id: args.own_system_id,
        component_id: args.component_id,
        stale_after_s: f64::from(args.stale_ms.max(1)) / 1000.0,
        rearm_after_s: args.rearm_after,
        ..DaemonConfig::default()
    };
    let mut core = DaemonCore::new(monitor, config)?;
    if let Some(arg) = &args.signing_key {
        core = core.with_signing(signing_key(arg)?);
    }
    let record = match (&args.record, &args.record_dir) {
        (Some(path), _) => Some(path.clone()),
        (None, Some(dir)) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            Some(dir.join(dated_recording_name()))
        }
        (None, None) => None,
    };
    let recorder = match &record {
        Some(path) => {
            tracing::info!("recording to {}", path.display());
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
        if let (Some(path), Some(writer)) = (&record, written) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunArgs,
    }

    #[test]
    fn the_default_link_listens_on_loopback_only() {
        let cli = Cli::try_parse_from(["rotorfdi"]).unwrap();
        assert!(!cli.run.connect.binds_all_interfaces());
        assert!(matches!(&cli.run.connect, Address::UdpIn { host, .. } if host == "127.0.0.1"));
        assert!(cli.run.signing_key.is_none());
        let open = Cli::try_parse_from(["rotorfdi", "--connect", "udpin:0.0.0.0:14550"]).unwrap();
        assert!(open.run.connect.binds_all_interfaces());
    }

    #[test]
    fn signing_keys_come_from_hex_or_a_file() {
        let hex = "0f".repeat(32);
        assert_eq!(signing_key(&hex).unwrap().bytes(), &[0x0F; 32]);
        let path = std::env::temp_dir().join(format!("rotorfdi-key-{}", std::process::id()));
        std::fs::write(&path, format!("{hex}\n")).unwrap();
        let from_file = signing_key(&format!("@{}", path.display())).unwrap();
        assert_eq!(from_file.bytes(), &[0x0F; 32]);
        std::fs::remove_file(&path).unwrap();
        assert!(signing_key(&format!("@{}", path.display())).is_err());
        assert!(signing_key("0f0f").is_err());
    }
}
