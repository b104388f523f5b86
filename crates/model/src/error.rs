//! The error type of a model: building, reading, writing and running it.

/// Everything that can go wrong building, saving, loading or running a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// libtorch refused an operation.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// Kinematics refused a pose.
    #[error(transparent)]
    Kinematics(#[from] m2v_kinematics::KinError),
    /// Reading the data failed.
    #[error(transparent)]
    Data(#[from] m2v_data::DataError),
    /// Writing or reading a prediction CSV failed.
    #[error(transparent)]
    Eval(Box<m2v_eval::EvalError>),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A configuration file or value is wrong.
    #[error("{file}: {detail}")]
    Config {
        /// The file (or `--flag` / `default`).
        file: String,
        /// What is wrong.
        detail: String,
    },
    /// A look-ahead beyond what the segmenter's window allows.
    #[error(
        "look-ahead {look_ahead}: must be in 0..={max} (the segmenter's window less one, at most {})",
        crate::limits::MAX_LOOK_AHEAD
    )]
    LookAhead {
        /// What was asked.
        look_ahead: usize,
        /// The largest this segmenter allows.
        max: usize,
    },
    /// An input tensor or image does not fit the model.
    #[error("{what}: expected {expected}, got {got}")]
    Input {
        /// What was passed.
        what: String,
        /// What the model takes.
        expected: String,
        /// What came.
        got: String,
    },
    /// A weights file lacks a tensor the model needs.
    #[error("{file}: tensor {name} is missing (expected shape {expected:?})")]
    MissingTensor {
        /// The weights file.
        file: String,
        /// The tensor's name.
        name: String,
        /// Its shape in the model.
        expected: Vec<i64>,
    },
    /// A weights file has a tensor of the wrong shape.
    #[error("{file}: tensor {name} has shape {got:?}, the model expects {expected:?}")]
    TensorShape {
        /// The weights file.
        file: String,
        /// The tensor's name.
        name: String,
        /// Its shape in the model.
        expected: Vec<i64>,
        /// Its shape in the file.
        got: Vec<i64>,
    },
    /// A weights file has tensors the model does not know (another architecture).
    #[error(
        "{file}: tensor {name} is not part of this model ({count} unknown tensors): weights of another architecture?"
    )]
    UnexpectedTensor {
        /// The weights file.
        file: String,
        /// The first unknown tensor.
        name: String,
        /// How many there are.
        count: usize,
    },
    /// A checkpoint directory is inconsistent.
    #[error("{path}: {detail}")]
    Checkpoint {
        /// The file or directory.
        path: String,
        /// What is wrong.
        detail: String,
    },
    /// The data cannot train or be embedded by this model (too few trials, no camera).
    #[error("training set: {0}")]
    TrainingSet(String),
    /// An output exists and would be overwritten.
    #[error("{path} already exists: refusing to overwrite it")]
    Exists {
        /// The path.
        path: String,
    },
}

impl From<m2v_eval::EvalError> for ModelError {
    fn from(e: m2v_eval::EvalError) -> Self {
        ModelError::Eval(Box::new(e))
    }
}

/// Maps an I/O error on `path` to [`ModelError::Io`].
pub fn io_err(path: &std::path::Path) -> impl Fn(std::io::Error) -> ModelError + '_ {
    move |source| ModelError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Creates a new file; an existing one is never overwritten ([`ModelError::Exists`]).
pub fn create_new(path: &std::path::Path) -> Result<std::fs::File> {
    std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => ModelError::Exists {
                path: path.display().to_string(),
            },
            _ => ModelError::Io {
                path: path.display().to_string(),
                source: e,
            },
        })
}

/// A [`ModelError::Checkpoint`] about `path`.
pub fn checkpoint_err(path: &std::path::Path, detail: impl Into<String>) -> ModelError {
    ModelError::Checkpoint {
        path: path.display().to_string(),
        detail: detail.into(),
    }
}

/// Result of a model.
pub type Result<T, E = ModelError> = std::result::Result<T, E>;
