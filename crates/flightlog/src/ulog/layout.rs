//! ULog format definitions (`F` messages) and their flattening into byte offsets.
//!
//! A format is `name:type field;type[n] field;...`, where a type is a C scalar or the name of
//! another format (nested). Flattening resolves nesting into one list of scalar fields named as
//! pyulog names them (`q[0]`, `estimator_status.x`, `nested[2].y`), each at a fixed offset in
//! the data payload. Trailing `_padding` bytes are not logged, so a payload may be shorter than
//! the layout: every read is bounds-checked and a field beyond the payload reads as `None`.

use std::collections::{BTreeMap, HashMap};

/// Deepest nesting of formats accepted; real PX4 formats nest two or three levels, and a
/// limit turns a cyclic or absurd definition into an error instead of a stack overflow.
const MAX_NESTING_DEPTH: usize = 8;

/// Largest payload a data message can have (its size field is a `u16`).
const MAX_PAYLOAD_LEN: usize = u16::MAX as usize;

/// Most array elements flattening visits. Every element of a real layout takes at least one
/// byte, so this is never reached by a valid format; it stops arrays of empty nested formats
/// from looping for ever.
const MAX_ELEMENTS: usize = MAX_PAYLOAD_LEN;

/// The scalar types of the ULog format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Bool,
    Char,
}

impl Scalar {
    fn from_type_name(name: &str) -> Option<Self> {
        Some(match name {
            "int8_t" => Self::I8,
            "uint8_t" => Self::U8,
            "int16_t" => Self::I16,
            "uint16_t" => Self::U16,
            "int32_t" => Self::I32,
            "uint32_t" => Self::U32,
            "int64_t" => Self::I64,
            "uint64_t" => Self::U64,
            "float" => Self::F32,
            "double" => Self::F64,
            "bool" => Self::Bool,
            "char" => Self::Char,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 | Self::Bool | Self::Char => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }
}

/// One field of an `F` message, before flattening.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FieldDef {
    type_name: String,
    array_len: Option<usize>,
    name: String,
}

/// Parses the body of an `F` message into the format name and its fields.
pub(crate) fn parse_format(text: &str) -> Result<(String, Vec<FieldDef>), String> {
    let (name, fields) = text
        .split_once(':')
        .ok_or_else(|| format!("format `{text}` has no `:`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("format `{text}` has an empty name"));
    }
    let fields = fields
        .split(';')
        .map(str::trim)
        .filter(|f| !f.is_empty())
        .map(|field| parse_field(field).map_err(|e| format!("format `{name}`: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((name.to_owned(), fields))
}

fn parse_field(field: &str) -> Result<FieldDef, String> {
    let mut parts = field.split_whitespace();
    let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
        return Err(format!("field `{field}` is not `type name`"));
    };
    let (type_name, array_len) = match ty.split_once('[') {
        None => (ty, None),
        Some((base, rest)) => {
            let len = rest
                .strip_suffix(']')
                .and_then(|n| n.parse::<usize>().ok())
                .ok_or_else(|| format!("field `{field}` has a bad array length"))?;
            (base, Some(len))
        }
    };
    Ok(FieldDef {
        type_name: type_name.to_owned(),
        array_len,
        name: name.to_owned(),
    })
}

/// One scalar of a flattened layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FlatField {
    scalar: Scalar,
    offset: usize,
}

impl FlatField {
    fn bytes<const N: usize>(&self, payload: &[u8]) -> Option<[u8; N]> {
        let end = self.offset.checked_add(N)?;
        payload.get(self.offset..end)?.try_into().ok()
    }

    /// The value as a number (any scalar type; bool and char as 0/1 and their code).
    pub(crate) fn number(&self, payload: &[u8]) -> Option<f64> {
        Some(match self.scalar {
            Scalar::I8 => f64::from(i8::from_le_bytes(self.bytes(payload)?)),
            Scalar::U8 | Scalar::Bool | Scalar::Char => f64::from(self.bytes::<1>(payload)?[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes(self.bytes(payload)?)),
            Scalar::U16 => f64::from(u16::from_le_bytes(self.bytes(payload)?)),
            Scalar::I32 => f64::from(i32::from_le_bytes(self.bytes(payload)?)),
            Scalar::U32 => f64::from(u32::from_le_bytes(self.bytes(payload)?)),
            Scalar::I64 => i64::from_le_bytes(self.bytes(payload)?) as f64,
            Scalar::U64 => u64::from_le_bytes(self.bytes(payload)?) as f64,
            Scalar::F32 => f64::from(f32::from_le_bytes(self.bytes(payload)?)),
            Scalar::F64 => f64::from_le_bytes(self.bytes(payload)?),
        })
    }

    /// The value as `f32` (floats as stored, integers converted).
    pub(crate) fn float(&self, payload: &[u8]) -> Option<f32> {
        match self.scalar {
            Scalar::F32 => Some(f32::from_le_bytes(self.bytes(payload)?)),
            _ => self.number(payload).map(|v| v as f32),
        }
    }

    /// The value of an unsigned integer field (exact, unlike [`Self::number`] for `u64`).
    pub(crate) fn unsigned(&self, payload: &[u8]) -> Option<u64> {
        match self.scalar {
            Scalar::U64 => Some(u64::from_le_bytes(self.bytes(payload)?)),
            Scalar::U32 => Some(u64::from(u32::from_le_bytes(self.bytes(payload)?))),
            Scalar::U16 => Some(u64::from(u16::from_le_bytes(self.bytes(payload)?))),
            Scalar::U8 | Scalar::Bool => Some(u64::from(self.bytes::<1>(payload)?[0])),
            _ => None,
        }
    }
}

/// A format resolved into scalar fields at fixed offsets.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Layout {
    fields: HashMap<String, FlatField>,
    size: usize,
}

impl Layout {
    /// The field named as pyulog names it (`q[0]`, `nested.x`); `None` if absent.
    pub(crate) fn field(&self, name: &str) -> Option<FlatField> {
        self.fields.get(name).copied()
    }

    /// Total size of the layout, bytes (a payload may be shorter by its trailing padding).
    #[cfg(test)]
    pub(crate) fn size(&self) -> usize {
        self.size
    }

    /// The `timestamp` field, when it is the `uint64_t` the ULog spec requires.
    pub(crate) fn timestamp_field(&self) -> Option<FlatField> {
        self.field("timestamp")
            .filter(|field| field.scalar == Scalar::U64)
    }
}

/// Flattens the format `name`, resolving nested formats from `formats`.
pub(crate) fn flatten(
    name: &str,
    formats: &BTreeMap<String, Vec<FieldDef>>,
) -> Result<Layout, String> {
    let mut layout = Layout::default();
    let mut elements = 0;
    append(name, "", formats, 0, &mut elements, &mut layout)?;
    Ok(layout)
}

fn append(
    format_name: &str,
    prefix: &str,
    formats: &BTreeMap<String, Vec<FieldDef>>,
    depth: usize,
    elements: &mut usize,
    layout: &mut Layout,
) -> Result<(), String> {
    if depth > MAX_NESTING_DEPTH {
        return Err(format!(
            "format `{format_name}` nests deeper than {MAX_NESTING_DEPTH} levels (cyclic?)"
        ));
    }
    let fields = formats
        .get(format_name)
        .ok_or_else(|| format!("no format definition for `{format_name}`"))?;
    for field in fields {
        let count = field.array_len.unwrap_or(1);
        let scalar = Scalar::from_type_name(&field.type_name);
        for index in 0..count {
            *elements += 1;
            if *elements > MAX_ELEMENTS {
                return Err(format!(
                    "format `{format_name}` has more than {MAX_ELEMENTS} elements"
                ));
            }
            let name = match field.array_len {
                Some(_) => format!("{prefix}{}[{index}]", field.name),
                None => format!("{prefix}{}", field.name),
            };
            match scalar {
                Some(scalar) => {
                    if !field.name.starts_with("_padding") {
                        layout.fields.insert(
                            name,
                            FlatField {
                                scalar,
                                offset: layout.size,
                            },
                        );
                    }
                    layout.size += scalar.size();
                }
                None => append(
                    &field.type_name,
                    &format!("{name}."),
                    formats,
                    depth + 1,
                    elements,
                    layout,
                )?,
            }
            if layout.size > MAX_PAYLOAD_LEN {
                return Err(format!(
                    "format `{format_name}` is larger than a ULog message can be \
                     ({MAX_PAYLOAD_LEN} bytes)"
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn formats(defs: &[&str]) -> BTreeMap<String, Vec<FieldDef>> {
        defs.iter().map(|d| parse_format(d).unwrap()).collect()
    }

    #[test]
    fn scalars_arrays_and_nesting_get_pyulog_names_and_offsets() {
        let f = formats(&[
            "inner:float x;uint8_t[2] y;",
            "outer:uint64_t timestamp;inner[2] arr;int16_t z;uint8_t[3] _padding0;",
        ]);
        let layout = flatten("outer", &f).unwrap();
        assert_eq!(layout.size(), 8 + 2 * (4 + 2) + 2 + 3);
        assert_eq!(layout.field("arr[1].x").unwrap().offset, 8 + 6);
        assert_eq!(layout.field("arr[1].y[1]").unwrap().offset, 8 + 6 + 5);
        assert_eq!(layout.field("z").unwrap().offset, 20);
        assert!(layout.field("_padding0[0]").is_none());
        assert!(layout.timestamp_field().is_some());
        let mut payload = vec![0_u8; 22];
        payload[20..22].copy_from_slice(&(-7_i16).to_le_bytes());
        assert_eq!(layout.field("z").unwrap().number(&payload), Some(-7.0));
        // Trailing padding is not logged: a payload that ends before a field reads as None.
        assert_eq!(layout.field("z").unwrap().number(&payload[..21]), None);
    }

    #[test]
    fn bad_definitions_are_errors_not_panics() {
        for text in [
            "nocolon",
            ":float x;",
            "a:float;",
            "a:float[x] q;",
            "a:float[3 q;",
        ] {
            assert!(parse_format(text).is_err(), "{text}");
        }
        let cyclic = formats(&["a:b x;", "b:a y;"]);
        assert!(flatten("a", &cyclic).unwrap_err().contains("nests deeper"));
        let huge = formats(&["h:double[100000] x;"]);
        assert!(flatten("h", &huge).unwrap_err().contains("larger"));
        let missing = formats(&["m:unknown_t x;"]);
        assert!(flatten("m", &missing).unwrap_err().contains("unknown_t"));
        assert!(parse_format("w:float[99999999999999999999] x;").is_err());
        let empty_nested = formats(&["e:", "n:e[4000000000] x;"]);
        assert!(
            flatten("n", &empty_nested)
                .unwrap_err()
                .contains("elements")
        );
    }
}
