//! Mutations: the blind ones every fuzzer has, and framing-aware ones that aim at record
//! boundaries and length fields.

use crate::frames::Boundary;
use crate::rng::Rng;

/// One corpus input with its record boundaries (computed once, when it enters the corpus).
#[derive(Debug, Clone)]
pub struct Entry {
    /// Where it came from: a seed file name, or `mutant-N`.
    pub name: String,
    /// The input.
    pub bytes: Vec<u8>,
    /// Its record boundaries, see [`crate::frames::Framing::boundaries`].
    pub boundaries: Vec<Boundary>,
}

/// Every mutation the engine applies; [`Mutation::ALL`] is the menu it draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mutation {
    /// Flip one bit.
    BitFlip,
    /// Overwrite one byte with a random or boundary value.
    ByteSet,
    /// Insert 1–16 random bytes.
    Insert,
    /// Delete 1–16 bytes.
    Delete,
    /// Cut the input at a record boundary.
    TruncateAtBoundary,
    /// Cut the input anywhere.
    TruncateAnywhere,
    /// This input's head, another input's tail.
    Splice,
    /// A length field claims a huge (or off-by-one) size.
    HugeLength,
    /// A boundary integer (0, -1, 2^31, ...) of 1, 2, 4 or 8 bytes, either byte order.
    InterestingInteger,
    /// Copy one record and insert the copy at another boundary (duplicated channels,
    /// repeated formats, repeated subscriptions).
    DuplicateRecord,
    /// Remove one whole record.
    DeleteRecord,
    /// Insert or overwrite with a token from the target's dictionary.
    DictionaryToken,
}

impl Mutation {
    /// The menu, each with equal weight.
    pub const ALL: [Mutation; 12] = [
        Self::BitFlip,
        Self::ByteSet,
        Self::Insert,
        Self::Delete,
        Self::TruncateAtBoundary,
        Self::TruncateAnywhere,
        Self::Splice,
        Self::HugeLength,
        Self::InterestingInteger,
        Self::DuplicateRecord,
        Self::DeleteRecord,
        Self::DictionaryToken,
    ];
}

const MAX_SMALL_EDIT: usize = 16;
const INTERESTING_BYTES: [u8; 9] = [0x00, 0x01, 0x7F, 0x80, 0xFF, b'\n', b'"', b'[', b'='];
const INTERESTING_U64: [u64; 12] = [
    0,
    1,
    0x7F,
    0xFF,
    0x7FFF,
    0xFFFF,
    0x7FFF_FFFF,
    0x8000_0000,
    0xFFFF_FFFF,
    0x7FFF_FFFF_FFFF_FFFF,
    0x8000_0000_0000_0000,
    u64::MAX,
];

/// Mutates inputs drawn from a corpus, with a target's dictionary.
#[derive(Debug)]
pub struct Mutator<'a> {
    dictionary: &'a [&'a [u8]],
    /// Inputs larger than this are cut back, so one mutation chain cannot grow without bound.
    max_len: usize,
}

impl<'a> Mutator<'a> {
    /// A mutator with this dictionary and input size cap.
    pub fn new(dictionary: &'a [&'a [u8]], max_len: usize) -> Self {
        Self {
            dictionary,
            max_len,
        }
    }

    /// One to four stacked mutations of `entry`; `other` is the splice partner.
    pub fn mutate(&self, rng: &mut Rng, entry: &Entry, other: &Entry) -> Vec<u8> {
        let mut bytes = entry.bytes.clone();
        let rounds = 1 + rng.below(4);
        for _ in 0..rounds {
            let mutation = Mutation::ALL[rng.below(Mutation::ALL.len())];
            self.apply(mutation, rng, &mut bytes, entry, other);
        }
        bytes.truncate(self.max_len);
        bytes
    }

    /// Applies one mutation in place. Boundaries are those of the unmutated `entry`, so after
    /// earlier rounds they may be off: that is fine, every offset is clamped to the input.
    pub fn apply(
        &self,
        mutation: Mutation,
        rng: &mut Rng,
        bytes: &mut Vec<u8>,
        entry: &Entry,
        other: &Entry,
    ) {
        let len = bytes.len();
        match mutation {
            Mutation::BitFlip => {
                if len > 0 {
                    let at = rng.below(len);
                    bytes[at] ^= 1 << rng.below(8);
                }
            }
            Mutation::ByteSet => {
                if len > 0 {
                    let at = rng.below(len);
                    bytes[at] = if rng.one_in(2) {
                        rng.next_u64() as u8
                    } else {
                        INTERESTING_BYTES[rng.below(INTERESTING_BYTES.len())]
                    };
                }
            }
            Mutation::Insert => {
                let at = rng.below(len + 1);
                let count = 1 + rng.below(MAX_SMALL_EDIT);
                let fresh: Vec<u8> = (0..count).map(|_| rng.next_u64() as u8).collect();
                bytes.splice(at..at, fresh);
            }
            Mutation::Delete => {
                if len > 0 {
                    let at = rng.below(len);
                    let end = (at + 1 + rng.below(MAX_SMALL_EDIT)).min(len);
                    bytes.drain(at..end);
                }
            }
            Mutation::TruncateAtBoundary => {
                if let Some(b) = rng.pick(&entry.boundaries) {
                    // Exactly at the boundary, or a few bytes into the record.
                    let cut = b.offset + if rng.one_in(2) { 0 } else { rng.below(12) };
                    bytes.truncate(cut);
                }
            }
            Mutation::TruncateAnywhere => bytes.truncate(rng.below(len + 1)),
            Mutation::Splice => {
                let head = self.cut_point(rng, entry, len);
                let tail = self.cut_point(rng, other, other.bytes.len());
                bytes.truncate(head);
                bytes.extend_from_slice(&other.bytes[tail..]);
            }
            Mutation::HugeLength => {
                let fields: Vec<_> = entry.boundaries.iter().filter_map(|b| b.length).collect();
                if let Some(field) = rng.pick(&fields) {
                    let value = match rng.below(4) {
                        0 => INTERESTING_U64[rng.below(INTERESTING_U64.len())],
                        1 => len as u64,
                        2 => (len as u64).wrapping_mul(2),
                        _ => (len - field.at.min(len)) as u64 + 1,
                    };
                    field.write(bytes, value);
                }
            }
            Mutation::InterestingInteger => {
                if len > 0 {
                    let width = [1, 2, 4, 8][rng.below(4)];
                    let at = rng.below(len);
                    let value = INTERESTING_U64[rng.below(INTERESTING_U64.len())];
                    let raw = if rng.one_in(2) {
                        value.to_le_bytes()
                    } else {
                        value.to_be_bytes()
                    };
                    for (i, &byte) in raw.iter().take(width).enumerate() {
                        if let Some(slot) = bytes.get_mut(at + i) {
                            *slot = byte;
                        }
                    }
                }
            }
            Mutation::DuplicateRecord => {
                if let Some((start, end)) = record_span(rng, entry, len) {
                    let record = bytes[start..end].to_vec();
                    let at = self.cut_point(rng, entry, len);
                    bytes.splice(at..at, record);
                }
            }
            Mutation::DeleteRecord => {
                if let Some((start, end)) = record_span(rng, entry, len) {
                    bytes.drain(start..end);
                }
            }
            Mutation::DictionaryToken => {
                if let Some(token) = rng.pick(self.dictionary) {
                    let at = if rng.one_in(2) {
                        self.cut_point(rng, entry, len)
                    } else {
                        rng.below(len + 1)
                    };
                    if rng.one_in(2) {
                        bytes.splice(at..at, token.iter().copied());
                    } else {
                        let end = (at + token.len()).min(len);
                        bytes.splice(at..end, token.iter().copied());
                    }
                }
            }
        }
    }

    /// A boundary of `entry` (or, one time in four, any offset), clamped to `len`.
    fn cut_point(&self, rng: &mut Rng, entry: &Entry, len: usize) -> usize {
        let at = match rng.pick(&entry.boundaries) {
            Some(b) if !rng.one_in(4) => b.offset,
            _ => rng.below(len + 1),
        };
        at.min(len)
    }
}

/// The byte range of one record of `entry` (from one boundary to the next), clamped to `len`.
fn record_span(rng: &mut Rng, entry: &Entry, len: usize) -> Option<(usize, usize)> {
    let count = entry.boundaries.len();
    if count < 2 {
        return None;
    }
    let i = rng.below(count - 1);
    let start = entry.boundaries[i].offset.min(len);
    let end = entry.boundaries[i + 1].offset.min(len);
    (start < end).then_some((start, end))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Framing;

    fn entry(bytes: &[u8]) -> Entry {
        Entry {
            name: "t".into(),
            bytes: bytes.to_vec(),
            boundaries: Framing::Lines.boundaries(bytes),
        }
    }

    #[test]
    fn every_mutation_keeps_within_the_size_cap_and_never_panics_on_tiny_inputs() {
        let mutator = Mutator::new(&[b"[[rotor]]", b"nan"], 64);
        let mut rng = Rng::new(3);
        for input in [&b""[..], b"a", b"a = 1\nb = 2\n"] {
            let e = entry(input);
            for mutation in Mutation::ALL {
                for _ in 0..50 {
                    let mut bytes = e.bytes.clone();
                    mutator.apply(mutation, &mut rng, &mut bytes, &e, &e);
                }
            }
            for _ in 0..200 {
                assert!(mutator.mutate(&mut rng, &e, &e).len() <= 64);
            }
        }
    }

    #[test]
    fn truncation_at_a_boundary_cuts_at_or_just_after_a_line_start() {
        let e = entry(b"aaaa\nbbbbbbbbbbbbbbbbbbbbbbbb\ncccc\n");
        let mutator = Mutator::new(&[], 1 << 20);
        let mut rng = Rng::new(9);
        for _ in 0..100 {
            let mut bytes = e.bytes.clone();
            mutator.apply(Mutation::TruncateAtBoundary, &mut rng, &mut bytes, &e, &e);
            let len = bytes.len();
            assert!(
                e.boundaries
                    .iter()
                    .any(|b| len >= b.offset && len < b.offset + 12)
                    || len == e.bytes.len(),
                "cut at {len}"
            );
        }
    }
}
