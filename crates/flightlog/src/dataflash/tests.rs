use super::*;

#[test]
fn angles_become_radians_wrapped_to_plus_minus_pi() {
    assert_eq!(radians(0.0), 0.0);
    assert!((radians(90.0) - PI / 2.0).abs() < 1e-6);
    assert!((radians(350.0) - (-10.0_f32).to_radians()).abs() < 1e-6);
    assert!((radians(-190.0) - 170.0_f32.to_radians()).abs() < 1e-5);
    assert!((radians(180.0) + PI).abs() < 1e-6, "180° is -π");
}

#[test]
fn motor_functions_follow_srv_channel_is_motor() {
    assert_eq!(motor_of_function(33.0), Some(1));
    assert_eq!(motor_of_function(40.0), Some(8));
    assert_eq!(motor_of_function(82.0), Some(9));
    assert_eq!(motor_of_function(85.0), Some(12));
    assert_eq!(motor_of_function(160.0), Some(13));
    assert_eq!(motor_of_function(179.0), Some(32));
    for other in [0.0, 1.0, 32.0, 41.0, 86.0, 159.0, 180.0, 33.5, f32::NAN] {
        assert_eq!(motor_of_function(other), None, "{other}");
    }
}

#[test]
fn the_rate_of_the_same_logging_pass_is_attached() {
    let rates = [(1_000, [1.0; 3]), (1_013, [2.0; 3]), (3_600, [3.0; 3])];
    assert_eq!(
        same_pass_rate(&rates, 1_010),
        Some([2.0; 3]),
        "nearest, after"
    );
    assert_eq!(
        same_pass_rate(&rates, 1_001),
        Some([1.0; 3]),
        "nearest, before"
    );
    assert_eq!(same_pass_rate(&rates, 2_300), None, "no pass within 1 ms");
    assert_eq!(same_pass_rate(&rates, 4_600), Some([3.0; 3]));
    assert_eq!(same_pass_rate(&[], 5), None);
}

#[test]
fn median_rate_ignores_repeated_times_and_outliers() {
    let times = [0, 100_000, 200_000, 200_000, 300_000, 2_000_000];
    assert_eq!(median_rate_hz(times.into_iter()), Some(10.0));
    assert_eq!(median_rate_hz([5].into_iter()), None);
}

#[test]
fn kept_parameters_are_the_airframe_and_logging_ones() {
    for name in [
        "FRAME_CLASS",
        "LOG_BITMASK",
        "SERVO1_FUNCTION",
        "SERVO32_FUNCTION",
    ] {
        assert!(kept(name), "{name}");
    }
    for name in [
        "SERVO33_FUNCTION",
        "SERVO1_MIN",
        "SERVO_FUNCTION",
        "ATC_RAT_RLL_P",
    ] {
        assert!(!kept(name), "{name}");
    }
}
