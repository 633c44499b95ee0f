//! A minimal `ros2msg` parser: just enough to compare a schema's field list with the layouts
//! we know, so the reader never decodes bytes against a layout they were not written with.
//!
//! CDR carries no field names, so decoding with the wrong layout does not fail, it silently
//! produces garbage (a v1.14 setpoint read as the v1 layout yields `roll_body` as the yaw
//! rate). Comparing the ordered `(type, name)` list of the file's schema text with that of our
//! own schema constants turns that into a clean "layout not recognised" decision.

use std::fmt;

/// One field of a message definition, as written: `float32[4] q_d` is `("float32[4]", "q_d")`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDef {
    /// The type exactly as written, including any array suffix (`float32[4]`, `uint8[]`).
    pub type_name: String,
    /// The field name.
    pub name: String,
}

impl fmt::Display for FieldDef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.type_name, self.name)
    }
}

/// A constant line (`uint8 NUM_CONTROLS = 12`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstantDef {
    /// The constant's type.
    pub type_name: String,
    /// The constant's name.
    pub name: String,
    /// The value text after `=`, trimmed.
    pub value: String,
}

/// The top-level part of a `ros2msg` definition (dependent `MSG:` sections are not needed for
/// the flat PX4 messages and are ignored).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MsgDefinition {
    /// Fields in wire order.
    pub fields: Vec<FieldDef>,
    /// Constants, in the order written.
    pub constants: Vec<ConstantDef>,
}

/// Why a schema text could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ros2msg line {line}: expected `TYPE NAME`, found `{text}`")]
pub struct SchemaParseError {
    /// 1-based line number.
    pub line: usize,
    /// The offending line with its comment removed.
    pub text: String,
}

impl MsgDefinition {
    /// Parses `ros2msg` text. Comments (`# ...`) and blank lines are skipped. Parsing stops at
    /// the first `===` separator that introduces dependent type definitions, and at a `---`
    /// separator: rosbag2 stores service-event schemas as `.srv` text (request `---` response),
    /// of which only the first section is returned.
    pub fn parse(text: &str) -> Result<Self, SchemaParseError> {
        let mut definition = Self::default();
        for (index, raw_line) in text.lines().enumerate() {
            let trimmed = raw_line.trim();
            if trimmed.starts_with("===") || trimmed == "---" {
                break;
            }
            // A '#' inside a string constant would be cut too; constant values do not take part
            // in layout matching, so that imprecision is harmless here.
            let line = raw_line.split('#').next().unwrap_or_default().trim();
            if line.is_empty() {
                continue;
            }
            let malformed = || SchemaParseError {
                line: index + 1,
                text: line.to_owned(),
            };
            let (type_name, rest) = line.split_once(char::is_whitespace).ok_or_else(malformed)?;
            let rest = rest.trim();
            if let Some((name, value)) = rest.split_once('=') {
                let name = name.trim();
                if name.is_empty() || name.contains(char::is_whitespace) {
                    return Err(malformed());
                }
                definition.constants.push(ConstantDef {
                    type_name: type_name.to_owned(),
                    name: name.to_owned(),
                    value: value.trim().to_owned(),
                });
            } else {
                // `TYPE NAME [DEFAULT]`: a default value does not change the wire layout.
                let name = rest.split_whitespace().next().ok_or_else(malformed)?;
                definition.fields.push(FieldDef {
                    type_name: type_name.to_owned(),
                    name: name.to_owned(),
                });
            }
        }
        Ok(definition)
    }

    /// Whether this definition has exactly the fields of `other`, in the same order and with
    /// the same types. Constants and comments do not matter for the wire format.
    pub fn same_layout(&self, other: &MsgDefinition) -> bool {
        self.fields == other.fields
    }

    /// Whether a field with this name exists.
    pub fn has_field(&self, name: &str) -> bool {
        self.fields.iter().any(|f| f.name == name)
    }

    /// The fields as `type name` joined by `, `, for diagnostics.
    pub fn field_summary(&self) -> String {
        self.fields
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The value of a constant, if defined.
    pub fn constant(&self, name: &str) -> Option<&str> {
        self.constants
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.value.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_constants_comments_and_stops_at_dependencies() {
        let text = "# header comment\n\
                    uint32 MESSAGE_VERSION = 1\n\
                    uint64 timestamp\t\t# time since system start\n\
                    \n\
                    float32[4] q_d # desired\n\
                    int32 with_default 5\n\
                    ================================================================================\n\
                    MSG: builtin_interfaces/Time\n\
                    int32 sec\n";
        let def = MsgDefinition::parse(text).unwrap();
        let fields: Vec<String> = def.fields.iter().map(ToString::to_string).collect();
        assert_eq!(
            fields,
            ["uint64 timestamp", "float32[4] q_d", "int32 with_default"]
        );
        assert_eq!(def.constant("MESSAGE_VERSION"), Some("1"));
        assert!(def.has_field("q_d"));
        assert!(!def.has_field("sec"));
    }

    #[test]
    fn service_text_yields_its_request_section() {
        let def = MsgDefinition::parse("int64 a\nint64 b\n---\nint64 sum\n").unwrap();
        assert_eq!(def.fields.len(), 2);
        assert!(!def.has_field("sum"));
    }

    #[test]
    fn rejects_a_line_without_a_name() {
        let err = MsgDefinition::parse("uint64 timestamp\nfloat32\n").unwrap_err();
        assert_eq!(err.line, 2);
    }

    #[test]
    fn layout_comparison_ignores_constants_but_not_types() {
        let a = MsgDefinition::parse("uint8 A = 1\nuint32 n\nfloat32[2] x").unwrap();
        let b = MsgDefinition::parse("uint32 n # count\nfloat32[2] x").unwrap();
        let c = MsgDefinition::parse("uint8 n\nfloat32[2] x").unwrap();
        assert!(a.same_layout(&b));
        assert!(!a.same_layout(&c));
    }
}
