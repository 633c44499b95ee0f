//! The daemon's transports under hostile conditions, on real loopback sockets: a TCP link that
//! drops and comes back by itself, a UDP burst that is taken or dropped and counted, and a
//! `udpout` link that takes datagrams only from its destination host.

use crate::daemon_support as daemon;

use std::time::Duration;

use daemon::*;
use mavlink::MavlinkVersion;
use mavlink::dialects::common::{MavCmd, MavMessage};
use rotorfdi::link::{
    DaemonConfig, DaemonCore, DaemonCounters, DaemonEvent, FrameParser, Link, Recorder, run_daemon,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::{mpsc, oneshot};
use tokio::time::timeout;

type NoRecording = Option<Recorder<std::io::Cursor<Vec<u8>>>>;

/// The daemon's events, its stop switch and its task.
type RunningDaemon = (
    mpsc::UnboundedReceiver<DaemonEvent>,
    oneshot::Sender<()>,
    tokio::task::JoinHandle<DaemonCounters>,
);

/// Opens `address` and runs a daemon with the test models on it in the background; returns the
/// link's description (which holds the bound port) and the running daemon.
async fn spawn_daemon_on(address: &str) -> (String, RunningDaemon) {
    let rig = models::Rig::hexadecarotor();
    let core = DaemonCore::new(monitor(&rig), DaemonConfig::default()).unwrap();
    let link = Link::open(&address.parse().unwrap()).await.unwrap();
    let description = link.description().to_string();
    let (events_tx, events) = mpsc::unbounded_channel();
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        let (counters, _) = run_daemon(
            core,
            link,
            NoRecording::None,
            async move {
                let _ = stopped.await;
            },
            move |e| {
                let _ = events_tx.send(e.clone());
            },
        )
        .await;
        counters
    });
    (description, (events, stop, task))
}

fn any_fault_detected(seen: &[DaemonEvent]) -> bool {
    seen.iter()
        .any(|e| matches!(e, DaemonEvent::FaultDetected { .. }))
}

async fn next_event(
    events: &mut mpsc::UnboundedReceiver<DaemonEvent>,
    seen: &mut Vec<DaemonEvent>,
    pred: impl Fn(&DaemonEvent) -> bool,
) {
    timeout(Duration::from_secs(20), async {
        loop {
            let event = events.recv().await.expect("daemon stopped");
            let done = pred(&event);
            seen.push(event);
            if done {
                return;
            }
        }
    })
    .await
    .unwrap_or_else(|_| panic!("timed out; events so far: {seen:#?}"));
}

/// Reads from `socket` until the daemon's interval requests arrive.
async fn interval_requests_on(socket: &mut tokio::net::TcpStream) -> usize {
    let mut parser = FrameParser::new();
    let mut buffer = vec![0u8; 4096];
    timeout(Duration::from_secs(20), async {
        let mut requests = 0;
        while requests < 2 {
            let n = socket.read(&mut buffer).await.unwrap();
            assert!(n > 0, "the daemon closed the connection");
            parser.push_stream(&buffer[..n], |f| {
                if matches!(&f.message, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL) {
                    requests += 1;
                }
            });
        }
        requests
    })
    .await
    .expect("no interval requests")
}

#[test]
fn the_tcp_link_comes_back_by_itself_after_a_real_outage() {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let port = listener.local_addr().unwrap().port();
        let (_, (mut events, stop, task)) =
            spawn_daemon_on(&format!("tcpout:127.0.0.1:{port}")).await;
        let mut seen = Vec::new();
        let (mut vehicle, _) = listener.accept().await.unwrap();
        next_event(&mut events, &mut seen, |e| {
            matches!(e, DaemonEvent::Connected { .. })
        })
        .await;
        vehicle
            .write_all(&frame_from(MavlinkVersion::V2, 1, 1, &px4_heartbeat()))
            .await
            .unwrap();
        assert_eq!(interval_requests_on(&mut vehicle).await, 2);
        // The vehicle end goes away; the daemon notices and reconnects with no help.
        drop(vehicle);
        next_event(&mut events, &mut seen, |e| {
            matches!(e, DaemonEvent::Disconnected { .. })
        })
        .await;
        let (mut vehicle, _) = timeout(Duration::from_secs(20), listener.accept())
            .await
            .expect("no reconnect")
            .unwrap();
        next_event(&mut events, &mut seen, |e| {
            matches!(e, DaemonEvent::Connected { .. })
        })
        .await;
        // The vehicle is still known, so the streams are asked for at once.
        assert_eq!(interval_requests_on(&mut vehicle).await, 2);
        let _ = stop.send(());
        let counters = task.await.unwrap();
        assert_eq!(counters.link_inbound_dropped, 0);
        assert!(!any_fault_detected(&seen));
    });
}

#[test]
fn a_loopback_udp_burst_is_taken_or_dropped_and_counted_never_queued_without_bound() {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let (description, (mut events, stop, task)) = spawn_daemon_on("udpin:127.0.0.1:0").await;
        let port: u16 = description.rsplit(':').next().unwrap().parse().unwrap();
        let mut seen = Vec::new();
        next_event(&mut events, &mut seen, |e| {
            matches!(e, DaemonEvent::Started { .. })
        })
        .await;
        // 2 s worth of a 20 000 msg/s flood, sent as fast as the machine allows.
        let burst = 40_000u64;
        let sender = std::thread::spawn(move || {
            let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
            socket.connect(("127.0.0.1", port)).unwrap();
            let frame = frame_from(MavlinkVersion::V2, 9, 1, &attitude(1_000));
            for _ in 0..burst {
                let _ = socket.send(&frame);
            }
        });
        sender.join().unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        let _ = stop.send(());
        let counters = task.await.unwrap();
        let taken = counters.foreign_frames;
        // The kernel may drop some too (uncounted); nothing is both taken and dropped.
        assert!(
            taken + counters.link_inbound_dropped <= burst,
            "{counters:?}"
        );
        assert!(taken > 0);
        assert_eq!(counters.attitude_samples, 0);
        assert!(!any_fault_detected(&seen));
    });
}

#[test]
fn a_udpout_link_takes_datagrams_only_from_its_destination_host() {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let vehicle = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let Ok(intruder) = tokio::net::UdpSocket::bind("127.0.0.2:0").await else {
            println!("skipping: 127.0.0.2 is not usable here");
            return;
        };
        let port = vehicle.local_addr().unwrap().port();
        let (_, (mut events, stop, task)) =
            spawn_daemon_on(&format!("udpout:127.0.0.1:{port}")).await;
        let mut seen = Vec::new();
        // The daemon's first heartbeat tells us its port.
        let mut buffer = vec![0u8; 2048];
        let (_, daemon_at) = timeout(Duration::from_secs(20), vehicle.recv_from(&mut buffer))
            .await
            .expect("no heartbeat from the daemon")
            .unwrap();
        // Another host on the network claims to be a vehicle first; then the real one speaks.
        intruder
            .send_to(
                &frame_from(MavlinkVersion::V2, 7, 1, &px4_heartbeat()),
                daemon_at,
            )
            .await
            .unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
        vehicle
            .send_to(
                &frame_from(MavlinkVersion::V2, 1, 1, &px4_heartbeat()),
                daemon_at,
            )
            .await
            .unwrap();
        next_event(&mut events, &mut seen, |e| {
            matches!(e, DaemonEvent::Vehicle { .. })
        })
        .await;
        let _ = stop.send(());
        let counters = task.await.unwrap();
        assert!(
            seen.iter()
                .any(|e| matches!(e, DaemonEvent::Vehicle { system_id: 1, .. })),
            "{seen:#?}"
        );
        assert_eq!(counters.link_foreign_sources, 1);
        assert_eq!(counters.foreign_frames, 0);
    });
}
