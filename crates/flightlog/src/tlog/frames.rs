//! tlog records, walked one at a time: `[u64 big-endian UNIX µs][one MAVLink 1 or 2 frame]`.
//!
//! The `mavlink` crate's stream reader cannot be used as is: on a frame it cannot validate it
//! silently slides forward byte by byte to the next valid frame, which in a tlog belongs to a
//! *later record*, and the record's timestamp would be lost or misattributed. So the frame
//! boundaries come from the header here (both MAVLink versions have the payload length at
//! byte 1), and the crate does the rest: the CRC with its `CRC_EXTRA` table
//! ([`mavlink::calculate_crc`], [`Message::extra_crc`]) and the payload decoding
//! ([`Message::parse`], which also restores MAVLink 2's truncated trailing zeros).
//!
//! A frame whose message id the dialect does not know cannot have its CRC checked; it is
//! accepted as a record (and counted) only when the next record starts exactly where its
//! length says. Everything else that does not check out is garbage: the walker resynchronises
//! at the next offset that holds a complete, CRC-valid, decodable record.

use std::collections::BTreeMap;
use std::ops::RangeInclusive;

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message, calculate_crc};

use crate::mavlink_header::{FrameHeader, HeaderAt, MAVLINK1_STX, MAVLINK2_STX, header_at};

/// The big-endian UNIX-µs timestamp before every frame.
pub(crate) const TIMESTAMP_LEN: usize = 8;
/// Record times outside 2000-01-01 .. 2100-01-01 (UNIX µs) are not tlog timestamps.
const PLAUSIBLE_TIME_US: RangeInclusive<u64> = 946_684_800_000_000..=4_102_444_800_000_000;
/// Records [`looks_like_tlog`] checks before it believes a file is a tlog.
const DETECT_RECORDS: usize = 3;

/// MAVLink tlog framing statistics.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TlogStats {
    /// Frames decoded (CRC valid, known message id).
    pub frames: u64,
    /// Of those, MAVLink 1 frames.
    pub mavlink1_frames: u64,
    /// Of those, MAVLink 2 frames.
    pub mavlink2_frames: u64,
    /// Frames with message ids the `common` dialect does not define, by id (skipped).
    pub unknown_message_ids: BTreeMap<u32, u64>,
    /// Frames whose CRC did not match (skipped).
    pub bad_crc: u64,
    /// CRC-valid frames whose payload did not decode, e.g. an out-of-range enum (skipped).
    pub undecodable: u64,
    /// Stretches of bytes that were not records, and their total length.
    pub garbage_regions: u64,
    /// Total bytes in those stretches.
    pub garbage_bytes: u64,
    /// Whether the file ends inside a record.
    pub truncated_tail: bool,
    /// Decoded frames per sending system id.
    pub frames_by_system: BTreeMap<u8, u64>,
}

impl TlogStats {
    /// Records and frames skipped for any reason.
    pub fn skipped(&self) -> u64 {
        self.unknown_message_ids.values().sum::<u64>()
            + self.bad_crc
            + self.undecodable
            + self.garbage_regions
            + u64::from(self.truncated_tail)
    }
}

/// One decoded record.
#[derive(Debug)]
pub(crate) struct TlogRecord {
    /// The tlog's own timestamp: when the ground station received the frame, UNIX µs.
    pub time_us: u64,
    pub system: u8,
    pub component: u8,
    pub message: MavMessage,
}

enum Frame {
    /// Boxed: the message enum is ten times larger than the other variants.
    Decoded(Box<MavMessage>),
    UnknownId,
    BadCrc,
    Undecodable(String),
}

/// Checks the CRC and decodes; `frame` holds at least `h.frame_len` bytes.
fn decode(frame: &[u8], h: &FrameHeader) -> Frame {
    let payload_end = h.header_len + h.payload_len;
    let checksum = u16::from_le_bytes([frame[payload_end], frame[payload_end + 1]]);
    let computed = calculate_crc(&frame[1..payload_end], MavMessage::extra_crc(h.message_id));
    let known = || MavMessage::default_message_from_id(h.message_id).is_some();
    if computed != checksum {
        return if known() {
            Frame::BadCrc
        } else {
            Frame::UnknownId
        };
    }
    match MavMessage::parse(h.version, h.message_id, &frame[h.header_len..payload_end]) {
        Ok(message) => Frame::Decoded(Box::new(message)),
        Err(_) if !known() => Frame::UnknownId,
        Err(e) => Frame::Undecodable(e.to_string()),
    }
}

enum RecordAt {
    NotRecord,
    Incomplete,
    Record {
        time_us: u64,
        header: FrameHeader,
        frame: Frame,
    },
}

fn timestamp_at(bytes: &[u8], pos: usize) -> Option<u64> {
    let raw = bytes.get(pos..pos.checked_add(TIMESTAMP_LEN)?)?;
    Some(u64::from_be_bytes(raw.try_into().ok()?))
}

fn record_at(bytes: &[u8], pos: usize) -> RecordAt {
    let Some(time_us) = timestamp_at(bytes, pos) else {
        return RecordAt::Incomplete;
    };
    if !PLAUSIBLE_TIME_US.contains(&time_us) {
        return RecordAt::NotRecord;
    }
    let frame = &bytes[pos + TIMESTAMP_LEN..];
    // A MAVLink 2 header with flags the protocol does not define is no record either.
    match header_at(frame) {
        HeaderAt::NotFrame | HeaderAt::UnsupportedFlags => RecordAt::NotRecord,
        HeaderAt::Incomplete => RecordAt::Incomplete,
        HeaderAt::Frame(header) => RecordAt::Record {
            time_us,
            header,
            frame: decode(frame, &header),
        },
    }
}

/// Whether a record could start at `pos`: the end of the file, too few bytes left to tell, or
/// a plausible timestamp followed by an STX.
fn could_start_record(bytes: &[u8], pos: usize) -> bool {
    match (timestamp_at(bytes, pos), bytes.get(pos + TIMESTAMP_LEN)) {
        (Some(t), Some(&stx)) => {
            PLAUSIBLE_TIME_US.contains(&t) && (stx == MAVLINK1_STX || stx == MAVLINK2_STX)
        }
        _ => true,
    }
}

/// Walks every record, handing each decoded one to `visit`. The first undecodable payload is
/// described in `warnings`.
pub(crate) fn walk(
    bytes: &[u8],
    warnings: &mut Vec<String>,
    mut visit: impl FnMut(TlogRecord),
) -> TlogStats {
    let mut stats = TlogStats::default();
    let mut pos = 0;
    while pos < bytes.len() {
        match record_at(bytes, pos) {
            RecordAt::Record {
                time_us,
                header,
                frame,
            } => {
                let next = pos + TIMESTAMP_LEN + header.frame_len;
                let aligned = could_start_record(bytes, next);
                match frame {
                    Frame::Decoded(message) => {
                        stats.frames += 1;
                        match header.version {
                            MavlinkVersion::V1 => stats.mavlink1_frames += 1,
                            MavlinkVersion::V2 => stats.mavlink2_frames += 1,
                        }
                        *stats.frames_by_system.entry(header.system).or_default() += 1;
                        visit(TlogRecord {
                            time_us,
                            system: header.system,
                            component: header.component,
                            message: *message,
                        });
                        pos = next;
                        continue;
                    }
                    Frame::Undecodable(reason) => {
                        if stats.undecodable == 0 {
                            warnings.push(format!(
                                "record at offset {pos}: message id {} has a valid CRC but \
                                 does not decode ({reason}); skipped, later ones only counted",
                                header.message_id
                            ));
                        }
                        stats.undecodable += 1;
                        pos = next;
                        continue;
                    }
                    Frame::UnknownId if aligned => {
                        *stats
                            .unknown_message_ids
                            .entry(header.message_id)
                            .or_default() += 1;
                        pos = next;
                        continue;
                    }
                    Frame::BadCrc if aligned => {
                        stats.bad_crc += 1;
                        pos = next;
                        continue;
                    }
                    Frame::UnknownId | Frame::BadCrc => {}
                }
            }
            RecordAt::Incomplete => {
                stats.truncated_tail = true;
                break;
            }
            RecordAt::NotRecord => {}
        }
        // Not a record here: skip to the next offset that holds a valid one.
        let resume = (pos + 1..bytes.len()).find(|&at| {
            matches!(
                record_at(bytes, at),
                RecordAt::Record {
                    frame: Frame::Decoded(_),
                    ..
                }
            )
        });
        stats.garbage_regions += 1;
        let end = resume.unwrap_or(bytes.len());
        stats.garbage_bytes += (end - pos) as u64;
        pos = end;
    }
    stats
}

/// Whether `bytes` starts like a tlog: the first [`DETECT_RECORDS`] records (or all, if fewer)
/// have plausible timestamps and MAVLink frame starts, and each frame's length leads exactly to
/// the next record. CRCs are not checked: detection must not depend on the dialect.
pub(crate) fn looks_like_tlog(bytes: &[u8]) -> bool {
    let mut pos = 0;
    for checked in 0..DETECT_RECORDS {
        if checked > 0 && pos == bytes.len() {
            return true;
        }
        let Some(time_us) = timestamp_at(bytes, pos) else {
            return checked > 0;
        };
        if !PLAUSIBLE_TIME_US.contains(&time_us) {
            return false;
        }
        match header_at(&bytes[pos + TIMESTAMP_LEN..]) {
            HeaderAt::Frame(h) => pos += TIMESTAMP_LEN + h.frame_len,
            HeaderAt::Incomplete => return checked > 0,
            HeaderAt::NotFrame | HeaderAt::UnsupportedFlags => return false,
        }
    }
    true
}
