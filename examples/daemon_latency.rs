//! Daemon latency: how long from a telemetry datagram leaving the vehicle to the daemon having
//! run the detector on it and handed whatever it decided to the socket, under a 50 Hz stream
//! and under a 20 000 msg/s flood on the same port; and the process's peak resident memory.
//!
//! ```sh
//! cargo run --release --example daemon_latency -- [--seconds 20] [--flood-rate 20000]
//! ```
//!
//! The daemon side is the real one: the shipped weights in a [`DaemonCore`] on a [`Link`]
//! (`udpin:127.0.0.1:0`, its transport task and channels), driven by the same select loop as
//! `rotorfdi run` on a current-thread runtime, minus the recorder. The vehicle is the simulator
//! as a PX4 vehicle ([`SimVehicle`], fault-free hover, a motor failure injected half way) on a
//! thread of its own, paced in real time and answering the daemon's interval requests, so the
//! streams run at the models' 50 Hz. Each vehicle datagram carries a second frame, a
//! `TIMESYNC` from system 250 with the send instant; the daemon counts it as foreign (that
//! is the probe's only cost), and the loop reads it back *after* the latency sample is
//! taken. The flood comes from a third thread: `ATTITUDE` from another system, one frame per
//! datagram, paced in 1 ms batches.
//!
//! Latency samples are taken for the datagrams that carry `ATTITUDE` or `ATTITUDE_TARGET`
//! (those are the ones that complete a grid step and may run the LSTMs): end to end (send ->
//! decision out: kernel, transport task, channel and scheduling included) and the event loop's
//! share (datagram taken from the channel -> decision out). Peak RSS is
//! `VmHWM` of this whole process, vehicle simulation and senders included: an upper bound for
//! the daemon alone.

use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use mavlink::dialects::common::{COMMAND_LONG_DATA, MavCmd, MavMessage, TIMESYNC_DATA};
use mavlink::{MavHeader, MavlinkVersion};
use rotorfdi::detector::Monitor;
use rotorfdi::link::{
    DaemonConfig, DaemonCore, DaemonEvent, FAILURE_TYPE_OFF, FAILURE_UNIT_SYSTEM_MOTOR,
    FrameParser, Inbound, Link, SimVehicle, encode_frame, publish_at_internal_rate,
};
use rotorfdi_sim::{Airframe, Scenario, SimOptions, Simulation};

/// System id of the latency probes.
const PROBE_SYSTEM_ID: u8 = 250;
/// System id of the flood.
const FLOOD_SYSTEM_ID: u8 = 2;
/// The daemon's timer period, as in `rotorfdi run`.
const DAEMON_TICK: Duration = Duration::from_millis(20);
/// The motor failed half way through each phase.
const FAILED_MOTOR: usize = 8;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn shipped_monitor() -> Result<Monitor> {
    let weights = root().join("weights/hexadecarotor");
    let airframe = Airframe::from_file(&root().join("sim/airframes/hexadecarotor.toml"))?;
    rotorfdi::detector::load_monitor(&weights, &airframe).context("loading the shipped weights")
}

fn sim_vehicle(seed: u64) -> Result<SimVehicle> {
    let airframe = Airframe::from_file(&root().join("sim/airframes/hexadecarotor.toml"))?;
    let mut scenario = Scenario::from_file(&root().join("sim/scenarios/hover_low.toml"))?;
    publish_at_internal_rate(&mut scenario);
    let sim = Simulation::new(&airframe, &scenario, vec![], seed, SimOptions::default())?;
    Ok(SimVehicle::new(sim, 1)?)
}

fn frame(system_id: u8, message: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: u32::from(system_id),
        component_id: 1,
        sequence: 0,
    };
    encode_frame(MavlinkVersion::V2, header, message).unwrap_or_default()
}

fn inject_failure(motor: usize) -> Vec<u8> {
    frame(
        255,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: FAILURE_UNIT_SYSTEM_MOTOR,
            param2: FAILURE_TYPE_OFF,
            param3: motor as f32,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }),
    )
}

fn nanos_since(epoch: Instant) -> i64 {
    i64::try_from(epoch.elapsed().as_nanos()).unwrap_or(i64::MAX)
}

/// The vehicle: flies in real time, sends each frame with a probe, obeys the daemon.
fn fly(
    mut vehicle: SimVehicle,
    port: u16,
    seconds: f64,
    epoch: Instant,
    stop: Arc<AtomicBool>,
) -> Result<()> {
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    socket.connect(("127.0.0.1", port))?;
    socket.set_nonblocking(true)?;
    let mut buffer = vec![0u8; 65_536];
    let start = Instant::now();
    let mut injected = false;
    while !stop.load(Ordering::Relaxed) {
        let flight_s = start.elapsed().as_secs_f64();
        if flight_s > seconds || vehicle.finished() {
            break;
        }
        if !injected && flight_s > seconds / 2.0 {
            vehicle.receive_datagram(&inject_failure(FAILED_MOTOR));
            injected = true;
        }
        vehicle.advance_to(flight_s);
        for bytes in vehicle.outbox().frames.drain(..) {
            let mut datagram = bytes;
            let probe = MavMessage::TIMESYNC(TIMESYNC_DATA {
                tc1: 0,
                ts1: nanos_since(epoch),
                // Broadcast, as a plain time probe.
                ..TIMESYNC_DATA::DEFAULT
            });
            datagram.extend(frame(PROBE_SYSTEM_ID, &probe));
            let _ = socket.send(&datagram);
        }
        vehicle.outbox().events.clear();
        while let Ok(n) = socket.recv(&mut buffer) {
            vehicle.receive_datagram(&buffer[..n]);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

/// The flood: `rate` datagrams per second from another system, in 1 ms batches.
fn flood(port: u16, rate: u64, stop: Arc<AtomicBool>, sent: Arc<AtomicU64>) -> Result<()> {
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    socket.connect(("127.0.0.1", port))?;
    let message = MavMessage::ATTITUDE(mavlink::dialects::common::ATTITUDE_DATA {
        time_boot_ms: 1_000,
        roll: 0.5,
        pitch: -0.5,
        yaw: 0.0,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
    });
    let datagram = frame(FLOOD_SYSTEM_ID, &message);
    let start = Instant::now();
    let mut count = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let due = (start.elapsed().as_secs_f64() * rate as f64) as u64;
        while count < due {
            let _ = socket.send(&datagram);
            count += 1;
        }
        sent.store(count, Ordering::Relaxed);
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

struct Phase {
    latencies_us: Vec<f64>,
    processing_us: Vec<f64>,
    decision_latency_us: Option<f64>,
    decided_motor: Option<usize>,
    flood_sent: u64,
    foreign_frames: u64,
    inbound_dropped: u64,
    attitude_samples: u64,
}

/// The time-stamp of the probe in a vehicle datagram, if it carries telemetry.
fn probe_of(datagram: &[u8]) -> Option<i64> {
    let mut sent_at = None;
    let mut telemetry = false;
    FrameParser::new().push_datagram(datagram, |f| match f.message {
        MavMessage::TIMESYNC(t) if f.header.system_id == u32::from(PROBE_SYSTEM_ID) => {
            sent_at = Some(t.ts1);
        }
        MavMessage::ATTITUDE(_) | MavMessage::ATTITUDE_TARGET(_) => telemetry = true,
        _ => {}
    });
    sent_at.filter(|_| telemetry)
}

async fn run_phase(seconds: f64, flood_rate: u64, seed: u64) -> Result<Phase> {
    let core = DaemonCore::new(shipped_monitor()?, DaemonConfig::default())?;
    let mut link = Link::open(&"udpin:127.0.0.1:0".parse()?).await?;
    let port: u16 = link
        .description()
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .context("bound port")?;
    let epoch = Instant::now();
    let stop = Arc::new(AtomicBool::new(false));
    let flood_sent = Arc::new(AtomicU64::new(0));
    let vehicle = sim_vehicle(seed)?;
    let flier = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || fly(vehicle, port, seconds, epoch, stop))
    };
    let flooder = (flood_rate > 0).then(|| {
        let (stop, sent) = (Arc::clone(&stop), Arc::clone(&flood_sent));
        std::thread::spawn(move || flood(port, flood_rate, stop, sent))
    });

    let mut core = core;
    let now = move || epoch.elapsed().as_secs_f64();
    core.start(now(), link.description());
    let mut latencies_us = Vec::with_capacity((seconds * 200.0) as usize);
    let mut processing_us = Vec::with_capacity((seconds * 200.0) as usize);
    let mut decision_latency_us = None;
    let mut decided_motor = None;
    let mut ticker = tokio::time::interval(DAEMON_TICK);
    let deadline = tokio::time::sleep(Duration::from_secs_f64(seconds + 0.5));
    tokio::pin!(deadline);
    loop {
        let datagram = tokio::select! {
            _ = &mut deadline => break,
            received = link.recv() => match received {
                Some(Inbound::Data(bytes)) => {
                    let taken_at = nanos_since(epoch);
                    core.receive_datagram(now(), &bytes);
                    Some((bytes, taken_at))
                }
                Some(_) => None,
                None => break,
            },
            _ = ticker.tick() => {
                core.tick(now());
                None
            }
        };
        let outbox = core.outbox();
        for frame in outbox.frames.drain(..) {
            link.send(frame);
        }
        outbox.inputs.clear();
        // The decision is out: take the sample before anything else.
        let done = nanos_since(epoch);
        let decided = outbox.events.drain(..).find_map(|e| match e {
            DaemonEvent::FaultDetected { motor, .. } => Some(motor),
            _ => None,
        });
        if let Some((bytes, taken_at)) = &datagram
            && let Some(sent_at) = probe_of(bytes)
        {
            let latency_us = (done - sent_at) as f64 / 1e3;
            latencies_us.push(latency_us);
            processing_us.push((done - taken_at) as f64 / 1e3);
            if decided.is_some() {
                decision_latency_us = Some(latency_us);
            }
        }
        if decided.is_some() {
            decided_motor = decided;
        }
    }
    stop.store(true, Ordering::Relaxed);
    if flier.join().is_err() {
        bail!("the vehicle thread panicked");
    }
    if let Some(handle) = flooder
        && handle.join().is_err()
    {
        bail!("the flood thread panicked");
    }
    let counters = core.counters();
    Ok(Phase {
        latencies_us,
        processing_us,
        decision_latency_us,
        decided_motor,
        flood_sent: flood_sent.load(Ordering::Relaxed),
        foreign_frames: counters.foreign_frames,
        inbound_dropped: link.inbound_dropped(),
        attitude_samples: counters.attitude_samples,
    })
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

fn report(name: &str, seconds: f64, phase: &mut Phase) {
    phase.latencies_us.sort_by(f64::total_cmp);
    let l = &phase.latencies_us;
    println!("{name}:");
    println!(
        "  latency packet in -> decision out over {} telemetry datagrams: p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        l.len(),
        percentile(l, 50.0),
        percentile(l, 99.0),
        l.last().copied().unwrap_or(f64::NAN)
    );
    phase.processing_us.sort_by(f64::total_cmp);
    let p = &phase.processing_us;
    println!(
        "  of which in the event loop (datagram taken from the transport -> decision out): p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        percentile(p, 50.0),
        percentile(p, 99.0),
        p.last().copied().unwrap_or(f64::NAN)
    );
    match (phase.decided_motor, phase.decision_latency_us) {
        (Some(motor), Some(us)) => {
            println!(
                "  motor {FAILED_MOTOR} failed; decided motor {motor}, that datagram took {us:.0} us"
            )
        }
        (Some(motor), None) => println!("  motor {FAILED_MOTOR} failed; decided motor {motor}"),
        _ => println!("  motor {FAILED_MOTOR} failed; no decision within the phase"),
    }
    println!(
        "  attitude samples {}, flood sent {} ({:.0}/s), foreign frames taken {}, datagrams dropped by the daemon's queue {}",
        phase.attitude_samples,
        phase.flood_sent,
        phase.flood_sent as f64 / seconds,
        phase.foreign_frames,
        phase.inbound_dropped
    );
}

fn main() -> Result<()> {
    let mut seconds = 20.0;
    let mut flood_rate = 20_000;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let value = args.next().context("every option takes a value")?;
        match arg.as_str() {
            "--seconds" => seconds = value.parse()?,
            "--flood-rate" => flood_rate = value.parse()?,
            _ => bail!("unknown option {arg} (--seconds S, --flood-rate N)"),
        }
    }
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut stream = runtime.block_on(run_phase(seconds, 0, 31))?;
    report("50 Hz stream", seconds, &mut stream);
    let mut flooded = runtime.block_on(run_phase(seconds, flood_rate, 31))?;
    report(
        &format!("50 Hz stream + {flood_rate} msg/s flood"),
        seconds,
        &mut flooded,
    );
    match peak_rss_kib() {
        Some(kib) => println!(
            "peak RSS (VmHWM, whole process): {:.1} MB",
            kib as f64 / 1024.0
        ),
        None => println!("peak RSS: /proc/self/status not readable"),
    }
    Ok(())
}
