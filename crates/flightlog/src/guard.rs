//! A structural pre-check of uncompressed chunks, before the `mcap` crate reads them.
//!
//! mcap 0.26 subtracts each inner record's length from the chunk's remaining size without
//! checking it first, so an uncompressed chunk whose inner record claims more bytes than the
//! chunk holds makes it panic on integer overflow (debug) or misread the rest of the file
//! (release). This pass walks the records of every uncompressed chunk and rejects such a chunk
//! up front. It only looks at chunk framing: everything else is left to the main reader, which
//! reports it with more context.

use mcap::records::Record;

/// Opcode byte plus little-endian u64 length that frame every MCAP record.
const RECORD_FRAME_LEN: usize = 1 + 8;

/// Why an uncompressed chunk was rejected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct BadChunk {
    /// 0-based index of the chunk in file order.
    pub chunk_index: u64,
    /// What was wrong.
    pub reason: String,
}

/// Checks that the records inside every uncompressed chunk tile it exactly.
///
/// Errors of the outer record structure end the check silently: the main reader meets them too
/// and reports them with the message count and input offset.
pub(crate) fn check_uncompressed_chunks(bytes: &[u8]) -> Result<(), BadChunk> {
    let Ok(records) = mcap::read::LinearReader::new(bytes) else {
        return Ok(());
    };
    let mut chunk_index = 0_u64;
    for record in records {
        let Ok(record) = record else {
            return Ok(());
        };
        if let Record::Chunk { header, data } = record {
            if header.compression.is_empty() {
                check_record_framing(&data).map_err(|reason| BadChunk {
                    chunk_index,
                    reason,
                })?;
            }
            chunk_index += 1;
        }
    }
    Ok(())
}

fn check_record_framing(mut records: &[u8]) -> Result<(), String> {
    let mut offset = 0_usize;
    while !records.is_empty() {
        let Some((frame, body)) = records.split_at_checked(RECORD_FRAME_LEN) else {
            return Err(format!(
                "{} stray bytes at chunk offset {offset}, too few for a record header",
                records.len()
            ));
        };
        let mut length_bytes = [0_u8; 8];
        length_bytes.copy_from_slice(&frame[1..]);
        let length = u64::from_le_bytes(length_bytes);
        let fits = usize::try_from(length).ok().filter(|&l| l <= body.len());
        let Some(length) = fits else {
            return Err(format!(
                "record at chunk offset {offset} (opcode {:#04x}) claims {length} bytes, \
                 {} remain in the chunk",
                frame[0],
                body.len()
            ));
        };
        records = &body[length..];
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
        assert_eq!(check_record_framing(&chunk), Ok(()));
        assert_eq!(check_record_framing(&[]), Ok(()));
    }

    #[test]
    fn overlong_and_stray_records_fail() {
        let mut chunk = frame(0x05, &[1, 2, 3]);
        chunk[1] = 4; // claims 4 bytes, 3 present
        assert!(
            check_record_framing(&chunk)
                .unwrap_err()
                .contains("claims 4 bytes")
        );
        let mut chunk = frame(0x05, &[1]);
        chunk.extend_from_slice(&[0x05, 0, 0]);
        assert!(check_record_framing(&chunk).unwrap_err().contains("stray"));
    }
}
