//! A structural pre-check of chunks, before the `mcap` crate reads them.
//!
//! mcap 0.26 subtracts each inner record's length from the chunk's remaining size without
//! checking it first, so an uncompressed chunk whose inner records do not tile its declared
//! records length makes it panic on integer overflow (debug) or misread the rest of the file
//! (release); it also reserves whatever a chunk header's compression-name length claims (up to
//! 4 GiB) before reading it. This pass walks the file's record framing itself and rejects such
//! a chunk up front. It only looks at chunk framing: everything else is left to the main
//! reader, which reports it with more context.
//!
//! The walk is our own rather than `mcap::read::LinearReader`'s because that reader refuses a
//! chunk whose outer record runs past the end of the file, while the streaming reader used for
//! the messages starts yielding the same chunk's inner records before it notices: a truncated
//! file must be checked as far as it goes (fuzzing found exactly that case).

/// Opcode byte plus little-endian u64 length that frame every MCAP record.
const RECORD_FRAME_LEN: usize = 1 + 8;
const MAGIC_LEN: usize = 8;
const CHUNK_OPCODE: u8 = 0x06;
const FOOTER_OPCODE: u8 = 0x02;
/// Footer body: summary start, summary offset start (u64 each), summary CRC (u32).
const FOOTER_BODY_LEN: usize = 8 + 8 + 4;
/// Chunk header before the compression name: start time, end time, uncompressed size (u64
/// each), uncompressed CRC (u32).
const CHUNK_FIXED_HEADER_LEN: usize = 8 + 8 + 8 + 4;
const STRING_LEN_LEN: usize = 4;
const RECORDS_LEN_LEN: usize = 8;
/// The length the `mcap` writer puts in a chunk record while the chunk is open, overwritten
/// when it closes: a file that ends in one is a recording whose writer was killed, and
/// everything before that chunk is whole.
const UNFINISHED_CHUNK_LEN: u64 = u64::MAX;

/// Why a chunk was rejected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct BadChunk {
    /// 0-based index of the chunk in file order.
    pub chunk_index: u64,
    /// What was wrong, with the offsets.
    pub reason: String,
}

fn le_u64(bytes: &[u8], at: usize) -> Option<u64> {
    let field = bytes.get(at..at.checked_add(8)?)?;
    let mut raw = [0_u8; 8];
    raw.copy_from_slice(field);
    Some(u64::from_le_bytes(raw))
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let field = bytes.get(at..at.checked_add(4)?)?;
    let mut raw = [0_u8; 4];
    raw.copy_from_slice(field);
    Some(u32::from_le_bytes(raw))
}

/// Checks every chunk header, and that the records inside every uncompressed chunk tile its
/// declared records length, as far as the file goes: in the data section and, separately, in
/// the summary section the footer points to (the summary is read on its own, so damage before
/// it must not hide a bad chunk inside it; fuzzing found that case too).
///
/// A damaged outer record structure (or a truncated file) ends the check silently: the main
/// reader meets it too and reports it with the message count and input offset.
///
/// Returns where the chunk an `mcap` writer was filling when it stopped starts, if the data
/// section runs into one: the file ends there as far as whole records go (a recording killed
/// mid-flight, `rotorfdi run --record` under SIGKILL).
pub(crate) fn check_uncompressed_chunks(bytes: &[u8]) -> Result<Option<usize>, BadChunk> {
    let mut chunk_index = 0_u64;
    let unfinished = walk_records(bytes, MAGIC_LEN, &mut chunk_index)?;
    if let Some(summary_start) = summary_start(bytes) {
        walk_records(bytes, summary_start, &mut chunk_index)?;
    }
    Ok(unfinished)
}

/// Where the footer says the summary section starts, if the file ends in a footer and magic
/// and that offset lies between the leading magic and the footer.
fn summary_start(bytes: &[u8]) -> Option<usize> {
    let footer_at = bytes
        .len()
        .checked_sub(MAGIC_LEN + RECORD_FRAME_LEN + FOOTER_BODY_LEN)?;
    if bytes[footer_at] != FOOTER_OPCODE {
        return None;
    }
    let start = usize::try_from(le_u64(bytes, footer_at + RECORD_FRAME_LEN)?).ok()?;
    (MAGIC_LEN..footer_at).contains(&start).then_some(start)
}

/// Walks records from `at` to the footer or the first record that does not fit the file,
/// checking every chunk on the way; `chunk_index` counts chunks in file order. Returns the
/// offset of an unfinished chunk (see [`check_uncompressed_chunks`]) if it stopped at one.
fn walk_records(
    bytes: &[u8],
    mut at: usize,
    chunk_index: &mut u64,
) -> Result<Option<usize>, BadChunk> {
    while let (Some(&opcode), Some(length)) = (bytes.get(at), le_u64(bytes, at + 1)) {
        let body_start = at + RECORD_FRAME_LEN;
        let body_end = usize::try_from(length)
            .ok()
            .and_then(|l| body_start.checked_add(l));
        if opcode == CHUNK_OPCODE && length == UNFINISHED_CHUNK_LEN {
            // The chunk the writer was filling when it died: it is truncation, not damage.
            return Ok(Some(at));
        }
        if opcode == CHUNK_OPCODE {
            let declared = usize::try_from(length).unwrap_or(usize::MAX);
            let available = &bytes[body_start.min(bytes.len())..];
            check_chunk(available, declared, body_start).map_err(|reason| BadChunk {
                chunk_index: *chunk_index,
                reason,
            })?;
            *chunk_index += 1;
        }
        match body_end {
            Some(end) if end <= bytes.len() && opcode != FOOTER_OPCODE => at = end,
            _ => break,
        }
    }
    Ok(None)
}

/// One chunk record's body: `available` is what the file holds of it (it may be truncated),
/// `declared` the body length its record claims, `file_offset` where the body starts.
fn check_chunk(available: &[u8], declared: usize, file_offset: usize) -> Result<(), String> {
    let Some(name_len) = le_u32(available, CHUNK_FIXED_HEADER_LEN) else {
        return Ok(());
    };
    let name_start = CHUNK_FIXED_HEADER_LEN + STRING_LEN_LEN;
    let header_fits = usize::try_from(name_len)
        .ok()
        .and_then(|n| name_start.checked_add(n)?.checked_add(RECORDS_LEN_LEN))
        .filter(|&end| end <= declared);
    let Some(records_start) = header_fits else {
        return Err(format!(
            "chunk at file offset {} has a compression name of {name_len} bytes, more than \
             its {declared}-byte record holds",
            file_offset - RECORD_FRAME_LEN
        ));
    };
    let records_len_at = records_start - RECORDS_LEN_LEN;
    let Some(records_len) = le_u64(available, records_len_at) else {
        return Ok(());
    };
    let room = declared - records_start;
    let Some(records_len) = usize::try_from(records_len).ok().filter(|&l| l <= room) else {
        return Err(format!(
            "chunk at file offset {} declares {records_len} bytes of records, its record \
             holds {room} after the header",
            file_offset - RECORD_FRAME_LEN
        ));
    };
    let compressed = name_len != 0;
    if compressed {
        return Ok(());
    }
    let present = available
        .len()
        .saturating_sub(records_start)
        .min(records_len);
    let records = &available[records_start..records_start + present];
    check_record_framing(records, records_len)
}

/// Checks that records tile `declared` bytes; `records` holds the first of them (all of
/// them unless the file is truncated).
fn check_record_framing(records: &[u8], declared: usize) -> Result<(), String> {
    let mut offset = 0_usize;
    while offset < declared {
        let remaining = declared - offset;
        if remaining < RECORD_FRAME_LEN {
            return Err(format!(
                "{remaining} stray bytes at chunk offset {offset}, too few for a record header"
            ));
        }
        let Some(length) = le_u64(records, offset + 1) else {
            // Truncated file: the main reader reports the end of input.
            return Ok(());
        };
        let fits = usize::try_from(length)
            .ok()
            .filter(|&l| l <= remaining - RECORD_FRAME_LEN);
        let Some(length) = fits else {
            return Err(format!(
                "record at chunk offset {offset} (opcode {:#04x}) claims {length} bytes, \
                 {} remain in the chunk",
                records[offset],
                remaining - RECORD_FRAME_LEN
            ));
        };
        offset += RECORD_FRAME_LEN + length;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut out = vec![opcode];
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn records_that_tile_the_chunk_pass() {
        let mut chunk = frame(0x05, &[1, 2, 3]);
        chunk.extend(frame(0x05, &[]));
        assert_eq!(check_record_framing(&chunk, chunk.len()), Ok(()));
        assert_eq!(check_record_framing(&[], 0), Ok(()));
        // Truncated inside the second record: not this check's business.
        assert_eq!(check_record_framing(&chunk[..14], chunk.len()), Ok(()));
    }

    #[test]
    fn overlong_and_stray_records_fail() {
        let mut chunk = frame(0x05, &[1, 2, 3]);
        chunk[1] = 4; // claims 4 bytes, 3 present
        assert!(
            check_record_framing(&chunk, chunk.len())
                .unwrap_err()
                .contains("claims 4 bytes")
        );
        let mut chunk = frame(0x05, &[1]);
        chunk.extend_from_slice(&[0x05, 0, 0]);
        assert!(
            check_record_framing(&chunk, chunk.len())
                .unwrap_err()
                .contains("stray")
        );
    }
}
