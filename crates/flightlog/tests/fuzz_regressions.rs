//! Inputs the fuzzer (`fuzz/`, target `mcap`) found, one test per bug, named after it.

use crate::common;

use std::io::Cursor;

use common::*;
use rotorfdi_flightlog::{Compression, LogError, LogWriter, WriterOptions, read_flight, read_mcap};

const CHUNK_OPCODE: u8 = 0x06;
/// Chunk body: start, end, uncompressed size (u64 each), crc (u32), then the compression name.
const COMPRESSION_LEN_AT: usize = 8 + 8 + 8 + 4;

/// A log with uncompressed chunks, and the file offset of its first chunk record.
fn uncompressed_log() -> (Vec<u8>, usize) {
    let mut writer = LogWriter::new(
        Cursor::new(Vec::new()),
        WriterOptions {
            compression: Compression::None,
            chunk_size: Some(512),
            ..WriterOptions::default()
        },
    )
    .unwrap();
    for i in 0..6 {
        writer.attitude(&attitude(i)).unwrap();
        writer.attitude_setpoint(&setpoint(i)).unwrap();
    }
    let bytes = writer.finish().unwrap().into_inner();
    let mut at = mcap::MAGIC.len();
    while bytes[at] != CHUNK_OPCODE {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    (bytes, at)
}

fn set_u64(bytes: &mut [u8], at: usize, value: u64) {
    bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
}

fn get_u64(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

fn expect_corrupt_chunk(bytes: &[u8], wanted: &str) {
    match read_mcap(bytes) {
        Err(LogError::CorruptChunk {
            chunk_index,
            reason,
        }) => {
            assert_eq!(chunk_index, 0);
            assert!(reason.contains(wanted), "{reason}");
        }
        other => panic!("expected a corrupt-chunk error, got {other:?}"),
    }
    assert!(read_flight(bytes).is_err());
}

/// A chunk whose record claims more bytes than the file has (so `mcap`'s `LinearReader`, which
/// the guard used, refused it and the guard let it pass) and whose declared records length
/// leaves 2 stray bytes after the last inner record: the streaming reader then read the next
/// outer record as an inner one and panicked subtracting its length (debug builds).
#[test]
fn truncated_chunk_with_stray_record_bytes_is_an_error_not_an_overflow_panic() {
    let (mut bytes, chunk) = uncompressed_log();
    let body = chunk + 9;
    let records_len_at = body + COMPRESSION_LEN_AT + 4;
    let records_len = get_u64(&bytes, records_len_at);
    set_u64(&mut bytes, records_len_at, records_len + 2);
    let chunk_len = get_u64(&bytes, chunk + 1);
    set_u64(&mut bytes, chunk + 1, chunk_len + 1_000_000);
    expect_corrupt_chunk(&bytes, "stray bytes");
}

/// A chunk header whose compression name claims ~3 GiB: `mcap` reserved that much before
/// reading the name (an abort where memory is limited).
#[test]
fn chunk_compression_name_longer_than_its_chunk_is_rejected_before_allocating() {
    let (mut bytes, chunk) = uncompressed_log();
    let at = chunk + 9 + COMPRESSION_LEN_AT;
    bytes[at..at + 4].copy_from_slice(&0xC066_6666_u32.to_le_bytes());
    expect_corrupt_chunk(&bytes, "compression name");
}

/// A records length beyond the chunk record is reported as a corrupt chunk naming the length,
/// like the other chunk framing errors, rather than left to the streaming reader.
#[test]
fn chunk_records_length_beyond_its_record_is_rejected() {
    let (mut bytes, chunk) = uncompressed_log();
    let at = chunk + 9 + COMPRESSION_LEN_AT + 4;
    set_u64(&mut bytes, at, u64::MAX / 2);
    expect_corrupt_chunk(&bytes, "bytes of records");
}

/// The same stray-bytes chunk, but inside the summary section, behind data-section damage
/// that stops the walk from the start of the file: `mcap::Summary::read` reaches the summary
/// through the footer, so the guard must check it on its own. (The fuzzer's input that made
/// `Summary::read` panic this way is kept in `fuzz/regressions/mcap/`.)
#[test]
fn bad_chunk_in_the_summary_section_behind_data_damage_is_an_error_not_a_panic() {
    let (mut bytes, chunk) = uncompressed_log();
    let chunk_len = get_u64(&bytes, chunk + 1) as usize;
    let mut bad_chunk = bytes[chunk..chunk + 9 + chunk_len].to_vec();
    // Shorten the last inner record by 2 bytes: 2 stray bytes remain at the chunk's end.
    let records_start = 9 + COMPRESSION_LEN_AT + 4 + 8;
    let mut inner = records_start;
    let mut last = inner;
    while inner < bad_chunk.len() {
        last = inner;
        inner += 9 + get_u64(&bad_chunk, inner + 1) as usize;
    }
    let last_len = get_u64(&bad_chunk, last + 1);
    set_u64(&mut bad_chunk, last + 1, last_len - 2);

    // Into the summary section, after its schemas and channels (before the summary offsets),
    // where the fuzzer put it; the offsets section moves with it and the CRC is cleared
    // (0 means "not computed").
    let footer_at = bytes.len() - mcap::MAGIC.len() - (9 + 20);
    let offsets_start = get_u64(&bytes, footer_at + 9 + 8) as usize;
    let insert_at = if offsets_start == 0 {
        footer_at
    } else {
        offsets_start
    };
    let shift = bad_chunk.len();
    bytes.splice(insert_at..insert_at, bad_chunk);
    let footer_at = bytes.len() - mcap::MAGIC.len() - (9 + 20);
    if offsets_start != 0 {
        set_u64(
            &mut bytes,
            footer_at + 9 + 8,
            (offsets_start + shift) as u64,
        );
    }
    bytes[footer_at + 9 + 16..footer_at + 9 + 20].copy_from_slice(&[0; 4]);
    // The record after the header claims more bytes than the file has.
    let header_len = get_u64(&bytes, mcap::MAGIC.len() + 1) as usize;
    let second = mcap::MAGIC.len() + 9 + header_len;
    set_u64(&mut bytes, second + 1, 1 << 40);

    match read_mcap(&bytes) {
        Err(LogError::CorruptChunk { reason, .. }) => {
            assert!(reason.contains("stray bytes"), "{reason}")
        }
        other => panic!("expected a corrupt-chunk error, got {other:?}"),
    }
}
