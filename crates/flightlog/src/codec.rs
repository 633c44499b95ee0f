//! ROS 2 CDR framing on top of the `cdr` crate.
//!
//! ROS 2 (rmw_fastrtps, rmw_cyclonedds) serialises messages as plain OMG CDR (XCDR1) with a
//! 4-byte encapsulation header `00 01 00 00` for little endian. Alignment of every primitive to
//! its own size is counted from the first byte *after* that header. The `cdr` crate does
//! exactly this (`serialize_into` resets its position after writing the header), which the
//! byte-layout tests in `tests/cdr_layout.rs` pin down against hand-computed bytes.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Length of the CDR encapsulation header.
pub const ENCAPSULATION_HEADER_LEN: usize = 4;

/// Serialises `value` as little-endian CDR with the encapsulation header `00 01 00 00`.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, cdr::Error> {
    cdr::serialize::<_, _, cdr::CdrLe>(value, cdr::Infinite)
}

/// Why a CDR payload could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than the encapsulation header.
    #[error("payload of {0} bytes is shorter than the CDR encapsulation header")]
    TooShort(usize),
    /// An encapsulation kind other than plain CDR (big or little endian).
    #[error("unsupported CDR encapsulation {0:02x} {1:02x} (expected plain CDR 00 00 or 00 01)")]
    Encapsulation(u8, u8),
    /// The body did not match the layout (truncated, or an invalid bool byte).
    #[error("CDR body does not match the layout")]
    Body(#[source] cdr::Error),
}

/// Decodes a CDR payload with encapsulation header. Trailing bytes after the last field are
/// accepted: DDS implementations may pad the payload to a multiple of four.
///
/// Meant for the fixed-size PX4 layouts. For types with strings or sequences beware that the
/// `cdr` crate allocates whatever a length prefix claims before checking the input length.
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, DecodeError> {
    let header = payload
        .get(..ENCAPSULATION_HEADER_LEN)
        .ok_or(DecodeError::TooShort(payload.len()))?;
    // 00 00 = CDR_BE, 00 01 = CDR_LE. Parameter lists (00 02/00 03) and XCDR2 (00 06..) have
    // different body rules; the `cdr` crate would mis-decode them silently, so refuse here.
    if header[0] != 0 || header[1] > 1 {
        return Err(DecodeError::Encapsulation(header[0], header[1]));
    }
    cdr::deserialize::<T>(payload).map_err(DecodeError::Body)
}
