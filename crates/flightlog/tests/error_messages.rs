//! Error and warning texts that `rotorfdi replay` shows users: they must say what is wrong and
//! where, for the hostile files of `tests/replay_hostile.rs`.

use crate::synth;

use rotorfdi_flightlog::{read_flight, read_ulog};
use synth::ulog::{ATTITUDE_FORMAT, modern_log};

#[test]
fn an_empty_file_is_called_empty() {
    let error = read_flight(&[]).unwrap_err().to_string();
    assert!(error.contains("not a supported flight log"), "{error}");
    assert!(error.contains("the file is empty"), "{error}");
    let error = read_flight(b"PK\x03\x04zip").unwrap_err().to_string();
    assert!(error.contains("it starts with [50, 4b, 03, 04"), "{error}");
}

#[test]
fn a_broken_ulog_format_definition_is_reported_with_its_offset() {
    let mut bytes = modern_log(10);
    let at = bytes
        .windows(ATTITUDE_FORMAT.len())
        .position(|w| w == ATTITUDE_FORMAT.as_bytes())
        .unwrap();
    // `float[4] q` becomes `float[4 q`, keeping the message length.
    let field = at + ATTITUDE_FORMAT.find("float[4] q").unwrap();
    bytes[field + 7] = b' ';
    let flight = read_ulog(&bytes).unwrap();
    let message_offset = at - 3;
    let warning = flight
        .warnings
        .iter()
        .find(|w| w.contains("format message"))
        .unwrap_or_else(|| panic!("{:?}", flight.warnings));
    assert!(
        warning.contains(&format!("at offset {message_offset}")),
        "{warning}"
    );
    assert!(warning.contains("vehicle_attitude"), "{warning}");
    assert!(flight.attitude.is_empty());
    assert!(flight.missing().unwrap().starts_with("no attitude"));
}
