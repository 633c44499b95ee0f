//! The crate's error type.

/// Everything that can go wrong writing or reading a flight log.
///
/// Each variant says *where*: the topic for write-side failures; for read-side ones the number
/// of messages read and the input offset reached before the failure (the `mcap` crate reports
/// no byte offsets itself, so the reader tracks how far it has fed the parser).
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The MCAP writer could not be created (header write failed).
    #[error("cannot start MCAP writer")]
    Create(#[source] mcap::McapError),
    /// Registering a schema or channel, or writing a message, failed.
    #[error("MCAP write failed on topic `{topic}`")]
    Write {
        /// The topic being written.
        topic: String,
        /// The underlying MCAP error.
        #[source]
        source: mcap::McapError,
    },
    /// Writing the summary section and footer failed.
    #[error("cannot finish MCAP file")]
    Finish(#[source] mcap::McapError),
    /// CDR serialisation failed (only possible with a broken serde impl or an I/O error).
    #[error("CDR encoding failed on topic `{topic}`")]
    CdrEncode {
        /// The topic being written.
        topic: String,
        /// The underlying CDR error.
        #[source]
        source: cdr::Error,
    },
    /// A JSON value could not be serialised.
    #[error("JSON encoding failed on topic `{topic}`")]
    JsonEncode {
        /// The topic being written.
        topic: String,
        /// The underlying serde_json error.
        #[source]
        source: serde_json::Error,
    },
    /// A timestamp in µs does not fit MCAP's u64 nanoseconds.
    #[error("timestamp {timestamp_us} µs on topic `{topic}` overflows u64 nanoseconds")]
    TimestampOverflow {
        /// The topic being written.
        topic: String,
        /// The offending timestamp, µs.
        timestamp_us: u64,
    },
    /// A JSON topic was used again with a different schema name or schema text.
    #[error(
        "JSON topic `{topic}` was registered with schema `{registered}`, \
         now written with schema `{requested}` (or different schema text)"
    )]
    JsonSchemaConflict {
        /// The topic.
        topic: String,
        /// The schema name it was first registered with.
        registered: String,
        /// The schema name of the conflicting call.
        requested: String,
    },
    /// The bytes do not start with the MCAP magic.
    #[error("not an MCAP file: the first {checked} bytes are not the MCAP magic")]
    NotMcap {
        /// How many leading bytes were compared (fewer if the input is shorter).
        checked: usize,
    },
    /// An uncompressed chunk's inner records do not fit the chunk.
    #[error("MCAP chunk #{chunk_index} is corrupt: {reason}")]
    CorruptChunk {
        /// 0-based index of the chunk in file order.
        chunk_index: u64,
        /// What was wrong, with the offset inside the chunk.
        reason: String,
    },
    /// The MCAP container is damaged or truncated.
    #[error(
        "MCAP read failed after {messages_read} messages, within the first {input_offset} bytes"
    )]
    Read {
        /// Messages successfully read before the failure.
        messages_read: u64,
        /// Bytes of input handed to the parser when the failure surfaced: the damage lies
        /// before this offset (for truncation it equals the file length).
        input_offset: u64,
        /// The underlying MCAP error.
        #[source]
        source: mcap::McapError,
    },
    /// [`crate::detect_format`] recognised none of the supported formats.
    #[error(
        "not a supported flight log (MCAP, ULog or MAVLink tlog); {}",
        leading_bytes_text(leading_bytes)
    )]
    UnrecognisedFormat {
        /// Up to the first 8 bytes of the input.
        leading_bytes: Vec<u8>,
    },
    /// The bytes do not start with the ULog magic.
    #[error("not a ULog file: the first {checked} bytes are not the ULog magic")]
    NotUlog {
        /// How many leading bytes were compared (fewer if the input is shorter).
        checked: usize,
    },
    /// The ULog header or flag bits are truncated or declare flags this reader cannot honour.
    #[error("ULog header unusable: {reason}")]
    UlogHeader {
        /// What was wrong.
        reason: String,
    },
    /// Not a single valid MAVLink record was found.
    #[error("not a MAVLink tlog: {reason}")]
    NotTlog {
        /// What the walker found instead.
        reason: String,
    },
}

/// "the file is empty", or the leading bytes in hex: `it starts with []` read like a bug.
fn leading_bytes_text(leading_bytes: &[u8]) -> String {
    if leading_bytes.is_empty() {
        "the file is empty".to_owned()
    } else {
        format!("it starts with {leading_bytes:02x?}")
    }
}
