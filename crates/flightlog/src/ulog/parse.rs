//! The ULog message stream: header, flag bits, definitions, subscriptions and data.
//!
//! The parser borrows the input: each data sample is a slice of it, decoded only when a field
//! is asked for. It follows pyulog's recovery rules, because pyulog is what PX4's own tools
//! use and what our expected values come from:
//! - a message that runs past the end of the file (power loss) ends the parse, with a warning;
//! - a message that runs into the next appended-data section (the logger stopped mid-message
//!   before the section was appended) is dropped and parsing resumes at the section;
//! - an unknown message type means corruption: the parser searches for the next sync marker
//!   and resumes after it, or stops if there is none;
//! - data for a message id nobody subscribed is counted and skipped.

use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, HashMap};
use std::rc::Rc;

use crate::error::LogError;
use crate::flight::ULOG_MAGIC;
use crate::ulog::layout::{self, FieldDef, Layout};

/// Magic (7 bytes), version (1), start timestamp (8).
const HEADER_LEN: usize = 16;
/// Message size (`u16`) and type (`u8`) before every message.
const MESSAGE_HEADER_LEN: usize = 3;
/// The payload of a sync (`S`) message, searched for when recovering from corruption.
const SYNC_MAGIC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// Flag-bits payload: 8 compat bytes, 8 incompat bytes, three `u64` appended offsets.
const FLAG_BITS_LEN: usize = 40;
const INCOMPAT_OFFSET: usize = 8;
const APPENDED_OFFSETS_OFFSET: usize = 16;
const FLAG_BYTES: usize = 8;
/// The only incompatible flag defined: bit 0 of byte 0, "data appended".
const INCOMPAT_DATA_APPENDED: u8 = 1;
/// Log level (`u8`) and timestamp (`u64`) before a logged string's text.
const LOGGED_STRING_HEADER_LEN: usize = 1 + 8;
/// Log level, tag (`u16`) and timestamp before a tagged logged string's text.
const TAGGED_STRING_HEADER_LEN: usize = 1 + 2 + 8;
/// Message types of the ULog spec; anything else is taken as corruption.
const KNOWN_KINDS: &[u8] = b"BFIMPQARDLCSO";

/// One `A` (add logged message) and the data samples logged under it.
#[derive(Debug)]
pub(crate) struct Subscription<'a> {
    pub name: String,
    pub multi_id: u8,
    /// `None` when the format could not be resolved (warned once per format).
    pub layout: Option<Rc<Layout>>,
    /// Payloads after the 2-byte message id, in file order.
    pub samples: Vec<&'a [u8]>,
}

/// A parsed ULog file.
#[derive(Debug, Default)]
pub(crate) struct UlogFile<'a> {
    pub start_us: u64,
    pub subscriptions: Vec<Subscription<'a>>,
    pub logged_strings: u64,
    pub tagged_strings: u64,
    pub dropouts: u64,
    pub dropout_ms: u64,
    pub appended_sections: u64,
    /// `P` messages: each parameter's first value (the configuration the log starts with;
    /// changes in flight are not the airframe's identity). `int32_t` values as `f64`.
    pub parameters: BTreeMap<String, f64>,
    pub skipped: u64,
    pub warnings: Vec<String>,
}

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

struct Parser<'a> {
    bytes: &'a [u8],
    file: UlogFile<'a>,
    formats: BTreeMap<String, Vec<FieldDef>>,
    layouts: HashMap<String, Result<Rc<Layout>, String>>,
    /// Message id to index in `file.subscriptions`, for the subscriptions not removed.
    active: HashMap<u16, usize>,
    /// Appended-data offsets not yet reached, ascending.
    appended: Vec<u64>,
    unsubscribed_data: u64,
    malformed: BTreeMap<char, u64>,
}

/// Parses a whole ULog file. Errors only for a missing or damaged header or unsupported
/// incompatible flags; damage after that is counted in `skipped` and described in `warnings`.
pub(crate) fn parse(bytes: &[u8]) -> Result<UlogFile<'_>, LogError> {
    if !bytes.starts_with(&ULOG_MAGIC) {
        return Err(LogError::NotUlog {
            checked: bytes.len().min(ULOG_MAGIC.len()),
        });
    }
    let start_us = u64_at(bytes, ULOG_MAGIC.len() + 1).ok_or(LogError::UlogHeader {
        reason: format!(
            "file is {} bytes, shorter than the {HEADER_LEN}-byte header",
            bytes.len()
        ),
    })?;
    let mut parser = Parser {
        bytes,
        file: UlogFile {
            start_us,
            ..UlogFile::default()
        },
        formats: BTreeMap::new(),
        layouts: HashMap::new(),
        active: HashMap::new(),
        appended: Vec::new(),
        unsubscribed_data: 0,
        malformed: BTreeMap::new(),
    };
    parser.run()?;
    Ok(parser.finish())
}

impl<'a> Parser<'a> {
    fn run(&mut self) -> Result<(), LogError> {
        let len = self.bytes.len();
        let mut pos = HEADER_LEN;
        while pos < len {
            while self
                .appended
                .first()
                .is_some_and(|&off| off as usize <= pos)
            {
                self.appended.remove(0);
                self.file.appended_sections += 1;
            }
            let (Some(size), Some(&kind)) = (u16_at(self.bytes, pos), self.bytes.get(pos + 2))
            else {
                self.truncated(pos);
                break;
            };
            let body_start = pos + MESSAGE_HEADER_LEN;
            let end = body_start + usize::from(size);
            if KNOWN_KINDS.contains(&kind) {
                if let Some(&section) = self.appended.first()
                    && end > section as usize
                {
                    self.file.skipped += 1;
                    self.file.warnings.push(format!(
                        "message at offset {pos} runs into the appended data section at \
                         {section}; dropped, parsing resumes there"
                    ));
                    pos = section as usize;
                    continue;
                }
                if end > len {
                    self.truncated(pos);
                    break;
                }
                let body = &self.bytes[body_start..end];
                if pos == HEADER_LEN && kind == b'B' {
                    self.flag_bits(body)?;
                } else {
                    self.message(kind, body, pos);
                }
                pos = end;
                continue;
            }
            // An unknown message type: the size field cannot be trusted either.
            self.file.skipped += 1;
            let search_from = pos + 1;
            match find(&self.bytes[search_from..], &SYNC_MAGIC) {
                Some(at) => {
                    let resume = search_from + at + SYNC_MAGIC.len();
                    self.file.warnings.push(format!(
                        "corrupt message header at offset {pos} (type {kind:#04x}); resynced at \
                         the sync marker ending at {resume}"
                    ));
                    pos = resume;
                }
                None => {
                    self.file.warnings.push(format!(
                        "corrupt message header at offset {pos} (type {kind:#04x}) and no sync \
                         marker after it: the last {} bytes are not read",
                        len - pos
                    ));
                    break;
                }
            }
        }
        Ok(())
    }

    fn truncated(&mut self, pos: usize) {
        self.file.skipped += 1;
        self.file.warnings.push(format!(
            "file ends inside the message at offset {pos} (truncated log); {} bytes unread",
            self.bytes.len() - pos
        ));
    }

    fn flag_bits(&mut self, body: &[u8]) -> Result<(), LogError> {
        if body.len() < FLAG_BITS_LEN {
            return Err(LogError::UlogHeader {
                reason: format!(
                    "flag bits message is {} bytes, expected {FLAG_BITS_LEN}",
                    body.len()
                ),
            });
        }
        let incompat = &body[INCOMPAT_OFFSET..INCOMPAT_OFFSET + FLAG_BYTES];
        if incompat[0] & !INCOMPAT_DATA_APPENDED != 0 || incompat[1..].iter().any(|&b| b != 0) {
            return Err(LogError::UlogHeader {
                reason: format!("unknown incompatible flags {incompat:02x?}: cannot parse"),
            });
        }
        if incompat[0] & INCOMPAT_DATA_APPENDED != 0 {
            let mut offsets: Vec<u64> = (0..3)
                .filter_map(|i| u64_at(body, APPENDED_OFFSETS_OFFSET + 8 * i))
                .filter(|&off| off > 0)
                .collect();
            offsets.sort_unstable();
            let len = self.bytes.len() as u64;
            if offsets.iter().any(|&off| off > len) {
                self.file.warnings.push(format!(
                    "appended data offsets {offsets:?} point past the end of the file ({len} \
                     bytes); those are ignored"
                ));
                offsets.retain(|&off| off <= len);
            }
            self.appended = offsets;
        }
        Ok(())
    }

    /// Handles one message of a known type (at file offset `pos`), counting it as skipped if
    /// it is malformed.
    fn message(&mut self, kind: u8, body: &'a [u8], pos: usize) {
        let well_formed = match kind {
            b'F' => self.format(body, pos),
            b'A' => self.add_subscription(body),
            b'R' => u16_at(body, 0).map(|id| self.active.remove(&id)).is_some(),
            b'D' => self.data(body),
            b'L' => {
                self.file.logged_strings += 1;
                body.len() >= LOGGED_STRING_HEADER_LEN
            }
            b'C' => {
                self.file.tagged_strings += 1;
                body.len() >= TAGGED_STRING_HEADER_LEN
            }
            b'O' => match u16_at(body, 0) {
                Some(ms) => {
                    self.file.dropouts += 1;
                    self.file.dropout_ms += u64::from(ms);
                    true
                }
                None => false,
            },
            b'P' => self.parameter(body),
            // Info, multi-info, parameter defaults, sync, a late flag-bits message: nothing
            // here needs them.
            _ => true,
        };
        if !well_formed {
            self.file.skipped += 1;
            *self.malformed.entry(char::from(kind)).or_default() += 1;
        }
    }

    /// A `P` message: key length (`u8`), key `"<type> <name>"`, value. Only `int32_t` and
    /// `float` are defined for parameters; anything else is malformed.
    fn parameter(&mut self, body: &[u8]) -> bool {
        let Some((&key_len, rest)) = body.split_first() else {
            return false;
        };
        let Some((key, value)) = rest.split_at_checked(usize::from(key_len)) else {
            return false;
        };
        let Some((kind, name)) = std::str::from_utf8(key)
            .ok()
            .and_then(|k| k.split_once(' '))
        else {
            return false;
        };
        let Ok(bytes) = <[u8; 4]>::try_from(value) else {
            return false;
        };
        let value = match kind {
            "int32_t" => f64::from(i32::from_le_bytes(bytes)),
            "float" => f64::from(f32::from_le_bytes(bytes)),
            _ => return false,
        };
        self.file.parameters.entry(name.to_owned()).or_insert(value);
        true
    }

    fn format(&mut self, body: &[u8], pos: usize) -> bool {
        let text = String::from_utf8_lossy(body);
        match layout::parse_format(&text) {
            Ok((name, fields)) => {
                match self.formats.entry(name) {
                    Entry::Occupied(first) => self.file.warnings.push(format!(
                        "format `{}` defined twice; the first definition is kept",
                        first.key()
                    )),
                    Entry::Vacant(slot) => {
                        slot.insert(fields);
                    }
                }
                true
            }
            Err(e) => {
                self.file
                    .warnings
                    .push(format!("format message at offset {pos}: {e}"));
                false
            }
        }
    }

    fn add_subscription(&mut self, body: &[u8]) -> bool {
        let (Some(&multi_id), Some(msg_id)) = (body.first(), u16_at(body, 1)) else {
            return false;
        };
        let name = String::from_utf8_lossy(&body[3..]).into_owned();
        // Flatten each format once; its error is reported the first time only.
        let layout = match self.layouts.get(&name) {
            Some(cached) => cached.as_ref().ok().cloned(),
            None => {
                let flattened = layout::flatten(&name, &self.formats).map(Rc::new);
                if let Err(reason) = &flattened {
                    self.file
                        .warnings
                        .push(format!("topic `{name}` cannot be decoded: {reason}"));
                }
                let layout = flattened.as_ref().ok().cloned();
                self.layouts.insert(name.clone(), flattened);
                layout
            }
        };
        let index = self.file.subscriptions.len();
        self.file.subscriptions.push(Subscription {
            name,
            multi_id,
            layout,
            samples: Vec::new(),
        });
        self.active.insert(msg_id, index);
        true
    }

    fn data(&mut self, body: &'a [u8]) -> bool {
        let Some(msg_id) = u16_at(body, 0) else {
            return false;
        };
        match self.active.get(&msg_id) {
            Some(&index) => self.file.subscriptions[index].samples.push(&body[2..]),
            None => {
                self.unsubscribed_data += 1;
                self.file.skipped += 1;
            }
        }
        true
    }

    fn finish(mut self) -> UlogFile<'a> {
        if self.unsubscribed_data > 0 {
            self.file.warnings.push(format!(
                "{} data messages for message ids without a subscription were skipped",
                self.unsubscribed_data
            ));
        }
        for (kind, count) in &self.malformed {
            self.file.warnings.push(format!(
                "{count} `{kind}` messages too short for their type were skipped"
            ));
        }
        self.file
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}
