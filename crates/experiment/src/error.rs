//! The one error type of the experiments.

/// Everything that can stop an experiment, its cells or its figures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A file or directory could not be read, written, created, moved or locked.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A JSON file of the store (a cell's result, `experiment.json`) does not parse.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: String,
        /// The parser's error (with line and column).
        source: serde_json::Error,
    },
    /// A file of the store holds something else than the experiment wrote.
    #[error("{path}: {detail}")]
    Store {
        /// The file or directory.
        path: String,
        /// What is wrong.
        detail: String,
    },
    /// A value could not be written as JSON.
    #[error("JSON: {0}")]
    Serialize(#[from] serde_json::Error),
    /// The report (stdout) could not be written.
    #[error("writing the report: {0}")]
    Report(std::io::Error),
    /// A setting, flag or input the experiment cannot use.
    #[error("{0}")]
    Invalid(String),
    /// A figure could not be drawn.
    #[error("{path}: drawing: {detail}")]
    Draw {
        /// The PNG.
        path: String,
        /// The plotting backend's error.
        detail: String,
    },
    /// A cell failed: which one, and why.
    #[error("{cell}: {source}")]
    Cell {
        /// The cell (row, column, seed, ...).
        cell: String,
        /// Why.
        source: Box<ExperimentError>,
    },
    /// Training a model.
    #[error(transparent)]
    Train(#[from] m2v_train::TrainError),
    /// Loading or running a model.
    #[error(transparent)]
    Model(#[from] m2v_model::ModelError),
    /// Scoring predictions.
    #[error(transparent)]
    Eval(#[from] m2v_eval::EvalError),
    /// Reading the data set.
    #[error(transparent)]
    Data(#[from] m2v_data::DataError),
    /// libtorch.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}

impl ExperimentError {
    /// This error as the failure of `cell`.
    pub(crate) fn in_cell(self, cell: impl Into<String>) -> Self {
        Self::Cell {
            cell: cell.into(),
            source: Box::new(self),
        }
    }
}

/// Attaches the path a fallible file operation was about.
pub(crate) trait AtPath<T> {
    /// The error, naming `path`.
    fn at(self, path: &std::path::Path) -> Result<T>;
}

impl<T> AtPath<T> for std::result::Result<T, std::io::Error> {
    fn at(self, path: &std::path::Path) -> Result<T> {
        self.map_err(|source| ExperimentError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

impl<T> AtPath<T> for std::result::Result<T, serde_json::Error> {
    fn at(self, path: &std::path::Path) -> Result<T> {
        self.map_err(|source| ExperimentError::Json {
            path: path.display().to_string(),
            source,
        })
    }
}

/// Names the cell a fallible step belongs to.
pub(crate) trait InCell<T> {
    /// The error as the failure of `cell`.
    fn in_cell(self, cell: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<ExperimentError>> InCell<T> for std::result::Result<T, E> {
    fn in_cell(self, cell: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| e.into().in_cell(cell()))
    }
}

/// Result of the experiments.
pub type Result<T, E = ExperimentError> = std::result::Result<T, E>;
