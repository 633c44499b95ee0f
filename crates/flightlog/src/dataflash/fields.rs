//! DataFlash field types (the format characters of an `FMT` record) and reading them out of a
//! payload. All little-endian, packed, in `FMT` order.
//!
//! The characters are those of ArduPilot's `AP_Logger/LogStructure.h`, plus `g` (half float)
//! that pymavlink's `DFReader` also reads. `c C e E` are integers in hundredths (centidegrees,
//! for instance) and read here already divided by 100, as pymavlink does; the `FMTU`
//! multipliers describe the same scaling a second time and are not applied again.

/// How one format character is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// `b B h H i I q Q`, and `M` (flight mode, u8) and `L` (latitude/longitude, i32 × 1e-7,
    /// read as the raw integer).
    Int { size: u8, signed: bool },
    /// `c C e E`: an integer × 100.
    Hundredths { size: u8, signed: bool },
    /// `g`: IEEE half precision.
    F16,
    /// `f`.
    F32,
    /// `d`.
    F64,
    /// `n N Z`: NUL-padded text of 4, 16 or 64 bytes.
    Text(u8),
    /// `a`: `int16_t[32]`.
    I16Array,
}

impl Kind {
    pub(crate) fn from_char(c: u8) -> Option<Self> {
        let int = |size, signed| Self::Int { size, signed };
        let hundredths = |size, signed| Self::Hundredths { size, signed };
        Some(match c {
            b'b' => int(1, true),
            b'B' | b'M' => int(1, false),
            b'h' => int(2, true),
            b'H' => int(2, false),
            b'i' | b'L' => int(4, true),
            b'I' => int(4, false),
            b'q' => int(8, true),
            b'Q' => int(8, false),
            b'c' => hundredths(2, true),
            b'C' => hundredths(2, false),
            b'e' => hundredths(4, true),
            b'E' => hundredths(4, false),
            b'g' => Self::F16,
            b'f' => Self::F32,
            b'd' => Self::F64,
            b'n' => Self::Text(4),
            b'N' => Self::Text(16),
            b'Z' => Self::Text(64),
            b'a' => Self::I16Array,
            _ => return None,
        })
    }

    pub(crate) fn size(self) -> usize {
        match self {
            Self::Int { size, .. } | Self::Hundredths { size, .. } => usize::from(size),
            Self::F16 => 2,
            Self::F32 => 4,
            Self::F64 => 8,
            Self::Text(len) => usize::from(len),
            Self::I16Array => 64,
        }
    }
}

/// One field: its label, type and offset in the payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Field {
    pub name: String,
    kind: Kind,
    offset: usize,
}

fn integer(raw: &[u8], signed: bool) -> Option<i128> {
    let mut buffer = [0_u8; 8];
    buffer.get_mut(..raw.len())?.copy_from_slice(raw);
    let unsigned = u64::from_le_bytes(buffer);
    if signed && raw.len() < 8 {
        // Sign-extend from the field's width.
        let shift = 64 - 8 * raw.len() as u32;
        Some(i128::from(((unsigned << shift) as i64) >> shift))
    } else if signed {
        Some(i128::from(unsigned as i64))
    } else {
        Some(i128::from(unsigned))
    }
}

/// IEEE 754 binary16 to f32 (the standard library has no stable `f16` yet).
fn half_to_f32(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1f);
    let fraction = f32::from(bits & 0x3ff);
    match exponent {
        0 => sign * fraction * 2f32.powi(-24),
        0x1f if fraction == 0.0 => sign * f32::INFINITY,
        0x1f => f32::NAN,
        _ => sign * (1.0 + fraction / 1024.0) * 2f32.powi(exponent - 15),
    }
}

impl Field {
    fn raw<'p>(&self, payload: &'p [u8]) -> Option<&'p [u8]> {
        payload.get(self.offset..self.offset.checked_add(self.kind.size())?)
    }

    /// The value as a number: integers exactly up to 2^53, `c C e E` divided by 100; `None`
    /// for text and arrays, or when the payload is too short.
    pub(crate) fn number(&self, payload: &[u8]) -> Option<f64> {
        let raw = self.raw(payload)?;
        Some(match self.kind {
            Kind::Int { signed, .. } => integer(raw, signed)? as f64,
            Kind::Hundredths { signed, .. } => integer(raw, signed)? as f64 / 100.0,
            Kind::F16 => f64::from(half_to_f32(u16::from_le_bytes(raw.try_into().ok()?))),
            Kind::F32 => f64::from(f32::from_le_bytes(raw.try_into().ok()?)),
            Kind::F64 => f64::from_le_bytes(raw.try_into().ok()?),
            Kind::Text(_) | Kind::I16Array => return None,
        })
    }

    /// The value as an unsigned integer, for integer fields only (timestamps).
    pub(crate) fn unsigned(&self, payload: &[u8]) -> Option<u64> {
        match self.kind {
            Kind::Int { signed, .. } => u64::try_from(integer(self.raw(payload)?, signed)?).ok(),
            _ => None,
        }
    }

    /// The value of a text field.
    pub(crate) fn text(&self, payload: &[u8]) -> Option<String> {
        match self.kind {
            Kind::Text(_) => Some(super::parse::text(self.raw(payload)?)),
            _ => None,
        }
    }
}

/// A message type's fields, in `FMT` order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Layout {
    fields: Vec<Field>,
}

impl Layout {
    pub(crate) fn new<'n>(fields: impl IntoIterator<Item = (&'n str, Kind)>) -> Self {
        let mut offset = 0;
        let fields = fields
            .into_iter()
            .map(|(name, kind)| {
                let field = Field {
                    name: name.trim().to_owned(),
                    kind,
                    offset,
                };
                offset += kind.size();
                field
            })
            .collect();
        Self { fields }
    }

    pub(crate) fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Time since boot, µs: `TimeUS`, or `TimeMS` × 1000 in logs from before ArduPilot 3.3.
    pub(crate) fn time_us(&self, payload: &[u8]) -> Option<u64> {
        if let Some(field) = self.field("TimeUS") {
            return field.unsigned(payload);
        }
        self.field("TimeMS")?.unsigned(payload)?.checked_mul(1000)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_sign_extend_from_their_width() {
        assert_eq!(integer(&[0xff], true), Some(-1));
        assert_eq!(integer(&[0xff], false), Some(255));
        assert_eq!(integer(&[0x00, 0x80], true), Some(-32768));
        assert_eq!(
            integer(&u64::MAX.to_le_bytes(), false),
            Some(i128::from(u64::MAX))
        );
        assert_eq!(integer(&(-5_i64).to_le_bytes(), true), Some(-5));
    }

    #[test]
    fn half_floats_decode() {
        assert_eq!(half_to_f32(0x3c00), 1.0);
        assert_eq!(half_to_f32(0xc000), -2.0);
        assert_eq!(half_to_f32(0x3555), 0.333_251_95);
        assert_eq!(half_to_f32(0x0001), 2f32.powi(-24));
        assert!(half_to_f32(0x7e00).is_nan());
        assert_eq!(half_to_f32(0xfc00), f32::NEG_INFINITY);
    }

    #[test]
    fn fields_read_at_their_offsets_and_short_payloads_read_as_none() {
        let layout = Layout::new([
            ("TimeUS", Kind::from_char(b'Q').unwrap()),
            ("Roll", Kind::from_char(b'c').unwrap()),
            ("Name", Kind::from_char(b'n').unwrap()),
        ]);
        let mut payload = 1_234_u64.to_le_bytes().to_vec();
        payload.extend_from_slice(&(-4500_i16).to_le_bytes());
        payload.extend_from_slice(b"AB\0\0");
        assert_eq!(layout.time_us(&payload), Some(1234));
        assert_eq!(layout.field("Roll").unwrap().number(&payload), Some(-45.0));
        assert_eq!(
            layout.field("Name").unwrap().text(&payload).as_deref(),
            Some("AB")
        );
        assert_eq!(layout.field("Name").unwrap().number(&payload), None);
        assert_eq!(layout.field("Roll").unwrap().number(&payload[..9]), None);
        assert_eq!(layout.field("Missing"), None);
    }
}
