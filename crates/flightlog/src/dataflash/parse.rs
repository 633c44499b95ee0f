//! DataFlash framing: `[0xA3 0x95][type][payload]`, with each type's length and layout taken
//! from the log's own `FMT` records.
//!
//! There is no length byte and no checksum in a record: the length of type `t` is whatever the
//! `FMT` record defining `t` said. So the walker accepts a record only when another header (or
//! the end of the file) follows it exactly: a record cut short by damage would otherwise be
//! decoded with the bytes after it as data, and after garbage, two random bytes are `A3 95`
//! once in 65 536. A header with a type nothing defined, bytes that are not a header, or a
//! record not followed by one start a stretch of garbage, and the walker looks for the next
//! `A3 95` from the byte after.
//!
//! An `FMT` record that cannot be used (a length below the 3-byte header, a name that is not
//! printable) defines nothing. One that frames but does not decode (an unknown format
//! character, labels that do not match the format, field sizes that do not add up to the
//! length) keeps its length, so the walk stays in step, and its records are counted as
//! undecodable. A second `FMT` for a type already defined differently is ignored: real logs
//! define each type once, and a definition found in damaged bytes must not override a good one.

use std::collections::BTreeMap;

use super::fields::{Kind, Layout};

/// Every DataFlash record starts with these two bytes.
pub(crate) const HEAD: [u8; 2] = [0xA3, 0x95];
/// The type id of `FMT`, the record that defines types (itself included).
pub(crate) const FMT_TYPE: u8 = 0x80;
/// `A3 95`, the type byte.
pub(crate) const HEADER_LEN: usize = 3;
/// `FMT` is fixed by ArduPilot: header, Type (B), Length (B), Name (n), Format (N), Labels (Z).
pub(crate) const FMT_LEN: usize = HEADER_LEN + 1 + 1 + 4 + 16 + 64;
const NAME: std::ops::Range<usize> = 2..6;
const FORMAT: std::ops::Range<usize> = 6..22;
const LABELS: std::ops::Range<usize> = 22..86;

/// A message type as its `FMT` record defined it, with its records.
#[derive(Debug)]
pub(crate) struct MessageType<'a> {
    /// `ATT`, `RATE`, ...
    pub name: String,
    /// Whole record, header included.
    pub length: usize,
    /// How to decode a payload, or why it cannot be decoded.
    pub layout: Result<Layout, String>,
    /// Payloads (the bytes after the 3-byte header), in file order.
    pub records: Vec<&'a [u8]>,
}

/// Framing counts, before any record is decoded.
#[derive(Debug, Default)]
pub(crate) struct Framing {
    pub formats: u64,
    pub rejected_formats: u64,
    pub records: u64,
    pub unknown_type: u64,
    pub garbage_regions: u64,
    pub garbage_bytes: u64,
    pub truncated_tail: bool,
    pub first_damage_offset: Option<u64>,
}

/// A walked file.
#[derive(Debug)]
pub(crate) struct DataFlashFile<'a> {
    /// By type id. `FMT` itself is not listed.
    pub types: BTreeMap<u8, MessageType<'a>>,
    pub framing: Framing,
    pub warnings: Vec<String>,
}

/// What the first record of a file has to be for [`crate::detect_format`] to call it DataFlash:
/// a complete `FMT` whose definition frames (a plausible name and a length of at least a header).
pub(crate) fn starts_with_fmt(bytes: &[u8]) -> bool {
    bytes.starts_with(&HEAD)
        && bytes.get(2) == Some(&FMT_TYPE)
        && bytes
            .get(HEADER_LEN..FMT_LEN)
            .is_some_and(|payload| definition(payload).is_ok())
}

/// What a `FMT` payload defines: type id, length, name and layout (or why it has none). `Err`
/// when it cannot even frame records.
fn definition(payload: &[u8]) -> Result<(u8, usize, String, Result<Layout, String>), String> {
    let (type_id, length) = (payload[0], usize::from(payload[1]));
    if length < HEADER_LEN {
        return Err(format!(
            "type {type_id} has length {length}, less than the header"
        ));
    }
    let name = text(&payload[NAME]);
    let plausible = |c: char| c.is_ascii_alphanumeric() || c == '_';
    if name.is_empty() || !name.chars().all(plausible) {
        return Err(format!("type {type_id} has the unprintable name {name:?}"));
    }
    let format = text(&payload[FORMAT]);
    let labels = text(&payload[LABELS]);
    let layout = layout(&format, &labels, length - HEADER_LEN)
        .map_err(|why| format!("`{name}` (format {format:?}): {why}"));
    Ok((type_id, length, name, layout))
}

fn layout(format: &str, labels: &str, payload_len: usize) -> Result<Layout, String> {
    let kinds: Vec<Kind> = format
        .bytes()
        .map(|c| {
            Kind::from_char(c).ok_or_else(|| format!("unknown format character {:?}", c as char))
        })
        .collect::<Result<_, _>>()?;
    let names: Vec<&str> = if labels.is_empty() {
        Vec::new()
    } else {
        labels.split(',').collect()
    };
    if names.len() != kinds.len() {
        return Err(format!(
            "{} labels for {} format characters",
            names.len(),
            kinds.len()
        ));
    }
    let size: usize = kinds.iter().map(|k| k.size()).sum();
    if size != payload_len {
        return Err(format!(
            "fields take {size} bytes but the length leaves {payload_len}"
        ));
    }
    Ok(Layout::new(names.into_iter().zip(kinds)))
}

/// A NUL-terminated (or full-width) ASCII field; anything else is replaced, not trusted.
pub(crate) fn text(bytes: &[u8]) -> String {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).trim_end().to_owned()
}

struct Walker<'a> {
    bytes: &'a [u8],
    types: BTreeMap<u8, MessageType<'a>>,
    framing: Framing,
    warnings: Vec<String>,
    /// Where the current stretch of garbage started, if the walk is out of step.
    garbage_from: Option<usize>,
}

impl<'a> Walker<'a> {
    fn length_of(&self, type_id: u8) -> Option<usize> {
        if type_id == FMT_TYPE {
            Some(FMT_LEN)
        } else {
            self.types.get(&type_id).map(|t| t.length)
        }
    }

    fn damage(&mut self, at: usize) {
        self.framing.first_damage_offset.get_or_insert(at as u64);
    }

    /// Whether a record could start at `pos`: the end of the file or a header.
    fn next_is_header(&self, pos: usize) -> bool {
        could_be_header(&self.bytes[pos..])
    }

    fn end_garbage(&mut self, pos: usize) {
        if let Some(from) = self.garbage_from.take() {
            self.framing.garbage_regions += 1;
            self.framing.garbage_bytes += (pos - from) as u64;
            if self.framing.garbage_regions == 1 {
                self.warnings.push(format!(
                    "bytes {from}..{pos} are not DataFlash records (first damaged stretch)"
                ));
            }
        }
    }

    fn start_garbage(&mut self, pos: usize) {
        if self.garbage_from.is_none() {
            self.damage(pos);
            self.garbage_from = Some(pos);
        }
    }

    fn define(&mut self, payload: &[u8], at: usize) {
        let (type_id, length, name, layout) = match definition(payload) {
            Ok(definition) => definition,
            Err(why) => {
                self.reject_format(at, why);
                return;
            }
        };
        if type_id == FMT_TYPE {
            // ArduPilot logs FMT's own definition first; it must agree with the fixed layout.
            if length != FMT_LEN || name != "FMT" {
                self.reject_format(at, format!("it redefines FMT as `{name}`, length {length}"));
            }
            return;
        }
        if let Some(known) = self.types.get(&type_id) {
            let same = known.length == length && known.name == name && known.layout == layout;
            if !same {
                let why = format!(
                    "type {type_id} is already `{}` (length {}); this FMT says `{name}` (length \
                     {length}) and is ignored",
                    known.name, known.length
                );
                self.reject_format(at, why);
            }
            return;
        }
        self.framing.formats += 1;
        if let Err(why) = &layout {
            self.warnings.push(format!(
                "FMT record at offset {at}: {why}; its records are counted as undecodable"
            ));
        }
        self.types.insert(
            type_id,
            MessageType {
                name,
                length,
                layout,
                records: Vec::new(),
            },
        );
    }

    fn reject_format(&mut self, at: usize, why: String) {
        self.framing.rejected_formats += 1;
        self.damage(at);
        if self.framing.rejected_formats <= 3 {
            self.warnings
                .push(format!("FMT record at offset {at} not used: {why}"));
        }
    }

    fn walk(mut self) -> DataFlashFile<'a> {
        let n = self.bytes.len();
        let mut pos = 0;
        while pos < n {
            if !could_be_header(&self.bytes[pos..]) {
                self.start_garbage(pos);
                pos = find_head(self.bytes, pos + 1).unwrap_or(n);
                continue;
            }
            let Some(&type_id) = self.bytes.get(pos + 2) else {
                self.framing.truncated_tail = true;
                self.damage(pos);
                break;
            };
            let Some(length) = self.length_of(type_id) else {
                self.framing.unknown_type += 1;
                if self.framing.unknown_type == 1 {
                    self.warnings.push(format!(
                        "record at offset {pos} has type {type_id}, which no FMT defined"
                    ));
                }
                self.start_garbage(pos);
                pos = find_head(self.bytes, pos + 1).unwrap_or(n);
                continue;
            };
            let end = pos + length;
            if end > n {
                self.framing.truncated_tail = true;
                self.damage(pos);
                break;
            }
            // No checksum: a record is believed only when the next one starts right after it.
            if !self.next_is_header(end) {
                self.start_garbage(pos);
                pos = find_head(self.bytes, pos + 1).unwrap_or(n);
                continue;
            }
            self.end_garbage(pos);
            let payload = &self.bytes[pos + HEADER_LEN..end];
            if type_id == FMT_TYPE {
                self.define(payload, pos);
            } else if let Some(message) = self.types.get_mut(&type_id) {
                self.framing.records += 1;
                message.records.push(payload);
            }
            pos = end;
        }
        self.end_garbage(pos.min(n));
        if self.framing.truncated_tail {
            self.warnings
                .push("the file ends inside a record (truncated log)".to_owned());
        }
        DataFlashFile {
            types: self.types,
            framing: self.framing,
            warnings: self.warnings,
        }
    }
}

/// A header, or the end of the file, or the file cut inside a header.
fn could_be_header(rest: &[u8]) -> bool {
    if rest.len() >= HEAD.len() {
        rest.starts_with(&HEAD)
    } else {
        HEAD.starts_with(rest)
    }
}

fn find_head(bytes: &[u8], from: usize) -> Option<usize> {
    let rest = bytes.get(from..)?;
    rest.windows(HEAD.len())
        .position(|w| w == HEAD)
        .map(|i| from + i)
}

/// Walks a whole file. Never fails: whether the file is DataFlash at all is decided before
/// (see [`starts_with_fmt`]).
pub(crate) fn walk(bytes: &[u8]) -> DataFlashFile<'_> {
    Walker {
        bytes,
        types: BTreeMap::new(),
        framing: Framing::default(),
        warnings: Vec::new(),
        garbage_from: None,
    }
    .walk()
}
