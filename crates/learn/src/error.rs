//! The one error type of the learning core.

/// Everything that can go wrong building, training, saving or running a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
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
        crate::policy::MAX_LOOK_AHEAD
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
    /// The training data cannot train this model.
    #[error("training set: {0}")]
    TrainingSet(String),
    /// A loss became NaN or infinite.
    #[error(
        "loss is {value} at epoch {epoch}, batch {batch}: training stopped; the last good checkpoint is kept in {kept}"
    )]
    NonFinite {
        /// 1-based epoch.
        epoch: usize,
        /// 1-based batch within the epoch.
        batch: usize,
        /// The loss value.
        value: f64,
        /// Where the last good checkpoint is.
        kept: String,
    },
    /// An output exists and would be overwritten.
    #[error("{path} already exists: refusing to overwrite it")]
    Exists {
        /// The path.
        path: String,
    },
}

impl From<m2v_eval::EvalError> for LearnError {
    fn from(e: m2v_eval::EvalError) -> Self {
        LearnError::Eval(Box::new(e))
    }
}

pub(crate) fn io_err(path: &std::path::Path) -> impl Fn(std::io::Error) -> LearnError + '_ {
    move |source| LearnError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Creates a new file; an existing one is never overwritten ([`LearnError::Exists`]).
pub(crate) fn create_new(path: &std::path::Path) -> Result<std::fs::File> {
    std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => LearnError::Exists {
                path: path.display().to_string(),
            },
            _ => LearnError::Io {
                path: path.display().to_string(),
                source: e,
            },
        })
}

/// Result of the learning core.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;
