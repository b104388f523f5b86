//! The one error type of the suite.

/// Everything that can stop a suite run, its benchmark or its soak.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SuiteError {
    /// A file or directory could not be read, written or created.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// An input the run cannot use (the bag, the model, a flag), and what to pass.
    #[error("{0}")]
    Input(String),
    /// An output exists and would be overwritten.
    #[error("{path}: already exists (refusing to overwrite a recording)")]
    Exists {
        /// The output.
        path: String,
    },
    /// An output cannot be written where it goes.
    #[error("{path}: cannot write there ({dir}: {source})")]
    NotWritable {
        /// The output.
        path: String,
        /// Its directory.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// A node binary is missing or was built from other sources.
    #[error("{0}")]
    NodeBinary(String),
    /// A node process exited, or was not ready in time.
    #[error("the {node} node {detail}")]
    Node {
        /// `embedder`, `segmenter` or `pose`.
        node: &'static str,
        /// What happened, with the end of its log.
        detail: String,
    },
    /// A camera message of the bag does not decode.
    #[error("{bag}: a {topic} message: {source}")]
    Message {
        /// The bag.
        bag: String,
        /// The topic.
        topic: String,
        /// The decoder's error (with the byte offset).
        source: motion2vec_msgs::CdrError,
    },
    /// DDS: a participant, node, publisher or subscription, or playing or recording.
    #[error(transparent)]
    Dds(#[from] m2v_ros::NodeError),
    /// Reading a bag.
    #[error(transparent)]
    Bag(#[from] m2v_bag::BagError),
    /// Loading or running the model.
    #[error(transparent)]
    Model(#[from] m2v_model::ModelError),
    /// The node logic refused an input (the benchmark's own embedder core).
    #[error(transparent)]
    Core(#[from] m2v_node_logic::CoreError),
    /// Encoding or decoding an image.
    #[error(transparent)]
    Data(#[from] m2v_data::DataError),
    /// A task of the run (player, recorder) panicked or was cancelled.
    #[error("the {what}: {source}")]
    Task {
        /// Which task.
        what: &'static str,
        /// How it ended.
        source: tokio::task::JoinError,
    },
    /// Playing the bag.
    #[error("playing {bag}: {source}")]
    Play {
        /// The bag.
        bag: String,
        /// What the player met.
        source: Box<m2v_ros::NodeError>,
    },
    /// The async runtime could not start.
    #[error("the async runtime: {0}")]
    Runtime(std::io::Error),
    /// Publishing the benchmark's images.
    #[error("publishing: {0}")]
    Publish(String),
}

/// Maps an I/O error on `path` to [`SuiteError::Io`].
pub(crate) fn io_err(path: &std::path::Path) -> impl Fn(std::io::Error) -> SuiteError + '_ {
    move |source| SuiteError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The suite's async runtime.
pub(crate) fn runtime() -> Result<tokio::runtime::Runtime> {
    m2v_ros::runtime::runtime().map_err(SuiteError::Runtime)
}

/// A temporary directory named `prefix...`.
pub(crate) fn temp_dir(prefix: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(prefix)
        .tempdir()
        .map_err(io_err(&std::env::temp_dir()))
}

/// Result of the suite.
pub type Result<T, E = SuiteError> = std::result::Result<T, E>;
