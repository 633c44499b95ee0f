//! End to end over UDP loopback, in one process: the simulator as a MAVLink vehicle and the
//! daemon, faster than real time. The test injects a motor failure with
//! MAV_CMD_INJECT_FAILURE from its own socket, as a ground station would.

use crate::daemon_support as daemon;
use crate::replay_support::shipped_monitor_of;

use std::path::PathBuf;
use std::time::Duration;

use daemon::models::Rig;
use mavlink::dialects::common::{MavCmd, MavMessage, MavResult};
use rotorfdi::detector::{DetectorConfig, Monitor};
use rotorfdi::link::{
    Address, DaemonConfig, DaemonCore, DaemonEvent, FAILURE_TYPE_OFF, FAILURE_UNIT_SYSTEM_MOTOR,
    FrameParser, Link, Pace, Recorder, SimVehicle, VehicleEvent, publish_at_internal_rate,
    run_daemon, run_vehicle,
};
use rotorfdi_residual::PipelineConfig;
use rotorfdi_sim::{Airframe, Scenario, SimOptions, Simulation};
use tokio::sync::{mpsc, oneshot};
use tokio::time::timeout;

type NoRecording = Option<Recorder<std::io::Cursor<Vec<u8>>>>;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn vehicle(seed: u64) -> SimVehicle {
    vehicle_of("hexadecarotor", seed)
}

/// The simulator flying `airframe` in a low hover as a MAVLink vehicle (system 1).
fn vehicle_of(airframe: &str, seed: u64) -> SimVehicle {
    let airframe =
        Airframe::from_file(&root().join(format!("sim/airframes/{airframe}.toml"))).unwrap();
    let mut scenario = Scenario::from_file(&root().join("sim/scenarios/hover_low.toml")).unwrap();
    publish_at_internal_rate(&mut scenario);
    let sim = Simulation::new(&airframe, &scenario, vec![], seed, SimOptions::default()).unwrap();
    // It answers PARAM_REQUEST_READ with its geometry, as PX4 does.
    SimVehicle::new(sim, 1)
        .unwrap()
        .with_airframe_parameters(&airframe)
}

fn inject_failure(motor: usize) -> Vec<u8> {
    daemon::ground_command(
        MavCmd::MAV_CMD_INJECT_FAILURE,
        [FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, motor as f32],
        1,
    )
}

/// A vehicle on `udpin:127.0.0.1:0`, a daemon sending to it, and a ground-station socket.
struct Rigging {
    daemon_events: mpsc::UnboundedReceiver<DaemonEvent>,
    vehicle_events: mpsc::UnboundedReceiver<VehicleEvent>,
    stop_daemon: oneshot::Sender<()>,
    stop_vehicle: oneshot::Sender<()>,
    daemon: tokio::task::JoinHandle<()>,
    vehicle: tokio::task::JoinHandle<SimVehicle>,
    ground: tokio::net::UdpSocket,
}

async fn rig_up(core: DaemonCore, vehicle: SimVehicle, speed: f64) -> Rigging {
    let vehicle_link = Link::open(&"udpin:127.0.0.1:0".parse().unwrap())
        .await
        .unwrap();
    let vehicle_address: Address = vehicle_link
        .description()
        .replace("udpin", "udpout")
        .parse()
        .unwrap();
    let daemon_link = Link::open(&vehicle_address).await.unwrap();
    let ground = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    ground
        .connect(vehicle_address.to_string().trim_start_matches("udpout:"))
        .await
        .unwrap();
    let (daemon_tx, daemon_events) = mpsc::unbounded_channel();
    let (vehicle_tx, vehicle_events) = mpsc::unbounded_channel();
    let (stop_daemon, daemon_stop) = oneshot::channel::<()>();
    let (stop_vehicle, vehicle_stop) = oneshot::channel::<()>();
    let daemon = tokio::spawn(async move {
        run_daemon(
            core,
            daemon_link,
            NoRecording::None,
            async move {
                let _ = daemon_stop.await;
            },
            move |e| {
                let _ = daemon_tx.send(e.clone());
            },
        )
        .await;
    });
    let vehicle = tokio::spawn(run_vehicle(
        vehicle,
        vehicle_link,
        Pace::Speed(speed),
        async move {
            let _ = vehicle_stop.await;
        },
        move |e| {
            let _ = vehicle_tx.send(e.clone());
        },
    ));
    Rigging {
        daemon_events,
        vehicle_events,
        stop_daemon,
        stop_vehicle,
        daemon,
        vehicle,
        ground,
    }
}

/// Receives events until `pred` holds (bounded by `limit` of wall time), keeping every one
/// in `seen` for the failure message.
async fn wait_for<E: Clone + std::fmt::Debug>(
    events: &mut mpsc::UnboundedReceiver<E>,
    seen: &mut Vec<E>,
    limit: Duration,
    pred: impl Fn(&E) -> bool,
) -> E {
    timeout(limit, async {
        loop {
            let event = events.recv().await.expect("event source stopped");
            seen.push(event.clone());
            if pred(&event) {
                return event;
            }
        }
    })
    .await
    .unwrap_or_else(|_| panic!("timed out; events so far: {seen:#?}"))
}

/// The ground station's socket gets the vehicle's ack among its telemetry.
async fn ack_of(ground: &tokio::net::UdpSocket, command: MavCmd) -> MavResult {
    timeout(Duration::from_secs(5), async {
        let mut buffer = vec![0u8; 65_536];
        loop {
            let n = ground.recv(&mut buffer).await.unwrap();
            let mut result = None;
            FrameParser::new().push_datagram(&buffer[..n], |f| {
                if let MavMessage::COMMAND_ACK(a) = f.message
                    && a.command == command
                {
                    result = Some(a.result);
                }
            });
            if let Some(result) = result {
                return result;
            }
        }
    })
    .await
    .expect("no ack")
}

#[test]
fn the_sim_vehicle_and_the_daemon_negotiate_streams_and_take_an_injected_failure() {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        // Hand-made models that never confirm a region: this test is about the plumbing.
        let rig = Rig::hexadecarotor();
        let never = DetectorConfig {
            region_consecutive: u32::MAX,
            ..DetectorConfig::default()
        };
        let monitor = Monitor::new(rig.detector(never), PipelineConfig::default()).unwrap();
        let core = DaemonCore::new(monitor, DaemonConfig::default()).unwrap();
        let mut r = rig_up(core, vehicle(3), 4.0).await;
        let (mut seen, mut vseen) = (Vec::new(), Vec::new());
        let limit = Duration::from_secs(15);
        wait_for(&mut r.daemon_events, &mut seen, limit, |e| {
            matches!(e, DaemonEvent::StreamOk { .. })
        })
        .await;
        let acks = seen
            .iter()
            .filter(|e| matches!(e, DaemonEvent::CommandAck { accepted: true, .. }))
            .count();
        assert_eq!(acks, 2, "{seen:#?}");
        let DaemonEvent::StreamOk {
            attitude_hz,
            setpoint_hz,
            ..
        } = seen.last().unwrap()
        else {
            unreachable!()
        };
        // 50 Hz of vehicle time at 4x is about 200 Hz on the wall clock; PX4's defaults (15 and
        // 2 Hz) would give 60 and 8. Loose bounds: a loaded machine may not keep the pace.
        assert!(*attitude_hz > 70.0 && *setpoint_hz > 40.0, "{seen:#?}");
        while let Ok(e) = r.vehicle_events.try_recv() {
            vseen.push(e);
        }
        for id in [30, 83] {
            assert!(
                vseen.iter().any(|e| matches!(e, VehicleEvent::IntervalSet { message_id, interval_us: Some(20_000), .. } if *message_id == id)),
                "{vseen:#?}"
            );
        }
        r.ground.send(&inject_failure(3)).await.unwrap();
        assert_eq!(
            ack_of(&r.ground, MavCmd::MAV_CMD_INJECT_FAILURE).await,
            MavResult::MAV_RESULT_ACCEPTED
        );
        wait_for(&mut r.vehicle_events, &mut vseen, limit, |e| {
            matches!(e, VehicleEvent::Injected { motors, .. } if motors == &vec![3])
        })
        .await;
        // The daemon keeps streaming healthily through it and never flags.
        tokio::time::sleep(Duration::from_millis(500)).await;
        let _ = r.stop_vehicle.send(());
        let flown = r.vehicle.await.unwrap();
        let _ = r.stop_daemon.send(());
        r.daemon.await.unwrap();
        while let Ok(e) = r.daemon_events.try_recv() {
            seen.push(e);
        }
        assert!(!seen.iter().any(|e| matches!(e, DaemonEvent::FaultDetected { .. })));
        assert!(matches!(seen.last(), Some(DaemonEvent::Stopped { .. })));
        assert_eq!(flown.simulation().truth().faults.len(), 1);
        assert_eq!(flown.simulation().truth().faults[0].motor, 3);
    });
}

#[test]
fn shipped_weights_flag_the_injected_motor_and_the_vehicle_recovers() {
    let Some(monitor) = shipped_monitor_of("hexadecarotor") else {
        return;
    };
    let core = DaemonCore::new(monitor, DaemonConfig::default()).unwrap();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let motor = 8;
        let mut r = rig_up(core, vehicle(11), 2.0).await;
        let (mut seen, mut vseen) = (Vec::new(), Vec::new());
        let limit = Duration::from_secs(30);
        // Let the start-up transient pass with full windows before the failure.
        wait_for(&mut r.vehicle_events, &mut vseen, limit, |e| {
            matches!(e, VehicleEvent::Status { flight_time_s, .. } if *flight_time_s >= 8.0)
        })
        .await;
        while let Ok(e) = r.daemon_events.try_recv() {
            seen.push(e);
        }
        assert!(seen.iter().any(|e| matches!(e, DaemonEvent::Ready { .. })), "{seen:#?}");
        // The daemon asked the vehicle for its geometry and found the weights' airframe.
        assert!(
            seen.iter().any(|e| matches!(e, DaemonEvent::Airframe { verdict, detail, flagging: true, .. }
                if verdict == "match" && detail.contains("PX4 CA_ROTOR_COUNT = 16"))),
            "{seen:#?}"
        );
        assert!(
            !seen.iter().any(|e| matches!(e, DaemonEvent::FaultDetected { .. })),
            "flagged before the injection: {seen:#?}"
        );
        r.ground.send(&inject_failure(motor)).await.unwrap();
        let decision = wait_for(&mut r.daemon_events, &mut seen, limit, |e| {
            matches!(e, DaemonEvent::FaultDetected { .. })
        })
        .await;
        let DaemonEvent::FaultDetected { motor: flagged, .. } = decision else {
            unreachable!()
        };
        assert_eq!(flagged, motor);
        let realloc = wait_for(&mut r.vehicle_events, &mut vseen, limit, |e| {
            matches!(e, VehicleEvent::Reallocated { .. })
        })
        .await;
        let VehicleEvent::Reallocated {
            motors,
            flight_time_s: realloc_at,
            ..
        } = realloc
        else {
            unreachable!()
        };
        assert_eq!(motors, vec![motor]);
        // Three seconds after reallocation the attitude tracks its setpoint within 1°.
        let settled = wait_for(&mut r.vehicle_events, &mut vseen, limit, |e| {
            matches!(e, VehicleEvent::Status { flight_time_s, .. } if *flight_time_s >= realloc_at + 3.0)
        })
        .await;
        let VehicleEvent::Status {
            max_attitude_error_deg,
            ..
        } = settled
        else {
            unreachable!()
        };
        assert!(max_attitude_error_deg < 1.0, "{vseen:#?}");
        let _ = r.stop_vehicle.send(());
        r.vehicle.await.unwrap();
        let _ = r.stop_daemon.send(());
        r.daemon.await.unwrap();
    });
}

#[test]
fn a_simulated_octa_quad_on_the_16_rotor_weights_gets_no_flag_and_the_reason_once() {
    // Its heartbeat (octorotor) allows 16 rotors; its answer CA_ROTOR_COUNT = 8 does not.
    let Some(monitor) = shipped_monitor_of("hexadecarotor") else {
        return;
    };
    let core = DaemonCore::new(monitor, DaemonConfig::default()).unwrap();
    let vehicle = vehicle_of("octaquad", 5);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let mut r = rig_up(core, vehicle, 4.0).await;
        let mut seen = Vec::new();
        let limit = Duration::from_secs(20);
        let event = wait_for(
            &mut r.daemon_events,
            &mut seen,
            limit,
            |e| matches!(e, DaemonEvent::Airframe { verdict, .. } if verdict == "mismatch"),
        )
        .await;
        let DaemonEvent::Airframe {
            detail, flagging, ..
        } = event
        else {
            unreachable!()
        };
        assert!(!flagging);
        assert!(detail.contains("the vehicle has 8 rotors"), "{detail}");
        r.ground.send(&inject_failure(3)).await.unwrap();
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let _ = r.stop_vehicle.send(());
        let _ = r.vehicle.await.unwrap();
        let _ = r.stop_daemon.send(());
        r.daemon.await.unwrap();
        while let Ok(e) = r.daemon_events.try_recv() {
            seen.push(e);
        }
        assert!(
            !seen
                .iter()
                .any(|e| matches!(e, DaemonEvent::FaultDetected { .. }))
        );
        let Some(DaemonEvent::Stopped { counters, .. }) = seen.last() else {
            panic!("{seen:#?}")
        };
        assert!(counters.withheld_samples > 100, "{counters:?}");
    });
}
