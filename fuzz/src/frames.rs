//! Where the records of each format start, and where their length fields sit.
//!
//! Blind byte mutation rarely produces the inputs that break parsers: a file cut exactly
//! between two records, or one record whose length field claims gigabytes while everything
//! around it is intact. Knowing the framing lets the mutator aim at those. The walkers here
//! are deliberately forgiving: they stop at the first thing that does not look like a record
//! and return what they found so far, because a seed is only a starting point.

use rotorfdi_flightlog::mavlink_header::{
    CHECKSUM_LEN, INCOMPAT_SIGNED, MAVLINK1_HEADER_LEN, MAVLINK1_STX, MAVLINK2_HEADER_LEN,
    MAVLINK2_STX, SIGNATURE_LEN,
};

/// Byte order of a length field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endian {
    /// Least significant byte first (MCAP, ULog, safetensors).
    Little,
    /// Most significant byte first.
    Big,
}

/// A length field inside a record header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LengthField {
    /// Offset of the field's first byte in the file.
    pub at: usize,
    /// Width in bytes: 1, 2, 4 or 8.
    pub width: usize,
    /// Byte order.
    pub endian: Endian,
}

impl LengthField {
    /// Writes `value` (truncated to the field's width) into `bytes`, if the field fits.
    pub fn write(&self, bytes: &mut [u8], value: u64) {
        let Some(field) = bytes.get_mut(self.at..self.at + self.width) else {
            return;
        };
        let le = value.to_le_bytes();
        for (i, byte) in field.iter_mut().enumerate() {
            *byte = match self.endian {
                Endian::Little => le[i],
                Endian::Big => le[self.width - 1 - i],
            };
        }
    }
}

/// Where one record starts, and its length field if the format has one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Boundary {
    /// Offset of the record's first byte.
    pub offset: usize,
    /// The record's length field.
    pub length: Option<LengthField>,
}

impl Boundary {
    fn plain(offset: usize) -> Self {
        Self {
            offset,
            length: None,
        }
    }
}

/// The framing a target's inputs use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// MCAP: magic, then opcode + u64 length records; uncompressed chunks are walked too.
    Mcap,
    /// ULog: 16-byte header, then u16 size + u8 type messages.
    Ulog,
    /// MAVLink tlog: u64 big-endian timestamp before each MAVLink 1 or 2 frame.
    Tlog,
    /// safetensors: u64 header length, JSON header, tensor data.
    Safetensors,
    /// A selector byte, then a CDR payload of 4-byte aligned fields.
    Cdr,
    /// Text: every line start.
    Lines,
}

const MCAP_MAGIC_LEN: usize = 8;
const MCAP_RECORD_HEADER: usize = 1 + 8;
const MCAP_CHUNK_OPCODE: u8 = 0x06;
const MCAP_FOOTER_OPCODE: u8 = 0x02;
const ULOG_HEADER_LEN: usize = 16;
const ULOG_MESSAGE_HEADER: usize = 3;
const TLOG_TIMESTAMP_LEN: usize = 8;
const MAVLINK1_OVERHEAD: usize = MAVLINK1_HEADER_LEN + CHECKSUM_LEN;
const MAVLINK2_OVERHEAD: usize = MAVLINK2_HEADER_LEN + CHECKSUM_LEN;
const SAFETENSORS_HEADER_LEN_FIELD: usize = 8;
const CDR_ALIGNMENT: usize = 4;

impl Framing {
    /// The record boundaries of `bytes`, in file order, always including offset 0.
    pub fn boundaries(self, bytes: &[u8]) -> Vec<Boundary> {
        let mut found = vec![Boundary::plain(0)];
        match self {
            Self::Mcap => mcap_records(bytes, MCAP_MAGIC_LEN, bytes.len(), &mut found),
            Self::Ulog => ulog_messages(bytes, &mut found),
            Self::Tlog => tlog_records(bytes, &mut found),
            Self::Safetensors => safetensors_parts(bytes, &mut found),
            Self::Cdr => found.extend((1..bytes.len()).step_by(CDR_ALIGNMENT).map(Boundary::plain)),
            Self::Lines => found.extend(
                bytes
                    .iter()
                    .enumerate()
                    .filter(|&(_, &b)| b == b'\n')
                    .map(|(i, _)| Boundary::plain(i + 1)),
            ),
        }
        found.sort_by_key(|b| b.offset);
        found.dedup_by_key(|b| b.offset);
        found
    }
}

fn le_u64(bytes: &[u8], at: usize) -> Option<u64> {
    let field = bytes.get(at..at.checked_add(8)?)?;
    Some(u64::from_le_bytes(field.try_into().ok()?))
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let field = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes(field.try_into().ok()?))
}

fn mcap_records(bytes: &[u8], mut at: usize, end: usize, found: &mut Vec<Boundary>) {
    while at + MCAP_RECORD_HEADER <= end {
        let Some(opcode) = bytes.get(at).copied() else {
            return;
        };
        let Some(len) = le_u64(bytes, at + 1).and_then(|l| usize::try_from(l).ok()) else {
            return;
        };
        let body = at + MCAP_RECORD_HEADER;
        let Some(next) = body.checked_add(len).filter(|&n| n <= end) else {
            return;
        };
        found.push(Boundary {
            offset: at,
            length: Some(LengthField {
                at: at + 1,
                width: 8,
                endian: Endian::Little,
            }),
        });
        if opcode == MCAP_CHUNK_OPCODE {
            mcap_chunk_records(bytes, body, next, found);
        }
        if opcode == MCAP_FOOTER_OPCODE {
            // The closing magic follows the footer.
            found.push(Boundary::plain(next));
            return;
        }
        at = next;
    }
}

/// Chunk body: start time, end time, uncompressed size (u64 each), crc (u32), compression
/// (u32-prefixed string), records length (u64), records.
fn mcap_chunk_records(bytes: &[u8], body: usize, end: usize, found: &mut Vec<Boundary>) {
    let compression_at = body + 8 + 8 + 8 + 4;
    let Some(name_len) = le_u32(bytes, compression_at).and_then(|l| usize::try_from(l).ok()) else {
        return;
    };
    let records_len_at = compression_at + 4 + name_len;
    found.push(Boundary {
        offset: records_len_at,
        length: Some(LengthField {
            at: records_len_at,
            width: 8,
            endian: Endian::Little,
        }),
    });
    if name_len == 0 {
        mcap_records(bytes, records_len_at + 8, end, found);
    }
}

fn ulog_messages(bytes: &[u8], found: &mut Vec<Boundary>) {
    let mut at = ULOG_HEADER_LEN;
    found.push(Boundary::plain(at.min(bytes.len())));
    while let Some(size) = bytes.get(at..at + 2) {
        let size = usize::from(u16::from_le_bytes([size[0], size[1]]));
        found.push(Boundary {
            offset: at,
            length: Some(LengthField {
                at,
                width: 2,
                endian: Endian::Little,
            }),
        });
        at += ULOG_MESSAGE_HEADER + size;
        if at > bytes.len() {
            return;
        }
    }
}

fn tlog_records(bytes: &[u8], found: &mut Vec<Boundary>) {
    let mut at = 0;
    loop {
        let frame = at + TLOG_TIMESTAMP_LEN;
        let (Some(&stx), Some(&len)) = (bytes.get(frame), bytes.get(frame + 1)) else {
            return;
        };
        let total = match stx {
            MAVLINK1_STX => MAVLINK1_OVERHEAD + usize::from(len),
            MAVLINK2_STX => {
                let signed = bytes
                    .get(frame + 2)
                    .is_some_and(|f| f & INCOMPAT_SIGNED != 0);
                MAVLINK2_OVERHEAD + usize::from(len) + if signed { SIGNATURE_LEN } else { 0 }
            }
            _ => return,
        };
        found.push(Boundary {
            offset: at,
            length: Some(LengthField {
                at: frame + 1,
                width: 1,
                endian: Endian::Little,
            }),
        });
        found.push(Boundary::plain(frame));
        at = frame + total;
        if at > bytes.len() {
            return;
        }
        found.push(Boundary::plain(at));
    }
}

fn safetensors_parts(bytes: &[u8], found: &mut Vec<Boundary>) {
    found[0].length = Some(LengthField {
        at: 0,
        width: SAFETENSORS_HEADER_LEN_FIELD,
        endian: Endian::Little,
    });
    found.push(Boundary::plain(
        SAFETENSORS_HEADER_LEN_FIELD.min(bytes.len()),
    ));
    if let Some(header_end) = le_u64(bytes, 0)
        .and_then(|n| usize::try_from(n).ok())
        .and_then(|n| n.checked_add(SAFETENSORS_HEADER_LEN_FIELD))
        .filter(|&end| end <= bytes.len())
    {
        found.push(Boundary::plain(header_end));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulog_boundaries_follow_the_size_fields() {
        let mut bytes = b"ULog\x01\x12\x35\x01".to_vec();
        bytes.extend_from_slice(&7_u64.to_le_bytes());
        for body in [&b"abc"[..], b"", b"hello"] {
            bytes.extend_from_slice(&(body.len() as u16).to_le_bytes());
            bytes.push(b'X');
            bytes.extend_from_slice(body);
        }
        let offsets: Vec<usize> = Framing::Ulog
            .boundaries(&bytes)
            .iter()
            .map(|b| b.offset)
            .collect();
        assert_eq!(offsets, vec![0, 16, 22, 25]);
    }

    #[test]
    fn length_fields_are_written_in_their_byte_order() {
        let mut bytes = [0_u8; 4];
        let field = |endian| LengthField {
            at: 1,
            width: 2,
            endian,
        };
        field(Endian::Little).write(&mut bytes, 0x0102);
        assert_eq!(bytes, [0, 2, 1, 0]);
        field(Endian::Big).write(&mut bytes, 0x0304);
        assert_eq!(bytes, [0, 3, 4, 0]);
        // A field past the end is left alone instead of panicking.
        LengthField {
            at: 3,
            width: 8,
            endian: Endian::Little,
        }
        .write(&mut bytes, u64::MAX);
        assert_eq!(bytes, [0, 3, 4, 0]);
    }
}
