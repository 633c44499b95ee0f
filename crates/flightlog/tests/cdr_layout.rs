//! CDR byte layout against hand-computed byte sequences.
//!
//! Little-endian f32 constants used below: 1.0 = 00 00 80 3F, 0.5 = 00 00 00 3F,
//! -0.25 = 00 00 80 BE, 2.0 = 00 00 00 40, -1.0 = 00 00 80 BF, 0.125 = 00 00 00 3E,
//! -2.0 = 00 00 00 C0, -0.5 = 00 00 00 BF.

use rotorfdi_flightlog::codec::{self, DecodeError};
use rotorfdi_flightlog::{
    ACTUATOR_MOTORS_NUM_CONTROLS, ActuatorMotors, VehicleAttitude, VehicleRatesSetpoint,
};
use serde::{Deserialize, Serialize};

const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

#[test]
fn vehicle_attitude_bytes() {
    let m = VehicleAttitude {
        timestamp: 0x0102_0304_0506_0708,
        timestamp_sample: 0x1112_1314_1516_1718,
        q: [1.0, 0.5, -0.25, 2.0],
        delta_q_reset: [0.0, 1.0, -1.0, 0.125],
        quat_reset_counter: 7,
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = [
        &HEADER_LE[..],
        &[0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01], // timestamp @0
        &[0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11], // timestamp_sample @8
        &[0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x3F,  // q @16
          0x00, 0x00, 0x80, 0xBE, 0x00, 0x00, 0x00, 0x40],
        &[0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3F,  // delta_q_reset @32
          0x00, 0x00, 0x80, 0xBF, 0x00, 0x00, 0x00, 0x3E],
        &[0x07],                                           // quat_reset_counter @48
    ]
    .concat();
    let bytes = codec::encode(&m).unwrap();
    assert_eq!(bytes, expected);
    assert_eq!(codec::decode::<VehicleAttitude>(&expected).unwrap(), m);
}

#[test]
fn vehicle_rates_setpoint_bytes_end_with_the_bool_and_no_trailing_padding() {
    let m = VehicleRatesSetpoint {
        timestamp: 1_000_000,
        roll: 1.0,
        pitch: -2.0,
        yaw: 0.5,
        thrust_body: [0.0, 0.0, -0.5],
        reset_integral: true,
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = [
        &HEADER_LE[..],
        &[0x40, 0x42, 0x0F, 0x00, 0x00, 0x00, 0x00, 0x00], // timestamp = 1e6 @0
        &[0x00, 0x00, 0x80, 0x3F],                         // roll @8
        &[0x00, 0x00, 0x00, 0xC0],                         // pitch @12
        &[0x00, 0x00, 0x00, 0x3F],                         // yaw @16
        &[0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // thrust_body @20
          0x00, 0x00, 0x00, 0xBF],
        &[0x01],                                           // reset_integral @32
    ]
    .concat();
    assert_eq!(codec::encode(&m).unwrap(), expected);
    assert_eq!(codec::decode::<VehicleRatesSetpoint>(&expected).unwrap(), m);

    // DDS implementations may pad the payload to a multiple of 4; that must still decode.
    let mut padded = expected.clone();
    padded.extend_from_slice(&[0, 0, 0]);
    assert_eq!(codec::decode::<VehicleRatesSetpoint>(&padded).unwrap(), m);
}

#[test]
fn actuator_motors_pads_the_u16_before_the_float_array() {
    let mut control = [0.0_f32; ACTUATOR_MOTORS_NUM_CONTROLS];
    control[0] = 1.0;
    control[ACTUATOR_MOTORS_NUM_CONTROLS - 1] = -1.0;
    let m = ActuatorMotors {
        timestamp: 1,
        timestamp_sample: 2,
        reversible_flags: 0xABCD,
        control,
    };
    let mut expected = HEADER_LE.to_vec();
    expected.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0]); // timestamp @0
    expected.extend_from_slice(&[2, 0, 0, 0, 0, 0, 0, 0]); // timestamp_sample @8
    expected.extend_from_slice(&[0xCD, 0xAB]); // reversible_flags @16
    expected.extend_from_slice(&[0x00, 0x00]); // padding to 4 @18
    expected.extend_from_slice(&[0x00, 0x00, 0x80, 0x3F]); // control[0] @20
    expected.extend(std::iter::repeat_n(
        0_u8,
        4 * (ACTUATOR_MOTORS_NUM_CONTROLS - 2),
    ));
    expected.extend_from_slice(&[0x00, 0x00, 0x80, 0xBF]); // control[last]
    assert_eq!(codec::encode(&m).unwrap(), expected);
    assert_eq!(codec::decode::<ActuatorMotors>(&expected).unwrap(), m);
}

/// Not a PX4 message: a bool followed by a u64 shows whether alignment is counted from the byte
/// after the encapsulation header (ROS 2: 7 bytes of padding) or from the buffer start (3).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct FlagThenStamp {
    flag: bool,
    stamp: u64,
}

#[test]
fn alignment_counts_from_the_byte_after_the_encapsulation_header() {
    let v = FlagThenStamp {
        flag: true,
        stamp: 0x0A0B,
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = [
        &HEADER_LE[..],
        &[0x01],                                           // flag @0
        &[0x00; 7],                                        // padding to 8 @1
        &[0x0B, 0x0A, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // stamp @8
    ]
    .concat();
    assert_eq!(codec::encode(&v).unwrap(), expected);
    assert_eq!(codec::decode::<FlagThenStamp>(&expected).unwrap(), v);
}

#[test]
fn rejects_short_payloads_foreign_encapsulations_and_bad_bools() {
    assert!(matches!(
        codec::decode::<VehicleRatesSetpoint>(&[0x00, 0x01]),
        Err(DecodeError::TooShort(2))
    ));
    let mut bytes = codec::encode(&VehicleRatesSetpoint::default()).unwrap();
    let truncated = &bytes[..bytes.len() - 2];
    assert!(matches!(
        codec::decode::<VehicleRatesSetpoint>(truncated),
        Err(DecodeError::Body(_))
    ));
    let last = bytes.len() - 1;
    bytes[last] = 2; // not a valid CDR bool
    assert!(matches!(
        codec::decode::<VehicleRatesSetpoint>(&bytes),
        Err(DecodeError::Body(_))
    ));
    bytes[last] = 0;
    bytes[1] = 0x03; // PL_CDR_LE: parameter lists are not plain structs
    assert!(matches!(
        codec::decode::<VehicleRatesSetpoint>(&bytes),
        Err(DecodeError::Encapsulation(0x00, 0x03))
    ));
}
