//! Damaged input for every reader: truncation, random corruption and random bytes give an
//! error or counted skips, never a panic.

use crate::synth;

use rotorfdi_flightlog::{FlightData, LogError, read_flight, read_tlog, read_ulog};
use synth::SplitMix;

/// The result must be an error or a `FlightData` whose records are sorted.
fn check(result: Result<FlightData, LogError>) {
    if let Ok(data) = result {
        assert!(
            data.attitude
                .windows(2)
                .all(|w| w[0].time_us < w[1].time_us)
        );
        assert!(
            data.setpoint
                .windows(2)
                .all(|w| w[0].time_us < w[1].time_us)
        );
        let _ = data.missing();
    }
}

#[test]
fn every_truncation_of_small_synthetic_logs_is_handled() {
    let ulog = synth::ulog::modern_log(6);
    for cut in 0..ulog.len() {
        check(read_ulog(&ulog[..cut]));
        check(read_flight(&ulog[..cut]));
    }
    let tlog = synth::tlog::ardupilot_flight(6, synth::tlog::Version::V2);
    for cut in 0..tlog.len() {
        check(read_tlog(&tlog[..cut]));
        check(read_flight(&tlog[..cut]));
    }
    // A truncated tlog keeps every complete record before the cut.
    let full = read_tlog(&tlog).unwrap();
    let cut = read_tlog(&tlog[..tlog.len() - 3]).unwrap();
    assert_eq!(cut.attitude, full.attitude);
    assert_eq!(cut.setpoint.len() + 1, full.setpoint.len());
    assert_eq!(cut.skipped, 1);
}

#[test]
fn random_corruption_of_synthetic_logs_is_handled() {
    let mut rng = SplitMix(7);
    for original in [
        synth::ulog::modern_log(20),
        synth::tlog::ardupilot_flight(20, synth::tlog::Version::V1),
        synth::tlog::ardupilot_flight(20, synth::tlog::Version::V2),
    ] {
        for _ in 0..400 {
            let mut bytes = original.clone();
            for _ in 0..1 + rng.below(8) {
                let at = rng.below(bytes.len());
                bytes[at] = rng.next_u64() as u8;
            }
            check(read_flight(&bytes));
            check(read_ulog(&bytes));
            check(read_tlog(&bytes));
        }
    }
}

#[test]
fn random_bytes_are_rejected_or_yield_nothing() {
    let mut rng = SplitMix(11);
    for len in [0, 1, 7, 8, 9, 16, 100, 1000, 100_000] {
        let bytes = rng.bytes(len);
        assert!(read_flight(&bytes).is_err(), "len {len}");
        assert!(read_tlog(&bytes).is_err(), "len {len}");
        assert!(read_ulog(&bytes).is_err(), "len {len}");
        // Random bytes behind a valid magic: errors or empty results, no panic.
        let mut ulog = b"ULog\x01\x12\x35\x01".to_vec();
        ulog.extend_from_slice(&bytes);
        check(read_flight(&ulog));
    }
}

#[test]
fn real_files_cut_at_many_offsets_are_handled() {
    let Some(dir) = synth::real_data_dir() else {
        return;
    };
    let files = [
        "pyulog/sample_appended_multiple.ulg",
        "pyulog/sample_logging_tagged_and_default_params.ulg",
        "rflymad_lerlis/TestCase_1_1000000000.ulg",
        "uavlogviewer/vtol.tlog",
        "tlog_misc/ahmadkhanfar_TLOG_test.tlog",
        "rosbag2_mcap/talker.mcap",
    ];
    let mut rng = SplitMix(3);
    for name in files {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let whole = read_flight(&bytes).unwrap();
        let mut cuts: Vec<usize> = (1..40).map(|k| bytes.len() * k / 40).collect();
        cuts.extend((0..20).map(|_| rng.below(bytes.len())));
        cuts.extend([0, 1, 15, 16, 17, 100, bytes.len() - 1]);
        for cut in cuts {
            let result = read_flight(&bytes[..cut]);
            if let Ok(part) = &result {
                // A prefix never yields more than the whole file.
                assert!(
                    part.attitude.len() <= whole.attitude.len(),
                    "{name} cut {cut}"
                );
            }
            check(result);
        }
        // Corrupt a few bytes in the data section.
        for _ in 0..20 {
            let mut damaged = bytes.clone();
            for _ in 0..4 {
                let at = bytes.len() / 10 + rng.below(bytes.len() * 9 / 10);
                damaged[at] ^= 1 << rng.below(8);
            }
            check(read_flight(&damaged));
        }
    }
}
