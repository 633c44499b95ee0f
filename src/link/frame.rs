//! MAVLink 1 and 2 framing: finding frames in arbitrary bytes, and building them.
//!
//! The mavlink crate's readers skip bad frames silently, but a daemon on a radio link must say
//! how much it is losing, so framing is done here, with the crate's CRC, CRC_EXTRA table and
//! payload decoders. A candidate frame starts at a framing marker (`0xFE` for MAVLink 1,
//! `0xFD` for MAVLink 2). It is accepted only if its checksum verifies against the CRC_EXTRA of
//! its message id; anything else (a marker byte inside garbage, a frame with a corrupted byte,
//! an id the dialect does not know so its checksum cannot be verified) is rejected by skipping
//! *one* byte and searching again. Skipping a whole claimed length instead would let one
//! corrupted length byte swallow the next good frames. Every byte that is not part of an
//! accepted frame is counted as garbage.
//!
//! The 13 signature bytes of a signed MAVLink 2 frame are read into [`ParsedFrame::signature`];
//! a parser made [`FrameParser::with_key`] also checks the signature against the key, and the
//! caller applies the timestamp rules (see the `signing` module). A parser without a key accepts
//! signed frames unverified. Frames with incompatibility flags other than signing are rejected.

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV1MessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};
use serde::{Deserialize, Serialize};

use rotorfdi_flightlog::mavlink_header::{
    self, CHECKSUM_LEN, HeaderAt, MAVLINK1_STX, MAVLINK2_STX, SIGNATURE_LEN, header_at,
};

use super::signing::{FrameSignature, SIGNATURE_VALUE_LEN, SigningKey, signature_of};

/// The longest frame: MAVLink 2 header, 255 payload bytes, checksum and signature.
pub const MAX_FRAME_LEN: usize = mavlink_header::MAX_FRAME_LEN;

/// One accepted frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedFrame {
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// Sender and sequence.
    pub header: MavHeader,
    /// The decoded message.
    pub message: MavMessage,
    /// The MAVLink 2 signature block, if the frame was signed.
    pub signature: Option<FrameSignature>,
}

/// What the parser threw away, by cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParseCounters {
    /// Frames accepted.
    pub frames: u64,
    /// Candidates whose checksum did not verify.
    pub bad_crc: u64,
    /// Candidates with a message id this dialect does not know (checksum not verifiable).
    pub unknown_message_ids: u64,
    /// Frames with a valid checksum whose payload did not decode (e.g. an invalid enum value).
    pub undecodable: u64,
    /// Datagrams ending in an incomplete candidate, and streams closed with one pending.
    pub truncated: u64,
    /// MAVLink 2 candidates with unsupported incompatibility flags.
    pub unsupported_flags: u64,
    /// Bytes that were not part of an accepted frame.
    pub garbage_bytes: u64,
}

/// What a candidate at the start of a buffer turned out to be. Lives for one call on the
/// stack; boxing the large variant would allocate per frame for nothing.
#[allow(clippy::large_enum_variant)]
enum Candidate {
    /// A valid frame of this many bytes.
    Frame(ParsedFrame, usize),
    /// A frame whose checksum verified but whose payload did not decode: skip it whole.
    Undecodable(usize),
    /// Not a frame: skip one byte.
    Reject,
    /// Needs more bytes.
    Incomplete,
}

fn examine(data: &[u8], counters: &mut ParseCounters, key: Option<&SigningKey>) -> Candidate {
    let h = match header_at(data) {
        HeaderAt::Frame(h) => h,
        HeaderAt::Incomplete => return Candidate::Incomplete,
        HeaderAt::NotFrame => return Candidate::Reject,
        HeaderAt::UnsupportedFlags => {
            counters.unsupported_flags += 1;
            return Candidate::Reject;
        }
    };
    let (frame_len, message_id, checked_end) = (h.frame_len, h.message_id, h.checked_end());
    if MavMessage::default_message_from_id(message_id).is_none() {
        counters.unknown_message_ids += 1;
        return Candidate::Reject;
    }
    let crc = mavlink::calculate_crc(&data[1..checked_end], MavMessage::extra_crc(message_id));
    if crc.to_le_bytes() != [data[checked_end], data[checked_end + 1]] {
        counters.bad_crc += 1;
        return Candidate::Reject;
    }
    let signature = h.signed.then(|| {
        let block = &data[checked_end + CHECKSUM_LEN..frame_len];
        let mut stamp = [0u8; 8];
        stamp[..SIGNATURE_LEN - 1 - SIGNATURE_VALUE_LEN]
            .copy_from_slice(&block[1..SIGNATURE_LEN - SIGNATURE_VALUE_LEN]);
        FrameSignature {
            link_id: block[0],
            timestamp: u64::from_le_bytes(stamp),
            matches_key: key.map(|key| {
                signature_of(key, &data[..frame_len])[..]
                    == block[SIGNATURE_LEN - SIGNATURE_VALUE_LEN..]
            }),
        }
    });
    match MavMessage::parse(h.version, message_id, &data[h.header_len..checked_end]) {
        Ok(message) => Candidate::Frame(
            ParsedFrame {
                version: h.version,
                header: MavHeader {
                    system_id: u32::from(h.system),
                    component_id: h.component,
                    sequence: h.sequence,
                },
                message,
                signature,
            },
            frame_len,
        ),
        Err(_) => {
            counters.undecodable += 1;
            Candidate::Undecodable(frame_len)
        }
    }
}

/// Finds frames in datagrams or in a byte stream. A stream keeps at most one incomplete frame
/// ([`MAX_FRAME_LEN`] bytes) between calls; a datagram keeps nothing.
#[derive(Debug, Clone, Default)]
pub struct FrameParser {
    carry: Vec<u8>,
    counters: ParseCounters,
    key: Option<SigningKey>,
}

impl FrameParser {
    /// An empty parser.
    pub fn new() -> FrameParser {
        FrameParser {
            carry: Vec::with_capacity(2 * MAX_FRAME_LEN),
            counters: ParseCounters::default(),
            key: None,
        }
    }

    /// A parser that checks MAVLink 2 signatures against `key`.
    pub fn with_key(key: SigningKey) -> FrameParser {
        FrameParser {
            key: Some(key),
            ..FrameParser::new()
        }
    }

    /// Running totals.
    pub fn counters(&self) -> &ParseCounters {
        &self.counters
    }

    /// Parses one datagram on its own. A candidate running past its end is either a frame cut
    /// off or a marker byte in garbage; it is counted as truncated (once per datagram) and
    /// the search goes on from the next byte, so frames after such a byte are not lost.
    pub fn push_datagram(&mut self, bytes: &[u8], mut on_frame: impl FnMut(ParsedFrame)) {
        let consumed = scan(
            bytes,
            Ending::Final,
            &mut self.counters,
            self.key.as_ref(),
            &mut on_frame,
        );
        debug_assert_eq!(consumed, bytes.len());
    }

    /// Parses the next chunk of a byte stream; an incomplete frame at its end waits for the
    /// next chunk.
    pub fn push_stream(&mut self, bytes: &[u8], mut on_frame: impl FnMut(ParsedFrame)) {
        self.carry.extend_from_slice(bytes);
        let consumed = scan(
            &self.carry,
            Ending::MoreToCome,
            &mut self.counters,
            self.key.as_ref(),
            &mut on_frame,
        );
        self.carry.drain(..consumed);
        // `scan` stops only at an incomplete candidate, which is shorter than a frame; the
        // bound holds regardless, should that ever change.
        if self.carry.len() > MAX_FRAME_LEN {
            let excess = self.carry.len() - MAX_FRAME_LEN;
            self.counters.garbage_bytes += excess as u64;
            self.carry.drain(..excess);
        }
    }

    /// The stream ended (connection dropped): whatever partial frame was waiting is lost.
    pub fn end_stream(&mut self) {
        if !self.carry.is_empty() {
            self.counters.truncated += 1;
            self.counters.garbage_bytes += self.carry.len() as u64;
            self.carry.clear();
        }
    }
}

/// Whether more bytes may follow the ones being scanned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ending {
    /// A stream: an incomplete candidate waits for the next chunk.
    MoreToCome,
    /// A datagram: nothing follows.
    Final,
}

/// Parses as many frames as `data` holds; returns how many bytes were consumed (everything but
/// an incomplete candidate at the end of a stream chunk).
fn scan(
    data: &[u8],
    ending: Ending,
    counters: &mut ParseCounters,
    key: Option<&SigningKey>,
    on_frame: &mut impl FnMut(ParsedFrame),
) -> usize {
    let mut at = 0;
    let mut truncation_counted = false;
    while at < data.len() {
        // Jump to the next marker; everything before it is garbage.
        let Some(offset) = data[at..]
            .iter()
            .position(|b| *b == MAVLINK1_STX || *b == MAVLINK2_STX)
        else {
            counters.garbage_bytes += (data.len() - at) as u64;
            return data.len();
        };
        counters.garbage_bytes += offset as u64;
        at += offset;
        match examine(&data[at..], counters, key) {
            Candidate::Frame(frame, len) => {
                counters.frames += 1;
                at += len;
                on_frame(frame);
            }
            Candidate::Undecodable(len) => {
                counters.garbage_bytes += len as u64;
                at += len;
            }
            Candidate::Reject => {
                counters.garbage_bytes += 1;
                at += 1;
            }
            Candidate::Incomplete if ending == Ending::MoreToCome => return at,
            Candidate::Incomplete => {
                if !truncation_counted {
                    counters.truncated += 1;
                    truncation_counted = true;
                }
                counters.garbage_bytes += 1;
                at += 1;
            }
        }
    }
    at
}

/// Builds the frames one MAVLink endpoint sends: its own system and component id and a
/// sequence number that counts every frame.
#[derive(Debug, Clone)]
pub struct FrameEncoder {
    /// Our system id.
    pub system_id: u8,
    /// Our component id.
    pub component_id: u8,
    /// Which framing to send.
    pub version: MavlinkVersion,
    sequence: u8,
}

impl FrameEncoder {
    /// An encoder sending MAVLink 2.
    pub fn new(system_id: u8, component_id: u8) -> FrameEncoder {
        FrameEncoder {
            system_id,
            component_id,
            version: MavlinkVersion::V2,
            sequence: 0,
        }
    }

    /// The bytes of one frame carrying `message`, or `None` if the message cannot be sent in
    /// the current framing (ids above 255 have no MAVLink 1 encoding).
    pub fn encode(&mut self, message: &MavMessage) -> Option<Vec<u8>> {
        let header = MavHeader {
            system_id: u32::from(self.system_id),
            component_id: self.component_id,
            sequence: self.sequence,
        };
        let bytes = encode_frame(self.version, header, message)?;
        self.sequence = self.sequence.wrapping_add(1);
        Some(bytes)
    }

    /// The bytes of one signed MAVLink 2 frame carrying `message` (signing has no MAVLink 1
    /// form, so this ignores [`FrameEncoder::version`]).
    pub fn encode_signed(
        &mut self,
        message: &MavMessage,
        key: &SigningKey,
        link_id: u8,
        timestamp: u64,
    ) -> Vec<u8> {
        let header = MavHeader {
            system_id: u32::from(self.system_id),
            component_id: self.component_id,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        super::signing::encode_signed_frame(header, message, key, link_id, timestamp)
    }
}

/// The bytes of one frame with an explicit header (tests use it to forge other senders).
/// `None` for a message id above 255 in MAVLink 1.
pub fn encode_frame(
    version: MavlinkVersion,
    header: MavHeader,
    message: &MavMessage,
) -> Option<Vec<u8>> {
    match version {
        MavlinkVersion::V1 => {
            if message.message_id() > u32::from(u8::MAX) || header.system_id > u32::from(u8::MAX) {
                return None;
            }
            let mut raw = MAVLinkV1MessageRaw::new();
            raw.serialize_message(header, message);
            Some(raw.raw_bytes().to_vec())
        }
        MavlinkVersion::V2 => {
            let mut raw = MAVLinkV2MessageRaw::new();
            raw.serialize_message(header, message);
            Some(raw.raw_bytes().to_vec())
        }
    }
}
