//! The event loops: the sans-I/O cores on a [`Link`], driven by tokio timers.

use std::future::Future;
use std::io::{Seek, Write};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::time::{Instant, MissedTickBehavior};

use super::address::Address;
use super::core::DaemonCore;
use super::events::{DaemonCounters, DaemonEvent};
use super::record::Recorder;
use super::transport::{Inbound, Link};
use super::vehicle::{SimVehicle, VehicleEvent};

/// How often the daemon's timers run: fine enough that a 200 ms stale limit is seen within a
/// tenth of itself.
const DAEMON_TICK: Duration = Duration::from_millis(20);
/// How often the simulated vehicle advances at a paced speed.
const VEHICLE_TICK: Duration = Duration::from_millis(2);
/// Flight time advanced per iteration when running as fast as possible.
const UNPACED_STEP_S: f64 = 0.01;

/// Runs the daemon on `link` until `shutdown` completes or the transport stops. Every event
/// goes to `on_event`; with a recorder, inputs and decisions are recorded (a recording error
/// is logged and ends the recording, not the daemon). Returns the final counters and the
/// recorder's output.
pub async fn run_daemon<W: Write + Seek>(
    mut core: DaemonCore,
    mut link: Link,
    mut recorder: Option<Recorder<W>>,
    shutdown: impl Future<Output = ()>,
    mut on_event: impl FnMut(&DaemonEvent),
) -> (DaemonCounters, Option<W>) {
    let epoch = Instant::now();
    let now = move || epoch.elapsed().as_secs_f64();
    // The one reading of the system clock: signature timestamps are Unix time.
    if let Ok(unix) = SystemTime::now().duration_since(UNIX_EPOCH) {
        core.set_unix_time(now(), unix.as_secs_f64());
    }
    if link
        .description()
        .parse::<Address>()
        .is_ok_and(|a| a.binds_all_interfaces())
    {
        tracing::warn!(
            "listening on every interface ({}): anyone on the network can feed the detector",
            link.description()
        );
    }
    let description = link.description().to_string();
    core.start(now(), &description);
    flush_daemon(&mut core, &mut link, &mut recorder, &mut on_event);
    let mut ticker = tokio::time::interval(DAEMON_TICK);
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            received = link.recv() => match received {
                Some(Inbound::Data(bytes)) => {
                    if link.is_datagram() {
                        core.receive_datagram(now(), &bytes);
                    } else {
                        core.receive_stream(now(), &bytes);
                    }
                }
                Some(Inbound::Connected(peer)) => {
                    tracing::info!("connected to {peer}");
                    core.connected(now());
                }
                Some(Inbound::Disconnected(reason)) => {
                    tracing::warn!("link lost: {reason}");
                    core.disconnected(now(), &reason);
                }
                None => break,
            },
            _ = ticker.tick() => core.tick(now()),
        }
        flush_daemon(&mut core, &mut link, &mut recorder, &mut on_event);
    }
    core.note_link_losses(
        link.inbound_dropped(),
        link.dropped(),
        link.foreign_source_datagrams(),
    );
    core.stop(now());
    flush_daemon(&mut core, &mut link, &mut recorder, &mut on_event);
    if link.inbound_dropped() > 0 {
        tracing::warn!(
            "{} datagrams dropped: the daemon fell behind the link",
            link.inbound_dropped()
        );
    }
    if link.dropped() > 0 {
        tracing::warn!(
            "{} frames dropped: the link could not keep up",
            link.dropped()
        );
    }
    let written = recorder.and_then(|r| match r.finish() {
        Ok(w) => Some(w),
        Err(error) => {
            tracing::error!("recording could not be finished: {error}");
            None
        }
    });
    (core.counters(), written)
}

fn flush_daemon<W: Write + Seek>(
    core: &mut DaemonCore,
    link: &mut Link,
    recorder: &mut Option<Recorder<W>>,
    on_event: &mut impl FnMut(&DaemonEvent),
) {
    let outbox = core.outbox();
    for frame in outbox.frames.drain(..) {
        link.send(frame);
    }
    if let Some(r) = recorder.as_mut() {
        let mut result = outbox.inputs.iter().try_for_each(|input| r.input(input));
        if result.is_ok() {
            result = outbox.events.iter().try_for_each(|event| r.event(event));
        }
        if let Err(error) = result {
            tracing::error!("recording stopped: {error}");
            *recorder = None;
        }
    }
    outbox.inputs.clear();
    for event in outbox.events.drain(..) {
        on_event(&event);
    }
}

/// How fast the simulated vehicle flies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// `speed` flight seconds per wall second (1 = real time).
    Speed(f64),
    /// As fast as the machine allows, yielding to the link between short steps.
    Unlimited,
}

/// Flies `vehicle` on `link` until the scenario ends or `shutdown` completes; returns it (for
/// its ground truth).
pub async fn run_vehicle(
    mut vehicle: SimVehicle,
    mut link: Link,
    pace: Pace,
    shutdown: impl Future<Output = ()>,
    mut on_event: impl FnMut(&VehicleEvent),
) -> SimVehicle {
    let epoch = Instant::now();
    let start_s = vehicle.flight_time_s();
    let mut ticker = tokio::time::interval(VEHICLE_TICK);
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    tokio::pin!(shutdown);
    while !vehicle.finished() {
        let target = match pace {
            Pace::Speed(speed) => start_s + epoch.elapsed().as_secs_f64() * speed,
            Pace::Unlimited => vehicle.flight_time_s() + UNPACED_STEP_S,
        };
        vehicle.advance_to(target);
        flush_vehicle(&mut vehicle, &mut link, &mut on_event);
        // Take in everything that already arrived, then wait for the next tick (or the next
        // datagram, whichever is first).
        loop {
            tokio::select! {
                biased;
                _ = &mut shutdown => return vehicle,
                received = link.recv() => match received {
                    Some(Inbound::Data(bytes)) => {
                        if link.is_datagram() {
                            vehicle.receive_datagram(&bytes);
                        } else {
                            vehicle.receive_stream(&bytes);
                        }
                        flush_vehicle(&mut vehicle, &mut link, &mut on_event);
                    }
                    Some(Inbound::Connected(_) | Inbound::Disconnected(_)) => {}
                    None => return vehicle,
                },
                _ = ticker.tick(), if pace != Pace::Unlimited => break,
                _ = tokio::task::yield_now(), if pace == Pace::Unlimited => break,
            }
        }
    }
    vehicle.advance_to(vehicle.flight_time_s());
    flush_vehicle(&mut vehicle, &mut link, &mut on_event);
    // Let the last frames leave before the link is dropped.
    tokio::time::sleep(Duration::from_millis(50)).await;
    vehicle
}

fn flush_vehicle(
    vehicle: &mut SimVehicle,
    link: &mut Link,
    on_event: &mut impl FnMut(&VehicleEvent),
) {
    let outbox = vehicle.outbox();
    for frame in outbox.frames.drain(..) {
        link.send(frame);
    }
    for event in outbox.events.drain(..) {
        on_event(&event);
    }
}
