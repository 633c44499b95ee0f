use super::*;

fn attitude_at(time_us: u64) -> AttitudeRecord {
    AttitudeRecord {
        time_us,
        q: Some([1.0, 0.0, 0.0, 0.0]),
        euler: None,
        rates: None,
    }
}

#[test]
fn rates_are_the_latest_sample_not_newer_and_not_stale() {
    let mut attitude: Vec<AttitudeRecord> = [5, 10, 15, 400_000].map(attitude_at).to_vec();
    let rates = [(0, [0.0; 3]), (10, [1.0; 3]), (11, [2.0; 3])];
    attach_rates(&mut attitude, &rates);
    assert_eq!(attitude[0].rates, Some([0.0; 3]));
    assert_eq!(
        attitude[1].rates,
        Some([1.0; 3]),
        "exactly at the attitude time"
    );
    assert_eq!(attitude[2].rates, Some([2.0; 3]));
    assert_eq!(attitude[3].rates, None, "older than RATE_MAX_AGE_US");
    let mut early = vec![attitude_at(3)];
    attach_rates(&mut early, &[(4, [9.0; 3])]);
    assert_eq!(early[0].rates, None, "a rate from the future is not used");
}

#[test]
fn finish_sorts_dedups_and_fills_the_start() {
    let mut data = FlightData::new(LogFormat::Tlog);
    data.attitude = [30, 10, 20, 10].map(attitude_at).to_vec();
    data.setpoint = vec![SetpointRecord {
        time_us: 7,
        q: None,
        euler: Some([0.0, 0.0, f32::NAN]),
        thrust: None,
    }];
    let data = data.finish();
    let times: Vec<u64> = data.attitude.iter().map(|r| r.time_us).collect();
    assert_eq!(times, [10, 20, 30]);
    assert_eq!(data.log_start_us, Some(7));
    assert!(data.warnings[0].contains("dropped 1 attitude and 0 setpoint"));
}

#[test]
fn missing_names_what_is_absent_and_what_the_file_has() {
    let mut data = FlightData::new(LogFormat::Tlog);
    data.available = available_list([("SERVO_OUTPUT_RAW", 5), ("ATTITUDE", 888)]);
    data.attitude.push(attitude_at(1));
    assert_eq!(
        data.missing().unwrap(),
        "no attitude setpoint: MAVLink tlog file has ATTITUDE (888), SERVO_OUTPUT_RAW (5)"
    );
    data.attitude.clear();
    assert!(
        data.missing()
            .unwrap()
            .starts_with("no attitude and no attitude setpoint:")
    );
    data.attitude.push(attitude_at(1));
    data.setpoint.push(SetpointRecord {
        time_us: 1,
        q: Some([1.0, 0.0, 0.0, 0.0]),
        euler: None,
        thrust: None,
    });
    assert_eq!(data.missing(), None);
}

#[test]
fn implausible_quaternions_are_rejected() {
    assert!(plausible_quaternion([1.0, 0.0, 0.0, 0.0]).is_some());
    assert!(plausible_quaternion([0.0; 4]).is_none());
    assert!(plausible_quaternion([f32::NAN, 0.0, 0.0, 0.0]).is_none());
    assert!(plausible_quaternion([2.0, 0.0, 0.0, 0.0]).is_none());
}
