//! The MAVLink 1 / 2 frame header: what a frame is and how long, read from its first bytes.
//!
//! One reading of the header serves every place that has to find frames in raw bytes: the
//! tlog reader (frames behind record timestamps), the daemon's stream parser (frames in UDP
//! datagrams and TCP streams) and the fuzzer's framing. CRC checking and payload decoding
//! stay with the `mavlink` crate; this module only says where the parts of a frame are.

use mavlink::MavlinkVersion;

/// The first byte of a MAVLink 1 frame.
pub const MAVLINK1_STX: u8 = 0xFE;
/// The first byte of a MAVLink 2 frame.
pub const MAVLINK2_STX: u8 = 0xFD;
/// STX, length, sequence, system, component, message id.
pub const MAVLINK1_HEADER_LEN: usize = 6;
/// STX, length, incompat flags, compat flags, sequence, system, component, 3-byte message id.
pub const MAVLINK2_HEADER_LEN: usize = 10;
/// The CRC after the payload.
pub const CHECKSUM_LEN: usize = 2;
/// A MAVLink 2 signature: link id, 6-byte timestamp, 6-byte signature value.
pub const SIGNATURE_LEN: usize = 13;
/// The only MAVLink 2 incompatibility flag the protocol defines.
pub const INCOMPAT_SIGNED: u8 = 0x01;
/// The longest frame: MAVLink 2 header, 255 payload bytes, checksum and signature.
pub const MAX_FRAME_LEN: usize =
    MAVLINK2_HEADER_LEN + u8::MAX as usize + CHECKSUM_LEN + SIGNATURE_LEN;

/// A frame's header fields and layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameHeader {
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// Bytes from the STX to the payload (STX included).
    pub header_len: usize,
    /// Payload bytes on the wire (MAVLink 2 may have truncated trailing zeros).
    pub payload_len: usize,
    /// The whole frame: header, payload, checksum and, if signed, the signature.
    pub frame_len: usize,
    /// Whether a MAVLink 2 signature follows the checksum.
    pub signed: bool,
    /// Packet sequence number.
    pub sequence: u8,
    /// Sending system id.
    pub system: u8,
    /// Sending component id.
    pub component: u8,
    /// Message id.
    pub message_id: u32,
}

impl FrameHeader {
    /// End of the bytes the CRC covers (after the STX): header and payload.
    pub fn checked_end(&self) -> usize {
        self.header_len + self.payload_len
    }
}

/// What the bytes at a position are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeaderAt {
    /// Not a frame start (no STX).
    NotFrame,
    /// A MAVLink 2 STX with incompatibility flags other than signing: not a frame this
    /// protocol version can read.
    UnsupportedFlags,
    /// A frame start, but the bytes end before the header or the frame does.
    Incomplete,
    /// A whole frame's worth of bytes; its CRC is not checked here.
    Frame(FrameHeader),
}

/// Reads the frame header at the start of `bytes`.
pub fn header_at(bytes: &[u8]) -> HeaderAt {
    let Some(&stx) = bytes.first() else {
        return HeaderAt::Incomplete;
    };
    let header_len = match stx {
        MAVLINK1_STX => MAVLINK1_HEADER_LEN,
        MAVLINK2_STX => MAVLINK2_HEADER_LEN,
        _ => return HeaderAt::NotFrame,
    };
    let Some(header) = bytes.get(..header_len) else {
        return HeaderAt::Incomplete;
    };
    let payload_len = usize::from(header[1]);
    let h = if stx == MAVLINK1_STX {
        FrameHeader {
            version: MavlinkVersion::V1,
            header_len,
            payload_len,
            frame_len: header_len + payload_len + CHECKSUM_LEN,
            signed: false,
            sequence: header[2],
            system: header[3],
            component: header[4],
            message_id: u32::from(header[5]),
        }
    } else {
        let incompat = header[2];
        if incompat & !INCOMPAT_SIGNED != 0 {
            return HeaderAt::UnsupportedFlags;
        }
        let signed = incompat & INCOMPAT_SIGNED != 0;
        FrameHeader {
            version: MavlinkVersion::V2,
            header_len,
            payload_len,
            frame_len: header_len
                + payload_len
                + CHECKSUM_LEN
                + if signed { SIGNATURE_LEN } else { 0 },
            signed,
            sequence: header[4],
            system: header[5],
            component: header[6],
            message_id: u32::from_le_bytes([header[7], header[8], header[9], 0]),
        }
    };
    if bytes.len() < h.frame_len {
        HeaderAt::Incomplete
    } else {
        HeaderAt::Frame(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_of_both_versions_signed_or_not() {
        let v1 = [MAVLINK1_STX, 3, 7, 1, 2, 30, 0, 0, 0, 0xAA, 0xBB];
        let HeaderAt::Frame(h) = header_at(&v1) else {
            panic!("v1 frame")
        };
        assert_eq!(
            (
                h.version,
                h.frame_len,
                h.sequence,
                h.system,
                h.component,
                h.message_id
            ),
            (MavlinkVersion::V1, 11, 7, 1, 2, 30)
        );
        assert_eq!(header_at(&v1[..10]), HeaderAt::Incomplete);

        let mut v2 = vec![MAVLINK2_STX, 2, INCOMPAT_SIGNED, 0, 9, 1, 1, 0x53, 0x01, 0];
        v2.extend([0; 2 + CHECKSUM_LEN + SIGNATURE_LEN]);
        let HeaderAt::Frame(h) = header_at(&v2) else {
            panic!("v2 frame")
        };
        assert!(h.signed);
        assert_eq!(
            (h.frame_len, h.sequence, h.message_id),
            (v2.len(), 9, 0x153)
        );
        assert_eq!(h.checked_end(), MAVLINK2_HEADER_LEN + 2);
        v2[2] = 0x02;
        assert_eq!(header_at(&v2), HeaderAt::UnsupportedFlags);
        assert_eq!(header_at(&[0x55, 1, 2]), HeaderAt::NotFrame);
        assert_eq!(header_at(&[]), HeaderAt::Incomplete);
    }
}
