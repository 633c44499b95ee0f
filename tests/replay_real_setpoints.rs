//! PX4's torque and thrust setpoints as the motor commands' source, on a real PX4 log: PX4
//! 1.14's default logging profile writes `actuator_motors` every 100 ms and both setpoints every
//! 20 ms (`pyulog/sample_px4_events.ulg` in `../shared/data/real`). Our reproduction of PX4's
//! normalised allocation (`rotorfdi_sim::Px4Mix`) must give back what PX4's own allocator
//! logged, and replay must take the 50 Hz setpoints over the 10 Hz outputs.

use crate::replay_support;

use replay_support::*;
use rotorfdi::replay::{ALLOCATED_SETPOINTS, FileStatus, ReplayOptions};
use rotorfdi_flightlog::read_flight;
use rotorfdi_sim::import::{Assumed, import};
use rotorfdi_sim::{Effectiveness, Px4Mix};

const LOG: &str = "pyulog/sample_px4_events.ulg";

#[test]
fn px4_s_own_allocation_of_its_logged_setpoints_is_what_px4_mix_gives() {
    let Some(dir) = real_data() else { return };
    let data = read_flight(&std::fs::read(dir.join(LOG)).unwrap()).unwrap();
    // The vehicle's geometry from its own CA_ROTOR* parameters (an x500: not a square quad).
    let airframe = import(&data.parameters, "x500", &Assumed::default())
        .unwrap()
        .airframe;
    let mix = Px4Mix::from_effectiveness(&Effectiveness::from_airframe(&airframe));
    let motors = &data.outputs[0];
    assert_eq!(motors.source, "actuator_motors (control)");
    let setpoints = &data.control_setpoints;
    assert!(
        setpoints.len() > 4 * motors.records.len(),
        "50 Hz against 10 Hz"
    );
    let mut allocated = [0.0; 4];
    let (mut compared, mut worst) = (0, 0.0_f64);
    for record in &motors.records {
        let logged: Vec<f64> = record.values[..4].iter().map(|&v| f64::from(v)).collect();
        // Disarmed (NaN) and idling outputs are not the allocation's.
        if logged.iter().any(|v| !v.is_finite()) || logged.iter().sum::<f64>() < 0.4 {
            continue;
        }
        let at = setpoints.partition_point(|s| s.time_us <= record.time_us);
        let setpoint = setpoints[at.checked_sub(1).unwrap()];
        assert!(mix.commands(
            setpoint.torque.map(f64::from),
            setpoint.thrust.map(f64::from),
            &mut allocated
        ));
        for (a, l) in allocated.iter().zip(&logged) {
            worst = worst.max((a - l).abs());
        }
        compared += 1;
    }
    assert!(compared >= 100, "{compared} flying samples");
    assert!(
        worst < 1e-5,
        "worst difference {worst} over {compared} samples"
    );
}

#[test]
fn a_px4_1_14_log_replays_with_its_setpoints_allocated_at_50_hz_and_no_flag() {
    let Some(dir) = real_data() else { return };
    let Some(monitor) = shipped_monitor_of("quadx") else {
        return;
    };
    let done = replay_with(&dir.join(LOG), &monitor, ReplayOptions::default());
    let summary = &done.summary;
    assert_eq!(summary.status, FileStatus::Replayed);
    assert_eq!(
        summary.commands_source.as_deref(),
        Some(ALLOCATED_SETPOINTS)
    );
    let rate = done.input.commands.rate_hz.unwrap();
    assert!((rate - 50.0).abs() < 1.0, "{rate} Hz");
    assert!(summary.faults.is_empty(), "{:?}", summary.faults);
}

/// The bug: forced onto the 16-rotor's weights, this quad's setpoints were allocated through
/// the 16-rotor's mix, and the with-commands set flagged a motor 12 the vehicle does not have.
/// Setpoints are allocated only for a log whose vehicle matched the weights' airframe.
#[test]
fn a_forced_airframe_mismatch_allocates_no_setpoints_and_raises_no_flag() {
    let Some(dir) = real_data() else { return };
    let Some(monitor) = shipped_monitor_of("hexadecarotor") else {
        return;
    };
    let forced = ReplayOptions {
        force_airframe: true,
    };
    let done = replay_with(&dir.join(LOG), &monitor, forced);
    assert_eq!(done.summary.status, FileStatus::Replayed);
    // (Its 16-wide actuator_outputs still map, channel by channel, as before.)
    assert_ne!(
        done.summary.commands_source.as_deref(),
        Some(ALLOCATED_SETPOINTS)
    );
    assert!(done.summary.faults.is_empty(), "{:?}", done.summary.faults);
}
