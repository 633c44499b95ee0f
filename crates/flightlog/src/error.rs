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
    /// Closing a chunk, flushing, or writing the summary section and footer failed.
    #[error("cannot write out the MCAP file")]
    Finish(#[source] mcap::McapError),
    /// Writing a ULog file failed (`what`: the message or topic being written).
    #[error("ULog write failed on {what}")]
    UlogWrite {
        /// The message or topic being written.
        what: String,
        /// The underlying I/O error, or why the message could not be encoded.
        #[source]
        source: std::io::Error,
    },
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
        "not a supported flight log (MCAP, ULog, MAVLink tlog or ArduPilot DataFlash); {}",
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
    /// The bytes do not start with a usable DataFlash `FMT` record.
    #[error(
        "not an ArduPilot DataFlash log: no FMT record at offset 0; {}",
        leading_bytes_text(leading_bytes)
    )]
    NotDataFlash {
        /// Up to the first 8 bytes of the input.
        leading_bytes: Vec<u8>,
    },
    /// A DataFlash log's `ATT` comes too slowly for the detector's 50 Hz grid.
    #[error("{}", attitude_too_slow_text(*rate_hz, *records, *log_bitmask, *loop_rate_hz))]
    DataFlashAttitudeTooSlow {
        /// Median `ATT` rate, Hz.
        rate_hz: f64,
        /// `ATT` records with an attitude.
        records: u64,
        /// The log's `LOG_BITMASK`, when it has the parameter.
        log_bitmask: Option<u32>,
        /// The log's `SCHED_LOOP_RATE` (the rate fast attitude logging gives), Hz.
        loop_rate_hz: Option<u32>,
    },
}

/// The reason and the fix: which `LOG_BITMASK` bit to set, and to what value.
fn attitude_too_slow_text(
    rate_hz: f64,
    records: u64,
    log_bitmask: Option<u32>,
    loop_rate_hz: Option<u32>,
) -> String {
    let fast = crate::dataflash::LOG_BITMASK_ATTITUDE_FAST;
    let reason = format!(
        "ArduPilot DataFlash log has ATT at {rate_hz:.1} Hz (median interval, {records} \
         records), too slow for the detector's 50 Hz steps (at least {:.0} Hz needed)",
        crate::dataflash::DATAFLASH_MIN_ATTITUDE_HZ
    );
    let loop_rate = loop_rate_hz.map_or_else(String::new, |hz| format!(", {hz} Hz in this log"));
    let fix = match log_bitmask {
        Some(mask) if mask & fast == 0 => format!(
            "ArduCopter logs ATT at 10 Hz unless LOG_BITMASK bit 0 (ATTITUDE_FAST, value 1) is \
             set; this log's LOG_BITMASK is {mask}, bit 0 clear: set LOG_BITMASK to {} and fly \
             again, so ATT and RATE are logged at the main loop rate (SCHED_LOOP_RATE{loop_rate})",
            mask | fast
        ),
        Some(mask) => format!(
            "this log's LOG_BITMASK {mask} already has bit 0 (ATTITUDE_FAST) set, so something \
             else slowed ATT (a flight mode that logs its own attitude, a vehicle type that logs \
             it at 25 Hz, or an overloaded logger)"
        ),
        None => "the log has no LOG_BITMASK parameter; ArduCopter logs ATT at the main loop \
                 rate only with LOG_BITMASK bit 0 (ATTITUDE_FAST, value 1) set: set \
                 LOG_BITMASK to include it (add 1 if it is clear) and fly again"
            .to_owned(),
    };
    format!("{reason}: {fix}")
}

/// "the file is empty", or the leading bytes in hex: `it starts with []` read like a bug.
fn leading_bytes_text(leading_bytes: &[u8]) -> String {
    if leading_bytes.is_empty() {
        "the file is empty".to_owned()
    } else {
        format!("it starts with {leading_bytes:02x?}")
    }
}
