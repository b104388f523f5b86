//! The one error type of the bag tools.

/// Everything that can go wrong with a bag.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// Opening, creating or reading a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a valid MCAP at this offset.
    #[error("{path}: at byte offset {offset}: {detail}")]
    Format {
        /// The file.
        path: String,
        /// Byte offset in the file where the problem was found.
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// The mcap crate refused a record or an operation.
    #[error("{path}: at byte offset {offset}: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// Byte offset of the record.
        offset: u64,
        /// The mcap error.
        source: mcap::McapError,
    },
    /// A message could not be decoded as its type.
    #[error("{path}: topic {topic} at log time {log_time_ns} ns: {source}")]
    Decode {
        /// The file.
        path: String,
        /// The topic.
        topic: String,
        /// The message's log time.
        log_time_ns: u64,
        /// What the CDR decoder said.
        source: motion2vec_msgs::MsgError,
    },
    /// A message was asked for as a type other than its channel's.
    #[error("topic {topic}: carries {actual}, not {requested}")]
    TypeMismatch {
        /// The topic.
        topic: String,
        /// Its schema name.
        actual: String,
        /// The type asked for.
        requested: &'static str,
    },
    /// The rosbag2 metadata.yaml is invalid or disagrees with the MCAP file.
    #[error("{path}: {detail}")]
    Metadata {
        /// metadata.yaml (or the MCAP record).
        path: String,
        /// What is wrong.
        detail: String,
    },
    /// Writing to a topic that was not added, or adding one twice with different types.
    #[error("{detail}")]
    Usage {
        /// What was wrong.
        detail: String,
    },
    /// The output exists and would be overwritten.
    #[error("{path} already exists: refusing to overwrite it")]
    Exists {
        /// The path.
        path: String,
    },
}
