//! The daemon against a vehicle that is not the weights' airframe: it asks the vehicle for its
//! frame parameters, refuses to flag on a mismatch, says why once (event and STATUSTEXT), and
//! clears a flag raised before the evidence arrived.

use crate::daemon_support::*;
use crate::detector_support::Rig;

use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavParamType, MavSeverity, MavType, PARAM_VALUE_DATA,
};
use rotorfdi::link::{DaemonConfig, DaemonEvent};
use rotorfdi_sim::Airframe;
use rotorfdi_sim::import::px4::{self, Px4Value};

fn reference() -> Airframe {
    Airframe::from_file(&rotorfdi_root().join("sim/airframes/hexadecarotor.toml")).unwrap()
}

fn rotorfdi_root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A harness whose monitor knows its airframe, as `rotorfdi run` builds it.
fn harness() -> Harness {
    let rig = Rig::hexadecarotor();
    let monitor = monitor(&rig).with_airframe(reference());
    Harness::with_monitor(DaemonConfig::default(), rig, monitor)
}

/// PX4's PARAM_VALUE for an integer: the int's bytes in the float.
fn px4_int(name: &str, value: i32) -> MavMessage {
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: f32::from_le_bytes(value.to_le_bytes()),
        param_count: 1000,
        param_index: 0,
        param_id: name.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_INT32,
    })
}

fn airframe_events(h: &Harness) -> Vec<(String, String, bool)> {
    h.events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::Airframe {
                verdict,
                detail,
                flagging,
                ..
            } => Some((verdict.clone(), detail.clone(), *flagging)),
            _ => None,
        })
        .collect()
}

fn texts(h: &Harness) -> Vec<(MavSeverity, String)> {
    h.sent_of(|m| matches!(m, MavMessage::STATUSTEXT(_)))
        .iter()
        .map(|f| match &f.message {
            MavMessage::STATUSTEXT(t) => (t.severity, t.text.to_str().unwrap().to_owned()),
            _ => unreachable!(),
        })
        .collect()
}

#[test]
fn the_daemon_asks_a_px4_vehicle_for_its_rotor_count_and_then_each_rotors_geometry() {
    let mut h = harness();
    h.choose_vehicle(); // PX4, MAV_TYPE octorotor: may be a coaxial octo of 16
    let asked = |h: &Harness| -> Vec<String> {
        h.sent_of(|m| matches!(m, MavMessage::PARAM_REQUEST_READ(_)))
            .iter()
            .map(|f| match &f.message {
                MavMessage::PARAM_REQUEST_READ(r) => r.param_id.to_str().unwrap().to_owned(),
                _ => unreachable!(),
            })
            .collect()
    };
    // The rotor count, and the outputs' thrust curve for the severity estimate.
    assert_eq!(asked(&h), vec!["CA_ROTOR_COUNT", "THR_MDL_FAC"]);
    assert_eq!(
        airframe_events(&h)[0].0,
        "match",
        "{:?}",
        airframe_events(&h)
    );
    h.vehicle_sends(&px4_int("CA_ROTOR_COUNT", 16));
    let all = asked(&h);
    assert_eq!(all.len(), 2 + 16 * 5);
    assert!(all.contains(&"CA_ROTOR15_KM".to_string()));
    // The geometry of the reference, answered rotor by rotor: a match on the geometry.
    for (name, value) in px4::parameters(&reference()) {
        let Px4Value::Float(value) = value else {
            continue; // CA_ROTOR_COUNT, answered above
        };
        h.vehicle_sends(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value,
            param_count: 1000,
            param_index: 0,
            param_id: name.as_str().into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
    }
    let last = airframe_events(&h).pop().unwrap();
    assert_eq!(last.0, "match");
    assert!(
        last.1.contains("PX4 CA_ROTOR_COUNT = 16") && last.1.contains("spin and angle"),
        "{last:?}"
    );
    assert!(texts(&h).is_empty());
    // The vehicle's thrust curve replaces the airframe file's.
    assert_eq!(h.core.monitor().output_map().thrust_expo, 0.0);
    h.vehicle_sends(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: 0.3,
        param_count: 1000,
        param_index: 0,
        param_id: "THR_MDL_FAC".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    assert!((h.core.monitor().output_map().thrust_expo - 0.3).abs() < 1e-6);
}

#[test]
fn a_quadrotor_heartbeat_is_refused_once_and_its_telemetry_never_reaches_the_detector() {
    let mut h = harness();
    h.vehicle_sends(&heartbeat(
        MavType::MAV_TYPE_QUADROTOR,
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
    ));
    let events = airframe_events(&h);
    assert_eq!(events.len(), 1);
    let (verdict, detail, flagging) = &events[0];
    assert_eq!(verdict, "mismatch");
    assert!(!flagging);
    assert!(
        detail.contains("4 rotors") && detail.contains("hexadecarotor (16 rotors)"),
        "{detail}"
    );
    assert_eq!(
        texts(&h),
        vec![(
            MavSeverity::MAV_SEVERITY_WARNING,
            "FDI off: vehicle is not hexadecarotor".to_string()
        )]
    );
    // ArduPilot: the frame parameters were asked for.
    assert!(!h.sent_of(|m| matches!(m, MavMessage::PARAM_REQUEST_READ(r) if r.param_id.to_str() == Ok("FRAME_CLASS"))).is_empty());
    // A residual that would be a failure on the 16-rotor models: nothing reaches them.
    let (roll, pitch) = (h.rig.roll_for(Some(h.rig.region_of(8))), h.rig.pitch_for(8));
    h.steps(400, roll, pitch);
    assert!(h.faults().is_empty());
    assert_eq!(h.core.mask_bits(), 0);
    let counters = h.core.counters();
    assert_eq!(
        counters.monitor.pipeline.measured_samples + counters.monitor.pipeline.setpoint_samples,
        0,
        "{counters:?}"
    );
    assert!(counters.withheld_samples >= 800);
    // The answer that it is a quad X changes nothing: still one warning, still no flag.
    h.vehicle_sends(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: 1.0,
        param_count: 1000,
        param_index: 0,
        param_id: "FRAME_CLASS".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_INT8,
    }));
    assert_eq!(texts(&h).len(), 1);
    assert!(airframe_events(&h).iter().all(|e| e.0 == "mismatch"));
}

#[test]
fn a_flag_raised_before_the_parameters_said_quad_is_cleared() {
    let mut h = harness();
    // A generic multirotor heartbeat says nothing; PX4 so only CA_ROTOR_COUNT is asked.
    h.vehicle_sends(&heartbeat(
        MavType::MAV_TYPE_GENERIC_MULTIROTOR,
        MavAutopilot::MAV_AUTOPILOT_PX4,
    ));
    assert_eq!(airframe_events(&h)[0].0, "unknown");
    let healthy = h.rig.roll_for(None);
    h.steps(20, healthy, 0.0);
    let (roll, pitch) = (h.rig.roll_for(Some(h.rig.region_of(8))), h.rig.pitch_for(8));
    for _ in 0..200 {
        h.step(roll, pitch);
        if !h.faults().is_empty() {
            break;
        }
    }
    assert_eq!(h.faults().len(), 1, "the test models decide");
    assert_ne!(h.core.mask_bits(), 0);
    h.vehicle_sends(&px4_int("CA_ROTOR_COUNT", 4));
    assert_eq!(airframe_events(&h).last().unwrap().0, "mismatch");
    assert_eq!(h.core.mask_bits(), 0, "the flag is withdrawn");
    assert!(h.events.iter().any(|e| matches!(e, DaemonEvent::Reset { reason, flags_cleared: true, .. } if reason == "airframe mismatch")));
    h.steps(300, roll, pitch);
    assert_eq!(h.faults().len(), 1, "no second decision");
}

#[test]
fn a_monitor_without_an_airframe_asks_nothing() {
    // Hand-built monitors (tests, embedders) have no airframe to compare with.
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    assert!(
        h.sent_of(|m| matches!(m, MavMessage::PARAM_REQUEST_READ(_)))
            .is_empty()
    );
    assert!(airframe_events(&h).is_empty());
}

#[test]
fn an_ardupilot_octa_quad_is_recognised_from_its_frame_class_and_type() {
    let rig = Rig::new("octaquad");
    let airframe =
        Airframe::from_file(&rotorfdi_root().join("sim/airframes/octaquad.toml")).unwrap();
    let monitor = monitor(&rig).with_airframe(airframe);
    let mut h = Harness::with_monitor(DaemonConfig::default(), rig, monitor);
    h.vehicle_sends(&heartbeat(
        MavType::MAV_TYPE_OCTOROTOR,
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
    ));
    // ArduPilot converts integers to the float (no bytewise encoding).
    for (name, value) in [("FRAME_CLASS", 4.0), ("FRAME_TYPE", 1.0)] {
        h.vehicle_sends(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value,
            param_count: 1000,
            param_index: 0,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_INT8,
        }));
    }
    let last = airframe_events(&h).pop().unwrap();
    assert_eq!(last.0, "match", "{last:?}");
    assert!(
        last.1
            .contains("ArduPilot FRAME_CLASS 4 (OCTAQUAD), FRAME_TYPE 1 (X)"),
        "{last:?}"
    );
    // The flat octo X (FRAME_CLASS 3) after a reboot into another frame: refused.
    h.vehicle_sends(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: 3.0,
        param_count: 1000,
        param_index: 0,
        param_id: "FRAME_CLASS".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_INT8,
    }));
    let last = airframe_events(&h).pop().unwrap();
    assert_eq!(last.0, "mismatch", "{last:?}");
    assert_eq!(texts(&h).len(), 1);
}

#[test]
fn an_unanswered_question_is_asked_again_every_5_s_three_times_in_all() {
    let count_asks = |h: &Harness, name: &str| {
        h.sent_of(
            |m| matches!(m, MavMessage::PARAM_REQUEST_READ(r) if r.param_id.to_str() == Ok(name)),
        )
        .len()
    };
    let mut h = harness();
    h.choose_vehicle(); // PX4: only CA_ROTOR_COUNT
    assert_eq!(count_asks(&h, "CA_ROTOR_COUNT"), 1);
    h.silence(5.1);
    assert_eq!(
        count_asks(&h, "CA_ROTOR_COUNT"),
        2,
        "lost on UDP, asked again"
    );
    h.silence(30.0);
    assert_eq!(
        count_asks(&h, "CA_ROTOR_COUNT"),
        3,
        "an old PX4 never answers: three asks"
    );
    // An answered question is not asked again; the new ones (each rotor's) get their retries.
    let mut h = harness();
    h.choose_vehicle();
    h.vehicle_sends(&px4_int("CA_ROTOR_COUNT", 16));
    h.silence(5.1);
    assert_eq!(count_asks(&h, "CA_ROTOR_COUNT"), 1);
    assert_eq!(count_asks(&h, "CA_ROTOR3_PX"), 2);
}
