//! Bad input: garbage, truncation and corruption give errors or counted skips, never panics.

use crate::common;

use std::io::Cursor;

use common::*;
use rotorfdi_flightlog::{Compression, LogError, LogWriter, WriterOptions, read_mcap};

fn small_log(compression: Compression, chunk_size: Option<u64>) -> Vec<u8> {
    let mut writer = LogWriter::new(
        Cursor::new(Vec::new()),
        WriterOptions {
            compression,
            chunk_size,
            ..WriterOptions::default()
        },
    )
    .unwrap();
    for i in 0..6 {
        writer.attitude(&attitude(i)).unwrap();
        writer.attitude_setpoint(&setpoint(i)).unwrap();
        writer.actuator_outputs(&actuator_outputs(i)).unwrap();
    }
    writer.finish().unwrap().into_inner()
}

#[test]
fn garbage_is_not_mcap() {
    for bytes in [
        &b""[..],
        b"\x89MCA",
        b"hello, this is not an mcap file at all",
        &[0xFF; 64],
    ] {
        assert!(
            matches!(read_mcap(bytes), Err(LogError::NotMcap { .. })),
            "{bytes:?}"
        );
    }
}

#[test]
fn magic_followed_by_garbage_is_a_read_error() {
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend_from_slice(&[0x5A; 100]);
    assert!(matches!(read_mcap(&bytes), Err(LogError::Read { .. })));
    assert!(matches!(read_mcap(mcap::MAGIC), Err(LogError::Read { .. })));
}

/// A cut file reads what precedes the cut and says it was cut, or is an error; it is never
/// read in silence as if whole, and never panics. The messages it yields are a prefix of the
/// whole file's.
#[test]
fn every_truncation_reads_a_prefix_with_a_warning_or_is_an_error() {
    for (compression, chunk_size) in [
        (Compression::Zstd, Some(512)),
        (Compression::Lz4, Some(512)),
        (Compression::None, None),
    ] {
        let bytes = small_log(compression, chunk_size);
        let whole = read_mcap(&bytes).unwrap();
        let whole_count = whole.attitude.len();
        let mut read_some = 0;
        for cut in 0..bytes.len() {
            if let Ok(log) = read_mcap(&bytes[..cut]) {
                assert!(
                    log.warnings.iter().any(|w| w.contains("truncated")),
                    "{compression:?}: cut at {cut} of {} read Ok without a warning",
                    bytes.len()
                );
                assert!(log.attitude.len() <= whole_count);
                assert_eq!(log.attitude[..], whole.attitude[..log.attitude.len()]);
                read_some += usize::from(!log.attitude.is_empty());
            }
        }
        assert!(read_some > 0, "{compression:?}: no cut kept any message");
    }
}

#[test]
fn a_cut_in_the_footer_keeps_every_message_and_says_so() {
    let bytes = small_log(Compression::None, None);
    // Cut just before the end: all messages are whole, the summary/footer is not.
    let log = read_mcap(&bytes[..bytes.len() - 4]).unwrap();
    assert_eq!(log.attitude.len(), 6);
    let warning = log
        .warnings
        .iter()
        .find(|w| w.contains("truncated"))
        .unwrap();
    assert!(warning.contains("18 messages read"), "{warning}");
}

#[test]
fn flipped_bytes_never_panic() {
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let original = small_log(compression, Some(512));
        // A simple deterministic LCG picks positions and values; no external RNG needed.
        let mut state = 0x2545_F491_u64;
        for _ in 0..400 {
            let mut bytes = original.clone();
            for _ in 0..3 {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                let position = (state >> 33) as usize % bytes.len();
                bytes[position] ^= (state >> 17) as u8 | 1;
            }
            // Either outcome is fine; reaching this line without a panic is the test.
            if let Ok(log) = read_mcap(&bytes) {
                assert!(log.attitude.len() <= 6 && log.attitude_setpoint.len() <= 6);
            }
        }
    }
}

#[test]
fn an_inner_record_overrunning_an_uncompressed_chunk_is_rejected() {
    let mut bytes = small_log(Compression::None, Some(512));
    let chunk_data: Vec<u8> = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|record| match record.unwrap() {
            mcap::records::Record::Chunk { data, .. } => Some(data.into_owned()),
            _ => None,
        })
        .unwrap();
    let start = bytes
        .windows(chunk_data.len())
        .position(|w| w == chunk_data.as_slice())
        .unwrap();
    // The first inner record's u64 length sits right after its opcode byte.
    let length_at = start + 1;
    let mut length = [0_u8; 8];
    length.copy_from_slice(&bytes[length_at..length_at + 8]);
    let claimed = u64::from_le_bytes(length) + chunk_data.len() as u64;
    bytes[length_at..length_at + 8].copy_from_slice(&claimed.to_le_bytes());
    match read_mcap(&bytes) {
        Err(LogError::CorruptChunk {
            chunk_index,
            reason,
        }) => {
            assert_eq!(chunk_index, 0);
            assert!(reason.contains("chunk offset 0"), "{reason}");
        }
        other => panic!("expected a corrupt-chunk error, got {other:?}"),
    }
}
