//! MAVLink 2 message signing: the shared secret, the signature itself, and the timestamp rules
//! that stop replays.
//!
//! The mavlink crate's `SigningData` reads the system clock and hides its state behind a mutex;
//! the daemon's core must run on an injected clock, so the rules live here and only the
//! SHA-256 (`MAVLinkV2MessageRaw::calculate_signature`) is the crate's. The split is:
//!
//! * [`FrameParser`](super::FrameParser) with a key checks each signed frame's 48-bit
//!   signature (a pure function of the bytes and the key) and says so in
//!   [`FrameSignature::matches_key`];
//! * [`SignatureGate`] applies the stateful rules of the spec to every frame: unsigned and badly
//!   signed frames are refused; of a logical stream `(link id, system id, component id)` each
//!   timestamp must be newer than the last accepted one (a replay is not); a stream not seen
//!   before may be at most one minute older than the local timestamp, which is the larger of the
//!   injected Unix clock and every accepted timestamp. Streams are remembered in a bounded
//!   table: once it is full, new streams are refused (as the C library does) rather than old
//!   ones forgotten, which would reopen them to replays;
//! * outgoing frames are signed with a timestamp that is the local timestamp plus one, so it
//!   increases by at least one per frame even when the clock stalls or goes back.

use std::collections::HashMap;
use std::fmt;

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Bytes of a MAVLink signing secret (as `SETUP_SIGNING` carries it).
pub const SIGNING_KEY_LEN: usize = 32;
/// Bytes of the signature value (SHA-256 truncated to 48 bits).
pub(super) const SIGNATURE_VALUE_LEN: usize = 6;
/// The MAVLink signing epoch, 2015-01-01 00:00 GMT, in Unix seconds.
pub const MAVLINK_EPOCH_UNIX_S: f64 = 1_420_070_400.0;
/// Signature timestamps count 10 µs.
const TIMESTAMP_TICKS_PER_S: f64 = 100_000.0;
/// A new stream may be this much older than the local timestamp (one minute, in ticks).
pub const NEW_STREAM_TOLERANCE: u64 = 60 * 100_000;
/// Streams remembered for the replay rule. Only correctly signed frames open one, so only
/// holders of the key can fill it.
pub const MAX_SIGNING_STREAMS: usize = 64;
/// Signature timestamps are 48-bit.
const TIMESTAMP_MASK: u64 = (1 << 48) - 1;

/// A MAVLink 2 signing secret. Its `Debug` never shows the bytes.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; SIGNING_KEY_LEN]);

impl fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SigningKey(<redacted>)")
    }
}

/// Why a signing key was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SigningKeyError {
    /// Not 64 hexadecimal digits.
    #[error(
        "a signing key is {expected} hexadecimal digits (32 bytes, as SETUP_SIGNING); got {found} characters"
    )]
    WrongLength {
        /// Digits expected.
        expected: usize,
        /// Characters found.
        found: usize,
    },
    /// A character that is not a hexadecimal digit.
    #[error("a signing key is hexadecimal; {0:?} is not a hex digit")]
    NotHex(char),
}

impl SigningKey {
    /// A key from its 32 bytes.
    pub fn from_bytes(bytes: [u8; SIGNING_KEY_LEN]) -> SigningKey {
        SigningKey(bytes)
    }

    /// A key from 64 hexadecimal digits (surrounding whitespace ignored).
    pub fn from_hex(text: &str) -> Result<SigningKey, SigningKeyError> {
        let text = text.trim();
        let expected = 2 * SIGNING_KEY_LEN;
        if text.len() != expected || !text.is_ascii() {
            return Err(SigningKeyError::WrongLength {
                expected,
                found: text.chars().count(),
            });
        }
        let mut bytes = [0u8; SIGNING_KEY_LEN];
        let digits = text.as_bytes();
        for (byte, pair) in bytes.iter_mut().zip(digits.chunks_exact(2)) {
            let digit = |c: u8| {
                char::from(c)
                    .to_digit(16)
                    .ok_or(SigningKeyError::NotHex(char::from(c)))
            };
            *byte = u8::try_from(digit(pair[0])? * 16 + digit(pair[1])?).unwrap_or(0);
        }
        Ok(SigningKey(bytes))
    }

    /// A key from a key file: 64 hexadecimal digits, or exactly 32 raw bytes.
    pub fn from_file_contents(contents: &[u8]) -> Result<SigningKey, SigningKeyError> {
        let text = std::str::from_utf8(contents);
        if let Ok(text) = text
            && text.trim().len() == 2 * SIGNING_KEY_LEN
        {
            return SigningKey::from_hex(text);
        }
        if let Ok(raw) = <[u8; SIGNING_KEY_LEN]>::try_from(contents) {
            return Ok(SigningKey(raw));
        }
        match text {
            Ok(text) => SigningKey::from_hex(text),
            Err(_) => Err(SigningKeyError::WrongLength {
                expected: 2 * SIGNING_KEY_LEN,
                found: contents.len(),
            }),
        }
    }

    /// The secret bytes.
    pub fn bytes(&self) -> &[u8; SIGNING_KEY_LEN] {
        &self.0
    }
}

/// The signature block of a received MAVLink 2 frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameSignature {
    /// The sender's link id.
    pub link_id: u8,
    /// 48-bit timestamp, 10 µs units since 2015-01-01.
    pub timestamp: u64,
    /// Whether the signature verified against the parser's key (`None`: the parser has none).
    pub matches_key: Option<bool>,
}

/// The signature a frame would carry: `sha256(key + frame up to the timestamp)[..6]`.
/// `frame` is a whole signed MAVLink 2 frame without the 32-bit system id extension.
pub(super) fn signature_of(key: &SigningKey, frame: &[u8]) -> [u8; SIGNATURE_VALUE_LEN] {
    let mut raw = MAVLinkV2MessageRaw::new();
    let len = frame.len().min(raw.as_slice().len());
    raw.as_mut_slice()[..len].copy_from_slice(&frame[..len]);
    let mut value = [0u8; SIGNATURE_VALUE_LEN];
    raw.calculate_signature(key.bytes(), &mut value);
    value
}

/// The bytes of one signed MAVLink 2 frame.
pub fn encode_signed_frame(
    header: MavHeader,
    message: &MavMessage,
    key: &SigningKey,
    link_id: u8,
    timestamp: u64,
) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message_for_signing(header, message);
    *raw.signature_link_id_mut() = link_id;
    let stamp = (timestamp & TIMESTAMP_MASK).to_le_bytes();
    let stamp_len = raw.signature_timestamp_bytes().len();
    raw.signature_timestamp_bytes_mut()
        .copy_from_slice(&stamp[..stamp_len]);
    let mut value = [0u8; SIGNATURE_VALUE_LEN];
    raw.calculate_signature(key.bytes(), &mut value);
    raw.signature_value_mut().copy_from_slice(&value);
    raw.raw_bytes().to_vec()
}

/// A Unix time as a signature timestamp (0 before 2015).
pub fn signature_timestamp(unix_time_s: f64) -> u64 {
    let ticks = (unix_time_s - MAVLINK_EPOCH_UNIX_S) * TIMESTAMP_TICKS_PER_S;
    if ticks.is_finite() && ticks > 0.0 {
        (ticks as u64).min(TIMESTAMP_MASK)
    } else {
        0
    }
}

/// Frames refused by the signing rules, by cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SigningCounters {
    /// Frames accepted with a good signature and a fresh timestamp.
    pub accepted: u64,
    /// Unsigned frames (MAVLink 1 included).
    pub unsigned: u64,
    /// Signed frames whose signature does not match the key.
    pub bad_signature: u64,
    /// Correctly signed frames whose timestamp is not newer than their stream's last one.
    pub replayed: u64,
    /// Correctly signed frames opening a stream more than a minute older than our clock.
    pub too_old: u64,
    /// Correctly signed frames opening a stream when the stream table is full.
    pub too_many_streams: u64,
}

/// Whether one frame passes, and why not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    Accept,
    Unsigned,
    BadSignature,
    Replayed,
    TooOld,
    TooManyStreams,
}

impl Verdict {
    /// The counter's name, for the `signing_refused` event.
    pub(super) fn name(self) -> &'static str {
        match self {
            Verdict::Accept => "accepted",
            Verdict::Unsigned => "unsigned",
            Verdict::BadSignature => "bad_signature",
            Verdict::Replayed => "replayed",
            Verdict::TooOld => "too_old",
            Verdict::TooManyStreams => "too_many_streams",
        }
    }
}

/// The receiving and sending side of signing on one link.
#[derive(Debug, Clone)]
pub(super) struct SignatureGate {
    key: SigningKey,
    link_id: u8,
    /// The highest timestamp we know of: our clock, our own frames, accepted frames.
    local_timestamp: u64,
    streams: HashMap<(u8, u8, u8), u64>,
    counters: SigningCounters,
    /// Refusal causes already reported once.
    reported: Vec<Verdict>,
}

impl SignatureGate {
    pub(super) fn new(key: SigningKey, link_id: u8) -> SignatureGate {
        SignatureGate {
            key,
            link_id,
            local_timestamp: 0,
            streams: HashMap::with_capacity(MAX_SIGNING_STREAMS),
            counters: SigningCounters::default(),
            reported: Vec::new(),
        }
    }

    /// Whether `verdict` is a refusal not reported before (each cause is reported once; later
    /// ones are only counted).
    pub(super) fn first_refusal(&mut self, verdict: Verdict) -> bool {
        if verdict == Verdict::Accept || self.reported.contains(&verdict) {
            return false;
        }
        self.reported.push(verdict);
        true
    }

    pub(super) fn key(&self) -> &SigningKey {
        &self.key
    }

    pub(super) fn link_id(&self) -> u8 {
        self.link_id
    }

    pub(super) fn counters(&self) -> SigningCounters {
        self.counters
    }

    /// Applies the rules to a frame from `(system_id, component_id)`; `clock` is the current
    /// time as a signature timestamp.
    pub(super) fn admit(
        &mut self,
        system_id: u8,
        component_id: u8,
        signature: Option<FrameSignature>,
        clock: u64,
    ) -> Verdict {
        self.local_timestamp = self.local_timestamp.max(clock);
        let verdict = self.judge(system_id, component_id, signature);
        let counter = match verdict {
            Verdict::Accept => &mut self.counters.accepted,
            Verdict::Unsigned => &mut self.counters.unsigned,
            Verdict::BadSignature => &mut self.counters.bad_signature,
            Verdict::Replayed => &mut self.counters.replayed,
            Verdict::TooOld => &mut self.counters.too_old,
            Verdict::TooManyStreams => &mut self.counters.too_many_streams,
        };
        *counter += 1;
        verdict
    }

    fn judge(
        &mut self,
        system_id: u8,
        component_id: u8,
        signature: Option<FrameSignature>,
    ) -> Verdict {
        let Some(signature) = signature else {
            return Verdict::Unsigned;
        };
        if signature.matches_key != Some(true) {
            return Verdict::BadSignature;
        }
        let stream = (signature.link_id, system_id, component_id);
        match self.streams.get_mut(&stream) {
            Some(last) if signature.timestamp <= *last => return Verdict::Replayed,
            Some(last) => *last = signature.timestamp,
            None => {
                if signature.timestamp + NEW_STREAM_TOLERANCE < self.local_timestamp {
                    return Verdict::TooOld;
                }
                if self.streams.len() >= MAX_SIGNING_STREAMS {
                    return Verdict::TooManyStreams;
                }
                self.streams.insert(stream, signature.timestamp);
            }
        }
        self.local_timestamp = self.local_timestamp.max(signature.timestamp);
        Verdict::Accept
    }

    /// The timestamp for our next frame: after everything we know of, at least one more than
    /// the last one sent.
    pub(super) fn next_timestamp(&mut self, clock: u64) -> u64 {
        self.local_timestamp = self.local_timestamp.max(clock).saturating_add(1) & TIMESTAMP_MASK;
        self.local_timestamp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> SigningKey {
        SigningKey::from_bytes([7; SIGNING_KEY_LEN])
    }

    fn good(link_id: u8, timestamp: u64) -> Option<FrameSignature> {
        Some(FrameSignature {
            link_id,
            timestamp,
            matches_key: Some(true),
        })
    }

    #[test]
    fn keys_parse_from_hex_or_raw_bytes_and_never_print() {
        let hex = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";
        let parsed = SigningKey::from_hex(hex).unwrap();
        assert_eq!(parsed.bytes()[1], 0x11);
        assert_eq!(parsed.bytes()[31], 0xFF);
        assert_eq!(
            SigningKey::from_file_contents(format!("{hex}\n").as_bytes()).unwrap(),
            parsed
        );
        let raw = [0xC3u8; SIGNING_KEY_LEN];
        assert_eq!(SigningKey::from_file_contents(&raw).unwrap().bytes(), &raw);
        assert!(matches!(
            SigningKey::from_hex(&hex[2..]),
            Err(SigningKeyError::WrongLength { found: 62, .. })
        ));
        assert!(matches!(
            SigningKey::from_hex(&hex.replace('a', "g")),
            Err(SigningKeyError::NotHex('g'))
        ));
        assert!(SigningKey::from_file_contents(b"short").is_err());
        assert!(!format!("{parsed:?}").contains("11"));
    }

    #[test]
    fn the_spec_rules_refuse_unsigned_forged_replayed_and_stale_frames() {
        let mut gate = SignatureGate::new(key(), 0);
        let clock = signature_timestamp(MAVLINK_EPOCH_UNIX_S + 1_000.0);
        assert_eq!(gate.admit(1, 1, None, clock), Verdict::Unsigned);
        let forged = FrameSignature {
            matches_key: Some(false),
            ..good(0, clock).unwrap()
        };
        assert_eq!(gate.admit(1, 1, Some(forged), clock), Verdict::BadSignature);
        let unchecked = FrameSignature {
            matches_key: None,
            ..good(0, clock).unwrap()
        };
        assert_eq!(
            gate.admit(1, 1, Some(unchecked), clock),
            Verdict::BadSignature
        );
        // A new stream may lag our clock by up to a minute.
        let lagging = clock - NEW_STREAM_TOLERANCE;
        assert_eq!(gate.admit(1, 1, good(0, lagging), clock), Verdict::Accept);
        assert_eq!(gate.admit(1, 1, good(0, lagging), clock), Verdict::Replayed);
        assert_eq!(
            gate.admit(1, 1, good(0, lagging - 1), clock),
            Verdict::Replayed
        );
        assert_eq!(
            gate.admit(1, 1, good(0, lagging + 1), clock),
            Verdict::Accept
        );
        // Other link ids and components are other streams; too old is too old for them.
        assert_eq!(
            gate.admit(1, 2, good(0, lagging - 1), clock),
            Verdict::TooOld
        );
        assert_eq!(gate.admit(1, 1, good(3, clock), clock), Verdict::Accept);
        // An accepted frame from the future moves our timestamp forward.
        let ahead = clock + 10 * NEW_STREAM_TOLERANCE;
        assert_eq!(gate.admit(2, 1, good(0, ahead), clock), Verdict::Accept);
        assert_eq!(gate.admit(3, 1, good(0, clock), clock), Verdict::TooOld);
        assert!(gate.next_timestamp(clock) > ahead);
        let c = gate.counters();
        assert_eq!(
            (
                c.accepted,
                c.unsigned,
                c.bad_signature,
                c.replayed,
                c.too_old
            ),
            (4, 1, 2, 2, 2)
        );
    }

    #[test]
    fn the_stream_table_is_bounded_and_outgoing_timestamps_always_increase() {
        let mut gate = SignatureGate::new(key(), 0);
        let clock = signature_timestamp(MAVLINK_EPOCH_UNIX_S + 5_000.0);
        for n in 0..MAX_SIGNING_STREAMS + 10 {
            let link = u8::try_from(n % 256).unwrap();
            let system = u8::try_from(n / 256 + 1).unwrap();
            gate.admit(system, 1, good(link, clock), clock);
        }
        assert_eq!(gate.counters().accepted, MAX_SIGNING_STREAMS as u64);
        assert_eq!(gate.counters().too_many_streams, 10);
        assert_eq!(gate.streams.len(), MAX_SIGNING_STREAMS);
        // The clock going back does not make our timestamps go back.
        let first = gate.next_timestamp(clock);
        let second = gate.next_timestamp(clock - 1_000);
        let third = gate.next_timestamp(clock);
        assert!(first < second && second < third);
        assert_eq!(signature_timestamp(0.0), 0);
        assert_eq!(signature_timestamp(MAVLINK_EPOCH_UNIX_S + 1.5), 150_000);
    }
}
